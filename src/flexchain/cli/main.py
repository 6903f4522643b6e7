"""The ``flexchain`` command line (SI units in every option).

Subcommands: ``generate``, ``static``, ``modes``, ``simulate``, ``view``, ``attach``, ``splice``,
``export``, ``paper``. Errors print one line on stderr and exit with status 1 (``--verbose``
shows the traceback); no command leaves a half-written file behind.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
import traceback
import warnings
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from flexchain._version import __version__
from flexchain.io.atomic import check_writable
from flexchain.description.beam import Beam
from flexchain.analysis.energy_guard import ENERGY_TOL
from flexchain.errors import FlexchainError
from flexchain.analysis.load_frame import link_alone
from flexchain.description.link import BENDINGS, LAYOUTS, PLANES, FlexibleLink, Hub
from flexchain.analysis.simulate import DEFAULT_RHO_INF

__all__ = ["main", "build_parser"]


class CLIError(FlexchainError, ValueError):
    """A command-line usage error."""


# -- the link: from flags, a TOML spec or a URDF ----------------------------------------------------
def _add_beam_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("beam (SI units; ignored when a spec file is given)")
    g.add_argument("--length", type=float, default=0.5, help="beam length, m (default 0.5)")
    g.add_argument("--section", choices=("rectangular", "circular", "tube"),
                   default="rectangular", help="cross-section (default rectangular)")
    g.add_argument("--width", type=float, default=0.08, help="rectangle width (along y), m (default 0.08)")
    g.add_argument("--thickness", type=float, default=0.001,
                   help="rectangle thickness (along z), m (default 0.001)")
    g.add_argument("--diameter", type=float, help="rod diameter, m (circular section)")
    g.add_argument("--outer-diameter", type=float, help="tube outer diameter, m")
    g.add_argument("--inner-diameter", type=float, help="tube inner diameter, m")
    g.add_argument("--youngs-modulus", type=float, default=200e9,
                   help="Young's modulus, Pa (default 200e9, steel)")
    g.add_argument("--density", type=float, default=7850.0,
                   help="density, kg/m^3 (default 7850, steel)")
    g.add_argument("--poisson-ratio", type=float, help="Poisson's ratio (default 0.3)")
    g.add_argument("--shear-modulus", type=float, help="shear modulus, Pa (instead of --poisson-ratio)")
    g = p.add_argument_group("discretization and payload")
    g.add_argument("--segments", type=int, default=50, help="number of elastic joints N (default 50)")
    g.add_argument("--layout", choices=LAYOUTS, default="hencky",
                   help="joint layout (default hencky; uniform is the seed paper's)")
    g.add_argument("--plane", choices=PLANES, default="vertical",
                   help="bending plane (default vertical: joints about y)")
    g.add_argument("--bending", choices=BENDINGS, default="planar",
                   help="planar (default: one bending joint per node, in --plane) or spatial "
                        "(bending about y and z and torsion about x at every node)")
    g.add_argument("--axial", action="store_true",
                   help="add an axial-stretch prismatic joint (E*A/l, N/m) at every node")
    g.add_argument("--tip-mass", type=float, default=0.0, help="tip payload, kg (default 0)")
    g.add_argument("--damping-ratio", type=float, help="modal damping ratio of mode 1 (dimensionless)")
    g.add_argument("--joint-damping", type=float, help="viscous damping per joint, N*m*s/rad")
    g.add_argument("--hub-inertia", type=float, help="add a driven hub of this inertia, kg*m^2")
    g.add_argument("--hub-axis", choices=("z", "y"), default="z", help="hub axis (default z)")
    g.add_argument("--name-prefix", default="", help="prefix of link and joint names")


def _link_from_args(a: argparse.Namespace) -> FlexibleLink:
    common = dict(youngs_modulus=a.youngs_modulus, density=a.density,
                  shear_modulus=a.shear_modulus, poisson_ratio=a.poisson_ratio)
    if a.section == "rectangular":
        beam = Beam.rectangular(a.length, a.width, a.thickness, **common)
    elif a.section == "circular":
        beam = Beam.circular(a.length, _required(a.diameter, "--diameter"), **common)
    else:
        beam = Beam.tube(a.length, _required(a.outer_diameter, "--outer-diameter"),
                         _required(a.inner_diameter, "--inner-diameter"), **common)
    hub = None if a.hub_inertia is None else Hub(a.hub_inertia, a.hub_axis)
    return FlexibleLink(beam, segments=a.segments, layout=a.layout, tip_mass=a.tip_mass,
                        damping_ratio=a.damping_ratio, joint_damping=a.joint_damping,
                        name_prefix=a.name_prefix, plane=a.plane, hub=hub,
                        bending=a.bending, axial=a.axial)


def _required(value: float | None, flag: str) -> float:
    if value is None:
        raise CLIError(f"{flag} is required for this section")
    return value


def _model(source: str, tip_frame: str | None = None, mimic: str = "follow"):  # -> FlexModel
    """A model from a URDF file or a TOML spec file (``tip_frame``: any frame of a URDF)."""
    from flexchain.flexmodel import build, load
    from flexchain.io.spec import load_spec

    from flexchain.model.mimic import MimicJointWarning

    if source.endswith(".toml"):
        return build(load_spec(source))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", MimicJointWarning)
        model = load(Path(source), tip_frame=tip_frame, mimic=mimic)
    for w in caught:     # --mimic independent was asked for: a note, not a Python warning
        if issubclass(w.category, MimicJointWarning):
            print(f"flexchain: note: {w.message}", file=sys.stderr)
        else:            # pragma: no cover - nothing else warns while loading
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return model


def _add_pose_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("robot pose (a URDF with driven joints, e.g. a spliced robot)")
    g.add_argument("--pose", nargs="+", action="extend", metavar="JOINT=VALUE", default=[],
                   help="angle (rad) or offset (m) of a driven joint, held there by its motor "
                        "in `static` (repeatable; others at 0; every joint, mimic ones included, "
                        "must be within its limits)")
    g.add_argument("--mimic", choices=("follow", "independent"), default="follow",
                   help="mimic joints follow the joint they mimic (default) or are independent")


def _pose(model, items: Sequence[str]) -> np.ndarray | None:  # (FlexModel, ...)
    """q with the driven joints set by ``--pose JOINT=VALUE`` (rad or m), the springs at rest
    (None when no ``--pose`` is given: the default start). Every driven joint and every mimic
    follower is then checked against its limits, those not given too (at 0)."""
    q = model.neutral()
    names = model.joint_names
    driven = [n for n, a in zip(names, model.actuated) if a]
    lower, upper = model.model.lowerPositionLimit, model.model.upperPositionLimit
    seen: set[str] = set()
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise CLIError(f"--pose {item!r} is invalid: expected JOINT=VALUE (rad or m)")
        if name in model.mimic_joints:
            raise CLIError(f"--pose {name!r} is a mimic joint (it follows "
                           f"{model.mimic_joints[name][0]!r}): set that joint instead")
        if name not in names or not model.actuated[names.index(name)]:
            what = "an elastic joint of the flexible link" if name in names else "not a joint"
            shown = ", ".join(driven[:12]) + (", ..." if len(driven) > 12 else "")
            raise CLIError(f"--pose {name!r} is {what}: expected a driven joint ({shown})")
        if name in seen:
            raise CLIError(f"--pose {name!r} is given twice")
        seen.add(name)
        try:
            value = float(text)
        except ValueError:
            raise CLIError(f"--pose {name}={text!r} is invalid: expected a number (rad or m)"
                           ) from None
        i = names.index(name)
        if not lower[i] <= value <= upper[i]:
            raise CLIError(f"--pose {name}={value!r} is outside the joint's limits "
                           f"[{lower[i]:g}, {upper[i]:g}] (rad or m)")
        q[i] = value
    _check_limits(model, q, seen)
    return q if items else None


def _check_limits(model, q: np.ndarray, given: set[str]) -> None:  # (FlexModel, ...)
    """Refuse a pose that puts a driven joint or a mimic follower (q_b = m·q_a + c) outside its
    ``<limit>``, naming the joint, its value and the range (rad or m)."""
    mimic = model.mimic
    full = model.model if mimic is None else mimic.full
    q_full = q if mimic is None else mimic.q_full(q)
    followers = model.mimic_joints
    for jid in range(1, full.njoints):
        name = full.names[jid]
        if name in model.info.stiffness:               # elastic: held by its spring, not a limit
            continue
        i = full.idx_qs[jid]
        value, lo, hi = float(q_full[i]), float(full.lowerPositionLimit[i]), \
            float(full.upperPositionLimit[i])
        unit = "m" if full.joints[jid].shortname().startswith("JointModelP") else "rad"
        span = f"[{lo:g}, {hi:g}] {unit}"
        if name in followers:
            leader, m, c = followers[name]
            tol = 1e-12 * max(1.0, abs(lo), abs(hi))   # m·q_a + c rounds: not a refusal
            if lo - tol <= value <= hi + tol:
                continue
            ends = sorted(((lo - c) / m, (hi - c) / m)) if m else None
            fix = (f"keep {leader} within [{ends[0]:g}, {ends[1]:g}]" if ends
                   else "its offset is outside them: fix the URDF")
            raise CLIError(f"the pose puts the mimic joint {name!r} (= {m:g}·{leader} + {c:g}) at "
                           f"{value:g} {unit}, outside its limits {span}: {fix}")
        if lo <= value <= hi or name in given:        # a given value was checked already
            continue
        raise CLIError(f"the driven joint {name!r} is at {value:g} {unit} (not set by --pose: "
                       f"its default), outside its limits {span}: set it with --pose "
                       f"{name}=VALUE")


def _output_path(text: str) -> Path:
    """argparse type of an output file: refuses an empty path at once."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty path: give a file name")
    return Path(text)


