"""The converged implicit step and generalized-α on the starts that broke the one-shot step.

References: energy conservation (kinetic + elastic + gravity, no damping), a fine-step solution,
the explicit (symplectic Euler) integrator at its stable step (code independent of the implicit
step), and the analytic spectral radius of Chung & Hulbert's scheme, computed here from their
single-degree-of-freedom recurrence (not from flexchain's code).

Cases (the issue's): (b) the paper arm released straight under gravity; (d) a 1e-4 rad random
start; a step hub torque on the README's lateral link.
"""

from __future__ import annotations

import functools
import sys
import warnings
from pathlib import Path
from typing import Any
import math

import numpy as np
import pytest

import flexchain as fc
from flexchain.errors import UnresolvedModeWarning
import reference_beam as rb
import reference_planar as rp

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))


def _arm(beam: fc.Beam, n: int, **kw) -> fc.FlexModel:
    return fc.build(fc.FlexibleLink(beam, segments=n, tip_mass=0.2, **kw))


def _energy(model: fc.FlexModel, traj: fc.Trajectory) -> np.ndarray:
    return np.array([sum(model.energy(q, v)) for q, v in zip(traj.q, traj.v)])


def _tip_rms(traj: fc.Trajectory, ref: fc.Trajectory) -> float:
    """Tip z RMS difference over the reference's peak tip excursion, on traj's samples."""
    z_ref = np.interp(traj.times, ref.times, ref.tip_positions[:, 2])
    peak = np.abs(ref.tip_positions[:, 2] - ref.tip_positions[0, 2]).max()
    return float(np.sqrt(np.mean((traj.tip_positions[:, 2] - z_ref) ** 2)) / peak)


# -- (b) released straight under gravity -------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("n", [50, 200])
def test_release_under_gravity_accuracy_energy_and_cost(paper_beam: fc.Beam, n: int) -> None:
    model = _arm(paper_beam, n)
    q0 = np.zeros(n)
    # Reference: the trapezoidal converged step at 1.25 ms (second order: its error, ~0.02 % of
    # the peak, is 16x below the 5 ms run's 0.36 %), checked below against energy conservation
    # and, at N = 50, against the explicit integrator (test_fine_reference_...).
    ref = model.simulate(6.0, dt=0.00125, q0=q0, integrator="implicit", rho_inf=1.0, progress=False)
    # The bounds at the default rho_inf 0.7 (measured 1.56 % and 0.40 %; at 0.6 1.75 %
    # and 0.44 %), and the energy of the trapezoidal rule at 5 ms.
    for rho, dt, limit in ((None, 0.01, 0.02), (1.0, 0.005, 0.005), (None, 0.005, 0.005)):
        traj = model.simulate(6.0, dt=dt, q0=q0, integrator="implicit", rho_inf=rho, progress=False)
        err = _tip_rms(traj, ref)
        assert err <= limit, (rho, dt, err)
        if rho == 1.0 and dt == 0.005:
            e = _energy(model, traj)
            kinetic = np.array([model.energy(q, v)[0] for q, v in zip(traj.q, traj.v)])
            # Measured drift 1e-5 of the energy that moves; the bound is the 1 %.
            assert np.abs(e - e[0]).max() <= 0.01 * kinetic.max()
        if dt == 0.01:
            info = traj.info
            assert info.iterations_per_step <= 6.0              # measured 3.24-3.39
            assert info.cuts == 0
        assert traj.info.energy_cuts == 0                       # the energy check never fires
    e_ref = _energy(model, ref)
    k_ref = max(model.energy(q, v)[0] for q, v in zip(ref.q[::50], ref.v[::50]))
    assert np.abs(e_ref - e_ref[0]).max() <= 1e-3 * k_ref


def test_fine_reference_against_the_explicit_integrator(paper_beam: fc.Beam) -> None:
    # The reference of the test above (the converged trapezoidal step at 1.25 ms)
    # against code it does not share: symplectic Euler at half its stability limit, over the
    # first fall (0.3 s, half a period, the largest motion of the run).
    model = _arm(paper_beam, 50)
    q0 = np.zeros(50)
    explicit = model.simulate(0.3, q0=q0, integrator="explicit", progress=False)
    fine = model.simulate(0.3, dt=0.00125, q0=q0, integrator="implicit", rho_inf=1.0, progress=False)
    assert explicit.dt <= 0.5 * model.critical_time_step() * (1 + 1e-9)
    assert _tip_rms(fine, explicit) <= 6e-5                             # measured 3.8e-5


