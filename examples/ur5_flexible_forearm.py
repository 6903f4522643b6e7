"""A UR5 whose forearm is a flexible aluminium tube, holding a payload under gravity.

The UR5 of example-robot-data (``pip install example-robot-data``) has its forearm replaced by
an aluminium tube of the same length and direction (40 × 36 mm, E = 70 GPa, ρ = 2700 kg/m³,
N = 50 segments), with the rigid forearm's mass replaced by the tube's. The robot holds a 3 kg
payload at its tool flange in two poses; for each pose this prints the sag of the forearm's end
and of the tool next to beam theory, and the torque every joint motor must give, next to the
same robot with a rigid tube and to the original UR5 (whose cast forearm weighs 2.3 kg, the
tube 0.25 kg). SI units throughout.

    python examples/ur5_flexible_forearm.py [--view] [--html ur5.html] [--output ur5_flex.urdf]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

import flexchain as fc

PAYLOAD = 3.0  # kg, held at tool0
POSES = {
    "stretched": np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
    "elbow up": np.array([0.8, -1.2, 1.2, -1.57, -1.57, 0.0]),
}


def ur5_file() -> tuple[Path, Path]:
    """The UR5's URDF in example-robot-data and the folder for its package:// meshes."""
    try:
        return fc.robots.data.robot_data_path("ur5"), fc.robots.data.robot_data_package_dir()
    except fc.errors.RobotDataNotFoundError as exc:
        sys.exit(f"this example needs example-robot-data: {exc}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--segments", type=int, default=50, help="number of segments N")
    parser.add_argument("--output", help="also write the spliced URDF here")
    parser.add_argument("--view", action="store_true", help="show it in meshcat (Ctrl-C to quit)")
    parser.add_argument("--html", help="write a self-contained HTML view of the first pose")
    args = parser.parse_args()

    ur5, share = ur5_file()                      # package://example-robot-data/... in share
    tube = fc.Beam.tube(0.4, 0.040, 0.036, youngs_modulus=70e9, density=2700.0)
    result = fc.splice(ur5, "forearm_link", fc.FlexibleLink(tube, segments=args.segments),
                       package_dirs=[share])
    print(result.describe())
    if args.output:
        print(f"wrote {result.write(args.output)}")
    flex = result.load(tip_frame="tool0")        # the payload hangs on the tool flange
    # the same robot with a (practically) rigid tube: same masses, E × 1e6
    stiff_tube = fc.Beam.tube(0.4, 0.040, 0.036, youngs_modulus=70e15, density=2700.0)
    stiff = fc.splice(ur5, "forearm_link", fc.FlexibleLink(stiff_tube, segments=args.segments)
                      ).load(tip_frame="tool0")
    rigid = pin.buildModelFromUrdf(str(ur5))
    rigid.gravity.linear = np.array([0.0, 0.0, -fc.STANDARD_GRAVITY])
    rdata = rigid.createData()
    weight = np.array([0.0, 0.0, -PAYLOAD * fc.STANDARD_GRAVITY])
    robot_idx = [flex.model.idx_vs[flex.model.getJointId(rigid.names[j])]
                 for j in range(1, rigid.njoints)]

    shown = None
    for label, pose in POSES.items():
        q0 = flex.neutral()
        q0[robot_idx] = pose
        eq = flex.static_equilibrium(tip_force=weight, q0=q0)
        eq_stiff = stiff.static_equilibrium(tip_force=weight, q0=q0)
        summary = fc.analysis.load_frame.static_summary(flex, eq)
        # the rigid robot: gravity plus the payload through the tool's Jacobian
        pin.computeJointJacobians(rigid, rdata, pose)
        pin.framesForwardKinematics(rigid, rdata, pose)
        jac = pin.getFrameJacobian(rigid, rdata, rigid.getFrameId("tool0"),
                                   pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        tau_rigid = pin.computeGeneralizedGravity(rigid, rdata, pose) - jac[:3].T @ weight
        print(f"\npose {label!r}: q = {np.round(pose, 3).tolist()} rad, "
              f"{PAYLOAD} kg at the tool, gravity on")
        local = summary["link_end_displacement_local"]
        theory = summary["euler_bernoulli_local"]
        print(f"  forearm end: deflection {summary['deflection'] * 1e3:.4f} mm "
              f"(Euler-Bernoulli {summary['euler_bernoulli_deflection'] * 1e3:.4f} mm), "
              f"shortening {summary['shortening'] * 1e6:.4f} µm; in the link's axes "
              f"{np.round(np.array(local) * 1e3, 4).tolist()} mm vs "
              f"{np.round(np.array(theory) * 1e3, 4).tolist()} mm")
        print(f"  tool sag: {-eq.tip_displacement[2] * 1e3:.4f} mm down, "
              f"{np.linalg.norm(eq.tip_displacement) * 1e3:.4f} mm in all")
        print("  joint torque, N·m     flexible tube   rigid tube   difference   original UR5")
        for name, k, t_r in zip(rigid.names[1:], robot_idx, tau_rigid):
            t_f, t_s = eq.actuator_torque[k], eq_stiff.actuator_torque[k]
            print(f"  {name:<20s} {t_f:14.4f} {t_s:12.4f} {t_f - t_s:12.5f} {t_r:14.4f}")
        shown = shown if shown is not None else eq

    if args.view or args.html:
        assert shown is not None
        viewer = flex.view(shown.q, package_dirs=[share], color_by="moment", ghost=True)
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
