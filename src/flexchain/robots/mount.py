"""Flexible links in existing robots: mount one under any link, or splice one in place of a link.

:func:`attach` adds a flexible link below any link of a robot's URDF at a given pose;
:func:`splice` replaces a rigid link (a UR5's forearm, say) by a flexible one of the same length
and direction, found from the joint that carries the rest of the robot, and hangs everything
downstream on the deformed end. Both read robot URDFs as they come (xacro output, ``package://``
and relative mesh paths, mimic joints — kept in the file; :func:`flexchain.load` treats them as
independent and warns, see :mod:`flexchain.model.mimic` — fixed joints, branching trees), with the
same hardened parser as :mod:`flexchain.io.urdf_read`, and return a :class:`MountResult`: the combined URDF text, which
:func:`flexchain.load` turns into a :class:`~flexchain.FlexModel` whose actuated coordinates are
the robot's own joints, plus an account of every name added and of the mass.

Every name flexchain adds (links, joints, materials, the flexible link's root) carries a prefix
(``"flex_"`` unless the link has its own) and is checked against the robot's names. The robot's
joints are left as they are (driven); the new elastic joints carry their springs in Gazebo
extensions, as in any flexchain URDF. SI units throughout (m, rad, kg).

What can be mounted is anything that renders a flexchain URDF fragment: a
:class:`~flexchain.FlexibleLink`, an :class:`~flexchain.Arm` (every name it writes, its driven
joints and rigid links included, is prefixed: :meth:`~flexchain.Arm.with_prefix`; its driven
joints stay actuated), an already discretized :class:`~flexchain.Chain`, or any object with a
``to_chain() -> Chain`` method.
"""

from __future__ import annotations

import dataclasses
import math
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, Sequence

import numpy as np
import pinocchio as pin
from lxml import etree

from flexchain.io.atomic import write_text_atomic
from flexchain.description.arm import Arm
from flexchain.description.beam import Beam
from flexchain.chain import discretize
from flexchain.chain.chain import Body, Chain
from flexchain.errors import NameClashError, SpecError, URDFError
from flexchain.description.link import FlexibleLink
from flexchain.io.urdf_read import parse_xml, check_tree, urdf_text
from flexchain.io.urdf_write import format_number, urdf_string

if TYPE_CHECKING:  # pragma: no cover
    from flexchain.flexmodel import FlexModel

__all__ = ["MountResult", "attach", "splice", "link_span", "robot_names", "DEFAULT_PREFIX"]

#: Prefix given to a mounted link whose own ``name_prefix`` is empty.
DEFAULT_PREFIX = "flex_"

MassMode = Literal["beam", "keep"]
Distribution = Literal["clamp", "uniform", "tip"]
_DISTRIBUTIONS = ("clamp", "uniform", "tip")
_MESH_SCHEMES = ("package://", "file://", "http://", "https://", "model://")


