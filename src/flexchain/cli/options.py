"""The command line's shared options and their parsing: the link, the model, the pose, loads.

Lengths in m, angles in rad, forces in N, moments in N·m, masses in kg.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from flexchain.description.beam import Beam
from flexchain.description.link import BENDINGS, LAYOUTS, PLANES, FlexibleLink, Hub
from flexchain.errors import FlexchainError, SpecError
from flexchain.limits import Limits

__all__ = ["CLIError", "add_beam_options", "link_from_args", "load_model", "add_pose_options",
           "parse_pose", "output_path", "add_load_options", "add_mount_options", "GAZEBO_HELP",
           "parse_energy_tol", "vec", "add_limit_option", "limits_from_args"]


class CLIError(FlexchainError, ValueError):
    """A command-line usage error."""


def add_beam_options(p: argparse.ArgumentParser) -> None:
    """The flags of a flexible link: beam (m, Pa, kg/m³), discretization and payload (kg)."""
    g = p.add_argument_group("beam (SI units; ignored when a spec file is given)")
    g.add_argument("--length", type=float, default=0.5, help="beam length, m (default 0.5)")
    g.add_argument("--section", choices=("rectangular", "circular", "tube"),
                   default="rectangular", help="cross-section (default rectangular)")
    g.add_argument("--width", type=float, default=0.08,
                   help="rectangle width (along y), m (default 0.08)")
    g.add_argument("--thickness", type=float, default=0.001,
                   help="rectangle thickness (along z), m (default 0.001)")
    g.add_argument("--diameter", type=float, help="rod diameter, m (circular section)")
    g.add_argument("--outer-diameter", type=float, help="tube outer diameter, m")
    g.add_argument("--inner-diameter", type=float, help="tube inner diameter, m")
    g.add_argument("--youngs-modulus", type=float, default=200e9,
                   help="Young's modulus, Pa (default 200e9, steel)")
    g.add_argument("--density", type=float, default=7850.0,
                   help="density, kg/m^3 (default 7850, steel)")
    g.add_argument("--poisson-ratio", type=float, help="Poisson's ratio (default 0.3)")
    g.add_argument("--shear-modulus", type=float,
                   help="shear modulus, Pa (instead of --poisson-ratio)")
    g = p.add_argument_group("discretization and payload")
    g.add_argument("--segments", type=int, default=50,
                   help="number of elastic joints N (default 50)")
    g.add_argument("--layout", choices=LAYOUTS, default="hencky",
                   help="joint layout (default hencky; uniform is the seed paper's)")
    g.add_argument("--plane", choices=PLANES, default="vertical",
                   help="bending plane (default vertical: joints about y)")
    g.add_argument("--bending", choices=BENDINGS, default="planar",
                   help="planar (default: one bending joint per node, in --plane) or spatial "
                        "(bending about y and z and torsion about x at every node)")
    g.add_argument("--axial", action="store_true",
                   help="add an axial-stretch prismatic joint (E*A/l, N/m) at every node")
    g.add_argument("--tip-mass", type=float, default=0.0, help="tip payload, kg (default 0)")
    g.add_argument("--damping-ratio", type=float,
                   help="modal damping ratio of mode 1 (dimensionless)")
    g.add_argument("--joint-damping", type=float, help="viscous damping per joint, N*m*s/rad")
    g.add_argument("--hub-inertia", type=float, help="add a driven hub of this inertia, kg*m^2")
    g.add_argument("--hub-axis", choices=("z", "y"), default="z", help="hub axis (default z)")
    g.add_argument("--name-prefix", default="", help="prefix of link and joint names")


def link_from_args(a: argparse.Namespace) -> FlexibleLink:
    """The :class:`FlexibleLink` the beam flags describe (SI units)."""
    common = dict(youngs_modulus=a.youngs_modulus, density=a.density,
                  shear_modulus=a.shear_modulus, poisson_ratio=a.poisson_ratio)
    if a.section == "rectangular":
        beam = Beam.rectangular(a.length, a.width, a.thickness, **common)
    elif a.section == "circular":
        beam = Beam.circular(a.length, _required(a.diameter, "--diameter"), **common)
    else:
        beam = Beam.tube(a.length, _required(a.outer_diameter, "--outer-diameter"),
                         _required(a.inner_diameter, "--inner-diameter"), **common)
    hub = None if a.hub_inertia is None else Hub(a.hub_inertia, a.hub_axis)
    return FlexibleLink(beam, segments=a.segments, layout=a.layout, tip_mass=a.tip_mass,
                        damping_ratio=a.damping_ratio, joint_damping=a.joint_damping,
                        name_prefix=a.name_prefix, plane=a.plane, hub=hub,
                        bending=a.bending, axial=a.axial)


def _required(value: float | None, flag: str) -> float:
    if value is None:
        raise CLIError(f"{flag} is required for this section")
    return value


def load_model(source: str, tip_frame: str | None = None, mimic: str = "follow",
               limits: Limits | None = None,
               gravity: Sequence[float] | None = None):  # -> FlexModel
    """A model from a URDF file or a TOML spec file (``tip_frame``: any frame of a URDF;
    ``limits`` caps the file's size; ``gravity``, m/s² in the base frame, else the spec's,
    else (0, 0, −9.80665))."""
    from flexchain.errors import MimicJointWarning
    from flexchain.flexmodel import build, load
    from flexchain.io.spec import load_spec

    if source.endswith(".toml"):
        return build(load_spec(source, limits=limits), gravity=gravity)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", MimicJointWarning)
        model = load(Path(source), tip_frame=tip_frame, mimic=mimic, limits=limits,
                     gravity=gravity)
    for w in caught:     # --mimic independent was asked for: a note, not a Python warning
        if issubclass(w.category, MimicJointWarning):
            print(f"flexchain: note: {w.message}", file=sys.stderr)
        else:            # pragma: no cover - nothing else warns while loading
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return model


def add_limit_option(p: argparse.ArgumentParser) -> None:
    """``--limit NAME=VALUE``: a field of :class:`flexchain.limits.Limits` (repeatable)."""
    names = ", ".join(f.name for f in dataclasses.fields(Limits))
    p.add_argument("--limit", action="append", default=[], metavar="NAME=VALUE",
                   help="change a work limit, in the units of flexchain.limits.Limits "
                        f"(repeatable; one of {names}), e.g. --limit max_input_bytes=1e8")


def limits_from_args(a: argparse.Namespace) -> Limits | None:
    """The :class:`Limits` that ``--limit NAME=VALUE`` options give (None when there is none)."""
    items = getattr(a, "limit", None) or []
    if not items:
        return None
    kinds = {f.name: f.type for f in dataclasses.fields(Limits)}
    names = ", ".join(kinds)
    changes: dict[str, float] = {}
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise CLIError(f"--limit {item!r} is invalid: expected NAME=VALUE, NAME one of {names}")
        if name not in kinds:
            raise CLIError(f"--limit {name!r} is not a limit: expected one of {names}")
        if name in changes:
            raise CLIError(f"--limit {name!r} is given twice")
        changes[name] = _limit_value(name, text.strip(), kinds[name])
    try:
        return Limits().replace(**changes)
    except SpecError as exc:
        raise CLIError(f"--limit {exc.field.removeprefix('limits.')}={exc.value!r} is invalid: "
                       f"expected {exc.valid}") from None


def _limit_value(name: str, text: str, kind: Any) -> float:
    """The number ``--limit NAME=TEXT`` gives; an integer for an integer limit (1e8 allowed)."""
    integer = kind in ("int", int)
    try:
        return int(text)
    except ValueError:
        pass
    try:
        value = float(text)
    except ValueError:
        raise CLIError(f"--limit {name}={text!r} is invalid: expected "
                       f"{'an integer' if integer else 'a number'}") from None
    if integer:
        if not value.is_integer():
            raise CLIError(f"--limit {name}={text!r} is invalid: expected an integer >= 1")
        return int(value)
    return value


def add_pose_options(p: argparse.ArgumentParser) -> None:
    """``--pose JOINT=VALUE`` (rad or m) and ``--mimic``."""
    g = p.add_argument_group("robot pose (a URDF with driven joints, e.g. a spliced robot)")
    g.add_argument("--pose", nargs="+", action="extend", metavar="JOINT=VALUE", default=[],
                   help="angle (rad) or offset (m) of a driven joint, held there by its motor "
                        "in `static` (repeatable; others at 0; every joint, mimic ones included, "
                        "must be within its limits)")
    g.add_argument("--mimic", choices=("follow", "independent"), default="follow",
                   help="mimic joints follow the joint they mimic (default) or are independent")


def parse_pose(model, items: Sequence[str]) -> np.ndarray | None:  # (FlexModel, ...)
    """q with the driven joints set by ``--pose JOINT=VALUE`` (rad or m), the springs at rest
    (None when no ``--pose`` is given: the default start). Every driven joint and every mimic
    follower is then checked against its limits, those not given too (at 0)."""
    q = model.neutral()
    names = model.joint_names
    driven = [n for n, a in zip(names, model.actuated, strict=True) if a]
    lower, upper = model.model.lowerPositionLimit, model.model.upperPositionLimit
    seen: set[str] = set()
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise CLIError(f"--pose {item!r} is invalid: expected JOINT=VALUE (rad or m)")
        if name in model.mimic_joints:
            raise CLIError(f"--pose {name!r} is a mimic joint (it follows "
                           f"{model.mimic_joints[name][0]!r}): set that joint instead")
        if name not in names or not model.actuated[names.index(name)]:
            what = "an elastic joint of the flexible link" if name in names else "not a joint"
            shown = ", ".join(driven[:12]) + (", ..." if len(driven) > 12 else "")
            raise CLIError(f"--pose {name!r} is {what}: expected a driven joint ({shown})")
        if name in seen:
            raise CLIError(f"--pose {name!r} is given twice")
        seen.add(name)
        try:
            value = float(text)
        except ValueError:
            raise CLIError(f"--pose {name}={text!r} is invalid: expected a number (rad or m)"
                           ) from None
        i = names.index(name)
        if not lower[i] <= value <= upper[i]:
            raise CLIError(f"--pose {name}={value!r} is outside the joint's limits "
                           f"[{lower[i]:g}, {upper[i]:g}] (rad or m)")
        q[i] = value
    _check_limits(model, q, seen)
    return q if items else None


def _check_limits(model, q: np.ndarray, given: set[str]) -> None:  # (FlexModel, ...)
    """Refuse a pose that puts a driven joint or a mimic follower (q_b = m·q_a + c) outside its
    ``<limit>``, naming the joint, its value and the range (rad or m)."""
    mimic = model.mimic
    full = model.model if mimic is None else mimic.full
    q_full = q if mimic is None else mimic.q_full(q)
    followers = model.mimic_joints
    for jid in range(1, full.njoints):
        name = full.names[jid]
        if name in model.info.stiffness:               # elastic: held by its spring, not a limit
            continue
        i = full.idx_qs[jid]
        value, lo, hi = float(q_full[i]), float(full.lowerPositionLimit[i]), \
            float(full.upperPositionLimit[i])
        unit = "m" if full.joints[jid].shortname().startswith("JointModelP") else "rad"
        span = f"[{lo:g}, {hi:g}] {unit}"
        if name in followers:
            leader, m, c = followers[name]
            tol = 1e-12 * max(1.0, abs(lo), abs(hi))   # m·q_a + c rounds: not a refusal
            if lo - tol <= value <= hi + tol:
                continue
            ends = sorted(((lo - c) / m, (hi - c) / m)) if m else None
            fix = (f"keep {leader} within [{ends[0]:g}, {ends[1]:g}]" if ends
                   else "its offset is outside them: fix the URDF")
            raise CLIError(f"the pose puts the mimic joint {name!r} (= {m:g}·{leader} + {c:g}) at "
                           f"{value:g} {unit}, outside its limits {span}: {fix}")
        if lo <= value <= hi or name in given:        # a given value was checked already
            continue
        raise CLIError(f"the driven joint {name!r} is at {value:g} {unit} (not set by --pose: "
                       f"its default), outside its limits {span}: set it with --pose "
                       f"{name}=VALUE")


def output_path(text: str) -> Path:
    """argparse type of an output file: refuses an empty path at once."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty path: give a file name")
    return Path(text)


