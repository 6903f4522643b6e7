"""Exporters cross-checked in the simulators themselves: MuJoCo (MJCF, MjSpec) and SDFormat.

MuJoCo is an independent rigid-body engine: its static equilibrium (a root solve of its own
forces), its mass matrix (``mj_fullM``) and its time integration are compared with flexchain's.
SDFormat's own URDF converter (``ign sdf -p``) is the reference for the SDF writer.
"""

from __future__ import annotations

import math
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import scipy.linalg
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from lxml import etree

import flexchain as fc
import mujoco_reference
from conftest import require_module, require_tool
from flexchain.cli.main import main
from flexchain.export.source import as_tree

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture
def mujoco() -> Any:
    return require_module("mujoco", "mujoco")


@pytest.fixture
def paper_link(paper_beam: fc.Beam) -> fc.FlexibleLink:
    """examples/paper_arm.toml: the seed paper's strip, N = 50, 0.2 kg payload."""
    return fc.FlexibleLink(paper_beam, segments=50, tip_mass=0.2)


def _site(mj: Any, m: Any, name: str = "tip") -> int:
    sid = mj.mj_name2id(m, mj.mjtObj.mjOBJ_SITE, name)
    assert sid >= 0
    return int(sid)


# -- MuJoCo ---------------------------------------------------------------------------------------
def test_mujoco_static_tip_deflection_matches(mujoco: Any, paper_link: fc.FlexibleLink) -> None:
    # MuJoCo's own equilibrium: qfrc_passive (its springs) - qfrc_bias + J^T F = 0, root-solved.
    m = mujoco.MjModel.from_xml_string(fc.to_mjcf(paper_link, gravity=False))
    site = _site(mujoco, m)
    force = np.array([0.0, 0.0, -2.0])
    sol, _, mj_tip = mujoco_reference.equilibrium(mujoco, m, site, force)
    assert sol.success
    eq = fc.build(paper_link).static_equilibrium(tip_force=force, gravity=False)
    # measured agreement ~1e-13 relative; the bound is 0.05 %
    assert mj_tip[2] == pytest.approx(eq.tip_position[2], rel=5e-4)
    assert np.allclose(mj_tip, eq.tip_position, rtol=0, atol=1e-9)
    assert -mj_tip[2] == pytest.approx(0.0615184, abs=1e-7)   # the elastica's 61.518 mm


def test_mujoco_frequencies_match(mujoco: Any, paper_link: fc.FlexibleLink) -> None:
    m = mujoco.MjModel.from_xml_string(fc.to_mjcf(paper_link))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    w2 = scipy.linalg.eigh(np.diag(m.jnt_stiffness), mujoco_reference.full_mass(mujoco, m, d),
                           eigvals_only=True)
    mj_hz = np.sqrt(w2[:3]) / (2 * math.pi)
    ours = fc.build(paper_link).natural_frequencies(3)
    assert np.allclose(mj_hz, ours, rtol=5e-4, atol=0)
    # Same K and M (to 1e-15): the frequencies differ only by the eigensolvers' round-off, a
    # backward error ~ n·eps relative to the largest eigenvalue, so ω_i² moves by up to
    # n·eps·ω_max² (and f_i by half that relative to ω_i²)
    bound = 0.5 * w2.size * np.finfo(float).eps * w2.max() / w2[:3]
    assert np.all(np.abs(mj_hz / ours - 1) < bound)
    assert mj_hz[0] == pytest.approx(1.718196, abs=1e-6)   # the figures


def _slew_torque(t: float) -> float:
    """A rest-to-rest slew: one period of 0.05 sin(2πt/0.4) N·m, then nothing."""
    return 0.05 * math.sin(2 * math.pi * t / 0.4) if t < 0.4 else 0.0


def test_mujoco_hub_slew_matches(mujoco: Any) -> None:
    beam = fc.Beam.rectangular(0.5, 0.001, 0.08, 200e9, 7850.0)
    link = fc.FlexibleLink(beam, segments=10, plane="lateral", damping_ratio=0.01,
                           hub=fc.Hub(inertia=5e-3, axis="z", damping=1e-3))
    m = fc.export.mjcf_model(link, gravity=False, integrator="RK4")
    assert m.nu == 1 and m.actuator_trnid[0, 0] == 0          # the motor drives the hub
    d = mujoco.MjData(m)
    site = _site(mujoco, m)
    duration = 1.0
    steps = int(round(duration / m.opt.timestep))
    times, tips, hub = np.zeros(steps), np.zeros((steps, 3)), np.zeros(steps)
    for k in range(steps):
        d.ctrl[0] = _slew_torque(d.time + 0.5 * m.opt.timestep)   # midpoint of the step
        mujoco.mj_step(m, d)
        times[k], tips[k], hub[k] = d.time, d.site_xpos[site], d.qpos[0]
    arm = fc.build(link)
    traj = arm.simulate(duration, dt=1e-4, integrator="implicit", gravity=False, progress=False,
                        torque=lambda t, q, v: np.r_[_slew_torque(t), np.zeros(arm.nv - 1)])
    ours = np.column_stack([np.interp(times, traj.times, traj.tip_positions[:, i])
                            for i in range(3)])
    start = np.array([0.5, 0.0, 0.0])
    peak = np.linalg.norm(tips - start, axis=1).max()
    rms = math.sqrt(np.mean(np.sum((ours - tips) ** 2, axis=1)))
    assert peak > 0.01                                     # it really slews (~20 mm)
    assert rms <= 0.01 * peak                              # the bound; measured ~2e-4
    # the elastic part alone: tip off the rigid line through the hub angle
    def elastic(tip: np.ndarray, angle: np.ndarray) -> np.ndarray:
        return -np.sin(angle) * tip[:, 0] + np.cos(angle) * tip[:, 1]
    our_hub = np.interp(times, traj.times, traj.q[:, 0])
    e_mj, e_ours = elastic(tips, hub), elastic(ours, our_hub)
    assert math.sqrt(np.mean((e_mj - e_ours) ** 2)) <= 0.01 * np.abs(e_mj).max()


