"""A rest-to-rest slew of a driven joint and the tip vibration it leaves (SI units).

A horizontal arm: a geared motor about the vertical axis, a short rigid hub link and a steel
strip on edge (it bends in the horizontal plane) with a payload. The motor tracks a cycloidal
rest-to-rest profile with a PD loop on the joint angle; the flexible link lags and then rings.
Two move times are compared: two first locked periods (the cycloid's spectrum has a
zero at every multiple of the period, so little is left) and one and a half periods (a lobe of
the spectrum: a larger residual vibration).

    python examples/slew.py [--angle 0.5] [--segments 15]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

import flexchain as fc


def cycloid(t: float, angle: float, duration: float) -> tuple[float, float, float]:
    """Rest-to-rest cycloidal profile: angle (rad), rate (rad/s), acceleration (rad/s²)."""
    if t >= duration:
        return angle, 0.0, 0.0
    u = t / duration
    w = 2 * math.pi / duration
    return (angle * (u - math.sin(2 * math.pi * u) / (2 * math.pi)),
            angle / duration * (1 - math.cos(2 * math.pi * u)),
            angle / duration * w * math.sin(2 * math.pi * u))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--angle", type=float, default=0.5, help="slew angle, rad")
    parser.add_argument("--segments", type=int, default=15, help="segments of the strip")
    args = parser.parse_args()

    strip = fc.Beam.rectangular(0.5, 0.002, 0.03, 200e9, 7850.0)    # on edge: bends about z
    arm = fc.Arm((fc.DrivenJoint("slew", "z", rotor_inertia=3e-5, gear_ratio=50.0, damping=0.01),
                  fc.RigidLink("hub", 0.05, 0.2),
                  fc.FlexibleLink(strip, segments=args.segments, plane="lateral",
                                  damping_ratio=0.005, name_prefix="strip_")),
                 payload_mass=0.05)
    model = fc.build(arm)
    f1 = model.natural_frequencies(1, actuated="locked", gravity=False)[0]
    print(f"{model}; first locked frequency {f1:.3f} Hz (period {1 / f1:.3f} s)")
    inertia = float(np.diag(model.equations_of_motion(model.neutral(), np.zeros(model.nv),
                                                      gravity=False).M)[0])
    kp, kd = inertia * (2 * math.pi * 10 * f1) ** 2, 2 * 0.7 * inertia * 2 * math.pi * 10 * f1

    for duration in (2 / f1, 1.5 / f1):
        def motor(t: float, q: np.ndarray, v: np.ndarray, T: float = duration) -> float:
            ref, rate, acc = cycloid(t, args.angle, T)
            return inertia * acc + kp * (ref - q[0]) + kd * (rate - v[0])

        traj = model.simulate(duration + 1.0, dt=1e-3, torque=motor, gravity=False,
                              progress=False)
        after = traj.times > duration + 0.2
        tip = traj.tip_positions[after]
        # distance of the tip from the radial line at the final joint angle: the vibration
        c, s = math.cos(traj.q[-1, 0]), math.sin(traj.q[-1, 0])
        lateral = -s * tip[:, 0] + c * tip[:, 1]
        print(f"move {duration:.3f} s: joint at {traj.q[-1, 0]:.4f} rad (target {args.angle}), "
              f"residual tip vibration ±{1e3 * np.ptp(lateral) / 2:.3f} mm")


if __name__ == "__main__":
    main()
