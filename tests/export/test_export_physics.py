"""What the exporters write, against hand-computed physics (no exporter code as reference).

* springs: a joint's spring pulls towards its reference angle, τ = −k (q − q_ref), in MuJoCo;
* geometry: the drawn pieces of a beam tile it (their lengths sum to L);
* the explicit stability limit of one damped oscillator, 2(√(1 + ζ²) − ζ)/ω, ω = √(k/J),
  ζ = d/(2 J ω);
* the mass matrix of a slide carrying a hinge, by hand from the kinetic energy;
* SDFormat's merged links: mass, centre of mass and the parallel-axis theorem, by hand;
* SDFormat's joint and visual poses composed along the tree equal Pinocchio's frames;
* the Gazebo point masses: δ = max(1 % of the donor's mass, 2e-6 kg), as documented.

Tolerances: round-off (1e-12 relative) unless stated.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
from lxml import etree
from scipy.spatial.transform import Rotation

import flexchain as fc
from conftest import require_module
from flexchain.chain.chain import Body, Chain, Joint
from flexchain.chain.point_mass import gazebo_chain
from flexchain.chain.tree import chain_tree
from flexchain.export.mjcf import default_timestep, to_mjcf
from flexchain.export.sdf import to_sdf
from flexchain.export.source import as_tree
from flexchain.robots.mount import splice

ROD = fc.Beam.circular(0.4, 0.01, youngs_modulus=70e9, density=2700.0)


@pytest.fixture
def mujoco() -> Any:
    return require_module("mujoco", "mujoco")


def _pendulum(k: float, d: float, mass: float, r: float, reference: float = 0.0,
              kind: str = "revolute") -> Chain:
    """base -elastic joint about y-> bob: a point mass (1e-6 kg·m² about its centre) at x = r."""
    return Chain("pendulum", (Body("base"), Body("bob", mass, (r, 0.0, 0.0),
                                                 (1e-6, 1e-6, 1e-6, 0.0, 0.0, 0.0))),
                 (Joint("j", "base", "bob", (0.0, 0.0, 0.0), "elastic", stiffness=k,
                        damping=d, reference=reference, kind=kind),),  # type: ignore[arg-type]
                 tip_frame="bob")


# -- MuJoCo --------------------------------------------------------------------------------------
def test_a_mujoco_spring_pulls_towards_its_reference_angle(mujoco: Any) -> None:
    chain = _with_references(fc.FlexibleLink(ROD, segments=4), (0.1, -0.2, 0.05, 0.3))
    m = mujoco.MjModel.from_xml_string(to_mjcf(chain, gravity=False))
    d = mujoco.MjData(m)
    k = np.array([j.stiffness for j in chain.elastic_joints])
    ref = np.array([j.reference for j in chain.elastic_joints])
    for q in (np.zeros(4), ref, np.array([0.3, 0.1, -0.1, 0.0])):
        d.qpos[:] = q
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        np.testing.assert_allclose(d.qfrc_passive, -k * (q - ref), rtol=1e-12,
                                   atol=1e-12 * float(np.abs(k * ref).max()))


def _with_references(link: fc.FlexibleLink, refs: tuple[float, ...]) -> Chain:
    chain = fc.chain.discretize(link)
    it = iter(refs)
    joints = tuple(dataclasses.replace(j, reference=next(it)) if j.role == "elastic" else j
                   for j in chain.joints)
    return dataclasses.replace(chain, joints=joints)


def test_the_drawn_pieces_of_a_rod_tile_it_in_mujoco(mujoco: Any) -> None:
    link = fc.FlexibleLink(ROD, segments=7)
    m = mujoco.MjModel.from_xml_string(to_mjcf(link))
    cylinders = [g for g in range(m.ngeom) if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CYLINDER
                 and m.geom(g).name != "base_geom"]      # not the clamp's collar
    assert len(cylinders) == 8                           # the clamp piece and 7 segments
    assert math.fsum(2 * m.geom_size[g][1] for g in cylinders) == pytest.approx(ROD.length,
                                                                                 rel=1e-12)
    assert all(m.geom_size[g][0] == pytest.approx(0.005, rel=1e-12) for g in cylinders)


@pytest.mark.parametrize("integrator, damped", [("RK4", True), ("implicitfast", False),
                                                ("Euler", False)])
def test_default_timestep_is_half_the_damped_oscillators_limit(integrator: str,
                                                               damped: bool) -> None:
    k, d, mass, r = 50.0, 0.4, 0.3, 0.2
    j = mass * r**2 + 1e-6
    omega = math.sqrt(k / j)
    zeta = d / (2 * j * omega)                            # 0.89: strongly damped
    limit = 2 * (math.sqrt(1 + zeta**2) - zeta) / omega if damped else 2 / omega
    step, got = default_timestep(chain_tree(_pendulum(k, d, mass, r)), integrator)
    assert got == pytest.approx(limit, rel=1e-12)
    assert step == pytest.approx(0.5 * limit, rel=1e-12)


def test_mass_matrix_of_a_slide_carrying_a_hinge() -> None:
    """Slide along z (q1) carrying a hinge about y (q2) with a point mass m at r along x:
    position (r cos q2, 0, q1 − r sin q2), so at q = 0 the kinetic energy is
    ½ m (q̇1 − r q̇2)² + ½ J q̇2²: M = [[m, −m r], [−m r, m r² + J]]."""
    m, r, j = 0.7, 0.3, 2e-4
    chain = Chain("slider", (Body("base"), Body("carriage"),
                             Body("bob", m, (r, 0.0, 0.0), (j, j, j, 0.0, 0.0, 0.0))),
                  (Joint("s", "base", "carriage", (0.0, 0.0, 0.0), "elastic", axis=(0.0, 0.0, 1.0),
                         stiffness=10.0, kind="prismatic"),
                   Joint("h", "carriage", "bob", (0.0, 0.0, 0.0), "elastic", stiffness=1.0)),
                  tip_frame="bob")
    expected = np.array([[m, -m * r], [-m * r, m * r**2 + j]])
    np.testing.assert_allclose(chain_tree(chain).mass_matrix(), expected, rtol=1e-12, atol=1e-15)


def test_only_the_driven_joints_of_an_arm_get_a_motor_in_mujoco(mujoco: Any) -> None:
    """The elastic joints are passive (springs and dampers only); each driven joint gets one
    torque motor of gear 1, so a unit control is a unit joint torque."""
    arm = fc.Arm((fc.DrivenJoint("shoulder", "y"), fc.FlexibleLink(ROD, segments=3, name_prefix="a_"),
                  fc.DrivenJoint("elbow", "y"), fc.RigidLink("fore", 0.2, 0.3)))
    m = mujoco.MjModel.from_xml_string(to_mjcf(arm, gravity=False))
    assert m.nu == 2
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, int(m.actuator_trnid[k][0]))
             for k in range(m.nu)]
    assert sorted(names) == ["elbow", "shoulder"]
    d = mujoco.MjData(m)
    d.ctrl[:] = (0.3, -0.2)
    mujoco.mj_forward(m, d)
    torque = {n: float(d.qfrc_actuator[m.jnt_dofadr[mujoco.mj_name2id(
        m, mujoco.mjtObj.mjOBJ_JOINT, n)]]) for n in names}
    assert torque[names[0]] == pytest.approx(0.3, rel=1e-15)
    assert torque[names[1]] == pytest.approx(-0.2, rel=1e-15)
    assert np.count_nonzero(d.qfrc_actuator) == 2


# -- SDFormat ------------------------------------------------------------------------------------
def _model(text: str) -> etree._Element:
    model = etree.fromstring(text.encode()).find("model")
    assert model is not None
    return model


def _pose(el: etree._Element | None) -> pin.SE3:
    assert el is not None and el.text is not None
    v = [float(x) for x in el.text.split()]
    return pin.SE3(Rotation.from_euler("xyz", v[3:]).as_matrix(), np.array(v[:3]))


def test_sdf_merges_the_payload_into_the_last_segment_by_the_parallel_axis_theorem() -> None:
    """Uniform layout, N = 4: the last piece (length l, mass m_s, centre l/2) and the payload
    (m_t, I_t about its centre, at l) merge into one link with centre of mass c =
    (m_s l/2 + m_t l)/(m_s + m_t), I_xx = I_s,xx + I_t,xx and I_yy = m_s (d²/16 + l²/12) +
    I_t,yy + m_s (l/2 − c)² + m_t (l − c)²."""
    tip_mass, tip_inertia = 0.05, (1e-5, 2e-5, 3e-5)
    link = fc.FlexibleLink(ROD, segments=4, layout="uniform", tip_mass=tip_mass,
                           tip_inertia=tip_inertia)
    el = _model(to_sdf(link, point_masses=False)).find("link[@name='seg4']/inertial")
    assert el is not None
    l = ROD.length / 4
    m_s = ROD.density * ROD.area * l
    c = (m_s * l / 2 + tip_mass * l) / (m_s + tip_mass)
    assert float(el.findtext("mass") or "nan") == pytest.approx(m_s + tip_mass, rel=1e-12)
    assert [float(x) for x in (el.findtext("pose") or "").split()] == pytest.approx(
        [c, 0.0, 0.0, 0.0, 0.0, 0.0], rel=1e-12, abs=1e-15)
    d2 = ROD.section.diameter**2
    iyy = m_s * (d2 / 16 + l**2 / 12) + tip_inertia[1] + m_s * (l / 2 - c)**2 \
        + tip_mass * (l - c)**2
    got = {k: float(el.findtext(f"inertia/{k}") or "nan") for k in ("ixx", "iyy", "izz", "ixy")}
    assert got["ixx"] == pytest.approx(m_s * d2 / 8 + tip_inertia[0], rel=1e-12)
    assert got["iyy"] == pytest.approx(iyy, rel=1e-12)
    assert got["izz"] == pytest.approx(iyy - tip_inertia[1] + tip_inertia[2], rel=1e-12)
    assert got["ixy"] == 0.0


#: base -j1 (about x)-> arm, spanning (0.3, 0, 0.3) to j2, with a bracket part-way along it,
#: rotated: the flexible link is mounted rotated in "arm", its clamp welded to it.
TILTED = """<robot name="tilted">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="arm"/>
    <origin xyz="0 0 0.1" rpy="0.2 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <link name="arm"><inertial><mass value="1"/>
    <inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j2" type="revolute"><parent link="arm"/><child link="hand"/>
    <origin xyz="0.3 0 0.3" rpy="0 0.3 0.1"/><axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="2.5" effort="10" velocity="1"/></joint>
  <link name="hand"><inertial><mass value="0.3"/>
    <inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="bracket" type="fixed"><parent link="arm"/><child link="camera"/>
    <origin xyz="0.1 0.02 0.1" rpy="0.4 -0.2 0.5"/></joint>
  <link name="camera"><inertial><mass value="0.1"/>
    <inertia ixx="1e-5" iyy="1e-5" izz="1e-5" ixy="0" ixz="0" iyz="0"/></inertial></link>
