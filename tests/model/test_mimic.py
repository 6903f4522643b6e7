"""Mimic joints honoured: the mimicking joint has no coordinate and follows m·q_a + c.

The reference is the same robot without the ``<mimic>`` relation, parsed by Pinocchio as a plain
model (every joint its own coordinate, no mimic code involved), with the coupling written out by
hand from the URDF numbers: q_full = G q + c, so M = Gᵀ M_full G, forces Gᵀ τ_full,
K and D as Gᵀ (·) G, and the tip load through J_fullᵀ. A planar mechanism in the x-z plane:
base -j1-> l1 -j2 (mimics j1: q2 = −0.6 q1 + 0.3, damped)-> l2, and a flexible steel strip of
4 segments mounted on l2, bending in the same plane.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import scipy.integrate
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st
from lxml import etree

import flexchain as fc
from flexchain.robots.mount import attach

MULT, OFFSET = -0.6, 0.3
D1, D2 = 0.05, 0.3        # joint damping of j1 and of the mimicking j2, N·m·s/rad
N = 4
STRIP = fc.Beam.rectangular(0.3, 0.03, 0.002, youngs_modulus=200e9, density=7850.0)


def _robot(mimic: str = f'<mimic joint="j1" multiplier="{MULT}" offset="{OFFSET}"/>',
           extra: str = "") -> str:
    limit = '<limit lower="-3" upper="3" effort="50" velocity="5"/>'
    return f"""<robot name="planar">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 1 0"/>{limit}<dynamics damping="{D1}"/></joint>
  <link name="l1"><inertial><origin xyz="0.2 0 0.02"/><mass value="1.3"/>
    <inertia ixx="0.01" iyy="0.02" izz="0.03" ixy="0.001" ixz="0.002" iyz="0"/></inertial></link>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.4 0 0"/><axis xyz="0 1 0"/>{limit}<dynamics damping="{D2}"/>{mimic}</joint>
  <link name="l2"><inertial><origin xyz="0.12 0 0"/><mass value="0.8"/>
    <inertia ixx="0.004" iyy="0.01" izz="0.008" ixy="0" ixz="0" iyz="0"/></inertial></link>
  {extra}
</robot>"""


def _mounted(robot: str) -> str:
    return attach(robot, "l2", fc.FlexibleLink(STRIP, segments=N, tip_mass=0.05,
                                                damping_ratio=0.02),
                  ((0.25, 0.0, 0.0), (0.0, 0.0, 0.0))).urdf


TEXT = _mounted(_robot())
PLAIN = _mounted(_robot(mimic=""))   # the same robot, j2 independent: the reference model


class Reference:
    """Reduced dynamics of the plain model under the hand-written coupling (SI units)."""

    def __init__(self, fm: fc.FlexModel) -> None:
        self.model = pin.buildModelFromXML(PLAIN)
        self.model.gravity.linear = np.array([0.0, 0.0, -9.80665])   # flexchain's standard g
        self.data = self.model.createData()
        full = [self.model.names[j] for j in range(1, self.model.njoints)]
        assert fm.joint_names == tuple(n for n in full if n != "j2")
        self.G = np.zeros((self.model.nv, fm.nv))
        self.c = np.zeros(self.model.nq)
        for row, name in enumerate(full):
            if name == "j2":
                self.G[row, fm.joint_names.index("j1")] = MULT
                self.c[row] = OFFSET
            else:
                self.G[row, fm.joint_names.index(name)] = 1.0
        # springs and dampers read from the file's own elements (lxml, not flexchain's reader)
        root = etree.fromstring(PLAIN.encode())
        k_full, d_full = np.zeros(self.model.nv), np.zeros(self.model.nv)
        for row, name in enumerate(full):
            joint = root.find(f"joint[@name='{name}']")
            dyn = joint.find("dynamics")
            d_full[row] = float(dyn.get("damping", 0.0)) if dyn is not None else 0.0
            spring = root.find(f"gazebo[@reference='{name}']/springStiffness")
            k_full[row] = float(spring.text) if spring is not None else 0.0
        assert np.count_nonzero(k_full) == N
        self.K = self.G.T @ np.diag(k_full) @ self.G
        self.D = self.G.T @ np.diag(d_full) @ self.G
        self.q_ref = np.zeros(fm.nv)
        self.tip = self.model.getFrameId("flex_tip")

    def qf(self, q: np.ndarray) -> np.ndarray:
        return self.G @ q + self.c

    def mass(self, q: np.ndarray) -> np.ndarray:
        m = pin.crba(self.model, self.data, self.qf(q))
        return self.G.T @ (np.triu(m) + np.triu(m, 1).T) @ self.G

    def gravity(self, q: np.ndarray) -> np.ndarray:
        return self.G.T @ pin.computeGeneralizedGravity(self.model, self.data, self.qf(q))

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        return pin.computeFrameJacobian(self.model, self.data, self.qf(q), self.tip,
                                        pin.ReferenceFrame.LOCAL_WORLD_ALIGNED) @ self.G

    def bias(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Gᵀ (C v + g)_full + K (q − q_ref) + D v, N·m."""
        nle = pin.rnea(self.model, self.data, self.qf(q), self.G @ v, np.zeros(self.model.nv))
        return self.G.T @ nle + self.K @ (q - self.q_ref) + self.D @ v

    def accel(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
              wrench: np.ndarray | None = None) -> np.ndarray:
        rhs = tau - self.bias(q, v)
        if wrench is not None:
            rhs += self.jacobian(q).T @ wrench
        return np.linalg.solve(self.mass(q), rhs)


