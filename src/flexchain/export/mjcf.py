"""MuJoCo export: MJCF text, or an ``MjSpec`` for chains too deep for MuJoCo's XML parser.

Every movable joint becomes a MuJoCo ``hinge`` with the chain's spring (``stiffness`` N·m/rad,
``springref`` rad), viscous ``damping`` (N·m·s/rad) and ``armature`` (rotor inertia, kg·m², when
the chain gives one); every body keeps its mass (kg), centre of mass (m) and inertia about the
centre of mass in the body frame (kg·m², MuJoCo's ``fullinertia`` order Ixx Iyy Izz Ixy Ixz Iyz is
the chain's), so MuJoCo's mass matrix equals flexchain's. Bodies welded by fixed joints stay
separate, jointless MuJoCo bodies (the names carry over); the root body and what is welded to it
are static. The tip body carries a ``site`` named after the tip frame; driven joints get a
``motor`` (torque) actuator of gear 1, or, with a :class:`~flexchain.PD` on the joint, a
``general`` actuator of the same law: gain kp on ``ctrl`` (the target angle, rad), affine bias
kd·v* + τ_ff − kp·q − kd·q̇ (``biasprm``), clamped to ``forcerange`` ±τ_max (N·m), so that
``data.ctrl[i] = q*`` reproduces :meth:`PD.torque` (a time-varying v* or τ_ff is written at
t = 0: set ``model.actuator_biasprm[i, 0]`` as it changes). Geoms (box, cylinder, sphere) are
visual only by default: the chain's physics has no contacts.

MuJoCo's XML parser (tinyxml2) refuses elements nested 500 deep, which a chain of about 495
segments reaches (each body nests in its parent): :func:`to_mjcf` refuses such chains with that
message and :func:`mjcf_spec` builds the same model through MuJoCo's ``MjSpec`` API, whatever N.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from lxml import etree

from flexchain._version import __version__
from flexchain.chain.chain import Body, Joint, Visual
from flexchain.chain.tree import Tree, rpy_matrix
from flexchain.description.actuator import PD
from flexchain.errors import ExportError, SpecError
from flexchain.export.mjcf_step import TIMESTEP_SAFETY, StepReport, choose_integrator, step_report
from flexchain.export.source import as_tree
from flexchain.io.atomic import write_text_atomic
from flexchain.limits import Limits
from flexchain.units import STANDARD_GRAVITY
from flexchain.validation import positive

if TYPE_CHECKING:  # pragma: no cover
    import mujoco

__all__ = ["to_mjcf", "write_mjcf", "mjcf_spec", "mjcf_model", "mjcf_step_report",
           "default_timestep", "MJCF_MAX_DEPTH", "INTEGRATORS", "TIMESTEP_SAFETY", "StepReport"]

#: Deepest element nesting MuJoCo's XML parser accepts (tinyxml2's limit is 500, exclusive).
MJCF_MAX_DEPTH = 499
#: MuJoCo's integrators (``discrete``: MuJoCo >= 3.13, implicit in the joint springs).
INTEGRATORS = ("Euler", "RK4", "implicit", "implicitfast", "discrete")
#: Mass given to a moving body that has inertia but no mass (MuJoCo refuses a massless moving
#: body), kg; 1e-12 kg changes no printed digit of any result.
MIN_MASS = 1e-12
#: Principal inertia given to a moving body with neither mass nor inertia (the massless
#: intermediate body between the two hinges of a spatial node), kg·m²; with :data:`MIN_MASS`
#: it changes flexchain's frequencies and deflections by < 1e-9 relative.
MIN_INERTIA = 1e-12

_RGBA = {"flexchain_beam": (0.27, 0.51, 0.71, 1.0), "flexchain_clamp": (0.25, 0.25, 0.28, 1.0),
         "flexchain_payload": (0.93, 0.53, 0.13, 1.0)}


def _rgba(material: str) -> tuple[float, float, float, float]:
    """Colour of a flexchain material, whatever its prefix (``upper_flexchain_beam``); grey else."""
    return next((c for key, c in _RGBA.items() if material.endswith(key)), (0.6, 0.6, 0.6, 1.0))


def _num(x: float) -> str:
    value = float(x)
    if not math.isfinite(value):
        raise ExportError(f"refusing to write a non-finite number ({value}) into MJCF")
    return repr(value + 0.0)


def _nums(values: Any) -> str:
    return " ".join(_num(v) for v in values)


def _quat(rot: np.ndarray) -> tuple[float, float, float, float] | None:
    """MuJoCo quaternion (w, x, y, z) of a rotation, or None for the identity."""
    if np.allclose(rot, np.eye(3), rtol=0.0, atol=1e-15):
        return None
    from scipy.spatial.transform import Rotation  # imported only when needed (import cost)

    x, y, z, w = Rotation.from_matrix(rot).as_quat()
    return (float(w), float(x), float(y), float(z))


def default_timestep(tree: Tree, integrator: str = "implicitfast") -> tuple[float, float]:
    """(time step s, explicit limit s): TIMESTEP_SAFETY × the chain's explicit limit about q = 0.

    MuJoCo integrates joint springs explicitly with every integrator (its implicit ones are
    implicit in velocity only, and Euler in joint damping only), so a step above about 2/ω_max
    blows up; RK4 is explicit in the damping as well, so for it the limit includes damping
    (2(√(1 + ζₙ²) − ζₙ)/ωₙ over the modes). The safety factor leaves room for the stiffening
    of large motions and gravity. A chain with no springs gets MuJoCo's 2 ms.
    """
    limit, _ = tree.critical_time_step(damped=(integrator == "RK4"))
    if not math.isfinite(limit):
        return 0.002, limit
    return TIMESTEP_SAFETY * limit, limit


class _Backend(Protocol):
    def body(self, parent: Any, name: str, pos: Any, quat: Any) -> Any: ...
    def inertial(self, body: Any, mass: float, com: Any, inertia: Any) -> None: ...
    def joint(self, body: Any, joint: Joint, armature: float) -> None: ...
    def geom(self, body: Any, name: str, visual: Visual, contacts: bool) -> None: ...
    def site(self, body: Any, name: str) -> None: ...
    def motor(self, joint: str) -> None: ...
    def pd(self, pd: PD) -> None: ...


def _geom_size(v: Visual) -> list[float]:
    if v.shape == "box":
        return [s / 2 for s in v.size]
    if v.shape == "cylinder":
        return [v.size[0], v.size[1] / 2]
    return [v.size[0]]


def _pd_law(pd: PD) -> tuple[float, list[float], float]:
    """(gain, affine bias [b0, b1, b2], force limit) of MuJoCo's general actuator for ``pd``:
    force = gain·ctrl + b0 + b1·q + b2·q̇, clamped to ±limit (N·m)."""
    _, vs, ff = pd.setpoint(0.0)
    return pd.kp, [pd.kd * vs + ff, -pd.kp, -pd.kd], pd.torque_limit


def _check_actuators(tree: Tree, source: Any, actuators: Any) -> dict[str, PD]:
    """The PD actuators to export by joint name: ``actuators``, else the source's own."""
    if actuators is None:
        actuators = getattr(source, "actuators", ())
    if isinstance(actuators, PD):
        actuators = (actuators,)
    out: dict[str, PD] = {}
    driven = [j.name for j in tree.movable if j.role == "actuated"]
    for a in actuators:
        if not isinstance(a, PD):
            raise ExportError(f"actuators holds {a!r}: expected flexchain.PD")
        if a.joint not in driven or a.joint in out:
            raise ExportError(f"actuator on joint {a.joint!r}: expected one per driven joint "
                              f"of the chain ({', '.join(map(repr, driven)) or 'none'})")
        out[a.joint] = a
    return out


