"""flexchain against MuJoCo on the exported model: 1 s of the paper arm at a stated tip accuracy.

The seed paper's arm (500 × 80 × 1 mm steel, 0.2 kg payload, undamped) at N ∈ {10, 50, 200},
exported with ``flexchain.to_mjcf`` (same joints, springs, masses and inertias), in two runs:

(a) free vibration: released at rest from the equilibrium under gravity plus 0.5 N down at the
    tip, under gravity (oscillation about the gravity equilibrium);
(b) straight release: the straight arm released at rest under gravity (a large swing).

MuJoCo runs with each of its integrators (Euler, implicitfast, implicit, RK4) at its largest
stable step (bisection); flexchain's implicit integrator at the largest step of {10, 5, 2, 1,
0.5, 0.2 ms} whose tip error meets the target. For N > 50 every run covers only
``--long-span`` (0.02 s) and its wall time is scaled to 1 s (the cost per step is constant);
its tip error is over that span. The common reference is MuJoCo RK4 at a quarter
of RK4's theoretical limit 2.785/ω_max (sampled every 0.1 ms). Tip error: the largest |tip − reference| over the second, sampled
every millisecond, in mm and as a fraction of the peak tip excursion from the start. Target:
1 % of the peak excursion. Ratios: wall time over flexchain's, measured in the same run.

    python benchmarks/bench_mujoco.py [--sizes 10 50 200]
"""

from __future__ import annotations

import argparse
import math
import platform
import time

import numpy as np
import pinocchio as pin

import flexchain as fc

try:
    import mujoco
except ImportError:  # pragma: no cover
    raise SystemExit("this benchmark needs MuJoCo: pip install mujoco") from None

SAMPLE = 1e-3          # s, tip sampling
TARGET = 0.01          # tip error / peak excursion
STEPS = (1e-2, 5e-3, 2e-3, 1e-3, 5e-4, 2e-4)
INTEGRATORS = ("Euler", "implicitfast", "implicit", "RK4")


def mj_run(m, q0: np.ndarray, dt: float, duration: float = 1.0, sample: float = SAMPLE
           ) -> tuple[float, np.ndarray, np.ndarray, float]:
    """(wall s, sample times s, tip positions m, largest |q| rad) of MuJoCo from q0 at rest."""
    d = mujoco.MjData(m)
    m.opt.timestep = dt
    d.qpos[:] = q0
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tip")
    chunk = max(1, int(round(sample / dt)))
    n = int(math.ceil(duration / (chunk * dt)))
    times, tips = np.zeros(n + 1), np.zeros((n + 1, 3))
    mujoco.mj_kinematics(m, d)
    tips[0] = d.site_xpos[site]
    qmax = float(np.abs(q0).max())
    nan_seen = False
    start = time.perf_counter()
    for k in range(1, n + 1):
        mujoco.mj_step(m, d, nstep=chunk)
        mujoco.mj_kinematics(m, d)
        times[k], tips[k] = d.time, d.site_xpos[site]
        qmax = max(qmax, float(np.abs(d.qpos).max()))
        nan_seen = nan_seen or not np.isfinite(d.qpos).all()
    wall = time.perf_counter() - start
    bad = sum(d.warning[int(w)].number for w in (mujoco.mjtWarning.mjWARN_BADQACC,
                                                  mujoco.mjtWarning.mjWARN_BADQVEL))
    if bad or nan_seen or not np.isfinite(tips).all():
        tips[:] = np.nan
        qmax = math.inf
    return wall, times, tips, qmax


def mj_largest_stable(m, q0: np.ndarray, guess: float, qmax_ref: float, span: float,
                      ref_t: np.ndarray, ref: np.ndarray, peak: float
                      ) -> tuple[float, float, float, np.ndarray, np.ndarray]:
    """(bisection limit, step used, wall, times, tips): the largest step whose whole run is
    stable, i.e. the bisection's limit lowered by 5 % until the run stays finite, its largest
    joint angle within 1.5× the reference's and its tip within 10 % of the peak excursion of
    the reference (a step just above the limit grows the fastest mode too slowly for a short
    bisection run to notice; a stable step this small is otherwise far more accurate)."""
    limit = mj_limit(m, q0, guess)
    dt = limit
    for _ in range(40):
        wall, t, tips, qmax = mj_run(m, q0, dt, span)
        if qmax <= 1.5 * qmax_ref and error(t, tips, ref_t, ref) <= 0.1 * peak:
            return limit, dt, wall, t, tips
        dt *= 0.95
    raise RuntimeError("no stable MuJoCo step found")


