"""The discretized chain: rigid bodies and joints, as plain immutable data (SI units).

This is the stage between the spec (:class:`~flexchain.link.FlexibleLink`) and the URDF text.
It is pure NumPy: no Pinocchio, no XML. The URDF template renders a :class:`Chain` one element
per body and joint, so later chain kinds (driven hubs, multi-link arms, 3-D bending and torsion)
only need to produce more bodies and joints.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import scipy.linalg

from ._checks import non_negative
from .errors import SpecError
from .link import AXES, FlexibleLink

__all__ = ["Visual", "Body", "Joint", "Chain", "discretize", "BASE_LINK"]

#: Name of the root link (the world-fixed base that carries the clamp), after the name prefix.
BASE_LINK = "base"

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

    def __post_init__(self) -> None:
        non_negative(f"stiffness of joint {self.name!r}", self.stiffness)
        non_negative(f"damping of joint {self.name!r}", self.damping)
        if not all(math.isfinite(c) for c in (*self.origin, *self.axis, self.reference)):
            raise SpecError(f"origin/axis/reference of joint {self.name!r}",
                            (self.origin, self.axis, self.reference), "finite numbers")

    @property
    def urdf_type(self) -> str:
        """The URDF joint type."""
        return "fixed" if self.role == "fixed" else "revolute"


@dataclass(frozen=True)
class Chain:
    """A kinematic tree of bodies and joints, ready to be written as URDF.

    ``links`` holds the spec of every flexible link it came from (for the metadata element).
    """

    name: str
    bodies: tuple[Body, ...]
    joints: tuple[Joint, ...]
    tip_frame: str
    links: tuple[FlexibleLink, ...] = field(default=())

    @property
    def total_mass(self) -> float:
        """Sum of all body masses, kg."""
        return math.fsum(b.mass for b in self.bodies)

    @property
    def elastic_joints(self) -> tuple[Joint, ...]:
        """The joints with springs, in tree order."""
        return tuple(j for j in self.joints if j.role == "elastic")

    def metadata(self) -> dict[str, Any]:
        """What the URDF's flexchain element records."""
        return {"tip_frame": self.tip_frame, "links": [lk.metadata() for lk in self.links]}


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
        Bodies ``{prefix}base`` (world-fixed), optionally ``{prefix}hub`` (on the actuated joint
        ``{prefix}hub``), ``{prefix}clamp`` (the beam piece held rigidly by the clamp; zero
        length in the uniform layout), ``{prefix}seg1..N`` and ``{prefix}tip`` (the payload, at
        the free end); joints ``{prefix}j1..N`` about the bending axis with k = E·I/l, and
        fixed joints to the clamp and the tip. Materials are ``{prefix}flexchain_beam``,
        ``{prefix}flexchain_clamp`` and ``{prefix}flexchain_payload``: every name carries the
        prefix.
    """
    n, p = link.segments, link.name_prefix
    length = link.beam.length
    x = link.joint_positions()
    starts = np.concatenate(([0.0], x))          # clamp piece, then one piece per joint
    ends = np.concatenate((x, [length]))
    piece_len = ends - starts
    stiffness = link.joint_stiffness
    damping = _joint_damping(link, piece_len)

    base = f"{p}{BASE_LINK}"
    bodies: list[Body] = [Body(base, visuals=(_clamp_visual(link),))]
    joints: list[Joint] = []
    root = base
    if link.hub is not None:
        hub = link.hub
        root = f"{p}hub"
        j = hub.inertia
        inertia = {"z": (j / 2, j / 2, j), "y": (j / 2, j, j / 2)}[hub.axis]
        bodies.append(Body(root, 0.0, (0.0, 0.0, 0.0), inertia + (0.0, 0.0, 0.0),
                           (_hub_visual(link),)))
        joints.append(Joint(root, base, root, (0.0, 0.0, 0.0), "actuated",
                            axis=AXES[hub.axis], damping=hub.damping))
    names = [f"{p}clamp"] + [f"{p}seg{i}" for i in range(1, n + 1)]
    for k, (body_name, ell) in enumerate(zip(names, piece_len)):
        bodies.append(_piece(link, body_name, float(ell)))
        if k == 0:
            joints.append(Joint(f"{p}clamp_fixed", root, body_name, (0.0, 0.0, 0.0), "fixed"))
        else:
            offset = float(x[k - 1] - starts[k - 1])  # joint k sits at the end of piece k-1
            joints.append(Joint(f"{p}j{k}", names[k - 1], body_name, (offset, 0.0, 0.0),
                                "elastic", axis=link.bending_axis, stiffness=stiffness,
                                damping=float(damping[k - 1])))
    tip = f"{p}tip"
    bodies.append(_payload(link, tip))
    joints.append(Joint(f"{p}tip_fixed", names[-1], tip, (float(piece_len[-1]), 0.0, 0.0),
                        "fixed"))
    return Chain(name=name, bodies=tuple(bodies), joints=tuple(joints), tip_frame=tip,
                 links=(link,))


def _piece(link: FlexibleLink, name: str, length: float) -> Body:
    beam = link.beam
    mass = beam.mass_per_length * length
    if length <= 0.0:
        return Body(name)
    ixx, iyy, izz = beam.section.piece_inertia(mass, length)
    sec = beam.section
    if sec.kind == "rectangular":
        visual = Visual("box", (length, sec.extent_y, sec.extent_z), (length / 2, 0.0, 0.0),
                        material=f"{link.name_prefix}flexchain_beam")
    else:
        visual = Visual("cylinder", (sec.extent_y / 2, length), (length / 2, 0.0, 0.0),
                        (0.0, math.pi / 2, 0.0), material=f"{link.name_prefix}flexchain_beam")
    return Body(name, mass, (length / 2, 0.0, 0.0), (ixx, iyy, izz, 0.0, 0.0, 0.0), (visual,),
                length)


def _payload(link: FlexibleLink, name: str) -> Body:
    if link.tip_mass == 0.0 and link.tip_inertia is None:
        return Body(name)
    inertia = link.tip_inertia if link.tip_inertia is not None else (0.0,) * 6
    # A sphere of the beam's density with the payload's mass, for the eye only.
    radius = (3.0 * link.tip_mass / (4.0 * math.pi * link.beam.density)) ** (1.0 / 3.0)
    radius = max(radius, 0.75 * min(link.beam.section.extent_y, link.beam.section.extent_z))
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
    sec, length = link.beam.section, link.beam.length
    depth = max(0.04 * length, 2.0 * sec.extent_z, 0.01)
    size = (depth, 1.5 * sec.extent_y, max(6.0 * sec.extent_z, 0.5 * sec.extent_y, 0.02))
    return Visual("box", size, (-depth / 2, 0.0, 0.0),
                  material=f"{link.name_prefix}flexchain_clamp", collision=False)


def _joint_damping(link: FlexibleLink, piece_len: np.ndarray) -> np.ndarray:
    n = link.segments
    if link.joint_damping is not None:
        return np.broadcast_to(np.asarray(link.joint_damping, dtype=float), (n,)).copy()
    if link.damping_ratio:
        omega1 = first_bending_frequency(link, piece_len)
        return np.full(n, 2.0 * link.damping_ratio / omega1 * link.joint_stiffness)
    return np.zeros(n)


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
    beam, n = link.beam, link.segments
    axis = 1 if link.plane == "vertical" else 2
    with_hub = hub and link.hub is not None and AXES[link.hub.axis] == link.bending_axis
    x = link.joint_positions()
    # Bodies: piece k (k = 0 the clamp piece) starts at x[k-1] (0 for the clamp), then the payload.
    masses = beam.mass_per_length * piece_len
    com = np.concatenate(([0.0], x)) + piece_len / 2
    inertia = np.array([beam.section.piece_inertia(m, ell)[axis] if ell > 0 else 0.0
                        for m, ell in zip(masses, piece_len)])
    masses = np.append(masses, link.tip_mass)
    com = np.append(com, beam.length)
    inertia = np.append(inertia, link.tip_inertia[axis] if link.tip_inertia else 0.0)
    owner = np.append(np.arange(n + 1), n)      # body k moves with joints 1..k (0: none)
    if with_hub:
        x = np.concatenate(([0.0], x))            # the hub joint is coordinate 0, at the clamp
        owner = owner + 1
        stiffness = np.concatenate(([0.0], np.full(n, link.joint_stiffness)))
        hub_inertia = link.hub.inertia  # type: ignore[union-attr]
    else:
        stiffness = np.full(n, link.joint_stiffness)
        hub_inertia = 0.0
    size = x.size
    mass_matrix = np.zeros((size, size))
    for m, c, i_b, k in zip(masses, com, inertia, owner):
        if k == 0:
            continue
        arm = c - x[:k]
        mass_matrix[:k, :k] += m * np.outer(arm, arm) + i_b
    if with_hub:
        mass_matrix[0, 0] += hub_inertia
    return mass_matrix, np.diag(stiffness)


def first_bending_frequency(link: FlexibleLink, piece_len: np.ndarray | None = None) -> float:
    """First bending angular frequency ω₁ of the chain, clamped (hub held), straight, rad/s."""
    if piece_len is None:
        mass_matrix, stiffness = planar_matrices(link)
    else:
        mass_matrix, stiffness = _planar_matrices(link, piece_len)
    w2 = scipy.linalg.eigh(stiffness, mass_matrix, eigvals_only=True, subset_by_index=[0, 0])
    return float(math.sqrt(w2[0]))