def _add_load_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("load (SI units, world axes: x along the beam, z up)")
    g.add_argument("--tip-force", type=float, nargs=3, metavar=("FX", "FY", "FZ"),
                   default=(0.0, 0.0, 0.0), help="tip force, N (default 0 0 0)")
    g.add_argument("--tip-moment", type=float, nargs=3, metavar=("MX", "MY", "MZ"),
                   default=(0.0, 0.0, 0.0), help="tip moment, N*m (default 0 0 0)")
    g.add_argument("--no-gravity", action="store_true", help="leave out gravity (9.80665 m/s^2)")
    g.add_argument("--follower", action="store_true", help="the tip load turns with the tip")


# -- commands -----------------------------------------------------------------------------------------
def _cmd_generate(a: argparse.Namespace) -> int:
    from flexchain.errors import ModelTooLargeError
    from flexchain.chain.memory import check_spec_fits
    from flexchain.io.spec import load_spec
    from flexchain.io.urdf_write import write_urdf

    check_writable(a.output, "--output")
    link = load_spec(a.spec) if a.spec else _link_from_args(a)
    if not a.force:   # a file that could not be loaded here is refused before it is rendered
        try:
            check_spec_fits(link)
        except ModelTooLargeError as exc:
            what = (f"--segments = {link.segments}" if isinstance(link, FlexibleLink)
                    else "the arm")
            hint = f" ({exc.hint})" if exc.hint else ""
            raise CLIError(f"{what}: the model (nv = {exc.nv}) would need about "
                           f"{exc.required_bytes / 2**30:.3g} GiB to load (Pinocchio's Data "
                           f"grows as nv^3), but {exc.available_bytes / 2**30:.3g} GiB is "
                           f"available ({exc.limit}){hint}; refusing to write a URDF this "
                           "machine could not load (--force writes it anyway)") from None
    path = write_urdf(link, a.output, gazebo=a.gazebo)
    if not isinstance(link, FlexibleLink) or not link.uniform_beam:   # an arm, or a non-uniform link
        print(f"wrote {path} (mass {link.total_mass:.6g} kg)")
        return 0
    if link.bending != "planar" or link.axial:
        kinds = "bending y, z and torsion" if link.bending == "spatial" else "bending"
        print(f"wrote {path} ({link.segments} segments, {link.layout} layout, {kinds}"
              f"{' and axial' if link.axial else ''} joints at every node, bending "
              f"k = {link.joint_stiffness:.6g} N*m/rad, mass {link.total_mass:.6g} kg)")
        return 0
    print(f"wrote {path} ({link.segments} segments, {link.layout} layout, "
          f"k = {link.joint_stiffness:.6g} N*m/rad per joint, mass {link.total_mass:.6g} kg)")
    return 0


