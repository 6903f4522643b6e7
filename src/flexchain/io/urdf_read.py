"""Reading a flexchain URDF back: springs, damping, masses and metadata, with a hardened parser.

The parser refuses DTDs and entity declarations outright (so neither "billion laughs" entity
expansion nor external entities pointing at local files can do anything), never touches the
network and never loads external files.
"""

from __future__ import annotations

import io
import math
import os
import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from lxml import etree

from flexchain.chain.memory import data_bytes, max_dofs, memory_budget
from flexchain.description.link import FlexibleLink
from flexchain.errors import ModelTooLargeError, URDFError
from flexchain.io.urdf_metadata import arm_spec, check_metadata, link_spec
from flexchain.io.urdf_source import (
    URDFNotFoundError,
    check_input_size,
    check_path,
    head,
    is_xml_text,
    urdf_text,
)
from flexchain.limits import Limits

__all__ = ["UrdfInfo", "read_urdf", "urdf_text", "count_movable_joints", "check_tree",
           "check_input_size", "link_masses", "is_xml_text", "URDFNotFoundError"]

_MOVABLE = {"revolute", "prismatic"}
_UNSUPPORTED = {"continuous", "floating", "planar"}
_DTD = re.compile(rb"<!\s*(DOCTYPE|ENTITY)", re.IGNORECASE)


@dataclass(frozen=True)
class UrdfInfo:
    """What flexchain reads from a URDF besides what Pinocchio parses (SI units).

    Attributes
    ----------
    text : str
        The URDF text.
    movable_joints : tuple of str
        Names of revolute/prismatic joints, in document order.
    stiffness, reference : dict
        Spring stiffness (N·m/rad) and reference angle (rad) of every elastic joint.
    damping : dict
        ``<dynamics damping>`` of every movable joint, N·m·s/rad (0 when absent).
    masses : dict
        Mass of every link that has an ``<inertial>``, kg; in a file written with
        ``gazebo=True`` the plain spec's masses (the recorded point masses given back).
    tip_frame : str or None
        The tip frame recorded in the metadata.
    links : tuple of FlexibleLink
        The specs recorded in the metadata (empty for a hand-written URDF).
    version : str or None
        flexchain version that wrote the file.
    leaf_links : tuple of str
        Links that are no joint's parent.
    arm : Arm or None
        The arm spec recorded in the metadata (None for a single link).
    armature : dict
        Reflected rotor inertia of every driven joint of an arm, kg·m².
    """

    text: str
    movable_joints: tuple[str, ...]
    stiffness: dict[str, float]
    reference: dict[str, float]
    damping: dict[str, float]
    masses: dict[str, float]
    tip_frame: str | None
    links: tuple[FlexibleLink, ...] = field(default=())
    version: str | None = None
    leaf_links: tuple[str, ...] = field(default=())
    arm: Any = None
    armature: dict[str, float] = field(default_factory=dict)


def _check_size(source: str | os.PathLike[str], max_memory: int | None) -> None:
    """Refuse, while streaming and before any tree is built, a URDF too large to load."""
    budget, limit = memory_budget(max_memory)
    largest = max_dofs(budget)
    count = count_movable_joints(source, stop_after=largest)
    if count > largest:
        raise ModelTooLargeError(count, data_bytes(count), budget, max_dofs(budget), limit,
                                 at_least=True)


def parse_xml(text: str) -> etree._Element:
    raw = text.encode("utf-8")
    if _DTD.search(raw):
        raise URDFError("the URDF contains a DTD or an entity declaration (<!DOCTYPE / <!ENTITY); "
                        "flexchain refuses them, as they can expand without bound or read local "
                        "files")
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False,
                             dtd_validation=False, huge_tree=False, remove_comments=True)
    try:
        root = etree.fromstring(raw, parser)
    except etree.XMLSyntaxError as exc:
        raise URDFError(f"malformed URDF XML: {exc}") from None
    if root.tag != "robot":
        raise URDFError(f"not a URDF: the root element is <{root.tag}>, expected <robot>")
    return root


def _names_list(names: list[str], most: int = 6) -> str:
    shown = ", ".join(repr(n) for n in names[:most])
    return shown + (f" and {len(names) - most} more" if len(names) > most else "")


def _duplicate(names: list[str]) -> str | None:
    seen: set[str] = set()
    for name in names:
        if name in seen:
            return name
        seen.add(name)
    return None