@pytest.fixture(scope="module")
def fm() -> fc.FlexModel:
    with warnings.catch_warnings():
        warnings.simplefilter("error", fc.model.mimic.MimicJointWarning)   # honoured: nothing to warn about
        return fc.load(TEXT)


@pytest.fixture(scope="module")
def ref(fm: fc.FlexModel) -> Reference:
    return Reference(fm)


def test_the_mimicking_joint_has_no_coordinate(fm: fc.FlexModel, ref: Reference) -> None:
    assert fm.nv == 1 + N and fm.joint_names == ("j1",) + tuple(f"flex_j{i}" for i in
                                                                range(1, N + 1))
    assert fm.mimic_joints == {"j2": ("j1", MULT, OFFSET)}
    assert fm.actuated_joint_names == ("j1",) and int(fm.elastic.sum()) == N
    # the damper of j2 acts through the coupling: D[j1] = d1 + m² d2
    assert fm.damping[0] == pytest.approx(D1 + MULT**2 * D2, rel=1e-15)
    np.testing.assert_allclose(np.diag(fm.damping), ref.D, rtol=1e-14, atol=0)
    np.testing.assert_allclose(np.diag(fm.stiffness), ref.K, rtol=1e-14, atol=0)
    # the independent reading keeps a coordinate for j2, and says so
    with pytest.warns(fc.model.mimic.MimicJointWarning, match="'j2' \\(mimics 'j1'\\)"):
        independent = fc.load(TEXT, mimic="independent")
    assert independent.nv == fm.nv + 1 and "j2" in independent.joint_names
    assert independent.mimic_joints == {}
    with pytest.raises(fc.errors.SpecError, match="mimic"):
        fc.load(TEXT, mimic="honour")


def test_kinematics_follow_the_relation(fm: fc.FlexModel, ref: Reference) -> None:
    rng = np.random.default_rng(3)
    for _ in range(10):
        q = rng.uniform(-1.0, 1.0, fm.nv)
        got = fm.forward_kinematics(q)
        pin.framesForwardKinematics(ref.model, ref.data, ref.qf(q))
        for name, pose in got.items():
            want = ref.data.oMf[ref.model.getFrameId(name)]
            np.testing.assert_allclose(pose.homogeneous, want.homogeneous, atol=1e-12)
        # by hand: l2 is turned by q1 + (m q1 + c) about y, and sits 0.4 m along l1
        rel = got["l1"].inverse() * got["l2"]
        assert rel.translation == pytest.approx([0.4, 0.0, 0.0], abs=1e-12)
        angle = math.atan2(rel.rotation[0, 2], rel.rotation[0, 0])
        assert angle == pytest.approx(MULT * q[0] + OFFSET, abs=1e-12)
        np.testing.assert_allclose(fm.tip_pose(q).homogeneous,
                                   ref.data.oMf[ref.tip].homogeneous, atol=1e-12)


