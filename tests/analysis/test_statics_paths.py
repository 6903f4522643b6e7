"""Statics paths away from plain continuation, driven on purpose and checked on their numbers.

References (none shares code with ``flexchain.analysis.statics``):

* the one-joint Hencky chain (N = 1: a rigid arm of a = L/2 on a spring k = EI/L at x = L/2)
  in closed form: under an axial dead force P its straight shape loses stability at
  P_cr = k/a = 2EI/L², and past it the buckled arm rests at θ/sin θ = P/P_cr;
* the N-joint Hencky chain's exact critical load, the smallest root of det(K − P G) = 0 with
  G_ij = L − x_max(i,j) (the second derivative of the tip's x, written out by hand);
* ``tests/reference_planar.py``: the residual (gradient of the potential) and mass matrix of an
  independent planar chain, and scipy's root finder on it from a perturbed start.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize

import flexchain as fc
import reference_planar as rp
from flexchain.analysis import continuation, statics

L = 0.5
RHO = 7850.0


def _strip() -> fc.Beam:
    return fc.Beam.rectangular(length=L, width=0.08, thickness=0.001, youngs_modulus=200e9,
                               density=RHO)


def _reference(beam: fc.Beam, n: int) -> rp.PlanarChain:
    mpl = RHO * 0.08 * 0.001
    return rp.straight_chain(L, beam.EI, mpl, n, "hencky",
                             lambda m, ell: m * (ell**2 + 0.001**2) / 12.0)


def _hencky_critical_load(beam: fc.Beam, n: int) -> float:
    """Smallest P with det(K − P G) = 0, G_ij = L − x_max(i,j), N."""
    ell = L / n
    x = (np.arange(1, n + 1) - 0.5) * ell
    g = L - x[np.maximum.outer(np.arange(n), np.arange(n))]
    k = np.eye(n) * beam.EI / ell
    return float(scipy.linalg.eigh(k, g, eigvals_only=True)[0])


def test_hencky_critical_load_by_hand() -> None:
    # N = 1: P_cr = k/a = (EI/L)/(L/2) = 2EI/L². N = 2 by hand: joints at L/4 and 3L/4,
    # G = [[3L/4, L/4], [L/4, L/4]], k = 2EI/L, det(k I − P G) = k² − kPL + P²L²/8 = 0.
    beam = _strip()
    assert _hencky_critical_load(beam, 1) == pytest.approx(2.0 * beam.EI / L**2, rel=1e-14)
    k = 2.0 * beam.EI / L
    roots = np.roots([L**2 / 8.0, -k * L, k**2])
    assert _hencky_critical_load(beam, 2) == pytest.approx(roots.min(), rel=1e-12)


# -- bifurcation: the branch switch -----------------------------------------------------------
def test_one_joint_column_buckles_to_the_closed_form_angle() -> None:
    # 1.2 P_cr: θ/sin θ = 1.2 → θ = 1.0267 rad; tip (a + a cos θ, ∓a sin θ). The two
    # buckled shapes are mirror images with equal energy, both found (the note says so).
    beam = _strip()
    model = fc.build(fc.FlexibleLink(beam, segments=1))
    p_cr = 2.0 * beam.EI / L**2
    ratio = 1.2
    theta = scipy.optimize.brentq(lambda t: t / math.sin(t) - ratio, 1e-6, 3.0)
    eq = model.static_equilibrium(tip_force=(-ratio * p_cr, 0.0, 0.0), gravity=False)
    a = L / 2
    assert abs(eq.q[0]) == pytest.approx(theta, abs=1e-9)
    assert eq.tip_position[0] == pytest.approx(a + a * math.cos(theta), abs=1e-10)
    assert abs(eq.tip_position[2]) == pytest.approx(a * math.sin(theta), abs=1e-10)
    k = beam.EI / L
    # springs + (−f·p_tip) with f = −P x̂
    energy = 0.5 * k * theta**2 + ratio * p_cr * (a + a * math.cos(theta))
    assert eq.energy == pytest.approx(energy, rel=1e-10)
    assert eq.energy < ratio * p_cr * L                                      # below straight
    # stable, with the closed-form tangent k − P a cos θ
    assert eq.stable and eq.stability_check == statics.CONSERVATIVE_CHECK
    assert eq.min_eigenvalue == pytest.approx(k - ratio * p_cr * a * math.cos(theta), rel=1e-9)
    assert eq.method == "continuation" and len(eq.fallbacks) == 1
    note = eq.fallbacks[0]
    assert note.startswith("bifurcation at load fraction")
    lam = float(note.split("load fraction ")[1].split(":")[0])
    assert 1.0 / ratio <= lam <= 1.0                                          # past P_cr
    assert "mirror image" in note                                            # both directions
    assert eq.load_steps >= 1


@pytest.mark.parametrize("n", [3, 4])
def test_hencky_column_buckles_onto_the_lower_stable_branch(n: int) -> None:
    beam = _strip()
    model = fc.build(fc.FlexibleLink(beam, segments=n))
    p_cr = _hencky_critical_load(beam, n)
    below = model.static_equilibrium(tip_force=(-0.99 * p_cr, 0.0, 0.0), gravity=False)
    assert below.fallbacks == () and np.abs(below.q).max() < 1e-12
    P = 1.3 * p_cr
    eq = model.static_equilibrium(tip_force=(-P, 0.0, 0.0), gravity=False)
    assert eq.stable and eq.min_eigenvalue > 0.0
    assert [f for f in eq.fallbacks if f.startswith("bifurcation")] == list(eq.fallbacks)
    assert len(eq.fallbacks) == 1 and "mirror image" in eq.fallbacks[0]
    ref = _reference(beam, n)
    # the independent chain's residual vanishes at the answer (N·m, relative to P·L)
    assert np.abs(ref.residual(eq.q, L, np.array([-P, 0.0]), 0.0)).max() < 1e-9 * P * L
    # and scipy's root finder from a perturbed start (the sign of the answer) finds it again
    start = 0.5 * eq.q + 0.05 * np.sign(eq.q)
    sol = scipy.optimize.root(lambda q: ref.residual(q, L, np.array([-P, 0.0]), 0.0), start,
                              method="hybr", options={"xtol": 1e-13})
    assert sol.success
    np.testing.assert_allclose(eq.q, sol.x, atol=1e-9)
    tip, _ = ref.tip(sol.x, L)
    assert eq.tip_position[0] == pytest.approx(tip[0], abs=1e-10)
    assert -eq.tip_position[2] == pytest.approx(tip[1], abs=1e-10)
    # lower energy than the straight (unstable) equilibrium, whose energy is P·L
    assert eq.energy is not None and eq.energy < P * L
    # the smallest eigenvalue is that of the hand-written Hessian of the reference (by finite
    # differences of its residual)
    h = 1e-6
    hess = np.array([(ref.residual(eq.q + h * e, L, np.array([-P, 0.0]), 0.0)
                      - ref.residual(eq.q - h * e, L, np.array([-P, 0.0]), 0.0)) / (2 * h)
                     for e in np.eye(n)])
    assert eq.min_eigenvalue == pytest.approx(np.linalg.eigvalsh(0.5 * (hess + hess.T))[0],
                                              rel=1e-5)


def test_stable_straight_column_reports_the_hand_eigenvalue() -> None:
    # Below P_cr the straight column is the answer; its tangent K − P G is the hand matrix.
    beam = _strip()
    n = 3
    model = fc.build(fc.FlexibleLink(beam, segments=n))
    P = 0.5 * _hencky_critical_load(beam, n)
    eq = model.static_equilibrium(tip_force=(-P, 0.0, 0.0), gravity=False)
    ell = L / n
    x = (np.arange(1, n + 1) - 0.5) * ell
    g = L - x[np.maximum.outer(np.arange(n), np.arange(n))]
    t = np.eye(n) * beam.EI / ell - P * g
    w = np.linalg.eigvalsh(t)
    assert eq.min_eigenvalue == pytest.approx(w[0], rel=1e-10)
    assert eq.stable and "%.4g" % w[0] in eq.stability_detail
    assert eq.method == "continuation" and eq.load_steps == 1 and eq.rejected_steps == 0
    assert eq.energy == pytest.approx(P * L, rel=1e-12)


# -- loads without potential: divergence, and a genuine limit point ---------------------------
def test_divergence_of_a_load_without_potential_raises_and_is_reported() -> None:
    # A twisting moment about x does nothing to a chain bending about y, but makes the load
    # one without potential (no energy check, no branch switch): past P_cr the continuation
    # stays straight and ends statically unstable. Its tangent is the hand matrix K − P G, and
    # ω² the eigenvalues of (K − P G, M) with M the reference's mass matrix.
    beam = _strip()
    n = 3
    model = fc.build(fc.FlexibleLink(beam, segments=n))
    P = 1.5 * _hencky_critical_load(beam, n)
    load = dict(tip_force=(-P, 0.0, 0.0), tip_moment=(1e-3, 0.0, 0.0), gravity=False)
    with pytest.raises(fc.errors.StaticSolveError, match="unstable .*divergence"):
        model.static_equilibrium(**load)
    eq = model.static_equilibrium(**load, allow_unstable=True)
    assert not eq.stable and eq.stability_check == statics.NONCONSERVATIVE_CHECK
    np.testing.assert_allclose(eq.q, 0.0, atol=1e-14)
    ell = L / n
    x = (np.arange(1, n + 1) - 0.5) * ell
    t = np.eye(n) * beam.EI / ell - P * (L - x[np.maximum.outer(np.arange(n), np.arange(n))])
    assert eq.min_eigenvalue == pytest.approx(np.linalg.eigvalsh(t)[0], rel=1e-10)
    omega2 = scipy.linalg.eigh(t, _reference(beam, n).mass_matrix(np.zeros(n)),
                               eigvals_only=True)
    assert omega2[0] < 0.0 < omega2[1]
    assert "divergence" in eq.stability_detail
    assert "%.4g" % omega2[0] in eq.stability_detail
    assert eq.energy is None


# -- the energy-minimisation fallback ---------------------------------------------------------
def test_snap_fallback_lands_on_the_reference_equilibrium_and_is_counted(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # Two Newton iterations per increment and a coarse step floor: increments are cut, and when
    # they fall below the floor the energy is minimised at the next load. The answer must still
    # be the equilibrium of the independent chain (α = 5 across the tip, N = 6), every snap
    # must follow a cut increment, and each snap is an accepted step.
    beam = _strip()
    n = 6
    model = fc.build(fc.FlexibleLink(beam, segments=n))
    P = 5.0 * beam.EI / L**2
    with monkeypatch.context() as patch:
        patch.setattr(continuation, "MAX_STEP_ITERATIONS", 2)
        patch.setattr(continuation, "MIN_LOAD_STEP", 0.3)
        eq = model.static_equilibrium(tip_force=(0.0, 0.0, -P), gravity=False)
    snaps = [f for f in eq.fallbacks if "could not be followed" in f]
    assert snaps and len(snaps) == len(eq.fallbacks)
    assert eq.rejected_steps >= len(snaps) and eq.load_steps >= len(snaps)
    assert eq.stable and eq.min_eigenvalue > 0.0
    ref = _reference(beam, n)
    q_ref = ref.solve(L, force=(0.0, P))
    np.testing.assert_allclose(eq.q, q_ref, atol=1e-9)
    plain = model.static_equilibrium(tip_force=(0.0, 0.0, -P), gravity=False)
    assert plain.fallbacks == () and plain.rejected_steps == 0


def test_limit_point_of_a_load_without_potential_raises_at_the_closed_form_load() -> None:
    # One joint, a dead pull P along +x and a dead moment M = 2 P a about y: λ(θ) = kθ/(M −
    # P a sin θ) has its maximum where P a (sin θ − θ cos θ) = M, θ* = 2.1424 rad, λ* = 0.6162;
    # beyond λ* no equilibrium is near the path, and a load without potential cannot snap.
    beam = _strip()
    model = fc.build(fc.FlexibleLink(beam, segments=1))
    k, a = beam.EI / L, L / 2
    P = 3.0 * k / a
    M = 2.0 * P * a
    th = scipy.optimize.brentq(lambda t: P * a * (math.sin(t) - t * math.cos(t)) - M, 1.5, 3.0)
    lam_star = k * th / (M - P * a * math.sin(th))
    assert lam_star < 1.0
    with pytest.raises(fc.errors.StaticSolveError, match="limit point of a load without potential") as e:
        model.static_equilibrium(tip_force=(P, 0.0, 0.0), tip_moment=(0.0, M, 0.0),
                                 gravity=False)
    assert e.value.load_fraction == pytest.approx(lam_star, abs=1e-3)
    assert e.value.load_fraction <= lam_star + 1e-9
    # just below λ* the same load is an equilibrium on the closed-form curve
    eq = model.static_equilibrium(tip_force=(0.97 * lam_star * P, 0.0, 0.0),
                                  tip_moment=(0.0, 0.97 * lam_star * M, 0.0), gravity=False)
    assert eq.stable and eq.fallbacks == ()
    th_eq = float(eq.q[0])
    assert k * th_eq == pytest.approx(0.97 * lam_star * (M - P * a * math.sin(th_eq)), rel=1e-9)
    assert th_eq < th


# -- flutter of a follower load: the Hencky chain's own flutter load --------------------------
def _follower_tangent(beam: fc.Beam, n: int, P: float) -> np.ndarray:
    """K − P G + P (L − x_i) 1ᵀ at the straight shape for a compressive follower force P.

    The force −P (cos φ, sin φ), φ = Σq, at the tip does the generalized work
    Q_i = P (G q)_i − P (L − x_i) Σ_j q_j (y_tip − y_i = (G q)_i), so T = K − ∂Q/∂q.
    """
    ell = L / n
    x = (np.arange(1, n + 1) - 0.5) * ell
    g = L - x[np.maximum.outer(np.arange(n), np.arange(n))]
    return np.eye(n) * beam.EI / ell - P * g + P * np.outer(L - x, np.ones(n))


def _flutter_load(beam: fc.Beam, n: int) -> float:
    """Smallest P at which two eigenvalues of (T(P), M) meet and turn complex (bisection), N."""
    m = _reference(beam, n).mass_matrix(np.zeros(n))

    def complex_(P: float) -> bool:
        mu = scipy.linalg.eigvals(_follower_tangent(beam, n, P), m)
        return bool(np.any(np.abs(mu.imag) > 1e-9 * np.abs(mu)))

    # (above the flutter range the chain diverges, as Ziegler's double pendulum does: scan first)
    grid = np.arange(0.0, 100.0, 0.5) * beam.EI / L**2
    first = next(i for i, P in enumerate(grid) if complex_(P))
    lo, hi = grid[first - 1], grid[first]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if complex_(mid) else (mid, hi)
    return hi


@pytest.mark.parametrize("n", [2, 3])
def test_follower_column_flutters_at_the_chains_own_flutter_load(n: int) -> None:
    beam = _strip()
    model = fc.build(fc.FlexibleLink(beam, segments=n))
    p_f = _flutter_load(beam, n)
    # the code's tangent at the straight shape is the hand-derived one
    np.testing.assert_allclose(
        statics.tangent(model, model.neutral(), tip_force=(-p_f, 0.0, 0.0), gravity=False,
                        follower=True), _follower_tangent(beam, n, p_f), rtol=1e-12, atol=1e-12)
    # 1e-5 either side: just above, |Im ω²|/|ω²| = 6.6e-3 (N = 3) to 8.0e-3 (N = 2), which
    # 0.1 % modal damping (threshold 2e-3) does not remove; just below, ω² are real.
    below = model.static_equilibrium(tip_force=(-(1 - 1e-5) * p_f, 0.0, 0.0), gravity=False,
                                     follower=True)
    assert below.stable and "smallest omega^2" in below.stability_detail
    above = model.static_equilibrium(tip_force=(-(1 + 1e-5) * p_f, 0.0, 0.0), gravity=False,
                                     follower=True)
    assert not above.stable and "flutter" in above.stability_detail
    np.testing.assert_allclose(above.q, 0.0, atol=1e-14)
    assert above.min_eigenvalue == pytest.approx(np.linalg.eigvalsh(
        0.5 * (lambda t: t + t.T)(_follower_tangent(beam, n, (1 + 1e-5) * p_f)))[0], rel=1e-10)


def test_hencky_flutter_load_tends_to_becks() -> None:
    # The hand-derived follower tangent with the reference mass matrix: N = 20 gives
    # PL²/EI = 20.0009 against Beck's 20.05 (continuum): 0.25 % measured, 0.4 % allowed.
    beam = _strip()
    assert _flutter_load(beam, 20) * L**2 / beam.EI == pytest.approx(20.05, rel=4e-3)