def test_release_under_gravity_against_the_explicit_integrator(paper_beam: fc.Beam) -> None:
    # Independent code: symplectic Euler at a quarter of its stability limit, N = 8, 1 s.
    model = _arm(paper_beam, 8)
    q0 = np.zeros(8)
    ref = model.simulate(1.0, dt=model.critical_time_step() / 8, q0=q0,
                         integrator="explicit", progress=False)
    for rho in (1.0, None):
        traj = model.simulate(1.0, dt=0.005, q0=q0, integrator="implicit", rho_inf=rho, progress=False)
        assert _tip_rms(traj, ref) <= 0.005


# -- (d) a rough random start ------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("n", [50, 200])
def test_random_start_does_not_gain_energy(paper_beam: fc.Beam, n: int) -> None:
    model = _arm(paper_beam, n)
    q0 = 1e-4 * np.random.default_rng(0).standard_normal(n)
    traj = model.simulate(3.0, dt=0.01, q0=q0, progress=False)            # default settings
    e = _energy(model, traj)
    sag = model.static_equilibrium()
    usable = e[0] - sum(model.energy(sag.q, np.zeros(n)))
    assert usable > 0
    # Measured at the default rho_inf 0.7: 0.000 % (N = 50, no energy cut) and 0.023 % (N = 200,
    # 2 energy cuts) of the usable energy; the bound is 1 %.
    assert e.max() - e[0] <= 0.01 * usable
    assert np.isfinite(traj.q).all() and traj.times[-1] == pytest.approx(3.0)
    # The energy check is not what holds it: the scheme alone (energy_tol=None) stays within the
    # issue's 1 % too (measured 0.000 % and 0.23 %; seeds 1-3 at N = 200: 0.71-0.98 %).
    bare = model.simulate(3.0, dt=0.01, q0=q0, energy_tol=None, progress=False)
    assert bare.info.energy_cuts == 0
    assert _energy(model, bare).max() - e[0] <= 0.01 * usable


# -- generalized-α: accuracy on the resolved mode, damping at the Nyquist frequency -------------
def _chung_hulbert_radius(rho_inf: float, omega_h: float) -> float:
    """Spectral radius of Chung & Hulbert's (1993) scheme on x'' + ω² x = 0, from their
    recurrence for (x, h·v, h²·a) written out here."""
    am = (2 * rho_inf - 1) / (rho_inf + 1)
    af = rho_inf / (rho_inf + 1)
    g = 0.5 - am + af
    b = 0.25 * (1 - am + af) ** 2
    w2 = omega_h**2
    # (1 - am) a1 + am a0 + w2 [(1 - af) x1 + af x0] = 0, x1 = x0 + d0 + (1/2 - b) a0 + b a1,
    # d1 = d0 + (1 - g) a0 + g a1  (d = h v, a = h² a): solve for a1, then x1, d1.
    lhs = np.array([[1 - am + w2 * (1 - af) * b]])
    # a1 = -(am a0 + w2[(1-af)(x0 + d0 + (1/2-b) a0) + af x0]) / lhs
    rows = []
    for x0, d0, a0 in np.eye(3):
        a1 = -(am * a0 + w2 * ((1 - af) * (x0 + d0 + (0.5 - b) * a0) + af * x0)) / lhs[0, 0]
        x1 = x0 + d0 + (0.5 - b) * a0 + b * a1
        d1 = d0 + (1 - g) * a0 + g * a1
        rows.append((x1, d1, a1))
    amp = np.array(rows).T
    return float(np.abs(np.linalg.eigvals(amp)).max())


def test_chung_hulbert_reference_limits() -> None:
    # The recurrence above has the published limits: ρ(∞) = ρ∞, trapezoidal rule undamped.
    for r in (0.0, 0.5, 0.8, 1.0):
        assert _chung_hulbert_radius(r, 1e9) == pytest.approx(r, abs=1e-3)
    assert _chung_hulbert_radius(1.0, math.pi) == pytest.approx(1.0, abs=1e-12)


def test_rho_08_keeps_the_first_mode(paper_beam: fc.Beam) -> None:
    model = _arm(paper_beam, 50)
    eq = model.static_equilibrium()
    md = model.modes(1, about=eq)
    period = md.periods[0]
    traj = model.simulate(10 * period, dt=0.01, q0=eq.q + 0.005 * md.shapes[:, 0],
                          integrator="implicit", rho_inf=0.8, progress=False)
    z = traj.tip_positions[:, 2] - eq.tip_position[2]
    s = np.sign(z)
    i = np.flatnonzero((s[:-1] < 0) & (s[1:] >= 0))
    crossings = traj.times[i] - z[i] * (traj.times[i + 1] - traj.times[i]) / (z[i + 1] - z[i])
    assert np.diff(crossings).mean() == pytest.approx(period, rel=0.01)
    k = np.flatnonzero((z[1:-1] > z[:-2]) & (z[1:-1] >= z[2:])) + 1
    assert len(k) >= 9
    assert z[k[-1]] == pytest.approx(z[k[0]], rel=0.01)


