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
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from lxml import etree

from flexchain._version import __version__
from flexchain.chain.chain import Body
from flexchain.chain.tree import Tree
from flexchain.description.actuator import PD
from flexchain.errors import ExportError, SpecError, UnstableStepWarning
from flexchain.export.mjcf_backends import Backend, SpecBackend, XmlBackend
from flexchain.export.mjcf_backends import num as _num
from flexchain.export.mjcf_backends import nums as _nums
from flexchain.export.mjcf_backends import quat as _quat
from flexchain.export.mjcf_robot import RobotFeatures, add_to_spec, add_to_xml, robot_features
from flexchain.export.mjcf_step import (
    TIMESTEP_SAFETY,
    StepReport,
    choose_integrator,
    explicit_limit,
    step_report,
)
from flexchain.export.source import as_tree
from flexchain.io.atomic import write_text_atomic
from flexchain.limits import Limits
from flexchain.optional import require
from flexchain.units import STANDARD_GRAVITY
from flexchain.validation import gravity_vector, positive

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

def default_timestep(tree: Tree, integrator: str = "implicitfast") -> tuple[float, float]:
    """(time step s, explicit limit s): TIMESTEP_SAFETY × the chain's explicit limit about q = 0.

    MuJoCo integrates joint springs explicitly with every integrator (its implicit ones are
    implicit in velocity only, and Euler in joint damping only), so a step above about 2/ω_max
    blows up; RK4 is explicit in the damping as well, so for it the limit includes damping
    (2(√(1 + ζₙ²) − ζₙ)/ωₙ over the modes). The safety factor leaves room for the stiffening
    of large motions and gravity. A chain with no springs gets MuJoCo's 2 ms.
    """
    limit = explicit_limit(tree, integrator)
    return _default_step(limit), limit


def _default_step(limit: float) -> float:
    """TIMESTEP_SAFETY × the explicit ``limit`` (s); MuJoCo's 2 ms without one (inf)."""
    return TIMESTEP_SAFETY * limit if math.isfinite(limit) else 0.002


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


