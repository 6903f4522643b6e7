"""How the error-controlled implicit steps spread their tolerance over the run's horizon.

Used only when asked for: ``simulate(duration, rtol=…, horizon=True)`` (off by default, since it
loosens the end of the run: see "What it costs" below). The measure it optimizes is the RMS of
the error over the whole run, not the error at each step. On a resolved vibration the error a
second-order step leaves in the state is a phase error, and a phase error made at time s is
carried by every later sample: an error made early costs more than one made late. This module
gives the local tolerance's weight w(s/T) that spends a given number of steps best for that RMS,
and its normalization.

Derivation (one mode of frequency ω, amplitude A, run of length T, step h(s)):

- the phase error per step is c(ωh)³, so the phase error at time t is
  φ(t) = cω³ ∫₀ᵗ h(s)² ds, and the tip error's mean square over the run is
  (A²/T) ∫₀ᵀ φ(t)² dt;
- the number of steps is ∫₀ᵀ ds/h(s). Varying h at fixed step count,
  δ∫φ² dt = 4cω³ ∫₀ᵀ Φ(s) h(s) δh(s) ds with Φ(s) = ∫ₛᵀ φ(t) dt (the error a change
  at s leaves over the rest of the run), and δ∫ds/h = −∫ δh/h² ds, so at the optimum
  h(s)³ ∝ 1/Φ(s): steps that grow as the remaining horizon shrinks;
- with Φ' = −φ and φ' = cω³h² ∝ Φ^(−2/3), Φ'' ∝ −Φ^(−2/3), Φ'(0) = 0 (no error at the start),
  Φ(T) = 0. One integration (multiply by Φ') gives φ² ∝ Φ(0)^(1/3) − Φ^(1/3); with
  ζ = √(1 − (Φ/Φ(0))^(1/3)) ∈ [0, 1] a second gives, in closed form,

      s/T = (15/16)·(2ζ − (4/3)ζ³ + (2/5)ζ⁵),     h(s)/h(0) = 1/(1 − ζ²).

The local error estimate of the Newmark family is O(h³) as well, so a controller that keeps it at
a tolerance τ(s) takes h ∝ τ^(1/3): the tolerance that yields the optimal steps is
τ(s) ∝ (h(s)/h(0))³ = (1 − ζ²)⁻³. That weight grows without bound at the end of the run
(h ∝ (T − s)^(−1/3)), where the phase error stops being small; it is capped at
:data:`HORIZON_CAP` (steps at most 2× the first, from s ≈ 0.95 T on).

Normalization: w(0) = 1, so a run starts with the uniform tolerance that ``rtol`` always meant
(``simulate.LOCAL_SAFETY``·rtol of the motion's size) and the tolerance only loosens as the
horizon shrinks: no step is made shorter than the uniform tolerance would make it. On this model,
for the same number of steps, the weighted tolerance gives an RMS phase error over the run
1/1.101 of the uniform step's (the uncapped optimum: 1/1.109; 4.7 % fewer steps for the same RMS
error), and for the same tolerance at the start its RMS error is :data:`RMS_GROWTH` = 1.219× the
uniform tolerance's (while taking 0.863× its steps). Where the error does not accumulate (a
quasi-static or decaying error, ∝ h² locally), the RMS error grows by at most 1.72× (the RMS of
w^(2/3)). tests/test_horizon.py checks these figures by independent quadrature and the shape
of the weight against a numerical optimization of the step sequence.

The driver realizes these steps only if it does not follow the phase of the local estimate (which
oscillates with a resolved vibration, while its phase error does not): with ``horizon=True`` the
step follows the error constant averaged over the last half first-mode period
(``implicit.ImplicitDriver.SMOOTH_WINDOW``). Measured on the one-joint oscillator of
tests/test_horizon.py over ten periods: the fixed step of the same work is 1.08–1.09× less
accurate than the error control (the theory's 1.101). Replayed as prescribed step sequences on
the dynamics issue's runs (benchmarks/bench_dynamics_allocation.py), this module's optimum is
1.07–1.13× more accurate than the uniform step (an optimum of the single-mode model, not a bound:
other sequences can do slightly better on a given run).

What it costs: the end of the run gets up to 8× the local tolerance (and the driver accepts a
step up to 2× that, ``SMOOTH_ACCEPT``), so the final state and a
residual motion after a manoeuvre are less accurate (up to 8^(2/3) = 4× where the error does not
accumulate; measured 2.0× on the final state of a slow ramp: tests/test_horizon.py), and
since w depends on
t/T the result on [0, t] depends on the run's length T: a run continued in pieces, or a longer
one, differs from one run. Over one run of sustained vibration it helps the RMS error (after a
slew only with the slew's size given from the start, ``simulate(..., motion=…)``); on
quasi-static or decaying motions and for the final state it does not.
"""

from __future__ import annotations

import math

#: Largest weight of the local tolerance (steps at most HORIZON_CAP^(1/3) = 2× the first).
HORIZON_CAP = 8.0
#: RMS phase error over the run with the tolerance τ₀·w(s/T), over that with the uniform τ₀, on
#: the model of the module docstring (quadrature for HORIZON_CAP = 8; recomputed independently in
#: tests/test_horizon.py). The error-controlled runs' error over ``rtol`` grows by about this.
RMS_GROWTH = 1.2191


def _time_of(zeta: float) -> float:
    """s/T of the optimal step sequence at the parameter ζ ∈ [0, 1] (see the module docstring)."""
    return 15.0 / 16.0 * (2.0 * zeta - 4.0 / 3.0 * zeta**3 + 0.4 * zeta**5)


#: ζ and s/T where the optimal weight (1 − ζ²)⁻³ reaches HORIZON_CAP.
_ZETA_CAP = math.sqrt(1.0 - HORIZON_CAP ** (-1.0 / 3.0))
_X_CAP = _time_of(_ZETA_CAP)


def horizon_weight(x: float) -> float:
    """Unnormalized weight w(x) of the local tolerance at the fraction x = s/T of the run.

    w(0) = 1, increasing, w = (1 − ζ²)⁻³ with ζ solving x = (15/16)(2ζ − (4/3)ζ³ + (2/5)ζ⁵),
    capped at :data:`HORIZON_CAP` (reached at x ≈ 0.950). Values of x outside [0, 1] are
    clipped.
    """
    if x <= 0.0:
        return 1.0
    if x >= _X_CAP:
        return HORIZON_CAP
    # s/T(ζ) is strictly increasing on [0, 1) (its derivative is (15/8)(1 − ζ²)²).
    from scipy.optimize import brentq
    zeta = brentq(lambda z: _time_of(z) - x, 0.0, _ZETA_CAP, xtol=1e-13)
    return min(HORIZON_CAP, (1.0 - zeta * zeta) ** -3)


def tolerance_factor(t: float, duration: float) -> float:
    """Factor of the local tolerance at time ``t`` (s) of a run of ``duration`` (s): w(t/T),
    1 at the start, 1.035 at T/5, 1.28 at T/2, 1.47 at 0.6 T, 2.44 at 0.8 T, 4.33 at 0.9 T and
    :data:`HORIZON_CAP` = 8 from 0.950 T on (used by ``simulate(..., rtol=…, horizon=True)``)."""
    return horizon_weight(t / duration)
