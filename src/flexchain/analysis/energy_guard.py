"""The energy check of the implicit steps: a step may not create energy that no input supplied.

The nonlinear equations of one large implicit step can have more than one root. Newton's method
started far from the physical one can converge to a spurious root that satisfies the step
equations to the last digit and yet pumps energy into the chain (measured: the 1e-4 rad random
start of the paper arm at N = 300, dt = 10 ms, whose first step landed on a root 36 % of the
motion's usable energy higher; benchmarks/bench_energy_check.py). Convergence of the iteration
cannot see it; the energy balance can.

With no damping the total energy E = kinetic + elastic + gravity changes over a step only by
the work W of the applied torques and of the tip wrench; dampers only remove energy. So every
step must satisfy

    Eₙ₊₁ − Eₙ − W ≤ tol · S,

with S the energy of the motion: the largest kinetic + elastic energy of the run so far and at
the step's two ends (J), so that the check reads as a fraction of what moves, whatever the
gravity datum. W is exact for the held torque τ̄ (τ̄ · (qₙ₊₁ − qₙ), a constant generalized force)
and the trapezoidal rule on the tip wrench's power (Fᵀ·V of the tip joint at both ends).
The trapezoidal rule (ρ∞ = 1) conserves the energy of the linear part; generalized-α with ρ∞ < 1
dissipates it over a period but not monotonically from step to step on the modes it half
resolves (:func:`linear_swing`: up to 0.60 % of the energy per step at ρ∞ = 0.6, 3.6 % at
0.8, 4.9 % at 0.9), so the allowance per step is ``tol`` + 2 × that swing. What is left, the
nonlinear terms, was measured at 1.2e-4·S per step at most on three cases at dt = 10 ms
(release under gravity, random start, N = 50), the spurious roots at 0.11–0.90·S.

Per step alone, that allowance lets spurious roots through at light numerical damping
(measured at ρ∞ = 0.9, N = 300: steps gaining 4–8 % passed, +10 % of the usable energy over 1 s,
no error). So the balance since the start is bounded too: dampers only remove energy, so

    Eₙ − E₀ − W₀..ₙ ≤ (tol + C) · S,

with C the scheme's own cumulative swing on a linear oscillator (the largest rise of its energy
above the start over the largest energy so far: 7e-6 at ρ∞ = 0.6, 0.41 % at 0.8, 3.1 % at
0.9, 5.1 % at 0.95, 0 at 1), again refusing and cutting a step that exceeds it. A step cut
after the balance has filled up is refused again, so a steady gain ends in a SimulationError
that says what to try. What it does not see: energy the scheme (or a damper) removed first
leaves room below the bound for a later gain of as much (the balance is not reset).
O(N) per step: one forward kinematics pass and Pinocchio's kinetic and potential energies from
it (1.15–1.2× the step's cost); the bound on the balance reuses them (a few float operations).
"""

from __future__ import annotations

import functools
import math
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from flexchain.analysis.integrators import GeneralizedAlpha

if TYPE_CHECKING:  # pragma: no cover
    from flexchain.analysis.integrators import StepState
    from flexchain.model.core import ChainModel

__all__ = ["ENERGY_TOL", "EnergyGuard", "linear_gain", "linear_swing", "computed_swing",
           "TABULATED_SWING"]

#: Default largest energy gain of one implicit step beyond the inputs' work, as a fraction of
#: the motion's energy (see the module docstring for how it was chosen).
ENERGY_TOL = 1e-3

#: :func:`computed_swing` of the integrators' default schemes (ρ∞ = 0.7 for "implicit", 1 for
#: "newmark"), 200 steps and 64 phases, as it computes them (the test suite checks
#: it): so that the first simulation of a process does not spend 0.2 s on them.
TABULATED_SWING: dict[GeneralizedAlpha, tuple[float, float]] = {
    GeneralizedAlpha.from_rho(0.7): (0.01820951829308737, 0.0011776000001445382),
    GeneralizedAlpha.from_rho(1.0): (1.573603736356688e-08, 8.259560993638782e-09),
}


