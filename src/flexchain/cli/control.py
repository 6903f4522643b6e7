"""The ``identify`` and ``shape`` subcommands (SI units; angles and times may carry a unit).

``flexchain identify data.csv --spec link.toml``: fit the link's Young's modulus and payload
(and its damping) to a measured free decay in a CSV file (a header row, a time column in s and
a signal column), print the report, optionally save the measured-against-fitted figure.

``flexchain shape --move 90deg --time 1s --spec link.toml``: a rest-to-rest bang-bang hub torque
for the move, convolved with a ZV, ZVD or EI shaper of the link's first free-hub mode (or a
given frequency and damping); prints the impulses and the torque profile, or writes it as CSV.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from flexchain.chain.chain import planar_matrices
from flexchain.cli.options import output_path
from flexchain.control import shaping
from flexchain.description.link import FlexibleLink
from flexchain.errors import FileFormatError, SpecError
from flexchain.io.atomic import write_text_atomic
from flexchain.io.spec import load_spec

__all__ = ["add_control_commands", "cmd_identify", "cmd_shape", "parse_quantity"]

_UNITS = {"angle": {"": 1.0, "rad": 1.0, "deg": math.pi / 180.0, "°": math.pi / 180.0},
          "time": {"": 1.0, "s": 1.0, "ms": 1e-3}}
_FIT = {"E": "youngs_modulus", "payload": "tip_mass", "hub": "hub_inertia"}


def parse_quantity(text: str, kind: str) -> float:
    """``"90deg"``, ``"1.57rad"``, ``"1s"``, ``"500ms"`` or a bare number in SI units."""
    m = re.fullmatch(r"\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([a-z°]*)\s*", text)
    units = _UNITS[kind]
    if not m or m.group(2) not in units:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a{'n' if kind == 'angle' else ''} {kind}: expected a number with "
            f"an optional unit ({', '.join(u for u in units if u)})")
    return float(m.group(1)) * units[m.group(2)]


def add_control_commands(sub: Any) -> None:
    """Register ``identify`` and ``shape`` on the subparsers ``sub``."""
    idn = sub.add_parser("identify", help="fit a link's E, payload and damping to a free decay",
                         description="Fit Young's modulus and payload (and hub inertia) of a "
                                     "link spec to the frequencies of a measured free decay, and "
                                     "its damping to the measured damping ratios (SI units).")
    idn.add_argument("data", help="CSV file: a header row, then time (s) and signal columns")
    idn.add_argument("--spec", required=True, help="TOML spec of the nominal link")
    idn.add_argument("--time-column", default=None, help="time column (default: the first)")
    idn.add_argument("--column", default=None, help="signal column (default: the second)")
    idn.add_argument("--modes", type=int, default=2, help="modes to fit (default 2)")
    idn.add_argument("--fit", default="E,payload",
                     help="parameters to fit, from E, payload, hub (default E,payload)")
    idn.add_argument("--start", type=lambda s: parse_quantity(s, "time"), default=0.0,
                     help="fit the decay from this time on (default 0 s)")
    idn.add_argument("--free-hub", action="store_true",
                     help="the hub turned freely during the measurement (default: held)")
    idn.add_argument("--plot", type=output_path, help="save measured against fitted (PNG/SVG)")
    idn.add_argument("--json", action="store_true", help="machine-readable output")
    idn.set_defaults(func=cmd_identify)

    sh = sub.add_parser("shape", help="an input-shaped rest-to-rest hub torque profile",
                        description="A bang-bang hub torque for a rest-to-rest move, convolved "
                                    "with an input shaper of the first free-hub mode, all "
                                    "within the move time (SI units).")
    sh.add_argument("--move", type=lambda s: parse_quantity(s, "angle"), required=True,
                    help="hub angle to turn, e.g. 90deg or 1.57rad")
    sh.add_argument("--time", type=lambda s: parse_quantity(s, "time"), required=True,
                    help="move time including the shaper, e.g. 1s")
    sh.add_argument("--spec", help="TOML spec of a link with a hub (frequency and inertia)")
    sh.add_argument("--frequency", type=float, help="mode frequency, Hz (instead of --spec)")
    sh.add_argument("--damping", type=float, default=None, help="mode damping ratio")
    sh.add_argument("--inertia", type=float, help="rigid inertia about the hub, kg*m^2")
    sh.add_argument("--kind", choices=(*shaping.KINDS, "robust"), default="zvd",
                    help="shaper (default zvd; robust: the shortest within --error)")
    sh.add_argument("--error", type=float, default=0.1,
                    help="frequency error the robust shaper tolerates, a dimensionless "
                         "fraction (default 0.1)")
    sh.add_argument("-o", "--output", type=output_path, help="write the torque profile as CSV")
    sh.add_argument("--json", action="store_true", help="machine-readable output")
    sh.set_defaults(func=cmd_shape)


def _link(path: str) -> FlexibleLink:
    spec = load_spec(path)
    if not isinstance(spec, FlexibleLink):
        raise SpecError("spec", path, "a single flexible link's spec ([beam] and [link])")
    return spec


def _read_csv(path: str, time_col: str | None, col: str | None) -> tuple[np.ndarray, np.ndarray]:
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise FileFormatError(f"cannot read {str(p)!r}: {exc}") from None
    rows = list(csv.reader(io.StringIO(text)))
    if len(rows) < 3 or len(rows[0]) < 2:
        raise FileFormatError(f"{str(p)!r}: expected a header row and at least two columns")
    header = [h.strip() for h in rows[0]]
    try:
        it = header.index(time_col) if time_col else 0
        iy = header.index(col) if col else 1
        data = np.array([[float(r[it]), float(r[iy])] for r in rows[1:] if r])
    except ValueError as exc:
        raise FileFormatError(f"{str(p)!r}: {exc} (columns: {', '.join(header)})") from None
    return data[:, 0], data[:, 1]


def cmd_identify(a: argparse.Namespace) -> int:
    from flexchain.identify import identify

    link = _link(a.spec)
    t, y = _read_csv(a.data, a.time_column, a.column)
    keep = t >= a.start
    names = []
    for item in a.fit.split(","):
        if item.strip() not in _FIT:
            raise SpecError("--fit", item, "a comma-separated list of E, payload, hub")
        names.append(_FIT[item.strip()])
    ident = identify(link, t[keep], y[keep], modes=a.modes, parameters=names, hub=a.free_hub)
    if a.plot:
        from flexchain.view.plots import save_figure

        save_figure(ident.figure(), a.plot)
    if a.json:
        p = ident.parameters
        print(json.dumps({
            "parameters": {n: {"value": float(v), "std": float(s)}
                           for n, v, s in zip(p.names, p.values, p.std, strict=True)},
            "frequencies": ident.modal.frequencies.tolist(),
            "frequency_std": ident.modal.frequency_std.tolist(),
            "damping_ratios": ident.modal.damping_ratios.tolist(),
            "damping_std": ident.modal.damping_std.tolist(),
            "damping_ratio": float(ident.modal.damping_ratios[0]),   # the fitted link's
            "identifiable": p.identifiable}))
    else:
        print(ident.report())
    return 0


def _first_mode(link: FlexibleLink) -> tuple[float, float]:
    """(Hz, ζ) of the first flexible free-hub mode of the linear model."""
    from flexchain.flexmodel import build

    lin = build(link).linearize(inputs=["hub_torque"], gravity=False)
    p = lin.poles()
    p = p[p.imag > 1e-6]
    first = p[np.argmin(np.abs(p))]
    return float(abs(first) / (2 * math.pi)), float(-first.real / abs(first))


def cmd_shape(a: argparse.Namespace) -> int:
    f, zeta, inertia = a.frequency, a.damping, a.inertia
    if a.spec:
        link = _link(a.spec)
        if link.hub is None:
            raise SpecError("spec", a.spec, "a link with a [hub]")
        f0, z0 = _first_mode(link)
        f = f0 if f is None else f
        zeta = z0 if zeta is None else zeta
        inertia = float(planar_matrices(link, hub=True)[0][0, 0]) if inertia is None else inertia
    if f is None or inertia is None:
        raise SpecError("--frequency/--inertia", None, "both, or a --spec with a hub")
    zeta = 0.0 if zeta is None else zeta
    s = (shaping.robust(f, zeta, a.error) if a.kind == "robust"
         else {"zv": shaping.zv, "zvd": shaping.zvd, "ei": shaping.ei}[a.kind](f, zeta))
    if s.duration >= a.time:
        raise SpecError("--time", a.time, f"more than the shaper's {s.duration:.4g} s")
    profile = s.shape(shaping.bang_bang(inertia, a.move, a.time - s.duration))
    times, torques = profile.switch_times, [float(profile(t + 1e-12)) for t in
                                            profile.switch_times]
    if a.output:
        lines = ["time_s,torque_Nm"] + [f"{t:.9g},{u:.9g}" for t, u in
                                         zip(times, torques, strict=True)]
        write_text_atomic(a.output, "\n".join(lines) + "\n")
    if a.json:
        print(json.dumps({"frequency": f, "damping_ratio": zeta, "inertia": inertia,
                          "amplitudes": s.amplitudes.tolist(), "times": s.times.tolist(),
                          "profile": {"times": times.tolist(), "torques": torques}}))
        return 0
    print(f"{a.kind} shaper for {f:.5g} Hz, damping ratio {zeta:.4g}; rigid inertia "
          f"{inertia:.5g} kg*m^2; move {math.degrees(a.move):.4g} deg in {a.time:.4g} s")
    for amp, t in zip(s.amplitudes, s.times, strict=True):
        print(f"  impulse {amp:.5f} at {t:.5f} s")
    print("torque profile (from t, N*m):")
    for t, u in zip(times, torques, strict=True):
        print(f"  {t:9.5f} s  {u:+.6g}")
    print(f"residual vibration at +-10 % frequency: "
          f"{100 * float(np.max(s.residual(np.array([0.9 * f, 1.1 * f]), zeta))):.2f} %")
    return 0