def _beam_theory(model, force: np.ndarray, gravity: bool) -> dict[str, Any]:
    """Euler-Bernoulli and elastica references for a single clamped link under a vertical load."""
    from flexchain import analytic
    from flexchain.units import STANDARD_GRAVITY

    out: dict[str, Any] = {}
    if (len(model.links) != 1 or model.arm is not None or model.link.plane != "vertical"
            or not model.link.uniform_beam):
        return out
    link = model.link
    beam, ei, length = link.beam, link.flexural_rigidity, link.beam.length
    p = -force[2] + (link.tip_mass * STANDARD_GRAVITY if gravity else 0.0)
    q = beam.mass_per_length * STANDARD_GRAVITY if gravity else 0.0
    out["euler_bernoulli_tip_deflection"] = (analytic.tip_load_deflection(p, length, ei)
                                             + analytic.uniform_load_deflection(q, length, ei))
    if q == 0.0 and force[0] == 0.0:
        # A vertical tip load alone: the elastica in closed form (elliptic integrals), instant
        # for any load.
        el = analytic.elastica_tip_load(abs(p), length, ei)
        out["elastica_tip_deflection"] = math.copysign(el.deflection, p)
        out["elastica_shortening"] = length - el.axial
    return out


def _cmd_static(a: argparse.Namespace) -> int:
    model = _model(a.source, a.tip_frame, a.mimic)
    force = np.array(a.tip_force, dtype=float)
    eq = model.static_equilibrium(tip_force=force, tip_moment=a.tip_moment,
                                  gravity=not a.no_gravity, follower=a.follower,
                                  q0=_pose(model, a.pose))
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
    print(f"tip position      {_vec(eq.tip_position)} m")
    print(f"tip displacement  {_vec(eq.tip_displacement)} m")
    print(f"tip rotation      {_vec(eq.tip_rotation_vector)} rad (rotation vector, unwrapped)")
    _print_load_frame(frame)
    if "euler_bernoulli_tip_deflection" in result:
        print(f"Euler-Bernoulli   {result['euler_bernoulli_tip_deflection'] * 1e3:.4f} mm (linear theory)")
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
          f"(link-end displacement {_vec(frame['link_end_displacement_local'])} m)")
    if frame["euler_bernoulli_deflection"] is not None:
        print(f"Euler-Bernoulli   deflection {frame['euler_bernoulli_deflection'] * 1e3:.4f} mm "
              f"perpendicular to the link, {_vec(frame['euler_bernoulli_local'])} m in its "
              "axes (linear theory)")


