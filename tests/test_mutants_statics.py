"""The statics module's public residual, tangent and energy, and what mutation testing found open.

Reference: the hand-written three-joint URDF of ``test_off_defaults.py`` (its own stiffness,
spring reference and mass per joint) and the independent planar chain of
``tests/reference_planar.py`` (residual from the gradient of its potential, written from
scratch). Plane coordinates: along = x, across = −z; a moment about +y turns like a positive
joint angle.
"""

from __future__ import annotations

import numpy as np
import pytest

import flexchain as fc
import reference_planar as rp
from flexchain import statics
from test_off_defaults import SEG, _hand_planar, _hand_urdf

Q = np.array([0.4, -0.3, 0.25])                  # rad: a bent shape away from the references
FORCE = np.array([1.5, 0.0, -4.0])               # N (world)
MOMENT = np.array([0.0, 0.7, 0.0])               # N·m about +y


def _ref_residual(q: np.ndarray, force=(0.0, 0.0, 0.0), moment=(0.0, 0.0, 0.0),
                  gravity: bool = True, follower: bool = False) -> np.ndarray:
    f = np.asarray(force, dtype=float)
    return _hand_planar().residual(q, 3 * SEG, np.array([f[0], -f[2]]), float(moment[1]),
                                   rp.GRAVITY if gravity else 0.0, follower)


@pytest.fixture(scope="module")
def model() -> fc.FlexModel:
    return fc.load(_hand_urdf())


def test_residual_defaults_are_gravity_on_no_load(model) -> None:
    np.testing.assert_allclose(statics.residual(model, Q), _ref_residual(Q), rtol=0, atol=1e-12)


@pytest.mark.parametrize("gravity", [True, False])
@pytest.mark.parametrize("follower", [False, True])
def test_residual_with_loads_against_planar_reference(model, gravity, follower) -> None:
    got = statics.residual(model, Q, tip_force=FORCE, tip_moment=MOMENT, gravity=gravity,
                           follower=follower)
    want = _ref_residual(Q, FORCE, MOMENT, gravity, follower)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


@pytest.mark.parametrize("follower", [False, True])
def test_tangent_is_the_derivative_of_the_reference_residual(model, follower) -> None:
    # Central differences of the independent residual, step 1e-6 rad: truncation ~h²·r''' and
    # rounding ~1e-16·|r|/h; measured agreement 1.7e-9 (dead) and 2.7e-9 N·m/rad (follower)
    # on entries up to 41 N·m/rad; bound 1e-8.
    h = 1e-6
    fd = np.column_stack([
        (_ref_residual(Q + h * e, FORCE, MOMENT, True, follower)
         - _ref_residual(Q - h * e, FORCE, MOMENT, True, follower)) / (2 * h)
        for e in np.eye(3)])
    got = statics.tangent(model, Q, tip_force=FORCE, tip_moment=MOMENT, follower=follower)
    np.testing.assert_allclose(got, fd, rtol=0, atol=1e-8)
    # defaults: gravity on, no load
    fd0 = np.column_stack([(_ref_residual(Q + h * e) - _ref_residual(Q - h * e)) / (2 * h)
                           for e in np.eye(3)])
    np.testing.assert_allclose(statics.tangent(model, Q), fd0, rtol=0, atol=1e-8)


def test_potential_energy_by_hand(model) -> None:
    chain = _hand_planar()
    _, centres, _ = chain.points(Q)
    tip, _ = chain.tip(Q, 3 * SEG)
    springs = 0.5 * float(np.sum(chain.k * (Q - chain.r) ** 2))
    height = -centres[:, 1]                              # z = −across
    weight = rp.GRAVITY * float(np.sum(chain.masses * height))
    tip_world = np.array([tip[0], 0.0, -tip[1]])
    assert statics.potential_energy(model, Q) == pytest.approx(springs + weight, rel=1e-12)
    assert statics.potential_energy(model, Q, tip_force=FORCE, gravity=False) == pytest.approx(
        springs - float(FORCE @ tip_world), rel=1e-12)


def test_residual_and_tangent_default_to_a_dead_load(model) -> None:
    # follower=False by default: the world force stays put as the tip turns.
    dead = _ref_residual(Q, FORCE, MOMENT, True, False)
    np.testing.assert_allclose(statics.residual(model, Q, tip_force=FORCE, tip_moment=MOMENT),
                               dead, rtol=0, atol=1e-12)
    h = 1e-6
    fd = np.column_stack([(_ref_residual(Q + h * e, FORCE, MOMENT) - _ref_residual(Q - h * e, FORCE,
                                                                                 MOMENT)) / (2 * h)
                          for e in np.eye(3)])
    np.testing.assert_allclose(statics.tangent(model, Q, tip_force=FORCE, tip_moment=MOMENT), fd,
                               rtol=0, atol=1e-8)


@pytest.mark.parametrize("call", [statics.residual, statics.tangent])
def test_loads_of_the_wrong_shape_are_refused_naming_them(model, call) -> None:
    with pytest.raises(fc.InputShapeError, match=r"tip_force.*N"):
        call(model, Q, tip_force=(1.0, 2.0))
    with pytest.raises(fc.InputShapeError, match=r"tip_moment.*N·m"):
        call(model, Q, tip_moment=(1.0, 2.0))