def test_xml_and_mjspec_routes_give_the_same_model(mujoco: Any, paper_beam: fc.Beam) -> None:
    links = [fc.FlexibleLink(paper_beam, segments=7, tip_mass=0.1, damping_ratio=0.02,
                             tip_inertia=(3e-4, 4e-4, 5e-4, 1e-5, -2e-5, 3e-6)),
             fc.FlexibleLink(fc.Beam.circular(0.4, 0.01, 70e9, 2700.0), segments=5,
                             layout="uniform", plane="lateral", hub=fc.Hub(2e-3, "z", 0.01))]
    for link in links:
        a = mujoco.MjModel.from_xml_string(fc.to_mjcf(link))
        b = fc.export.mjcf_model(link)
        for field in ("body_mass", "body_inertia", "body_ipos", "body_iquat", "body_pos",
                      "body_quat", "jnt_axis", "jnt_stiffness", "qpos_spring", "dof_damping",
                      "dof_armature", "geom_size", "geom_pos", "geom_quat", "geom_type",
                      "site_pos", "actuator_gear", "actuator_trnid"):
            assert np.array_equal(getattr(a, field), getattr(b, field)), field
        assert a.opt.timestep == b.opt.timestep and a.opt.integrator == b.opt.integrator


finite = st.floats(-0.6, 0.6)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(segments=st.integers(1, 8), layout=st.sampled_from(["hencky", "uniform"]),
       plane=st.sampled_from(["vertical", "lateral"]), tip=st.floats(0.0, 0.5),
       hub=st.booleans(), circular=st.booleans(), data=st.data())
def test_mujoco_mass_matrix_and_springs_match_pinocchio_anywhere(
        mujoco: Any, segments: int, layout: str, plane: str, tip: float, hub: bool,
        circular: bool, data: st.DataObject) -> None:
    # Inertial-frame conventions: MuJoCo's M(q) and passive forces at a bent, moving pose must
    # equal Pinocchio's CRBA and flexchain's K(q - q_ref) + D v.
    beam = (fc.Beam.circular(0.3, 0.008, 70e9, 2700.0) if circular
            else fc.Beam.rectangular(0.5, 0.03, 0.002, 200e9, 7850.0))
    link = fc.FlexibleLink(beam, segments=segments, layout=layout, plane=plane, tip_mass=tip,
                           tip_inertia=(2e-5, 3e-5, 4e-5, 1e-6, 2e-6, -1e-6) if tip else None,
                           joint_damping=0.003,
                           hub=fc.Hub(3e-3, "z" if plane == "lateral" else "y") if hub else None)
    arm = fc.build(link)
    q = np.array(data.draw(st.lists(finite, min_size=arm.nv, max_size=arm.nv)))
    v = np.array(data.draw(st.lists(finite, min_size=arm.nv, max_size=arm.nv)))
    m = mujoco.MjModel.from_xml_string(fc.to_mjcf(link))
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = q, v
    mujoco.mj_forward(m, d)
    eom = arm.equations_of_motion(q, v)
    scale = np.abs(eom.M).max()
    assert np.allclose(mujoco_reference.full_mass(mujoco, m, d), eom.M, rtol=0, atol=1e-9 * scale)
    assert np.allclose(-d.qfrc_passive, arm.passive_torque(q, v), rtol=1e-12, atol=1e-15)
    # a massless moving body (the hub's, the tip's) gets MIN_MASS = 1e-12 kg: MuJoCo refuses
    # massless moving bodies; everything else is the link's own mass
    floor = fc.export.mjcf.MIN_MASS
    padded = int(np.count_nonzero(m.body_mass == floor))
    assert padded <= 2
    assert math.isclose(float(m.body_mass.sum()), link.total_mass + padded * floor,
                        rel_tol=1e-12)


def test_default_timestep_is_half_the_explicit_limit_and_euler_breaks_above_it(
        mujoco: Any, paper_beam: fc.Beam) -> None:
    link = fc.FlexibleLink(paper_beam, segments=8, tip_mass=0.2)
    arm = fc.build(link)
    limit = arm.critical_time_step()            # flexchain's own 2/ω_max (Pinocchio)
    text = fc.to_mjcf(link, integrator="Euler")
    m = mujoco.MjModel.from_xml_string(text)
    assert m.opt.timestep == pytest.approx(0.5 * limit, rel=1e-9)
    assert "2/omega_max" in text and "explicit stability limit" in text   # the comment says why

    def diverges(dt: float) -> bool:
        m.opt.timestep = dt
        d = mujoco.MjData(m)
        d.qpos[:] = arm.static_equilibrium(tip_force=(0, 0, -1.0)).q   # released
        for _ in range(int(0.2 / dt)):
            mujoco.mj_step(m, d)
        # MuJoCo resets a blown-up state to qpos0 and counts the event
        bad = (d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number
               + d.warning[mujoco.mjtWarning.mjWARN_BADQVEL].number)
        return bool(bad > 0 or np.abs(d.qpos).max() > 1.0)

    assert not diverges(0.5 * limit)            # bounded at the default step
    assert not diverges(0.95 * limit)           # and up to the limit
    assert diverges(1.1 * limit)                # it diverges just above it


def test_deep_chain_needs_mjspec(mujoco: Any, paper_beam: fc.Beam) -> None:
    ok = fc.FlexibleLink(paper_beam, segments=493)
    assert mujoco.MjModel.from_xml_string(fc.to_mjcf(ok, timestep=1e-6)).nv == 493
    deep = fc.FlexibleLink(paper_beam, segments=494)
    with pytest.raises(fc.errors.ExportError, match="mjcf_spec"):
        fc.to_mjcf(deep, timestep=1e-6)
    spec = fc.export.mjcf_spec(deep, timestep=1e-6)
    model = spec.compile()
    assert model.nv == 494
    with pytest.raises(ValueError, match="nesting is too deep"):   # MuJoCo's own parser
        mujoco.MjModel.from_xml_string(spec.to_xml())


def test_mjcf_from_urdf_and_model_equal_from_link(paper_beam: fc.Beam, tmp_path: Path) -> None:
    link = fc.FlexibleLink(paper_beam, segments=6, tip_mass=0.1, damping_ratio=0.05,
                           plane="lateral", hub=fc.Hub(1e-3))
    # the plain URDF gives the link's files; the default one (Gazebo's point masses, which
    # to_sdf adds to the link too) the same SDF
    path = fc.write_urdf(link, tmp_path / "arm.urdf", world=True, gazebo=False)
    assert fc.to_mjcf(path) == fc.to_mjcf(link)
    assert fc.to_mjcf(fc.load(path)) == fc.to_mjcf(link)
    assert fc.to_sdf(path) == fc.to_sdf(link)
    assert fc.to_sdf(fc.write_urdf(link, tmp_path / "gz.urdf", world=True)) == fc.to_sdf(link)


