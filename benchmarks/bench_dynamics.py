"""Dynamics benchmark: simulate 1 s of the paper arm with each integrator, and MuJoCo.

The seed paper's arm (500 × 80 × 1 mm steel, 0.2 kg payload, gravity) at N ∈ {10, 50, 200},
released from its static equilibrium under an extra 0.5 N at the tip (free vibration about the
gravity equilibrium). For each integrator: its step, the wall time per simulated second, and for
the fixed-step implicit schemes the first-mode period error and the amplitude kept over 10
periods. Explicit runs (flexchain's symplectic Euler, MuJoCo's Euler on an equivalent hinge chain
with the same joint stiffness, inertias and masses) are timed at a 4× safety margin below their
stability limit and at the limit itself; long ones are timed over a shorter span and scaled to
1 s (the cost per step is constant). Ratios are against the implicit integrator at dt = 10 ms,
measured in the same run.

    python benchmarks/bench_dynamics.py [--quick]

MuJoCo (``pip install mujoco``) is optional; without it its columns are skipped.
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
except ImportError:  # pragma: no cover - optional
    mujoco = None


def wall(fn, repeat: int = 3) -> float:
    best = math.inf
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def crossings(t: np.ndarray, z: np.ndarray) -> np.ndarray:
    s = np.sign(z)
    i = np.flatnonzero((s[:-1] < 0) & (s[1:] >= 0))
    return t[i] - z[i] * (t[i + 1] - t[i]) / (z[i + 1] - z[i])


def period_and_amplitude(arm: fc.FlexModel, eq: fc.StaticResult, period: float, dt: float,
                         integrator: str) -> tuple[float, float]:
    """Released from the equilibrium displaced along mode 1 (5 mm at the tip): the measured
    period over the modal one, minus 1, and the last tip peak over the first."""
    shape = arm.modes(1, about=eq).shapes[:, 0]
    traj = arm.simulate(10 * period, dt=dt, q0=eq.q + 0.005 * shape, integrator=integrator,
                        progress=False)
    z = traj.tip_positions[:, 2] - eq.tip_position[2]
    measured = np.diff(crossings(traj.times, z)).mean()
    i = np.flatnonzero((z[1:-1] > z[:-2]) & (z[1:-1] >= z[2:])) + 1
    return measured / period - 1, z[i[-1]] / z[i[0]]


def mujoco_limit(model, data, guess: float) -> float:
    """Largest stable MuJoCo time step (bisection on 5000-step free vibrations), s.

    A step above the limit excites the fastest mode, which grows by a constant factor per step,
    so 5000 steps tell stable from unstable to within the bisection's 1 %: a stable run keeps
    its joint angles near the initial 1 mrad (energy is conserved), an unstable one does not.
    MuJoCo resets the state when its accelerations blow up, so its warning counter is checked
    as well.
    """
    bad_qacc = int(mujoco.mjtWarning.mjWARN_BADQACC)

    def stable(dt: float) -> bool:
        model.opt.timestep = dt
        mujoco.mj_resetData(model, data)
        data.qpos[:] = 1e-3
        mujoco.mj_step(model, data, nstep=5000)
        return bool(data.warning[bad_qacc].number == 0 and np.isfinite(data.qpos).all()
                    and np.abs(data.qpos).max() < 0.05)

    lo, hi = guess / 4, guess * 4
    for _ in range(12):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="shorter spans (smoke test)")
    args = parser.parse_args()
    budget_steps = 20_000 if args.quick else 200_000   # explicit steps timed per run at most

    beam = fc.Beam.rectangular(length=0.5, width=0.08, thickness=0.001,
                               youngs_modulus=200e9, density=7850.0)
    print(f"flexchain {fc.__version__}, pin {pin.__version__}, "
          f"mujoco {getattr(mujoco, '__version__', 'not installed')}, "
          f"Python {platform.python_version()}, {platform.machine()}")
    rows = []
    for n in (10, 50, 200):
        link = fc.FlexibleLink(beam, segments=n, tip_mass=0.2)
        arm = fc.build(link)
        eq = arm.static_equilibrium()
        q0 = arm.static_equilibrium(tip_force=(0.0, 0.0, -0.5)).q
        period = 1.0 / arm.natural_frequencies(1, about=eq)[0]
        crit = arm.critical_time_step(about=eq)
        row = {"N": n, "crit": crit, "period": period}

        for name, integrator, dt in (("implicit 10ms", "implicit", 1e-2),
                                     ("implicit 5ms", "implicit", 5e-3),
                                     ("newmark 10ms", "newmark", 1e-2)):
            row[name] = wall(lambda: arm.simulate(1.0, dt=dt, q0=q0, integrator=integrator,
                                                  progress=False))
        row["period err"], row["amplitude"] = period_and_amplitude(arm, eq, period, 1e-2,
                                                                   "implicit")
        for name, dt in (("explicit 4x", crit / 4), ("explicit edge", 0.98 * crit)):
            span = min(1.0, budget_steps * dt)
            row[name] = wall(lambda: arm.simulate(span, dt=dt, q0=q0, integrator="explicit",
                                                  progress=False), repeat=1) / span
        damped = fc.build(fc.FlexibleLink(beam, segments=n, tip_mass=0.2, damping_ratio=0.02))
        span = 1.0 if n <= 50 else 0.1
        row["radau"] = wall(lambda: damped.simulate(span, dt=0.01, q0=q0, integrator="radau",
                                                    rtol=1e-6, progress=False), repeat=1) / span
        if mujoco is not None:
            mj = mujoco.MjModel.from_xml_string(fc.to_mjcf(link, timestep=crit, integrator="Euler"))
            md = mujoco.MjData(mj)
            limit = mujoco_limit(mj, md, crit)
            row["mj limit"] = limit
            for name, dt in (("mujoco 4x", limit / 4), ("mujoco edge", 0.98 * limit)):
                steps = int(min(1.0, budget_steps * dt) / dt)
                mj.opt.timestep = dt
                mujoco.mj_resetData(mj, md)
                md.qpos[:] = q0
                row[name] = wall(lambda: mujoco.mj_step(mj, md, nstep=steps), repeat=1) / (
                    steps * dt)
        rows.append(row)

    print("\nwall time per simulated second, s (explicit runs at 4x below, and at, their limit)")
    cols = ["implicit 10ms", "implicit 5ms", "newmark 10ms", "explicit 4x", "explicit edge",
            "radau", "mujoco 4x", "mujoco edge"]
    print(f"{'N':>4} {'2/w_max us':>10} {'mj lim us':>9} " + " ".join(f"{c:>13}" for c in cols))
    for r in rows:
        print(f"{r['N']:>4} {r['crit'] * 1e6:>10.2f} {r.get('mj limit', math.nan) * 1e6:>9.2f} "
              + " ".join(f"{r.get(c, math.nan):>13.4g}" for c in cols))
    print("\nimplicit at dt = 10 ms, released along mode 1: first-mode period error and the "
          "undamped amplitude kept over 10 periods (last tip peak / first)")
    for r in rows:
        print(f"{r['N']:>4}  T1 = {r['period'] * 1e3:.2f} ms  period error "
              f"{100 * r['period err']:+.3f} %  amplitude ratio {r['amplitude']:.4f}")
    print("\nspeed-up of implicit (dt = 10 ms) over:")
    for r in rows:
        base = r["implicit 10ms"]
        parts = [f"{c} {r[c] / base:,.0f}x" for c in cols[3:] if c in r and c != "radau"]
        print(f"{r['N']:>4}  " + ", ".join(parts) + f", radau (zeta=0.02) {r['radau'] / base:,.0f}x")
    per_step = {r["N"]: r["implicit 10ms"] for r in rows}
    print(f"\nimplicit cost per step, N = 200 over N = 50: {per_step[200] / per_step[50]:.2f}x")


if __name__ == "__main__":
    main()