@pytest.mark.parametrize("rho", [0.5, 0.8])
def test_nyquist_mode_loses_what_the_spectral_radius_predicts(paper_beam: fc.Beam,
                                                              rho: float) -> None:
    # Small motion along the third mode about the straight shape (no gravity: linear), with
    # the step chosen so that this mode sits at the Nyquist frequency 1/(2 dt), ω h = π.
    model = _arm(paper_beam, 30)
    md = model.modes(3, gravity=False)
    omega = md.omegas[2]
    dt = math.pi / omega
    shape = md.shapes[:, 2]
    steps = 20
    traj = model.simulate(steps * dt, dt=dt, q0=1e-6 * shape / np.abs(shape).max(),
                          integrator="implicit", rho_inf=rho, gravity=False, progress=False)
    eom = model.equations_of_motion(model.neutral(), np.zeros(model.nv), gravity=False)
    eta = traj.q @ (eom.M @ shape)                                      # modal coordinate
    # Fit the recurrence η[n+1] = c1 η[n] + c2 η[n-1] + c3 η[n-2] of a 3-stage scheme, and take
    # the largest modulus of its characteristic roots.
    rows = np.column_stack([eta[2:-1], eta[1:-2], eta[:-3]])
    c = np.linalg.lstsq(rows, eta[3:], rcond=None)[0]
    measured = float(np.abs(np.roots([1.0, -c[0], -c[1], -c[2]])).max())
    # The energy check allows the scheme's own step-to-step energy swing (linear_gain): it must
    # not cut these steps, whose gains are the scheme's, not a spurious root's.
    assert traj.info.energy_cuts == 0
    predicted = _chung_hulbert_radius(rho, math.pi)
    assert predicted < 1.0
    assert 1.0 - measured == pytest.approx(1.0 - predicted, rel=0.10)


# -- inputs sampled consistently: a step hub torque --------------------------------------------
def _lateral_link(n: int) -> fc.FlexibleLink:
    return fc.FlexibleLink(fc.Beam.rectangular(0.5, 0.001, 0.08, 200e9, 7850.0), segments=n,
                           plane="lateral", hub=fc.Hub(inertia=5e-3, axis="z"))


def _hub_momentum(n: int, q: np.ndarray, v: np.ndarray) -> float:
    """Angular momentum about the hub axis of ``_lateral_link(n)``, M(q)[0]·v (kg·m²/s), from
    the independent planar chain of tests/reference_planar.py (not ``fc.chain.chain.planar_matrices``)."""
    chain = rp.straight_chain(0.5, 0.0, 7850.0 * 0.001 * 0.08, n, "hencky",
                              lambda m, l: rb.box_inertia(m, l, 0.001, 0.08)[2],
                              hub_inertia=5e-3)
    return float(chain.mass_matrix(q)[0] @ v)


def _step_torque(t, q, v):
    return 0.05 * (t < 0.2)


@functools.lru_cache(maxsize=None)
def _step_torque_reference() -> tuple[fc.FlexModel, fc.Trajectory]:
    # Independent reference: the explicit integrator at a quarter of its stability limit (it
    # samples τ at the start of each of its ~1e5 steps: a negligible impulse error).
    model = fc.build(_lateral_link(20))
    ref = model.simulate(1.0, dt=model.critical_time_step() / 4, torque=_step_torque,
                         gravity=False, integrator="explicit", progress=False)
    return model, ref


@pytest.mark.parametrize("rho, dt", [(1.0, 0.01), (0.8, 0.01), (None, 0.01), (None, 0.005),
                                     (0.0, 0.0025)])
def test_step_hub_torque_keeps_its_impulse(rho: float | None, dt: float) -> None:
    model, ref = _step_torque_reference()
    # Hub angle at 1 s, measured: rho_inf = 1: -0.33 % at 10 ms; 0.8: -0.38 % at 10 ms; the
    # default 0.7: -0.45 % at 10 ms, +0.04 % at 5 ms; 0: -0.02 % at 2.5 ms. The bound is the
    # issue's 0.5 %.
    traj = model.simulate(1.0, dt=dt, torque=_step_torque, gravity=False, integrator="implicit", rho_inf=rho,
                          progress=False)
    assert traj.q[-1, 0] == pytest.approx(ref.q[-1, 0], rel=0.005)
    # The whole impulse, 0.05 N·m × 0.2 s, is in the angular momentum about the hub axis,
    # M(q)[0]·v at the end state, at every rho_inf (measured within 2.0e-6 here and below with
    # the independent planar M(q); bound 5e-6).
    assert _hub_momentum(20, traj.q[-1], traj.v[-1]) == pytest.approx(0.05 * 0.2, rel=5e-6)


