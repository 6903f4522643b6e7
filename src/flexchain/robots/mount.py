"""Flexible links in existing robots: mount one under any link, or splice one in place of a link.

:func:`attach` adds a flexible link below any link of a robot's URDF at a given pose;
:func:`splice` replaces a rigid link (a UR5's forearm, say) by a flexible one of the same length
and direction, found from the joint that carries the rest of the robot, and hangs everything
downstream on the deformed end. Both read robot URDFs as they come (xacro output, ``package://``
and relative mesh paths, mimic joints — kept in the file; :func:`flexchain.load` treats them as
independent and warns, see :mod:`flexchain.model.mimic` — fixed joints, branching trees), with the
same hardened parser as :mod:`flexchain.io.urdf_read`, and return a :class:`MountResult`: the
combined URDF text, which :func:`flexchain.load` turns into a :class:`~flexchain.FlexModel` whose
actuated coordinates are the robot's own joints, plus an account of every name added and of the
mass.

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
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
import pinocchio as pin
from lxml import etree

from flexchain.chain import discretize
from flexchain.chain.chain import Body, Chain
from flexchain.description.beam import Beam
from flexchain.description.link import FlexibleLink
from flexchain.errors import InputShapeError, SpecError
from flexchain.limits import Limits
from flexchain.robots.fragment import (
    DEFAULT_PREFIX,
    as_chain,
    chain_masses,
    chain_pieces,
    chain_root,
    elastic_names,
    fragment_xml,
    host_body,
    prefixed,
    root_to_tip,
)
from flexchain.robots.mount_result import Distribution, MassMode, MountResult
from flexchain.robots.robot_tree import (
    RobotTree,
    as_pose,
    float_attr,
    insert_fragment,
    joint_origin,
    mount_joint,
    mount_name,
    robot_names,
    set_origin,
    tree_text,
    triple_attr,
)
from flexchain.validation import vector

__all__ = ["MountResult", "attach", "splice", "link_span", "robot_names", "DEFAULT_PREFIX"]

_DISTRIBUTIONS = ("clamp", "uniform", "tip")


def attach(robot_urdf: str | os.PathLike[str], parent_link: str, flexible_link: Any,
           origin: Any = None, *, prefix: str | None = None,
           package_dirs: Sequence[str | os.PathLike[str]] | None = None,
           continuous: Literal["revolute", "keep"] = "revolute",
           limits: Limits | None = None) -> MountResult:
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
    limits : Limits, optional
        Work limits; ``max_input_bytes`` caps the robot file's size, bytes (default 32 MiB).

    Returns
    -------
    MountResult

    Raises
    ------
    SpecError
        Unknown ``parent_link``, a bad ``origin`` or an empty prefix.
    NameClashError
        An added name is already used by the robot, or used twice by what is mounted.
    URDFError
        Malformed or hostile XML, unprocessed xacro, a mesh not found in ``package_dirs``, a
        robot that :func:`flexchain.load` would refuse (two links or joints of one name, a
        negative mass, a non-physical inertia, not one tree), a file larger than
        ``limits.max_input_bytes``.
    """
    robot = RobotTree(robot_urdf, package_dirs, continuous, limits)
    robot.link(parent_link, "parent_link")
    pose = as_pose(origin)
    item, chosen = prefixed(flexible_link, prefix)
    chain = as_chain(item)
    root_body = chain_root(chain)
    mass_before = robot.mass()
    mount = mount_joint(mount_name(chosen, root_body), parent_link, root_body, pose)
    added = insert_fragment(robot, fragment_xml(chain), mount,
                    {"operation": "attach", "link": parent_link, "prefix": chosen,
                     "root_link": root_body})
    beam_mass, payload = chain_masses(chain)
    tip = root_to_tip(chain)
    length = float(np.linalg.norm(tip))
    direction = pose.rotation @ (tip / length if length > 0 else np.array([1.0, 0.0, 0.0]))
    return MountResult(
        urdf=tree_text(robot.root), operation="attach", link=parent_link, prefix=chosen,
        root_link=root_body, tip_frame=chain.tip_frame, elastic_joints=elastic_names(chain),
        added_names=added, reparented_joints=(), length=length,
        direction=tuple(float(c) for c in direction),  # type: ignore[arg-type]
        mass_before=mass_before, mass_after=robot.mass(), beam_mass=beam_mass,
        payload_mass=payload, removed_mass=0.0, mass_mode="added",
        converted_joints=robot.converted)


def link_span(robot_urdf: str | os.PathLike[str], link_name: str,
              through: str | None = None) -> tuple[float, np.ndarray, str]:
    """Length (m), direction (unit vector in the link's frame) and the joint that define a link.

    The span of a link is the origin of the joint that carries the rest of the robot
    (``through``: by default the link's only child joint, or its only movable one).
    """
    robot = RobotTree(robot_urdf, None)
    joint = _through(robot, link_name, through)
    length, direction = _span(joint)
    return length, direction, str(joint.get("name"))


