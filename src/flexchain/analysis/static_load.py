"""The load of a static solve: tip force, tip moment and gravity on a chain, at full value.

τ₁(q) = g(q) − Jᵀ(q) w, its derivative and, for a conservative load, its potential W(q). A
follower load is fixed in the tip frame (Pinocchio's static-torque derivatives are its tangent);
a dead load is fixed in the world and its tangent adds the derivative of the joint axes and of the
moment arm (:func:`flexchain.model.kinematics.dead_load_derivative`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from flexchain.model.kinematics import dead_load_derivative
from flexchain.validation import vector

if TYPE_CHECKING:  # pragma: no cover
    from flexchain.model.core import ChainModel

__all__ = ["StaticLoad", "make_load"]


class StaticLoad:
    """The full load (λ = 1): its generalized torque τ₁(q), derivative and potential W(q).

    The model's gravity must be set to the full value (or zero) while this is used.
    """

    def __init__(self, fm: ChainModel, force: np.ndarray, moment: np.ndarray, gravity: bool,
                 follower: bool) -> None:
        self.fm = fm
        self.force, self.moment = force, moment
        self.gravity, self.follower = gravity, follower
        self.conservative = (not follower) and not np.any(moment)
        self.has_wrench = bool(np.any(force) or np.any(moment))
        self.wrench = np.concatenate([force, moment])   # N, N·m: for the follower's forces

    def _tip_point(self) -> np.ndarray:
        fm = self.fm
        return (fm.data.oMi[fm.tip_joint] * fm.tip_placement).translation

    def torque(self, q: np.ndarray, with_tangent: bool) -> tuple[np.ndarray, np.ndarray | None]:
        """τ₁(q) = g(q) − Jᵀ w (N·m) and, optionally, ∂τ₁/∂q (N·m/rad), at the full load."""
        fm = self.fm
        model, data = fm.model, fm.data
        if self.follower:
            fext = fm.tip_forces(q, self.wrench, True)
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
        # computePotentialEnergy runs forward kinematics
        w = float(fm.algorithms.computePotentialEnergy(fm.model, fm.data, q))
        if self.has_wrench:
            w -= float(self.force @ self._tip_point())
        return w

    def energy(self, q: np.ndarray, lam: float) -> float:
        """Π(q, λ) = U(q) + λ W(q), J."""
        return self.fm.elastic_energy(q) + lam * self.potential(q)


def make_load(fm: ChainModel, tip_force: Any, tip_moment: Any, gravity: bool,
              follower: bool) -> StaticLoad:
    """The load of a tip force (N), tip moment (N·m) and gravity, checked."""
    return StaticLoad(fm, vector("tip_force", tip_force, 3, "N"),
                 vector("tip_moment", tip_moment, 3, "N·m"), bool(gravity), bool(follower))
