"""Drake (pydrake): a flexchain model in a ``MultibodyPlant``, springs included.

Drake's URDF parser reads flexchain's links, inertias, revolute (and prismatic) joints and their
``<dynamics damping>``, but not the springs: URDF has no stiffness tag, and Drake skips the
``<gazebo>`` extension that carries them. :func:`add_to_plant` parses the URDF with Drake's own
:class:`pydrake.multibody.parsing.Parser` and adds what it leaves out:

* a ``RevoluteSpring`` (``PrismaticSpring`` for an axial joint) of stiffness k (N·m/rad, N/m)
  about the reference q_ref (rad, m) for every elastic joint;
* a ``JointActuator`` for every driven joint, with the joint's reflected rotor inertia
  (armature, kg·m²) as Drake's rotor inertia at gear ratio 1, so M(q) is flexchain's;
* a weld of the root link (the clamp) to the world frame, unless the URDF has a ``world`` link;
* a mass of :data:`DRAKE_MIN_MASS` on a link that has rotational inertia but no mass (a hub's
  rotor): Drake's parser drops the inertia of a massless link. flexchain puts a hub's inertia
  centre on the hub axis, a point that does not move, so there the added mass changes no
  dynamics; on a robot's own such link it adds 1e-9 kg at that link's centre of mass.

A URDF whose meshes name ``package://`` URIs needs ``package_dirs`` once the plant has a
``SceneGraph``; Drake's parser then reads the meshes itself (and refuses what it cannot read,
such as an ``.stl`` collision mesh: the error says so).

pydrake is imported only when :func:`add_to_plant` is called.
"""

from __future__ import annotations

import os
import re
from typing import Any

from flexchain.chain.chain import Chain
from flexchain.description.arm import Arm
from flexchain.description.link import FlexibleLink
from flexchain.errors import ExportError
from flexchain.export.source import as_tree
from flexchain.limits import Limits
from flexchain.optional import require

__all__ = ["add_to_plant", "drake_urdf", "DRAKE_MIN_MASS"]

#: Mass (kg) given to a link that has rotational inertia but no mass, at its centre of mass.
DRAKE_MIN_MASS = 1e-9


def drake_urdf(source: Any, name: str = "flexchain", *, limits: Limits | None = None) -> str:
    """The URDF text :func:`add_to_plant` gives Drake's parser.

    Parameters
    ----------
    source : FlexibleLink, Arm, Chain, FlexModel, str or os.PathLike
        A link or an arm (written with :func:`flexchain.urdf_string`), a loaded model (the URDF
        it was loaded from), or a flexchain URDF (a path or its text, a spliced robot too).
    name : str
        Robot name when ``source`` is a link or an arm.
    limits : Limits, optional
        Work limits; ``max_input_bytes`` caps a URDF's size, bytes (default 32 MiB).

    Returns
    -------
    str
        The URDF, with :data:`DRAKE_MIN_MASS` kg on every link that has rotational inertia
        (kg·m²) but no mass.
    """
    from lxml import etree

    from flexchain.io.urdf_read import parse_xml
    from flexchain.io.urdf_source import urdf_text
    from flexchain.io.urdf_write import format_number, urdf_string

    if isinstance(source, (FlexibleLink, Arm, Chain)):
        text = urdf_string(source, name)
    elif hasattr(source, "info") and hasattr(source, "tip_frame"):   # a loaded model
        text = source.info.text
    else:
        text = urdf_text(source, limits)
    root = parse_xml(text)
    changed = False
    for inertial in root.iterfind("link/inertial"):
        mass, inertia = inertial.find("mass"), inertial.find("inertia")
        if mass is None or inertia is None or float(mass.get("value", "0")) != 0.0:
            continue
        if any(float(inertia.get(k, "0")) != 0.0 for k in ("ixx", "iyy", "izz")):
            mass.set("value", format_number(DRAKE_MIN_MASS))
            changed = True
    if not changed:
        return text
    return '<?xml version="1.0"?>\n' + etree.tostring(root, encoding="unicode") + "\n"


