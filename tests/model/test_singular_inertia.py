"""A coordinate that moves no mass is refused clearly, never answered with NaN or a raw LinAlgError.

A gripper: an arm joint turning a hand (0.5 kg) that carries two prismatic fingers moving apart
along ±y, the second mimicking the first, with a steel strip mounted on the hand. With massless
fingers, the joint-space inertia (Gᵀ M_full G + armature) has the closed-form diagonal entry 0 on
the finger coordinate (2 m_f with fingers of mass m_f each: both move at |q̇|), whatever the pose:
forward dynamics, simulation, free modes and linear models must refuse naming it, while
kinematics, statics and the modes with the fingers locked need no inertia there and still work.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import flexchain as fc
from flexchain.robots.mount import attach

STRIP = fc.Beam.rectangular(0.3, 0.03, 0.002, youngs_modulus=200e9, density=7850.0)
_LIMIT = '<limit lower="0" upper="0.04" effort="20" velocity="0.2"/>'


def _finger(mass: float) -> str:
    if mass == 0.0:
        return ""
    return (f'<inertial><mass value="{mass}"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" '
            'iyz="0"/></inertial>')


def _gripper(finger_mass: float, mimic: bool = True) -> str:
    f = _finger(finger_mass)
    robot = f"""<robot name="g">
  <link name="base"><inertial><mass value="1"/>
    <inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="arm" type="revolute"><parent link="base"/><child link="hand"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="50" velocity="5"/></joint>
  <link name="hand"><inertial><mass value="0.5"/>
    <inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="f1" type="prismatic"><parent link="hand"/><child link="finger1"/>
    <axis xyz="0 1 0"/>{_LIMIT}</joint>
  <link name="finger1">{f}</link>
  <joint name="f2" type="prismatic"><parent link="hand"/><child link="finger2"/>
    <axis xyz="0 -1 0"/>{_LIMIT}{'<mimic joint="f1"/>' if mimic else ''}</joint>
  <link name="finger2">{f}</link>
</robot>"""
    return attach(robot, "hand", fc.FlexibleLink(STRIP, segments=3),
                  ((0.1, 0.0, 0.0), (0.0, 0.0, 0.0))).urdf


def _load(text: str, mimic: str) -> fc.FlexModel:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fc.model.mimic.MimicJointWarning)
        return fc.load(text, mimic=mimic)


@pytest.mark.parametrize("mimic,massless", [("follow", ("f1",)),
                                            ("independent", ("f1", "f2"))])
def test_massless_fingers_are_refused_naming_them(mimic: str, massless: tuple[str, ...]) -> None:
    fm = _load(_gripper(0.0), mimic)
    q = fm.neutral()
    q[fm.joint_names.index("arm")] = 0.4          # any pose: the diagonal is 0 at every one
    q[fm.joint_names.index("f1")] = 0.02
    v = np.zeros(fm.nv)
    calls = {
        "forward_dynamics": lambda: fm.forward_dynamics(q, v),
        "simulate": lambda: fm.simulate(0.02, dt=0.01, q0=q, progress=False),
        "explicit simulate": lambda: fm.simulate(0.02, dt=1e-4, q0=q, integrator="explicit",
                                                 progress=False),
        "free modes": lambda: fm.natural_frequencies(2, about=q, actuated="free"),
        "linearize": lambda: fm.linearize(q, inputs=("hub_torque",), actuated="free"),
        "critical_time_step": lambda: fm.critical_time_step(q),
    }
    for what, call in calls.items():
        with warnings.catch_warnings():
            warnings.simplefilter("error")           # no NaN warning on the way either
            with pytest.raises(fc.errors.SingularInertiaError) as info:
                call()
        assert info.value.coordinates == massless, what
        assert isinstance(info.value, ValueError)
        text = str(info.value)
        assert "no inertia on coordinate(s) " + ", ".join(map(repr, massless)) in text, what
        assert "<inertial>" in text and "\n" not in text
    # what needs no inertia on the fingers still works: kinematics, statics, locked modes
    assert np.isfinite(fm.tip_position(q)).all()
    eq = fm.static_equilibrium(q0=q)
    assert eq.q[fm.joint_names.index("f1")] == 0.02          # held by its motor
    assert np.isfinite(fm.natural_frequencies(2, about=q)).all()


def test_massive_fingers_are_not_refused() -> None:
    """The closed form: each finger of mass m_f moves at |q̇_f1| (f2 = f1 along −y), so the
    finger coordinate's inertia is 2 m_f; forward dynamics under a finger force F, the arm at
    rest and gravity off, gives q̈_f1 = F / (2 m_f) (the fingers slide along y, normal to the
    arm's rotation plane, so nothing couples at rest)."""
    m_f = 0.03
    fm = _load(_gripper(m_f), "follow")
    q, v = fm.neutral(), np.zeros(fm.nv)
    i = fm.joint_names.index("f1")
    assert fm.equations_of_motion(q, v).M[i, i] == pytest.approx(2 * m_f, rel=1e-12)
    tau = np.zeros(fm.nv)
    tau[i] = 0.6
    acc = fm.forward_dynamics(q, v, tau, gravity=False)
    assert acc[i] == pytest.approx(0.6 / (2 * m_f), rel=1e-12)
    assert np.isfinite(fm.simulate(0.002, dt=1e-3, progress=False).q).all()


def test_a_singular_inertia_with_a_positive_diagonal_names_the_coordinates_moving_together(
        ) -> None:
    """Two prismatic joints in series along the same axis x, the link between them massless,
    the end link of mass m: M = m [[1, 1], [1, 1]] (closed form), singular although its
    diagonal is m > 0; the error names both coordinates."""
    inertial = ('<inertial><mass value="0.7"/><inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" '
                'ixz="0" iyz="0"/></inertial>')
    lim = '<limit lower="-1" upper="1" effort="10" velocity="1"/>'
    robot = f"""<robot name="slides">
  <link name="base"/>
  <joint name="s1" type="prismatic"><parent link="base"/><child link="mid"/>
    <axis xyz="1 0 0"/>{lim}</joint>
  <link name="mid"/>
  <joint name="s2" type="prismatic"><parent link="mid"/><child link="end"/>
    <axis xyz="1 0 0"/>{lim}</joint>
  <link name="end">{inertial}</link>
</robot>"""
    fm = fc.load(attach(robot, "end", fc.FlexibleLink(STRIP, segments=2),
                        ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))).urdf)
    q, v = fm.neutral(), np.zeros(fm.nv)
    m = fm.equations_of_motion(q, v).M
    total = 0.7 + 7850.0 * 0.03 * 0.002 * 0.3                  # the end link and the strip, kg
    np.testing.assert_allclose(m[:2, :2], total * np.ones((2, 2)), rtol=1e-12)
    # what factorizes M refuses it (Pinocchio's ABA alone, in forward_dynamics, does not see it)
    for call in (lambda: fm.simulate(0.01, dt=1e-3, progress=False),
                 lambda: fm.natural_frequencies(2, actuated="free"),
                 lambda: fm.linearize(None, inputs=("hub_torque",), actuated="free")):
        with pytest.raises(fc.errors.SingularInertiaError,
                           match="coordinates 's1', 's2' move together") as info:
            call()
        assert info.value.coordinates == ()
    assert np.isfinite(fm.natural_frequencies(2)).all()        # the slides locked: regular
