"""Singly diagonally implicit Runge–Kutta steps on the second-order equations of motion.

A stage i of an SDIRK method (Butcher matrix A, diagonal γ, ``a[0][0] = 0``: an explicit first
stage, ESDIRK) on y = (q, v), y' = (v, q̈(q, v)) reads

    Vᵢ = vₙ + h Σ_{j<i} a_ij Ẍⱼ + γh x,
    Qᵢ = qₙ + h Σ_{j<i} a_ij Vⱼ + γh (vₙ + h Σ_{j<i} a_ij Ẍⱼ) + γ²h² x,

with x = Ẍᵢ the stage's true acceleration: Qᵢ = Q₀ + c_β x, Vᵢ = V₀ + c_γ x with c_β = γ²h²,
c_γ = γh, exactly the structure of the generalized-α step. So every stage is solved by
:meth:`flexchain.analysis.integrators.StepSolver.solve`: the O(N) iteration preconditioned by the
effective mass M + γ²h² K + γh D in ABA's armature, its Newton fallback, and nothing unconverged
returned. The methods here are stiffly accurate (the last stage is the new state, its
acceleration the state's q̈) and L-stable: a mode the step does not resolve (ωh ≫ 1) is removed
within the step (R(∞) = 0), its energy is not passed to the resolved ones, and the start needs no
filtering.

The embedded solution ŷ (weights b̂, one order lower) gives the local error estimate
e = h Σ (bⱼ − b̂ⱼ) Vⱼ + γh · h Σ (bⱼ − b̂ⱼ) Ẍⱼ (rad): the q component of (I − γhJ)⁻¹ applied
to ŷ − y to first order, the remaining filter (M + γ²h²K + γhD)⁻¹ M being applied by the error
norm (:class:`flexchain.analysis.error_norm.SplitNorm`), as in Hairer & Wanner's Radau IIA
estimate.

Tableaux (Hairer & Wanner, Solving ODEs II, IV.6; Hosea & Shampine 1996 for TR-BDF2):

``"sdirk2"``  2 stages, order 2, γ = 1 − 1/√2, embedded order 1.
``"trbdf2"``  ESDIRK 3 stages (2 implicit), order 2, γ = 1 − 1/√2, embedded order 3.
``"sdirk3"``  Alexander's 3 stages, order 3, γ = 0.4358665215, embedded order 2.
``"sdirk4"``  Hairer–Wanner's 5 stages, order 4, γ = 1/4, embedded order 3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from flexchain.analysis.integrators import GeneralizedAlpha, StepCounters, StepSolver, StepState

if TYPE_CHECKING:  # pragma: no cover
    from flexchain.analysis.actuation import Actuation
    from flexchain.model.core import ChainModel

__all__ = ["Tableau", "TABLEAUX", "SdirkSolver", "DEFAULT", "AMPLITUDE_BUDGET", "stability",
           "steps_per_period"]


@dataclass(frozen=True)
class Tableau:
    """A stiffly accurate (E)SDIRK method: Butcher matrix ``a`` (lower triangular, equal nonzero
    diagonal γ, the last row the weights), embedded weights ``b_hat``, orders.

    Attributes
    ----------
    name : str
        Its name in :data:`TABLEAUX`.
    a : tuple of tuple of float
        Butcher matrix, row i the coefficients a_i0 … a_ii (dimensionless).
    b_hat : tuple of float
        Weights of the embedded solution.
    order, embedded_order : int
        Orders of the method and of the embedded solution.
    """

    name: str
    a: tuple[tuple[float, ...], ...]
    b_hat: tuple[float, ...]
    order: int
    embedded_order: int
    #: Spectral radius at infinite frequency: 0 (L-stable), read by the driver's messages.
    rho_inf: float = 0.0

    @property
    def gamma(self) -> float:
        """The diagonal coefficient γ."""
        return self.a[-1][-1]

    @property
    def explicit_first(self) -> bool:
        """The first stage is the step's start (ESDIRK)."""
        return self.a[0][0] == 0.0

    @property
    def c(self) -> tuple[float, ...]:
        """The stage times, as fractions of the step."""
        return tuple(sum(row) for row in self.a)

    @property
    def implicit_stages(self) -> int:
        """Stages with an equation to solve."""
        return len(self.a) - int(self.explicit_first)


