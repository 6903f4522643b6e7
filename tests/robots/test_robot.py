"""Flexible links in real robots: the UR5 and the Panda of PyPI's example-robot-data.

References are computed without the code under test: the rigid robot's own Pinocchio model
(forward kinematics, gravity torques, RNEA joint wrenches) and closed-form cantilever theory.
"""

from __future__ import annotations

import importlib.metadata
import json
import math
import re
import subprocess
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy
from hypothesis import given, settings
from hypothesis import strategies as st

import flexchain as fc
from conftest import IN_CI, require_tool
from flexchain.cli.main import main
from flexchain.robots.mount import attach, link_span, robot_names, splice
from flexchain.io.spec import load_spec

# -- the robots ------------------------------------------------------------------------------------
def _robots_dir() -> Path | None:
    """example-robot-data's robots/ folder, or None when the package is not installed."""
    try:
        return fc.robots.data.robot_data_path("ur5").parents[2]
    except fc.errors.RobotDataNotFoundError:
        return None


ROBOTS = _robots_dir()


@pytest.fixture(scope="module")
def robots() -> Path:
    if ROBOTS is None:
        message = "example-robot-data is not installed (pip install example-robot-data)"
        if IN_CI:
            pytest.fail(message + "; CI must install it")
        pytest.skip(message)
    return ROBOTS


def _urdf(robots: Path, name: str) -> Path:
    return fc.robots.data.robot_data_path(name)


def _share(robots: Path) -> Path:
    """The package folder of package://example-robot-data/... (Pinocchio's package_dirs)."""
    return fc.robots.data.robot_data_package_dir()


