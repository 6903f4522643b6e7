"""The seed paper's arm: generate its URDF, solve its static deflection, compare with theory.

The 500 × 80 × 1 mm steel strip (E = 200 GPa, ρ = 7850 kg/m³) of Makwana & Nakiya, discretized
into N = 50 rigid segments, under 2 N at the tip (no gravity), then under its own weight and a
0.2 kg payload. Prints the chain's tip deflection next to Euler-Bernoulli theory (PL³/3EI) and
the exact large-deflection elastica, and writes the URDF (SI units throughout).

    python examples/paper_arm.py [--segments 50] [--output paper_arm.urdf] [--view]
"""

from __future__ import annotations

import argparse
import time

import flexchain as fc
from flexchain import analytic


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--segments", type=int, default=50, help="number of segments N")
    parser.add_argument("--output", default="paper_arm.urdf", help="URDF file to write")
    parser.add_argument("--view", action="store_true", help="show the deflected arm in meshcat")
    args = parser.parse_args()

    beam = fc.Beam.rectangular(length=0.5, width=0.08, thickness=0.001,
                               youngs_modulus=200e9, density=7850.0)
    L, EI = beam.length, beam.EI
    print(f"beam: L = {L} m, EI = {EI:.6g} N·m², mass {beam.mass:.4g} kg")

    link = fc.FlexibleLink(beam, segments=args.segments, tip_mass=0.2)
    path = fc.write_urdf(link, args.output)
    print(f"wrote {path}: {link.segments} segments ({link.layout}), "
          f"k = EI/l = {link.joint_stiffness:.6g} N·m/rad per joint")
    arm = fc.load(path)

    P = 2.0
    start = time.perf_counter()
    eq = arm.static_equilibrium(tip_force=(0.0, 0.0, -P), gravity=False)
    elapsed = time.perf_counter() - start
    linear = analytic.tip_load_deflection(P, L, EI)
    exact = analytic.elastica(L, EI, tip_force=(0.0, -P))
    chain = -eq.tip_displacement[2]
    print(f"\n2 N tip force, no gravity (α = PL²/EI = {P * L * L / EI:.3f}):")
    print(f"  Euler-Bernoulli PL³/3EI   {linear * 1e3:9.3f} mm")
    print(f"  elastica (exact)          {exact.vertical_deflection() * 1e3:9.3f} mm"
          f"   (linear theory is {100 * (linear / exact.vertical_deflection() - 1):+.2f} % off)")
    print(f"  chain, N = {args.segments:<4d}          {chain * 1e3:9.3f} mm"
          f"   ({100 * (chain / exact.vertical_deflection() - 1):+.4f} % vs elastica; "
          f"{eq.iterations} Newton iterations, {elapsed * 1e3:.1f} ms)")

    eq_g = arm.static_equilibrium(gravity=True)
    print(f"\nself-weight + 0.2 kg payload under gravity: tip down "
          f"{-eq_g.tip_displacement[2] * 1e3:.3f} mm, back {-eq_g.tip_displacement[0] * 1e3:.3f} mm "
          f"({eq_g.iterations} iterations)")
    if args.view:  # pragma: no cover - interactive
        viewer = arm.view(eq.q, ghost=True, reference="both", tip_force=(0.0, 0.0, -P),
                          gravity=False, color_by="moment", open=True)
        input("press Enter to quit ")
        viewer.close()


if __name__ == "__main__":
    main()
