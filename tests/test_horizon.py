"""The horizon weight of the error-controlled steps (flexchain.horizon) against its theory.

The theory (module docstring of flexchain.horizon): a second-order step's phase error per step is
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

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.optimize import minimize

import flexchain as fc
import flexchain.simulate as fsim
from flexchain.horizon import HORIZON_CAP, RMS_GROWTH, horizon_weight, tolerance_factor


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
    original = fsim._Implicit.adaptive

    def spy(self, *args, **kwargs):
        store["driver"] = self
        return original(self, *args, **kwargs)

    monkeypatch.setattr(fsim._Implicit, "adaptive", spy)
    monkeypatch.setattr(fsim._Implicit, "HORIZON", horizon)
    period, amplitude = 2.0 * math.pi / w, 0.01
    traj = model.simulate(10.0 * period, dt=period / 50.0, q0=[amplitude], rtol=rtol,
                          gravity=False, progress=False)
    err = np.sqrt(np.mean((traj.q[:, 0] - amplitude * np.cos(w * traj.times)) ** 2)) / amplitude
    return err, np.array(store["driver"].h_history), traj.info["steps"], traj.info["rejected"]


@pytest.mark.parametrize("rtol", [1e-3, 1e-4])
def test_oscillator_steps_and_error_follow_the_theory(rtol: float,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    # Ten periods of ω ≈ 9.93 rad/s. Against the same controller with the uniform tolerance
    # (HORIZON off), the theory predicts (test_documented_figures_by_quadrature_in_zeta): 0.863×
    # the steps, RMS_GROWTH = 1.219× the error, and for the same number of steps an error 1/1.101
    # of a uniform step's. Measured at rtol 1e-3 / 1e-4: steps 0.863 / 0.863, error 1.221 /
    # 1.209, same-work gain (below) 1.098 / 1.111; bounds ±3 %.
    model, w = _oscillator()
    period = 2.0 * math.pi / w
    e_h, h_h, n_h, r_h = _run(model, w, rtol, True, monkeypatch)
    e_u, h_u, n_u, r_u = _run(model, w, rtol, False, monkeypatch)
    assert n_h / n_u == pytest.approx(0.863, rel=0.03)
    assert e_h / e_u == pytest.approx(RMS_GROWTH, rel=0.03)

    # The steps grow over the run as h ∝ w^(1/3): median step over [0.75, 0.9] T over that over
    # [0.05, 0.25] T (medians over 1.5-2 periods: within a period h follows the estimate's phase,
    # ±30 %), predicted 1.401, measured 1.438 / 1.447; bound ±6 %. Uniform tolerance: 1.011 /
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
    # vibration (its h follows the phase of the estimate; measured 0.846 / 0.796); the horizon
    # weight gains the factor the theory gives, 1.101 (measured 1.098 / 1.111; bound ±3 %).
    def fixed_error(steps: int) -> float:
        t_end = 10.0 * period
        traj = model.simulate(t_end, dt=t_end / steps, q0=[0.01], gravity=False, progress=False)
        return float(np.sqrt(np.mean((traj.q[:, 0] - 0.01 * np.cos(w * traj.times)) ** 2))
                     / 0.01)

    gain_h = fixed_error(n_h + r_h) / e_h
    gain_u = fixed_error(n_u + r_u) / e_u
    assert gain_h / gain_u == pytest.approx(1.101, rel=0.03)