def _walk(tree: Tree, backend: _Backend, world: Any, contacts: bool,
          pds: dict[str, PD] | None = None) -> None:
    """Emit every body, joint, geom, site and actuator of ``tree`` through ``backend``."""
    bodies = tree.bodies
    # bodies MuJoCo would refuse: a joint without armature, and no mass or inertia of their own
    jointed = {j.child for j in tree.movable if not tree.armature[j.name]}
    # depth-first with an explicit stack: chains are thousands of bodies deep
    stack: list[tuple[Body, Any, bool]] = []
    root = backend.body(world, tree.root, (0.0, 0.0, 0.0), None)
    stack.append((bodies[tree.root], root, False))
    while stack:
        body, handle, is_moving = stack.pop()
        if body.mass > 0.0 or any(body.inertia):
            mass = body.mass if (body.mass > 0.0 or not is_moving) else MIN_MASS
            inertia = body.inertia
            if not any(inertia) and body.name in jointed:
                # a point mass on a joint (urdf_string(gazebo=True) puts one at a spatial
                # node): MuJoCo refuses zero inertia on a jointed body, give MIN_INERTIA
                inertia = (MIN_INERTIA,) * 3 + (0.0,) * 3
            backend.inertial(handle, mass, body.com, inertia)
        elif body.name in jointed:
            # MuJoCo refuses a body with a joint (without armature) but no mass and inertia,
            # e.g. the intermediate body between a spatial node's hinges: MIN_MASS, MIN_INERTIA
            backend.inertial(handle, MIN_MASS, body.com, (MIN_INERTIA,) * 3 + (0.0,) * 3)
        for k, visual in enumerate(body.visuals):
            backend.geom(handle, f"{body.name}_geom{k}" if k else f"{body.name}_geom", visual,
                         contacts)
        if body.name == tree.chain.tip_frame:
            backend.site(handle, body.name)
        pending = []
        for j in tree.children(body.name):
            child = backend.body(handle, j.child, j.origin, _quat(tree.rotations[j.name]))
            if j.role != "fixed":
                backend.joint(child, j, tree.armature[j.name])
            pending.append((bodies[j.child], child, is_moving or j.role != "fixed"))
        stack.extend(reversed(pending))
    for j in tree.movable:
        if pds and j.name in pds:
            backend.pd(pds[j.name])
        elif j.role == "actuated":
            backend.motor(j.name)


