"""Time simulation of a FlexModel: explicit, implicit (Newmark) and scipy's stiff integrators.

The springs make the equations stiff: the short end pieces vibrate fast and ω_max grows like N²,
so an explicit step must stay below 2/ω_max (:meth:`FlexModel.critical_time_step`). Integrators:

``"explicit"``
    Semi-implicit (symplectic) Euler: v += h·a(q, v); q += h·v. First order, cheap, stable only
    for h < 2/ω_max. The reference for small steps.
``"implicit"`` (default)
    Newmark average acceleration (trapezoidal rule, β = ¼, γ = ½) with the springs and dampers,
    the stiff forces, taken implicitly. They are linear and diagonal in q and v, so the step
    needs only the effective mass M + βh²K + γhD, which Pinocchio's ABA takes in O(N) through
    ``model.armature``; inertia, gravity and loads are evaluated at the Newmark predictor.
    Second order, unconditionally stable for the spring-mass part, no numerical damping.
``"newmark"``
    The same scheme solved exactly: Newton iterations on the full nonlinear step with
    ``pin.computeABADerivatives`` (O(N²) per iteration and an O(N³) solve), for fast, strongly
    nonlinear motions.
``"radau"``, ``"bdf"``
    scipy's error-controlled stiff solvers (``solve_ivp``) with the analytic Jacobian from
    ``pin.computeABADerivatives``, for reference-accuracy runs.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Callable

import numpy as np
import pinocchio as pin
import scipy.integrate
import scipy.linalg

from ._checks import positive, vector
from .errors import InputShapeError, SimulationError, SpecError
from .trajectory import Trajectory

if TYPE_CHECKING:  # pragma: no cover
    from .model import FlexModel

__all__ = ["simulate", "INTEGRATORS"]

INTEGRATORS = ("implicit", "newmark", "explicit", "radau", "bdf")
#: Newmark's average-acceleration parameters.
BETA, GAMMA = 0.25, 0.5
#: Default number of steps per first-mode period for the fixed-step implicit integrators.
STEPS_PER_PERIOD = 60
#: Most samples kept by default (longer runs record every k-th step).
MAX_SAMPLES = 20_000

Forcing = Callable[[float, np.ndarray, np.ndarray], Any]


class _Inputs:
    """Applied torques and tip wrench as functions of (t, q, v), checked once."""

    def __init__(self, fm: "FlexModel", torque: Any, tip_wrench: Any) -> None:
        self.fm = fm
        self.actuated = np.flatnonzero(~fm.elastic)
        self._torque_fn = torque if callable(torque) else None
        self._torque_const = None if callable(torque) or torque is None else self._torque(torque)
        self._wrench_fn = tip_wrench if callable(tip_wrench) else None
        self._wrench_const = (None if callable(tip_wrench) or tip_wrench is None
                              else fm._wrench(tip_wrench))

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
            return self.fm._wrench(self._wrench_fn(t, q, v))
        return self._wrench_const


class _Recorder:
    """Keeps every k-th state; checks for blow-ups; drives the progress bar."""

    def __init__(self, fm: "FlexModel", steps: int, every: int, integrator: str, dt: float,
                 progress: bool | None, duration: float) -> None:
        self.fm, self.every, self.integrator, self.dt = fm, every, integrator, dt
        self.times: list[float] = []
        self.qs: list[np.ndarray] = []
        self.vs: list[np.ndarray] = []
        self.elastic = fm.elastic
        self.q_ref = fm.q_ref
        self.bar = _progress_bar(progress, steps, duration)
        self.energy_limit = math.inf
        self.work = 0.0

    def set_energy_scale(self, inputs: "_Inputs", q: np.ndarray, v: np.ndarray) -> None:
        """Runaway threshold: 100 × the largest of the initial kinetic + elastic energy and the
        energy of every joint bent by 0.1 rad, plus what the tip load and torques can supply."""
        fm = self.fm
        kinetic, _, elastic = fm.energy(q, v, gravity=False)
        bent = 0.5 * float(np.sum(fm.stiffness)) * 0.1**2
        w = inputs.wrench(0.0, q, v)
        if w is not None:
            reach = 2.0 * max(float(np.abs(fm.centerline(fm.neutral())).max()), 1e-3)
            bent += float(np.linalg.norm(w[:3])) * reach + float(np.linalg.norm(w[3:])) * math.tau
        self.energy_limit = 100.0 * max(kinetic + elastic, bent)

    def add_work(self, power: float, dt: float) -> None:
        self.work += abs(power) * dt

    def _runaway(self, q: np.ndarray, v: np.ndarray) -> bool:
        kinetic, _, elastic = self.fm.energy(q, v, gravity=False)
        return kinetic + elastic > self.energy_limit + 100.0 * self.work

    def add(self, t: float, q: np.ndarray, v: np.ndarray) -> None:
        self.times.append(t)
        self.qs.append(q.copy())
        self.vs.append(v.copy())

    def check(self, t: float, q: np.ndarray, v: np.ndarray) -> None:
        if not self._valid(q, v) or self._runaway(q, v):
            critical = self.fm.critical_time_step()
            hint = ("use a smaller dt (the explicit limit here is 2/ω_max = "
                    f"{critical:.3g} s) or integrator='implicit'" if self.integrator == "explicit"
                    else "use a smaller dt or integrator='radau'")
            self.close()
            self._drop_bad_samples()
            raise SimulationError(
                f"the simulation blew up at t = {t:.6g} s with integrator={self.integrator!r} and "
                f"dt = {self.dt:.3g} s (the state became non-finite, a joint bent past π or the "
                f"energy ran away); "
                f"{hint}. The trajectory up to the last good sample is in .trajectory",
                t, self.trajectory())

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


def simulate(fm: "FlexModel", duration: float, dt: float | None = None, q0: Any = None,
             v0: Any = None, torque: Any = None, tip_wrench: Any = None,
             integrator: str = "implicit", gravity: bool = True, follower: bool = False,
             progress: bool | None = None, record_every: int | None = None,
             rtol: float = 1e-8, atol: float | None = None,
             newton_tol: float = 1e-10, max_newton: int = 20) -> Trajectory:
    """Simulate the motion of ``fm`` for ``duration`` seconds.

    Parameters
    ----------
    fm : FlexModel
        The model.
    duration : float
        Simulated time, s.
    dt : float, optional
        Step, s, shortened if needed so that a whole number of steps ends at ``duration``. Default: half the critical step 2/ω_max for ``"explicit"``; the first period
        over 60 for ``"implicit"``/``"newmark"``; for ``"radau"``/``"bdf"`` the output interval
        (the solvers choose their own steps).
    q0, v0 : array_like, optional
        Initial angles (rad, default the reference shape) and velocities (rad/s, default 0).
    torque : array_like, float or callable, optional
        Applied torques, N·m: a vector of nv joint torques, or the actuated joints' torque(s)
        (a float for a single driven hub), or a function ``torque(t, q, v)`` returning either.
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
        Keep every k-th step (default: all, or fewer to keep at most 20 000 samples).
    rtol, atol : float
        Tolerances of ``"radau"``/``"bdf"`` (atol default: rtol × 1e-3 rad, rad/s).
    newton_tol, max_newton : float, int
        Convergence of ``"newmark"``'s Newton iterations (relative to the acceleration).

    Returns
    -------
    Trajectory

    Raises
    ------
    SimulationError
        The state became non-finite or a joint bent past π (an explicit step too large,
        usually); the partial trajectory is attached.
    """
    if integrator not in INTEGRATORS:
        raise SpecError("integrator", integrator, "one of " + ", ".join(map(repr, INTEGRATORS)))
    duration = positive("duration", duration)
    q = fm.neutral() if q0 is None else vector("q0", q0, fm.nq, "rad").copy()
    v = np.zeros(fm.nv) if v0 is None else vector("v0", v0, fm.nv, "rad/s").copy()
    inputs = _Inputs(fm, torque, tip_wrench)
    if dt is None:
        dt = _default_step(fm, integrator, q)
    dt = positive("dt", dt)
    steps = max(1, int(math.ceil(duration / dt - 1e-9)))
    if integrator not in ("radau", "bdf"):
        dt = duration / steps          # a whole number of steps ends exactly at `duration`
    if record_every is None:
        record_every = max(1, int(math.ceil(steps / MAX_SAMPLES)))
    elif isinstance(record_every, bool) or not isinstance(record_every, int) or record_every < 1:
        raise SpecError("record_every", record_every, "an integer >= 1")
    rec = _Recorder(fm, steps, record_every, integrator, dt, progress, duration)
    rec.set_energy_scale(inputs, q, v)
    fm._use_gravity(gravity)
    try:
        if integrator in ("radau", "bdf"):
            info = _scipy(fm, rec, inputs, q, v, duration, dt, integrator, gravity, follower,
                          rtol, atol)
        else:
            step = {"explicit": _explicit, "implicit": _implicit, "newmark": _newmark}[integrator]
            info = step(fm, rec, inputs, q, v, dt, steps, gravity, follower, newton_tol,
                        max_newton)
    finally:
        rec.close()
        fm.model.armature = fm._armature.copy()
        fm._use_gravity(True)
    return rec.trajectory(info)


def _default_step(fm: "FlexModel", integrator: str, q: np.ndarray) -> float:
    if integrator == "explicit":
        return 0.5 * fm.critical_time_step()
    w = fm.modes(1, actuated="locked").omegas if fm.elastic.any() else np.array([0.0])
    period = 2.0 * math.pi / w[0] if w.size and w[0] > 0 else 1.0
    return period / STEPS_PER_PERIOD


def _accel(fm: "FlexModel", inputs: _Inputs, t: float, q: np.ndarray, v: np.ndarray,
           gravity: bool, follower: bool) -> np.ndarray:
    return fm.forward_dynamics(q, v, inputs.torque(t, q, v), inputs.wrench(t, q, v), gravity,
                               follower)


def _explicit(fm: "FlexModel", rec: _Recorder, inputs: _Inputs, q: np.ndarray, v: np.ndarray,
              h: float, steps: int, gravity: bool, follower: bool, *_: Any) -> dict[str, Any]:
    rec.add(0.0, q, v)
    check_every = 32
    for n in range(1, steps + 1):
        t = (n - 1) * h
        tau = inputs.torque(t, q, v)
        a = fm.forward_dynamics(q, v, tau, inputs.wrench(t, q, v), gravity, follower)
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


def _linear_implicit_step(fm: "FlexModel", rec: _Recorder, inputs: _Inputs, q: np.ndarray,
                          v: np.ndarray, a: np.ndarray, h: float, t: float, armature: np.ndarray,
                          follower: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One Newmark step with the springs and dampers implicit: returns the predictors q̃, ṽ and
    the new acceleration, from which qₙ₊₁ = q̃ + βh²a and vₙ₊₁ = ṽ + γh·a.

    (M + βh²K + γhD) a = τ − K(q̃ − q_ref) − D ṽ − C(q̃, v*) v* − g(q̃) + Jᵀw, solved by one ABA
    call with ``armature`` = βh²K + γhD. The velocity of the (small, non-stiff) Coriolis terms is
    extrapolated with aₙ, v* = ṽ + γh·aₙ, which is O(h²) from vₙ₊₁ where ṽ alone is O(h): that
    keeps the scheme second order.
    """
    model, data = fm.model, fm.data
    qt = q + h * v + h * h * (0.5 - BETA) * a                 # Newmark predictors
    vt = v + h * (1.0 - GAMMA) * a
    rhs = -(fm._stiffness * (qt - fm._q_ref)) - fm._damping * vt
    tau = inputs.torque(t, qt, vt)
    if tau is not None:
        rhs += tau
        rec.add_work(float(tau @ vt), h)
    w = inputs.wrench(t, qt, vt)
    vs = vt + GAMMA * h * a
    model.armature = armature
    try:
        if w is None:
            a = pin.aba(model, data, qt, vs, rhs)
        else:
            a = pin.aba(model, data, qt, vs, rhs, fm._tip_fext(qt, w, follower))
    finally:
        model.armature = fm._armature.copy()
    return qt, vt, a


