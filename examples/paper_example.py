"""The seed paper's worked example, reproduced and checked (same as ``flexchain paper``).

Recomputes the paper's table with its own formulas, lists its errata (docs/paper_errata.md),
and sets beside it what beam theory, the chain (Hencky and the paper's uniform layout) and the
exact elastica give for the consistent reading: E = 200 GPa, 500 × 80 × 1 mm, P = 2 N.

    python examples/paper_example.py [--view]
"""

from __future__ import annotations

import argparse

from flexchain import paper


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--view", action="store_true",
                        help="show the chain's solution in meshcat with both beam theories")
    args = parser.parse_args()
    report = paper.reproduce()
    print(paper.format_report(report))
    if args.view:  # pragma: no cover - interactive
        import flexchain as fc

        beam = fc.Beam.rectangular(0.5, 0.08, 0.001, 200e9, 7850.0)
        arm = fc.build(fc.FlexibleLink(beam, segments=50))
        eq = arm.static_equilibrium(tip_force=(0.0, 0.0, -2.0), gravity=False)
        viewer = arm.view(eq.q, ghost=True, reference="both", tip_force=(0.0, 0.0, -2.0),
                          gravity=False, color_by="moment", open=True)
        input("press Enter to quit ")
        viewer.close()


if __name__ == "__main__":
    main()