@pytest.mark.parametrize("kind", ["two_link_arm", "spatial_axial"])
def test_export_from_urdf_and_model_equal_from_spec(kind: str, tmp_path: Path) -> None:
    # An arm's URDF read back keeps its driven joints' armature (rotor inertia, in the metadata:
    # MuJoCo's M(q) depends on it), their limits, efforts and velocities, the <arm> metadata and
    # the collisions of prefixed beam pieces; an axial stretch joint keeps its +-0.5 m limit.
    # Exporting the spec, its URDF or the model loaded from it gives the same files.
    from flexchain.io.spec import load_spec

    if kind == "two_link_arm":
        src: Any = load_spec(REPO / "examples" / "two_link_arm.toml")
    else:
        src = fc.FlexibleLink(fc.Beam.circular(0.5, 0.01, 70e9, 2700.0), segments=3,
                              bending="spatial", axial=True, tip_mass=0.1, damping_ratio=0.01)
    path = fc.write_urdf(src, tmp_path / "arm.urdf", gazebo=False)
    for source in (path, fc.load(path)):
        assert fc.to_mjcf(source) == fc.to_mjcf(src)
        assert fc.to_sdf(source) == fc.to_sdf(src)
        assert fc.urdf_string(as_tree(source).chain) == fc.urdf_string(src)
    # the default URDF (Gazebo's point masses, which to_sdf adds to the spec too): the same SDF
    assert fc.to_sdf(fc.write_urdf(src, tmp_path / "gz.urdf")) == fc.to_sdf(src)
    if kind == "two_link_arm":
        assert 'armature="0.2"' in fc.to_mjcf(path)       # 100^2 x 2e-5 kg m^2
        # the links' prefixed materials (upper_flexchain_beam) keep flexchain's colours
        assert 'rgba="0.27 0.51 0.71 1.0"' in fc.to_mjcf(src)
        assert "<diffuse>0.27 0.51 0.71 1</diffuse>" in fc.to_sdf(src)

def test_unexported_features_name_mimic_couplings_and_unreadable_meshes() -> None:
    # MJCF keeps limits and mimic couplings (equality constraints), and STL/OBJ/MSH meshes
    from flexchain.io.spec import load_spec
    from flexchain.io.urdf_tree import unexported_features

    text = fc.urdf_string(load_spec(REPO / "examples" / "two_link_arm.toml"))
    assert unexported_features(text, "mjcf") == ()
    assert unexported_features(text, "sdf") == ()
    text = text.replace('<joint name="elbow" type="revolute">',
                        '<joint name="elbow" type="revolute"><mimic joint="shoulder"/>')
    mimic = "the mimic coupling of 1 joints (elbow: written as independent driven joints)"
    assert unexported_features(text, "mjcf") == ()
    assert unexported_features(text, "sdf") == (mimic,)
    for mesh, left in (("a.stl", ()), ("a.dae", ("1 mesh visuals/collisions in a format "
                                                 "MuJoCo does not read",))):
        shaped = text.replace("<geometry>", f'<geometry><mesh filename="{mesh}"/>', 1)
        assert unexported_features(shaped, "mjcf") == left
    # any other format is refused, not answered as SDF
    for fmt in ("urdf", "MJCF", "", None, 3):
        with pytest.raises(fc.errors.SpecError) as info:
            unexported_features(text, fmt)
        assert str(info.value) == f"fmt = {fmt!r} is invalid: expected 'mjcf' or 'sdf'"

def test_bad_export_options_are_refused(paper_link: fc.FlexibleLink) -> None:
    with pytest.raises(fc.errors.ExportError, match="integrator"):
        fc.to_mjcf(paper_link, integrator="leapfrog")
    with pytest.raises(fc.errors.ExportError, match="timestep"):
        fc.to_mjcf(paper_link, timestep=-1.0)
    with pytest.raises(ValueError):
        fc.to_sdf("<robot name='x'><link name='a'/></robot>")   # no springs


def test_tree_mass_matrix_is_pinocchios(paper_beam: fc.Beam) -> None:
    link = fc.FlexibleLink(paper_beam, segments=9, tip_mass=0.3, layout="uniform",
                           tip_inertia=(1e-4, 2e-4, 3e-4), plane="lateral", hub=fc.Hub(4e-3))
    arm = fc.build(link)
    ref = arm.equations_of_motion(np.zeros(arm.nv), np.zeros(arm.nv)).M
    assert np.allclose(as_tree(link).mass_matrix(), ref, rtol=0, atol=1e-12 * np.abs(ref).max())


# -- SDFormat ------------------------------------------------------------------------------------
def _ign(*args: str) -> subprocess.CompletedProcess[str]:
    ign = require_tool("ign", "apt-get install ignition-tools libsdformat-dev")
    return subprocess.run([ign, "sdf", *args], capture_output=True, text=True, timeout=120)


def _floats(text: str | None) -> tuple[float, ...]:
    return tuple(float(x) for x in (text or "").split())


def _sdf_model(text: str) -> dict[str, Any]:
    """Joints, springs, dampings, link masses/inertias and frames of an SDF (for comparison)."""
    model = etree.fromstring(text.encode()).find("model")
    assert model is not None
    out: dict[str, Any] = {"joints": {}, "links": {}, "frames": {}}
    for j in model.findall("joint"):
        pose = j.find("pose")
        dyn = j.find("axis/dynamics")
        out["joints"][j.get("name")] = {
            "type": j.get("type"), "parent": j.findtext("parent"), "child": j.findtext("child"),
            "pose": _floats(None if pose is None else pose.text),
            "relative_to": None if pose is None else pose.get("relative_to"),
            "axis": _floats(j.findtext("axis/xyz")),
            "stiffness": _floats(None if dyn is None else dyn.findtext("spring_stiffness")),
            "reference": _floats(None if dyn is None else dyn.findtext("spring_reference")),
            "damping": _floats(None if dyn is None else dyn.findtext("damping")),
        }
    for lk in model.findall("link"):
        inertial = lk.find("inertial")
        entry: dict[str, Any] = {"mass": None}
        if inertial is not None:
            entry = {"mass": float(inertial.findtext("mass")),
                     "com": _floats(inertial.findtext("pose")),
                     "inertia": tuple(float(inertial.findtext(f"inertia/{k}") or 0.0)
                                      for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz"))}
        out["links"][lk.get("name")] = entry
    for fr in model.findall("frame"):
        out["frames"][fr.get("name")] = (fr.get("attached_to"), _floats(fr.findtext("pose")),
                                         fr.find("pose").get("relative_to"))
    return out


def _close(a: Any, b: Any, where: str = "") -> None:
    if isinstance(a, dict):
        assert set(a) == set(b), where
        for k in a:
            _close(a[k], b[k], f"{where}/{k}")
    elif isinstance(a, tuple) and a and isinstance(a[0], float):
        assert np.allclose(a, b, rtol=1e-12, atol=1e-15), (where, a, b)
    elif isinstance(a, tuple):
        assert len(a) == len(b), where
        for x, y in zip(a, b):
            _close(x, y, where)
    elif isinstance(a, float):
        assert math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-15), (where, a, b)
    else:
        assert a == b, (where, a, b)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["paper", "lateral_damped", "massless_tip"])
