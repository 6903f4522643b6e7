"""flexchain's LinearModel to and from python-control (SI units), and its design functions.

python-control is an optional dependency (the ``control`` extra): it is imported when one of
these functions is called, and a FlexchainError says how to install it when it is missing.
:func:`from_control` gives a LinearModel of the first-order form only (its second-order fields
M, K, Dm, Bq, Cq are empty, so :meth:`~flexchain.LinearModel.reduce` does not apply).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from flexchain.analysis.linearize import LinearModel
from flexchain.errors import SpecError
from flexchain.optional import require

__all__ = ["to_control", "from_control", "lqr", "dlqr", "kalman"]


def _control() -> Any:
    return require("control", "flexchain.control.pcontrol", "'flexchain[control]'")


def to_control(lin: LinearModel, dt: float | None = None) -> Any:
    """``lin`` as a ``control.StateSpace`` with its signal names; with ``dt`` (s), discretized
    with a zero-order hold."""
    sys = lin.to_control()
    return sys if dt is None else _control().c2d(sys, dt, method="zoh")


def from_control(sys: Any) -> LinearModel:
    """A continuous ``control.StateSpace`` as a LinearModel (first-order form only)."""
    control = _control()
    if not isinstance(sys, control.StateSpace):
        raise SpecError("sys", type(sys).__name__, "a control.StateSpace")
    if sys.dt not in (0, None):
        raise SpecError("sys.dt", sys.dt, "a continuous-time system (dt = 0)")
    empty = np.zeros((0, 0))
    return LinearModel(A=np.asarray(sys.A), B=np.asarray(sys.B), C=np.asarray(sys.C),
                       D=np.asarray(sys.D), inputs=tuple(sys.input_labels),
                       outputs=tuple(sys.output_labels), states=tuple(sys.state_labels),
                       q0=np.zeros(0), M=empty, K=empty, Dm=empty,
                       Bq=np.zeros((0, sys.ninputs)), Cq=np.zeros((sys.noutputs, 0)))


def lqr(lin: LinearModel, q: Any, r: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """python-control's ``lqr`` on ``lin``: (gain K, Riccati solution S, closed-loop poles)."""
    control = _control()
    k, s, e = control.lqr(to_control(lin), q, r)
    return np.asarray(k), np.asarray(s), np.asarray(e)


def dlqr(lin: LinearModel, dt: float, q: Any, r: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """python-control's ``dlqr`` on ``lin`` discretized at ``dt`` s (zero-order hold)."""
    control = _control()
    k, s, e = control.dlqr(to_control(lin, dt), q, r)
    return np.asarray(k), np.asarray(s), np.asarray(e)


def kalman(lin: LinearModel, g: Any, qn: Any, rn: Any) -> tuple[np.ndarray, np.ndarray,
                                                                  np.ndarray]:
    """python-control's ``lqe`` (continuous Kalman filter) on ``lin`` with process-noise input
    matrix ``g`` and noise intensities ``qn``, ``rn``: (gain L, covariance P, observer poles)."""
    control = _control()
    ell, p, e = control.lqe(lin.A, g, lin.C, qn, rn)
    return np.asarray(ell), np.asarray(p), np.asarray(e)
