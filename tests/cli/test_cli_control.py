"""The identify and shape commands, in process."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import flexchain as fc
from flexchain.cli.main import main
from flexchain.identify.frequencies import model_frequencies

SPEC = """
[beam]
section = "rectangular"
length = 0.5
width = 0.08
thickness = 0.001
youngs_modulus = 200e9
density = 7850.0

[link]
segments = 20
tip_mass = 0.2
damping_ratio = 0.01
"""

HUB_SPEC = SPEC.replace("width = 0.08\nthickness = 0.001", "width = 0.001\nthickness = 0.08") \
    .replace("tip_mass = 0.2\n", "plane = \"lateral\"\n") + "\n[hub]\ninertia = 5e-3\naxis = \"z\"\n"


def test_identify_fits_a_csv_decay(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A decay made of the true link's first two frequencies (closed-form damped cosines)."""
    (tmp_path / "link.toml").write_text(SPEC)
    nominal = fc.io.spec.load_spec(tmp_path / "link.toml")
    true = fc.FlexibleLink(fc.Beam.rectangular(0.5, 0.08, 0.001, 205e9, 7850.0), segments=20,
                           tip_mass=0.25)
    f = model_frequencies(true, 2)
    t = np.arange(2500) * 2e-3
    y = sum(a * np.exp(-z * 2 * np.pi * fi * t) * np.cos(2 * np.pi * fi * np.sqrt(1 - z * z) * t)
            for a, z, fi in zip((1.0, 0.5), (0.01, 0.05), f, strict=True))
    y = y + 1e-3 * np.random.default_rng(0).standard_normal(t.size)
    rows = "\n".join(f"{a:.6f},{b:.8g}" for a, b in zip(t, y, strict=True))
    (tmp_path / "data.csv").write_text("time,accel\n" + rows + "\n")
    assert isinstance(nominal, fc.FlexibleLink)
    code = main(["identify", str(tmp_path / "data.csv"), "--spec", str(tmp_path / "link.toml"),
                 "--json", "--plot", str(tmp_path / "fit.png")])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["parameters"]["youngs_modulus"]["value"] == pytest.approx(205e9, rel=1e-3)
    assert out["parameters"]["tip_mass"]["value"] == pytest.approx(0.25, rel=1e-3)
    assert out["damping_ratios"] == pytest.approx([0.01, 0.05], rel=0.05)
    assert (tmp_path / "fit.png").stat().st_size > 1000


def test_shape_prints_a_profile_that_sums_to_the_move(tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "hub.toml").write_text(HUB_SPEC)
    code = main(["shape", "--move", "90deg", "--time", "1s", "--spec", str(tmp_path / "hub.toml"),
                 "--json", "-o", str(tmp_path / "torque.csv")])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert sum(out["amplitudes"]) == pytest.approx(1.0)
    assert out["times"][-1] == pytest.approx(1.0 / out["frequency"], rel=0.01)   # ZVD: a period
    t = np.append(out["profile"]["times"], 1.0)
    u = np.array(out["profile"]["torques"])
    # rigid body from rest: θ(T) = Σ uₖ ∫(T − s) ds over each piece / J
    ang = sum(uk * ((1.0 - a) ** 2 - (1.0 - b) ** 2) / 2 for uk, a, b in zip(u, t[:-1], t[1:]))
    assert ang / out["inertia"] == pytest.approx(math.pi / 2, rel=1e-6)
    assert (tmp_path / "torque.csv").read_text().startswith("time_s,torque_Nm")


def test_shape_refuses_a_bad_angle(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["shape", "--move", "90 parsecs", "--time", "1s", "--frequency", "3",
              "--inertia", "0.1"])
    assert "not an angle" in capsys.readouterr().err