def test_sdf_validates_and_agrees_with_sdformats_urdf_conversion(
        kind: str, paper_beam: fc.Beam, tmp_path: Path) -> None:
    link = {"paper": fc.FlexibleLink(paper_beam, segments=6, tip_mass=0.2),
            "lateral_damped": fc.FlexibleLink(paper_beam, segments=5, plane="lateral",
                                              damping_ratio=0.03, tip_mass=0.05,
                                              tip_inertia=(2e-5, 3e-5, 4e-5, 0, 1e-6, 0)),
            "massless_tip": fc.FlexibleLink(paper_beam, segments=4)}[kind]
    sdf_path = fc.write_sdf(link, tmp_path / "arm.sdf")
    check = _ign("-k", str(sdf_path))
    assert check.returncode == 0 and "Valid" in check.stdout, check.stdout + check.stderr
    urdf_path = fc.write_urdf(link, tmp_path / "arm.urdf", world=True)
    converted = _ign("-p", str(urdf_path))
    assert converted.returncode == 0, converted.stderr
    ours = _ign("-p", str(sdf_path))                       # our SDF through the same parser
    assert ours.returncode == 0, ours.stderr
    a, b = _sdf_model(converted.stdout), _sdf_model(ours.stdout)
    _close(a, b)
    _close(_sdf_model(sdf_path.read_text()), b)             # and as written
    tip = b["frames"][link.name_prefix + "tip"]
    assert tip[0] == f"seg{link.segments}" and tip[2] == tip[0]
    assert b["joints"]["world_fixed"]["parent"] == "world"
    springs = {n: j["stiffness"][0] for n, j in b["joints"].items() if j["type"] == "revolute"}
    assert springs == pytest.approx({f"j{i}": link.joint_stiffness
                                     for i in range(1, link.segments + 1)}, rel=1e-15)
    total = sum(lk["mass"] for lk in b["links"].values() if lk["mass"] is not None)
    assert total == pytest.approx(link.total_mass, rel=1e-12)


@pytest.mark.slow
def test_sdf_of_a_hub_validates(paper_beam: fc.Beam, tmp_path: Path) -> None:
    link = fc.FlexibleLink(paper_beam, segments=3, plane="lateral", hub=fc.Hub(5e-3))
    path = fc.write_sdf(link, tmp_path / "hub.sdf", world=False)
    assert "world_fixed" not in path.read_text()
    out = _ign("-k", str(path))
    # SDFormat keeps links, joints and frames in one namespace: the hub's joint is "hub", its
    # drum "hub_link", in the SDF as in the URDF
    assert "<joint name=\"hub\" type=\"revolute\">" in path.read_text()
    assert "<link name=\"hub_link\">" in path.read_text()
    assert out.returncode == 0 and "Valid" in out.stdout, out.stdout + out.stderr


@pytest.mark.slow
@pytest.mark.parametrize("gazebo", [False, True])
def test_converted_urdf_of_a_hub_validates(paper_beam: fc.Beam, tmp_path: Path,
                                           gazebo: bool) -> None:
    # What Gazebo does with the URDF: SDFormat's converter, then its checker. With the hub's
    # link and joint both named "hub" the converted model was refused ("Joint with non-unique
    # name [hub]"); the massless root is dropped unless Gazebo's point mass (the default) is
    # moved there.
    link = fc.FlexibleLink(paper_beam, segments=3, plane="lateral", hub=fc.Hub(5e-3))
    urdf = fc.write_urdf(link, tmp_path / "hub.urdf", gazebo=gazebo)
    converted = _ign("-p", str(urdf))
    assert converted.returncode == 0, converted.stderr
    sdf = tmp_path / "converted.sdf"
    sdf.write_text(converted.stdout)
    check = _ign("-k", str(sdf))
    if not gazebo:      # the documented limit: the massless root and all below it are dropped
        assert check.returncode != 0 and "at least one link" in check.stdout + check.stderr
        return
    assert check.returncode == 0 and "Valid" in check.stdout, check.stdout + check.stderr
    if gazebo:
        joints = _sdf_model(converted.stdout)["joints"]
        assert joints["hub"]["type"] == "revolute" and {"j1", "j2", "j3"} <= set(joints)


@pytest.mark.slow
def test_urdf_world_link_changes_no_physics(paper_link: fc.FlexibleLink, tmp_path: Path) -> None:
    check_urdf = require_tool("check_urdf", "apt-get install liburdfdom-tools")
    path = fc.write_urdf(paper_link, tmp_path / "arm.urdf", world=True)
    assert subprocess.run([check_urdf, str(path)], capture_output=True).returncode == 0
    a, b = fc.load(path), fc.build(paper_link)
    ea = a.static_equilibrium(tip_force=(0, 0, -2.0))
    eb = b.static_equilibrium(tip_force=(0, 0, -2.0))
    assert np.array_equal(ea.q, eb.q) and np.array_equal(ea.tip_position, eb.tip_position)


