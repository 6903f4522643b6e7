"""Equations of motion and linear models, against the nonlinear model they come from."""

from __future__ import annotations

import math

import numpy as np
import pytest

import flexchain as fc
import reference_beam as rb
from conftest import require_module


def _slewing(n: int = 20, damping_ratio: float | None = None) -> fc.FlexModel:
    beam = fc.Beam.rectangular(0.5, 0.001, 0.08, 200e9, 7850.0)
    return fc.build(fc.FlexibleLink(beam, segments=n, plane="lateral", tip_mass=0.1,
                                    damping_ratio=damping_ratio,
                                    hub=fc.Hub(inertia=5e-3, axis="z")))


def test_equations_of_motion_reproduce_aba(paper_beam: fc.Beam) -> None:
    model = fc.build(fc.FlexibleLink(paper_beam, segments=8, tip_mass=0.2, damping_ratio=0.03))
    rng = np.random.default_rng(5)
    q, v = rng.normal(scale=0.3, size=8), rng.normal(size=8)
    w = np.array([0.1, -0.2, -1.0, 0.01, 0.02, 0.0])
    eom = model.equations_of_motion(q, v)
    a = model.forward_dynamics(q, v, tip_force=w[:3], tip_moment=w[3:])
    scale = np.abs(eom.M @ a).max() + np.abs(eom.K @ q).max()
    assert np.abs(eom.residual(q, v, a, w=w)).max() < 1e-10 * scale
    np.testing.assert_allclose(eom.M, eom.M.T, atol=1e-15)


def test_coriolis_matrix_is_the_christoffel_one(paper_beam: fc.Beam) -> None:
    # Ṁ − 2C is skew-symmetric: checked with Ṁ from finite differences along v.
    model = fc.build(fc.FlexibleLink(paper_beam, segments=6, tip_mass=0.2))
    rng = np.random.default_rng(6)
    q, v = rng.normal(scale=0.3, size=6), rng.normal(size=6)
    h = 1e-6
    m_dot = (model.equations_of_motion(q + h * v, v).M
             - model.equations_of_motion(q - h * v, v).M) / (2 * h)
    n = m_dot - 2 * model.equations_of_motion(q, v).C
    np.testing.assert_allclose(n, -n.T, atol=1e-8 * np.abs(m_dot).max())


def test_poles_are_the_natural_frequencies(paper_beam: fc.Beam) -> None:
    model = fc.build(fc.FlexibleLink(paper_beam, segments=30, tip_mass=0.2))
    eq = model.static_equilibrium()
    lin = model.linearize(about=eq)
    omegas = 2 * math.pi * model.natural_frequencies(about=eq)
    poles = lin.poles()
    assert np.abs(poles.real).max() < 1e-8 * omegas.max()
    np.testing.assert_allclose(np.sort(poles.imag[poles.imag > 0]), omegas, rtol=1e-9)
    assert lin.inputs == ("tip_force_z",) and lin.outputs == ("tip_z",)


def test_reduced_model_keeps_the_first_modes(paper_beam: fc.Beam) -> None:
    model = fc.build(fc.FlexibleLink(paper_beam, segments=30, tip_mass=0.2, damping_ratio=0.02))
    lin = model.linearize()
    red = lin.reduce(modes=3)
    assert red.A.shape == (6, 6) and red.B.shape == (6, 1) and red.C.shape == (1, 6)
    # Both pole sets come from eigensolvers with a backward error ~ eps·||A||: a simple pole λ
    # moves by at most its condition number s = ||y||·||x||/|yᴴx| times that (first order).
    poles, vectors = np.linalg.eig(lin.A)
    left = np.linalg.inv(vectors)
    eps = np.finfo(float).eps
    for p in red.poles():
        i = int(np.argmin(np.abs(poles - p)))
        s = np.linalg.norm(left[i]) * np.linalg.norm(vectors[:, i]) / abs(left[i] @ vectors[:, i])
        assert abs(poles[i] - p) < 2 * eps * np.linalg.norm(lin.A, 2) * s
    # The static gain of the first modes is most of the tip compliance (3EI/L³)⁻¹ ≈ 1/32 m/N.
    dc_full = -(lin.C @ np.linalg.solve(lin.A, lin.B))[0, 0]
    dc_red = -(red.C @ np.linalg.solve(red.A, red.B))[0, 0]
    assert dc_red == pytest.approx(dc_full, rel=2e-3)
    assert dc_full == pytest.approx(
        rb.chain_tip_load_deflection(1.0, 0.5, paper_beam.EI, 30, "hencky"), rel=1e-9)


def test_step_response_matches_the_nonlinear_simulation(paper_beam: fc.Beam) -> None:
    model = fc.build(fc.FlexibleLink(paper_beam, segments=20, tip_mass=0.2, damping_ratio=0.02))
    lin = model.linearize(inputs=["tip_force_z"], outputs=["tip_z"], gravity=False)
    force = -0.02                                                  # N: 0.6 mm, linear regime
    period = 1 / model.natural_frequencies(1)[0]
    traj = model.simulate(3 * period, dt=period / 400, gravity=False, progress=False,
                          tip_force=(0, 0, force))
    y_lin = lin.step_response(traj.times, force)[:, 0]
    y_nl = traj.tip_positions[:, 2] - traj.tip_positions[0, 2]
    assert np.abs(y_nl - y_lin).max() < 0.01 * np.abs(y_lin).max()


def test_hub_torque_model_against_simulation() -> None:
    model = _slewing(damping_ratio=0.02)
    lin = model.linearize(inputs=["hub_torque"], outputs=["tip_y", "hub_angle"], gravity=False)
    assert lin.inputs == ("hub_torque",) and lin.outputs == ("tip_y", "hub_angle")
    # One rigid-body pole pair at 0 (the free hub), the rest ±iω of the free-hub modes.
    poles = lin.poles()
    assert np.sum(np.abs(poles) < 1e-6) == 2
    torque = 1e-3
    traj = model.simulate(0.4, dt=2e-4, torque=torque, gravity=False, progress=False)
    y_lin = lin.step_response(traj.times, torque)
    np.testing.assert_allclose(traj.q[:, 0], y_lin[:, 1], atol=0.01 * np.abs(y_lin[:, 1]).max())
    y_nl = traj.tip_positions[:, 1]
    assert np.abs(y_nl - y_lin[:, 0]).max() < 0.01 * np.abs(y_lin[:, 0]).max()


def test_bad_linearize_arguments(paper_beam: fc.Beam) -> None:
    model = fc.build(fc.FlexibleLink(paper_beam, segments=4))
    with pytest.raises(fc.errors.SpecError, match="inputs"):
        model.linearize(inputs=["hub_torque"])
    with pytest.raises(fc.errors.SpecError, match="outputs"):
        model.linearize(outputs=["elbow"])
    with pytest.raises(fc.errors.SpecError, match="modes"):
        model.linearize().reduce(modes=0)


def test_control_package_conversion(paper_beam: fc.Beam) -> None:
    control = require_module("control", "control")
    lin = fc.build(fc.FlexibleLink(paper_beam, segments=5)).linearize()
    sys = lin.to_control()
    assert isinstance(sys, control.StateSpace) and sys.nstates == 10
