"""An arm's parts refuse bad input with the field, the value given and what is valid, and keep
what they are given as plain floats (SI units)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import flexchain as fc

ROD = fc.Beam.circular(0.3, 0.01, youngs_modulus=70e9, density=2700.0)


@pytest.mark.parametrize("axis", ["w", [0.0, 0.0, 0.0], [1.0, 2.0], [np.nan, 0.0, 1.0],
                                  object()], ids=["letter", "zero", "short", "nan", "object"])
def test_a_bad_joint_axis_names_the_joint_the_value_and_the_choices(axis: Any) -> None:
    with pytest.raises(fc.errors.SpecError) as info:
        fc.DrivenJoint("elbow", axis)
    assert info.value.field == "axis of joint 'elbow'"
    assert info.value.value is axis
    assert info.value.valid.startswith("'x', 'y', 'z' or a non-zero") and "3-vector" in \
        info.value.valid


def test_joint_limits_are_kept_as_floats_in_radians() -> None:
    joint = fc.DrivenJoint("elbow", "y", lower=-1, upper=np.float32(2.0))
    assert (joint.lower, joint.upper) == (-1.0, 2.0)
    assert type(joint.lower) is float and type(joint.upper) is float


def test_parts_that_are_not_a_sequence_are_refused_naming_them() -> None:
    with pytest.raises(fc.errors.SpecError) as info:
        fc.Arm(5)                                                   # type: ignore[arg-type]
    assert (info.value.field, info.value.value) == ("parts", 5)
    assert "DrivenJoint" in info.value.valid


def test_two_parts_with_one_name_are_refused_naming_the_name() -> None:
    parts = (fc.DrivenJoint("elbow", "y"), fc.FlexibleLink(ROD, segments=2, name_prefix="a_"),
             fc.DrivenJoint("elbow", "y"), fc.FlexibleLink(ROD, segments=2, name_prefix="b_"))
    with pytest.raises(fc.errors.SpecError) as info:
        fc.Arm(parts)
    assert (info.value.field, info.value.value) == ("parts", "elbow")
    assert info.value.valid.startswith("distinct names")


@pytest.mark.parametrize("prefix, valid", [("left_", True), ("", True), ("1st", False),
                                           ("a b", False)])
def test_an_arms_name_prefix_is_a_name_or_empty(prefix: str, valid: bool) -> None:
    parts = (fc.DrivenJoint("shoulder", "y"), fc.FlexibleLink(ROD, segments=2))
    if valid:
        arm = fc.Arm(parts, name_prefix=prefix)
        names = {b.name for b in fc.chain.discretize(arm).bodies}
        assert f"{prefix}base" in names and f"{prefix}tool" in names
    else:
        with pytest.raises(fc.errors.SpecError) as info:
            fc.Arm(parts, name_prefix=prefix)
        assert (info.value.field, info.value.value) == ("name_prefix", prefix)
