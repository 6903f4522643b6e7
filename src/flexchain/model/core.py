"""ChainModel: a Pinocchio model of a flexchain URDF plus the springs and dampers Pinocchio lacks.

Pinocchio's ``Model`` has no joint stiffness and its ``aba`` ignores ``model.damping``, so the
spring and damper torques ``K (q − q_ref) + D v`` are added here, in one place
(:meth:`ChainModel.passive_torque`), and every dynamics call goes through it. This is the core
that the algorithms of :mod:`flexchain.analysis` take; :class:`flexchain.FlexModel` adds them
as methods.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from flexchain.chain.memory import check_fits
from flexchain.deprecation import positional_keywords
from flexchain.description.link import FlexibleLink
from flexchain.errors import SpecError, URDFError
from flexchain.io.urdf_read import UrdfInfo
from flexchain.model import dynamics, kinematics, loads
from flexchain.model.kinematics import ancestor_mask
from flexchain.model.mimic import MimicAlgorithms, build_models, check_mode
from flexchain.units import STANDARD_GRAVITY
from flexchain.validation import boolean, finite_array, gravity_vector, numbers_array, vector

if TYPE_CHECKING:  # pragma: no cover
    from flexchain.description.arm import Arm
    from flexchain.model.deformation import LinkDeformation
    from flexchain.model.dynamics import EquationsOfMotion

__all__ = ["ChainModel"]

_KEEP: Any = object()   # "leave gravity as it is" for FlexModel.gravity_scope
_ZERO3 = np.zeros(3)

class ChainModel:
    """A flexible chain: Pinocchio model and data, spring stiffness, damping and metadata.

    The core of :class:`flexchain.FlexModel` (build one with :func:`flexchain.load` or
    :func:`flexchain.build`): kinematics, dynamics and energy. All quantities are SI: positions m,
    angles rad, forces N, moments N·m, stiffness N·m/rad, damping N·m·s/rad. The world (base)
    frame has x along the undeformed beam and z up; gravity is :attr:`gravity`, m/s², by default
    (0, 0, −9.80665): pass ``gravity=`` for a base on a wall or a ceiling, or another g.

    Attributes
    ----------
    model, data : pinocchio.Model, pinocchio.Data
        The rigid-body model (it knows nothing of the springs) and its workspace.
    info : UrdfInfo
        What was read from the URDF besides Pinocchio's model.
    """

    def __init__(self, info: UrdfInfo, *, tip_frame: str | None = None,
                 max_memory: int | None = None, mimic: str = "follow",
                 gravity: Any = None) -> None:
        g = (0.0, 0.0, -STANDARD_GRAVITY) if gravity is None else gravity_vector(gravity)
        self.info = info
        self.memory_estimate = check_fits(len(info.movable_joints), max_memory)
        model, mimics = build_models(info.text, check_mode(mimic), info.stiffness)
        #: Pinocchio's algorithms, or their mimic-aware stand-ins (:mod:`flexchain.model.mimic`).
        self.algorithms: Any = pin if mimics is None else mimics
        self.mimic: MimicAlgorithms | None = mimics
        if model.nq != model.nv:  # pragma: no cover - urdf_read refuses such joints first
            raise URDFError("flexchain models need nq == nv (no continuous or floating joints)")
        self.model: pin.Model = model
        self._shape = (model.nv,)
        self.data: pin.Data = model.createData()

        nv = model.nv
        stiffness, damping, q_ref = np.zeros(nv), np.zeros(nv), np.zeros(nv)
        elastic = np.zeros(nv, dtype=bool)
        for jid in range(1, model.njoints):
            name = model.names[jid]
            idx = model.idx_vs[jid]
            if model.nvs[jid] == 0:      # a mimicking joint: its damper acts through G
                continue
            damping[idx] = info.damping.get(name, 0.0)
            if name in info.stiffness:
                stiffness[idx] = info.stiffness[name]
                q_ref[idx] = info.reference[name]
                elastic[idx] = True
        armature = np.zeros(nv)
        if mimics is None:
            for name, value in info.armature.items():
                if model.existJointName(name):
                    armature[model.idx_vs[model.getJointId(name)]] = value
        else:
            # D = Gᵀ D_full G and A = Gᵀ A_full G, diagonal (one mimicked joint per row of G):
            # D_i = Σ_j G_ji² D_j over the full model's joints, the same for the rotor inertia
            # (a mimicking joint's rotor turns m times as fast: it adds m²·A_b to its leader's)
            full = mimics.full
            d_full, a_full = np.zeros(full.nv), np.zeros(full.nv)
            for jid in range(1, full.njoints):
                d_full[full.idx_vs[jid]] = info.damping.get(full.names[jid], 0.0)
                a_full[full.idx_vs[jid]] = info.armature.get(full.names[jid], 0.0)
            damping = np.einsum("ji,j,ji->i", mimics.G, d_full, mimics.G)
            armature = np.einsum("ji,j,ji->i", mimics.G, a_full, mimics.G)
        model.armature = armature
        self._armature = _frozen(armature.copy())
        self._stiffness = _frozen(stiffness)
        self._damping = _frozen(damping)
        self._q_ref = _frozen(q_ref)
        self._elastic = _frozen(elastic)
        self.has_reference = bool(np.any(q_ref != 0.0))
        self.has_damping = bool(np.any(damping != 0.0))

        if tip_frame is not None and not isinstance(tip_frame, str):
            raise SpecError("tip_frame", tip_frame, "None or the name of a frame (a str)")
        tip = tip_frame or info.tip_frame
        if tip is None:
            if len(info.leaf_links) != 1:
                raise URDFError(f"cannot tell the tip frame: the URDF has no flexchain metadata "
                                f"and leaf links {list(info.leaf_links)}; pass tip_frame=")
            tip = info.leaf_links[0]
        if not model.existFrame(tip):
            raise URDFError(f"tip_frame = {tip!r} is not a frame of the model")
        self.tip_frame: str = tip
        self.tip_frame_id: int = kinematics.frame_id(model, tip)   # a link before a joint
        self.tip_joint: int = model.frames[self.tip_frame_id].parentJoint
        self.tip_placement: pin.SE3 = model.frames[self.tip_frame_id].placement
        self._tip_skew = pin.skew(self.tip_placement.translation)
        root = _root_link(model)
        self._body_frames = tuple(
            f.name for f in model.frames if f.type == pin.FrameType.BODY and f.name != root
        )
        self._fext = pin.StdVec_Force()
        self._fext.extend([pin.Force.Zero() for _ in range(model.njoints)])
        self.ancestor_mask = ancestor_mask(model)
        model.gravity.linear = np.array(g, dtype=float)
        self._gravity = model.gravity.linear.copy()
        self._gravity_on = True    # what model.gravity holds: switched by gravity_scope only
        # the entry of a result that every input reaches, on a serial chain (see
        # dynamics._refuse_non_finite); None for a branched tree
        serial = all(model.parents[j] == j - 1 for j in range(1, model.njoints))
        self.rnea_probe: int | None = 0 if serial and nv else None
        self.aba_probe: int | None = nv - 1 if serial and nv else None

    # -- description ----------------------------------------------------------------------------
    @property
    def nq(self) -> int:
        """Configuration size (one angle per joint), rad."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Velocity size."""
        return int(self.model.nv)

    @property
    def stiffness(self) -> np.ndarray:
        """Joint spring stiffness K (diagonal), N·m/rad; 0 on actuated joints. Read-only."""
        return self._stiffness

    @property
    def damping(self) -> np.ndarray:
        """Joint viscous damping D (diagonal), N·m·s/rad. Read-only."""
        return self._damping

    @property
    def q_ref(self) -> np.ndarray:
        """Spring reference configuration (the unloaded shape), rad. Read-only."""
        return self._q_ref

    @property
    def elastic(self) -> np.ndarray:
        """Boolean mask of the joints that carry a spring (passive); the others are actuated."""
        return self._elastic

    @property
    def actuated(self) -> np.ndarray:
        """Boolean mask of the actuated (driven) coordinates: those without a spring."""
        return ~self._elastic

    @property
    def selection(self) -> np.ndarray:
        """Selection matrix S (n_actuated × nv): τ_joints = Sᵀ u for actuator torques u (N·m)."""
        return np.eye(self.nv)[~self._elastic]

    @property
    def armature(self) -> np.ndarray:
        """Reflected rotor inertia n²·J on each coordinate, kg·m² (zero on elastic joints); a
        mimicking joint's (multiplier m) adds m²·n²·J to the coordinate it follows."""
        return self._armature

    @property
    def actuated_joint_names(self) -> tuple[str, ...]:
        """Names of the actuated joints, in the order of q."""
        return tuple(n for n, a in zip(self.joint_names, self.actuated, strict=True) if a)

    @property
    def arm(self) -> Arm | None:
        """The arm spec recorded in the URDF (None for a single link or a hand-written URDF)."""
        return self.info.arm

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the movable joints that have a coordinate, in the order of q (a mimicking
        joint has none: see :attr:`mimic_joints`)."""
        model = self.model
        return tuple(model.names[j] for j in range(1, model.njoints) if model.nvs[j])

    @property
    def mimic_joints(self) -> dict[str, tuple[str, float, float]]:
        """Each mimicking joint followed by the model: (mimicked joint, multiplier, offset),
        q = multiplier·q_mimicked + offset (rad or m). Empty with ``mimic="independent"``."""
        model = self.model
        out = {}
        for b, a in zip(model.mimicking_joints, model.mimicked_joints, strict=True):
            joint = model.joints[b].extract()
            out[model.names[b]] = (model.names[a], float(joint.scaling), float(joint.offset))
        return out

    @property
    def frame_names(self) -> tuple[str, ...]:
        """Names of the body frames (clamp, segments, tip) that :meth:`forward_kinematics` gives."""
        return self._body_frames

    @property
    def links(self) -> tuple[FlexibleLink, ...]:
        """The flexible-link specs recorded in the URDF (empty for a hand-written URDF)."""
        return self.info.links

    @property
    def link(self) -> FlexibleLink:
        """The single flexible-link spec of this model."""
        if len(self.info.links) != 1:
            raise URDFError(f"the model records {len(self.info.links)} flexible links, not one")
        return self.info.links[0]

    @property
    def total_mass(self) -> float:
        """Mass of every body, the clamped root piece included, kg."""
        return float(sum(self.info.masses.values()))

    @property
    def gravity(self) -> np.ndarray:
        """Gravity acceleration used when ``gravity=True``, m/s², in the base (world) frame: a
        copy of the ``gravity=`` the model was built with (default (0, 0, −9.80665))."""
        return self._gravity.copy()

    @property
    def gravity_on(self) -> bool:
        """Whether ``model`` holds gravity now (True outside :meth:`gravity_scope`)."""
        return self._gravity_on

    def neutral(self) -> np.ndarray:
        """The spring reference configuration (straight beam for a generated URDF), rad."""
        return self._q_ref.copy()

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(nv={self.nv}, elastic={int(self._elastic.sum())}, "
                f"tip_frame={self.tip_frame!r}, mass={self.total_mass:.6g} kg)")

    # -- helpers shared by the algorithm modules -------------------------------------------------
    def check_q(self, q: Any, name: str = "q") -> np.ndarray:
        """``q`` as a float vector of shape (nv,), finite, or :class:`InputShapeError`."""
        return finite_array(name, q, self._shape, "rad")

    def check_v(self, v: Any, name: str = "v", unit: str = "rad/s") -> np.ndarray:
        """``v`` (or ``a``, ``tau``) as a finite float vector of shape (nv,)."""
        return finite_array(name, v, self._shape, unit)

    def as_vector(self, x: Any, name: str, unit: str) -> np.ndarray:
        """``x`` as a float vector of shape (nv,), without the finiteness test.

        For the dynamics, which test their result instead (cheaper, see
        :func:`flexchain.model.dynamics._refuse_non_finite`).
        """
        if type(x) is np.ndarray and x.dtype == np.float64 and x.shape == self._shape:
            return x                          # the common case, without a conversion
        return numbers_array(name, x, self._shape, unit)

    def gravity_scope(self, on: Any = _KEEP) -> _ModelState:
        """Context manager: gravity switched to ``on`` (a bool; left as is when omitted).

        The one way to switch gravity in ``self.model`` (Pinocchio reads it from there). On exit,
        everything an algorithm may change on ``self.model`` (gravity, armature) is put back as
        it was, exceptions included. Nothing is switched when the model is already in the
        state asked for (:attr:`gravity_on`).
        """
        return _ModelState(self, None if on is _KEEP else boolean("gravity", on))

    def check_wrench(self, wrench: Any) -> np.ndarray:
        """``wrench`` as a finite 6-vector (fx, fy, fz, mx, my, mz; N, N·m)."""
        return vector("tip_wrench", wrench, 6, "N, N·m: fx fy fz mx my mz")

    def tip_forces(self, q: np.ndarray, wrench: np.ndarray, follower: bool,
                  kinematics_done: bool = False) -> pin.StdVec_Force:
        """External forces for Pinocchio: the tip wrench in the local frame of the tip's joint.

        A dead load (``follower=False``) is fixed in the world: (force, moment) in world axes,
        acting at the tip point. A follower load is fixed in the tip frame: its components are in
        the tip frame's axes (which are the world's in the straight configuration).
        """
        fext = self._fext
        if follower is not True and follower is not False:
            follower = boolean("follower", follower)
        if follower:
            fext[self.tip_joint] = self.tip_placement.act(pin.Force(wrench[:3], wrench[3:]))
        else:
            if not kinematics_done:
                pin.forwardKinematics(self.model, self.data, q)
            rot_t = self.data.oMi[self.tip_joint].rotation.T
            force = rot_t @ wrench[:3]                     # world force in joint axes
            # moment about the joint origin: Rᵀ m + t × (Rᵀ f), t = tip point in the joint frame
            fext[self.tip_joint] = pin.Force(force, rot_t @ wrench[3:] + self._tip_skew @ force)
        return fext

    # -- springs and dampers -------------------------------------------------------------------
    def passive_torque(self, q: Any, v: Any | None = None) -> np.ndarray:
        """Spring and damper torques K (q − q_ref) + D v, N·m (what Pinocchio does not know).

        Parameters
        ----------
        q : array_like, shape (nq,)
            Joint angles, rad.
        v : array_like, shape (nv,), optional
            Joint velocities, rad/s (omitted: springs only).
        """
        q = self.check_q(q)
        return dynamics.passive_torque(self, q, np.zeros(self.nv) if v is None else self.check_v(v))

    def elastic_energy(self, q: Any) -> float:
        """Energy stored in the springs ½ (q − q_ref)ᵀ K (q − q_ref), J."""
        dq = self.check_q(q) - self._q_ref
        return 0.5 * float(dq @ (self._stiffness * dq))

    # -- kinematics ------------------------------------------------------------------------------
    def forward_kinematics(self, q: Any) -> dict[str, pin.SE3]:
        """World placement of every body frame (clamp, segments, tip), m.

        The placements are ``pinocchio.SE3``, the type :meth:`tip_pose` returns (``.rotation``,
        ``.translation`` in m, ``.homogeneous`` for the 4×4 matrix). Earlier versions
        returned the 4×4 matrices: ``{k: p.homogeneous for k, p in frames.items()}`` gives them.

        Parameters
        ----------
        q : array_like, shape (nq,)
            Joint angles, rad.

        Returns
        -------
        dict
            ``{frame name: pinocchio.SE3}``, in :attr:`frame_names` order.
        """
        return kinematics.forward_kinematics(self, q)

    def tip_pose(self, q: Any) -> pin.SE3:
        """World placement of the tip frame, ``pinocchio.SE3`` (rotation, translation in m).

        The same type as the values of :meth:`forward_kinematics`; a new object each call.
        """
        return kinematics.tip_pose(self, q)

    def tip_position(self, q: Any) -> np.ndarray:
        """World position of the tip, m."""
        return self.tip_pose(q).translation.copy()

    def centerline(self, q: Any) -> np.ndarray:
        """The deformed centreline: clamp origin, every joint, then the tip; shape (n, 3), m."""
        return kinematics.centerline(self, q)

    def link_deformation(self, q: Any, link: Any = 0) -> LinkDeformation:
        """The seed paper's Eᵢ of one flexible link at ``q``: exact 4×4, deflections (m),
        rotations (rad) and the small-angle eq. 4
        (see :func:`flexchain.model.deformation.link_deformation`).

        ``link`` is the link's index among :attr:`links`, its name_prefix, or the spec.
        """
        from flexchain.model.deformation import link_deformation

        return link_deformation(self, q, link)

    # -- dynamics -------------------------------------------------------------------------------
    @positional_keywords("tip_wrench", "gravity", "follower")
    def inverse_dynamics(self, q: Any, v: Any, a: Any, *, tip_force: Any = None,
                         tip_moment: Any = None, gravity: bool = True, follower: bool = False,
                         tip_wrench: Any = None) -> np.ndarray:
        """Joint torques for a motion: RNEA plus spring and damper torques, N·m.

        τ = M(q) a + C(q, v) v + g(q) + K (q − q_ref) + D v − Jᵀ(q) w, w the tip load. On a
        passive joint this is the torque that would have to be applied to produce ``a`` (zero
        when the motion is free).

        Parameters
        ----------
        q, v, a : array_like, shape (nv,)
            Angles (rad), velocities (rad/s) and accelerations (rad/s²).
        tip_force : array_like, shape (3,), optional
            Force at the tip point, N: world axes (a dead load) unless ``follower``.
        tip_moment : array_like, shape (3,), optional
            Moment at the tip, N·m, in the same axes.
        gravity : bool
            Include the model's :attr:`gravity`, m/s².
        follower : bool
            The tip load is fixed in the tip frame and turns with it.
        tip_wrench : array_like, shape (6,), optional
            Deprecated: ``tip_force=w[:3], tip_moment=w[3:]``.
        """
        w = loads.wrench(tip_force, tip_moment, tip_wrench)
        return dynamics.inverse_dynamics(self, q, v, a, w, gravity, follower)

    @positional_keywords("tip_wrench", "gravity", "follower")
    def forward_dynamics(self, q: Any, v: Any, tau: Any | None = None, *,
                         tip_force: Any = None, tip_moment: Any = None, gravity: bool = True,
                         follower: bool = False, tip_wrench: Any = None) -> np.ndarray:
        """Joint accelerations (rad/s²) from ABA with the springs and dampers included.

        Solves M(q) a = τ − C(q, v) v − g(q) − K (q − q_ref) − D v + Jᵀ(q) w.

        Parameters
        ----------
        q, v : array_like, shape (nv,)
            Angles (rad) and velocities (rad/s).
        tau : array_like, shape (nv,), optional
            Applied joint torques, N·m (default zero).
        tip_force, tip_moment, gravity, follower, tip_wrench
            As for :meth:`inverse_dynamics`.

        Raises
        ------
        SingularInertiaError
            A coordinate carries no inertia (every link it moves is massless, no rotor
            inertia), named in the message. With mimic joints any singular M is refused; without,
            Pinocchio's ABA is called as it is, and a singular M whose diagonal is positive
            (coordinates that move together, with no inertia of their own) is not detected
            here (:meth:`simulate`, the modes and :meth:`linearize` refuse it).
        """
        w = loads.wrench(tip_force, tip_moment, tip_wrench)
        return dynamics.forward_dynamics(self, q, v, tau, w, gravity, follower)

    @positional_keywords("gravity")
    def equations_of_motion(self, q: Any, v: Any, *, gravity: bool = True) -> EquationsOfMotion:
        """M (CRBA), C (Coriolis), g, K, D, S and the tip Jacobian at ``q`` (rad), ``v`` (rad/s).

        The Lagrange-Euler form M q̈ + C q̇ + g + K (q − q_ref) + D q̇ = Sᵀ τ + Jᵀ w (SI units);
        see :class:`flexchain.model.dynamics.EquationsOfMotion`.
        """
        return dynamics.equations_of_motion(self, q, v, gravity)

    @positional_keywords("gravity")
    def energy(self, q: Any, v: Any, *, gravity: bool = True) -> tuple[float, float, float]:
        """(kinetic, gravitational, elastic) energy at ``q`` (rad), ``v`` (rad/s), J.

        The gravitational energy is zero with the whole chain at z = 0.
        """
        q, v = self.check_q(q), self.check_v(v)
        kinetic = float(self.algorithms.computeKineticEnergy(self.model, self.data, q, v))
        potential = 0.0
        if boolean("gravity", gravity):
            with self.gravity_scope(True):
                potential = float(self.algorithms.computePotentialEnergy(self.model, self.data, q))
        return kinetic, potential, self.elastic_energy(q)

class _ModelState:
    """Snapshot of what algorithms change on a Pinocchio model; restored on exit (internal).

    ``model.gravity`` always holds what ``_gravity_on`` says outside a scope that switches it,
    so a scope that switches nothing (``on`` None or the present state) copies only the
    armature."""

    __slots__ = ("_fm", "_on", "_gravity", "_gravity_on", "_armature")

    def __init__(self, fm: ChainModel, on: bool | None) -> None:
        self._fm, self._on = fm, on

    def __enter__(self) -> ChainModel:
        fm = self._fm
        self._armature = fm.model.armature.copy()
        self._gravity_on = fm._gravity_on
        if self._on is None or self._on is fm._gravity_on:
            self._gravity = None
        else:
            self._gravity = fm.model.gravity.copy()
            fm.model.gravity.linear = fm._gravity if self._on else _ZERO3
            fm._gravity_on = self._on
        return fm

    def __exit__(self, *exc: object) -> None:
        fm = self._fm
        fm.model.armature = self._armature
        if self._gravity is not None:
            fm.model.gravity = self._gravity
            fm._gravity_on = self._gravity_on


def _root_link(model: pin.Model) -> str:
    """Name of the URDF root link in a Pinocchio model (the first body frame)."""
    for f in model.frames:
        if f.type == pin.FrameType.BODY:
            return str(f.name)
    return ""  # pragma: no cover


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a