# -- command line --------------------------------------------------------------------------------
def test_cli_export_every_format(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = REPO / "examples" / "paper_arm.toml"
    from flexchain.io.spec import load_spec

    link = load_spec(spec)
    for fmt, writer in (("mjcf", fc.to_mjcf), ("sdf", fc.to_sdf), ("urdf", fc.urdf_string)):
        out = tmp_path / f"arm.{fmt}"
        assert main(["export", str(spec), "--format", fmt, "-o", str(out)]) == 0
        assert out.read_text() == writer(link)
    urdf = tmp_path / "arm.urdf"
    assert main(["export", str(urdf), "--format", "sdf", "-o", str(tmp_path / "b.sdf")]) == 0
    assert (tmp_path / "b.sdf").read_text() == fc.to_sdf(link)
    assert main(["export", str(urdf), "--format", "mjcf", "--no-gravity", "--integrator", "RK4",
                 "--timestep", "1e-5", "-o", str(tmp_path / "b.xml")]) == 0
    assert (tmp_path / "b.xml").read_text() == fc.to_mjcf(link, gravity=False, integrator="RK4",
                                                          timestep=1e-5)
    assert "wrote" in capsys.readouterr().out


def test_cli_export_failure_leaves_no_file(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                           paper_beam: fc.Beam) -> None:
    deep = fc.write_urdf(fc.FlexibleLink(paper_beam, segments=500), tmp_path / "deep.urdf")
    out = tmp_path / "deep.xml"
    assert main(["export", str(deep), "--format", "mjcf", "--timestep", "1e-6", "-o",
                 str(out)]) == 1
    err = capsys.readouterr().err
    assert "mjcf_spec" in err and len(err.strip().splitlines()) == 1
    assert not out.exists() and list(tmp_path.iterdir()) == [deep]


def test_two_link_arm_exports_with_the_same_dynamics(mujoco: Any) -> None:
    # The multi-link arm (driven joints with rotor armature, two flexible links) through the
    # same exporter: MuJoCo's M(q) and passive forces equal Pinocchio's and flexchain's.
    from flexchain.io.spec import load_spec

    arm = load_spec(REPO / "examples" / "two_link_arm.toml")
    model = fc.build(arm)
    m = mujoco.MjModel.from_xml_string(fc.to_mjcf(arm))
    assert m.nv == model.nv and m.nu == int((~model.elastic).sum())
    assert [m.joint(i).name for i in range(m.njnt)] == list(model.joint_names)
    d = mujoco.MjData(m)
    rng = np.random.default_rng(3)
    q, v = rng.uniform(-0.4, 0.4, model.nv), rng.uniform(-0.4, 0.4, model.nv)
    d.qpos[:], d.qvel[:] = q, v
    mujoco.mj_forward(m, d)
    eom = model.equations_of_motion(q, v)
    assert np.allclose(mujoco_reference.full_mass(mujoco, m, d), eom.M, rtol=0, atol=1e-12 * np.abs(eom.M).max())
    assert np.allclose(-d.qfrc_passive, model.passive_torque(q, v), rtol=1e-12, atol=1e-15)
    zero = np.zeros(model.nv)
    ref = model.equations_of_motion(zero, zero).M
    assert np.allclose(as_tree(arm).mass_matrix(), ref, rtol=0, atol=1e-12 * np.abs(ref).max())


# -- spatial link and two-link arm in MuJoCo -------------------------------------------------------
SPATIAL_CASES = {
    "spatial_circular": (lambda: fc.FlexibleLink(fc.Beam.circular(0.5, 0.01, 70e9, 2700.0),
                                                 segments=8, bending="spatial", tip_mass=0.1),
                         (0.0, -0.3, -0.5)),
    "spatial_rectangular": (lambda: fc.FlexibleLink(
        fc.Beam.rectangular(0.5, 0.03, 0.002, 200e9, 7850.0), segments=8, bending="spatial",
        tip_mass=0.1), (0.0, -0.05, -0.2)),
    "two_link_arm": (lambda: __import__("flexchain.io.spec", fromlist=["load_spec"]).load_spec(
        REPO / "examples" / "two_link_arm.toml"), (0.0, 0.0, -1.0)),
}


@pytest.mark.parametrize("kind", sorted(SPATIAL_CASES))
def test_mujoco_statics_and_frequencies_of_spatial_link_and_arm(mujoco: Any, kind: str) -> None:
    # A small oblique tip force; driven joints (the arm's motors) held at zero as flexchain's
    # static_equilibrium and natural_frequencies do. Spatial nodes' massless intermediate bodies
    # get MIN_MASS / MIN_INERTIA (MuJoCo refuses massless moving bodies).
    make, f = SPATIAL_CASES[kind]
    src = make()
    force = np.array(f)
    model = fc.build(src)
    el = np.asarray(model.elastic, dtype=bool)
    m = mujoco.MjModel.from_xml_string(fc.to_mjcf(src, gravity=False))
    site = _site(mujoco, m, as_tree(src).chain.tip_frame)   # 'tip', the arm's 'tool'
    _, worst, mj_tip = mujoco_reference.equilibrium(mujoco, m, site, force, free=el, tol=1e-13)
    assert worst < 1e-9
    eq = fc.build(src).static_equilibrium(tip_force=force, gravity=False)
    straight = mujoco.MjData(m)
    mujoco.mj_forward(m, straight)
    deflection = np.linalg.norm(eq.tip_position - straight.site_xpos[site])
    assert deflection > 1e-4                                  # it really bends (0.7-3 mm)
    # measured ~2e-15 m (~1e-12 of the deflection); the bound is 0.05 %
    assert np.linalg.norm(mj_tip - eq.tip_position) <= 5e-4 * deflection
    # frequencies from MuJoCo's own mass matrix and stiffness, driven joints locked
    mujoco.mj_forward(m, d := mujoco.MjData(m))
    k = m.jnt_stiffness[m.dof_jntid]
    mass = mujoco_reference.full_mass(mujoco, m, d)
    w2 = scipy.linalg.eigh(np.diag(k[el]), mass[np.ix_(el, el)], eigvals_only=True)
    mj_hz = np.sqrt(w2[:3]) / (2 * math.pi)
    ours = model.natural_frequencies(3)
    assert np.allclose(mj_hz, ours, rtol=5e-4, atol=0)
    assert np.allclose(mj_hz, ours, rtol=1e-7, atol=0)    # measured <= 4.5e-9 (MIN_INERTIA)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["spatial_circular", "two_link_arm"])
def test_sdf_of_spatial_link_and_arm(kind: str, tmp_path: Path) -> None:
    # flexchain's SDF validates and keeps every joint, spring, damping and mass. SDFormat's URDF
    # converter cannot express these models: it silently drops a massless link on a movable
    # joint (a spatial node's intermediate bodies j*_a/j*_b, the arm's motor output links
    # shoulder_out/elbow_out, whose rotor inertia is the joint's) together with everything after
    # it, so only the part before the first such link survives `ign sdf -p` (shown below for
    # the plain URDF, gazebo=False; the default URDF gives those links a mass without
    # changing the dynamics and keeps every link: tests/export/test_gazebo_mass.py).
    make, _ = SPATIAL_CASES[kind]
    src = make()
    tree = as_tree(src)
    sdf_path = fc.write_sdf(src, tmp_path / "arm.sdf")
    check = _ign("-k", str(sdf_path))
    assert check.returncode == 0 and "Valid" in check.stdout, check.stdout + check.stderr
    ours = _ign("-p", str(sdf_path))
    assert ours.returncode == 0, ours.stderr
    b = _sdf_model(ours.stdout)
    _close(_sdf_model(sdf_path.read_text()), b)
    movable = {j.name: j for j in tree.movable}
    revolute = {n: j for n, j in b["joints"].items() if j["type"] == "revolute"}
    assert set(revolute) == set(movable)
    for n, j in revolute.items():
        assert j["stiffness"] == pytest.approx((movable[n].stiffness,), rel=1e-15, abs=0)
        assert j["damping"] == pytest.approx((movable[n].damping,), rel=1e-15, abs=0)
        assert j["reference"] == pytest.approx((movable[n].reference,), abs=0)
    total = sum(lk["mass"] for lk in b["links"].values() if lk["mass"] is not None)
    assert total == pytest.approx(tree.chain.total_mass, rel=1e-12)
    assert tree.chain.tip_frame in b["frames"]
    # the converter's output: everything from the first massless jointed link on is gone
    urdf_path = fc.write_urdf(src, tmp_path / "arm.urdf", world=True, gazebo=False)
    converted = _ign("-p", str(urdf_path))
    assert converted.returncode == 0, converted.stderr
    a = _sdf_model(converted.stdout)
    bodies = tree.bodies
    massless = [j for j in tree.movable if bodies[j.child].mass == 0.0]
    assert massless                                       # the reason it cannot be expressed
    assert massless[0].child not in a["links"] and massless[0].name not in a["joints"]
    assert len(a["joints"]) < len(b["joints"])
    for n in a["joints"]:                                 # what survives agrees with ours
        _close(a["joints"][n], b["joints"][n], n)


# -- a spliced robot -------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:splice. the flexible link's length:UserWarning")
def test_cli_export_of_a_spliced_ur5(mujoco: Any, tmp_path: Path,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    # The UR5 of example-robot-data with a flexible forearm: MJCF and SDF are written without
    # the meshes and the driven joints' position limits (the summary line says so); MuJoCo's
    # M(q) and passive forces equal flexchain's (Pinocchio's) for the spliced robot. URDF output
    # is refused with a one-line reason (the input already is that URDF).
    from flexchain.robots.data import robot_data_package_dir, robot_data_path
    from flexchain.robots.mount import splice

    try:
        ur5 = robot_data_path("ur5")
    except fc.errors.RobotDataNotFoundError:
        pytest.skip("example-robot-data is not installed (pip install example-robot-data)")
    tube = fc.Beam.tube(0.4, 0.06, 0.054, youngs_modulus=70e9, density=2700.0)
    res = splice(ur5, "forearm_link", fc.FlexibleLink(tube, segments=4),
                 package_dirs=[robot_data_package_dir()])
    path = res.write(tmp_path / "ur5_flex.urdf")
    xml = tmp_path / "ur5.xml"
    assert main(["export", str(path), "--format", "mjcf", "-o", str(xml)]) == 0
    out = capsys.readouterr().out
    assert ("not exported: 12 mesh visuals/collisions not found or in a format MuJoCo does not "
            "read") in out                       # without --package-dir
    assert "position limits" not in out       # kept
    m = mujoco.MjModel.from_xml_path(str(xml))
    fm = res.load()
    assert m.nv == fm.nv == 10 and m.nu == 6 and m.ngeom == 6   # flexchain's base, clamp, 4 segments
    assert [m.joint(i).name for i in range(m.njnt)] == list(fm.joint_names)
    rng = np.random.default_rng(5)
    d = mujoco.MjData(m)
    for _ in range(3):
        q, v = rng.uniform(-1.0, 1.0, fm.nv), rng.uniform(-1.0, 1.0, fm.nv)
        d.qpos[:], d.qvel[:] = q, v
        mujoco.mj_forward(m, d)
        eom = fm.equations_of_motion(q, v)
        assert np.allclose(mujoco_reference.full_mass(mujoco, m, d), eom.M, rtol=0,
                           atol=1e-12 * np.abs(eom.M).max())
        assert np.allclose(-d.qfrc_passive, fm.passive_torque(q, v), rtol=1e-12, atol=1e-12)
    import pinocchio as pin
    moving = float(m.body_mass[m.body_weldid != 0].sum())   # Pinocchio welds the base to world
    assert moving == pytest.approx(pin.computeTotalMass(fm.model), rel=1e-12)
    sdf = tmp_path / "ur5.sdf"
    assert main(["export", str(path), "--format", "sdf", "-o", str(sdf)]) == 0
    out = capsys.readouterr().out
    assert "not exported: 12 mesh" in out and "limits" not in out
    # SDF carries the robot's own joint limits (URDF <limit>), which the summary no longer lists
    urdf_limits = {el.get("name"): el.find("limit") for el in
                   etree.fromstring(path.read_bytes()).findall("joint")
                   if el.get("type") == "revolute" and el.get("name").endswith("_joint")}
    sdf_joints = {j.get("name"): j for j in etree.parse(str(sdf)).getroot().iter("joint")}
    assert len(urdf_limits) == 6
    for name, limit in urdf_limits.items():
        for key in ("lower", "upper", "effort", "velocity"):
            assert float(sdf_joints[name].findtext(f"axis/limit/{key}")) == float(limit.get(key))
    check = _ign("-k", str(sdf))
    assert check.returncode == 0 and "Valid" in check.stdout, check.stdout + check.stderr
    assert main(["export", str(path), "--format", "urdf", "-o", str(tmp_path / "x.urdf")]) == 1
    err = capsys.readouterr().err
    assert "rotated joint origins" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x.urdf").exists()


# -- driven slews of a spatial link and a two-link arm in MuJoCo and flexchain ---------------------
def _slew_both(mujoco: Any, src: Any, torque: Any, duration: float, gravity: bool, dt: float
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, Any]:
    """(times s, MuJoCo tips m, flexchain tips m, MuJoCo q, flexchain q, model) of one slew.

    MuJoCo: RK4 at the exporter's default step (half its explicit limit, damping included),
    the motors' ``ctrl`` set to ``torque`` at the midpoint of every step; flexchain: its default
    implicit integrator at ``dt`` with the same torques on the driven joints. Sampled every
    0.2 ms of MuJoCo's run.
    """
    m = fc.export.mjcf_model(src, gravity=gravity, integrator="RK4")
    model = fc.build(src)
    driven = [n for n, e in zip(model.joint_names, model.elastic) if not e]
    assert [m.joint(int(m.actuator_trnid[i, 0])).name for i in range(m.nu)] == driven
    d = mujoco.MjData(m)
    site = _site(mujoco, m, as_tree(src).chain.tip_frame)
    h = m.opt.timestep
    every = max(1, int(round(2e-4 / h)))
    steps = int(round(duration / h)) // every * every
    times, tips, qs = [], [], []
    for k in range(steps):
        d.ctrl[:] = torque(d.time + 0.5 * h)
        mujoco.mj_step(m, d)
        if (k + 1) % every == 0:
            mujoco.mj_kinematics(m, d)
            times.append(d.time)
            tips.append(d.site_xpos[site].copy())
            qs.append(d.qpos.copy())
    assert d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number == 0
    traj = model.simulate(duration, dt=dt, integrator="implicit", gravity=gravity,
                          progress=False, torque=lambda t, q, v: torque(t))
    t = np.array(times)
    ours = np.column_stack([np.interp(t, traj.times, traj.tip_positions[:, i]) for i in range(3)])
    our_q = np.column_stack([np.interp(t, traj.times, traj.q[:, i]) for i in range(model.nv)])
    return t, np.array(tips), ours, np.array(qs), our_q, model


def _rms(a: np.ndarray, b: np.ndarray) -> float:
    return math.sqrt(np.mean(np.sum((np.atleast_2d(a.T).T - np.atleast_2d(b.T).T) ** 2, axis=1)))


def test_mujoco_hub_slew_of_a_spatial_link_matches(mujoco: Any) -> None:
    # A spatial aluminium rod (both bendings and torsion at every node) on a driven hub about z,
    # under gravity, slewed by one period of 0.3 sin(2 pi t / 0.4) N m and left to vibrate: the
    # tip swings ~98 mm sideways while sagging ~3 mm (the vertical bending, coupled).
    # Convergence (measured): MuJoCo RK4 at half its step changes the tip by 1e-11 of the peak;
    # flexchain's RMS difference to MuJoCo at dt = 0.5 / 0.2 / 0.1 ms, over each peak: tip
    # 1.7e-4 / 6.5e-5 / 3.2e-5, sag 1.9e-3 / 4.6e-4 / 1.2e-4, lateral deflection 3.7e-3 /
    # 5.5e-4 / 1.6e-4. The test runs at 0.2 ms.
    rod = fc.Beam.circular(0.5, 0.01, 70e9, 2700.0)
    link = fc.FlexibleLink(rod, segments=4, bending="spatial", tip_mass=0.1, joint_damping=1e-4,
                           hub=fc.Hub(inertia=5e-3, axis="z", damping=1e-3))

    def torque(t: float) -> np.ndarray:
        return np.array([0.3 * math.sin(2 * math.pi * t / 0.4) if t < 0.4 else 0.0])

    t, mj, ours, q_mj, q_ours, model = _slew_both(mujoco, link, torque, 0.6, True, 2e-4)
    start = np.array([0.5, 0.0, 0.0])
    peak = np.linalg.norm(mj - start, axis=1).max()
    assert peak > 0.05                                     # it really slews (~98 mm)
    assert _rms(ours, mj) <= 0.01 * peak                   # the bound; measured 6.5e-5
    # the elastic parts alone: the vertical sag (pure bending) and the lateral deflection off
    # the rigid line through the hub angle, each within 1 % RMS of its own peak
    sag_peak = np.abs(mj[:, 2]).max()
    assert sag_peak > 1e-3                                 # ~3.2 mm
    assert _rms(ours[:, 2], mj[:, 2]) <= 0.01 * sag_peak    # measured 4.6e-4

    def lateral(tip: np.ndarray, angle: np.ndarray) -> np.ndarray:
        return -np.sin(angle) * tip[:, 0] + np.cos(angle) * tip[:, 1]
    e_mj, e_ours = lateral(mj, q_mj[:, 0]), lateral(ours, q_ours[:, 0])
    assert np.abs(e_mj).max() > 3e-4                      # ~0.64 mm
    assert _rms(e_ours, e_mj) <= 0.01 * np.abs(e_mj).max()   # measured 5.5e-4


def test_mujoco_slew_of_a_two_link_arm_matches(mujoco: Any) -> None:
    # A two-link arm (geared shoulder about z with rotor armature 0.2 kg m^2, an aluminium tube,
    # geared elbow about y, a damped steel strip, 0.2 kg payload), both motors driven by
    # rest-to-rest sine torques, no gravity: a spatial motion bending both links.
    # Convergence (measured): MuJoCo RK4 at half its step changes the tip by 1e-8 of the peak;
    # flexchain's tip RMS difference to MuJoCo is 1.6e-4 / 6.5e-5 / 3.2e-5 of the peak at
    # dt = 0.5 / 0.2 / 0.1 ms, its elastic joint angles' 3.0e-4 / 1.3e-4 / 6.4e-5 of theirs.
    tube = fc.Beam.tube(0.4, 0.03, 0.026, 70e9, 2700.0)
    strip = fc.Beam.rectangular(0.5, 0.03, 0.003, 200e9, 7850.0)
    arm = fc.Arm(parts=(fc.DrivenJoint("shoulder", axis="z", rotor_inertia=2e-5, gear_ratio=100.0),
                        fc.FlexibleLink(tube, segments=4, name_prefix="upper_"),
                        fc.DrivenJoint("elbow", axis="y", rotor_inertia=1e-5, gear_ratio=50.0),
                        fc.FlexibleLink(strip, segments=4, name_prefix="fore_",
                                        damping_ratio=0.02)),
                 payload_mass=0.2, name="two_link_arm")

    def torque(t: float) -> np.ndarray:
        return np.array([2.0 * math.sin(2 * math.pi * t / 0.4) if t < 0.4 else 0.0,
                         0.5 * math.sin(2 * math.pi * t / 0.3) if t < 0.3 else 0.0])

    t, mj, ours, q_mj, q_ours, model = _slew_both(mujoco, arm, torque, 0.6, False, 5e-4)
    start = np.array([0.9, 0.0, 0.0])
    peak = np.linalg.norm(mj - start, axis=1).max()
    assert peak > 0.05 and np.abs(mj[:, 2]).max() > 0.01   # ~93 mm, 34 mm of it vertical
    assert _rms(ours, mj) <= 0.01 * peak                   # the bound; measured 1.6e-4
    el = np.asarray(model.elastic, dtype=bool)
    q_peak = np.abs(q_mj[:, el]).max()
    assert q_peak > 1e-3                                   # both links bend (~4e-3 rad)
    rms_el = math.sqrt(np.mean((q_ours[:, el] - q_mj[:, el]) ** 2))
    assert rms_el <= 0.01 * q_peak                         # measured 3.0e-4


# -- orientations at gimbal lock -------------------------------------------------------------------
def _rpy(r: float, p: float, y: float) -> np.ndarray:
    """URDF/SDFormat fixed-axis roll-pitch-yaw, Rz(y) Ry(p) Rx(r), written out (the reference)."""
    cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y),
                              math.sin(y))
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


