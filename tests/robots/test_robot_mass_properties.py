"""Mass properties of a spliced link against hand-computed inertias (parallel-axis theorem).

The robot: ``base`` -j1 (revolute about y)-> ``arm`` -j2 (fixed, 0.4 m along x)-> ``hand``. The
arm (2 kg, centre of mass 0.15 m along x, I_yy = 4e-3 kg·m² about it) is replaced by a steel rod
of length L = 0.4 m and diameter d = 0.02 m. At q = 0 the mass matrix entry of j1 is the moment
of inertia of everything it carries about j1's axis (y through the origin):

* a rod of mass M spread uniformly along [0, L]: cut into pieces of length l_i (each a solid
  cylinder, I_yy = m_i (d²/16 + l_i²/12) about its centre x_i), Σ m_i (d²/16 + l_i²/12 + x_i²)
  = M (d²/16 + L²/3) exactly, whatever the cut;
* a point mass m at the tip: m L²; the rigid arm kept as it was: I_yy + m c².

The rod's mass is the beam's, ρ π d²/4 L, with ``mass="beam"``, the arm's 2 kg with
``mass="keep"``. Everything is exact: round-off only (rel 1e-12).
"""

from __future__ import annotations

import math

import pinocchio as pin
import pytest

import flexchain as fc
from flexchain.robots.mount import splice

ARM_MASS, ARM_COM, ARM_IYY = 2.0, 0.15, 4e-3
HAND_MASS = 0.5
ROBOT = f"""<robot name="one">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="arm"/>
    <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <link name="arm"><inertial><origin xyz="{ARM_COM} 0 0"/><mass value="{ARM_MASS}"/>
    <inertia ixx="1e-3" iyy="{ARM_IYY}" izz="{ARM_IYY}" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j2" type="revolute"><parent link="arm"/><child link="hand"/>
    <origin xyz="0.4 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <link name="hand"><inertial><mass value="{HAND_MASS}"/>
    <inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial></link>
</robot>"""
L, D = 0.4, 0.02
ROD = fc.Beam.circular(L, D, youngs_modulus=200e9, density=7850.0)
#: what hangs beyond the arm, about j1: the hand (point-like, 1e-4 kg·m² about its centre)
HAND_ABOUT_J1 = HAND_MASS * L**2 + 1e-4


def _m11(mass: str, distribution: str = "uniform", tip_mass: float = 0.0,
         layout: str = "hencky", segments: int = 7) -> float:
    link = fc.FlexibleLink(ROD, segments=segments, tip_mass=tip_mass, layout=layout)
    fm = splice(ROBOT, "arm", link, mass=mass, distribution=distribution).load(  # type: ignore[arg-type]
        tip_frame="flex_tip")
    q = fm.neutral()
    m = pin.crba(fm.model, fm.data, q)
    v = fm.model.joints[fm.model.getJointId("j1")].idx_v
    return float(m[v, v])


def _rod(mass: float) -> float:
    return mass * (D**2 / 16 + L**2 / 3)


@pytest.mark.parametrize("layout", ["hencky", "uniform"])
def test_splice_keeping_the_mass_keeps_the_radius_of_gyration(layout: str) -> None:
    got = _m11("keep", "uniform", layout=layout)
    assert got == pytest.approx(_rod(ARM_MASS) + HAND_ABOUT_J1, rel=1e-12)


def test_splice_with_the_beams_mass_has_the_rods_inertia() -> None:
    beam_mass = 7850.0 * math.pi * D**2 / 4 * L
    assert _m11("beam") == pytest.approx(_rod(beam_mass) + HAND_ABOUT_J1, rel=1e-12)


def test_splice_keeping_the_mass_at_the_clamp_keeps_the_rigid_links_inertia() -> None:
    got = _m11("keep", "clamp", tip_mass=0.1)
    expected = ARM_IYY + ARM_MASS * ARM_COM**2 + 0.1 * L**2 + HAND_ABOUT_J1
    assert got == pytest.approx(expected, rel=1e-12)


def test_splice_keeping_the_mass_at_the_tip_lumps_it_there() -> None:
    got = _m11("keep", "tip", tip_mass=0.1)
    assert got == pytest.approx((ARM_MASS + 0.1) * L**2 + HAND_ABOUT_J1, rel=1e-12)


def test_splice_with_a_payload_adds_it_at_the_tip() -> None:
    assert _m11("keep", "uniform", tip_mass=0.3) == pytest.approx(
        _rod(ARM_MASS) + 0.3 * L**2 + HAND_ABOUT_J1, rel=1e-12)


def test_the_mass_accounting_of_a_kept_mass() -> None:
    link = fc.FlexibleLink(ROD, segments=5, tip_mass=0.3)
    for distribution, beam, payload in (("uniform", ARM_MASS, 0.3), ("tip", 0.0, 0.3),
                                        ("clamp", 0.0, 0.3)):
        res = splice(ROBOT, "arm", link, mass="keep", distribution=distribution)  # type: ignore[arg-type]
        assert res.beam_mass == pytest.approx(beam, rel=1e-12, abs=1e-15)
        assert res.payload_mass == pytest.approx(payload, rel=1e-12)
        assert res.mass_after == pytest.approx(ARM_MASS + HAND_MASS + 0.3, rel=1e-12)
        assert res.mass_before == pytest.approx(ARM_MASS + HAND_MASS, rel=1e-12)
        fm = res.load(tip_frame="flex_tip")
        assert math.fsum(i.mass for i in fm.model.inertias) == pytest.approx(res.mass_after,
                                                                              rel=1e-12)
