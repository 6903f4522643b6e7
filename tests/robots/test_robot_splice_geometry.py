"""Where a mounted link sits and how it bends, against hand-computed geometry.

* ``attach`` with a rotated pose: the link's axis in the parent's frame is R x̂;
* ``splice`` of a link spanning a direction d, moved by a joint about a: the beam's y axis (its
  bending axis) is a made perpendicular to d, a − d (a·d), normalized; URDF's default joint
  axis is x;
* a child joint exactly at a node (x_i = (i + ½) L/N for the Hencky layout) hangs on the
  downstream piece, so it turns with that node's joint.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import flexchain as fc
from flexchain.robots.mount import attach, splice

ROD = fc.Beam.circular(0.4, 0.02, youngs_modulus=200e9, density=7850.0)
_LIMIT = '<limit lower="-3" upper="3" effort="10" velocity="1"/>'
_INERTIAL = ('<inertial><mass value="0.5"/><inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" '
             'ixz="0" iyz="0"/></inertial>')


def _robot(span: str, axis: str, child_at: float | None = None) -> str:
    """base -j1 (axis ``axis``, or URDF's default)-> arm -j2 (at ``span``)-> hand, and a side
    joint ``side`` ``child_at`` m along x when given."""
    axis_el = f'<axis xyz="{axis}"/>' if axis else ""
    side = "" if child_at is None else (
        f'<joint name="side" type="revolute"><parent link="arm"/><child link="side_arm"/>'
        f'<origin xyz="{child_at!r} 0 0"/><axis xyz="1 0 0"/>{_LIMIT}</joint>'
        f'<link name="side_arm">{_INERTIAL}</link>')
    return (f'<robot name="r"><link name="base"/>'
            f'<joint name="j1" type="revolute"><parent link="base"/><child link="arm"/>'
            f'{axis_el}{_LIMIT}</joint><link name="arm">{_INERTIAL}</link>'
            f'<joint name="j2" type="revolute"><parent link="arm"/><child link="hand"/>'
            f'<origin xyz="{span}"/><axis xyz="0 1 0"/>{_LIMIT}</joint>'
            f'<link name="hand">{_INERTIAL}</link>{side}</robot>')


def test_attach_reports_the_links_axis_in_the_parents_frame() -> None:
    res = attach(_robot("0.4 0 0", "0 1 0"), "hand", fc.FlexibleLink(ROD, segments=3),
                 ((0.0, 0.0, 0.05), (0.0, -math.pi / 2, 0.0)))
    # R_y(−π/2) x̂ = (0, 0, 1)
    np.testing.assert_allclose(res.direction, (0.0, 0.0, 1.0), atol=1e-15)
    assert res.length == pytest.approx(ROD.length, rel=1e-15)


@pytest.mark.parametrize("axis, a", [("0 1 0", (0.0, 1.0, 0.0)), ("", (1.0, 0.0, 0.0)),
                                     ("1 0 0", (1.0, 0.0, 0.0))])
def test_a_spliced_link_bends_in_the_plane_its_joint_moves_it_in(
        axis: str, a: tuple[float, float, float]) -> None:
    d = np.array([0.3, 0.0, 0.3]) / math.sqrt(0.18)
    rod = fc.Beam.circular(0.3 * math.sqrt(2), 0.02, youngs_modulus=200e9, density=7850.0)
    res = splice(_robot("0.3 0 0.3", axis), "arm", fc.FlexibleLink(rod, segments=4))
    np.testing.assert_allclose(res.direction, d, atol=1e-15)
    fm = res.load(tip_frame="flex_tip")
    frames = fm.forward_kinematics(fm.neutral())
    rel = frames["arm"].inverse() * frames["flex_clamp"]
    y = np.asarray(a) - d * float(np.asarray(a) @ d)
    np.testing.assert_allclose(rel.rotation[:, 0], d, atol=1e-12)
    np.testing.assert_allclose(rel.rotation[:, 1], y / np.linalg.norm(y), atol=1e-12)


def test_a_child_at_a_node_turns_with_that_nodes_joint() -> None:
    link = fc.FlexibleLink(fc.Beam.circular(0.4, 0.02, 200e9, 7850.0), segments=4)
    node = 1.5 * 0.4 / 4                      # x_2 = 0.15 m: flex_j2, between seg1 and seg2
    res = splice(_robot("0.4 0 0", "0 1 0", child_at=node), "arm", link, through="j2")
    assert dict(zip(res.reparented_joints, res.new_parents))["side"] == "flex_seg2"
    fm = res.load(tip_frame="flex_tip")
    q = fm.neutral()
    q[fm.model.joints[fm.model.getJointId("flex_j2")].idx_v] = 0.1
    before, after = fm.forward_kinematics(fm.neutral()), fm.forward_kinematics(q)
    # turning the node's joint by 0.1 rad about y turns the child with it, about its own point
    np.testing.assert_allclose(after["side_arm"].translation, before["side_arm"].translation,
                               atol=1e-15)
    turn = before["side_arm"].rotation.T @ after["side_arm"].rotation
    assert math.acos(min(1.0, (np.trace(turn) - 1) / 2)) == pytest.approx(0.1, rel=1e-12)
