"""The two writers of :mod:`flexchain.export.mjcf`: MJCF XML elements, or ``MjSpec`` calls.

Both receive the same calls (a body, its inertial, joint, geoms, site, actuators) from the tree
walk, so the XML file and the ``MjSpec`` hold the same model (SI units).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from lxml import etree

from flexchain.chain.chain import Joint, Visual
from flexchain.chain.tree import rpy_matrix
from flexchain.description.actuator import PD
from flexchain.errors import ExportError

if TYPE_CHECKING:  # pragma: no cover
    import mujoco

__all__ = ["Backend", "XmlBackend", "SpecBackend", "num", "nums", "quat", "pd_law"]

RGBA = {"flexchain_beam": (0.27, 0.51, 0.71, 1.0), "flexchain_clamp": (0.25, 0.25, 0.28, 1.0),
         "flexchain_payload": (0.93, 0.53, 0.13, 1.0)}


def rgba(material: str) -> tuple[float, float, float, float]:
    """Colour of a flexchain material, whatever its prefix (``upper_flexchain_beam``); grey else."""
    return next((c for key, c in RGBA.items() if material.endswith(key)), (0.6, 0.6, 0.6, 1.0))


def num(x: float) -> str:
    value = float(x)
    if not math.isfinite(value):
        raise ExportError(f"refusing to write a non-finite number ({value}) into MJCF")
    return repr(value + 0.0)


def nums(values: Any) -> str:
    return " ".join(num(v) for v in values)


def quat(rot: np.ndarray) -> tuple[float, float, float, float] | None:
    """MuJoCo quaternion (w, x, y, z) of a rotation, or None for the identity."""
    if np.allclose(rot, np.eye(3), rtol=0.0, atol=1e-15):
        return None
    from scipy.spatial.transform import Rotation  # imported only when needed (import cost)

    x, y, z, w = Rotation.from_matrix(rot).as_quat()
    return (float(w), float(x), float(y), float(z))


class Backend(Protocol):
    def body(self, parent: Any, name: str, pos: Any, quat: Any) -> Any: ...
    def inertial(self, body: Any, mass: float, com: Any, inertia: Any) -> None: ...
    def joint(self, body: Any, joint: Joint, armature: float) -> None: ...
    def geom(self, body: Any, name: str, visual: Visual, contacts: bool) -> None: ...
    def site(self, body: Any, name: str) -> None: ...
    def motor(self, joint: str) -> None: ...
    def pd(self, pd: PD) -> None: ...


def geom_size(v: Visual) -> list[float]:
    if v.shape == "box":
        return [s / 2 for s in v.size]
    if v.shape == "cylinder":
        return [v.size[0], v.size[1] / 2]
    return [v.size[0]]


def pd_law(pd: PD) -> tuple[float, list[float], float]:
    """(gain, affine bias [b0, b1, b2], force limit) of MuJoCo's general actuator for ``pd``:
    force = gain·ctrl + b0 + b1·q + b2·q̇, clamped to ±limit (N·m)."""
    _, vs, ff = pd.setpoint(0.0)
    return pd.kp, [pd.kd * vs + ff, -pd.kp, -pd.kd], pd.torque_limit


class XmlBackend:
    def __init__(self, root: etree._Element) -> None:
        self.root = root
        self.actuator: etree._Element | None = None

    def body(self, parent: etree._Element, name: str, pos: Any, quat: Any) -> etree._Element:
        el = etree.SubElement(parent, "body", name=name, pos=nums(pos))
        if quat is not None:
            el.set("quat", nums(quat))
        return el

    def inertial(self, body: etree._Element, mass: float, com: Any, inertia: Any) -> None:
        attrs = {"pos": nums(com), "mass": num(mass)}
        if any(inertia[3:]):
            attrs["fullinertia"] = nums(inertia)
        else:
            attrs["diaginertia"] = nums(inertia[:3])
        el = etree.Element("inertial", **attrs)
        body.insert(0, el)

    def joint(self, body: etree._Element, j: Joint, armature: float) -> None:
        kind = "slide" if getattr(j, "kind", "revolute") == "prismatic" else "hinge"
        attrs = {"name": j.name, "type": kind, "axis": nums(j.axis),
                 "stiffness": num(j.stiffness), "springref": num(j.reference),
                 "damping": num(j.damping), "limited": "false"}
        if armature:
            attrs["armature"] = num(armature)
        etree.SubElement(body, "joint", **attrs)

    def geom(self, body: etree._Element, name: str, v: Visual, contacts: bool) -> None:
        attrs = {"name": name, "type": v.shape, "size": nums(geom_size(v)),
                 "pos": nums(v.origin), "rgba": nums(rgba(v.material))}
        q = quat(rpy_matrix(v.rpy))
        if q is not None:
            attrs["quat"] = nums(q)
        if not (contacts and v.collision):
            attrs["contype"], attrs["conaffinity"] = "0", "0"
        etree.SubElement(body, "geom", **attrs)

    def site(self, body: etree._Element, name: str) -> None:
        etree.SubElement(body, "site", name=name, pos="0 0 0", size="0.005")

    def motor(self, joint: str) -> None:
        if self.actuator is None:
            self.actuator = etree.SubElement(self.root, "actuator")
        etree.SubElement(self.actuator, "motor", name=joint, joint=joint, gear="1")

    def pd(self, pd: PD) -> None:
        if self.actuator is None:
            self.actuator = etree.SubElement(self.root, "actuator")
        gain, bias, limit = pd_law(pd)
        attrs = {"name": pd.joint, "joint": pd.joint, "gear": "1", "gaintype": "fixed",
                 "gainprm": num(gain), "biastype": "affine", "biasprm": nums(bias),
                 "ctrllimited": "false"}
        if math.isfinite(limit):
            attrs["forcelimited"], attrs["forcerange"] = "true", nums((-limit, limit))
        etree.SubElement(self.actuator, "general", **attrs)


class SpecBackend:
    def __init__(self, spec: mujoco.MjSpec, mujoco: Any) -> None:
        self.spec, self.mj = spec, mujoco
        # MuJoCo 4 made joint stiffness and damping small arrays (polynomial coefficients).
        probe = mujoco.MjSpec().worldbody.add_body().add_joint()
        self.vector_k = np.ndim(probe.stiffness) > 0
        self.vector_d = np.ndim(probe.damping) > 0

    def body(self, parent: Any, name: str, pos: Any, quat: Any) -> Any:
        b = parent.add_body(name=name, pos=list(pos))
        if quat is not None:
            b.quat = list(quat)
        return b

    def inertial(self, body: Any, mass: float, com: Any, inertia: Any) -> None:
        body.explicitinertial = True
        body.mass = float(mass)
        body.ipos = list(com)
        if any(inertia[3:]):
            body.fullinertia = list(inertia)
        else:
            body.inertia = list(inertia[:3])

    def joint(self, body: Any, j: Joint, armature: float) -> None:
        kind = (self.mj.mjtJoint.mjJNT_SLIDE if getattr(j, "kind", "revolute") == "prismatic"
                else self.mj.mjtJoint.mjJNT_HINGE)
        body.add_joint(name=j.name, type=kind, axis=list(j.axis),
                       stiffness=[float(j.stiffness), 0.0, 0.0] if self.vector_k
                       else float(j.stiffness),
                       springref=float(j.reference),
                       damping=[float(j.damping), 0.0, 0.0] if self.vector_d
                       else float(j.damping),
                       armature=float(armature),
                       limited=self.mj.mjtLimited.mjLIMITED_FALSE)

    def geom(self, body: Any, name: str, v: Visual, contacts: bool) -> None:
        kind = {"box": self.mj.mjtGeom.mjGEOM_BOX, "cylinder": self.mj.mjtGeom.mjGEOM_CYLINDER,
                "sphere": self.mj.mjtGeom.mjGEOM_SPHERE}[v.shape]
        size = (geom_size(v) + [0.0, 0.0])[:3]
        g = body.add_geom(name=name, type=kind, size=size, pos=list(v.origin),
                          rgba=list(rgba(v.material)))
        q = quat(rpy_matrix(v.rpy))
        if q is not None:
            g.quat = list(q)
        if not (contacts and v.collision):
            g.contype, g.conaffinity = 0, 0

    def site(self, body: Any, name: str) -> None:
        body.add_site(name=name, pos=[0.0, 0.0, 0.0], size=[0.005, 0.005, 0.005])

    def motor(self, joint: str) -> None:
        act = self.spec.add_actuator(name=joint, target=joint,
                                     trntype=self.mj.mjtTrn.mjTRN_JOINT)
        act.set_to_motor()

    def pd(self, pd: PD) -> None:
        mj = self.mj
        act = self.spec.add_actuator(name=pd.joint, target=pd.joint, trntype=mj.mjtTrn.mjTRN_JOINT)
        gain, bias, limit = pd_law(pd)
        act.gaintype, act.biastype = mj.mjtGain.mjGAIN_FIXED, mj.mjtBias.mjBIAS_AFFINE
        act.gainprm = [gain] + [0.0] * 9
        act.biasprm = bias + [0.0] * 7
        act.ctrllimited = mj.mjtLimited.mjLIMITED_FALSE
        if math.isfinite(limit):
            act.forcelimited = mj.mjtLimited.mjLIMITED_TRUE
            act.forcerange = [-limit, limit]
