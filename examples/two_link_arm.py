"""A two-link flexible arm holding a payload under gravity: statics, modes and a view (SI units).

Reads examples/two_link_arm.toml (shoulder and elbow motors about y, an aluminium tube upper arm,
a steel strip forearm, 0.2 kg payload), solves the static sag with the arm raised, prints the
motor torques that hold it, the deflection of each
link (the seed paper's Eᵢ) and the first frequencies with the motors locked and free.

    python examples/two_link_arm.py [--shoulder -0.3] [--elbow 0.6] [--html arm.html] [--view]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import flexchain as fc
from flexchain.io.spec import load_spec

SPEC = Path(__file__).with_name("two_link_arm.toml")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--shoulder", type=float, default=-0.3, help="shoulder angle, rad")
    parser.add_argument("--elbow", type=float, default=0.6, help="elbow angle, rad")
    parser.add_argument("--html", type=Path, help="write a static HTML view of the sag")
    parser.add_argument("--view", action="store_true", help="show it in meshcat")
    args = parser.parse_args()

    arm = load_spec(SPEC)
    model = fc.build(arm)
    print(f"{model}: {len(model.actuated_joint_names)} motors {model.actuated_joint_names}, "
          f"{int(model.elastic.sum())} elastic joints")
    q0 = model.neutral()
    q0[model.actuated] = args.shoulder, args.elbow            # in the order of q
    eq = model.static_equilibrium(q0=q0)
    tip0 = model.tip_position(q0)
    print(f"tip {np.round(eq.tip_position, 5)} m; sag from the straight arm "
          f"{np.round(1e3 * (eq.tip_position - tip0), 3)} mm")
    for name, tau in zip(model.actuated_joint_names, eq.actuator_torque[model.actuated]):
        print(f"  {name} holds {tau:+.4f} N*m")
    for k, link in enumerate(model.links):
        e = model.link_deformation(eq.q, k)
        gap = np.abs(e.small_angle - e.transform).max()
        print(f"  link {link.name_prefix!r}: deflection {np.round(1e3 * e.deflection, 3)} mm, "
              f"rotations {np.round(1e3 * e.angles, 3)} mrad (eq. 4 within {gap:.1e})")
    locked = model.natural_frequencies(3, about=eq, actuated="locked")
    free = model.natural_frequencies(4, actuated="free", gravity=False)
    print(f"frequencies about the sag, motors locked: {np.round(locked, 3)} Hz")
    print(f"without gravity, motors free (two rigid-body zeros): {np.round(free, 3)} Hz")

    if args.html or args.view:  # pragma: no cover - needs a meshcat server
        viewer = model.view(eq.q, ghost=True, open=args.view)
        if args.html:
            viewer.save_html(args.html)
            print(f"wrote {args.html}")
        if args.view:
            input("press Enter to quit ")
        viewer.close()


if __name__ == "__main__":
    main()