def linear_swing(scheme: GeneralizedAlpha, steps: int = 200,
                 phases: int = 64) -> tuple[float, float]:
    """The scheme's own energy swing (per step, cumulative; dimensionless): :func:`computed_swing`,
    read from :data:`TABULATED_SWING` for the default schemes."""
    if steps == 200 and phases == 64 and scheme in TABULATED_SWING:
        return TABULATED_SWING[scheme]
    return computed_swing(scheme, steps, phases)


@functools.lru_cache(maxsize=32)
def computed_swing(scheme: GeneralizedAlpha, steps: int = 200,
                   phases: int = 64) -> tuple[float, float]:
    """The scheme's own physical-energy swing on x'' + ω² x = 0, over ωh from 0.01 to 10⁴
    (481 values) and ``phases`` start phases in [0, π), over ``steps`` steps (dimensionless):

    * per step: the largest rise Eₖ₊₁ − Eₖ, over the largest energy reached so far;
    * cumulative: the largest rise Eₖ − E₀ above the start, over the largest energy so far.

    Generalized-α with ρ∞ < 1 dissipates over a period but its physical energy is not monotone
    on the modes it half resolves (ωh ≈ 1–5). Measured with this recurrence (64 phases, 200
    steps; 400 steps give the same 4 digits, 32 phases up to 0.4 % less, 8 phases missed up to
    half of it at ρ∞ = 0): per step 6.0e-3 at ρ∞ = 0.6, 3.6e-2 at 0.8, 4.9e-2 at 0.9, 4.2e-2
    at 0.95; cumulative 7e-6, 4.1e-3, 3.1e-2, 5.1e-2; both 0 (to rounding) at ρ∞ = 1; checked
    against the amplification matrix in tests/analysis/test_energy_guard.py. It starts as
    :meth:`~flexchain.analysis.integrators.StepSolver.initial_state` does (a₀ filtered through the
    effective mass for ρ∞ < 1). About 0.2 s per scheme, once: cached (and tabulated for the
    default schemes, :func:`linear_swing`).
    """
    p = scheme
    wh, phase = np.meshgrid(np.geomspace(0.01, 1e4, 481),
                            np.linspace(0.0, math.pi, phases, endpoint=False))
    w2 = wh.ravel() ** 2                             # h = 1
    x, v = np.cos(phase.ravel()), -wh.ravel() * np.sin(phase.ravel())
    c = (1.0 - p.alpha_f) / (1.0 - p.alpha_m)
    cb, cg = p.beta * c, p.gamma * c
    qdd = -w2 * x
    a = qdd.copy() if p.rho_inf >= 1.0 else qdd / (1.0 + cb * w2)
    energy = 0.5 * (v * v + w2 * x * x)
    start, top = energy.copy(), energy.copy()
    worst, cumulative = np.zeros_like(energy), np.zeros_like(energy)
    for _ in range(steps):
        abar = (p.alpha_f * qdd - p.alpha_m * a) / (1.0 - p.alpha_m)
        q0 = x + v + (0.5 - p.beta) * a + p.beta * abar
        v0 = v + (1.0 - p.gamma) * a + p.gamma * abar
        qdd = -w2 * q0 / (1.0 + cb * w2)
        x, v, a = q0 + cb * qdd, v0 + cg * qdd, c * qdd + abar
        new = 0.5 * (v * v + w2 * x * x)
        np.maximum(top, new, out=top)
        np.maximum(worst, (new - energy) / top, out=worst)
        np.maximum(cumulative, (new - start) / top, out=cumulative)
        energy = new
    return float(worst.max()), float(cumulative.max())


def linear_gain(scheme: GeneralizedAlpha) -> float:
    """Largest rise of the physical energy in one step of the scheme on x'' + ω² x = 0, as a
    fraction of the largest energy reached so far (dimensionless; :func:`linear_swing`)."""
    return linear_swing(scheme)[0]


