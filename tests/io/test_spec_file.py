"""TOML specs: every table and key a spec may hold reaches the link or the arm, and whatever
else is refused naming the table or key, the value and what is valid (SI units)."""

from __future__ import annotations

from pathlib import Path

import pytest

import flexchain as fc
from flexchain.io.spec import arm_from_dict, link_from_dict, load_spec

BEAM = {"section": "rectangular", "length": 0.5, "width": 0.03, "thickness": 0.002,
        "youngs_modulus": 200e9, "density": 7850.0}


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "spec.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_a_hub_table_gives_the_link_its_hub(tmp_path: Path) -> None:
    path = _write(tmp_path, """
[beam]
length = 0.5
width = 0.03
thickness = 0.002
youngs_modulus = 200e9
density = 7850.0

[link]
segments = 6
plane = "lateral"
joint_damping = [0.001, 0.002, 0.003, 0.004, 0.005, 0.006]

[hub]
inertia = 5e-3
axis = "z"
damping = 0.01
""")
    link = load_spec(path)
    assert isinstance(link, fc.FlexibleLink)
    assert (link.hub.inertia, link.hub.axis, link.hub.damping) == (5e-3, "z", 0.01)
    assert link.joint_damping == (0.001, 0.002, 0.003, 0.004, 0.005, 0.006)
    joints = [j for j in fc.chain.discretize(link).joints if j.role == "elastic"]
    assert [j.damping for j in joints] == [0.001, 0.002, 0.003, 0.004, 0.005, 0.006]


def test_a_hub_table_without_an_inertia_is_refused() -> None:
    with pytest.raises(fc.errors.SpecError) as info:
        link_from_dict({"beam": dict(BEAM), "hub": {"axis": "z"}})
    assert (info.value.field, info.value.value, info.value.valid) == (
        "[hub].inertia", None, "present in a [hub] table, kg·m²")


def test_a_beam_that_is_not_a_table_is_refused() -> None:
    with pytest.raises(fc.errors.SpecError) as info:
        link_from_dict({"beam": 0.5})
    assert (info.value.field, info.value.value, info.value.valid) == (
        "[beam]", 0.5, "a TOML table [beam]")


def test_a_stepped_beam_takes_its_materials_only_inside_the_pieces() -> None:
    with pytest.raises(fc.errors.SpecError) as info:
        link_from_dict({"beam": {"piece": [dict(BEAM)], "density": 2700.0}})
    assert (info.value.field, info.value.value, info.value.valid) == (
        "[beam].density", 2700.0, "inside a [[beam.piece]] table")


def test_a_taper_needs_a_table_of_tip_dimensions() -> None:
    beam = fc.Beam.rectangular(0.5, 0.03, 0.002, youngs_modulus=200e9, density=7850.0)
    tapered = link_from_dict({"beam": {**BEAM, "tip": {"width": 0.01, "thickness": 0.001}}})
    assert tapered.beam.tip == fc.Rectangular(0.01, 0.001)
    assert tapered.beam.root == beam.section
    with pytest.raises(fc.errors.SpecError) as info:
        link_from_dict({"beam": {**BEAM, "tip": 0.01}})
    assert (info.value.field, info.value.value, info.value.valid) == (
        "[beam.tip]", 0.01, "a TOML table of tip section dimensions")


def test_parts_alone_make_an_arm(tmp_path: Path) -> None:
    path = _write(tmp_path, """
[[part]]
type = "joint"
name = "shoulder"
axis = "y"

[[part]]
type = "rigid"
name = "upper"
length = 0.3
mass = 1.2
""")
    arm = load_spec(path)
    assert isinstance(arm, fc.Arm)
    assert [type(p).__name__ for p in arm.parts] == ["DrivenJoint", "RigidLink"]
    assert arm.parts[1].length == 0.3 and arm.parts[1].mass == 1.2


def test_an_arm_spec_holds_only_arm_and_parts() -> None:
    parts = [{"type": "joint", "name": "shoulder", "axis": "y"},
             {"type": "rigid", "name": "upper", "length": 0.3, "mass": 1.2}]
    with pytest.raises(fc.errors.SpecError) as info:
        arm_from_dict({"part": parts, "beam": dict(BEAM)})
    assert (info.value.field, info.value.valid) == ("[beam]",
                                                    "only [arm] and [[part]] in an arm spec")


def test_a_rigid_part_with_an_unknown_key_is_refused_naming_it() -> None:
    parts = [{"type": "joint", "name": "shoulder", "axis": "y"},
             {"type": "rigid", "name": "upper", "length": 0.3, "mass": 1.2, "colour": "red"}]
    with pytest.raises(fc.errors.SpecError) as info:
        arm_from_dict({"part": parts})
    assert (info.value.field, info.value.value) == ("[[part]] 1.colour", "red")
    assert info.value.valid == "one of the keys name, length, mass, radius, com, inertia"


def test_a_folder_given_as_a_spec_is_refused_naming_it(tmp_path: Path) -> None:
    with pytest.raises(fc.errors.FileFormatError, match=f"spec file {str(tmp_path)!r} is a "
                       "directory, not a TOML file"):
        load_spec(tmp_path)
