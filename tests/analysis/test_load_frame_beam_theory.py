"""The static summary's beam-theory line against closed-form Euler-Bernoulli cantilevers.

A flexible link of length L carrying a rigid extension of length a (an arm: the flexible link,
then a massless rigid link bolted to its end, the tool at L + a) under a tip force F: the link's
end carries F and the moment of F about it, F·a, so

    w(L) = F L³/(3EI) + F a L²/(2EI),    θ(L) = F L²/(2EI) + F a L/EI,

and the tool moves by w(L) + a θ(L) (small rotations). The Hencky chain (joints at the cell
midpoints, k = EI/l) differs from this by the midpoint rule's error on ∫ u² du only:
w_N(L) = w(L) − F L³/(12 N² EI), exactly in linear theory (the term linear in u is integrated
exactly); the loads here are small enough that the geometric nonlinearity, O((w/L)²) < 1e-8
relative, is below the 1e-6 tolerance.
"""

from __future__ import annotations

import numpy as np
import pytest

import flexchain as fc
from flexchain.analysis.load_frame import static_summary

ROD = fc.Beam.circular(0.5, 0.01, youngs_modulus=70e9, density=2700.0)
EXTENSION = 0.2


def _arm(segments: int, extension_mass: float = 0.0) -> fc.FlexModel:
    return fc.build(fc.Arm((fc.FlexibleLink(ROD, segments=segments, name_prefix="f_"),
                            fc.RigidLink("ext", EXTENSION, extension_mass))))


@pytest.mark.parametrize("force", [-0.01, 0.01])
def test_a_load_beyond_the_link_end_adds_its_moment_to_the_beam_theory(force: float) -> None:
    fm = _arm(20)
    eq = fm.static_equilibrium(tip_force=(0.0, 0.0, force), gravity=False)
    s = static_summary(fm, eq)
    L, a, ei = ROD.length, EXTENSION, ROD.EI
    w = force * L**3 / (3 * ei) + force * a * L**2 / (2 * ei)
    assert s["euler_bernoulli_local"][2] == pytest.approx(w, rel=1e-12)
    assert s["euler_bernoulli_local"][:2] == [0.0, 0.0]        # planar "vertical": z only
    assert s["euler_bernoulli_along_load"] == pytest.approx(w * np.sign(force), rel=1e-12)
    assert s["euler_bernoulli_deflection"] == pytest.approx(abs(w), rel=1e-12)


@pytest.mark.parametrize("segments", [10, 20, 40])
def test_the_link_end_under_a_load_beyond_it_moves_as_the_discrete_cantilever(
        segments: int) -> None:
    fm = _arm(segments)
    force = -0.01
    eq = fm.static_equilibrium(tip_force=(0.0, 0.0, force), gravity=False)
    s = static_summary(fm, eq)
    L, a, ei = ROD.length, EXTENSION, ROD.EI
    w = force * L**3 / (3 * ei) + force * a * L**2 / (2 * ei)
    w_chain = w - force * L**3 / (12 * segments**2 * ei)
    theta = force * L**2 / (2 * ei) + force * a * L / ei
    assert s["link_end_displacement_local"][2] == pytest.approx(w_chain, rel=1e-6)
    # the tool: the end's deflection plus the rotated extension (the rotation is exact at a
    # Hencky chain's end: Σ M_i l / EI is the midpoint rule of a linear moment)
    before = fm.forward_kinematics(fm.neutral())["tool"].translation
    after = fm.forward_kinematics(eq.q)["tool"].translation
    assert after[2] - before[2] == pytest.approx(w_chain + a * theta, rel=1e-6)
    assert s["tip_displacement_along_load"] == pytest.approx(-(w_chain + a * theta), rel=1e-6)
    # shortening along the link: ½∫θ² ≈ second order, positive
    assert 0.0 < s["shortening"] < 1e-3 * abs(w_chain)


def test_the_weight_of_a_rigid_extension_loads_the_link_end_at_its_centre_of_mass() -> None:
    """Gravity on, the extension of mass m (centre of mass a/2 beyond the end): an end force
    −m g and the moment of that weight about the end, arm a/2, plus the rod's own weight per
    length q = ρ A g: w(L) = −m g L³/(3EI) − m g (a/2) L²/(2EI) − q L⁴/(8EI)."""
    m = 0.05
    fm = _arm(20, extension_mass=m)
    eq = fm.static_equilibrium(gravity=True)
    s = static_summary(fm, eq)
    L, a, ei, g = ROD.length, EXTENSION, ROD.EI, fc.STANDARD_GRAVITY
    q = ROD.density * ROD.area * g
    w = -m * g * L**3 / (3 * ei) - m * g * (a / 2) * L**2 / (2 * ei) - q * L**4 / (8 * ei)
    assert s["euler_bernoulli_local"][2] == pytest.approx(w, rel=1e-12)


