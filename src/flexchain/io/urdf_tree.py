"""A :class:`~flexchain.chain.chain.Chain` read back from a flexchain URDF, for the exporters.

Uses flexchain's hardened reader (:func:`flexchain.io.urdf_read.read_urdf`: no DTDs, no entities, no
network) for the springs, dampers and metadata, and reads the links' inertials, visuals and the
joints' placements from the same parsed document. SI units.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from flexchain.chain.chain import Body, Chain, Joint, Visual
from flexchain.chain.tree import rpy_matrix
from flexchain.errors import SpecError, URDFError
from flexchain.io.urdf_read import parse_float, parse_xml, read_urdf, urdf_text
from flexchain.limits import Limits

__all__ = ["chain_from_urdf", "unexported_features"]


def _vec(text: str | None, what: str) -> tuple[float, float, float]:
    if text is None:
        return (0.0, 0.0, 0.0)
    parts = text.split()
    if len(parts) != 3:
        raise URDFError(f"{what} = {text!r} is not three numbers")
    x, y, z = (parse_float(p, what) for p in parts)
    return (x, y, z)


def _origin(el: Any, what: str) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    origin = el.find("origin")
    if origin is None:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    return (_vec(origin.get("xyz"), f"{what} origin xyz"),
            _vec(origin.get("rpy"), f"{what} origin rpy"))


def _visual(el: Any, name: str, collision: bool) -> Visual | None:
    geo = el.find("geometry")
    if geo is None or len(geo) == 0:
        return None
    shape = geo[0]
    xyz, rpy = _origin(el, f"visual of link {name!r}")
    mat = el.find("material")
    material = mat.get("name", "flexchain_beam") if mat is not None else "flexchain_beam"
    if shape.tag == "box":
        size: tuple[float, ...] = _vec(shape.get("size"), f"box of link {name!r}")
    elif shape.tag == "cylinder":
        size = (parse_float(shape.get("radius"), f"cylinder radius of link {name!r}"),
                parse_float(shape.get("length"), f"cylinder length of link {name!r}"))
    elif shape.tag == "sphere":
        size = (parse_float(shape.get("radius"), f"sphere radius of link {name!r}"),)
    else:
        return None  # meshes are not carried over
    return Visual(shape.tag, size, xyz, rpy, material, collision)


def _body(el: Any) -> Body:
    name = str(el.get("name"))
    mass, com = 0.0, (0.0, 0.0, 0.0)
    inertia = (0.0,) * 6
    inertial = el.find("inertial")
    if inertial is not None:
        com, rpy = _origin(inertial, f"inertial of link {name!r}")
        mass_el = inertial.find("mass")
        mass = parse_float(None if mass_el is None else mass_el.get("value"),
                           f"mass of link {name!r}")
        i_el = inertial.find("inertia")
        keys = ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")
        values = [parse_float(None if i_el is None else i_el.get(k), f"{k} of link {name!r}", 0.0)
                  for k in keys]
        if any(rpy):  # turn the inertia into the link frame's axes
            ixx, iyy, izz, ixy, ixz, iyz = values
            rot = rpy_matrix(rpy)
            mat = rot @ np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]) @ rot.T
            values = [mat[0, 0], mat[1, 1], mat[2, 2], mat[0, 1], mat[0, 2], mat[1, 2]]
        ixx, iyy, izz, ixy, ixz, iyz = (float(v) for v in values)
        inertia = (ixx, iyy, izz, ixy, ixz, iyz)
    visuals = [v for v in (_visual(x, name, False) for x in el.findall("visual")) if v]
    # a visual is also a collision when a <collision> has its shape, size and pose (flexchain
    # writes one beside each beam piece's visual, whatever the material's prefix)
    collisions = {(c.shape, c.size, c.origin, c.rpy) for c in
                  (_visual(x, name, True) for x in el.findall("collision")) if c}
    visuals = [Visual(v.shape, v.size, v.origin, v.rpy, v.material, True)
               if (v.shape, v.size, v.origin, v.rpy) in collisions else v for v in visuals]
    return Body(name, mass, com, inertia, tuple(visuals))


def _limits(el: Any, name: str) -> dict[str, float]:
    """The ``<limit>`` of a movable joint (rad or m, N·m or N, rad/s or m/s) that it gives."""
    limit = el.find("limit")
    if limit is None or el.get("type") == "fixed":
        return {}
    return {key: parse_float(limit.get(key), f"limit {key} of joint {name!r}")
            for key in ("lower", "upper", "effort", "velocity") if limit.get(key) is not None}


def chain_from_urdf(source: str | os.PathLike[str], tip_frame: str | None = None, *,
                    limits: Limits | None = None) -> tuple[Chain, dict[str, np.ndarray]]:
    """Read a flexchain URDF (path or text) as a :class:`Chain` and its joint rotations.

    Parameters
    ----------
    source : str or os.PathLike
        A URDF file, or its text.
    tip_frame : str, optional
        The tip; default: the one the metadata records, else the only leaf link.
    limits : Limits, optional
        Work limits; ``max_input_bytes`` caps the URDF's size, bytes (default 32 MiB).

    Returns
    -------
    (Chain, dict)
        The chain (bodies in document order, joints parent before child) and the rotation
        matrix of every joint's ``rpy`` origin.

    Raises
    ------
    URDFError
        What :func:`flexchain.read_urdf` refuses, a link named twice, or no single tip.
    """
    info = read_urdf(source, limits=limits)
    text = info.text
    root = parse_xml(text)
    bodies = [_body(el) for el in root.findall("link")]
    names = [b.name for b in bodies]
    if len(set(names)) != len(names):
        raise URDFError("the URDF names a link twice")
    raw: list[tuple[Joint, np.ndarray]] = []
    for el in root.findall("joint"):
        name = str(el.get("name"))
        xyz, rpy = _origin(el, f"joint {name!r}")
        parent, child = el.find("parent"), el.find("child")
        if parent is None or child is None:
            raise URDFError(f"joint {name!r} has no parent or child")
        if el.get("type") == "fixed":
            role, axis = "fixed", (0.0, 1.0, 0.0)
        else:
            if el.get("type") not in ("revolute", "prismatic"):
                raise URDFError(f"joint {name!r} has type {el.get('type')!r}; the exporters write "
                                "revolute, prismatic and fixed joints")
            axis_el = el.find("axis")
            # URDF's default axis (no <axis>, or one without xyz) is x, as Pinocchio reads it
            axis = _vec("1 0 0" if axis_el is None else axis_el.get("xyz", "1 0 0"),
                        f"joint {name!r} axis")
            role = "elastic" if name in info.stiffness else "actuated"
        joint = Joint(name, str(parent.get("link")), str(child.get("link")), xyz, role,  # type: ignore[arg-type]
                      axis=axis, stiffness=info.stiffness.get(name, 0.0),
                      damping=info.damping.get(name, 0.0), reference=info.reference.get(name, 0.0),
                      kind="prismatic" if el.get("type") == "prismatic" else "revolute",
                      armature=info.armature.get(name, 0.0), **_limits(el, name))
        raw.append((joint, rpy_matrix(rpy)))
    # order the joints parent before child
    by_parent: dict[str, list[tuple[Joint, np.ndarray]]] = {}
    for jr in raw:
        by_parent.setdefault(jr[0].parent, []).append(jr)
    children = {j.child for j, _ in raw}
    roots = [n for n in names if n not in children]
    if len(roots) != 1:
        raise URDFError(f"the URDF must have one root link; it has {roots}")
    start = roots[0]
    if start == "world" and len(by_parent.get("world", [])) == 1:
        # a Gazebo-style ``world`` link (see urdf_string(world=True)): the world itself
        first = by_parent["world"][0][0]
        if first.role == "fixed" and first.origin == (0.0, 0.0, 0.0):
            start = first.child
            bodies = [b for b in bodies if b.name != "world"]
            names.remove("world")
            raw = [jr for jr in raw if jr[0] is not first]
    ordered: list[tuple[Joint, np.ndarray]] = []
    stack = [start]
    while stack:
        link = stack.pop(0)
        for jr in by_parent.get(link, []):
            ordered.append(jr)
            stack.append(jr[0].child)
    if len(ordered) != len(raw):
        raise URDFError("the URDF's joints do not form a tree from its root link")
    tip = tip_frame or info.tip_frame
    if tip is None:
        if len(info.leaf_links) != 1:
            raise URDFError(f"cannot tell the tip: leaf links {list(info.leaf_links)}")
        tip = info.leaf_links[0]
    if tip not in names:
        raise URDFError(f"tip_frame = {tip!r} is not a link of the URDF")
    chain = Chain(name=str(root.get("name", "flexchain")), bodies=tuple(bodies),
                  joints=tuple(j for j, _ in ordered), tip_frame=tip, links=info.links,
                  arm=info.arm)
    return chain, {j.name: r for j, r in ordered}


def unexported_features(source: str | os.PathLike[str], fmt: str = "mjcf", *,
                        limits: Limits | None = None) -> tuple[str, ...]:
    """What of a URDF (path or text) the MJCF or SDF exporter leaves out, one phrase each.

    The exporters carry over bodies (mass, centre of mass, inertia), joints (origin, axis,
    spring, reference, damping) and box/cylinder/sphere shapes; SDF also each joint's
    ``<limit>`` (position, effort and velocity limits). A robot spliced from a real URDF usually
    also has mesh shapes, position limits on its driven joints and mimic joints: MJCF keeps the
    limits, the mimic couplings (equality constraints) and the meshes MuJoCo reads (STL, OBJ,
    MSH; see :mod:`flexchain.export.mjcf_robot`); SDF leaves out the meshes and makes mimic
    joints independent driven joints.

    Parameters
    ----------
    source : str or os.PathLike
        A URDF file, or its text.
    fmt : {"mjcf", "sdf"}
        The output format.
    limits : Limits, optional
        Work limits; ``max_input_bytes`` caps the URDF's size, bytes (default 32 MiB).

    Returns
    -------
    tuple of str
        E.g. ``("12 mesh visuals/collisions", "position limits of 6 driven joints (...)")``;
        empty when the export is complete.

    Raises
    ------
    SpecError
        ``fmt`` is neither ``"mjcf"`` nor ``"sdf"``.
    """
    if not isinstance(fmt, str) or fmt not in ("mjcf", "sdf"):
        raise SpecError("fmt", fmt, "'mjcf' or 'sdf'")
    text = urdf_text(source, limits)
    read_urdf(text, limits=limits)          # refuses what the exporters would refuse
    root = parse_xml(text)
    out = []
    meshes = [str(el.get("filename", "")) for kind in ("visual", "collision")
              for el in root.findall(f"link/{kind}/geometry/mesh")]
    if fmt == "mjcf":     # MuJoCo reads STL, OBJ and MSH meshes (found through package_dirs)
        meshes = [m for m in meshes if not m.lower().endswith((".stl", ".obj", ".msh"))]
        if meshes:
            out.append(f"{len(meshes)} mesh visuals/collisions in a format MuJoCo does not read")
        return tuple(out)
    if meshes:
        out.append(f"{len(meshes)} mesh visuals/collisions")
    mimic = [str(el.get("name")) for el in root.findall("joint") if el.find("mimic") is not None]
    if mimic:
        out.append(f"the mimic coupling of {len(mimic)} joints ({', '.join(mimic)}: written as "
                   "independent driven joints)")
    return tuple(out)