@dataclass(frozen=True)
class MountResult:
    """A robot URDF with a flexible link mounted in it (SI units).

    Attributes
    ----------
    urdf : str
        The combined URDF text (load it with :func:`flexchain.load`, or :meth:`load`).
    operation : {"attach", "splice"}
        What was done.
    link : str
        The robot link the flexible link hangs from (``attach``) or replaces (``splice``).
    prefix : str
        The prefix of every name flexchain added.
    root_link, tip_frame : str
        The flexible link's root link (fixed to ``link``) and its tip frame.
    elastic_joints : tuple of str
        The new elastic joints, root to tip.
    added_names : tuple of str
        Every link, joint and material name flexchain added.
    reparented_joints : tuple of str
        Robot joints that now hang on the flexible link (``splice``): every child joint of the
        replaced link except those behind the clamp.
    new_parents : tuple of str
        The body each of ``reparented_joints`` hangs on: the tip frame for a joint at or beyond
        the link's end (the joint that ends it), else the rigid piece of the chain whose span
        holds the joint's arc length along the link (its origin projected on the link's axis),
        with its pose relative to that piece equal to the original at zero deflection (an
        offset off the link's line is kept relative to the piece).
    length : float
        Length of the flexible link, m.
    direction : tuple of 3 float
        Its axis (unit vector) in the frame of ``link``.
    mass_before, mass_after : float
        Total mass of the robot before and after, kg.
    beam_mass, payload_mass : float
        Mass carried by the beam's pieces and by its tip, kg.
    removed_mass : float
        Mass of ``link`` taken off it (``splice``; 0 when kept in place), kg.
    mass_mode : {"added", "beam", "keep"}
        ``"added"`` (attach: the beam's mass is added), ``"beam"`` (splice: the link's mass and
        inertia are replaced by the beam's) or ``"keep"`` (splice: the link's mass is kept,
        placed as ``distribution`` says).
    distribution : {"clamp", "uniform", "tip"} or None
        Where a kept mass went: left on the link with its inertia (``"clamp"``), spread along
        the beam in proportion to length (``"uniform"``), or as a point mass at the tip
        (``"tip"``).
    converted_joints : tuple of str
        Continuous joints of the robot written as revolute joints without a bound.
    """

    urdf: str
    operation: Literal["attach", "splice"]
    link: str
    prefix: str
    root_link: str
    tip_frame: str
    elastic_joints: tuple[str, ...]
    added_names: tuple[str, ...]
    reparented_joints: tuple[str, ...]
    length: float
    direction: tuple[float, float, float]
    mass_before: float
    mass_after: float
    beam_mass: float
    payload_mass: float
    removed_mass: float
    mass_mode: Literal["added", "beam", "keep"]
    distribution: Distribution | None = None
    converted_joints: tuple[str, ...] = ()
    given_length: float | None = None
    new_parents: tuple[str, ...] = ()

    @property
    def mass_change(self) -> float:
        """``mass_after − mass_before``, kg."""
        return self.mass_after - self.mass_before

    def describe(self) -> str:
        """One paragraph stating what was done, with the mass accounting (kg)."""
        what = (f"attached {len(self.elastic_joints)} elastic joints below {self.link!r}"
                if self.operation == "attach" else
                f"replaced {self.link!r} by a flexible link of {len(self.elastic_joints)} elastic "
                f"joints, {self.length:.6g} m long")
        if self.given_length is not None and not math.isclose(self.given_length, self.length,
                                                              rel_tol=1e-9):
            what += f" (the spec's {self.given_length:.6g} m replaced by the link's span)"
        if self.mass_mode == "added":
            mass = f"beam {self.beam_mass:.6g} kg and payload {self.payload_mass:.6g} kg added"
        elif self.mass_mode == "beam":
            mass = (f"the link's {self.removed_mass:.6g} kg replaced by the beam's "
                    f"{self.beam_mass:.6g} kg and payload {self.payload_mass:.6g} kg")
        else:
            mass = (f"the link's mass kept ({self.distribution}), payload "
                    f"{self.payload_mass:.6g} kg added")
        moved = "".join(f"; {j} now hangs on {p!r}"
                        for j, p in zip(self.reparented_joints, self.new_parents))
        converted = (f"; continuous joints {', '.join(self.converted_joints)} written as "
                     "unbounded revolute joints" if self.converted_joints else "")
        return (f"{what} (names prefixed {self.prefix!r}); {mass}: total mass "
                f"{self.mass_before:.6g} -> {self.mass_after:.6g} kg{moved}{converted}")

    def write(self, path: str | os.PathLike[str]) -> Path:
        """Write :attr:`urdf` to ``path`` atomically and return the path."""
        return write_text_atomic(path, self.urdf)

    def load(self, tip_frame: str | None = None, **options: Any) -> "FlexModel":
        """The combined :class:`~flexchain.FlexModel` (``tip_frame`` defaults to the link's)."""
        from flexchain.flexmodel import load

        return load(self.urdf, tip_frame=tip_frame, **options)


# -- reading the robot ----------------------------------------------------------------------------
class _Robot:
    """The robot's XML tree and the maps between its links and joints."""

    def __init__(self, source: str | os.PathLike[str],
                 package_dirs: Sequence[str | os.PathLike[str]] | None,
                 continuous: str = "keep") -> None:
        if continuous not in ("revolute", "keep"):
            raise SpecError("continuous", continuous, "'revolute' or 'keep'")
        text = urdf_text(source)
        if "<xacro:" in text:
            raise URDFError("the robot file holds xacro macros; run xacro on it first and pass "
                            "the generated URDF")
        self.root = parse_xml(text)
        check_tree(self.root)
        base = None
        if not (isinstance(source, str) and source.lstrip().startswith("<")):
            base = Path(source).resolve().parent
        self.package_dirs = tuple(str(Path(d)) for d in (package_dirs or ()))
        _resolve_meshes(self.root, base, self.package_dirs)
        self.converted = _revolute(self.root) if continuous == "revolute" else ()
        self.links = {str(el.get("name")): el for el in self.root.findall("link")}
        self.joints = {str(el.get("name")): el for el in self.root.findall("joint")}
        self.parent_joint: dict[str, etree._Element] = {}
        self.child_joints: dict[str, list[etree._Element]] = {}
        for joint in self.joints.values():
            child, parent = joint.find("child"), joint.find("parent")
            if child is None or parent is None:
                raise URDFError(f"joint {joint.get('name')!r} lacks a <parent> or <child>")
            self.parent_joint[str(child.get("link"))] = joint
            self.child_joints.setdefault(str(parent.get("link")), []).append(joint)

    def link(self, name: str, field: str) -> etree._Element:
        if name not in self.links:
            raise SpecError(field, name, f"a link of the robot ({len(self.links)} links: "
                            f"{', '.join(sorted(self.links)[:12])}"
                            f"{', ...' if len(self.links) > 12 else ''})")
        return self.links[name]

    def mass(self) -> float:
        return math.fsum(_float_attr(el.find("inertial/mass"), "value", 0.0)
                         for el in self.root.findall("link")
                         if el.find("inertial/mass") is not None)


