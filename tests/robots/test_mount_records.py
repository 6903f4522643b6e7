"""What attach and splice report and record about what they did, and what they refuse.

On example-robot-data's UR5: a spliced forearm (the link between the elbow and wrist 1) and a
probe attached to the tool flange, each a short tube (SI units).
"""

from __future__ import annotations

import warnings
from typing import Any

import pytest
from lxml import etree

import flexchain as fc
from flexchain.robots.data import robot_data_path
from flexchain.robots.mount import attach, splice

TUBE = fc.Beam.tube(0.4, 0.06, 0.054, youngs_modulus=70e9, density=2700.0)


@pytest.fixture(scope="module")
def ur5() -> Any:
    try:
        return robot_data_path("ur5")
    except fc.errors.RobotDataNotFoundError:
        pytest.skip("example-robot-data is not installed (pip install example-robot-data)")


def _splice(ur5: Any, **options: Any) -> Any:
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="splice: the flexible link's length")
        return splice(ur5, "forearm_link", fc.FlexibleLink(TUBE, segments=4), **options)


def _record(result: Any) -> dict[str, str]:
    root = etree.fromstring(result.urdf.encode())
    records = [el for el in root if el.tag == "flexchain" and el.get("operation")]
    assert len(records) == 1
    return dict(records[0].attrib)


@pytest.mark.parametrize("distribution", ["uniform", "clamp", "tip"])
def test_a_splice_keeping_the_mass_reports_and_records_where_it_went(
        ur5: Any, distribution: str) -> None:
    res = _splice(ur5, mass="keep", distribution=distribution)
    assert (res.operation, res.mass_mode, res.distribution) == ("splice", "keep", distribution)
    record = _record(res)
    assert (record["operation"], record["link"], record["mass"], record["distribution"]) == (
        "splice", "forearm_link", "keep", distribution)
    assert record["through"] == "wrist_1_joint"
    assert f"the link's mass kept ({distribution})" in res.describe()


def test_a_splice_with_the_beams_own_mass_has_no_distribution(ur5: Any) -> None:
    res = _splice(ur5, mass="beam")
    assert (res.mass_mode, res.distribution) == ("beam", None)
    record = _record(res)
    assert record["mass"] == "beam" and "distribution" not in record


def test_an_attach_reports_and_records_itself(ur5: Any) -> None:
    res = attach(ur5, "tool0", fc.FlexibleLink(TUBE, segments=4))
    assert res.operation == "attach"
    assert _record(res)["operation"] == "attach"
    assert res.describe().startswith("attached 4 elastic joints below 'tool0'")


@pytest.mark.parametrize("axis", [[1.0, 0.0], [0.0, 0.0, 0.0], [float("nan"), 0.0, 1.0]],
                         ids=["two numbers", "zero", "nan"])
def test_a_bad_bending_axis_is_refused_naming_it(ur5: Any, axis: list[float]) -> None:
    with pytest.raises(fc.errors.SpecError) as info:
        _splice(ur5, bending_axis=axis)
    assert (info.value.field, info.value.value) == ("bending_axis", axis)
    assert info.value.valid == "3 finite numbers, not all zero"


def test_an_unknown_end_joint_is_refused_with_the_links_child_joints(ur5: Any) -> None:
    with pytest.raises(fc.errors.SpecError) as info:
        _splice(ur5, through="elbow_joint")
    assert (info.value.field, info.value.value) == ("through", "elbow_joint")
    assert info.value.valid == "a child joint of 'forearm_link': ['wrist_1_joint']"
