"""The discretized chain: rigid bodies and joints, as plain immutable data (SI units).

This is the stage between the spec (:class:`~flexchain.description.link.FlexibleLink`) and the
URDF text. It is pure NumPy: no Pinocchio, no XML. The URDF template renders a :class:`Chain` one
element per body and joint, so later chain kinds (driven hubs, multi-link arms, 3-D bending and
torsion) only need to produce more bodies and joints.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
import scipy.linalg

from flexchain.description.arm import BASE_LINK
from flexchain.description.beam import Beam
from flexchain.description.link import AXES, FlexibleLink
from flexchain.description.nonuniform import mass_properties, section_at
from flexchain.errors import SpecError
from flexchain.validation import non_negative

__all__ = ["Visual", "Body", "Joint", "Chain", "discretize", "append_link", "node_joints",
           "SPATIAL_ORDER", "BASE_LINK"]

#: Name of the root link (the world-fixed base that carries the clamp), after the name prefix.

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Visual:
    """A primitive shape drawn (and used for collision) on a body.

    ``size`` is (sx, sy, sz) for a box, (radius, length) for a cylinder, (radius,) for a sphere,
    all in m; ``origin`` (m) and ``rpy`` (rad) place it in the body frame.
    """

    shape: Literal["box", "cylinder", "sphere"]
    size: tuple[float, ...]
    origin: Vec3 = (0.0, 0.0, 0.0)
    rpy: Vec3 = (0.0, 0.0, 0.0)
    material: str = "flexchain_beam"
    collision: bool = True


@dataclass(frozen=True)
class Body:
    """A rigid body: mass (kg), centre of mass in its frame (m), inertia about the COM (kg·m²).

    ``inertia`` is (Ixx, Iyy, Izz, Ixy, Ixz, Iyz). A body with ``mass == 0`` has no inertial.
    ``length`` is the beam length the body stands for, m (0 for non-beam bodies).
    """

    name: str
    mass: float = 0.0
    com: Vec3 = (0.0, 0.0, 0.0)
    inertia: tuple[float, float, float, float, float, float] = (0.0,) * 6
    visuals: tuple[Visual, ...] = ()
    length: float = 0.0

    def __post_init__(self) -> None:
        non_negative(f"mass of body {self.name!r}", self.mass)
        non_negative(f"length of body {self.name!r}", self.length)
        if not all(math.isfinite(c) for c in (*self.com, *self.inertia)):
            raise SpecError(f"inertial of body {self.name!r}", (self.com, self.inertia),
                            "finite numbers")


@dataclass(frozen=True)
class Joint:
    """A joint between two bodies; ``origin`` (m) places the child frame in the parent frame.

    ``role`` is ``"elastic"`` (a spring of ``stiffness`` N·m/rad about ``reference`` rad),
    ``"actuated"`` (driven, no spring) or ``"fixed"``. ``damping`` is viscous, N·m·s/rad.
    ``kind`` is ``"revolute"`` or ``"prismatic"`` (an axial-stretch spring, N/m and m); the
    limits ``lower``/``upper`` (rad or m), ``effort`` (N·m or N) and ``velocity`` (rad/s or m/s)
    are written to the URDF ``<limit>``. ``armature`` (kg·m²) is the reflected rotor inertia of
    a driven joint (recorded in the flexchain metadata, since URDF has no tag for it).
    """

    name: str
    parent: str
    child: str
    origin: Vec3
    role: Literal["elastic", "actuated", "fixed"]
    axis: Vec3 = (0.0, 1.0, 0.0)
    stiffness: float = 0.0
    damping: float = 0.0
    reference: float = 0.0
    kind: Literal["revolute", "prismatic"] = "revolute"
    lower: float = -math.pi
    upper: float = math.pi
    effort: float = 1e9
    velocity: float = 1e9
    armature: float = 0.0

    def __post_init__(self) -> None:
        non_negative(f"stiffness of joint {self.name!r}", self.stiffness)
        non_negative(f"armature of joint {self.name!r}", self.armature)
        non_negative(f"damping of joint {self.name!r}", self.damping)
        if not all(math.isfinite(c) for c in (*self.origin, *self.axis, self.reference)):
            raise SpecError(f"origin/axis/reference of joint {self.name!r}",
                            (self.origin, self.axis, self.reference), "finite numbers")

    @property
    def urdf_type(self) -> str:
        """The URDF joint type."""
        return "fixed" if self.role == "fixed" else self.kind


@dataclass(frozen=True)
class Chain:
    """A kinematic tree of bodies and joints, ready to be written as URDF.

    ``links`` holds the spec of every flexible link it came from and ``arm`` the
    :class:`~flexchain.description.arm.Arm` (or None), for the metadata element.
    """

    name: str
    bodies: tuple[Body, ...]
    joints: tuple[Joint, ...]
    tip_frame: str
    links: tuple[FlexibleLink, ...] = field(default=())
    arm: Any = None

    @property
    def total_mass(self) -> float:
        """Sum of all body masses, kg."""
        return math.fsum(b.mass for b in self.bodies)

    @property
    def material_prefixes(self) -> tuple[str, ...]:
        """Prefixes of the ``{prefix}flexchain_*`` materials the chain's bodies use."""
        prefixes = [lk.name_prefix for lk in self.links]
        if self.arm is not None:
            prefixes.append(self.arm.name_prefix)
        return tuple(dict.fromkeys(prefixes)) or ("",)

    @property
    def elastic_joints(self) -> tuple[Joint, ...]:
        """The joints with springs, in tree order."""
        return tuple(j for j in self.joints if j.role == "elastic")

    def metadata(self) -> dict[str, Any]:
        """What the URDF's flexchain element records."""
        out = {"tip_frame": self.tip_frame, "links": [lk.metadata() for lk in self.links]}
        if self.arm is not None:
            out["arm"] = self.arm.metadata()
        return out


