"""Pulses and switches in simulate: an impact-hammer pulse (50 N for 1 ms on the tip) shorter than
the step, against the small-amplitude linear modal solution from K and M(q_ref).

Reference: M = pin.crba at q_ref, K the joint stiffnesses, J the tip's translational Jacobian
(pinocchio, world-aligned axes). With K φᵢ = ωᵢ² M φᵢ (φᵢᵀ M φᵢ = 1) and pᵢ = φᵢᵀ Jᵀ F, a
rectangular pulse of height F from t₀ for T gives each mode exactly
ηᵢ = pᵢ/ωᵢ² (1 − cos ωᵢ(t − t₀)) during it and pᵢ/ωᵢ² (cos ωᵢ(t − t₀ − T) − cos ωᵢ(t − t₀))
after it, amplitude Aᵢ = 2|pᵢ| sin(ωᵢT/2)/ωᵢ² (impulse |pᵢ|T over ωᵢ for ωᵢT ≪ 1).

Error bound of the resolved first mode at step h (Ω = ω₁h): generalized-α advances it by the
angle arg λ per step (λ the principal eigenvalue of the scheme's amplification matrix, from the
Chung–Hulbert parameters), so n steps after the pulse its phase lags by n(Ω − arg λ) and its
amplitude has decayed by 1 − |λ|ⁿ; a second-order step's samples carry an O(Ω²) amplitude error
(Ω²/4 allowed); and the linear reference neglects the geometric terms, of relative size
(w/L)² (w the reference's largest tip deflection, L the length). So
|η₁ − η₁,ref| ≤ A₁ [n(Ω − arg λ) + 1 − |λ|ⁿ + Ω²/4 + (w/L)²].
"""

from __future__ import annotations

import math
import time
import warnings

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg

import flexchain as fc
from flexchain.analysis import Pulse, Schedule
from flexchain.analysis.schedules import InputSwitchWarning
from flexchain.analysis.simulate import DEFAULT_RHO_INF
from flexchain.errors import SimulationError, SpecError
from flexchain.limits import Limits

L = 0.5
F = np.array([0.0, 0.0, 50.0])          # N, across the strip
T = 1e-3                                 # s


def _linear_modes(segments: int):
    """The strip, its M = crba at q_ref, ω (rad/s), mass-normalized modes and tip Jacobian."""
    fm = fc.build(fc.FlexibleLink(fc.Beam.rectangular(L, 0.08, 0.001, 200e9, 7850.0),
                                  segments=segments))
    q = fm.q_ref.copy()
    m = pin.crba(fm.model, fm.data, q)
    m = np.triu(m) + np.triu(m, 1).T
    w2, phi = scipy.linalg.eigh(np.diag(fm.stiffness), m)
    jac = pin.computeFrameJacobian(fm.model, fm.data, q, fm.tip_frame_id,
                                   pin.LOCAL_WORLD_ALIGNED)[:3]
    return fm, m, np.sqrt(w2), phi, jac


@pytest.fixture(scope="module")
def arm():
    return _linear_modes(10)