def _vec(v: Any) -> str:
    return "(" + ", ".join(f"{x:+.6g}" for x in np.asarray(v, dtype=float)) + ")"


def _cmd_modes(a: argparse.Namespace) -> int:
    from flexchain import analytic

    model = _model(a.source, mimic=a.mimic)
    pose = _pose(model, a.pose)
    about: Any = model.static_equilibrium(q0=pose) if a.about_gravity else None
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
    for k, (f, m) in enumerate(zip(result["frequencies_hz"], result["modal_masses_kg"]), start=1):
        extra = ""
        if f > 0 and k_ref < len(ref):
            extra = f"{ref[k_ref]:>20.6g}"
            k_ref += 1
        print(f"{k:>4}  {f:>14.6g}  {extra:>20}  {m:>15.6g}")
    print(f"explicit integrator stability limit: {result['critical_time_step_s']:.4g} s")
    return 0


def _cmd_simulate(a: argparse.Namespace) -> int:
    check_writable(a.output, "--output")   # before the simulation, not after it
    model = _model(a.source, mimic=a.mimic)
    gravity = not a.no_gravity
    q0 = _pose(model, a.pose)
    if a.release:
        q0 = model.static_equilibrium(tip_force=a.release, gravity=gravity, q0=q0).q
    wrench = None
    if any(a.tip_force) or any(a.tip_moment):
        wrench = np.concatenate((a.tip_force, a.tip_moment))
    torque = a.hub_torque if a.hub_torque is not None else None
    traj = model.simulate(a.duration, dt=a.dt, q0=q0, torque=torque, tip_wrench=wrench,
                          integrator=a.integrator, gravity=gravity, follower=a.follower,
                          progress=not a.no_progress, rtol=a.rtol, rho_inf=a.rho_inf,
                          horizon=a.horizon, motion=a.motion,
                          **({"energy_tol": a.energy_tol} if "energy_tol" in a else {}))
    path = traj.save(a.output)
    print(f"wrote {path}: {len(traj)} samples over {traj.duration:g} s "
          f"({a.integrator}, dt = {traj.dt:.4g} s); final tip position {_vec(traj.tip_positions[-1])} m")
    return 0


