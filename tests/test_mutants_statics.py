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
