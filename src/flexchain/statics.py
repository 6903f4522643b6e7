"""Static equilibrium of a FlexModel under tip loads and gravity, by Newton with load stepping.

The equilibrium of the elastic joints is

    r(q) = K (q − q_ref) + g(q) − Jᵀ(q) w = 0,

(actuated joints are held where they are, and the torque they must give is reported). Newton's
tangent is K + ∂g/∂q − ∂(Jᵀw)/∂q. Pinocchio's ``computeStaticTorqueDerivatives`` treats the
external forces as fixed in the joint frames, which is the right tangent for a *follower* load;
a *dead* load (fixed in the world, like a hanging weight) needs the derivative of the joint axes
and of the moment arm as well, computed here from the world Jacobian:

    ∂τ_i/∂q_k = [k ≼ i] (S_k ×ₘ S_i)·f_O + ω_i·((∂p/∂q_k) × f),

with S_k = (v_k, ω_k) the k-th column of the world Jacobian, f_O = (f, m + p × f) the wrench
about the world origin and ∂p/∂q_k = v_k + ω_k × p. Steps are damped by a backtracking line
search on the potential energy (on ½‖r‖² for non-conservative loads), and the load is applied in
automatically sized steps when a full step fails, which is what large deflections need.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable, Sequence

import numpy as np
import pinocchio as pin
import scipy.linalg

from ._checks import non_negative, positive, positive_int, vector
from ._summary import summary_repr
from .errors import StaticSolveError

if TYPE_CHECKING:  # pragma: no cover
    from .model import FlexModel

__all__ = ["StaticResult", "solve", "residual", "tangent"]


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
    converged : bool
        Always True (a solve that does not converge raises :class:`StaticSolveError`).
    iterations : int
        Newton iterations in total, every load step included.
    residual_norm : float
        Max-norm of the residual on the elastic joints, N·m.
    load_steps : int
        Load increments used (1 when the full load converged at once).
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

    @property
    def tip_displacement(self) -> np.ndarray:
        """Tip displacement from the unloaded shape, world frame, m."""
        return self.tip_position - self.tip_position_unloaded

    @property
    def tip_rotation_angle(self) -> float:
        """Angle of the tip rotation relative to the world axes, rad."""
        return float(np.linalg.norm(pin.log3(self.tip_rotation)))


class _Load:
    """The load at a fraction λ of its full value, and the residual/tangent/energy it gives."""

    def __init__(self, fm: "FlexModel", force: np.ndarray, moment: np.ndarray, gravity: bool,
                 follower: bool) -> None:
        self.fm = fm
        self.force, self.moment = force, moment
        self.gravity, self.follower = gravity, follower
        self.conservative = (not follower) and not np.any(moment)
        self.has_wrench = bool(np.any(force) or np.any(moment))
        self.lam = 1.0

    def set_fraction(self, lam: float) -> None:
        self.lam = lam
        self.fm.model.gravity.linear = (lam * self.fm._gravity) if self.gravity else np.zeros(3)

    def _follower_fext(self) -> pin.StdVec_Force:
        fm = self.fm
        fext = fm._fext
        fext[fm._tip_joint] = fm._tip_in_joint.act(
            pin.Force(self.lam * self.force, self.lam * self.moment))
        return fext

    def _tip_point(self) -> np.ndarray:
        fm = self.fm
        return (fm.data.oMi[fm._tip_joint] * fm._tip_in_joint).translation

    def residual(self, q: np.ndarray, with_tangent: bool) -> tuple[np.ndarray, np.ndarray | None]:
        fm = self.fm
        model, data = fm.model, fm.data
        elastic = fm._stiffness * (q - fm._q_ref)
        if self.follower:
            fext = self._follower_fext()
            r = elastic + pin.computeStaticTorque(model, data, q, fext)
            if not with_tangent:
                return r, None
            t = pin.computeStaticTorqueDerivatives(model, data, q, fext).copy()
            t[np.diag_indices_from(t)] += fm._stiffness
            return r, t
        r = elastic + pin.computeGeneralizedGravity(model, data, q)
        if self.has_wrench:
            pin.computeJointJacobians(model, data, q)
            jac = pin.getJointJacobian(model, data, fm._tip_joint, pin.ReferenceFrame.WORLD)
            p = self._tip_point()
            f = self.lam * self.force
            n_o = self.lam * self.moment + np.cross(p, f)
            r -= jac[:3].T @ f + jac[3:].T @ n_o
        if not with_tangent:
            return r, None
        t = pin.computeGeneralizedGravityDerivatives(model, data, q).copy()
        if self.has_wrench:
            t -= _dead_load_derivative(jac, p, f, n_o, fm._ancestor_mask)
        t[np.diag_indices_from(t)] += fm._stiffness
        return r, t

    def energy(self, q: np.ndarray) -> float:
        """Potential energy (J) of a conservative load: springs + gravity − f·p_tip."""
        fm = self.fm
        e = fm.elastic_energy(q) + pin.computePotentialEnergy(fm.model, fm.data, q)
        if self.has_wrench:
            e -= float(self.lam * self.force @ self._tip_point())
        return e


def _dead_load_derivative(jac: np.ndarray, p: np.ndarray, f: np.ndarray, n_o: np.ndarray,
                          ancestor: np.ndarray) -> np.ndarray:
    """∂(Jᵀ f_O)/∂q for a wrench fixed in the world and applied at the moving point p.

    With rows v_k, ω_k of the world Jacobian and [x]× the cross-product matrix:
    (S_k ×ₘ S_i)·f_O = v_i·(f × ω_k) + ω_i·(f × v_k) + ω_i·(n_O × ω_k), and
    ω_i·(∂p_k × f) = −ω_i·(f × ∂p_k).
    """
    lin, ang = jac[:3].T, jac[3:].T                       # rows: v_k, ω_k (nv × 3)
    sf = pin.skew(f)
    ang_sf = ang @ sf
    a = lin @ sf @ ang.T + ang_sf @ lin.T + ang @ pin.skew(n_o) @ ang.T
    a *= ancestor
    dp = lin - ang @ pin.skew(p).T                        # v_k + ω_k × p
    return a - ang_sf @ dp.T


def _ancestors(fm: "FlexModel") -> np.ndarray:
    """mask[i, k] = True when velocity index k belongs to joint i or to an ancestor of it."""
    model = fm.model
    mask = np.zeros((model.nv, model.nv), dtype=bool)
    for jid in range(1, model.njoints):
        i0, ni = model.idx_vs[jid], model.nvs[jid]
        for anc in model.supports[jid]:
            if anc == 0:
                continue
            k0, nk = model.idx_vs[anc], model.nvs[anc]
            mask[i0:i0 + ni, k0:k0 + nk] = True
    return mask


def residual(fm: "FlexModel", q: Any, tip_force: Sequence[float] = (0.0, 0.0, 0.0),
             tip_moment: Sequence[float] = (0.0, 0.0, 0.0), gravity: bool = True,
             follower: bool = False) -> np.ndarray:
    """Equilibrium residual K (q − q_ref) + g(q) − Jᵀ(q) w at ``q`` (rad), N·m."""
    load = _Load(fm, vector("tip_force", tip_force, 3, "N"),
                 vector("tip_moment", tip_moment, 3, "N·m"), gravity, follower)
    try:
        load.set_fraction(1.0)
        return load.residual(fm._q(q), with_tangent=False)[0].copy()
    finally:
        _restore_gravity(fm)


def tangent(fm: "FlexModel", q: Any, tip_force: Sequence[float] = (0.0, 0.0, 0.0),
            tip_moment: Sequence[float] = (0.0, 0.0, 0.0), gravity: bool = True,
            follower: bool = False) -> np.ndarray:
    """Tangent stiffness ∂r/∂q (N·m/rad) of :func:`residual` at ``q`` (rad)."""
    load = _Load(fm, vector("tip_force", tip_force, 3, "N"),
                 vector("tip_moment", tip_moment, 3, "N·m"), gravity, follower)
    try:
        load.set_fraction(1.0)
        t = load.residual(fm._q(q), with_tangent=True)[1]
        assert t is not None
        return t
    finally:
        _restore_gravity(fm)


def _restore_gravity(fm: "FlexModel") -> None:
    fm.model.gravity.linear = fm._gravity
    fm._gravity_on = True


def solve(fm: "FlexModel", tip_force: Sequence[float] = (0.0, 0.0, 0.0),
          tip_moment: Sequence[float] = (0.0, 0.0, 0.0), *, gravity: bool = True,
          follower: bool = False, q0: Any = None, rtol: float = 1e-10, atol: float = 1e-13,
          max_iterations: int = 200, max_step_iterations: int = 30,
          min_load_step: float = 1e-4) -> StaticResult:
    """Solve the static equilibrium of ``fm`` under a tip load and/or gravity.

    Parameters
    ----------
    fm : FlexModel
        The model.
    tip_force : sequence of 3 float
        Force at the tip point, N; world axes (dead load) or tip axes (``follower``).
    tip_moment : sequence of 3 float
        Moment at the tip, N·m; same axes as the force.
    gravity : bool
        Include gravity (self-weight and payload).
    follower : bool
        The load turns with the tip frame.
    q0 : array_like, optional
        Initial guess, rad (default: the reference configuration). Actuated joints are held at
        their ``q0`` angle.
    rtol, atol : float
        Converged when ‖r‖∞ ≤ atol + rtol·max(‖K(q − q_ref)‖∞, ‖g − Jᵀw‖∞) on the elastic joints
        (N·m).
    max_iterations : int
        Newton iterations allowed in total, load steps included.
    max_step_iterations : int
        Newton iterations allowed for one load step before the step is cut.
    min_load_step : float
        Smallest load increment (fraction of the full load) before giving up.

    Returns
    -------
    StaticResult

    Raises
    ------
    StaticSolveError
        No convergence; carries the last iterate, its residual and the iteration count.
    """
    force = vector("tip_force", tip_force, 3, "N")
    moment = vector("tip_moment", tip_moment, 3, "N·m")
    rtol = non_negative("rtol", rtol)
    atol = non_negative("atol", atol)
    max_iterations = positive_int("max_iterations", max_iterations)
    max_step_iterations = positive_int("max_step_iterations", max_step_iterations)
    min_load_step = positive("min_load_step", min_load_step)
    q = fm.neutral() if q0 is None else vector("q0", q0, fm.nq, "rad").copy()
    free = np.flatnonzero(fm.elastic)
    load = _Load(fm, force, moment, gravity, follower)

    total = 0
    steps = 0
    lam, dlam = 0.0, 1.0
    last_norm = math.inf
    try:
        while lam < 1.0:
            target = min(1.0, lam + dlam)
            load.set_fraction(target)
            ok, q_new, its, last_norm = _newton(load, q, free, rtol, atol,
                                                min(max_step_iterations, max_iterations - total))
            total += its
            if ok:
                lam, q = target, q_new
                steps += 1
                dlam = min(2.0 * dlam, 1.0 - lam) if lam < 1.0 else dlam
            else:
                dlam /= 4.0
                if dlam < min_load_step or total >= max_iterations:
                    why = ("the iteration budget was used up" if total >= max_iterations
                           else "the load step fell below min_load_step")
                    raise StaticSolveError(f"static equilibrium did not converge: {why}",
                                           q_new, last_norm, total, lam)
        load.set_fraction(1.0)
        r, _ = load.residual(q, with_tangent=False)
        pose = fm.tip_pose(q)
        # unloaded: the springs at rest, the actuated joints where they are held
        tip0 = fm.tip_pose(np.where(fm.elastic, fm.q_ref, q)).translation.copy()
        actuator = np.where(fm.elastic, 0.0, r)
        return StaticResult(q=q, tip_position=pose.translation.copy(),
                            tip_rotation=pose.rotation.copy(), converged=True, iterations=total,
                            residual_norm=float(np.abs(r[free]).max(initial=0.0)),
                            load_steps=steps, actuator_torque=actuator,
                            tip_position_unloaded=tip0, tip_force=force, tip_moment=moment,
                            gravity=bool(gravity), follower=bool(follower))
    finally:
        _restore_gravity(fm)


def _newton(load: _Load, q: np.ndarray, free: np.ndarray, rtol: float, atol: float,
            budget: int) -> tuple[bool, np.ndarray, int, float]:
    """Newton iterations at a fixed load; returns (converged, q, iterations, residual norm)."""
    fm = load.fm
    q = q.copy()
    steps = 0
    while True:
        r, t = load.residual(q, with_tangent=True)
        assert t is not None
        rf = r[free]
        norm = float(np.abs(rf).max(initial=0.0))
        elastic = fm._stiffness[free] * (q[free] - fm._q_ref[free])
        scale = max(float(np.abs(elastic).max(initial=0.0)),
                    float(np.abs(rf - elastic).max(initial=0.0)))
        if norm <= atol + rtol * scale:
            return True, q, steps, norm
        if steps >= budget or not np.all(np.isfinite(rf)):
            return False, q, steps, norm
        try:
            d = scipy.linalg.solve(t[np.ix_(free, free)], -rf, assume_a="gen",
                                   check_finite=True)
        except (scipy.linalg.LinAlgError, ValueError):
            return False, q, steps, norm
        trial = _line_search(load, q, free, d, rf)
        steps += 1
        if trial is None:
            return False, q, steps, norm
        q = trial


def _line_search(load: _Load, q: np.ndarray, free: np.ndarray, d: np.ndarray,
                 rf: np.ndarray) -> np.ndarray | None:
    """Backtracking on the energy (conservative loads) or on ½‖r‖², Armijo condition."""
    slope = float(rf @ d)
    use_energy = load.conservative and slope < 0.0
    merit: Callable[[np.ndarray], float]
    if use_energy:
        merit = load.energy
        m0, dm0 = merit(q), slope
    else:
        def merit(x: np.ndarray) -> float:
            return 0.5 * float(np.sum(load.residual(x, with_tangent=False)[0][free] ** 2))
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
                rt = load.residual(trial, with_tangent=False)[0][free]
                if float(np.abs(rt).max()) < 0.5 * r0:
                    return trial
        s *= 0.5
    return None
