"""The command line, run as a user would: through a subprocess."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import flexchain as fc

REPO = Path(__file__).resolve().parents[1]


def run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "flexchain", *args], capture_output=True,
                          text=True, timeout=120, cwd=cwd)


def test_version() -> None:
    out = run("--version")
    assert out.returncode == 0 and out.stdout.strip() == f"flexchain {fc.__version__}"


def test_generate_writes_a_loadable_urdf(tmp_path: Path) -> None:
    target = tmp_path / "arm.urdf"
    out = run("generate", "--segments", "12", "--tip-mass", "0.2", "-o", str(target))
    assert out.returncode == 0, out.stderr
    model = fc.load(target)
    assert model.nv == 12 and model.link.tip_mass == 0.2
    assert model.link.beam.length == 0.5


def test_generate_help_states_units() -> None:
    out = run("generate", "--help")
    assert out.returncode == 0
    for unit in ("m ", "Pa", "kg"):
        assert unit in out.stdout


def test_bad_input_is_one_clear_line_and_no_file(tmp_path: Path) -> None:
    target = tmp_path / "arm.urdf"
    out = run("generate", "--length", "-0.5", "-o", str(target))
    assert out.returncode != 0
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "length = -0.5" in lines[0] and "Traceback" not in out.stderr
    assert not target.exists() and list(tmp_path.iterdir()) == []


def test_verbose_shows_traceback(tmp_path: Path) -> None:
    out = run("--verbose", "generate", "--segments", "0", "-o", str(tmp_path / "a.urdf"))
    assert out.returncode != 0 and "Traceback" in out.stderr


def test_paper_example_runs(tmp_path: Path) -> None:
    out = subprocess.run([sys.executable, str(REPO / "examples" / "paper_arm.py"), "--output",
                          str(tmp_path / "p.urdf")], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "62.500 mm" in out.stdout and (tmp_path / "p.urdf").is_file()


def test_dynamics_examples_run() -> None:
    for name in ("free_vibration.py", "hub_slew.py"):
        out = subprocess.run([sys.executable, str(REPO / "examples" / name), "--segments", "20"],
                             capture_output=True, text=True, timeout=300)
        assert out.returncode == 0, out.stderr
