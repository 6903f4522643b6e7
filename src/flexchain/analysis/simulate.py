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
ρ∞ = 1), and held over it (see :class:`flexchain.analysis.inputs.Held`): a step input keeps
its impulse.

The drivers: :mod:`flexchain.analysis.implicit` ("implicit", "newmark"),
:mod:`flexchain.analysis.drivers` ("explicit", "radau", "bdf"); what a run keeps and checks:
:mod:`flexchain.analysis.recorder`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from flexchain.analysis.drivers import run_explicit, run_scipy
from flexchain.analysis.energy_guard import ENERGY_TOL
from flexchain.analysis.implicit import DEFAULT_RHO_INF, ImplicitDriver
from flexchain.analysis.inputs import Inputs
from flexchain.analysis.integrators import GeneralizedAlpha
from flexchain.analysis.recorder import Recorder
from flexchain.analysis.trajectory import Trajectory
from flexchain.errors import SpecError
from flexchain.validation import boolean, positive, vector

if TYPE_CHECKING:  # pragma: no cover
    from flexchain.model.core import ChainModel

__all__ = ["simulate", "INTEGRATORS", "DEFAULT_RHO_INF"]

INTEGRATORS = ("implicit", "newmark", "explicit", "radau", "bdf")
#: Defaults of the implicit step's convergence options (rad; iterations of each kind).
NEWTON_TOL, MAX_NEWTON = 1e-10, 20
#: Default number of steps per first-mode period for the fixed-step implicit integrators.
STEPS_PER_PERIOD = 60
#: Most samples kept by default (longer runs record every k-th step).
MAX_SAMPLES = 20_000


def simulate(fm: ChainModel, duration: float, dt: float | None = None, q0: Any = None,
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
        (``info.jumps``); measured on a bang-bang hub slew (N = 10 and 50), the same steps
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
        not converge (counted in ``info.energy_cuts``). Default 1e-3; None switches the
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
        half first-mode period (``implicit.ImplicitDriver.SMOOTH_WINDOW``), not each step's, so
        that it does not follow the phase of a resolved vibration, and a step is accepted up to 2× the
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
        ``info`` (:class:`~flexchain.analysis.trajectory.StepStatistics`) holds the steps taken (and rejected, with ``rtol``), the iterations (ABA calls),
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
    inputs = Inputs(fm, torque, tip_wrench)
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
    rec = Recorder(fm, steps, record_every, integrator, dt, progress, duration)
    rec.set_energy_scale(inputs, q, v, gravity)
    try:
        with fm.gravity_scope(gravity):
            if integrator in ("radau", "bdf"):
                info = run_scipy(fm, rec, inputs, q, v, duration, dt, integrator, follower,
                                 1e-8 if rtol is None else rtol, atol)
            elif integrator == "explicit":
                info = run_explicit(fm, rec, inputs, q, v, dt, steps, follower)
            else:
                driver = ImplicitDriver(fm, rec, inputs, scheme, follower, newton_tol,
                                        integrator == "newmark", max_newton, energy_tol)
                if adaptive:
                    assert rtol is not None
                    period = _first_period(fm)
                    info = driver.adaptive(q, v, duration, dt,
                                           min(dt, period / STEPS_PER_PERIOD),
                                           min(duration, period / 8.0), rtol,
                                           rtol * 1e-3 if atol is None else atol, breaks,
                                           horizon, motion, period=period)
                else:
                    info = driver.fixed(q, v, dt, steps)
    finally:
        rec.close()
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


def _motion(fm: ChainModel, value: Any, adaptive: bool) -> np.ndarray | None:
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


def _first_period(fm: ChainModel) -> float:
    w = fm.modes(1, actuated="locked").omegas if fm.elastic.any() else np.array([0.0])
    return 2.0 * math.pi / w[0] if w.size and w[0] > 0 else 1.0


def _default_step(fm: ChainModel, integrator: str, q: np.ndarray) -> float:
    if integrator == "explicit":
        return 0.5 * fm.critical_time_step()
    return _first_period(fm) / STEPS_PER_PERIOD