LOCK = math.pi / 2
pitches = st.one_of(st.floats(-LOCK, LOCK), st.sampled_from([LOCK, -LOCK, 1.570796327]),
                    st.floats(-16, -2).map(lambda e: LOCK - 10**e),
                    st.floats(-16, -2).map(lambda e: -LOCK + 10**e))


@settings(max_examples=300, deadline=None)
@given(roll=st.floats(-math.pi, math.pi), pitch=pitches, yaw=st.floats(-math.pi, math.pi))
def test_rpy_of_a_rotation_gives_it_back_at_and_near_gimbal_lock(roll: float, pitch: float,
                                                                  yaw: float) -> None:
    # scipy's as_euler warns "Gimbal lock detected" within ~1e-7 of pitch = ±90° and drops the
    # third angle: 2e-8 off at 1e-8 from the lock. The exporter's angles must be exact there.
    from flexchain.chain.tree import matrix_rpy

    rot = _rpy(roll, pitch, yaw)
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        angles = matrix_rpy(rot)
    assert np.abs(_rpy(*angles) - rot).max() <= 1e-15   # measured <= 3.6e-16


def _pose(text: str | None) -> tuple[np.ndarray, np.ndarray]:
    v = _floats(text)
    return _rpy(*v[3:]), np.array(v[:3])


