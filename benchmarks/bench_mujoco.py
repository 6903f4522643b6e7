"""flexchain against MuJoCo on the exported model: 1 s of the paper arm at a stated tip accuracy.

The seed paper's arm (500 × 80 × 1 mm steel, 0.2 kg payload, undamped) at N ∈ {10, 50, 200},
exported with ``flexchain.export.mjcf_model`` (same joints, springs, masses and inertias), in two runs:

(a) free vibration: released at rest from the equilibrium under gravity plus 0.5 N down at the
    tip, under gravity (oscillation about the gravity equilibrium);
(b) straight release: the straight arm released at rest under gravity (a large swing).

Common reference (computed once per case, before anything is timed): flexchain's converged
trapezoidal step (``rho_inf=1``) at ``REF_DT`` = 0.1 ms over the whole second; its own error is
estimated against the same scheme at 2 × REF_DT (second order: about a third of that difference),
and it is checked against code it does not share, MuJoCo RK4 at half its stability limit
2√2/ω_max, over 0.1 s (N <= 50) or the short span below (larger N).

MuJoCo runs with each of its integrators (Euler, implicitfast, implicit, RK4) at its largest
stable step: ``limit``, a bisection between 0.9 and 1.1 × the theoretical limit (2/ω_max; RK4:
2√2/ω_max, its bound on the imaginary axis; ω_max from flexchain's model), 6 halvings (0.3 %
resolution) on ``BISECT_STEPS``-step runs, then lowered by 5 % until the timed run is finite,
bounded and meets the target (a step just above the bound grows the fastest mode slowly, by a
factor 1 + O(ε) per step for RK4 at ε above it, which a short bisection run does not see).
For N <= 50 every run covers 1 s. For larger N, where MuJoCo needs ~750 000 steps of 0.6–6.4 ms
each for one second (its step is stability-bound at ~1.3 µs whatever the integrator, its
springs being explicit), MuJoCo's runs cover only ``--short-span`` (10 ms): their wall time is
reported per simulated second (the cost per step does not change along the run), their tip
error is over that span only.

flexchain's default integrator (generalized-α, ``rho_inf`` 0.6) always covers the full second: at
the largest fixed step of 10, 5, 2, 1 ms and the largest rtol of 1e-2, 3e-3, 1e-3, 3e-4 (output
every 1 ms) whose tip error meets the target; its wall time is the best of 3 runs.

Tip error: the largest distance to the reference over the run, sampled every 1 ms (0.1 ms on the
short span; flexchain's fixed-step runs at their steps, every 10 ms at dt = 10 ms), in mm and as
a fraction of the peak tip excursion of the reference over the second. Target: 1 % of the peak
excursion. Ratios: wall time per simulated second over that of flexchain's fixed-step run, all
measured in the same run (the machine is shared: absolute times are noisy).

    python benchmarks/bench_mujoco.py [--sizes 10 50 200] [--short-span 0.01]

``--timestep-table`` prints instead what a MuJoCo step of 1 or 2 ms costs the paper link
(N = 50) and the two-link arm (examples/two_link_arm.toml, N = 20 + 20), whose explicit spring
limits are 20 µs and 4.6 µs, for the three ways to make the export stable at that step:

* ``discrete``: every segment kept, MuJoCo's discrete integrator (implicit in the springs), what
  ``fc.to_mjcf(..., timestep=h)`` picks;
* ``fewer N``: the largest N at which implicitfast is stable with half its explicit limit as
  margin (the same physics at lower N: the first frequency converges as O(1/N²));
* ``armature``: every elastic joint of the full chain given the armature (kg·m²) that brings
  2/ω_max to 2h (inertia added to every mode).

Columns: N; first and second frequency of MuJoCo's linearized step (``mjd_transitionFD`` about
q = 0, no gravity: measured, not predicted) against flexchain's full-N modes (actuated joints
free); the damping ratio the step gives the first mode; the static tip sag under gravity
against flexchain's at full N (the MJCF's static equilibrium is flexchain's statics of the
exported chain); 10 s straight release under gravity: stable (no non-finite state, no MuJoCo
warning); MuJoCo's wall time per simulated second.

    python benchmarks/bench_mujoco.py --timestep-table
"""

