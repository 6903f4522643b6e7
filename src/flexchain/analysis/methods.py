"""The integration methods of a simulation, one class each, and their registry :data:`METHODS`.

A method owns the options it takes (the keyword-only parameters of its ``__init__``, their
defaults and checks), its default step, the checks of a given step, of the start and of the
end (its accuracy warnings), what to try after a blow-up, and its run. An option that one
method takes is refused by another when given (not its default), naming those that take it.
:data:`METHODS` lists the integrators: adding one is one class and one entry there.
:class:`Run` is what :func:`flexchain.analysis.simulate.simulate` hands every run: the model,
the recorder, the inputs, the start, the step or output interval, the switch times and the
budget (SI units).
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import warnings
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
import scipy.linalg

from flexchain.analysis import excitation
from flexchain.analysis import modes as modes_mod
from flexchain.analysis.bounds import check_rtol
from flexchain.analysis.drivers import run_explicit, run_scipy
from flexchain.analysis.energy_guard import ENERGY_TOL
from flexchain.analysis.implicit import DEFAULT_RHO_INF, ImplicitDriver
from flexchain.analysis.integrators import GeneralizedAlpha
from flexchain.analysis.sdirk import DEFAULT as DEFAULT_TABLEAU
from flexchain.analysis.sdirk import Tableau, steps_per_period
from flexchain.deprecation import outside_stacklevel
from flexchain.errors import FlexchainError, SpecError, UnresolvedModeWarning
from flexchain.validation import choice, positive

if TYPE_CHECKING:  # pragma: no cover
    from flexchain.analysis.actuation import Actuation
    from flexchain.analysis.bounds import Budget
    from flexchain.analysis.inputs import Inputs
    from flexchain.analysis.recorder import Recorder
    from flexchain.analysis.schedules import SwitchWatch
    from flexchain.analysis.trajectory import StepStatistics
    from flexchain.limits import Limits
    from flexchain.model.core import ChainModel

__all__ = ["Method", "Run", "METHODS", "OPTIONS", "lookup", "refusal", "Implicit", "Newmark",
           "Explicit", "Radau", "BDF", "first_period", "NEWTON_TOL", "MAX_NEWTON",
           "STEPS_PER_PERIOD", "MIN_STEPS_PER_PERIOD", "RIGID_PERIOD", "LOSS_WARNING"]

#: Defaults of the implicit step's convergence options (rad; iterations of each kind).
NEWTON_TOL, MAX_NEWTON = 1e-10, 20
#: Default number of steps per first-mode period for the fixed-step implicit integrators.
STEPS_PER_PERIOD = 60
#: Fewest steps per period of the first flexible mode before a given dt is warned about.
MIN_STEPS_PER_PERIOD = 10
#: Share of the motion's energy the implicit steps of a run's second half may remove beyond
#: the dampers' and the inputs' work before the run warns: steady numerical damping of the
#: modes the run excites (2.5 % per half run: 5 % of the energy, 2.5 % of the vibration's
#: amplitude, over a whole run).
LOSS_WARNING = 0.025
#: The tolerance of the redo of a run at the default step that removed over LOSS_WARNING.
REDO_RTOL = 1e-3
#: Reference period, s, of a model without an elastic joint (no natural period): its default
#: step is RIGID_PERIOD / STEPS_PER_PERIOD, for every integrator.
RIGID_PERIOD = 1.0


@dataclasses.dataclass(frozen=True)
class Run:
    """What a method's run is given. ``q`` (rad) and ``v`` (rad/s) are the start (the
    fixed-step drivers update them in place); ``dt`` is the step, s, or the output interval
    where the method chooses its steps (:attr:`Method.samples`); ``steps`` the number of steps
    (of output samples) over ``duration`` s; ``switches`` the inputs' switch times, s."""

    fm: ChainModel
    rec: Recorder
    inputs: Inputs
    q: np.ndarray
    v: np.ndarray
    duration: float
    dt: float
    steps: int
    follower: bool
    budget: Budget
    switches: np.ndarray
    watch: SwitchWatch
    actuation: Actuation | None = None


