"""URDF text from a chain, through the Jinja2 templates in ``urdf_templates/``.

This is the only place flexchain writes URDF XML. Numbers are written with Python's ``repr``,
the shortest decimal that reads back to the same float, so a load gives back exactly the
stiffness, damping and masses that were written.
"""

from __future__ import annotations

import functools
import math
import os
import warnings
from collections.abc import Iterable
from importlib import resources
from pathlib import Path
from typing import Any

import jinja2

from flexchain._version import __version__
from flexchain.chain import discretize
from flexchain.chain.chain import Chain
from flexchain.chain.point_mass import gazebo_tree
from flexchain.chain.tree import chain_tree, tip_frame_pose
from flexchain.description.arm import Arm
from flexchain.description.link import FlexibleLink
from flexchain.errors import ExportError
from flexchain.io.atomic import write_text_atomic
from flexchain.validation import xml_name

__all__ = ["urdf_string", "write_urdf", "template_dir", "fragment_urdf"]

_TEMPLATE = "chain.urdf.j2"


def template_dir() -> Path:
    """Folder holding the URDF templates.

    Installed wheels carry them as ``flexchain/urdf_templates``; a source checkout (an editable
    install, or tests run from the tree) uses the top-level ``urdf_templates/``.
    """
    packaged = resources.files("flexchain") / "urdf_templates"
    if packaged.is_dir():
        return Path(str(packaged))
    source_tree = Path(__file__).resolve().parents[3] / "urdf_templates"
    if source_tree.is_dir():
        return source_tree
    raise FileNotFoundError(f"flexchain's URDF templates are missing (looked in {packaged} and "
                            f"{source_tree}); reinstall flexchain")


def format_number(x: Any) -> str:
    value = float(x)
    if not math.isfinite(value):
        raise ValueError(f"refusing to write a non-finite number ({value}) into a URDF")
    return repr(value + 0.0)  # + 0.0 turns -0.0 into 0.0


def format_numbers(values: Iterable[Any]) -> str:
    if isinstance(values, (int, float)):
        return format_number(values)
    return " ".join(format_number(v) for v in values)


@functools.lru_cache(maxsize=4)
def _environment(folder: str) -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(folder),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )
    env.filters["num"] = format_number
    env.filters["nums"] = format_numbers
    env.globals["pi"] = math.pi
    return env


def urdf_string(item: FlexibleLink | Chain | Arm, robot_name: str = "flexchain", *,
                world: bool = False, gazebo: bool | None = None) -> str:
    """URDF text of a flexible link (or of an already discretized chain).

    Parameters
    ----------
    item : FlexibleLink, Arm or Chain
        What to write. A link or an arm is discretized first
        (:func:`flexchain.chain.discretize`).
    robot_name : str
        The ``<robot name>`` of a link (a chain or an arm carries its own).
    world : bool
        Add a ``world`` link and a fixed joint ``world_fixed`` to the root, which Gazebo needs
        to clamp the model (without it Gazebo leaves the model free-floating).
    gazebo : bool or None
        Give every massless link (SDFormat's URDF converter, which Gazebo uses, drops one with
        everything below it) a point mass moved from the nearest massive body to a point fixed
        on both, which leaves M(q), gravity and the total mass unchanged to rounding (see
        :mod:`flexchain.chain.point_mass`); the moves are recorded in the ``<flexchain>``
        element (``<gazebo_point_mass>``), and :func:`flexchain.read_urdf` reports the masses
        of the plain spec. The default (None) does so, so that ``ign sdf -p`` and Gazebo keep
        every link (the donor pieces' masses then differ from ρ·A·l by the moved 1 %, kg),
        except where no exact move exists (a uniform-layout spatial link with ``axial``): that
        file is written plain with a UserWarning naming the link Gazebo will drop. ``True``
        raises :class:`~flexchain.errors.ExportError` there instead; ``False`` writes every
        piece with exactly the mass of the beam length it stands for, which SDFormat's
        converter cuts short at the first massless link.

    Returns
    -------
    str
        A complete URDF: rigid pieces with mass (kg) and inertia (kg·m²), revolute joints with
        spring stiffness (N·m/rad) in Gazebo extensions and damping (N·m·s/rad), and a
        ``<flexchain>`` metadata element with the beam parameters (SI units), and a Gazebo
        ``<frame>`` for the tip (SDFormat merges the fixed tip link into its parent).
    """
    chain = (item if isinstance(item, Chain)
             else discretize(item, xml_name("robot_name", robot_name)))
    return _render(chain, world=world, gazebo=gazebo)


def fragment_urdf(chain: Chain, carriers: Iterable[str] = ()) -> str:
    """URDF text of a chain to be inserted into a robot (:func:`flexchain.splice`).

    As :func:`urdf_string` with its defaults, and a massless body of ``carriers`` (the chain's
    bodies the robot's joints will hang on, such as a tip without payload) also gets a point
    mass, moved within its rigid group, so that Gazebo keeps the robot below it (masses kg).
    """
    return _render(chain, world=False, gazebo=None, carriers=tuple(carriers))


def _render(chain: Chain, *, world: bool, gazebo: bool | None,
            carriers: tuple[str, ...] = ()) -> str:
    tree = chain_tree(chain)
    moves: tuple[Any, ...] = ()
    if gazebo or gazebo is None:
        try:
            tree, moves = gazebo_tree(tree, carriers)
        except ExportError as exc:
            if gazebo:
                raise
            warnings.warn(f"{exc}; writing the URDF without Gazebo's point masses: Gazebo's URDF "
                          "converter drops that link and everything below it (the SDF export "
                          "is refused likewise)", UserWarning, stacklevel=3)
        chain = tree.chain
    template = _environment(str(template_dir())).get_template(_TEMPLATE)
    return template.render(chain=chain, version=__version__, gazebo_tip=tip_frame_pose(tree),
                           world=tree.root if world else None, point_masses=moves)


def write_urdf(item: FlexibleLink | Chain | Arm, path: str | os.PathLike[str],
               robot_name: str = "flexchain", *, world: bool = False,
               gazebo: bool | None = None) -> Path:
    """Write the URDF of ``item`` to ``path`` atomically and return the path.

    Parameters
    ----------
    item : FlexibleLink, Arm or Chain
        What to write (SI units throughout, see :func:`urdf_string`).
    path : str or os.PathLike
        Destination file; its folder must exist. Either the whole file is written or, on any
        error, nothing (a previous file at ``path`` is left as it was).
    robot_name : str
        The ``<robot name>``.
    world : bool
        Add a ``world`` link fixed to the root (see :func:`urdf_string`).
    gazebo : bool or None
        Give massless links a mass for Gazebo without changing the dynamics (default: where
        it can be done exactly; see :func:`urdf_string`).

    Raises
    ------
    OutputPathError
        ``path`` cannot be written (a directory, a missing or read-only folder, a full disk):
        the message names it and the system's reason; a previous file is left as it was.
    """
    return write_text_atomic(path, urdf_string(item, robot_name, world=world, gazebo=gazebo))