from __future__ import annotations

import argparse
import math
import platform
import time
import warnings
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

import flexchain as fc

try:
    import mujoco
except ImportError:  # pragma: no cover
    raise SystemExit("this benchmark needs MuJoCo: pip install mujoco") from None

SAMPLE = 1e-3          # s, tip sampling
TARGET = 0.01          # tip error / peak excursion
REF_DT = 1e-4          # s, step of the common reference (trapezoidal)
STEPS = (1e-2, 5e-3, 2e-3, 1e-3)
RTOLS = (1e-2, 3e-3, 1e-3, 3e-4)
MJ_INTEGRATORS = ("Euler", "implicitfast", "implicit", "RK4")
BISECT_STEPS = 2000
FULL_SPAN_UP_TO = 50   # largest N whose MuJoCo runs cover the full second
RK4_LIMIT = 2 * math.sqrt(2)  # RK4's stability bound on the imaginary axis, × 1/ω


@dataclass
class Run:
    """One row: a method's step (s), wall time per simulated second (s), tip error (m)."""

    name: str
    step: float
    span: float
    wall: float
    err: float
    limit: float = math.nan
    note: str = ""


def _bad(d) -> int:
    """How many times MuJoCo found a non-finite or huge acceleration or velocity (and reset)."""
    return sum(int(d.warning[int(w)].number) for w in (mujoco.mjtWarning.mjWARN_BADQACC,
                                                        mujoco.mjtWarning.mjWARN_BADQVEL,
                                                        mujoco.mjtWarning.mjWARN_BADQPOS))


def mj_run(m, q0: np.ndarray, dt: float, duration: float, sample: float
           ) -> tuple[float, np.ndarray, np.ndarray, float]:
    """(wall s, sample times s, tip positions m, largest |q| rad) of MuJoCo from q0 at rest.

    ``mj_step(nstep=...)`` between samples: one Python call per sample, not per step.
    """
    d = mujoco.MjData(m)
    m.opt.timestep = dt
    d.qpos[:] = q0
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tip")
    chunk = max(1, int(round(sample / dt)))
    n = int(math.ceil(duration / (chunk * dt) - 1e-9))
    times, tips = np.zeros(n + 1), np.zeros((n + 1, 3))
    mujoco.mj_kinematics(m, d)
    tips[0] = d.site_xpos[site]
    qmax = float(np.abs(q0).max())
    finite = True
    start = time.perf_counter()
    for k in range(1, n + 1):
        mujoco.mj_step(m, d, nstep=chunk)
        mujoco.mj_kinematics(m, d)
        times[k], tips[k] = d.time, d.site_xpos[site]
        qmax = max(qmax, float(np.abs(d.qpos).max()))
        finite = finite and bool(np.isfinite(d.qpos).all())
    wall = time.perf_counter() - start
    if _bad(d) or not finite or not np.isfinite(tips).all():
        tips[:] = np.nan
        qmax = math.inf
    return wall, times, tips, qmax


def mj_limit(m, q0: np.ndarray, theory: float) -> float:
    """Largest stable step, s: bisection in [0.9, 1.1] × ``theory`` on BISECT_STEPS-step runs."""
    def stable(dt: float) -> bool:
        d = mujoco.MjData(m)
        m.opt.timestep = dt
        d.qpos[:] = q0
        mujoco.mj_step(m, d, nstep=BISECT_STEPS)
        # MuJoCo resets a blown-up state to qpos0 and goes on: count its warnings
        return bool(_bad(d) == 0 and np.isfinite(d.qpos).all() and np.abs(d.qpos).max() < 3.0)

    lo, hi = 0.9 * theory, 1.1 * theory
    while not stable(lo):
        lo, hi = lo / 2, lo
    while stable(hi):
        lo, hi = hi, hi * 2
    for _ in range(6):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


def error(times: np.ndarray, tips: np.ndarray, ref_t: np.ndarray, ref: np.ndarray) -> float:
    """Largest tip distance to the reference over the run, m (inf for a failed run)."""
    if not np.isfinite(tips).all():
        return math.inf
    ref_i = np.column_stack([np.interp(times, ref_t, ref[:, i]) for i in range(3)])
    return float(np.linalg.norm(tips - ref_i, axis=1).max())