def add_load_options(p: argparse.ArgumentParser) -> None:
    """The tip load (N, N·m), ``--follower`` and ``--no-gravity``."""
    g = p.add_argument_group("load (SI units, world axes: x along the beam, z up)")
    g.add_argument("--tip-force", type=float, nargs=3, metavar=("FX", "FY", "FZ"),
                   default=(0.0, 0.0, 0.0), help="tip force, N (default 0 0 0)")
    g.add_argument("--tip-moment", type=float, nargs=3, metavar=("MX", "MY", "MZ"),
                   default=(0.0, 0.0, 0.0), help="tip moment, N*m (default 0 0 0)")
    g.add_argument("--no-gravity", action="store_true", help="leave out gravity")
    g.add_argument("--follower", action="store_true", help="the tip load turns with the tip")
    add_gravity_option(g)


def add_gravity_option(p: Any) -> None:
    """``--gravity GX GY GZ``: the gravity vector in the base frame, m/s²."""
    p.add_argument("--gravity", type=float, nargs=3, metavar=("GX", "GY", "GZ"),
                   help="gravity in the base frame, m/s^2 (default: the spec's, else "
                        "0 0 -9.80665; e.g. 0 0 9.80665 for a base on a ceiling)")


def gravity_from_args(a: argparse.Namespace) -> tuple[float, float, float] | None:
    """The ``--gravity`` vector (m/s²), None when not given; refused beside ``--no-gravity``."""
    g = getattr(a, "gravity", None)
    if g is not None and getattr(a, "no_gravity", False):
        raise CLIError("--gravity and --no-gravity exclude each other: give one")
    return None if g is None else (float(g[0]), float(g[1]), float(g[2]))