#: Angle limits written on a continuous joint turned revolute (rad): no bound in practice.
CONTINUOUS_LIMIT = 1e6


def _revolute(root: etree._Element) -> tuple[str, ...]:
    """Turn continuous joints into revolute ones without a bound (±CONTINUOUS_LIMIT rad), so
    that q has one angle per joint (Pinocchio gives a continuous joint (cos, sin))."""
    names = []
    for joint in root.findall("joint"):
        if joint.get("type") != "continuous":
            continue
        joint.set("type", "revolute")
        limit = joint.find("limit")
        if limit is None:
            limit = etree.SubElement(joint, "limit", effort="0", velocity="0")
        limit.set("lower", format_number(-CONTINUOUS_LIMIT))
        limit.set("upper", format_number(CONTINUOUS_LIMIT))
        names.append(str(joint.get("name")))
    return tuple(names)


def _float_attr(el: etree._Element | None, attr: str, default: float) -> float:
    if el is None or el.get(attr) is None:
        return default
    try:
        value = float(str(el.get(attr)))
    except ValueError:
        raise URDFError(f"<{el.tag} {attr}={el.get(attr)!r}> is not a number") from None
    if not math.isfinite(value):
        raise URDFError(f"<{el.tag} {attr}={el.get(attr)!r}> is not finite")
    return value


def _resolve_meshes(root: etree._Element, base: Path | None, package_dirs: tuple[str, ...]) -> None:
    """Make relative mesh paths absolute (against the URDF's folder) and check ``package://``
    paths against ``package_dirs`` (Pinocchio's convention: each folder holds packages)."""
    for mesh in root.iter("mesh"):
        name = mesh.get("filename", "")
        if name.startswith("package://"):
            if package_dirs:
                rest = name[len("package://"):]
                if not any((Path(d) / rest).is_file() for d in package_dirs):
                    raise URDFError(f"mesh {name!r} is in none of package_dirs "
                                    f"{list(package_dirs)}")
        elif name and not name.startswith(_MESH_SCHEMES) and not os.path.isabs(name):
            if base is not None:
                mesh.set("filename", str((base / name).resolve()))


def robot_names(source: str | os.PathLike[str]) -> set[str]:
    """Every link, joint and material name used in a URDF (path or XML text)."""
    return _names(parse_xml(urdf_text(source)))


def _names(root: etree._Element) -> set[str]:
    names = {str(el.get("name")) for el in root.iter("link", "joint", "material")
             if el.get("name") is not None}
    return names


# -- poses ----------------------------------------------------------------------------------------
def _origin(el: etree._Element | None) -> pin.SE3:
    if el is None:
        return pin.SE3.Identity()
    xyz = _triple(el, "xyz")
    rpy = _triple(el, "rpy")
    return pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.array(xyz))


def _triple(el: etree._Element, attr: str) -> tuple[float, float, float]:
    raw = el.get(attr, "0 0 0").split()
    try:
        values = tuple(float(v) for v in raw)
    except ValueError:
        raise URDFError(f"<origin {attr}={el.get(attr)!r}> is not three numbers") from None
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise URDFError(f"<origin {attr}={el.get(attr)!r}> is not three finite numbers")
    return values  # type: ignore[return-value]


def _set_origin(joint: etree._Element, pose: pin.SE3) -> None:
    el = joint.find("origin")
    if el is None:
        el = etree.SubElement(joint, "origin")
    rpy = pin.rpy.matrixToRpy(pose.rotation)
    el.set("xyz", " ".join(format_number(v) for v in pose.translation))
    el.set("rpy", " ".join(format_number(v) for v in rpy))


