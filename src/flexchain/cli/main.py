"""The ``flexchain`` command line (SI units in every option).

Subcommands: ``generate``, ``static``, ``modes``, ``simulate``, ``view``, ``attach``, ``splice``,
``export``, ``paper``, ``identify``, ``shape``. Errors print one line on stderr and exit with
status 1 (``--verbose`` shows the traceback); no command leaves a half-written file behind.
"""

from __future__ import annotations

import argparse
import re
import sys
import traceback
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from flexchain._version import __version__
from flexchain.analysis.energy_guard import ENERGY_TOL
from flexchain.analysis.simulate import DEFAULT_INTEGRATOR, DEFAULT_RHO_INF, INTEGRATORS
from flexchain.cli.analyses import cmd_modes, cmd_paper, cmd_simulate, cmd_static, cmd_view
from flexchain.cli.control import add_control_commands
from flexchain.cli.files import cmd_attach, cmd_export, cmd_generate, cmd_splice
from flexchain.cli.options import (
    GAZEBO_HELP,
    add_beam_options,
    add_gravity_option,
    add_limit_option,
    add_load_options,
    add_mount_options,
    add_pose_options,
    output_path,
    parse_energy_tol,
)
from flexchain.errors import FlexchainError

__all__ = ["main", "build_parser"]


