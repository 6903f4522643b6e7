"""Core benchmark: build time, per-call dynamics overhead against raw Pinocchio, static solves.

For the seed paper's arm (500 × 80 × 1 mm steel, 0.2 kg payload) at N ∈ {10, 50, 200}:

* build: ``urdf_string`` + ``load`` (Jinja2 rendering, hardened parse, Pinocchio model + Data);
* ``forward_dynamics`` / ``inverse_dynamics`` per call, each as a ratio to a raw ``pin.aba`` /
  ``pin.rnea`` call on the same model measured in the same run (the ratio is flexchain's
  overhead: input checks and the spring/damper torques);
* static solve with gravity and the payload, and under a 2 N tip force without gravity.

    python benchmarks/bench_core.py [--quick]

Timings are the best of several repeats (``timeit``), in microseconds unless stated.
"""

from __future__ import annotations

import argparse
import platform
import timeit

import numpy as np
import pinocchio as pin

import flexchain as fc


def best(stmt, number: int, repeat: int = 7) -> float:
    """Best time per call over ``repeat`` runs of ``number`` calls, s."""
    return min(timeit.repeat(stmt, number=number, repeat=repeat)) / number


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats (smoke test)")
    args = parser.parse_args()
    scale = 0.05 if args.quick else 1.0

    beam = fc.Beam.rectangular(length=0.5, width=0.08, thickness=0.001,
                               youngs_modulus=200e9, density=7850.0)
    print(f"flexchain {fc.__version__}, pin {pin.__version__}, numpy {np.__version__}, "
          f"Python {platform.python_version()}, {platform.machine()}")
    header = (f"{'N':>4} {'build ms':>9} {'aba us':>8} {'fd us':>8} {'fd/aba':>7} "
              f"{'fd+D us':>8} {'ratio':>6} {'rnea us':>8} {'id us':>8} {'id/rnea':>8} "
              f"{'static ms':>10} {'iters':>6} {'2N ms':>7}")
    print(header)
    for n in (10, 50, 200):
        link = fc.FlexibleLink(beam, segments=n, tip_mass=0.2)
        build = best(lambda: fc.load(fc.urdf_string(link)), number=1,
                     repeat=max(3, int(10 * scale)))
        arm = fc.load(fc.urdf_string(link))
        damped = fc.build(fc.FlexibleLink(beam, segments=n, tip_mass=0.2, damping_ratio=0.02))
        rng = np.random.default_rng(0)
        q, v, x = (rng.normal(scale=0.02, size=n) for _ in range(3))
        m, d = arm.model, arm.data
        calls = max(200, int(20000 * scale * 50 / n))
        t_aba = best(lambda: pin.aba(m, d, q, v, x), calls)
        t_fd = best(lambda: arm.forward_dynamics(q, v, x), calls)
        t_fd_damped = best(lambda: damped.forward_dynamics(q, v, x), calls)
        t_rnea = best(lambda: pin.rnea(m, d, q, v, x), calls)
        t_id = best(lambda: arm.inverse_dynamics(q, v, x), calls)
        t_static = best(lambda: arm.static_equilibrium(), number=max(3, int(20 * scale)))
        iters = arm.static_equilibrium().iterations
        t_tip = best(lambda: arm.static_equilibrium(tip_force=(0, 0, -2.0), gravity=False),
                     number=max(3, int(20 * scale)))
        print(f"{n:>4} {build * 1e3:>9.2f} {t_aba * 1e6:>8.2f} {t_fd * 1e6:>8.2f} "
              f"{t_fd / t_aba:>7.3f} {t_fd_damped * 1e6:>8.2f} {t_fd_damped / t_aba:>6.3f} "
              f"{t_rnea * 1e6:>8.2f} {t_id * 1e6:>8.2f} {t_id / t_rnea:>8.3f} "
              f"{t_static * 1e3:>10.3f} {iters:>6d} {t_tip * 1e3:>7.3f}")
    print("fd/aba, id/rnea: flexchain call over the raw Pinocchio call on the same model "
          "(undamped); 'fd+D' and 'ratio': a damped model (zeta = 0.02) over the same raw aba.")


if __name__ == "__main__":
    main()