def _pose(value: Any) -> pin.SE3:
    """A mounting pose from None, a pin.SE3, a 4×4 matrix or (xyz, rpy) (m, rad)."""
    valid = "None, a pinocchio.SE3, a 4x4 homogeneous matrix or (xyz, rpy) in m and rad"
    if value is None:
        return pin.SE3.Identity()
    if isinstance(value, pin.SE3):
        return pin.SE3(value)
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise SpecError("origin", value, valid) from None
    if a.shape == (4, 4) and np.isfinite(a).all():
        rot = a[:3, :3]
        if np.allclose(rot @ rot.T, np.eye(3), atol=1e-9) and np.linalg.det(rot) > 0 \
                and np.allclose(a[3], (0, 0, 0, 1)):
            return pin.SE3(rot, a[:3, 3].copy())
    if a.shape == (2, 3) and np.isfinite(a).all():
        return pin.SE3(pin.rpy.rpyToMatrix(*a[1]), a[0].copy())
    raise SpecError("origin", value, valid)


# -- the fragment -----------------------------------------------------------------------------------
def _prefixed(item: Any, prefix: str | None) -> tuple[Any, str]:
    """The item with its name prefix set (``DEFAULT_PREFIX`` when it has none)."""
    if isinstance(item, Chain):
        if prefix is not None:
            raise SpecError("prefix", prefix, "None for a Chain (its names are already set)")
        return item, ""
    if isinstance(item, Arm):
        chosen = DEFAULT_PREFIX if prefix is None else prefix
        if not chosen:
            raise SpecError("prefix", chosen, "a non-empty prefix for names added to a robot")
        return item.with_prefix(chosen), chosen
    own = getattr(item, "name_prefix", None)
    if own is None:
        raise SpecError("flexible_link", type(item).__name__,
                        "a FlexibleLink, a Chain or an object with name_prefix and to_chain()")
    chosen = prefix if prefix is not None else (own or DEFAULT_PREFIX)
    if not chosen:
        raise SpecError("prefix", chosen, "a non-empty prefix for names added to a robot")
    if chosen != own:
        item = dataclasses.replace(item, name_prefix=chosen)
    return item, chosen


def _as_chain(item: Any) -> Chain:
    if isinstance(item, Chain):
        return item
    if isinstance(item, (FlexibleLink, Arm)):
        return discretize(item)
    to_chain = getattr(item, "to_chain", None)
    if callable(to_chain):
        chain = to_chain()
        if isinstance(chain, Chain):
            return chain
    raise SpecError("flexible_link", type(item).__name__,
                    "a FlexibleLink, a Chain or an object whose to_chain() returns a Chain")


def _root_body(chain: Chain) -> str:
    children = {j.child for j in chain.joints}
    roots = [b.name for b in chain.bodies if b.name not in children]
    if len(roots) != 1:
        raise SpecError("chain", roots, "a chain with exactly one root body")
    return roots[0]


def _root_to_tip(chain: Chain) -> np.ndarray:
    """Translation from the chain's root to its tip frame at the reference shape, m.

    Generated chains place every joint with a translation only (rpy 0), and the reference shape
    is q = 0 for generated links.
    """
    by_child = {j.child: j for j in chain.joints}
    offset = np.zeros(3)
    body = chain.tip_frame
    while body in by_child:
        joint = by_child[body]
        if joint.reference != 0.0:
            raise SpecError(f"reference of joint {joint.name!r}", joint.reference,
                            "0 for a spliced link (the downstream robot is placed at q = 0)")
        offset += np.asarray(joint.origin, dtype=float)
        body = joint.parent
    return offset


def _fragment(chain: Chain) -> etree._Element:
    return parse_xml(urdf_string(chain))


def _insert(robot: _Robot, fragment: etree._Element, mount: etree._Element,
            attributes: dict[str, str]) -> tuple[str, ...]:
    """Add the fragment's materials, links, joints, springs and metadata, and the mount joint."""
    existing = _names(robot.root)
    own = _names(fragment)
    if mount.get("name") in own:
        raise NameClashError(f"the mount joint {mount.get('name')!r} has the name of a part of "
                             "what is mounted; rename that part or choose another prefix")
    added = sorted(own | {str(mount.get("name"))})
    clashes = sorted(set(added) & existing)
    if clashes:
        raise NameClashError(f"names flexchain would add are already used by the robot: "
                             f"{', '.join(clashes)}; choose another prefix")
    root = robot.root
    note = (f"flexchain: {attributes['operation']} on {attributes['link']!r}, names prefixed "
            f"{attributes.get('prefix', '')!r}")
    # an XML comment may not hold "--" (names may: "a--b" is a valid URDF name)
    root.append(etree.Comment(" " + note.replace("--", "- -") + " "))
    for el in fragment:
        if el.tag == "flexchain":
            for key, value in attributes.items():
                el.set(key, value)
        if isinstance(el.tag, str):
            root.append(el)
    root.append(mount)
    return tuple(added)