def add_mount_options(p: argparse.ArgumentParser) -> None:
    """The robot URDF, the link's spec or flags, the prefix, mesh folders and output."""
    p.add_argument("robot", help="the robot's URDF (xacro output; package:// meshes are kept)")
    p.add_argument("--spec", help="TOML spec of the flexible link (see README); else the flags")
    p.add_argument("--prefix", help="prefix of every added name (default: --name-prefix, else "
                                    "flex_)")
    p.add_argument("--package-dir", action="append", metavar="DIR",
                   help="folder holding the packages of package:// meshes (repeatable; "
                        "checked when given)")
    p.add_argument("-o", "--output", type=Path, required=True, help="URDF file to write")
    add_limit_option(p)
    add_beam_options(p)


GAZEBO_HELP = ("massless links get a point mass moved from the nearest massive body (1 %% of "
                "its mass, at a point on every joint axis between them: M(q), gravity and the "
                "total mass unchanged), so Gazebo's URDF converter keeps every link (default: "
                "where it can be done exactly, else a warning; --gazebo: else an error); "
                "--no-gazebo writes every piece with exactly its beam length's mass")


def parse_energy_tol(text: str) -> float | None:
    """``--energy-tol``: a positive number, or ``off`` (no energy check)."""
    if text.strip().lower() in ("off", "none"):
        return None
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number or 'off'") from None
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"{text!r}: expected a positive finite number "
                                         "(dimensionless) or 'off'")
    return value


def vec(v: Any) -> str:
    """A vector as ``(+x, +y, +z)`` with 6 significant digits (in the caller's unit)."""
    return "(" + ", ".join(f"{x:+.6g}" for x in np.asarray(v, dtype=float)) + ")"
