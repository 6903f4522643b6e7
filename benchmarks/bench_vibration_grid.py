"""flexchain's ``simulate`` against the independent reference on the vibration grid.

For each case of :mod:`dynamics_grid` and N, the link is written to a URDF, loaded with
``fc.load`` and simulated through the public API only, in four settings: the default (fixed step
T1/60), ``rtol=1e-3``, ``rtol=1e-4`` (both with the inputs' jump times as ``breakpoints``) and
``dt=0.01``; where the default refuses a rough start, also with ``rough_start="remove"`` (at
the default step and at ``rtol=1e-4``). Each run is scored on its own output times against
the reference interpolated there (:mod:`vibration_metrics` defines the metrics):

* ``elastic %``: RMS of the deflection error over the RMS of the reference's deflection (about
  the gravity equilibrium where the case has one);
* ``resid amp %``: signed error of the residual amplitude (max |d - d_eq| after the move), both
  sampled on the run's times;
* ``E ratio``: mean residual elastic energy of the run over the reference's (on its 0.25 ms grid);
* ``tip %``: the older metric, RMS tip error over the peak tip excursion;
* ``steps`` (``traj.info.steps``) and the wall time of the run.

A run that raises is recorded with its exception. Usage::

    python benchmarks/bench_vibration_grid.py -N 30 50 --out benchmarks/vibration_grid.md
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import tempfile
import time
import traceback
import warnings
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))
import dynamics_grid as grid  # noqa: E402
import vibration_metrics as vm  # noqa: E402

import flexchain as fc  # noqa: E402

#: The integrator benched (``--integrator``) joins each setting's options.
SETTINGS = {"default": {}, "rtol=1e-3": {"rtol": 1e-3}, "rtol=1e-4": {"rtol": 1e-4},
            "dt=10ms": {"dt": 0.01}}
#: Run too where the default refused a rough start: the run that accepts the ringing's removal.
REMOVE = {"remove": {"rough_start": "remove"},
          "remove, rtol=1e-4": {"rough_start": "remove", "rtol": 1e-4}}
INTEGRATOR = {"integrator": "sdirk"}


def warning_label(w: warnings.WarningMessage) -> str | None:
    """How the table names a warning of a run: "step" (a given dt too long for the first
    mode), "rough start" (the start's energy in modes the step does not resolve), "damped"
    (the steps removed energy no damper took), "input jump" (a plain input function that
    jumps inside a step); None for any other."""
    name = w.category.__name__
    if name == "UnresolvedModeWarning":
        text = str(w.message)
        if "the start puts" in text:
            return "rough start"
        return "damped" if "beyond the dampers' share" in text else "step"
    return "input jump" if name == "InputSwitchWarning" else None


def error_label(exc: Exception) -> str:
    """How the table names a run's error: "rough start (push p %)" (a start refused for the
    push its ringing gives the modes below, p its estimate), "input pulse" (a plain input whose jump
    inside a step can miss most of its impulse); else the exception's first 120 characters."""
    text = str(exc)
    push = re.search(r"(about [0-9.e+-]+ %|all) of those modes' motion", text)
    if "the start puts" in text and push:
        return f"rough start (push {push.group(1).removeprefix('about ')})"
    if "changes inside the step" in text:
        return "input pulse"
    return f"{type(exc).__name__}: {text.splitlines()[0][:120]}"


def band(solved: grid.Solved, t: np.ndarray, q: np.ndarray, v: np.ndarray, d_eq: np.ndarray,
         width: float) -> tuple[float, float]:
    """(elastic RMS error %, residual amplitude error %) of the run's deflection against the
    reference's, both low-passed the same way: for a clamped link, q projected on its linear
    modes (about the equilibrium, gravity's stiffness included) that the default step
    ``width`` resolves, 10 steps per period or more (ω < 2π/(10·width): the band flexchain's
    rough-start warning names);
    for a link on a hub (a large rigid motion), the deflection's moving average over ``width``
    s on the reference's 0.25 ms grid (the run's q by its cubic Hermite interpolant from
    (q, v))."""
    ref, case, chain = solved.ref, solved.case, solved.chain
    if not len(chain.rigid):       # a clamped link: the modes of 10 steps per period or more
        about = solved.q_eq if solved.q_eq is not None else chain.q_ref
        w_cut = 2.0 * np.pi / (10.0 * width)
        g = case.gravity
        low = vm.deflection(chain, vm.modal_lowpass(chain, q, about, w_cut, g))
        low_ref = vm.deflection(chain, vm.modal_lowpass(chain, ref.at(t)[0], about, w_cut, g))
        amp, _ = vm.residual(t, low, d_eq, case.residual_from)
        amp_ref, _ = vm.residual(t, low_ref, d_eq, case.residual_from)
        return (100 * vm.rms(low - low_ref) / vm.rms(low_ref - d_eq),
                100 * (amp - amp_ref) / amp_ref)
    fine = ref.times[(ref.times >= t[0]) & (ref.times <= t[-1])]
    d_run = vm.deflection(chain, vm.hermite_resample(t, q, v, fine))
    d_ref = vm.deflection(chain, ref.at(fine)[0])
    low, low_ref = (vm.moving_average(fine, x, width, t) for x in (d_run, d_ref))
    amp, _ = vm.residual(t, low, d_eq, case.residual_from)
    amp_ref, _ = vm.residual(t, low_ref, d_eq, case.residual_from)
    return (100 * vm.rms(low - low_ref) / vm.rms(low_ref - d_eq),
            100 * (amp - amp_ref) / amp_ref)