class Method:
    """An integrator: its options (the keyword-only parameters of ``__init__``, checked
    there), its default step, its check of a given step, its hint after a blow-up, its run."""

    #: The integrator's name, as ``simulate(integrator=...)`` takes it.
    name: ClassVar[str]
    #: ``dt`` is the output interval and the method chooses its steps (error control).
    samples: bool = False

    def __init__(self, limits: Limits) -> None:
        self.limits = limits
        self.said: list[str] = []       # the accuracy warnings given (Trajectory.warnings)

    def say(self, warning: Warning | None) -> None:
        """Give ``warning`` (if any) to the caller and keep its message."""
        if warning is not None:
            self.said.append(str(warning))
            warnings.warn(warning, stacklevel=outside_stacklevel())

    @classmethod
    def configure(cls, options: dict[str, Any], limits: Limits) -> Method:
        """The method with ``options`` (name: value; any of :data:`OPTIONS`), checked: a bad
        value, or an option given (not its default) that this method does not take, is refused
        (SpecError); a name no method takes is a TypeError, as for any function."""
        own = cls.options()
        for name, value in options.items():
            if name not in OPTIONS:
                raise TypeError(f"simulate() got an unexpected keyword argument {name!r}")
            if name not in own and not _is_default(value, OPTIONS[name]):
                raise refusal(name, value, cls.name)
        return cls(limits, **{k: v for k, v in options.items() if k in own})

    @classmethod
    def options(cls) -> dict[str, Any]:
        """The options this method takes and their defaults."""
        params = inspect.signature(cls.__init__).parameters.values()
        return {p.name: p.default for p in params if p.kind is p.KEYWORD_ONLY}

    def default_step(self, fm: ChainModel, duration: float) -> tuple[float, str]:
        """The default step, s, of a run of ``duration`` s and how it was chosen (for the
        messages that refuse it): the first flexible period with the actuated joints free, over
        :data:`STEPS_PER_PERIOD`."""
        # the run moves its actuated joints (a hub turns under its torque or its link's
        # reaction): the first flexible mode it excites is that of the free hub (7.53 Hz for
        # the README's slewing link, against 3.26 Hz with the hub held)
        period = first_period(fm, "free")
        return period / STEPS_PER_PERIOD, (f"the default: the first natural period "
                                           f"{period:.3g} s (actuated joints free) / "
                                           f"{STEPS_PER_PERIOD}")

    def check_step(self, fm: ChainModel, dt: float, duration: float) -> None:
        """Check a step ``dt`` (s) the caller gave for a run of ``duration`` s (warnings)."""

    def check_start(self, fm: ChainModel, m: np.ndarray, q: np.ndarray, v: np.ndarray,
                    a: np.ndarray, dt: float, duration: float) -> None:
        """Check the start against the step (warnings, or SimulationError): ``m`` the
        joint-space inertia (kg·m², kg), ``q`` the angles (rad), ``v`` the velocities (rad/s),
        ``a`` the accelerations under the inputs at t = 0 (rad/s²), ``dt`` the step or the
        output interval, s, of a run of ``duration`` s; the model's gravity as the run's."""

    def check_end(self, info: StepStatistics, duration: float, dt: float) -> None:
        """Check the finished run (warnings): ``info`` its statistics, ``duration`` s, ``dt``
        the step or the output interval, s."""

    def hint(self, fm: ChainModel) -> str:
        """What to try after the run blew up."""
        return "use a smaller rtol or integrator='implicit'"

    def redo(self, info: StepStatistics) -> dict[str, Any] | None:
        """The options of a second run when this one, at its default fixed step, came out
        wrong (``info`` its statistics), else None."""
        return None

    def run(self, r: Run) -> StepStatistics:
        """Integrate, recording into ``r.rec``; the model's gravity as it is set."""
        raise NotImplementedError