def _mount_name(prefix: str, root_body: str) -> str:
    """``{prefix}mount``; a Chain (no prefix of its own) names it after its root body."""
    return f"{prefix}mount" if prefix else f"{root_body}_mount"


def _mount_joint(name: str, parent: str, child: str, pose: pin.SE3) -> etree._Element:
    joint = etree.Element("joint", name=name, type="fixed")
    etree.SubElement(joint, "parent", link=parent)
    etree.SubElement(joint, "child", link=child)
    _set_origin(joint, pose)
    return joint


def _text(root: etree._Element) -> str:
    etree.indent(root, space="  ")
    return '<?xml version="1.0"?>\n' + etree.tostring(root, encoding="unicode") + "\n"


def _masses(chain: Chain) -> tuple[float, float]:
    """(mass on the beam pieces, mass at the tip), kg."""
    tip = math.fsum(b.mass for b in chain.bodies if b.name == chain.tip_frame)
    pieces = math.fsum(b.mass for b in chain.bodies if b.length > 0.0)
    return pieces, tip


def _pieces(chain: Chain) -> list[tuple[str, float, float, np.ndarray]]:
    """(name, start, length, frame origin) of every rigid piece of the chain, root to tip, at
    the reference shape; start is the arc length (m) of the piece's frame from the root."""
    by_child = {j.child: j for j in chain.joints}
    out = []
    for body in chain.bodies:
        if body.length <= 0.0:
            continue
        origin, name = np.zeros(3), body.name
        while name in by_child:
            origin = origin + np.asarray(by_child[name].origin, dtype=float)
            name = by_child[name].parent
        out.append((body.name, float(origin[0]), body.length, origin))
    return out


def _host(pieces: list[tuple[str, float, float, np.ndarray]], chain: Chain, s: float,
          length: float) -> tuple[str | None, np.ndarray]:
    """The body a child joint at arc length ``s`` (m) along the link hangs on, and its frame's
    origin in the beam's axes: the rigid piece whose span holds s (the downstream one at a
    node), the tip frame for s at or beyond the link's end, None (the link itself) behind the
    clamp."""
    if s >= length * (1.0 - 1e-12):
        return chain.tip_frame, _root_to_tip(chain)
    if s <= 0.0:
        return None, np.zeros(3)
    for name, start, piece, origin in reversed(pieces):
        if s >= start * (1.0 - 1e-12):
            return name, origin
    name, _, _, origin = pieces[0]      # pragma: no cover - the first piece starts at the root
    return name, origin


def _elastic(chain: Chain) -> tuple[str, ...]:
    return tuple(j.name for j in chain.elastic_joints)


