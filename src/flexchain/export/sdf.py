"""SDFormat export (Gazebo): the chain with its springs, the tip as a ``<frame>``.

The model is written the way SDFormat's own URDF converter (``ign sdf -p arm.urdf``) writes a
flexchain URDF, so the two agree: bodies welded by fixed joints are merged into the link they
hang from (mass kg, centre of mass m and inertia kg·m² combined exactly); every movable joint is a
``revolute`` joint whose pose is relative to its parent link, with
``<axis><dynamics><spring_stiffness>`` (N·m/rad), ``<spring_reference>`` (rad) and ``<damping>``
(N·m·s/rad); the merged tip is kept as a ``<frame>`` attached to the link that carries it; and an
optional fixed joint to ``world`` clamps the root (without it Gazebo treats the model as free).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np
from lxml import etree

from flexchain._version import __version__
from flexchain.chain.tree import LumpedBody, Tree, lump_fixed, pose_text, rpy_matrix, tip_frame_pose
from flexchain.errors import ExportError
from flexchain.export.source import as_tree
from flexchain.io.atomic import write_text_atomic
from flexchain.limits import Limits

__all__ = ["to_sdf", "write_sdf", "SDF_VERSION"]

#: SDFormat version written (that of libsdformat 12, Gazebo Fortress).
SDF_VERSION = "1.9"


def _num(x: float) -> str:
    value = float(x)
    if not math.isfinite(value):
        raise ExportError(f"refusing to write a non-finite number ({value}) into SDFormat")
    return repr(value + 0.0)


def _text(parent: etree._Element, tag: str, text: str, **attrs: str) -> etree._Element:
    el = etree.SubElement(parent, tag, **attrs)
    el.text = text
    return el


def _inertial(link: etree._Element, body: LumpedBody) -> None:
    if body.mass == 0.0 and not body.inertia.any():
        return  # as SDFormat's URDF converter: no <inertial> for a link without one
    el = etree.SubElement(link, "inertial")
    _text(el, "pose", pose_text(np.eye(3), body.com))
    _text(el, "mass", _num(body.mass))
    i = etree.SubElement(el, "inertia")
    for tag, (r, c) in (("ixx", (0, 0)), ("ixy", (0, 1)), ("ixz", (0, 2)), ("iyy", (1, 1)),
                        ("iyz", (1, 2)), ("izz", (2, 2))):
        _text(i, tag, _num(body.inertia[r, c]))


def _geometry(parent: etree._Element, shape: str, size: tuple[float, ...]) -> None:
    geo = etree.SubElement(parent, "geometry")
    el = etree.SubElement(geo, shape)
    if shape == "box":
        _text(el, "size", " ".join(_num(s) for s in size))
    elif shape == "cylinder":
        _text(el, "radius", _num(size[0]))
        _text(el, "length", _num(size[1]))
    else:
        _text(el, "radius", _num(size[0]))


_RGBA = {"flexchain_beam": "0.27 0.51 0.71 1", "flexchain_clamp": "0.25 0.25 0.28 1",
         "flexchain_payload": "0.93 0.53 0.13 1"}


def _shapes(link: etree._Element, tree: Tree, body: LumpedBody) -> None:
    bodies = tree.bodies
    for member, (rot, pos) in body.members.items():
        for k, v in enumerate(bodies[member].visuals):
            r = rot @ rpy_matrix(v.rpy)
            p = pos + rot @ np.asarray(v.origin, dtype=float)
            suffix = f"_{k}" if k else ""
            vis = etree.SubElement(link, "visual", name=f"{member}_visual{suffix}")
            _text(vis, "pose", pose_text(r, p))
            _geometry(vis, v.shape, v.size)
            mat = etree.SubElement(vis, "material")
            # flexchain's materials, whatever their prefix (``upper_flexchain_beam``); grey else
            rgba = next((c for key, c in _RGBA.items() if v.material.endswith(key)),
                        "0.6 0.6 0.6 1")
            _text(mat, "diffuse", rgba)
            _text(mat, "ambient", rgba)
            if v.collision:
                col = etree.SubElement(link, "collision", name=f"{member}_collision{suffix}")
                _text(col, "pose", pose_text(r, p))
                _geometry(col, v.shape, v.size)


def to_sdf(source: Any, *, world: bool = True, name: str = "flexchain",
           point_masses: bool = True, limits: Limits | None = None) -> str:
    """SDFormat text of a link, chain, loaded model or flexchain URDF (SI units).

    Parameters
    ----------
    source : FlexibleLink, Chain, FlexModel, str or os.PathLike
        What to export (a URDF as a path or as text).
    world : bool
        Add a fixed joint ``world_fixed`` from ``world`` to the root link (the clamp).
    name : str
        Model name when ``source`` is a link.
    point_masses : bool
        Give every massless link a point mass moved from the nearest massive body, leaving
        M(q), gravity and the total mass unchanged (:mod:`flexchain.chain.point_mass`, as the
        default :func:`~flexchain.urdf_string` does, so the two agree). SDFormat gives a link
        without ``<inertial>`` 1 kg, so ``False`` (the links written without one) is only for
        comparing with SDFormat's conversion of a plain URDF.
    limits : Limits, optional
        Work limits; ``max_input_bytes`` caps a URDF source's size, bytes (default 32 MiB).

    Returns
    -------
    str
        An ``<sdf version="1.9">`` document holding one ``<model>``.
    """
    tree = as_tree(source, name, limits=limits)
    if point_masses:
        from flexchain.chain.point_mass import gazebo_tree

        try:
            tree = gazebo_tree(tree)[0]
        except ExportError as exc:
            raise ExportError(f"{exc} (or pass point_masses=False: the link is then written "
                              "without <inertial>, which SDFormat reads as 1 kg)") from None
    lumped, owner = lump_fixed(tree)
    sdf = etree.Element("sdf", version=SDF_VERSION)
    sdf.append(etree.Comment(
        f" Generated by flexchain {__version__} (SI units): spring_stiffness N*m/rad about "
        "spring_reference rad, damping N*m*s/rad; bodies welded by fixed joints are merged into "
        "their parent link, as SDFormat's URDF converter does, and the tip is a <frame>. "))
    model = etree.SubElement(sdf, "model", name=tree.chain.name)
    if world:
        wj = etree.SubElement(model, "joint", name="world_fixed", type="fixed")
        _text(wj, "pose", "0 0 0 0 0 0", relative_to="__model__")
        _text(wj, "parent", "world")
        _text(wj, "child", tree.root)
    into = {j.child: j for j in tree.chain.joints}
    # SDFormat puts links, joints and frames in one namespace (URDF does not): a joint named
    # like a link (flexchain's ``hub``) is written as ``<name>_joint``.
    taken = set(lumped) | {tree.chain.tip_frame}
    joint_names = {j.name: (f"{j.name}_joint" if j.name in taken else j.name)
                   for j in tree.chain.joints}
    for link_name, body in lumped.items():
        if link_name != tree.root:
            joint = into[link_name]
            parent = owner[joint.parent]
            rot_p, pos_p = lumped[parent].members[joint.parent]
            rot = rot_p @ tree.rotations[joint.name]
            pos = pos_p + rot_p @ np.asarray(joint.origin, dtype=float)
            j_el = etree.SubElement(model, "joint", name=joint_names[joint.name],
                                    type=getattr(joint, "kind", "revolute"))
            _text(j_el, "pose", pose_text(rot, pos), relative_to=parent)
            _text(j_el, "parent", parent)
            _text(j_el, "child", link_name)
            axis = etree.SubElement(j_el, "axis")
            _text(axis, "xyz", " ".join(_num(a) for a in joint.axis))
            limit = etree.SubElement(axis, "limit")
            _text(limit, "lower", _num(getattr(joint, "lower", -math.pi)))
            _text(limit, "upper", _num(getattr(joint, "upper", math.pi)))
            _text(limit, "effort", _num(getattr(joint, "effort", 1e9)))
            _text(limit, "velocity", _num(getattr(joint, "velocity", 1e9)))
            dyn = etree.SubElement(axis, "dynamics")
            _text(dyn, "damping", _num(joint.damping))
            _text(dyn, "friction", "0")
            _text(dyn, "spring_reference", _num(joint.reference))
            _text(dyn, "spring_stiffness", _num(joint.stiffness))
        link = etree.SubElement(model, "link", name=link_name)
        if link_name != tree.root:
            _text(link, "pose", "0 0 0 0 0 0", relative_to=joint_names[joint.name])
        _inertial(link, body)
        _shapes(link, tree, body)
    tip = tip_frame_pose(tree)
    if tip is not None:
        frame = etree.SubElement(model, "frame", name=tree.chain.tip_frame, attached_to=tip[0])
        _text(frame, "pose", tip[1], relative_to=tip[0])
    etree.indent(sdf, space="  ")
    return '<?xml version="1.0"?>\n' + etree.tostring(sdf, encoding="unicode") + "\n"


def write_sdf(source: Any, path: str | os.PathLike[str], **options: Any) -> Path:
    """Write :func:`to_sdf` of ``source`` to ``path`` atomically; returns the path.

    ``options`` are those of :func:`to_sdf` (``limits=`` included). A path that cannot be
    written (a read-only folder, a full disk) raises :class:`~flexchain.errors.OutputPathError`
    naming it and the system's reason, and leaves any previous file as it was.
    """
    return write_text_atomic(path, to_sdf(source, **options))