def check_tree(root: etree._Element, where: str = "the URDF") -> str:
    """Refuse a URDF whose links and joints are not one tree; return the root link's name.

    URDF allows one root: several trees must hang from a common link (a ``world`` link with
    fixed joints to each, say), and every link must be reached from the root. urdfdom and
    Pinocchio refuse several roots with a message that names no joint, and Pinocchio quietly
    drops a cycle or a link with two parents (``check_urdf`` accepts both), so all are
    refused here, naming the links and joints.

    ``where`` names the document in the messages (a file's path, say).

    Raises
    ------
    URDFError
        No link at all, two links or two joints of one name, a joint without
        ``<parent>``/``<child>`` or naming a link that does not exist, a link with two parent
        joints, no root or several roots, links in a cycle.
    """
    links = [str(el.get("name")) for el in root.findall("link")]
    if not links:
        raise URDFError(f"{where} (robot {root.get('name')!r}) has no <link> element: a URDF "
                        "needs at least one link (its root); is it the file you meant?")
    for kind, names in (("link", links), ("joint", [str(el.get("name"))
                                                    for el in root.findall("joint")])):
        twice = _duplicate(names)
        if twice is not None:
            raise URDFError(f"{where} has two {kind}s named {twice!r}: every {kind} of a URDF "
                            "needs a name of its own; rename one of them")
    known = set(links)
    parent_of: dict[str, str] = {}
    children: dict[str, list[str]] = {}
    for joint in root.findall("joint"):
        name = str(joint.get("name"))
        ends = []
        for tag in ("parent", "child"):
            el = joint.find(tag)
            if el is None or el.get("link") is None:
                raise URDFError(f"joint {name!r} has no <{tag} link=...>")
            link = str(el.get("link"))
            if link not in known:
                raise URDFError(f"joint {name!r} names {tag} link {link!r}, which is not a "
                                "link of the URDF")
            ends.append(link)
        parent, child = ends
        if child in parent_of:
            raise URDFError(f"link {child!r} is the child of two joints, {parent_of[child]!r} "
                            f"and {name!r}; a URDF is a tree (a link has one parent joint)")
        parent_of[child] = name
        children.setdefault(parent, []).append(child)
    roots = [lk for lk in links if lk not in parent_of]
    if len(roots) > 1:
        raise URDFError(f"the URDF has {len(roots)} root links, {_names_list(roots)}: a URDF is "
                        "one tree; hang the others from one link with fixed joints (e.g. a "
                        "'world' link), or remove frames that no joint connects")
    reached: set[str] = set()
    todo = roots[:]
    while todo:
        link = todo.pop()
        reached.add(link)
        todo.extend(children.get(link, ()))
    if len(reached) != len(links):
        lost = [lk for lk in links if lk not in reached]
        raise URDFError(f"links {_names_list(lost)} form a cycle of joints" +
                        (f", not reached from the root link {roots[0]!r}" if roots else
                         " (the URDF has no root link)"))
    return roots[0]


def parse_float(value: str | None, what: str, default: float | None = None) -> float:
    if value is None:
        if default is None:
            raise URDFError(f"{what} is missing")
        return default
    try:
        x = float(value)
    except ValueError:
        raise URDFError(f"{what} = {value!r} is not a number") from None
    if not math.isfinite(x):
        raise URDFError(f"{what} = {value!r} is not finite")
    return x


def count_movable_joints(source: str | os.PathLike[str] | bytes,
                         stop_after: int | None = None) -> int:
    """Count the revolute and prismatic joints of a URDF while streaming it (lxml iterparse).

    Memory stays small whatever the file's size: each element is dropped once seen, and no tree
    is built. Used to refuse a model too large to load before reading the file into memory.

    Parameters
    ----------
    source : str, os.PathLike or bytes
        A path, or the XML itself (``str`` starting with ``<``, or ``bytes``).
    stop_after : int, optional
        Stop reading as soon as more than this many joints were seen (the count returned is
        then ``stop_after + 1``): enough to refuse a file too large without reading all of it.
    """
    if isinstance(source, bytes):
        stream: Any = io.BytesIO(source)
    elif is_xml_text(source):
        stream = io.BytesIO(str(source).lstrip("\ufeff").encode("utf-8"))
    else:
        stream = os.fspath(source)
    count = 0
    try:
        for _, el in etree.iterparse(stream, events=("end",), resolve_entities=False,
                                     no_network=True, load_dtd=False, huge_tree=False):
            if el.tag == "joint" and el.get("type") in _MOVABLE:
                count += 1
                if stop_after is not None and count > stop_after:
                    break
            parent = el.getparent()
            if parent is not None and parent.getparent() is None:   # a child of <robot>
                el.clear()                         # keep memory flat: drop what was seen
                while el.getprevious() is not None:
                    del parent[0]
    except etree.XMLSyntaxError as exc:
        raise URDFError(f"malformed URDF XML: {exc}") from None
    return count