def test_robot_data_paths(robots: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The helper finds the files by the package's install record, and refuses clearly."""
    ur5 = fc.robots.data.robot_data_path("ur5")
    assert ur5.is_file() and ur5.name == "ur5_robot.urdf"
    assert fc.robots.data.robot_data_path("ur_description/urdf/ur5_robot.urdf") == ur5
    # package://example-robot-data/robots/... resolves against the package folder
    assert (fc.robots.data.robot_data_package_dir() / "example-robot-data" / "robots" /
            "ur_description" / "urdf" / "ur5_robot.urdf").samefile(ur5)
    with pytest.raises(fc.errors.RobotDataNotFoundError, match="no robot file 'kuka.urdf'"):
        fc.robots.data.robot_data_path("kuka.urdf")
    for bad in ("", "../../etc/passwd", "/etc/passwd"):
        with pytest.raises(fc.errors.SpecError, match="name"):
            fc.robots.data.robot_data_path(bad)

    def missing(name: str) -> None:
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(importlib.metadata, "distribution", missing)
    with pytest.raises(fc.errors.RobotDataNotFoundError, match="pip install example-robot-data"):
        fc.robots.data.robot_data_path("ur5")
    with pytest.raises(FileNotFoundError):
        fc.robots.data.robot_data_package_dir()


#: An aluminium tube for a UR5 forearm: EI ≈ 1.5e4 N·m², 0.57 kg over 0.39 m.
TUBE = fc.Beam.tube(0.4, 0.06, 0.054, youngs_modulus=70e9, density=2700.0)
# TUBE's 0.4 m is replaced by each link's span (checked with its warning in
# test_splice_says_when_the_spec_length_is_replaced_by_the_span); not repeated for every splice.
pytestmark = pytest.mark.filterwarnings("ignore:splice. the flexible link's length:UserWarning")
#: A thin steel probe for the Panda.
PROBE = fc.Beam.circular(0.3, 0.006, youngs_modulus=200e9, density=7850.0)
#: (robot, link to splice): the UR5 forearm (along z of its frame) and the Panda's forearm
#: panda_link4, whose span (-0.0825, 0.384, 0) is oblique to its frame.
SPLICES = [("ur5", "forearm_link"), ("panda", "panda_link4")]



def _rigid(robots: Path, name: str) -> pin.Model:
    """The rigid robot as its URDF says, mimic joints following (the Panda's second finger):
    Pinocchio's kinematics with mimic joints are checked in tests/model/test_mimic.py."""
    return pin.buildModelFromUrdf(str(_urdf(robots, name)), mimic=True)


def _embed(rigid: pin.Model, fm: fc.FlexModel, q_rigid: np.ndarray) -> np.ndarray:
    """The flexible model's q with the robot's joints at q_rigid and the beam straight."""
    q = fm.neutral()
    for jid in range(1, rigid.njoints):
        if rigid.nqs[jid]:                      # a mimicking joint has no coordinate
            q[fm.model.idx_qs[fm.model.getJointId(rigid.names[jid])]] = q_rigid[rigid.idx_qs[jid]]
    return q


def _robot_part(rigid: pin.Model, fm: fc.FlexModel, q_flex: np.ndarray) -> np.ndarray:
    return np.array([q_flex[fm.model.idx_qs[fm.model.getJointId(rigid.names[j])]]
                     for j in range(1, rigid.njoints) if rigid.nqs[j]])


def _random_q(rigid: pin.Model, rng: np.random.Generator) -> np.ndarray:
    lo = np.maximum(rigid.lowerPositionLimit, -np.pi)
    hi = np.minimum(rigid.upperPositionLimit, np.pi)
    return rng.uniform(lo, hi)


# -- kinematics and mass -----------------------------------------------------------------------------
@pytest.mark.parametrize("name,link", SPLICES)
def test_zero_deflection_keeps_every_original_frame(robots: Path, name: str, link: str) -> None:
    rigid = _rigid(robots, name)
    rdata = rigid.createData()
    res = splice(_urdf(robots, name), link, fc.FlexibleLink(TUBE, segments=12),
                 package_dirs=[_share(robots)])
    fm = res.load()
    assert fm.nv == rigid.nv + 12 and int(fm.elastic.sum()) == 12
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(25):
        qr = _random_q(rigid, rng)
        pin.framesForwardKinematics(rigid, rdata, qr)
        pin.framesForwardKinematics(fm.model, fm.data, _embed(rigid, fm, qr))
        for k, frame in enumerate(rigid.frames):
            if k == 0:
                continue
            assert fm.model.existFrame(frame.name, frame.type), frame.name
            mine = fm.data.oMf[fm.model.getFrameId(frame.name, frame.type)].homogeneous
            worst = max(worst, float(np.abs(mine - rdata.oMf[k].homogeneous).max()))
    assert worst < 1e-9   # measured: ~5e-16


@pytest.mark.parametrize("name,link", SPLICES)
@pytest.mark.parametrize("mode,distribution", [("beam", "uniform"), ("keep", "uniform"),
                                               ("keep", "clamp"), ("keep", "tip")])
def test_total_mass_changes_by_what_was_asked(robots: Path, name: str, link: str, mode: str,
                                              distribution: str) -> None:
    rigid = _rigid(robots, name)
    before = math.fsum(i.mass for i in rigid.inertias)
    flex = fc.FlexibleLink(TUBE, segments=8, tip_mass=0.3)
    res = splice(_urdf(robots, name), link, flex, mass=mode,  # type: ignore[arg-type]
                 distribution=distribution)  # type: ignore[arg-type]
    fm = res.load()
    after = math.fsum(i.mass for i in fm.model.inertias)
    link_mass = rigid.inertias[rigid.getJointId(
        next(j for j in rigid.names if rigid.frames[rigid.getFrameId(link)].parentJoint
             == rigid.getJointId(j)))].mass
    span = link_span(_urdf(robots, name), link)[0]
    beam_mass = TUBE.density * TUBE.area * span
    expected = before + 0.3 + (beam_mass - link_mass if mode == "beam" else 0.0)
    assert after == pytest.approx(expected, rel=1e-12, abs=1e-12)
    assert res.mass_before == pytest.approx(before, rel=1e-12)
    assert res.mass_after == pytest.approx(after, rel=1e-12)
    assert res.mass_change == pytest.approx(expected - before, rel=1e-9, abs=1e-12)
    assert res.removed_mass == (0.0 if (mode, distribution) == ("keep", "clamp") else
                                pytest.approx(link_mass))
    assert "kg" in res.describe()


def test_attach_adds_exactly_the_link_mass(robots: Path) -> None:
    rigid = _rigid(robots, "panda")
    link = fc.FlexibleLink(PROBE, segments=10, tip_mass=0.05)
    res = attach(_urdf(robots, "panda"), "panda_hand", link,
                 ((0.0, 0.0, 0.1034), (0.0, -math.pi / 2, 0.0)))
    fm = res.load()
    assert math.fsum(i.mass for i in fm.model.inertias) == pytest.approx(
        math.fsum(i.mass for i in rigid.inertias) + PROBE.mass + 0.05, rel=1e-12)
    # the clamp sits at the TCP, the probe along the hand's z axis
    q = _random_q(rigid, np.random.default_rng(3))
    rdata = rigid.createData()
    pin.framesForwardKinematics(rigid, rdata, q)
    pin.framesForwardKinematics(fm.model, fm.data, _embed(rigid, fm, q))
    tcp = rdata.oMf[rigid.getFrameId("panda_hand_tcp")]
    base = fm.data.oMf[fm.model.getFrameId("flex_base")]
    np.testing.assert_allclose(base.translation, tcp.translation, atol=1e-12)
    np.testing.assert_allclose(base.rotation[:, 0], tcp.rotation[:, 2], atol=1e-12)
    tip = fm.data.oMf[fm.model.getFrameId("flex_tip")].translation
    np.testing.assert_allclose(tip, tcp.translation + PROBE.length * tcp.rotation[:, 2],
                               atol=1e-12)


# -- dynamics ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name,link", SPLICES)
def test_rnea_and_aba_invert_each_other(robots: Path, name: str, link: str) -> None:
    res = splice(_urdf(robots, name), link, fc.FlexibleLink(TUBE, segments=10, tip_mass=0.2,
                                                            damping_ratio=0.02))
    fm = res.load()
    rng = np.random.default_rng(11)
    for _ in range(5):
        q = fm.neutral() + rng.normal(0.0, 0.05, fm.nv)
        v, a = rng.normal(0.0, 1.0, fm.nv), rng.normal(0.0, 1.0, fm.nv)
        wrench = rng.normal(0.0, 2.0, 6)
        load = dict(tip_force=wrench[:3], tip_moment=wrench[3:])
        tau = fm.inverse_dynamics(q, v, a, **load)
        back = fm.forward_dynamics(q, v, tau, **load)
        # in torque space the round trip is exact to round-off on the largest torque (springs)
        np.testing.assert_allclose(fm.inverse_dynamics(q, v, back, **load), tau,
                                   rtol=0, atol=1e-11 * np.abs(tau).max())
        # in acceleration space to what round-off on the torques (the stiff springs' K q)
        # allows through M⁻¹: ‖δa‖ ≲ ‖M⁻¹‖ · eps · ‖τ‖
        mass = pin.crba(fm.model, fm.data, q)
        mass = np.triu(mass) + np.triu(mass, 1).T
        inv_norm = 1.0 / np.linalg.eigvalsh(mass)[0]
        bound = 10 * inv_norm * np.finfo(float).eps * np.linalg.norm(tau)
        assert np.linalg.norm(back - a) <= bound


def _reference_gravity(rigid: pin.Model, q: np.ndarray, link: str, span: float,
                       direction: np.ndarray, extra: list[tuple[float, float]],
                       remove: bool) -> np.ndarray:
    """Rigid robot's gravity torques with the link's mass removed and point masses added at
    (mass, distance along the span): the beam's weight at its moment arm, by Pinocchio on the
    rigid model."""
    model = rigid.copy()
    jid = model.frames[model.getFrameId(link)].parentJoint
    inertia = model.inertias[jid] if not remove else pin.Inertia.Zero()
    # panda_link4 / forearm_link sit at their joint's origin: the link frame is the joint frame
    placement = model.frames[model.getFrameId(link)].placement
    for mass, s in extra:
        inertia = inertia + pin.Inertia(mass, placement.act(s * direction), np.zeros((3, 3)))
    model.inertias[jid] = inertia
    model.gravity.linear = np.array([0.0, 0.0, -fc.STANDARD_GRAVITY])
    return pin.computeGeneralizedGravity(model, model.createData(), q)


@pytest.mark.parametrize("name,link", SPLICES)
@pytest.mark.parametrize("mode", ["beam", "keep-clamp"])
def test_gravity_torques_are_the_rigid_robots_plus_the_beams_weight(
        robots: Path, name: str, link: str, mode: str) -> None:
    rigid = _rigid(robots, name)
    span, direction, _ = link_span(_urdf(robots, name), link)
    payload = 0.4
    flex = fc.FlexibleLink(TUBE, segments=20, tip_mass=payload)
    kw = {"mass": "beam"} if mode == "beam" else {"mass": "keep", "distribution": "clamp"}
    fm = splice(_urdf(robots, name), link, flex, **kw).load()  # type: ignore[arg-type]
    beam_mass = TUBE.density * TUBE.area * span
    rng = np.random.default_rng(5)
    worst = 0.0
    for _ in range(4):
        qr = _random_q(rigid, rng)
        eq = fm.static_equilibrium(q0=_embed(rigid, fm, qr))
        assert np.abs(eq.tip_displacement).max() < 1e-3 * span     # small deflection
        tau = _robot_part(rigid, fm, eq.actuator_torque)
        extra = [(payload, span)] + ([(beam_mass, span / 2)] if mode == "beam" else [])
        ref = _reference_gravity(rigid, qr, link, span, direction, extra,
                                 remove=(mode == "beam"))
        scale = np.abs(ref).max()
        worst = max(worst, float(np.abs(tau - ref).max() / scale))
    assert worst < 5e-3, worst   # measured ~1e-5 (the deflection moves the masses slightly)


def _end_load_in_world(rigid: pin.Model, q: np.ndarray, child_joint: str,
                       end: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Force and moment (about ``end``) that the robot beyond ``child_joint`` puts on the
    link's end, world axes, from the rigid robot's RNEA joint wrench (static, gravity only)."""
    model = rigid.copy()
    model.gravity.linear = np.array([0.0, 0.0, -fc.STANDARD_GRAVITY])
    data = model.createData()
    pin.rnea(model, data, q, np.zeros(model.nv), np.zeros(model.nv))
    pin.forwardKinematics(model, data, q)             # rnea leaves oMi alone
    jid = model.getJointId(child_joint)
    support = data.oMi[jid].act(data.f[jid])          # about the world origin, world axes
    force = -support.linear
    moment = -support.angular - np.cross(end, force)   # move to the end point
    return force, moment


@pytest.mark.parametrize("pose", [
    np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
    np.array([0.7, -0.5, 0.5, 0.9, 0.4, -1.2]),     # turned, upper arm tilted, forearm level
])
def test_horizontal_forearm_sags_as_beam_theory(robots: Path, pose: np.ndarray) -> None:
    rigid = _rigid(robots, "ur5")
    payload = 1.5
    flex = fc.FlexibleLink(TUBE, segments=50, tip_mass=payload)
    res = splice(_urdf(robots, "ur5"), "forearm_link", flex)
    fm = res.load()
    eq = fm.static_equilibrium(q0=_embed(rigid, fm, pose))
    # the rigid robot: where the forearm is and what hangs on its end
    data = rigid.createData()
    pin.framesForwardKinematics(rigid, data, pose)
    start = data.oMi[rigid.getJointId("elbow_joint")]
    end = data.oMi[rigid.getJointId("wrist_1_joint")].translation
    axis = (end - start.translation) / np.linalg.norm(end - start.translation)
    assert abs(axis[2]) < 1e-10        # horizontal (the URDF writes pi/2 to 11 digits)
    bend = start.rotation @ np.array([0.0, 1.0, 0.0])             # elbow axis
    up = np.cross(axis, bend)                                      # the beam's z
    force, moment = _end_load_in_world(rigid, pose, "wrist_1_joint", end)
    g = fc.STANDARD_GRAVITY
    force = force + np.array([0.0, 0.0, -payload * g])
    length, ei = res.length, TUBE.EI
    w = TUBE.density * TUBE.area * g
    # cantilever along `axis`, bending about `bend`: w(L) = F L³/3EI + q L⁴/8EI − M L²/2EI
    f_z = float(force @ up)
    m_y = float(moment @ bend)
    q_z = -w * float(np.array([0.0, 0.0, 1.0]) @ up)
    sag_theory = f_z * length**3 / (3 * ei) + q_z * length**4 / (8 * ei) \
        - m_y * length**2 / (2 * ei)
    pin.framesForwardKinematics(fm.model, fm.data, eq.q)
    tip1 = fm.data.oMf[fm.model.getFrameId("flex_tip")].translation.copy()
    pin.framesForwardKinematics(fm.model, fm.data, _embed(rigid, fm, pose))
    tip0 = fm.data.oMf[fm.model.getFrameId("flex_tip")].translation.copy()
    sag = float((tip1 - tip0) @ up)
    assert sag < 0
    assert sag == pytest.approx(sag_theory, rel=1e-3)   # measured: see the report
    # the CLI summary's theory agrees with this independent one
    from flexchain.analysis.load_frame import static_summary

    summary = static_summary(fm, eq)
    assert summary["euler_bernoulli_local"][2] == pytest.approx(sag_theory, rel=1e-9)
    assert summary["link_end_displacement_local"][2] == pytest.approx(sag, rel=1e-9)


def _ur5_held(robots: Path) -> tuple[fc.FlexModel, "fc.StaticResult"]:
    rigid = _rigid(robots, "ur5")
    fm = splice(_urdf(robots, "ur5"), "forearm_link",
                fc.FlexibleLink(TUBE, segments=10, tip_mass=0.5, damping_ratio=0.02)).load()
    pose = np.array([0.3, -0.8, 1.1, -0.4, 0.6, 0.2])
    return fm, fm.static_equilibrium(q0=_embed(rigid, fm, pose))


@pytest.mark.parametrize("integrator", fc.analysis.simulate.INTEGRATORS)
def test_holding_torques_hold_the_robot_still(robots: Path, integrator: str) -> None:
    fm, eq = _ur5_held(robots)
    hold = eq.actuator_torque[~fm.elastic]
    if integrator == "explicit":     # within its stability limit (1e-6 s here), briefly
        dt = 0.5 * fm.critical_time_step(about=eq)
        duration = 400 * dt
    else:
        dt, duration = 2e-3, 0.1
    traj = fm.simulate(duration, dt=dt, q0=eq.q, torque=hold, integrator=integrator,
                       progress=False)
    assert np.abs(traj.q - eq.q).max() < 1e-9


@pytest.mark.parametrize("integrator,dt,tolerance", [
    ("newmark", 5e-4, 2e-3),      # measured 5.6e-4 (O(dt²))
    ("implicit", 5e-4, 1e-3),     # measured 2.8e-4
    ("implicit", 2e-3, 5e-3),     # measured 1.6e-3
])
def test_released_robot_falls_alike_in_every_integrator(robots: Path, integrator: str,
                                                        dt: float, tolerance: float) -> None:
    """Let go (no torque), the robot falls; each scheme against BDF at tight tolerances, as a
    fraction of the largest joint motion after 50 ms."""
    fm, eq = _ur5_held(robots)
    ref = fm.simulate(0.05, q0=eq.q, integrator="bdf", rtol=1e-8, atol=1e-10, progress=False)
    run = fm.simulate(0.05, dt=dt, q0=eq.q, integrator=integrator, progress=False)
    fall_ref = (ref.q[-1] - eq.q)[~fm.elastic]
    fall = (run.q[-1] - eq.q)[~fm.elastic]
    assert np.abs(fall_ref).max() > 1e-2                         # it does fall
    assert np.abs(fall - fall_ref).max() < tolerance * np.abs(fall_ref).max()


def test_modes_and_linear_model_of_the_whole_robot(robots: Path) -> None:
    rigid = _rigid(robots, "ur5")
    fm = splice(_urdf(robots, "ur5"), "forearm_link",
                fc.FlexibleLink(TUBE, segments=10, tip_mass=0.5)).load()
    eq = fm.static_equilibrium(q0=_embed(rigid, fm, np.zeros(6)))
    locked = fm.modes(4, about=eq, actuated="locked")
    free = fm.modes(fm.nv, about=eq, actuated="free")
    assert locked.frequencies.size == 4 and np.all(locked.frequencies > 0)
    # freeing the robot's joints can only lower every frequency (Rayleigh)
    free_elastic = free.frequencies[free.frequencies > 1e-6 * locked.frequencies[0]]
    assert free_elastic.size >= 4
    lin = fm.linearize(about=eq, actuated="locked")
    omega = np.sort(np.abs(np.linalg.eigvals(lin.A).imag))[::2][:4]
    np.testing.assert_allclose(omega / (2 * np.pi), locked.frequencies, rtol=1e-6)


def test_any_named_frame_is_the_tip(robots: Path) -> None:
    res = splice(_urdf(robots, "ur5"), "forearm_link", fc.FlexibleLink(TUBE, segments=50))
    fm = res.load(tip_frame="tool0")
    assert fm.tip_frame == "tool0"
    rigid = _rigid(robots, "ur5")
    q0 = _embed(rigid, fm, np.zeros(6))
    force = np.array([0.0, 0.0, -50.0])
    eq = fm.static_equilibrium(tip_force=force, gravity=False, q0=q0)
    pin.framesForwardKinematics(fm.model, fm.data, eq.q)
    np.testing.assert_allclose(eq.tip_position,
                               fm.data.oMf[fm.model.getFrameId("tool0")].translation, atol=1e-15)
    # the forearm's end sees the force and its moment about the end: hand statics
    data = rigid.createData()
    pin.framesForwardKinematics(rigid, data, np.zeros(6))
    end = data.oMi[rigid.getJointId("wrist_1_joint")].translation
    start = data.oMi[rigid.getJointId("elbow_joint")]
    tool = data.oMf[rigid.getFrameId("tool0")].translation
    axis = (end - start.translation) / np.linalg.norm(end - start.translation)
    bend = start.rotation @ np.array([0.0, 1.0, 0.0])
    up = np.cross(axis, bend)
    moment = np.cross(tool - end, force)
    length, ei = res.length, TUBE.EI
    theory = float(force @ up) * length**3 / (3 * ei) - float(moment @ bend) * length**2 / (2 * ei)
    pin.framesForwardKinematics(fm.model, fm.data, eq.q)
    tip1 = fm.data.oMf[fm.model.getFrameId("flex_tip")].translation.copy()
    pin.framesForwardKinematics(fm.model, fm.data, q0)
    tip0 = fm.data.oMf[fm.model.getFrameId("flex_tip")].translation.copy()
    assert float((tip1 - tip0) @ up) == pytest.approx(theory, rel=1e-3)


# -- files and names ---------------------------------------------------------------------------------------
def _written(robots: Path, tmp: Path) -> list[Path]:
    out = []
    for name, link in SPLICES:
        for mode in ("beam", "keep"):
            res = splice(_urdf(robots, name), link, fc.FlexibleLink(TUBE, segments=5),
                         mass=mode)  # type: ignore[arg-type]
            out.append(res.write(tmp / f"{name}_{mode}.urdf"))
    probe = fc.FlexibleLink(PROBE, segments=5, tip_mass=0.01, name_prefix="probe_")
    out.append(attach(_urdf(robots, "panda"), "panda_hand", probe,
                      ((0, 0, 0.1034), (0, -math.pi / 2, 0))).write(tmp / "panda_probe.urdf"))
    once = attach(_urdf(robots, "ur5"), "tool0", fc.FlexibleLink(PROBE, segments=4))
    twice = attach(once.urdf, "upper_arm_link", fc.FlexibleLink(PROBE, segments=3),
                   prefix="second_")
    out.append(twice.write(tmp / "ur5_two_links.urdf"))
    pendulum = robots / "double_pendulum_description/urdf/double_pendulum_continuous.urdf"
    out.append(attach(pendulum, "link2", fc.FlexibleLink(PROBE, segments=3)).write(
        tmp / "pendulum.urdf"))
    return out


@pytest.mark.slow
def test_every_written_file_passes_check_urdf_and_yourdfpy(robots: Path, tmp_path: Path) -> None:
    exe = require_tool("check_urdf", "apt-get install liburdfdom-tools")
    for path in _written(robots, tmp_path):
        robot = yourdfpy.URDF.load(str(path), load_meshes=False, build_scene_graph=False)
        assert robot.validate(), path.name
        out = subprocess.run([exe, str(path)], capture_output=True, text=True, timeout=60)
        assert out.returncode == 0 and "Successfully Parsed XML" in out.stdout, out.stdout
        fm = fc.load(path)
        names = [(f.name, f.type) for f in fm.model.frames]
        assert len(names) == len(set(names)), path.name


def test_names_never_clash(robots: Path) -> None:
    ur5 = _urdf(robots, "ur5")
    original = robot_names(ur5)
    assert "base" in original                      # the UR5 has its own `base`
    res = splice(ur5, "forearm_link", fc.FlexibleLink(TUBE, segments=5))
    assert not set(res.added_names) & original
    assert all(n.startswith("flex_") for n in res.added_names)
    assert {"flex_base", "flex_flexchain_beam", "flex_mount"} <= set(res.added_names)
    # an unprefixed chain would add `base`: refused, naming the clash
    chain = fc.chain.discretize(fc.FlexibleLink(TUBE, segments=3))
    with pytest.raises(fc.errors.NameClashError, match="base"):
        attach(ur5, "tool0", chain)
    # a chain with prefixed names mounts as it is, its mount joint named after its root
    chain = fc.chain.discretize(fc.FlexibleLink(TUBE, segments=3, name_prefix="c_"))
    mounted = attach(ur5, "tool0", chain)
    assert "c_base_mount" in mounted.added_names
    assert all(n.startswith("c_") for n in mounted.added_names)
    # mounting twice with the same prefix clashes; with another one, both load
    with pytest.raises(fc.errors.NameClashError, match="flex_j1"):
        attach(res.urdf, "tool0", fc.FlexibleLink(PROBE, segments=3))
    both = attach(res.urdf, "tool0", fc.FlexibleLink(PROBE, segments=3), prefix="probe_")
    fm = both.load()
    assert len(fm.links) == 2 and fm.tip_frame == "probe_tip"
    with pytest.raises(fc.errors.SpecError, match="prefix"):
        attach(ur5, "tool0", fc.FlexibleLink(PROBE, segments=3), prefix="")


@settings(max_examples=25, deadline=None)
@given(st.text(alphabet="abcdefghijklmnopqrstuvwxyz_", min_size=1, max_size=8))
def test_any_prefix_either_mounts_cleanly_or_names_the_clash(prefix: str) -> None:
    if ROBOTS is None:
        pytest.skip("example-robot-data is not installed")
    ur5 = _urdf(ROBOTS, "ur5")
    link = fc.FlexibleLink(PROBE, segments=2)
    original = robot_names(ur5)
    try:
        res = attach(ur5, "wrist_3_link", link, prefix=prefix)
    except fc.errors.NameClashError as exc:
        assert any(name in str(exc) for name in original)
        return
    assert not set(res.added_names) & original
    fm = res.load()
    assert fm.nv == 6 + 2


def test_robots_as_they_come(robots: Path, tmp_path: Path) -> None:
    # xacro output with mimic joints: the Panda's second finger mimics the first, and stays so
    res = splice(_urdf(robots, "panda"), "panda_link4", fc.FlexibleLink(TUBE, segments=4),
                 package_dirs=[_share(robots)])
    assert '<mimic joint="panda_finger_joint1"' in res.urdf
    assert res.reparented_joints == ("panda_joint5",)
    # package:// meshes are checked against package_dirs
    with pytest.raises(fc.errors.URDFError, match="package_dirs"):
        splice(_urdf(robots, "ur5"), "forearm_link", fc.FlexibleLink(TUBE, segments=4),
               package_dirs=[tmp_path])
    # relative mesh paths are made absolute against the robot file's folder
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "arm.stl").write_text("solid arm\nendsolid arm\n")
    text = ('<robot name="r"><link name="a"/><link name="b"><visual><geometry>'
            '<mesh filename="meshes/arm.stl"/></geometry></visual></link>'
            '<joint name="j" type="revolute"><parent link="a"/><child link="b"/>'
            '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
            '</robot>')
    (tmp_path / "r.urdf").write_text(text)
    out = attach(tmp_path / "r.urdf", "b", fc.FlexibleLink(PROBE, segments=2))
    assert f'filename="{(tmp_path / "meshes" / "arm.stl").resolve()}"' in out.urdf
    # unprocessed xacro is refused with a hint
    with pytest.raises(fc.errors.URDFError, match="xacro"):
        attach('<robot xmlns:xacro="x"><xacro:macro name="m"/></robot>', "a",
               fc.FlexibleLink(PROBE, segments=2))
    with pytest.raises(fc.errors.SpecError, match="link_name"):
        splice(_urdf(robots, "ur5"), "no_such_link", fc.FlexibleLink(TUBE, segments=2))


# -- the CLI summary in the load's frame -------------------------------------------------------------------
def _cli_json(capsys: pytest.CaptureFixture[str], *args: str) -> dict:
    assert main(list(args)) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("rpy", [(0.0, 0.0, 0.0), (0.0, -math.pi / 2, 0.0), (0.3, 0.9, -2.1),
                                 (math.pi / 2, 0.0, math.pi / 3)])
def test_cli_deflection_perpendicular_to_the_link_is_pl3_over_3ei(
        robots: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str],
        rpy: tuple[float, float, float]) -> None:
    n, force = 50, 0.2
    link = fc.FlexibleLink(PROBE, segments=n)
    res = attach(_urdf(robots, "ur5"), "wrist_3_link", link, ((0.01, 0.02, 0.03), rpy))
    path = res.write(tmp_path / "probe.urdf")
    # the link's axes in the world at the robot's zero pose, from the rigid robot
    rigid = _rigid(robots, "ur5")
    data = rigid.createData()
    pin.framesForwardKinematics(rigid, data, np.zeros(6))
    axes = data.oMf[rigid.getFrameId("wrist_3_link")].rotation @ pin.rpy.rpyToMatrix(*rpy)
    world = axes @ np.array([0.0, 0.0, force])       # perpendicular to the link, in its plane
    args = [f"{x:.17f}" for x in world]      # argparse takes -1e-05 for an option, not -0.00001
    out = _cli_json(capsys, "static", str(path), "--tip-force", *args, "--no-gravity",
                    "--json")
    theory = force * PROBE.length**3 / (3 * PROBE.EI)
    assert out["euler_bernoulli_deflection"] == pytest.approx(theory, rel=1e-12)
    assert out["euler_bernoulli_along_load"] == pytest.approx(theory, rel=1e-12)
    # the chain: Hencky's −1/(4N²) and the geometric nonlinearity (δ/L ~ 4e-4) are both < 2e-4
    assert out["deflection"] == pytest.approx(theory, rel=2e-4)
    assert out["tip_displacement_along_load"] == pytest.approx(theory, rel=2e-4)
    assert 0 <= out["shortening"] < 1e-3 * theory
    assert "euler_bernoulli_tip_deflection" not in out   # the world-z formula is not applied


def test_cli_attach_and_splice(robots: Path, tmp_path: Path,
                               capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "ur5_flex.urdf"
    assert main(["splice", str(_urdf(robots, "ur5")), "--link", "forearm_link", "--section",
                 "tube", "--outer-diameter", "0.06", "--inner-diameter", "0.054",
                 "--youngs-modulus", "70e9", "--density", "2700", "--segments", "10",
                 "--package-dir", str(_share(robots)), "-o", str(out)]) == 0
    assert "forearm_link" in capsys.readouterr().out
    assert fc.load(out).nv == 16
    modes = _cli_json(capsys, "modes", str(out), "--count", "2", "--json")
    assert len(modes["frequencies_hz"]) == 2
    assert "euler_bernoulli_hz" not in modes      # a lone cantilever's formula does not apply
    probe = tmp_path / "probe.urdf"
    assert main(["attach", str(_urdf(robots, "panda")), "--parent", "panda_hand", "--xyz", "0",
                 "0", "0.1034", "--rpy", "0", "-1.5707963267948966", "0", "--section",
                 "circular", "--diameter", "0.006", "--length", "0.3", "--segments", "8",
                 "-o", str(probe)]) == 0
    assert fc.load(probe).nv == 8 + 8          # the second finger follows the first
    assert main(["splice", str(_urdf(robots, "ur5")), "--link", "nope", "-o",
                 str(tmp_path / "x.urdf")]) == 1
    assert "link_name" in capsys.readouterr().err


# -- the other options -------------------------------------------------------------------------------------
def test_bending_axis_through_and_keep_visuals(robots: Path) -> None:
    ur5 = _urdf(robots, "ur5")
    rigid = _rigid(robots, "ur5")
    res = splice(ur5, "forearm_link", fc.FlexibleLink(TUBE, segments=6),
                 bending_axis=(1.0, 0.0, 0.3), keep_visuals=True)
    assert "meshes/ur5/visual/forearm.dae" in res.urdf        # the rigid mesh kept
    fm = res.load()
    q = _random_q(rigid, np.random.default_rng(2))
    rdata = rigid.createData()
    pin.framesForwardKinematics(rigid, rdata, q)
    pin.framesForwardKinematics(fm.model, fm.data, _embed(rigid, fm, q))
    forearm = rdata.oMf[rigid.getFrameId("forearm_link")]
    # the elastic joints turn about the forearm's x axis (the given axis made perpendicular to
    # the span, z): joint axis = local y of the beam = forearm x
    jid = fm.model.getJointId("flex_j3")
    axis_world = fm.data.oMi[jid].rotation @ np.array([0.0, 1.0, 0.0])
    np.testing.assert_allclose(axis_world, forearm.rotation[:, 0], atol=1e-12)
    tool = rdata.oMf[rigid.getFrameId("tool0")].homogeneous
    np.testing.assert_allclose(fm.data.oMf[fm.model.getFrameId("tool0")].homogeneous, tool,
                               atol=1e-9)
    # a lateral link bends about the beam's z = x × y instead
    lateral = splice(ur5, "forearm_link", fc.FlexibleLink(TUBE, segments=6, plane="lateral"))
    lm = lateral.load()
    pin.forwardKinematics(lm.model, lm.data, _embed(rigid, lm, q))
    jid = lm.model.getJointId("flex_j3")
    elbow = rdata.oMi[rigid.getJointId("elbow_joint")].rotation @ np.array([0.0, 1.0, 0.0])
    span = forearm.rotation[:, 2]
    np.testing.assert_allclose(lm.data.oMi[jid].rotation @ np.array([0.0, 0.0, 1.0]),
                               np.cross(span, elbow), atol=1e-12)
    # a link with several child joints needs `through`
    panda = _urdf(robots, "panda")
    with pytest.raises(fc.errors.SpecError, match="through"):
        splice(panda, "panda_hand", fc.FlexibleLink(PROBE, segments=3))
    hand = splice(panda, "panda_hand", fc.FlexibleLink(PROBE, segments=3),
                  through="panda_hand_tcp_joint")
    assert hand.length == pytest.approx(0.1034, rel=1e-15)
    assert set(hand.reparented_joints) == {"panda_hand_tcp_joint", "panda_finger_joint1",
                                           "panda_finger_joint2"}
    with pytest.raises(fc.errors.SpecError, match="bending_axis"):
        splice(ur5, "forearm_link", fc.FlexibleLink(TUBE, segments=3), bending_axis=(0, 0, 2))
    with pytest.raises(fc.errors.SpecError, match="mass"):
        splice(ur5, "forearm_link", fc.FlexibleLink(TUBE, segments=3), mass="half")  # type: ignore[arg-type]
    with pytest.raises(fc.errors.SpecError, match="origin"):
        attach(ur5, "tool0", fc.FlexibleLink(PROBE, segments=3), origin=np.eye(3))


def test_hostile_robot_files_are_refused(tmp_path: Path) -> None:
    bomb = ('<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaa">]>'
            '<robot name="&a;"><link name="x"/></robot>')
    with pytest.raises(fc.errors.URDFError, match="DTD"):
        attach(bomb, "x", fc.FlexibleLink(PROBE, segments=2))
    with pytest.raises(fc.errors.URDFError, match="malformed"):
        attach("<robot><link name='x'></robot>", "x", fc.FlexibleLink(PROBE, segments=2))
    with pytest.raises(fc.errors.URDFError, match="not found"):
        splice(tmp_path / "missing.urdf", "x", fc.FlexibleLink(PROBE, segments=2))


def test_attached_probe_gravity_torques(robots: Path) -> None:
    """The probe's weight at its moment arm, on the rigid Panda's own model (within 0.5 %)."""
    rigid = _rigid(robots, "panda")
    tip_mass = 0.05
    link = fc.FlexibleLink(PROBE, segments=20, tip_mass=tip_mass)
    offset = np.array([0.0, 0.0, 0.1034])
    fm = attach(_urdf(robots, "panda"), "panda_hand", link,
                (offset, (0.0, -math.pi / 2, 0.0))).load()
    model = rigid.copy()
    hand = model.frames[model.getFrameId("panda_hand")]
    jid = hand.parentJoint
    axis = np.array([0.0, 0.0, 1.0])        # the probe along the hand's z
    for mass, s in ((PROBE.mass, PROBE.length / 2), (tip_mass, PROBE.length)):
        model.inertias[jid] = model.inertias[jid] + pin.Inertia(
            mass, hand.placement.act(offset + s * axis), np.zeros((3, 3)))
    model.gravity.linear = np.array([0.0, 0.0, -fc.STANDARD_GRAVITY])
    rng = np.random.default_rng(9)
    worst = 0.0
    for _ in range(4):
        q = _random_q(rigid, rng)
        eq = fm.static_equilibrium(q0=_embed(rigid, fm, q))
        ref = pin.computeGeneralizedGravity(model, model.createData(), q)
        tau = _robot_part(rigid, fm, eq.actuator_torque)
        worst = max(worst, float(np.abs(tau - ref).max() / np.abs(ref).max()))
    assert worst < 5e-3, worst


@settings(max_examples=20, deadline=None)
@given(st.sampled_from("abxyz_"), st.text(alphabet="abcxyz_0123456789-.", max_size=5),
       st.booleans(), st.floats(0.0, 1.0))
def test_a_prefixed_link_prefixes_every_name_it_writes(first: str, rest: str, hub: bool,
                                                       tip_mass: float) -> None:
    prefix = first + rest
    link = fc.FlexibleLink(PROBE, segments=3, tip_mass=tip_mass, name_prefix=prefix,
                           hub=fc.Hub(1e-3, "z") if hub else None)
    names = robot_names(fc.urdf_string(link))
    assert names and all(n.startswith(prefix) for n in names), names


def test_cli_static_on_a_robot_with_a_named_tip(robots: Path, tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    path = splice(_urdf(robots, "ur5"), "forearm_link",
                  fc.FlexibleLink(TUBE, segments=20)).write(tmp_path / "ur5.urdf")
    out = _cli_json(capsys, "static", str(path), "--tip-frame", "tool0", "--tip-force", "0", "0",
                    "-20", "--json")
    fm = fc.load(path, tip_frame="tool0")
    eq = fm.static_equilibrium(tip_force=(0, 0, -20.0))
    np.testing.assert_allclose(out["tip_position"], eq.tip_position, atol=1e-15)
    assert out["load_direction"] == [0.0, 0.0, -1.0]
    assert out["tip_displacement_along_load"] == pytest.approx(-eq.tip_displacement[2])


def test_viewer_draws_the_robots_meshes_with_the_coloured_link(robots: Path,
                                                                tmp_path: Path) -> None:
    fm = splice(_urdf(robots, "ur5"), "forearm_link", fc.FlexibleLink(TUBE, segments=5)).load()
    with fc.Viewer(fm) as viewer:      # example-robot-data's folder is searched by default
        geoms = viewer._visual.geometryObjects
        meshes = [g.name for g in geoms if g.meshPath.endswith(".dae")]
        assert len(meshes) == 6        # every UR5 link but the replaced forearm
        assert {"flex_seg1_0", "flex_clamp_0"} <= {g.name for g in geoms}
        eq = fm.static_equilibrium()
        viewer.display(eq.q, color_by="moment", ghost=True)
        assert viewer._colorbar is not None and viewer._colorbar[0] == pytest.approx(
            np.abs(fm.passive_torque(eq.q)).max())
        html = viewer.save_html(tmp_path / "ur5.html").read_text()
        assert "flexchain-colorbar" in html
        assert len(html) > 2_000_000      # the meshes are embedded (a bare chain: 0.9 MB)


def test_summary_with_tip_frames_off_the_link_end(robots: Path) -> None:
    from flexchain.analysis.load_frame import static_summary

    res = attach(_urdf(robots, "ur5"), "wrist_3_link", fc.FlexibleLink(PROBE, segments=10))
    # a load on another branch of the robot does not bend the probe
    other = res.load(tip_frame="shoulder_link")
    eq = other.static_equilibrium(tip_force=(0.0, 0.0, -5.0), gravity=False)
    s = static_summary(other, eq)
    assert s["euler_bernoulli_deflection"] == 0.0 and s["deflection"] < 1e-15
    # a load part-way along the probe: no end-load theory
    mid = res.load(tip_frame="flex_seg5")
    eq = mid.static_equilibrium(tip_force=(0.0, 0.0, -0.1), gravity=False)
    s = static_summary(mid, eq)
    assert s["euler_bernoulli_deflection"] is None and s["deflection"] > 0


_angle = st.floats(-math.pi, math.pi, allow_nan=False)
_offset = st.floats(-0.5, 0.5, allow_nan=False)


@settings(max_examples=20, deadline=None)
@given(st.tuples(_offset, _offset, _offset), st.tuples(_angle, _angle, _angle),
       st.sampled_from(["base_link", "forearm_link", "wrist_3_link", "tool0", "world"]))
def test_attached_clamp_sits_at_the_given_pose(xyz: tuple[float, float, float],
                                               rpy: tuple[float, float, float],
                                               parent: str) -> None:
    if ROBOTS is None:
        pytest.skip("example-robot-data is not installed")
    rigid = _rigid(ROBOTS, "ur5")
    fm = attach(_urdf(ROBOTS, "ur5"), parent, fc.FlexibleLink(PROBE, segments=2),
                (xyz, rpy)).load()
    q = _random_q(rigid, np.random.default_rng(abs(hash((xyz, rpy))) % 2**32))
    data = rigid.createData()
    pin.framesForwardKinematics(rigid, data, q)
    pin.framesForwardKinematics(fm.model, fm.data, _embed(rigid, fm, q))
    expected = data.oMf[rigid.getFrameId(parent)] * pin.SE3(pin.rpy.rpyToMatrix(*rpy),
                                                            np.array(xyz))
    got = fm.data.oMf[fm.model.getFrameId("flex_base")]
    np.testing.assert_allclose(got.homogeneous, expected.homogeneous, atol=1e-9)
    tip = fm.data.oMf[fm.model.getFrameId("flex_tip")].translation
    np.testing.assert_allclose(tip, expected.act(np.array([PROBE.length, 0.0, 0.0])), atol=1e-9)


def test_continuous_joints_become_unbounded_revolute_ones(robots: Path) -> None:
    pendulum = robots / "double_pendulum_description/urdf/double_pendulum_continuous.urdf"
    rigid = pin.buildModelFromUrdf(str(pendulum))
    assert rigid.nq == 2 * rigid.nv                         # (cos, sin) per joint
    res = attach(pendulum, "link2", fc.FlexibleLink(PROBE, segments=4),
                 ((0.0, 0.0, 0.2), (0.0, -math.pi / 2, 0.0)))
    assert res.converted_joints == ("joint1", "joint2") and "unbounded" in res.describe()
    fm = res.load()
    assert fm.nv == 2 + 4
    data = rigid.createData()
    for theta in ([0.3, -2.0], [3.0, 5.5], [-7.0, 0.1]):          # beyond ±π too
        q_rigid = np.array([c for t in theta for c in (math.cos(t), math.sin(t))])
        pin.framesForwardKinematics(rigid, data, q_rigid)
        q = fm.neutral()
        q[[fm.joint_names.index("joint1"), fm.joint_names.index("joint2")]] = theta
        pin.framesForwardKinematics(fm.model, fm.data, q)
        for k, frame in enumerate(rigid.frames):
            if k:
                mine = fm.data.oMf[fm.model.getFrameId(frame.name, frame.type)]
                np.testing.assert_allclose(mine.homogeneous, data.oMf[k].homogeneous, atol=1e-12)
    kept = attach(pendulum, "link2", fc.FlexibleLink(PROBE, segments=4), continuous="keep")
    assert kept.converted_joints == () and 'type="continuous"' in kept.urdf
    with pytest.raises(fc.errors.URDFError, match="continuous"):
        kept.load()


# -- an Arm mounted on a robot ---------------------------------------------------------------------------
@pytest.mark.slow
def test_attach_mounts_a_whole_arm(robots: Path, tmp_path: Path) -> None:
    """A two-joint arm (rigid upper link, spatial and axial flexible forearm) on a UR5's tool0:
    every name it writes is prefixed, its driven joints actuated, its elastic joints elastic,
    the mass is the robot's plus the arm's (closed form), the robot's frames are unchanged."""
    exe = require_tool("check_urdf", "apt-get install liburdfdom-tools")
    fore = fc.FlexibleLink(PROBE, segments=3, name_prefix="fore_", bending="spatial", axial=True)
    arm = fc.Arm((fc.DrivenJoint("shoulder", "z", rotor_inertia=1e-4, gear_ratio=50.0),
                  fc.RigidLink("upper", 0.2, 1.0), fc.DrivenJoint("elbow", "y"), fore),
                 payload_mass=0.1)
    ur5 = _urdf(robots, "ur5")
    res = attach(ur5, "tool0", arm, ((0.0, 0.0, 0.05), (0.0, -math.pi / 2, 0.0)))
    original = robot_names(ur5)
    assert not set(res.added_names) & original
    assert all(n.startswith("flex_") for n in res.added_names), res.added_names
    assert set(robot_names(res.urdf)) == original | set(res.added_names)
    path = res.write(tmp_path / "ur5_arm.urdf")
    assert yourdfpy.URDF.load(str(path), load_meshes=False, build_scene_graph=False).validate()
    out = subprocess.run([exe, str(path)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and "Successfully Parsed XML" in out.stdout, out.stdout

    fm = fc.load(path)
    rigid = _rigid(robots, "ur5")
    # mass: the robot's plus the rigid link, the probe (rho A L) and the payload, kg
    probe = 7850.0 * math.pi * 0.003**2 * 0.3   # PROBE: 6 mm diameter, 0.3 m of steel
    assert math.fsum(i.mass for i in fm.model.inertias) == pytest.approx(
        math.fsum(i.mass for i in rigid.inertias) + 1.0 + probe + 0.1, rel=1e-12)
    # roles: the robot's 6 joints and the arm's 2 driven ones actuated; 3 nodes x (2 bending +
    # torsion + axial) elastic
    robot_joints = tuple(rigid.names[j] for j in range(1, rigid.njoints))
    assert fm.actuated_joint_names == robot_joints + ("flex_shoulder", "flex_elbow")
    elastic = [n for n, e in zip(fm.joint_names, fm.elastic) if e]
    assert len(elastic) == 3 * 4 and all(n.startswith("flex_fore_j") for n in elastic)
    assert fm.nv == 6 + 2 + 12 and fm.tip_frame == "flex_tool"
    k = fm.armature[fm.model.idx_vs[fm.model.getJointId("flex_shoulder")]]
    assert k == pytest.approx(50.0**2 * 1e-4, rel=1e-12)
    assert fm.arm is not None and fm.arm.name_prefix == "flex_"
    # zero deflection, arm joints at 0: the robot's frames are the rigid robot's, and the arm
    # lies straight along tool0's z axis from 0.05 m out (rigid 0.2 m + probe 0.3 m)
    rdata = rigid.createData()
    for seed in range(5):
        q = _random_q(rigid, np.random.default_rng(seed))
        pin.framesForwardKinematics(rigid, rdata, q)
        pin.framesForwardKinematics(fm.model, fm.data, _embed(rigid, fm, q))
        for fid, frame in enumerate(rigid.frames):
            got = fm.data.oMf[fm.model.getFrameId(frame.name, frame.type)]
            np.testing.assert_allclose(got.homogeneous, rdata.oMf[fid].homogeneous, atol=1e-12)
        tool0 = rdata.oMf[rigid.getFrameId("tool0")]
        tip = fm.data.oMf[fm.model.getFrameId("flex_tool")].translation
        np.testing.assert_allclose(tip, tool0.translation + (0.05 + 0.5) * tool0.rotation[:, 2],
                                   atol=1e-12)
    # the prefix is applied to every name, and an empty one is refused
    other = attach(ur5, "tool0", arm, prefix="left_")
    assert all(n.startswith("left_") for n in other.added_names)
    with pytest.raises(fc.errors.SpecError, match="prefix"):
        attach(ur5, "tool0", arm, prefix="")


# -- mimic joints ----------------------------------------------------------------------------------------
def test_the_pandas_second_finger_follows_the_first(robots: Path) -> None:
    """The Panda's panda_finger_joint2 mimics panda_finger_joint1: loaded, it has no coordinate
    and moves with the first finger. References: Pinocchio's plain parse of the original robot
    (every joint independent) at q_finger2 = q_finger1, and the robot's own total mass."""
    res = attach(_urdf(robots, "panda"), "panda_hand", fc.FlexibleLink(PROBE, segments=3),
                 ((0.0, 0.0, 0.1034), (0.0, -math.pi / 2, 0.0)))
    assert fc.model.mimic.mimic_joints(res.urdf) == {"panda_finger_joint2": "panda_finger_joint1"}
    with warnings.catch_warnings():
        warnings.simplefilter("error", fc.model.mimic.MimicJointWarning)
        fm = res.load()
    assert fm.nv == 7 + 1 + 3 and "panda_finger_joint2" not in fm.joint_names
    assert fm.mimic_joints == {"panda_finger_joint2": ("panda_finger_joint1", 1.0, 0.0)}
    plain = pin.buildModelFromUrdf(str(_urdf(robots, "panda")))
    data = plain.createData()
    rng = np.random.default_rng(11)
    for _ in range(5):
        q_plain = rng.uniform(plain.lowerPositionLimit, plain.upperPositionLimit)
        q_plain[plain.idx_qs[plain.getJointId("panda_finger_joint2")]] = \
            q_plain[plain.idx_qs[plain.getJointId("panda_finger_joint1")]]   # finger 2 = 1
        q = fm.neutral()
        for jid in range(1, plain.njoints):
            if plain.names[jid] in fm.joint_names:
                q[fm.joint_names.index(plain.names[jid])] = q_plain[plain.idx_qs[jid]]
        pin.framesForwardKinematics(plain, data, q_plain)
        frames = fm.forward_kinematics(q)
        for name in ("panda_leftfinger", "panda_rightfinger", "panda_hand"):
            np.testing.assert_allclose(frames[name].homogeneous,
                                       data.oMf[plain.getFrameId(name)].homogeneous, atol=1e-12)
        # both fingers' masses move with the one coordinate: RNEA and ABA invert each other
        v, tau = rng.normal(size=fm.nv), rng.normal(size=fm.nv)
        a = fm.forward_dynamics(q, v, tau)
        np.testing.assert_allclose(fm.inverse_dynamics(q, v, a), tau, atol=1e-9)
    # loaded as independent, the second finger has its own coordinate, and the warning says so
    with pytest.warns(fc.model.mimic.MimicJointWarning, match="'panda_finger_joint2' \\(mimics "
                      "'panda_finger_joint1'\\)"):
        independent = res.load(mimic="independent")
    assert independent.nv == fm.nv + 1
    assert "panda_finger_joint2" in independent.actuated_joint_names
    # a file without mimic joints loads silently either way
    with warnings.catch_warnings():
        warnings.simplefilter("error", fc.model.mimic.MimicJointWarning)
        attach(_urdf(robots, "ur5"), "tool0", fc.FlexibleLink(PROBE, segments=3)).load(
            mimic="independent")
    assert fc.model.mimic.mimic_joints(fc.urdf_string(fc.FlexibleLink(PROBE, segments=3))) == {}


def test_cli_mounts_spatial_links_and_arms(robots: Path, tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    ur5 = _urdf(robots, "ur5")
    out = tmp_path / "ur5_spatial.urdf"
    assert main(["splice", str(ur5), "--link", "forearm_link", "--section", "tube",
                 "--outer-diameter", "0.06", "--inner-diameter", "0.054", "--youngs-modulus",
                 "70e9", "--density", "2700", "--segments", "5", "--bending", "spatial",
                 "--axial", "-o", str(out)]) == 0
    fm = fc.load(out)
    assert fm.nv == 6 + 5 * 4 and int(fm.elastic.sum()) == 5 * 4
    # an arm spec (TOML) attaches as well: its driven joints join the robot's actuated ones
    spec = Path(__file__).resolve().parents[2] / "examples" / "two_link_arm.toml"
    arm = load_spec(spec)
    assert isinstance(arm, fc.Arm)
    out = tmp_path / "ur5_arm.urdf"
    assert main(["attach", str(ur5), "--parent", "tool0", "--spec", str(spec),
                 "-o", str(out)]) == 0
    fm = fc.load(out)
    assert fm.nv == 6 + arm.dofs
    assert fm.actuated_joint_names[6:] == tuple("flex_" + j.name for j in arm.joints)


def test_splice_says_when_the_spec_length_is_replaced_by_the_span(robots: Path) -> None:
    """A spec length other than the link's span is replaced, with a warning and in describe()."""
    ur5 = _urdf(robots, "ur5")
    span, _, _ = link_span(ur5, "forearm_link")
    short = fc.Beam.tube(0.2, 0.06, 0.054, youngs_modulus=70e9, density=2700.0)
    with pytest.warns(UserWarning, match=r"length 0\.2 m is replaced by the span"):
        res = splice(ur5, "forearm_link", fc.FlexibleLink(short, segments=5))
    assert res.length == pytest.approx(span, rel=1e-12)
    assert res.given_length == 0.2
    assert "the spec's 0.2 m replaced by the link's span" in res.describe()
    exact = fc.Beam.tube(span, 0.06, 0.054, youngs_modulus=70e9, density=2700.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)     # the span given: nothing to say
        res = splice(ur5, "forearm_link", fc.FlexibleLink(exact, segments=5))
    assert "replaced by the link's span" not in res.describe()


def test_cli_splice_states_the_replaced_length_without_a_python_warning(
        robots: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "ur5_flex.urdf"
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        assert main(["splice", str(_urdf(robots, "ur5")), "--link", "forearm_link", "--section",
                     "tube", "--outer-diameter", "0.06", "--inner-diameter", "0.054",
                     "--length", "0.2", "--youngs-modulus", "70e9", "--density", "2700",
                     "--segments", "4", "-o", str(out)]) == 0
    printed = capsys.readouterr()
    assert "the spec's 0.2 m replaced by the link's span" in printed.out
    assert "Warning" not in printed.err


@pytest.mark.parametrize("prefix", ["a--", "x-", "b--c_"])
def test_prefixes_with_hyphens_write_well_formed_xml(robots: Path, prefix: str) -> None:
    """Names may hold "--", XML comments may not: every written file still parses."""
    link = fc.FlexibleLink(PROBE, segments=3, tip_mass=0.1, name_prefix=prefix)
    text = fc.urdf_string(link)
    assert all(n.startswith(prefix) for n in robot_names(text))
    assert fc.load(text).nv == 3
    res = attach(_urdf(robots, "ur5"), "tool0", link)
    assert res.load().nv == 6 + 3


# -- children part-way along a spliced link ------------------------------------------------------------
_LIMIT = '<limit lower="-3" upper="3" effort="10" velocity="1"/>'
_INERTIAL = ('<inertial><origin xyz="{c} 0 0"/><mass value="{m}"/><inertia ixx="1e-3" '
             'iyy="2e-3" izz="2e-3" ixy="0" ixz="0" iyz="0"/></inertial>')
#: base -j1-> arm (0.4 m along x, to j2) -j2-> hand; on arm, part-way: a camera bracket
#: off the link's line (fixed, 0.15 m along), a side arm on the line (revolute, 0.2 m along)
#: and a counterweight behind the joint (fixed, -0.05 m).
MID_LINK = f"""<robot name="mid">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="arm"/>
    <axis xyz="0 1 0"/>{_LIMIT}</joint>
  <link name="arm">{_INERTIAL.format(c=0.2, m=2.0)}</link>
  <joint name="j2" type="revolute"><parent link="arm"/><child link="hand"/>
    <origin xyz="0.4 0 0"/><axis xyz="0 0 1"/>{_LIMIT}</joint>
  <link name="hand">{_INERTIAL.format(c=0.05, m=0.5)}</link>
  <joint name="bracket" type="fixed"><parent link="arm"/><child link="camera"/>
    <origin xyz="0.15 0.01 0.03" rpy="0.1 0.2 0.3"/></joint>
  <link name="camera">{_INERTIAL.format(c=0.0, m=0.2)}</link>
  <joint name="side" type="revolute"><parent link="arm"/><child link="side_arm"/>
    <origin xyz="0.2 0 0"/><axis xyz="1 0 0"/>{_LIMIT}</joint>
  <link name="side_arm">{_INERTIAL.format(c=0.05, m=0.3)}</link>
  <joint name="back" type="fixed"><parent link="arm"/><child link="weight"/>
    <origin xyz="-0.05 0 0"/></joint>
  <link name="weight">{_INERTIAL.format(c=0.0, m=1.0)}</link>
</robot>"""
STEEL = fc.Beam.circular(0.4, 0.02, youngs_modulus=200e9, density=7850.0)


def _piece_at(link: fc.FlexibleLink, s: float) -> str:
    """The piece whose span holds arc length s, from the layout's joint positions (by hand)."""
    x = link.joint_positions()
    below = [i + 1 for i, xi in enumerate(x) if xi <= s]
    return f"flex_seg{below[-1]}" if below else "flex_clamp"


def test_children_part_way_along_hang_where_they_sit() -> None:
    link = fc.FlexibleLink(STEEL, segments=20)
    res = splice(MID_LINK, "arm", link, through="j2")
    parents = dict(zip(res.reparented_joints, res.new_parents))
    assert parents == {"j2": "flex_tip", "bracket": _piece_at(link, 0.15),
                       "side": _piece_at(link, 0.2)}
    assert "back" not in parents                        # behind the clamp: left on the arm
    assert f"side now hangs on {_piece_at(link, 0.2)!r}" in res.describe()
    fm = res.load(tip_frame="flex_tip")
    rigid = pin.buildModelFromXML(MID_LINK)
    rdata = rigid.createData()
    rng = np.random.default_rng(2)
    worst = 0.0
    for _ in range(20):
        qr = rng.uniform(-3, 3, rigid.nq)
        pin.framesForwardKinematics(rigid, rdata, qr)
        pin.framesForwardKinematics(fm.model, fm.data, _embed(rigid, fm, qr))
        for k, frame in enumerate(rigid.frames):
            if k:
                got = fm.data.oMf[fm.model.getFrameId(frame.name, frame.type)]
                worst = max(worst, float(np.abs(got.homogeneous
                                                - rdata.oMf[k].homogeneous).max()))
    assert worst < 1e-12


def test_a_child_part_way_along_moves_with_the_beam_there() -> None:
    """A tip load P bends the spliced arm: the side arm's joint, 0.2 m along, moves by the
    cantilever's w(s) = P s²(3L − s)/(6EI). The chain's pieces are straight between joints,
    so the error falls as 1/N²: measured −1.0e-3, −1.6e-4, −4.0e-5 relative at N = 20, 50, 100
    (≈ −0.4/N²); the bound at N = 50 is 3e-4. The counterweight behind the clamp does not
    move."""
    link = fc.FlexibleLink(STEEL, segments=50)
    fm = splice(MID_LINK, "arm", link, through="j2").load(tip_frame="flex_tip")
    force = -5.0
    eq = fm.static_equilibrium(tip_force=(0.0, 0.0, force), gravity=False, q0=fm.neutral())
    before = fm.forward_kinematics(fm.neutral())
    after = fm.forward_kinematics(eq.q)
    length, ei = STEEL.length, STEEL.EI
    for name, s in (("side_arm", 0.2), ("camera", 0.15)):
        w = force * s**2 * (3 * length - s) / (6 * ei)
        moved = after[name].translation - before[name].translation
        if name == "side_arm":
            assert moved[2] == pytest.approx(w, rel=3e-4)
        # the child keeps its pose relative to its piece
        piece = _piece_at(link, s)
        rel0 = before[piece].inverse() * before[name]
        rel1 = after[piece].inverse() * after[name]
        np.testing.assert_allclose(rel1.homogeneous, rel0.homogeneous, atol=1e-12)
    np.testing.assert_allclose(after["weight"].homogeneous, before["weight"].homogeneous,
                               atol=1e-15)


# -- the robot's pose from the command line ----------------------------------------------------------
_UR5_JOINTS = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
               "wrist_2_joint", "wrist_3_joint")
#: A thinner tube than TUBE, so that the printed sag (mm, 4 decimals) resolves 1e-4 of it.
THIN = fc.Beam.tube(0.4, 0.03, 0.027, youngs_modulus=70e9, density=2700.0)


@pytest.fixture(scope="module")
def ur5_thin(robots: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("pose") / "ur5_thin.urdf"
    splice(_urdf(robots, "ur5"), "forearm_link",
           fc.FlexibleLink(THIN, segments=50, tip_mass=1.5)).write(out)
    return out


@pytest.mark.parametrize("pose", [
    np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
    np.array([0.7, -0.5, 0.5, 0.9, 0.4, -1.2]),     # turned, upper arm tilted, forearm level
])
def test_cli_pose_sag_of_a_horizontal_forearm_is_beam_theory(
        robots: Path, ur5_thin: Path, capsys: pytest.CaptureFixture[str],
        pose: np.ndarray) -> None:
    """`flexchain static --pose ...`: the spliced forearm, level, sags under its own weight, the
    1.5 kg payload and the wrist it carries as the cantilever formula for that direction says,
    computed here from the rigid robot (its RNEA wrench at wrist_1_joint) and beam theory:
    w(L) = F L³/3EI + q L⁴/8EI − M L²/2EI. Measured: the chain sags 1.6e-4 and 1.4e-4 less
    (relative) at the two poses (Hencky's −1/(4N²) = −1e-4 at N = 50, and the uniform load's
    own); the bound is 3e-4 (the issue asks for 0.1 %), plus half the printed 4th decimal of a
    mm for the printed line."""
    rigid = _rigid(robots, "ur5")
    data = rigid.createData()
    pin.framesForwardKinematics(rigid, data, pose)
    start = data.oMi[rigid.getJointId("elbow_joint")]
    end = data.oMi[rigid.getJointId("wrist_1_joint")].translation
    axis = (end - start.translation) / np.linalg.norm(end - start.translation)
    assert abs(axis[2]) < 1e-10                         # level
    bend = start.rotation @ np.array([0.0, 1.0, 0.0])   # the elbow axis
    up = np.cross(axis, bend)
    force, moment = _end_load_in_world(rigid, pose, "wrist_1_joint", end)
    g = fc.STANDARD_GRAVITY
    force = force + np.array([0.0, 0.0, -1.5 * g])
    length, ei = link_span(_urdf(robots, "ur5"), "forearm_link")[0], THIN.EI
    q_z = -THIN.density * THIN.area * g * float(up[2])
    sag = (float(force @ up) * length**3 / (3 * ei) + q_z * length**4 / (8 * ei)
           - float(moment @ bend) * length**2 / (2 * ei))
    args = [f"{n}={float(v)!r}" for n, v in zip(_UR5_JOINTS, pose)]
    out = _cli_json(capsys, "static", str(ur5_thin), "--pose", *args, "--json")
    assert np.allclose(np.array(out["link_axes"])[:, 0], axis, atol=1e-9)
    assert out["link_end_displacement_local"][2] == pytest.approx(sag, rel=3e-4)
    assert out["euler_bernoulli_local"][2] == pytest.approx(sag, rel=1e-9)
    # the printed line, in mm
    assert main(["static", str(ur5_thin), "--pose", *args]) == 0
    text = capsys.readouterr().out
    line = next(x for x in text.splitlines() if x.startswith("link frame"))
    printed = float(line.split("deflection")[1].split("mm")[0])
    assert printed == pytest.approx(abs(sag) * 1e3, rel=3e-4, abs=0.5e-4)
    # a tip force perpendicular to the link, gravity off: PL³/3EI at this pose (Hencky's
    # −1/(4N²) = −1e-4 at N = 50; the bound 2e-4)
    push = 20.0 * up
    out = _cli_json(capsys, "static", str(ur5_thin), "--pose", *args, "--no-gravity",
                    "--tip-force", *(f"{c:.15f}" for c in push), "--json")
    theory = 20.0 * length**3 / (3 * ei)
    assert out["deflection"] == pytest.approx(theory, rel=2e-4)
    assert out["tip_displacement_along_load"] == pytest.approx(theory, rel=2e-4)
    assert out["euler_bernoulli_deflection"] == pytest.approx(theory, rel=1e-9)


def test_cli_pose_refuses_what_is_not_a_driven_joint(
        robots: Path, ur5_thin: Path, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    for args, message in [
        (["nope=0.1"], "--pose 'nope' is not a joint: expected a driven joint "
                       "(shoulder_pan_joint, "),
        (["flex_j3=0.1"], "--pose 'flex_j3' is an elastic joint of the flexible link"),
        (["elbow_joint"], "expected JOINT=VALUE"),
        (["elbow_joint=abc"], "elbow_joint='abc' is invalid: expected a number"),
        (["elbow_joint=1", "elbow_joint=2"], "given twice"),
        (["elbow_joint=7"], "outside the joint's limits [-3.14159, 3.14159]"),
    ]:
        assert main(["static", str(ur5_thin), "--pose", *args]) == 1
        assert message in capsys.readouterr().err, args
    # a mimicking joint is named, with the joint to set instead
    probe = attach(_urdf(robots, "panda"), "panda_hand", fc.FlexibleLink(PROBE, segments=3))
    path = probe.write(tmp_path / "probe.urdf")
    assert main(["static", str(path), "--pose", "panda_finger_joint2=0.01"]) == 1
    assert "follows 'panda_finger_joint1'" in capsys.readouterr().err
    # --mimic independent gives the second finger a coordinate, and says so in a note
    with warnings.catch_warnings():
        warnings.simplefilter("error", fc.model.mimic.MimicJointWarning)
        assert main(["static", str(path), "--mimic", "independent", "--pose",
                     "panda_finger_joint2=0.01", "panda_joint4=-2.0", "--no-gravity"]) == 0
    printed = capsys.readouterr()
    assert "flexchain: note: the URDF has mimic joints" in printed.err
    assert "Warning" not in printed.err
    # modes, simulate and view take the pose too
    modes = _cli_json(capsys, "modes", str(path), "--pose", "panda_joint4=-2.0",
                      "panda_finger_joint1=0.02", "--count", "2", "--json")
    assert len(modes["frequencies_hz"]) == 2
    out = tmp_path / "run.npz"
    assert main(["simulate", str(path), "--pose", "panda_joint4=-2.0", "--duration", "0.002",
                 "--dt", "0.001", "--no-progress", "--no-gravity", "-o", str(out)]) == 0
    capsys.readouterr()
    with np.load(out) as run:
        fm = fc.load(path)
        assert run["q"][0][fm.joint_names.index("panda_joint4")] == -2.0
    html = tmp_path / "pose.html"
    assert main(["view", str(path), "--pose", "panda_joint4=-2.0", "--package-dir",
                 str(_share(robots)), "--html", str(html)]) == 0
    assert html.stat().st_size > 0


def test_cli_pose_checks_every_driven_joint_not_only_those_given(
        robots: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The Panda's joint 4 has limits [−3.0718, −0.0698] rad (read here from its URDF with
    lxml): a pose that leaves it at its default 0 is refused naming it, its value, its range and
    how to set it, whichever joints were given (none, or another one); once it is set, the rest
    at 0 is inside every other limit and the pose is accepted. It once ran with joint 4 at 0."""
    from lxml import etree

    urdf = etree.parse(str(_urdf(robots, "panda"))).getroot()
    limits = {str(j.get("name")): (float(j.find("limit").get("lower")),
                                   float(j.find("limit").get("upper")))
              for j in urdf.findall("joint") if j.get("type") in ("revolute", "prismatic")}
    lo, hi = limits["panda_joint4"]
    assert hi < 0.0
    assert all(a <= 0.0 <= b for n, (a, b) in limits.items() if n != "panda_joint4")
    path = attach(_urdf(robots, "panda"), "panda_hand",
                  fc.FlexibleLink(PROBE, segments=3)).write(tmp_path / "probe.urdf")
    want = (f"the driven joint 'panda_joint4' is at 0 rad (not set by --pose: its default), "
            f"outside its limits [{lo:g}, {hi:g}] rad: set it with --pose panda_joint4=VALUE")
    for command in (["static"], ["modes"], ["static", "--mimic", "independent"]):
        for pose in ([], ["--pose", "panda_joint1=0.1"], ["--pose", "panda_finger_joint1=0.02"]):
            assert main([command[0], str(path), *command[1:], *pose]) == 1, (command, pose)
            assert want in capsys.readouterr().err, (command, pose)
    assert main(["static", str(path), "--pose", "panda_joint1=0.1", f"panda_joint4={hi!r}",
                 "--no-gravity"]) == 0
    capsys.readouterr()


# -- several trees of frames ------------------------------------------------------------------------------
def _tree(body: str) -> str:
    return f'<robot name="trees"><link name="a"/>{body}</robot>'


_B = f'<link name="b">{_INERTIAL.format(c=0.1, m=1.0)}</link>'
_JAB = f'<joint name="j" type="revolute"><parent link="a"/><child link="b"/>' \
       f'<axis xyz="0 0 1"/>{_LIMIT}</joint>'


#: A flexible link's URDF without its <robot> element, root link "base".
_FLEX_BODY = fc.urdf_string(fc.FlexibleLink(PROBE, segments=2)).split("<robot", 1)[1] \
    .split(">", 1)[1]


@pytest.mark.parametrize("body,message", [
    (_B + _JAB + '<link name="c"/><link name="d"/><joint name="k" type="fixed">'
     '<parent link="c"/><child link="d"/></joint>', "2 root links, 'a', 'c'"),
    (_B + _JAB + '<link name="camera"/>', "2 root links, 'a', 'camera'"),
    (_B + _JAB + '<link name="c"/><joint name="m" type="fixed"><parent link="a"/>'
     '<child link="c"/></joint><joint name="k" type="fixed"><parent link="c"/>'
     '<child link="b"/></joint>', "link 'b' is the child of two joints, 'j' and 'k'"),
    (_B + _JAB + '<joint name="k" type="fixed"><parent link="b"/><child link="ghost"/></joint>',
     "joint 'k' names child link 'ghost', which is not a link"),
    (_B + '<link name="c"/><joint name="j" type="fixed"><parent link="b"/><child link="c"/>'
     '</joint><joint name="k" type="fixed"><parent link="c"/><child link="b"/></joint>',
     "links 'b', 'c' form a cycle of joints, not reached from the root link 'a'"),
    (_B + '<joint name="j" type="fixed"><child link="b"/></joint>', "joint 'j' has no <parent"),
])
def test_what_is_not_one_tree_is_refused_by_name(body: str, message: str) -> None:
    """urdfdom and Pinocchio refuse several roots without naming a joint, and Pinocchio drops
    a cycle or a second parent without a word (check_urdf accepts both): refused by name, by
    attach, splice and load alike."""
    text = _tree(body)
    for call in (lambda: attach(text, "b", fc.FlexibleLink(PROBE, segments=2)),
                 lambda: splice(text, "b", fc.FlexibleLink(PROBE, segments=2)),
                 lambda: fc.load(text.replace("</robot>", '<joint name="mnt" type="fixed">'
                                              '<parent link="a"/><child link="base"/></joint>'
                                              + _FLEX_BODY))):
        with pytest.raises(fc.errors.URDFError, match=re.escape(message)):
            call()


@pytest.mark.slow
def test_trees_hung_from_one_world_link_mount_and_load(tmp_path: Path) -> None:
    """xacro output often puts a robot and its surroundings under one `world` link with fixed
    joints: accepted, and every frame stays where Pinocchio's plain parse of the file puts it."""
    robot = ('<robot name="cell"><link name="world"/>'
             '<joint name="to_a" type="fixed"><parent link="world"/><child link="a"/>'
             '<origin xyz="0 0 0.5"/></joint><link name="a"/>' + _B + _JAB +
             '<joint name="to_table" type="fixed"><parent link="world"/><child link="table"/>'
             f'<origin xyz="1 0 0"/></joint><link name="table">{_INERTIAL.format(c=0, m=5)}'
             '</link><joint name="slide" type="prismatic"><parent link="table"/>'
             f'<child link="cart"/><axis xyz="1 0 0"/>{_LIMIT}</joint>'
             f'<link name="cart">{_INERTIAL.format(c=0, m=1)}</link></robot>')
    res = attach(robot, "b", fc.FlexibleLink(PROBE, segments=4), ((0.1, 0, 0), (0, 0, 0)))
    fm = res.load()
    assert fm.actuated_joint_names == ("j", "slide") and fm.nv == 2 + 4
    rigid = pin.buildModelFromXML(robot)
    data = rigid.createData()
    q = np.array([0.4, -0.3])
    pin.framesForwardKinematics(rigid, data, q)
    frames = fm.forward_kinematics(_embed(rigid, fm, q))
    for name in ("a", "b", "table", "cart"):
        np.testing.assert_allclose(frames[name].homogeneous,
                                   data.oMf[rigid.getFrameId(name)].homogeneous, atol=1e-15)
    exe = require_tool("check_urdf", "apt-get install liburdfdom-tools")
    path = res.write(tmp_path / "cell.urdf")
    assert subprocess.run([exe, str(path)], capture_output=True).returncode == 0


@settings(max_examples=40, deadline=None)
@given(s=st.floats(-0.1, 0.6), dy=st.floats(-0.05, 0.05), dz=st.floats(-0.05, 0.05),
       rpy=st.tuples(*[st.floats(-3.0, 3.0)] * 3), segments=st.integers(1, 12),
       layout=st.sampled_from(fc.description.link.LAYOUTS))
def test_any_child_of_a_spliced_link_keeps_its_place(s: float, dy: float, dz: float,
                                                     rpy: tuple[float, float, float],
                                                     segments: int, layout: str) -> None:
    """A child anywhere on or off the 0.4 m link (behind the clamp, part-way, beyond the end):
    undeformed, its frame is where the original robot puts it, and it hangs on a piece whose
    span holds its arc length (hand-computed from the layout's joint positions)."""
    extra = (f'<joint name="extra" type="fixed"><parent link="arm"/><child link="thing"/>'
             f'<origin xyz="{s!r} {dy!r} {dz!r}" rpy="{rpy[0]!r} {rpy[1]!r} {rpy[2]!r}"/>'
             f'</joint><link name="thing">{_INERTIAL.format(c=0.01, m=0.1)}</link></robot>')
    robot = MID_LINK.replace("</robot>", extra)
    link = fc.FlexibleLink(STEEL, segments=segments, layout=layout)
    res = splice(robot, "arm", link, through="j2")
    parents = dict(zip(res.reparented_joints, res.new_parents))
    length = STEEL.length
    if s <= 0.0:
        assert "extra" not in parents
    elif s >= length * (1 - 1e-12):
        assert parents["extra"] == "flex_tip"
    else:
        x = np.concatenate([[0.0], link.joint_positions(), [length]])
        names = ["flex_clamp"] + [f"flex_seg{i}" for i in range(1, segments + 1)]
        holding = {names[i] for i in range(len(names))
                   if x[i] - 1e-9 <= s <= x[i + 1] + 1e-9 and x[i + 1] > x[i]}
        assert parents["extra"] in holding
    fm = res.load(tip_frame="flex_tip")
    rigid = pin.buildModelFromXML(robot)
    rdata = rigid.createData()
    qr = np.array([0.3, -1.1, 0.7])
    pin.framesForwardKinematics(rigid, rdata, qr)
    pin.framesForwardKinematics(fm.model, fm.data, _embed(rigid, fm, qr))
    got = fm.data.oMf[fm.model.getFrameId("thing")].homogeneous
    np.testing.assert_allclose(got, rdata.oMf[rigid.getFrameId("thing")].homogeneous,
                               atol=1e-12)
