"""Robots of example-robot-data as they come, each bringing what the UR5 and the Panda do not:

- Unitree Z1: a link and a joint both named ``gripperStator``; 19 MB of Collada meshes.
- Talos's left arm: xacro output whose comments hold ``<xacro:`` macros, mimic tags on fixed
  joints, STL meshes.
- TIAGo Pro: continuous wheel joints (two coordinates each in plain Pinocchio), a prismatic
  torso, two arms whose grippers have revolute mimic joints.
- Kinova Jaco2: continuous joints along the arm; Collada meshes.
- SO-100: a link and a joint both named ``gripper``, here with its mesh package missing.

On each, a flexible tube is spliced in place of an arm link and attached under the wrist. The
references never share code with flexchain: plain Pinocchio on the original URDF (forward
kinematics of every frame), Pinocchio's own gravity torques and mass matrix on the loaded model
(the statics residual, the generalized eigenproblem K φ = ω² M φ of the locked robot), and the
bytes of the mesh files the view draws.
"""

from __future__ import annotations

import math
import os
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg

import flexchain as fc
from meshcat_scene import html_commands, scene_objects, scene_properties

#: (URDF under robots/, link to splice, link to attach under)
ROBOTS = {
    "z1": ("z1", "link02", "link06"),
    "talos_arm": ("talos_left_arm", "arm_left_4_link", "arm_left_7_link"),
    "tiago_pro": ("tiago_pro", "arm_left_4_link", "arm_left_7_link"),
    "kinova": ("kinova", "j2s6s200_link_3", "j2s6s200_link_6"),
}
#: An aluminium tube, 20 × 18 mm: EI ≈ 190 N·m²; its length becomes each link's span.
TUBE = fc.Beam.tube(0.3, 0.02, 0.018, youngs_modulus=70e9, density=2700.0)
pytestmark = pytest.mark.filterwarnings("ignore:splice. the flexible link's length:UserWarning")


def _path(name: str) -> Path:
    try:
        return fc.robots.data.robot_data_path(name)
    except fc.errors.RobotDataNotFoundError:
        pytest.skip("example-robot-data is not installed (pip install example-robot-data)")


def _mounted(robot: str, how: str) -> fc.FlexModel:
    path, spliced, holder = ROBOTS[robot]
    link = fc.FlexibleLink(TUBE, segments=4, damping_ratio=0.02)
    if how == "splice":
        return fc.splice(_path(path), spliced, link).load()
    return fc.attach(_path(path), holder, link, ((0.0, 0.0, 0.05), (0.0, -math.pi / 2, 0.0))).load()


@pytest.fixture(scope="module", params=[(r, h) for r in ROBOTS for h in ("splice", "attach")],
                ids=lambda p: f"{p[0]}-{p[1]}")
def mounted(request: pytest.FixtureRequest) -> tuple[str, str, fc.FlexModel]:
    robot, how = request.param
    return robot, how, _mounted(robot, how)


