"""Static equilibrium of a FlexModel under tip loads and gravity, by load continuation.

The equilibrium of the elastic joints is

    r(q, λ) = K (q − q_ref) + λ τ₁(q) = 0,      τ₁(q) = g(q) − Jᵀ(q) w,

(actuated joints are held where they are, and the torque they must give is reported), with the
load fraction λ going from 0 (the unloaded shape) to 1. Newton's tangent is K + λ ∂τ₁/∂q.
Pinocchio's ``computeStaticTorqueDerivatives`` treats the external forces as fixed in the joint
frames, which is the right tangent for a *follower* load; a *dead* load (fixed in the world, like a
hanging weight) needs the derivative of the joint axes and of the moment arm as well, computed
here from the world Jacobian:

    ∂τ_i/∂q_k = [k ≼ i] (S_k ×ₘ S_i)·f_O + ω_i·((∂p/∂q_k) × f),

with S_k = (v_k, ω_k) the k-th column of the world Jacobian, f_O = (f, m + p × f) the wrench
about the world origin and ∂p/∂q_k = v_k + ω_k × p.

A large load has several equilibria, and Newton at the full load from the straight shape can land
on an unstable or disconnected one (a beam curled through 270°). The answer wanted is the one a
slowly growing load reaches, so the load is applied by continuation from the unloaded shape:

* a tangent predictor q' = −T⁻¹ τ₁ sizes each increment so that no body turns by more than
  ``max_rotation_step`` (adaptive: the increment grows after easy steps, is cut after failed
  ones), and a corrector that moves a body by more than twice that is refused;
* for a load without potential (no energy to check) every step is checked on the path: along a
  connected path Δq ≈ h (q'₀ + q'₁)/2, and a corrector that misses this by more than half the
  tangent-predicted motion h q' jumped over a limit point and is cut; at the fold the increment
  then falls below ``min_load_step`` and :class:`StaticSolveError` names the limit point;
* a Newton corrector with a backtracking line search on the potential energy;
* for a conservative load (dead force and gravity) every step is checked on the energy: along a
  connected path Π(λ) = U(q) + λ W(q) has Π' = W and Π'' = τ₁·q', so the end-corrected trapezoid
  ΔΠ ≈ h (W₀ + W₁)/2 + h² (W₀' − W₁')/12 must hold; a jump to another branch breaks it and the step
  is cut. Every accepted point must be an energy minimum (Cholesky of the tangent);
* if the path itself becomes unstable (a bifurcation, e.g. a column past its Euler load) the
  solver follows the buckling mode to the nearest energy minimum, and at a limit point it lets
  the structure snap (energy minimisation at the next load) — both are reported in
  ``StaticResult.fallbacks``.

Stability: for a conservative load the tangent is symmetric and the equilibrium is stable when it
is positive definite (``min_eigenvalue`` is its smallest eigenvalue). A follower load or a tip
moment has no potential and a non-symmetric tangent: stability is then checked on the undamped
linearisation M δq̈ + T δq = 0, stable when every eigenvalue ω² of M⁻¹T has a positive real part
(no divergence) and is real up to a growth rate that a modal damping ratio of 0.1 % removes
(no flutter, :data:`FLUTTER_DAMPING_RATIO`); ``min_eigenvalue`` is then the smallest eigenvalue
of the tangent's symmetric part.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Iterator, Sequence
from contextlib import contextmanager

import numpy as np
import pinocchio as pin
import scipy.linalg

from flexchain.validation import non_negative, positive, positive_int, vector
from flexchain.summary import summary_repr
from flexchain.errors import SpecError, StaticSolveError
from flexchain.model.kinematics import dead_load_derivative

if TYPE_CHECKING:  # pragma: no cover
    from flexchain.model.core import ChainModel

__all__ = ["StaticResult", "solve", "residual", "tangent", "potential_energy", "METHODS"]

#: Solution paths of :func:`solve`.
METHODS = ("continuation", "direct")

CONSERVATIVE_CHECK = "energy minimum: the symmetric tangent is positive definite"
NONCONSERVATIVE_CHECK = ("undamped linearisation: every eigenvalue of M^-1 T has a positive real "
                         "part (no divergence) and is real up to a growth that 0.1 % modal damping "
                         "suppresses (no flutter)")

#: Flutter is reported when an eigenvalue ω² of M⁻¹T has |Im ω²| > 2·ζ·|ω²| with this ζ: the
#: undamped growth rate Im ω ≈ Im ω²/(2|ω|) then exceeds what a modal damping ratio ζ removes.
#: (Equal bending frequencies of a round rod split into such pairs under any small dead moment.)
FLUTTER_DAMPING_RATIO = 1e-3

#: Load increments :func:`solve`'s continuation tries (accepted and cut) before it gives up.
MAX_LOAD_INCREMENTS = 100_000


@dataclass(frozen=True)
class StaticResult:
    """A converged static equilibrium (SI units).

    Attributes
    ----------
    q : numpy.ndarray
        Joint angles, rad.
    tip_position : numpy.ndarray
        Tip position in the world frame, m.
    tip_rotation : numpy.ndarray
        Tip orientation in the world frame (3×3 rotation matrix).
    tip_rotation_vector : numpy.ndarray
        Rotation vector of the tip relative to the world axes, rad, followed continuously along
        the chain from the clamp (not wrapped into [0, π]: a tip moment with ML/EI = 2π gives
        2π about y).
    converged : bool
        Always True (a solve that does not converge raises :class:`StaticSolveError`).
    stable : bool
        Whether the equilibrium is stable (see ``stability_check``). A statically unstable one
        (an energy saddle, or divergence under a load without potential) raises unless
        ``allow_unstable=True``; flutter (a dynamic instability of the undamped linearisation
        under a follower load or a 3-D dead moment, whose onset depends on mass and damping) is
        reported here with ``stable=False`` and explained in ``stability_detail``.
    stability_detail : str
        What the stability check found (smallest eigenvalue, or the flutter eigenvalue).
    min_eigenvalue : float
        Smallest eigenvalue of the (symmetric part of the) tangent stiffness on the elastic
        joints, N·m/rad. For a conservative load, stable ⇔ > 0.
    stability_check : str
        What ``stable`` means for this load (energy minimum, or no divergence/flutter of the
        undamped linearisation for follower loads and tip moments).
    energy : float or None
        Total potential energy (springs + gravity − f·p_tip), J, relative to the unloaded shape at
        z = 0; ``None`` for loads without a potential (follower load, tip moment).
    iterations : int
        Newton iterations in total, every load step (and fallback) included.
    residual_norm : float
        Max-norm of the residual on the elastic joints, N·m.
    tolerance : float
        Residual tolerance used, N·m: ``atol + rtol·max(‖K(q − q_ref)‖∞, ‖τ_load‖∞, G)`` with
        G the size of the load's moments (see :func:`solve`).
    load_steps : int
        Accepted load increments (1 when the full load was reached at once).
    rejected_steps : int
        Load increments tried and cut (Newton failure, energy check, instability).
    method : str
        ``"continuation"`` or ``"direct"`` (Newton at the full load from ``q0``).
    fallbacks : tuple of str
        What went beyond plain continuation, in words (branch switch at a bifurcation,
        snap-through at a limit point, a direct solve replaced by continuation).
    actuator_torque : numpy.ndarray
        Torque the actuated (locked) joints must give to hold the equilibrium, N·m (zero on
        elastic joints).
    tip_position_unloaded : numpy.ndarray
        Tip position at the reference configuration, m.
    tip_force, tip_moment : numpy.ndarray
        The load that was solved for, N and N·m.
    gravity, follower : bool
        Whether gravity acted, and whether the tip load was a follower load.
    """

    __repr__ = summary_repr  # a one-line summary, not every array in full

    q: np.ndarray
    tip_position: np.ndarray
    tip_rotation: np.ndarray
    converged: bool
    iterations: int
    residual_norm: float
    load_steps: int
    actuator_torque: np.ndarray
    tip_position_unloaded: np.ndarray
    tip_force: np.ndarray
    tip_moment: np.ndarray
    gravity: bool
    follower: bool
    stable: bool = True
    stability_detail: str = ""
    min_eigenvalue: float = math.nan
    stability_check: str = CONSERVATIVE_CHECK
    energy: float | None = None
    tolerance: float = 0.0
    rejected_steps: int = 0
    method: str = "continuation"
    fallbacks: tuple[str, ...] = ()
    tip_rotation_vector: np.ndarray = field(default_factory=lambda: np.zeros(3))

    @property
    def tip_displacement(self) -> np.ndarray:
        """Tip displacement from the unloaded shape, world frame, m."""
        return self.tip_position - self.tip_position_unloaded

    @property
    def tip_rotation_angle(self) -> float:
        """Angle of the tip rotation relative to the world axes, rad (unwrapped, ≥ 0)."""
        return float(np.linalg.norm(self.tip_rotation_vector))


class _Load:
    """The full load (λ = 1): its generalized torque τ₁(q), derivative and potential W(q).

    The model's gravity must be set to the full value (or zero) while this is used.
    """

    def __init__(self, fm: "ChainModel", force: np.ndarray, moment: np.ndarray, gravity: bool,
                 follower: bool) -> None:
        self.fm = fm
        self.force, self.moment = force, moment
        self.gravity, self.follower = gravity, follower
        self.conservative = (not follower) and not np.any(moment)
        self.has_wrench = bool(np.any(force) or np.any(moment))

    def _follower_fext(self) -> pin.StdVec_Force:
        fm = self.fm
        fext = fm._fext
        fext[fm.tip_joint] = fm.tip_placement.act(pin.Force(self.force, self.moment))
        return fext

    def _tip_point(self) -> np.ndarray:
        fm = self.fm
        return (fm.data.oMi[fm.tip_joint] * fm.tip_placement).translation

    def torque(self, q: np.ndarray, with_tangent: bool) -> tuple[np.ndarray, np.ndarray | None]:
        """τ₁(q) = g(q) − Jᵀ w (N·m) and, optionally, ∂τ₁/∂q (N·m/rad), at the full load."""
        fm = self.fm
        model, data = fm.model, fm.data
        if self.follower:
            fext = self._follower_fext()
            tau = pin.computeStaticTorque(model, data, q, fext).copy()
            if not with_tangent:
                return tau, None
            return tau, fm.algorithms.computeStaticTorqueDerivatives(model, data, q, fext).copy()
        tau = pin.computeGeneralizedGravity(model, data, q).copy()
        if self.has_wrench:
            pin.computeJointJacobians(model, data, q)
            jac = pin.getJointJacobian(model, data, fm.tip_joint, pin.ReferenceFrame.WORLD)
            p = self._tip_point().copy()
            n_o = self.moment + np.cross(p, self.force)
            tau -= jac[:3].T @ self.force + jac[3:].T @ n_o
        if not with_tangent:
            return tau, None
        t = fm.algorithms.computeGeneralizedGravityDerivatives(model, data, q).copy()
        if self.has_wrench and fm.mimic is not None:
            t -= fm.mimic.dead_load_tangent(q, fm.tip_joint, p, self.force, n_o)
        elif self.has_wrench:
            t -= dead_load_derivative(jac, p, self.force, n_o, fm.ancestor_mask)
        return tau, t

    def residual(self, q: np.ndarray, lam: float,
                 with_tangent: bool) -> tuple[np.ndarray, np.ndarray | None]:
        """r(q, λ) (N·m) and, optionally, the tangent ∂r/∂q (N·m/rad)."""
        fm = self.fm
        tau, dtau = self.torque(q, with_tangent)
        r = fm.stiffness * (q - fm.q_ref) + lam * tau
        if dtau is None:
            return r, None
        t = lam * dtau
        t[np.diag_indices_from(t)] += fm.stiffness
        return r, t

    def potential(self, q: np.ndarray) -> float:
        """W(q): gravity potential − f·p_tip at the full load, J (conservative loads only)."""
        fm = self.fm
        w = float(fm.algorithms.computePotentialEnergy(fm.model, fm.data, q))  # runs forward kinematics
        if self.has_wrench:
            w -= float(self.force @ self._tip_point())
        return w

    def energy(self, q: np.ndarray, lam: float) -> float:
        """Π(q, λ) = U(q) + λ W(q), J."""
        return self.fm.elastic_energy(q) + lam * self.potential(q)


@contextmanager
def _gravity(fm: "ChainModel", on: bool) -> Iterator[None]:
    """Set the model's gravity to its full value (or zero) and put back what was there."""
    saved = fm.model.gravity.linear.copy()
    saved_flag = getattr(fm, "_gravity_on", None)
    fm.model.gravity.linear = fm._gravity.copy() if on else np.zeros(3)
    try:
        yield
    finally:
        fm.model.gravity.linear = saved
        if saved_flag is not None:
            fm._gravity_on = saved_flag


