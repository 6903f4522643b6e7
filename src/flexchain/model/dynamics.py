"""Inverse and forward dynamics of a FlexModel: Pinocchio's RNEA/ABA plus springs and dampers.

M(q) q̈ + C(q, q̇) q̇ + g(q) + K (q − q_ref) + D q̇ = τ + Jᵀ(q) w   (SI units throughout)

These functions sit on the hot path of every simulation, so they keep their own overhead to a
few NumPy operations on top of the Pinocchio call (``benchmarks/bench_core.py`` measures it).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
import scipy.linalg

from flexchain.errors import SingularInertiaError
from flexchain.validation import finite_array

if TYPE_CHECKING:  # pragma: no cover
    from flexchain.model.core import ChainModel

__all__ = ["inverse_dynamics", "forward_dynamics", "accelerations", "passive_torque",
           "EquationsOfMotion", "equations_of_motion", "coordinate_names", "singular_inertia",
           "check_inertia"]


def passive_torque(fm: ChainModel, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """K (q − q_ref) + D v for validated ``q`` (rad) and ``v`` (rad/s), N·m (a new array)."""
    tau = fm.stiffness * (q - fm.q_ref) if fm.has_reference else fm.stiffness * q
    if fm.has_damping:
        tau += fm.damping * v
    return tau


def inverse_dynamics(fm: ChainModel, q: Any, v: Any, a: Any, tip_wrench: Any = None,
                     gravity: bool = True, follower: bool = False) -> np.ndarray:
    """Joint torques (N·m) realising accelerations ``a`` (rad/s²) at ``q`` (rad), ``v`` (rad/s).

    See :meth:`flexchain.FlexModel.inverse_dynamics`.
    """
    if gravity is not fm.gravity_on:          # switch, compute, and put the model back
        with fm.gravity_scope(gravity):
            return inverse_dynamics(fm, q, v, a, tip_wrench, fm.gravity_on, follower)
    q = fm.as_vector(q, "q", "rad")
    v = fm.as_vector(v, "v", "rad/s")
    a = fm.as_vector(a, "a", "rad/s²")
    if tip_wrench is None:
        tau = pin.rnea(fm.model, fm.data, q, v, a)
    else:
        fext = fm.tip_forces(q, fm.check_wrench(tip_wrench), follower)
        tau = pin.rnea(fm.model, fm.data, q, v, a, fext)
    tau += fm.stiffness * (q - fm.q_ref) if fm.has_reference else fm.stiffness * q
    if fm.has_damping:
        tau += fm.damping * v
    x = tau[fm.rnea_probe] if fm.rnea_probe is not None else tau.dot(tau)
    if not x - x == 0.0:          # NaN or ±inf
        _refuse_non_finite(("q", q, "rad"), ("v", v, "rad/s"), ("a", a, "rad/s²"))
    return tau


def forward_dynamics(fm: ChainModel, q: Any, v: Any, tau: Any = None, tip_wrench: Any = None,
                     gravity: bool = True, follower: bool = False) -> np.ndarray:
    """Joint accelerations (rad/s²) under applied torques ``tau`` (N·m), springs and dampers.

    See :meth:`flexchain.FlexModel.forward_dynamics`.
    """
    if gravity is not fm.gravity_on:          # switch, compute, and put the model back
        with fm.gravity_scope(gravity):
            return forward_dynamics(fm, q, v, tau, tip_wrench, fm.gravity_on, follower)
    q = fm.as_vector(q, "q", "rad")
    v = fm.as_vector(v, "v", "rad/s")
    if tau is not None:
        tau = fm.as_vector(tau, "tau", "N·m")
    acc = accelerations(fm, q, v, tau, None if tip_wrench is None else
                        fm.check_wrench(tip_wrench), follower)
    x = acc[fm.aba_probe] if fm.aba_probe is not None else acc.dot(acc)
    if not x - x == 0.0:          # NaN or ±inf
        _refuse_non_finite(("q", q, "rad"), ("v", v, "rad/s"),
                           ("tau", np.zeros(1) if tau is None else tau, "N·m"))
        # finite inputs: Pinocchio's ABA divides by zero on a coordinate that moves no mass
        m = fm.algorithms.crba(fm.model, fm.data, q)
        check_inertia(np.triu(m) + np.triu(m, 1).T, fm.joint_names)
    return acc


def accelerations(fm: ChainModel, q: np.ndarray, v: np.ndarray, tau: np.ndarray | None,
                  wrench: np.ndarray | None, follower: bool) -> np.ndarray:
    """The forward dynamics without any check, rad/s²: the inner loop of a simulation.

    ``q`` (rad), ``v`` (rad/s), ``tau`` (N·m, or None) are float vectors of shape (nv,) and
    ``wrench`` (N, N·m, or None) a checked tip wrench; the model's gravity is used as it is
    (:meth:`~flexchain.model.core.ChainModel.gravity_scope`). A non-finite state gives a
    non-finite result, which the caller tests (a simulation raises SimulationError with the
    partial trajectory then).
    """
    if fm.has_reference:
        drive = fm.stiffness * (fm.q_ref - q)
    else:
        drive = fm.stiffness * q
        np.negative(drive, out=drive)
    if fm.has_damping:
        drive -= fm.damping * v
    if tau is not None:
        drive += tau
    if wrench is None:
        return fm.algorithms.aba(fm.model, fm.data, q, v, drive)
    return fm.algorithms.aba(fm.model, fm.data, q, v, drive, fm.tip_forces(q, wrench, follower))


def coordinate_names(model: pin.Model) -> tuple[str, ...]:
    """Names of a Pinocchio model's joints that have a coordinate, in the order of v."""
    return tuple(model.names[j] for j in range(1, model.njoints) if model.nvs[j])