def _pose(rigid: pin.Model, fm: fc.FlexModel,
          rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A random pose of the robot's joints: plain Pinocchio's q (a continuous joint as cos, sin)
    and the flexible model's (one angle per joint, the beam straight)."""
    q_rigid, q = pin.neutral(rigid), fm.neutral()
    for j in range(1, rigid.njoints):
        if not rigid.nqs[j]:
            continue                                  # a mimic joint follows its leader
        i = rigid.idx_qs[j]
        lo, hi = rigid.lowerPositionLimit[i], rigid.upperPositionLimit[i]
        if rigid.nqs[j] == 2:                         # continuous: any angle
            angle = rng.uniform(-math.pi, math.pi)
            q_rigid[i:i + 2] = math.cos(angle), math.sin(angle)
        else:
            angle = rng.uniform(max(lo, -math.pi), min(hi, math.pi))
            q_rigid[i] = angle
        q[fm.model.idx_qs[fm.model.getJointId(rigid.names[j])]] = angle
    return q_rigid, q


# -- kinematics -----------------------------------------------------------------------------------
def test_every_rigid_frame_is_where_plain_pinocchio_puts_it(mounted) -> None:
    """The beam straight, every frame of the original robot (links, joints, fixed joints, each
    found by its name and type) is where Pinocchio puts it on the original URDF, and
    forward_kinematics gives each link's frame by its name even when a joint shares it."""
    robot, how, fm = mounted
    rigid = pin.buildModelFromUrdf(str(_path(ROBOTS[robot][0])), mimic=True)
    rdata = rigid.createData()
    rng = np.random.default_rng(3)
    worst = 0.0
    for _ in range(5):
        q_rigid, q = _pose(rigid, fm, rng)
        pin.framesForwardKinematics(rigid, rdata, q_rigid)
        pin.framesForwardKinematics(fm.model, fm.data, q)
        links = fm.forward_kinematics(q)
        for k, frame in enumerate(rigid.frames[1:], start=1):
            assert fm.model.existFrame(frame.name, frame.type), frame.name
            mine = fm.data.oMf[fm.model.getFrameId(frame.name, frame.type)]
            worst = max(worst, float(np.abs(mine.homogeneous - rdata.oMf[k].homogeneous).max()))
            if frame.type == pin.FrameType.BODY and frame.name in links:
                np.testing.assert_allclose(links[frame.name].homogeneous,
                                           rdata.oMf[k].homogeneous, atol=1e-12)
    assert worst < 1e-12                                 # measured: ~1e-16 (rounding)
    bodies = {f.name for f in rigid.frames if f.type == pin.FrameType.BODY}
    assert bodies - set(fm.frame_names) <= {rigid.frames[1].name}   # all but the root link


def test_a_link_that_shares_a_joints_name_is_the_tip_frame_by_that_name() -> None:
    """The Z1's gripperStator is a link and a fixed joint: as tip frame, the name means the
    link (its body frame), whose pose at q is plain Pinocchio's."""
    fm = fc.splice(_path(ROBOTS["z1"][0]), "link02",
                   fc.FlexibleLink(TUBE, segments=4)).load(tip_frame="gripperStator")
    frame = fm.model.frames[fm.tip_frame_id]
    assert frame.name == "gripperStator" and frame.type == pin.FrameType.BODY
    rigid = pin.buildModelFromUrdf(str(_path(ROBOTS["z1"][0])))
    rdata = rigid.createData()
    q_rigid, q = _pose(rigid, fm, np.random.default_rng(5))
    pin.framesForwardKinematics(rigid, rdata, q_rigid)
    tip = rdata.oMf[rigid.getFrameId("gripperStator", pin.FrameType.BODY)]
    np.testing.assert_allclose(fm.tip_pose(q).homogeneous, tip.homogeneous, atol=1e-12)
    ids = {t: fc.model.kinematics.frame_id(fm.model, "gripperStator", t)
           for t in (pin.FrameType.BODY, pin.FrameType.FIXED_JOINT)}
    assert ids[pin.FrameType.BODY] == fm.tip_frame_id != ids[pin.FrameType.FIXED_JOINT]
    assert fc.model.kinematics.frame_id(fm.model, "no such frame") == fm.model.nframes


# -- statics, modes, simulation -------------------------------------------------------------------
def _held_pose(fm: fc.FlexModel) -> np.ndarray:
    q = fm.neutral()
    for k, i in enumerate(np.flatnonzero(~fm.elastic)):
        q[i] = 0.3 * (-1) ** k
    return q


def test_statics_balance_springs_against_pinocchios_gravity(mounted) -> None:
    """Robot joints held at a pose: on every elastic joint, k (q − q_ref) + g(q) = 0 with
    g from Pinocchio's computeGeneralizedGravity; the robot's joints are not moved."""
    _, _, fm = mounted
    q0 = _held_pose(fm)
    eq = fm.static_equilibrium(q0=q0, gravity=True)
    q = np.asarray(eq.q)
    assert eq.converged
    np.testing.assert_array_equal(q[~fm.elastic], q0[~fm.elastic])
    data = fm.model.createData()
    g = pin.computeGeneralizedGravity(fm.model, data, q)
    e = fm.elastic
    spring = np.asarray(fm.stiffness)[e] * (q[e] - np.asarray(fm.q_ref)[e])
    assert float(np.abs(g[e]).max()) > 0.0              # the beam carries load
    # the solver stops at 1e-10 of the load's moments, the robot's weight times its size
    pin.framesForwardKinematics(fm.model, data, q)
    size = np.ptp([data.oMf[i].translation for i in range(fm.model.nframes)], axis=0).max()
    weight = sum(i.mass for i in fm.model.inertias) * fc.STANDARD_GRAVITY
    np.testing.assert_allclose(spring + g[e], 0.0, atol=1e-9 * weight * size)


def test_modes_of_the_locked_robot_solve_k_phi_equals_omega2_m_phi(mounted) -> None:
    """Robot joints locked, springs at rest: ω² are the eigenvalues of (K, M) restricted to the
    elastic joints, M from Pinocchio's CRBA."""
    _, _, fm = mounted
    e = fm.elastic
    m = pin.crba(fm.model, fm.model.createData(), np.asarray(fm.q_ref))
    m = np.triu(m) + np.triu(m, 1).T
    k = np.diag(np.asarray(fm.stiffness)[e])
    expected = np.sqrt(scipy.linalg.eigh(k, m[np.ix_(e, e)], eigvals_only=True))
    modes = fm.modes(3)
    np.testing.assert_allclose(modes.omegas, expected[:3], rtol=1e-9)


def test_a_robot_held_by_its_static_torques_stays_put_for_a_second(mounted) -> None:
    """From the statics' equilibrium, with the torques that hold it (inverse dynamics at rest)
    applied, 1 s of motion leaves every joint where it was: no coordinate is lost or mixed up
    between the statics, the torques and the integrator (a continuous joint, a mimic joint)."""
    _, _, fm = mounted
    q = np.asarray(fm.static_equilibrium(q0=_held_pose(fm), gravity=True).q)
    tau = fm.inverse_dynamics(q, np.zeros(fm.nv), np.zeros(fm.nv))
    assert np.abs(tau[fm.elastic]).max() < 1e-8 * np.abs(tau).max()    # springs balance
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fc.errors.UnresolvedModeWarning)
        run = fm.simulate(1.0, 0.01, q0=q, torque=tau, progress=False)
    assert run.times[-1] == pytest.approx(1.0)
    # an equilibrium, held: what moves is the statics' residual, grown by the unstable poses
    assert np.abs(run.q - q).max() < 1e-6                  # rad (measured ~1e-11)


