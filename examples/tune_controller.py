"""From a link spec and a measured free decay to a tuned controller (SI units).

1. Identify: examples/hub_decay.csv is the tip accelerometer (m/s², 1 % noise) of the strip of
   examples/hub_link.toml tapped at the tip with its hub clamped (it was made in MuJoCo on a link
   whose E, payload and damping differ from the spec's). flexchain fits Young's modulus, the
   payload and the damping, with 95 % intervals.
2. Shape: a 90° hub slew in 1 s, bang-bang torque against the same torque convolved with a ZVD
   shaper of the fitted link's first free-hub mode; residual tip vibration in flexchain and in
   MuJoCo, and the shaper's residual at ±10 % frequency error.
3. LQR + Kalman from a root strain gauge, at 500 Hz, on top of the hub's soft PD servo: the tip
   vibration after a 5 N tip tap, open against closed loop, torque limited to 0.5 N·m.

Writes identify.png and controller.png (matplotlib, no display) to --output-dir.

    python examples/tune_controller.py [--output-dir DIR] [--no-mujoco]
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

import numpy as np

import flexchain as fc
from flexchain.analysis import Pulse
from flexchain.chain.chain import planar_matrices
from flexchain.control import closed_loop, lqr, shaping
from flexchain.identify import identify
from flexchain.identify.report import new_figure
from flexchain.view.plots import save_figure

HERE = Path(__file__).resolve().parent


def first_free_mode(model: fc.FlexModel) -> tuple[float, float]:
    """(Hz, damping ratio) of the first flexible mode with the hub free."""
    poles = model.linearize(inputs=["hub_torque"], gravity=False).poles()
    poles = poles[poles.imag > 1e-6]
    p = poles[np.argmin(np.abs(poles))]
    return abs(p) / (2 * math.pi), -p.real / abs(p)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--output-dir", type=Path, default=Path("."), help="where the PNGs go")
    parser.add_argument("--no-mujoco", action="store_true", help="flexchain runs only")
    args = parser.parse_args()
    try:
        import mujoco  # noqa: F401
        use_mujoco = not args.no_mujoco
    except ImportError:
        use_mujoco = False

    # 1. identification ------------------------------------------------------------------
    spec = fc.io.spec.load_spec(HERE / "hub_link.toml")
    assert isinstance(spec, fc.FlexibleLink)
    with open(HERE / "hub_decay.csv", newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))[1:]
    t, accel = np.array(rows, dtype=float).T
    ident = identify(spec, t, accel, modes=2)
    print("identified from", len(t), "samples of tip acceleration:")
    print(ident.report())
    save_figure(ident.figure(), args.output_dir / "identify.png")
    link = ident.link
    model = fc.build(link)

    # 2. input shaping of a 90 deg slew in 1 s -------------------------------------------
    f1, z1 = first_free_mode(model)
    inertia = planar_matrices(link, hub=True)[0][0, 0]        # rigid, about the hub, kg·m²
    move, move_time, run = math.pi / 2, 1.0, 1.8
    zvd = shaping.zvd(f1, z1)
    profiles = {"bang-bang": shaping.bang_bang(inertia, move, move_time),
                "ZVD-shaped": zvd.shape(shaping.bang_bang(inertia, move, move_time - zvd.duration))}
    print(f"\nslew {math.degrees(move):.0f} deg in {move_time:g} s; ZVD for {f1:.3f} Hz, "
          f"zeta {z1:.4f} ({zvd.duration * 1e3:.1f} ms); its residual at -10/+10 % frequency: "
          f"{100 * zvd.residual(0.9 * f1, z1):.1f} / {100 * zvd.residual(1.1 * f1, z1):.1f} %")
    slews = {}
    for name, torque in profiles.items():
        runs = [closed_loop.run_flexchain(model, run, torque=torque)]
        if use_mujoco:
            runs.append(closed_loop.run_mujoco(link, run, torque=torque))
        slews[name] = runs
        amps = [closed_loop.residual_vibration(r.times, r.deflection, move_time) for r in runs]
        print(f"  {name:<11} residual tip vibration " + ", ".join(
            f"{sim} {1e3 * a:.4f} mm" for sim, a in zip(("flexchain", "MuJoCo"), amps)))

    # 3. LQR + Kalman from a root strain gauge --------------------------------------------
    servo = fc.PD("hub", kp=1.0, kd=0.01, target=0.0)       # the hub's own soft servo
    ctl = lqr.design_lqr(model, link, sensors=("root_strain",), rate=500.0, modes=5, pd=servo,
                         effort=1e-3, floor=3.0, noise=1e-6, torque_limit=0.5)
    tap = Pulse([0.0, 5.0, 0.0], 0.0, 0.01)
    taps = {}
    print("\n5 N tip tap, hub on its PD servo; LQR + Kalman from the root strain at 500 Hz:")
    for name, c in (("open loop", None), ("LQR", ctl)):
        kw = {"controller": c, "tip_force": tap, "actuators": [servo],
              "noise": None if c is None else [1e-6]}
        runs = [closed_loop.run_flexchain(model, 2.0, **kw)]
        if use_mujoco:
            runs.append(closed_loop.run_mujoco(link, 2.0, **kw))
        taps[name] = runs
        for sim, r in zip(("flexchain", "MuJoCo"), runs):
            ts = closed_loop.settling_time(r.times, r.deflection, 0.01)
            shown = f"{ts:.3f} s" if math.isfinite(ts) else "beyond the 2 s run"
            print(f"  {name:<9} {sim:<9} 5 % settling {shown}, peak torque "
                  f"{np.abs(r.torque).max():.3f} N*m")

    fig = new_figure(2, 1, (7.0, 6.0))
    ax1, ax2 = fig.axes
    for (name, runs), color in zip(slews.items(), ("C3", "C0")):
        for r, style in zip(runs, ("-", ":")):
            ax1.plot(r.times, 1e3 * r.deflection, style, color=color, lw=1,
                     label=f"{name} ({'flexchain' if style == '-' else 'MuJoCo'})")
    ax1.axvline(move_time, color="0.5", lw=0.5)
    ax1.set_xlabel("time (s)")
    ax1.set_ylabel("tip deflection (mm)")
    ax1.set_title("90° slew in 1 s")
    ax1.legend(fontsize=7)
    for (name, runs), color in zip(taps.items(), ("C3", "C0")):
        for r, style in zip(runs, ("-", ":")):
            ax2.plot(r.times, 1e3 * r.deflection, style, color=color, lw=1,
                     label=f"{name} ({'flexchain' if style == '-' else 'MuJoCo'})")
    ax2.set_xlabel("time (s)")
    ax2.set_ylabel("tip deflection (mm)")
    ax2.set_title("5 N tip tap")
    ax2.legend(fontsize=7)
    out = save_figure(fig, args.output_dir / "controller.png")
    print(f"\nwrote {args.output_dir / 'identify.png'} and {out}")


if __name__ == "__main__":
    main()