class Implicit(Method):
    """Generalized-α, each step converged with the O(N) iteration (Newton as a fallback):
    fixed steps, or error-controlled ones with ``rtol``."""

    name = "implicit"
    #: Newton's method at every iteration (the expensive reference) instead of the O(N) one.
    newton = False
    #: The spectral radius without ``rho_inf``.
    rho_default = DEFAULT_RHO_INF

    def __init__(self, limits: Limits, *, rtol: float | None = None,
                 atol: float | None = None, rho_inf: float | None = None,
                 newton_tol: float = NEWTON_TOL, max_newton: int = MAX_NEWTON,
                 breakpoints: Any = None, energy_tol: float | None = ENERGY_TOL,
                 rough_start: str = "raise") -> None:
        super().__init__(limits)
        self.remove = choice("rough_start", rough_start, ("raise", "remove")) == "remove"
        self.scheme = GeneralizedAlpha.from_rho(
            self.rho_default if rho_inf is None else _spectral_radius(rho_inf))
        self.rtol = _rtol(rtol, limits)
        self.atol = None if atol is None else positive("atol", atol)
        self.newton_tol = positive("newton_tol", newton_tol)
        self.energy_tol = math.inf if energy_tol is None else positive("energy_tol", energy_tol)
        if isinstance(max_newton, bool) or not isinstance(max_newton, int) or max_newton < 1:
            raise SpecError("max_newton", max_newton, "an integer >= 1")
        self.max_newton = max_newton
        self.samples = self.rtol is not None
        if breakpoints is not None and not self.samples:
            raise refusal("breakpoints", breakpoints, self.name)
        self.breakpoints = None if breakpoints is None else _times("breakpoints", breakpoints)
        self.rough_start = False        # whether the start was warned about (check_start)

    def check_step(self, fm: ChainModel, dt: float, duration: float) -> None:
        if not self.samples:
            self.say(_unresolved(fm, dt, duration, self.scheme_for_driver()))

    def check_start(self, fm: ChainModel, m: np.ndarray, q: np.ndarray, v: np.ndarray,
                    a: np.ndarray, dt: float, duration: float) -> None:
        # under rtol the first step is at most the default one (and the error control
        # filters the modes a step leaves unresolved: it does not shrink to resolve them)
        h = dt if not self.samples else min(dt, first_period(fm) / STEPS_PER_PERIOD)
        said = excitation.rough_start(fm, m, q, v, a, h, self.scheme_for_driver(),
                                      MIN_STEPS_PER_PERIOD, duration, self.remove)
        self.rough_start = said is not None
        self.say(said)

    def redo(self, info: StepStatistics) -> dict[str, Any] | None:
        # the default step removed the energy of modes the run excites (a large motion feeding
        # its higher modes: a soft strip released straight, 13 % elastic error): error control
        return {"rtol": REDO_RTOL} if self.rtol is None and self._lost(info) else None

    def _lost(self, info: StepStatistics) -> bool:
        # a rough start's unresolved vibration is removed on purpose, and said at the start
        removed = info.energy_removed
        return not self.rough_start and removed is not None and removed > LOSS_WARNING

    def check_end(self, info: StepStatistics, duration: float, dt: float) -> None:
        if not self._lost(info):
            return
        removed = float(info.energy_removed)  # type: ignore[arg-type]
        if self.rtol is not None:
            what = f"a smaller rtol than {self.rtol:g} (e.g. {self.rtol / 10:g})"
        else:
            what = f"a dt below the {dt:.3g} s used, or error-controlled steps (rtol=1e-3)"
        lost = 1.0 - math.sqrt(max(0.0, 1.0 - 2.0 * removed))
        self.say(UnresolvedModeWarning(
            f"the implicit steps of the run's second half ({duration / 2:g} s) removed "
            f"{removed:.1%} of the motion's energy beyond the dampers' share and the inputs' "
            "work: numerical damping of modes the run excites (a large motion feeds its higher "
            f"modes), so the vibration's amplitude may come out about {lost:.0%} low over the "
            f"run and its phase late; use {what}"))

    def scheme_for_driver(self) -> GeneralizedAlpha | Tableau:
        """The step the driver takes."""
        return self.scheme

    def max_step(self, fm: ChainModel, duration: float, period: float) -> float:
        """The longest error-controlled step, s: an eighth of the first flexible ``period``
        (s, actuated joints locked), within the run's ``duration`` (s)."""
        return min(duration, period / 8.0)

    def hint(self, fm: ChainModel) -> str:
        return ("use a smaller dt, error-controlled steps (rtol=1e-4, no dt), or more "
                "numerical damping of the unresolved modes (integrator='implicit' with "
                f"rho_inf below the default {DEFAULT_RHO_INF:g}, e.g. rho_inf=0.5)")

    def run(self, r: Run) -> StepStatistics:
        driver = ImplicitDriver(r.fm, r.rec, r.inputs, self.scheme_for_driver(), r.follower,
                                self.newton_tol, self.newton, self.max_newton,
                                self.energy_tol, r.budget, r.actuation)
        if self.rtol is None:
            return driver.fixed(r.q, r.v, r.dt, r.steps, r.switches, r.watch)
        breaks = self.breakpoints
        if r.switches.size:                 # the steps end on them too
            breaks = r.switches if breaks is None else np.union1d(breaks, r.switches)
        period = first_period(r.fm)
        return driver.adaptive(r.q, r.v, r.duration, r.dt, min(r.dt, period / STEPS_PER_PERIOD),
                               self.max_step(r.fm, r.duration, period), self.rtol,
                               self.rtol * 1e-3 if self.atol is None else self.atol, breaks,
                               relax=self.rough_start)


