"""Issue 9 part 1: which equilibrium `static_equilibrium` returns in the hard cases, and how fast.

Prints, per case: tip (x, z) in m, Σq (rad), total potential energy (J, computed here from
``FlexModel.energy`` and the tip force), the smallest eigenvalue of the tangent
(``statics.tangent``, N·m/rad), Newton iterations, load steps, tip rotation angle, wall time
and that wall time over a raw ``pinocchio.rnea`` call on the same model measured in the same
row (the baseline: timings on a shared machine are noisy, the ratio less so).
Only API that existed before issue 9 is used, so the same script measures the old code:

    python benchmarks/statics_branches.py                       # this checkout
    git worktree add /tmp/before 3e92a2e && \\
        PYTHONPATH=/tmp/before/src python benchmarks/statics_branches.py   # before issue 9

``--elastica`` also times the elastica reference (``analytic.elastica``) at α = 1, 10, 100.
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np
import pinocchio as pin

import flexchain as fc
from flexchain import analytic
from flexchain.analysis import statics

L = 0.5


def strip(E: float = 200e9) -> fc.Beam:
    return fc.Beam.rectangular(length=L, width=0.08, thickness=0.001, youngs_modulus=E,
                               density=7850.0)


def micro() -> fc.Beam:
    return fc.Beam.rectangular(length=200e-6, width=20e-6, thickness=2e-6,
                               youngs_modulus=169e9, density=2329.0)


def rnea_seconds(model: fc.FlexModel, repeat: int = 2000) -> float:
    """Median wall time of one raw ``pinocchio.rnea`` call on the model, s (the baseline)."""
    q, zero = pin.neutral(model.model), np.zeros(model.nv)
    samples = []
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(repeat):
            pin.rnea(model.model, model.data, q, zero, zero)
        samples.append((time.perf_counter() - start) / repeat)
    return float(np.median(samples))


def row(tag: str, model: fc.FlexModel, force: tuple[float, float, float] = (0.0, 0.0, 0.0),
        moment: tuple[float, float, float] = (0.0, 0.0, 0.0), gravity: bool = False) -> None:
    start = time.perf_counter()
    try:
        eq = model.static_equilibrium(tip_force=force, tip_moment=moment, gravity=gravity)
    except fc.errors.StaticSolveError as exc:
        print(f"{tag:28s} raised: {str(exc)[:120]}")
        return
    wall = time.perf_counter() - start
    baseline = rnea_seconds(model)
    _, grav, elastic = model.energy(eq.q, np.zeros(model.nv), gravity=gravity)
    energy = grav + elastic - float(np.dot(force, eq.tip_position))
    if any(moment):
        energy = math.nan
    eig = float(np.linalg.eigvalsh(0.5 * (lambda t: t + t.T)(statics.tangent(
        model, eq.q, tip_force=force, tip_moment=moment, gravity=gravity)))[0])
    print(f"{tag:28s} tip=({eq.tip_position[0]:+.4f}, {eq.tip_position[2]:+.4g}) "
          f"sum q={eq.q.sum():+.3f} E={energy:+.5g} J eig_min={eig:+.4g} "
          f"its={eq.iterations} steps={eq.load_steps} rot={eq.tip_rotation_angle:.4f} "
          f"{wall * 1e3:.1f} ms = {wall / baseline:.3g} rnea")


def main() -> None:
    EI = strip().EI
    for n in (30, 50, 60):
        row(f"hencky N={n} alpha=50", fc.build(fc.FlexibleLink(strip(), segments=n)),
            (0.0, 0.0, -50 * EI / L**2))
    m50 = fc.build(fc.FlexibleLink(strip(), segments=50))
    for a in (2000.0, 3e4):
        row(f"hencky N=50 alpha={a:g}", m50, (0.0, 0.0, -a * EI / L**2))
    row("uniform N=20 alpha=25", fc.build(fc.FlexibleLink(strip(), segments=20,
                                                          layout="uniform")),
        (0.0, 0.0, -25 * EI / L**2))
    for E in (1.0, 1e3, 1e5, 1e7, 2e8):
        for n in (10, 20):
            row(f"self-weight E={E:g} N={n}", fc.build(fc.FlexibleLink(strip(E), segments=n)),
                gravity=True)
    mm = fc.build(fc.FlexibleLink(micro(), segments=20))
    row("micro tip 1e-10 N", mm, (0.0, 0.0, -1e-10))
    print(f"{'':28s} PL^3/3EI = {analytic.tip_load_deflection(1e-10, 200e-6, micro().EI):.5g} m")
    row("micro self-weight", mm, gravity=True)
    q = micro().mass_per_length * fc.STANDARD_GRAVITY
    print(f"{'':28s} qL^4/8EI = {analytic.uniform_load_deflection(q, 200e-6, micro().EI):.5g} m")
    row("tip moment ML/EI=2pi N=20", fc.build(fc.FlexibleLink(strip(), segments=20)),
        moment=(0.0, 2 * math.pi * EI / L, 0.0))
    if "--elastica" in sys.argv:
        for a in (1.0, 10.0, 100.0):
            start = time.perf_counter()
            analytic.elastica(1.0, 1.0, tip_force=(0.0, -a))
            print(f"elastica alpha={a:g}: {time.perf_counter() - start:.3f} s")


if __name__ == "__main__":
    main()
