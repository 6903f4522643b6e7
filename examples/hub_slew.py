"""A slewing manoeuvre of a single flexible link on a driven hub (SI units).

The seed paper's strip stands on edge (1 mm wide, 80 mm tall) on a motor hub with a vertical
axis, so it bends in the horizontal plane. A bang-bang torque turns the hub; the residual tip
vibration after the manoeuvre is what a controller would have to damp. Prints the hub-beam
frequencies (free and locked hub) against the analytic hub-beam frequency equation, and a linear
model's poles.

    python examples/hub_slew.py [--segments 40] [--view]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

import flexchain as fc
from flexchain import analytic


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--segments", type=int, default=40, help="number of segments N")
    parser.add_argument("--view", action="store_true", help="play the motion in meshcat")
    args = parser.parse_args()

    beam = fc.Beam.rectangular(length=0.5, width=0.001, thickness=0.08,
                               youngs_modulus=200e9, density=7850.0)
    hub = fc.Hub(inertia=5e-3, axis="z")
    arm = fc.build(fc.FlexibleLink(beam, segments=args.segments, plane="lateral", hub=hub,
                                   damping_ratio=0.01))
    free = arm.natural_frequencies(3, actuated="free")[1:]
    locked = arm.natural_frequencies(2, actuated="locked")
    theory = analytic.beam_frequencies(beam.length, beam.EI_z, beam.mass_per_length, 2,
                                       hub_inertia=hub.inertia) / (2 * math.pi)
    print(f"free hub:   chain {free.round(4)} Hz, hub-beam equation {theory.round(4)} Hz")
    print(f"locked hub: chain {locked.round(4)} Hz (clamped cantilever)")

    torque, t_switch = 0.02, 0.25                       # N·m, s: accelerate, then brake

    def bang_bang(t: float, q: np.ndarray, v: np.ndarray) -> float:
        return torque if t < t_switch else (-torque if t < 2 * t_switch else 0.0)

    traj = arm.simulate(1.5, dt=1e-3, torque=bang_bang, gravity=False, progress=False)
    after = traj.times > 2 * t_switch
    print(f"\nhub turned {math.degrees(traj.q[-1, 0]):.2f} deg; residual tip vibration "
          f"{1e3 * np.ptp(traj.tip_positions[after, 1] - traj.tip_positions[-1, 1]) / 2:.3f} mm")

    lin = arm.linearize(inputs=["hub_torque"], outputs=["tip_y", "hub_angle"], gravity=False)
    poles = lin.poles()
    print(f"linear model: {lin.A.shape[0]} states, first poles "
          f"{np.round(poles[np.argsort(np.abs(poles))][:5], 3)}")

    if args.view:  # pragma: no cover - interactive
        viewer = arm.view(open=True)
        viewer.animate(traj)
        input("scrub the animation in the browser; press Enter to quit ")
        viewer.close()


if __name__ == "__main__":
    main()