def _alexander() -> Tableau:
    g = 0.43586652150845899942            # root of 6γ³ − 18γ² + 9γ − 1 in (1/6, 1/2)
    t2 = 0.5 * (1.0 + g)
    b1 = -(6.0 * g * g - 16.0 * g + 1.0) / 4.0
    b2 = (6.0 * g * g - 20.0 * g + 5.0) / 4.0
    bh2 = (0.5 - g) / (t2 - g)             # order 2 from the first two stages
    return Tableau("sdirk3", ((g,), (t2 - g, g), (b1, b2, g)), (1.0 - bh2, bh2, 0.0), 3, 2)


def _sdirk2() -> Tableau:
    g = 1.0 - 1.0 / math.sqrt(2.0)
    return Tableau("sdirk2", ((g,), (1.0 - g, g)), (1.0, 0.0), 2, 1)


def _trbdf2() -> Tableau:
    d = 1.0 - 1.0 / math.sqrt(2.0)
    w = math.sqrt(2.0) / 4.0
    return Tableau("trbdf2", ((0.0,), (d, d), (w, w, d)),
                   ((1.0 - w) / 3.0, (3.0 * w + 1.0) / 3.0, d / 3.0), 2, 3)


def _sdirk4() -> Tableau:
    a = ((0.25,), (0.5, 0.25), (17 / 50, -1 / 25, 0.25),
         (371 / 1360, -137 / 2720, 15 / 544, 0.25),
         (25 / 24, -49 / 48, 125 / 16, -85 / 12, 0.25))
    return Tableau("sdirk4", a, (59 / 48, -17 / 96, 225 / 32, -85 / 12, 0.0), 4, 3)


#: The methods by name (see the module).
TABLEAUX: dict[str, Tableau] = {t.name: t for t in (_sdirk2(), _trbdf2(), _alexander(),
                                                     _sdirk4())}