class EnergyGuard:
    """Checks each implicit step's energy balance (see the module).

    Parameters
    ----------
    fm : FlexModel
        The model, with the run's gravity set (the guard does not touch it) and the rotor
        armature in ``model.armature`` (its kinetic energy is counted, as Pinocchio does).
    follower : bool
        The tip wrench turns with the tip.
    scheme : GeneralizedAlpha
        The step's parameters.
    tol : float
        Largest gain beyond the inputs' work and beyond what the scheme itself makes on a
        linear oscillator, as a fraction of the motion's energy: the check refuses a step that
        gains more than ``tol + 2 · linear_gain(scheme)`` or that takes the balance since the
        start above ``tol + linear_swing(scheme)[1]`` (``math.inf``: no check).
    """

    def __init__(self, fm: ChainModel, follower: bool, scheme: GeneralizedAlpha,
                 tol: float) -> None:
        self.fm, self.follower, self.tol = fm, follower, tol
        if math.isfinite(tol):
            step, cumulative = linear_swing(scheme)
            self.limit = tol + 2.0 * step
            self.balance_limit = tol + cumulative
        else:
            self.limit = self.balance_limit = math.inf
        self.scale = 0.0          # largest kinetic + elastic energy of the accepted states, J
        self.worst = 0.0          # largest accepted gain over the scale (dimensionless)
        self.balance = 0.0        # E − E₀ − W since the start over the accepted steps, J
        self.noise = 0.0          # rounding bound of ``balance``, J
        self.balance_worst = 0.0  # largest accepted balance over the scale (dimensionless)
        self.last_gain = 0.0      # the last refused step's gain (or balance) over the scale
        self.last_kind = "step"   # which bound refused it: "step" or "balance"
        self.balance_refusals = 0  # steps refused by the bound on the balance since the start
        self.removed = 0.0        # energy the steps from late_from removed beyond the dampers', J
        self.late_from = 0.0      # s: the removal before it is a transient's (see ``removed``)
        #: what the step accept() last passed would record: scale, balance, noise, removed,
        #: its gain and balance ratios (None: nothing to commit)
        self.pending: tuple[float, float, float, float, float, float] | None = None

    def energy(self, s: StepState) -> tuple[float, float]:
        """(total, kinetic + elastic) energy of the state, J; cached on the state."""
        if s.energy is None:
            fm = self.fm
            dq = s.q - fm.q_ref
            elastic = 0.5 * float(dq @ (fm.stiffness * dq))
            if fm.algorithms is pin:
                pin.forwardKinematics(fm.model, fm.data, s.q, s.v)
                kinetic = float(pin.computeKineticEnergy(fm.model, fm.data))
                potential = float(pin.computePotentialEnergy(fm.model, fm.data))
            else:                  # mimic joints: the stand-in's energies (full model)
                kinetic = float(fm.algorithms.computeKineticEnergy(fm.model, fm.data, s.q, s.v))
                potential = float(fm.algorithms.computePotentialEnergy(fm.model, fm.data, s.q))
            s.energy = (kinetic + potential + elastic, kinetic + elastic)
        return s.energy

    def _tip(self, s: StepState) -> tuple[np.ndarray, np.ndarray]:
        """The tip frame's world rotation and the tip point's world position (m) at the
        state."""
        fm = self.fm
        pin.forwardKinematics(fm.model, fm.data, s.q)
        joint = fm.data.oMi[fm.tip_joint]
        return joint.rotation @ fm.tip_placement.rotation, joint.act(fm.tip_placement.translation)

    def work(self, s0: StepState, s1: StepState, h: float, tau: np.ndarray | None,
             w: np.ndarray | None) -> float:
        """Work of the held inputs over the step from ``s0`` to ``s1`` (``h`` s), J, from the
        change of the state, not from the velocities at the step's ends (which an L-stable step
        sets to those of its resolved modes): τ·Δq for the torques; for the tip wrench, with
        d = log(R₀ᵀR₁) the tip frame's turn over the step and Δp its point's move, f·Δp and
        m·(R₀ d) for a dead load (world axes), (R_½ f)·Δp and m·d for a follower load (tip
        axes; R_½ = R₀ exp(d/2)): exact for a force, and for a moment about a fixed axis (every
        planar link), to second order in the turn otherwise."""
        work = 0.0 if tau is None else float(tau @ (s1.q - s0.q))
        if w is not None:
            (r0, p0), (r1, p1) = self._tip(s0), self._tip(s1)
            d = pin.log3(r0.T @ r1)                     # the turn, tip axes at the start, rad
            if self.follower:
                half = r0 @ pin.exp3(0.5 * d)
                work += float((half @ w[:3]) @ (p1 - p0) + w[3:] @ d)
            else:
                work += float(w[:3] @ (p1 - p0) + w[3:] @ (r0 @ d))
        return work

    def damped(self, s0: StepState, s1: StepState, h: float) -> float:
        """Energy the joint dampers −D·v remove over the step (``h`` s), J: Simpson's rule on
        vᵀDv along the step's cubic Hermite path."""
        if not self.fm.has_damping:
            return 0.0
        d = self.fm.damping
        vm = 1.5 * (s1.q - s0.q) / h - 0.25 * (s0.v + s1.v)      # the Hermite cubic's, at h/2
        return h * float(s0.v @ (d * s0.v) + 4.0 * vm @ (d * vm) + s1.v @ (d * s1.v)) / 6.0

    def accept(self, s0: StepState, s1: StepState, h: float, tau: np.ndarray | None,
               w: np.ndarray | None, extra_work: float = 0.0, extra_damped: float = 0.0,
               t: float = 0.0) -> bool:
        """Whether the step from ``s0`` to ``s1`` keeps the energy balance (``extra_work``, J:
        the work of forces the held inputs do not hold, the PD actuators'; ``extra_damped``, J:
        the energy their damping removes; ``t``, s: the step's start); what it would record
        (the scale, the balance and, from ``late_from`` on, the energy the step removed beyond
        the dampers' share, ``removed``) waits for :meth:`commit`."""
        if not math.isfinite(self.limit):
            return True
        e0, m0 = self.energy(s0)
        e1, m1 = self.energy(s1)
        scale = max(self.scale, m0, m1)
        gain = e1 - e0 - self.work(s0, s1, h, tau, w) - extra_work
        # Rounding of the sums (the gravity energy may be large against the motion's).
        noise = 64.0 * float(np.finfo(float).eps) * (abs(e0) + abs(e1) + scale)
        ratio = (gain - noise) / scale if scale > 0.0 else (math.inf if gain > noise else 0.0)
        if not ratio <= self.limit:         # also refuses a NaN
            self.last_gain, self.last_kind = ratio, "step"
            return False
        balance, total_noise = self.balance + gain, self.noise + noise
        b_ratio = ((balance - total_noise) / scale if scale > 0.0
                   else (math.inf if balance > total_noise else 0.0))
        if not b_ratio <= self.balance_limit:
            self.last_gain, self.last_kind = b_ratio, "balance"
            self.balance_refusals += 1
            return False
        removed = (self.removed - gain - self.damped(s0, s1, h) - extra_damped
                   if t >= self.late_from else self.removed)
        self.pending = (scale, balance, total_noise, removed, ratio, b_ratio)
        return True

    def commit(self) -> None:
        """Record the step :meth:`accept` last passed, once the driver keeps it (an
        error-controlled step may still be rejected for its error, and tried again shorter)."""
        if self.pending is None:
            return
        self.scale, self.balance, self.noise, self.removed, ratio, b_ratio = self.pending
        self.worst = max(self.worst, ratio)
        self.balance_worst = max(self.balance_worst, b_ratio)
        self.pending = None
