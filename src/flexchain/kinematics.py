"""Forward kinematics of a FlexModel: frame placements, tip pose and centreline (m, rad)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

if TYPE_CHECKING:  # pragma: no cover
    from .model import FlexModel

__all__ = ["forward_kinematics", "tip_pose", "centerline", "centerline_joints"]


def _update(fm: "FlexModel", q: Any) -> None:
    pin.framesForwardKinematics(fm.model, fm.data, fm._q(q))


def forward_kinematics(fm: "FlexModel", q: Any) -> dict[str, pin.SE3]:
    """World placement (``pinocchio.SE3``, m) of every body frame of ``fm`` at ``q`` (rad).

    Same type as :func:`tip_pose`; ``.homogeneous`` gives the 4×4 matrix.
    """
    _update(fm, q)
    model, data = fm.model, fm.data
    return {name: pin.SE3(data.oMf[model.getFrameId(name)]) for name in fm.frame_names}


def tip_pose(fm: "FlexModel", q: Any) -> pin.SE3:
    """World placement of the tip frame at ``q`` (rad): rotation and translation (m)."""
    q = fm._q(q)
    pin.forwardKinematics(fm.model, fm.data, q)
    return pin.SE3(fm.data.oMi[fm._tip_joint] * fm._tip_in_joint)


def centerline_joints(fm: "FlexModel") -> list[int]:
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


def centerline(fm: "FlexModel", q: Any) -> np.ndarray:
    """Clamp origin, every node's joint origin (in q order) and the tip, as an (n, 3) array in m."""
    q = fm._q(q)
    pin.forwardKinematics(fm.model, fm.data, q)
    data = fm.data
    points = [_root_point(fm)]
    points += [data.oMi[j].translation.copy() for j in centerline_joints(fm)]
    points.append((data.oMi[fm._tip_joint] * fm._tip_in_joint).translation.copy())
    return np.array(points)


def _root_point(fm: "FlexModel") -> np.ndarray:
    """World position of the clamp: the body frame fixed to the root (origin for generated files)."""
    for f in fm.model.frames:
        if f.type == pin.FrameType.BODY and f.parentJoint == 0 and f.name in fm.frame_names:
            return f.placement.translation.copy()
    return np.zeros(3)