def _make_load(fm: "ChainModel", tip_force: Any, tip_moment: Any, gravity: bool,
               follower: bool) -> _Load:
    return _Load(fm, vector("tip_force", tip_force, 3, "N"),
                 vector("tip_moment", tip_moment, 3, "N·m"), bool(gravity), bool(follower))


def residual(fm: "ChainModel", q: Any, tip_force: Sequence[float] = (0.0, 0.0, 0.0),
             tip_moment: Sequence[float] = (0.0, 0.0, 0.0), gravity: bool = True,
             follower: bool = False) -> np.ndarray:
    """Equilibrium residual K (q − q_ref) + g(q) − Jᵀ(q) w at ``q`` (rad), N·m."""
    load = _make_load(fm, tip_force, tip_moment, gravity, follower)
    with _gravity(fm, load.gravity):
        return load.residual(fm.check_q(q), 1.0, with_tangent=False)[0].copy()


def tangent(fm: "ChainModel", q: Any, tip_force: Sequence[float] = (0.0, 0.0, 0.0),
            tip_moment: Sequence[float] = (0.0, 0.0, 0.0), gravity: bool = True,
            follower: bool = False) -> np.ndarray:
    """Tangent stiffness ∂r/∂q (N·m/rad) of :func:`residual` at ``q`` (rad)."""
    load = _make_load(fm, tip_force, tip_moment, gravity, follower)
    with _gravity(fm, load.gravity):
        t = load.residual(fm.check_q(q), 1.0, with_tangent=True)[1]
        assert t is not None
        return t


