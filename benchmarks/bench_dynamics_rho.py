"""Choosing the default spectral radius: every issue-8 target at each candidate rho_inf.

With the energy check on (its default ``energy_tol``), otherwise default settings, for each
``rho_inf`` given:

* (d) 1e-4 rad random starts (seeds 0-3), N = 50 and 200, dt = 10 ms, 3 s: largest rise of the
  total energy over the usable energy (start minus static sag; target <= 1 %), with the
  energy cuts (by the balance bound), step cuts, fallbacks to Newton and the guard's largest
  accepted balance;
* the step hub torque (0.05 N·m for 0.2 s, the lateral hub link N = 20, no gravity), dt = 10 ms:
  hub-angle error at 1 s (target 0.5 %) and RMS over [0, 1] s over the largest hub angle,
  against the explicit integrator at a quarter of its stability limit;
* (b) the arm released straight under gravity, 6 s, N = 50 and 200: tip RMS error over the peak
  drop at dt = 10 ms (target 2 %) and 5 ms (target 0.5 %) against the converged trapezoidal
  step at 0.25 ms, and ABA calls (+ Newton iterations) per step at 10 ms (target 6).

    python benchmarks/bench_dynamics_rho.py [--rho 0.6,0.7,0.75,0.8] [--parts dhb] [--sizes 50,200]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import flexchain as fc

BEAM = fc.Beam.rectangular(0.5, 0.08, 0.001, 200e9, 7850.0)
LATERAL = fc.Beam.rectangular(0.5, 0.001, 0.08, 200e9, 7850.0)


def arm(n: int) -> fc.FlexModel:
    return fc.build(fc.FlexibleLink(BEAM, segments=n, tip_mass=0.2))


def energy(model: fc.FlexModel, traj: fc.Trajectory) -> np.ndarray:
    return np.array([sum(model.energy(q, v)) for q, v in zip(traj.q, traj.v)])


def part_d(rhos: list[float], sizes: list[int], seeds: list[int]) -> None:
    print("(d) random start 1e-4 rad, dt = 10 ms, 3 s: energy rise over usable | energy cuts "
          "(balance) | cuts | fallbacks | newton its | largest balance | ABA/step")
    for n in sizes:
        model = arm(n)
        sag = model.static_equilibrium()
        e_sag = sum(model.energy(sag.q, np.zeros(n)))
        for seed in seeds:
            q0 = 1e-4 * np.random.default_rng(seed).standard_normal(n)
            for rho in rhos:
                t0 = time.perf_counter()
                try:
                    traj = model.simulate(3.0, dt=0.01, q0=q0, rho_inf=rho, progress=False)
                except fc.errors.SimulationError as exc:
                    print(f"  N={n:3d} seed {seed} rho {rho:.2f}: RAISED at t = {exc.time:.3g} s")
                    continue
                e = energy(model, traj)
                rise = (e.max() - e[0]) / (e[0] - e_sag)
                i = traj.info
                print(f"  N={n:3d} seed {seed} rho {rho:.2f}: rise {100 * rise:7.3f} %  "
                      f"ecuts {i.energy_cuts:3d} ({i.energy_balance_cuts:3d})  "
                      f"cuts {i.cuts:3d}  fallbacks {i.fallbacks:3d}  "
                      f"newton {i.newton_iterations:3d}  "
                      f"balance {i.energy_balance_max:.2e}  "
                      f"ABA/step {i.iterations_per_step:.2f}  "
                      f"({time.perf_counter() - t0:.1f} s)", flush=True)


def _step_torque(t, q, v):
    return 0.05 * (t < 0.2)


def part_h(rhos: list[float]) -> None:
    link = fc.FlexibleLink(LATERAL, segments=20, plane="lateral",
                           hub=fc.Hub(inertia=5e-3, axis="z"))
    model = fc.build(link)
    ref = model.simulate(1.0, dt=model.critical_time_step() / 4, torque=_step_torque,
                         gravity=False, integrator="explicit", progress=False)
    print("step hub torque, N = 20, dt = 10 ms (and 5 ms): hub angle error at 1 s | RMS over "
          "[0, 1] s / largest hub angle")
    for rho in rhos:
        for dt in (0.01, 0.005):
            traj = model.simulate(1.0, dt=dt, torque=_step_torque, gravity=False, rho_inf=rho,
                                  progress=False)
            at1 = traj.q[-1, 0] / ref.q[-1, 0] - 1.0
            hub_ref = np.interp(traj.times, ref.times, ref.q[:, 0])
            err = np.sqrt(np.mean((traj.q[:, 0] - hub_ref) ** 2)) / np.abs(ref.q[:, 0]).max()
            print(f"  rho {rho:.2f} dt {1e3 * dt:4.1f} ms: at 1 s {100 * at1:+.3f} %   "
                  f"RMS {100 * err:.3f} %   ecuts {traj.info.energy_cuts}", flush=True)


def tip_rms(traj: fc.Trajectory, ref: fc.Trajectory) -> float:
    z_ref = np.interp(traj.times, ref.times, ref.tip_positions[:, 2])
    peak = np.abs(ref.tip_positions[:, 2] - ref.tip_positions[0, 2]).max()
    return float(np.sqrt(np.mean((traj.tip_positions[:, 2] - z_ref) ** 2)) / peak)


def part_b(rhos: list[float], sizes: list[int]) -> None:
    print("(b) released straight, 6 s: tip RMS error / peak at 10 ms and 5 ms | ABA/step at 10 ms "
          "| cuts, energy cuts, fallbacks")
    for n in sizes:
        model = arm(n)
        q0 = np.zeros(n)
        t0 = time.perf_counter()
        ref = model.simulate(6.0, dt=2.5e-4, q0=q0, rho_inf=1.0, progress=False)
        print(f"  N={n}: reference (rho 1, 0.25 ms) {time.perf_counter() - t0:.0f} s", flush=True)
        for rho in rhos:
            out = []
            for dt in (0.01, 0.005):
                traj = model.simulate(6.0, dt=dt, q0=q0, rho_inf=rho, progress=False)
                i = traj.info
                calls = (i.iterations + i.newton_iterations) / i.steps
                out.append(f"{1e3 * dt:4.1f} ms: {100 * tip_rms(traj, ref):.3f} % "
                           f"(ABA/step {calls:.2f}, cuts {i.cuts}, ecuts {i.energy_cuts}, "
                           f"fallbacks {i.fallbacks})")
            print(f"  N={n:3d} rho {rho:.2f}: " + ";  ".join(out), flush=True)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--rho", default="0.6,0.7,0.75,0.8")
    p.add_argument("--parts", default="dhb")
    p.add_argument("--sizes", default="50,200")
    p.add_argument("--seeds", default="0,1,2,3")
    a = p.parse_args()
    rhos = [float(x) for x in a.rho.split(",")]
    sizes = [int(x) for x in a.sizes.split(",")]
    print(f"flexchain {fc.__version__}, energy_tol {fc.analysis.simulate.ENERGY_TOL:g} (default)")
    if "h" in a.parts:
        part_h(rhos)
    if "d" in a.parts:
        part_d(rhos, sizes, [int(x) for x in a.seeds.split(",")])
    if "b" in a.parts:
        part_b(rhos, sizes)


if __name__ == "__main__":
    main()