@pytest.mark.parametrize("rho, bound", [(0.6, 0.0075), (0.0, 0.03)])
def test_step_hub_torque_at_10_ms_with_numerical_damping(rho: float, bound: float) -> None:
    # At dt = 10 ms the second mode (20 Hz) has 5 steps per period; rho_inf < 1 damps it, and its
    # share of the hub angle at 1 s goes with it: measured -0.62 % (rho_inf = 0.6, the default
    # until the energy check made 0.7 safe on the random starts) and -2.6 % (rho_inf = 0), while
    # the impulse stays exact (above). The 0.5 % at 1 s and 10 ms holds for
    # rho_inf >= 0.7 (-0.45 %, the default: the test above; 0.65: -0.52 %); below it this checks
    # the measured value + 20 % (benchmarks/bench_dynamics_rho.py).
    model, ref = _step_torque_reference()
    traj = model.simulate(1.0, dt=0.01, torque=_step_torque, gravity=False, integrator="implicit", rho_inf=rho,
                          progress=False)
    assert traj.q[-1, 0] == pytest.approx(ref.q[-1, 0], rel=bound)
    assert _hub_momentum(20, traj.q[-1], traj.v[-1]) == pytest.approx(0.05 * 0.2, rel=5e-6)


@pytest.mark.parametrize("rho, dt, bound", [(1.0, 0.01, 0.0073), (None, 0.01, 0.0082),
                                            (0.6, 0.01, 0.0091), (1.0, 0.005, 0.0020),
                                            (None, 0.005, 0.0022)])
def test_step_hub_torque_hub_angle_over_the_whole_second(rho: float | None, dt: float,
                                                          bound: float) -> None:
    # The 0.5 % is on the hub angle at 1 s; that is one sample of an error which
    # oscillates with the first mode (3.3 Hz): at 10 ms it swings over 2.9 % (rho_inf = 1) to
    # 3.6 % (0.6) of the hub angle within the last 0.2 s, so the value at 1 s depends on where
    # the phase error of the vibration happens to sit. What this checks is the RMS hub-angle
    # error over [0, 1] s over the largest hub angle, against the explicit reference: measured
    # 0.61 % (rho_inf = 1), 0.69 % (default 0.7) and 0.76 % (0.6) at 10 ms, 0.16 % and 0.18 %
    # at 5 ms (second order); the bounds are measured + 20 %. The 0.5 % holds at 5 ms at
    # every rho_inf, at 10 ms for no rho_inf (the first mode's phase error, not the damping,
    # dominates).
    model, ref = _step_torque_reference()
    traj = model.simulate(1.0, dt=dt, torque=_step_torque, gravity=False, integrator="implicit", rho_inf=rho,
                          progress=False)
    hub_ref = np.interp(traj.times, ref.times, ref.q[:, 0])
    err = np.sqrt(np.mean((traj.q[:, 0] - hub_ref) ** 2)) / np.abs(ref.q[:, 0]).max()
    assert err <= bound


@pytest.mark.parametrize("rho", [0.0, 0.6, 1.0])
def test_inputs_are_sampled_at_the_schemes_intermediate_time(rho: float) -> None:
    # Chung–Hulbert balance the forces at t_{n+1-α_f} = tₙ + (1 − α_f) h, α_f = ρ∞/(1 + ρ∞).
    model = fc.build(_lateral_link(3))
    calls: list[float] = []

    def torque(t, q, v):
        calls.append(t)
        return 0.01 * math.sin(3.0 * t)

    h = 0.01
    model.simulate(0.05, dt=h, torque=torque, gravity=False, integrator="implicit", rho_inf=rho,
                   progress=False)
    alpha_f = rho / (1.0 + rho)
    expected = (np.arange(5) + 1.0 - alpha_f) * h
    # (ρ∞ = 0 samples 1e-6·h inside the step, so a switch on its end belongs to the next.)
    # Besides, a plain function is sampled 1e-6·h inside both ends of each step, to warn of a
    # change inside it (flexchain.analysis.schedules.SwitchWatch).
    checks = np.concatenate([np.arange(5) * h + 1e-6 * h, (np.arange(5) + 1.0) * h - 1e-6 * h])
    times = np.array(sorted(set(calls)))

    def met(x, ref, tol):
        return np.abs(np.asarray(x)[:, None] - np.asarray(ref)[None, :]).min(axis=1) <= tol

    assert met(expected, times, 1.01e-6 * h).all()
    assert (met(times, expected, 1.01e-6 * h) | met(times, checks, 1e-12)).all()


# -- error-controlled steps -------------------------------------------------------------------
def _tip_rms_3d(traj: fc.Trajectory, ref: fc.Trajectory) -> float:
    """RMS over traj's samples of the tip's 3-D distance to the reference, over the reference's
    peak tip excursion max |tip − tip(0)|."""
    z_ref = np.stack([np.interp(traj.times, ref.times, ref.tip_positions[:, j])
                      for j in range(3)], axis=1)
    peak = np.linalg.norm(ref.tip_positions - ref.tip_positions[0], axis=1).max()
    dist = np.linalg.norm(traj.tip_positions - z_ref, axis=1)
    return float(np.sqrt(np.mean(dist**2)) / peak)


