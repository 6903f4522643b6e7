"""The implicit driver of a simulation: the converged generalized-α step over the run.

Fixed steps cut in halves where the step fails, or error-controlled steps (``rtol``), with the
held inputs (:mod:`flexchain.analysis.inputs`), the energy check
(:mod:`flexchain.analysis.energy_guard`) and the step itself
(:mod:`flexchain.analysis.integrators`).
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np

from flexchain.analysis.bounds import FLOOR, RUNAWAY
from flexchain.analysis.energy_guard import ENERGY_TOL, EnergyGuard
from flexchain.analysis.error_norm import SplitNorm
from flexchain.analysis.inputs import Held, hermite, stacked
from flexchain.analysis.integrators import GeneralizedAlpha, StepSolver, StepState
from flexchain.analysis.schedules import SwitchWatch, split
from flexchain.analysis.sdirk import SdirkSolver, Tableau
from flexchain.analysis.trajectory import StepStatistics

if TYPE_CHECKING:  # pragma: no cover
    from flexchain.analysis.actuation import Actuation
    from flexchain.analysis.bounds import Budget
    from flexchain.analysis.inputs import Inputs
    from flexchain.analysis.recorder import Recorder
    from flexchain.model.core import ChainModel

__all__ = ["ImplicitDriver", "DEFAULT_RHO_INF", "LOCAL_SAFETY", "JUMP_TRIGGER"]

#: Default spectral radius of "implicit": the lightest numerical damping measured to meet every
#: accuracy target at dt = 10 ms (a step hub torque's hub angle at 1 s within 0.5 %: -0.45 %,
#: where 0.6 damps the hub link's second mode to -0.62 %; the 1e-4 rad random starts, N = 50 and
#: 200, within 1 % of the usable energy: at most 0.11 % with the energy check (0-3 energy cuts
#: per 3 s), 0.98 % without it, where 0.75 and 0.8 need the check: 1.0-2.7 % and 3.2-8.1 %
#: without; benchmarks/bench_dynamics_rho.py, its output in benchmarks/bench_dynamics_rho.out).
DEFAULT_RHO_INF = 0.7
#: The local error tolerance is this fraction of rtol of the motion's size, so that the tip RMS
#: error of the dynamics benchmarks' runs (a few first-mode periods) stays within ~3× rtol at
#: rtol 1e-3 (measured 0.5–2.6×; up to 5.6× at 1e-4: benchmarks/bench_dynamics_steps.py).
LOCAL_SAFETY = 0.015
#: Error-controlled steps look for a jump of the inputs inside a step (and end the step on it)
#: when the error that holding the inputs over the step can leave exceeds this fraction of the
#: local tolerance (the held value's defect against the inputs at both ends of the step).
JUMP_TRIGGER = 0.01


class ImplicitDriver:
    """Drives the converged generalized-α step: fixed steps with automatic cutting, or
    error-controlled steps (``rtol``)."""

    #: Deepest step cutting: a step is split into at most 2**MAX_CUT_DEPTH pieces.
    MAX_CUT_DEPTH = 8

    def __init__(self, fm: ChainModel, rec: Recorder, inputs: Inputs,
                 scheme: GeneralizedAlpha | Tableau, follower: bool, tol: float, newton: bool,
                 max_iterations: int, energy_tol: float = ENERGY_TOL,
                 budget: Budget | None = None, actuation: Actuation | None = None) -> None:
        self.fm, self.rec, self.inputs = fm, rec, inputs
        self.budget = budget              # the steps and wall time the run may spend
        self.act = actuation              # PD actuators, inside the step
        self.act_work = 0.0               # their work over the last step tried, J
        self.solver: StepSolver | SdirkSolver
        if isinstance(scheme, Tableau):
            # inputs held at the midpoint; on a linear oscillator the step never gains energy
            # (|R(iωh)| <= 1): the energy check allows the trapezoidal rule's rounding swing
            self.solver = SdirkSolver(fm, scheme, follower, tol, max_iterations, actuation)
            self.held = Held(inputs, 0.5)
            scheme = GeneralizedAlpha.from_rho(1.0)
        else:
            self.solver = StepSolver(fm, scheme, follower, tol, newton, max_iterations, actuation)
            self.held = Held(inputs, scheme.alpha_f)
        # the state _prepare last started from, and the held inputs it was computed under
        self._base_state: StepState | None = None
        self._base_inputs: tuple[np.ndarray | None, np.ndarray | None] = (None, None)
        self.guard = EnergyGuard(fm, follower, scheme, energy_tol)
        self.energy_failed = False        # the last refused step converged but gained energy

    def _try(self, s: StepState, h: float, t: float) -> StepState | None:
        """One step from the prepared state ``s`` at time ``t`` (s): None if it did not
        converge or if it gained energy beyond the inputs' and actuators' work (counted in
        ``energy_cuts``)."""
        self.solver.time = t
        new = self.solver.step(s, h, self.held.tau, self.held.w)
        self.energy_failed = False
        extra = {}
        if new is not None and self.act is not None:
            self.act_work, extra["extra_damped"] = self.act.work(t, s.q, s.v, t + h, new.q,
                                                                 new.v)
            extra["extra_work"] = self.act_work
        if new is not None and not self.guard.accept(s, new, h, self.held.tau, self.held.w,
                                                     t=t, **extra):
            self.solver.counters.energy_cuts += 1
            self.solver.counters.steps -= 1
            self.energy_failed = True
            return None
        return new

    def _hint(self) -> str | None:
        """What to try after a step that kept gaining energy (None: the default hint)."""
        if not self.energy_failed:
            return None
        if isinstance(self.solver, SdirkSolver):
            return ("use a smaller dt or, if the gain is physical (an input the check does not "
                    "see), a larger energy_tol or energy_tol=None")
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
                    f"exceeds the inputs' work by {self.guard.last_gain:.3g} of the motion's "
                    "energy "
                    "(small gains that added up, for example spurious roots of the step "
                    f"equations; allowed: {self.guard.balance_limit:.3g} with energy_tol = "
                    f"{self.guard.tol:.3g})")
        if self.energy_failed:
            return (f"every implicit step {cut} converged to a state that gained "
                    f"{self.guard.last_gain:.3g} of the motion's energy beyond the inputs' work "
                    "(for "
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
        would start from the acceleration of the inputs before the change. An actuator's set
        point that switches at ``t`` (a Schedule's time) moves the start acceleration too."""
        if s is self._base_state:
            self.held.tau, self.held.w = self._base_inputs
        else:
            self._base_state, self._base_inputs = s, (self.held.tau, self.held.w)
        changed = self.held.sample(t, h, s.q, s.v)
        if changed or (self.act is not None and self.act.switches_at(t)):
            qdd = self.solver.accel(s.q, s.v, self.held.tau, self.held.w, t)
            # The pseudo-acceleration moves with the change of q̈ₙ, filtered through the
            # effective mass as at the start (exactly for ρ∞ = 1, the trapezoidal rule): without
            # it the scheme stores h(½ − α_f)·Δτ of momentum in aₙ at every jump of the input
            # (see Held), with it a held input's impulse is exact.
            if isinstance(self.solver, SdirkSolver):
                return StepState(s.q, s.v, qdd, qdd.copy(), s.energy)
            jump = qdd - s.qdd
            if self.solver.p.rho_inf < 1.0:
                jump = self.solver.filtered(s.q, jump, h)
            s = StepState(s.q, s.v, qdd, s.a + jump, s.energy)
        return s

    def _effective(self, h: float) -> tuple[float, float]:
        """(c_β, c_γ) of the step of size ``h`` (s): its effective mass M + c_β K + c_γ D."""
        solver = self.solver
        if isinstance(solver, SdirkSolver):
            return solver.effective(h)
        p = solver.p
        c = (1.0 - p.alpha_f) / (1.0 - p.alpha_m)
        return p.beta * h * h * c, p.gamma * h * c

    def _jump_error(self, s0: StepState, s1: StepState, t: float,
                    h: float) -> np.ndarray | None:
        """The error of q (rad) that holding the inputs over the step [t, t + h] can leave where
        they jump inside it: h²·M⁻¹·(defect, :meth:`Held.defect`), about h²·M⁻¹Δτ/2 (an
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
        a smooth change) or if the jump lies within 1e-6·h of either end (the held sample is
        then on the larger side of it)."""
        inputs = self.inputs

        def at(x: float) -> np.ndarray:
            q, v = hermite(s0, s1, h, x - t)
            return stacked(inputs.torque(x, q, v), inputs.wrench(x, q, v))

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
        if not t + 1e-6 * h < b < t + h * (1.0 - 1e-6):
            return None
        return b

    def _sample(self, t: float, s: StepState) -> np.ndarray:
        """The stacked inputs at time ``t`` (s) and the state ``s``."""
        return stacked(self.inputs.torque(t, s.q, s.v), self.inputs.wrench(t, s.q, s.v))

    def _work(self, s0: StepState, s1: StepState, h: float) -> None:
        """Record a kept step: the inputs' work, and the energy check's balance."""
        self.guard.commit()
        tau = self.held.tau
        if tau is not None:
            self.rec.add_work(float(tau @ (0.5 * (s0.v + s1.v))), h)
        if self.act is not None:
            self.rec.add_work(self.act_work / h, h)

    def advance(self, s: StepState, t: float, h: float, depth: int = 0) -> StepState:
        """One step of size h (s), cut in halves (recursively) where the iteration fails."""
        s = self._prepare(s, t, h)
        new = self._try(s, h, t)
        if new is not None:
            self._work(s, new, h)
            return new
        if depth >= self.MAX_CUT_DEPTH:
            self.rec.fail(t, self._failure(h, depth), self._hint())
        self.solver.counters.cuts += 1
        mid = self.advance(s, t, 0.5 * h, depth + 1)
        return self.advance(mid, t + 0.5 * h, 0.5 * h, depth + 1)

    def fixed(self, q: np.ndarray, v: np.ndarray, h: float, steps: int,
              switches: np.ndarray | None = None,
              watch: SwitchWatch | None = None) -> StepStatistics:
        """Fixed steps of ``h`` s, each split at the ``switches`` (s) inside it; ``watch``
        checks a plain input function's samples just inside each step's start and end (two
        extra calls per step) against its held sample."""
        rec = self.rec
        cuts = np.zeros(0) if switches is None else switches
        self.guard.late_from = 0.5 * steps * h
        s = self.start(q, v, split(0.0, h, cuts)[0])    # sampled as the first step will be
        rec.add(0.0, s.q, s.v)
        check_every = 16
        budget = self.budget
        for n in range(1, steps + 1):
            t0 = (n - 1) * h
            x0 = None if watch is None or not watch.active else self._sample(t0 + 1e-6 * h, s)
            for piece in split(t0, h, cuts):
                s = self.advance(s, t0, piece)
                t0 += piece
            t = n * h
            if x0 is not None and watch is not None:
                watch.check(t - h, x0, self.held.at, stacked(self.held.tau, self.held.w), t,
                            self._sample(t - 1e-6 * h, s))
            if n % check_every == 0 or n == steps:
                rec.check(t, s.q, s.v)
                if budget is not None and n + self.solver.counters.cuts >= budget.next_check:
                    budget.check(t, n + self.solver.counters.cuts)
                rec.tick(check_every if n % check_every == 0 else n % check_every)
            if n % rec.every == 0 or n == steps:
                rec.add(t, s.q, s.v)
        return self.info()

    #: Step-size controller: safety factor, largest growth and shrink per step. A growth cap
    #: of 1.2 (not 2 or more as for transients) and the safety factor 0.8: the local estimate of
    #: a resolved vibration oscillates with its phase, and a controller free to follow it grows h
    #: into rejections (measured: benchmarks/bench_dynamics_steps.py).
    SAFETY, GROW, SHRINK = 0.8, 1.2, 0.2
    #: The step is kept as it is when the controller proposes a growth within this band (as
    #: RADAU5 keeps h for a proposed 1 ≤ h_new/h ≤ 1.2): small changes gain nothing.
    DEADBAND = (1.0, 1.1)
    #: Exponents (k_I·k, k_P·k) of the PI step-size controller; empty: the elementary one.
    PI: tuple[float, ...] = (0.7, 0.4)
    #: SDIRK: the local tolerance times min(1, UNIT_STEPS·h/T), T the duration, so that the
    #: errors a resolved vibration adds up over a long run's steps stay within the run's
    #: tolerance (error per unit step; the controller's exponent drops by one).
    UNIT_STEPS = 200

    def adaptive(self, q: np.ndarray, v: np.ndarray, duration: float, out_dt: float,
                 h0: float, h_max: float, rtol: float, atol: float,
                 breakpoints: np.ndarray | None = None, relax: bool = True) -> StepStatistics:
        """Error-controlled steps.

        The local error of qₙ₊₁ is estimated by the embedded solution (SDIRK,
        :mod:`flexchain.analysis.sdirk`) or after Zienkiewicz & Xie as its difference from the
        third-order linear-acceleration update, (β − 1/6) h² (aₙ₊₁ − aₙ) (generalized-α), filtered
        through the step's effective mass, so that the stiff end modes the step leaves
        unresolved do not drive the step size, and split into its rigid and elastic parts
        (:class:`flexchain.analysis.error_norm.SplitNorm`). A step is accepted when each part's
        ‖e‖ ≤ (LOCAL_SAFETY·rtol·S + atol)·u (S: that part's largest mass-weighted size of
        q − q_ref and q − q₀ met so far, rad; u = 1, for SDIRK min(1, UNIT_STEPS·h/T), T =
        ``duration``). The first SDIRK step of a rough start (``relax``: the start check
        warned), at most the default fixed step, is accepted as it is: it removes the modes it
        does not resolve, where an error control on them would shrink the steps to resolve
        them. A smooth start's first step is error-controlled like the others: the few per
        cent of its energy that a large motion puts into the higher modes shape its
        deflection. The next step follows Gustafsson's PI controller, within [SHRINK, GROW]×
        the last, never growing
        right after a rejection, and unchanged where the proposed growth is within DEADBAND.
        A step shortened to end on a breakpoint or at ``duration`` does not shrink the next
        one: the controller resumes from the step it wanted.
        Steps end exactly on the ``breakpoints`` (s, where the inputs jump), so that a jump
        falls between two steps, where the held input switches with its exact impulse. A jump
        inside a trial step that nobody announced (:meth:`Held.defect`, whose missed impulse
        :meth:`_jump_error` sizes against JUMP_TRIGGER × the tolerance) is located by
        :meth:`_locate_jump` and becomes a breakpoint: the trial is discarded (counted as
        rejected and in ``jumps``) and the step retried to end on it, once per step.
        """
        rec = self.rec

        sdirk = isinstance(self.solver, SdirkSolver)

        def tolerance(size: np.ndarray, at: float, step: float) -> np.ndarray:
            """The local tolerance of each part at time ``at`` (s) for its motion's size ``size``
            (rad), for a step of ``step`` s."""
            tol = LOCAL_SAFETY * rtol * size + atol
            if sdirk:           # error per unit step: the run's errors add up to about rtol
                tol = tol * min(1.0, self.UNIT_STEPS * step / duration)
            return tol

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
        # the rigid and elastic parts' norms, weighted by M at the start
        norm = SplitNorm(fm, s.q)
        order = self.solver.error_order - 1 if isinstance(self.solver, SdirkSolver) else 3
        scale = norm.sizes(s.q - q_ref)
        accepted = rejected = jumps = 0
        split = False                    # the step from t was already ended on a located jump
        ticks = 0
        self.h_history: list[float] = []
        just_rejected = False
        err_prev: float | None = None
        budget = self.budget
        self.guard.late_from = 0.5 * duration
        next_check = math.inf if budget is None else budget.next_check
        # the shortest step: below it a rejected or failed step ends the run
        floor = max(1e-9 * duration, 0.0 if budget is None else budget.min_step)
        while t < duration * (1.0 - 1e-12):
            if accepted + rejected >= next_check:
                assert budget is not None
                budget.check(t, accepted + rejected)
                next_check = budget.next_check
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
            new = self._try(s_in, h, t)
            if new is None:
                self.solver.counters.cuts += 1
                rejected += 1
                if h <= floor:
                    rec.fail(t, f"{self._failure(h)}, the floor {FLOOR}",
                             self._hint() if self.energy_failed else
                             f"{RUNAWAY}, or the step equations' newton_tol and max_newton")
                h = max(floor, 0.25 * h)
                continue
            cb, cg = self._effective(h)
            size = np.maximum(scale, np.maximum(norm.sizes(new.q - q_ref),
                                                norm.sizes(new.q - q_start)))
            tols = tolerance(size, t, h)
            solver = self.solver                 # the local error estimate of qₙ₊₁, rad
            e = solver.error if isinstance(solver, SdirkSolver) else (
                (solver.p.beta - 1.0 / 6.0) * h * h * (new.a - s_in.a))
            ef = norm.filtered(new.q, e, cb, cg)
            ratios = norm.sizes(ef) / tols
            if sdirk and relax and accepted == rejected == 0:
                # A rough start's relaxation step, taken as it is: it removes the modes it does
                # not resolve (a kink's end-segment ringing) where an error control on them
                # would shrink the steps until they resolved and kept them for the whole run.
                ratios = np.minimum(ratios, 1.0)
            worst = int(np.argmax(ratios))
            err = float(ratios[worst])
            jump = None if split else self._jump_error(s_in, new, t, h)
            if jump is not None and (
                    float(np.max(norm.errors(new.q, jump, cb, cg) / tols)) > JUMP_TRIGGER):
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
            if err > 1.0:
                if h <= floor:
                    rec.fail(t, f"the error-controlled step fell to the floor {FLOOR}, "
                             f"h = {h:.3g} s, with its error still {err:.3g} × the tolerance",
                             RUNAWAY)
                rejected += 1
                just_rejected = True
                h = max(floor, h * max(self.SHRINK, self.SAFETY * err ** (-1.0 / order)))
                continue
            self._work(s_in, new, h)
            self.h_history.append(h)
            accepted += 1
            t_new = t + h
            while k < grid.size and grid[k] <= t_new * (1.0 + 1e-12):
                qg, vg = hermite(s_in, new, h, min(grid[k] - t, h))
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
            if self.PI and err_prev is not None:
                # Gustafsson's PI controller (k = 3: the local error is O(h³)); the
                # proportional term follows the trend of err, so an estimate that oscillates
                # with the phase of a resolved mode does not make h grow and then be rejected.
                grow = self.SAFETY * err ** (-self.PI[0] / order) * (err_prev / err) ** (
                    self.PI[1] / order)
            else:
                grow = self.SAFETY * err ** (-1.0 / order)
            grow = min(self.GROW, max(self.SHRINK, grow))
            if just_rejected:
                grow = min(grow, 1.0)
            if self.DEADBAND[0] <= grow <= self.DEADBAND[1]:
                grow = 1.0
            err_prev, just_rejected = err, False
            h = min(h_max, max(h * grow, wanted) if shortened else h * grow)
        rec.check(t, s.q, s.v)
        return dataclasses.replace(self.info(), steps=accepted, rejected=rejected, jumps=jumps)

    def info(self) -> StepStatistics:
        """What the steps so far cost and what the energy check saw."""
        c = self.solver.counters
        checked = math.isfinite(self.guard.limit)
        return StepStatistics(
            steps=c.steps, iterations=c.iterations, newton_iterations=c.newton_iterations,
            fallbacks=c.fallbacks, cuts=c.cuts, energy_cuts=c.energy_cuts,
            # not measured when the check is off (energy_tol=None): NaN, not a 0 that would
            # read as "no gain"
            energy_gain_max=self.guard.worst if checked else math.nan,
            energy_balance_max=self.guard.balance_worst if checked else math.nan,
            energy_balance_cuts=self.guard.balance_refusals,
            energy_removed=(self.guard.removed / self.guard.scale if checked
                            and self.guard.scale > 0.0 else math.nan),
            rho_inf=self.solver.p.rho_inf,
            iterations_per_step=c.iterations / max(c.steps, 1))