def flexchain_run(arm: fc.FlexModel, q0: np.ndarray, ref_t: np.ndarray, ref: np.ndarray,
                  repeats: int = 3, **options: float) -> tuple[float, float]:
    """(best wall time of ``repeats`` 1-s runs s, tip error m) of the default integrator."""
    best, err = math.inf, math.inf
    for _ in range(repeats):
        try:
            start = time.perf_counter()
            traj = arm.simulate(1.0, q0=q0, integrator="implicit", progress=False, **options)
            best = min(best, time.perf_counter() - start)
        except fc.errors.SimulationError:
            return math.nan, math.inf
        err = error(traj.times, traj.tip_positions, ref_t, ref)
    return best, err


def case_rows(n: int, link: fc.FlexibleLink, arm: fc.FlexModel, models: dict[str, object],
              q0: np.ndarray, short_span: float) -> tuple[list[Run], float, str]:
    """The rows of one case, its peak tip excursion (m) and a line about the reference."""
    omega = 2.0 / arm.critical_time_step()
    start = time.perf_counter()
    ref_traj = arm.simulate(1.0, dt=REF_DT, q0=q0, integrator="implicit", rho_inf=1.0,
                            progress=False)
    ref_t, ref = ref_traj.times, ref_traj.tip_positions
    coarse = arm.simulate(1.0, dt=2 * REF_DT, q0=q0, integrator="implicit", rho_inf=1.0,
                          progress=False)
    peak = float(np.linalg.norm(ref - ref[0], axis=1).max())
    self_err = error(coarse.times, coarse.tip_positions, ref_t, ref) / 3.0
    full = n <= FULL_SPAN_UP_TO
    span = 1.0 if full else short_span
    check_span = 0.1 if full else short_span
    m_rk4 = models["RK4"]
    _, ct, ctips, _ = mj_run(m_rk4, q0, 0.5 * RK4_LIMIT / omega, check_span,
                             SAMPLE if full else SAMPLE / 10)
    check = error(ct, ctips, ref_t, ref)
    ref_line = (f"reference (trapezoidal, {REF_DT * 1e3:g} ms, {time.perf_counter() - start:.1f} s "
                f"to build and check): own error ~{self_err / peak:.1e} of the peak; "
                f"MuJoCo RK4 at half its limit over the first {check_span:g} s differs by "
                f"{check * 1e3:.3g} mm ({check / peak:.1e} of the peak)")
    rows: list[Run] = []
    for dt in STEPS:
        wall, err = flexchain_run(arm, q0, ref_t, ref, dt=dt)
        if err <= TARGET * peak or dt == STEPS[-1]:
            rows.append(Run(f"flexchain dt={dt * 1e3:g} ms", dt, 1.0, wall, err))
            break
    for rtol in RTOLS:
        wall, err = flexchain_run(arm, q0, ref_t, ref, dt=SAMPLE, rtol=rtol)
        if err <= TARGET * peak or rtol == RTOLS[-1]:
            rows.append(Run(f"flexchain rtol={rtol:g}", math.nan, 1.0, wall, err))
            break
    for integ in MJ_INTEGRATORS:
        m = models[integ]
        theory = (RK4_LIMIT if integ == "RK4" else 2.0) / omega
        t0 = time.perf_counter()
        limit = mj_limit(m, q0, theory)
        bisect = time.perf_counter() - t0
        dt = limit
        for _ in range(20):
            wall, t, tips, qmax = mj_run(m, q0, dt, span, SAMPLE if full else SAMPLE / 10)
            err = error(t, tips, ref_t, ref)
            if err <= TARGET * peak and qmax <= 1.5 * float(np.abs(ref_traj.q).max()) + 0.05:
                break
            dt *= 0.95
        else:
            raise RuntimeError(f"no MuJoCo {integ} step meets the target")
        rows.append(Run(f"mujoco {integ}", dt, span, wall / span, err, limit,
                        f"limit {limit / theory:.3f} x theory, bisection {bisect:.0f} s"))
    return rows, peak, ref_line


