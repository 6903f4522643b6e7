"""Dynamics with springs and dampers: invariants (hypothesis) and independent references.

The defaults, refusals and equations of motion are checked on the hand-written three-joint URDF
of ``test_off_defaults.py`` (its own stiffness, damping, spring reference and mass per joint)
against the independent planar chain of ``tests/reference_planar.py`` (mass matrix from
hand-written body Jacobians, static residual from the gradient of its potential; no flexchain or
Pinocchio code), plus hand-written matrices and formulas. Plane coordinates: along = x,
across = −z; a moment about +y turns like a positive joint angle.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg
from hypothesis import given, settings, strategies as st

import flexchain as fc
from flexchain.model import dynamics
import reference_beam as rb
import reference_planar as rp
from strategies import links
from test_off_defaults import D3, SEG, _hand_planar, _hand_urdf

finite = st.floats(-1.0, 1.0)


@st.composite
def states(draw: st.DrawFn):
    link = draw(links(max_segments=10))
    model = fc.build(link)
    n = model.nv
    vec = st.lists(finite, min_size=n, max_size=n).map(np.array)
    q, v, x = draw(vec), 5.0 * draw(vec), draw(vec)
    # Loads scaled to the beam, so the check is relative to forces that matter for it.
    f_scale = link.beam.EI / link.beam.length**2
    wrench = np.array(draw(st.lists(finite, min_size=6, max_size=6)))
    wrench[:3] *= f_scale
    wrench[3:] *= f_scale * link.beam.length
    return model, q, v, x, wrench, draw(st.booleans()), draw(st.booleans())


@settings(max_examples=80, deadline=None)
@given(s=states())
def test_aba_inverts_rnea(s) -> None:
    """ABA(RNEA(a)) = a to 1e-9 of the accelerations in play (a itself and the free motion)."""
    model, q, v, a, wrench, follower, gravity = s
    kw = dict(tip_force=wrench[:3], tip_moment=wrench[3:], gravity=gravity, follower=follower)
    tau = model.inverse_dynamics(q, v, a, **kw)
    back = model.forward_dynamics(q, v, tau, **kw)
    scale = 1.0 + np.abs(a).max() + np.abs(model.forward_dynamics(q, v, **kw)).max()
    np.testing.assert_allclose(back, a, rtol=0, atol=1e-9 * scale)


@settings(max_examples=80, deadline=None)
@given(s=states())
def test_rnea_inverts_aba(s) -> None:
    """RNEA(ABA(τ)) = τ to 1e-9 of the torques in play (τ and those of springs, gravity, load)."""
    model, q, v, x, wrench, follower, gravity = s
    kw = dict(tip_force=wrench[:3], tip_moment=wrench[3:], gravity=gravity, follower=follower)
    tau = x * np.abs(model.stiffness).max()
    a = model.forward_dynamics(q, v, tau, **kw)
    back = model.inverse_dynamics(q, v, a, **kw)
    scale = 1e-300 + np.abs(tau).max() + np.abs(
        model.inverse_dynamics(q, v, np.zeros(model.nv), **kw)).max()
    np.testing.assert_allclose(back, tau, rtol=0, atol=1e-9 * scale)


def test_springs_and_dampers_are_in_both_directions(paper_beam: fc.Beam) -> None:
    model = fc.build(fc.FlexibleLink(paper_beam, segments=6, joint_damping=0.05))
    q, v = np.linspace(-0.1, 0.2, 6), np.linspace(0.3, -0.4, 6)
    zero = np.zeros(6)
    bare = pin.rnea(model.model, model.data, q, v, zero)
    tau = model.inverse_dynamics(q, v, zero)
    np.testing.assert_allclose(tau - bare, model.stiffness * q + 0.05 * v, atol=1e-12)
    # ABA with the same torque gives zero acceleration: the springs are in ABA too.
    np.testing.assert_allclose(model.forward_dynamics(q, v, tau), zero, atol=1e-9)


def test_tip_load_maps_through_the_frame_jacobian(paper_beam: fc.Beam) -> None:
    model = fc.build(fc.FlexibleLink(paper_beam, segments=7, tip_mass=0.1))
    q = np.random.default_rng(1).normal(scale=0.3, size=7)
    w = np.array([0.3, -0.2, -1.5, 0.05, 0.1, -0.02])
    zero = np.zeros(7)
    tau = model.inverse_dynamics(q, zero, zero, tip_force=w[:3], tip_moment=w[3:], gravity=False)
    data = model.model.createData()
    jac = pin.computeFrameJacobian(model.model, data, q, model.tip_frame_id,
                                   pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    np.testing.assert_allclose(tau - model.stiffness * q, -jac.T @ w, atol=1e-12)
    # A follower wrench is given in tip axes: the same as the dead one rotated into the world.
    rot = model.tip_pose(q).rotation
    tau_f = model.inverse_dynamics(q, zero, zero, tip_force=rot.T @ w[:3],
                                   tip_moment=rot.T @ w[3:], gravity=False, follower=True)
    np.testing.assert_allclose(tau_f, tau, atol=1e-12)


@pytest.mark.parametrize("layout", fc.description.link.LAYOUTS)
def test_mass_matrix_matches_independent_planar_formula(paper_beam: fc.Beam, layout: str) -> None:
    link = fc.FlexibleLink(paper_beam, segments=9, layout=layout, tip_mass=0.2,
                           tip_inertia=(1e-5, 2e-5, 3e-5))
    model = fc.build(link)
    m_pin = pin.crba(model.model, model.data, model.neutral())
    m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T
    ref = rp.straight_chain(0.5, paper_beam.EI, paper_beam.mass_per_length, 9, layout,
                            lambda m, l: rb.box_inertia(m, l, 0.08, 0.001)[1], 0.2, 2e-5)
    np.testing.assert_allclose(m_pin, ref.mass_matrix(model.neutral()), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(model.stiffness, paper_beam.EI / (0.5 / 9), rtol=1e-14)
    # away from the straight shape too (CRBA at a bent configuration)
    q = np.linspace(-0.6, 0.9, 9)
    m_bent = pin.crba(model.model, model.data, q)
    np.testing.assert_allclose(np.triu(m_bent) + np.triu(m_bent, 1).T, ref.mass_matrix(q),
                               rtol=1e-12, atol=1e-15)
    # the code's own planar formula (used for ω₁ of the damping ratio) agrees with both
    np.testing.assert_allclose(fc.chain.chain.planar_matrices(link)[0], m_pin, rtol=1e-12, atol=1e-15)


def test_damping_ratio_gives_stiffness_proportional_damping(paper_beam: fc.Beam) -> None:
    link = fc.FlexibleLink(paper_beam, segments=20, tip_mass=0.2, damping_ratio=0.02)
    model = fc.build(link)
    ref = rp.straight_chain(0.5, paper_beam.EI, paper_beam.mass_per_length, 20, "hencky",
                            lambda m, l: rb.box_inertia(m, l, 0.08, 0.001)[1], 0.2)
    w2 = scipy.linalg.eigh(np.diag(ref.k), ref.mass_matrix(np.zeros(20)), eigvals_only=True)
    omega1 = float(np.sqrt(w2[0]))
    k = paper_beam.EI / (0.5 / 20)
    np.testing.assert_allclose(model.damping, 2 * 0.02 / omega1 * k, rtol=1e-10)
    assert fc.chain.chain.first_bending_frequency(link) == pytest.approx(omega1, rel=1e-10)


def test_gravity_switch(paper_beam: fc.Beam) -> None:
    model = fc.build(fc.FlexibleLink(paper_beam, segments=4, tip_mass=0.2))
    q = np.zeros(4)
    a_g = model.forward_dynamics(q, q)
    a_0 = model.forward_dynamics(q, q, gravity=False)
    assert np.all(a_0 == 0) and a_g[0] > 0          # gravity bends the strip down (+q about y)
    np.testing.assert_array_equal(model.forward_dynamics(q, q), a_g)


def test_bad_shapes_are_named(paper_beam: fc.Beam) -> None:
    model = fc.build(fc.FlexibleLink(paper_beam, segments=4))
    with pytest.raises(fc.errors.InputShapeError, match=r"q has shape \(3,\), expected \(4,\)"):
        model.forward_dynamics(np.zeros(3), np.zeros(4))
    with pytest.raises(fc.errors.InputShapeError, match="tau"):
        model.forward_dynamics(np.zeros(4), np.zeros(4), np.zeros(5))
    with pytest.raises(fc.errors.InputShapeError, match="tip_force"):
        model.inverse_dynamics(np.zeros(4), np.zeros(4), np.zeros(4), tip_force=(0, 1))
    with pytest.raises(fc.errors.InputShapeError, match="tip_moment"):
        model.inverse_dynamics(np.zeros(4), np.zeros(4), np.zeros(4), tip_moment=(0, 0, 0, 1))
    with pytest.raises(ValueError):
        model.tip_pose([0, 0])


def test_readonly_model_vectors(paper_beam: fc.Beam) -> None:
    model = fc.build(fc.FlexibleLink(paper_beam, segments=4))
    with pytest.raises(ValueError):
        model.stiffness[0] = 0.0


def test_passive_torque_is_spring_plus_damper_away_from_rest(paper_beam: fc.Beam) -> None:
    """K q + D v with both q and v non-zero (k = EI/(L/N) for the Hencky layout, D per joint)."""
    d = np.array([0.3, 0.05, 0.01, 0.002, 0.0004])
    model = fc.build(fc.FlexibleLink(paper_beam, segments=5, joint_damping=tuple(d)))
    q, v = np.array([0.2, -0.1, 0.05, 0.3, -0.25]), np.array([1.0, -2.0, 0.5, 3.0, -1.5])
    k = paper_beam.EI / (0.5 / 5)
    np.testing.assert_allclose(model.passive_torque(q, v), k * q + d * v, rtol=1e-14)
    np.testing.assert_allclose(model.passive_torque(q), k * q, rtol=1e-14)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("which", [0, 1, 2])
def test_non_finite_dynamics_inputs_are_named(paper_beam: fc.Beam, bad: float, which: int) -> None:
    """A NaN or an infinity in q, v, a (inverse) or q, v, tau (forward) is refused by name/unit."""
    model = fc.build(fc.FlexibleLink(paper_beam, segments=4, joint_damping=0.01))
    args = [np.full(4, 0.1), np.full(4, 0.2), np.full(4, 0.3)]
    args[which][2] = bad
    inv = [("q", "rad"), ("v", "rad/s"), ("a", "rad/s²")][which]
    with pytest.raises(fc.errors.InputShapeError,
                       match=rf"^{inv[0]}\[2\] = .* is non-finite; expected finite values "
                             rf"\({inv[1]}\)$"):
        model.inverse_dynamics(*args)
    fwd = [("q", "rad"), ("v", "rad/s"), ("tau", "N·m")][which]
    with pytest.raises(fc.errors.InputShapeError,
                       match=rf"^{fwd[0]}\[2\] = .* is non-finite; expected finite values "
                             rf"\({fwd[1]}\)$"):
        model.forward_dynamics(*args)


# -- defaults, refusals and equations of motion of a hand-written URDF -------------------------


Q = np.array([0.4, -0.3, 0.25])                  # rad: a bent shape away from the references
V = np.array([0.8, -1.1, 0.5])                   # rad/s
FORCE = np.array([1.5, 0.0, -4.0])               # N (world)
MOMENT = np.array([0.0, 0.7, 0.0])               # N·m about +y
WRENCH = np.concatenate((FORCE, MOMENT))


@pytest.fixture(scope="module")
def model() -> fc.FlexModel:
    return fc.load(_hand_urdf())


def _static_ref(q: np.ndarray, gravity: bool = True, follower: bool = False) -> np.ndarray:
    """K (q − r) + ∂V_g/∂q − Jᵀ w of the planar reference: RNEA's torque at rest (N·m)."""
    return _hand_planar().residual(q, 3 * SEG, np.array([FORCE[0], -FORCE[2]]),
                                   float(MOMENT[1]), rp.GRAVITY if gravity else 0.0, follower)