def _cmd_view(a: argparse.Namespace) -> int:
    from flexchain.view.viewer import Viewer

    model = _model(a.source, mimic=a.mimic)
    q = _pose(model, a.pose)
    loads: dict[str, Any] = {}
    if any(a.tip_force) or any(a.tip_moment) or a.equilibrium:
        eq = model.static_equilibrium(tip_force=a.tip_force, tip_moment=a.tip_moment,
                                      gravity=not a.no_gravity, follower=a.follower, q0=q)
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


_GAZEBO_HELP = ("give massless links a point mass moved from the nearest massive body (1 %% of "
                "its mass, at a point on every joint axis between them: M(q), gravity and the "
                "total mass unchanged), so Gazebo's URDF converter keeps every link")


def _cmd_export(a: argparse.Namespace) -> int:
    from flexchain import export
    from flexchain.io.spec import load_spec
    from flexchain.io.urdf_write import urdf_string
    from flexchain.io.atomic import write_text_atomic

    source: Any = load_spec(a.source) if a.source.endswith(".toml") else Path(a.source)
    tree = export.as_tree(source)
    if a.format == "mjcf":
        text = export.to_mjcf(tree, timestep=a.timestep, integrator=a.integrator,
                              gravity=not a.no_gravity, contacts=a.contacts)
    elif a.format == "sdf":
        text = export.to_sdf(tree, world=a.world is not False)
    else:
        if any(not np.allclose(r, np.eye(3)) for r in tree.rotations.values()):
            raise export.ExportError("this URDF has rotated joint origins, which flexchain's "
                                     "URDF writer cannot render from a URDF read back (a "
                                     "spliced robot's URDF already is the URDF: use it as is)")
        text = urdf_string(tree.chain, world=bool(a.world), gazebo=a.gazebo)
    left_out: tuple[str, ...] = ()
    if a.format != "urdf":
        from flexchain.io.urdf_tree import unexported_features

        left_out = unexported_features(a.source if isinstance(source, Path)
                                       else urdf_string(source), a.format)
    path = write_text_atomic(a.output, text)
    note = f"; not exported: {', '.join(left_out)}" if left_out else ""
    print(f"wrote {path} ({a.format}, {len(tree.movable)} joints, "
          f"mass {tree.chain.total_mass:.6g} kg{note})")
    return 0


def _mount_link(a: argparse.Namespace) -> FlexibleLink:
    from flexchain.io.spec import load_spec

    return load_spec(a.spec) if a.spec else _link_from_args(a)


def _cmd_attach(a: argparse.Namespace) -> int:
    from flexchain.robots.mount import attach

    origin = (tuple(a.xyz), tuple(a.rpy))
    result = attach(a.robot, a.parent, _mount_link(a), origin, prefix=a.prefix,
                    package_dirs=a.package_dir)
    path = result.write(a.output)
    print(f"wrote {path}: {result.describe()}")
    return 0


def _cmd_splice(a: argparse.Namespace) -> int:
    from flexchain.robots.mount import splice

    with warnings.catch_warnings():
        # --length is documented as ignored here, and describe() below states the replacement
        warnings.filterwarnings("ignore", message="splice: the flexible link's length",
                                category=UserWarning)
        result = splice(a.robot, a.link, _mount_link(a), through=a.through,
                        bending_axis=a.bending_axis, mass=a.mass, distribution=a.distribution,
                        keep_visuals=a.keep_visuals, prefix=a.prefix, package_dirs=a.package_dir)
    path = result.write(a.output)
    print(f"wrote {path}: {result.describe()}")
    return 0