# -- attach -----------------------------------------------------------------------------------------
def attach(robot_urdf: str | os.PathLike[str], parent_link: str, flexible_link: Any,
           origin: Any = None, *, prefix: str | None = None,
           package_dirs: Sequence[str | os.PathLike[str]] | None = None,
           continuous: Literal["revolute", "keep"] = "revolute") -> MountResult:
    """Mount a flexible link below ``parent_link`` of a robot, at the pose ``origin``.

    Parameters
    ----------
    robot_urdf : str or os.PathLike
        The robot's URDF (path, or the XML text). Relative mesh paths are made absolute against
        the file's folder; ``package://`` paths are kept.
    parent_link : str
        The robot link that holds the clamp.
    flexible_link : FlexibleLink, Arm, Chain or an object with ``to_chain()``
        What to mount; its x axis is the beam's axis, its clamp (an arm's base) at the origin.
        An arm's driven joints become actuated joints of the robot, its elastic joints elastic.
    origin : None, pinocchio.SE3, 4×4 array or (xyz, rpy)
        Pose of the clamp in ``parent_link``'s frame (m, rad); default identity.
    prefix : str, optional
        Prefix of every added name (default: the link's ``name_prefix``, else ``"flex_"``; an
        arm is always prefixed, by default with ``"flex_"``).
    package_dirs : sequence of path, optional
        Folders holding the packages that ``package://`` meshes name (Pinocchio's convention);
        when given, every such mesh must be found there.
    continuous : {"revolute", "keep"}
        Write the robot's continuous joints as revolute joints without a bound (default; a
        FlexModel needs one angle per joint), or keep them (the file then loads in other tools
        but not in :func:`flexchain.load`).

    Returns
    -------
    MountResult

    Raises
    ------
    SpecError
        Unknown ``parent_link``, a bad ``origin`` or an empty prefix.
    NameClashError
        An added name is already used by the robot.
    URDFError
        Malformed or hostile XML, unprocessed xacro, a mesh not found in ``package_dirs``.
    """
    robot = _Robot(robot_urdf, package_dirs, continuous)
    robot.link(parent_link, "parent_link")
    pose = _pose(origin)
    item, chosen = _prefixed(flexible_link, prefix)
    chain = _as_chain(item)
    root_body = _root_body(chain)
    mass_before = robot.mass()
    mount = _mount_joint(_mount_name(chosen, root_body), parent_link, root_body, pose)
    added = _insert(robot, _fragment(chain), mount,
                    {"operation": "attach", "link": parent_link, "prefix": chosen,
                     "root_link": root_body})
    beam_mass, payload = _masses(chain)
    tip = _root_to_tip(chain)
    length = float(np.linalg.norm(tip))
    direction = pose.rotation @ (tip / length if length > 0 else np.array([1.0, 0.0, 0.0]))
    return MountResult(
        urdf=_text(robot.root), operation="attach", link=parent_link, prefix=chosen,
        root_link=root_body, tip_frame=chain.tip_frame, elastic_joints=_elastic(chain),
        added_names=added, reparented_joints=(), length=length,
        direction=tuple(float(c) for c in direction),  # type: ignore[arg-type]
        mass_before=mass_before, mass_after=robot.mass(), beam_mass=beam_mass,
        payload_mass=payload, removed_mass=0.0, mass_mode="added",
        converted_joints=robot.converted)


# -- splice -----------------------------------------------------------------------------------------
def link_span(robot_urdf: str | os.PathLike[str], link_name: str,
              through: str | None = None) -> tuple[float, np.ndarray, str]:
    """Length (m), direction (unit vector in the link's frame) and the joint that define a link.

    The span of a link is the origin of the joint that carries the rest of the robot
    (``through``: by default the link's only child joint, or its only movable one).
    """
    robot = _Robot(robot_urdf, None)
    joint = _through(robot, link_name, through)
    length, direction = _span(joint)
    return length, direction, str(joint.get("name"))


def _through(robot: _Robot, link_name: str, through: str | None) -> etree._Element:
    robot.link(link_name, "link_name")
    children = robot.child_joints.get(link_name, [])
    names = [str(j.get("name")) for j in children]
    if through is not None:
        if through not in names:
            raise SpecError("through", through, f"a child joint of {link_name!r}: {names}")
        return children[names.index(through)]
    if len(children) == 1:
        return children[0]
    movable = [j for j in children if j.get("type") != "fixed"]
    if len(movable) == 1:
        return movable[0]
    raise SpecError("through", None, f"the name of the joint that ends {link_name!r}, one of "
                                     f"{names}" if names else f"a link with a child joint "
                                     f"({link_name!r} has none)")


def _span(joint: etree._Element) -> tuple[float, np.ndarray]:
    t = _origin(joint.find("origin")).translation
    length = float(np.linalg.norm(t))
    if length <= 0.0:
        raise SpecError(f"origin of joint {joint.get('name')!r}", t.tolist(),
                        "a non-zero offset (it gives the length and direction of the link)")
    return length, t / length


def _beam_rotation(direction: np.ndarray, bending_axis: np.ndarray | None,
                   parent_axis: np.ndarray | None) -> np.ndarray:
    """Rotation whose x is ``direction`` and whose y is the bending axis made perpendicular."""
    candidates = [bending_axis] if bending_axis is not None else []
    if bending_axis is None:
        if parent_axis is not None:
            candidates.append(parent_axis)
        candidates += list(np.eye(3)[np.argsort(np.abs(np.eye(3) @ direction))])
    for axis in candidates:
        y = axis - direction * float(axis @ direction)
        if np.linalg.norm(y) > 1e-6 * max(float(np.linalg.norm(axis)), 1e-300):
            y = y / np.linalg.norm(y)
            return np.column_stack((direction, y, np.cross(direction, y)))
    raise SpecError("bending_axis", None if bending_axis is None else bending_axis.tolist(),
                    "a direction not parallel to the link's axis")