# --- survivors of the 150-mutant sample of 2026-12-15 (branch mutdyn) -----------------------

_LIM = '<limit lower="-3.14" upper="3.14" effort="100" velocity="100"/>'
# one body of 1 kg, centre 0.5 m from its joint, Iyy 0.05 kg·m² about its centre: its inertia
# about the joint axis is m c² + Iyy = 0.3 kg·m² (parallel axes)
_BODY = ('<inertial><origin xyz="0.5 0 0"/><mass value="1"/><inertia ixx="0.01" iyy="0.05" '
         'izz="0.05" ixy="0" ixz="0" iyz="0"/></inertial>')
_I_JOINT = 1.0 * 0.5**2 + 0.05


def _pendulum(k: float, hub: bool = False) -> fc.FlexModel:
    """One spring joint j1 (k N·m/rad, about y) carrying _BODY; with ``hub``, behind an
    actuated joint ``hub`` (no spring) carrying another _BODY 1 m long. Written by hand."""
    s = '<robot name="soft"><link name="base"/>'
    parent = "base"
    if hub:
        s += (f'<joint name="hub" type="revolute"><parent link="base"/><child link="h"/>'
              f'<axis xyz="0 1 0"/>{_LIM}</joint><link name="h">{_BODY}</link>')
        parent = "h"
    s += (f'<joint name="j1" type="revolute"><parent link="{parent}"/><child link="p1"/>'
          f'<origin xyz="{1.0 if hub else 0.0} 0 0"/><axis xyz="0 1 0"/>{_LIM}</joint>'
          f'<link name="p1">{_BODY}</link><gazebo reference="j1"><springStiffness>{k}'
          '</springStiffness></gazebo></robot>')
    return fc.load(s)


@pytest.mark.parametrize("hub", [False, True])
def test_follower_stability_of_a_soft_pendulum_is_its_frequency(hub) -> None:
    """A follower force on one spring joint turns with its body: its torque does not depend on
    q, so the tangent is K and the dynamic check's ω² = K / I_joint (the hub, when there, held:
    only j1's row and column of M count). K = 0.1 N·m/rad: ω² = 1/3 s⁻², below 1 (a slow,
    soft link is still stable)."""
    fm = _pendulum(0.1, hub)
    r = statics.solve(fm, tip_force=(0.0, 0.0, -0.01), gravity=False, follower=True)
    assert r.follower is True
    assert r.stable
    assert r.stability_detail == f"smallest omega^2 = {0.1 / _I_JOINT:.4g} 1/s^2"
    r = statics.solve(fm, tip_force=(0.0, 0.0, -0.01), gravity=False)
    assert r.follower is False


def test_solve_defaults_to_gravity_on() -> None:
    """The pendulum under its own weight: K q = m g c cos q (gravity along −z, a positive angle
    turns the body downwards), solved here by bisection (scipy's brentq)."""
    from scipy.optimize import brentq
    k = 20.0
    fm = _pendulum(k)
    want = brentq(lambda q: k * q - 1.0 * rp.GRAVITY * 0.5 * np.cos(q), 0.0, 1.0, xtol=1e-15)
    r = statics.solve(fm)
    assert r.q[0] == pytest.approx(want, abs=1e-10)
    assert r.gravity is True
    assert statics.solve(fm, gravity=False).q[0] == 0.0


@pytest.mark.parametrize("kw,start", [
    ({"method": "x"}, "method"),
    ({"rtol": -1.0}, "rtol"),
    ({"energy_tol": 0.0}, "energy_tol"),
    ({"max_step_iterations": 0}, "max_step_iterations"),
])
def test_solver_options_out_of_range_are_refused_naming_them(model, kw, start) -> None:
    with pytest.raises(fc.SpecError) as info:
        statics.solve(model, **kw)
    assert str(info.value).startswith(start + " ")


def test_a_tip_moment_of_the_wrong_shape_is_refused_with_its_unit(model) -> None:
    with pytest.raises(fc.InputShapeError, match=r"tip_moment.*N·m"):
        statics.solve(model, tip_moment=(1.0, 2.0))


def test_counts_reported_by_the_solver() -> None:
    """Unloaded, the unloaded shape is already the equilibrium: no iteration is spent; the
    direct method is one Newton solve at the full load: one load step."""
    fm = _pendulum(20.0)
    r = statics.solve(fm, gravity=False)
    assert (r.iterations, r.load_steps) == (0, 1)
    r = statics.solve(fm, method="direct")
    assert r.load_steps == 1 and r.iterations >= 1


def test_one_free_joint_still_obeys_the_rotation_step() -> None:
    """A pure moment on the pendulum (gravity off): K q = M exactly, q = 3 rad. The predictor
    may turn a body by at most ``max_rotation_step`` = 0.5 rad an increment, so the solve takes
    at least 3 / 0.5 = 6 load steps, also with a single free joint."""
    fm = _pendulum(1.0)
    r = statics.solve(fm, tip_moment=(0.0, 3.0, 0.0), gravity=False)
    assert r.q[0] == pytest.approx(3.0, abs=1e-9)
    assert r.load_steps >= 6
