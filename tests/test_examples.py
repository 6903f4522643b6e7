"""The example scripts run as a user would run them, each in its own process."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.slow


def test_paper_example_runs(tmp_path: Path) -> None:
    out = subprocess.run([sys.executable, str(REPO / "examples" / "paper_arm.py"), "--output",
                          str(tmp_path / "p.urdf")], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "62.500 mm" in out.stdout and (tmp_path / "p.urdf").is_file()


def test_examples_run(tmp_path: Path) -> None:
    for script in sorted((REPO / "examples").glob("*.py")):
        args = [sys.executable, str(script)]
        if script.name == "paper_arm.py":
            args += ["--output", str(tmp_path / "p.urdf")]
        out = subprocess.run(args, capture_output=True, text=True, timeout=600, cwd=tmp_path)
        assert out.returncode == 0, (script.name, out.stderr)
        assert out.stdout.strip(), script.name