class _Xml:
    def __init__(self, root: etree._Element) -> None:
        self.root = root
        self.actuator: etree._Element | None = None

    def body(self, parent: etree._Element, name: str, pos: Any, quat: Any) -> etree._Element:
        el = etree.SubElement(parent, "body", name=name, pos=_nums(pos))
        if quat is not None:
            el.set("quat", _nums(quat))
        return el

    def inertial(self, body: etree._Element, mass: float, com: Any, inertia: Any) -> None:
        attrs = {"pos": _nums(com), "mass": _num(mass)}
        if any(inertia[3:]):
            attrs["fullinertia"] = _nums(inertia)
        else:
            attrs["diaginertia"] = _nums(inertia[:3])
        el = etree.Element("inertial", **attrs)
        body.insert(0, el)

    def joint(self, body: etree._Element, j: Joint, armature: float) -> None:
        kind = "slide" if getattr(j, "kind", "revolute") == "prismatic" else "hinge"
        attrs = {"name": j.name, "type": kind, "axis": _nums(j.axis),
                 "stiffness": _num(j.stiffness), "springref": _num(j.reference),
                 "damping": _num(j.damping), "limited": "false"}
        if armature:
            attrs["armature"] = _num(armature)
        etree.SubElement(body, "joint", **attrs)

    def geom(self, body: etree._Element, name: str, v: Visual, contacts: bool) -> None:
        attrs = {"name": name, "type": v.shape, "size": _nums(_geom_size(v)),
                 "pos": _nums(v.origin), "rgba": _nums(_rgba(v.material))}
        quat = _quat(rpy_matrix(v.rpy))
        if quat is not None:
            attrs["quat"] = _nums(quat)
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
        gain, bias, limit = _pd_law(pd)
        attrs = {"name": pd.joint, "joint": pd.joint, "gear": "1", "gaintype": "fixed",
                 "gainprm": _num(gain), "biastype": "affine", "biasprm": _nums(bias),
                 "ctrllimited": "false"}
        if math.isfinite(limit):
            attrs["forcelimited"], attrs["forcerange"] = "true", _nums((-limit, limit))
        etree.SubElement(self.actuator, "general", **attrs)


class _Spec:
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
        size = (_geom_size(v) + [0.0, 0.0])[:3]
        g = body.add_geom(name=name, type=kind, size=size, pos=list(v.origin),
                          rgba=list(_rgba(v.material)))
        quat = _quat(rpy_matrix(v.rpy))
        if quat is not None:
            g.quat = list(quat)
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
        gain, bias, limit = _pd_law(pd)
        act.gaintype, act.biastype = mj.mjtGain.mjGAIN_FIXED, mj.mjtBias.mjBIAS_AFFINE
        act.gainprm = [gain] + [0.0] * 9
        act.biasprm = bias + [0.0] * 7
        act.ctrllimited = mj.mjtLimited.mjLIMITED_FALSE
        if math.isfinite(limit):
            act.forcelimited = mj.mjtLimited.mjLIMITED_TRUE
            act.forcerange = [-limit, limit]