def test_equations_of_motion_are_the_coupled_ones(fm: fc.FlexModel, ref: Reference) -> None:
    rng = np.random.default_rng(4)
    for _ in range(5):
        q, v = rng.uniform(-1, 1, fm.nv), rng.normal(size=fm.nv)
        eom = fm.equations_of_motion(q, v)
        np.testing.assert_allclose(eom.M, ref.mass(q), rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(eom.g, ref.gravity(q), rtol=1e-12, atol=1e-12)
        c_full = pin.computeCoriolisMatrix(ref.model, ref.data, ref.qf(q), ref.G @ v)
        np.testing.assert_allclose(eom.C, ref.G.T @ c_full @ ref.G, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(eom.J_tip, ref.jacobian(q), atol=1e-12)
        # energies: ½ vᵀ M v and the plain model's potential at G q + c
        kinetic, potential, elastic = fm.energy(q, v)
        assert kinetic == pytest.approx(0.5 * v @ ref.mass(q) @ v, rel=1e-12)
        assert potential == pytest.approx(
            pin.computePotentialEnergy(ref.model, ref.data, ref.qf(q)), rel=1e-12)
        assert elastic == pytest.approx(0.5 * q @ ref.K @ q, rel=1e-12)
    # with a rotor armature A on the driven joint, as Pinocchio counts it: ½ vᵀ (M + A) v
    saved = fm.model.armature.copy()
    try:
        fm.model.armature = np.array([0.07] + [0.0] * N)
        kinetic = fm.energy(q, v)[0]
        assert kinetic == pytest.approx(0.5 * v @ ref.mass(q) @ v + 0.5 * 0.07 * v[0]**2,
                                        rel=1e-12)
        m = fm.equations_of_motion(q, v).M
        assert m[0, 0] == pytest.approx(ref.mass(q)[0, 0] + 0.07, rel=1e-12)
    finally:
        fm.model.armature = saved


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-2, 2), min_size=3 * (1 + N), max_size=3 * (1 + N)),
       st.lists(st.floats(-5, 5), min_size=6, max_size=6))
def test_aba_and_rnea_invert_each_other_and_match_the_reference(xs: list[float],
                                                                wrench: list[float]) -> None:
    fm, ref = _MODEL, _REF
    x = np.array(xs).reshape(3, -1)
    q, v, tau = x[0], x[1], 10 * x[2]
    w = np.array(wrench)
    a = fm.forward_dynamics(q, v, tau, tip_force=w[:3], tip_moment=w[3:])
    np.testing.assert_allclose(a, ref.accel(q, v, tau, w), rtol=1e-9,
                               atol=1e-9 * float(np.abs(a).max()))
    np.testing.assert_allclose(fm.inverse_dynamics(q, v, a, tip_force=w[:3], tip_moment=w[3:]), tau,
                               atol=1e-9 * max(1.0, float(np.abs(tau).max())))
    np.testing.assert_allclose(fm.forward_dynamics(q, v, tau, gravity=False),
                               np.linalg.solve(ref.mass(q), tau - ref.bias(q, v)
                                               + ref.gravity(q)), rtol=1e-8, atol=1e-8)


_MODEL = fc.load(TEXT)
_REF = Reference(_MODEL)