def test_sdf_and_mjcf_frames_at_gimbal_lock_equal_pinocchios(mujoco: Any) -> None:
    # Joint origins at (rpy="0.3 1.570796327 -0.7", 3e-10 from the lock, as in UR5 URDFs) and
    # exactly at the lock, and the beam's cylinders (rpy = 0 pi/2 0): every link, visual and the
    # tip frame of the SDF, composed with SDFormat's pose rules, and every MuJoCo body, are where
    # Pinocchio puts them from the URDF (to 1e-12), with no warning from the exporter.
    import re
    import warnings

    import pinocchio as pin

    link = fc.FlexibleLink(fc.Beam.circular(0.5, 0.01, 70e9, 2700.0), segments=3, tip_mass=0.1)
    text = fc.urdf_string(link)
    for joint, rpy in (("j2", "0.3 1.570796327 -0.7"), ("j3", "0.2 -1.5707963267948966 0.4")):
        text, n = re.subn(rf'(<joint name="{joint}".*?<origin xyz="[^"]*" rpy=")[^"]*',
                          rf"\g<1>{rpy}", text, flags=re.S)
        assert n == 1
    fm = fc.load(text)
    data = fm.model.createData()
    pin.framesForwardKinematics(fm.model, data, np.zeros(fm.nv))
    geom = pin.buildGeomFromUrdfString(fm.model, text, pin.GeometryType.VISUAL)
    gdata = geom.createData()
    pin.updateGeometryPlacements(fm.model, data, geom, gdata)
    frame = {f.name: data.oMf[i] for i, f in enumerate(fm.model.frames)}
    visual = {g.name: gdata.oMg[i] for i, g in enumerate(geom.geometryObjects)}

    def same(rot: np.ndarray, pos: np.ndarray, se3: Any, where: str) -> None:
        assert np.abs(rot - se3.rotation).max() <= 1e-12, where
        assert np.abs(pos - se3.translation).max() <= 1e-12, where

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sdf = etree.fromstring(fc.to_sdf(text).encode()).find("model")
        mjcf = fc.to_mjcf(text)
    world = {"base": (np.eye(3), np.zeros(3))}
    joints = {j.get("name"): j for j in sdf.findall("joint")}
    for lk in sdf.findall("link"):                  # parents come first in the file
        name = lk.get("name")
        if name != "base":
            j = next(j for j in joints.values() if j.findtext("child") == name)
            assert j.find("pose").get("relative_to") == j.findtext("parent")
            r_p, p_p = world[j.findtext("parent")]
            r_j, p_j = _pose(j.findtext("pose"))
            world[name] = (r_p @ r_j, p_p + r_p @ p_j)
        rot, pos = world[name]
        same(rot, pos, frame[name], name)
        for k, vis in enumerate(lk.findall("visual")):
            r_v, p_v = _pose(vis.findtext("pose"))
            member = vis.get("name").rsplit("_visual", 1)[0]
            same(rot @ r_v, pos + rot @ p_v, visual[f"{member}_0"], vis.get("name"))
    tip = sdf.find("frame")
    r_t, p_t = _pose(tip.findtext("pose"))
    rot, pos = world[tip.get("attached_to")]
    same(rot @ r_t, pos + rot @ p_t, frame["tip"], "tip")
    m = mujoco.MjModel.from_xml_string(mjcf)
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    for b in range(1, m.nbody):
        name = m.body(b).name
        same(d.xmat[b].reshape(3, 3), d.xpos[b], frame[name], name)