def potential_energy(fm: "ChainModel", q: Any, tip_force: Sequence[float] = (0.0, 0.0, 0.0),
                     gravity: bool = True) -> float:
    """Total potential energy of a dead tip force and gravity at ``q`` (rad), J.

    Springs ½ (q − q_ref)ᵀ K (q − q_ref) + gravity potential (zero with the chain at z = 0)
    − f·p_tip.
    """
    load = _make_load(fm, tip_force, (0.0, 0.0, 0.0), gravity, False)
    with _gravity(fm, load.gravity):
        return load.energy(fm.check_q(q), 1.0)


# -- the solver ---------------------------------------------------------------------------------
@dataclass
class _Point:
    """A converged equilibrium on the path: q (rad), λ, tangent, predictor q' = dq/dλ, energies."""

    q: np.ndarray
    lam: float
    t: np.ndarray
    qp: np.ndarray            # dq/dλ on the free joints, rad
    w: float = 0.0            # W(q), J
    wp: float = 0.0           # dW/dλ along the path, J
    pi: float = 0.0           # Π(q, λ), J


class _Solver:
    """Load continuation with a Newton corrector; holds the counters of one :func:`solve` call."""

    def __init__(self, load: _Load, free: np.ndarray, rtol: float, atol: float,
                 max_iterations: int, max_step_iterations: int, max_rotation_step: float,
                 min_load_step: float, energy_tol: float) -> None:
        self.load, self.free = load, free
        self.rtol, self.atol = rtol, atol
        self.max_iterations, self.max_step_iterations = max_iterations, max_step_iterations
        self.max_rotation_step, self.min_load_step = max_rotation_step, min_load_step
        self.energy_tol = energy_tol
        self.load_scale = _load_scale(load)
        self.chain = load.fm.ancestor_mask[np.ix_(free, free)].astype(float)
        self.total = 0
        self.steps = 0
        self.rejected = 0
        self.fallbacks: list[str] = []
        self.lam = 0.0
        self.last_iterations = 0
        self.last_q: np.ndarray | None = None
        self.last_norm = math.nan

    # -- pieces ---------------------------------------------------------------------------------
    def _fail(self, why: str, q: np.ndarray, norm: float) -> StaticSolveError:
        """The error to raise; without a residual at hand, the last Newton iterate and its own."""
        if not math.isfinite(norm) and self.last_q is not None:
            q, norm = self.last_q, self.last_norm
        return StaticSolveError(f"static equilibrium did not converge: {why}", q, norm,
                                self.total, self.lam)

    def _budget(self, limit: int | None = None) -> int:
        left = self.max_iterations - self.total
        return max(0, min(self.max_step_iterations if limit is None else limit, left))

    def tolerance(self, q: np.ndarray, rf: np.ndarray, lam: float) -> float:
        """atol + rtol·max(‖K(q − q_ref)‖∞, ‖λτ₁‖∞, λ·G), N·m (G: :func:`_load_scale`)."""
        fm, free = self.load.fm, self.free
        elastic = fm.stiffness[free] * (q[free] - fm.q_ref[free])
        scale = max(float(np.abs(elastic).max(initial=0.0)),
                    float(np.abs(rf - elastic).max(initial=0.0)), lam * self.load_scale)
        return self.atol + self.rtol * scale

    def newton(self, q: np.ndarray, lam: float, budget: int
               ) -> tuple[bool, np.ndarray, float, np.ndarray]:
        """Newton at a fixed load fraction; (converged, q, residual norm, tangent at q)."""
        load, free = self.load, self.free
        q = q.copy()
        its = 0
        norm = math.nan
        try:
            while True:
                r, t = load.residual(q, lam, with_tangent=True)
                assert t is not None
                rf = r[free]
                norm = float(np.abs(rf).max(initial=0.0))
                if not math.isfinite(norm):
                    return False, q, norm, t
                if norm <= self.tolerance(q, rf, lam):
                    return True, q, norm, t
                if its >= budget:
                    return False, q, norm, t
                try:
                    d = scipy.linalg.solve(t[np.ix_(free, free)], -rf, assume_a="gen",
                                          check_finite=True)
                except (scipy.linalg.LinAlgError, ValueError):
                    return False, q, norm, t
                its += 1
                trial = self._line_search(q, lam, d, rf)
                if trial is None:
                    return False, q, norm, t
                q = trial
        finally:
            self.total += its
            self.last_iterations = its
            self.last_q, self.last_norm = q, norm

    def _line_search(self, q: np.ndarray, lam: float, d: np.ndarray,
                     rf: np.ndarray) -> np.ndarray | None:
        """Backtracking on the energy (conservative loads) or on ½‖r‖², Armijo condition."""
        load, free = self.load, self.free
        slope = float(rf @ d)
        use_energy = load.conservative and slope < 0.0
        merit: Callable[[np.ndarray], float]
        if use_energy:
            def merit(x: np.ndarray) -> float:
                return load.energy(x, lam)
            m0, dm0 = merit(q), slope
        else:
            def merit(x: np.ndarray) -> float:
                return 0.5 * float(np.sum(load.residual(x, lam, with_tangent=False)[0][free] ** 2))
            m0 = 0.5 * float(rf @ rf)
            dm0 = -2.0 * m0
        r0 = float(np.abs(rf).max())
        s = 1.0
        for _ in range(30):
            trial = q.copy()
            trial[free] += s * d
            m = merit(trial)
            if math.isfinite(m):
                if m <= m0 + 1e-4 * s * dm0 + 1e-13 * abs(m0):
                    return trial
                # Near convergence the energy drowns in round-off: a full step that halves the
                # residual also counts.
                if use_energy and s == 1.0:
                    rt = load.residual(trial, lam, with_tangent=False)[0][free]
                    if float(np.abs(rt).max()) < 0.5 * r0:
                        return trial
            s *= 0.5
        return None

    def point(self, q: np.ndarray, lam: float, t: np.ndarray) -> _Point:
        """The path's tangent q' = −T⁻¹ τ₁ and, for a conservative load, W, W' and Π."""
        load, free = self.load, self.free
        tau, _ = load.torque(q, with_tangent=False)
        tf = t[np.ix_(free, free)]
        try:
            qp = scipy.linalg.solve(tf, -tau[free], assume_a="gen", check_finite=True)
        except (scipy.linalg.LinAlgError, ValueError):
            raise self._fail(f"the tangent stiffness is singular at load fraction {lam:.4g}",
                             q, math.nan) from None
        p = _Point(q=q, lam=lam, t=t, qp=qp)
        if load.conservative:
            p.w = load.potential(q)
            p.wp = float(tau[free] @ qp)
            p.pi = self.load.fm.elastic_energy(q) + lam * p.w
        return p

    def rotation(self, dq: np.ndarray) -> float:
        """Largest change of a body's rotation for joint changes ``dq`` (free joints), rad.

        Each body turns by the sum of the joint angles between it and the clamp, so this bound
        does not depend on how finely the beam is cut.
        """
        if dq.size == 0:
            return 0.0
        return float(np.abs(self.chain @ dq).max())

    def positive_definite(self, t: np.ndarray) -> bool:
        tf = t[np.ix_(self.free, self.free)]
        try:
            scipy.linalg.cholesky(0.5 * (tf + tf.T), check_finite=True)
        except (scipy.linalg.LinAlgError, ValueError):
            return False
        return True

    def path_consistent(self, a: _Point, b: _Point) -> bool:
        """Δq against the trapezoid rule on q' = dq/dλ: a step along one connected path.

        Along a smooth path Δq = h (q'_a + q'_b)/2 + O(h³ q'''); a corrector that jumped over a
        limit point to another branch moves by far more than the tangents at either end say.
        Refused when the body rotation of the mismatch exceeds half that of h q' at either end
        (measured: at most 0.48 of it on the accepted steps of loads without potential in the
        statics tests, 0.86 to 8.5 on the jumps over the folds in test_mutants_statics).
        """
        h = b.lam - a.lam
        dq = b.q[self.free] - a.q[self.free]
        miss = self.rotation(dq - 0.5 * h * (a.qp + b.qp))
        return miss <= 0.5 * max(self.rotation(h * a.qp), self.rotation(h * b.qp))

    def energy_consistent(self, a: _Point, b: _Point) -> bool:
        """Π(b) − Π(a) against the end-corrected trapezoid rule on Π' = W, Π'' = W'."""
        h = b.lam - a.lam
        est = 0.5 * h * (a.w + b.w) + h * h / 12.0 * (a.wp - b.wp)
        scale = (0.5 * h * (abs(a.w) + abs(b.w)) + h * h / 12.0 * (abs(a.wp) + abs(b.wp))
                 + 1e-12 * (abs(a.pi) + abs(b.pi)))
        return abs((b.pi - a.pi) - est) <= self.energy_tol * scale

    def minimize(self, q: np.ndarray, lam: float) -> tuple[bool, np.ndarray, np.ndarray]:
        """A local minimum of Π(·, λ) from ``q`` (trust-region Newton, then a Newton polish)."""
        load, free = self.load, self.free
        base = q.copy()

        def full(x: np.ndarray) -> np.ndarray:
            y = base.copy()
            y[free] = x
            return y

        def fun(x: np.ndarray) -> float:
            return load.energy(full(x), lam)

        def jac(x: np.ndarray) -> np.ndarray:
            return load.residual(full(x), lam, with_tangent=False)[0][free]

        def hess(x: np.ndarray) -> np.ndarray:
            t = load.residual(full(x), lam, with_tangent=True)[1]
            assert t is not None
            tf = t[np.ix_(free, free)]
            return 0.5 * (tf + tf.T)

        r0 = jac(q[free])
        gtol = max(1e-3 * self.tolerance(q, r0, lam), 1e-300) * math.sqrt(free.size)
        budget = self._budget(10 * self.max_step_iterations)
        if budget <= 0:
            return False, q, np.zeros((0, 0))
        import scipy.optimize
        try:
            res = scipy.optimize.minimize(fun, q[free], jac=jac, hess=hess, method="trust-exact",
                                          options={"gtol": gtol, "maxiter": budget})
        except (ValueError, np.linalg.LinAlgError, scipy.linalg.LinAlgError):
            return False, q, np.zeros((0, 0))
        self.total += int(res.nit)
        ok, qn, _, t = self.newton(full(res.x), lam, self._budget())
        return ok and self.positive_definite(t), qn, t

    # -- paths ----------------------------------------------------------------------------------
    def continuation(self, q_start: np.ndarray) -> np.ndarray:
        """Follow the equilibrium from the unloaded shape (λ = 0) to the full load (λ = 1)."""
        load, free = self.load, self.free
        self.lam = 0.0
        _, t0 = load.residual(q_start, 0.0, with_tangent=True)
        assert t0 is not None
        cur = self.point(q_start, 0.0, t0)
        step_cap = self.max_rotation_step
        qp_max = self.rotation(cur.qp)
        dl = 1.0 if qp_max * 1.0 <= step_cap else step_cap / qp_max
        floor = self.min_load_step * min(1.0, dl)
        guard = 0
        while self.lam < 1.0:
            guard += 1
            # Increments whose predictor is already converged cost no Newton iteration, so the
            # iteration budget alone does not bound their number (a tiny max_rotation_step).
            if guard > MAX_LOAD_INCREMENTS:
                raise self._fail(f"more than {MAX_LOAD_INCREMENTS} load increments tried "
                                 f"(max_rotation_step = {step_cap:.4g} rad is small for this "
                                 f"load)", cur.q, math.nan)
            h = min(dl, 1.0 - self.lam)
            target = 1.0 if 1.0 - (self.lam + h) <= 1e-12 else self.lam + h
            h = target - self.lam
            budget = self._budget()
            if budget <= 0:
                raise self._fail("the iteration budget was used up", cur.q, math.nan)
            pred = cur.q.copy()
            pred[free] += h * cur.qp
            ok, qn, norm, tn = self.newton(pred, target, budget)
            its = self.last_iterations
            why = "" if ok else "newton"
            if ok and self.rotation(qn[free] - cur.q[free]) > 2.0 * step_cap:
                why = "jump"
            new: _Point | None = None
            if not why:
                new = self.point(qn, target, tn)
                if load.conservative:
                    if not self.energy_consistent(cur, new):
                        why = "energy"
                    elif not self.positive_definite(tn):
                        why = "unstable"
                elif not self.path_consistent(cur, new):
                    why = "jump"
            if not why:
                assert new is not None
                cur, self.lam = new, target
                self.steps += 1
                # Grow after easy steps, within the joint-step cap along the new tangent.
                growth = 4.0 if its <= 3 else 2.0 if its <= 6 else 1.0
                qp_max = self.rotation(cur.qp)
                cap = math.inf if qp_max == 0.0 else step_cap / qp_max
                dl = min(growth * h, cap)
                continue
            if why == "unstable":
                assert new is not None
                cur = self._branch_switch(new)
                self.steps += 1
                qp_max = self.rotation(cur.qp)
                dl = min(h, math.inf if qp_max == 0.0 else step_cap / qp_max)
                continue
            self.rejected += 1
            dl = h / 4.0
            if dl < floor:
                if not load.conservative:
                    raise self._fail(
                        f"the load increment fell below min_load_step at load fraction "
                        f"{self.lam:.4g} (a limit point of a load without potential?)", qn, norm)
                cur = self._snap(cur, target)
                dl = max(h, floor)
        return cur.q

    def _branch_switch(self, at: _Point) -> _Point:
        """The connected path became unstable (bifurcation): follow the critical mode downhill."""
        free = self.free
        tf = at.t[np.ix_(free, free)]
        w, v = scipy.linalg.eigh(0.5 * (tf + tf.T))
        phi = v[:, 0] / np.abs(v[:, 0]).max()
        phi *= np.sign(phi[np.argmax(np.abs(phi))])
        found: list[tuple[float, np.ndarray, np.ndarray]] = []
        for sign in (1.0, -1.0):
            start = at.q.copy()
            start[free] += sign * 1e-3 * phi
            ok, qn, tn = self.minimize(start, at.lam)
            if ok:
                found.append((self.load.energy(qn, at.lam), qn, tn))
        if not found:
            raise StaticSolveError(
                f"the equilibrium path became unstable at load fraction {at.lam:.4g} (tangent "
                f"eigenvalue {w[0]:.4g} N·m/rad) and no stable branch was found from it",
                at.q, math.nan, self.total, self.lam)
        found.sort(key=lambda e: e[0])
        energy, qn, tn = found[0]
        mirror = len(found) == 2 and abs(found[1][0] - energy) <= 1e-9 * max(abs(energy), 1e-300)
        self.fallbacks.append(
            f"bifurcation at load fraction {at.lam:.4g}: the path lost stability (tangent "
            f"eigenvalue {w[0]:.4g} N·m/rad); followed the critical mode to the stable branch"
            + (" (its mirror image is an equally valid answer)" if mirror else ""))
        self.lam = at.lam
        return self.point(qn, at.lam, tn)

    def _snap(self, cur: _Point, target: float) -> _Point:
        """No nearby equilibrium beyond λ (a limit point): snap to the next energy minimum."""
        ok, qn, tn = self.minimize(cur.q, target)
        if not ok:
            why = ("the iteration budget was used up" if self._budget() <= 0
                   else "no energy minimum found from the last one")
            raise self._fail(f"no equilibrium near load fraction {target:.4g} and {why}",
                             cur.q, math.nan)
        self.fallbacks.append(
            f"the path could not be followed beyond load fraction {cur.lam:.4g} (a limit point, "
            f"or too few Newton iterations per increment): the energy was minimised from the last "
            f"equilibrium at load fraction {target:.4g} (at a limit point this is a snap-through, "
            f"a dynamic jump that damping could send elsewhere)")
        self.lam = target
        self.steps += 1
        return self.point(qn, target, tn)