def _slew() -> tuple[fc.FlexModel, float, Any]:
    """The lateral link (N = 10) on its hub and the bang-bang torque (N·m) of a 90° rest-to-rest
    slew in 1 s: ±τ0 = 4 J π/2 for 0.5 s each (J: the straight arm's inertia about the hub axis,
    kg·m²), then 0."""
    link = _lateral_link(10)
    model = fc.build(link)
    inertia = float(fc.chain.chain.planar_matrices(link, hub=True)[0][0, 0])
    tau0 = 4.0 * inertia * (math.pi / 2)

    def torque(t: float, q: np.ndarray, v: np.ndarray) -> float:
        return tau0 if t < 0.5 else (-tau0 if t < 1.0 else 0.0)

    return model, tau0, torque


def test_rtol_slew_keeps_its_tolerance_on_the_tip() -> None:
    # Case (c) of the issue on a cheaper model: a 90° rest-to-rest bang-bang slew of the
    # lateral link (N = 10) in 1 s, then 1 s of residual vibration. Reference: the explicit
    # integrator at a quarter of its stability limit (independent code). The tip error is the
    # 3-D distance: at the end of the slew the link points along y and vibrates along x. (This
    # test compared the y coordinate alone until 2026-12-15, which misses that vibration: there
    # the error was 0.08 × rtol and a fixed step of the same work 1.46× less accurate; on the
    # tip's distance the fixed step is the more accurate one, see below.)
    model, tau0, torque = _slew()
    kw = dict(torque=torque, gravity=False, progress=False)
    ref = model.simulate(2.0, dt=model.critical_time_step() / 4, integrator="explicit", **kw)
    rtol = 1e-3
    adaptive = model.simulate(2.0, dt=0.01, rtol=rtol, breakpoints=(0.5, 1.0), **kw)
    err = _tip_rms_3d(adaptive, ref)
    assert err <= 3 * rtol                                  # measured 0.62 × rtol
    work = adaptive.info.steps + adaptive.info.rejected          # measured 643
    # A fixed step on the switching grid (dt = 0.5 s / m) with at least as many steps: on the
    # tip's distance it is MORE accurate than the error control (measured its error 0.886× this
    # one's; 0.87× over the residual vibration, [1, 2] s): the error control does not win here
    # (benchmarks/bench_dynamics_steps.py --equal). Bound: it stays within 0.8×, so that a change that
    # makes the error control worse on the slew is caught.
    m = math.ceil(work / 4)
    fixed = model.simulate(2.0, dt=0.5 / m, **kw)
    assert fixed.info.steps >= work
    assert _tip_rms_3d(fixed, ref) >= 0.8 * err
    # Without the switching times the error control finds the jumps inside its trial steps and
    # ends the steps on them: the same steps and error as with breakpoints (measured 0.616 ×
    # rtol at 1e-3, 3.51 × at 1e-4, at the cost of one extra trial step per jump; before it did
    # so, 2026-12-15: 0.96 × and 51 × rtol, the switches fell inside steps). At 1e-4 the error
    # is that of the controller with breakpoints too, above 3 × rtol (README: up to 5.6 × at
    # 1e-4); bound 4 × rtol (measured + 14 %).
    blind = model.simulate(2.0, dt=0.01, rtol=rtol, **kw)
    assert _tip_rms_3d(blind, ref) <= 3 * rtol
    assert blind.info.jumps == 2
    assert blind.info.steps == adaptive.info.steps
    assert _tip_rms_3d(blind, ref) == pytest.approx(err, rel=1e-6)
    tight = model.simulate(2.0, dt=0.01, rtol=rtol / 10, breakpoints=(0.5, 1.0), **kw)
    blind = model.simulate(2.0, dt=0.01, rtol=rtol / 10, **kw)
    assert blind.info.jumps == 2
    assert _tip_rms_3d(blind, ref) == pytest.approx(_tip_rms_3d(tight, ref), rel=1e-6)
    assert _tip_rms_3d(blind, ref) <= 4 * rtol / 10


def _slew_momentum_error(traj: fc.Trajectory, tau0: float, lead: float = 0.0) -> float:
    """Largest |h − ∫τ dt| over the samples of a slew of the N = 10 link (``_slew``'s bang-bang
    torque, starting at ``lead`` s), over the peak momentum τ0/2: for the free hub with elastic
    joints and no gravity the angular momentum about the hub axis obeys dh/dt = τ exactly."""
    t = np.clip(traj.times - lead, 0.0, None)
    expected = tau0 * np.where(t < 0.5, t, np.where(t < 1.0, 1.0 - t, 0.0))
    h = np.array([_hub_momentum(10, q, v) for q, v in zip(traj.q, traj.v)])
    return float(np.abs(h - expected).max() / (tau0 * 0.5))