def test_statics_with_the_actuator_torque(fm: fc.FlexModel, ref: Reference) -> None:
    q0 = np.zeros(fm.nv)
    q0[0] = 0.4
    force = np.array([0.0, 0.0, -3.0])
    eq = fm.static_equilibrium(tip_force=force, q0=q0)
    assert eq.converged and eq.stable
    assert eq.q[0] == q0[0]                                      # the driven joint held
    # reference: Gᵀ(g − Jᵀ f) + K q = Sᵀ u, the elastic rows zero
    r = ref.gravity(eq.q) - ref.jacobian(eq.q)[:3].T @ force + ref.K @ eq.q
    scale = float(np.abs(ref.K @ eq.q).max())
    np.testing.assert_allclose(r[1:], 0.0, atol=1e-9 * scale)
    np.testing.assert_allclose(eq.actuator_torque[0], r[0], rtol=1e-9)
    # its stability: the smallest eigenvalue of the tangent on the elastic joints equals the
    # reference's, by central differences of the reference residual (h = 1e-6 rad: error
    # O(h²) ≈ 1e-12 relative, the residual's rounding ≈ 1e-16/h ≈ 1e-10 relative)
    def residual(q: np.ndarray) -> np.ndarray:
        return ref.gravity(q) - ref.jacobian(q)[:3].T @ force + ref.K @ q

    h, free = 1e-6, np.arange(1, fm.nv)
    tangent = np.column_stack([(residual(eq.q + h * e) - residual(eq.q - h * e))[free] / (2 * h)
                               for e in np.eye(fm.nv)[free]])
    lowest = np.linalg.eigvalsh(0.5 * (tangent + tangent.T))[0]
    assert eq.min_eigenvalue == pytest.approx(lowest, rel=1e-7)
    # the tip's rotation about y, followed along the chain: q1 + (m q1 + c) + Σ beam angles
    assert eq.tip_rotation_vector[1] == pytest.approx(
        eq.q[0] + MULT * eq.q[0] + OFFSET + eq.q[1:].sum(), abs=1e-9)
    # a follower load goes through the static-torque derivatives: its tangent as well
    fol = fm.static_equilibrium(tip_force=(0.0, 0.0, -3.0), follower=True, q0=q0)
    assert fol.converged
    pin.framesForwardKinematics(ref.model, ref.data, ref.qf(fol.q))
    world = ref.data.oMf[ref.tip].rotation @ force
    r = ref.gravity(fol.q) - ref.jacobian(fol.q)[:3].T @ world + ref.K @ fol.q
    np.testing.assert_allclose(r[1:], 0.0, atol=1e-9 * scale)


@pytest.mark.parametrize("follower", [False, True])
def test_the_static_tangent_on_every_coordinate(fm: fc.FlexModel, ref: Reference,
                                                follower: bool) -> None:
    """∂(g − Jᵀ w)/∂q, the mimicked joint's column included (it moves j2 as well), against
    central differences of the reference (h = 1e-6 rad; agreement measured to ~1e-9)."""
    from flexchain.analysis.static_load import make_load

    force = np.array([0.5, 0.0, -3.0])
    load = make_load(fm, force, (0.0, 0.1, 0.0), True, follower)
    q = np.random.default_rng(5).uniform(-0.5, 0.5, fm.nv)

    def tau(x: np.ndarray) -> np.ndarray:
        if follower:        # fixed in the tip frame
            pin.framesForwardKinematics(ref.model, ref.data, ref.qf(x))
            rot = ref.data.oMf[ref.tip].rotation
            w = np.concatenate([rot @ force, rot @ np.array([0.0, 0.1, 0.0])])
        else:
            w = np.concatenate([force, [0.0, 0.1, 0.0]])
        return ref.gravity(x) - ref.jacobian(x).T @ w

    with fm.gravity_scope(True):
        got, tangent = load.torque(q, with_tangent=True)
    np.testing.assert_allclose(got, tau(q), rtol=1e-12, atol=1e-12)
    h = 1e-6
    want = np.column_stack([(tau(q + h * e) - tau(q - h * e)) / (2 * h) for e in np.eye(fm.nv)])
    np.testing.assert_allclose(tangent, want, atol=1e-7 * float(np.abs(want).max()))


def test_modes_are_those_of_the_coupled_system(fm: fc.FlexModel, ref: Reference) -> None:
    q = fm.neutral()
    m, k = ref.mass(q), ref.K
    locked = np.sqrt(scipy.linalg.eigh(k[1:, 1:], m[1:, 1:], eigvals_only=True)) / (2 * np.pi)
    np.testing.assert_allclose(fm.natural_frequencies(N, gravity=False), locked, rtol=1e-9)
    free = np.sqrt(np.abs(scipy.linalg.eigh(k, m, eigvals_only=True))) / (2 * np.pi)
    got = fm.natural_frequencies(N + 1, actuated="free", gravity=False)
    np.testing.assert_allclose(got[1:], free[1:], rtol=1e-9)
    assert abs(got[0]) < 1e-6 * free[1]