class SdirkSolver:
    """Solves one (E)SDIRK step of a FlexModel, each stage to the tolerance ``tol`` (rad).

    Parameters
    ----------
    fm : FlexModel
        The model, with the run's gravity set.
    tableau : Tableau
        The method.
    follower : bool
        The tip wrench turns with the tip.
    tol : float
        Convergence tolerance of each stage's configuration, rad.
    max_iterations : int
        Most iterations of either kind per stage.
    actuation : Actuation, optional
        PD actuators, implicit in every stage as in :class:`StepSolver`.
    """

    def __init__(self, fm: ChainModel, tableau: Tableau, follower: bool, tol: float,
                 max_iterations: int = 20, actuation: Actuation | None = None) -> None:
        self.fm, self.p = fm, tableau
        self.stage = StepSolver(fm, GeneralizedAlpha.from_rho(1.0), follower, tol, False,
                                max_iterations, actuation)
        #: the start time of the next :meth:`step`, s (the actuators' set points are read at
        #: each stage's time, the last one just inside the step's end)
        self.time = 0.0
        self.counters: StepCounters = self.stage.counters
        #: The local error estimate of the last step's q (rad), filtered by the error norm.
        self.error: np.ndarray = np.zeros(fm.nv)
        #: The local error is O(h^error_order).
        self.error_order = min(tableau.order, tableau.embedded_order) + 1
        self.accel = self.stage.accel

    def effective(self, h: float) -> tuple[float, float]:
        """(c_β, c_γ) = (γ²h², γh) of a stage: the effective mass is M + c_β K + c_γ D."""
        g = self.p.gamma
        return g * g * h * h, g * h

    def initial_state(self, q: np.ndarray, v: np.ndarray, h: float, tau: np.ndarray | None,
                      w: np.ndarray | None) -> StepState:
        """The state at t = 0, its q̈₀ left to the first step's preparation, which samples the
        inputs at t = 0 and computes it from the forward dynamics (no filtering: the step is
        L-stable)."""
        zero = np.zeros_like(v)
        return StepState(q.copy(), v.copy(), zero, zero.copy())

    def restart(self, s: StepState, qdd: np.ndarray, h: float) -> StepState:
        """The state ``s`` with the acceleration ``qdd`` of new held inputs."""
        return StepState(s.q, s.v, qdd, qdd.copy(), s.energy)

    def step(self, s: StepState, h: float, tau: np.ndarray | None,
             w: np.ndarray | None) -> StepState | None:
        """One step of size ``h`` (s) under the held inputs; None if a stage did not converge.
        Sets :attr:`error`."""
        tab = self.p
        cb, cg = self.effective(h)
        g = tab.gamma
        vs: list[np.ndarray] = []
        acc: list[np.ndarray] = []
        q_phys, v_phys = s.q, s.v
        for i, row in enumerate(tab.a):
            if i == 0 and tab.explicit_first:
                vs.append(s.v)
                acc.append(s.qdd)
                continue
            vk = s.v.copy()
            qk = s.q.copy()
            for j in range(i):
                if row[j] != 0.0:
                    vk += (h * row[j]) * acc[j]
                    qk += (h * row[j]) * vs[j]
            q0 = qk + (g * h) * vk
            at = self.time + min(sum(row), 1.0 - 1e-6) * h      # the stage's time c_i h
            x = self.stage.solve(q_phys, v_phys, q0, vk, cb, cg, tau, w, at)
            if x is None:
                return None
            q_phys, v_phys = q0 + cb * x, vk + cg * x
            if not (np.isfinite(q_phys).all() and np.isfinite(v_phys).all()):
                return None
            vs.append(v_phys)
            acc.append(x)
        d = np.subtract(tab.a[-1], tab.b_hat)
        eq = h * np.asarray(sum(dj * vj for dj, vj in zip(d, vs, strict=True)))
        ev = h * np.asarray(sum(dj * aj for dj, aj in zip(d, acc, strict=True)))
        self.error = eq + (g * h) * ev
        self.counters.steps += 1
        return StepState(q_phys, v_phys, acc[-1], acc[-1].copy())


#: The tableau of the "sdirk" integrator.
DEFAULT = TABLEAUX["sdirk3"]
#: The default fixed step keeps the amplitude lost by the first flexible mode over the whole run
#: below this fraction (its phase error is smaller: see :func:`steps_per_period`).
AMPLITUDE_BUDGET = 0.005


def stability(tableau: Tableau, z: complex) -> complex:
    """The stability function R(z) = 1 + z bᵀ (I − zA)⁻¹ 1 of the method."""
    n = len(tableau.a)
    a = np.zeros((n, n), dtype=complex)
    for i, row in enumerate(tableau.a):
        a[i, : len(row)] = row
    return complex(1.0 + z * a[-1] @ np.linalg.solve(np.eye(n) - z * a, np.ones(n)))


def steps_per_period(tableau: Tableau, periods: float, least: int) -> int:
    """Fewest steps per period of a mode that keep its amplitude loss over ``periods`` periods
    within :data:`AMPLITUDE_BUDGET` (and its phase error within as many radians), at least
    ``least``: the loss per radian, 1 − |R(iωh)|^(1/(ωh)), grows like (ωh)^p for an odd order
    p (sdirk3: 0.026 (ωh)³) and the phase error per radian like (ωh)^p for an even one, so both
    accumulate over the run's periods."""
    turns = 2.0 * math.pi * max(periods, 1.0)
    n = least
    while n < 100_000:
        y = 2.0 * math.pi / n
        r = stability(tableau, 1j * y)
        loss = 1.0 - abs(r) ** (1.0 / y)
        phase = abs(math.atan2(r.imag, r.real) - y) / y
        if turns * max(loss, phase) <= AMPLITUDE_BUDGET:
            return n
        n = int(math.ceil(n * 1.05))
    return n