# The tolerances: both sides are sums of a few products of O(1) numbers (N·m up to ~40), so
# they agree to rounding (measured ≤ 4e-15 N·m for the torques, 1e-12 rad/s² for the
# accelerations, whose inverse mass matrix has entries up to ~1e4); bounds 1e-12 and 1e-9.

def test_inverse_dynamics_at_rest_defaults_to_gravity_on_and_a_dead_load(model) -> None:
    zero = np.zeros(3)
    got = dynamics.inverse_dynamics(model, Q, zero, zero, WRENCH)
    np.testing.assert_allclose(got, _static_ref(Q, gravity=True, follower=False),
                               rtol=0, atol=1e-12)
    # the two options, given explicitly, against the same reference (they differ at this Q)
    got = dynamics.inverse_dynamics(model, Q, zero, zero, WRENCH, gravity=False, follower=True)
    np.testing.assert_allclose(got, _static_ref(Q, gravity=False, follower=True),
                               rtol=0, atol=1e-12)


def test_forward_dynamics_at_rest_defaults_to_gravity_on_and_a_dead_load(model) -> None:
    m = _hand_planar().mass_matrix(Q)
    for kw, gravity, follower in (({}, True, False),
                                  ({"gravity": False, "follower": True}, False, True)):
        got = dynamics.forward_dynamics(model, Q, np.zeros(3), None, WRENCH, **kw)
        want = np.linalg.solve(m, -_static_ref(Q, gravity, follower))
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)