def test_linearization_is_the_reference_jacobian(fm: fc.FlexModel, ref: Reference) -> None:
    lin = fm.linearize(None, inputs=("hub_torque",), actuated="free", gravity=False)
    nv = fm.nv
    x0 = np.zeros(2 * nv)
    a_ref = np.zeros((2 * nv, 2 * nv))
    h = 1e-6

    def f(x: np.ndarray) -> np.ndarray:
        q, v = x[:nv], x[nv:]
        rhs = -ref.bias(q, v) + ref.gravity(q)      # gravity off
        return np.concatenate([v, np.linalg.solve(ref.mass(q), rhs)])

    for i in range(2 * nv):
        e = np.zeros(2 * nv)
        e[i] = h
        a_ref[:, i] = (f(x0 + e) - f(x0 - e)) / (2 * h)
    # central differences, h = 1e-6: measured 4e-12 of the largest entry (7.9e6 s⁻²); bound 1e-10
    np.testing.assert_allclose(lin.A, a_ref, rtol=0, atol=1e-10 * float(np.abs(a_ref).max()))
    b_ref = np.concatenate([np.zeros(nv), np.linalg.solve(ref.mass(x0[:nv]), np.eye(nv)[0])])
    np.testing.assert_allclose(lin.B[:, 0], b_ref, rtol=1e-9)


@pytest.mark.parametrize("integrator,bound", [("implicit", 5e-7), ("bdf", 1e-9)])
def test_simulation_follows_the_reference_ode(fm: fc.FlexModel, ref: Reference,
                                              integrator: str, bound: float) -> None:
    """Released from rest with the driven joint under a constant torque, 0.05 s (j1 turns by
    0.34 rad), against DOP853 on the reference's equations (rtol 1e-11). Measured largest
    difference: 1.5e-7 rad (implicit, rtol 1e-8) and 1.7e-10 rad (bdf); bounds 5e-7, 1e-9."""
    nv = fm.nv
    tau = np.zeros(nv)
    tau[0] = 2.0
    q0 = np.zeros(nv)
    q0[0] = 0.3

    def rhs(_t: float, x: np.ndarray) -> np.ndarray:
        return np.concatenate([x[nv:], ref.accel(x[:nv], x[nv:], tau)])

    sol = scipy.integrate.solve_ivp(rhs, (0.0, 0.05), np.concatenate([q0, np.zeros(nv)]),
                                    method="DOP853", rtol=1e-11, atol=1e-12, dense_output=True)
    tr = fm.simulate(0.05, 1e-4, q0=q0, torque=tau, integrator=integrator, rtol=1e-8,
                     atol=1e-10, progress=False)
    want = sol.sol(tr.times)[:nv].T
    np.testing.assert_allclose(tr.q, want, rtol=0, atol=bound)


def test_chains_of_mimics_collapse_onto_the_independent_joint() -> None:
    """j3 mimics j2, which mimics j1: q3 = m3 (m2 q1 + c2) + c3 (Pinocchio's parser alone
    refuses such a chain)."""
    extra = ('<joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/>'
             '<origin xyz="0.1 0 0"/><axis xyz="0 1 0"/>'
             '<limit lower="-3" upper="3" effort="1" velocity="1"/>'
             '<mimic joint="j2" multiplier="2.0" offset="-0.1"/></joint>'
             '<link name="l3"><inertial><mass value="0.2"/>'
             '<inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial></link>')
    fm = fc.load(_mounted(_robot(extra=extra)))
    assert fm.mimic_joints["j3"] == ("j1", pytest.approx(2.0 * MULT),
                                     pytest.approx(2.0 * OFFSET - 0.1))
    q = np.zeros(fm.nv)
    q[0] = 0.7
    frames = fm.forward_kinematics(q)
    rel = frames["l2"].inverse() * frames["l3"]
    angle = math.atan2(rel.rotation[0, 2], rel.rotation[0, 0])
    assert angle == pytest.approx(2.0 * (MULT * 0.7 + OFFSET) - 0.1, abs=1e-12)


