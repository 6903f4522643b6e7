"""What a robot's URDF adds to its MJCF: meshes, driven joints' position limits, mimic couplings.

A robot spliced or attached from a real URDF (``fc.splice`` on example-robot-data's UR5, Kinova,
Panda) has mesh shapes, position limits on its own joints and, for a gripper, mimic joints. The
MJCF keeps them:

* meshes MuJoCo reads (STL, OBJ, MSH) become ``<asset><mesh>`` and ``type="mesh"`` geoms (no
  mass: the bodies' inertials stay the URDF's). ``package://pkg/...`` names are looked up in
  ``package_dirs`` (the folders holding the packages, Pinocchio's convention), relative names
  beside the URDF file. Visual meshes go to geom group 2, collision meshes to group 3 (both
  visual only unless ``contacts``); a link whose visual MuJoCo cannot read (COLLADA ``.dae``)
  draws its collision mesh in group 2 instead. Meshes not found or not readable are named in the
  file's comment.
* a driven joint whose URDF ``<limit>`` gives ``lower``/``upper`` gets ``range`` (rad or m) and
  ``limited="true"`` (but for the nominal ±π flexchain writes on its own hubs and arm joints,
  which URDF requires). flexchain's own dynamics has no limits: the two agree while the robot
  stays inside them. The chain's elastic joints stay unlimited.
* a mimic joint b of a (q_b = m·q_a + c) becomes an equality constraint ``<joint joint1="b"
  joint2="a" polycoef="c m 0 0 0">`` and loses its motor: it follows a, as in
  :func:`flexchain.load` (``mimic="follow"``). MuJoCo's equalities are stiff springs-dampers:
  ``solref`` time constant twice the step (the stiffest MuJoCo integrates), critically damped,
  impedance ``solimp`` 0.99 to 0.999, so b lags a by about a·τ²/(1 − d) under an acceleration
  a (τ the time constant, d the impedance).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from lxml import etree

from flexchain.chain.tree import rpy_matrix
from flexchain.io.urdf_read import parse_float, parse_xml
from flexchain.io.urdf_source import is_xml_text, urdf_text
from flexchain.limits import Limits

__all__ = ["RobotFeatures", "robot_features", "add_to_xml", "add_to_spec", "MESH_FORMATS"]

#: Mesh file suffixes MuJoCo reads.
MESH_FORMATS = (".stl", ".obj", ".msh")
#: Impedance of the mimic equalities (MuJoCo's solimp; its default 0.9 0.95 0.001 leaves a
#: follower loaded by gravity visibly behind).
EQUALITY_SOLIMP = (0.99, 0.999, 0.001, 0.5, 2.0)


@dataclass(frozen=True)
class MeshGeom:
    """A mesh on a body: its file (absolute), scale, pose in the body (m, rad), geom group."""

    body: str
    file: str
    scale: tuple[float, float, float]
    origin: tuple[float, float, float]
    rpy: tuple[float, float, float]
    group: int


@dataclass(frozen=True)
class RobotFeatures:
    """A URDF's meshes, driven joints' limits (rad or m) and mimic couplings, for the MJCF."""

    meshes: tuple[MeshGeom, ...] = ()
    skipped: tuple[str, ...] = ()
    limits: dict[str, tuple[float, float]] = field(default_factory=dict)
    mimics: tuple[tuple[str, str, float, float], ...] = ()

    def note(self) -> str:
        """What the comment says about them."""
        parts = []
        if self.meshes:
            parts.append(f"{len(self.meshes)} meshes")
        if self.limits:
            parts.append(f"position limits of {len(self.limits)} driven joints")
        if self.mimics:
            parts.append("mimic joints as equality constraints ("
                         + ", ".join(f"{b} = {m:g}*{a} + {c:g}" for b, a, m, c in self.mimics)
                         + ")")
        if self.skipped:
            parts.append(f"{len(self.skipped)} meshes left out (not found, or a format MuJoCo "
                         f"does not read): {', '.join(sorted(set(self.skipped))[:6])}"
                         + (" ..." if len(set(self.skipped)) > 6 else ""))
        return ("From the URDF: " + "; ".join(parts) + ".") if parts else ""


def _vec(text: str | None, what: str, default: float = 0.0) -> tuple[float, float, float]:
    if not text:
        return (default, default, default)
    x, y, z = (parse_float(p, what) for p in text.split()[:3])
    return (x, y, z)


def _resolve(name: str, folder: Path | None, package_dirs: Any) -> str | None:
    if name.startswith("file://"):
        name = name[len("file://"):]
    if name.startswith("package://"):
        rest = name[len("package://"):]
        for d in package_dirs or ():
            path = Path(d) / rest
            if path.is_file():
                return str(path.resolve())
        return None
    path = Path(name)
    if not path.is_absolute() and folder is not None:
        path = folder / path
    return str(path.resolve()) if path.is_file() else None


def robot_features(source: Any, movable: set[str], *, limits: Limits | None = None,
                   package_dirs: Any = None) -> RobotFeatures:
    """The :class:`RobotFeatures` of a URDF source (a path, its text, or a loaded model's);
    empty for anything else (a link, an arm, a chain). ``movable``: the driven joints'
    names."""
    folder: Path | None = None
    if hasattr(source, "info") and hasattr(source, "tip_frame"):
        text = source.info.text
    elif isinstance(source, (str, os.PathLike)):
        text = urdf_text(source, limits)
        if not is_xml_text(source):
            folder = Path(source).resolve().parent
    else:
        return RobotFeatures()
    root = parse_xml(text)
    meshes, skipped = [], []
    for link in root.findall("link"):
        name = str(link.get("name"))
        found: dict[str, list[MeshGeom]] = {"visual": [], "collision": []}
        for kind in ("visual", "collision"):
            for el in link.findall(kind):
                mesh = el.find("geometry/mesh")
                if mesh is None:
                    continue
                filename = str(mesh.get("filename", ""))
                path = _resolve(filename, folder, package_dirs)
                if path is None or not path.lower().endswith(MESH_FORMATS):
                    skipped.append(Path(filename).name)
                    continue
                origin = el.find("origin")
                xyz = _vec(None if origin is None else origin.get("xyz"), f"{name} mesh xyz")
                rpy = _vec(None if origin is None else origin.get("rpy"), f"{name} mesh rpy")
                found[kind].append(MeshGeom(name, path, _vec(mesh.get("scale"),
                                                              f"{name} mesh scale", 1.0),
                                            xyz, rpy, 2 if kind == "visual" else 3))
        if not found["visual"]:       # draw the collision shape in its place
            found["collision"] = [MeshGeom(g.body, g.file, g.scale, g.origin, g.rpy, 2)
                                  for g in found["collision"]]
        meshes += found["visual"] + found["collision"]
    ranges: dict[str, tuple[float, float]] = {}
    mimics = []
    for el in root.findall("joint"):
        name = str(el.get("name"))
        if name not in movable:
            continue
        lim = el.find("limit")
        if lim is not None and lim.get("lower") is not None and lim.get("upper") is not None:
            lo = parse_float(lim.get("lower"), f"limit lower of joint {name!r}")
            hi = parse_float(lim.get("upper"), f"limit upper of joint {name!r}")
            if lo < hi and (lo, hi) != (-math.pi, math.pi):   # not flexchain's nominal ±π
                ranges[name] = (lo, hi)
        mimic = el.find("mimic")
        if mimic is not None and mimic.get("joint") in movable:
            mimics.append((name, str(mimic.get("joint")),
                           parse_float(mimic.get("multiplier"), f"mimic of {name!r}", 1.0),
                           parse_float(mimic.get("offset"), f"mimic of {name!r}", 0.0)))
    return RobotFeatures(tuple(meshes), tuple(skipped), ranges, tuple(mimics))


def _mesh_names(features: RobotFeatures) -> dict[str, str]:
    files = dict.fromkeys(g.file for g in features.meshes)
    return {f: f"mesh{k}_{Path(f).stem}" for k, f in enumerate(files)}


def _quat(rpy: tuple[float, float, float]) -> list[float] | None:
    if not any(rpy):
        return None
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(rpy_matrix(rpy)).as_quat()
    return [float(w), float(x), float(y), float(z)]


def _timeconst(timestep: float) -> float:
    """The equalities' time constant, s: twice the step, the stiffest MuJoCo integrates."""
    return 2.0 * timestep


def add_to_xml(root: etree._Element, features: RobotFeatures, contacts: bool,
               timestep: float) -> None:
    """Write ``features`` into an MJCF document built by :func:`flexchain.export.to_mjcf`."""
    def num(x: float) -> str:
        return repr(float(x) + 0.0)

    names = _mesh_names(features)
    if names:
        asset = etree.Element("asset")
        root.insert(list(root).index(root.find("worldbody")), asset)
        for file, name in names.items():
            for n, sc in enumerate(sorted({g.scale for g in features.meshes if g.file == file})):
                etree.SubElement(asset, "mesh", name=f"{name}_{n}", file=file,
                                 scale=" ".join(map(num, sc)))
    bodies = {b.get("name"): b for b in root.iter("body")}
    for k, g in enumerate(features.meshes):
        scales = sorted({h.scale for h in features.meshes if h.file == g.file})
        attrs = {"name": f"{g.body}_mesh{k}", "type": "mesh",
                 "mesh": f"{names[g.file]}_{scales.index(g.scale)}",
                 "pos": " ".join(map(num, g.origin)), "group": str(g.group),
                 "rgba": "0.7 0.7 0.7 1"}
        quat = _quat(g.rpy)
        if quat is not None:
            attrs["quat"] = " ".join(map(num, quat))
        if not (contacts and g.group == 3):
            attrs["contype"], attrs["conaffinity"] = "0", "0"
        if g.body in bodies:
            body = bodies[g.body]
            body.insert(1 if body.find("inertial") is not None else 0,
                        etree.Element("geom", **attrs))
    for joint in root.iter("joint"):
        name = joint.get("name")
        if name in features.limits:
            joint.set("limited", "true")
            joint.set("range", " ".join(map(num, features.limits[name])))
    if features.mimics:
        followers = {b for b, *_ in features.mimics}
        for act in root.findall("actuator/motor"):
            if act.get("joint") in followers:
                act.getparent().remove(act)
        equality = etree.SubElement(root, "equality")
        for b, a, m, c in features.mimics:
            etree.SubElement(equality, "joint", name=f"mimic_{b}", joint1=b, joint2=a,
                             polycoef=" ".join(map(num, (c, m, 0.0, 0.0, 0.0))),
                             solref=f"{num(_timeconst(timestep))} 1",
                             solimp=" ".join(map(num, EQUALITY_SOLIMP)))
        actuator = root.find("actuator")
        if actuator is not None and len(actuator) == 0:
            root.remove(actuator)


def add_to_spec(spec: Any, mujoco: Any, features: RobotFeatures, contacts: bool,
                timestep: float) -> None:
    """Add ``features`` to an ``MjSpec`` built by :func:`flexchain.export.mjcf_spec`."""
    names = _mesh_names(features)
    made: set[str] = set()
    for k, g in enumerate(features.meshes):
        scales = sorted({h.scale for h in features.meshes if h.file == g.file})
        mesh = f"{names[g.file]}_{scales.index(g.scale)}"
        if mesh not in made:
            spec.add_mesh(name=mesh, file=g.file, scale=list(g.scale))
            made.add(mesh)
        body = spec.body(g.body)
        if body is None:
            continue
        geom = body.add_geom(name=f"{g.body}_mesh{k}", type=mujoco.mjtGeom.mjGEOM_MESH,
                             meshname=mesh, pos=list(g.origin), group=g.group,
                             rgba=[0.7, 0.7, 0.7, 1.0])
        quat = _quat(g.rpy)
        if quat is not None:
            geom.quat = quat
        if not (contacts and g.group == 3):
            geom.contype, geom.conaffinity = 0, 0
    for name, (lo, hi) in features.limits.items():
        joint = spec.joint(name)
        joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        joint.range = [lo, hi]
    followers = {b for b, *_ in features.mimics}
    for act in list(spec.actuators):
        if act.target in followers:
            spec.delete(act)
    for b, a, m, c in features.mimics:
        eq = spec.add_equality(name=f"mimic_{b}", type=mujoco.mjtEq.mjEQ_JOINT,
                               objtype=mujoco.mjtObj.mjOBJ_JOINT, name1=b, name2=a)
        data = np.array(eq.data, dtype=float)       # MuJoCo's defaults past the polynomial
        data[:5] = (c, m, 0.0, 0.0, 0.0)
        eq.data = data
        eq.solref = [_timeconst(timestep), 1.0]
        eq.solimp = list(EQUALITY_SOLIMP)