@pytest.mark.parametrize("rho", [None, 0.0, 1.0])
def test_rtol_without_breakpoints_keeps_the_impulse_of_a_bang_bang_torque(rho: float | None
                                                                           ) -> None:
    # The slew above at rtol 1e-4 without breakpoints. For the free hub with elastic joints
    # (no gravity) the angular momentum about the hub axis obeys dh/dt = τ exactly, so
    # h(t) = ∫τ dt: τ0·t up to 0.5 s, τ0·(1 − t) up to 1 s, 0 after. Holding a torque sampled
    # on the wrong side of a switch inside a step of length h misses up to 2τ0·h of it: measured
    # before the jumps were located, 2026-12-15, 3.2e-3 of the peak τ0/2 (default rho_inf,
    # rtol 1e-4). Measured now (M(q) from the independent planar chain): 3.0e-7 (default),
    # 6.4e-7 (rho_inf = 0), 3.6e-7 (1) over every output sample; bound 1e-6.
    model, tau0, torque = _slew()
    traj = model.simulate(2.0, dt=0.01, rtol=1e-4, torque=torque, gravity=False, integrator="implicit", rho_inf=rho,
                          progress=False)
    assert _slew_momentum_error(traj, tau0) <= 1e-6
    assert traj.info.jumps == 2


@pytest.mark.parametrize("breakpoints", [True, False])
def test_rtol_keeps_the_impulse_after_a_quiet_lead_in(breakpoints: bool) -> None:
    # The slew after 0.5 s at rest: the steps grow to their cap (38 ms) while nothing moves, so
    # the first trial after the torque starts is rejected and retried from the same state. The
    # retry used to compare the inputs with the rejected trial's (unchanged) instead of with
    # those the state was computed under, and started from the acceleration without the torque:
    # the hub's momentum ∫τ dt was off by 2.5e-4 of its peak at rtol 1e-4 (8.7e-4 at 1e-3;
    # found by a review, 2026-12-15), the tip error 2.3× rtol where the run without the lead-in
    # reads 0.62×. Measured now: 2.5e-7 with or without the breakpoints (1.7e-6 at 1e-3);
    # bound 1e-6.
    model, tau0, _ = _slew()
    lead = 0.5

    def torque(t: float, q: np.ndarray, v: np.ndarray) -> float:
        return 0.0 if t < lead else (tau0 if t < lead + 0.5 else (-tau0 if t < lead + 1.0 else 0.0))

    traj = model.simulate(2.5, dt=0.01, rtol=1e-4, torque=torque, gravity=False, progress=False,
                          breakpoints=(lead, lead + 0.5, lead + 1.0) if breakpoints else None)
    assert traj.info.rejected >= 1                     # the retry this test is about
    assert _slew_momentum_error(traj, tau0, lead) <= 1e-6


@pytest.mark.parametrize("breakpoints", [True, False])
def test_rtol_keeps_the_impulse_of_a_pulse_inside_the_first_step(breakpoints: bool) -> None:
    # A 1 ms torque pulse from t = 0, shorter than the first step (5.1 ms): the first trial
    # holds the pulse but used to start from the acceleration sampled for the first step's
    # guess, without it (the start acceleration was not resampled at t = 0): 12.1 % of the
    # pulse's impulse τ0 · 1 ms was lost (found by a review, 2026-12-15). Measured now:
    # 1.6e-9 / 1.8e-9 of it (with / without the breakpoint); bound 1e-6.
    model, tau0, _ = _slew()

    def torque(t: float, q: np.ndarray, v: np.ndarray) -> float:
        return tau0 if t < 1e-3 else 0.0

    traj = model.simulate(0.5, dt=0.01, rtol=1e-4, torque=torque, gravity=False,
                          breakpoints=(1e-3,) if breakpoints else None, progress=False)
    after = traj.times > 2e-3
    h = np.array([_hub_momentum(10, q, v) for q, v in zip(traj.q[after], traj.v[after])])
    assert np.abs(h - tau0 * 1e-3).max() <= 1e-6 * (tau0 * 1e-3)


