"""A flexible manipulator: driven joints alternating with rigid and flexible links (SI units).

The seed paper's kinematics T = A₁E₁A₂E₂… is a chain of rigid joint motions Aᵢ and link
deformations Eᵢ. An :class:`Arm` is that sequence, from the base outwards: each
:class:`DrivenJoint` is an actuated revolute joint (the Aᵢ), each link is a :class:`RigidLink` or
a :class:`~flexchain.description.link.FlexibleLink` (whose chain of elastic joints is the Eᵢ).
A link that follows another link without a joint in between is bolted to its end. The whole arm
becomes one URDF: driven joints carry the user's names and no spring; elastic joints carry their
link's ``name_prefix`` and a ``<gazebo>`` spring; the ``<flexchain><arm>`` metadata lists the parts.
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flexchain.description.actuator import PD, pd_tuple
from flexchain.description.link import FlexibleLink
from flexchain.errors import SpecError
from flexchain.units import STANDARD_GRAVITY
from flexchain.validation import (
    derived,
    finite_product,
    gravity_vector,
    inertia_tensor,
    non_negative,
    positive,
    real,
    reals,
)

__all__ = ["DrivenJoint", "RigidLink", "Arm", "TOOL_FRAME", "BASE_LINK"]

#: Name of the end body of an arm (carries the payload; the tip frame of the model).
TOOL_FRAME = "tool"
#: Name of the world-fixed root body of a link or an arm (before its ``name_prefix``).
BASE_LINK = "base"
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_.-]*$")
_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


def _name(field: str, value: Any) -> str:
    if not isinstance(value, str) or not _NAME.match(value):
        raise SpecError(field, value, "a name of letters, digits, '_', '-', '.' not starting "
                        "with a digit")
    return value


def _axis(field: str, value: Any) -> tuple[float, float, float]:
    valid = "'x', 'y', 'z' or a non-zero finite 3-vector"
    if isinstance(value, str):
        if value not in _AXES:
            raise SpecError(field, value, valid)
        return _AXES[value]
    a = reals(field, value, ((3,),), valid)
    biggest = float(abs(a).max())
    if biggest == 0.0:
        raise SpecError(field, value, valid)
    with np.errstate(over="ignore", under="ignore"):
        norm = float(np.linalg.norm(a))
    if not (math.isfinite(norm) and norm >= 1e-150):
        a = a / biggest                # the norm of 1e200 or 1e-320 entries over- or underflows
        norm = float(np.linalg.norm(a))
    a = a / norm
    return (float(a[0]), float(a[1]), float(a[2]))


@dataclass(frozen=True)
class DrivenJoint:
    """An actuated revolute joint (a motor with its gearbox).

    Parameters
    ----------
    name : str
        Joint name in the URDF (and the name of the massless body it drives, ``{name}_out``).
    axis : {"x", "y", "z"} or 3-vector
        Rotation axis in the frame of the end of the previous link (the base for the first).
    lower, upper : float
        Joint limits, rad (written to the URDF; the dynamics do not enforce them).
    effort, velocity : float
        Torque (N·m) and speed (rad/s) limits written to the URDF.
    rotor_inertia : float
        Motor rotor inertia on the motor side, kg·m².
    gear_ratio : float
        Reduction n (motor turns per joint turn); the reflected inertia, the armature
        n²·rotor_inertia (kg·m²), adds to the joint's diagonal of the mass matrix.
    damping : float
        Viscous friction at the joint, N·m·s/rad.
    """

    name: str
    axis: Any = "z"
    lower: float = -math.pi
    upper: float = math.pi
    effort: float = 1e9
    velocity: float = 1e9
    rotor_inertia: float = 0.0
    gear_ratio: float = 1.0
    damping: float = 0.0

    def __post_init__(self) -> None:
        _name("name", self.name)
        object.__setattr__(self, "axis", _axis(f"axis of joint {self.name!r}", self.axis))
        lo = real("lower", self.lower, "a finite number, rad")
        hi = real("upper", self.upper, "a finite number, rad")
        if not lo < hi:
            raise SpecError(f"lower/upper of joint {self.name!r}", (self.lower, self.upper),
                            "finite limits with lower < upper, rad")
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)
        object.__setattr__(self, "effort", positive("effort", self.effort))
        object.__setattr__(self, "velocity", positive("velocity", self.velocity))
        object.__setattr__(self, "rotor_inertia", non_negative("rotor_inertia",
                                                                self.rotor_inertia))
        n = positive("gear_ratio", self.gear_ratio)
        derived("gear_ratio", n, n * n, "the squared reduction n²")
        object.__setattr__(self, "gear_ratio", n)
        object.__setattr__(self, "damping", non_negative("damping", self.damping))
        j = self.rotor_inertia
        extreme_n = j == 0.0 or abs(math.log(n * n)) >= abs(math.log(j))
        field, value = ("gear_ratio", n) if extreme_n else ("rotor_inertia", j)
        derived(field, value, n * n * j, f"the reflected inertia n²·J = {n!r}² × {j!r} (kg·m²)",
                zero=True)

    @property
    def armature(self) -> float:
        """Reflected rotor inertia n²·J_rotor, kg·m²."""
        return self.gear_ratio**2 * self.rotor_inertia

    def parameters(self) -> dict[str, Any]:
        """The defining parameters (SI units)."""
        return {"name": self.name, "axis": self.axis, "lower": self.lower, "upper": self.upper,
                "effort": self.effort, "velocity": self.velocity,
                "rotor_inertia": self.rotor_inertia, "gear_ratio": self.gear_ratio,
                "damping": self.damping}


@dataclass(frozen=True)
class RigidLink:
    """A rigid link along its local x axis, from its joint to the next one.

    Parameters
    ----------
    name : str
        Body name in the URDF.
    length : float
        Distance from its root to its end (where the next part attaches), m.
    mass : float
        Mass, kg.
    radius : float
        Radius of the drawn cylinder, m; also gives the default inertia.
    com : 3-vector, optional
        Centre of mass in the link frame, m (default the middle, (length/2, 0, 0)).
    inertia : 3, 6 values or 3×3, optional
        Inertia about the centre of mass, kg·m² (default a solid cylinder of ``radius``); each
        principal moment at most the sum of the other two.
    """

    name: str
    length: float
    mass: float
    radius: float = 0.02
    com: tuple[float, float, float] | None = None
    inertia: tuple[float, float, float, float, float, float] | None = None

    def __post_init__(self) -> None:
        _name("name", self.name)
        length = positive("length", self.length)
        mass = non_negative("mass", self.mass)
        radius = positive("radius", self.radius)
        object.__setattr__(self, "length", length)
        object.__setattr__(self, "mass", mass)
        object.__setattr__(self, "radius", radius)
        derived("length", length, length * length, "L² (m²)")
        derived("radius", radius, radius * radius, "r² (m²)")
        finite_product("mass", mass, mass * STANDARD_GRAVITY, "the link's weight m·g (N)")
        finite_product("mass", mass, mass * mass, "the squared mass m² (kg²), a product the "
                       "dynamics form when they join two bodies")
        finite_product("mass", mass, mass * STANDARD_GRAVITY * length,
                       "the link's weight moment m·g·L (N·m)")
        com = (length / 2, 0.0, 0.0) if self.com is None else self.com
        c = reals("com", com, ((3,),), "a finite 3-vector, m")
        offset = float(abs(c).max())
        reach = offset + length
        field, value = ("com", self.com) if offset > length else ("length", length)
        finite_product(field, value, mass * reach * reach,
                       "the inertia m·(|com| + L)² about the joint (kg·m²)")
        object.__setattr__(self, "com", (float(c[0]), float(c[1]), float(c[2])))
        if self.inertia is None:
            r2, l2 = radius * radius, length * length
            field, value = ("radius", radius) if 3 * r2 >= l2 else ("length", length)
            trans = mass * (3 * r2 + l2) / 12
            finite_product(field, value, trans, "the default inertia m(3r² + L²)/12 of a solid "
                           "cylinder (kg·m²)")
            derived("mass", mass, mass * r2 / 2, "the default inertia m·r²/2 of a solid "
                    "cylinder (kg·m²)", zero=True)
            derived("mass", mass, trans, "the default inertia m(3r² + L²)/12 of a solid "
                    "cylinder (kg·m²)", zero=True)
            object.__setattr__(self, "inertia", (mass * r2 / 2, trans, trans, 0.0, 0.0, 0.0))
        else:
            object.__setattr__(self, "inertia", inertia_tensor("inertia", self.inertia))

    def parameters(self) -> dict[str, Any]:
        """The defining parameters (SI units)."""
        return {"name": self.name, "length": self.length, "mass": self.mass,
                "radius": self.radius, "com": self.com, "inertia": self.inertia}


Part = DrivenJoint | RigidLink | FlexibleLink


@dataclass(frozen=True)
class Arm:
    """A serial manipulator: driven joints and rigid or flexible links, base outwards (SI units).

    Parameters
    ----------
    parts : sequence of DrivenJoint, RigidLink, FlexibleLink
        From the base. A joint must be followed by a link; a link not preceded by a joint is
        bolted to the end of the previous link (or to the base). Flexible links must have
        distinct ``name_prefix`` values and no ``hub`` (use a :class:`DrivenJoint`).
    payload_mass : float
        Point mass at the end of the last link, kg.
    payload_inertia : 3, 6 values or 3×3, optional
        Payload inertia about its centre, kg·m².
    name : str
        Robot name in the URDF.
    name_prefix : str
        Prefix of the names the arm itself generates: its base link ``{prefix}base``, its end
        body ``{prefix}tool`` and its materials ``{prefix}flexchain_*`` (the parts' own names are
        as given; :meth:`with_prefix` prefixes those too).
    actuators : sequence of PD
        PD actuators on driven joints that :func:`flexchain.build` puts on the model
        (:attr:`FlexModel.actuators`); not written to the URDF.
    gravity : sequence of 3 float, optional
        Gravity (gx, gy, gz) in the base frame, m/s², that :func:`flexchain.build` gives the
        model (default None: (0, 0, −9.80665)); not written to the URDF, which has no gravity.
    """

    parts: tuple[Part, ...]
    payload_mass: float = 0.0
    payload_inertia: tuple[float, float, float, float, float, float] | None = None
    name: str = "flexchain_arm"
    name_prefix: str = ""
    actuators: tuple[PD, ...] = field(default=(), repr=False)
    gravity: tuple[float, float, float] | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "actuators", pd_tuple("actuators", self.actuators))
        if self.gravity is not None:
            object.__setattr__(self, "gravity", gravity_vector(self.gravity))
        try:
            parts = tuple(self.parts)
        except TypeError:
            raise SpecError("parts", self.parts, "a sequence of DrivenJoint, RigidLink, "
                            "FlexibleLink") from None
        if not parts:
            raise SpecError("parts", self.parts, "at least one link")
        for k, part in enumerate(parts):
            if not isinstance(part, (DrivenJoint, RigidLink, FlexibleLink)):
                raise SpecError(f"parts[{k}]", part, "a DrivenJoint, RigidLink or FlexibleLink")
            if isinstance(part, FlexibleLink) and part.hub is not None:
                raise SpecError(f"parts[{k}].hub", part.hub,
                                "None (drive a flexible link of an arm with a DrivenJoint)")
            if isinstance(part, FlexibleLink) and part.gravity is not None:
                raise SpecError(f"parts[{k}].gravity", part.gravity,
                                "None (an arm's gravity is the Arm's gravity=)")
            if isinstance(part, DrivenJoint) and (
                    k + 1 == len(parts) or isinstance(parts[k + 1], DrivenJoint)):
                raise SpecError(f"parts[{k}]", part.name, "a joint followed by a link")
        object.__setattr__(self, "parts", parts)
        object.__setattr__(self, "payload_mass", non_negative("payload_mass", self.payload_mass))
        if self.payload_inertia is not None:
            object.__setattr__(self, "payload_inertia",
                               inertia_tensor("payload_inertia", self.payload_inertia))
        _check_totals(self)
        _name("name", self.name)
        if not isinstance(self.name_prefix, str) or (
                self.name_prefix and not _NAME.match(self.name_prefix)):
            raise SpecError("name_prefix", self.name_prefix, "'' or a name of letters, digits, "
                            "'_', '-', '.' not starting with a digit")
        _check_names(parts, self.name_prefix)
        for k, part in enumerate(parts):
            if isinstance(part, DrivenJoint) and part.armature == 0.0 and self.payload_mass == 0.0 \
                    and not any(isinstance(p, FlexibleLink) or (isinstance(p, RigidLink)
                                                               and p.mass > 0.0)
                                for p in parts[k + 1:]):
                raise SpecError(f"parts[{k}]", part.name, "a joint that moves some mass (a "
                                "massive link or payload beyond it, or a rotor_inertia > 0): "
                                "with none its acceleration is undefined")

    @property
    def joints(self) -> tuple[DrivenJoint, ...]:
        """The driven joints, base outwards."""
        return tuple(p for p in self.parts if isinstance(p, DrivenJoint))

    @property
    def flexible_links(self) -> tuple[FlexibleLink, ...]:
        """The flexible links, base outwards."""
        return tuple(p for p in self.parts if isinstance(p, FlexibleLink))

    @property
    def dofs(self) -> int:
        """Number of joint coordinates nv of the model: driven plus elastic."""
        return len(self.joints) + sum(_elastic_dofs(lk) for lk in self.flexible_links)

    @property
    def total_mass(self) -> float:
        """Mass of the links and the payload, kg."""
        return float(sum(p.mass if isinstance(p, RigidLink) else p.total_mass
                         for p in self.parts if not isinstance(p, DrivenJoint))
                     + self.payload_mass)

    def with_prefix(self, prefix: str) -> Arm:
        """The same arm with ``prefix`` put before every name it writes to a URDF.

        Driven joints and rigid links are renamed ``{prefix}{name}``, each flexible link's
        ``name_prefix`` becomes ``{prefix}{name_prefix}`` and the arm's own
        :attr:`name_prefix` (base, tool, materials) ``{prefix}{name_prefix}``: every link, joint
        and material name of its chain (:func:`flexchain.chain.discretize`) then starts with
        ``prefix``.
        """
        if not isinstance(prefix, str) or (prefix and not _NAME.match(prefix)):
            raise SpecError("prefix", prefix, "'' or a name of letters, digits, '_', '-', '.' "
                            "not starting with a digit")
        parts: list[Part] = []
        for p in self.parts:
            if isinstance(p, FlexibleLink):
                parts.append(dataclasses.replace(p, name_prefix=prefix + p.name_prefix))
            else:
                parts.append(dataclasses.replace(p, name=prefix + p.name))
        return dataclasses.replace(self, parts=tuple(parts),
                                   name_prefix=prefix + self.name_prefix,
                                   actuators=tuple(dataclasses.replace(a, joint=prefix + a.joint)
                                                   for a in self.actuators))

    def metadata(self) -> dict[str, Any]:
        """The defining parameters (SI units)."""
        return {"name": self.name, "name_prefix": self.name_prefix,
                "payload_mass": self.payload_mass,
                "payload_inertia": self.payload_inertia,
                "parts": [(type(p).__name__, p.metadata() if isinstance(p, FlexibleLink)
                           else p.parameters()) for p in self.parts]}


def _check_totals(arm: Arm) -> None:
    """Refuse an arm whose total mass, reach, weight or inertia about the base overflows."""
    reach = 0.0
    for p in arm.parts:
        if isinstance(p, RigidLink):
            reach += p.length + max(abs(c) for c in p.com)  # type: ignore[union-attr]
        elif isinstance(p, FlexibleLink):
            reach += p.beam.length
    m, total = arm.payload_mass, arm.total_mass
    field, value = ("payload_mass", m) if m >= total - m else ("parts", arm.parts)
    for quantity, what in ((total * total, "the arm's squared total mass (kg²), a product "
                            "the dynamics form when they join two bodies"),
                           (total * STANDARD_GRAVITY, "the arm's weight (N)"),
                           (total * STANDARD_GRAVITY * reach,
                            "the arm's weight times its reach (N·m)"),
                           (total * reach * reach, "the arm's mass times its reach squared "
                            "(kg·m²)")):
        finite_product(field, value, quantity, what)


_GENERATED = re.compile(r"^(clamp|tip|seg\d+|j\d+(_[a-z])?)(_fixed)?$")


def _check_names(parts: tuple[Part, ...], prefix: str = "") -> None:
    """Refuse two parts whose URDF names would collide (without building the chain)."""
    own: list[str] = [prefix + BASE_LINK, prefix + TOOL_FRAME]
    for p in parts:
        if isinstance(p, DrivenJoint):
            own += [p.name, f"{p.name}_out"]
        elif isinstance(p, RigidLink):
            own += [p.name, f"{p.name}_fixed"]
    prefixes = [p.name_prefix for p in parts if isinstance(p, FlexibleLink)]
    valid = ("distinct names (give each flexible link its own name_prefix, and each joint and "
             "rigid link its own name)")
    seen: set[str] = set()
    for name in own:                   # in the order of the parts: the first repeated name
        if name in seen:
            raise SpecError("parts", name, valid)
        seen.add(name)
    for k, prefix in enumerate(prefixes):
        if prefixes.count(prefix) > 1:
            raise SpecError("name_prefix", prefix, valid)
        for name in own:
            if name.startswith(prefix) and _GENERATED.match(name[len(prefix):]):
                raise SpecError("parts", name, valid + f"; it collides with flexible link "
                                f"{k} (name_prefix {prefix!r})")


def _elastic_dofs(link: FlexibleLink) -> int:
    per_node = (1 if link.bending == "planar" else 3) + (1 if link.axial else 0)
    return link.segments * per_node
