"""Large deflection of a cantilever under a hanging tip weight: the chain against the elastica.

For load parameters α = PL²/EI from 0.1 to 10 the Hencky chain's tip position is compared with
the exact inextensible elastica (solved independently with scipy's solve_bvp) and with linear
Euler-Bernoulli theory, which overestimates the deflection more and more (SI units).

    python examples/large_deflection.py [--segments 100] [--view]
"""

from __future__ import annotations

import argparse

import flexchain as fc
from flexchain import analytic


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--segments", type=int, default=100, help="number of segments N")
    parser.add_argument("--view", action="store_true", help="show the α = 10 shape in meshcat")
    args = parser.parse_args()

    beam = fc.Beam.rectangular(length=0.5, width=0.08, thickness=0.001,
                               youngs_modulus=200e9, density=7850.0)
    arm = fc.build(fc.FlexibleLink(beam, segments=args.segments))
    L, EI = beam.length, beam.EI
    print("  alpha   v/L chain   v/L elastica   v/L linear   u/L chain   u/L elastica   Newton")
    eq = None
    for alpha in (0.1, 0.5, 1.0, 2.0, 5.0, 10.0):
        P = alpha * EI / L**2
        eq = arm.static_equilibrium(tip_force=(0.0, 0.0, -P), gravity=False)
        ref = analytic.elastica(L, EI, tip_force=(0.0, -P))
        print(f"{alpha:>7.1f}   {-eq.tip_displacement[2] / L:>9.5f}   "
              f"{ref.vertical_deflection() / L:>12.5f}   {alpha / 3:>10.5f}   "
              f"{-eq.tip_displacement[0] / L:>9.5f}   {ref.horizontal_shortening(L) / L:>12.5f}"
              f"   {eq.iterations:>6d}")
    if args.view and eq is not None:  # pragma: no cover - interactive
        viewer = arm.view(eq.q, ghost=True, reference="elastica",
                          tip_force=(0.0, 0.0, -10 * EI / L**2), gravity=False, open=True)
        input("press Enter to quit ")
        viewer.close()


if __name__ == "__main__":
    main()