def read_urdf(source: str | os.PathLike[str], max_memory: int | None = None, *,
              limits: Limits | None = None) -> UrdfInfo:
    """Read springs, damping, masses and flexchain metadata from a URDF.

    A file (or text) larger than ``limits.max_input_bytes`` is refused before it is read. Then,
    before the file is read into memory, its movable joints are counted while streaming, and a
    model whose Pinocchio ``Data`` would not fit is refused (see :mod:`flexchain.chain.memory`).

    Parameters
    ----------
    source : str or os.PathLike
        A path, or a string holding the XML.
    max_memory : int, optional
        Memory budget for the model, bytes (default: what the process may still allocate).
    limits : Limits, optional
        Work limits; ``max_input_bytes`` caps the size of the URDF, bytes (default 32 MiB).

    Returns
    -------
    UrdfInfo

    Raises
    ------
    URDFError
        An empty or oversized file or text, malformed or hostile XML, no link, two links or
        joints of one name, unsupported joint types, a spring on a joint that does not
        exist or is not movable, two springs on one joint, a negative stiffness, mass or
        inertia, metadata that disagrees with the springs, or no springs at all.
    ModelTooLargeError
        The model would not fit in memory (found while streaming, before reading the file).
    """
    where = "the URDF text"
    if is_xml_text(source):
        check_input_size(source, limits)
        if not _DTD.search(str(source).encode("utf-8")):
            _check_size(source, max_memory)
    else:
        where = f"the URDF file {str(check_path(source, limits))!r}"
        if not _DTD.search(head(source)):    # a DTD is refused by parse_xml, unread
            _check_size(source, max_memory)
    text = urdf_text(source, limits)
    root = parse_xml(text)
    check_tree(root, where)

    movable: list[str] = []
    damping: dict[str, float] = {}
    children: set[str] = set()
    parents: set[str] = set()
    for joint in root.findall("joint"):
        name, jtype = joint.get("name"), joint.get("type")
        child, parent = joint.find("child"), joint.find("parent")
        if child is not None:
            children.add(child.get("link", ""))
        if parent is not None:
            parents.add(parent.get("link", ""))
        if jtype in _UNSUPPORTED:
            hint = ("; flexchain.attach and flexchain.splice write continuous joints as "
                    "revolute joints without a bound" if jtype == "continuous" else "")
            raise URDFError(f"joint {name!r} has type {jtype!r}; flexchain models support "
                            f"revolute, prismatic and fixed joints{hint}")
        if jtype in _MOVABLE:
            movable.append(str(name))
            dyn = joint.find("dynamics")
            damping[str(name)] = parse_float(None if dyn is None else dyn.get("damping"),
                                        f"joint {name!r} damping", 0.0)
            if damping[str(name)] < 0:
                raise URDFError(f"joint {name!r} damping = {damping[str(name)]} is negative")

    stiffness: dict[str, float] = {}
    reference: dict[str, float] = {}
    for gz in root.findall("gazebo"):
        ref = gz.get("reference")
        k_el = gz.find("springStiffness")
        if ref is None or k_el is None:
            continue
        if ref not in damping:
            raise URDFError(f"<gazebo reference={ref!r}> gives a spring to a joint that is not a "
                            "revolute or prismatic joint of this URDF")
        if ref in stiffness:
            raise URDFError(f"joint {ref!r} has two <gazebo><springStiffness> entries; give "
                            "each joint one spring")
        k = parse_float(k_el.text, f"springStiffness of joint {ref!r}")
        if k < 0:
            raise URDFError(f"springStiffness of joint {ref!r} = {k} is negative; expected >= 0")
        ref_el = gz.find("springReference")
        stiffness[ref] = k
        reference[ref] = parse_float(None if ref_el is None else ref_el.text,
                                f"springReference of joint {ref!r}", 0.0)
    if not stiffness and root.find("flexchain/arm") is None:   # an arm may be all rigid
        raise URDFError("the URDF has no flexchain springs: no joint has a "
                        "<gazebo reference=\"JOINT\"><springStiffness> element (is this a "
                        "flexchain URDF?)")

    masses = link_masses(root)
    links = root.findall("link")
    _undo_point_masses(root, masses)
    leaves = tuple(str(lk.get("name")) for lk in links
                   if lk.get("name") in children and lk.get("name") not in parents)

    # A robot with flexible links mounted in it (flexchain.robots.mount) has one block per link; the
    # last block's tip frame (the link mounted last) is the default tip.
    metas = root.findall("flexchain")
    tip_frame = None if not metas else metas[-1].get("tip_frame")
    specs = tuple(link_spec(el) for meta in metas for el in meta.findall("flexible_link"))
    arm_metas = [meta for meta in metas if meta.find("arm") is not None]
    arm = None
    if arm_metas:
        arm_meta = arm_metas[-1]
        arm = arm_spec(arm_meta.find("arm"),
                        tuple(link_spec(el) for el in arm_meta.findall("flexible_link")))
    armature = {} if arm is None else {j.name: j.armature for j in arm.joints}
    check_metadata(specs, arm, stiffness, movable)
    return UrdfInfo(text=text, movable_joints=tuple(movable), stiffness=stiffness,
                    reference=reference, damping=damping, masses=masses, tip_frame=tip_frame,
                    links=specs, version=None if not metas else metas[0].get("version"),
                    leaf_links=leaves, arm=arm, armature=armature)