def discretize(link: FlexibleLink, name: str = "flexchain") -> Chain:
    """Turn a flexible link into a chain of rigid bodies and elastic joints.

    Parameters
    ----------
    link : FlexibleLink
        The spec.
    name : str
        Robot name written into the URDF.

    Returns
    -------
    Chain
        Bodies ``{prefix}base`` (world-fixed), optionally ``{prefix}hub_link`` (on the actuated
        joint ``{prefix}hub``), ``{prefix}clamp`` (the beam piece held rigidly by the clamp; zero
        length in the uniform layout), ``{prefix}seg1..N`` and ``{prefix}tip`` (the payload, at
        the free end); joints ``{prefix}j1..N`` about the bending axis with k = E·I/l, and
        fixed joints to the clamp and the tip. A spatial link has at each node the joints
        ``{prefix}j{k}_y``, ``_z``, ``_x`` (bending about y and z, torsion) joined by massless
        bodies ``{prefix}j{k}_a``, ``_b``; ``axial=True`` adds the prismatic ``{prefix}j{k}_s``.
        Materials are ``{prefix}flexchain_beam``, ``{prefix}flexchain_clamp`` and
        ``{prefix}flexchain_payload``: every name carries the prefix.
    """
    p = link.name_prefix
    base = f"{p}{BASE_LINK}"
    bodies: list[Body] = [Body(base, visuals=(_clamp_visual(link),))]
    joints: list[Joint] = []
    root = base
    if link.hub is not None:
        hub = link.hub
        # the drum is ``hub_link`` and its joint ``hub``: SDFormat (Gazebo) keeps links and
        # joints in one namespace and refuses a model whose link and joint share a name
        root = f"{p}hub_link"
        j = hub.inertia
        inertia = {"z": (j / 2, j / 2, j), "y": (j / 2, j, j / 2)}[hub.axis]
        bodies.append(Body(root, 0.0, (0.0, 0.0, 0.0), inertia + (0.0, 0.0, 0.0),
                           (_hub_visual(link),)))
        joints.append(Joint(f"{p}hub", base, root, (0.0, 0.0, 0.0), "actuated",
                            axis=AXES[hub.axis], damping=hub.damping))
    tip = append_link(link, bodies, joints, root)
    return Chain(name=name, bodies=tuple(bodies), joints=tuple(joints), tip_frame=tip,
                 links=(link,))


#: Order of the three revolute joints at the odd nodes of a spatial link: bending about y,
#: torsion about x, bending about z; the even nodes use the reverse order (see
#: :func:`node_joints` for the measurement behind this choice).
SPATIAL_ORDER: tuple[str, ...] = ("y", "x", "z")
_UNIT = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}
_KIND = {"x": "torsion", "y": "bend_y", "z": "bend_z"}