def _load_scale(load: _Load) -> float:
    """G = (‖f‖ + m_total·‖g‖)·ℓ + ‖m‖, N·m: the size of the load's moments (ℓ: chain length).

    The generalized load torque is a sum of such moments, and its round-off is relative to them,
    also where they cancel (a chain hanging straight down).
    """
    fm = load.fm
    points = fm.centerline(fm.neutral())
    reach = float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())
    weight = fm.total_mass * float(np.linalg.norm(fm._gravity)) if load.gravity else 0.0
    return (float(np.linalg.norm(load.force)) + weight) * reach + float(np.linalg.norm(load.moment))


def solve(fm: "ChainModel", tip_force: Sequence[float] = (0.0, 0.0, 0.0),
          tip_moment: Sequence[float] = (0.0, 0.0, 0.0), *, gravity: bool = True,
          follower: bool = False, q0: Any = None, method: str = "continuation",
          rtol: float = 1e-10, atol: float = 0.0, max_iterations: int = 2000,
          max_step_iterations: int = 12, max_rotation_step: float = 0.5,
          min_load_step: float = 1e-6, energy_tol: float = 1e-2,
          allow_unstable: bool = False) -> StaticResult:
    """Solve the static equilibrium of ``fm`` under a tip load and/or gravity.

    The load is applied by continuation from the unloaded shape with adaptive increments, so the
    answer is the equilibrium a slowly growing load reaches (see the module docstring), and it is
    checked to be stable.

    Parameters
    ----------
    fm : FlexModel
        The model.
    tip_force : sequence of 3 float
        Force at the tip point, N; world axes (dead load) or tip axes (``follower``).
    tip_moment : sequence of 3 float
        Moment at the tip, N·m; same axes as the force.
    gravity : bool
        Include gravity (self-weight and payload); it grows with the tip load.
    follower : bool
        The load turns with the tip frame.
    q0 : array_like, optional
        Joint angles, rad: the actuated joints are held at their ``q0`` angle (default: the
        reference). With ``method="direct"`` it is also Newton's starting point.
    method : {"continuation", "direct"}
        ``"continuation"`` (default): from the unloaded shape. ``"direct"``: Newton at the full
        load from ``q0``, which finds an equilibrium near ``q0`` (not necessarily the one a
        growing load reaches); when it fails or ends unstable, continuation takes over (said in
        ``fallbacks``).
    rtol, atol : float
        Converged when ‖r‖∞ ≤ atol + rtol·max(‖K(q − q_ref)‖∞, ‖g − Jᵀw‖∞, G) on the elastic joints
        (N·m), with G = (‖f‖ + total weight)·(chain length) + ‖m‖ the size of the load's moments:
        relative to the spring and load torques, so it holds from micro-beams to cranes.
    max_iterations : int
        Newton iterations allowed in total, every load step included.
    max_step_iterations : int
        Newton iterations allowed for one load increment before it is cut.
    max_rotation_step : float
        Largest change of a body's rotation (the sum of the joint angles from the clamp to it)
        the tangent predictor may take in one increment, rad.
    min_load_step : float
        Smallest load increment before giving up (or letting a conservative structure snap), as a
        fraction of the first increment (itself at most the full load).
    energy_tol : float
        Relative tolerance of the energy check of each increment (conservative loads).
    allow_unstable : bool
        Return a statically unstable equilibrium (with ``stable=False``) instead of raising. Only
        possible for loads without potential (follower loads, tip moments), whose continuation
        path can itself diverge. (Flutter never raises: it is reported in ``stable``.)

    Returns
    -------
    StaticResult

    Raises
    ------
    StaticSolveError
        No convergence, or the equilibrium reached is statically unstable; carries the last
        iterate, its residual and the iteration count, and the message says what was found.
    """
    force = vector("tip_force", tip_force, 3, "N")
    moment = vector("tip_moment", tip_moment, 3, "N·m")
    if method not in METHODS:
        raise SpecError("method", method, "one of " + ", ".join(map(repr, METHODS)))
    if not isinstance(allow_unstable, bool):
        raise SpecError("allow_unstable", allow_unstable, "True or False")
    rtol = non_negative("rtol", rtol)
    atol = non_negative("atol", atol)
    max_iterations = positive_int("max_iterations", max_iterations)
    max_step_iterations = positive_int("max_step_iterations", max_step_iterations)
    max_rotation_step = positive("max_rotation_step", max_rotation_step)
    min_load_step = positive("min_load_step", min_load_step)
    energy_tol = positive("energy_tol", energy_tol)
    guess = fm.neutral() if q0 is None else vector("q0", q0, fm.nq, "rad").copy()
    free = np.flatnonzero(fm.elastic)
    start = guess.copy()
    start[free] = fm.q_ref[free]
    load = _Load(fm, force, moment, bool(gravity), bool(follower))
    solver = _Solver(load, free, rtol, atol, max_iterations, max_step_iterations,
                     max_rotation_step, min_load_step, energy_tol)

    with _gravity(fm, load.gravity):
        q: np.ndarray | None = None
        if method == "direct":
            ok, qn, _, tn = solver.newton(guess, 1.0, max_iterations)
            if ok and (not load.conservative or solver.positive_definite(tn)):
                q = qn
                solver.steps, solver.lam = 1, 1.0
            else:
                solver.fallbacks.append(
                    "Newton at the full load from q0 "
                    + ("reached an unstable equilibrium" if ok else "did not converge")
                    + "; continuation from the unloaded shape used instead")
        if q is None:
            q = solver.continuation(start)
            method_used = "continuation"
        else:
            method_used = "direct"
        return _result(fm, load, solver, q, method_used, allow_unstable)