def singular_inertia(m: np.ndarray, names: Any) -> SingularInertiaError:
    """The error for a joint-space inertia ``m`` (kg·m², kg; symmetric) that is singular.

    It names the coordinates of ``names`` (one per row of ``m``) whose diagonal entry is zero
    (below 1e-14 of the largest: they move no mass, and no rotor inertia is on them), or, when
    every diagonal entry is positive, the coordinates of the null vector of ``m``.
    """
    diag = np.diag(m)
    scale = max(float(np.abs(diag).max()) if diag.size else 0.0, 1e-300)
    zero = tuple(str(names[i]) for i in np.flatnonzero(diag <= 1e-14 * scale))
    hint = ("(kinematics and statics work without; forward dynamics, simulation, free modes "
            "and linear models do not)")
    if zero:
        return SingularInertiaError(
            f"the joint-space inertia is singular: no inertia on coordinate(s) "
            f"{', '.join(map(repr, zero))} (diagonal 0 kg·m² or kg: the links they move are "
            f"massless); give those links an <inertial> with mass and inertia, or the motor a "
            f"rotor inertia " + hint, zero)
    w, vecs = np.linalg.eigh(m)
    null = vecs[:, 0]
    big = np.flatnonzero(np.abs(null) >= 0.1 * np.abs(null).max())
    together = ", ".join(repr(str(names[i])) for i in big)
    return SingularInertiaError(
        f"the joint-space inertia is singular at this configuration (smallest eigenvalue "
        f"{w[0]:.3g}, largest {w[-1]:.3g} kg·m² or kg): coordinates {together} move together "
        "with no inertia " + hint, ())


def check_inertia(m: np.ndarray, names: Any) -> None:
    """Raise :class:`~flexchain.errors.SingularInertiaError` unless the symmetric ``m``
    (kg·m², kg) is positive definite: a Cholesky factorization succeeds, which fails only when
    ``m`` is singular to working precision (condition number ≳ 1e16, where no solve with it
    means anything; a 500-segment chain has 1.4e11)."""
    if not m.size:
        return
    try:
        scipy.linalg.cho_factor(m, check_finite=False)
    except (np.linalg.LinAlgError, ValueError):
        raise singular_inertia(m, names) from None