def run_setting(solved: grid.Solved, model: fc.FlexModel, setting: str,
                width: float | None = None) -> dict:
    """One simulate call, scored (also in the band below 1/``width`` if given, s); or the
    error it raised. ``aba`` counts the raw pin.aba calls of the run."""
    case, chain, ref = solved.case, solved.chain, solved.ref
    kw = {**INTEGRATOR, **{**SETTINGS, **REMOVE}[setting]}
    if "rtol" in kw and case.breakpoints:
        kw["breakpoints"] = list(case.breakpoints)
    hub = case.hub_torque(chain)
    if hub is not None:
        kw["torque"] = lambda t, q, v: hub(t)
    if case.hammer:
        kw["tip_force"] = lambda t, q, v: grid.pulse(t)
    counter = Counting()
    model.algorithms = counter
    start = time.perf_counter()
    try:
        with warnings.catch_warnings(record=True) as seen:
            warnings.simplefilter("always")
            traj = model.simulate(case.duration, q0=solved.q0, v0=np.zeros(chain.nv),
                                  gravity=case.gravity, progress=False, **kw)
    except Exception as exc:  # noqa: BLE001 - every failure is a result here
        return {"error": error_label(exc), "wall": time.perf_counter() - start}
    finally:
        model.algorithms = pin
    warned = sorted({warning_label(w) for w in seen} - {None})
    wall = time.perf_counter() - start
    t, q, v = traj.times, traj.q, traj.v
    q_ref, v_ref = ref.at(t)
    d_eq = (vm.deflection(chain, solved.q_eq[None])[0] if solved.q_eq is not None
            else np.zeros(3))
    d, d_ref = vm.deflection(chain, q), vm.deflection(chain, q_ref)
    amp, _ = vm.residual(t, d, d_eq, case.residual_from)
    amp_ref, _ = vm.residual(t, d_ref, d_eq, case.residual_from)
    win, win_ref = t >= case.residual_from - 1e-12, ref.times >= case.residual_from - 1e-12
    energy = vm.elastic_energy(chain, q[win], v[win], case.gravity, solved.q_eq).mean()
    energy_ref = vm.elastic_energy(chain, ref.q[win_ref], ref.v[win_ref], case.gravity,
                                   solved.q_eq).mean()
    tip, tip_ref = vm.tip_positions(chain, q), vm.tip_positions(chain, q_ref)
    extra = {}
    if width is not None:
        extra["elastic_band"], extra["resid_band"] = band(solved, t, q, v, d_eq, width)
    return {**extra, "aba": counter.calls["aba"], "warned": ", ".join(warned),
        "elastic": 100 * vm.rms(d - d_ref) / vm.rms(d_ref - d_eq),
        "resid_amp": 100 * (amp - amp_ref) / amp_ref,
        "energy_ratio": energy / energy_ref,
        "tip": 100 * vm.tip_error_over_peak(tip, tip_ref),
        "steps": int(traj.info.steps), "removed": traj.info.energy_removed,
        "wall": wall,
        "samples": len(t),
        "tip_check": float(np.max(np.abs(tip - traj.tip_positions))),
    }


class Counting:
    """Pinocchio's module with every call counted by name (a model's ``algorithms``)."""

    def __init__(self) -> None:
        self.calls: Counter[str] = Counter()

    def __getattr__(self, name: str) -> Any:
        f = getattr(pin, name)
        if not callable(f):
            return f

        def counted(*args: Any, **kw: Any) -> Any:
            self.calls[name] += 1
            return f(*args, **kw)
        return counted


def _row(rec: dict) -> str:
    head = f"| {rec['case']} | {rec['N']} | {rec['setting']} "
    if "error" in rec:
        return head + f"| raised: {rec['error']} | | | | | | | | | {rec['wall']:.2f} |"
    aba = rec.get("aba")
    per = "" if aba is None else f"{aba / max(rec['steps'], 1):.2f}"
    band = ("| | " if "elastic_band" not in rec
            else f"| {rec['elastic_band']:.2f} | {rec['resid_band']:+.2f} ")
    return head + (f"| {rec['elastic']:.2f} | {rec['resid_amp']:+.2f} " + band
                   + f"| {rec['energy_ratio']:.4f} | {rec['tip']:.3f} | {rec['steps']} "
                   f"| {'' if aba is None else aba} | {per} | {rec['wall']:.2f} "
                   f"| {rec.get('warned', '')} |")