def _settings(tree: Tree, timestep: float | None, integrator: str | None
              ) -> tuple[float, str, StepReport]:
    """(step s, integrator, report) of an export: ``integrator`` None picks by the step."""
    if integrator is None:
        integrator = choose_integrator(tree, timestep)
    _check_integrator(integrator)
    if timestep is None:
        step = 0.001 if integrator == "discrete" else default_timestep(tree, integrator)[0]
        return step, integrator, step_report(tree, step, integrator)
    try:
        step = positive("timestep", timestep)
    except SpecError as exc:
        raise ExportError(f"{exc} (s)") from None
    return step, integrator, step_report(tree, step, integrator)


def _why(tree: Tree, timestep: float | None, report: StepReport) -> str:
    """The comment that says where the step comes from and what it costs."""
    if timestep is None and report.integrator != "discrete":
        damped = " and damping" if report.integrator == "RK4" else ""
        why = (f"timestep = {TIMESTEP_SAFETY:g} x the explicit stability limit "
               f"{report.explicit_limit:.6g} s (2/omega_max, omega_max the highest natural "
               f"frequency of the chain about its reference pose, from its springs{damped} and "
               "mass matrix): MuJoCo integrates joint springs explicitly with Euler, implicit, "
               "implicitfast and RK4, so larger steps diverge with them (integrator='discrete', "
               "MuJoCo >= 3.13, is implicit in the springs); the margin covers the stiffening "
               "of large motions and gravity.")
    else:
        why = "timestep given by the caller." if timestep is not None else "timestep 1 ms."
    return f"{why} {report.summary()}"


def mjcf_step_report(source: Any, *, timestep: float | None = None,
                     integrator: str | None = None, name: str = "flexchain",
                     limits: Limits | None = None) -> StepReport:
    """What :func:`to_mjcf`'s step and integrator cost the chain (stability, first modes).

    Same ``source``, ``timestep`` (s) and ``integrator`` as :func:`to_mjcf` (which writes
    :meth:`StepReport.summary` into the file's comment); see :class:`StepReport`.
    """
    return _settings(as_tree(source, name, limits=limits), timestep, integrator)[2]


def _check_integrator(integrator: str) -> None:
    if integrator not in INTEGRATORS:
        raise ExportError(f"integrator = {integrator!r} is invalid: expected one of "
                          + ", ".join(map(repr, INTEGRATORS)))


def to_mjcf(source: Any, *, timestep: float | None = None, integrator: str | None = None,
            gravity: bool = True, contacts: bool = False, name: str = "flexchain",
            limits: Limits | None = None, actuators: Any = None) -> str:
    """MJCF text of a link, chain, loaded model or flexchain URDF.

    Parameters
    ----------
    source : FlexibleLink, Chain, FlexModel, str or os.PathLike
        What to export (a URDF as a path or as text).
    timestep : float, optional
        MuJoCo time step, s. Default: half the explicit stability limit 2/ω_max of the chain
        (1 ms with ``integrator="discrete"``). The file's comment says where it comes from and
        what it costs (:func:`mjcf_step_report`: stability, first frequencies and damping).
    integrator : {"implicitfast", "implicit", "Euler", "RK4", "discrete"}, optional
        MuJoCo's integrator. Default: ``implicitfast`` when the step is within half the
        explicit limit, else ``discrete`` (MuJoCo >= 3.13: implicit in the springs, stable at
        any step with every segment kept; see :mod:`flexchain.export.mjcf_step`).
    gravity : bool
        Gravity (0, 0, −9.80665) m/s², or none.
    contacts : bool
        Let the beam's geoms collide (default: visual only, as in flexchain's physics).
    name : str
        Model name when ``source`` is a link.
    limits : Limits, optional
        Work limits; ``max_input_bytes`` caps a URDF source's size, bytes (default 32 MiB).
    actuators : sequence of flexchain.PD, optional
        PD actuators to write as ``general`` actuators in place of their joints' motors
        (default: the source's ``actuators``, a :class:`~flexchain.FlexModel`'s; ``()``: none).

    Returns
    -------
    str
        The MJCF document.

    Raises
    ------
    ExportError
        The chain nests deeper than MuJoCo's XML parser accepts (use :func:`mjcf_spec`), or a
        bad option.
    URDFError
        A URDF source that :func:`flexchain.read_urdf` refuses (larger than the cap, empty, ...).
    """
    tree = as_tree(source, name, limits=limits)
    step, integrator, report = _settings(tree, timestep, integrator)
    why = _why(tree, timestep, report)
    root = etree.Element("mujoco", model=tree.chain.name)
    root.append(etree.Comment(
        f" Generated by flexchain {__version__} from the chain {tree.chain.name!r} (SI units). "
        "Hinge stiffness N*m/rad about springref rad, damping N*m*s/rad, inertias about the "
        f"centre of mass in the body frame, kg*m^2. {why} "))
    etree.SubElement(root, "compiler", angle="radian", inertiafromgeom="false",
                     autolimits="true")
    g = (0.0, 0.0, -STANDARD_GRAVITY) if gravity else (0.0, 0.0, 0.0)
    etree.SubElement(root, "option", timestep=_num(step), integrator=integrator,
                     gravity=_nums(g))
    world = etree.SubElement(root, "worldbody")
    backend = _Xml(root)
    _walk(tree, backend, world, contacts, _check_actuators(tree, source, actuators))
    depth = _depth(root)
    if depth > MJCF_MAX_DEPTH:
        movable = len(tree.movable)
        raise ExportError(f"the MJCF of this chain ({movable} joints) nests elements {depth} deep; "
                          f"MuJoCo's XML parser accepts at most {MJCF_MAX_DEPTH}: build it with "
                          "flexchain.export.mjcf_spec(...) (MuJoCo's MjSpec API) or "
                          "mjcf_model(...)")
    etree.indent(root, space="  ")
    return etree.tostring(root, encoding="unicode") + "\n"


