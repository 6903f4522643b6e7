"""A robot mounted on a wall or a ceiling: its base-frame gravity is the world's turned into the
base, so a mount written into the URDF (a fixed joint from the world with a rotation, which
Pinocchio's kinematics carry) and the plain robot loaded with ``gravity=Rᵀ·(0, 0, −g)`` are the
same model. Checked on the flexible link attached to it: equilibrium (joint angles, rad; tip
position, m) and natural frequencies (Hz) to round-off.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import flexchain as fc

_INERTIAL = ('<inertial><origin xyz="0.15 0 0"/><mass value="1.0"/><inertia ixx="0.001" '
             'ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.003"/></inertial>')
_LIMIT = '<limit lower="-2" upper="2" effort="10" velocity="3"/>'
MOUNT = np.array([0.1, 0.2, 0.3])


def _robot(rpy: tuple[float, float, float] | None) -> str:
    """A driven shoulder (about z) holding a rigid 1 kg arm; with ``rpy``, its base is fixed to a
    'wall' link at MOUNT, turned by the URDF's roll-pitch-yaw (rad)."""
    mount = "" if rpy is None else (
        '<link name="wall"/><joint name="mount" type="fixed"><parent link="wall"/>'
        f'<child link="base"/><origin xyz="{MOUNT[0]} {MOUNT[1]} {MOUNT[2]}" '
        f'rpy="{rpy[0]} {rpy[1]} {rpy[2]}"/></joint>')
    return (f'<robot name="r">{mount}<link name="base"/><joint name="shoulder" type="revolute">'
            f'<parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>{_LIMIT}</joint>'
            f'<link name="arm">{_INERTIAL}</link></robot>')


@pytest.mark.parametrize("rpy", [(0.4, -1.1, 0.7),          # a wall, at a slant
                                 (np.pi, 0.0, 0.0),          # a ceiling: upside down
                                 (-np.pi / 2, 0.0, 0.0)])    # a wall: base z out of it
def test_a_mount_in_the_urdf_is_gravity_turned_into_the_base(paper_beam: fc.Beam,
                                                             rpy: tuple[float, float, float]
                                                             ) -> None:
    link = fc.FlexibleLink(paper_beam, segments=10, tip_mass=0.2)
    origin = ((0.3, 0.0, 0.0), (0.0, 0.0, 0.0))
    rotation = Rotation.from_euler("xyz", rpy).as_matrix()     # URDF rpy: fixed axes x, y, z
    walled = fc.attach(_robot(rpy), "arm", link, origin=origin).load()
    plain = fc.attach(_robot(None), "arm", link, origin=origin).load(
        gravity=rotation.T @ np.array([0.0, 0.0, -9.80665]))
    assert walled.joint_names == plain.joint_names
    a, b = walled.static_equilibrium(), plain.static_equilibrium()
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(rotation.T @ (a.tip_position - MOUNT), b.tip_position,
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(walled.modes(3, about=a).frequencies,
                               plain.modes(3, about=b).frequencies, rtol=1e-9)