def add_to_plant(source: Any, plant: Any, *, name: str = "flexchain",
                 package_dirs: tuple[str | os.PathLike[str], ...] | list[Any] = (),
                 limits: Limits | None = None) -> Any:
    """Add a flexchain model to a pydrake ``MultibodyPlant``, with its springs and damping.

    Parameters
    ----------
    source : FlexibleLink, Arm, Chain, FlexModel, str or os.PathLike
        What to add: a link or an arm, a loaded model, or a flexchain URDF (a path or its
        text; a robot made by :func:`flexchain.splice` or :func:`flexchain.attach` too).
    plant : pydrake.multibody.plant.MultibodyPlant
        A plant not finalized yet (continuous or discrete). Its gravity is left as it is
        (Drake's default is 9.81 m/s² along −z; flexchain's 9.80665 m/s²:
        ``plant.mutable_gravity_field().set_gravity_vector([0, 0, -9.80665])``).
    name : str
        Robot name when ``source`` is a link or an arm.
    package_dirs : sequence of paths
        Folders holding the ``package://NAME/`` packages the URDF's meshes name (as for
        :func:`flexchain.load`); each ``folder/NAME`` found is given to Drake's package map.
    limits : Limits, optional
        Work limits; ``max_input_bytes`` caps a URDF's size, bytes (default 32 MiB).

    Returns
    -------
    pydrake.multibody.tree.ModelInstanceIndex
        The model instance added. Elastic joints carry a ``RevoluteSpring`` (N·m/rad about the
        reference, rad) or ``PrismaticSpring`` (N/m, m) and the URDF's damping (N·m·s/rad, read
        by Drake's parser); driven joints a ``JointActuator`` named like the joint, whose rotor
        inertia is the joint's armature (kg·m²). The root is welded to the world frame unless
        the URDF has a ``world`` link. Call ``plant.Finalize()`` afterwards.

    Raises
    ------
    ExportError
        pydrake is not installed, the plant is finalized, or Drake's parser refuses the URDF.
    URDFError
        ``source`` is not a URDF flexchain can read.
    """
    parsing = require("pydrake.multibody.parsing", "add_to_plant", "'flexchain[drake]'")
    elements = require("pydrake.multibody.tree", "add_to_plant", "'flexchain[drake]'")
    Parser, PrismaticSpring, RevoluteSpring = (  # noqa: N806 - Drake's class names
        parsing.Parser, elements.PrismaticSpring, elements.RevoluteSpring)
    if plant.is_finalized():
        raise ExportError("plant: add_to_plant needs a MultibodyPlant that is not finalized yet "
                          "(call plant.Finalize() after it)")
    text = drake_urdf(source, name, limits=limits)
    tree = as_tree(text, limits=limits)
    parser = Parser(plant)
    _add_packages(parser, text, package_dirs)
    try:
        instances = parser.AddModelsFromString(text, "urdf")
    except RuntimeError as exc:
        raise ExportError(f"Drake's parser refused the URDF: {exc}") from None
    instance = instances[0]
    if not re.search(r"<link\s+name=[\"']world[\"']", text):
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(tree.root, instance))
    for joint in tree.chain.joints:
        if joint.role == "elastic":
            drake_joint = plant.GetJointByName(joint.name, instance)
            spring = PrismaticSpring if joint.kind == "prismatic" else RevoluteSpring
            plant.AddForceElement(spring(drake_joint, float(joint.reference),
                                         float(joint.stiffness)))
        elif joint.role == "actuated":
            actuator = plant.AddJointActuator(joint.name,
                                              plant.GetJointByName(joint.name, instance))
            actuator.set_default_rotor_inertia(float(joint.armature))
            actuator.set_default_gear_ratio(1.0)
    return instance


def _add_packages(parser: Any, text: str, package_dirs: Any) -> None:
    """Give Drake's package map ``folder/NAME`` for every ``package://NAME/`` the URDF names."""
    from pathlib import Path

    names = set(re.findall(r"package://([^/\"'<>\s]+)/", text))
    packages = parser.package_map()
    for name in sorted(names):
        if packages.Contains(name):
            continue
        for folder in package_dirs:
            path = Path(folder) / name
            if path.is_dir():
                packages.Add(name, str(path))
                break
