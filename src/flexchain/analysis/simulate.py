"""Time simulation of a FlexModel: converged implicit SDIRK and generalized-α, explicit, scipy's
stiff solvers.

The springs make the equations stiff: the short end pieces vibrate fast and ω_max grows like N²,
so an explicit step must stay below 2/ω_max (:meth:`FlexModel.critical_time_step`). Integrators:

``"sdirk"`` (default)
    Alexander's 3-stage third-order L-stable SDIRK (:mod:`flexchain.analysis.sdirk`), each stage
    solved like the generalized-α step; no numerical damping of the resolved modes beyond
    0.026 (ωh)³ per radian, the unresolved ones removed within a step. Its default step keeps the
    first mode's amplitude loss over the run within 0.5 %
    (:func:`flexchain.analysis.sdirk.steps_per_period`). Fixed or error-controlled steps.
    Chosen as the default by the vibration grid (benchmarks/vibration_grid.md): on a link
    swinging for 93 periods its elastic deflection is 1.9 % off at the default step where
    generalized-α's is 30 % off, and from kinked starts it passes no energy from the
    unresolved end modes to the resolved ones; it costs about 6 ABA calls per step on a small
    vibration, generalized-α 2–3.
``"implicit"``
    Generalized-α (Chung–Hulbert, spectral radius ``rho_inf``, default :data:`DEFAULT_RHO_INF`),
    every step solved to convergence on the full nonlinear equations with an O(N) iteration
    preconditioned by the effective-mass ABA (springs and dampers through ``model.armature``),
    falling back to Newton with the full tangent and to step cutting when it stalls
    (:mod:`flexchain.analysis.integrators`). Second order; ``rho_inf = 1`` is the trapezoidal rule
    (no numerical damping), ``rho_inf < 1`` damps the modes a step does not resolve (ωh ≫ 1)
    towards ``rho_inf`` per step. Fixed steps (``dt``) or error-controlled steps (``rtol``).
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

Inputs (torques, tip forces and moments) are sampled by the implicit integrators once per step,
at the midpoint tₙ + h/2 ("sdirk") or at the scheme's intermediate time tₙ + (1 − α_f)h
("implicit", "newmark": Chung–Hulbert's t_{n+1−α_f}; the midpoint for ρ∞ = 1), and held over
it (see :class:`flexchain.analysis.inputs.Held`): a step input keeps
its impulse.

When a callback is evaluated (``torque``, ``tip_force``, ``tip_moment`` given as a function
f(t, q, v)): ``"sdirk"``/``"implicit"``/``"newmark"`` with fixed steps call it once per step
at tₙ + c·h (c = ½, or 1 − α_f) with the state extrapolated there, qₙ + c·h·vₙ, and hold the
value;
``"explicit"`` calls it at each step's start tₙ (2e-6·h after it when the run has switch
times) and holds it; error-controlled steps (``rtol``) add calls just inside both ends of each
trial step (and a midpoint for ρ∞ < 0.11) to find a jump, then bisect it on the inputs alone
(:class:`flexchain.analysis.implicit.ImplicitDriver`);
``"radau"``/``"bdf"`` call it wherever scipy's stages fall. So a change of the input between two
samples is not seen: a pulse shorter than a step is missed, or held over a whole step when a
sample falls inside it. Inputs given as :class:`flexchain.analysis.Schedule` or
:class:`flexchain.analysis.Pulse` carry their switch times: fixed steps are split at them,
error-controlled steps end on them (they join ``breakpoints``), and scipy's solvers restart at
them, so each constant piece keeps its exact impulse. For a plain function the fixed-step
drivers also call it 1e-6·h inside both ends of each step (``"explicit"``: at the midpoint of
the step's start and end states and 1e-6·h before its end), two extra calls per step and no
Pinocchio call (none at all for a constant input), and warn once per input
(:class:`flexchain.analysis.schedules.InputSwitchWarning`), naming the input, the step and the
remedy, where these samples and the held one show a jump inside the step
(:data:`flexchain.analysis.schedules.SWITCH_TOL`); a switch on a step's end is not one, and a
pulse that falls between all the samples stays invisible. Where the steps with a jump can have
missed more than :data:`flexchain.analysis.schedules.MISSED_IMPULSE` of the impulse the held
samples gave over the run (a hammer blow), the run ends with a SimulationError.

A start whose vibration energy lies mostly in modes the implicit step does not resolve is
refused before the run where their ringing's push on the modes below is estimated above
:data:`flexchain.analysis.excitation.COUPLING_LIMIT` of their motion, unless
``rough_start="remove"`` (:mod:`flexchain.analysis.excitation`).

An implicit run at the default step (no ``dt``) whose steps removed more than
:data:`flexchain.analysis.methods.LOSS_WARNING` of the motion's energy beyond the dampers' is
redone with error-controlled steps (``rtol`` = :data:`flexchain.analysis.methods.REDO_RTOL`),
unless an input is a plain function (a callback is never called over the same times twice: it
may hold state), and then warned about; a redo beyond ``limits`` gives the first run, warned.
Each run keeps the accuracy warnings it gave in ``Trajectory.warnings``.

The methods, each with its options, their checks and its default step, and their registry:
:mod:`flexchain.analysis.methods`; the drivers: :mod:`flexchain.analysis.implicit`
("implicit", "newmark"), :mod:`flexchain.analysis.drivers` ("explicit", "radau", "bdf"); what
a run keeps and checks: :mod:`flexchain.analysis.recorder`.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Any

import numpy as np

from flexchain.analysis import methods
from flexchain.analysis import modes as modes_mod
from flexchain.analysis.actuation import actuation
from flexchain.analysis.bounds import Budget, check_count, check_step, step_floor
from flexchain.analysis.energy_guard import ENERGY_TOL
from flexchain.analysis.implicit import DEFAULT_RHO_INF
from flexchain.analysis.inputs import Inputs, tip_load
from flexchain.analysis.methods import (
    MAX_NEWTON,
    MIN_STEPS_PER_PERIOD,
    NEWTON_TOL,
    RIGID_PERIOD,
    STEPS_PER_PERIOD,
)
from flexchain.analysis.recorder import Recorder
from flexchain.analysis.schedules import Schedule, SwitchWatch, switch_times
from flexchain.analysis.trajectory import StepStatistics, Trajectory
from flexchain.chain.memory import check_simulation_fits
from flexchain.deprecation import positional_keywords, withdrawn_keywords
from flexchain.errors import SimulationError, SpecError
from flexchain.limits import Limits, resolve
from flexchain.model.dynamics import accelerations
from flexchain.threads import single_threaded_blas
from flexchain.validation import positive, vector

if TYPE_CHECKING:  # pragma: no cover
    from flexchain.model.core import ChainModel

# with the defaults of FlexModel.simulate's options and of its step
__all__ = ["simulate", "INTEGRATORS", "DEFAULT_INTEGRATOR", "REMOVED_OPTIONS", "DEFAULT_RHO_INF",
           "ENERGY_TOL",
           "NEWTON_TOL", "MAX_NEWTON", "STEPS_PER_PERIOD", "MIN_STEPS_PER_PERIOD", "RIGID_PERIOD",
           "MAX_SAMPLES"]

#: The integrators' names (:data:`flexchain.analysis.methods.METHODS`).
INTEGRATORS = tuple(methods.METHODS)
#: The integrator ``simulate`` uses unless told.
DEFAULT_INTEGRATOR = "sdirk"
#: Most samples kept by default (longer runs record every k-th step).
MAX_SAMPLES = 20_000
#: Options of earlier releases, refused with what to do instead.
REMOVED_OPTIONS = {
    name: "it saved only 2–7 % of the steps; error-controlled steps take rtol alone, "
          "e.g. rtol=1e-3"
    for name in ("horizon", "motion")}


def _start_acceleration(fm: ChainModel, inputs: Inputs, act: Any, q: np.ndarray,
                        v: np.ndarray, gravity: bool, follower: bool) -> np.ndarray:
    """The accelerations at t = 0, rad/s², under the actuators and the constant inputs (an input
    function is not called for it: its samples are the integrator's, as documented)."""
    tau, w = inputs.sample(0.0, q, v) if inputs.constant else (None, None)
    if act is not None:
        tau = act.torque(0.0, q, v) if tau is None else tau + act.torque(0.0, q, v)
    with fm.gravity_scope(gravity):
        return accelerations(fm, q, v, tau, w, follower)


@withdrawn_keywords(**REMOVED_OPTIONS)
@positional_keywords("tip_wrench", "integrator", "gravity", "follower", "progress",
                     "record_every", "rtol", "atol", "rho_inf", "newton_tol", "max_newton",
                     "breakpoints", "energy_tol")
@single_threaded_blas()
def simulate(fm: ChainModel, duration: float, dt: float | None = None, q0: Any = None,
             v0: Any = None, torque: Any = None, *, tip_force: Any = None,
             tip_moment: Any = None, integrator: str = DEFAULT_INTEGRATOR, gravity: bool = True,
             follower: bool = False, progress: bool | None = None,
             record_every: int | None = None, tip_wrench: Any = None,
             limits: Limits | None = None, actuators: Any = None,
             **options: Any) -> Trajectory:
    """Simulate the motion of ``fm`` for ``duration`` s: :meth:`flexchain.FlexModel.simulate`,
    where the parameters, the result and the errors are documented (SI units); ``options``
    are the method's (:data:`flexchain.analysis.methods.OPTIONS`: ``rtol``, ``rho_inf``, ...)."""
    def run(may_redo: bool = True, **redo: Any) -> tuple[Trajectory, dict[str, Any] | None]:
        return _simulate(fm, duration, dt, q0, v0, torque, tip_force=tip_force,
                         tip_moment=tip_moment, integrator=integrator, gravity=gravity,
                         follower=follower, progress=progress, record_every=record_every,
                         tip_wrench=tip_wrench, limits=limits, actuators=actuators,
                         may_redo=may_redo, **{**options, **redo})

    traj, redo = run()
    if redo is None:
        return traj
    try:                 # the default step came out wrong: error-controlled steps
        return run(**redo)[0]
    except (SimulationError, SpecError):   # beyond the limits: the first run, warned
        return run(may_redo=False)[0]


def _simulate(fm: ChainModel, duration: float, dt: float | None, q0: Any, v0: Any,
              torque: Any, *, tip_force: Any, tip_moment: Any, integrator: str,
              gravity: bool, follower: bool, progress: bool | None,
              record_every: int | None, tip_wrench: Any, limits: Limits | None,
              actuators: Any, may_redo: bool = True,
              **options: Any) -> tuple[Trajectory, dict[str, Any] | None]:
    """The run, and the options of a second one when its default step came out wrong
    (``may_redo``: else it is warned about)."""
    limits = resolve(limits)
    cls = methods.lookup(integrator)
    duration = positive("duration", duration)
    q = fm.neutral() if q0 is None else vector("q0", q0, fm.nq, "rad").copy()
    v = np.zeros(fm.nv) if v0 is None else vector("v0", v0, fm.nv, "rad/s").copy()
    _check_representable(fm, q)
    m = fm.algorithms.crba(fm.model, fm.data, q)
    m = np.triu(m) + np.triu(m, 1).T                # the inertia at the start, kg·m², kg
    modes_mod.check_scales(m, np.diag(fm.stiffness), lambda: fm.joint_names)
    method = cls.configure(options, limits)
    inputs = Inputs(fm, torque, tip_load(tip_force, tip_moment, tip_wrench))
    act = actuation(fm, actuators)      # PD actuators on driven joints, inside the step
    switches = switch_times(duration, torque, tip_force, tip_moment, tip_wrench,
                            *(() if act is None else act.functions))
    watch = SwitchWatch(fm.nv, torque, tip_force, tip_moment, tip_wrench, method.say)
    chosen = None                       # how the default step was chosen (None: dt given)
    if dt is None:
        dt, chosen = method.default_step(fm, duration)
    dt = positive("dt", dt)
    if record_every is not None and (isinstance(record_every, bool)
                                     or not isinstance(record_every, int) or record_every < 1):
        raise SpecError("record_every", record_every, "an integer >= 1")
    # refuse, before allocating, a run whose samples would not fit in memory, then one whose
    # step or step count is beyond the limits
    check_simulation_fits(fm.nv, duration, dt, method.name, record_every, MAX_SAMPLES)
    check_step(fm, m, duration, dt, limits, chosen)
    check_count(duration, dt, limits, chosen, "output samples" if method.samples else "steps")
    if chosen is None:
        method.check_step(fm, dt, duration)
    if fm.nv and fm.elastic.any():
        a0 = _start_acceleration(fm, inputs, act, q, v, gravity, follower)
        with fm.gravity_scope(gravity):
            method.check_start(fm, m, q, v, a0, dt, duration)
    steps = max(1, int(math.ceil(duration / dt - 1e-9)))
    if steps + switches.size > limits.max_steps:    # each switch time can add a step
        raise SpecError("switch times", f"{switches.size} in the run", "at most "
                        f"limits.max_steps = {limits.max_steps} steps with the {steps} of dt")
    if not method.samples:
        dt = duration / steps          # a whole number of steps ends exactly at `duration`
    if record_every is None:
        record_every = max(1, int(math.ceil(steps / MAX_SAMPLES)))
    rec = Recorder(fm, steps, record_every, method.name, dt, progress, duration,
                   lambda: method.hint(fm))
    if fm.nv == 0:
        return _motionless(rec, duration, dt, steps, method.samples), None
    rec.set_energy_scale(inputs, q, v, gravity)
    run = methods.Run(fm, rec, inputs, q, v, duration, dt, steps, follower,
                      Budget(rec, limits, duration, step_floor(fm, m, limits)), switches, watch,
                      act)
    try:
        with fm.gravity_scope(gravity):
            info = method.run(run)
        try:
            watch.finish(duration)
        except SimulationError as exc:
            exc.trajectory = rec.trajectory(info)
            raise
    except SimulationError as exc:     # a failed run is not to be trusted, whatever it said
        if isinstance(exc.trajectory, Trajectory):
            exc.trajectory = dataclasses.replace(exc.trajectory, warnings=(
                *method.said, f"the run failed: {exc}"))
        raise
    finally:
        rec.close()
    # a run that calls the user's code is not redone: a callback may hold state
    calls = watch.plain or (act is not None and any(not isinstance(f, Schedule)
                                                    for f in act.functions))
    redo = None if chosen is None or calls or not may_redo else method.redo(info)
    if redo is None:
        method.check_end(info, duration, dt)
    rtol = getattr(method, "rtol", None)
    traj = rec.trajectory(info if rtol is None else dataclasses.replace(info, rtol=rtol))
    return dataclasses.replace(traj, warnings=tuple(method.said)), redo


def _check_representable(fm: ChainModel, q: np.ndarray) -> None:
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


def _motionless(rec: Recorder, duration: float, dt: float, steps: int,
                samples: bool) -> Trajectory:
    """The trajectory of a model with no joint (nv = 0): nothing moves, so the samples of the
    run's time grid are recorded without integrating."""
    if samples:
        kept = rec.output_times(duration, dt)
    else:
        kept = np.linspace(0.0, duration, steps + 1)[:: rec.every]
        kept = kept if kept[-1] == duration else np.append(kept, duration)
    for t in kept:
        rec.add(float(t), np.zeros(0), np.zeros(0))
    rec.close()
    return rec.trajectory(StepStatistics(steps=steps))