def _result(fm: "ChainModel", load: _Load, solver: _Solver, q: np.ndarray, method: str,
            allow_unstable: bool) -> StaticResult:
    free = solver.free
    r, t = load.residual(q, 1.0, with_tangent=True)
    assert t is not None
    rf = r[free]
    norm = float(np.abs(rf).max(initial=0.0))
    tol = solver.tolerance(q, rf, 1.0)
    tf = t[np.ix_(free, free)]
    sym = 0.5 * (tf + tf.T)
    min_eig = float(scipy.linalg.eigvalsh(sym)[0]) if free.size else math.inf
    if load.conservative:
        check = CONSERVATIVE_CHECK
        stable = min_eig > 0.0
        static_ok = stable
        what = f"smallest tangent eigenvalue {min_eig:.4g} N·m/rad"
    else:
        check = NONCONSERVATIVE_CHECK
        stable, static_ok, what = _dynamically_stable(fm, q, tf, free)
    pose = fm.tip_pose(q)
    if not static_ok and not allow_unstable:
        raise StaticSolveError(
            f"the equilibrium reached is unstable ({what}; tip at "
            f"{np.array2string(pose.translation, precision=4)} m)", q, norm, solver.total, 1.0)
    energy = load.energy(q, 1.0) if load.conservative else None
    rotvec = _rotation_vector(fm, q)
    # unloaded: the springs at rest, the actuated joints where they are held
    tip0 = fm.tip_pose(np.where(fm.elastic, fm.q_ref, q)).translation.copy()
    actuator = np.where(fm.elastic, 0.0, r)
    return StaticResult(q=q, tip_position=pose.translation.copy(),
                        tip_rotation=pose.rotation.copy(), converged=True,
                        iterations=solver.total, residual_norm=norm, load_steps=solver.steps,
                        actuator_torque=actuator, tip_position_unloaded=tip0,
                        tip_force=load.force, tip_moment=load.moment, gravity=load.gravity,
                        follower=load.follower, stable=bool(stable), stability_detail=what,
                        min_eigenvalue=min_eig,
                        stability_check=check, energy=energy, tolerance=tol,
                        rejected_steps=solver.rejected, method=method,
                        fallbacks=tuple(solver.fallbacks), tip_rotation_vector=rotvec)