def _undo_point_masses(root: etree._Element, masses: dict[str, float]) -> None:
    """Give back the point masses ``urdf_string(gazebo=True)`` moved (kg), as recorded.

    The file's dynamics are those of the plain spec (the moves change no M(q) or gravity
    torque); the masses reported are the plain spec's, so a beam piece's mass is m·l again.
    """
    for meta in root.findall("flexchain"):
        for el in meta.findall("gazebo_point_mass"):
            source, target = str(el.get("from")), str(el.get("to"))
            delta = parse_float(el.get("mass"), "mass of a <gazebo_point_mass>")
            if source not in masses or target not in masses or not 0 < delta <= masses[target]:
                raise URDFError(f"<gazebo_point_mass from={source!r} to={target!r} "
                                f"mass={delta!r}> does not match the links' masses; fix or "
                                "remove it")
            masses[source] += delta
            masses[target] = masses[target] - delta if masses[target] - delta > 1e-15 * delta \
                else 0.0


_INERTIA_KEYS = ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")


def link_masses(root: etree._Element) -> dict[str, float]:
    """The mass (kg) of every link that has an ``<inertial><mass>``, each checked.

    Raises
    ------
    URDFError
        A mass that is not a finite number >= 0, or an ``<inertia>`` (kg·m²) that is not
        finite or not positive semi-definite, naming the link.
    """
    masses: dict[str, float] = {}
    for link in root.findall("link"):
        mass_el = link.find("inertial/mass")
        if mass_el is not None:
            name = str(link.get("name"))
            mass = parse_float(mass_el.get("value"), f"mass of link {name!r}")
            if mass < 0.0:
                raise URDFError(f"mass of link {name!r} = {mass!r} kg is negative; expected >= 0")
            masses[name] = mass
            _check_inertia(name, link.find("inertial/inertia"), mass)
    return masses


#: Below this radius of gyration (m) an inertia is round-off of the file's numbers, not a body:
#: a negative eigenvalue smaller than mass × this² is accepted (iCub's point-mass head has an
#: off-diagonal 2.4e-35 kg·m²).
INERTIA_NOISE_RADIUS = 1e-9


def _check_inertia(link: str, el: etree._Element | None, mass: float) -> None:
    """Refuse an ``<inertia>`` that is not symmetric positive semi-definite (kg·m²), beyond
    a relative round-off of 1e-12 and an absolute one of mass × :data:`INERTIA_NOISE_RADIUS`².

    The triangle inequality (each principal moment at most the sum of the other two) is not
    required here, unlike for the inertias given to the constructors: robot files ship
    inertias that break it by up to a factor of two (example-robot-data has 51 such links).
    """
    if el is None:
        return
    v = {k: parse_float(el.get(k), f"inertia {k} of link {link!r}", 0.0) for k in _INERTIA_KEYS}
    matrix = np.array([[v["ixx"], v["ixy"], v["ixz"]],
                       [v["ixy"], v["iyy"], v["iyz"]],
                       [v["ixz"], v["iyz"], v["izz"]]])
    eig = np.linalg.eigvalsh(matrix)
    scale = float(np.abs(matrix).max())
    if eig[0] < -max(1e-12 * scale, mass * INERTIA_NOISE_RADIUS**2):
        raise URDFError(f"inertia of link {link!r} (ixx={v['ixx']!r}, iyy={v['iyy']!r}, "
                        f"izz={v['izz']!r}, ixy={v['ixy']!r}, ixz={v['ixz']!r}, "
                        f"iyz={v['iyz']!r} kg·m²) is not positive semi-definite: smallest "
                        f"eigenvalue {eig[0]:.6g} kg·m²")