class _Parser(argparse.ArgumentParser):
    """An argument parser that reads ``-1e-05`` as a negative number, not as an option.

    argparse (Python 3.11) recognises only ``-5`` and ``-0.5`` as negative numbers, so
    ``--tip-force 0 0 -1e-05`` stopped at ``-1e-05`` with "expected 3 arguments". No option of
    flexchain's looks like a number, so any token that parses as one is a value. Subparsers
    inherit the class.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(
            r"^-(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?$|^-(?:inf|nan)$", re.IGNORECASE)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``flexchain`` command."""
    parser = _Parser(
        prog="flexchain",
        description="Flexible robot links as chains of rigid segments with torsional springs "
                    "(SI units throughout).")
    parser.add_argument("--version", action="version", version=f"flexchain {__version__}")
    parser.add_argument("--verbose", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    # --verbose is accepted after the subcommand too; SUPPRESS keeps the main parser's value
    # when it is not repeated there
    common = _Parser(add_help=False)
    common.add_argument("--verbose", action="store_true", default=argparse.SUPPRESS,
                        help="show tracebacks on errors")
    _add_parser = sub.add_parser

    def add_parser(name: str, **kwargs: Any) -> argparse.ArgumentParser:
        return _add_parser(name, parents=[common], **kwargs)

    sub.add_parser = add_parser  # type: ignore[method-assign, assignment]

    gen = sub.add_parser("generate", help="write the URDF of a flexible link",
                         description="Write the URDF of a flexible link, from flags or a TOML "
                                     "spec; the spring stiffness is stored in the file (SI units).")
    gen.add_argument("spec", nargs="?", help="TOML spec file (see README); else the flags below")
    add_beam_options(gen)
    gen.add_argument("-o", "--output", type=output_path, required=True, help="URDF file to write")
    gen.add_argument("--force", action="store_true",
                     help="write the URDF even if this machine could not load the model")
    gen.add_argument("--gazebo", action=argparse.BooleanOptionalAction, default=None,
                     help=GAZEBO_HELP)
    add_limit_option(gen)
    gen.set_defaults(func=cmd_generate)

    src_help = "a flexchain URDF, or a TOML spec file (.toml)"
    st = sub.add_parser("static", help="solve the static equilibrium",
                        description="Static equilibrium under a tip load and gravity; prints the "
                                    "tip position and rotation next to beam theory (SI units).")
    st.add_argument("source", help=src_help)
    add_load_options(st)
    st.add_argument("--tip-frame", help="frame the tip load acts on (default: the flexible "
                                        "link's tip; any frame of a URDF, e.g. a robot's tool)")
    st.add_argument("--json", action="store_true", help="machine-readable output")
    add_pose_options(st)
    add_limit_option(st)
    st.set_defaults(func=cmd_static)

    mo = sub.add_parser("modes", help="natural frequencies and the explicit stability limit",
                        description="Natural frequencies (Hz), modal masses (kg) and the largest "
                                    "stable explicit time step (s).")
    mo.add_argument("source", help=src_help)
    mo.add_argument("--count", type=int, default=5, help="number of modes (default 5)")
    mo.add_argument("--about-gravity", action="store_true",
                    help="linearize about the gravity equilibrium "
                         "(default: straight, springs only)")
    mo.add_argument("--actuated", choices=("locked", "free"), default="locked",
                    help="hold a driven hub still (default) or leave it free")
    mo.add_argument("--json", action="store_true", help="machine-readable output")
    add_gravity_option(mo)
    add_pose_options(mo)
    add_limit_option(mo)
    mo.set_defaults(func=cmd_modes)

    si = sub.add_parser("simulate", help="simulate a free or forced response to an .npz file",
                        description="Time simulation (SI units); writes times, q, v and tip "
                                    "positions to an .npz trajectory.")
    si.add_argument("source", help=src_help)
    si.add_argument("--duration", type=float, required=True, help="simulated time, s")
    si.add_argument("--dt", type=float, help="time step, s (default from the model)")
    si.add_argument("--integrator", default=DEFAULT_INTEGRATOR,
                    choices=INTEGRATORS,
                    help=f"integration scheme (default {DEFAULT_INTEGRATOR})")
    si.add_argument("--rtol", type=float,
                    help="error-controlled steps: relative tolerance, dimensionless (with it, "
                         "--dt is the output interval, s)")
    si.add_argument("--energy-tol", type=parse_energy_tol, dest="energy_tol",
                    default=argparse.SUPPRESS,
                    metavar="TOL|off",
                    help="implicit steps: refuse and cut a step whose total energy rises by "
                         "more than TOL (dimensionless, relative to the motion's energy) beyond "
                         "the inputs' work and the scheme's own allowance "
                         f"(default {ENERGY_TOL:g}; "
                         "'off' disables the check; refused with the other integrators)")
    si.add_argument("--rho-inf", type=float, dest="rho_inf",
                    help="spectral radius of the implicit step at infinite frequency, "
                         f"dimensionless in [0, 1] (default {DEFAULT_RHO_INF:g}; 1 = trapezoidal, "
                         "no damping)")
    si.add_argument("--release", type=float, nargs=3, metavar=("FX", "FY", "FZ"),
                    help="start from the equilibrium under this tip force, N, then release it")
    si.add_argument("--hub-torque", type=float, help="constant hub torque, N*m")
    add_load_options(si)
    si.add_argument("--no-progress", action="store_true", help="no progress bar")
    si.add_argument("-o", "--output", type=output_path, required=True, help=".npz file to write")
    add_pose_options(si)
    add_limit_option(si)
    si.set_defaults(func=cmd_simulate)

    vi = sub.add_parser("view", help="show the arm in meshcat, or export a static HTML",
                        description="Show the arm (optionally at a static equilibrium) in the "
                                    "meshcat browser view, or write a self-contained HTML file.")
    vi.add_argument("source", help=src_help)
    add_load_options(vi)
    vi.add_argument("--equilibrium", action="store_true",
                    help="show the static equilibrium under gravity (implied by a tip load)")
    vi.add_argument("--ghost", action="store_true", help="overlay the undeformed arm")
    vi.add_argument("--reference", choices=("none", "euler-bernoulli", "elastica", "both"),
                    default="none", help="overlay a beam-theory centreline for the same load")
    vi.add_argument("--html", type=output_path,
                    help="write a self-contained HTML file instead of serving")
    vi.add_argument("--zmq-url", help="use a running meshcat server (tcp://...)")
    vi.add_argument("--package-dir", action="append", metavar="DIR",
                    help="folder holding the packages of package:// meshes (repeatable)")
    vi.add_argument("--open", action="store_true", help="open the browser")
    add_pose_options(vi)
    add_limit_option(vi)
    vi.set_defaults(func=cmd_view)

    ex = sub.add_parser("export",
                        help="write the model as MJCF (MuJoCo), SDFormat (Gazebo) or URDF",
                        description="Export a link, an arm or a spliced robot with its springs: "
                                    "MJCF for MuJoCo, SDFormat for Gazebo, or flexchain's URDF "
                                    "(SI units). What a format cannot carry is named in the "
                                    "summary line.")
    ex.add_argument("source", help=src_help)
    ex.add_argument("--format", choices=("mjcf", "sdf", "urdf"), required=True,
                    help="output format")
    ex.add_argument("-o", "--output", type=Path, required=True, help="file to write")
    ex.add_argument("--timestep", type=float,
                    help="MJCF time step, s, e.g. 0.001 (default: half the explicit limit "
                         "2/omega_max); the summary says what it costs in the first modes")
    ex.add_argument("--integrator",
                    choices=("implicitfast", "implicit", "Euler", "RK4", "discrete"),
                    help="MJCF integrator (default: implicitfast within half the explicit "
                         "limit, else discrete: MuJoCo >= 3.13, implicit in the springs)")
    ex.add_argument("--package-dir", action="append", metavar="DIR",
                    help="MJCF: folder holding the packages of a robot's package:// meshes "
                         "(repeatable); STL/OBJ/MSH meshes found are written")
    ex.add_argument("--no-gravity", action="store_true",
                    help="MJCF without gravity (default: the spec's, else 9.80665 m/s^2 along "
                         "-z; URDF and SDFormat models hold no gravity)")
    add_gravity_option(ex)
    ex.add_argument("--contacts", action="store_true",
                    help="MJCF geoms collide (default: visual only)")
    ex.add_argument("--world", action=argparse.BooleanOptionalAction, default=None,
                    help="fix the root to a 'world' link (default: yes for sdf, no for urdf)")
    ex.add_argument("--gazebo", action=argparse.BooleanOptionalAction, default=None,
                    help=GAZEBO_HELP + " (URDF; an SDF always has them)")
    add_limit_option(ex)
    ex.set_defaults(func=cmd_export)

    at = sub.add_parser("attach", help="mount a flexible link below a link of a robot's URDF",
                        description="Add a flexible link below any link of an existing robot "
                                    "URDF at a given pose (m, rad); every added name is prefixed "
                                    "and checked against the robot's.")
    add_mount_options(at)
    at.add_argument("--parent", required=True, help="robot link that holds the clamp")
    at.add_argument("--xyz", type=float, nargs=3, default=(0.0, 0.0, 0.0),
                    metavar=("X", "Y", "Z"), help="clamp position in the parent link, m")
    at.add_argument("--rpy", type=float, nargs=3, default=(0.0, 0.0, 0.0),
                    metavar=("R", "P", "Y"), help="clamp orientation (roll pitch yaw), rad")
    at.set_defaults(func=cmd_attach)

    sp = sub.add_parser("splice", help="replace a rigid link of a robot by a flexible one",
                        description="Replace a rigid link of an existing robot URDF by a "
                                    "flexible link of the same length and direction (from the "
                                    "joint that ends it); the rest of the robot hangs on its "
                                    "deformed end. --length is ignored (SI units).")
    add_mount_options(sp)
    sp.add_argument("--link", required=True, help="the rigid link to replace")
    sp.add_argument("--through", help="child joint that ends the link (default: the only one)")
    sp.add_argument("--bending-axis", type=float, nargs=3, metavar=("X", "Y", "Z"),
                    help="beam y axis in the link's frame, a direction in m (default: the axis "
                         "of the joint that moves the link)")
    sp.add_argument("--mass", choices=("beam", "keep"), default="beam",
                    help="replace the link's mass by the beam's (default) or keep it")
    sp.add_argument("--distribution", choices=("uniform", "clamp", "tip"), default="uniform",
                    help="where a kept mass goes (default uniform along the beam)")
    sp.add_argument("--keep-visuals", action="store_true",
                    help="keep the rigid link's own meshes")
    sp.set_defaults(func=cmd_splice)

    pa = sub.add_parser("paper", help="reproduce the seed paper's worked example",
                        description="The seed paper's 500 x 80 x 1 mm strip: its table "
                                    "recomputed, its errata, beam theory, the chain and the "
                                    "elastica (SI units; the paper's table in mm and degrees).")
    pa.add_argument("--segments", type=int, default=50, help="chain segments (default 50)")
    pa.add_argument("--json", action="store_true", help="machine-readable output")
    pa.set_defaults(func=cmd_paper)
    add_control_commands(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args))
    except KeyboardInterrupt:
        output = getattr(args, "output", None) or getattr(args, "html", None)
        where = f" to {str(output)!r}" if output else ""
        print(f"flexchain: interrupted (Ctrl-C): nothing was written{where}", file=sys.stderr)
        return 130
    except (FlexchainError, OSError, RuntimeError) as exc:
        if args.verbose:
            traceback.print_exc()
        print(f"flexchain: error: {for_the_command_line(str(exc))}", file=sys.stderr)
        return 1



def for_the_command_line(message: str) -> str:
    """An API error message as the command line's user can act on it: on one line, the advice
    ``limits=Limits(max_steps=...)`` as ``--limit max_steps=...``, and no pointer to a result
    attribute (``.trajectory``, ``.q``) that a shell does not have."""
    message = " ".join(message.split())
    message = re.sub(r"limits=Limits\(([^)]*)\)",
                     lambda m: " ".join(f"--limit {item.strip()}"
                                        for item in m.group(1).split(",")), message)
    message = re.sub(r"[;.]? ?[Tt]he (last iterate|trajectory so far|start) is in \.\w+\.?",
                     "", message)
    return message

if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