</robot>"""


def _tilted() -> fc.FlexModel:
    link = fc.FlexibleLink(fc.Beam.circular(0.3 * math.sqrt(2), 0.02, youngs_modulus=70e9,
                                            density=2700.0), segments=5)
    return splice(TILTED, "arm", link).load(tip_frame="flex_tip")


def test_sdf_joint_poses_compose_to_pinocchios_frames() -> None:
    fm = _tilted()
    model = _model(to_sdf(fm))
    world = {"world": pin.SE3.Identity()}
    joints = {j.get("name"): j for j in model.findall("joint")}
    # every link's pose is its joint's; a joint's pose is relative to its parent link
    pending = list(joints.values())
    while pending:
        j = pending.pop(0)
        parent, child = j.findtext("parent"), j.findtext("child")
        if parent not in world:
            pending.append(j)
            continue
        pose = j.find("pose")
        assert pose is not None and pose.get("relative_to") in (parent, "__model__")
        world[child] = world[parent] * _pose(pose)
    q = fm.neutral()
    pin.framesForwardKinematics(fm.model, fm.data, q)
    checked = 0
    for name, placement in world.items():
        if name == "world" or not fm.model.existBodyName(name):
            continue
        ref = fm.data.oMf[fm.model.getFrameId(name)]
        np.testing.assert_allclose(placement.homogeneous, ref.homogeneous, atol=1e-12)
        checked += 1
    assert checked >= 7            # base, arm, flex_seg1..5, hand
    # the joint axes in the world are Pinocchio's
    for name, j in joints.items():
        if name == "world_fixed" or j.get("type") == "fixed":
            continue
        axis = world[j.findtext("child")].rotation @ np.array(
            [float(x) for x in (j.findtext("axis/xyz") or "").split()])
        jid = fm.model.getJointId(name)
        ref_axis = fm.data.oMi[jid].rotation @ _joint_axis(fm.model.joints[jid])
        np.testing.assert_allclose(axis / np.linalg.norm(axis), ref_axis, atol=1e-12)


def _joint_axis(joint: Any) -> np.ndarray:
    short = joint.shortname()
    if short.startswith("JointModelRU"):             # unaligned revolute
        return np.asarray(joint.extract().axis, dtype=float)
    return np.eye(3)["XYZ".index(short[-1])]


def test_sdf_visuals_of_a_welded_rotated_body_point_along_its_beam() -> None:
    """The clamp piece (welded, rotated, to the robot's arm) is a cylinder along the beam: in
    the world its axis (local z) is the span's direction and its centre l/4 along it."""
    fm = _tilted()
    model = _model(to_sdf(fm))
    pin.framesForwardKinematics(fm.model, fm.data, fm.neutral())
    arm = fm.data.oMf[fm.model.getFrameId("arm")]
    clamp = fm.data.oMf[fm.model.getFrameId("flex_clamp")]
    visual = model.find("link[@name='arm']/visual[@name='flex_clamp_visual']")
    assert visual is not None
    world = arm * _pose(visual.find("pose"))
    direction = clamp.rotation[:, 0]
    np.testing.assert_allclose(direction, arm.rotation @ (np.array([1.0, 0.0, 1.0]) / math.sqrt(2)),
                               atol=1e-12)
    np.testing.assert_allclose(world.rotation[:, 2], direction, atol=1e-12)
    l = 0.3 * math.sqrt(2) / 5
    np.testing.assert_allclose(world.translation, clamp.translation + direction * l / 4,
                               atol=1e-12)


def test_sdf_joint_limits_are_the_driven_joints_own() -> None:
    arm = fc.Arm((fc.DrivenJoint("shoulder", "y", lower=-0.5, upper=2.0),
                  fc.FlexibleLink(ROD, segments=3)))
    model = _model(to_sdf(arm))
    limit = model.find("joint[@name='shoulder']/axis/limit")
    assert limit is not None
    assert float(limit.findtext("lower") or "nan") == -0.5
    assert float(limit.findtext("upper") or "nan") == 2.0


# -- Gazebo point masses ---------------------------------------------------------------------------
def test_gazebo_point_masses_are_one_percent_of_the_donor() -> None:
    """A uniform link: the base and the hub link are massless; each gets a point mass from the
    nearest massive body, 1 % of its mass (at least 2e-6 kg)."""
    heavy = fc.FlexibleLink(ROD, segments=4, layout="uniform", hub=fc.Hub(1e-3))
    light = fc.FlexibleLink(fc.Beam.circular(0.04, 0.001, 70e9, 2700.0), segments=2,
                            layout="uniform")
    for link in (heavy, light):
        chain = fc.chain.discretize(link)
        masses = {b.name: b.mass for b in chain.bodies}
        new, moves = gazebo_chain(chain)
        assert moves
        for move in moves:
            assert move.mass == pytest.approx(max(0.01 * masses[move.source], 2e-6), rel=1e-12)
        assert math.fsum(b.mass for b in new.bodies) == pytest.approx(chain.total_mass,
                                                                      rel=1e-12)
        assert len(moves) == (2 if link.hub else 1)      # one per massless link


def _tree_and_pinocchio_mass(robot: str) -> tuple[np.ndarray, np.ndarray]:
    link = fc.FlexibleLink(fc.Beam.circular(0.3 * math.sqrt(2), 0.02, youngs_modulus=70e9,
                                            density=2700.0), segments=5)
    fm = splice(robot, "arm", link).load(tip_frame="flex_tip")
    tree = as_tree(fm)
    order = [fm.model.joints[fm.model.getJointId(j.name)].idx_v for j in tree.movable]
    ref = pin.crba(fm.model, fm.data, fm.neutral())
    ref = np.triu(ref) + np.triu(ref, 1).T
    return tree.mass_matrix(), ref[np.ix_(order, order)]


def test_the_exporters_mass_matrix_of_a_tilted_robot_is_pinocchios() -> None:
    mine, ref = _tree_and_pinocchio_mass(TILTED)
    np.testing.assert_allclose(mine, ref, rtol=0, atol=1e-12 * np.abs(ref).max())


def test_a_joint_without_an_axis_turns_about_x_in_the_exports() -> None:
    mine, ref = _tree_and_pinocchio_mass(TILTED.replace('<axis xyz="1 0 0"/>', ""))
    np.testing.assert_allclose(mine, ref, rtol=0, atol=1e-12 * np.abs(ref).max())


@pytest.mark.parametrize("layout, axial", [("uniform", False), ("hencky", True)])
def test_gazebo_point_masses_leave_the_mass_matrix_and_the_weight_unchanged(layout: str,
                                                                            axial: bool) -> None:
    """A particle at a point common to two bodies has the same inertia on either: moving δ
    from the donor (with its centre of mass and inertia corrected by the parallel-axis
    theorem) to a massless link changes neither M(q = 0) nor the centre of mass."""
    link = fc.FlexibleLink(ROD, segments=3, layout=layout, bending="spatial", axial=axial,
                           tip_mass=0.02)
    chain = fc.chain.discretize(link)
    new, moves = gazebo_chain(chain)
    assert moves
    before, after = chain_tree(chain), chain_tree(new)
    m0 = before.mass_matrix()
    np.testing.assert_allclose(after.mass_matrix(), m0, rtol=0, atol=1e-12 * np.abs(m0).max())

    def centre(tree: Any) -> np.ndarray:
        place = tree.world_placements()
        return sum(b.mass * (place[b.name][1] + place[b.name][0] @ np.asarray(b.com))
                   for b in tree.chain.bodies) / tree.chain.total_mass

    np.testing.assert_allclose(centre(after), centre(before), rtol=0, atol=1e-15)


# -- the pieces of a strip in MuJoCo: what is drawn, what collides, what each body weighs ---------
def _strip_models(mujoco: Any, **options: Any) -> dict[str, Any]:
    """The same 4-segment strip through MjSpec and through the MJCF text."""
    beam = fc.Beam.rectangular(0.5, 0.03, 0.002, youngs_modulus=200e9, density=7850.0)
    link = fc.FlexibleLink(beam, segments=4)
    return {"MjSpec": fc.export.mjcf_model(link, **options),
            "XML": mujoco.MjModel.from_xml_string(to_mjcf(link, **options))}


def _pieces(mujoco: Any, m: Any) -> list[int]:
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) for g in range(m.ngeom)]
    return [g for g, n in enumerate(names) if n == "clamp_geom" or n.startswith("seg")]


