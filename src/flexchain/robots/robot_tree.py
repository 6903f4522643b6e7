"""A robot's URDF tree for surgery: its links and joints, poses, mesh paths, inserted fragments.

The robot is read with the hardened parser of :mod:`flexchain.io.urdf_read`; lengths in m,
angles in rad.
"""

from __future__ import annotations

import math
import os
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from lxml import etree

from flexchain.errors import NameClashError, SpecError, URDFError
from flexchain.io.urdf_read import check_tree, is_xml_text, link_masses, parse_xml, urdf_text
from flexchain.io.urdf_write import format_number
from flexchain.limits import Limits
from flexchain.validation import file_path

__all__ = ["RobotTree", "CONTINUOUS_LIMIT", "robot_names", "float_attr", "joint_origin",
           "triple_attr", "set_origin", "as_pose", "insert_fragment", "mount_name", "mount_joint",
           "tree_text"]


_MESH_SCHEMES = ("package://", "file://", "http://", "https://", "model://")


class RobotTree:
    """The robot's XML tree and the maps between its links and joints.

    The robot is checked as :func:`flexchain.load` would check it: one tree, every link and
    joint named once, masses >= 0 kg and inertias positive semi-definite (kg·m²), so that what
    is mounted in it can be loaded; a file larger than ``limits.max_input_bytes`` is refused
    before it is read.
    """

    def __init__(self, source: str | os.PathLike[str],
                 package_dirs: Sequence[str | os.PathLike[str]] | None,
                 continuous: str = "keep", limits: Limits | None = None) -> None:
        if continuous not in ("revolute", "keep"):
            raise SpecError("continuous", continuous, "'revolute' or 'keep'")
        text = urdf_text(source, limits)
        self.root = parse_xml(text)
        # xacro output keeps the xacro namespace and often commented-out macros: only elements
        # in that namespace are unprocessed xacro
        if any(el.prefix == "xacro" for el in self.root.iter() if isinstance(el.tag, str)):
            raise URDFError("the robot file holds xacro macros; run xacro on it first and pass "
                            "the generated URDF")
        where = "the robot URDF" if is_xml_text(source) else f"the robot URDF {str(source)!r}"
        check_tree(self.root, where)
        link_masses(self.root)
        base = None
        if not is_xml_text(source):
            base = Path(source).resolve().parent
        if package_dirs is None:
            package_dirs = ()
        elif isinstance(package_dirs, (str, os.PathLike)):
            package_dirs = (package_dirs,)
        elif not isinstance(package_dirs, (list, tuple)):
            raise SpecError("package_dirs", package_dirs, "None or a list of folder paths")
        self.package_dirs = tuple(str(file_path("package_dirs", d)) for d in package_dirs)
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
        if not isinstance(name, str) or name not in self.links:
            raise SpecError(field, name, f"a link of the robot ({len(self.links)} links: "
                            f"{', '.join(sorted(self.links)[:12])}"
                            f"{', ...' if len(self.links) > 12 else ''})")
        return self.links[name]

    def mass(self) -> float:
        return math.fsum(float_attr(el.find("inertial/mass"), "value", 0.0)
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


def float_attr(el: etree._Element | None, attr: str, default: float) -> float:
    """Attribute ``attr`` of ``el`` as a finite float (``default`` when absent)."""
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


def joint_origin(el: etree._Element | None) -> pin.SE3:
    """The pose of an ``<origin>`` element (xyz in m, rpy in rad; identity if none)."""
    if el is None:
        return pin.SE3.Identity()
    xyz = triple_attr(el, "xyz")
    rpy = triple_attr(el, "rpy")
    return pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.array(xyz))


def triple_attr(el: etree._Element, attr: str) -> tuple[float, float, float]:
    """Attribute ``attr`` of an ``<origin>`` as three finite floats (m or rad)."""
    raw = el.get(attr, "0 0 0").split()
    try:
        values = tuple(float(v) for v in raw)
    except ValueError:
        raise URDFError(f"<origin {attr}={el.get(attr)!r}> is not three numbers") from None
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise URDFError(f"<origin {attr}={el.get(attr)!r}> is not three finite numbers")
    return values


def set_origin(joint: etree._Element, pose: pin.SE3) -> None:
    """Write ``pose`` into the ``<origin>`` of ``joint`` (xyz in m, rpy in rad)."""
    el = joint.find("origin")
    if el is None:
        el = etree.SubElement(joint, "origin")
    rpy = pin.rpy.matrixToRpy(pose.rotation)
    el.set("xyz", " ".join(format_number(v) for v in pose.translation))
    el.set("rpy", " ".join(format_number(v) for v in rpy))


def as_pose(value: Any) -> pin.SE3:
    """A mounting pose from None, a pin.SE3, a 4×4 matrix or (xyz, rpy) (m, rad)."""
    valid = "None, a pinocchio.SE3, a 4x4 homogeneous matrix or (xyz, rpy) in m and rad"
    if value is None:
        return pin.SE3.Identity()
    if isinstance(value, pin.SE3):
        return pin.SE3(value)
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise SpecError("origin", value, valid) from None
    if a.shape == (4, 4) and np.isfinite(a).all():
        rot = a[:3, :3]
        if np.allclose(rot @ rot.T, np.eye(3), atol=1e-9) and np.linalg.det(rot) > 0 \
                and np.allclose(a[3], (0, 0, 0, 1)):
            return pin.SE3(rot, a[:3, 3].copy())
    if a.shape == (2, 3) and np.isfinite(a).all():
        return pin.SE3(pin.rpy.rpyToMatrix(*a[1]), a[0].copy())
    raise SpecError("origin", value, valid)


def insert_fragment(robot: RobotTree, fragment: etree._Element, mount: etree._Element,
            attributes: dict[str, str]) -> tuple[str, ...]:
    """Add the fragment's materials, links, joints, springs and metadata, and the mount joint."""
    existing = _names(robot.root)
    own = _names(fragment)
    for kind in ("link", "joint"):
        counts = Counter(str(el.get("name")) for el in fragment.iter(kind))
        twice = sorted(n for n, c in counts.items() if c > 1)
        if twice:
            raise NameClashError(f"what is mounted has two {kind}s named {twice[0]!r}; give "
                                 f"every {kind} of it a name of its own")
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


def mount_name(prefix: str, root_body: str) -> str:
    """``{prefix}mount``; a Chain (no prefix of its own) names it after its root body."""
    return f"{prefix}mount" if prefix else f"{root_body}_mount"


def mount_joint(name: str, parent: str, child: str, pose: pin.SE3) -> etree._Element:
    """A fixed joint from ``parent`` to ``child`` at ``pose`` (m, rad)."""
    joint = etree.Element("joint", name=name, type="fixed")
    etree.SubElement(joint, "parent", link=parent)
    etree.SubElement(joint, "child", link=child)
    set_origin(joint, pose)
    return joint


def tree_text(root: etree._Element) -> str:
    """The URDF text of ``root``, indented, with an XML declaration."""
    etree.indent(root, space="  ")
    return '<?xml version="1.0"?>\n' + etree.tostring(root, encoding="unicode") + "\n"