def _with_segments(spec, n: int):
    """The link or arm ``spec`` with ``n`` segments per flexible link."""
    import dataclasses

    if isinstance(spec, fc.FlexibleLink):
        return dataclasses.replace(spec, segments=n)
    return dataclasses.replace(spec, parts=tuple(
        dataclasses.replace(p, segments=n) if isinstance(p, fc.FlexibleLink) else p
        for p in spec.parts))


def _mj_modes(m, h: float) -> np.ndarray:
    """(frequency Hz, damping ratio) of the two lowest oscillating modes of MuJoCo's step."""
    m.opt.timestep = h
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    a = np.zeros((2 * m.nv, 2 * m.nv))
    mujoco.mjd_transitionFD(m, d, 1e-7, True, a, None, None, None)
    s = np.log(np.linalg.eigvals(a).astype(complex)) / h
    s = s[s.imag > 1e-3]
    s = s[np.argsort(np.abs(s))][:2]
    return np.column_stack([np.abs(s) / (2 * math.pi), -s.real / np.abs(s)])


def _mj_release(m, h: float) -> tuple[bool, float]:
    """(stable over 10 s, wall s per simulated s) of MuJoCo's model ``m`` released straight."""
    m.opt.timestep = h
    d = mujoco.MjData(m)
    start = time.perf_counter()
    mujoco.mj_step(m, d, nstep=int(round(10.0 / h)))
    wall = (time.perf_counter() - start) / 10.0
    stable = _bad(d) == 0 and bool(np.isfinite(d.qpos).all())
    return stable, wall


def _sag(fm: fc.FlexModel) -> float:
    """flexchain's static tip sag under gravity, the motors held, m."""
    eq = fm.static_equilibrium(gravity=True)
    return float(np.linalg.norm(np.asarray(eq.tip_position)
                                - np.asarray(fm.static_equilibrium(gravity=False).tip_position)))