def test_a_lateral_link_bends_in_y_with_the_moment_of_a_load_beyond_its_end() -> None:
    """plane="lateral": bending about z, EI_z = E t b³/12 of the strip (b its width, along y);
    a force F_y at a beyond the end adds the moment M_z = a F_y:
    w_y(L) = F_y L³/(3EI_z) + M_z L²/(2EI_z)."""
    strip = fc.Beam.rectangular(0.5, 0.004, 0.02, youngs_modulus=70e9, density=2700.0)
    fm = fc.build(fc.Arm((fc.FlexibleLink(strip, segments=20, plane="lateral", name_prefix="f_"),
                          fc.RigidLink("ext", EXTENSION, 0.0))))
    force = 0.02
    eq = fm.static_equilibrium(tip_force=(0.0, force, 0.0), gravity=False)
    s = static_summary(fm, eq)
    L, a = strip.length, EXTENSION
    ei_z = 70e9 * 0.02 * 0.004**3 / 12
    w = force * L**3 / (3 * ei_z) + a * force * L**2 / (2 * ei_z)
    assert s["euler_bernoulli_local"][1] == pytest.approx(w, rel=1e-12)
    assert s["euler_bernoulli_local"][2] == 0.0
    w_chain = w - force * L**3 / (12 * 20**2 * ei_z)
    assert s["link_end_displacement_local"][1] == pytest.approx(w_chain, rel=1e-6)


@pytest.mark.parametrize("hub", [None, fc.Hub(1e-3)])
def test_a_link_on_its_own_hub_is_alone_and_an_arm_is_not(hub: fc.Hub | None) -> None:
    """One flexible link, clamped or on its hub, is "alone" (its N bending joints, plus the hub's);
    the same link in an arm is not."""
    fm = fc.build(fc.FlexibleLink(ROD, segments=5, hub=hub))
    s = static_summary(fm, fm.static_equilibrium(tip_force=(0.0, 0.0, -0.01), gravity=False))
    assert s["link_alone"] is True
    arm = _arm(5)
    assert static_summary(arm, arm.static_equilibrium(gravity=False))["link_alone"] is False


def test_a_stepped_link_has_no_uniform_beam_theory_but_its_own_displacements() -> None:
    stepped = fc.SteppedBeam((fc.Beam.circular(0.25, 0.01, youngs_modulus=70e9, density=2700.0),
                              fc.Beam.circular(0.25, 0.008, youngs_modulus=70e9,
                                               density=2700.0)))
    fm = fc.build(fc.FlexibleLink(stepped, segments=10))
    eq = fm.static_equilibrium(tip_force=(0.0, 0.0, -0.01), gravity=False)
    s = static_summary(fm, eq)
    assert s["euler_bernoulli_local"] is None and s["euler_bernoulli_deflection"] is None
    assert s["euler_bernoulli_along_load"] is None
    assert s["link_end_displacement_local"][2] < 0.0 and s["tip_displacement_along_load"] > 0.0


STRIP = fc.Beam.rectangular(0.5, 0.03, 0.002, youngs_modulus=200e9, density=7850.0)


@pytest.mark.parametrize("plane, bends", [("vertical", (False, True)),
                                          ("lateral", (True, False))])
def test_a_planar_links_beam_theory_bends_only_in_its_plane(plane: str,
                                                             bends: tuple[bool, bool]) -> None:
    # An oblique tip force (y and z) on a planar link: the chain can bend only in its plane,
    # so beam theory has the plane's component F L³/3EI and nothing across it.
    fm = fc.build(fc.FlexibleLink(STRIP, segments=10, plane=plane, name_prefix="p_"))
    force = np.array([0.0, 0.004, -0.004])
    s = static_summary(fm, fm.static_equilibrium(tip_force=force, gravity=False))
    L = STRIP.length
    expected = [0.0,
                force[1] * L**3 / (3 * STRIP.EI_z) if bends[0] else 0.0,
                force[2] * L**3 / (3 * STRIP.EI) if bends[1] else 0.0]
    assert s["euler_bernoulli_local"] == pytest.approx(expected, rel=1e-12, abs=0.0)
    assert s["link"] == "p_"


def test_a_spatial_links_beam_theory_bends_both_ways() -> None:
    # the same oblique force on a spatial link: each component against its own rigidity
    fm = fc.build(fc.FlexibleLink(STRIP, segments=10, bending="spatial"))
    force = np.array([0.0, 0.004, -0.004])
    s = static_summary(fm, fm.static_equilibrium(tip_force=force, gravity=False))
    L = STRIP.length
    expected = [0.0, force[1] * L**3 / (3 * STRIP.EI_z), force[2] * L**3 / (3 * STRIP.EI)]
    assert s["euler_bernoulli_local"] == pytest.approx(expected, rel=1e-12, abs=0.0)