def _walk(tree: Tree, backend: Backend, world: Any, contacts: bool,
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


def _gains(tree: Tree, pds: dict[str, PD]) -> tuple[np.ndarray, np.ndarray]:
    """(kp N·m/rad, kd N·m·s/rad) of the PD actuators on each movable joint, 0 where none."""
    kp = np.array([pds[j.name].kp if j.name in pds else 0.0 for j in tree.movable])
    kd = np.array([pds[j.name].kd if j.name in pds else 0.0 for j in tree.movable])
    return kp, kd


def _settings(tree: Tree, timestep: float | None, integrator: str | None,
              pds: dict[str, PD]) -> tuple[float, str, StepReport]:
    """(step s, integrator, report) of an export with the PD actuators ``pds`` (their gains
    stiffen and damp their joints): ``integrator`` None picks by the step."""
    if timestep is not None:
        try:
            timestep = positive("timestep", timestep)
        except SpecError as exc:
            raise ExportError(f"{exc} (s)") from None
    if integrator is not None:
        _check_integrator(integrator)
    kp, kd = _gains(tree, pds)
    try:
        undamped = tree.critical_time_step(kp=kp)[0]   # the costly part: once per export
    except ExportError:                            # a joint that moves no mass
        if timestep is None:
            raise
        integrator = integrator or "implicitfast"
        return timestep, integrator, StepReport(timestep, integrator, math.nan, True, (), (),
                                                (), ())
    if integrator is None:
        integrator = choose_integrator(tree, timestep, undamped)
    limit = explicit_limit(tree, integrator, kp, kd, undamped)
    if timestep is None:
        timestep = 0.001 if integrator == "discrete" else _default_step(limit)
    return timestep, integrator, step_report(tree, timestep, integrator, limit=limit, kp=kp,
                                             kd=kd)


def _features(tree: Tree, source: Any, limits: Limits | None,
              package_dirs: Any) -> RobotFeatures:
    driven = {j.name for j in tree.movable if j.role == "actuated"}
    return robot_features(source, driven, limits=limits, package_dirs=package_dirs)


def _why(tree: Tree, timestep: float | None, report: StepReport) -> str:
    """The comment that says where the step comes from and what it costs."""
    if timestep is None and report.integrator != "discrete":
        damped = " and damping" if report.integrator == "RK4" else ""
        why = (f"timestep = {TIMESTEP_SAFETY:g} x the explicit stability limit "
               f"{report.explicit_limit:.6g} s (2/omega_max, omega_max the highest natural "
               "frequency of the chain about its reference pose, from its springs, its "
               f"actuators' gains{damped} and "
               "mass matrix): MuJoCo integrates joint springs explicitly with Euler, implicit, "
               "implicitfast and RK4, so larger steps diverge with them (integrator='discrete', "
               "MuJoCo >= 3.13, is implicit in the springs); the margin covers the stiffening "
               "of large motions and gravity.")
    else:
        why = "timestep given by the caller." if timestep is not None else "timestep 1 ms."
    return f"{why} {report.summary()}"


def mjcf_step_report(source: Any, *, timestep: float | None = None,
                     integrator: str | None = None, name: str = "flexchain",
                     limits: Limits | None = None, actuators: Any = None) -> StepReport:
    """What :func:`to_mjcf`'s step and integrator cost the chain (stability, first modes).

    Same ``source``, ``timestep`` (s), ``integrator`` and ``actuators`` (their gains stiffen
    and damp their joints) as :func:`to_mjcf` (which writes :meth:`StepReport.summary` into
    the file's comment); see :class:`StepReport`.
    """
    tree = as_tree(source, name, limits=limits)
    return _settings(tree, timestep, integrator, _check_actuators(tree, source, actuators))[2]


def _gravity(source: Any, gravity: Any) -> tuple[float, float, float]:
    """The exported gravity, m/s²: the source's (True), none (False) or the vector given."""
    if isinstance(gravity, (bool, np.bool_)):
        own = getattr(source, "gravity", None) if gravity else (0.0, 0.0, 0.0)
        return (0.0, 0.0, -STANDARD_GRAVITY) if own is None else gravity_vector(own)
    try:
        return gravity_vector(gravity)
    except SpecError as exc:
        raise ExportError(f"{exc}, or True / False") from None


def _check_integrator(integrator: str) -> None:
    if integrator not in INTEGRATORS:
        raise ExportError(f"integrator = {integrator!r} is invalid: expected one of "
                          + ", ".join(map(repr, INTEGRATORS)))


def to_mjcf(source: Any, *, timestep: float | None = None, integrator: str | None = None,
            gravity: Any = True, contacts: bool = False, name: str = "flexchain",
            limits: Limits | None = None, actuators: Any = None,
            package_dirs: Any = None) -> str:
    """MJCF text of a link, chain, loaded model or flexchain URDF.

    Parameters
    ----------
    source : FlexibleLink, Chain, FlexModel, str or os.PathLike
        What to export (a URDF as a path or as text).
    timestep : float, optional
        MuJoCo time step, s. Default: half the explicit stability limit 2/ω_max of the chain
        with its PD actuators' gains (1 ms with ``integrator="discrete"``). The file's comment
        says where it comes from and what it costs (:func:`mjcf_step_report`: stability,
        first frequencies and damping).
    integrator : {"implicitfast", "implicit", "Euler", "RK4", "discrete"}, optional
        MuJoCo's integrator. Default: ``implicitfast`` when the step is within half the
        explicit limit, else ``discrete`` (MuJoCo >= 3.13: implicit in the springs, stable at
        any step with every segment kept; see :mod:`flexchain.export.mjcf_step`).
    gravity : bool or sequence of 3 float
        ``<option gravity>``, m/s²: True for the source's (a FlexModel's or a spec's
        ``gravity``, else (0, 0, −9.80665)), False for none, or a vector (gx, gy, gz).
    contacts : bool
        Let the beam's geoms collide (default: visual only, as in flexchain's physics).
    name : str
        Model name when ``source`` is a link.
    limits : Limits, optional
        Work limits; ``max_input_bytes`` caps a URDF source's size, bytes (default 32 MiB).
    actuators : sequence of flexchain.PD, optional
        PD actuators to write as ``general`` actuators in place of their joints' motors
        (default: the source's ``actuators``, a :class:`~flexchain.FlexModel`'s; ``()``: none).
    package_dirs : sequence of path, optional
        Folders holding the packages of a robot URDF's ``package://`` meshes. A URDF source
        (a path, its text, a model loaded from one) keeps its meshes, its driven joints'
        position limits and its mimic joints (as equality constraints): see
        :mod:`flexchain.export.mjcf_robot`.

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

    Warns
    -----
    UnstableStepWarning
        ``integrator`` integrates the springs explicitly and ``timestep`` is above its limit.
    """
    tree = as_tree(source, name, limits=limits)
    pds = _check_actuators(tree, source, actuators)
    step, integrator, report = _settings(tree, timestep, integrator, pds)
    if not report.stable:
        warnings.warn(report.summary(), UnstableStepWarning, stacklevel=2)
    features = _features(tree, source, limits, package_dirs)
    why = f"{_why(tree, timestep, report)} {features.note()}".rstrip()
    root = etree.Element("mujoco", model=tree.chain.name)
    comment = (f" Generated by flexchain {__version__} from the chain {tree.chain.name!r} (SI "
               "units). Hinge stiffness N*m/rad about springref rad, damping N*m*s/rad, "
               f"inertias about the centre of mass in the body frame, kg*m^2. {why} ")
    root.append(etree.Comment(comment.replace("--", "- -")))   # names may hold "--"
    etree.SubElement(root, "compiler", angle="radian", inertiafromgeom="false",
                     autolimits="true")
    g = _gravity(source, gravity)
    etree.SubElement(root, "option", timestep=_num(step), integrator=integrator,
                     gravity=_nums(g))
    world = etree.SubElement(root, "worldbody")
    backend = XmlBackend(root)
    _walk(tree, backend, world, contacts, pds)
    add_to_xml(root, features, contacts, step)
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


def mjcf_spec(source: Any, *, timestep: float | None = None, integrator: str | None = None,
              gravity: Any = True, contacts: bool = False, name: str = "flexchain",
              limits: Limits | None = None, actuators: Any = None,
              package_dirs: Any = None) -> mujoco.MjSpec:
    """The model of :func:`to_mjcf` built as a ``mujoco.MjSpec`` (no XML, so any N).

    Same parameters as :func:`to_mjcf`; compile it with ``spec.compile()``. (``spec.to_xml()``
    of a chain deeper than :data:`MJCF_MAX_DEPTH` gives a file MuJoCo's parser cannot read.)
    """
    mujoco = require("mujoco", "mjcf_spec and mjcf_model", "mujoco")
    tree = as_tree(source, name, limits=limits)
    pds = _check_actuators(tree, source, actuators)
    step, integrator, report = _settings(tree, timestep, integrator, pds)
    if not report.stable:
        warnings.warn(report.summary(), UnstableStepWarning, stacklevel=2)
    features = _features(tree, source, limits, package_dirs)
    why = f"{_why(tree, timestep, report)} {features.note()}".rstrip()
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
    spec.option.gravity = list(_gravity(source, gravity))
    _walk(tree, SpecBackend(spec, mujoco), spec.worldbody, contacts, pds)
    add_to_spec(spec, mujoco, features, contacts, step)
    return spec


def mjcf_model(source: Any, **options: Any) -> mujoco.MjModel:
    """A compiled ``mujoco.MjModel`` of ``source`` (through :func:`mjcf_spec`, so any N)."""
    return mjcf_spec(source, **options).compile()