def timestep_table() -> None:
    """The cost of a 1 or 2 ms MuJoCo step, three ways (see the module's docstring)."""
    import dataclasses

    from flexchain.export.mjcf import mjcf_spec
    from flexchain.export.source import as_tree
    from flexchain.io.spec import load_spec

    mujoco.set_mju_user_warning(lambda message: None)
    root = __import__("pathlib").Path(__file__).resolve().parents[1] / "examples"
    cases = {"paper link": load_spec(root / "paper_arm.toml"),
             "two-link arm": load_spec(root / "two_link_arm.toml")}
    print(f"flexchain {fc.__version__}, mujoco {mujoco.__version__}, Python "
          f"{platform.python_version()}")
    for case, spec in cases.items():
        full = fc.build(spec)
        n_full = (spec.segments if isinstance(spec, fc.FlexibleLink)
                  else max(p.segments for p in spec.parts if isinstance(p, fc.FlexibleLink)))
        modes = np.asarray(full.modes(6, actuated="free", gravity=False).frequencies)
        modes = modes[modes > 1e-6 * modes.max()][:2]
        sag_full = _sag(full)
        tree_full = as_tree(spec)
        print(f"\n{case}: N = {n_full}, explicit limit "
              f"{tree_full.critical_time_step()[0]:.3g} s, flexchain modes {modes[0]:.5g}, "
              f"{modes[1]:.5g} Hz, sag {sag_full * 1e3:.3f} mm")
        print(f"  {'h ms':>5} {'option':<10} {'N':>3} {'f1 err':>8} {'f2 err':>8} "
              f"{'zeta1':>7} {'sag err':>8} {'10 s':>6} {'wall s/s':>9}")
        for h in (1e-3, 2e-3):
            rows = []
            m = mjcf_spec(spec, timestep=h).compile()
            rows.append(("discrete", n_full, m, 0.0))
            n = n_full
            while n > 1 and as_tree(_with_segments(spec, n)).critical_time_step()[0] < 2 * h:
                n -= 1
            small = _with_segments(spec, n)
            m = mjcf_spec(small, timestep=h, integrator="implicitfast").compile()
            rows.append(("fewer N", n, m, _sag(fc.build(small)) / sag_full - 1.0))
            lo, hi = 0.0, 1.0

            def limit(a: float, tree=tree_full) -> float:
                arm = {j.name: (a if j.role == "elastic" else tree.armature[j.name])
                       for j in tree.movable}
                return dataclasses.replace(tree, armature=arm).critical_time_step()[0]
            while limit(hi) < 2 * h:
                hi *= 10
            for _ in range(40):
                mid = 0.5 * (lo + hi)
                lo, hi = (lo, mid) if limit(mid) >= 2 * h else (mid, hi)
            with warnings.catch_warnings():   # unstable until the armature is added below
                warnings.simplefilter("ignore", fc.errors.UnstableStepWarning)
                m = mjcf_spec(spec, timestep=h, integrator="implicitfast").compile()
            for j in tree_full.movable:
                if j.role == "elastic":
                    m.dof_armature[m.jnt_dofadr[mujoco.mj_name2id(
                        m, mujoco.mjtObj.mjOBJ_JOINT, j.name)]] = hi
            rows.append(("armature", n_full, m, 0.0))
            for name, n_used, model, sag_err in rows:
                fz = _mj_modes(model, h)
                stable, wall = _mj_release(model, h)
                err = fz[:, 0] / modes - 1.0
                print(f"  {h * 1e3:5g} {name:<10} {n_used:>3} {err[0]:>+8.2%} {err[1]:>+8.2%} "
                      f"{fz[0, 1]:>7.4f} {sag_err:>+8.2%} {'ok' if stable else 'NaN':>6} "
                      f"{wall:>9.3g}" + (f"  (armature {hi:.3g} kg m^2 per joint)"
                                         if name == "armature" else ""), flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10, 50, 200])
    parser.add_argument("--short-span", type=float, default=0.01,
                        help=f"simulated span of MuJoCo's runs for N > {FULL_SPAN_UP_TO}, s")
    parser.add_argument("--timestep-table", action="store_true",
                        help="the cost of a 1 or 2 ms MuJoCo step, three ways, and stop")
    args = parser.parse_args()
    if args.timestep_table:
        timestep_table()
        return
    # the bisection's unstable trials would print (and log to MUJOCO_LOG.TXT) MuJoCo warnings;
    # they are counted in MjData.warning, which mj_run and mj_limit read
    mujoco.set_mju_user_warning(lambda message: None)
    beam = fc.Beam.rectangular(length=0.5, width=0.08, thickness=0.001,
                               youngs_modulus=200e9, density=7850.0)
    print(f"flexchain {fc.__version__}, pin {pin.__version__}, mujoco {mujoco.__version__}, "
          f"numpy {np.__version__}, Python {platform.python_version()}, {platform.machine()}")
    print(f"target: tip error <= {TARGET:.0%} of the peak tip excursion over 1 s; wall: s per "
          "simulated second; ratio: over flexchain's fixed-step row")
    for n in args.sizes:
        link = fc.FlexibleLink(beam, segments=n, tip_mass=0.2)
        arm = fc.build(link)
        models = {integ: fc.export.mjcf_model(link, integrator=integ) for integ in MJ_INTEGRATORS}
        cases = {"free vibration": arm.static_equilibrium(tip_force=(0.0, 0.0, -0.5)).q,
                 "straight release": np.zeros(arm.nv)}
        for case, q0 in cases.items():
            rows, peak, ref_line = case_rows(n, link, arm, models, q0, args.short_span)
            base = rows[0].wall
            print(f"\nN = {n}, {case}: peak tip excursion {peak * 1e3:.2f} mm; 2/omega_max = "
                  f"{arm.critical_time_step():.4g} s")
            print(f"  {ref_line}")
            print(f"  {'method':<24} {'step s':>10} {'span s':>7} {'wall s':>10} {'ratio':>9} "
                  f"{'tip err mm':>11} {'err/peak':>9}")
            for r in rows:
                ok = "" if r.err <= TARGET * peak else "  (misses target)"
                step = "" if math.isnan(r.step) else f"{r.step:.4g}"
                note = f"  [{r.note}]" if r.note else ""
                print(f"  {r.name:<24} {step:>10} {r.span:>7g} {r.wall:>10.4g} "
                      f"{r.wall / base:>9.3g} {r.err * 1e3:>11.4g} {r.err / peak:>9.2e}{ok}{note}",
                      flush=True)


if __name__ == "__main__":
    main()
