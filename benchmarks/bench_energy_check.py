"""Energy check of the implicit steps on the random starts of issue 8 (figures in RESULTS.md).

The paper arm, 1e-4 rad random starts, dt = 10 ms: the rise of the sampled total energy over
the usable energy (the start's minus the static sag's), the energy cuts (and those made by the
bound on the balance since the start), the largest accepted per-step gain and balance over the
motion's energy, or the SimulationError raised. Run:

    python benchmarks/bench_energy_check.py
"""

from __future__ import annotations

import numpy as np

import flexchain as fc

BEAM = fc.Beam.rectangular(0.5, 0.08, 0.001, 200e9, 7850.0)


def run(n: int, seed: int, rho: float | None, duration: float) -> None:
    """Simulate one random start and print its energy figures."""
    model = fc.build(fc.FlexibleLink(BEAM, segments=n, tip_mass=0.2))
    q0 = 1e-4 * np.random.default_rng(seed).standard_normal(n)
    sag = model.static_equilibrium()
    e_sag = sum(model.energy(sag.q, np.zeros(n)))
    error = ""
    try:
        traj = model.simulate(duration, dt=0.01, q0=q0, rho_inf=rho, progress=False)
    except fc.errors.SimulationError as exc:
        traj, error = exc.trajectory, "raised: " + " ".join(str(exc).split())[:300]
    e = np.array([sum(model.energy(q, v)) for q, v in zip(traj.q, traj.v)])
    rise = (e.max() - e[0]) / (e[0] - e_sag)
    head = f"N = {n}, seed {seed}, rho_inf = {rho}, {duration:g} s: rise {100 * rise:.3f} % of usable"
    if error:
        print(f"{head}; {error} (up to t = {traj.times[-1]:.3g} s)")
        return
    i = traj.info
    print(f"{head}; energy cuts {i.energy_cuts} ({i.energy_balance_cuts} by the balance), "
          f"largest step gain {i.energy_gain_max:.3g}, balance {i.energy_balance_max:.3g}")


def main() -> None:
    for rho in (0.6, 0.8, 0.9, 0.95):
        run(300, 1, rho, 1.0)
    run(50, 0, 1.0, 3.0)
    run(200, 0, 0.8, 3.0)
    run(200, 0, 1.0, 3.0)


if __name__ == "__main__":
    main()