class Newmark(Implicit):
    """The implicit step with Newton's method at every iteration, ``rho_inf = 1`` by default."""

    name = "newmark"
    newton = True
    rho_default = 1.0


class SDIRK(Implicit):
    """Alexander's L-stable, stiffly accurate third-order SDIRK
    (:mod:`flexchain.analysis.sdirk`), each stage converged like the generalized-α step: fixed
    steps, or error-controlled ones with ``rtol``. No ``rho_inf``: the modes a step does not
    resolve are removed within it."""

    name = "sdirk"

    def __init__(self, limits: Limits, *, rtol: float | None = None,
                 atol: float | None = None, newton_tol: float = NEWTON_TOL,
                 max_newton: int = MAX_NEWTON, breakpoints: Any = None,
                 energy_tol: float | None = ENERGY_TOL, rough_start: str = "raise") -> None:
        super().__init__(limits, rtol=rtol, atol=atol, newton_tol=newton_tol,
                         max_newton=max_newton, breakpoints=breakpoints,
                         energy_tol=energy_tol, rough_start=rough_start)
        self.tableau = DEFAULT_TABLEAU

    def default_step(self, fm: ChainModel, duration: float) -> tuple[float, str]:
        """The first flexible period (actuated joints free) over enough steps that the mode
        loses at most :data:`flexchain.analysis.sdirk.AMPLITUDE_BUDGET` of its amplitude over
        the run (:func:`flexchain.analysis.sdirk.steps_per_period`, at least
        :data:`STEPS_PER_PERIOD`)."""
        period = first_period(fm, "free")
        per = (steps_per_period(self.tableau, duration / period, STEPS_PER_PERIOD)
               if fm.elastic.any() else STEPS_PER_PERIOD)
        return period / per, (f"the default: the first natural period {period:.3g} s "
                              f"(actuated joints free) / {per}")

    def hint(self, fm: ChainModel) -> str:
        return "use a smaller dt or error-controlled steps (rtol=1e-4, no dt)"

    def scheme_for_driver(self) -> GeneralizedAlpha | Tableau:
        return self.tableau

    def max_step(self, fm: ChainModel, duration: float, period: float) -> float:
        """At most the default step too, which bounds the first mode's amplitude loss over
        the run that a local error estimate does not see (a link swinging 93 periods at
        ``rtol=1e-3``: 3.3 % off with steps of up to T₁/8, 1.9 % with this)."""
        return min(super().max_step(fm, duration, period), self.default_step(fm, duration)[0])


