"""The commands that analyse a model: ``static``, ``modes``, ``simulate``, ``view``, ``paper``.

Each prints its result (SI units; ``--json`` for machine-readable output) and returns the exit
status.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from flexchain.analysis.load_frame import link_alone
from flexchain.cli.options import (
    CLIError,
    gravity_from_args,
    limits_from_args,
    load_model,
    parse_pose,
    vec,
)
from flexchain.errors import FlexchainError
from flexchain.io.atomic import check_writable

__all__ = ["cmd_static", "cmd_modes", "cmd_simulate", "cmd_view", "cmd_paper"]


def cmd_static(a: argparse.Namespace) -> int:
    """``flexchain static``: the equilibrium (m, rad) beside beam theory; exit status."""
    limits = limits_from_args(a)
    model = load_model(a.source, a.tip_frame, a.mimic, limits, gravity_from_args(a))
    force = np.array(a.tip_force, dtype=float)
    eq = model.static_equilibrium(tip_force=force, tip_moment=a.tip_moment,
                                  gravity=not a.no_gravity, follower=a.follower,
                                  q0=parse_pose(model, a.pose), limits=limits)
    result: dict[str, Any] = {
        "tip_position": eq.tip_position.tolist(),
        "tip_displacement": eq.tip_displacement.tolist(),
        "tip_rotation": eq.tip_rotation.tolist(),
        "tip_rotation_vector": eq.tip_rotation_vector.tolist(),
        "iterations": eq.iterations, "load_steps": eq.load_steps,
        "rejected_steps": eq.rejected_steps, "method": eq.method,
        "fallbacks": list(eq.fallbacks), "residual_norm": eq.residual_norm,
        "tolerance": eq.tolerance, "stable": eq.stable, "min_eigenvalue": eq.min_eigenvalue,
        "energy": eq.energy,
    }
    frame = _load_frame(model, eq)
    result.update(frame)
    if frame.get("link_alone", True):   # world-z theory below is for a link alone, not mounted
        result.update(_beam_theory(model, force, not a.no_gravity) if not a.follower else {})
    if a.json:
        print(json.dumps(result, indent=2))
        return 0
    print(f"tip position      {vec(eq.tip_position)} m")
    print(f"tip displacement  {vec(eq.tip_displacement)} m")
    print(f"tip rotation      {vec(eq.tip_rotation_vector)} rad (rotation vector, unwrapped)")
    _print_load_frame(frame)
    if "euler_bernoulli_tip_deflection" in result:
        eb = result["euler_bernoulli_tip_deflection"]
        print(f"Euler-Bernoulli   {eb * 1e3:.4f} mm (linear theory)")
    if "elastica_tip_deflection" in result:
        print(f"elastica          {result['elastica_tip_deflection'] * 1e3:.4f} mm (exact)")
    print(f"Newton            {eq.iterations} iterations, {eq.load_steps} load step(s) "
          f"({eq.rejected_steps} cut), residual {eq.residual_norm:.2e} N*m "
          f"(tolerance {eq.tolerance:.2e})")
    print(f"stability         {'stable' if eq.stable else 'UNSTABLE'}, smallest tangent "
          f"eigenvalue {eq.min_eigenvalue:.6g} N*m/rad"
          + (f", energy {eq.energy:.6g} J" if eq.energy is not None else ""))
    for note in eq.fallbacks:
        print(f"note              {note}")
    return 0


def _beam_theory(model, force: np.ndarray, gravity: bool) -> dict[str, Any]:
    """Euler-Bernoulli and elastica references for a single clamped link under a vertical load
    (none when gravity has a component along x or y)."""
    from flexchain import analytic

    out: dict[str, Any] = {}
    g = model.gravity if gravity else np.zeros(3)
    if (len(model.links) != 1 or model.arm is not None or model.link.plane != "vertical"
            or not model.link.uniform_beam or g[0] != 0.0 or g[1] != 0.0):
        return out
    link = model.link
    beam, ei, length = link.beam, link.flexural_rigidity, link.beam.length
    p = -force[2] - link.tip_mass * g[2]
    q = -beam.mass_per_length * g[2]
    out["euler_bernoulli_tip_deflection"] = (analytic.tip_load_deflection(p, length, ei)
                                             + analytic.uniform_load_deflection(q, length, ei))
    if q == 0.0 and force[0] == 0.0:
        # A vertical tip load alone: the elastica in closed form (elliptic integrals), instant
        # for any load.
        el = analytic.elastica_tip_load(abs(p), length, ei)
        out["elastica_tip_deflection"] = math.copysign(el.deflection, p)
        out["elastica_shortening"] = length - el.axial
    return out


def _load_frame(model, eq) -> dict[str, Any]:  # (FlexModel, StaticResult)
    """The equilibrium in the load's frame and the link's frame, beside beam theory."""
    from flexchain.analysis.load_frame import static_summary

    if not model.links:
        return {}
    return static_summary(model, eq)


def _print_load_frame(frame: dict[str, Any]) -> None:
    if not frame:
        return
    if frame["tip_displacement_along_load"] is not None:
        line = f"along the load    {frame['tip_displacement_along_load'] * 1e3:+.4f} mm"
        if frame["euler_bernoulli_along_load"] is not None:
            line += (f"  (Euler-Bernoulli, link end: "
                     f"{frame['euler_bernoulli_along_load'] * 1e3:+.4f} mm)")
        print(line)
    print(f"link frame        deflection {frame['deflection'] * 1e3:.4f} mm perpendicular to "
          f"the link, shortening {frame['shortening'] * 1e3:.4f} mm along it "
          f"(link-end displacement {vec(frame['link_end_displacement_local'])} m)")
    if frame["euler_bernoulli_deflection"] is not None:
        print(f"Euler-Bernoulli   deflection {frame['euler_bernoulli_deflection'] * 1e3:.4f} mm "
              f"perpendicular to the link, {vec(frame['euler_bernoulli_local'])} m in its "
              "axes (linear theory)")


def cmd_modes(a: argparse.Namespace) -> int:
    """``flexchain modes``: frequencies (Hz), modal masses (kg), explicit limit (s)."""
    from flexchain import analytic

    limits = limits_from_args(a)
    model = load_model(a.source, mimic=a.mimic, limits=limits, gravity=gravity_from_args(a))
    if not model.elastic.any():
        raise CLIError(f"{a.source}: the model has no elastic joint (every link is rigid), so it "
                       "has no vibration modes; modes needs at least one flexible link")
    pose = parse_pose(model, a.pose)
    about: Any = model.static_equilibrium(q0=pose, limits=limits) if a.about_gravity else None
    gravity = None
    if about is None and pose is not None:
        about, gravity = pose, False      # the robot at its pose, springs only
    md = model.modes(a.count, about=about, actuated=a.actuated, gravity=gravity)
    result: dict[str, Any] = {"frequencies_hz": md.frequencies.tolist(),
                              "modal_masses_kg": md.modal_masses.tolist(),
                              "critical_time_step_s": model.critical_time_step(
                                  about=about, gravity=gravity)}
    if (about is None and link_alone(model) and model.link.uniform_beam
            and model.link.bending == "planar"):
        link = model.link
        hub = None
        if link.hub is not None and a.actuated == "free":
            hub = link.hub.inertia
        try:
            count = int(np.sum(md.omegas > 0))
            ref = analytic.beam_frequencies(link.beam.length, link.flexural_rigidity,
                                            link.beam.mass_per_length, max(count, 1),
                                            hub_inertia=hub, tip_mass=link.tip_mass)
            result["euler_bernoulli_hz"] = (ref / (2 * math.pi)).tolist()
        except (FlexchainError, RuntimeError):  # pragma: no cover - exotic specs
            pass
    if a.json:
        print(json.dumps(result, indent=2))
        return 0
    ref = result.get("euler_bernoulli_hz", [])
    print("mode  frequency (Hz)  Euler-Bernoulli (Hz)  modal mass (kg)")
    k_ref = 0
    for k, (f, m) in enumerate(zip(result["frequencies_hz"], result["modal_masses_kg"],
                                           strict=True), start=1):
        extra = ""
        if f > 0 and k_ref < len(ref):
            extra = f"{ref[k_ref]:>20.6g}"
            k_ref += 1
        print(f"{k:>4}  {f:>14.6g}  {extra:>20}  {m:>15.6g}")
    print(f"explicit integrator stability limit: {result['critical_time_step_s']:.4g} s")
    return 0


def cmd_simulate(a: argparse.Namespace) -> int:
    """``flexchain simulate``: a time simulation written to an .npz trajectory (SI)."""
    check_writable(a.output, "--output")   # before the simulation, not after it
    limits = limits_from_args(a)
    model = load_model(a.source, mimic=a.mimic, limits=limits, gravity=gravity_from_args(a))
    gravity = not a.no_gravity
    q0 = parse_pose(model, a.pose)
    if a.release:
        q0 = model.static_equilibrium(tip_force=a.release, gravity=gravity, q0=q0,
                                      limits=limits).q
    loaded = any(a.tip_force) or any(a.tip_moment)     # no load: no external force at all
    torque = a.hub_torque if a.hub_torque is not None else None
    traj = model.simulate(a.duration, dt=a.dt, q0=q0, torque=torque,
                          tip_force=a.tip_force if loaded else None,
                          tip_moment=a.tip_moment if loaded else None,
                          integrator=a.integrator, gravity=gravity, follower=a.follower,
                          progress=not a.no_progress, rtol=a.rtol, rho_inf=a.rho_inf,
                          limits=limits,
                          **({"energy_tol": a.energy_tol} if "energy_tol" in a else {}))
    path = traj.save(a.output)
    print(f"wrote {path}: {len(traj)} samples over {traj.duration:g} s "
          f"({a.integrator}, dt = {traj.dt:.4g} s); final tip position "
          f"{vec(traj.tip_positions[-1])} m")
    return 0


def cmd_view(a: argparse.Namespace) -> int:
    """``flexchain view``: the arm in meshcat, or a static HTML file; exit status."""
    from flexchain.view.viewer import Viewer

    limits = limits_from_args(a)
    model = load_model(a.source, mimic=a.mimic, limits=limits, gravity=gravity_from_args(a))
    q = parse_pose(model, a.pose)
    loads: dict[str, Any] = {}
    if any(a.tip_force) or any(a.tip_moment) or a.equilibrium:
        eq = model.static_equilibrium(tip_force=a.tip_force, tip_moment=a.tip_moment,
                                      gravity=not a.no_gravity, follower=a.follower, q0=q,
                                      limits=limits)
        q = eq.q
        loads = {"tip_force": a.tip_force, "gravity": not a.no_gravity}
    if a.html:
        check_writable(a.html, "--html")
    dirs = list(a.package_dir or [])
    if not a.source.endswith(".toml"):
        dirs.append(str(Path(a.source).resolve().parent))
    viewer = Viewer(model, zmq_url=a.zmq_url, package_dirs=dirs)
    try:
        viewer.display(q, ghost=a.ghost, reference=a.reference, **loads)
        if a.html:
            path = viewer.save_html(a.html)
            print(f"wrote {path}")
        else:
            print(f"meshcat: {viewer.url}  (Ctrl-C to quit)")
            if a.open:
                viewer.open()
            viewer.wait()
    finally:
        viewer.close()
    return 0


def cmd_paper(a: argparse.Namespace) -> int:
    """``flexchain paper``: the seed paper's worked example (its table in mm and degrees)."""
    from flexchain.paper import format_report, reproduce

    report = reproduce(a.segments)
    if a.json:
        print(json.dumps({
            "paper_tip_mm": report.paper_tip_mm,
            "table": [{"n": r.n, "y_mm": r.y, "Y_mm": r.Y, "theta_deg": r.theta,
                       "printed": list(r.printed)} for r in report.table],
            "consistent": report.consistent, "elastica": report.elastica,
            "chain": report.chain,
            "errata": [e.__dict__ for e in report.errata],
        }, indent=2, ensure_ascii=False))
    else:
        print(format_report(report))
    return 0
