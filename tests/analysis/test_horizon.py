"""The horizon weight of the error-controlled steps (flexchain.analysis.horizon) against its theory.

The theory (module docstring of flexchain.analysis.horizon): a second-order step's phase error per step is
c(ωh)³, so the phase error at t is φ(t) ∝ ∫₀ᵗ h² ds and the mean square error over the run
∝ ∫₀ᵀ φ² dt; for a given number of steps ∫ ds/h it is least for h(s)³ ∝ 1/∫ₛᵀ φ dt, in closed
form h(s)/h(0) = 1/(1 − ζ²) with s/T = (15/16)(2ζ − (4/3)ζ³ + (2/5)ζ⁵). Checked here: the
documented figures by quadrature in ζ (no root finding), the shape by a direct numerical
optimization of a step sequence (which knows nothing of the closed form), and the error-controlled
run of a one-joint harmonic oscillator J q̈ + k q = 0 (exact solution A cos ωt) against the
figures the theory predicts.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.optimize import minimize

import flexchain as fc
import flexchain.analysis.implicit as fimp
from flexchain.analysis.horizon import HORIZON_CAP, RMS_GROWTH, horizon_weight, tolerance_factor


def _x_of(zeta: float) -> float:
    return 15.0 / 16.0 * (2.0 * zeta - 4.0 / 3.0 * zeta**3 + 0.4 * zeta**5)


ZETA_CAP = math.sqrt(1.0 - HORIZON_CAP ** (-1.0 / 3.0))
X_CAP = _x_of(ZETA_CAP)


# -- the weight ------------------------------------------------------------------------------------
@settings(max_examples=60, deadline=None)
@given(st.floats(0.0, ZETA_CAP * (1.0 - 1e-9)))
def test_weight_is_the_closed_form(zeta: float) -> None:
    # At s/T = x(ζ) the weight is (h/h₀)³ = (1 − ζ²)⁻³ (root finding to 1e-13 in ζ).
    assert horizon_weight(_x_of(zeta)) == pytest.approx((1.0 - zeta**2) ** -3, rel=1e-9)


@settings(max_examples=60, deadline=None)
@given(st.floats(-0.5, 1.5), st.floats(1e-6, 0.2))
def test_weight_rises_from_one_to_the_cap(x: float, dx: float) -> None:
    w = horizon_weight(x)
    assert 1.0 <= w <= HORIZON_CAP
    assert horizon_weight(x + dx) >= w
    assert horizon_weight(0.0) == 1.0 and horizon_weight(1.0) == HORIZON_CAP
    assert tolerance_factor(2.0 * x, 2.0) == w       # only the fraction of the run counts
    # continuous at the cap (reached at x ≈ 0.950)
    assert X_CAP == pytest.approx(0.9502, abs=1e-4)
    assert horizon_weight(X_CAP * (1.0 - 1e-9)) == pytest.approx(HORIZON_CAP, rel=1e-6)


def test_documented_figures_by_quadrature_in_zeta() -> None:
    # In ζ, dx = (15/8)(1 − ζ²)² dζ and w^(2/3) dx = (15/8) dζ: the phase error grows as
    # φ = (15/8) ζ up to the cap, then with slope HORIZON_CAP^(2/3) = 4. The uniform step: φ = x.
    jac = lambda z: 15.0 / 8.0 * (1.0 - z * z) ** 2               # noqa: E731
    phi_cap, slope = 15.0 / 8.0 * ZETA_CAP, HORIZON_CAP ** (2.0 / 3.0)
    mean_sq = (quad(lambda z: (15.0 / 8.0 * z) ** 2 * jac(z), 0.0, ZETA_CAP)[0]
               + quad(lambda x: (phi_cap + slope * (x - X_CAP)) ** 2, X_CAP, 1.0)[0])
    growth = math.sqrt(mean_sq / (1.0 / 3.0))                   # RMS over the uniform one's
    steps = (quad(lambda z: (1.0 - z * z) * jac(z), 0.0, ZETA_CAP)[0]     # ∫ dx/h, h₀ = 1
             + (1.0 - X_CAP) / HORIZON_CAP ** (1.0 / 3.0))
    assert growth == pytest.approx(RMS_GROWTH, abs=2e-4)        # 1.2191
    assert steps == pytest.approx(0.863, abs=5e-4)
    # The same steps: the uniform step's error over this one's (error ∝ steps⁻²): 1.101; the
    # same error: 4.7 % fewer steps.
    assert 1.0 / (steps**2 * growth) == pytest.approx(1.101, abs=5e-4)
    assert 1.0 - steps * math.sqrt(growth) == pytest.approx(0.047, abs=5e-4)
    # An error that does not accumulate (∝ h², i.e. w^(2/3), locally): its RMS grows 1.72×.
    local = math.sqrt(quad(lambda z: (1.0 - z * z) ** -4 * jac(z), 0.0, ZETA_CAP)[0]
                      + slope**2 * (1.0 - X_CAP))
    assert local == pytest.approx(1.717, abs=1e-3)


def test_weight_is_the_optimal_step_allocation() -> None:
    # Piecewise-constant steps h_i on M cells of [0, 1]; the phase error grows at the rate h_i²
    # over cell i, the cost is ∫ φ² dx (exact for φ linear on each cell) at a fixed number of
    # steps Σ Δx/h_i = 1. Minimized numerically (SLSQP on log h, from the uniform step), the
    # optimal h_i/h_0 must follow the closed form 1/(1 − ζ²) at the cells' midpoints (no cap: the
    # optimization has none). Measured with M = 20: within 2.5e-4 up to x = 0.95 (the last cell,
    # where h ∝ (T − s)^(−1/3), is 0.7 % off); bound 1e-3.
    m = 20
    dx = 1.0 / m

    def cost(logh: np.ndarray) -> float:
        g = np.exp(2.0 * logh) * dx                          # φ increment over each cell
        phi0 = np.concatenate(([0.0], np.cumsum(g)[:-1]))
        return float(np.sum(dx * (phi0**2 + phi0 * g + g * g / 3.0)))

    cons = {"type": "eq", "fun": lambda logh: float(np.sum(dx * np.exp(-logh))) - 1.0}
    res = minimize(cost, np.zeros(m), constraints=[cons], method="SLSQP", bounds=[(-2.0, 2.0)] * m,
                   options={"ftol": 1e-15, "maxiter": 1000})
    assert res.success
    h = np.exp(res.x)
    x_mid = (np.arange(m) + 0.5) * dx
    zeta = np.array([_bisect_zeta(x) for x in x_mid])
    theory = 1.0 / (1.0 - zeta**2)
    keep = x_mid < 0.95
    ratio = (h / h[0])[keep] / (theory / theory[0])[keep]
    assert np.abs(ratio - 1.0).max() <= 1e-3
    assert h[-2] / h[0] > 1.7                       # it does grow: 1.77× the first at x = 0.925


def _bisect_zeta(x: float) -> float:
    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _x_of(mid) < x else (lo, mid)
    return 0.5 * (lo + hi)


# -- the error-controlled run of a harmonic oscillator ---------------------------------------------
def _oscillator() -> tuple[fc.FlexModel, float]:
    """An aluminium strip (0.5 m × 30 mm × 1 mm, 50 g payload) on one joint, gravity off: exactly
    J q̈ + k q = 0 (one revolute joint about a fixed axis), and its ω (rad/s)."""
    length, b, t, e, rho, tip = 0.5, 0.03, 0.001, 70e9, 2700.0, 0.05
    model = fc.build(fc.FlexibleLink(fc.Beam.rectangular(length, b, t, e, rho), segments=1,
                                     tip_mass=tip))
    # Hencky chain of one joint: the joint at L/2, the outer half (mass ρbtL/2, a plate of
    # thickness t) and the payload at its end turn about it; k = EI/L.
    arm, m_p = length / 2.0, rho * b * t * length / 2.0
    k = e * b * t**3 / 12.0 / length
    j = m_p * (arm**2 / 3.0 + t**2 / 12.0) + tip * arm**2
    return model, math.sqrt(k / j)


def _run(model: fc.FlexModel, w: float, rtol: float, horizon: bool,
         monkeypatch: pytest.MonkeyPatch) -> tuple[float, np.ndarray, int, int]:
    """RMS error of q over the amplitude, the accepted steps (s), steps and rejections."""
    store = {}
    original = fimp.ImplicitDriver.adaptive

    def spy(self, *args, **kwargs):
        store["driver"] = self
        return original(self, *args, **kwargs)

    monkeypatch.setattr(fimp.ImplicitDriver, "adaptive", spy)
    period, amplitude = 2.0 * math.pi / w, 0.01
    traj = model.simulate(10.0 * period, dt=period / 50.0, q0=[amplitude], rtol=rtol,
                          gravity=False, progress=False, horizon=horizon)
    err = np.sqrt(np.mean((traj.q[:, 0] - amplitude * np.cos(w * traj.times)) ** 2)) / amplitude
    return err, np.array(store["driver"].h_history), traj.info.steps, traj.info.rejected


@pytest.mark.parametrize("rtol", [1e-3, 1e-4])
def test_oscillator_steps_and_error_follow_the_theory(rtol: float,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    # Ten periods of ω ≈ 9.93 rad/s. The theory (test_documented_figures_by_quadrature_in_zeta):
    # with the same controller, the weighted tolerance takes 0.863× the steps of the uniform one
    # for RMS_GROWTH = 1.219× the error, and for the same number of steps the weighted steps
    # give 1/1.101 of a uniform step's error. With horizon=True the step also follows the
    # error constant averaged over half a period instead of each step's (SMOOTH_WINDOW), which
    # removes the uniform tolerance's following of the phase: measured at rtol 1e-3 / 1e-4 0.832 /
    # 0.840× the steps for 1.130 / 1.047× the error (before that change 0.863 / 0.863 and 1.221 /
    # 1.209, as the theory says for one controller). Bounds: the steps and the error measured
    # ±3 %, and at most RMS_GROWTH× the error (+3 %).
    model, w = _oscillator()
    period = 2.0 * math.pi / w
    e_h, h_h, n_h, r_h = _run(model, w, rtol, True, monkeypatch)
    e_u, h_u, n_u, _ = _run(model, w, rtol, False, monkeypatch)
    assert n_h / n_u == pytest.approx(0.836, rel=0.03)
    assert e_h / e_u <= 1.03 * RMS_GROWTH
    assert e_h / e_u == pytest.approx({1e-3: 1.130, 1e-4: 1.047}[rtol], rel=0.03)

    # The steps grow over the run as h ∝ w^(1/3): median step over [0.75, 0.9] T over that over
    # [0.05, 0.25] T (medians over 1.5-2 periods), predicted 1.401, measured 1.369 / 1.371
    # (1.438 / 1.447 before the averaged error constant); bound ±6 %. Uniform tolerance: 1.011 /
    # 1.000, bound ±3 %.
    def late_over_early(h: np.ndarray) -> float:
        x = np.cumsum(h) / (10.0 * period)
        return float(np.median(h[(x > 0.75) & (x <= 0.9)]) / np.median(h[(x > 0.05) & (x <= 0.25)]))

    xs, xe = np.linspace(0.75, 0.9, 301), np.linspace(0.05, 0.25, 301)
    predicted = (np.mean([horizon_weight(x) ** (1 / 3) for x in xs])
                 / np.mean([horizon_weight(x) ** (1 / 3) for x in xe]))
    assert predicted == pytest.approx(1.401, abs=1e-3)
    assert late_over_early(h_h) == pytest.approx(predicted, rel=0.06)
    assert late_over_early(h_u) == pytest.approx(1.0, abs=0.03)

    # The same work (steps + rejections) as a fixed step: the fixed run's error over the
    # error-controlled one's. The uniform tolerance loses to the uniform step on a pure
    # vibration (its h follows the phase of the estimate; measured 0.846 / 0.796); with
    # horizon=True the error control gains what the theory gives for the best steps, 1.101
    # (measured 1.086 / 1.080; bound ±3 %). (Before the averaged error constant the gain over
    # the uniform tolerance's was 1.101 and over the fixed step 0.93 / 0.88.)
    def fixed_error(steps: int) -> float:
        t_end = 10.0 * period
        traj = model.simulate(t_end, dt=t_end / steps, q0=[0.01], gravity=False, progress=False)
        return float(np.sqrt(np.mean((traj.q[:, 0] - 0.01 * np.cos(w * traj.times)) ** 2))
                     / 0.01)

    assert fixed_error(n_h + r_h) / e_h == pytest.approx(1.101, rel=0.03)


# -- the keyword: off by default, validated ----------------------------------------------------------
def test_horizon_is_off_by_default() -> None:
    # horizon=False is the run without the keyword, sample for sample (the same steps); True
    # changes the steps (fewer: the test above, 0.863× on this oscillator).
    model, w = _oscillator()
    period = 2.0 * math.pi / w
    kw = dict(dt=period / 50.0, q0=[0.01], rtol=1e-3, gravity=False, progress=False)
    plain = model.simulate(3.0 * period, **kw)
    off = model.simulate(3.0 * period, horizon=False, **kw)
    on = model.simulate(3.0 * period, horizon=True, **kw)
    np.testing.assert_array_equal(off.q, plain.q)
    np.testing.assert_array_equal(off.v, plain.v)
    assert off.info.steps == plain.info.steps
    assert off.info.rejected == plain.info.rejected
    assert on.info.steps < plain.info.steps
    # the module-level default too (no hidden switch anywhere)
    assert not hasattr(fimp.ImplicitDriver, "HORIZON")


@pytest.mark.parametrize("opts, fragment", [
    (dict(rtol=1e-3, horizon="yes"), "True or False"),
    (dict(rtol=1e-3, horizon=1), "True or False"),
    (dict(horizon=True), "error-controlled"),                          # no rtol: fixed steps
    (dict(horizon=True, integrator="explicit"), "error-controlled"),
    (dict(rtol=1e-6, horizon=True, integrator="radau"), "error-controlled"),
])
def test_horizon_is_validated(opts: dict, fragment: str) -> None:
    model, _ = _oscillator()
    with pytest.raises(fc.errors.SpecError, match="horizon") as info:
        model.simulate(0.05, dt=0.01, q0=[0.01], gravity=False, progress=False, **opts)
    assert fragment in str(info.value)


# -- the final state of a quasi-static ramp: the default keeps rtol, the weight loosens it ----------
def _ramp_case(zeta: float) -> tuple[fc.FlexModel, float, float, Callable[[float], float]]:
    """The one-joint strip of :func:`_oscillator` with joint damping c = 2ζωJ, driven by a joint
    torque ramp τ = a·t reaching ≈ 0.2 rad of static deflection after ten periods; returns the
    model, the run's length (s), a (N·m/s) and the exact angle q(t) (rad) of J q̈ + c q̇ + k q = a t from
    rest: q = (a/k)(t − 2ζ/ω) + e^(−ζωt)(A cos ω_d t + B sin ω_d t)."""
    length, b, t, e, rho, tip = 0.5, 0.03, 0.001, 70e9, 2700.0, 0.05
    arm, m_p = length / 2.0, rho * b * t * length / 2.0
    k = e * b * t**3 / 12.0 / length
    j = m_p * (arm**2 / 3.0 + t**2 / 12.0) + tip * arm**2
    w = math.sqrt(k / j)
    model = fc.build(fc.FlexibleLink(fc.Beam.rectangular(length, b, t, e, rho), segments=1,
                                     tip_mass=tip, joint_damping=2.0 * zeta * w * j))
    duration = 10.0 * 2.0 * math.pi / w
    a = 0.2 * k / duration
    wd = w * math.sqrt(1.0 - zeta**2)
    big_a = a / k * 2.0 * zeta / w
    big_b = (-a / k + zeta * w * big_a) / wd

    def exact(time: float) -> float:
        return (a / k * (time - 2.0 * zeta / w) + math.exp(-zeta * w * time)
                * (big_a * math.cos(wd * time) + big_b * math.sin(wd * time)))

    return model, duration, a, exact


@pytest.mark.parametrize("rtol, default_bound", [(1e-3, 0.25), (1e-4, 1.1)])
def test_final_state_of_a_quasi_static_ramp(rtol: float, default_bound: float) -> None:
    # A slow, damped (ζ = 0.5) ramp: the error does not accumulate as a phase, so a looser
    # tolerance late in the run only loosens the end. Measured final-angle error over q(T):
    # default 0.178 × / 0.858 × rtol at rtol 1e-3 / 1e-4 (bounds: measured + ~30 %, within the
    # promise of ~3× rtol); horizon=True 1.96× / 2.00× the default's (1.83× / 1.90× before its
    # averaged error constant); bounds 1.5–2.4×, below the 8^(2/3) = 4× a local tolerance 8×
    # looser allows.
    model, duration, a, exact = _ramp_case(0.5)
    period = duration / 10.0
    kw = dict(dt=period / 50.0, rtol=rtol, gravity=False, progress=False,
              torque=lambda t, q, v: [a * t])
    q_end = exact(duration)
    default = model.simulate(duration, **kw)
    weighted = model.simulate(duration, horizon=True, **kw)
    assert default.times[-1] == pytest.approx(duration)
    err_default = abs(default.q[-1, 0] - q_end) / abs(q_end)
    err_weighted = abs(weighted.q[-1, 0] - q_end) / abs(q_end)
    assert err_default <= default_bound * rtol
    assert 1.5 <= err_weighted / err_default <= 2.4
    assert weighted.info.steps < default.info.steps    # what it saves: 17-18 % of steps


@pytest.mark.parametrize("seed", [0, 1])
def test_a_rough_start_costs_what_the_docs_say(paper_beam: fc.Beam, seed: int) -> None:
    # horizon=True averages the error constant over half a first-mode period; a rough start's
    # decaying transient then holds the steps short for longer than the PI controller does. The
    # average is a geometric mean so that the transient weighs as its logarithm: measured on
    # 1e-4 rad random starts (N = 20, 1 s, rtol 1e-4) 1.235 / 1.241× the default's steps (an
    # arithmetic mean: 1.363 / 1.390×; the docs state 1.2–1.6× over N = 20 and 50); bound 1.3×.
    model = fc.build(fc.FlexibleLink(paper_beam, segments=20, tip_mass=0.2))
    q0 = 1e-4 * np.random.default_rng(seed).standard_normal(20)
    kw = dict(dt=0.01, rtol=1e-4, q0=q0, progress=False)
    default = model.simulate(1.0, **kw)
    weighted = model.simulate(1.0, horizon=True, **kw)
    work = [t.info.steps + t.info.rejected for t in (default, weighted)]
    assert work[1] <= 1.3 * work[0]


def test_the_averaged_estimate_is_floored() -> None:
    # horizon=True averages log(‖e‖/h³); an estimate below 1 % of the tolerance counts as 1 %
    # of it, so that a step of a motion at rest (estimate 0) adds log(0.01·tol/h³), not −690.
    from flexchain.analysis.implicit import log_constant

    h, tol = 2e-3, 3e-6
    assert log_constant(0.0, h, tol) == pytest.approx(math.log(0.01 * tol / h**3), rel=1e-12)
    assert log_constant(0.5 * tol, h, tol) == pytest.approx(math.log(0.5 * tol / h**3),
                                                             rel=1e-12)