class Explicit(Method):
    """Semi-implicit (symplectic) Euler: fixed steps, no option of its own."""

    name = "explicit"

    def default_step(self, fm: ChainModel, duration: float) -> tuple[float, str]:
        """Half the critical step; with dampers and no spring, the dampers' time scale."""
        if fm.elastic.any():
            with fm.gravity_scope():
                critical = modes_mod.critical_time_step(fm, None, None)
            if math.isfinite(critical):
                return 0.5 * critical, f"the default: half the critical step {critical:.3g} s"
        if fm.nv and not fm.elastic.any() and fm.has_damping:
            # no spring: the dampers set the time scale (explicit limit 2/λ_max(M⁻¹D)), M at 0
            m = fm.algorithms.crba(fm.model, fm.data, fm.neutral())
            m = np.triu(m) + np.triu(m, 1).T
            rate = float(scipy.linalg.eigh(np.diag(fm.damping), m, eigvals_only=True)[-1])
            if rate > 0.0:     # the fastest decay, time constant 1/rate, resolved as a period
                period = min(2.0 * math.pi / rate, RIGID_PERIOD)
                return period / STEPS_PER_PERIOD, (
                    f"the default: 2π × the dampers' fastest time constant 1/λ_max(M⁻¹D) = "
                    f"{1.0 / rate:.3g} s, over {STEPS_PER_PERIOD}")
        return super().default_step(fm, duration)

    def hint(self, fm: ChainModel) -> str:
        with fm.gravity_scope():
            critical = modes_mod.critical_time_step(fm)
        return ("use a smaller dt (the explicit limit here is 2/ω_max = "
                f"{critical:.3g} s) or integrator='implicit'")

    def run(self, r: Run) -> StepStatistics:
        return run_explicit(r.fm, r.rec, r.inputs, r.q, r.v, r.dt, r.steps, r.follower,
                            r.budget, r.switches, r.watch, r.actuation)


class Radau(Method):
    """scipy's ``solve_ivp`` with this method and the analytic Jacobian; ``dt`` is the output
    interval. ``rtol`` defaults to 1e-8, ``atol`` to rtol × 1e-3 rad."""

    name = "radau"
    samples = True

    def __init__(self, limits: Limits, *, rtol: float | None = None,
                 atol: float | None = None) -> None:
        super().__init__(limits)
        given = _rtol(rtol, limits)
        self.rtol = 1e-8 if given is None else given
        self.atol = None if atol is None else positive("atol", atol)

    def run(self, r: Run) -> StepStatistics:
        return run_scipy(r.fm, r.rec, r.inputs, r.q, r.v, r.duration, r.dt, self.name,
                         r.follower, self.rtol, self.atol,
                         r.budget, r.switches, r.actuation)


class BDF(Radau):
    """scipy's variable-order BDF, as :class:`Radau`."""

    name = "bdf"


#: The integrators by name, in the order the messages list them.
METHODS: dict[str, type[Method]] = {m.name: m for m in (Implicit, Newmark, Explicit, Radau, BDF,
                                                      SDIRK)}


#: Every method's options and their defaults (one default per option, whichever method).
OPTIONS: dict[str, Any] = {k: v for m in METHODS.values() for k, v in m.options().items()}
#: How an option is refused by a method that does not take it, where the generic message
#: (the value to give, "the 'x' integrator does not use it (only ... do)") says too little:
#: {method} is the method's name, {takers} / {either} the methods that take the option.
REFUSALS = {
    "rtol": "None: the {method} integrator takes fixed steps (error control: integrator "
            "{either} with rtol)",
    "rho_inf": "None: the {method!r} integrator has no spectral radius (only {takers} have one)",
    "breakpoints": "None unless the steps are error-controlled (integrator {either} with rtol)",
}
REFUSALS["atol"] = REFUSALS["rtol"]


def lookup(integrator: Any) -> type[Method]:
    """The class of the method named ``integrator``; SpecError listing the names otherwise."""
    cls = METHODS.get(integrator) if isinstance(integrator, str) else None
    if cls is None:
        raise SpecError("integrator", integrator, "one of " + ", ".join(map(repr, METHODS)))
    return cls