def _relocate(chain: Chain, mode: MassMode, distribution: Distribution,
              link_mass: float) -> Chain:
    """The chain with the rigid link's mass in place of the beam's (``mode == "keep"``)."""
    if mode == "beam":
        return chain
    pieces = math.fsum(b.mass for b in chain.bodies if b.length > 0.0)
    scale = link_mass / pieces if distribution == "uniform" and pieces > 0 else 0.0
    bodies: list[Body] = []
    for b in chain.bodies:
        if b.length > 0.0:
            b = dataclasses.replace(b, mass=b.mass * scale,
                                    inertia=tuple(i * scale for i in b.inertia))  # type: ignore[arg-type]
        elif b.name == chain.tip_frame and distribution == "tip":
            b = dataclasses.replace(b, mass=b.mass + link_mass)
        bodies.append(b)
    return dataclasses.replace(chain, bodies=tuple(bodies))


def splice(robot_urdf: str | os.PathLike[str], link_name: str, flexible_link: FlexibleLink,
           *, through: str | None = None, bending_axis: Sequence[float] | None = None,
           mass: MassMode = "beam", distribution: Distribution = "uniform",
           keep_visuals: bool = False, prefix: str | None = None,
           package_dirs: Sequence[str | os.PathLike[str]] | None = None,
           continuous: Literal["revolute", "keep"] = "revolute") -> MountResult:
    """Replace a rigid link of a robot by a flexible link of the same length and direction.

    The link's span is the origin of the joint ``through`` that carries the rest of the robot:
    its length (m) becomes the beam's length (the spec is rebuilt with it) and its direction the
    beam's axis. The clamp is fixed to the link's frame. Every child joint of the link is hung
    on the flexible link where it sits along it, with its origin changed so that, undeformed,
    every downstream frame is exactly where it was: ``through`` (and any child at or beyond the
    link's end) on the tip frame; a child part-way along (a bracket, a second branch) on the
    rigid piece whose span holds its arc length s (its origin projected on the link's axis, m),
    so it moves with the deformed beam at s, an offset off the link's line kept relative to that
    piece; a child behind the clamp (s <= 0) stays on the rigid link.
    :attr:`MountResult.new_parents` says which body each one hangs on.

    Parameters
    ----------
    robot_urdf : str or os.PathLike
        The robot's URDF (path, or the XML text).
    link_name : str
        The rigid link to replace (it stays as the frame that holds the clamp).
    flexible_link : FlexibleLink
        The beam, segments, layout, payload (the payload sits at the tip, before the rest of the
        robot). Its length is replaced by the span (with a ``UserWarning`` when they differ).
    through : str, optional
        The child joint that ends the link (default: the only child joint, or the only movable).
    bending_axis : sequence of 3 float, optional
        Direction, in the link's frame, that becomes the beam's y axis (made perpendicular to
        the link's axis): a ``"vertical"`` link bends about it, a ``"lateral"`` one about
        x × y. Default: the axis of the joint that moves the link (a UR5 forearm bends in the
        plane its elbow moves it in), else the link frame's axis most perpendicular to the span.
    mass : {"beam", "keep"}
        ``"beam"``: the link's mass and inertia are replaced by the beam's; ``"keep"``: the beam's
        pieces are given the link's mass instead, placed as ``distribution`` says.
    distribution : {"uniform", "clamp", "tip"}
        With ``mass="keep"``: the link's mass spread along the beam in proportion to length
        (``"uniform"``, the pieces' inertia scaled with it), left on the link with its own
        inertia and centre of mass (``"clamp"``, the beam then massless), or lumped at the tip
        (``"tip"``). The payload ``tip_mass`` is added in every case.
    keep_visuals : bool
        Keep the rigid link's own visual and collision meshes (default: dropped; the beam is
        drawn instead).
    prefix : str, optional
        Prefix of every added name (default: the link's ``name_prefix``, else ``"flex_"``).
    package_dirs : sequence of path, optional
        Folders holding the ``package://`` packages (checked when given).
    continuous : {"revolute", "keep"}
        Write the robot's continuous joints as revolute joints without a bound (default; a
        FlexModel needs one angle per joint), or keep them (the file then loads in other tools
        but not in :func:`flexchain.load`).

    Returns
    -------
    MountResult
        With the mass accounting (``mass_before``, ``mass_after``, ``removed_mass``, ...).

    Raises
    ------
    SpecError
        Unknown link or joint, a zero span, bad ``mass``/``distribution``/``bending_axis``.
    NameClashError
        An added name is already used by the robot.
    URDFError
        Malformed or hostile XML, unprocessed xacro, a mesh not found in ``package_dirs``.
    """
    if mass not in ("beam", "keep"):
        raise SpecError("mass", mass, "'beam' or 'keep'")
    if distribution not in _DISTRIBUTIONS:
        raise SpecError("distribution", distribution, "one of " + ", ".join(_DISTRIBUTIONS))
    if not isinstance(flexible_link, FlexibleLink):
        raise SpecError("flexible_link", type(flexible_link).__name__, "a FlexibleLink")
    axis = None
    if bending_axis is not None:
        axis = np.asarray(bending_axis, dtype=float)
        if axis.shape != (3,) or not np.isfinite(axis).all() or not axis.any():
            raise SpecError("bending_axis", bending_axis, "3 finite numbers, not all zero")
    robot = _Robot(robot_urdf, package_dirs, continuous)
    link_el = robot.link(link_name, "link_name")
    end = _through(robot, link_name, through)
    length, direction = _span(end)
    parent_axis = None
    incoming = robot.parent_joint.get(link_name)
    if incoming is not None and incoming.get("type") != "fixed":
        axis_el = incoming.find("axis")
        parent_axis = (np.array(_triple(axis_el, "xyz")) if axis_el is not None
                       else np.array([1.0, 0.0, 0.0]))
    rotation = _beam_rotation(direction, axis, parent_axis)

    item, chosen = _prefixed(flexible_link, prefix)
    given_length = float(item.beam.length)
    if not math.isclose(given_length, length, rel_tol=1e-9):
        warnings.warn(f"splice: the flexible link's length {given_length:.6g} m is replaced by the "
                      f"span of {link_name!r}, {length:.6g} m (its downstream joint's offset)",
                      UserWarning, stacklevel=2)
    params = {**item.beam.parameters(), "length": length}
    item = dataclasses.replace(item, beam=Beam.from_parameters(params))
    mass_before = robot.mass()
    inertial = link_el.find("inertial")
    link_mass = _float_attr(None if inertial is None else inertial.find("mass"), "value", 0.0)
    chain = _relocate(discretize(item), mass, distribution, link_mass)
    removed = 0.0
    if inertial is not None and not (mass == "keep" and distribution == "clamp"):
        link_el.remove(inertial)
        removed = link_mass
    if not keep_visuals:
        for el in link_el.findall("visual") + link_el.findall("collision"):
            link_el.remove(el)

    root_body = _root_body(chain)
    mount_pose = pin.SE3(rotation, np.zeros(3))
    moved, hosts = [], []
    pieces = _pieces(chain)
    for joint in robot.child_joints.get(link_name, []):
        old = _origin(joint.find("origin"))
        host, start = _host(pieces, chain, float(old.translation @ direction), length)
        if host is None:
            continue                       # behind the clamp: stays on the rigid link
        _set_origin(joint, (mount_pose * pin.SE3(np.eye(3), start)).actInv(old))
        parent_el = joint.find("parent")
        assert parent_el is not None
        parent_el.set("link", host)
        moved.append(str(joint.get("name")))
        hosts.append(host)
    mount = _mount_joint(_mount_name(chosen, root_body), link_name, root_body, mount_pose)
    attributes = {"operation": "splice", "link": link_name, "prefix": chosen,
                  "root_link": root_body, "through": str(end.get("name")), "mass": mass}
    if mass == "keep":
        attributes["distribution"] = distribution
    added = _insert(robot, _fragment(chain), mount, attributes)
    beam_mass, payload = _masses(chain)
    if mass == "keep" and distribution == "tip":
        payload -= link_mass          # the payload proper; the link's mass is stated apart
    return MountResult(
        urdf=_text(robot.root), operation="splice", link=link_name, prefix=chosen,
        root_link=root_body, tip_frame=chain.tip_frame, elastic_joints=_elastic(chain),
        added_names=added, reparented_joints=tuple(moved), new_parents=tuple(hosts),
        length=length, direction=tuple(float(c) for c in direction),  # type: ignore[arg-type]
        mass_before=mass_before, mass_after=robot.mass(), beam_mass=beam_mass,
        payload_mass=payload, removed_mass=removed, mass_mode=mass,
        distribution=distribution if mass == "keep" else None,
        converted_joints=robot.converted, given_length=given_length)