def node_joints(link: FlexibleLink, order: tuple[str, ...] | None = None) -> list[tuple[str, str]]:
    """The (suffix, stiffness kind) of the joints at one node, in chain order.

    A planar link has one bending joint (suffix ``""``); a spatial link three revolute joints
    with coincident origins, in :data:`SPATIAL_ORDER` (y, x, z) at odd nodes and reversed at
    even ones. Three Euler-angle joints put each spring's axis in the incoming or the outgoing
    segment's frame instead of the mid-frame of the node's rotation, an O(θ) error per node that
    a fixed order accumulates into O(1/N) over the link; reversing the order at every other node
    cancels it in pairs. Measured on the Kirchhoff helix (rod, tip moment, 2 rad turn; max
    centreline error / L at N = 25, 50, 100): fixed (y, z, x) 1.4e-2, 6.9e-3, 3.5e-3;
    alternating (y, z, x) 9.7e-4, 2.5e-4, 6.2e-5; alternating (x, y, z) 8.4e-4, 2.1e-4, 5.2e-5;
    alternating (y, x, z) 5.1e-4, 1.3e-4, 3.1e-5 (the best, hence the default).
    ``axial`` adds a prismatic joint last, so the stretch is along the outgoing segment.
    """
    if link.bending == "planar":
        out = [("", "bend")]
    else:
        out = [(f"_{a}", _KIND[a]) for a in (order or SPATIAL_ORDER)]
    if link.axial:
        out.append(("_s", "axial"))
    return out


def append_link(link: FlexibleLink, bodies: list[Body], joints: list[Joint], root: str,
                origin: Vec3 = (0.0, 0.0, 0.0), order: tuple[str, ...] | None = None,
                alternate: bool = True) -> str:
    """Append the bodies and joints of ``link`` clamped to body ``root`` at ``origin`` (m).

    ``order`` (default :data:`SPATIAL_ORDER`) and ``alternate`` (reverse it at even nodes) set
    the joint order of a spatial node; the defaults are the measured best (see
    :func:`node_joints`), the others are there to measure it. Returns the name of the link's end
    body (``{prefix}tip``), whose frame is the deformed end of the link (the seed paper's Eᵢ
    relative to the clamp).
    """
    n, p = link.segments, link.name_prefix
    length = link.beam.length
    x = link.joint_positions()
    starts = np.concatenate(([0.0], x))          # clamp piece, then one piece per joint
    ends = np.concatenate((x, [length]))
    piece_len = ends - starts
    per_node_odd = node_joints(link, order)
    odd = tuple(order or SPATIAL_ORDER)
    per_node_even = node_joints(link, tuple(reversed(odd)) if alternate else odd)
    stiffness = {kind: link.joint_stiffnesses(kind) for _, kind in per_node_odd}
    beta = _damping_factor(link, piece_len)
    names = [f"{p}clamp"] + [f"{p}seg{i}" for i in range(1, n + 1)]
    for k, body_name in enumerate(names):
        bodies.append(_piece(link, body_name, float(starts[k]), float(ends[k])))
        if k == 0:
            joints.append(Joint(f"{p}clamp_fixed", root, body_name, origin, "fixed"))
            continue
        offset = float(x[k - 1] - starts[k - 1])  # node k sits at the end of piece k-1
        parent = names[k - 1]
        per_node = per_node_odd if k % 2 == 1 else per_node_even
        for m, (suffix, kind) in enumerate(per_node):
            last = m == len(per_node) - 1
            child = body_name if last else f"{p}j{k}_{'abc'[m]}"
            if not last:
                bodies.append(Body(child))
            k_i = float(stiffness[kind][k - 1])
            d_i = _damping_value(link, kind, k - 1, k_i, beta)
            axis = link.bending_axis if suffix == "" else _UNIT.get(suffix[1:], (1.0, 0.0, 0.0))
            extra: dict[str, Any] = {}
            if kind == "axial":
                extra = {"kind": "prismatic", "lower": -length, "upper": length}
            joints.append(Joint(f"{p}j{k}{suffix}", parent, child,
                                (offset, 0.0, 0.0) if m == 0 else (0.0, 0.0, 0.0), "elastic",
                                axis=axis, stiffness=k_i, damping=d_i, **extra))
            parent = child
    tip = f"{p}tip"
    bodies.append(_payload(link, tip))
    joints.append(Joint(f"{p}tip_fixed", names[-1], tip, (float(piece_len[-1]), 0.0, 0.0),
                        "fixed"))
    return tip


