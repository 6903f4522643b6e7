"""Dynamics benchmark: each integrator on four motions of the paper arm, against a fine reference.

Cases (N = 50 and 200 segments; 500 × 80 × 1 mm steel, 0.2 kg payload):

(a) free vibration about the gravity equilibrium (released from the static shape under an extra
    0.5 N at the tip), 2 s;
(b) the arm released straight under gravity, 6 s;
(c) a 90° rest-to-rest slew of the lateral link on a driven hub (5e-3 kg·m²) with a bang-bang
    torque ±4Jθ/T² over T = 1 s, then 1 s of residual vibration, no gravity;
(d) a 1e-4 rad random start (seed 0) under gravity, 3 s.

Wall times: the machine is shared with other jobs, so absolute times are noisy; the ratios within
one case, measured in the same run, are what to read.

For each integrator: wall time per simulated second, its ratio to the default implicit step at
dt = 10 ms, implicit steps taken (and rejected), ABA calls per step, and the tip RMS error (the
3-D distance |tip − tip_ref|; before 2026-12-15 one coordinate, z or for (c) y, which on (c)
missed the residual vibration along x) over the peak tip excursion against the reference: the converged trapezoidal step (``rho_inf=1``) at
dt = 0.25 ms (second order: 1600× below its error at 10 ms), or, where that blows up (case (d) at
N = 200), generalized-α with rho_inf 0.8 or 0.6 at the same step. Each reference is checked
against the explicit integrator (symplectic Euler at half its stability limit, code it does not
share) over the first 0.3 s (N = 50) or 0.05 s (N = 200). The error-controlled runs (case (c):
with the torque's switching times as ``breakpoints``) are compared with a fixed step run with
the same work (as many steps as the error-controlled run took, rejected ones included; for (c)
on the switching grid): the error control keeps its promise of "fewer steps than the fixed step
of the same error" where its error is below that fixed run's. (The fixed step of the same error
interpolated log-log between the fixed default-rho_inf runs at 10, 5 and 2.5 ms is printed too;
the interpolation is off by a few per cent, which is why the direct run decides.) The explicit integrator and MuJoCo
(Euler and implicitfast, at their largest stable step found by bisection) are timed on (a) and
(b) over a short span (their cost per step is constant), MuJoCo's error over the same span.
``pin.aba`` on the same model is timed in the same run, so the cost per step is also given in
raw-ABA units. For (d), the largest rise of the total energy over the energy the motion can use.

    python benchmarks/bench_dynamics.py [--quick] [--cases abcd] [--sizes 50,200] [--rtol-only]
    python benchmarks/bench_dynamics.py --cost      # only: cost per step, N = 200 over N = 50

``--rtol-only`` runs only what the error-controlled rows need (reference, the fixed default-rho_inf
runs, rtol = 1e-3 and 1e-4). ``--cost`` times the default step at dt = 10 ms on (b) at N = 50
and N = 200 in alternation (best of 5 rounds each), so that the ratio is measured under the same
load.

MuJoCo (``pip install mujoco``) is optional; without it its rows are skipped.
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

BEAM = fc.Beam.rectangular(length=0.5, width=0.08, thickness=0.001, youngs_modulus=200e9,
                           density=7850.0)
LATERAL = fc.Beam.rectangular(length=0.5, width=0.001, thickness=0.08, youngs_modulus=200e9,
                              density=7850.0)


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t


def aba_time(arm: fc.FlexModel) -> float:
    q, v, tau = arm.neutral(), np.zeros(arm.nv), np.zeros(arm.nv)
    best = math.inf
    for _ in range(5):
        t = time.perf_counter()
        for _ in range(200):
            pin.aba(arm.model, arm.data, q, v, tau)
        best = min(best, (time.perf_counter() - t) / 200)
    return best


def case(name: str, n: int):
    """(model, duration, simulate keyword arguments, the tip coordinate of the motion's plane
    (the single-coordinate error of the figures before 2026-12-15), link)."""
    if name == "c":
        link = fc.FlexibleLink(LATERAL, segments=n, plane="lateral",
                               hub=fc.Hub(inertia=5e-3, axis="z"))
        arm = fc.build(link)
        inertia = float(fc.chain.chain.planar_matrices(link, hub=True)[0][0, 0])
        tau0 = 4.0 * inertia * (math.pi / 2) / 1.0**2

        def torque(t, q, v):
            return tau0 if t < 0.5 else (-tau0 if t < 1.0 else 0.0)

        return arm, 2.0, dict(torque=torque, gravity=False), 1, link
    link = fc.FlexibleLink(BEAM, segments=n, tip_mass=0.2)
    arm = fc.build(link)
    if name == "a":
        q0 = arm.static_equilibrium(tip_force=(0.0, 0.0, -0.5)).q
        return arm, 2.0, dict(q0=q0), 2, link
    if name == "b":
        return arm, 6.0, dict(q0=np.zeros(n)), 2, link
    q0 = 1e-4 * np.random.default_rng(0).standard_normal(n)
    return arm, 3.0, dict(q0=q0), 2, link


#: Switching times of each case's inputs (given to the error-controlled runs as breakpoints).
BREAKS = {"c": (0.5, 1.0)}


def reference(arm, duration, kw):
    """The fine reference: the converged trapezoidal step at 0.25 ms; where that blows up (the
    undamped scheme on the random start at N = 200), generalized-α with rho_inf = 0.8, then 0.6,
    at the same step. Returns (trajectory, rho_inf used, wall s)."""
    for rho in (1.0, 0.8, 0.6):
        try:
            t = time.perf_counter()
            ref = arm.simulate(duration, dt=2.5e-4, rho_inf=rho, progress=False, **kw)
            return ref, rho, time.perf_counter() - t
        except fc.errors.SimulationError as exc:
            print(f"  (reference rho_inf={rho:g} at 0.25 ms blew up at t = {exc.time:.3g} s)")
    raise RuntimeError("no reference")


def explicit_check(arm, ref, kw, axis, span):
    """Tip RMS difference between the reference and the explicit integrator (symplectic Euler at
    half its stability limit: code the reference does not share) over the first ``span`` s,
    over the reference's peak tip excursion over the whole run."""
    ex, wall = timed(lambda: arm.simulate(span, progress=False, integrator="explicit", **kw))
    full = ref.tip_positions
    peak = np.linalg.norm(full - full[0], axis=1).max()
    inside = ref.times <= span * (1 + 1e-12)
    z = np.stack([np.interp(ref.times[inside], ex.times, ex.tip_positions[:, j])
                  for j in range(3)], axis=1)
    d = np.linalg.norm(ref.tip_positions[inside] - z, axis=1)
    return float(np.sqrt(np.mean(d**2)) / peak), wall