def test_equations_of_motion_default_to_gravity_on(model) -> None:
    eom = dynamics.equations_of_motion(model, Q, V)
    # ∂V_g/∂q of the reference: its static residual with gravity minus the one without
    plane = _hand_planar()
    nothing = (3 * SEG, np.zeros(2), 0.0)
    want_g = plane.residual(Q, *nothing, rp.GRAVITY) - plane.residual(Q, *nothing, 0.0)
    np.testing.assert_allclose(eom.g, want_g, rtol=0, atol=1e-12)
    np.testing.assert_allclose(eom.M, plane.mass_matrix(Q), rtol=0, atol=1e-14)
    np.testing.assert_array_equal(np.diag(eom.D), D3)
    assert not dynamics.equations_of_motion(model, Q, V, gravity=False).g.any()


def test_residual_is_the_documented_sum() -> None:
    """M a + C v + g + K (q − q_ref) + D v − Sᵀ τ − Jᵀ w, on matrices written here (every term
    distinct, so a sign or a dropped term shows)."""
    rng = np.random.default_rng(3)
    n = 3
    mats = {k: rng.normal(size=(n, n)) for k in ("M", "C", "K", "D")}
    g, q_ref = rng.normal(size=n), rng.normal(size=n)
    s = np.array([[1.0, 0.0, 0.0]])                       # one actuated joint, the first
    jac = rng.normal(size=(6, n))
    eom = dynamics.EquationsOfMotion(M=mats["M"], C=mats["C"], g=g, K=mats["K"], D=mats["D"],
                                     q_ref=q_ref, S=s, J_tip=jac)
    q, v, a = rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)
    tau, w = np.array([2.5]), rng.normal(size=6)
    base = (mats["M"] @ a + mats["C"] @ v + g + mats["K"] @ (q - q_ref) + mats["D"] @ v)
    np.testing.assert_allclose(eom.residual(q, v, a), base, rtol=0, atol=1e-13)
    np.testing.assert_allclose(eom.residual(q, v, a, tau=tau), base - s.T @ tau,
                               rtol=0, atol=1e-13)
    np.testing.assert_allclose(eom.residual(q, v, a, w=w), base - jac.T @ w, rtol=0, atol=1e-13)
    np.testing.assert_allclose(eom.residual(q, v, a, tau, w), base - s.T @ tau - jac.T @ w,
                               rtol=0, atol=1e-13)