# -- the view -------------------------------------------------------------------------------------
def _mesh_bytes(viewer: fc.Viewer) -> int:
    files = {g.meshPath for g in viewer._visual.geometryObjects if os.path.isfile(g.meshPath)}
    return sum(os.path.getsize(f) for f in files)


def _payload(obj: dict) -> bytes | str | None:
    """The mesh file a meshcat object carries (a Collada object's text, an STL's bytes)."""
    if obj["object"].get("data") is not None:
        return obj["object"]["data"]
    data = [g["data"] for g in obj["geometries"] if "data" in g]
    return bytes(data[0].data) if data else None


@pytest.mark.parametrize("robot", ["z1", "talos_arm", "kinova"])
def test_the_page_holds_each_mesh_once_for_the_arm_and_its_ghost(robot: str) -> None:
    """The static HTML of a robot with its ghost: every mesh file drawn twice (arm and ghost)
    but embedded once, compressed; the page beyond meshcat's own script is at most 1.3 times the
    mesh files' bytes (the Z1's 57.5 MB page became ~10 MB for 19 MB of meshes)."""
    import meshcat

    fm = _mounted(robot, "splice")
    with fc.Viewer(fm) as viewer:
        viewer.display(fm.neutral(), ghost=True)
        html = viewer.static_html()
        meshes = _mesh_bytes(viewer)
        names = [g.name for g in viewer._visual.geometryObjects if os.path.isfile(g.meshPath)]
    script = (Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js").stat().st_size
    assert meshes > 1_000_000
    assert len(html) - script <= 1.3 * meshes
    if robot == "z1":
        assert len(html) <= 1.3 * meshes                 # the bound with the script in
    commands = html_commands(html)
    objects = scene_objects(commands)
    for name in names:                                   # both drawn, from the same bytes
        arm = objects[f"/meshcat/flexchain/arm/visuals/{name}"]["object"]
        ghost = objects[f"/meshcat/flexchain/ghost/visuals/{name}"]["object"]
        data = [_payload(arm), _payload(ghost)]
        assert data[0] is not None and data[0] == data[1]
    props = scene_properties(commands)
    assert props[(f"/meshcat/flexchain/ghost/visuals/{names[0]}/<object>", "color")] == \
        list(fc.view.viewer.GHOST_RGBA)                  # a mesh's own colours are overridden


def test_a_spliced_tubes_clamp_is_a_collar_around_its_section() -> None:
    """The clamp of a round tube is a cylinder along the beam around its section, as deep as
    half the diameter, not a slab several diameters tall."""
    res = fc.splice(_path(ROBOTS["z1"][0]), "link02", fc.FlexibleLink(TUBE, segments=4))
    import lxml.etree as et

    clamp = next(v for v in et.fromstring(res.urdf.encode()).iter("visual")
                 if v.find("material").get("name") == "flex_flexchain_clamp")
    cylinder = clamp.find("geometry/cylinder")
    radius, depth = float(cylinder.get("radius")), float(cylinder.get("length"))
    outer = TUBE.section.extent_y / 2
    assert outer < radius <= 1.6 * outer and depth == pytest.approx(outer)
    rpy = [float(v) for v in clamp.find("origin").get("rpy").split()]
    np.testing.assert_allclose(np.abs(pin.rpy.rpyToMatrix(*rpy)[:, 2]), (1.0, 0.0, 0.0),
                               atol=1e-12)               # the collar's axis is the beam's


# -- missing meshes -------------------------------------------------------------------------------
def test_a_robot_whose_mesh_package_is_missing_is_mounted_computed_and_viewed() -> None:
    """The SO-100's meshes named in a package that is not there: attach keeps the paths,
    loading, kinematics (its link and joint both called "gripper") and statics do not need
    them, and the view leaves them out with a warning, drawing the flexible link."""
    text = _path("so100").read_text().replace(
        "package://example-robot-data/", "package://not-installed/")
    res = fc.attach(text, "gripper", fc.FlexibleLink(TUBE, segments=3))
    fm = res.load()
    assert "gripper" in fm.forward_kinematics(fm.neutral())
    assert fm.static_equilibrium(gravity=True).converged
    with pytest.raises(fc.errors.URDFError, match="not-installed"):
        fc.attach(text, "gripper", fc.FlexibleLink(TUBE, segments=3),
                  package_dirs=[fc.robots.data.robot_data_package_dir()])
    with pytest.warns(fc.errors.MissingMeshWarning, match="not-installed") as record:
        viewer = fc.Viewer(fm)
    with viewer:
        viewer.display()
        objects = scene_objects(html_commands(viewer.static_html()))
    assert "package_dirs=" in str(record[0].message)
    drawn = {p.rsplit("/", 1)[-1] for p in objects if "/arm/visuals/" in p}
    assert {"flex_clamp_0", "flex_seg1_0"} <= drawn
    assert not any(name.startswith(("base", "shoulder", "upper_arm")) for name in drawn)