def _dynamically_stable(fm: "ChainModel", q: np.ndarray, tf: np.ndarray,
                        free: np.ndarray) -> tuple[bool, bool, str]:
    """Eigenvalues ω² of T x = ω² M x on the elastic joints: (stable, no divergence, what)."""
    if free.size == 0:
        return True, True, "no elastic joint"
    m = fm.algorithms.crba(fm.model, fm.data, q)
    m = np.triu(m) + np.triu(m, 1).T
    mu = scipy.linalg.eigvals(tf, m[np.ix_(free, free)])
    complex_ = np.abs(mu.imag) > 2.0 * FLUTTER_DAMPING_RATIO * np.abs(mu)
    negative = mu.real <= 0.0
    if np.any(negative):
        return False, False, f"divergence: M^-1 T has the eigenvalue {mu.real.min():.4g} 1/s^2"
    if np.any(complex_):
        return False, True, (f"flutter: M^-1 T has complex eigenvalues, e.g. "
                             f"{mu[np.argmax(np.abs(mu.imag))]:.4g} 1/s^2")
    return True, True, f"smallest omega^2 = {mu.real.min():.4g} 1/s^2"


def _lift(r: np.ndarray, prev: np.ndarray) -> np.ndarray:
    """The rotation vector of ``r`` closest to ``prev`` (a continuous lift, rad)."""
    w = np.asarray(pin.log3(r), dtype=float)
    th = float(np.linalg.norm(w))
    if th < 1e-12:
        n = float(np.linalg.norm(prev))
        if n < 1e-12:
            return w
        axis, th = prev / n, 0.0
    else:
        axis = w / th
    k = round((float(axis @ prev) - th) / (2.0 * math.pi))
    return axis * (th + 2.0 * math.pi * k)


def _rotation_vector(fm: "ChainModel", q: np.ndarray) -> np.ndarray:
    """Tip rotation vector followed continuously from the clamp along the chain, rad."""
    model, data = fm.model, fm.data
    pin.forwardKinematics(model, data, q)
    w = np.zeros(3)
    for j in model.supports[fm.tip_joint]:
        if j == 0:
            continue
        before = data.oMi[model.parents[j]] * model.jointPlacements[j]
        w = _lift(before.rotation, w)
        s = np.asarray(data.joints[j].S, dtype=float).reshape(6, -1)
        if s.shape[1] != 1 or model.nvs[j] == 0:      # a mimicking joint: its rotation as is
            w = _lift(data.oMi[j].rotation, w)
            continue
        angle = float(q[model.idx_qs[j]])
        pieces = max(1, math.ceil(abs(angle) / (math.pi / 4)))
        for i in range(1, pieces + 1):
            w = _lift(before.rotation @ pin.exp3(s[3:, 0] * angle * i / pieces), w)
    return _lift((data.oMi[fm.tip_joint] * fm.tip_placement).rotation, w)