@pytest.mark.parametrize("mimic,match", [
    ('<mimic joint="nowhere"/>', "'j2' mimics 'nowhere', which is not a joint"),
    ('<mimic joint="j1" multiplier="x"/>', "<mimic multiplier> of joint 'j2' = 'x' is not a number"),
    ('<mimic joint="j1" offset="nan"/>', "<mimic offset> of joint 'j2' = 'nan' is not finite"),
])
def test_bad_mimic_relations_are_refused(mimic: str, match: str) -> None:
    with pytest.raises(fc.errors.URDFError, match=match):
        fc.load(_mounted(_robot(mimic=mimic)))


def test_a_spring_in_a_mimic_relation_is_refused_but_loads_independent() -> None:
    # j1 mimics the first elastic joint of the strip: one coordinate cannot be both
    text = _mounted(_robot(mimic="")).replace(
        '<joint name="j1" type="revolute">',
        '<joint name="j1" type="revolute"><mimic joint="flex_j1"/>')
    with pytest.raises(fc.errors.URDFError, match="'flex_j1' carries a spring.*mimic='independent'"):
        fc.load(text)
    with pytest.warns(fc.model.mimic.MimicJointWarning):
        assert fc.load(text, mimic="independent").nv == 2 + N
    cycle = _robot(mimic='<mimic joint="j1"/>').replace(
        '<joint name="j1" type="revolute">', '<joint name="j1" type="revolute"><mimic joint="j2"/>')
    with pytest.raises(fc.errors.URDFError, match="cycle"):
        fc.load(_mounted(cycle))


def test_a_mimic_joint_on_an_unaligned_axis() -> None:
    """Pinocchio once lost the axis of a mimic joint not along x, y or z (PR #2763): the
    kinematics and the mass matrix against the plain model at q_full = G q + c."""
    def robot(mimic: str) -> str:
        return _mounted(_robot(mimic=mimic).replace(
            '<origin xyz="0.4 0 0"/><axis xyz="0 1 0"/>',
            '<origin xyz="0.4 0 0"/><axis xyz="0 0.6 0.8"/>'))

    fm = fc.load(robot(f'<mimic joint="j1" multiplier="{MULT}" offset="{OFFSET}"/>'))
    plain = pin.buildModelFromXML(robot(""))
    data = plain.createData()
    g = np.zeros((plain.nv, fm.nv))
    c = np.zeros(plain.nv)
    for row in range(plain.nv):
        name = plain.names[row + 1]
        if name == "j2":
            g[row, 0], c[row] = MULT, OFFSET
        else:
            g[row, fm.joint_names.index(name)] = 1.0
    q = np.random.default_rng(8).uniform(-1, 1, fm.nv)
    pin.framesForwardKinematics(plain, data, g @ q + c)
    for name, pose in fm.forward_kinematics(q).items():
        np.testing.assert_allclose(pose.homogeneous,
                                   data.oMf[plain.getFrameId(name)].homogeneous, atol=1e-12)
    m = pin.crba(plain, data, g @ q + c)
    m = np.triu(m) + np.triu(m, 1).T
    np.testing.assert_allclose(fm.equations_of_motion(q, np.zeros(fm.nv)).M, g.T @ m @ g,
                               rtol=1e-12, atol=1e-15)


def _with_mimic(text: str, joint: str, mimic: str) -> str:
    """``text`` with a ``<mimic>`` element (written by lxml) in joint ``joint``."""
    root = etree.fromstring(text.encode())
    root.find(f"joint[@name='{joint}']").append(etree.fromstring(mimic))
    return etree.tostring(root, encoding="unicode")


