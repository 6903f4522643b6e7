"""Away from the defaults, against independent references (tests/reference_*.py).

Per-joint stiffness, damping and spring references that differ joint to joint (a hand-written
URDF, and per-joint damping in the spec), a pre-curved beam, every section kind, every hub axis,
the sign of the actuator torque, the linear model's rotation outputs and follower loads in a
simulation. Each reference is written in the test modules and shares no code with flexchain.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import flexchain as fc
import reference_beam as rb
import reference_planar as rp

E, RHO = 200e9, 7850.0


def _sym(m: np.ndarray) -> np.ndarray:
    return np.triu(m) + np.triu(m, 1).T


# -- a hand-written URDF: three joints with their own stiffness, damping and reference ---------------
K3 = (40.0, 25.0, 10.0)          # N·m/rad
D3 = (0.03, 0.02, 0.005)         # N·m·s/rad
R3 = (0.10, -0.05, 0.20)         # rad: the unloaded shape is a polygon
SEG = 0.1                        # m: joints at x = 0, 0.1, 0.2, tip at 0.3
MASS = 0.05                      # kg per piece, a point-like rod: inertia m l²/12 about y


def _hand_urdf() -> str:
    """Three 0.1 m pieces on revolute joints about y, written out by hand (no flexchain)."""
    iyy = MASS * SEG**2 / 12.0
    links, joints, gazebo = [], [], []
    links.append('<link name="base"/>')
    for i in range(1, 4):
        links.append(
            f'<link name="p{i}"><inertial><origin xyz="{SEG / 2} 0 0"/><mass value="{MASS}"/>'
            f'<inertia ixx="1e-9" iyy="{iyy}" izz="{iyy}" ixy="0" ixz="0" iyz="0"/>'
            '</inertial></link>')
        parent = "base" if i == 1 else f"p{i - 1}"
        x = 0.0 if i == 1 else SEG
        joints.append(
            f'<joint name="j{i}" type="revolute"><parent link="{parent}"/><child link="p{i}"/>'
            f'<origin xyz="{x} 0 0"/><axis xyz="0 1 0"/>'
            '<limit lower="-3.14" upper="3.14" effort="100" velocity="100"/>'
            f'<dynamics damping="{D3[i - 1]}"/></joint>')
        gazebo.append(f'<gazebo reference="j{i}"><springStiffness>{K3[i - 1]}</springStiffness>'
                      f'<springReference>{R3[i - 1]}</springReference></gazebo>')
    links.append('<link name="end"/>')
    joints.append(f'<joint name="end_fixed" type="fixed"><parent link="p3"/><child link="end"/>'
                  f'<origin xyz="{SEG} 0 0"/></joint>')
    return '<robot name="hand">' + "".join(links + joints + gazebo) + "</robot>"


def _hand_planar() -> rp.PlanarChain:
    return rp.PlanarChain(x=np.array([0.0, SEG, 2 * SEG]), k=np.array(K3), r=np.array(R3),
                          masses=np.full(3, MASS), com=np.array([0.5, 1.5, 2.5]) * SEG,
                          inertia=np.full(3, MASS * SEG**2 / 12.0), owner=np.array([1, 2, 3]))


def _polygon(angles) -> np.ndarray:
    """Joint points and tip of three 0.1 m pieces turned by ``angles`` (rad, about y)."""
    pts, phi = [np.zeros(3)], 0.0
    for a in angles:
        phi += a
        pts.append(pts[-1] + SEG * np.array([math.cos(phi), 0.0, -math.sin(phi)]))
    return np.array(pts)


def test_hand_written_urdf_per_joint_springs_dampers_and_references() -> None:
    model = fc.load(_hand_urdf())
    assert model.joint_names == ("j1", "j2", "j3")
    np.testing.assert_array_equal(model.stiffness, K3)
    np.testing.assert_array_equal(model.damping, D3)
    np.testing.assert_array_equal(model.q_ref, R3)
    # Dynamics: what RNEA lacks is exactly K (q − r) + D v, joint by joint.
    q, v = np.array([0.3, -0.2, 0.1]), np.array([1.0, -2.0, 3.0])
    bare = pin.rnea(model.model, model.model.createData(), q, v, np.zeros(3))
    expected = np.array(K3) * (q - np.array(R3)) + np.array(D3) * v
    np.testing.assert_allclose(model.inverse_dynamics(q, v, np.zeros(3)) - bare, expected,
                               rtol=1e-12, atol=1e-12)
    eom = model.equations_of_motion(q, v)
    np.testing.assert_allclose(np.diag(eom.K) if np.ndim(eom.K) == 2 else eom.K, K3, rtol=0)
    np.testing.assert_allclose(np.diag(eom.D) if np.ndim(eom.D) == 2 else eom.D, D3, rtol=0)
    # ... and the mass matrix is the independent planar one at this bent configuration.
    np.testing.assert_allclose(_sym(eom.M), _hand_planar().mass_matrix(q), rtol=1e-12, atol=1e-16)


def test_pre_curved_beam_rests_on_its_polygon() -> None:
    model = fc.load(_hand_urdf())
    eq = model.static_equilibrium(gravity=False)
    np.testing.assert_allclose(eq.q, R3, atol=1e-14)
    polygon = _polygon(R3)
    np.testing.assert_allclose(model.centerline(eq.q)[1:], polygon, atol=1e-15)  # j1 sits at the clamp
    np.testing.assert_allclose(eq.tip_position, polygon[-1], atol=1e-15)
    assert np.abs(model.passive_torque(R3)).max() == 0.0
    # Released from the straight shape with damping, it moves back to the polygon (q̈ > 0 where
    # the reference is above the current angle).
    a = model.forward_dynamics(np.zeros(3), np.zeros(3), gravity=False)
    m = _hand_planar().mass_matrix(np.zeros(3))
    np.testing.assert_allclose(a, np.linalg.solve(m, np.array(K3) * np.array(R3)), rtol=1e-10)
    # Away from q = 0 the spring acts on q_ref − q (not q_ref + q): at rest on the polygon no
    # acceleration, and at a bent shape M(q) q̈ = K (q_ref − q) (v = 0, no gravity).
    np.testing.assert_allclose(model.forward_dynamics(np.array(R3), np.zeros(3), gravity=False),
                               0.0, atol=1e-12)
    q = np.array([0.3, -0.2, 0.1])
    a = model.forward_dynamics(q, np.zeros(3), gravity=False)
    m = _hand_planar().mass_matrix(q)
    np.testing.assert_allclose(a, np.linalg.solve(m, np.array(K3) * (np.array(R3) - q)),
                               rtol=1e-10)


@pytest.mark.parametrize("gravity, force, moment", [
    (False, (0.0, 0.0, -3.0), (0.0, 0.0, 0.0)),
    (True, (0.0, 0.0, -1.0), (0.0, 0.0, 0.0)),
    (False, (0.0, 0.0, 0.0), (0.0, -1.5, 0.0)),
    (True, (1.0, 0.0, 2.0), (0.0, 0.4, 0.0))])
def test_hand_written_urdf_statics_against_planar_reference(gravity, force, moment) -> None:
    model = fc.load(_hand_urdf())
    eq = model.static_equilibrium(tip_force=force, tip_moment=moment, gravity=gravity)
    # plane coordinates: across = −z; a moment about +y turns like a positive joint angle
    ref = _hand_planar().solve(3 * SEG, force=(force[0], -force[2]), moment=moment[1],
                               gravity=rp.GRAVITY if gravity else 0.0)
    np.testing.assert_allclose(eq.q, ref, atol=1e-10)


def test_per_joint_damping_reaches_the_right_joints(paper_beam: fc.Beam) -> None:
    d = (0.5, 0.1, 0.02, 0.004, 0.0008)
    model = fc.build(fc.FlexibleLink(paper_beam, segments=5, joint_damping=d, name_prefix="a_"))
    assert model.joint_names == tuple(f"a_j{i}" for i in range(1, 6))
    np.testing.assert_array_equal(model.damping, d)
    v = np.array([1.0, -1.0, 2.0, -2.0, 3.0])
    np.testing.assert_array_equal(model.passive_torque(np.zeros(5), v), np.array(d) * v)
    zero = np.zeros(5)
    bare = pin.rnea(model.model, model.model.createData(), zero, v, zero)
    np.testing.assert_allclose(model.inverse_dynamics(zero, v, zero) - bare,
                               np.array(d) * v, rtol=1e-12)
    # ABA sees it too: the acceleration solves M a = −C v − g − D v.
    m = _sym(pin.crba(model.model, model.model.createData(), zero))
    np.testing.assert_allclose(model.forward_dynamics(zero, v),
                               np.linalg.solve(m, -bare - np.array(d) * v), rtol=1e-9)
    # Pinocchio's own copy (written to the URDF's <dynamics damping>) matches joint by joint.
    for jid in range(1, model.model.njoints):
        i = int(model.model.names[jid][3:]) - 1
        assert model.model.damping[model.model.idx_vs[jid]] == d[i]


# -- every section kind: piece inertia against the textbook, and in the model -----------------------
SECTIONS = {
    "rectangular": (lambda: fc.Beam.rectangular(0.6, 0.03, 0.004, E, RHO),
                    lambda m, l: rb.box_inertia(m, l, 0.03, 0.004), 0.03 * 0.004),
    "circular": (lambda: fc.Beam.circular(0.6, 0.012, E, RHO),
                 lambda m, l: rb.cylinder_inertia(m, l, 0.006), math.pi * 0.006**2),
    "tube": (lambda: fc.Beam.tube(0.6, 0.02, 0.014, E, RHO),
             lambda m, l: rb.tube_inertia(m, l, 0.01, 0.007), math.pi * (0.01**2 - 0.007**2)),
}


@pytest.mark.parametrize("kind", SECTIONS)
def test_piece_inertia_is_the_textbook_one(kind: str) -> None:
    make, textbook, area = SECTIONS[kind]
    beam = make()
    assert beam.area == pytest.approx(area, rel=1e-14)
    np.testing.assert_allclose(beam.section.piece_inertia(0.3, 0.07), textbook(0.3, 0.07),
                               rtol=1e-14)
    # In the model: segment 2 of N = 4 (hencky, 0.15 m) carries that inertia about its centre.
    model = fc.build(fc.FlexibleLink(beam, segments=4))
    jid = model.model.getJointId("j2")
    inertia = model.model.inertias[jid]
    mass = RHO * area * 0.15
    assert inertia.mass == pytest.approx(mass, rel=1e-13)
    np.testing.assert_allclose(inertia.lever, [0.075, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(np.diag(inertia.inertia), textbook(mass, 0.15), rtol=1e-12)


@pytest.mark.parametrize("kind", SECTIONS)
@pytest.mark.parametrize("plane", fc.description.link.PLANES)
def test_mass_matrix_of_every_section_and_plane(kind: str, plane: str) -> None:
    make, textbook, _ = SECTIONS[kind]
    beam = make()
    link = fc.FlexibleLink(beam, segments=5, plane=plane, tip_mass=0.1,
                           tip_inertia=(1e-5, 2e-5, 3e-5))
    model = fc.build(link)
    axis = 1 if plane == "vertical" else 2
    ei = beam.EI if plane == "vertical" else beam.EI_z
    ref = rp.straight_chain(0.6, ei, beam.mass_per_length, 5, "hencky",
                            lambda m, l: textbook(m, l)[axis], 0.1, (1e-5, 2e-5, 3e-5)[axis])
    q = np.array([0.4, -0.3, 0.2, 0.5, -0.1])
    np.testing.assert_allclose(_sym(pin.crba(model.model, model.data, q)), ref.mass_matrix(q),
                               rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(model.stiffness, ei / 0.12, rtol=1e-14)


# -- every hub axis -------------------------------------------------------------------------------------
def _hub_link(axis: str, plane: str, inertia: float = 2e-3) -> fc.FlexibleLink:
    beam = fc.Beam.rectangular(0.5, 0.02, 0.002, E, RHO)
    return fc.FlexibleLink(beam, segments=4, plane=plane, tip_mass=0.1,
                           hub=fc.Hub(inertia=inertia, axis=axis, damping=0.01))


@pytest.mark.parametrize("axis, plane", [("y", "vertical"), ("z", "lateral")])
def test_hub_about_the_bending_axis_against_planar_reference(axis: str, plane: str) -> None:
    link = _hub_link(axis, plane)
    model = fc.build(link)
    beam = link.beam
    k = 1 if plane == "vertical" else 2
    ei = beam.EI if plane == "vertical" else beam.EI_z
    ref = rp.straight_chain(0.5, ei, beam.mass_per_length, 4, "hencky",
                            lambda m, l: rb.box_inertia(m, l, 0.02, 0.002)[k], 0.1, 0.0,
                            hub_inertia=2e-3)
    q = np.array([0.7, 0.2, -0.3, 0.4, 0.1])
    np.testing.assert_allclose(_sym(pin.crba(model.model, model.data, q)), ref.mass_matrix(q),
                               rtol=1e-12, atol=1e-18)
    assert model.damping[0] == 0.01 and not model.elastic[0] and model.stiffness[0] == 0.0


@pytest.mark.parametrize("axis, plane, about", [("y", "lateral", 1), ("z", "vertical", 2)])
def test_hub_across_the_bending_plane_turns_the_whole_beam(axis, plane, about) -> None:
    link = _hub_link(axis, plane)
    model = fc.build(link)
    beam = link.beam
    # M₀₀ at the straight shape: hub + Σ pieces (m c² + own inertia about the hub axis) + tip m L².
    x = rb.hencky_positions(0.5, 4)
    edges = np.concatenate(([0.0], x, [0.5]))
    expected = 2e-3 + 0.1 * 0.5**2
    for a, b in zip(edges[:-1], edges[1:]):
        m = beam.mass_per_length * (b - a)
        expected += m * ((a + b) / 2) ** 2 + rb.box_inertia(m, b - a, 0.02, 0.002)[about]
    m00 = pin.crba(model.model, model.data, model.neutral())[0, 0]
    assert m00 == pytest.approx(expected, rel=1e-12)


# -- the actuator torque, from hand statics ------------------------------------------------------------
@pytest.mark.parametrize("axis, plane, force", [
    ("y", "vertical", (0.0, 0.0, -4.0)), ("y", "vertical", (1.0, 0.0, 3.0)),
    ("z", "lateral", (0.0, 2.0, 0.0))])
def test_actuator_torque_is_the_moment_the_hub_must_give(axis, plane, force) -> None:
    model = fc.build(_hub_link(axis, plane))
    eq = model.static_equilibrium(tip_force=force, gravity=False)
    tip = eq.tip_position
    moment_of_load = np.cross(tip, force)            # about the hub, N·m, world axes
    k = "xyz".index(axis)
    # The hub must cancel the load's moment about its axis: τ = −(r × F)·axis.
    assert eq.actuator_torque[0] == pytest.approx(-moment_of_load[k], rel=1e-9)
    assert np.all(eq.actuator_torque[1:] == 0.0)
    assert abs(eq.actuator_torque[0]) > 0.1


def test_actuator_torque_under_gravity_against_planar_reference() -> None:
    link = _hub_link("y", "vertical")
    model = fc.build(link)
    eq = model.static_equilibrium(gravity=True)
    beam = link.beam
    ref = rp.straight_chain(0.5, beam.EI, beam.mass_per_length, 4, "hencky",
                            lambda m, l: rb.box_inertia(m, l, 0.02, 0.002)[1], 0.1, 0.0,
                            hub_inertia=2e-3)
    q = ref.solve(0.5, gravity=rp.GRAVITY)
    np.testing.assert_allclose(eq.q, q, atol=1e-10)
    held = ref.residual(q, 0.5, np.zeros(2), 0.0, rp.GRAVITY)[0]
    assert eq.actuator_torque[0] == pytest.approx(held, rel=1e-9)
    # Rough hand check: the weight (beam + payload) hangs about half / all of L from the hub.
    weight_moment = rp.GRAVITY * (beam.mass * 0.25 + 0.1 * 0.5)
    assert eq.actuator_torque[0] == pytest.approx(-weight_moment, rel=0.05)


# -- the linear model's outputs: translations and rotations ------------------------------------------
@pytest.mark.parametrize("plane", fc.description.link.PLANES)
def test_linear_model_static_gains_of_force_and_moment(paper_beam: fc.Beam, plane: str) -> None:
    n = 8
    model = fc.build(fc.FlexibleLink(paper_beam, segments=n, plane=plane))
    ei = paper_beam.EI if plane == "vertical" else paper_beam.EI_z
    across, bend = ("z", "y") if plane == "vertical" else ("y", "z")
    lm = model.linearize(inputs=(f"tip_force_{across}", f"tip_moment_{bend}"),
                         outputs=(f"tip_{across}", f"tip_r{bend}", "tip_x"), gravity=False)
    gain = -lm.C @ np.linalg.solve(lm.A, lm.B)        # static response per unit input
    length = paper_beam.length
    delta = rb.chain_tip_load_deflection(1.0, length, ei, n, "hencky")
    slope = rb.chain_tip_load_slope(1.0, length, ei, n, "hencky")
    # A unit force along +across: the tip moves by δ along it and turns towards it. Vertical:
    # an upward force turns the tip about −y; lateral: a +y force turns it about +z.
    sign = -1.0 if plane == "vertical" else 1.0
    assert slope == pytest.approx(length**2 / (2 * ei), rel=1e-13)    # Hencky's tip slope is exact
    np.testing.assert_allclose(gain[:, 0], [delta, sign * slope, 0.0], rtol=1e-10, atol=1e-12)
    # A unit moment about the bending axis: rotation L/EI, displacement L²/2EI (exact for Hencky).
    np.testing.assert_allclose(gain[:, 1], [sign * length**2 / (2 * ei), length / ei, 0.0],
                               rtol=1e-10, atol=1e-12)


# -- follower loads in a simulation --------------------------------------------------------------------
@pytest.mark.parametrize("integrator", ["implicit", "newmark", "explicit", "radau", "bdf"])
def test_follower_load_in_a_damped_run_settles_on_the_follower_equilibrium(
        paper_beam: fc.Beam, integrator: str) -> None:
    n = 6
    model = fc.build(fc.FlexibleLink(paper_beam, segments=n, damping_ratio=1.0))
    wrench = np.array([0.0, 0.0, -6.0, 0.0, 0.0, 0.0])
    follower = model.static_equilibrium(tip_force=wrench[:3], gravity=False, follower=True)
    dead = model.static_equilibrium(tip_force=wrench[:3], gravity=False)
    # The static follower solve against the independent planar reference.
    ref = rp.straight_chain(0.5, paper_beam.EI, paper_beam.mass_per_length, n, "hencky",
                            lambda m, l: rb.box_inertia(m, l, 0.08, 0.001)[1])
    np.testing.assert_allclose(follower.q, ref.solve(0.5, force=(0.0, 6.0), follower=True),
                               atol=1e-10)
    gap = np.abs(follower.tip_position - dead.tip_position).max()
    assert gap > 0.01                                   # the two loads differ by a centimetre
    traj = model.simulate(1.5, dt=None if integrator == "explicit" else 2e-3,
                          tip_force=wrench[:3], integrator=integrator, gravity=False,
                          follower=True, progress=False)
    # Critically damped first mode (ω₁ = 20.6 rad/s): after 1.5 s the transient is e^(−30) small;
    # what is left is the integrator's: measured 6.1e-7 m (implicit), 3.5e-10 m (the others).
    # Tolerance 2e-6 m: 3× the worst, and 6000× below the dead/follower gap.
    np.testing.assert_allclose(traj.tip_positions[-1], follower.tip_position, atol=2e-6)


def test_equations_of_motion_terms_against_planar_reference() -> None:
    model = fc.load(_hand_urdf())
    ref = _hand_planar()
    q, v = np.array([0.3, -0.2, 0.4]), np.array([0.5, -1.0, 2.0])
    eom = model.equations_of_motion(q, v)
    np.testing.assert_allclose(eom.M, ref.mass_matrix(q), rtol=1e-12, atol=1e-16)   # as given
    # g: the gradient of the weights' potential; by the planar residual without springs
    k0 = rp.PlanarChain(x=ref.x, k=np.zeros(3), masses=ref.masses, com=ref.com,
                        inertia=ref.inertia, owner=ref.owner)
    np.testing.assert_allclose(eom.g, k0.residual(q, 3 * SEG, np.zeros(2), 0.0, rp.GRAVITY),
                               rtol=1e-12, atol=1e-14)
    # C v: what is left of RNEA at zero acceleration, with Ṁ = Σ ∂M/∂q_i v_i ≈ by differences
    h = 1e-6
    mdot = sum((ref.mass_matrix(q + h * e) - ref.mass_matrix(q - h * e)) / (2 * h) * vi
               for e, vi in zip(np.eye(3), v))
    np.testing.assert_allclose(eom.C + eom.C.T, mdot, atol=1e-8)          # Ṁ − 2C skew
    np.testing.assert_array_equal(np.diag(eom.K), K3)
    np.testing.assert_array_equal(eom.q_ref, R3)
    assert eom.S.shape == (0, 3)
    # J_tip: the planar tip point's Jacobian (x and −z rows), and the rotation about y
    jac = np.column_stack([(ref.tip(q + h * e, 3 * SEG)[0] - ref.tip(q - h * e, 3 * SEG)[0])
                           / (2 * h) for e in np.eye(3)])
    np.testing.assert_allclose(eom.J_tip[0], jac[0], atol=1e-8)
    np.testing.assert_allclose(-eom.J_tip[2], jac[1], atol=1e-8)
    np.testing.assert_allclose(eom.J_tip[4], 1.0, atol=1e-15)
    # the defaults: gravity on, dead load
    a = np.array([1.0, 2.0, -1.0])
    w = np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(model.inverse_dynamics(q, v, a, tip_force=w[:3]),
                                  model.inverse_dynamics(q, v, a, tip_force=w[:3], gravity=True,
                                                         follower=False))
    np.testing.assert_array_equal(model.forward_dynamics(q, v, tip_force=w[:3]),
                                  model.forward_dynamics(q, v, tip_force=w[:3], gravity=True,
                                                         follower=False))
    assert not np.allclose(model.forward_dynamics(q, v, tip_force=w[:3]),
                           model.forward_dynamics(q, v, tip_force=w[:3], follower=True))


def test_driven_hub_selection_matrix() -> None:
    model = fc.build(_hub_link("y", "vertical"))
    eom = model.equations_of_motion(model.neutral(), np.zeros(model.nv))
    np.testing.assert_array_equal(eom.S, np.eye(model.nv)[:1])
