"""Linear state-space models of a FlexModel about an operating point, and their modal reduction.

About a configuration q₀ (see :func:`flexchain.analysis.modes.operating_point`) the motion obeys
M δq̈ + D δq̇ + K_T δq = B_q u, y = C_q δq, which is written as ẋ = A x + B u, y = C x + D u with
x = (δq, δq̇). Inputs: ``"hub_torque"`` (each actuated joint, N·m), ``"tip_force_x|y|z"`` (N) and
``"tip_moment_x|y|z"`` (N·m), world axes at the tip. Outputs: ``"tip_x|y|z"`` (tip displacement,
m), ``"tip_rx|ry|rz"`` (small tip rotation, rad), ``"hub_angle"`` (rad).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
import scipy.linalg

from flexchain.analysis.modes import operating_point
from flexchain.errors import SpecError
from flexchain.optional import require
from flexchain.summary import summary_repr
from flexchain.threads import single_threaded_blas

if TYPE_CHECKING:  # pragma: no cover
    from flexchain.model.core import ChainModel

__all__ = ["LinearModel", "linearize", "INPUTS", "OUTPUTS"]

_AXES = {"x": 0, "y": 1, "z": 2}
INPUTS = ("hub_torque",) + tuple(f"tip_force_{a}" for a in "xyz") + tuple(
    f"tip_moment_{a}" for a in "xyz")
OUTPUTS = tuple(f"tip_{a}" for a in "xyz") + tuple(f"tip_r{a}" for a in "xyz") + ("hub_angle",)


@dataclass(frozen=True)
class LinearModel:
    """A continuous-time linear model ẋ = A x + B u, y = C x + D u (SI units).

    Attributes
    ----------
    A, B, C, D : numpy.ndarray
        State-space matrices.
    inputs, outputs, states : tuple of str
        Names of u, y and x.
    q0 : numpy.ndarray
        The operating point, rad.
    M, K, Dm, Bq, Cq : numpy.ndarray
        The second-order form M δq̈ + Dm δq̇ + K δq = Bq u, y = Cq δq on the moving coordinates.
    """

    __repr__ = summary_repr  # a one-line summary, not every array in full

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    states: tuple[str, ...]
    q0: np.ndarray
    M: np.ndarray
    K: np.ndarray
    Dm: np.ndarray
    Bq: np.ndarray
    Cq: np.ndarray

    def poles(self) -> np.ndarray:
        """Eigenvalues of A, rad/s, sorted by imaginary part then real part."""
        p = np.linalg.eigvals(self.A)
        return p[np.lexsort((p.real, p.imag))]

    def to_control(self) -> Any:
        """The model as a ``control.StateSpace`` (needs the ``control`` package)."""
        control = require("control", "LinearModel.to_control", "'flexchain[control]'")
        return control.ss(self.A, self.B, self.C, self.D, inputs=list(self.inputs),
                          outputs=list(self.outputs), states=list(self.states))

    def step_response(self, times: np.ndarray, amplitude: np.ndarray | float = 1.0) -> np.ndarray:
        """Output response (n_times, n_outputs) to a step u = amplitude from x = 0 at t = 0.

        Exact (matrix exponential of the augmented system), not a numerical integration.
        """
        n, m = self.A.shape[0], self.B.shape[1]
        u = np.broadcast_to(np.asarray(amplitude, dtype=float), (m,))
        aug = np.zeros((n + 1, n + 1))
        aug[:n, :n] = self.A
        aug[:n, n] = self.B @ u
        out = np.empty((len(times), self.C.shape[0]))
        for i, t in enumerate(np.asarray(times, dtype=float)):
            x = scipy.linalg.expm(aug * t)[:n, n]
            out[i] = self.C @ x + self.D @ u
        return out

    def reduce(self, modes: int) -> LinearModel:
        """Modal truncation to the first ``modes`` undamped modes (rigid-body modes included).

        States become (η, η̇) of the mass-normalized modal coordinates; the damping is projected
        (Φᵀ Dm Φ), so stiffness-proportional damping stays exact.
        """
        if isinstance(modes, bool) or not isinstance(modes, int) or not 1 <= modes <= len(self.M):
            raise SpecError("modes", modes, f"an integer in [1, {len(self.M)}]")
        _, phi = scipy.linalg.eigh(self.K, self.M)
        phi = phi[:, :modes]
        return _state_space(phi.T @ self.M @ phi, phi.T @ self.K @ phi, phi.T @ self.Dm @ phi,
                            phi.T @ self.Bq, self.Cq @ phi, self.inputs, self.outputs,
                            tuple(f"mode{i + 1}" for i in range(modes)), self.q0)


def _state_space(m: np.ndarray, k: np.ndarray, d: np.ndarray, bq: np.ndarray, cq: np.ndarray,
                 inputs: tuple[str, ...], outputs: tuple[str, ...], coords: tuple[str, ...],
                 q0: np.ndarray) -> LinearModel:
    n = len(m)
    minv_k = scipy.linalg.solve(m, k, assume_a="pos")
    minv_d = scipy.linalg.solve(m, d, assume_a="pos")
    minv_b = scipy.linalg.solve(m, bq, assume_a="pos")
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-minv_k, -minv_d]])
    b = np.vstack((np.zeros_like(minv_b), minv_b))
    c = np.hstack((cq, np.zeros_like(cq)))
    states = coords + tuple(f"d{c}" for c in coords)
    return LinearModel(A=a, B=b, C=c, D=np.zeros((c.shape[0], b.shape[1])), inputs=inputs,
                       outputs=outputs, states=states, q0=q0, M=m, K=k, Dm=d, Bq=bq, Cq=cq)


def _names(field: str, value: Any, known: Sequence[str], default: tuple[str, ...]
           ) -> tuple[str, ...]:
    """``value`` as a non-empty tuple of names from ``known`` (``default`` when None)."""
    if value is None:
        return default
    valid = "a non-empty sequence of names from " + ", ".join(known)
    if isinstance(value, str):
        value = (value,)
    try:
        names = tuple(value)
    except TypeError:
        raise SpecError(field, value, valid) from None
    if not names:
        raise SpecError(field, value, valid)
    for name in names:
        if not isinstance(name, str) or name not in known:
            raise SpecError(field, name, "one of " + ", ".join(known))
    return names


@single_threaded_blas()
def linearize(fm: ChainModel, about: Any = None, inputs: Sequence[str] | None = None,
              outputs: Sequence[str] | None = None, actuated: str | None = None,
              gravity: bool | None = None) -> LinearModel:
    """Linear model about an operating point.

    Parameters
    ----------
    fm : FlexModel
        The model.
    about : None, StaticResult or array_like
        Operating point (see :func:`flexchain.analysis.modes.operating_point`).
    inputs : sequence of str, optional
        From :data:`INPUTS`; default ``("hub_torque",)`` for a driven link, else the tip force
        across the beam in its bending plane.
    outputs : sequence of str, optional
        From :data:`OUTPUTS`; default the tip displacement across the beam in its bending plane.
    actuated : {"free", "locked"}, optional
        Whether the actuated joints move; default ``"free"`` when a hub torque is an input.
    gravity : bool, optional
        Override whether the gravity stiffness is included.
    """
    driven = bool((~fm.elastic).any())
    across = _across_axis(fm)
    inputs = _names("inputs", inputs, INPUTS, ("hub_torque",) if driven
                    else (f"tip_force_{across}",))
    outputs = _names("outputs", outputs, OUTPUTS, (f"tip_{across}",))
    for name in inputs:
        if name == "hub_torque" and not driven:
            raise SpecError("inputs", name, "a tip input: this model has no actuated joint")
    for name in outputs:
        if name == "hub_angle" and not driven:
            raise SpecError("outputs", name, "a tip output: this model has no actuated joint")
    if actuated is None:
        actuated = "free" if "hub_torque" in inputs else "locked"
    op = operating_point(fm, about, gravity, actuated)  # type: ignore[arg-type]
    idx = op.coords
    data = fm.model.createData()
    jac = pin.computeFrameJacobian(fm.model, data, op.q, fm.tip_frame_id,
                                   pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).reshape(6, fm.nv)
    b_rows, in_names = _maps(fm, jac, inputs, "hub_torque", lambda n: "moment" in n)
    c_rows, out_names = _maps(fm, jac, outputs, "hub_angle", lambda n: n.startswith("tip_r"))
    bq = b_rows.T[idx]
    cq = c_rows[:, idx]
    m = op.M[np.ix_(idx, idx)]
    k = op.K[np.ix_(idx, idx)]
    d = np.diag(fm.damping[idx])
    coords = tuple(fm.joint_names[i] for i in idx)
    return _state_space(m, k, d, bq, cq, tuple(in_names), tuple(out_names), coords, op.q)


def _maps(fm: ChainModel, jac: np.ndarray, names: tuple[str, ...], hub_name: str,
          rotational: Any) -> tuple[np.ndarray, list[str]]:
    """Rows mapping joint space to each named tip quantity or hub coordinate (one row per hub).

    A tip force (moment) acts through a row of the tip Jacobian as Jᵀ, and a tip displacement
    (small rotation) is read through the same row: inputs and outputs share this construction.
    """
    hubs = np.flatnonzero(~fm.elastic)
    rows: list[np.ndarray] = []
    labels: list[str] = []
    for name in names:
        if name == hub_name:
            for j in hubs:
                rows.append(np.eye(fm.nv)[j])
                labels.append(hub_name if hubs.size == 1 else f"{hub_name}_{fm.joint_names[j]}")
        else:
            rows.append(jac[_AXES[name[-1]] + (3 if rotational(name) else 0)].copy())
            labels.append(name)
    return np.array(rows), labels


def _across_axis(fm: ChainModel) -> str:
    """World axis of the tip's motion in the first bending mode (z vertical, y lateral)."""
    links = fm.info.links
    if links:
        return "z" if links[0].plane == "vertical" else "y"
    return "z"
