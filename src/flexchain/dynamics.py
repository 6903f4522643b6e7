"""Inverse and forward dynamics of a FlexModel: Pinocchio's RNEA/ABA plus springs and dampers.

M(q) q̈ + C(q, q̇) q̇ + g(q) + K (q − q_ref) + D q̇ = τ + Jᵀ(q) w   (SI units throughout)

These functions sit on the hot path of every simulation, so they keep their own overhead to a
few NumPy operations on top of the Pinocchio call (``benchmarks/bench_core.py`` measures it).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

if TYPE_CHECKING:  # pragma: no cover
    from .model import FlexModel

__all__ = ["inverse_dynamics", "forward_dynamics", "passive_torque"]


def passive_torque(fm: "FlexModel", q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """K (q − q_ref) + D v for validated ``q`` (rad) and ``v`` (rad/s), N·m (a new array)."""
    tau = fm._stiffness * (q - fm._q_ref) if fm._has_reference else fm._stiffness * q
    if fm._has_damping:
        tau += fm._damping * v
    return tau


def inverse_dynamics(fm: "FlexModel", q: Any, v: Any, a: Any, tip_wrench: Any = None,
                     gravity: bool = True, follower: bool = False) -> np.ndarray:
    """Joint torques (N·m) realising accelerations ``a`` (rad/s²) at ``q`` (rad), ``v`` (rad/s).

    See :meth:`flexchain.FlexModel.inverse_dynamics`.
    """
    q = fm._q(q)
    v = fm._v(v)
    a = fm._v(a, "a", "rad/s²")
    if gravity is not fm._gravity_on:
        fm._use_gravity(gravity)
    if tip_wrench is None:
        tau = pin.rnea(fm.model, fm.data, q, v, a)
    else:
        fext = fm._tip_fext(q, fm._wrench(tip_wrench), follower)
        tau = pin.rnea(fm.model, fm.data, q, v, a, fext)
    tau += fm._stiffness * (q - fm._q_ref) if fm._has_reference else fm._stiffness * q
    if fm._has_damping:
        tau += fm._damping * v
    return tau


def forward_dynamics(fm: "FlexModel", q: Any, v: Any, tau: Any = None, tip_wrench: Any = None,
                     gravity: bool = True, follower: bool = False) -> np.ndarray:
    """Joint accelerations (rad/s²) under applied torques ``tau`` (N·m), springs and dampers.

    See :meth:`flexchain.FlexModel.forward_dynamics`.
    """
    q = fm._q(q)
    v = fm._v(v)
    drive = fm._stiffness * (fm._q_ref - q) if fm._has_reference else fm._neg_stiffness * q
    if fm._has_damping:
        drive -= fm._damping * v
    if tau is not None:
        drive += fm._v(tau, "tau", "N·m")
    if gravity is not fm._gravity_on:
        fm._use_gravity(gravity)
    if tip_wrench is None:
        return pin.aba(fm.model, fm.data, q, v, drive)
    fext = fm._tip_fext(q, fm._wrench(tip_wrench), follower)
    return pin.aba(fm.model, fm.data, q, v, drive, fext)
