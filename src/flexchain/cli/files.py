"""The commands that write a model file: ``generate``, ``export``, ``attach``, ``splice``.

Each checks that its output can be written before the work, writes it atomically and prints
what it wrote (SI units).
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from flexchain.cli.options import CLIError, gravity_from_args, limits_from_args, link_from_args
from flexchain.description.arm import Arm
from flexchain.description.link import FlexibleLink
from flexchain.io.atomic import check_writable

__all__ = ["cmd_generate", "cmd_export", "cmd_attach", "cmd_splice"]


def cmd_generate(a: argparse.Namespace) -> int:
    """``flexchain generate``: write the URDF of a link or an arm (SI units); exit status."""
    from flexchain.chain.memory import check_spec_fits
    from flexchain.errors import ModelTooLargeError
    from flexchain.io.spec import load_spec
    from flexchain.io.urdf_write import write_urdf

    check_writable(a.output, "--output")
    link = load_spec(a.spec, limits=limits_from_args(a)) if a.spec else link_from_args(a)
    if not a.force:   # a file that could not be loaded here is refused before it is rendered
        try:
            check_spec_fits(link)
        except ModelTooLargeError as exc:
            what = (f"--segments = {link.segments}" if isinstance(link, FlexibleLink)
                    else "the arm")
            hint = f" ({exc.hint})" if exc.hint else ""
            raise CLIError(f"{what}: the model (nv = {exc.nv}) would need about "
                           f"{exc.required_bytes / 2**30:.3g} GiB to load (Pinocchio's Data "
                           f"grows as nv^3), but {exc.available_bytes / 2**30:.3g} GiB is "
                           f"available ({exc.limit}){hint}; refusing to write a URDF this "
                           "machine could not load (--force writes it anyway)") from None
    path = write_urdf(link, a.output, gazebo=a.gazebo)
    if link.gravity is not None:     # a stderr note: the printed summary stays as it is
        print(f"flexchain: note: the spec's gravity {link.gravity} m/s^2 is not in the URDF "
              "(a URDF holds no gravity): give it with --gravity to static, modes, simulate, "
              "view and export", file=sys.stderr)
    if not isinstance(link, FlexibleLink) or not link.uniform_beam:   # an arm, a non-uniform link
        print(f"wrote {path} (mass {link.total_mass:.6g} kg)")
        return 0
    if link.bending != "planar" or link.axial:
        kinds = "bending y, z and torsion" if link.bending == "spatial" else "bending"
        print(f"wrote {path} ({link.segments} segments, {link.layout} layout, {kinds}"
              f"{' and axial' if link.axial else ''} joints at every node, bending "
              f"k = {link.joint_stiffness:.6g} N*m/rad, mass {link.total_mass:.6g} kg)")
        return 0
    print(f"wrote {path} ({link.segments} segments, {link.layout} layout, "
          f"k = {link.joint_stiffness:.6g} N*m/rad per joint, mass {link.total_mass:.6g} kg)")
    return 0


def cmd_export(a: argparse.Namespace) -> int:
    """``flexchain export``: write MJCF, SDFormat or URDF with the springs; exit status."""
    from flexchain import export
    from flexchain.io.atomic import write_text_atomic
    from flexchain.io.spec import load_spec
    from flexchain.io.urdf_write import urdf_string

    limits = limits_from_args(a)
    source: Any = (load_spec(a.source, limits=limits) if a.source.endswith(".toml")
                   else Path(a.source))
    tree = export.as_tree(source, limits=limits)
    step_note = ""
    left_out: tuple[str, ...] = ()
    if a.format == "mjcf":
        from flexchain.export.mjcf_robot import robot_features

        given = gravity_from_args(a)
        gravity: Any = (False if a.no_gravity else given if given is not None
                        else getattr(source, "gravity", None) or True)
        package_dirs = getattr(a, "package_dir", None)
        text = export.to_mjcf(source if isinstance(source, Path) else tree,
                              timestep=a.timestep, integrator=a.integrator,
                              gravity=gravity, contacts=a.contacts, limits=limits,
                              package_dirs=package_dirs)
        step_note = "\n" + export.mjcf_step_report(tree, timestep=a.timestep,
                                                   integrator=a.integrator).summary()
        driven = {j.name for j in tree.movable if j.role == "actuated"}
        skipped = robot_features(source, driven, limits=limits,
                                 package_dirs=package_dirs).skipped
        if skipped:
            left_out = (f"{len(skipped)} mesh visuals/collisions not found or in a format "
                        "MuJoCo does not read",)
    elif a.format == "sdf":
        text = export.to_sdf(tree, world=a.world is not False)
    else:
        if any(not np.allclose(r, np.eye(3)) for r in tree.rotations.values()):
            raise export.ExportError("this URDF has rotated joint origins, which flexchain's "
                                     "URDF writer cannot render from a URDF read back (a "
                                     "spliced robot's URDF already is the URDF: use it as is)")
        text = urdf_string(tree.chain, world=bool(a.world), gazebo=a.gazebo)
    if a.format == "sdf":
        from flexchain.io.urdf_tree import unexported_features

        left_out = unexported_features(a.source if isinstance(source, Path)
                                       else urdf_string(source, gazebo=False), a.format,
                                       limits=limits)
    if a.format != "mjcf" and (gravity_from_args(a) is not None
                               or getattr(source, "gravity", None) is not None):
        left_out += ("gravity (a URDF or SDFormat model holds none)",)
    path = write_text_atomic(a.output, text)
    note = f"; not exported: {', '.join(left_out)}" if left_out else ""
    print(f"wrote {path} ({a.format}, {len(tree.movable)} joints, "
          f"mass {tree.chain.total_mass:.6g} kg{note}){step_note}")
    return 0


def _mount_link(a: argparse.Namespace) -> FlexibleLink | Arm:
    from flexchain.io.spec import load_spec

    return load_spec(a.spec, limits=limits_from_args(a)) if a.spec else link_from_args(a)


def cmd_attach(a: argparse.Namespace) -> int:
    """``flexchain attach``: mount a link below a robot link at a pose (m, rad)."""
    from flexchain.robots.mount import attach

    origin = (tuple(a.xyz), tuple(a.rpy))
    result = attach(a.robot, a.parent, _mount_link(a), origin, prefix=a.prefix,
                    package_dirs=a.package_dir, limits=limits_from_args(a))
    path = result.write(a.output)
    print(f"wrote {path}: {result.describe()}")
    return 0


def cmd_splice(a: argparse.Namespace) -> int:
    """``flexchain splice``: replace a rigid robot link by a flexible one."""
    from flexchain.robots.mount import splice

    with warnings.catch_warnings():
        # --length is documented as ignored here, and describe() below states the replacement
        warnings.filterwarnings("ignore", message="splice: the flexible link's length",
                                category=UserWarning)
        link = _mount_link(a)
        if not isinstance(link, FlexibleLink):
            raise CLIError(f"--spec {a.spec}: splice replaces a link by one flexible link, and "
                           f"this spec is an arm (use flexchain attach to mount an arm)")
        result = splice(a.robot, a.link, link, through=a.through,
                        bending_axis=a.bending_axis, mass=a.mass, distribution=a.distribution,
                        keep_visuals=a.keep_visuals, prefix=a.prefix, package_dirs=a.package_dir,
                        limits=limits_from_args(a))
    path = result.write(a.output)
    print(f"wrote {path}: {result.describe()}")
    return 0
