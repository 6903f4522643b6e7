"""The gravity vector as the user gives it: a spec's field, a TOML spec's top-level key, the
``gravity=`` of load and build, and the command line's ``--gravity``; bad values are refused
naming the field, the value and the range.

The numbers checked are the base frame's gravity itself (m/s²) and the sign of the sag it gives
(a ceiling mount, g along +z, lifts the tip: the beam "falls" towards +z).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

import flexchain as fc
from flexchain.cli.main import main
from flexchain.errors import SpecError
from flexchain.io.spec import load_spec

REPO = Path(__file__).resolve().parents[2]
PAPER = (REPO / "examples" / "paper_arm.toml").read_text(encoding="utf-8")
CEILING = (0.0, 0.0, 9.80665)
ARM = REPO / "examples" / "two_link_arm.toml"


def _spec(tmp_path: Path, head: str, body: str = PAPER) -> Path:
    path = tmp_path / "arm.toml"
    path.write_text(head + "\n" + body.replace("segments = 50", "segments = 8"), encoding="utf-8")
    return path


def test_a_spec_files_gravity_reaches_the_model(tmp_path: Path) -> None:
    link = load_spec(_spec(tmp_path, "gravity = [0.0, 0.0, 9.80665]"))
    assert link.gravity == CEILING
    model = fc.build(link)
    assert np.array_equal(model.gravity, CEILING)
    assert model.static_equilibrium().tip_displacement[2] > 0.0        # the tip goes up
    # an explicit gravity= wins over the spec's; a spec without one has the standard gravity
    assert np.array_equal(fc.build(link, gravity=(0.0, -1.0, 0.0)).gravity, (0.0, -1.0, 0.0))
    assert load_spec(_spec(tmp_path, "")).gravity is None
    assert np.array_equal(fc.build(load_spec(_spec(tmp_path, ""))).gravity, (0, 0, -9.80665))


def test_an_arm_specs_gravity_is_the_arms(tmp_path: Path) -> None:
    path = tmp_path / "two.toml"
    path.write_text("gravity = [9.80665, 0, 0]\n" + ARM.read_text(encoding="utf-8"),
                    encoding="utf-8")
    arm = load_spec(path)
    assert isinstance(arm, fc.Arm) and arm.gravity == (9.80665, 0.0, 0.0)
    assert np.array_equal(fc.build(arm).gravity, (9.80665, 0.0, 0.0))
    assert arm.with_prefix("a_").gravity == arm.gravity
    part = next(p for p in arm.parts if isinstance(p, fc.FlexibleLink))
    with pytest.raises(SpecError, match=r"parts\[\d\]\.gravity = \(0.0, 0.0, 1.0\) is invalid: "
                                        r"expected None \(an arm's gravity is the Arm's"):
        fc.Arm(tuple(p if p is not part else fc.FlexibleLink(p.beam, gravity=(0, 0, 1))
                     for p in arm.parts))


@pytest.mark.parametrize("head, shown", [
    ("gravity = [0.0, 9.8]", r"\[0.0, 9.8\]"),
    ("gravity = [0.0, 0.0, nan]", r"\[0.0, 0.0, nan\]"),
    ("gravity = 'down'", "'down'"),
    ("gravity = [0.0, 0.0, true]", r"\[0.0, 0.0, True\]"),
])
def test_a_bad_spec_gravity_names_the_file_the_key_the_value_and_the_range(
        tmp_path: Path, head: str, shown: str) -> None:
    path = _spec(tmp_path, head)
    with pytest.raises(SpecError, match=rf"arm.toml: gravity \(top level\) = {shown} is invalid: "
                                        r"expected a finite 3-vector \(gx, gy, gz\) in the base "
                                        r"frame, m/s²"):
        load_spec(path)


def test_gravity_inside_a_table_is_an_unknown_key(tmp_path: Path) -> None:
    with pytest.raises(SpecError, match=r"\[link\]\.gravity"):
        load_spec(_spec(tmp_path, "", PAPER + "gravity = [0, 0, 1]\n"))


@pytest.mark.parametrize("bad", [(0.0, 1.0), (0.0, 0.0, float("inf")), "down", True, [[0, 0, 1]]])
def test_load_build_and_the_specs_refuse_a_bad_gravity(paper_beam: fc.Beam, bad) -> None:
    link = fc.FlexibleLink(paper_beam, segments=4)
    valid = r"is invalid: expected a finite 3-vector \(gx, gy, gz\) in the base frame, m/s²"
    for make in (lambda: fc.build(link, gravity=bad),
                 lambda: fc.load("not read: gravity is checked first", gravity=bad),
                 lambda: fc.FlexibleLink(paper_beam, gravity=bad),
                 lambda: fc.Arm((link,), gravity=bad)):
        with pytest.raises(SpecError, match=r"^gravity = .* " + valid):
            make()


def test_gravity_is_a_copy_and_zero_gravity_is_allowed(paper_beam: fc.Beam) -> None:
    model = fc.build(fc.FlexibleLink(paper_beam, segments=4), gravity=[0, 0, 0])
    model.gravity[2] = -1.0                                # a copy: the model keeps its own
    assert np.array_equal(model.gravity, np.zeros(3))
    assert np.array_equal(model.static_equilibrium().tip_displacement, np.zeros(3))


# -- the command line ------------------------------------------------------------------------------
def _json(capsys, *args: object) -> dict:
    assert main([str(a) for a in args]) == 0
    return json.loads(capsys.readouterr().out)


def test_cli_gravity_option_and_the_specs(capsys, tmp_path: Path) -> None:
    plain = _spec(tmp_path, "")
    down = _json(capsys, "static", plain, "--json")
    up = _json(capsys, "static", plain, "--json", "--gravity", *CEILING)
    # the ceiling mount mirrors the sag (the chain's statics are symmetric in z)
    assert up["tip_position"][2] == pytest.approx(-down["tip_position"][2], rel=1e-9)
    assert up["tip_position"][2] > 0.05
    assert "euler_bernoulli_tip_deflection" in up          # g along z: beam theory applies
    side = _json(capsys, "static", plain, "--json", "--gravity", "0", "-9.80665", "0")
    assert side["tip_displacement"] == [0.0, 0.0, 0.0]     # planar: rigid across its plane
    assert "euler_bernoulli_tip_deflection" not in side    # not a vertical load
    ceiling = _spec(tmp_path, "gravity = [0.0, 0.0, 9.80665]")
    assert _json(capsys, "static", ceiling, "--json")["tip_position"] == up["tip_position"]
    hanging = _json(capsys, "modes", plain, "--json", "--about-gravity", "--gravity",
                    "9.80665", "0", "0")
    free = _json(capsys, "modes", plain, "--json", "--gravity", "0", "0", "0")
    assert hanging["frequencies_hz"][0] > 1.05 * free["frequencies_hz"][0]   # tension: +10 %


def test_cli_export_writes_the_gravity(capsys, tmp_path: Path) -> None:
    spec = _spec(tmp_path, "gravity = [0.0, 0.0, 9.80665]")
    for extra, expected in (((), CEILING), (("--gravity", "0", "0", "-1.62"), (0, 0, -1.62)),
                            (("--no-gravity",), (0, 0, 0))):
        out = tmp_path / "arm.xml"
        assert main(["export", str(spec), "--format", "mjcf", "-o", str(out), *extra]) == 0
        option = etree.parse(str(out)).find("option")
        assert np.array_equal(np.array(option.get("gravity").split(), dtype=float), expected)
    capsys.readouterr()


def test_cli_refuses_a_bad_gravity(capsys, tmp_path: Path) -> None:
    plain = _spec(tmp_path, "")
    assert main(["static", str(plain), "--gravity", "nan", "0", "0"]) == 1
    assert "gravity = (nan, 0.0, 0.0) is invalid: expected a finite 3-vector" in (
        capsys.readouterr().err)
    assert main(["static", str(plain), "--gravity", "0", "0", "1", "--no-gravity"]) == 1
    assert "--gravity and --no-gravity exclude each other" in capsys.readouterr().err


def test_cli_says_where_the_gravity_is_not_written(capsys, tmp_path: Path) -> None:
    spec = _spec(tmp_path, "gravity = [0.0, 0.0, 9.80665]")
    assert main(["generate", str(spec), "-o", str(tmp_path / "a.urdf")]) == 0
    out = capsys.readouterr()
    assert "the spec's gravity (0.0, 0.0, 9.80665) m/s^2 is not in the URDF" in out.err
    assert "m/s^2" not in out.out                          # the summary line is unchanged
    assert main(["export", str(spec), "--format", "sdf", "-o", str(tmp_path / "a.sdf")]) == 0
    assert "not exported: gravity (a URDF or SDFormat model holds none)" in (
        capsys.readouterr().out)
    plain = _spec(tmp_path, "")
    assert main(["export", str(plain), "--format", "sdf", "-o", str(tmp_path / "b.sdf")]) == 0
    assert "gravity (a URDF" not in capsys.readouterr().out   # the default: nothing left out