def _refuse_non_finite(*inputs: tuple[str, np.ndarray, str]) -> None:
    """Raise InputShapeError naming the first non-finite input (no-op if all are finite).

    The dynamics test their result, not every input: a NaN or an infinity in any input reaches
    the result, and the inputs are examined one by one only when it did. On a serial chain one
    entry is enough (:attr:`FlexModel.rnea_probe`, ``aba_probe``): RNEA's first torque sums
    the forces of every body, and ABA's last acceleration follows from the root acceleration,
    which depends on every body; on a branched tree the whole result is tested (a·a). A
    non-finite result from finite inputs (an overflow) is returned as it is.
    """
    for name, x, unit in inputs:
        finite_array(name, x, x.shape, unit)


@dataclass(frozen=True)
class EquationsOfMotion:
    """The Lagrange-Euler form M q̈ + C q̇ + g + K (q − q_ref) + D q̇ = Sᵀ τ + Jᵀ w (SI units).

    Attributes
    ----------
    M : numpy.ndarray
        Joint-space inertia matrix (CRBA), kg·m².
    C : numpy.ndarray
        Coriolis and centrifugal matrix, with Ṁ − 2C skew-symmetric, N·m·s/rad.
    g : numpy.ndarray
        Generalized gravity, N·m.
    K, D : numpy.ndarray
        Diagonal spring stiffness (N·m/rad) and damping (N·m·s/rad) matrices.
    q_ref : numpy.ndarray
        Spring reference angles, rad.
    S : numpy.ndarray
        Selection of the actuated joints (n_actuated × nv): τ acts as Sᵀ τ.
    J_tip : numpy.ndarray
        Tip Jacobian (6 × nv) in world axes at the tip point: w acts as J_tipᵀ w.
    """

    M: np.ndarray
    C: np.ndarray
    g: np.ndarray
    K: np.ndarray
    D: np.ndarray
    q_ref: np.ndarray
    S: np.ndarray
    J_tip: np.ndarray

    def residual(self, q: np.ndarray, v: np.ndarray, a: np.ndarray,
                 tau: np.ndarray | None = None, w: np.ndarray | None = None) -> np.ndarray:
        """M a + C v + g + K (q − q_ref) + D v − Sᵀ τ − Jᵀ w, N·m (zero on a true motion)."""
        r = self.M @ a + self.C @ v + self.g + self.K @ (q - self.q_ref) + self.D @ v
        if tau is not None:
            r -= self.S.T @ tau
        if w is not None:
            r -= self.J_tip.T @ w
        return r


def equations_of_motion(fm: ChainModel, q: Any, v: Any, gravity: bool = True) -> EquationsOfMotion:
    """Evaluate every term of the equations of motion at ``q`` (rad), ``v`` (rad/s).

    See :class:`EquationsOfMotion`. ``gravity=False`` gives g = 0.
    """
    q = fm.check_q(q)
    v = fm.check_v(v)
    with fm.gravity_scope(gravity):
        return _equations_of_motion(fm, q, v)


def _equations_of_motion(fm: ChainModel, q: np.ndarray, v: np.ndarray) -> EquationsOfMotion:
    model, data = fm.model, fm.data
    m = fm.algorithms.crba(model, data, q)
    m = np.triu(m) + np.triu(m, 1).T
    c = fm.algorithms.computeCoriolisMatrix(model, data, q, v).copy()
    g = pin.computeGeneralizedGravity(model, data, q).copy()
    jac = pin.computeFrameJacobian(model, data, q, fm.tip_frame_id,
                                   pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).copy()
    actuated = np.flatnonzero(~fm.elastic)
    s = np.zeros((actuated.size, fm.nv))
    s[np.arange(actuated.size), actuated] = 1.0
    return EquationsOfMotion(M=m, C=c, g=g, K=np.diag(fm.stiffness), D=np.diag(fm.damping),
                             q_ref=fm.q_ref.copy(), S=s, J_tip=jac)