def equal_error_steps(fixed: list[tuple[int, float]], err: float) -> float:
    """Steps a fixed step needs for the error ``err``: log-log interpolation (or extrapolation
    with the two nearest) between the measured fixed-step runs (steps, error)."""
    pts = sorted(fixed)
    best = min(range(len(pts) - 1), key=lambda i: abs(math.log(pts[i][1] * pts[i + 1][1]) / 2
                                                       - math.log(err)))
    (n0, e0), (n1, e1) = pts[best], pts[best + 1]
    slope = math.log(n1 / n0) / math.log(e1 / e0)
    return n0 * (err / e0) ** slope


def same_work(arm, duration, kw, axis, ref, name, work: int):
    """A fixed default step with ``work`` steps (on the inputs' switching grid where they
    switch): (steps, tip RMS error over the peak (3-D), trajectory)."""
    if name in BREAKS:
        dt = 0.5 / math.ceil(work * 0.5 / duration)      # the switches at 0.5 s and 1 s
    else:
        dt = duration / work
    traj = arm.simulate(duration, dt=dt, progress=False, **kw)
    return traj.info.steps, rms(traj, ref), traj


def rms(traj: fc.Trajectory, ref: fc.Trajectory, axis: int | None = None) -> float:
    """Tip RMS error over the reference's peak tip excursion: RMS over the samples of
    |tip − tip_ref| (the 3-D distance) over max |tip_ref − tip_ref(0)|. With ``axis`` (0, 1, 2),
    the same on that coordinate alone (what the figures before 2026-12-15 used: on the slew (c)
    the y coordinate misses the residual vibration along x once the link points along y)."""
    cols = [0, 1, 2] if axis is None else [axis]
    full = ref.tip_positions[:, cols]
    z_ref = np.stack([np.interp(traj.times, ref.times, full[:, j]) for j in range(len(cols))],
                     axis=1)
    peak = np.linalg.norm(full - full[0], axis=1).max()
    dist = np.linalg.norm(traj.tip_positions[:, cols] - z_ref, axis=1)
    return float(np.sqrt(np.mean(dist**2)) / peak)