def test_a_mimicking_joint_adds_its_rotor_inertia_to_its_leader() -> None:
    """Arm with rotors on both driven joints (10:1 gears: A_a = 10²·1e-3 = 0.1 kg·m²,
    A_b = 10²·2e-3 = 0.2 kg·m², read from the file), b made to mimic a with multiplier 2:
    b's rotor turns twice as fast as a's, so the coordinate a carries A_a + 2²·A_b = 0.9 kg·m²
    (kinetic energy ½(A_a + 4 A_b) q̇_a²). Reference: Pinocchio's plain model of the same file
    (no mimic, no flexchain code), the hand-written A added to its CRBA and the hand-written G:
    M = Gᵀ (M_full + A_full) G. It once read 0.2 (b's rotor replacing a's)."""
    from flexchain.description.arm import Arm, DrivenJoint, RigidLink

    arm = Arm((DrivenJoint("a", "y", rotor_inertia=1e-3, gear_ratio=10.0),
               RigidLink("r", 0.3, 1.2, radius=0.02),
               DrivenJoint("b", "y", rotor_inertia=2e-3, gear_ratio=10.0),
               fc.FlexibleLink(STRIP, segments=3)))
    plain_text = fc.urdf_string(arm)
    text = _with_mimic(plain_text, "b", '<mimic joint="a" multiplier="2.0" offset="0"/>')
    with warnings.catch_warnings():
        warnings.simplefilter("error", fc.model.mimic.MimicJointWarning)
        fm = fc.load(text)
    assert fm.mimic_joints == {"b": ("a", 2.0, 0.0)}
    plain = pin.buildModelFromXML(plain_text)
    plain.gravity.linear = np.array([0.0, 0.0, -9.80665])
    data = plain.createData()
    names = [plain.names[j] for j in range(1, plain.njoints)]
    assert names[:2] == ["a", "b"] and fm.joint_names[0] == "a"
    g = np.zeros((plain.nv, fm.nv))
    g[0, 0], g[1, 0] = 1.0, 2.0
    for row in range(2, plain.nv):
        g[row, fm.joint_names.index(names[row])] = 1.0
    a_full = np.zeros(plain.nv)
    a_full[:2] = 0.1, 0.2
    np.testing.assert_allclose(fm.armature, np.r_[0.9, np.zeros(fm.nv - 1)], rtol=1e-12)
    rng = np.random.default_rng(12)
    q, v = rng.uniform(-1, 1, fm.nv), rng.normal(size=fm.nv)
    qf = g @ q
    m_full = pin.crba(plain, data, qf)
    m_full = np.triu(m_full) + np.triu(m_full, 1).T + np.diag(a_full)
    m_ref = g.T @ m_full @ g
    np.testing.assert_allclose(fm.equations_of_motion(q, v).M, m_ref, rtol=1e-12, atol=1e-15)
    # the kinetic energy and the accelerations under a hub torque carry the same inertia
    kinetic = 0.5 * (g @ v) @ m_full @ (g @ v)
    assert fm.energy(q, v)[0] == pytest.approx(kinetic, rel=1e-12)
    root = etree.fromstring(plain_text.encode())      # springs and dampers read by lxml
    k_full, d_full = np.zeros(plain.nv), np.zeros(plain.nv)
    for row, name in enumerate(names):
        spring = root.find(f"gazebo[@reference='{name}']/springStiffness")
        k_full[row] = float(spring.text) if spring is not None else 0.0
        dyn = root.find(f"joint[@name='{name}']/dynamics")
        d_full[row] = float(dyn.get("damping", 0.0)) if dyn is not None else 0.0
    tau = np.zeros(fm.nv)
    tau[0] = 1.5
    nle = pin.rnea(plain, data, qf, g @ v, np.zeros(plain.nv))
    rhs = tau - g.T @ (nle + k_full * qf + d_full * (g @ v))
    np.testing.assert_allclose(fm.forward_dynamics(q, v, tau), np.linalg.solve(m_ref, rhs),
                               rtol=1e-9, atol=1e-9)