def mj_limit(m, q0: np.ndarray, guess: float) -> float:
    """Largest stable step: bisection on 4000-step runs from q0 (1 % resolution), s."""
    def stable(dt: float) -> bool:
        d = mujoco.MjData(m)
        m.opt.timestep = dt
        d.qpos[:] = q0
        mujoco.mj_step(m, d, nstep=4000)
        bad = d.warning[int(mujoco.mjtWarning.mjWARN_BADQACC)].number
        return bool(bad == 0 and np.isfinite(d.qpos).all() and np.abs(d.qpos).max() < 3.0)

    lo, hi = guess / 8, guess * 8
    while not stable(lo):
        lo /= 4
    for _ in range(14):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


def error(times: np.ndarray, tips: np.ndarray, ref_t: np.ndarray, ref: np.ndarray) -> float:
    """Largest tip distance to the reference over the run, m (inf for a failed run)."""
    if not np.isfinite(tips).all():
        return math.inf
    ref_i = np.column_stack([np.interp(times, ref_t, ref[:, i]) for i in range(3)])
    return float(np.linalg.norm(tips - ref_i, axis=1).max())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10, 50, 200])
    parser.add_argument("--long-span", type=float, default=0.02,
                        help="simulated span for N > 50, s; wall times scaled to 1 s")
    args = parser.parse_args()
    beam = fc.Beam.rectangular(length=0.5, width=0.08, thickness=0.001,
                               youngs_modulus=200e9, density=7850.0)
    print(f"flexchain {fc.__version__}, pin {pin.__version__}, mujoco {mujoco.__version__}, "
          f"numpy {np.__version__}, Python {platform.python_version()}, {platform.machine()}")
    print(f"target: tip error <= {TARGET:.0%} of the peak tip excursion; reference: MuJoCo RK4 "
          "at 1/4 of 2.785/omega_max")
    for n in args.sizes:
        link = fc.FlexibleLink(beam, segments=n, tip_mass=0.2)
        arm = fc.build(link)
        cases = {"free vibration": arm.static_equilibrium(tip_force=(0.0, 0.0, -0.5)).q,
                 "straight release": np.zeros(arm.nv)}
        for case, q0 in cases.items():
            span = 1.0 if n <= 50 else args.long_span
            m = fc.mjcf_model(link, integrator="RK4")
            # reference: RK4 at a quarter of the theoretical RK4 limit 2.785/omega_max
            ref_dt = 2.785 / 2.0 * arm.critical_time_step() / 4
            _, ref_t, ref, qmax_ref = mj_run(m, q0, ref_dt, span, sample=SAMPLE / 10)
            peak = float(np.linalg.norm(ref - ref[0], axis=1).max())
            rows = []
            for integ in INTEGRATORS:
                mm = fc.mjcf_model(link, integrator=integ)
                limit, dt, wall, t, tips = mj_largest_stable(mm, q0, mm.opt.timestep * 2,
                                                             qmax_ref, span, ref_t, ref, peak)
                rows.append((f"mujoco {integ}", dt, wall / span, error(t, tips, ref_t, ref),
                             limit))
            best = None
            for dt in STEPS:
                try:
                    start = time.perf_counter()
                    traj = arm.simulate(span, dt=min(dt, span / 10), q0=q0,
                                        integrator="implicit", progress=False)
                    wall = (time.perf_counter() - start) / span
                    err = error(traj.times, traj.tip_positions, ref_t, ref)
                except fc.SimulationError:
                    wall, err = math.nan, math.inf
                if best is None or err <= TARGET * peak:
                    best = ("flexchain implicit", min(dt, span / 10), wall, err, math.nan)
                if err <= TARGET * peak:
                    break
            assert best is not None
            rows.insert(0, best)
            base = best[2]
            print(f"\nN = {n}, {case}, {span:g} s simulated (wall per simulated second): "
                  f"peak tip excursion {peak * 1e3:.2f} mm")
            print(f"  {'method':<22} {'limit s':>10} {'step s':>10} {'wall s':>10} {'ratio':>10} "
                  f"{'tip err mm':>11} {'err/peak':>9}")
            for name, dt, wall, err, limit in rows:
                ok = "" if err <= TARGET * peak else "  (misses target)"
                print(f"  {name:<22} {limit:>10.3g} {dt:>10.3g} {wall:>10.4g} {wall / base:>10.3g} "
                      f"{err * 1e3:>11.4g} {err / peak:>9.2e}{ok}")


if __name__ == "__main__":
    main()
