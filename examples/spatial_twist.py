"""A spatial link twisted and bent by an oblique tip load, against rod theory (SI units).

A clamped aluminium bar of rectangular section (I_y ≠ I_z) with bending="spatial" carries at its
tip a force that is oblique to both section axes, applied on a lever arm across the section, so
it bends the bar both ways and twists it. Prints the tip deflections against P_z L³/3EI_y and
P_y L³/3EI_z and the twist against T L/(G J) (a small load: at larger loads the bent bar turns the
lateral force into extra torque), then the large-load shape and the
link's deformation transform Eᵢ beside the seed paper's small-angle form. ``--html`` writes a
static meshcat page of the bent bar, ``--view`` opens it live.

    python examples/spatial_twist.py [--segments 30] [--scale 40] [--html twist.html] [--view]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import flexchain as fc


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--segments", type=int, default=30, help="segments N")
    parser.add_argument("--scale", type=float, default=40.0,
                        help="large load as a multiple of (0, 2, -1.5) N (dimensionless ratio)")
    parser.add_argument("--html", type=Path, help="write a static HTML view")
    parser.add_argument("--view", action="store_true", help="show it in meshcat")
    args = parser.parse_args()

    bar = fc.Beam.rectangular(0.6, 0.03, 0.006, 70e9, 2700.0, poisson_ratio=0.33)
    model = fc.build(fc.FlexibleLink(bar, segments=args.segments, bending="spatial"))
    length = bar.length
    force = np.array([0.0, 2.0, -1.5])                    # N, oblique to both section axes
    lever = np.array([0.0, 0.0, 0.02])                    # m, the load is applied 2 cm above
    moment = np.cross(lever, force)                       # N·m about the tip point

    small_f, small_m = 0.01 * force, 0.01 * moment        # linear regime
    eq = model.static_equilibrium(tip_force=small_f, tip_moment=small_m, gravity=False)
    d = eq.tip_displacement
    twist = model.link_deformation(eq.q).angles[0]
    print(f"small load {small_f} N with lever {lever} m ({model.nv} joints):")
    print(f"  tip z {1e6 * d[2]:+.3f} um   P_z L^3/3EI_y = "
          f"{1e6 * small_f[2] * length**3 / (3 * bar.EI):+.3f} um")
    print(f"  tip y {1e6 * d[1]:+.3f} um   P_y L^3/3EI_z = "
          f"{1e6 * small_f[1] * length**3 / (3 * bar.EI_z):+.3f} um")
    print(f"  twist {1e6 * twist:+.3f} urad  T L/(G J)     = "
          f"{1e6 * small_m[0] * length / bar.GJ:+.3f} urad")

    big = model.static_equilibrium(tip_force=args.scale * force,
                                   tip_moment=args.scale * moment, gravity=False)
    e = model.link_deformation(big.q)
    print(f"x{args.scale:g} load: tip at {np.round(big.tip_position, 4)} m after "
          f"{big.load_steps} load steps, rotations {np.round(e.angles, 4)} rad")
    print("  exact E_i:\n" + np.array2string(e.transform, precision=4, suppress_small=True))
    print(f"  paper's eq. 4 differs by up to {np.abs(e.small_angle - e.transform).max():.3g} "
          "(second order in the angles)")

    if args.html or args.view:  # pragma: no cover - needs a meshcat server
        viewer = model.view(big.q, ghost=True, open=args.view, color_by="moment",
                            tip_force=args.scale * force, gravity=False)
        if args.html:
            viewer.save_html(args.html)
            print(f"wrote {args.html}")
        if args.view:
            input("press Enter to quit ")
        viewer.close()


if __name__ == "__main__":
    main()