@pytest.mark.parametrize("path", ["MjSpec", "XML"])
def test_mujoco_draws_each_piece_of_a_strip_as_a_box_of_its_own_size(mujoco: Any,
                                                                     path: str) -> None:
    # MuJoCo's box size is the half-extent: the full extents are the piece's length and the
    # strip's width and thickness, and the pieces (half, N - 1 whole, half) tile L = 0.5 m
    m = _strip_models(mujoco)[path]
    pieces = _pieces(mujoco, m)
    extents = 2.0 * m.geom_size[pieces]
    assert extents[:, 0].sum() == pytest.approx(0.5, rel=1e-12)
    np.testing.assert_allclose(extents[:, 1:], [[0.03, 0.002]] * len(pieces), rtol=1e-12)


@pytest.mark.parametrize("path", ["MjSpec", "XML"])
def test_mujoco_bodies_carry_each_pieces_mass_and_box_inertia(mujoco: Any, path: str) -> None:
    # each piece is a solid box ρ·w·t·l: principal inertias m(w² + t²)/12, m(l² + t²)/12,
    # m(l² + w²)/12 about its centre, whatever the geoms (visual only) would give
    m = _strip_models(mujoco)[path]
    rho, w, t = 7850.0, 0.03, 0.002
    for g in _pieces(mujoco, m):
        body, length = m.geom_bodyid[g], 2.0 * m.geom_size[g][0]
        mass = rho * w * t * length
        assert m.body_mass[body] == pytest.approx(mass, rel=1e-12)
        expected = np.sort([mass * (w**2 + t**2) / 12, mass * (length**2 + t**2) / 12,
                            mass * (length**2 + w**2) / 12])
        np.testing.assert_allclose(np.sort(m.body_inertia[body]), expected, rtol=1e-9)


