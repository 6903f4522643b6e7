"""A Franka Panda with a long flexible probe in its hand, pressed sideways against a surface.

The Panda of example-robot-data (``pip install example-robot-data``) gets a 300 mm steel probe
(6 mm rod, E = 200 GPa, ρ = 7850 kg/m³, N = 50 segments) mounted at its TCP, along the hand's
approach axis. In its "ready" pose, pointing down, the probe's tip is pushed sideways by 1 N
(gravity on). This prints the probe tip's displacement along the load and in the probe's own
frame next to Euler-Bernoulli theory (PL³/3EI), the torques the arm's motors must give, and the
probe's first bending frequencies with the arm's joints locked, next to the clamped-beam
formula (SI units throughout).

    python examples/panda_probe.py [--view] [--html panda.html] [--output panda_probe.urdf]
"""

from __future__ import annotations

import argparse
import importlib.metadata
import math
import sys
import time
from pathlib import Path

import numpy as np

import flexchain as fc
from flexchain import analytic

READY = np.array([0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4,
                  0.0, 0.0])       # seven arm joints, then the two fingers


def robots_dir() -> Path:
    """example-robot-data's robots/ folder (a cmeel package under site-packages)."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        sys.exit("this example needs example-robot-data: pip install example-robot-data")
    for f in dist.files or ():
        if str(f).replace("\\", "/").endswith("robots/panda_description/urdf/panda.urdf"):
            return Path(str(dist.locate_file(f))).parents[2]
    sys.exit("example-robot-data is installed but its Panda URDF was not found")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--segments", type=int, default=50, help="number of segments N")
    parser.add_argument("--output", help="also write the URDF here")
    parser.add_argument("--view", action="store_true", help="show it in meshcat (Ctrl-C to quit)")
    parser.add_argument("--html", help="write a self-contained HTML view")
    args = parser.parse_args()

    robots = robots_dir()
    panda = robots / "panda_description/urdf/panda.urdf"
    share = robots.parents[1]
    rod = fc.Beam.circular(0.3, 0.006, youngs_modulus=200e9, density=7850.0)
    probe = fc.FlexibleLink(rod, segments=args.segments, name_prefix="probe_")
    # the clamp at the TCP, the probe's x axis along the hand's z (approach) axis
    result = fc.attach(panda, "panda_hand", probe, ((0.0, 0.0, 0.1034), (0.0, -math.pi / 2, 0.0)),
                       package_dirs=[share])
    print(result.describe())
    if args.output:
        print(f"wrote {result.write(args.output)}")
    arm = result.load()
    q0 = arm.neutral()
    names = arm.joint_names
    robot_joints = [i for i, n in enumerate(names) if not n.startswith("probe_")]
    q0[robot_joints] = READY

    eq0 = arm.static_equilibrium(q0=q0)                       # gravity alone: it hangs straight
    axes = np.array(fc.static_summary(arm, eq0)["link_axes"])
    push = axes @ np.array([0.0, 0.0, 1.0])     # sideways, in the plane the probe bends in
    force = 1.0 * push
    eq = arm.static_equilibrium(tip_force=force, q0=q0)
    s = fc.static_summary(arm, eq)
    print(f"\nready pose, probe axis {np.round(axes[:, 0], 4).tolist()} (world), 1 N sideways "
          f"along {np.round(push, 4).tolist()}, gravity on:")
    print(f"  along the load: {s['tip_displacement_along_load'] * 1e3:.4f} mm "
          f"(Euler-Bernoulli {s['euler_bernoulli_along_load'] * 1e3:.4f} mm; "
          f"PL³/3EI = {analytic.tip_load_deflection(1.0, rod.length, rod.EI) * 1e3:.4f} mm)")
    print(f"  in the probe's frame: deflection {s['deflection'] * 1e3:.4f} mm perpendicular, "
          f"shortening {s['shortening'] * 1e3:.5f} mm along it")
    print("  motor torques, N·m: " + ", ".join(
        f"{names[i]} {eq.actuator_torque[i]:+.4f}" for i in robot_joints[:7]))

    modes = arm.modes(3, about=None, actuated="locked")       # the straight probe, no gravity
    beam = analytic.beam_frequencies(rod.length, rod.EI, rod.mass_per_length, 3) / (2 * math.pi)
    print(f"  bending frequencies, arm locked: {np.round(modes.frequencies, 2).tolist()} Hz "
          f"(clamped beam theory: {np.round(beam, 2).tolist()} Hz)")

    if args.view or args.html:
        viewer = arm.view(eq.q, package_dirs=[share], color_by="moment", ghost=True,
                          tip_force=force)
        try:
            if args.html:
                print(f"wrote {viewer.save_html(args.html)}")
            if args.view:
                print(f"meshcat: {viewer.url}  (Ctrl-C to quit)")
                try:
                    while True:
                        time.sleep(1.0)
                except KeyboardInterrupt:
                    pass
        finally:
            viewer.close()


if __name__ == "__main__":
    main()