def _piece_properties(link: FlexibleLink, start: float,
                      end: float) -> tuple[float, float, np.ndarray]:
    """(mass kg, COM m from the piece start, principal inertia kg·m²) of the beam on
    [start, end]."""
    beam, length = link.beam, end - start
    if isinstance(beam, Beam):
        mass = beam.mass_per_length * length
        return mass, length / 2, beam.section.piece_inertia(mass, length)
    return mass_properties(beam, start, end)


def _piece(link: FlexibleLink, name: str, start: float, end: float) -> Body:
    length = end - start
    if length <= 0.0:
        return Body(name)
    mass, com, (ixx, iyy, izz) = _piece_properties(link, start, end)
    sec = section_at(link.beam, 0.5 * (start + end))
    if sec.kind == "rectangular":
        visual = Visual("box", (length, sec.extent_y, sec.extent_z), (length / 2, 0.0, 0.0),
                        material=f"{link.name_prefix}flexchain_beam")
    else:
        visual = Visual("cylinder", (sec.extent_y / 2, length), (length / 2, 0.0, 0.0),
                        (0.0, math.pi / 2, 0.0), material=f"{link.name_prefix}flexchain_beam")
    return Body(name, mass, (com, 0.0, 0.0), (ixx, iyy, izz, 0.0, 0.0, 0.0), (visual,),
                length)


def _payload(link: FlexibleLink, name: str) -> Body:
    if link.tip_mass == 0.0 and link.tip_inertia is None:
        return Body(name)
    inertia = link.tip_inertia if link.tip_inertia is not None else (0.0,) * 6
    # A sphere of the beam's density with the payload's mass, for the eye only.
    tip_sec = section_at(link.beam, link.beam.length)
    radius = (3.0 * link.tip_mass / (4.0 * math.pi * link.beam.density)) ** (1.0 / 3.0)
    radius = max(radius, 0.75 * min(tip_sec.extent_y, tip_sec.extent_z))
    visual = Visual("sphere", (radius,), material=f"{link.name_prefix}flexchain_payload",
                    collision=False)
    return Body(name, link.tip_mass, (0.0, 0.0, 0.0), inertia, (visual,))


def _hub_visual(link: FlexibleLink) -> Visual:
    assert link.hub is not None
    sec, length = link.beam.section, link.beam.length
    radius = max(0.03 * length, 1.5 * max(sec.extent_y, sec.extent_z), 0.01)
    height = max(2.0 * radius, 4.0 * min(sec.extent_y, sec.extent_z))
    rpy = (0.0, 0.0, 0.0) if link.hub.axis == "z" else (math.pi / 2, 0.0, 0.0)
    return Visual("cylinder", (radius, height), (0.0, 0.0, 0.0), rpy,
                  material=f"{link.name_prefix}flexchain_clamp", collision=False)


def _clamp_visual(link: FlexibleLink) -> Visual:
    """The clamp, for the eye: a block (a collar for a circular section) around the root section,
    behind x = 0, with a margin of a quarter of the section's largest extent all round and as
    deep as a quarter of its width plus height (m)."""
    sec = section_at(link.beam, 0.0)
    margin = 0.25 * max(sec.extent_y, sec.extent_z)
    depth = 0.25 * (sec.extent_y + sec.extent_z)
    material = f"{link.name_prefix}flexchain_clamp"
    if sec.kind == "rectangular":
        return Visual("box", (depth, sec.extent_y + 2 * margin, sec.extent_z + 2 * margin),
                      (-depth / 2, 0.0, 0.0), material=material, collision=False)
    return Visual("cylinder", (0.5 * max(sec.extent_y, sec.extent_z) + margin, depth),
                  (-depth / 2, 0.0, 0.0), (0.0, math.pi / 2, 0.0), material=material,
                  collision=False)


def _damping_factor(link: FlexibleLink, piece_len: np.ndarray) -> float:
    """β = 2ζ/ω₁ of stiffness-proportional damping (0 without a damping ratio), s.

    A spatial link uses the lower of its two first bending frequencies.
    """
    if link.joint_damping is not None or not link.damping_ratio:
        return 0.0
    if link.bending == "spatial":
        omega1 = min(first_bending_frequency(replace(link, bending="planar", axial=False,
                                                     plane=plane, hub=None))
                     for plane in ("vertical", "lateral"))
    else:
        omega1 = first_bending_frequency(link, piece_len)
    return 2.0 * link.damping_ratio / omega1


