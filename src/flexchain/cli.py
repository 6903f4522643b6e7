"""The ``flexchain`` command line (SI units in every option)."""

from __future__ import annotations

import argparse
import sys
import traceback
from pathlib import Path
from typing import Sequence

from ._version import __version__
from .beam import Beam
from .errors import FlexchainError
from .link import LAYOUTS, FlexibleLink

__all__ = ["main", "build_parser"]


def _add_beam_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("beam (SI units)")
    g.add_argument("--length", type=float, default=0.5, help="beam length, m (default 0.5)")
    g.add_argument("--section", choices=("rectangular", "circular", "tube"),
                   default="rectangular", help="cross-section (default rectangular)")
    g.add_argument("--width", type=float, default=0.08, help="rectangle width, m (default 0.08)")
    g.add_argument("--thickness", type=float, default=0.001,
                   help="rectangle thickness, m (default 0.001)")
    g.add_argument("--diameter", type=float, help="rod diameter, m (circular section)")
    g.add_argument("--outer-diameter", type=float, help="tube outer diameter, m")
    g.add_argument("--inner-diameter", type=float, help="tube inner diameter, m")
    g.add_argument("--youngs-modulus", type=float, default=200e9,
                   help="Young's modulus, Pa (default 200e9, steel)")
    g.add_argument("--density", type=float, default=7850.0,
                   help="density, kg/m^3 (default 7850, steel)")
    g.add_argument("--poisson-ratio", type=float, help="Poisson's ratio (default 0.3)")
    g.add_argument("--shear-modulus", type=float, help="shear modulus, Pa (instead of --poisson-ratio)")
    g = p.add_argument_group("discretization and payload")
    g.add_argument("--segments", type=int, default=50, help="number of elastic joints N (default 50)")
    g.add_argument("--layout", choices=LAYOUTS, default="hencky",
                   help="joint layout (default hencky; uniform is the seed paper's)")
    g.add_argument("--tip-mass", type=float, default=0.0, help="tip payload, kg (default 0)")
    g.add_argument("--damping-ratio", type=float, help="modal damping ratio of mode 1 (dimensionless)")
    g.add_argument("--joint-damping", type=float, help="viscous damping per joint, N*m*s/rad")
    g.add_argument("--name-prefix", default="", help="prefix of link and joint names")


def _link_from_args(a: argparse.Namespace) -> FlexibleLink:
    common = dict(youngs_modulus=a.youngs_modulus, density=a.density,
                  shear_modulus=a.shear_modulus, poisson_ratio=a.poisson_ratio)
    if a.section == "rectangular":
        beam = Beam.rectangular(a.length, a.width, a.thickness, **common)
    elif a.section == "circular":
        beam = Beam.circular(a.length, _required(a.diameter, "--diameter"), **common)
    else:
        beam = Beam.tube(a.length, _required(a.outer_diameter, "--outer-diameter"),
                         _required(a.inner_diameter, "--inner-diameter"), **common)
    return FlexibleLink(beam, segments=a.segments, layout=a.layout, tip_mass=a.tip_mass,
                        damping_ratio=a.damping_ratio, joint_damping=a.joint_damping,
                        name_prefix=a.name_prefix)


def _required(value: float | None, flag: str) -> float:
    if value is None:
        raise _UsageError(f"{flag} is required for this section")
    return value


class _UsageError(FlexchainError, ValueError):
    pass


def _cmd_generate(a: argparse.Namespace) -> int:
    from .urdf_write import write_urdf

    link = _link_from_args(a)
    path = write_urdf(link, a.output)
    print(f"wrote {path} ({link.segments} segments, {link.layout} layout, "
          f"k = {link.joint_stiffness:.6g} N*m/rad per joint, "
          f"mass {link.total_mass:.6g} kg)")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``flexchain`` command."""
    parser = argparse.ArgumentParser(
        prog="flexchain",
        description="Flexible robot links as chains of rigid segments with torsional springs "
                    "(SI units throughout).")
    parser.add_argument("--version", action="version", version=f"flexchain {__version__}")
    parser.add_argument("--verbose", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    gen = sub.add_parser("generate", help="write the URDF of a flexible link",
                         description="Write the URDF of a flexible link; the spring stiffness "
                                     "is stored in the file (SI units).")
    _add_beam_options(gen)
    gen.add_argument("-o", "--output", type=Path, required=True, help="URDF file to write")
    gen.set_defaults(func=_cmd_generate)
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
    except (FlexchainError, OSError) as exc:
        if args.verbose:
            traceback.print_exc()
        print(f"flexchain: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