def test_rtol_finds_a_jump_of_the_tip_force_and_not_of_smooth_inputs() -> None:
    # A tip force switched off at 0.3 s: without breakpoints the error control locates the jump
    # (one extra trial step) and then takes the steps of a run given the breakpoint, so its
    # error against the explicit reference is the same (measured 0.237 × rtol at 1e-3 and
    # 0.919 × at 1e-4, N = 10).
    model = fc.build(_lateral_link(10))

    def force(t, q, v):
        return (0.0, 0.3 if t < 0.3 else 0.0, 0.0)

    kw = dict(tip_force=force, gravity=False, progress=False)
    ref = model.simulate(1.0, dt=model.critical_time_step() / 4, integrator="explicit", **kw)
    blind = model.simulate(1.0, dt=0.01, rtol=1e-4, **kw)
    given = model.simulate(1.0, dt=0.01, rtol=1e-4, breakpoints=(0.3,), **kw)
    assert blind.info.jumps == 1 and given.info.jumps == 0
    assert blind.info.steps == given.info.steps
    assert _tip_rms_3d(blind, ref) == pytest.approx(_tip_rms_3d(given, ref), rel=1e-6)
    assert _tip_rms_3d(blind, ref) <= 3e-4
    # Smooth inputs (torque and tip force, up to 3.1 × the first mode's frequency): no jump is
    # found, for the sample inside the step (default rho_inf) and at its end (rho_inf = 0).
    w1 = model.modes(1, actuated="locked").omegas[0]
    for rho in (None, 0.0):
        smooth = model.simulate(
            2.0, dt=0.01, rtol=1e-4, integrator="implicit", rho_inf=rho, gravity=False, progress=False,
            torque=lambda t, q, v: 0.02 * math.sin(w1 * t) + 0.01 * math.sin(3.1 * w1 * t),
            tip_force=lambda t, q, v: (0.0, 0.3 * math.sin(2 * w1 * t), 0.0))
        assert smooth.info.jumps == 0


def test_rtol_release_under_gravity(paper_beam: fc.Beam) -> None:
    # Case (b) of the issue (released straight under gravity) at N = 10 over 2 s (3.4 periods),
    # against the explicit integrator at a quarter of its stability limit. (N = 50 and 200 over
    # 6 s: benchmarks/bench_dynamics.py.)
    model = _arm(paper_beam, 10)
    q0 = np.zeros(10)
    ref = model.simulate(2.0, dt=model.critical_time_step() / 4, q0=q0, integrator="explicit",
                         progress=False)
    rtol = 1e-3
    traj = model.simulate(2.0, integrator="implicit", dt=0.02, q0=q0, rtol=rtol, progress=False)
    np.testing.assert_allclose(np.diff(traj.times), 0.02, rtol=1e-9)    # the output grid
    assert traj.times[-1] == pytest.approx(2.0)
    err = _tip_rms(traj, ref)
    assert err <= 3 * rtol                                              # measured 0.65 × rtol
    assert traj.info.steps > 0 and traj.info.rejected >= 0
    # A tenth of the tolerance: the global error of a second-order step under local error
    # control falls as rtol^(2/3) (4.6×); measured 2.2× (0.029 % against the explicit run).
    tighter = model.simulate(2.0, integrator="implicit", dt=0.02, q0=q0, rtol=rtol / 10, progress=False)
    assert _tip_rms(tighter, ref) < err / 2
    assert tighter.info.steps > traj.info.steps
    # The local estimate of a resolved vibration oscillates with its phase; the controller
    # (growth capped at 1.2 per step, deadband, safety 0.8) does not chase it into rejections:
    # measured 4 rejected of 887 and 4 of 2297 steps (0.45 %, 0.17 %; the previous controller,
    # growth up to 2 and safety 0.9: 47 of 699 and 28 of 1819, 6.7 % and 1.5 %). Bound 1 %.
    for run in (traj, tighter):
        assert run.info.rejected <= 0.01 * run.info.steps


def test_rtol_converges_on_a_soft_strip_released_straight() -> None:
    # A smooth start (no warning: its vibration energy lies in the resolved modes) whose large
    # swing puts a few per cent of it into the higher modes: the error control must follow
    # them from the first step on. Reference: the independent integrator of
    # benchmarks/reference_dynamics.py (DOP853 at 1e-10 on its own reading of the URDF). The
    # deflection's RMS error stays within 3 × rtol at 1e-4 (measured 0.001 %, 0.1 × rtol) and
    # falls with the tolerance (measured 25× from 1e-3 to 1e-4; the local error control of a
    # third-order step gives about 10×, bound 5×). When the first step was accepted as it was
    # (a relaxation step, now kept for rough starts) the error stalled at 0.12 % for either rtol.
    import reference_dynamics as rd
    import vibration_metrics as vm
    link = fc.FlexibleLink(fc.Beam.rectangular(0.3, 0.02, 0.005, 5e6, 1100.0), segments=10)
    chain = rd.read_chain(fc.urdf_string(link))
    ref = rd.simulate(chain, np.linspace(0.0, 1.0, 1001), chain.q_ref, gravity=True,
                      rtol=1e-10, atol=1e-12)
    model = fc.build(link)
    errors = []
    for rtol in (1e-3, 1e-4):
        with warnings.catch_warnings():
            warnings.simplefilter("error", UnresolvedModeWarning)
            traj = model.simulate(1.0, rtol=rtol, progress=False)
        d = vm.deflection(chain, traj.q)
        d_ref = vm.deflection(chain, ref.at(traj.times)[0])
        errors.append(vm.rms(d - d_ref) / vm.rms(d_ref))
    assert errors[1] <= 3 * 1e-4
    assert errors[1] < errors[0] / 5