def test_coordinate_names_are_the_moving_joints_in_order(model) -> None:
    # the hand URDF: j1, j2, j3 revolute, end_fixed fixed (no coordinate)
    assert dynamics.coordinate_names(model.model) == ("j1", "j2", "j3")


@pytest.mark.parametrize("call,name,unit", [
    (lambda m, b: dynamics.forward_dynamics(m, b, np.zeros(3)), "q", "rad"),
    (lambda m, b: dynamics.forward_dynamics(m, np.zeros(3), b), "v", "rad/s"),
    (lambda m, b: dynamics.forward_dynamics(m, np.zeros(3), np.zeros(3), b), "tau", "N·m"),
    (lambda m, b: dynamics.inverse_dynamics(m, b, np.zeros(3), np.zeros(3)), "q", "rad"),
    (lambda m, b: dynamics.inverse_dynamics(m, np.zeros(3), b, np.zeros(3)), "v", "rad/s"),
    (lambda m, b: dynamics.inverse_dynamics(m, np.zeros(3), np.zeros(3), b), "a", "rad/s²"),
])
def test_inputs_of_the_wrong_shape_are_refused_naming_them(model, call, name, unit) -> None:
    with pytest.raises(fc.errors.InputShapeError) as info:
        call(model, np.zeros(2))
    assert str(info.value) == f"{name} has shape (2,), expected (3,) ({unit})"


def test_forward_dynamics_refuses_a_massless_coordinate_naming_it() -> None:
    """The gripper of ``test_singular_inertia.py`` with massless fingers, independent mimic:
    both finger coordinates move no mass (diagonal 0), ABA divides by zero, and the finite
    inputs lead to the inertia check, with and without applied torques."""
    from test_singular_inertia import _gripper, _load
    fm = _load(_gripper(0.0), "independent")
    q, v = fm.neutral(), np.zeros(fm.nv)
    for tau in (None, np.zeros(fm.nv)):
        with pytest.raises(fc.errors.SingularInertiaError) as info:
            dynamics.forward_dynamics(fm, q, v, tau)
        assert info.value.coordinates == ("f1", "f2")
        assert "no inertia on coordinate(s) 'f1', 'f2' (diagonal 0 kg·m² or kg" in str(info.value)
        assert str(info.value).endswith("(kinematics and statics work without; forward "
                                        "dynamics, simulation, free modes and linear models do "
                                        "not)")