@pytest.mark.parametrize("path", ["MjSpec", "XML"])
@pytest.mark.parametrize("contacts", [False, True])
def test_the_pieces_collide_in_mujoco_only_when_contacts_are_asked_for(
        mujoco: Any, path: str, contacts: bool) -> None:
    m = _strip_models(mujoco, contacts=contacts)[path]
    pieces = _pieces(mujoco, m)
    assert set(m.geom_contype[pieces]) == set(m.geom_conaffinity[pieces]) == {int(contacts)}


def test_sdformat_draws_a_rods_pieces_as_cylinders_of_its_radius_and_length() -> None:
    # Each beam piece is a cylinder of the rod's radius, the pieces (half, N - 1 whole, half)
    # tile L, and the payload is a sphere of its mass at the rod's density: r = (3m / 4πρ)^(1/3)
    rod = fc.Beam.circular(0.5, 0.01, youngs_modulus=70e9, density=2700.0)
    root = etree.fromstring(to_sdf(fc.FlexibleLink(rod, segments=4, tip_mass=0.1)).encode())
    cylinders = [v.find("geometry/cylinder") for v in root.iter("visual")
                 if v.find("geometry/cylinder") is not None
                 and v.get("name") != "base_visual"]          # the clamp's collar
    assert len(cylinders) == 5
    assert {float(c.findtext("radius")) for c in cylinders} == {0.005}
    assert math.fsum(float(c.findtext("length")) for c in cylinders) == pytest.approx(0.5,
                                                                                     rel=1e-12)
    spheres = [v.find("geometry/sphere") for v in root.iter("visual")
               if v.find("geometry/sphere") is not None]
    assert [float(s.findtext("radius")) for s in spheres] == pytest.approx(
        [(3 * 0.1 / (4 * math.pi * 2700.0)) ** (1 / 3)], rel=1e-12)