def _through(robot: RobotTree, link_name: str, through: str | None) -> etree._Element:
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
    t = joint_origin(joint.find("origin")).translation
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
           continuous: Literal["revolute", "keep"] = "revolute",
           limits: Limits | None = None) -> MountResult:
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
    limits : Limits, optional
        Work limits; ``max_input_bytes`` caps the robot file's size, bytes (default 32 MiB).

    Returns
    -------
    MountResult
        With the mass accounting (``mass_before``, ``mass_after``, ``removed_mass``, ...).

    Raises
    ------
    SpecError
        Unknown link or joint, a zero span, bad ``mass``/``distribution``/``bending_axis``.
    NameClashError
        An added name is already used by the robot, or used twice by what is mounted.
    URDFError
        Malformed or hostile XML, unprocessed xacro, a mesh not found in ``package_dirs``, a
        robot that :func:`flexchain.load` would refuse (two links or joints of one name, a
        negative mass, a non-physical inertia, not one tree), a file larger than
        ``limits.max_input_bytes``.
    """
    if mass not in ("beam", "keep"):
        raise SpecError("mass", mass, "'beam' or 'keep'")
    if distribution not in _DISTRIBUTIONS:
        raise SpecError("distribution", distribution, "one of " + ", ".join(_DISTRIBUTIONS))
    if not isinstance(flexible_link, FlexibleLink):
        raise SpecError("flexible_link", type(flexible_link).__name__, "a FlexibleLink")
    axis = None
    if bending_axis is not None:
        try:
            axis = vector("bending_axis", bending_axis, 3, "m")
        except InputShapeError:
            axis = np.zeros(3)
        if not axis.any():
            raise SpecError("bending_axis", bending_axis, "3 finite numbers, not all zero")
    robot = RobotTree(robot_urdf, package_dirs, continuous, limits)
    link_el = robot.link(link_name, "link_name")
    end = _through(robot, link_name, through)
    length, direction = _span(end)
    parent_axis = None
    incoming = robot.parent_joint.get(link_name)
    if incoming is not None and incoming.get("type") != "fixed":
        axis_el = incoming.find("axis")
        parent_axis = (np.array(triple_attr(axis_el, "xyz")) if axis_el is not None
                       else np.array([1.0, 0.0, 0.0]))
    rotation = _beam_rotation(direction, axis, parent_axis)

    item, chosen = prefixed(flexible_link, prefix)
    given_length = float(item.beam.length)
    if not math.isclose(given_length, length, rel_tol=1e-9):
        warnings.warn(f"splice: the flexible link's length {given_length:.6g} m is replaced by the "
                      f"span of {link_name!r}, {length:.6g} m (its downstream joint's offset)",
                      UserWarning, stacklevel=2)
    params = {**item.beam.parameters(), "length": length}
    item = dataclasses.replace(item, beam=Beam.from_parameters(params))
    mass_before = robot.mass()
    inertial = link_el.find("inertial")
    link_mass = float_attr(None if inertial is None else inertial.find("mass"), "value", 0.0)
    chain = _relocate(discretize(item), mass, distribution, link_mass)
    removed = 0.0
    if inertial is not None and not (mass == "keep" and distribution == "clamp"):
        link_el.remove(inertial)
        removed = link_mass
    if not keep_visuals:
        for el in link_el.findall("visual") + link_el.findall("collision"):
            link_el.remove(el)

    root_body = chain_root(chain)
    mount_pose = pin.SE3(rotation, np.zeros(3))
    moved, hosts = [], []
    pieces = chain_pieces(chain)
    for joint in robot.child_joints.get(link_name, []):
        old = joint_origin(joint.find("origin"))
        host, start = host_body(pieces, chain, float(old.translation @ direction), length)
        if host is None:
            continue                       # behind the clamp: stays on the rigid link
        set_origin(joint, (mount_pose * pin.SE3(np.eye(3), start)).actInv(old))
        parent_el = joint.find("parent")
        assert parent_el is not None
        parent_el.set("link", host)
        moved.append(str(joint.get("name")))
        hosts.append(host)
    mount = mount_joint(mount_name(chosen, root_body), link_name, root_body, mount_pose)
    attributes = {"operation": "splice", "link": link_name, "prefix": chosen,
                  "root_link": root_body, "through": str(end.get("name")), "mass": mass}
    if mass == "keep":
        attributes["distribution"] = distribution
    added = insert_fragment(robot, fragment_xml(chain, tuple(hosts)), mount, attributes)
    beam_mass, payload = chain_masses(chain)
    if mass == "keep" and distribution == "tip":
        payload -= link_mass          # the payload proper; the link's mass is stated apart
    return MountResult(
        urdf=tree_text(robot.root), operation="splice", link=link_name, prefix=chosen,
        root_link=root_body, tip_frame=chain.tip_frame, elastic_joints=elastic_names(chain),
        added_names=added, reparented_joints=tuple(moved), new_parents=tuple(hosts),
        length=length, direction=tuple(float(c) for c in direction),  # type: ignore[arg-type]
        mass_before=mass_before, mass_after=robot.mass(), beam_mass=beam_mass,
        payload_mass=payload, removed_mass=removed, mass_mode=mass,
        distribution=distribution if mass == "keep" else None,
        converted_joints=robot.converted, given_length=given_length)