def refusal(name: str, value: Any, integrator: str) -> SpecError:
    """The error for the option ``name`` = ``value`` given to a method that does not take it
    (or, for ``breakpoints``, not without ``rtol``)."""
    takers = [repr(n) for n, m in METHODS.items() if name in m.options()]
    default = OPTIONS[name]
    generic = ("None" if default is None else f"its default ({default!r})") + (
        ": the {method!r} integrator does not use it (only {takers} do)")
    return SpecError(name, value, REFUSALS.get(name, generic).format(
        method=integrator, takers=_listed(takers, "and"), either=_listed(takers, "or")))


def _listed(names: list[str], word: str) -> str:
    return names[0] if len(names) == 1 else f"{', '.join(names[:-1])} {word} {names[-1]}"


def _is_default(value: Any, default: Any) -> bool:
    if default is None or value is None or isinstance(value, bool):
        return value is default
    try:
        return bool(value == default)
    except (TypeError, ValueError):       # an array: not the default
        return False


def _rtol(value: Any, limits: Limits) -> float | None:
    if value is None:
        return None
    rtol = positive("rtol", value)
    if rtol >= 1.0:
        raise SpecError("rtol", value, "a positive number below 1")
    check_rtol(rtol, limits)
    return rtol


def _spectral_radius(value: Any) -> float:
    try:
        r = float(value)
    except (TypeError, ValueError, OverflowError):
        raise SpecError("rho_inf", value, "a number in [0, 1]") from None
    if isinstance(value, bool) or not 0.0 <= r <= 1.0:
        raise SpecError("rho_inf", value, "a number in [0, 1]")
    return r


def _times(name: str, value: Any) -> np.ndarray:
    try:
        b = np.atleast_1d(np.asarray(value, dtype=float))
    except (TypeError, ValueError, OverflowError):
        raise SpecError(name, value, "a sequence of finite times, s") from None
    if b.ndim != 1 or not np.isfinite(b).all():
        raise SpecError(name, value, "a sequence of finite times, s")
    return np.sort(b)


def _unresolved(fm: ChainModel, dt: float, duration: float,
                scheme: GeneralizedAlpha | Tableau) -> UnresolvedModeWarning | None:
    """The warning for a given ``dt`` that takes fewer than :data:`MIN_STEPS_PER_PERIOD` steps per
    period of the first flexible mode (actuated joints free, as the run moves them), over a
    run long enough to see it: a step of a tenth of a period or longer damps and detunes that
    mode by several percent per period (generalized-α at ρ∞ = 0.7: 99 % of a slewed strip's
    residual vibration gone at dt = 10 ms)."""
    if not fm.elastic.any():
        return None
    try:
        period = first_period(fm, "free")
    except FlexchainError:       # no modes to judge by (the run itself may still be sound)
        return None
    if dt * MIN_STEPS_PER_PERIOD <= period or duration < period:
        return None
    per = (steps_per_period(scheme, duration / period, STEPS_PER_PERIOD)
           if isinstance(scheme, Tableau) else STEPS_PER_PERIOD)
    what = (f"{scheme.name} step" if isinstance(scheme, Tableau)
            else f"generalized-α step (rho_inf = {scheme.rho_inf:g})")
    return UnresolvedModeWarning(
        f"dt = {dt:.3g} s takes {period / dt:.2g} steps per period of the first flexible mode "
        f"({1.0 / period:.4g} Hz, actuated joints free): the {what} damps and "
        f"detunes it, so its vibration is lost; pass dt <= {period / per:.3g} s "
        f"(the default, {per} steps per period), or rtol=")


def first_period(fm: ChainModel, actuated: str = "locked") -> float:
    """The first natural period, s, of a flexible mode (springs only; the actuated joints
    ``"locked"`` or ``"free"``); without an elastic joint :data:`RIGID_PERIOD`."""
    if not fm.elastic.any():
        return RIGID_PERIOD
    free = actuated == "free" and not fm.elastic.all()
    count = 1 + int(np.count_nonzero(~fm.elastic)) if free else 1
    with fm.gravity_scope():
        w = modes_mod.modes(fm, count, None, "free" if free else "locked",
                            False if free else None).omegas
    w = w[w > 0.0]
    return 2.0 * math.pi / w[0] if w.size else RIGID_PERIOD
