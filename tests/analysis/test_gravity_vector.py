"""Gravity as a vector in the base frame: statics, modes and simulation against references
that share no code with flexchain.

* statics of the paper's strip hanging from a ceiling (g = +z), clamped to a wall at an
  incline (g with a component along the beam) and mounted on a wall bending sideways
  (g = −y): the independent planar chain of ``reference_planar`` (its own kinematics and
  scipy's root finder, the discrete elastica of the same chain) with the gravity turned;
* a lunar g: the linear deflection scaled by g_moon/g_earth, within the elastica's own
  nonlinearity (``reference_beam.elastica_tip``);
* modes under a gravity along the beam: the tension-stiffened (hanging) and the compressed
  (standing) cantilever against a finite-element reference written here (Hermite beam
  elements with the geometric stiffness of the weight's tension), and a hanging chain
  (EI → 0) against its closed form ω_n = (j₀,ₙ/2)·√(g/L) (Bessel J₀ zeros);
* simulation with a tilted gravity: the total energy (its gravity part −Σ m g·c computed here
  from the bodies' centres) conserved by the trapezoidal rule.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg
from scipy.special import jn_zeros

import flexchain as fc
import reference_beam as rb
import reference_planar as rp

G0 = 9.80665                      # standard gravity, m/s² (written out: not flexchain's)
LENGTH = 0.5


def _piece_inertia(mass: float, piece: float) -> float:
    return mass * (piece**2 + 1e-6) / 12.0          # a 1 mm strip piece about its bending axis


def _planar(beam: fc.Beam, n: int, tip_mass: float, ei: float) -> rp.PlanarChain:
    return rp.straight_chain(LENGTH, ei, beam.mass_per_length, n, "hencky", _piece_inertia,
                             tip_mass=tip_mass)


def _reference_tip(chain: rp.PlanarChain, gravity_plane: tuple[float, float],
                   steps: int = 5) -> np.ndarray:
    """Tip (along, across) of the reference chain under a gravity (along, across), m/s²."""
    q = chain.solve(LENGTH, gravity=gravity_plane, steps=steps)
    tip, _ = chain.tip(q, LENGTH)
    return tip


# -- statics with the gravity turned ---------------------------------------------------------------
@pytest.mark.parametrize("mount, gravity, tip_mass", [
    ("ceiling", (0.0, 0.0, G0), 0.2),                    # base upside down: g along +z
    ("wall, beam 30° up", (-G0 * 0.5, 0.0, -G0 * math.sqrt(0.75)), 0.5),   # g towards the clamp
    ("wall, beam 30° down", (G0 * 0.5, 0.0, -G0 * math.sqrt(0.75)), 0.5),  # g towards the tip
])
def test_paper_strip_in_its_plane_matches_the_planar_elastica(paper_beam: fc.Beam, mount: str,
                                                              gravity, tip_mass: float) -> None:
    n = 12
    model = fc.build(fc.FlexibleLink(paper_beam, segments=n, tip_mass=tip_mass),
                     gravity=gravity)
    assert np.array_equal(model.gravity, gravity)
    eq = model.static_equilibrium()
    # the vertical plane's coordinates: along = +x, across = −z
    ref = _reference_tip(_planar(paper_beam, n, tip_mass, paper_beam.EI),
                         (gravity[0], -gravity[2]))
    deflection = abs(ref[1])
    assert deflection > 0.05 * LENGTH                    # large: 60-190 mm of 500
    # the same chain solved twice: agreement to the solvers' tolerances (measured ~1e-13 m)
    np.testing.assert_allclose(eq.tip_position, (ref[0], 0.0, -ref[1]), rtol=0, atol=1e-9)
    assert eq.stable


def test_strip_on_a_wall_bending_sideways_matches_the_planar_elastica(paper_beam: fc.Beam) -> None:
    # A base on a wall (its z out of the wall), the beam horizontal along x, gravity along −y:
    # the strip turned on its edge (1 mm across y) bends in the lateral plane under its weight.
    n = 12
    edge = fc.Beam.rectangular(LENGTH, width=0.001, thickness=0.08, youngs_modulus=200e9,
                               density=7850.0)
    model = fc.build(fc.FlexibleLink(edge, segments=n, tip_mass=0.2, plane="lateral"),
                     gravity=(0.0, -G0, 0.0))
    eq = model.static_equilibrium()
    # the lateral plane's coordinates: along = +x, across = +y; g pulls towards −across
    ei_z = 200e9 * 0.08 * 0.001**3 / 12.0
    ref = _reference_tip(_planar(edge, n, 0.2, ei_z), (0.0, -G0))
    assert -ref[1] > 0.15 * LENGTH                       # 94 mm: the paper strip's sag
    np.testing.assert_allclose(eq.tip_position, (ref[0], ref[1], 0.0), rtol=0, atol=1e-9)


def test_weight_across_a_planar_link_is_carried_by_the_clamp(paper_beam: fc.Beam) -> None:
    # A planar link has joints about one axis only: it is rigid across its plane, so a gravity
    # across it moves nothing (the clamp holds the weight). A spatial link bends under it as
    # the chain of the lateral plane (stiffness E·I_z/l): the independent reference, linear
    # here (the strip's wide side: 15 µm of 500 mm).
    n = 12
    across = (0.0, -G0, 0.0)
    planar = fc.build(fc.FlexibleLink(paper_beam, segments=n, tip_mass=0.2), gravity=across)
    eq = planar.static_equilibrium()
    np.testing.assert_array_equal(eq.tip_displacement, 0.0)
    spatial = fc.build(fc.FlexibleLink(paper_beam, segments=n, tip_mass=0.2, bending="spatial"),
                       gravity=across)
    eq = spatial.static_equilibrium()
    ei_z = 200e9 * 0.001 * 0.08**3 / 12.0
    ref = _reference_tip(_planar(paper_beam, n, 0.2, ei_z), (0.0, -G0), steps=1)
    assert eq.tip_displacement[1] == pytest.approx(ref[1], rel=1e-6)
    # no twist, no vertical sag: the load passes through the section's centre
    assert abs(eq.tip_displacement[2]) < 1e-9 * abs(ref[1])


def test_lunar_gravity_scales_the_linear_deflection(paper_beam: fc.Beam) -> None:
    # A 3 mm strip sags 6 mm under the earth's g: linear to the elastica's nonlinearity, whose
    # relative size at the earth's load is read off the independent elastica (tip load α).
    n = 12
    thick = fc.Beam.rectangular(LENGTH, 0.08, 0.003, youngs_modulus=200e9, density=7850.0)
    link = fc.FlexibleLink(thick, segments=n, tip_mass=0.2)
    g_moon = 1.62
    sag = {g: -fc.build(link, gravity=(0.0, 0.0, -g)).static_equilibrium().tip_displacement[2]
           for g in (G0, g_moon)}
    # the whole weight as a tip load: an upper bound of the nonlinearity at the earth's g
    p = (0.2 + thick.mass_per_length * LENGTH) * G0
    _, v, _ = rb.elastica_tip(p, LENGTH, thick.EI)
    nonlinear = abs(v / rb.tip_load_deflection(p, LENGTH, thick.EI) - 1.0)    # 6.9e-4
    assert sag[g_moon] / sag[G0] == pytest.approx(g_moon / G0, rel=nonlinear)  # 1.3e-4
    # and the moon's sag is Euler-Bernoulli's: tip load (the chain's exact formula) plus the
    # beam's weight (a uniform load, within the chain's O(1/N²) discretization error: measured
    # −0.32/N² at N = 12)
    linear = (rb.chain_tip_load_deflection(0.2 * g_moon, LENGTH, thick.EI, n, "hencky")
              + rb.uniform_load_deflection(thick.mass_per_length * g_moon, LENGTH, thick.EI))
    assert sag[g_moon] == pytest.approx(linear, rel=0.5 / n**2)


# -- modes under a gravity along the beam ----------------------------------------------------------
def _fe_omegas(ei: float, mu: float, tip_mass: float, g_along: float, count: int,
               elements: int = 160) -> np.ndarray:
    """Clamped Euler-Bernoulli beam (Hermite cubics, consistent mass, tip point mass) whose
    weight pulls along it with g_along (m/s², + from the clamp to the tip): the axial force
    T(x) = g_along·(m_tip + μ(L − x)), tension when positive, enters as the geometric stiffness
    T/(30h)·[36, 3h, −36, 3h; …] (T at each element's midpoint). ω, rad/s."""
    h = LENGTH / elements
    ke = ei / h**3 * np.array([[12, 6 * h, -12, 6 * h], [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                               [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h * h, -6 * h, 4 * h * h]])
    kg = np.array([[36, 3 * h, -36, 3 * h], [3 * h, 4 * h * h, -3 * h, -h * h],
                   [-36, -3 * h, 36, -3 * h], [3 * h, -h * h, -3 * h, 4 * h * h]]) / (30 * h)
    me = mu * h / 420 * np.array([[156, 22 * h, 54, -13 * h],
                                  [22 * h, 4 * h * h, 13 * h, -3 * h * h],
                                  [54, 13 * h, 156, -22 * h],
                                  [-13 * h, -3 * h * h, -22 * h, 4 * h * h]])
    size = 2 * (elements + 1)
    k, m = np.zeros((size, size)), np.zeros((size, size))
    for e in range(elements):
        tension = g_along * (tip_mass + mu * (LENGTH - (e + 0.5) * h))
        k[2 * e:2 * e + 4, 2 * e:2 * e + 4] += ke + tension * kg
        m[2 * e:2 * e + 4, 2 * e:2 * e + 4] += me
    m[-2, -2] += tip_mass
    return np.sqrt(scipy.linalg.eigh(k[2:, 2:], m[2:, 2:], eigvals_only=True)[:count])


def _gravity_shift(beam: fc.Beam, n: int, g_along: float) -> np.ndarray:
    """The chain's ω(g along +x)/ω(no gravity) of the first three modes, about its equilibrium."""
    link = fc.FlexibleLink(beam, segments=n, tip_mass=0.2)
    free = fc.build(link, gravity=(0.0, 0.0, 0.0)).modes(3).omegas
    model = fc.build(link, gravity=(g_along, 0.0, 0.0))
    eq = model.static_equilibrium()
    np.testing.assert_array_equal(eq.tip_displacement, 0.0)   # along the beam: straight
    return model.modes(3, about=eq).omegas / free


@pytest.mark.parametrize("g_along, first", [(G0, 1.10), (-G0, 0.88)])
def test_weight_along_the_beam_shifts_the_frequencies_as_beam_theory(paper_beam: fc.Beam,
                                                                     g_along: float,
                                                                     first: float) -> None:
    # Hanging (g along +x, the beam points down from a ceiling): the weight's tension stiffens
    # it, +10 % on the first mode; standing (g along −x): the compression softens it, −12 %.
    # The shift's ratio to the FE reference's converges as O(1/N²) (measured 5.2e-5 / 7.6e-5
    # at N = 25, 1.3e-5 / 1.8e-5 at N = 50): bound 0.05/N², and the order checked.
    fe = (_fe_omegas(paper_beam.EI, paper_beam.mass_per_length, 0.2, g_along, 3)
          / _fe_omegas(paper_beam.EI, paper_beam.mass_per_length, 0.2, 0.0, 3))
    assert fe[0] == pytest.approx(first, abs=0.01)
    errors = {n: np.abs(_gravity_shift(paper_beam, n, g_along) / fe - 1.0) for n in (20, 40)}
    assert np.all(errors[20] < 0.05 / 20**2)
    assert np.all(errors[40] < errors[20] / 3.0)          # second order: ×1/4 per doubling


def test_linear_model_of_a_hanging_link_has_its_stiffened_frequencies(paper_beam: fc.Beam
                                                                      ) -> None:
    # The state-space model about the hanging equilibrium: its undamped eigenvalues ±iω are the
    # FE reference's tension-stiffened ω (the chain's O(1/N²) off: 0.05/N² as above, plus the
    # gravity-free chain's own error, bounded by the no-gravity check of the same ratio).
    n = 20
    model = fc.build(fc.FlexibleLink(paper_beam, segments=n, tip_mass=0.2),
                     gravity=(G0, 0.0, 0.0))
    lin = model.linearize(about=model.static_equilibrium())
    omegas = np.sort(np.abs(np.linalg.eigvals(lin.A).imag))[::2][:3]
    fe = _fe_omegas(paper_beam.EI, paper_beam.mass_per_length, 0.2, G0, 3)
    fe_free = _fe_omegas(paper_beam.EI, paper_beam.mass_per_length, 0.2, 0.0, 3)
    chain_free = fc.build(fc.FlexibleLink(paper_beam, segments=n, tip_mass=0.2),
                          gravity=(0.0, 0.0, 0.0)).modes(3).omegas
    bound = np.abs(chain_free / fe_free - 1.0) + 0.05 / n**2
    assert np.all(np.abs(omegas / fe - 1.0) < bound)
    assert omegas[0] > 1.09 * fe_free[0]


def test_hanging_chain_frequencies_are_the_bessel_closed_form() -> None:
    # A rod with next to no bending stiffness (EI·/(μ g L³) ~ 3e-9) hanging from a ceiling is a
    # hanging chain: ω_n = (j₀,ₙ / 2)·√(g/L). The uniform layout is a chain of N equal rigid
    # links pinned at the clamp, which converges to it as O(1/N²) (measured 7.6e-5, 2.5e-3,
    # 1.0e-2 at N = 20 for modes 1-3); the Hencky layout's rigid half piece at the clamp
    # shortens the pendulum by L/(2N), an O(1/N) error of 1/(4N).
    length = 1.0
    rod = fc.Beam.circular(length, 0.002, youngs_modulus=1e3, density=8000.0)
    exact = jn_zeros(0, 3) / 2.0 * math.sqrt(G0 / length)
    errors = {}
    for n in (20, 40):
        model = fc.build(fc.FlexibleLink(rod, segments=n, layout="uniform"),
                         gravity=(G0, 0.0, 0.0))
        errors[n] = model.modes(3, about=model.static_equilibrium()).omegas / exact - 1.0
    assert np.all(errors[20] > 0) and np.all(errors[20] < 0.02)
    ratio = errors[20] / errors[40]
    assert np.all((ratio > 3.5) & (ratio < 4.5))          # O(1/N²)


# -- simulation with a tilted gravity --------------------------------------------------------------
def _gravity_potential(model: fc.FlexModel, q: np.ndarray, g: np.ndarray) -> float:
    """−Σ m g·c over the bodies, from their centres of mass in the base frame, J."""
    pin.forwardKinematics(model.model, model.data, q)
    total = 0.0
    for j in range(1, model.model.njoints):
        inertia = model.model.inertias[j]
        centre = model.data.oMi[j].act(inertia.lever)
        total -= inertia.mass * float(g @ centre)
    return total


def test_energy_is_conserved_under_a_tilted_gravity(paper_beam: fc.Beam) -> None:
    # A spatial strip under a gravity tilted off every axis, released from the equilibrium
    # under a tip force: undamped, the trapezoidal rule (rho_inf = 1) keeps the total energy
    # kinetic + elastic − Σ m g·c to O((ωh)²) of the motion's energy (0.1 %, as the default
    # gravity's test in test_simulate.py).
    g = np.array([2.0, -3.0, -9.0])
    model = fc.build(fc.FlexibleLink(paper_beam, segments=6, tip_mass=0.2, bending="spatial"),
                     gravity=g)
    rest = model.static_equilibrium()
    q0 = model.static_equilibrium(tip_force=(0.0, 0.3, -0.5)).q
    period = model.modes(1, about=rest).periods[0]
    traj = model.simulate(3 * period, dt=period / 200, q0=q0, integrator="implicit",
                          rho_inf=1.0, progress=False)
    energy = []
    for q, v in zip(traj.q, traj.v, strict=True):
        kinetic, potential, elastic = model.energy(q, v)
        mine = _gravity_potential(model, q, g)
        assert potential == pytest.approx(mine, rel=1e-12, abs=1e-12)
        energy.append(kinetic + elastic + mine)
    e = np.array(energy)
    e_rest = sum(model.energy(rest.q, np.zeros(model.nv)))
    assert (e.max() - e.min()) / (e[0] - e_rest) < 1e-3
    # it moved in all three directions about the tilted rest shape
    swing = np.ptp(traj.tip_positions, axis=0)
    assert np.all(swing[1:] > 1e-4)