def test_rtol_output_is_interpolated_consistently(paper_beam: fc.Beam) -> None:
    # Between its own steps the output follows the Hermite cubic of the step's end values: on
    # the first-mode vibration it matches a fixed fine-step run to the error-control level.
    model = _arm(paper_beam, 10)
    eq = model.static_equilibrium()
    md = model.modes(1, about=eq)
    q0 = eq.q + 0.01 * md.shapes[:, 0]
    out_dt = md.periods[0] / 37                                          # off any step grid
    traj = model.simulate(md.periods[0], dt=out_dt, q0=q0, rtol=1e-5, progress=False)
    fine = model.simulate(md.periods[0], dt=md.periods[0] / 3700, q0=q0, integrator="implicit", rho_inf=1.0,
                          progress=False)
    amp = np.abs(fine.q - eq.q).max()
    assert np.abs(traj.q - fine.q[::100]).max() <= 1e-3 * amp



# -- initial states, messages, tiny models -----------------------------------------------------
def test_initial_state_past_pi_is_refused(paper_beam: fc.Beam) -> None:
    model = _arm(paper_beam, 5)
    q0 = np.zeros(5)
    q0[2] = 3.5
    with pytest.raises(fc.errors.SpecError, match=r"q0.*π"):
        model.simulate(0.1, q0=q0, progress=False)
    q0[2] = math.nan
    with pytest.raises(fc.FlexchainError, match="q0"):
        model.simulate(0.1, q0=q0, progress=False)


def test_bad_rho_and_rtol(paper_beam: fc.Beam) -> None:
    model = _arm(paper_beam, 5)
    for bad in (-0.1, 1.5, "x"):
        with pytest.raises(fc.errors.SpecError, match="rho_inf"):
            model.simulate(0.1, integrator="implicit", rho_inf=bad, progress=False)
    with pytest.raises(fc.errors.SpecError, match="rho_inf"):
        model.simulate(0.1, integrator="explicit", rho_inf=0.5, progress=False)
    for bad in (0.0, -1e-3, 2.0):
        with pytest.raises(fc.errors.SpecError, match="rtol"):
            model.simulate(0.1, rtol=bad, progress=False)
    # the explicit integrator has no error control: rtol/atol are refused, not ignored
    for name in ("rtol", "atol"):
        with pytest.raises(fc.errors.SpecError, match=f"{name} = .*explicit integrator takes fixed"):
            model.simulate(0.1, integrator="explicit", progress=False, **{name: 1e-3})
    with pytest.raises(fc.errors.SpecError, match="breakpoints"):
        model.simulate(0.1, breakpoints=[0.05], progress=False)       # fixed steps: refused
    for bad in ([math.nan], [[0.1, 0.2]], "x"):
        with pytest.raises(fc.errors.SpecError, match="breakpoints"):
            model.simulate(0.1, rtol=1e-3, breakpoints=bad, progress=False)


def test_blow_up_message_points_to_what_works(paper_beam: fc.Beam) -> None:
    # One Newton-free iteration and no step cutting cannot converge a 0.3 s step of a released
    # arm: the error must say so and suggest what works.
    model = _arm(paper_beam, 10)
    with pytest.raises(fc.errors.SimulationError) as info:
        model.simulate(1.0, integrator="implicit", dt=0.3, q0=np.zeros(10), max_newton=1, newton_tol=1e-14,
                       progress=False)
    text = str(info.value)
    assert "smaller dt" in text and "rtol=" in text and "rho_inf" in text


def test_single_segment(paper_beam: fc.Beam) -> None:
    model = _arm(paper_beam, 1)
    md = model.modes()
    # One spring k = EI/(L/2)... checked against the model's own 1-DOF frequency √(k_eff/J).
    eom = model.equations_of_motion(model.neutral(), np.zeros(1), gravity=False)
    assert md.omegas[0] == pytest.approx(math.sqrt(eom.K[0, 0] / eom.M[0, 0]), rel=1e-9)
    lin = model.linearize()
    assert lin.A.shape == (2, 2)
    traj = model.simulate(0.5, dt=0.01, progress=False, gravity=False, q0=np.array([0.01]))
    z = traj.q[:, 0]
    assert np.isfinite(z).all() and np.abs(z).max() <= 0.01 * (1 + 1e-6)
