"""The command line, run as a user would: through a subprocess (the help texts in-process)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import flexchain as fc
from flexchain.cli.main import main
from conftest import require_tool
import reference_beam as rb

REPO = Path(__file__).resolve().parents[2]


def run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "flexchain", *args], capture_output=True,
                          text=True, timeout=300, cwd=cwd)


@pytest.mark.slow
def test_version() -> None:
    out = run("--version")
    assert out.returncode == 0 and out.stdout.strip() == f"flexchain {fc.__version__}"


@pytest.mark.slow
def test_generate_writes_a_loadable_urdf(tmp_path: Path) -> None:
    target = tmp_path / "arm.urdf"
    out = run("generate", "--segments", "12", "--tip-mass", "0.2", "-o", str(target))
    assert out.returncode == 0, out.stderr
    model = fc.load(target)
    assert model.nv == 12 and model.link.tip_mass == 0.2
    assert model.link.beam.length == 0.5


def _help(capsys: pytest.CaptureFixture[str], command: str) -> str:
    """``flexchain COMMAND --help`` run in-process: argparse prints the help and exits with 0."""
    with pytest.raises(SystemExit) as info:
        main([command, "--help"])
    assert info.value.code == 0
    return capsys.readouterr().out


@pytest.mark.slow
def test_installed_entry_point_runs() -> None:
    """The ``flexchain`` script that installing the package puts beside the interpreter."""
    exe = shutil.which("flexchain", path=str(Path(sys.executable).parent)) or require_tool(
        "flexchain", "pip install -e . installs the command")
    out = subprocess.run([exe, "--help"], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "generate" in out.stdout and "simulate" in out.stdout


def test_generate_help_states_units(capsys: pytest.CaptureFixture[str]) -> None:
    text = _help(capsys, "generate")
    for unit in ("m ", "Pa", "kg"):
        assert unit in text


@pytest.mark.slow
def test_bad_input_is_one_clear_line_and_no_file(tmp_path: Path) -> None:
    target = tmp_path / "arm.urdf"
    out = run("generate", "--length", "-0.5", "-o", str(target))
    assert out.returncode != 0
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "length = -0.5" in lines[0] and "Traceback" not in out.stderr
    assert not target.exists() and list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_verbose_shows_traceback(tmp_path: Path) -> None:
    out = run("--verbose", "generate", "--segments", "0", "-o", str(tmp_path / "a.urdf"))
    assert out.returncode != 0 and "Traceback" in out.stderr


def _one_line_error(out: subprocess.CompletedProcess) -> str:
    assert out.returncode != 0
    assert "Traceback" not in out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    return lines[0]


@pytest.mark.slow
def test_generate_from_toml_spec(tmp_path: Path) -> None:
    target = tmp_path / "arm.urdf"
    out = run("generate", str(REPO / "examples" / "paper_arm.toml"), "-o", str(target))
    assert out.returncode == 0, out.stderr
    link = fc.load(target).link
    assert link.segments == 50 and link.tip_mass == 0.2 and link.beam.EI == pytest.approx(4 / 3)


@pytest.mark.slow
def test_static_json_against_theory(tmp_path: Path) -> None:
    out = run("static", str(REPO / "examples" / "paper_arm.toml"), "--tip-force", "0", "0",
              "-2", "--no-gravity", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["euler_bernoulli_tip_deflection"] == pytest.approx(0.0625, rel=1e-12)
    # Against the shooting elastica of tests/reference_beam.py (not the CLI's own elastica
    # column): the N = 50 Hencky chain is 1.0e-4 short of it (measured), bound 2e-4.
    drop = rb.elastica_tip(2.0, 0.5, 200e9 * 0.08 * 0.001**3 / 12)[1]
    assert -data["tip_displacement"][2] == pytest.approx(drop, rel=2e-4)
    assert data["elastica_tip_deflection"] == pytest.approx(drop, rel=1e-9)
    assert data["iterations"] <= 30
    text = run("static", str(REPO / "examples" / "paper_arm.toml"), "--tip-force", "0", "0",
               "-2", "--no-gravity").stdout
    assert "62.5000 mm" in text and "elastica" in text


@pytest.mark.slow
def test_modes_json(tmp_path: Path) -> None:
    out = run("modes", str(REPO / "examples" / "paper_arm.toml"), "--count", "3", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    # Against the frequency equation with a tip mass (tests/reference_beam.py), not the CLI's
    # own beam-theory column. Measured at N = 50: 6.0e-5, 2.6e-4, 4.6e-4; bound 2.5·c_k/N²
    # with the cantilever's c_k of tests/analysis/test_modes.py (0.229, 0.794, 1.299).
    ref = rb.cantilever_frequencies(0.5, 200e9 * 0.08 * 0.001**3 / 12, 7850.0 * 0.08 * 0.001, 3,
                                    tip_mass=0.2) / (2 * np.pi)
    for f, f_ref, c in zip(data["frequencies_hz"], ref, (0.229, 0.794, 1.299), strict=True):
        assert f == pytest.approx(f_ref, rel=2.5 * c / 50**2)
    np.testing.assert_allclose(data["euler_bernoulli_hz"], ref, rtol=1e-9)
    assert 1e-5 < data["critical_time_step_s"] < 3e-5


@pytest.mark.slow
def test_simulate_writes_a_trajectory(tmp_path: Path) -> None:
    urdf = tmp_path / "arm.urdf"
    run("generate", "--segments", "10", "--tip-mass", "0.2", "-o", str(urdf))
    target = tmp_path / "run.npz"
    out = run("simulate", str(urdf), "--duration", "0.2", "--dt", "0.01", "--release", "0", "0",
              "-0.5", "-o", str(target))
    assert out.returncode == 0, out.stderr
    traj = fc.Trajectory.load(target)
    assert len(traj) == 21 and traj.times[-1] == pytest.approx(0.2)


@pytest.mark.slow
def test_view_exports_html(tmp_path: Path) -> None:
    target = tmp_path / "arm.html"
    out = run("view", str(REPO / "examples" / "paper_arm.toml"), "--equilibrium", "--ghost",
              "--html", str(target))
    assert out.returncode == 0, out.stderr
    assert target.read_text().count("data:application/octet-binary;base64,") > 10  # commands


@pytest.mark.slow
@pytest.mark.parametrize("args, needle", [
    (("static", "missing.urdf"), "not found"),
    (("static", "bad.toml"), "not valid TOML"),
    (("static", "nospring.urdf"), "no flexchain springs"),
    (("modes", "negative.toml"), "length = -0.5"),
    (("simulate", "negative.toml", "--duration", "1", "-o", "out.npz"), "length = -0.5"),
    (("generate", "negative.toml", "-o", "out.urdf"), "length = -0.5"),
    (("static", "extra.toml"), "[beam].colour"),
])
def test_bad_input(tmp_path: Path, args: tuple, needle: str) -> None:
    (tmp_path / "bad.toml").write_text("[beam\nlength = ")
    (tmp_path / "negative.toml").write_text(
        (REPO / "examples" / "paper_arm.toml").read_text().replace("length = 0.5", "length = -0.5"))
    (tmp_path / "extra.toml").write_text(
        (REPO / "examples" / "paper_arm.toml").read_text().replace("[link]", 'colour = "red"\n[link]'))
    text = fc.urdf_string(fc.FlexibleLink(fc.Beam.rectangular(0.5, 0.08, 0.001, 200e9, 7850.0),
                                          segments=3))
    (tmp_path / "nospring.urdf").write_text(text[:text.index("  <gazebo")] + "</robot>\n")
    before = set(tmp_path.iterdir())
    out = run(*args, cwd=tmp_path)
    assert needle in _one_line_error(out)
    assert set(tmp_path.iterdir()) == before           # nothing written, nothing left behind


def test_every_subcommand_has_help_with_units(capsys: pytest.CaptureFixture[str]) -> None:
    import argparse
    import re

    from flexchain.cli.main import build_parser

    unit = re.compile(r"(\bm\b|Pa|kg|\bN\b|N\*m|\bs\b|rad|Hz|dimensionless|ratio)")
    parser = build_parser()
    subparsers = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    assert set(subparsers.choices) == {"generate", "static", "modes", "simulate", "view", "attach",
                                       "splice", "paper", "export", "identify", "shape"}
    for name, sub in subparsers.choices.items():
        assert _help(capsys, name).startswith(f"usage: flexchain {name}")
        for action in sub._actions:
            if action.type is float:
                assert unit.search(action.help or ""), (name, action.dest, action.help)

