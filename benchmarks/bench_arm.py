"""Arm benchmark: a 3-link spatial arm, N = 30 per link, against raw Pinocchio on the same model.

Three driven joints (z, y, y) each followed by a spatial steel tube link (N = 30: three elastic
joints per node, nv = 273) and a 0.5 kg payload. Measured, each with a baseline from the same run:

* build: ``fc.build(arm)`` (discretize, render the URDF, hardened parse, Pinocchio model + Data)
  over the raw ``pin.buildModelFromXML`` + ``createData`` of the same URDF text;
* forward dynamics: ``FlexModel.forward_dynamics`` over a raw ``pin.aba`` call;
* one static solve under gravity (arm raised): ``static_equilibrium`` over what its Newton
  iterations minimally need, measured raw: Pinocchio's gravity torque and its derivative at
  every iterate (the converged one included) and one dense scipy solve per iteration.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_arm.py [--segments 30] [--quick]

(one BLAS thread: on a shared machine a multithreaded LU of the 270×270 tangent varies by 50×.)
"""

from __future__ import annotations

import argparse
import platform
import timeit

import numpy as np
import pinocchio as pin
import scipy.linalg

import flexchain as fc


def paired(stmt_a, stmt_b, number: int, rounds: int = 7) -> tuple[float, float]:
    """Best time per call of two statements measured in alternation (so that the load of a
    shared machine hits both alike), ``rounds`` rounds of ``number`` calls each, s."""
    a, b = [], []
    for k in range(rounds):
        if k % 2:                            # and which one goes first alternates too
            b.append(timeit.timeit(stmt_b, number=number) / number)
            a.append(timeit.timeit(stmt_a, number=number) / number)
        else:
            a.append(timeit.timeit(stmt_a, number=number) / number)
            b.append(timeit.timeit(stmt_b, number=number) / number)
    return min(a), min(b)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--segments", type=int, default=30, help="segments per link")
    parser.add_argument("--quick", action="store_true", help="fewer repeats (smoke test)")
    args = parser.parse_args()
    rep = 2 if args.quick else 7

    tube = fc.Beam.tube(0.4, 0.03, 0.026, 200e9, 7850.0)
    parts: list = []
    for k, axis in enumerate("zyy"):
        parts += [fc.DrivenJoint(f"m{k + 1}", axis, rotor_inertia=2e-5, gear_ratio=100.0),
                  fc.FlexibleLink(tube, segments=args.segments, bending="spatial",
                                  name_prefix=f"l{k + 1}_")]
    arm = fc.Arm(tuple(parts), payload_mass=0.5)
    print(f"flexchain {fc.__version__}, pin {pin.__version__}, numpy {np.__version__}, "
          f"Python {platform.python_version()}, {platform.machine()}")
    print(f"3-link spatial arm, N = {args.segments} per link: nv = {fc.chain.memory.model_dofs(arm)}, "
          f"Data estimate {fc.chain.memory.data_bytes(fc.chain.memory.model_dofs(arm)) / 2**30:.2f} GiB; largest N "
          f"per link that fits now: {fc.chain.memory.max_segments(arm)}")

    text = fc.urdf_string(arm)
    t_build, t_raw_build = paired(lambda: fc.build(arm),
                                  lambda: pin.buildModelFromXML(text).createData(), 1, rep)
    model = fc.build(arm)
    m, d = model.model, model.data
    rng = np.random.default_rng(0)
    q, v, tau = (rng.normal(scale=0.02, size=model.nv) for _ in range(3))
    calls = 50 if args.quick else 500
    t_fd, t_aba = paired(lambda: model.forward_dynamics(q, v, tau),
                         lambda: pin.aba(m, d, q, v, tau), calls, rep)

    q0 = model.neutral()
    q0[model.actuated] = (0.3, -0.4, 0.5)
    eq = model.static_equilibrium(q0=q0)
    free = np.flatnonzero(model.elastic)

    def raw_evaluation() -> None:
        pin.computeGeneralizedGravity(m, d, eq.q)
        pin.computeGeneralizedGravityDerivatives(m, d, eq.q)

    tangent = model.stiffness + 0.0
    t_mat = pin.computeGeneralizedGravityDerivatives(m, d, eq.q).copy()
    t_mat[np.diag_indices_from(t_mat)] += tangent
    t_mat = t_mat[np.ix_(free, free)]
    rhs = np.ones(free.size)
    evaluations = eq.iterations + 1          # residual and tangent at every iterate, last included

    def raw_static() -> None:
        for _ in range(evaluations):
            raw_evaluation()
        for _ in range(eq.iterations):
            scipy.linalg.solve(t_mat, rhs, assume_a="gen")

    t_static, baseline = paired(lambda: model.static_equilibrium(q0=q0), raw_static, 1, rep)
    t_eval, t_solve = paired(raw_evaluation,
                             lambda: scipy.linalg.solve(t_mat, rhs, assume_a="gen"), 5, rep)
    print(f"{'':>22} {'flexchain':>12} {'raw':>12} {'ratio':>7}")
    print(f"{'build, ms':>22} {t_build * 1e3:>12.1f} {t_raw_build * 1e3:>12.1f} "
          f"{t_build / t_raw_build:>7.2f}")
    print(f"{'forward dynamics, us':>22} {t_fd * 1e6:>12.1f} {t_aba * 1e6:>12.1f} "
          f"{t_fd / t_aba:>7.2f}")
    print(f"{'static solve, ms':>22} {t_static * 1e3:>12.2f} {baseline * 1e3:>12.2f} "
          f"{t_static / baseline:>7.2f}")
    print(f"static solve: {eq.iterations} Newton iterations, {eq.load_steps} load step(s); raw = "
          f"{evaluations} x pin gravity torque + derivative ({t_eval * 1e3:.3f} ms each) + "
          f"{eq.iterations} x dense scipy solve of the {free.size}x{free.size} tangent "
          f"({t_solve * 1e3:.2f} ms each)")


if __name__ == "__main__":
    main()
