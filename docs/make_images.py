"""Regenerate the pictures in docs/img/ (the README shows some of them).

    python docs/make_images.py        # needs matplotlib, and chromium for the 3-D view

The 3-D view is the paper arm (N = 30, 0.2 kg payload) under gravity and a 3 N tip load,
coloured by bending moment, with the undeformed ghost, both beam-theory centrelines and the
force arrow, exported as static HTML and rendered by headless Chromium.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

import flexchain as fc
from flexchain.view import plots

OUT = Path(__file__).resolve().parent / "img"


def main() -> None:
    OUT.mkdir(exist_ok=True)
    beam = fc.Beam.rectangular(length=0.5, width=0.08, thickness=0.001,
                               youngs_modulus=200e9, density=7850.0)
    arm = fc.build(fc.FlexibleLink(beam, segments=30, tip_mass=0.2))
    eq = arm.static_equilibrium(tip_force=(0.0, 0.0, -3.0), gravity=False)
    plots.save_figure(plots.deflection_figure(arm, eq), OUT / "deflection.png")
    fig, _ = plots.convergence_figure(beam)
    plots.save_figure(fig, OUT / "convergence.png")
    plots.save_figure(plots.modes_figure(arm, arm.modes(3)), OUT / "modes.png")
    start = arm.static_equilibrium(tip_force=(0.0, 0.0, -0.5))
    traj = arm.simulate(3.0, dt=0.005, q0=start.q, progress=False)
    plots.save_figure(plots.tip_figure(traj), OUT / "tip.png")

    chromium = shutil.which("chromium")
    if chromium is None:
        print("chromium not found: docs/img/view.png not regenerated")
        return
    with tempfile.TemporaryDirectory() as tmp, fc.Viewer(arm) as viewer:
        viewer.display(eq.q, ghost=True, reference="both", tip_force=(0.0, 0.0, -3.0),
                       gravity=False, color_by="moment")
        html = viewer.save_html(Path(tmp) / "arm.html")
        subprocess.run([chromium, "--headless", "--no-sandbox", "--disable-gpu",
                        "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                        "--disable-background-networking", "--disable-component-update",
                        "--disable-sync", "--no-first-run", f"--user-data-dir={tmp}/profile",
                        "--window-size=1100,650", "--virtual-time-budget=10000",
                        f"--screenshot={OUT / 'view.png'}", html.as_uri()],
                       capture_output=True, timeout=120, check=True)
    print(f"wrote {sorted(p.name for p in OUT.glob('*.png'))}")


if __name__ == "__main__":
    main()
