"""Regenerate every figure of the docs: the pictures in docs/img/ and the validation figures
in docs/img/validation/, computed from the package (nothing is pasted).

    python docs/make_figures.py       # needs matplotlib and mujoco, and chromium for the 3-D view

Validation figures: the chain against the elastica across the load parameter α = PL²/EI,
convergence of the tip deflection in N, natural frequencies against Euler-Bernoulli theory, and
a free vibration simulated by flexchain and by MuJoCo on the exported model.

The 3-D view is the paper arm (N = 30, 0.2 kg payload) under gravity and a 3 N tip load,
coloured by bending moment, with the undeformed ghost, both beam-theory centrelines and the
force arrow, exported as static HTML and rendered by headless Chromium.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

import flexchain as fc
from flexchain.view import plots

OUT = Path(__file__).resolve().parent / "img"
VALIDATION = OUT / "validation"
#: Euler-Bernoulli cantilever: roots of cos(βL)cosh(βL) = -1 (the first three).
CANTILEVER_ROOTS = (1.8751040687, 4.6940911330, 7.8547574382)


def _strip(length: float = 0.5) -> fc.Beam:
    return fc.Beam.rectangular(length=length, width=0.08, thickness=0.001,
                               youngs_modulus=200e9, density=7850.0)


def elastica_figure() -> None:
    """Tip deflection of the chain against the elastica's, α = PL²/EI from 0.1 to 20."""
    import matplotlib.pyplot as plt

    beam = _strip()
    alphas = np.geomspace(0.1, 20.0, 12)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.4, 6.0), sharex=True)
    exact = [fc.analytic.elastica_tip_load(a * beam.EI / beam.length**2, beam.length,
                                           beam.EI).deflection for a in alphas]
    top.plot(alphas, np.array(exact) / beam.length, "k-", label="elastica (elliptic integrals)")
    top.plot(alphas, alphas / 3.0, "k:", label="Euler-Bernoulli PL³/3EI")
    for n, marker in ((5, "s"), (10, "^"), (40, "o")):
        arm = fc.build(fc.FlexibleLink(beam, segments=n))
        chain = []
        for a in alphas:
            eq = arm.static_equilibrium(tip_force=(0, 0, -a * beam.EI / beam.length**2),
                                        gravity=False)
            chain.append(-eq.tip_position[2])
        rel = np.abs(np.array(chain) - exact) / np.array(exact)
        top.plot(alphas, np.array(chain) / beam.length, marker, mfc="none", label=f"chain N = {n}")
        bottom.loglog(alphas, rel, marker + "-", mfc="none", label=f"N = {n}")
    top.set_xscale("log")
    top.set_ylim(0.0, 1.0)
    top.set_ylabel("tip deflection / L")
    top.legend(fontsize=8)
    bottom.set_xlabel("load parameter α = PL²/EI")
    bottom.set_ylabel("|chain − elastica| / elastica")
    bottom.legend(fontsize=8)
    fig.tight_layout()
    plots.save_figure(fig, VALIDATION / "elastica.png")


def modes_convergence_figure() -> None:
    """Relative error of the first three frequencies against Euler-Bernoulli, against N."""
    import matplotlib.pyplot as plt

    beam = _strip()
    mu = beam.mass / beam.length
    exact = [r**2 / (2 * np.pi) * np.sqrt(beam.EI / (mu * beam.length**4))
             for r in CANTILEVER_ROOTS]
    segments = (10, 20, 40, 80)
    errors = np.array([np.abs(fc.build(fc.FlexibleLink(beam, segments=n)).natural_frequencies(
        3, gravity=False) - exact) / exact for n in segments])
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for k in range(3):
        slope = plots.convergence_order(segments, errors[:, k])
        ax.loglog(segments, errors[:, k], "o-", label=f"mode {k + 1} ({exact[k]:.3g} Hz), "
                                                     f"slope {slope:.2f}")
    ax.loglog(segments, 0.5 / np.array(segments, float) ** 2, "k:", label="1/N² (for scale)")
    ax.set_xlabel("segments N")
    ax.set_ylabel("|f − f_EB| / f_EB")
    ax.legend(fontsize=8)
    fig.tight_layout()
    plots.save_figure(fig, VALIDATION / "modes.png")


def mujoco_figure() -> None:
    """Free vibration after release under gravity: flexchain's default integrator against
    MuJoCo (RK4 at the exported model's step) on the exported MJCF."""
    import matplotlib.pyplot as plt
    import mujoco

    link = fc.FlexibleLink(_strip(), segments=20, tip_mass=0.2)
    arm = fc.build(link)
    start = arm.static_equilibrium(tip_force=(0.0, 0.0, -1.0))
    duration = 2.0
    traj = arm.simulate(duration, dt=0.002, q0=start.q, progress=False)
    m = fc.export.mjcf_model(link, integrator="RK4")
    d = mujoco.MjData(m)
    d.qpos[:] = start.q
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tip")
    times, tips = [], []
    mujoco.mj_forward(m, d)
    while d.time < duration:
        times.append(d.time)
        tips.append(d.site_xpos[site][2])
        mujoco.mj_step(m, d, nstep=10)
    ours = np.interp(times, traj.times, traj.tip_positions[:, 2])
    peak = float(np.max(np.abs(ours - ours.mean())))
    rms = float(np.sqrt(np.mean((ours - np.array(tips)) ** 2)))
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.4, 5.0), sharex=True)
    top.plot(traj.times, 1e3 * traj.tip_positions[:, 2], "k-", label="flexchain (sdirk)")
    top.plot(times, 1e3 * np.array(tips), "r--", label="MuJoCo RK4, exported MJCF")
    top.set_ylabel("tip z, mm")
    top.legend(fontsize=8)
    bottom.plot(times, 1e3 * (ours - np.array(tips)), "b-")
    bottom.set_ylabel("difference, mm")
    bottom.set_xlabel("time, s")
    bottom.set_title(f"RMS difference {rms / peak:.1e} of the peak excursion", fontsize=9)
    fig.tight_layout()
    plots.save_figure(fig, VALIDATION / "mujoco.png")


def main() -> None:
    OUT.mkdir(exist_ok=True)
    VALIDATION.mkdir(exist_ok=True)
    elastica_figure()
    modes_convergence_figure()
    mujoco_figure()
    beam = fc.Beam.rectangular(length=0.5, width=0.08, thickness=0.001,
                               youngs_modulus=200e9, density=7850.0)
    arm = fc.build(fc.FlexibleLink(beam, segments=30, tip_mass=0.2))
    eq = arm.static_equilibrium(tip_force=(0.0, 0.0, -3.0), gravity=False)
    plots.save_figure(plots.deflection_figure(arm, eq), OUT / "deflection.png")
    fig, _ = plots.convergence_figure(beam)
    plots.save_figure(fig, OUT / "convergence.png")
    plots.save_figure(fig, VALIDATION / "convergence.png")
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
