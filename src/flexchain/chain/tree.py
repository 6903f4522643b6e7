"""The kinematic tree every exporter writes: a :class:`~flexchain.chain.chain.Chain` seen as a tree.

The exporters (MJCF, SDFormat) need the same few things from a chain whatever it came from (a
:class:`~flexchain.description.link.FlexibleLink`, an already discretized
:class:`~flexchain.chain.chain.Chain`, or a flexchain URDF read back): the bodies with their
masses, centres of mass and inertias, the joints with their placement, axis, spring stiffness
k_i, reference q_ref,i and damping d_i, and which joints are driven. :class:`Tree` holds exactly
that, in parent-before-child order, with every placement as a rotation and a translation (so
joints with an ``rpy`` origin, as multi-link arms and spatial links have, are carried through
unchanged). Pure NumPy; SI units.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg

from flexchain.chain.chain import Body, Chain, Joint
from flexchain.errors import ExportError

__all__ = ["Tree", "chain_tree", "tip_frame_pose", "pose_text", "rpy_matrix", "matrix_rpy",
           "lump_fixed", "LumpedBody"]

Vec3 = tuple[float, float, float]


def rpy_matrix(rpy: Any) -> np.ndarray:
    """Rotation matrix of URDF roll-pitch-yaw angles (fixed axes x, then y, then z), rad."""
    angles = np.asarray(rpy, dtype=float)
    if not angles.any():
        return np.eye(3)
    from scipy.spatial.transform import Rotation  # imported only when needed (import cost)

    return Rotation.from_euler("xyz", angles).as_matrix()


def matrix_rpy(rot: np.ndarray) -> np.ndarray:
    """URDF roll-pitch-yaw angles (rad) of a rotation matrix; exact zeros for the identity.

    R = Rz(yaw)·Ry(pitch)·Rx(roll). The yaw is the one that zeroes the second entry of the first
    column of Rz(yaw)ᵀ·R, and roll and pitch are read from that matrix, Ry(pitch)·Rx(roll), so
    the angles give back R to rounding for every rotation, including pitch = ±90° (gimbal lock,
    where only roll ∓ yaw is defined and the yaw comes from rounding noise: any yaw is exact
    there, as roll absorbs it) and poses within 1e-7 of it. scipy's ``as_euler`` treats the
    latter as gimbal lock too, warns, and drops the third angle, which misplaces the frame by up
    to the distance to the lock (2e-8 rad at 1e-8 from it; URDF origins such as
    ``rpy="0 1.570796327 0"`` are there).
    """
    r = np.asarray(rot, dtype=float)
    if np.allclose(r, np.eye(3), rtol=0.0, atol=1e-15):
        return np.zeros(3)
    yaw = math.atan2(r[1, 0], r[0, 0])                                # cos(pitch) >= 0
    c, s = math.cos(yaw), math.sin(yaw)
    m = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]]) @ r   # Ry(pitch)·Rx(roll)
    pitch = math.atan2(-m[2, 0], m[0, 0])
    roll = math.atan2(-m[1, 2], m[1, 1])
    return np.array([roll, pitch, yaw])


def _joint_rpy(joint: Joint) -> Vec3:
    # Chains of single planar links have no joint rotation; multi-link arms and spatial links
    # may give their joints an ``rpy`` (rad), which every exporter honours.
    rpy = getattr(joint, "rpy", (0.0, 0.0, 0.0))
    return (float(rpy[0]), float(rpy[1]), float(rpy[2]))


def _kind(joint: Joint) -> str:
    """``"revolute"`` or ``"prismatic"`` (axial-stretch springs of spatial links)."""
    return str(getattr(joint, "kind", "revolute"))


def _joint_armature(joint: Joint) -> float:
    # Rotor inertia reflected to the joint (kg·m²), when the chain gives one.
    return float(getattr(joint, "armature", 0.0) or 0.0)


@dataclass(frozen=True)
class Tree:
    """A chain as a rooted tree, ready to be written by an exporter (SI units).

    Attributes
    ----------
    chain : Chain
        The bodies and joints (joint ``origin`` m; ``stiffness`` N·m/rad; ``damping``
        N·m·s/rad; ``reference`` rad).
    root : str
        The body fixed to the world (``base`` for a generated chain).
    rotations : dict
        Rotation matrix of every joint's origin (identity unless the joint has an ``rpy``).
    armature : dict
        Rotor inertia of every movable joint, kg·m² (0 when none is given).
    """

    chain: Chain
    root: str
    rotations: dict[str, np.ndarray]
    armature: dict[str, float]

    @property
    def bodies(self) -> dict[str, Body]:
        """Bodies by name."""
        return {b.name: b for b in self.chain.bodies}

    def children(self, body: str) -> list[Joint]:
        """The joints whose parent is ``body``, in chain order."""
        return self._children.get(body, [])

    @functools.cached_property
    def _children(self) -> dict[str, list[Joint]]:
        out: dict[str, list[Joint]] = {}
        for j in self.chain.joints:
            out.setdefault(j.parent, []).append(j)
        return out

    @property
    def movable(self) -> tuple[Joint, ...]:
        """The joints that move (elastic and actuated), in tree order."""
        return tuple(j for j in self.chain.joints if j.role != "fixed")

    def world_placements(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """World (rotation, position in m) of every body frame in the reference pose q = 0."""
        out = {self.root: (np.eye(3), np.zeros(3))}
        for j in self.chain.joints:
            rot, pos = out[j.parent]
            out[j.child] = (rot @ self.rotations[j.name], pos + rot @ np.asarray(j.origin))
        return out

    def mass_matrix(self) -> np.ndarray:
        """Joint-space mass matrix at q = 0, kg·m² (armature on the diagonal); no Pinocchio.

        For revolute joints i above j (world axes a, points p): M_ij = a_i · [I_S a_j +
        (c_S − p_i) × m_S a_j × (c_S − p_j)], where m_S, c_S and I_S (about c_S, world axes) are
        the composite mass, centre of mass and inertia of everything j carries. O(N²).
        """
        movable = self.movable
        index = {j.name: k for k, j in enumerate(movable)}
        place = self.world_placements()
        # composite (mass, first moment, inertia about the world origin) of each body's subtree
        mass = {b.name: b.mass for b in self.chain.bodies}
        moment: dict[str, np.ndarray] = {}
        inertia: dict[str, np.ndarray] = {}
        for b in self.chain.bodies:
            rot, pos = place[b.name]
            c = pos + rot @ np.asarray(b.com, dtype=float)
            moment[b.name] = b.mass * c
            inertia[b.name] = (rot @ inertia_matrix(b.inertia) @ rot.T
                               + b.mass * (c @ c * np.eye(3) - np.outer(c, c)))
        for j in reversed(self.chain.joints):
            mass[j.parent] += mass[j.child]
            moment[j.parent] = moment[j.parent] + moment[j.child]
            inertia[j.parent] = inertia[j.parent] + inertia[j.child]
        above: dict[str, list[int]] = {self.root: []}
        for j in self.chain.joints:
            above[j.child] = above[j.parent] + ([index[j.name]] if j.role != "fixed" else [])
        n = len(movable)
        axes = np.array([place[j.child][0] @ np.asarray(j.axis, dtype=float) for j in movable])
        points = np.array([place[j.child][1] for j in movable]).reshape(n, 3)
        slide = np.array([_kind(j) == "prismatic" for j in movable], dtype=bool)
        out = np.zeros((n, n))
        for j in movable:
            k = index[j.name]
            m_s, first, i_origin = mass[j.child], moment[j.child], inertia[j.child]
            a, p = axes[k], points[k]
            if _kind(j) == "prismatic":   # unit slide along a: momentum m a, H_O = first × a
                lin = m_s * a
                h0 = np.cross(first, a)
            else:
                # angular momentum about the world origin of a unit rotation about (a, p) ...
                lin = np.cross(a, first - m_s * p)               # linear momentum
                h0 = i_origin @ a - np.cross(first, np.cross(a, p))
            # ... (I_O a − Σ m x × (a × p)), then moved to each ancestor point p_i: h0 − p_i × L;
            # an ancestor slide i sees a_i · L
            rows = np.array(above[j.child], dtype=int)
            h = h0[None, :] - np.cross(points[rows], lin[None, :])
            h[slide[rows]] = lin
            out[rows, k] = np.einsum("ij,ij->i", axes[rows], h)
            out[k, rows] = out[rows, k]
        out[np.diag_indices(n)] += [self.armature[j.name] for j in movable]
        return out

    def stiffness(self) -> np.ndarray:
        """Joint spring stiffness k_i of every movable joint (0 on actuated ones), N·m/rad."""
        return np.array([j.stiffness for j in self.movable])

    def critical_time_step(self, damped: bool = False, kp: np.ndarray | None = None,
                           kd: np.ndarray | None = None,
                           joint_damping: bool = True) -> tuple[float, float]:
        """(explicit stability limit s, highest natural frequency rad/s) about q = 0.

        Undamped: 2/ω_max. ``damped``: min over the modes of 2(√(1 + ζₙ²) − ζₙ)/ωₙ with
        ζₙ = φₙᵀ D φₙ / (2ωₙ) (mass-normalized modes), the limit of an integrator explicit in the
        damping too (stiffness-proportional damping overdamps the fast modes, which lowers it).
        ``kp``, ``kd``: stiffness (N·m/rad) and damping (N·m·s/rad) that actuators add to each
        movable joint's; ``joint_damping`` False: D is ``kd`` alone (an integrator implicit in
        the joints' own damping, explicit in the actuators'). ``inf`` when nothing is springy.
        """
        omega = self.max_frequency(kp)
        if omega == 0.0:
            return math.inf, 0.0
        own = np.array([j.damping for j in self.movable])
        d = (own if joint_damping else 0.0 * own) + (0.0 if kd is None else kd)
        if not damped or not np.any(d):
            return 2.0 / omega, omega
        k = self.stiffness() + (0.0 if kp is None else kp)
        w2, phi = scipy.linalg.eigh(np.diag(k), self.mass_matrix())
        w = np.sqrt(np.clip(w2, 0.0, None))
        zeta = np.einsum("ij,i,ij->j", phi, d, phi) / (2.0 * np.where(w > 0, w, 1.0))
        live = w > 1e-9 * w.max()
        limits = 2.0 * (np.sqrt(1.0 + zeta[live] ** 2) - zeta[live]) / w[live]
        return float(limits.min()), omega

    def max_frequency(self, kp: np.ndarray | None = None) -> float:
        """Highest natural angular frequency of the chain about q = 0 (springs, and ``kp``:
        the stiffness actuators add to each movable joint, N·m/rad), rad/s.

        Raises
        ------
        ExportError
            The mass matrix is singular (a joint moves no mass).
        """
        mass, k = self.mass_matrix(), self.stiffness() + (0.0 if kp is None else kp)
        if not np.any(k > 0):
            return 0.0
        try:
            chol = scipy.linalg.cholesky(mass, lower=True)
        except np.linalg.LinAlgError:
            raise ExportError("cannot choose a time step: the joint-space mass matrix at q = 0 is "
                              "singular (a joint moves no mass or inertia); pass timestep="
                              ) from None
        # largest eigenvalue of L⁻¹ K L⁻ᵀ (K diagonal): dense up to 60 joints, Lanczos above
        if k.size <= 60:
            inv = scipy.linalg.solve_triangular(chol, np.eye(k.size), lower=True)
            w2 = scipy.linalg.eigh((inv * k) @ inv.T, eigvals_only=True)
        else:
            from scipy.sparse import linalg as sparse_linalg

            def apply(x: np.ndarray) -> np.ndarray:
                y = scipy.linalg.solve_triangular(chol, x, lower=True, trans="T")
                return scipy.linalg.solve_triangular(chol, k * y, lower=True)

            op = sparse_linalg.LinearOperator((k.size, k.size), matvec=apply,
                                                    dtype=float)
            w2 = sparse_linalg.eigsh(op, k=1, which="LA", tol=1e-10,
                                           return_eigenvectors=False)
        return float(math.sqrt(max(float(w2.max()), 0.0)))


def inertia_matrix(i6: Any) -> np.ndarray:
    ixx, iyy, izz, ixy, ixz, iyz = (float(v) for v in i6)
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def chain_tree(chain: Chain, rotations: dict[str, np.ndarray] | None = None) -> Tree:
    """The :class:`Tree` of a chain; ``rotations`` are joint-origin rotations already known
    (read from a URDF), the others come from each joint's roll-pitch-yaw."""
    rotations = dict(rotations or {})
    for j in chain.joints:
        if j.name not in rotations:
            rotations[j.name] = rpy_matrix(_joint_rpy(j))
    children = {j.child for j in chain.joints}
    roots = [b.name for b in chain.bodies if b.name not in children]
    if len(roots) != 1:
        raise ExportError(f"the chain must have exactly one root body fixed to the world; it has "
                          f"{roots}")
    armature = {j.name: _joint_armature(j) for j in chain.joints if j.role != "fixed"}
    return Tree(chain=chain, root=roots[0], rotations=rotations, armature=armature)


