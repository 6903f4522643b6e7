"""Statics never returns an unstable or disconnected branch as converged.

References, none of which shares code with the solver under test:

* the elastica of a tip-loaded cantilever in closed form (elliptic integrals,
  :func:`flexchain.analytic.elastica_tip_load`) and by ``solve_bvp``
  (:func:`flexchain.analytic.elastica`), with their energies;
* a plain fixed-step continuation written here (200 equal load steps, undamped Newton on
  :func:`flexchain.analysis.statics.residual` / :func:`~flexchain.analysis.statics.tangent`, which
  ``test_statics.py`` checks against finite differences);
* the buckled Euler column (elliptic integrals, below), Beck's follower column (critical
  α = 20.05), a chain of vanishing stiffness hanging straight down, PL³/3EI and qL⁴/8EI.

Tolerances are the measured discretisation error of the chain times a margin of about 1.5.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.optimize
import scipy.special
from hypothesis import given, settings
from hypothesis import strategies as st

import flexchain as fc
from flexchain import analytic
from flexchain.analysis import continuation, statics

L = 0.5


def _strip(E: float = 200e9) -> fc.Beam:
    """The seed paper's 500 × 80 × 1 mm strip (steel density), Young's modulus E (Pa)."""
    return fc.Beam.rectangular(length=L, width=0.08, thickness=0.001, youngs_modulus=E,
                               density=7850.0)


def _fixed_step_continuation(model: fc.FlexModel, force: np.ndarray, steps: int = 200,
                             follower: bool = False) -> np.ndarray:
    """Tip force raised in ``steps`` equal increments, plain Newton at each (no gravity)."""
    q = model.neutral()
    load = {"gravity": False, "follower": follower}
    for k in range(1, steps + 1):
        f = force * k / steps
        for _ in range(50):
            r = statics.residual(model, q, tip_force=f, **load)
            if np.abs(r).max() < 1e-10 * np.abs(f).max() * L:
                break
            q = q - np.linalg.solve(statics.tangent(model, q, tip_force=f, **load), r)
        else:  # pragma: no cover
            raise AssertionError(f"reference continuation failed at step {k}")
    return q


# -- tip force across the beam: α = PL²/EI = 50 ... 3·10⁴ --------------------------------------
# (layout, N, α, |Δx|/L, |Δv|/L, |ΔΠ|/|Π|): measured chain − elastica 2.4e-4, 9.7e-4, 7.7e-4 at
# N = 30; 8.4e-5, 3.5e-4, 2.8e-4 at N = 50; 5.8e-5, 2.4e-4, 1.9e-4 at N = 60; 7.1e-4, 2.3e-3,
# 1.6e-3 at α = 2000; 4.3e-3, 6.7e-3, 5.2e-3 at α = 3e4 (the root boundary layer, width
# L/√α, is narrower than a segment); the uniform layout at N = 20 is 2.5e-2, 2.3e-2, 3.1e-2 off.
CASES = [
    ("hencky", 30, 50.0, 3.6e-4, 1.5e-3, 1.2e-3),
    ("hencky", 50, 50.0, 1.3e-4, 5.2e-4, 4.2e-4),
    ("hencky", 60, 50.0, 9e-5, 3.6e-4, 2.9e-4),
    ("hencky", 50, 2000.0, 1.1e-3, 3.5e-3, 2.4e-3),
    ("hencky", 50, 3e4, 6.4e-3, 1.0e-2, 7.8e-3),
    ("uniform", 20, 25.0, 3.7e-2, 3.5e-2, 4.7e-2),
]


@pytest.mark.parametrize(("layout", "n", "alpha", "tol_x", "tol_v", "tol_e"), CASES)
def test_large_tip_force_reaches_the_connected_branch(layout: str, n: int, alpha: float,
                                                      tol_x: float, tol_v: float,
                                                      tol_e: float) -> None:
    beam = _strip()
    EI = beam.EI
    P = alpha * EI / L**2
    model = fc.build(fc.FlexibleLink(beam, segments=n, layout=layout))
    eq = model.static_equilibrium(tip_force=(0.0, 0.0, -P), gravity=False)
    exact = analytic.elastica_tip_load(P, L, EI)

    assert eq.converged and eq.stable and eq.min_eigenvalue > 0.0
    assert eq.method == "continuation" and eq.load_steps > 1 and eq.fallbacks == ()
    assert abs(eq.tip_position[0] - exact.axial) / L < tol_x
    assert abs(-eq.tip_position[2] - exact.deflection) / L < tol_v
    assert eq.energy is not None and abs(eq.energy / exact.energy - 1.0) < tol_e
    # The beam turns through less than 90° (the wrong answers curled through 270° and more).
    assert 0.0 < eq.q.sum() <= math.pi / 2 + 1e-12
    assert eq.tip_rotation_angle == pytest.approx(eq.q.sum(), abs=1e-12)
    # The energy reported is the energy of q.
    assert eq.energy == pytest.approx(
        statics.potential_energy(model, eq.q, tip_force=(0.0, 0.0, -P), gravity=False),
        rel=1e-12)


@pytest.mark.parametrize(("n", "alpha"), [(50, 50.0), (50, 2000.0), (30, 50.0)])
def test_large_tip_force_matches_a_fixed_step_continuation(n: int, alpha: float) -> None:
    beam = _strip()
    P = alpha * beam.EI / L**2
    model = fc.build(fc.FlexibleLink(beam, segments=n))
    eq = model.static_equilibrium(tip_force=(0.0, 0.0, -P), gravity=False)
    ref = _fixed_step_continuation(model, np.array([0.0, 0.0, -P]))
    np.testing.assert_allclose(eq.q, ref, atol=1e-8)


def test_alpha_50_reaches_the_elasticas_tip_and_energy() -> None:
    # The right answer is tip ≈ (0.100, −0.459) m at energy −111.2 J; the elastica
    # gives (0.1000, −0.4586) m and −111.24 J (the chain at N = 50 is 3.5e-4 L off, above).
    beam = _strip()
    P = 50.0 * beam.EI / L**2
    model = fc.build(fc.FlexibleLink(beam, segments=50))
    eq = model.static_equilibrium(tip_force=(0.0, 0.0, -P), gravity=False)
    np.testing.assert_allclose(eq.tip_position[[0, 2]], [0.100, -0.4584], atol=5e-4)
    assert eq.energy == pytest.approx(-111.21, abs=0.01)
    exact = analytic.elastica_tip_load(P, L, beam.EI)
    assert exact.energy == pytest.approx(-111.24, abs=0.01)


def test_direct_newton_finds_the_disconnected_branch_that_continuation_avoids() -> None:
    # Newton at the full load from the straight beam lands on a stable but disconnected
    # equilibrium, curled through 270° (Σq ≈ −4.70 rad, energy −4.65 J): method="direct" says
    # so (it is asked for an equilibrium near q0); the default does not go there.
    beam = _strip()
    P = 50.0 * beam.EI / L**2
    model = fc.build(fc.FlexibleLink(beam, segments=50))
    direct = model.static_equilibrium(tip_force=(0.0, 0.0, -P), gravity=False, method="direct")
    assert direct.method == "direct"
    assert direct.q.sum() == pytest.approx(-4.70, abs=0.01)
    assert direct.tip_rotation_angle == pytest.approx(4.70, abs=0.01)   # not wrapped to 1.59
    cont = model.static_equilibrium(tip_force=(0.0, 0.0, -P), gravity=False)
    assert direct.energy is not None and cont.energy is not None
    assert cont.energy < direct.energy - 100.0                           # −111.2 J vs −4.65 J


@pytest.mark.parametrize("n", [30, 60])
def test_direct_newton_to_an_unstable_point_falls_back_to_continuation(n: int) -> None:
    # At N = 30 and 60 Newton from the straight beam ends on a saddle (a negative tangent
    # eigenvalue, checked here independently); the result says continuation replaced it.
    beam = _strip()
    P = 50.0 * beam.EI / L**2
    model = fc.build(fc.FlexibleLink(beam, segments=n))
    eq = model.static_equilibrium(tip_force=(0.0, 0.0, -P), gravity=False, method="direct")
    assert eq.method == "continuation" and eq.stable
    assert any("unstable" in note for note in eq.fallbacks)


def test_uniform_layout_alpha_25_is_below_the_clamp_and_stable() -> None:
    # Before: the tip ended above the clamp on a saddle (tangent eigenvalue −88.6 N·m/rad).
    beam = _strip()
    P = 25.0 * beam.EI / L**2
    model = fc.build(fc.FlexibleLink(beam, segments=20, layout="uniform"))
    eq = model.static_equilibrium(tip_force=(0.0, 0.0, -P), gravity=False)
    assert eq.tip_position[2] < -0.4
    t = statics.tangent(model, eq.q, tip_force=(0.0, 0.0, -P), gravity=False)
    assert np.linalg.eigvalsh(t)[0] == pytest.approx(eq.min_eigenvalue, rel=1e-9)
    assert eq.min_eigenvalue > 0.0
    np.testing.assert_allclose(eq.q, _fixed_step_continuation(model, np.array([0, 0, -P])),
                               atol=1e-8)


# -- self-weight from a limp strip (E = 1 Pa) to a stiff one --------------------------------------
@pytest.mark.parametrize("E", [1.0, 1e3, 1e5])
@pytest.mark.parametrize("n", [10, 20])
def test_limp_strip_hangs_straight_down(E: float, n: int) -> None:
    # With springs this weak the chain hangs from its first joint (at L/2N for Hencky): tip at
    # (L/2N, −(L − L/2N)). The measured offset grows with E: 7.6e-11·E m (N = 10) and
    # 1.4e-10·E m (N = 20); bound 2e-10·E m.
    model = fc.build(fc.FlexibleLink(_strip(E), segments=n))
    eq = model.static_equilibrium(gravity=True)
    x1 = L / (2 * n)
    assert eq.stable and eq.min_eigenvalue > 0.0
    np.testing.assert_allclose(eq.tip_position, [x1, 0.0, -(L - x1)], atol=2e-10 * E + 1e-12)
    assert eq.q.sum() == pytest.approx(math.pi / 2, abs=1e-9)
    assert np.abs(eq.q).max() <= math.pi / 2 + 1e-9          # not 25 rad any more
    # It is the minimum: lower than the straight, horizontal strip (energy 0).
    assert eq.energy is not None and eq.energy < 0.0


@pytest.mark.parametrize(("E", "n", "tol_x", "tol_z", "tol_e"), [
    # measured chain − heavy elastica: (3.0e-3, 7.8e-3, 1.1e-2) L and relative energy at
    # E = 2e8, N = 20; (1.5e-2, 2.0e-2, 3.3e-2) at E = 1e7, N = 20 (the bending layer at the
    # clamp, (EI/w)^(1/3) ≈ 0.04 L wide, spans one or two segments)
    (2e8, 20, 4.5e-3, 1.2e-2, 1.7e-2),
    (1e7, 20, 2.2e-2, 3.0e-2, 5.0e-2),
])
def test_self_weight_against_the_heavy_elastica(E: float, n: int, tol_x: float, tol_z: float,
                                                tol_e: float) -> None:
    beam = _strip(E)
    model = fc.build(fc.FlexibleLink(beam, segments=n))
    eq = model.static_equilibrium(gravity=True)
    w = beam.mass_per_length * fc.STANDARD_GRAVITY
    ref = analytic.elastica(L, beam.EI, distributed_load=(0.0, -w))
    assert eq.stable
    assert abs(eq.tip_position[0] - ref.tip[0]) / L < tol_x
    assert abs(eq.tip_position[2] - ref.tip[2]) / L < tol_z
    assert eq.energy is not None and abs(eq.energy / ref.energy - 1.0) < tol_e
    assert 0.0 < eq.q.sum() <= math.pi / 2 + 1e-9                 # not a loop (Σq = 2.5π)


# -- tiny: a silicon micro-cantilever -----------------------------------------------------------
def _micro(n: int) -> tuple[fc.FlexModel, fc.Beam]:
    beam = fc.Beam.rectangular(length=200e-6, width=20e-6, thickness=2e-6,
                               youngs_modulus=169e9, density=2329.0)
    return fc.build(fc.FlexibleLink(beam, segments=n)), beam


def test_micro_beam_tip_force_is_PL3_over_3EI() -> None:
    model, beam = _micro(20)
    eq = model.static_equilibrium(tip_force=(0.0, 0.0, -1e-10), gravity=False)
    linear = analytic.tip_load_deflection(1e-10, beam.length, beam.EI)        # 1.18e-10 m
    chain = analytic.chain_tip_load_ratio(20, "hencky") * linear
    assert -eq.tip_displacement[2] == pytest.approx(chain, rel=1e-8)   # α = 1.8e-6: linear
    assert eq.tolerance < 1e-9 * 1e-10 * beam.length                      # relative, not 1e-13


def test_micro_beam_self_weight_is_qL4_over_8EI() -> None:
    # Hencky chain under a uniform load: measured −1.25e-3 at N = 20, −5.0e-5 at N = 100.
    model, beam = _micro(100)
    eq = model.static_equilibrium(gravity=True)
    q = beam.mass_per_length * fc.STANDARD_GRAVITY
    expected = analytic.uniform_load_deflection(q, beam.length, beam.EI)       # 8.1e-11 m
    assert -eq.tip_displacement[2] == pytest.approx(expected, rel=8e-5)


# -- huge and tiny scales: the answer depends on α only -------------------------------------------
@settings(max_examples=15, deadline=None)
@given(length=st.floats(1e-4, 1e2), youngs=st.floats(1e3, 1e12),
       log_alpha=st.floats(-6.0, 3.0))
def test_tip_force_answer_depends_on_alpha_only(length: float, youngs: float,
                                                log_alpha: float) -> None:
    beam = fc.Beam.rectangular(length=length, width=0.1 * length, thickness=0.01 * length,
                               youngs_modulus=youngs, density=1000.0)
    alpha = 10.0**log_alpha
    P = alpha * beam.EI / length**2
    model = fc.build(fc.FlexibleLink(beam, segments=10))
    eq = model.static_equilibrium(tip_force=(0.0, 0.0, -P), gravity=False)
    unit = fc.build(fc.FlexibleLink(fc.Beam.rectangular(1.0, 0.1, 0.01, 1.2e7, 1000.0),
                                    segments=10))
    ref = unit.static_equilibrium(tip_force=(0.0, 0.0, -alpha * 1.2e7 * 0.1 * 1e-6 / 12),
                                  gravity=False)
    assert eq.stable
    np.testing.assert_allclose(eq.tip_position / length, ref.tip_position, atol=1e-9)
    np.testing.assert_allclose(eq.q, ref.q, atol=1e-8)


# -- stability: conservative bifurcation, follower flutter ---------------------------------------
def _buckled_column(alpha: float) -> tuple[float, float, float]:
    """Cantilever column under an axial dead load, post-buckled (elliptic integrals).

    √α = K(k), k = sin(θ_L/2): tip at x/L = 2E(k)/K(k) − 1, δ/L = 2k/√α, and the total energy
    over EI/L is 2√α (E(k) − (1 − k²) K(k)) + α x/L (strain energy, plus P·x for the load).
    """
    root = math.sqrt(alpha)
    m = scipy.optimize.brentq(lambda m: scipy.special.ellipk(m) - root, 1e-12, 1 - 1e-15)
    k, big_e = math.sqrt(m), float(scipy.special.ellipe(m))
    x = 2.0 * big_e / root - 1.0
    energy = 2.0 * root * (big_e - (1.0 - m) * root) + alpha * x
    return x, 2.0 * k / root, energy


def test_column_past_the_euler_load_buckles_instead_of_staying_straight() -> None:
    # Straight is an equilibrium for any axial load, unstable above P_cr = π²EI/4L²: the solver
    # must not return it. Chain N = 40 against the elastica: measured 1.6e-4 L (x), 1.2e-4 L
    # (δ), 2.4e-4 relative energy.
    beam = _strip()
    EI = beam.EI
    alpha = 1.5 * math.pi**2 / 4
    P = alpha * EI / L**2
    model = fc.build(fc.FlexibleLink(beam, segments=40))
    straight = statics.tangent(model, model.neutral(), tip_force=(-P, 0.0, 0.0), gravity=False)
    assert np.linalg.eigvalsh(straight)[0] < 0.0                        # truly unstable
    eq = model.static_equilibrium(tip_force=(-P, 0.0, 0.0), gravity=False)
    x, delta, energy = _buckled_column(alpha)
    assert eq.stable and eq.min_eigenvalue > 0.0
    assert any("bifurcation" in note for note in eq.fallbacks)
    assert abs(eq.tip_position[0] / L - x) < 2.5e-4
    assert abs(abs(eq.tip_position[2]) / L - delta) < 2e-4
    assert eq.energy is not None and eq.energy == pytest.approx(energy * EI / L, rel=4e-4)


def test_column_below_the_euler_load_stays_straight() -> None:
    beam = _strip()
    P = 0.9 * math.pi**2 / 4 * beam.EI / L**2
    model = fc.build(fc.FlexibleLink(beam, segments=20))
    eq = model.static_equilibrium(tip_force=(-P, 0.0, 0.0), gravity=False)
    assert eq.stable and eq.fallbacks == ()
    np.testing.assert_allclose(eq.q, 0.0, atol=1e-12)
    # Hencky chain: smallest eigenvalue of K − P·(geometric stiffness) is positive, and zero at
    # P_cr of the chain (within 0.1 % of π²EI/4L² at N = 20).
    assert 0.0 < eq.min_eigenvalue < 0.2 * beam.EI / (L / 20)


def test_beck_column_follower_load_is_checked_for_flutter() -> None:
    # A compressive follower force on a cantilever never buckles statically but flutters above
    # α = 20.05 (Beck, 1952). The chain (N = 20) measures 20.00: bracket ±3 %.
    beam = _strip()
    model = fc.build(fc.FlexibleLink(beam, segments=20))
    below = 0.97 * 20.05 * beam.EI / L**2
    eq = model.static_equilibrium(tip_force=(-below, 0.0, 0.0), gravity=False, follower=True)
    assert eq.stable and eq.stability_check == statics.NONCONSERVATIVE_CHECK
    assert eq.energy is None
    # The symmetric part of the tangent is indefinite: a conservative test would say unstable.
    assert eq.min_eigenvalue < 0.0
    above = 1.03 * 20.05 * beam.EI / L**2
    # Flutter is dynamic (its onset depends on mass and damping): the static equilibrium is
    # returned, flagged unstable, with what was found.
    eq = model.static_equilibrium(tip_force=(-above, 0.0, 0.0), gravity=False, follower=True)
    assert eq.converged and not eq.stable and "flutter" in eq.stability_detail
    np.testing.assert_allclose(eq.q, 0.0, atol=1e-12)


def test_large_follower_force_is_the_dead_elastica_for_the_turned_load() -> None:
    # A follower force across the tip, α = 3: the world force at the deformed tip, applied as a
    # dead load to the elastica, gives the same tip (measured 1.1e-4 L at N = 40).
    beam = _strip()
    model = fc.build(fc.FlexibleLink(beam, segments=40))
    f_local = np.array([0.0, 0.0, -3.0 * beam.EI / L**2])
    eq = model.static_equilibrium(tip_force=f_local, gravity=False, follower=True)
    assert eq.stable and eq.stability_check == statics.NONCONSERVATIVE_CHECK
    f_world = eq.tip_rotation @ f_local
    ref = analytic.elastica(L, beam.EI, tip_force=(f_world[0], f_world[2]))
    np.testing.assert_allclose(eq.tip_position, ref.tip, atol=2e-4 * L)
    assert eq.tip_rotation_angle == pytest.approx(eq.q.sum(), abs=1e-12)


def test_follower_force_curling_the_beam_is_the_connected_equilibrium() -> None:
    # α = 10 across the tip, turning with it: the tip turns through 171°. (The dead load equal
    # to its final world value has other equilibria, and the elastica continued in that dead
    # load reaches another one; the growing follower load reaches this one.)
    beam = _strip()
    model = fc.build(fc.FlexibleLink(beam, segments=40))
    f_local = np.array([0.0, 0.0, -10.0 * beam.EI / L**2])
    eq = model.static_equilibrium(tip_force=f_local, gravity=False, follower=True)
    assert eq.stable and eq.tip_rotation_angle == pytest.approx(2.993, abs=1e-3)
    np.testing.assert_allclose(eq.q, _fixed_step_continuation(model, f_local, follower=True),
                               atol=1e-8)


# -- the tip rotation does not wrap ----------------------------------------------------------------
@pytest.mark.parametrize("turns", [-1.0, 1.0, 1.5, 2.0])
def test_tip_rotation_does_not_wrap(turns: float) -> None:
    beam = _strip()
    model = fc.build(fc.FlexibleLink(beam, segments=24))
    M = 2 * math.pi * turns * beam.EI / L                       # ML/EI = 2π·turns
    eq = model.static_equilibrium(tip_moment=(0.0, M, 0.0), gravity=False)
    assert eq.tip_rotation_angle == pytest.approx(2 * math.pi * abs(turns), abs=1e-9)
    np.testing.assert_allclose(eq.tip_rotation_vector, [0.0, 2 * math.pi * turns, 0.0],
                               atol=1e-9)


# -- adaptivity, budget and options ---------------------------------------------------------------
def test_increments_adapt_to_the_load() -> None:
    beam = _strip()
    model = fc.build(fc.FlexibleLink(beam, segments=30))
    steps = [model.static_equilibrium(tip_force=(0.0, 0.0, -a * beam.EI / L**2),
                                      gravity=False).load_steps for a in (0.01, 50.0, 3e4)]
    assert steps[0] == 1 and 1 < steps[1] < steps[2] <= 30


def test_options_are_checked() -> None:
    model = fc.build(fc.FlexibleLink(_strip(), segments=3))
    with pytest.raises(fc.errors.SpecError, match="method"):
        model.static_equilibrium(method="newton")
    with pytest.raises(fc.errors.SpecError, match="max_rotation_step"):
        model.static_equilibrium(max_rotation_step=0.0)
    with pytest.raises(fc.errors.SpecError, match="allow_unstable"):
        model.static_equilibrium(allow_unstable="yes")


def test_path_that_newton_cannot_follow_falls_back_to_energy_minimisation(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # Too few Newton iterations per increment and a coarse step floor: the solver minimises the
    # energy from the last equilibrium at the next load instead (the snap-through fallback),
    # says so, and still ends at the connected equilibrium.
    beam = _strip()
    model = fc.build(fc.FlexibleLink(beam, segments=20))
    P = 5.0 * beam.EI / L**2
    ref = model.static_equilibrium(tip_force=(0.0, 0.0, -P), gravity=False)
    monkeypatch.setattr(continuation, "MAX_STEP_ITERATIONS", 2)
    monkeypatch.setattr(continuation, "MIN_LOAD_STEP", 0.3)
    eq = model.static_equilibrium(tip_force=(0.0, 0.0, -P), gravity=False)
    assert eq.fallbacks and all("could not be followed" in note for note in eq.fallbacks)
    assert eq.stable
    np.testing.assert_allclose(eq.q, ref.q, atol=1e-9)


def test_budget_exhaustion_raises_with_the_load_fraction_reached() -> None:
    beam = _strip()
    model = fc.build(fc.FlexibleLink(beam, segments=30))
    with pytest.raises(fc.errors.StaticSolveError) as info:
        model.static_equilibrium(tip_force=(0.0, 0.0, -3e4 * beam.EI / L**2), gravity=False,
                                 max_iterations=8)
    assert 0.0 <= info.value.load_fraction < 1.0
    assert info.value.iterations <= 8


# -- the references themselves ---------------------------------------------------------------------
@pytest.mark.parametrize("alpha", [1.0, 50.0, 2000.0, 3e4])
def test_elastica_solvers_agree_and_are_fast_for_huge_loads(alpha: float) -> None:
    # solve_bvp (continuation in α) against the elliptic closed form: measured ≤ 1e-12 L in the
    # tip and ≤ 2e-10 relative in energy; α = 3e4 takes under 2 s (it hung before).
    bvp = analytic.elastica(1.0, 1.0, tip_force=(0.0, -alpha))
    exact = analytic.elastica_tip_load(alpha, 1.0, 1.0)
    assert bvp.tip[0] == pytest.approx(exact.axial, abs=1e-9)
    assert bvp.vertical_deflection() == pytest.approx(exact.deflection, abs=1e-9)
    assert bvp.tip_angle == pytest.approx(exact.tip_angle, abs=1e-9)
    assert bvp.energy == pytest.approx(exact.energy, rel=1e-8)
    assert bvp.strain_energy == pytest.approx(exact.strain_energy, rel=1e-8)


def test_elliptic_tip_load_limits() -> None:
    # Small α: linear theory; Bisshopp & Drucker α = 1: v/L = 0.3017, u/L = 0.05643; huge α:
    # the beam hangs, x_L/L → √(2/α).
    small = analytic.elastica_tip_load(1e-6, 2.0, 3.0)
    assert small.deflection == pytest.approx(analytic.tip_load_deflection(1e-6, 2.0, 3.0),
                                             rel=1e-9)
    assert small.energy == pytest.approx(-(1e-6) ** 2 * 8.0 / (6 * 3.0), rel=1e-8)
    one = analytic.elastica_tip_load(1.0, 1.0, 1.0)
    assert f"{one.deflection:.4f}" == "0.3017" and f"{1 - one.axial:.4g}" == "0.05643"
    huge = analytic.elastica_tip_load(1e5, 1.0, 1.0)
    assert huge.axial == pytest.approx(math.sqrt(2e-5), rel=1e-4)
    assert huge.tip_angle == pytest.approx(math.pi / 2, abs=1e-12)
    assert analytic.elastica_tip_load(0.0, 1.0, 1.0).deflection == 0.0
    with pytest.raises(fc.errors.SpecError, match="force"):
        analytic.elastica_tip_load(-1.0, 1.0, 1.0)


def test_heavy_elastica_small_load_is_qL4_over_8EI() -> None:
    sol = analytic.elastica(0.7, 2.0, distributed_load=(0.0, -1e-4))
    assert sol.vertical_deflection() == pytest.approx(
        analytic.uniform_load_deflection(1e-4, 0.7, 2.0), rel=1e-6)
    # Energy of the linear beam: −½·∫ w·v = −q²L⁵/(40 EI).
    assert sol.energy == pytest.approx(-(1e-4) ** 2 * 0.7**5 / (40 * 2.0), rel=1e-5)