def _depth(el: etree._Element) -> int:
    deepest, stack = 0, [(el, 1)]
    while stack:
        node, d = stack.pop()
        deepest = max(deepest, d)
        stack.extend((c, d + 1) for c in node if isinstance(c.tag, str))
    return deepest


def write_mjcf(source: Any, path: str | os.PathLike[str], **options: Any) -> Path:
    """Write :func:`to_mjcf` of ``source`` to ``path`` atomically; returns the path.

    ``options`` are those of :func:`to_mjcf` (``limits=`` included). A path that cannot be
    written (a read-only folder, a full disk) raises :class:`~flexchain.errors.OutputPathError`
    naming it and the system's reason, and leaves any previous file as it was.
    """
    return write_text_atomic(path, to_mjcf(source, **options))


def _import_mujoco() -> Any:
    try:
        import mujoco
    except ImportError:
        raise ExportError("mjcf_spec and mjcf_model need MuJoCo: pip install mujoco") from None
    return mujoco


def mjcf_spec(source: Any, *, timestep: float | None = None, integrator: str | None = None,
              gravity: bool = True, contacts: bool = False, name: str = "flexchain",
              limits: Limits | None = None, actuators: Any = None) -> mujoco.MjSpec:
    """The model of :func:`to_mjcf` built as a ``mujoco.MjSpec`` (no XML, so any N).

    Same parameters as :func:`to_mjcf`; compile it with ``spec.compile()``. (``spec.to_xml()``
    of a chain deeper than :data:`MJCF_MAX_DEPTH` gives a file MuJoCo's parser cannot read.)
    """
    mujoco = _import_mujoco()
    tree = as_tree(source, name, limits=limits)
    step, integrator, report = _settings(tree, timestep, integrator)
    why = _why(tree, timestep, report)
    if not hasattr(mujoco.mjtIntegrator, f"mjINT_{integrator.upper()}"):
        raise ExportError(f"integrator = {integrator!r} needs MuJoCo >= 3.13 (this is "
                          f"{mujoco.__version__}): upgrade MuJoCo, or pass a step within the "
                          f"explicit limit {report.explicit_limit:.6g} s")
    spec = mujoco.MjSpec()
    spec.modelname = tree.chain.name
    spec.comment = why
    spec.compiler.degree = False
    spec.compiler.autolimits = True
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.option.timestep = step
    spec.option.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{integrator.upper()}")
    spec.option.gravity = [0.0, 0.0, -STANDARD_GRAVITY if gravity else 0.0]
    _walk(tree, _Spec(spec, mujoco), spec.worldbody, contacts,
          _check_actuators(tree, source, actuators))
    return spec


def mjcf_model(source: Any, **options: Any) -> mujoco.MjModel:
    """A compiled ``mujoco.MjModel`` of ``source`` (through :func:`mjcf_spec`, so any N)."""
    return mjcf_spec(source, **options).compile()
