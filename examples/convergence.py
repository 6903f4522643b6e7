"""Convergence study: tip deflection and natural frequencies of the chain against N.

The Hencky layout's errors fall as 1/N² (measured order printed), the paper's uniform layout's
tip-load error as 1/N; optionally saves the log-log figure (SI units).

    python examples/convergence.py [--plot convergence.png]
"""

from __future__ import annotations

import argparse

import flexchain as fc
from flexchain import analytic
from flexchain.view.plots import convergence_order


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--plot", help="save the log-log figure to this PNG/SVG file")
    args = parser.parse_args()

    beam = fc.Beam.rectangular(length=0.5, width=0.08, thickness=0.001,
                               youngs_modulus=200e9, density=7850.0)
    L, EI = beam.length, beam.EI
    P = 1e-3 * EI / L**2                                   # α = 1e-3: linear theory holds
    linear = analytic.tip_load_deflection(P, L, EI)
    segments = (5, 10, 20, 40, 80)
    errors: dict[str, list[float]] = {"hencky": [], "uniform": []}
    print("   N   hencky error   uniform error   closed forms −1/(4N²), (N+1)(2N+1)/(2N²) − 1")
    for n in segments:
        for layout in errors:
            arm = fc.build(fc.FlexibleLink(beam, segments=n, layout=layout))
            eq = arm.static_equilibrium(tip_force=(0.0, 0.0, -P), gravity=False)
            errors[layout].append(-eq.tip_displacement[2] / linear - 1)
        print(f"{n:>4}   {errors['hencky'][-1]:>+12.3e}   {errors['uniform'][-1]:>+13.3e}   "
              f"{-1 / (4 * n * n):>+10.3e}, {analytic.chain_tip_load_ratio(n, 'uniform') - 1:>+10.3e}")
    for layout, errs in errors.items():
        print(f"measured order, {layout}: {convergence_order(segments, errs):.3f}")
    if args.plot:
        from flexchain.view import plots

        fig, data = plots.convergence_figure(beam, segments)
        plots.save_figure(fig, args.plot)
        print(f"frequency orders: {data['orders']}; wrote {args.plot}")


if __name__ == "__main__":
    main()