def mujoco_run(link, arm, kw, span, integrator: str, ref, axis, guess):
    if hasattr(mujoco, "set_mju_user_warning"):
        mujoco.set_mju_user_warning(lambda message: None)   # the bisection's unstable trials
    mj = mujoco.MjModel.from_xml_string(fc.to_mjcf(link, timestep=guess, integrator="Euler"))
    mj.opt.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{integrator.upper()}")
    md = mujoco.MjData(mj)
    bad = int(mujoco.mjtWarning.mjWARN_BADQACC)

    def stable(dt: float) -> bool:
        mj.opt.timestep = dt
        mujoco.mj_resetData(mj, md)
        md.qpos[:] = kw["q0"]
        mujoco.mj_step(mj, md, nstep=3000)
        return bool(md.warning[bad].number == 0 and np.isfinite(md.qpos).all()
                    and np.abs(md.qpos).max() < 1.0)

    lo, hi = guess / 4, guess * 4
    for _ in range(10):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    dt = 0.98 * lo
    mj.opt.timestep = dt
    mujoco.mj_resetData(mj, md)
    md.qpos[:] = kw["q0"]
    mujoco.mj_forward(mj, md)                       # positions of the start, not stale ones
    steps = int(span / dt)
    every = max(1, steps // 200)
    times, tips = [0.0], [md.xpos[-1].copy()]
    t0 = time.perf_counter()
    for k in range(0, steps - every + 1, every):
        mujoco.mj_step(mj, md, nstep=every)
        times.append(md.time)
        tips.append(md.xpos[-1].copy())
    wall = time.perf_counter() - t0
    # MuJoCo's last body is the last rigid piece (the payload is welded to it), whose origin is
    # not the tip point: compare the tip's displacement from its start instead.
    tips = np.array(tips) - tips[0] + ref.tip_positions[0]
    traj = fc.Trajectory(times=np.array(times), q=np.zeros((len(times), 1)),
                         v=np.zeros((len(times), 1)), tip_positions=tips)
    return dt, wall / (steps * dt), rms(traj, ref)


def cost_ratio(rounds: int = 5) -> None:
    """Wall time per step of the default implicit step (dt = 10 ms) on (b), N = 200 over N = 50,
    the two timed in alternation so that both see the same load (best of ``rounds`` each), with
    the raw ``pin.aba`` of each model timed in the same rounds; and the cost of the per-step
    energy check (the same runs with ``energy_tol=None``, timed in the same rounds)."""
    models = {n: case("b", n) for n in (50, 200)}
    best = {n: math.inf for n in models}
    bare = {n: math.inf for n in models}
    aba = {n: math.inf for n in models}
    iters = {}
    for _ in range(rounds):
        for n, (arm, duration, kw, _axis, _link) in models.items():
            traj, wall = timed(lambda: arm.simulate(duration, dt=0.01, progress=False, **kw))
            best[n] = min(best[n], wall / traj.info.steps)
            unchecked, wall = timed(lambda: arm.simulate(duration, dt=0.01, progress=False,
                                                         energy_tol=None, **kw))
            bare[n] = min(bare[n], wall / unchecked.info.steps)
            aba[n] = min(aba[n], aba_time(arm))
            iters[n] = traj.info.iterations_per_step
    for n in models:
        print(f"(b) N = {n}: {best[n] * 1e3:.3f} ms per step, {iters[n]:.2f} ABA calls per step, "
              f"raw pin.aba {aba[n] * 1e6:.1f} us, one step = {best[n] / aba[n]:.1f} raw ABA calls; "
              f"energy check: {best[n] / bare[n]:.3f}x the step without it "
              f"({(best[n] - bare[n]) / aba[n]:+.2f} raw ABA calls)")
    print(f"cost per step N = 200 over N = 50: {best[200] / best[50]:.2f}x "
          f"(raw pin.aba: {aba[200] / aba[50]:.2f}x)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="N = 50 only (smoke test)")
    parser.add_argument("--cases", default="abcd", help="which of the cases a, b, c, d to run")
    parser.add_argument("--sizes", default="50,200", help="comma-separated N")
    parser.add_argument("--rtol-only", action="store_true",
                        help="only the reference, the fixed default-rho_inf runs and the rtol runs")
    parser.add_argument("--cost", action="store_true",
                        help="only the cost per step on (b), N = 200 over N = 50")
    args = parser.parse_args()
    if args.cost:
        cost_ratio()
        return
    sizes = (50,) if args.quick else tuple(int(x) for x in args.sizes.split(","))
    print(f"flexchain {fc.__version__}, pin {pin.__version__}, "
          f"mujoco {getattr(mujoco, '__version__', 'not installed')}, "
          f"Python {platform.python_version()}, {platform.machine()}")
    print("columns: wall s per simulated s | ratio to implicit 10 ms | steps (rejected) | "
          "ABA calls/step | tip RMS error / peak tip excursion")
    per_step: dict[int, float] = {}
    for n in sizes:
        for name in args.cases:
            arm, duration, kw, axis, link = case(name, n)
            t_aba = aba_time(arm)
            print(f"\n({name}) N = {n}, {duration:g} s")
            ref, ref_rho, t_ref = reference(arm, duration, kw)
            span = 0.3 if n <= 50 else 0.05
            check, t_check = (math.nan, 0.0) if args.rtol_only else explicit_check(
                arm, ref, kw, axis, span)
            print(f"  reference rho_inf={ref_rho:g} at 0.25 ms ({t_ref:.1f} s wall); raw pin.aba "
                  f"{t_aba * 1e6:.1f} us; reference vs explicit (half its limit) over the first "
                  f"{span:g} s: {100 * check:.4f} % ({t_check:.1f} s wall)")
            default = f"implicit rho={fc.analysis.simulate.DEFAULT_RHO_INF:g} "       # the default step's rows
            runs = [(default + "10ms", dict(dt=0.01)),
                    (default + "5ms", dict(dt=0.005)),
                    (default + "2.5ms", dict(dt=0.0025)),
                    # the default before the energy check (see RESULTS.md, Dynamics)
                    ("implicit rho=0.6 10ms*", dict(dt=0.01, rho_inf=0.6)),
                    ("implicit rho=1 10ms", dict(dt=0.01, rho_inf=1.0)),
                    ("implicit rho=1 5ms", dict(dt=0.005, rho_inf=1.0)),
                    ("implicit rho=0.8 10ms", dict(dt=0.01, rho_inf=0.8)),
                    ("implicit rtol=1e-3", dict(dt=0.01, rtol=1e-3,
                                                breakpoints=BREAKS.get(name))),
                    ("implicit rtol=1e-4", dict(dt=0.01, rtol=1e-4,
                                                breakpoints=BREAKS.get(name))),
                    ("newmark 10ms", dict(dt=0.01, integrator="newmark"))]
            base = None
            fixed: list[tuple[int, float]] = []
            for label, opts in runs:
                if label.startswith("newmark") and n > 50 and name != "a":
                    continue
                if args.rtol_only and not (label.startswith(default)
                                           or "rtol" in opts):
                    continue
                try:
                    traj, wall = timed(lambda: arm.simulate(duration, progress=False, **kw,
                                                            **opts))
                except fc.errors.SimulationError as exc:
                    print(f"  {label:<24} FAILED at t = {exc.time:.3g} s")
                    continue
                per_sec = wall / duration
                base = base or per_sec
                info = traj.info
                steps = info.steps or 0
                rej = f" ({info.rejected})" if info.rejected is not None else ""
                calls = ((info.iterations or 0) + (info.newton_iterations or 0)) / max(steps, 1)
                extra = ""
                if name == "d":
                    e = np.array([sum(arm.energy(q, v)) for q, v in zip(traj.q, traj.v)])
                    sag = arm.static_equilibrium()
                    usable = e[0] - sum(arm.energy(sag.q, np.zeros(n)))
                    extra = f"  energy rise {100 * (e.max() - e[0]) / usable:+.2f} % of usable"
                err = rms(traj, ref)
                if label.startswith(default):
                    fixed.append((steps, err))
                if "rtol" in opts and len(fixed) >= 2:
                    same = equal_error_steps(fixed, err)
                    work = steps + info.rejected
                    direct = same_work(arm, duration, kw, axis, ref, name, work)
                    extra += (f"  x rtol {err / opts['rtol']:.2f}; fixed step of the same work "
                              f"({direct[0]} steps): {100 * direct[1]:.4f} %, its error over "
                              f"this one's {direct[1] / err:.3f}; interpolated fixed step of "
                              f"the same error: {same:.0f} steps (adaptive/fixed "
                              f"{steps / same:.2f}, with rejected {work / same:.2f})")
                if label == default + "10ms" and name == "b":
                    per_step[n] = wall / steps
                    extra = (f"  cost/step = {wall / steps / t_aba:.1f} raw ABA calls, "
                             f"fallbacks {info.fallbacks}, cuts {info.cuts}")
                print(f"  {label:<24} {per_sec:10.4g} {per_sec / base:8.2f}x "
                      f"{steps:>6}{rej:<8} {calls:5.2f} {100 * err:9.4f} %"
                      + extra)
            if name in "ab" and not args.rtol_only:
                crit = arm.critical_time_step()
                span = min(duration, 2000 * crit)
                ref_span = ref
                short, wall = timed(lambda: arm.simulate(span, dt=0.98 * crit, progress=False,
                                                         integrator="explicit", **kw))
                print(f"  {'explicit 0.98 crit':<24} {wall / span:10.4g} {wall / span / base:8.2f}x"
                      f"   dt = {0.98 * crit:.3g} s (timed over {span:.3g} s)")
                if mujoco is not None:
                    for integ in ("euler", "implicitfast"):
                        dt, per_sec, err = mujoco_run(link, arm, kw, min(duration, 4000 * crit),
                                                      integ, ref_span, axis, crit)
                        print(f"  {'mujoco ' + integ:<24} {per_sec:10.4g} {per_sec / base:8.2f}x"
                              f"   dt = {dt:.3g} s, tip RMS error over the span "
                              f"{100 * err:.4f} % (of the whole run's peak)")
    if len(per_step) == 2:
        print(f"\nimplicit cost per step on (b), N = 200 over N = 50: "
              f"{per_step[200] / per_step[50]:.2f}x")


if __name__ == "__main__":
    main()