def _implicit(fm: "FlexModel", rec: _Recorder, inputs: _Inputs, q: np.ndarray, v: np.ndarray,
              h: float, steps: int, gravity: bool, follower: bool, *_: Any) -> dict[str, Any]:
    armature = fm._armature + BETA * h * h * fm._stiffness + GAMMA * h * fm._damping
    bh2, gh = BETA * h * h, GAMMA * h
    a = _accel(fm, inputs, 0.0, q, v, gravity, follower)
    rec.add(0.0, q, v)
    check_every = 16
    for n in range(1, steps + 1):
        t = n * h
        qt, vt, a = _linear_implicit_step(fm, rec, inputs, q, v, a, h, t, armature, follower)
        q = qt + bh2 * a
        v = vt + gh * a
        if n % check_every == 0 or n == steps:
            rec.check(t, q, v)
            rec.tick(check_every if n % check_every == 0 else n % check_every)
        if n % rec.every == 0 or n == steps:
            rec.add(t, q, v)
    return {"steps": steps}


def _derivatives(fm: "FlexModel", q: np.ndarray, v: np.ndarray, tau: np.ndarray | None,
                 w: np.ndarray | None, follower: bool) -> tuple[np.ndarray, np.ndarray]:
    """∂a/∂q and ∂a/∂v of the forward dynamics with springs and dampers (fixed τ and w)."""
    model, data = fm.model, fm.data
    drive = -(fm._stiffness * (q - fm._q_ref)) - fm._damping * v
    if tau is not None:
        drive = drive + tau
    if w is None:
        pin.computeABADerivatives(model, data, q, v, drive)
    else:
        pin.computeABADerivatives(model, data, q, v, drive, fm._tip_fext(q, w, follower))
    minv = np.triu(data.Minv) + np.triu(data.Minv, 1).T
    da_dq = data.ddq_dq - minv * fm._stiffness       # M⁻¹ (−K): column scaling
    da_dv = data.ddq_dv - minv * fm._damping
    return da_dq, da_dv