@dataclass(frozen=True)
class LumpedBody:
    """A body with every body welded to it by fixed joints merged in (SDFormat's lumping).

    ``mass`` kg, ``com`` m and ``inertia`` (3×3 about the centre of mass, kg·m²) in the frame
    of the body ``name``; ``members`` maps each merged body to its (rotation, position) there.
    """

    name: str
    mass: float
    com: np.ndarray
    inertia: np.ndarray
    members: dict[str, tuple[np.ndarray, np.ndarray]]


def lump_fixed(tree: Tree) -> tuple[dict[str, LumpedBody], dict[str, str]]:
    """Merge every fixed joint's child into its parent, as SDFormat's URDF parser does.

    Returns
    -------
    (bodies, owner)
        The lumped bodies (the root and every child of a movable joint) by name, and for every
        original body the lumped body it ended up in.
    """
    owner: dict[str, str] = {tree.root: tree.root}
    where: dict[str, tuple[np.ndarray, np.ndarray]] = {tree.root: (np.eye(3), np.zeros(3))}
    for j in tree.chain.joints:
        if j.role == "fixed":
            owner[j.child] = owner[j.parent]
            rot, pos = where[j.parent]
            where[j.child] = (rot @ tree.rotations[j.name], pos + rot @ np.asarray(j.origin))
        else:
            owner[j.child] = j.child
            where[j.child] = (np.eye(3), np.zeros(3))
    bodies = tree.bodies
    out: dict[str, LumpedBody] = {}
    groups: dict[str, dict[str, tuple[np.ndarray, np.ndarray]]] = {}
    for b, o in owner.items():
        groups.setdefault(o, {})[b] = where[b]
    for lumped, members in groups.items():
        mass = math.fsum(bodies[b].mass for b in members)
        if mass > 0.0:
            com = sum(bodies[b].mass * (p + r @ np.asarray(bodies[b].com))
                      for b, (r, p) in members.items()) / mass
        else:
            com = np.asarray(bodies[lumped].com, dtype=float)
        inertia = np.zeros((3, 3))
        for b, (r, p) in members.items():
            d = p + r @ np.asarray(bodies[b].com) - com
            inertia += (r @ inertia_matrix(bodies[b].inertia) @ r.T
                        + bodies[b].mass * (d @ d * np.eye(3) - np.outer(d, d)))
        out[lumped] = LumpedBody(lumped, mass, np.asarray(com, dtype=float), inertia, members)
    return out, owner


def pose_text(rot: np.ndarray, pos: Any) -> str:
    """A pose as SDFormat and Gazebo's URDF extensions write it: "x y z roll pitch yaw" (m, rad)."""
    values = [float(v) for v in (*np.asarray(pos, dtype=float), *matrix_rpy(rot))]
    for value in values:
        if not math.isfinite(value):
            raise ExportError(f"refusing to write a non-finite number ({value}) into SDFormat")
    return " ".join(repr(v + 0.0) for v in values)


def tip_frame_pose(tree: Tree) -> tuple[str, str] | None:
    """(link the tip is merged into, pose "x y z roll pitch yaw" there), or None if not merged."""
    lumped, owner = lump_fixed(tree)
    tip = tree.chain.tip_frame
    if owner[tip] == tip:
        return None
    rot, pos = lumped[owner[tip]].members[tip]
    return owner[tip], pose_text(rot, pos)
