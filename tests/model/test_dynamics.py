"""Dynamics with springs and dampers: invariants (hypothesis) and independent references."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

import flexchain as fc
import reference_beam as rb
import reference_planar as rp
from strategies import links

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
    kw = dict(tip_wrench=wrench, gravity=gravity, follower=follower)
    tau = model.inverse_dynamics(q, v, a, **kw)
    back = model.forward_dynamics(q, v, tau, **kw)
    scale = 1.0 + np.abs(a).max() + np.abs(model.forward_dynamics(q, v, **kw)).max()
    np.testing.assert_allclose(back, a, rtol=0, atol=1e-9 * scale)


@settings(max_examples=80, deadline=None)
@given(s=states())
def test_rnea_inverts_aba(s) -> None:
    """RNEA(ABA(τ)) = τ to 1e-9 of the torques in play (τ and those of springs, gravity, load)."""
    model, q, v, x, wrench, follower, gravity = s
    kw = dict(tip_wrench=wrench, gravity=gravity, follower=follower)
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


def test_tip_wrench_maps_through_the_frame_jacobian(paper_beam: fc.Beam) -> None:
    model = fc.build(fc.FlexibleLink(paper_beam, segments=7, tip_mass=0.1))
    q = np.random.default_rng(1).normal(scale=0.3, size=7)
    w = np.array([0.3, -0.2, -1.5, 0.05, 0.1, -0.02])
    zero = np.zeros(7)
    tau = model.inverse_dynamics(q, zero, zero, tip_wrench=w, gravity=False)
    data = model.model.createData()
    jac = pin.computeFrameJacobian(model.model, data, q, model.tip_frame_id,
                                   pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    np.testing.assert_allclose(tau - model.stiffness * q, -jac.T @ w, atol=1e-12)
    # A follower wrench is given in tip axes: the same as the dead one rotated into the world.
    rot = model.tip_pose(q).rotation
    tau_f = model.inverse_dynamics(q, zero, zero, tip_wrench=np.concatenate(
        (rot.T @ w[:3], rot.T @ w[3:])), gravity=False, follower=True)
    np.testing.assert_allclose(tau_f, tau, atol=1e-12)


@pytest.mark.parametrize("layout", fc.LAYOUTS)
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
    np.testing.assert_allclose(fc.planar_matrices(link)[0], m_pin, rtol=1e-12, atol=1e-15)


def test_damping_ratio_gives_stiffness_proportional_damping(paper_beam: fc.Beam) -> None:
    link = fc.FlexibleLink(paper_beam, segments=20, tip_mass=0.2, damping_ratio=0.02)
    model = fc.build(link)
    ref = rp.straight_chain(0.5, paper_beam.EI, paper_beam.mass_per_length, 20, "hencky",
                            lambda m, l: rb.box_inertia(m, l, 0.08, 0.001)[1], 0.2)
    w2 = scipy.linalg.eigh(np.diag(ref.k), ref.mass_matrix(np.zeros(20)), eigvals_only=True)
    omega1 = float(np.sqrt(w2[0]))
    k = paper_beam.EI / (0.5 / 20)
    np.testing.assert_allclose(model.damping, 2 * 0.02 / omega1 * k, rtol=1e-10)
    assert fc.first_bending_frequency(link) == pytest.approx(omega1, rel=1e-10)


def test_gravity_switch(paper_beam: fc.Beam) -> None:
    model = fc.build(fc.FlexibleLink(paper_beam, segments=4, tip_mass=0.2))
    q = np.zeros(4)
    a_g = model.forward_dynamics(q, q)
    a_0 = model.forward_dynamics(q, q, gravity=False)
    assert np.all(a_0 == 0) and a_g[0] > 0          # gravity bends the strip down (+q about y)
    np.testing.assert_array_equal(model.forward_dynamics(q, q), a_g)


def test_bad_shapes_are_named(paper_beam: fc.Beam) -> None:
    model = fc.build(fc.FlexibleLink(paper_beam, segments=4))
    with pytest.raises(fc.InputShapeError, match=r"q has shape \(3,\), expected \(4,\)"):
        model.forward_dynamics(np.zeros(3), np.zeros(4))
    with pytest.raises(fc.InputShapeError, match="tau"):
        model.forward_dynamics(np.zeros(4), np.zeros(4), np.zeros(5))
    with pytest.raises(fc.InputShapeError, match="tip_wrench"):
        model.inverse_dynamics(np.zeros(4), np.zeros(4), np.zeros(4), tip_wrench=(0, 0, 1))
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
    with pytest.raises(fc.InputShapeError,
                       match=rf"^{inv[0]}\[2\] = .* is non-finite; expected finite values "
                             rf"\({inv[1]}\)$"):
        model.inverse_dynamics(*args)
    fwd = [("q", "rad"), ("v", "rad/s"), ("tau", "N·m")][which]
    with pytest.raises(fc.InputShapeError,
                       match=rf"^{fwd[0]}\[2\] = .* is non-finite; expected finite values "
                             rf"\({fwd[1]}\)$"):
        model.forward_dynamics(*args)