def _modal(t: np.ndarray, start: float, w: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The modal coordinates (rows: times) of the exact linear response to the pulse."""
    x = (np.asarray(t) - start)[:, None]
    during = p / w**2 * (1.0 - np.cos(w * x))
    after = p / w**2 * (np.cos(w * (x - T)) - np.cos(w * x))
    return np.where(x <= 0.0, 0.0, np.where(x < T, during, after))


def _principal_root(rho: float, omega_h: float) -> complex:
    """The oscillating eigenvalue of generalized-α's amplification matrix for q̈ = −ω²q, state
    (q, h·v, h²·a) (Arnold–Brüls form, Chung–Hulbert parameters)."""
    am, af = (2.0 * rho - 1.0) / (rho + 1.0), rho / (rho + 1.0)
    g, b = 0.5 - am + af, 0.25 * (1.0 - am + af) ** 2
    o2 = omega_h**2
    lhs = np.array([[1.0, 0.0, -b], [0.0, 1.0, -g], [(1.0 - af) * o2, 0.0, 1.0 - am]])
    rhs = np.array([[1.0, 1.0, 0.5 - b], [0.0, 1.0, 1.0 - g], [-af * o2, 0.0, -am]])
    lam = np.linalg.eigvals(np.linalg.solve(lhs, rhs))
    return complex(lam[np.argmax(np.abs(lam.imag))])


def _first_mode_error(arm, force, start, dt, duration=0.3, **kw):
    """The first mode's largest error over the run over its amplitude, and the bound (that
    of generalized-α, the integrator unless ``kw`` names another)."""
    fm, m, w, phi, jac = arm
    kw.setdefault("integrator", "implicit")
    tr = fm.simulate(duration, dt, tip_force=Pulse(force, start, T), gravity=False,
                     progress=False, **kw)
    p = phi.T @ jac.T @ force
    ref = _modal(tr.times, start, w, p)
    amp = 2.0 * abs(p[0]) * math.sin(w[0] * T / 2.0) / w[0] ** 2
    eta = (tr.q - fm.q_ref) @ m @ phi[:, 0]
    err = np.abs(eta - ref[:, 0]) / amp
    lam = _principal_root(DEFAULT_RHO_INF, w[0] * dt)
    n = np.maximum(tr.times - start, 0.0) / dt
    tip = np.abs(ref @ phi.T @ jac[2]).max()         # the reference's tip deflection, m
    bound = (n * (w[0] * dt - abs(np.angle(lam))) + 1.0 - abs(lam) ** n
             + (w[0] * dt) ** 2 / 4.0 + (tip / L) ** 2)
    return err, bound, tr


@pytest.mark.parametrize("start", [0.0, 0.005, 0.0123])
def test_a_hammer_pulse_shorter_than_the_step_keeps_its_first_mode_response(arm, start):
    # 50 N for 1 ms at dt = 10 ms: split at its switch times, the step holds its exact impulse;
    # the first mode (ω₁h = 0.21) then follows the linear solution within the scheme's phase and
    # amplitude error (measured: at most 3.2e-2 of its amplitude over 0.3 s, bound 3.5e-2-4e-2)
    err, bound, tr = _first_mode_error(arm, F, start, 0.01)
    assert np.all(err <= bound), (err.max(), bound[np.argmax(err - bound)])
    assert err.max() > 1e-3           # not a vacuous comparison: the phase error is there


def test_the_first_mode_error_at_small_amplitude_is_second_order_in_the_step(arm):
    # 0.5 N for 1 ms (tip deflection 0.4 mm: the linear range): the error against the linear
    # solution is the discretization's, O(h²) (measured ratio 4.1 from 10 ms to 5 ms)
    e10, b10, _ = _first_mode_error(arm, F / 100.0, 0.0, 0.01)
    e5, _, _ = _first_mode_error(arm, F / 100.0, 0.0, 0.005)
    assert np.all(e10 <= b10)
    assert 3.0 < e10.max() / e5.max() < 5.0


def test_the_first_mode_error_of_sdirk_is_third_order_in_the_step(arm):
    # The same pulse with the default "sdirk": its error falls as h³ (ratio 8 from 10 ms to
    # 5 ms; bound: between 2^2.5 and 2^3.5) and stays within generalized-α's bound
    e10, b10, _ = _first_mode_error(arm, F / 100.0, 0.0, 0.01, integrator="sdirk")
    e5, _, _ = _first_mode_error(arm, F / 100.0, 0.0, 0.005, integrator="sdirk")
    assert np.all(e10 <= b10)
    assert 2**2.5 < e10.max() / e5.max() < 2**3.5


def test_a_plain_function_of_the_same_pulse_is_missed_and_the_run_raises(arm):
    # the samples never see the blow: the response would be zero, so the run ends in an error
    # that names the input, the step and the remedy, with what it computed
    fm, m, w, phi, jac = arm

    def hammer(t, q, v):
        return F if 0.0 <= t < T else np.zeros(3)

    with pytest.warns(InputSwitchWarning), pytest.raises(
            SimulationError, match=r"tip_force changes inside the step \[0, 0\.01\] s.*miss an "
            r"impulse of 0\.5 against the 0 .*Pulse or Schedule.*breakpoints=") as caught:
        fm.simulate(0.3, 0.01, tip_force=hammer, gravity=False, progress=False)
    tr = caught.value.trajectory
    assert tr.times[-1] == pytest.approx(0.3) and not tr.trusted
    eta = (tr.q - fm.q_ref) @ m @ phi[:, 0]
    assert np.abs(eta).max() < 1e-12      # the samples never saw the pulse: missed entirely


def test_a_plain_pulse_at_the_default_step_raises_and_is_called_once_over_time(arm):
    # the same plain hammer with no dt: refused at the end, and not redone: the callback
    # (which may hold state) is never called over the same times twice
    fm = arm[0]
    times: list[float] = []

    def hammer(t, q, v):
        times.append(t)
        return F if 0.0 <= t < T else np.zeros(3)

    with pytest.warns(InputSwitchWarning), pytest.raises(SimulationError,
                                                         match="Pulse or Schedule") as caught:
        fm.simulate(0.3, tip_force=hammer, gravity=False, progress=False)
    tr = caught.value.trajectory
    assert not tr.trusted and tr.info.rtol is None
    # one run: the held sample and the two just inside the ends of each step (the check keeps
    # sampling after the jump, to weigh it against the impulse of the whole run), and the
    # start's two samples, no more
    assert len(times) <= 3 * tr.info.steps + 2
    assert np.all(np.diff(times) >= -0.5 * tr.dt)       # never back by more than a step


@pytest.mark.parametrize("integrator, at", [("implicit", 0.0158824), ("sdirk", 0.015)])
def test_a_plain_pulse_held_over_a_whole_step_raises(arm, integrator, at):
    # a 1 ms pulse around the step's sample (generalized-α: t + h/(1 + ρ∞); SDIRK: the midpoint)
    # is held over the whole 10 ms step: ten times its impulse
    fm = arm[0]
    with pytest.warns(InputSwitchWarning), pytest.raises(
            SimulationError, match=rf"tip_force .* t = 0\.01, {at}, 0\.02 s"):
        fm.simulate(0.05, 0.01, integrator=integrator, gravity=False, progress=False,
                    tip_force=lambda t, q, v: F if at - 5e-4 <= t < at + 5e-4 else 0 * F)


def test_a_switch_of_a_long_input_inside_a_step_is_warned_about_not_refused(arm):
    # a step-on at 0.105 s held on to the end: the step can shift its impulse by at most
    # |F|/10·h = 0.05 N·s of the 0.98 N·s the run gives: warned, the run kept
    fm = arm[0]
    with pytest.warns(InputSwitchWarning, match="tip_force changes inside the step "
                      r"\[0\.1, 0\.11\] s"):
        tr = fm.simulate(0.3, 0.01, gravity=False, progress=False,
                         tip_force=lambda t, q, v: F / 10 if t >= 0.105 else 0 * F)
    assert not tr.trusted and tr.times[-1] == pytest.approx(0.3)


def test_every_jump_of_a_plain_input_is_weighed_not_only_the_first(arm):
    # a small step-on at 5 ms (warned: its switch is misplaced by at most a step), then the
    # hammer blow at 0.1 s, missed between the samples of its step: 0.5 N·s can be missed
    # against the 0.3 N·s the held samples give, so the run ends in an error
    fm = arm[0]
    with pytest.warns(InputSwitchWarning), pytest.raises(SimulationError, match="miss an "
                                                         r"impulse of 0\.51 against the 0\.3"):
        fm.simulate(0.3, 0.01, gravity=False, progress=False,
                    tip_force=lambda t, q, v: (F / 50 if t >= 0.005 else 0 * F)
                    + (F if 0.1 <= t < 0.1 + T else 0 * F))


def test_smooth_and_constant_inputs_are_not_warned_about(arm):
    fm = arm[0]
    with warnings.catch_warnings():
        warnings.simplefilter("error", InputSwitchWarning)
        fm.simulate(0.3, 0.01, tip_force=lambda t, q, v: F * math.sin(2 * math.pi * 5.0 * t),
                    gravity=False, progress=False)
        fm.simulate(0.05, 0.01, tip_force=F, gravity=False, progress=False)


def test_error_controlled_steps_end_on_the_switch_times(arm):
    # without breakpoints the error control sees no change at the samples around a 1 ms pulse
    # inside a step; a Pulse adds its switch times as breakpoints (measured error 7.3e-3 of the
    # amplitude: the geometric nonlinearity the linear reference neglects, (w/L)² = 5.5e-3)
    err, bound, tr = _first_mode_error(arm, F, 0.0123, 0.01, duration=0.06, rtol=1e-3)
    assert err.max() < 0.5 * bound.max()
    assert err.max() < 2e-2


@pytest.mark.parametrize("start", [0.0123, 0.01245])
def test_explicit_steps_split_at_the_switch_times(arm, start):
    # 0.0123 s is 41 steps of 0.3 ms up to rounding: the pulse starts on a step's start (a
    # step sampled just before it lost 0.3 of the impulse); 0.01245 s falls inside a step.
    # Bound: symplectic Euler's O(Ω) amplitude error of the samples, Ω/2, and the geometric
    # terms (w/L)² (measured 3.2e-3 of the amplitude)
    fm, m, w, phi, jac = arm
    dt = 3e-4                                 # below the explicit limit 3.87e-4 s
    tr = fm.simulate(0.03, dt, tip_force=Pulse(F, start, T), integrator="explicit",
                     gravity=False, progress=False)
    p = phi.T @ jac.T @ F
    amp = 2.0 * abs(p[0]) * math.sin(w[0] * T / 2.0) / w[0] ** 2
    ref = _modal(tr.times, start, w, p)
    err = np.abs((tr.q - fm.q_ref) @ m @ phi[:, 0] - ref[:, 0])
    tip = np.abs(ref @ phi.T @ jac[2]).max()
    assert err.max() / amp < w[0] * dt / 2.0 + (tip / L) ** 2


def test_radau_restarts_at_the_switch_times():
    # a two-segment strip: Radau resolves every mode, so only the geometric terms remain
    fm, m, w, phi, jac = _linear_modes(2)
    small = F / 100.0
    tr = fm.simulate(0.05, 0.005, tip_force=Pulse(small, 0.0123, T), integrator="radau",
                     rtol=1e-8, gravity=False, progress=False)
    ref = _modal(tr.times, 0.0123, w, phi.T @ jac.T @ small) @ phi.T
    assert np.abs(tr.q - ref).max() < 1e-3 * np.abs(ref).max()


def test_a_schedule_is_piecewise_constant_and_right_continuous():
    bang = Schedule([0.0, 0.5, 1.0], [2.0, -2.0, 0.0])
    assert [bang(t, None, None) for t in (-0.1, 0.0, 0.49, 0.5, 1.0, 2.0)] == [
        0.0, 2.0, 2.0, -2.0, 0.0, 0.0]
    hammer = Pulse([0.0, 0.0, 50.0], 0.1, 1e-3)
    assert np.array_equal(hammer(0.1005, None, None), [0.0, 0.0, 50.0])
    assert not hammer(0.1011, None, None).any() and not hammer(0.0999, None, None).any()
    assert hammer.switch_times.tolist() == [0.1, 0.1 + 1e-3]


def test_a_schedule_with_more_switches_than_the_step_limit_is_refused_up_front(arm):
    many = Schedule(np.linspace(1e-3, 0.2, 1000), np.zeros((1000, 3)))
    t0 = time.perf_counter()
    with pytest.raises(SpecError, match="switch times.*max_steps"):
        arm[0].simulate(0.3, 0.01, tip_force=many, gravity=False, progress=False,
                        limits=Limits(max_steps=500))
    assert time.perf_counter() - t0 < 10.0


@pytest.mark.parametrize("make, field", [
    (lambda: Schedule([0.5, 0.2], [1.0, 0.0]), "times"),
    (lambda: Schedule([0.1, math.nan], [1.0, 0.0]), "times"),
    (lambda: Schedule([0.1], [1.0, 0.0]), "values"),
    (lambda: Schedule([0.1, 0.2], [[1.0, 2.0], 0.0]), "values"),
    (lambda: Pulse(1.0, 0.0, 0.0), "duration"),
    (lambda: Pulse(1.0, math.inf, 1e-3), "start"),
])
def test_a_bad_schedule_is_refused_naming_the_field(make, field):
    with pytest.raises(SpecError, match=field):
        make()