def bench(name: str, n: int, lowpass: bool = False) -> dict:
    """All settings of one case at N, with the reference's cost; with ``lowpass`` also scored
    in the band the default step resolves (:func:`band`)."""
    solved = grid.solve(name, n)
    ref, case = solved.ref, solved.case
    cost = {"method": ref.method, "rtol": case.rtol, "atol": case.atol,
            "aba_calls": ref.aba_calls, "wall": ref.wall}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"{name}_{n}.urdf"
        fc.write_urdf(case.link(n), path)
        model = fc.load(path)
    width = default_step(model, case.duration) if lowpass else None
    records = []
    for setting in SETTINGS:
        try:
            r = run_setting(solved, model, setting, width)
        except Exception:  # noqa: BLE001
            last = traceback.format_exc(limit=1).splitlines()[-1]
            r = {"error": "scoring failed: " + last, "wall": float("nan")}
        records.append({"case": name, "N": n, "setting": setting, **r})
        print(_row(records[-1]), flush=True)
    if records[0].get("error", "").startswith("rough start"):
        for setting in REMOVE:
            r = run_setting(solved, model, setting, width)
            records.append({"case": name, "N": n, "setting": setting, **r})
            print(_row(records[-1]), flush=True)
    return {"cost": cost, "records": records, "width": width}


def default_step(model: fc.FlexModel, duration: float) -> float:
    """The step ``simulate`` takes by default for a run of ``duration`` s, s."""
    from flexchain.analysis import methods
    from flexchain.limits import DEFAULT_LIMITS
    method = methods.lookup(INTEGRATOR["integrator"]).configure({}, DEFAULT_LIMITS)
    return float(method.default_step(model, duration)[0])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("cases", nargs="*", default=list(grid.CASES))
    parser.add_argument("-N", "--segments", type=int, nargs="*", default=[30, 50])
    parser.add_argument("--out", type=Path, default=None, help="markdown file to write")
    parser.add_argument("--cached-only", action="store_true",
                        help="skip a case and N whose reference is not cached yet")
    parser.add_argument("--lowpass", action="store_true",
                        help="also score both deflections in the band the default step "
                        "resolves (its modes of 10 steps per period or more; on a hub link the "
                        "moving average over that step)")
    parser.add_argument("--results", type=Path, default=grid.CACHE,
                        help="directory of the per-case result files (default: the cache)")
    parser.add_argument("--reuse", action="store_true",
                        help="take a case and N already benched from benchmarks/.cache/")
    parser.add_argument("--integrator", default="sdirk")
    args = parser.parse_args()
    INTEGRATOR["integrator"] = args.integrator
    rows, costs = [], []
    for name in args.cases:
        for n in args.segments:
            saved = args.results / f"result_{name}_N{n}.json"
            if args.reuse and saved.exists():
                result = json.loads(saved.read_text())
            elif args.cached_only and not any(grid.CACHE.glob(f"{name}_N{n}_*.npz")):
                print(f"{name} N={n}: no cached reference, skipped", flush=True)
                continue
            else:
                result = bench(name, n, args.lowpass)
                saved.parent.mkdir(parents=True, exist_ok=True)
                saved.write_text(json.dumps(result, indent=1))
            c = result["cost"]
            costs.append(f"| {name} | {n} | {c['method']} | {c['rtol']:g} / {c['atol']:g} "
                         f"| {c['aba_calls']} | {c['wall']:.1f} |")
            rows += [_row(r) for r in result["records"]]
    head = ("| case | N | setting | elastic RMS err % | resid amp err % | band elastic % "
            "| band resid % | E ratio | tip % | steps | ABA calls | ABA/step | wall s | warned |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    table = head + "\n" + "\n".join(rows)
    cost = ("| case | N | method | rtol / atol | ABA calls | wall s |\n|---|---|---|---|---|---|\n"
            + "\n".join(costs))
    print(table)
    print(cost)
    if args.out is not None:
        cmd = "python benchmarks/bench_vibration_grid.py " + " ".join(sys.argv[1:])
        args.out.write_text(
            "# Vibration grid: flexchain simulate against the independent reference\n\n"
            f"Produced by `{cmd}` (metrics and cases: benchmarks/vibration_metrics.py and "
            "benchmarks/dynamics_grid.py).\n\n" + table + "\n\nReference cost (integration "
            "only, wall time on a loaded machine; cached in benchmarks/.cache/):\n\n"
            + cost + "\n")


if __name__ == "__main__":
    main()
