"""Forward kinematics of a FlexModel: frame placements, tip pose and centreline (m, rad)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

if TYPE_CHECKING:  # pragma: no cover
    from flexchain.model.core import ChainModel

__all__ = ["forward_kinematics", "tip_pose", "centerline", "centerline_joints", "frame_id",
           "FRAME_PREFERENCE"]

#: The frame a name means when several frames share it (a URDF may call a link and a joint
#: alike, as the Unitree Z1 does with "gripperStator"): the link's body frame first.
FRAME_PREFERENCE = (pin.FrameType.BODY, pin.FrameType.OP_FRAME, pin.FrameType.JOINT,
                    pin.FrameType.FIXED_JOINT, pin.FrameType.SENSOR)


def frame_id(model: pin.Model, name: str, frame_type: pin.FrameType | None = None) -> int:
    """Index of the frame called ``name`` in ``model.frames``.

    Parameters
    ----------
    model : pinocchio.Model
        The model.
    name : str
        The frame's name (a link's, a joint's or an added frame's).
    frame_type : pinocchio.FrameType, optional
        The kind of frame; default: the first kind in :data:`FRAME_PREFERENCE` that has a frame
        of this name (a link's body frame before a joint's frame of the same name).

    Returns
    -------
    int
        The frame's index; ``model.nframes`` when there is none (Pinocchio's convention).
    """
    kinds = FRAME_PREFERENCE if frame_type is None else (frame_type,)
    for kind in kinds:
        if model.existFrame(name, kind):
            return int(model.getFrameId(name, kind))
    return int(model.nframes)


def _update(fm: ChainModel, q: Any) -> None:
    pin.framesForwardKinematics(fm.model, fm.data, fm.check_q(q))


def forward_kinematics(fm: ChainModel, q: Any) -> dict[str, pin.SE3]:
    """World placement (``pinocchio.SE3``, m) of every body frame of ``fm`` at ``q`` (rad).

    The keys are link names: a joint that has the name of a link does not hide the link.

    Same type as :func:`tip_pose`; ``.homogeneous`` gives the 4×4 matrix.
    """
    _update(fm, q)
    model, data = fm.model, fm.data
    return {name: pin.SE3(data.oMf[model.getFrameId(name, pin.FrameType.BODY)])
            for name in fm.frame_names}


def tip_pose(fm: ChainModel, q: Any) -> pin.SE3:
    """World placement of the tip frame at ``q`` (rad): rotation and translation (m)."""
    q = fm.check_q(q)
    pin.forwardKinematics(fm.model, fm.data, q)
    return pin.SE3(fm.data.oMi[fm.tip_joint] * fm.tip_placement)


def centerline_joints(fm: ChainModel) -> list[int]:
    """Joint ids whose origins make the centreline: every joint except those stacked on the
    same point as their parent through a massless body (the 2nd and 3rd joint of a spatial node,
    an axial-stretch joint), which would only repeat a point. A point mass at the joint's origin
    counts as massless here (``urdf_string(gazebo=True)`` puts one on such bodies)."""
    model = fm.model
    out = []
    for j in range(1, model.njoints):
        parent = model.parents[j]
        inertia = model.inertias[parent]
        stacked = (parent > 0 and not np.any(model.jointPlacements[j].translation)
                   and (inertia.mass == 0.0 or not np.any(inertia.lever))
                   and not np.any(inertia.inertia))
        if not stacked:
            out.append(j)
    return out


def centerline(fm: ChainModel, q: Any) -> np.ndarray:
    """Clamp origin, every node's joint origin (in q order) and the tip, as an (n, 3) array in m."""
    q = fm.check_q(q)
    pin.forwardKinematics(fm.model, fm.data, q)
    data = fm.data
    points = [_root_point(fm)]
    points += [data.oMi[j].translation.copy() for j in centerline_joints(fm)]
    points.append((data.oMi[fm.tip_joint] * fm.tip_placement).translation.copy())
    return np.array(points)


def _root_point(fm: ChainModel) -> np.ndarray:
    """World position of the clamp: the body frame fixed to the root (origin for generated
    files)."""
    for f in fm.model.frames:
        if f.type == pin.FrameType.BODY and f.parentJoint == 0 and f.name in fm.frame_names:
            return f.placement.translation.copy()
    return np.zeros(3)


def dead_load_derivative(jac: np.ndarray, p: np.ndarray, f: np.ndarray, n_o: np.ndarray,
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


def ancestor_mask(model: pin.Model) -> np.ndarray:
    """mask[i, k] = True when velocity index k belongs to joint i or to an ancestor of it."""
    mask = np.zeros((model.nv, model.nv), dtype=bool)
    for jid in range(1, model.njoints):
        i0, ni = model.idx_vs[jid], model.nvs[jid]
        for anc in model.supports[jid]:
            if anc == 0:
                continue
            k0, nk = model.idx_vs[anc], model.nvs[anc]
            mask[i0:i0 + ni, k0:k0 + nk] = True
    return mask