def test_cli_pose_checks_the_mimic_follower_against_its_limits(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """j2 = 2·j1 + 0.1 with j2's limits [−0.5, 0.5] rad (j1's [−3, 3]): j1 must stay within
    [(−0.5 − 0.1)/2, (0.5 − 0.1)/2] = [−0.3, 0.2]. --pose j1=0.25 puts j2 at 0.6: refused
    (exit status 1), naming j2, its value, its range and j1's allowed range, in every command
    that takes a pose; the ends are accepted. An offset 0.7 puts j2 outside at the default
    j1 = 0: refused without --pose too. It once ran with j2 at 2.5 rad."""
    from flexchain.cli.main import main

    def write(offset: float) -> str:
        text = _mounted(_robot(mimic=f'<mimic joint="j1" multiplier="2.0" offset="{offset}"/>'))
        root = etree.fromstring(text.encode())
        limit = root.find("joint[@name='j2']/limit")
        limit.set("lower", "-0.5")
        limit.set("upper", "0.5")
        path = tmp_path / f"mimic{offset}.urdf"
        path.write_text(etree.tostring(root, encoding="unicode"))
        return str(path)

    path = write(0.1)
    for good in ("j1=0.2", "j1=-0.3", "j1=0"):
        assert main(["static", path, "--pose", good, "--no-gravity"]) == 0, good
        capsys.readouterr()
    assert main(["static", path, "--no-gravity"]) == 0
    capsys.readouterr()
    want = ("the pose puts the mimic joint 'j2' (= 2·j1 + 0.1) at 0.6 rad, outside its limits "
            "[-0.5, 0.5] rad: keep j1 within [-0.3, 0.2]")
    for command in (["static"], ["modes"], ["simulate", "--duration", "0.001", "--no-progress",
                                            "-o", str(tmp_path / "run.npz")]):
        assert main([command[0], path, *command[1:], "--pose", "j1=0.25"]) == 1, command
        assert want in capsys.readouterr().err, command
    assert not (tmp_path / "run.npz").exists()
    assert main(["static", path, "--pose", "j1=-0.31"]) == 1
    assert "'j2' (= 2·j1 + 0.1) at -0.52 rad" in capsys.readouterr().err
    # --mimic independent: j2 is a driven joint of its own, at its default 0 (inside)
    assert main(["static", path, "--mimic", "independent", "--pose", "j1=0.25"]) == 0
    capsys.readouterr()
    assert main(["static", write(0.7)]) == 1
    assert ("the pose puts the mimic joint 'j2' (= 2·j1 + 0.7) at 0.7 rad, outside its limits "
            "[-0.5, 0.5] rad: keep j1 within [-0.6, -0.1]") in capsys.readouterr().err


def test_what_pinocchio_does_with_mimic_joints_alone(fm: fc.FlexModel, ref: Reference) -> None:
    """Why flexchain computes some algorithms itself (Pinocchio 4.1): ABA, the derivatives and
    the energies refuse mimic joints, the Coriolis matrix is wrong, and CRBA is right on a fresh
    Data only. If this test fails, Pinocchio changed: the stand-ins in flexchain.model.mimic may go."""
    model = fm.model
    rng = np.random.default_rng(9)
    q, v = rng.uniform(-1, 1, fm.nv), rng.normal(size=fm.nv)
    data = model.createData()
    for call in (lambda: pin.aba(model, data, q, v, v),
                 lambda: pin.computeABADerivatives(model, data, q, v, v),
                 lambda: pin.computeRNEADerivatives(model, data, q, v, v),
                 lambda: pin.computeGeneralizedGravityDerivatives(model, data, q),
                 lambda: pin.computeKineticEnergy(model, data, q, v),
                 lambda: pin.computePotentialEnergy(model, data, q)):
        with pytest.raises(RuntimeError, match="does not support Joint Mimic"):
            call()
    c = pin.computeCoriolisMatrix(model, data, q, v)
    c_ref = ref.G.T @ pin.computeCoriolisMatrix(ref.model, ref.data, ref.qf(q), ref.G @ v) @ ref.G
    assert np.abs(c - c_ref).max() > 1e-3 * np.abs(c_ref).max()
    first = np.triu(pin.crba(model, model.createData(), q))
    np.testing.assert_allclose(first + np.triu(first, 1).T, ref.mass(q), atol=1e-14)
    again = model.createData()
    pin.crba(model, again, q)
    second = np.triu(pin.crba(model, again, q))
    assert np.abs(second + np.triu(second, 1).T - ref.mass(q)).max() > 1e-3
    # what Pinocchio does right with them: RNEA, gravity, static torque, Jacobians
    np.testing.assert_allclose(pin.rnea(model, data, q, v, v),
                               ref.G.T @ pin.rnea(ref.model, ref.data, ref.qf(q), ref.G @ v,
                                                  ref.G @ v), atol=1e-12)