def test_check_inertia_on_hand_matrices() -> None:
    names = ("a", "b")
    dynamics.check_inertia(np.zeros((0, 0)), ())                     # nothing to check
    dynamics.check_inertia(np.array([[2.0, 0.5], [0.5, 1.0]]), names)   # positive definite
    # a zero diagonal entry: named, with the hint
    with pytest.raises(fc.errors.SingularInertiaError) as info:
        dynamics.check_inertia(np.diag([0.0, 3.0]), names)
    assert info.value.coordinates == ("a",)
    assert str(info.value).startswith("the joint-space inertia is singular: no inertia on "
                                      "coordinate(s) 'a' (diagonal 0 kg·m² or kg: the links "
                                      "they move are massless); give those links an <inertial> "
                                      "with mass and inertia, or the motor a rotor inertia "
                                      "(kinematics")
    # positive diagonal, singular: m [[1, 1], [1, 1]] (eigenvalues 0 and 2 m), a third
    # coordinate off the null vector (0, 1, −1)/√2 is not named
    m3 = np.array([[5.0, 0.0, 0.0], [0.0, 1.0, 1.0], [0.0, 1.0, 1.0]])   # exact in binary
    with pytest.raises(fc.errors.SingularInertiaError) as info:
        dynamics.check_inertia(m3, ("c", "s1", "s2"))
    assert info.value.coordinates == ()
    text = str(info.value)
    assert ", largest 5 kg·m² or kg): coordinates 's1', 's2' move together with no inertia " \
        "(kinematics and statics" in text
    assert "(smallest eigenvalue " in text and abs(float(
        text.split("(smallest eigenvalue ")[1].split(",")[0])) < 1e-15


def test_singular_inertia_is_independent_of_the_scale() -> None:
    """The zero test is relative (1e-14 of the largest diagonal entry): a micro-scale model,
    diagonal 1e-9 and 1e-18 kg·m² (ratio 1e-9, not zero), is singular only at its null vector,
    exactly as the same matrix times 1e9."""
    m = np.array([[1.0, 0.0], [0.0, 1e-9]])
    for scale in (1.0, 1e-9):
        err = dynamics.singular_inertia(scale * m, ("a", "b"))
        assert err.coordinates == ()
        assert "coordinates 'b' move together" in str(err)


def test_a_non_finite_input_on_a_branched_tree_is_named() -> None:
    """The gripper is a tree (the fingers and the strip branch at the hand): no single probe
    entry, the whole result is tested (a·a, τ·τ); a NaN velocity is refused naming v."""
    from test_singular_inertia import _gripper, _load
    fm = _load(_gripper(0.03), "independent")
    q, v = fm.neutral(), np.zeros(fm.nv)
    v[5] = np.nan
    for call in (lambda: dynamics.forward_dynamics(fm, q, v),
                 lambda: dynamics.inverse_dynamics(fm, q, v, np.zeros(fm.nv))):
        with pytest.raises(fc.errors.InputShapeError,
                           match=r"^v\[5\] = nan is non-finite; expected finite values \(rad/s\)$"):
            call()
    assert np.isfinite(dynamics.inverse_dynamics(fm, q, np.zeros(fm.nv), np.zeros(fm.nv))).all()


def test_singular_inertia_names_every_coordinate_of_the_null_vector_above_a_tenth() -> None:
    """M = I − n nᵀ (n a unit vector: its null vector) with n ∝ (1, 1, 0.15): the components
    0.703, 0.703, 0.105 are all above a tenth of the largest (0.070), so all three are named;
    and a diagonal entry at rounding level (1e-16 of the largest) counts as zero."""
    n = np.array([1.0, 1.0, 0.15])
    n /= np.linalg.norm(n)
    err = dynamics.singular_inertia(np.eye(3) - np.outer(n, n), ("a", "b", "c"))
    assert "coordinates 'a', 'b', 'c' move together" in str(err)
    assert dynamics.singular_inertia(np.diag([3e-16, 3.0]), ("a", "b")).coordinates == ("a",)