def _add_mount_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("robot", help="the robot's URDF (xacro output; package:// meshes are kept)")
    p.add_argument("--spec", help="TOML spec of the flexible link (see README); else the flags")
    p.add_argument("--prefix", help="prefix of every added name (default: --name-prefix, else "
                                    "flex_)")
    p.add_argument("--package-dir", action="append", metavar="DIR",
                   help="folder holding the packages of package:// meshes (repeatable; "
                        "checked when given)")
    p.add_argument("-o", "--output", type=Path, required=True, help="URDF file to write")
    _add_beam_options(p)


def _cmd_paper(a: argparse.Namespace) -> int:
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


def _energy_tol(text: str) -> float | None:
    """``--energy-tol``: a positive number, or ``off`` (no energy check)."""
    if text.strip().lower() in ("off", "none"):
        return None
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number or 'off'") from None
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"{text!r}: expected a positive finite number "
                                         "(dimensionless) or 'off'")
    return value


# -- parser -------------------------------------------------------------------------------------------
class _Parser(argparse.ArgumentParser):
    """An argument parser that reads ``-1e-05`` as a negative number, not as an option.

    argparse (Python 3.11) recognises only ``-5`` and ``-0.5`` as negative numbers, so
    ``--tip-force 0 0 -1e-05`` stopped at ``-1e-05`` with "expected 3 arguments". No option of
    flexchain's looks like a number, so any token that parses as one is a value. Subparsers
    inherit the class.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(
            r"^-(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?$|^-(?:inf|nan)$", re.IGNORECASE)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``flexchain`` command."""
    parser = _Parser(
        prog="flexchain",
        description="Flexible robot links as chains of rigid segments with torsional springs "
                    "(SI units throughout).")
    parser.add_argument("--version", action="version", version=f"flexchain {__version__}")
    parser.add_argument("--verbose", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    # --verbose is accepted after the subcommand too; SUPPRESS keeps the main parser's value
    # when it is not repeated there
    common = _Parser(add_help=False)
    common.add_argument("--verbose", action="store_true", default=argparse.SUPPRESS,
                        help="show tracebacks on errors")
    _add_parser = sub.add_parser

    def add_parser(name: str, **kwargs: Any) -> argparse.ArgumentParser:
        return _add_parser(name, parents=[common], **kwargs)

    sub.add_parser = add_parser  # type: ignore[method-assign]

    gen = sub.add_parser("generate", help="write the URDF of a flexible link",
                         description="Write the URDF of a flexible link, from flags or a TOML "
                                     "spec; the spring stiffness is stored in the file (SI units).")
    gen.add_argument("spec", nargs="?", help="TOML spec file (see README); else the flags below")
    _add_beam_options(gen)
    gen.add_argument("-o", "--output", type=_output_path, required=True, help="URDF file to write")
    gen.add_argument("--force", action="store_true",
                     help="write the URDF even if this machine could not load the model")
    gen.add_argument("--gazebo", action="store_true", help=_GAZEBO_HELP)
    gen.set_defaults(func=_cmd_generate)

    src_help = "a flexchain URDF, or a TOML spec file (.toml)"
    st = sub.add_parser("static", help="solve the static equilibrium",
                        description="Static equilibrium under a tip load and gravity; prints the "
                                    "tip position and rotation next to beam theory (SI units).")
    st.add_argument("source", help=src_help)
    _add_load_options(st)
    st.add_argument("--tip-frame", help="frame the tip load acts on (default: the flexible "
                                        "link's tip; any frame of a URDF, e.g. a robot's tool)")
    st.add_argument("--json", action="store_true", help="machine-readable output")
    _add_pose_options(st)
    st.set_defaults(func=_cmd_static)

    mo = sub.add_parser("modes", help="natural frequencies and the explicit stability limit",
                        description="Natural frequencies (Hz), modal masses (kg) and the largest "
                                    "stable explicit time step (s).")
    mo.add_argument("source", help=src_help)
    mo.add_argument("--count", type=int, default=5, help="number of modes (default 5)")
    mo.add_argument("--about-gravity", action="store_true",
                    help="linearize about the gravity equilibrium (default: straight, springs only)")
    mo.add_argument("--actuated", choices=("locked", "free"), default="locked",
                    help="hold a driven hub still (default) or leave it free")
    mo.add_argument("--json", action="store_true", help="machine-readable output")
    _add_pose_options(mo)
    mo.set_defaults(func=_cmd_modes)

    si = sub.add_parser("simulate", help="simulate a free or forced response to an .npz file",
                        description="Time simulation (SI units); writes times, q, v and tip "
                                    "positions to an .npz trajectory.")
    si.add_argument("source", help=src_help)
    si.add_argument("--duration", type=float, required=True, help="simulated time, s")
    si.add_argument("--dt", type=float, help="time step, s (default from the model)")
    si.add_argument("--integrator", default="implicit",
                    choices=("implicit", "newmark", "explicit", "radau", "bdf"),
                    help="integration scheme (default implicit)")
    si.add_argument("--rtol", type=float,
                    help="error-controlled steps: relative tolerance, dimensionless (with it, "
                         "--dt is the output interval, s)")
    si.add_argument("--horizon", action="store_true",
                    help="with --rtol: loosen the local tolerance over the run (x1 at the start "
                         "to x8 from 0.95 of --duration on): lower RMS error over one run of "
                         "sustained vibration, looser end state (default off)")
    si.add_argument("--motion", type=float, nargs="+", metavar="DQ",
                    help="with --rtol: a configuration change the run is expected to reach, rad, "
                         "one value per velocity coordinate (nv: the hub and every segment joint, "
                         "in the model's joint order, e.g. a slew's hub angle then zeros); the "
                         "tolerance is relative to at least its size from the first step")
    si.add_argument("--energy-tol", type=_energy_tol, dest="energy_tol", default=argparse.SUPPRESS,
                    metavar="TOL|off",
                    help="implicit steps: refuse and cut a step whose total energy rises by "
                         "more than TOL (dimensionless, relative to the motion's energy) beyond "
                         f"the inputs' work and the scheme's own allowance (default {ENERGY_TOL:g}; "
                         "'off' disables the check; refused with the other integrators)")
    si.add_argument("--rho-inf", type=float, dest="rho_inf",
                    help="spectral radius of the implicit step at infinite frequency, "
                         f"dimensionless in [0, 1] (default {DEFAULT_RHO_INF:g}; 1 = trapezoidal, "
                         "no damping)")
    si.add_argument("--release", type=float, nargs=3, metavar=("FX", "FY", "FZ"),
                    help="start from the equilibrium under this tip force, N, then release it")
    si.add_argument("--hub-torque", type=float, help="constant hub torque, N*m")
    _add_load_options(si)
    si.add_argument("--no-progress", action="store_true", help="no progress bar")
    si.add_argument("-o", "--output", type=_output_path, required=True, help=".npz file to write")
    _add_pose_options(si)
    si.set_defaults(func=_cmd_simulate)

    vi = sub.add_parser("view", help="show the arm in meshcat, or export a static HTML",
                        description="Show the arm (optionally at a static equilibrium) in the "
                                    "meshcat browser view, or write a self-contained HTML file.")
    vi.add_argument("source", help=src_help)
    _add_load_options(vi)
    vi.add_argument("--equilibrium", action="store_true",
                    help="show the static equilibrium under gravity (implied by a tip load)")
    vi.add_argument("--ghost", action="store_true", help="overlay the undeformed arm")
    vi.add_argument("--reference", choices=("none", "euler-bernoulli", "elastica", "both"),
                    default="none", help="overlay a beam-theory centreline for the same load")
    vi.add_argument("--html", type=_output_path, help="write a self-contained HTML file instead of serving")
    vi.add_argument("--zmq-url", help="use a running meshcat server (tcp://...)")
    vi.add_argument("--package-dir", action="append", metavar="DIR",
                    help="folder holding the packages of package:// meshes (repeatable)")
    vi.add_argument("--open", action="store_true", help="open the browser")
    _add_pose_options(vi)
    vi.set_defaults(func=_cmd_view)

    ex = sub.add_parser("export", help="write the model as MJCF (MuJoCo), SDFormat (Gazebo) or URDF",
                        description="Export a link, an arm or a spliced robot with its springs: "
                                    "MJCF for MuJoCo, SDFormat for Gazebo, or flexchain's URDF "
                                    "(SI units). What a format cannot carry is named in the "
                                    "summary line.")
    ex.add_argument("source", help=src_help)
    ex.add_argument("--format", choices=("mjcf", "sdf", "urdf"), required=True,
                    help="output format")
    ex.add_argument("-o", "--output", type=Path, required=True, help="file to write")
    ex.add_argument("--timestep", type=float,
                    help="MJCF time step, s (default: half the explicit limit 2/omega_max)")
    ex.add_argument("--integrator", choices=("implicitfast", "implicit", "Euler", "RK4"),
                    default="implicitfast", help="MJCF integrator (default implicitfast)")
    ex.add_argument("--no-gravity", action="store_true",
                    help="MJCF without gravity (default 9.80665 m/s^2 along -z)")
    ex.add_argument("--contacts", action="store_true", help="MJCF geoms collide (default: visual only)")
    ex.add_argument("--world", action=argparse.BooleanOptionalAction, default=None,
                    help="fix the root to a 'world' link (default: yes for sdf, no for urdf)")
    ex.add_argument("--gazebo", action="store_true",
                    help=_GAZEBO_HELP + " (URDF; an SDF always has them)")
    ex.set_defaults(func=_cmd_export)

    at = sub.add_parser("attach", help="mount a flexible link below a link of a robot's URDF",
                        description="Add a flexible link below any link of an existing robot "
                                    "URDF at a given pose (m, rad); every added name is prefixed "
                                    "and checked against the robot's.")
    _add_mount_options(at)
    at.add_argument("--parent", required=True, help="robot link that holds the clamp")
    at.add_argument("--xyz", type=float, nargs=3, default=(0.0, 0.0, 0.0),
                    metavar=("X", "Y", "Z"), help="clamp position in the parent link, m")
    at.add_argument("--rpy", type=float, nargs=3, default=(0.0, 0.0, 0.0),
                    metavar=("R", "P", "Y"), help="clamp orientation (roll pitch yaw), rad")
    at.set_defaults(func=_cmd_attach)

    sp = sub.add_parser("splice", help="replace a rigid link of a robot by a flexible one",
                        description="Replace a rigid link of an existing robot URDF by a "
                                    "flexible link of the same length and direction (from the "
                                    "joint that ends it); the rest of the robot hangs on its "
                                    "deformed end. --length is ignored (SI units).")
    _add_mount_options(sp)
    sp.add_argument("--link", required=True, help="the rigid link to replace")
    sp.add_argument("--through", help="child joint that ends the link (default: the only one)")
    sp.add_argument("--bending-axis", type=float, nargs=3, metavar=("X", "Y", "Z"),
                    help="beam y axis in the link's frame, a direction in m (default: the axis "
                         "of the joint that moves the link)")
    sp.add_argument("--mass", choices=("beam", "keep"), default="beam",
                    help="replace the link's mass by the beam's (default) or keep it")
    sp.add_argument("--distribution", choices=("uniform", "clamp", "tip"), default="uniform",
                    help="where a kept mass goes (default uniform along the beam)")
    sp.add_argument("--keep-visuals", action="store_true",
                    help="keep the rigid link's own meshes")
    sp.set_defaults(func=_cmd_splice)

    pa = sub.add_parser("paper", help="reproduce the seed paper's worked example",
                        description="The seed paper's 500 x 80 x 1 mm strip: its table "
                                    "recomputed, its errata, beam theory, the chain and the "
                                    "elastica (SI units; the paper's table in mm and degrees).")
    pa.add_argument("--segments", type=int, default=50, help="chain segments (default 50)")
    pa.add_argument("--json", action="store_true", help="machine-readable output")
    pa.set_defaults(func=_cmd_paper)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args))
    except KeyboardInterrupt:
        output = getattr(args, "output", None) or getattr(args, "html", None)
        where = f" to {str(output)!r}" if output else ""
        print(f"flexchain: interrupted (Ctrl-C): nothing was written{where}", file=sys.stderr)
        return 130
    except (FlexchainError, OSError, RuntimeError) as exc:
        if args.verbose:
            traceback.print_exc()
        message = " ".join(str(exc).split())
        print(f"flexchain: error: {message}", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
