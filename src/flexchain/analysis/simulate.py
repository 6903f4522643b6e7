"""Time simulation of a FlexModel: converged implicit generalized-α, explicit, scipy's stiff solvers.

The springs make the equations stiff: the short end pieces vibrate fast and ω_max grows like N²,
so an explicit step must stay below 2/ω_max (:meth:`FlexModel.critical_time_step`). Integrators:

``"implicit"`` (default)
    Generalized-α (Chung–Hulbert, spectral radius ``rho_inf``, default :data:`DEFAULT_RHO_INF`),
    every step solved to convergence on the full nonlinear equations with an O(N) iteration
    preconditioned by the effective-mass ABA (springs and dampers through ``model.armature``),
    falling back to Newton with the full tangent and to step cutting when it stalls
    (:mod:`flexchain.analysis.integrators`). Second order; ``rho_inf = 1`` is the trapezoidal rule (no
    numerical damping), ``rho_inf < 1`` damps the modes a step does not resolve (ωh ≫ 1) towards
    ``rho_inf`` per step. Fixed steps (``dt``) or error-controlled steps (``rtol``).
``"newmark"``
    The same step with Newton's method (``pin.computeABADerivatives``: O(N²) per iteration and an
    O(N³) solve) at every iteration, ``rho_inf = 1`` by default: the expensive reference.
``"explicit"``
    Semi-implicit (symplectic) Euler: v += h·a(q, v); q += h·v. First order, cheap, stable only
    for h < 2/ω_max.
``"radau"``, ``"bdf"``
    scipy's error-controlled stiff solvers (``solve_ivp``) with the analytic Jacobian from
    ``pin.computeABADerivatives``. Their dense Jacobian and error control that follows every
    undamped fast mode make them slow (seconds per simulated 0.1 s at N = 50): they are
    independent references for short runs of small or damped models, not production solvers.

Inputs (torques, tip wrenches) are sampled by the implicit integrators once per step, at the
scheme's intermediate time tₙ + (1 − α_f)h (Chung–Hulbert's t_{n+1−α_f}; the midpoint for
ρ∞ = 1), and held over it (see :class:`_Held`): a step input keeps its impulse.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Callable

import numpy as np
import pinocchio as pin

from flexchain.validation import boolean, positive, vector
from flexchain.analysis.energy_guard import ENERGY_TOL, EnergyGuard
from flexchain.errors import InputShapeError, SimulationError, SpecError
from flexchain.analysis.integrators import GeneralizedAlpha, StepSolver, StepState, derivatives
from flexchain.analysis.horizon import tolerance_factor
from flexchain.analysis.trajectory import Trajectory

if TYPE_CHECKING:  # pragma: no cover
    from flexchain.model.core import ChainModel

__all__ = ["simulate", "INTEGRATORS", "DEFAULT_RHO_INF"]

INTEGRATORS = ("implicit", "newmark", "explicit", "radau", "bdf")
#: Default spectral radius of "implicit": the lightest numerical damping measured to meet every
#: target of issue 8 at dt = 10 ms (a step hub torque's hub angle at 1 s within 0.5 %: -0.45 %,
#: where 0.6 damps the hub link's second mode to -0.62 %; the 1e-4 rad random starts, N = 50 and
#: 200, within 1 % of the usable energy: at most 0.11 % with the energy check (0-3 energy cuts
#: per 3 s), 0.98 % without it, where 0.75 and 0.8 need the check: 1.0-2.7 % and 3.2-8.1 %
#: without). See the README's Integrators paragraph and benchmarks/RESULTS.md, Dynamics.
DEFAULT_RHO_INF = 0.7
#: Defaults of the implicit step's convergence options (rad; iterations of each kind).
NEWTON_TOL, MAX_NEWTON = 1e-10, 20
#: Default number of steps per first-mode period for the fixed-step implicit integrators.
STEPS_PER_PERIOD = 60
#: The local error tolerance is this fraction of rtol of the motion's size (with ``horizon``,
#: times the weight of flexchain.analysis.horizon), so that the tip RMS error of the dynamics issue's runs
#: (a few first-mode periods) stays within ~3× rtol at rtol 1e-3 (measured 0.5–2.6×; up to 5.6×
#: at 1e-4: benchmarks/bench_dynamics_steps.py, benchmarks/RESULTS.md).
LOCAL_SAFETY = 0.015
#: Error-controlled steps look for a jump of the inputs inside a step (and end the step on it)
#: when the error that holding the inputs over the step can leave exceeds this fraction of the
#: local tolerance (the held value's defect against the inputs at both ends of the step).
JUMP_TRIGGER = 0.01
#: Most samples kept by default (longer runs record every k-th step).
MAX_SAMPLES = 20_000

Forcing = Callable[[float, np.ndarray, np.ndarray], Any]


class _Inputs:
    """Applied torques and tip wrench as functions of (t, q, v), checked once."""

    def __init__(self, fm: "ChainModel", torque: Any, tip_wrench: Any) -> None:
        self.fm = fm
        self.actuated = np.flatnonzero(~fm.elastic)
        self._torque_fn = torque if callable(torque) else None
        self._torque_const = None if callable(torque) or torque is None else self._torque(torque)
        self._wrench_fn = tip_wrench if callable(tip_wrench) else None
        self._wrench_const = (None if callable(tip_wrench) or tip_wrench is None
                              else fm.check_wrench(tip_wrench))

    def _torque(self, value: Any) -> np.ndarray:
        a = np.asarray(value, dtype=float)
        nv, na = self.fm.nv, self.actuated.size
        if a.shape == (nv,):
            out = a.copy()
        elif a.shape in ((), (na,)) and na:
            out = np.zeros(nv)
            out[self.actuated] = a
        else:
            valid = f"a vector of {nv} joint torques" + (
                f", or {na} actuated-joint torque(s)" if na else
                " (this model has no actuated joint)")
            raise InputShapeError(f"torque has shape {a.shape}; expected {valid} (N·m)")
        if not np.isfinite(out).all():
            raise InputShapeError(f"torque is not finite: {out}")
        return out

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray | None:
        if self._torque_fn is not None:
            return self._torque(self._torque_fn(t, q, v))
        return self._torque_const

    def wrench(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray | None:
        if self._wrench_fn is not None:
            return self.fm.check_wrench(self._wrench_fn(t, q, v))
        return self._wrench_const


class _Recorder:
    """Keeps every k-th state; checks for blow-ups; drives the progress bar."""

    def __init__(self, fm: "ChainModel", steps: int, every: int, integrator: str, dt: float,
                 progress: bool | None, duration: float) -> None:
        self.fm, self.every, self.integrator, self.dt = fm, every, integrator, dt
        self.times: list[float] = []
        self.qs: list[np.ndarray] = []
        self.vs: list[np.ndarray] = []
        self.elastic = fm.elastic
        self.q_ref = fm.q_ref
        self.bar = _progress_bar(progress, steps, duration)
        self.energy_limit = math.inf
        self.energy0 = 0.0
        self.gravity = True
        self.work = 0.0

    def set_energy_scale(self, inputs: "_Inputs", q: np.ndarray, v: np.ndarray,
                         gravity: bool) -> None:
        """Runaway threshold on the total energy (kinetic + elastic + gravity, so the work of
        gravity is counted): it may not rise above its start by more than 100 × the largest of
        the initial kinetic + elastic energy, the energy of every joint bent by 0.1 rad, the
        gravity energy of the whole mass falling by the arm's reach, and what the tip load can
        supply, plus 100 × the work the applied torques have done."""
        fm = self.fm
        self.gravity = gravity
        kinetic, potential, elastic = fm.energy(q, v, gravity=gravity)
        self.energy0 = kinetic + potential + elastic
        bent = 0.5 * float(np.sum(fm.stiffness)) * 0.1**2
        reach = 2.0 * max(float(np.abs(fm.centerline(fm.neutral())).max()), 1e-3)
        if gravity:
            bent = max(bent, fm.total_mass * float(np.linalg.norm(fm.gravity)) * reach)
        w = inputs.wrench(0.0, q, v)
        if w is not None:
            bent += float(np.linalg.norm(w[:3])) * reach + float(np.linalg.norm(w[3:])) * math.tau
        self.energy_limit = 100.0 * max(kinetic + elastic, bent)

    def add_work(self, power: float, dt: float) -> None:
        self.work += abs(power) * dt

    def _runaway(self, q: np.ndarray, v: np.ndarray) -> bool:
        energy = sum(self.fm.energy(q, v, gravity=self.gravity))
        self.fm._use_gravity(self.gravity)
        return energy - self.energy0 > self.energy_limit + 100.0 * self.work

    def add(self, t: float, q: np.ndarray, v: np.ndarray) -> None:
        self.times.append(t)
        self.qs.append(q.copy())
        self.vs.append(v.copy())

    def check(self, t: float, q: np.ndarray, v: np.ndarray) -> None:
        if not self._valid(q, v) or self._runaway(q, v):
            self.fail(t, "the state became non-finite, a joint bent past π or the energy ran "
                         "away")

    def fail(self, t: float, what: str, hint: str | None = None) -> None:
        """Raise SimulationError at time t (s) with the trajectory up to the last good sample;
        ``hint``: what to try (default: by integrator)."""
        if hint is not None:
            pass
        elif self.integrator == "explicit":
            critical = self.fm.critical_time_step()
            hint = ("use a smaller dt (the explicit limit here is 2/ω_max = "
                    f"{critical:.3g} s) or integrator='implicit'")
        elif self.integrator in ("implicit", "newmark"):
            hint = ("use a smaller dt, error-controlled steps (rtol=1e-4, no dt), or more "
                    "numerical damping of the unresolved modes (integrator='implicit' with "
                    f"rho_inf below the default {DEFAULT_RHO_INF:g}, e.g. rho_inf=0.5)")
        else:
            hint = "use a smaller rtol or integrator='implicit'"
        self.close()
        self._drop_bad_samples()
        raise SimulationError(
            f"the simulation blew up at t = {t:.6g} s with integrator={self.integrator!r} and "
            f"dt = {self.dt:.3g} s ({what}); {hint}. The trajectory up to the last good sample "
            "is in .trajectory", t, self.trajectory())

    def _valid(self, q: np.ndarray, v: np.ndarray) -> bool:
        if not (np.isfinite(q).all() and np.isfinite(v).all()):
            return False
        return not self.elastic.any() or float(
            np.abs(q[self.elastic] - self.q_ref[self.elastic]).max()) <= math.pi

    def _drop_bad_samples(self) -> None:
        for i, (q, v) in enumerate(zip(self.qs, self.vs)):
            if not self._valid(q, v) or self._runaway(q, v):
                del self.times[i:], self.qs[i:], self.vs[i:]
                return

    def tick(self, n: int = 1) -> None:
        if self.bar is not None:
            self.bar.update(n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None

    def trajectory(self, info: dict[str, Any] | None = None) -> Trajectory:
        fm = self.fm
        q = np.array(self.qs).reshape(-1, fm.nv)
        v = np.array(self.vs).reshape(-1, fm.nv)
        tips = np.array([fm.tip_position(x) for x in q]).reshape(-1, 3)
        return Trajectory(times=np.array(self.times), q=q, v=v, tip_positions=tips,
                          integrator=self.integrator, dt=self.dt, info=dict(info or {}))


def _progress_bar(progress: bool | None, steps: int, duration: float) -> Any:
    if progress is False:
        return None
    from tqdm.auto import tqdm

    # Automatic (None): the bar appears only if the run lasts more than a second.
    return tqdm(total=steps, unit="step", desc=f"simulating {duration:g} s", leave=False,
                delay=0.0 if progress else 1.0, mininterval=0.2)


def simulate(fm: "ChainModel", duration: float, dt: float | None = None, q0: Any = None,
             v0: Any = None, torque: Any = None, tip_wrench: Any = None,
             integrator: str = "implicit", gravity: bool = True, follower: bool = False,
             progress: bool | None = None, record_every: int | None = None,
             rtol: float | None = None, atol: float | None = None,
             rho_inf: float | None = None, newton_tol: float = NEWTON_TOL,
             max_newton: int = MAX_NEWTON, breakpoints: Any = None,
             energy_tol: float | None = ENERGY_TOL, horizon: bool = False,
             motion: Any = None) -> Trajectory:
    """Simulate the motion of ``fm`` for ``duration`` seconds.

    Parameters
    ----------
    fm : FlexModel
        The model.
    duration : float
        Simulated time, s.
    dt : float, optional
        Step, s, shortened if needed so that a whole number of steps ends at ``duration``.
        Default: half the critical step 2/ω_max for ``"explicit"``; the first period over 60 for
        ``"implicit"``/``"newmark"``. With ``rtol`` (error-controlled steps) and for
        ``"radau"``/``"bdf"`` it is the output interval instead (the steps are chosen by the
        error control; default for ``"implicit"``/``"newmark"``: the first period over 60).
    q0, v0 : array_like, optional
        Initial angles (rad, default the reference shape; every elastic joint within π of its
        spring reference) and velocities (rad/s, default 0).
    torque : array_like, float or callable, optional
        Applied torques, N·m: a vector of nv joint torques, or the actuated joints' torque(s)
        (a float for a single driven hub), or a function ``torque(t, q, v)`` returning either.
        The implicit integrators sample it once per step at the scheme's intermediate time
        tₙ + (1 − α_f)·h (the midpoint for ``rho_inf = 1``) and hold it over the step.
    tip_wrench : array_like or callable, optional
        (fx, fy, fz, mx, my, mz) at the tip, N and N·m (world axes, or tip axes with
        ``follower``), or a function ``tip_wrench(t, q, v)``.
    integrator : {"implicit", "newmark", "explicit", "radau", "bdf"}
        See the module docstring.
    gravity : bool
        Include gravity (0, 0, −9.80665) m/s².
    follower : bool
        The tip wrench turns with the tip.
    progress : bool, optional
        Show a progress bar (tqdm); default: only for runs longer than a second.
    record_every : int, optional
        Keep every k-th step or output sample (default: all, or fewer to keep at most 20 000).
    rtol, atol : float, optional
        Error control. ``"implicit"``/``"newmark"``: given ``rtol``, the steps are chosen so that
        the local error estimate of q stays below ``LOCAL_SAFETY`` × rtol × (the largest
        mass-weighted size of q − q_ref and q − q0 met so far) + atol (rad); without it the step
        is fixed. What that gives (benchmarks/RESULTS.md, the error-control sections): a tip RMS
        error (3-D distance) over the run of 0.5–2.6× rtol of the peak tip excursion at rtol
        1e-3 on the dynamics issue's runs (2–6 s, up to ten first-mode periods), more at smaller
        rtol (1.0–5.6× at 1e-4) and on longer runs of a resolved vibration (a phase error grows
        with the number of periods). See also ``horizon``. ``"radau"``/``"bdf"``: solve_ivp's tolerances (default rtol 1e-8).
        atol default: rtol × 1e-3 rad.
    rho_inf : float, optional
        Spectral radius at infinite frequency of the generalized-α step, in [0, 1]
        (``"implicit"``: default :data:`DEFAULT_RHO_INF`; ``"newmark"``: default 1).
    newton_tol, max_newton : float, int
        Convergence of the implicit step: the estimated error of qₙ₊₁ below ``newton_tol``
        rad, in at most ``max_newton`` iterations of each kind (else the step is cut).
        Implicit integrators only: a value other than the default with ``"explicit"``,
        ``"radau"`` or ``"bdf"`` is refused (SpecError), as is ``energy_tol``'s.
    breakpoints : array_like, optional
        Times, s, at which the inputs jump (a bang-bang torque's switching times). With
        ``rtol`` (error-controlled implicit steps only) the steps end exactly on them, so that
        the held inputs switch between steps with their exact impulse. Without them the error
        control finds a jump of ``torque``/``tip_wrench`` inside a trial step (the held value
        against the inputs just inside both ends of the step: two extra calls of each input
        function per trial step, three for ``rho_inf`` < 0.11), locates it by bisection on the
        inputs alone and ends the step on it, at the cost of one extra trial step per jump
        (``info["jumps"]``); measured on a bang-bang hub slew (N = 10 and 50), the same steps
        and error as with the breakpoints given. A jump whose missed impulse is below 1 % of
        the local tolerance's worth (``JUMP_TRIGGER``), or within 1e-3 of a step of its ends,
        is left inside the step. Breakpoints remain useful for an input that jumps back within
        one step (an impulse too short for the samples at the step's ends to see).
    energy_tol : float or None
        Energy check of the implicit steps (:mod:`flexchain.analysis.energy_guard`): a converged step
        whose total energy (kinetic + elastic + gravity) rises by more than
        ``energy_tol`` + 2 × the scheme's own step-to-step swing (``linear_gain``) times the
        motion's energy (the largest kinetic + elastic energy so far) beyond the work of the
        inputs, or whose energy balance since the start (E − E₀ − W) exceeds ``energy_tol`` +
        the scheme's own cumulative swing times it, is refused and cut like a step that did
        not converge (counted in ``info["energy_cuts"]``). Default 1e-3; None switches the
        check off.
    horizon : bool
        Error-controlled implicit steps only (``rtol`` with ``"implicit"``/``"newmark"``; True
        otherwise is refused, SpecError): allocate the local tolerance over the run's horizon
        T = ``duration`` (:mod:`flexchain.analysis.horizon`), tolerance × w(t/T) with w = 1 at the start,
        1.03 at 0.2 T, 1.28 at T/2, 1.47 at 0.6 T, 2.44 at 0.8 T, 4.33 at 0.9 T and 8 from
        0.95 T on (steps up to 2× longer). What it buys: on one run of sustained vibration a
        phase error made early is carried by every later sample, and this weight gives the least
        RMS error over [0, T] for the steps taken (theory: 1/1.101 of the uniform step's for the
        same steps). The step then also follows the local error constant averaged over the last
        half first-mode period (``_Implicit.SMOOTH_WINDOW``), not each step's, so that it does
        not follow the phase of a resolved vibration, and a step is accepted up to 2× the
        tolerance (``SMOOTH_ACCEPT``). Measured: on a one-joint oscillator over ten periods the
        fixed step of the same work is 1.08–1.09× less accurate (the theory's 1.101; the uniform
        tolerance 0.80–0.85×), for 16–17 % fewer steps than the uniform tolerance at 1.05–1.13×
        its error. What it costs: the end of the run is computed with a looser tolerance, so the
        final state and the residual motion after a manoeuvre are less accurate (local tolerance
        up to 8×, and steps accepted up to 2× that; error up to 8^(2/3) ≈ 4× where the error does
        not accumulate; measured 2.0× on the final state of a slow ramp); a rough random start
        at rtol 1e-4 takes 1.2–1.6× the default's steps (the start's decaying transient holds
        the average up); and the answer on [0, t] depends on T (a run cut into pieces, or
        continued, differs from one long run). Default False: the uniform tolerance.
    motion : array_like, optional
        Error-controlled implicit steps only (``rtol`` with ``"implicit"``/``"newmark"``;
        refused otherwise, SpecError): a configuration change the run is expected to reach, rad
        per joint (nv entries), e.g. a slew's hub angle (``[π/2, 0, …]``) or the static sag
        minus ``q0``. The local tolerance is relative to the motion's size so far, S (the
        largest mass-weighted RMS size of q − q_ref and q − q₀, rad); with ``motion`` S is at
        least this change's size, √(dᵀ M(q₀) d / tr M(q₀)), from the first step, so that the
        start of a run whose motion is still small is not computed with a tighter tolerance
        than the rest of it (a change of 0 changes nothing). What it buys, measured on the
        dynamics issue's 90° slew (N = 50 and 200, rtol 5e-4 to 2e-3, ``benchmarks/RESULTS.md``):
        with ``horizon=True`` and ``motion=[π/2, 0, …]`` the fixed step of the same work is
        1.038–1.072× less accurate than the error control, against 0.97–1.06× with
        ``horizon=True`` alone; without ``horizon`` it does not help (0.88–0.97×). On a motion
        smaller than ``atol``'s worth (the release under gravity at rtol 1e-3) it changes
        little. Default None: the size met so far.

    Returns
    -------
    Trajectory
        ``info`` holds the steps taken (and rejected, with ``rtol``), the iterations (ABA calls),
        Newton iterations, fallbacks to Newton and step cuts of the implicit integrators, the
        cuts the energy check caused (``energy_cuts``) and the largest energy gain of an
        accepted step over the motion's energy (``energy_gain_max``), the largest energy
        balance since the start over it (``energy_balance_max``; both NaN with
        ``energy_tol=None``) and how many of the energy cuts the bound on that balance made
        (``energy_balance_cuts``); with ``rtol``, the jumps of the inputs found inside trial
        steps and ended on (``jumps``, see ``breakpoints``).

    Raises
    ------
    SpecError
        A bad option, or an initial elastic joint angle more than π from its reference (the
        model cannot represent it).
    SimulationError
        The state became non-finite, a joint bent past π, the energy ran away or an implicit
        step did not converge even cut small; the partial trajectory is attached.
    """
    if integrator not in INTEGRATORS:
        raise SpecError("integrator", integrator, "one of " + ", ".join(map(repr, INTEGRATORS)))
    duration = positive("duration", duration)
    q = fm.neutral() if q0 is None else vector("q0", q0, fm.nq, "rad").copy()
    v = np.zeros(fm.nv) if v0 is None else vector("v0", v0, fm.nv, "rad/s").copy()
    _check_representable(fm, q)
    implicit = integrator in ("implicit", "newmark")
    scheme = _scheme(integrator, rho_inf)
    if rtol is not None:
        rtol = positive("rtol", rtol)
        if rtol >= 1.0:
            raise SpecError("rtol", rtol, "a positive number below 1")
    if atol is not None:
        atol = positive("atol", atol)
    if integrator == "explicit":
        for name, value in (("rtol", rtol), ("atol", atol)):
            if value is not None:
                raise SpecError(name, value, "None: the explicit integrator takes fixed steps "
                                "(error control: integrator 'implicit' or 'newmark' with rtol, "
                                "or 'radau'/'bdf')")
    if not implicit:
        for name, value, default in (("energy_tol", energy_tol, ENERGY_TOL),
                                     ("newton_tol", newton_tol, NEWTON_TOL),
                                     ("max_newton", max_newton, MAX_NEWTON)):
            if value is None or isinstance(value, bool) or value != default:
                raise SpecError(name, value, f"its default ({default:g}): the {integrator!r} "
                                "integrator does not use it (only 'implicit' and 'newmark' do)")
    newton_tol = positive("newton_tol", newton_tol)
    energy_tol = math.inf if energy_tol is None else positive("energy_tol", energy_tol)
    if isinstance(max_newton, bool) or not isinstance(max_newton, int) or max_newton < 1:
        raise SpecError("max_newton", max_newton, "an integer >= 1")
    adaptive = implicit and rtol is not None
    breaks = _breakpoints(breakpoints, adaptive)
    horizon = _horizon(horizon, adaptive)
    motion = _motion(fm, motion, adaptive)
    inputs = _Inputs(fm, torque, tip_wrench)
    if dt is None:
        dt = _default_step(fm, integrator, q)
    dt = positive("dt", dt)
    steps = max(1, int(math.ceil(duration / dt - 1e-9)))
    if integrator not in ("radau", "bdf") and not adaptive:
        dt = duration / steps          # a whole number of steps ends exactly at `duration`
    if record_every is None:
        record_every = max(1, int(math.ceil(steps / MAX_SAMPLES)))
    elif isinstance(record_every, bool) or not isinstance(record_every, int) or record_every < 1:
        raise SpecError("record_every", record_every, "an integer >= 1")
    rec = _Recorder(fm, steps, record_every, integrator, dt, progress, duration)
    rec.set_energy_scale(inputs, q, v, gravity)
    fm._use_gravity(gravity)
    try:
        if integrator in ("radau", "bdf"):
            info = _scipy(fm, rec, inputs, q, v, duration, dt, integrator, gravity, follower,
                          1e-8 if rtol is None else rtol, atol)
        elif integrator == "explicit":
            info = _explicit(fm, rec, inputs, q, v, dt, steps, gravity, follower)
        else:
            driver = _Implicit(fm, rec, inputs, scheme, follower, newton_tol,
                               integrator == "newmark", max_newton, energy_tol)
            if adaptive:
                assert rtol is not None
                period = _first_period(fm)
                info = driver.adaptive(q, v, duration, dt, min(dt, period / STEPS_PER_PERIOD),
                                       min(duration, period / 8.0), rtol,
                                       rtol * 1e-3 if atol is None else atol, breaks,
                                       horizon, motion, period=period)
            else:
                info = driver.fixed(q, v, dt, steps)
    finally:
        rec.close()
        fm.model.armature = fm.armature.copy()
        fm._use_gravity(True)
    return rec.trajectory(info)


def _scheme(integrator: str, rho_inf: float | None) -> GeneralizedAlpha:
    if rho_inf is not None:
        if integrator not in ("implicit", "newmark"):
            raise SpecError("rho_inf", rho_inf, "None: only the implicit integrators "
                            "('implicit', 'newmark') have a spectral radius")
        try:
            r = float(rho_inf)
        except (TypeError, ValueError):
            raise SpecError("rho_inf", rho_inf, "a number in [0, 1]") from None
        if isinstance(rho_inf, bool) or not 0.0 <= r <= 1.0:
            raise SpecError("rho_inf", rho_inf, "a number in [0, 1]")
        return GeneralizedAlpha.from_rho(r)
    return GeneralizedAlpha.from_rho(DEFAULT_RHO_INF if integrator == "implicit" else 1.0)


def _horizon(value: Any, adaptive: bool) -> bool:
    horizon = boolean("horizon", value)
    if horizon and not adaptive:
        raise SpecError("horizon", value, "False unless the steps are error-controlled "
                        "(integrator 'implicit' or 'newmark' with rtol): it weights their "
                        "local tolerance")
    return horizon


def _motion(fm: "ChainModel", value: Any, adaptive: bool) -> np.ndarray | None:
    if value is None:
        return None
    if not adaptive:
        raise SpecError("motion", value, "None unless the steps are error-controlled "
                        "(integrator 'implicit' or 'newmark' with rtol): it sets the size their "
                        "tolerance is relative to")
    return vector("motion", value, fm.nv, "rad").copy()


def _breakpoints(value: Any, adaptive: bool) -> np.ndarray | None:
    if value is None:
        return None
    if not adaptive:
        raise SpecError("breakpoints", value, "None unless the steps are error-controlled "
                        "(integrator 'implicit' or 'newmark' with rtol)")
    try:
        b = np.atleast_1d(np.asarray(value, dtype=float))
    except (TypeError, ValueError):
        raise SpecError("breakpoints", value, "a sequence of finite times, s") from None
    if b.ndim != 1 or not np.isfinite(b).all():
        raise SpecError("breakpoints", value, "a sequence of finite times, s")
    return np.sort(b)


def _check_representable(fm: "ChainModel", q: np.ndarray) -> None:
    """Refuse an initial state the model cannot represent: an elastic joint bent past π."""
    elastic = fm.elastic
    if not elastic.any():
        return
    bend = np.abs(q[elastic] - fm.q_ref[elastic])
    worst = int(np.argmax(bend))
    if not (np.isfinite(q).all() and bend[worst] <= math.pi):
        name = str(np.asarray(fm.joint_names)[elastic][worst])   # not np.str_'s repr
        raise SpecError("q0", f"{float(q[elastic][worst]):.6g} rad at joint {name!r}",
                        "finite angles within π rad of each elastic joint's spring reference "
                        "(a joint bent past π is beyond what the chain represents)")


def _first_period(fm: "ChainModel") -> float:
    w = fm.modes(1, actuated="locked").omegas if fm.elastic.any() else np.array([0.0])
    return 2.0 * math.pi / w[0] if w.size and w[0] > 0 else 1.0


def _default_step(fm: "ChainModel", integrator: str, q: np.ndarray) -> float:
    if integrator == "explicit":
        return 0.5 * fm.critical_time_step()
    return _first_period(fm) / STEPS_PER_PERIOD


def _accel(fm: "ChainModel", inputs: _Inputs, t: float, q: np.ndarray, v: np.ndarray,
           gravity: bool, follower: bool) -> np.ndarray:
    return fm.forward_dynamics(q, v, inputs.torque(t, q, v), inputs.wrench(t, q, v),
                               gravity=gravity, follower=follower)


def _explicit(fm: "ChainModel", rec: _Recorder, inputs: _Inputs, q: np.ndarray, v: np.ndarray,
              h: float, steps: int, gravity: bool, follower: bool) -> dict[str, Any]:
    rec.add(0.0, q, v)
    check_every = 32
    for n in range(1, steps + 1):
        t = (n - 1) * h
        tau = inputs.torque(t, q, v)
        a = fm.forward_dynamics(q, v, tau, inputs.wrench(t, q, v), gravity=gravity,
                                follower=follower)
        if tau is not None:
            rec.add_work(float(tau @ v), h)
        v += h * a
        q += h * v
        if n % check_every == 0 or n == steps:
            rec.check(n * h, q, v)
            rec.tick(check_every if n % check_every == 0 else n % check_every)
        if n % rec.every == 0 or n == steps:
            rec.add(n * h, q, v)
    return {"steps": steps}


_derivatives = derivatives          # ∂a/∂q, ∂a/∂v (also the Radau/BDF Jacobian)


class _Held:
    """The inputs of one step, sampled once at the scheme's intermediate time and held over it.

    Generalized-α in Chung–Hulbert form balances the forces at t_{n+1−α_f} = tₙ + (1 − α_f)h:
    M a_{n+1−α_m} + C v_{n+1−α_f} + K q_{n+1−α_f} = F(t_{n+1−α_f}). The Arnold–Brüls form used
    here writes the equations of motion at both ends of the step and filters the true
    accelerations, (1 − α_m) aₙ₊₁ + α_m aₙ = (1 − α_f) q̈ₙ₊₁ + α_f q̈ₙ; with both q̈ₙ and q̈ₙ₊₁
    evaluated under one held value F̄, the force enters the step through (1 − α_f) F̄ + α_f F̄,
    i.e. as Chung–Hulbert's F(t_{n+1−α_f}) (exactly so for a linear system). So the consistent
    sample is τ̄ = τ(tₙ + (1 − α_f)h, qₙ + (1 − α_f)h·vₙ, vₙ), and likewise w̄: the midpoint for
    the trapezoidal rule (ρ∞ = 1, α_f = ½), later in the step for ρ∞ < 1 (α_f = ρ∞/(1 + ρ∞));
    for ρ∞ = 0 (α_f = 0) 1e-6·h before the step's end, so that an input switching on the step's
    end belongs to the next step.

    Jumps: summing the recurrence over the steps of a rigid body gives
    M vₙ − h(½ − α_f) M aₙ = M v₀ − h(½ − α_f) M a₀ + h Σ F̄ₖ: the pseudo-acceleration stores
    h(½ − α_f)·F of momentum, which a jump of F would spill as an impulse error (a delay of the
    jump by (½ − α_f)h). So where the held value changes, aₙ moves with q̈ₙ (filtered through the
    effective mass for ρ∞ < 1, like a₀: see :meth:`_Implicit._prepare`), and a held input's
    impulse is exact for any ρ∞.
    """

    def __init__(self, inputs: _Inputs, alpha_f: float = 0.5) -> None:
        self.inputs = inputs
        # Just inside the step for ρ∞ = 0 (α_f = 0): an input that switches on the step's end
        # belongs to the next step.
        self.fraction = min(1.0 - alpha_f, 1.0 - 1e-6)
        self.tau: np.ndarray | None = None
        self.w: np.ndarray | None = None
        self.constant = inputs._torque_fn is None and inputs._wrench_fn is None

    def sample(self, t: float, h: float, q: np.ndarray, v: np.ndarray) -> bool:
        """Sample for the step [t, t + h]; True if the held values changed."""
        if self.constant and t > 0.0:
            return False
        c = self.fraction * h
        tm, qm = t + c, q + c * v
        tau, w = self.inputs.torque(tm, qm, v), self.inputs.wrench(tm, qm, v)
        changed = not (_same(tau, self.tau) and _same(w, self.w)) or t == 0.0
        self.tau, self.w = tau, w
        return changed

    def defect(self, t: float, h: float, s0: StepState,
               s1: StepState) -> tuple[np.ndarray | None, np.ndarray | None] | None:
        """Whether the inputs jump inside the step [t, t + h]: the inputs at a probe time inside
        the step minus their linear interpolant between samples just inside its ends (at the
        step's start and end states), as (torque, wrench) differences; None where that looks
        like a smooth change (or the inputs are constant).

        The probe is the held sample at tₙ + c·h (c = 1 − α_f), or the midpoint for c > 0.9
        (ρ∞ < 0.11, the held sample then sits on the step's end), an extra call. For an input
        smooth over the step the defect is O(h²·τ̈), a fraction ≤ c(1 − c)·hω/2 of the change
        over the step; where the input jumps by Δτ inside the step it is c·Δτ or (1 − c)·Δτ,
        and the held value misses an impulse of up to |Δτ|·h, a first-order error the
        truncation-error estimate of smooth motion does not see. The defect counts as a jump
        when it is more than half of min(c, 1 − c) of the change between the ends.
        """
        if self.constant:
            return None
        eps = 1e-6 * h
        ends = [(self.inputs.torque(x, st.q, st.v), self.inputs.wrench(x, st.q, st.v))
                for x, st in ((t + eps, s0), (t + h - eps, s1))]
        c = self.fraction
        if c <= 0.9:
            probe: tuple[np.ndarray | None, np.ndarray | None] = (self.tau, self.w)
        else:
            c = 0.5
            qm, vm = _hermite(s0, s1, h, 0.5 * h)
            probe = (self.inputs.torque(t + 0.5 * h, qm, vm),
                     self.inputs.wrench(t + 0.5 * h, qm, vm))

        def gap(k: int) -> np.ndarray | None:
            x, a, b = probe[k], ends[0][k], ends[1][k]
            if x is None or a is None or b is None:
                return None
            return x - ((1.0 - c) * a + c * b)

        d_tau, d_w = gap(0), gap(1)
        change = float(np.linalg.norm(_stacked(*ends[1]) - _stacked(*ends[0])))
        if not float(np.linalg.norm(_stacked(d_tau, d_w))) > 0.5 * min(c, 1.0 - c) * change:
            return None
        return d_tau, d_w


def _log_constant(e_norm: float, h: float, tol: float) -> float:
    """log of the local error constant ‖e‖/h³ (rad/s³), the estimate floored at 1 % of the
    step's tolerance ``tol``: a step of a motion at rest (estimate 0) must not drive the average
    of :meth:`_Implicit.adaptive` towards −∞ and hold the steps long once the motion starts."""
    return math.log(max(e_norm, 0.01 * tol)) - 3.0 * math.log(h)


def _stacked(tau: np.ndarray | None, wrench: np.ndarray | None) -> np.ndarray:
    """The inputs (torque, tip wrench) as one vector, an absent one contributing nothing."""
    return np.concatenate([np.zeros(0) if p is None else np.ravel(p) for p in (tau, wrench)])


def _same(a: np.ndarray | None, b: np.ndarray | None) -> bool:
    if a is None or b is None:
        return a is b
    return bool(np.array_equal(a, b))


def _hermite(s0: StepState, s1: StepState, h: float, t: float) -> tuple[np.ndarray, np.ndarray]:
    """q and v at tₙ + t (0 ≤ t ≤ h) from the cubic through qₙ, vₙ, qₙ₊₁, vₙ₊₁: it meets the
    scheme's own values at both ends, and it is exact for the cubic motions a second-order
    step reproduces."""
    x = t / h
    h00, h10, h01, h11 = (2 * x**3 - 3 * x**2 + 1, x**3 - 2 * x**2 + x, -2 * x**3 + 3 * x**2,
                          x**3 - x**2)
    q = h00 * s0.q + h10 * h * s0.v + h01 * s1.q + h11 * h * s1.v
    d00, d10, d11 = 6 * x**2 - 6 * x, 3 * x**2 - 4 * x + 1, 3 * x**2 - 2 * x
    v = (d00 * (s0.q - s1.q) / h + d10 * s0.v + d11 * s1.v) if h > 0 else s1.v
    return q, v


class _Implicit:
    """Drives the converged generalized-α step: fixed steps with automatic cutting, or
    error-controlled steps (``rtol``)."""

    #: Deepest step cutting: a step is split into at most 2**MAX_CUT_DEPTH pieces.
    MAX_CUT_DEPTH = 8

    def __init__(self, fm: "ChainModel", rec: _Recorder, inputs: _Inputs, scheme: GeneralizedAlpha,
                 follower: bool, tol: float, newton: bool, max_iterations: int,
                 energy_tol: float = ENERGY_TOL) -> None:
        self.fm, self.rec, self.inputs = fm, rec, inputs
        self.solver = StepSolver(fm, scheme, follower, tol, newton, max_iterations)
        self.held = _Held(inputs, scheme.alpha_f)
        # the state _prepare last started from, and the held inputs it was computed under
        self._base_state: StepState | None = None
        self._base_inputs: tuple[np.ndarray | None, np.ndarray | None] = (None, None)
        self.guard = EnergyGuard(fm, follower, scheme, energy_tol)
        self.energy_failed = False        # the last refused step converged but gained energy

    def _try(self, s: StepState, h: float) -> StepState | None:
        """One step from the prepared state ``s``: None if it did not converge or if it gained
        energy beyond the inputs' work (counted in ``energy_cuts``)."""
        new = self.solver.step(s, h, self.held.tau, self.held.w)
        self.energy_failed = False
        if new is not None and not self.guard.accept(s, new, h, self.held.tau, self.held.w):
            self.solver.counters.energy_cuts += 1
            self.solver.counters.steps -= 1
            self.energy_failed = True
            return None
        return new

    def _hint(self) -> str | None:
        """What to try after a step that kept gaining energy (None: the default hint)."""
        if not self.energy_failed:
            return None
        return ("use a smaller dt, more numerical damping of the unresolved modes (a smaller "
                f"rho_inf than {self.solver.p.rho_inf:g}, e.g. 0.3), or, if the gain is physical "
                "(an input the check does not see), a larger energy_tol or energy_tol=None")

    def _failure(self, h: float, depth: int | None = None) -> str:
        """What made the step at size ``h`` (s) fail, cut ``depth`` times in halves (None:
        error-controlled steps)."""
        cut = f"down to h = {h:.3g} s" if depth is None else (
            f"even cut {2**depth} times (to {h:.3g} s)")
        if self.energy_failed and self.guard.last_kind == "balance":
            return (f"every implicit step {cut} converged to a state whose energy since the start "
                    f"exceeds the inputs' work by {self.guard.last_gain:.3g} of the motion's energy "
                    "(small gains that added up, for example spurious roots of the step "
                    f"equations; allowed: {self.guard.balance_limit:.3g} with energy_tol = "
                    f"{self.guard.tol:.3g})")
        if self.energy_failed:
            return (f"every implicit step {cut} converged to a state that gained "
                    f"{self.guard.last_gain:.3g} of the motion's energy beyond the inputs' work (for "
                    "example a spurious root of the step equations; allowed: "
                    f"{self.guard.limit:.3g} with energy_tol = {self.guard.tol:.3g})")
        return f"the implicit step did not converge {cut}"

    def start(self, q: np.ndarray, v: np.ndarray, h: float) -> StepState:
        self.held.sample(0.0, h, q, v)
        return self.solver.initial_state(q, v, h, self.held.tau, self.held.w)

    def _prepare(self, s: StepState, t: float, h: float) -> StepState:
        """Resample the inputs for [t, t + h]; the start acceleration follows them.

        A retry from the same state ``s`` (after a rejected or cut trial) compares the new
        sample with the inputs ``s`` was computed under, not with the rejected trial's: else a
        held input that changed at ``t`` would be seen as unchanged on the retry, and the step
        would start from the acceleration of the inputs before the change."""
        if s is self._base_state:
            self.held.tau, self.held.w = self._base_inputs
        else:
            self._base_state, self._base_inputs = s, (self.held.tau, self.held.w)
        if self.held.sample(t, h, s.q, s.v):
            qdd = self.solver.accel(s.q, s.v, self.held.tau, self.held.w)
            # The pseudo-acceleration moves with the change of q̈ₙ, filtered through the
            # effective mass as at the start (exactly for ρ∞ = 1, the trapezoidal rule): without
            # it the scheme stores h(½ − α_f)·Δτ of momentum in aₙ at every jump of the input
            # (see _Held), with it a held input's impulse is exact.
            jump = qdd - s.qdd
            if self.solver.p.rho_inf < 1.0:
                jump = self.solver.filtered(s.q, jump, h)
            s = StepState(s.q, s.v, qdd, s.a + jump, s.energy)
        return s

    def _jump_error(self, s0: StepState, s1: StepState, t: float,
                    h: float) -> np.ndarray | None:
        """The error of q (rad) that holding the inputs over the step [t, t + h] can leave where
        they jump inside it: h²·M⁻¹·(defect, :meth:`_Held.defect`), about h²·M⁻¹Δτ/2 (an
        impulse error up to |Δτ|·h, whose velocity error h·M⁻¹Δτ the step carries over part of
        its length). None for constant inputs or where the defect looks like a smooth change.
        Costs two calls of each input function (three for c > 0.9) and, at a jump, two forward
        dynamics."""
        defect = self.held.defect(t, h, s0, s1)
        if defect is None:
            return None
        d_tau, d_w = defect
        if (d_tau is None or not d_tau.any()) and (d_w is None or not d_w.any()):
            return None
        zero_tau = None if d_tau is None else np.zeros_like(d_tau)
        a_held = self.solver.accel(s1.q, s1.v, d_tau, d_w)
        a_none = self.solver.accel(s1.q, s1.v, zero_tau, None if d_w is None else 0.0 * d_w)
        return h * h * (a_held - a_none)

    def _locate_jump(self, s0: StepState, s1: StepState, t: float, h: float) -> float | None:
        """Where the inputs jump inside the step [t, t + h] (s): bisection on the half with the
        larger change of the inputs (evaluated along the step's Hermite cubic), to 1e-10·h;
        returns the end of the last bracket (just past the jump), or None if the inputs do not
        jump there (less than half their change over the step is left across the last bracket:
        a smooth change) or if the jump lies within 1e-3·h of either end (the held sample is
        then on the larger side of it)."""
        inputs = self.inputs

        def at(x: float) -> np.ndarray:
            q, v = _hermite(s0, s1, h, x - t)
            return _stacked(inputs.torque(x, q, v), inputs.wrench(x, q, v))

        a, b = t + 1e-6 * h, t + h - 1e-6 * h
        fa, fb = at(a), at(b)
        total = float(np.linalg.norm(fb - fa))
        for _ in range(40):
            if b - a <= 1e-10 * h:
                break
            m = 0.5 * (a + b)
            fm_ = at(m)
            if np.linalg.norm(fm_ - fa) >= np.linalg.norm(fb - fm_):
                b, fb = m, fm_
            else:
                a, fa = m, fm_
        # A jump keeps most of the change across the last bracket; a smooth input leaves
        # ~1e-10 of it there.
        if not float(np.linalg.norm(fb - fa)) > 0.5 * total > 0.0:
            return None
        if not t + 1e-3 * h < b < t + h * (1.0 - 1e-3):
            return None
        return b

    def _work(self, s0: StepState, s1: StepState, h: float) -> None:
        tau = self.held.tau
        if tau is not None:
            self.rec.add_work(float(tau @ (0.5 * (s0.v + s1.v))), h)

    def advance(self, s: StepState, t: float, h: float, depth: int = 0) -> StepState:
        """One step of size h (s), cut in halves (recursively) where the iteration fails."""
        s = self._prepare(s, t, h)
        new = self._try(s, h)
        if new is not None:
            self._work(s, new, h)
            return new
        if depth >= self.MAX_CUT_DEPTH:
            self.rec.fail(t, self._failure(h, depth), self._hint())
        self.solver.counters.cuts += 1
        mid = self.advance(s, t, 0.5 * h, depth + 1)
        return self.advance(mid, t + 0.5 * h, 0.5 * h, depth + 1)

    def fixed(self, q: np.ndarray, v: np.ndarray, h: float, steps: int) -> dict[str, Any]:
        rec = self.rec
        s = self.start(q, v, h)
        rec.add(0.0, s.q, s.v)
        check_every = 16
        for n in range(1, steps + 1):
            s = self.advance(s, (n - 1) * h, h)
            t = n * h
            if n % check_every == 0 or n == steps:
                rec.check(t, s.q, s.v)
                rec.tick(check_every if n % check_every == 0 else n % check_every)
            if n % rec.every == 0 or n == steps:
                rec.add(t, s.q, s.v)
        return self.info()

    #: Step-size controller: safety factor, largest growth and shrink per step. A growth cap
    #: of 1.2 (not 2 or more as for transients) and the safety factor 0.8: the local estimate of
    #: a resolved vibration oscillates with its phase, and a controller free to follow it grows h
    #: into rejections (measured: benchmarks/RESULTS.md, Dynamics).
    SAFETY, GROW, SHRINK = 0.8, 1.2, 0.2
    #: The step is kept as it is when the controller proposes a growth within this band (as
    #: RADAU5 keeps h for a proposed 1 ≤ h_new/h ≤ 1.2): small changes gain nothing.
    DEADBAND = (1.0, 1.1)
    #: Exponents (k_I·k, k_P·k) of the PI step-size controller; empty: the elementary one.
    PI: tuple[float, ...] = (0.7, 0.4)
    #: With ``horizon`` (the RMS error over the run is what counts) the step follows the local
    #: error constant ‖e‖/h³ averaged over the last SMOOTH_WINDOW first-mode periods (a geometric
    #: mean, weighted by time: a decaying start transient weighs as its logarithm), not each
    #: step's: the estimate of a resolved vibration oscillates with its phase, its phase error
    #: does not, and a step that follows the phase costs Σh³·n²/(Σh)³ ≈ 1.06 in phase error
    #: (benchmarks/RESULTS.md). h = SMOOTH_SAFETY · (tolerance / average)^(1/3); a step is
    #: accepted up to SMOOTH_ACCEPT × the tolerance (the average's target is SMOOTH_SAFETY³ ≈
    #: 0.34 of it), and a rejection restarts the average from the rejected step.
    SMOOTH_WINDOW, SMOOTH_ACCEPT, SMOOTH_SAFETY = 0.5, 2.0, 0.7

    def adaptive(self, q: np.ndarray, v: np.ndarray, duration: float, out_dt: float,
                 h0: float, h_max: float, rtol: float, atol: float,
                 breakpoints: np.ndarray | None = None,
                 horizon: bool = False, motion: np.ndarray | None = None, *,
                 period: float) -> dict[str, Any]:
        """Error-controlled steps.

        The local error of qₙ₊₁ is estimated after Zienkiewicz & Xie as its difference from the
        third-order linear-acceleration update, (β − 1/6) h² (aₙ₊₁ − aₙ), and measured in the
        mass-weighted norm filtered through the effective mass (:meth:`StepSolver.error_norms`),
        so that the stiff end modes the step leaves unresolved (and damps, for ρ∞ < 1) do not
        drive the step size. A step is accepted when ‖e‖ ≤ (LOCAL_SAFETY·rtol·S + atol)·w
        (S: the largest mass-weighted size of q − q_ref and q − q₀ met so far, and of
        ``motion`` if given, rad; w = 1, or
        with ``horizon`` the weight w(t/T) of :mod:`flexchain.analysis.horizon`, T = ``duration``: 1 at
        the start, 1.47 at 0.6 T, 2.44 at 0.8 T, 4.33 at 0.9 T, 8 from 0.95 T on); the next step
        follows Gustafsson's PI controller, within [SHRINK, GROW]× the last, never growing
        right after a rejection, and unchanged where the proposed growth is within DEADBAND.
        With ``horizon`` instead: a step is accepted up to SMOOTH_ACCEPT (2) × that tolerance
        (late in the run up to 16× the start's), and the next step is SMOOTH_SAFETY ×
        (tolerance / C̄)^(1/3) within [SHRINK, GROW]× the last, C̄ the time-weighted geometric
        mean of the error constant ‖e‖/h³ (the estimate floored at 1 % of the tolerance) over the
        last SMOOTH_WINDOW first-mode periods, restarted by a rejection.
        A step shortened to end on a breakpoint or at ``duration`` does not shrink the next
        one: the controller resumes from the step it wanted.
        Steps end exactly on the ``breakpoints`` (s, where the inputs jump), so that a jump
        falls between two steps, where the held input switches with its exact impulse. A jump
        inside a trial step that nobody announced (:meth:`_Held.defect`, whose missed impulse
        :meth:`_jump_error` sizes against JUMP_TRIGGER × the tolerance) is located by
        :meth:`_locate_jump` and becomes a breakpoint: the trial is discarded (counted as
        rejected and in ``jumps``) and the step retried to end on it, once per step.
        """
        rec = self.rec

        def tolerance(size: float, at: float) -> float:
            """The local tolerance at time ``at`` (s) for the motion's size ``size`` (rad)."""
            tol = LOCAL_SAFETY * rtol * size + atol
            return tol * tolerance_factor(at, duration) if horizon else tol

        s = self.start(q, v, h0)
        q_start, q_ref = s.q.copy(), self.fm.q_ref
        grid = np.arange(0, int(math.floor(duration / out_dt + 1e-9)) + 1) * out_dt
        if grid[-1] < duration * (1.0 - 1e-12):
            grid = np.append(grid, duration)
        grid = grid[:: rec.every] if rec.every > 1 else grid
        if grid[-1] != duration:
            grid = np.append(grid, duration)
        breaks = [] if breakpoints is None else sorted(
            float(b) for b in breakpoints if 0.0 < b < duration)
        rec.add(0.0, s.q, s.v)
        k = 1
        t, h = 0.0, min(h0, h_max)
        fm = self.fm
        # tr M at the start, kg·m²: turns the mass-weighted norms into RMS joint angles, rad.
        weight = float(np.trace(fm.algorithms.crba(fm.model, fm.data, s.q)))
        window: list[tuple[float, float]] = []   # (h, log ‖e‖/h³) of the last steps (horizon)
        given = () if motion is None else (motion,)
        scale = max(self.solver.error_norms(s.q, np.zeros(fm.nv), (s.q - q_ref,) + given, h,
                                            weight)[1])
        accepted = rejected = jumps = 0
        split = False                    # the step from t was already ended on a located jump
        ticks = 0
        beta = self.solver.p.beta
        self.h_history: list[float] = []
        just_rejected = False
        err_prev: float | None = None
        while t < duration * (1.0 - 1e-12):
            wanted = h
            h = min(h, duration - t)
            if duration - t - h < 1e-3 * h:      # do not leave a sliver at the end
                h = duration - t
            while breaks and breaks[0] <= t * (1.0 + 1e-12):
                breaks.pop(0)
            if breaks and breaks[0] < t + h * (1.0 + 1e-3):
                h = breaks[0] - t                # end this step on the jump
            shortened = h < wanted
            s_in = self._prepare(s, t, h)
            new = self._try(s_in, h)
            if new is None:
                self.solver.counters.cuts += 1
                rejected += 1
                if h < 1e-9 * duration:
                    rec.fail(t, self._failure(h), self._hint())
                h *= 0.25
                continue
            e = (beta - 1.0 / 6.0) * h * h * (new.a - s_in.a)
            e_norm, sizes = self.solver.error_norms(new.q, e, (new.q - q_ref, new.q - q_start),
                                                    h, weight)
            size = max(scale, *sizes)
            tol = tolerance(size, t)
            jump = None if split else self._jump_error(s_in, new, t, h)
            if jump is not None and (
                    self.solver.error_norms(new.q, jump, (), h, weight)[0] > JUMP_TRIGGER * tol):
                # The held inputs may miss an impulse: if they jump inside the step, end it on
                # the jump (as on a breakpoint), whose impulse the held inputs then carry exactly.
                t_jump = self._locate_jump(s_in, new, t, h)
                if t_jump is not None:
                    split = True
                    rejected += 1
                    jumps += 1
                    breaks.insert(0, t_jump)
                    h = wanted
                    continue
            err = e_norm / tol
            if err > (self.SMOOTH_ACCEPT if horizon else 1.0) and h > 1e-9 * duration:
                rejected += 1
                just_rejected = True
                if horizon:                      # the average restarts from what was met
                    window = [(h, _log_constant(e_norm, h, tol))]
                h *= max(self.SHRINK, self.SAFETY * err ** (-1.0 / 3.0))
                continue
            self._work(s_in, new, h)
            self.h_history.append(h)
            accepted += 1
            t_new = t + h
            while k < grid.size and grid[k] <= t_new * (1.0 + 1e-12):
                qg, vg = _hermite(s_in, new, h, min(grid[k] - t, h))
                rec.add(float(grid[k]), qg, vg)
                k += 1
            t, s, scale, split = t_new, new, size, False
            if accepted % 16 == 0:
                rec.check(t, s.q, s.v)
            step_ticks = int(t / out_dt) - ticks
            if step_ticks > 0:
                rec.tick(step_ticks)
                ticks += step_ticks
            err = max(err, 1e-12)
            if horizon:
                # The step from the error constant ‖e‖/h³ averaged over the last SMOOTH_WINDOW
                # first-mode periods (geometric mean, weighted by time), not from this step's.
                window.append((h, _log_constant(e_norm, h, tol)))
                span = sum(x for x, _ in window)
                while len(window) > 1 and span - window[0][0] >= self.SMOOTH_WINDOW * period:
                    span -= window.pop(0)[0]
                log_c = sum(x * c for x, c in window) / span
                h_next = self.SMOOTH_SAFETY * math.exp((math.log(tolerance(size, t)) - log_c)
                                                       / 3.0)
                base = max(h, wanted) if shortened else h
                h = min(h_max, base * self.GROW, max(base * self.SHRINK, h_next))
                continue
            if self.PI and err_prev is not None:
                # Gustafsson's PI controller (k = 3: the local error is O(h³)); the
                # proportional term follows the trend of err, so an estimate that oscillates
                # with the phase of a resolved mode does not make h grow and then be rejected.
                grow = self.SAFETY * err ** (-self.PI[0] / 3.0) * (err_prev / err) ** (
                    self.PI[1] / 3.0)
            else:
                grow = self.SAFETY * err ** (-1.0 / 3.0)
            grow = min(self.GROW, max(self.SHRINK, grow))
            if just_rejected:
                grow = min(grow, 1.0)
            if self.DEADBAND[0] <= grow <= self.DEADBAND[1]:
                grow = 1.0
            err_prev, just_rejected = err, False
            h = min(h_max, max(h * grow, wanted) if shortened else h * grow)
        rec.check(t, s.q, s.v)
        info = self.info()
        info.update(steps=accepted, rejected=rejected, jumps=jumps)
        return info

    def info(self) -> dict[str, Any]:
        c = self.solver.counters
        return {"steps": c.steps, "iterations": c.iterations,
                "newton_iterations": c.newton_iterations, "fallbacks": c.fallbacks,
                "cuts": c.cuts, "energy_cuts": c.energy_cuts,
                # not measured when the check is off (energy_tol=None): NaN, not a 0 that
                # would read as "no gain"
                "energy_gain_max": (self.guard.worst if math.isfinite(self.guard.limit)
                                    else math.nan),
                "energy_balance_max": (self.guard.balance_worst
                                       if math.isfinite(self.guard.limit) else math.nan),
                "energy_balance_cuts": self.guard.balance_refusals,
                "rho_inf": self.solver.p.rho_inf,
                "iterations_per_step": c.iterations / max(c.steps, 1)}

def _scipy(fm: "ChainModel", rec: _Recorder, inputs: _Inputs, q0: np.ndarray, v0: np.ndarray,
           duration: float, dt: float, integrator: str, gravity: bool, follower: bool,
           rtol: float, atol: float | None) -> dict[str, Any]:
    nv = fm.nv
    progress = {"t": 0.0}

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        q, v = y[:nv], y[nv:]
        a = _accel(fm, inputs, t, q, v, gravity, follower)
        if rec.bar is not None and t > progress["t"]:
            rec.tick(int(t / dt) - int(progress["t"] / dt))
            progress["t"] = t
        return np.concatenate((v, a))

    def jac(t: float, y: np.ndarray) -> np.ndarray:
        q, v = y[:nv], y[nv:]
        fm._use_gravity(gravity)
        da_dq, da_dv = _derivatives(fm, q, v, inputs.torque(t, q, v), inputs.wrench(t, q, v),
                                    follower)
        return np.block([[np.zeros((nv, nv)), np.eye(nv)], [da_dq, da_dv]])

    # k·dt can round past the duration (3 × 0.1 > 0.3), which solve_ivp's t_eval refuses
    samples = np.minimum(np.arange(0, int(math.floor(duration / dt + 1e-9)) + 1) * dt, duration)
    if samples[-1] < duration - 1e-12 * duration:
        samples = np.append(samples, duration)
    samples[-1] = duration
    kept = samples[:: rec.every]   # every k-th sample, and the end of the run (as the others do)
    samples = kept if kept[-1] == samples[-1] else np.append(kept, samples[-1])
    method = "Radau" if integrator == "radau" else "BDF"
    tol_abs = rtol * 1e-3 if atol is None else atol
    import scipy.integrate
    sol = scipy.integrate.solve_ivp(rhs, (0.0, duration), np.concatenate((q0, v0)), method=method,
                                    t_eval=samples, jac=jac, rtol=rtol, atol=tol_abs)
    for t, y in zip(sol.t, sol.y.T):
        rec.add(float(t), y[:nv], y[nv:])
    if sol.status != 0:
        t_fail = float(sol.t[-1]) if sol.t.size else 0.0
        raise SimulationError(f"solve_ivp ({method}) failed at t = {t_fail:.6g} s: {sol.message}",
                              t_fail, rec.trajectory())
    return {"nfev": sol.nfev, "njev": sol.njev, "nlu": sol.nlu}