def _newmark(fm: "FlexModel", rec: _Recorder, inputs: _Inputs, q: np.ndarray, v: np.ndarray,
             h: float, steps: int, gravity: bool, follower: bool, newton_tol: float,
             max_newton: int) -> dict[str, Any]:
    armature = fm._armature + BETA * h * h * fm._stiffness + GAMMA * h * fm._damping
    eye = np.eye(fm.nv)
    bh2, gh = BETA * h * h, GAMMA * h
    a = _accel(fm, inputs, 0.0, q, v, gravity, follower)
    rec.add(0.0, q, v)
    iterations = 0
    for n in range(1, steps + 1):
        t = n * h
        # Initial guess: the linearly implicit step; Newton then solves the full step.
        qt, vt, a = _linear_implicit_step(fm, rec, inputs, q, v, a, h, t, armature, follower)
        for _ in range(max_newton):
            q1, v1 = qt + bh2 * a, vt + gh * a
            tau, w = inputs.torque(t, q1, v1), inputs.wrench(t, q1, v1)
            g = a - fm.forward_dynamics(q1, v1, tau, w, gravity, follower)
            iterations += 1
            if np.abs(g).max() <= newton_tol * (1.0 + np.abs(a).max()):
                break
            da_dq, da_dv = _derivatives(fm, q1, v1, tau, w, follower)
            a = a - scipy.linalg.solve(eye - bh2 * da_dq - gh * da_dv, g, check_finite=False)
        q = qt + bh2 * a
        v = vt + gh * a
        rec.check(t, q, v)
        rec.tick()
        if n % rec.every == 0 or n == steps:
            rec.add(t, q, v)
    return {"steps": steps, "newton_iterations": iterations}


def _scipy(fm: "FlexModel", rec: _Recorder, inputs: _Inputs, q0: np.ndarray, v0: np.ndarray,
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

    samples = np.arange(0, int(math.floor(duration / dt + 1e-9)) + 1) * dt
    if samples[-1] < duration - 1e-12 * duration:
        samples = np.append(samples, duration)
    samples = samples[:: rec.every] if rec.every > 1 else samples
    method = "Radau" if integrator == "radau" else "BDF"
    tol_abs = rtol * 1e-3 if atol is None else atol
    sol = scipy.integrate.solve_ivp(rhs, (0.0, duration), np.concatenate((q0, v0)), method=method,
                                    t_eval=samples, jac=jac, rtol=rtol, atol=tol_abs)
    for t, y in zip(sol.t, sol.y.T):
        rec.add(float(t), y[:nv], y[nv:])
    if sol.status != 0:
        t_fail = float(sol.t[-1]) if sol.t.size else 0.0
        raise SimulationError(f"solve_ivp ({method}) failed at t = {t_fail:.6g} s: {sol.message}",
                              t_fail, rec.trajectory())
    return {"nfev": sol.nfev, "njev": sol.njev, "nlu": sol.nlu}
