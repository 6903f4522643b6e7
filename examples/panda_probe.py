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
import math
import sys
from pathlib import Path

import numpy as np

import flexchain as fc
from flexchain import analytic

READY = dict(zip([f"panda_joint{i}" for i in range(1, 8)] + ["panda_finger_joint1"],
                 [0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4,
                  0.0]))  # rad; the seven arm joints and the first finger (m), which the
#                           second finger mimics


def panda_file() -> tuple[Path, Path]:
    """The Panda's URDF in example-robot-data and the folder for its package:// meshes."""
    try:
        return fc.robots.data.robot_data_path("panda"), fc.robots.data.robot_data_package_dir()
    except fc.errors.RobotDataNotFoundError as exc:
        sys.exit(f"this example needs example-robot-data: {exc}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--segments", type=int, default=50, help="number of segments N")
    parser.add_argument("--output", help="also write the URDF here")
    parser.add_argument("--view", action="store_true", help="show it in meshcat (Ctrl-C to quit)")
    parser.add_argument("--html", help="write a self-contained HTML view")
    args = parser.parse_args()

    panda, share = panda_file()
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
    for name, value in READY.items():
        q0[arm.joint_names.index(name)] = value

    eq0 = arm.static_equilibrium(q0=q0)                       # gravity alone: it hangs straight
    axes = np.array(fc.analysis.load_frame.static_summary(arm, eq0)["link_axes"])
    push = axes @ np.array([0.0, 0.0, 1.0])     # sideways, in the plane the probe bends in
    force = 1.0 * push
    eq = arm.static_equilibrium(tip_force=force, q0=q0)
    s = fc.analysis.load_frame.static_summary(arm, eq)
    print(f"\nready pose, probe axis {np.round(axes[:, 0], 4).tolist()} (world), 1 N sideways "
          f"along {np.round(push, 4).tolist()}, gravity on:")
    print(f"  along the load: {s['tip_displacement_along_load'] * 1e3:.4f} mm "
          f"(Euler-Bernoulli {s['euler_bernoulli_along_load'] * 1e3:.4f} mm; "
          f"PL³/3EI = {analytic.tip_load_deflection(1.0, rod.length, rod.EI) * 1e3:.4f} mm)")
    print(f"  in the probe's frame: deflection {s['deflection'] * 1e3:.4f} mm perpendicular, "
          f"shortening {s['shortening'] * 1e3:.5f} mm along it")
    print("  motor torques, N·m: " + ", ".join(
        f"{name} {eq.actuator_torque[arm.joint_names.index(name)]:+.4f}"
        for name in list(READY)[:7]))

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
                viewer.wait()
        finally:
            viewer.close()


if __name__ == "__main__":
    main()