def _damping_value(link: FlexibleLink, kind: str, i: int, k_i: float, beta: float) -> float:
    """Damping of one joint: the node's given value (shared by every joint of a spatial node),
    else β·k_i (stiffness-proportional), N·m·s/rad (N·s/m for the axial joint)."""
    if link.joint_damping is not None:
        values = np.broadcast_to(np.asarray(link.joint_damping, dtype=float), (link.segments,))
        return float(values[i])
    return beta * k_i


def planar_matrices(link: FlexibleLink, hub: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Mass and stiffness matrices of the chain linearized about the straight configuration.

    Parameters
    ----------
    link : FlexibleLink
        The spec.
    hub : bool
        Include the hub rotation as the first coordinate (only when the link has a hub whose
        axis is the bending axis); otherwise the hub is held still.

    Returns
    -------
    (M, K) : tuple of numpy.ndarray
        ``M`` (kg·m²) and diagonal ``K`` (N·m/rad) in the bending plane. Exact for the chain at
        q = 0 (axial motion is of second order), computed without Pinocchio:
        M_ij = Σ_b [m_b (c_b − x_i)(c_b − x_j) + I_b] over the bodies b beyond both joints.
    """
    x = link.joint_positions()
    starts = np.concatenate(([0.0], x))
    ends = np.concatenate((x, [link.beam.length]))
    return _planar_matrices(link, ends - starts, hub)


def _planar_matrices(link: FlexibleLink, piece_len: np.ndarray,
                     hub: bool = False) -> tuple[np.ndarray, np.ndarray]:
    n = link.segments
    axis = 1 if link.plane == "vertical" else 2
    with_hub = hub and link.hub is not None and AXES[link.hub.axis] == link.bending_axis
    x = link.joint_positions()
    starts = np.concatenate(([0.0], x))
    # Bodies: piece k (k = 0 the clamp piece) starts at x[k-1] (0 for the clamp), then the payload.
    props = [_piece_properties(link, float(a), float(a + ell)) if ell > 0
             else (0.0, 0.0, np.zeros(3))
             for a, ell in zip(starts, piece_len, strict=True)]
    masses = np.array([m for m, _, _ in props])
    com = starts + np.array([c for _, c, _ in props])
    inertia = np.array([i3[axis] for _, _, i3 in props])
    masses = np.append(masses, link.tip_mass)
    com = np.append(com, link.beam.length)
    inertia = np.append(inertia, link.tip_inertia[axis] if link.tip_inertia else 0.0)
    owner = np.append(np.arange(n + 1), n)      # body k moves with joints 1..k (0: none)
    k_bend = link.joint_stiffnesses("bend")
    if with_hub:
        x = np.concatenate(([0.0], x))            # the hub joint is coordinate 0, at the clamp
        owner = owner + 1
        stiffness = np.concatenate(([0.0], k_bend))
        hub_inertia = link.hub.inertia  # type: ignore[union-attr]
    else:
        stiffness = k_bend
        hub_inertia = 0.0
    size = x.size
    mass_matrix = np.zeros((size, size))
    for m, c, i_b, k in zip(masses, com, inertia, owner, strict=True):
        if k == 0:
            continue
        arm = c - x[:k]
        mass_matrix[:k, :k] += m * np.outer(arm, arm) + i_b
    if with_hub:
        mass_matrix[0, 0] += hub_inertia
    return mass_matrix, np.diag(stiffness)


def first_bending_frequency(link: FlexibleLink, piece_len: np.ndarray | None = None) -> float:
    """First bending angular frequency ω₁ of the chain in its plane, clamped (hub held),
    straight, rad/s."""
    if piece_len is None:
        mass_matrix, stiffness = planar_matrices(link)
    else:
        mass_matrix, stiffness = _planar_matrices(link, piece_len)
    try:
        w2 = scipy.linalg.eigh(stiffness, mass_matrix, eigvals_only=True, subset_by_index=[0, 0])
        return float(math.sqrt(w2[0]))
    except np.linalg.LinAlgError:
        # M too ill-conditioned for its Cholesky factor (a payload 1e15 times the beam): the
        # largest eigenvalue 1/ω₁² of K^-1/2 M K^-1/2 (K diagonal > 0) needs no factor of M
        scale = 1.0 / np.sqrt(np.diag(stiffness))
        compliance = scipy.linalg.eigvalsh(scale[:, None] * mass_matrix * scale[None, :])
        return float(1.0 / math.sqrt(compliance[-1]))
