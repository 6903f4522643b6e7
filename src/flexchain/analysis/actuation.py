"""PD actuators (:class:`flexchain.description.actuator.PD`) on a model's driven joints, as the
integrators use them: the torque, its gains where it is not saturated, and its work (SI units).

Unsaturated, an actuator is a spring kp and a damper kd about a moving set point, so an implicit
step treats it as it treats the beam's springs and dampers (in the effective mass through
``model.armature``); saturated, it is the constant torque ±τ_max and has no gain.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from flexchain.description.actuator import PD
from flexchain.errors import SpecError

if TYPE_CHECKING:  # pragma: no cover
    from flexchain.model.core import ChainModel

__all__ = ["Actuation", "actuation", "check_actuators"]


def check_actuators(fm: ChainModel, actuators: Any) -> tuple[PD, ...]:
    """``actuators`` as a tuple of :class:`PD`, each on a distinct driven joint of ``fm``.

    Raises
    ------
    SpecError
        Not a sequence of PD, a joint the model does not have, an elastic joint (it carries a
        spring of the beam), a joint without one coordinate, or two actuators on one joint.
    """
    if actuators is None:
        return ()
    if isinstance(actuators, PD):
        actuators = (actuators,)
    if isinstance(actuators, (str, bytes)) or not isinstance(actuators, Sequence):
        raise SpecError("actuators", actuators, "a sequence of flexchain.PD")
    names = list(fm.joint_names)
    driven = [n for n, e in zip(names, fm.elastic, strict=True) if not e]
    seen: set[str] = set()
    for a in actuators:
        if not isinstance(a, PD):
            raise SpecError("actuators", a, "a sequence of flexchain.PD")
        if a.joint not in names:
            raise SpecError("actuators.joint", a.joint, "a driven joint of the model: "
                            + (", ".join(map(repr, driven)) if driven else "(it has none)"))
        if fm.elastic[names.index(a.joint)]:
            raise SpecError("actuators.joint", a.joint, "a driven joint, not an elastic one "
                            "(it carries the beam's spring); the model's driven joints: "
                            + (", ".join(map(repr, driven)) if driven else "none"))
        jid = fm.model.getJointId(a.joint)
        if fm.model.nqs[jid] != 1 or fm.model.nvs[jid] != 1:
            raise SpecError("actuators.joint", a.joint, "a joint with one coordinate "
                            "(revolute or prismatic)")
        if a.joint in seen:
            raise SpecError("actuators.joint", a.joint, "one actuator per joint")
        seen.add(a.joint)
    return tuple(actuators)


class Actuation:
    """The actuators of a run on a model: torques (N·m) and gains as vectors of length nv."""

    def __init__(self, fm: ChainModel, actuators: tuple[PD, ...]) -> None:
        self.actuators = actuators
        self.nv = fm.nv
        ids = [fm.model.getJointId(a.joint) for a in actuators]
        self.iv = np.array([fm.model.idx_vs[j] for j in ids], dtype=int)
        self.iq = np.array([fm.model.idx_qs[j] for j in ids], dtype=int)
        self.kp = np.array([a.kp for a in actuators], dtype=float)
        self.kd = np.array([a.kd for a in actuators], dtype=float)
        self.limit = np.array([a.torque_limit for a in actuators], dtype=float)
        self.constant = all(a.constant for a in actuators)
        #: the switch times of the set points given as Schedules, s
        self.switch_times = np.unique(np.concatenate(
            [np.zeros(0)] + [np.asarray(f.switch_times, dtype=float) for f in self.functions
                             if hasattr(f, "switch_times")]))
        self._fixed = self._setpoints(0.0) if self.constant else None
        #: full-length gains, N·m/rad and N·m·s/rad (zero off the actuated joints)
        self.stiffness = np.zeros(fm.nv)
        self.damping = np.zeros(fm.nv)
        self.stiffness[self.iv] = self.kp
        self.damping[self.iv] = self.kd

    def _setpoints(self, t: float) -> np.ndarray:
        return np.array([a.setpoint(t) for a in self.actuators], dtype=float).reshape(-1, 3)

    def setpoints(self, t: float) -> np.ndarray:
        """(q*, v*, τ_ff) of each actuator at time ``t`` (s), shape (n, 3)."""
        return self._fixed if self._fixed is not None else self._setpoints(t)

    @property
    def functions(self) -> tuple[Any, ...]:
        """The signals given as functions (their ``switch_times`` split the steps)."""
        return tuple(x for a in self.actuators for x in (a.target, a.velocity, a.feedforward)
                     if callable(x))

    def switches_at(self, t: float) -> bool:
        """A set point switches at ``t`` (s), to within 1e-9 s."""
        times = self.switch_times
        return bool(times.size) and bool(np.any(np.abs(times - t) <= 1e-9))

    def evaluate(self, t: float, q: np.ndarray,
                 v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(torque of length nv, N·m; mask of the saturated actuators) at ``t`` (s), q, v."""
        sp = self.setpoints(t)
        raw = self.kp * (sp[:, 0] - q[self.iq]) + self.kd * (sp[:, 1] - v[self.iv]) + sp[:, 2]
        clipped = np.clip(raw, -self.limit, self.limit)
        tau = np.zeros(self.nv)
        tau[self.iv] = clipped
        return tau, clipped != raw

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The actuators' torques at ``t`` (s), ``q`` (rad), ``v`` (rad/s), N·m (length nv)."""
        return self.evaluate(t, q, v)[0]

    def gains(self, saturated: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The full-length gains (kp, kd) with the ``saturated`` actuators' set to zero: the
        torque's derivatives −∂τ/∂q and −∂τ/∂v."""
        if not saturated.any():
            return self.stiffness, self.damping
        kp, kd = self.stiffness.copy(), self.damping.copy()
        kp[self.iv[saturated]] = 0.0
        kd[self.iv[saturated]] = 0.0
        return kp, kd

    def work(self, t0: float, q0: np.ndarray, v0: np.ndarray, t1: float, q1: np.ndarray,
             v1: np.ndarray) -> tuple[float, float]:
        """Work of the actuators from (t0, q0, v0) to (t1, q1, v1) but for their damping
        −kd·v, and the energy that damping removes, J: Simpson's rule on the two powers along
        the step's cubic Hermite path (exact for a saturated, constant torque; a target moving
        from rest makes the power grow like a power of t, which the trapezoidal rule
        overestimates by a large fraction on the first steps)."""
        h = t1 - t0
        qm = 0.5 * (q0 + q1) + 0.125 * h * (v0 - v1)          # the Hermite cubic at t0 + h/2
        vm = 1.5 * (q1 - q0) / h - 0.25 * (v0 + v1)
        work = damped = 0.0
        for t, q, v, weight in ((t0, q0, v0, 1.0), (t0 + 0.5 * h, qm, vm, 4.0),
                                (t1, q1, v1, 1.0)):
            tau, saturated = self.evaluate(t, q, v)
            kd_v = self.gains(saturated)[1] * v
            work += weight * float((tau + kd_v) @ v)
            damped += weight * float(kd_v @ v)
        return h * work / 6.0, h * damped / 6.0


def actuation(fm: ChainModel, actuators: Any) -> Actuation | None:
    """The checked :class:`Actuation` of ``actuators`` on ``fm`` (None for none)."""
    checked = check_actuators(fm, actuators)
    return Actuation(fm, checked) if checked else None
