"""Static equilibrium against Euler-Bernoulli theory and the elastica (tolerances are ceilings)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import flexchain as fc
import reference_beam as rb
from flexchain import analytic
from flexchain.analysis import statics


def _tip_deflection(beam: fc.Beam, n: int, layout: str, force: float) -> float:
    model = fc.build(fc.FlexibleLink(beam, segments=n, layout=layout))
    eq = model.static_equilibrium(tip_force=(0.0, 0.0, -force), gravity=False)
    return -float(eq.tip_displacement[2])


def test_paper_arm_linear_reference(paper_beam: fc.Beam) -> None:
    # 2 N down at the tip of the 500 x 80 x 1 mm steel strip: PL³/3EI = 62.5 mm.
    assert analytic.tip_load_deflection(2.0, 0.5, paper_beam.EI) == pytest.approx(0.0625, rel=1e-12)


def test_small_load_hencky_and_uniform(paper_beam: fc.Beam) -> None:
    L, EI = paper_beam.length, paper_beam.EI
    P = 1e-3 * EI / L**2                                   # α = PL²/EI = 1e-3
    linear = analytic.tip_load_deflection(P, L, EI)
    hencky = _tip_deflection(paper_beam, 50, "hencky", P)
    assert abs(hencky / linear - 1) < 2e-4                # within 0.02 %
    uniform = _tip_deflection(paper_beam, 50, "uniform", P)
    closed = analytic.chain_tip_load_ratio(50, "uniform") * linear   # (N+1)(2N+1)/(2N²)
    assert abs(uniform / closed - 1) < 1e-3                # within 0.1 %
    assert uniform / linear == pytest.approx(1.0302, abs=1e-4)        # +3 % at N = 50


@pytest.mark.parametrize("n", [10, 25, 50])
def test_hencky_tip_load_converges_at_second_order(paper_beam: fc.Beam, n: int) -> None:
    L, EI = paper_beam.length, paper_beam.EI
    P = 1e-3 * EI / L**2
    linear = analytic.tip_load_deflection(P, L, EI)
    e1 = _tip_deflection(paper_beam, n, "hencky", P) / linear - 1
    e2 = _tip_deflection(paper_beam, 2 * n, "hencky", P) / linear - 1
    assert 3.5 <= e1 / e2 <= 4.5
    assert e1 == pytest.approx(-1 / (4 * n * n), rel=0.02)  # the closed form −1/(4N²)


def test_elastica_reference_values() -> None:
    # Bisshopp & Drucker (1945): α = 1 gives v/L = 0.3017, u/L = 0.05643.
    sol = analytic.elastica(1.0, 1.0, tip_force=(0.0, -1.0))
    assert f"{sol.vertical_deflection():.4f}" == "0.3017"
    assert f"{sol.horizontal_shortening(1.0):.4g}" == "0.05643"


def test_elastica_small_load_is_linear_theory() -> None:
    sol = analytic.elastica(0.7, 2.0, tip_force=(0.0, -1e-4))
    assert sol.vertical_deflection() == pytest.approx(
        analytic.tip_load_deflection(1e-4, 0.7, 2.0), rel=1e-6)
    np.testing.assert_allclose(-sol.z, analytic.tip_load_curve(sol.x, 1e-4, 0.7, 2.0),
                               rtol=1e-5, atol=1e-14)
    assert sol.tip_angle == pytest.approx(analytic.tip_load_slope(1e-4, 0.7, 2.0), rel=1e-6)


def test_elastica_tip_moment_is_an_arc() -> None:
    sol = analytic.elastica(1.0, 1.0, tip_moment=math.pi / 2)
    ax, tr = analytic.tip_moment_arc(math.pi / 2, 1.0, 1.0)
    np.testing.assert_allclose(sol.tip, [ax, 0.0, -tr], atol=1e-9)


@pytest.mark.parametrize("alpha", [1.0, 2.0, 5.0, 10.0])
def test_large_deflection_matches_elastica(paper_beam: fc.Beam, alpha: float) -> None:
    L, EI = paper_beam.length, paper_beam.EI
    P = alpha * EI / L**2
    model = fc.build(fc.FlexibleLink(paper_beam, segments=100))
    eq = model.static_equilibrium(tip_force=(0.0, 0.0, -P), gravity=False)
    x_tip, drop, _ = rb.elastica_tip(P, L, EI)        # shooting, independent of analytic.py
    u, v = -eq.tip_displacement[0] / L, -eq.tip_displacement[2] / L
    assert u == pytest.approx((L - x_tip) / L, rel=1e-3)
    assert v == pytest.approx(drop / L, rel=1e-3)
    assert eq.converged and eq.residual_norm < 1e-9


@pytest.mark.parametrize("layout", fc.LAYOUTS)
@pytest.mark.parametrize("n", [1, 2, 7, 40])
def test_tip_moment_rotation_is_exact(paper_beam: fc.Beam, layout: str, n: int) -> None:
    L, EI = paper_beam.length, paper_beam.EI
    M = 0.9 * EI / L                                        # ML/EI = 0.9 rad
    model = fc.build(fc.FlexibleLink(paper_beam, segments=n, layout=layout))
    eq = model.static_equilibrium(tip_moment=(0.0, M, 0.0), gravity=False)
    angle = pin.log3(eq.tip_rotation)
    np.testing.assert_allclose(angle, [0.0, analytic.tip_moment_rotation(M, L, EI), 0.0],
                               atol=1e-9)


def test_tip_moment_quarter_circle_converges(paper_beam: fc.Beam) -> None:
    L, EI = paper_beam.length, paper_beam.EI
    M = math.pi / 2 * EI / L
    ax, tr = analytic.tip_moment_arc(M, L, EI)
    exact = np.array([ax, 0.0, -tr])
    errors = []
    for n in (5, 10, 20, 40, 80):
        model = fc.build(fc.FlexibleLink(paper_beam, segments=n))
        eq = model.static_equilibrium(tip_moment=(0.0, M, 0.0), gravity=False)
        errors.append(float(np.linalg.norm(eq.tip_position - exact)))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all(ratios >= 3.5), (errors, ratios)


@pytest.mark.parametrize("follower", [False, True])
def test_statics_and_inverse_dynamics_agree(paper_beam: fc.Beam, follower: bool) -> None:
    link = fc.FlexibleLink(paper_beam, segments=30, tip_mass=0.2)
    model = fc.build(link)
    force, moment = np.array([0.4, 0.3, -2.5]), np.array([0.05, -0.1, 0.02])
    eq = model.static_equilibrium(tip_force=force, tip_moment=moment, follower=follower)
    tau = model.inverse_dynamics(eq.q, np.zeros(model.nv), np.zeros(model.nv),
                                 tip_wrench=np.concatenate((force, moment)), follower=follower)
    scale = np.abs(model.passive_torque(eq.q)).max()
    assert np.abs(tau[model.elastic]).max() < 1e-9 * scale


def test_follower_equilibrium_is_the_dead_one_for_the_turned_load(paper_beam: fc.Beam) -> None:
    # A follower force, seen in the world at the deformed tip, is a dead load with that value.
    model = fc.build(fc.FlexibleLink(paper_beam, segments=40))
    f_local = np.array([0.0, 0.0, -8.0])
    eq = model.static_equilibrium(tip_force=f_local, gravity=False, follower=True)
    f_world = eq.tip_rotation @ f_local
    dead = model.static_equilibrium(tip_force=f_world, gravity=False, q0=eq.q)
    np.testing.assert_allclose(dead.q, eq.q, atol=1e-9)
    # ... and the elastica under that dead force gives the same tip.
    ref = analytic.elastica(paper_beam.length, paper_beam.EI, tip_force=(f_world[0], f_world[2]))
    np.testing.assert_allclose(eq.tip_position, ref.tip, atol=2e-4 * paper_beam.length)


def test_self_weight_matches_uniform_load(paper_beam: fc.Beam) -> None:
    stiff = fc.Beam.rectangular(length=0.5, width=0.08, thickness=0.01, youngs_modulus=200e9,
                                density=7850.0)                  # q L³/EI ≈ 6e-5: linear
    model = fc.build(fc.FlexibleLink(stiff, segments=50))
    eq = model.static_equilibrium(gravity=True)
    q = stiff.mass_per_length * fc.STANDARD_GRAVITY
    expected = analytic.uniform_load_deflection(q, stiff.length, stiff.EI)
    assert -eq.tip_displacement[2] == pytest.approx(expected, rel=1e-3)


def test_paper_arm_with_gravity_and_payload_converges_quickly(paper_beam: fc.Beam) -> None:
    model = fc.build(fc.FlexibleLink(paper_beam, segments=50, tip_mass=0.2))
    eq = model.static_equilibrium(gravity=True)
    assert eq.iterations <= 30
    # Sanity against linear superposition (the load is moderate, α ≈ 0.37 + self-weight).
    EI, L = paper_beam.EI, paper_beam.length
    linear = (analytic.tip_load_deflection(0.2 * fc.STANDARD_GRAVITY, L, EI)
              + analytic.uniform_load_deflection(paper_beam.mass_per_length * fc.STANDARD_GRAVITY,
                                                 L, EI))
    assert 0.9 * linear < -eq.tip_displacement[2] < linear


@pytest.mark.parametrize("follower", [False, True])
@pytest.mark.parametrize("gravity", [False, True])
def test_tangent_matches_finite_differences(paper_beam: fc.Beam, follower: bool,
                                            gravity: bool) -> None:
    model = fc.build(fc.FlexibleLink(paper_beam, segments=8, tip_mass=0.3, layout="uniform"))
    q = np.random.default_rng(3).normal(scale=0.3, size=model.nq)
    load = dict(tip_force=(0.7, -0.4, -2.0), tip_moment=(0.1, 0.2, -0.05), gravity=gravity,
                follower=follower)
    t = statics.tangent(model, q, **load)
    h = 1e-6
    fd = np.empty_like(t)
    for k in range(model.nv):
        e = np.zeros(model.nv)
        e[k] = h
        fd[:, k] = (statics.residual(model, q + e, **load)
                    - statics.residual(model, q - e, **load)) / (2 * h)
    assert np.abs(t - fd).max() < 1e-7 * np.abs(t).max()


def test_dead_tangent_is_symmetric_for_a_conservative_load(paper_beam: fc.Beam) -> None:
    model = fc.build(fc.FlexibleLink(paper_beam, segments=6, tip_mass=0.3))
    q = np.random.default_rng(4).normal(scale=0.3, size=model.nq)
    t = statics.tangent(model, q, tip_force=(0.7, -0.4, -2.0))
    np.testing.assert_allclose(t, t.T, atol=1e-12 * np.abs(t).max())


def test_non_convergence_raises_with_last_iterate(paper_beam: fc.Beam) -> None:
    model = fc.build(fc.FlexibleLink(paper_beam, segments=20))
    P = 10 * paper_beam.EI / paper_beam.length**2
    with pytest.raises(fc.StaticSolveError) as info:
        model.static_equilibrium(tip_force=(0, 0, -P), gravity=False, max_iterations=2)
    err = info.value
    assert isinstance(err, RuntimeError)
    assert err.q.shape == (20,) and err.iterations <= 2 and err.residual_norm > 0
    assert "did not converge" in str(err)


def test_solver_leaves_gravity_as_it_was(paper_beam: fc.Beam) -> None:
    model = fc.build(fc.FlexibleLink(paper_beam, segments=5, tip_mass=0.1))
    model.static_equilibrium(tip_force=(0, 0, -1.0), gravity=False)
    q = np.full(5, 0.01)
    tau = model.inverse_dynamics(q, np.zeros(5), np.zeros(5))
    g = pin.computeGeneralizedGravity(model.model, model.model.createData(), q)
    np.testing.assert_allclose(tau, g + model.stiffness * q, atol=1e-12)
    assert np.allclose(model.model.gravity.linear, [0, 0, -fc.STANDARD_GRAVITY])


def test_bad_load_input(paper_beam: fc.Beam) -> None:
    model = fc.build(fc.FlexibleLink(paper_beam, segments=3))
    with pytest.raises(fc.InputShapeError, match="tip_force"):
        model.static_equilibrium(tip_force=(0, -1.0))
    with pytest.raises(fc.InputShapeError, match="non-finite"):
        model.static_equilibrium(tip_force=(0, 0, math.nan))
    with pytest.raises(fc.SpecError, match="max_iterations"):
        model.static_equilibrium(max_iterations=0)


def test_actuated_hub_is_held_at_q0_and_its_torque_reported(paper_beam: fc.Beam) -> None:
    # Continuation starts from the unloaded shape: q0 sets the actuated hub angle only (its
    # elastic entries are ignored); the hub torque is what inverse dynamics needs at rest.
    model = fc.build(fc.FlexibleLink(paper_beam, segments=10, tip_mass=0.2,
                                     hub=fc.Hub(inertia=0.01, axis="y")))
    q0 = np.zeros(model.nq)
    q0[0], q0[3] = 0.4, 0.7
    eq = model.static_equilibrium(q0=q0)
    assert eq.q[0] == 0.4 and eq.stable
    tau = model.inverse_dynamics(eq.q, np.zeros(model.nv), np.zeros(model.nv))
    assert abs(tau[0] - eq.actuator_torque[0]) < 1e-12 * abs(tau[0])
    assert np.abs(tau[1:]).max() < 1e-9 * abs(tau[0])
    direct = model.static_equilibrium(q0=q0, method="direct")   # Newton from q0 itself
    assert direct.method == "direct"
    np.testing.assert_allclose(direct.q, eq.q, atol=1e-9)


def test_result_says_how_it_was_obtained(paper_beam: fc.Beam) -> None:
    model = fc.build(fc.FlexibleLink(paper_beam, segments=20, tip_mass=0.2))
    eq = model.static_equilibrium(tip_force=(0.0, 0.0, -2.0))
    assert eq.method == "continuation" and eq.fallbacks == () and eq.rejected_steps == 0
    assert eq.load_steps == 1                                  # a moderate load: one increment
    assert eq.stable and eq.stability_check == statics.CONSERVATIVE_CHECK
    assert eq.residual_norm <= eq.tolerance
    assert eq.energy == pytest.approx(
        statics.potential_energy(model, eq.q, tip_force=(0.0, 0.0, -2.0)), rel=1e-12)
    # The tolerance is relative to the load: 1e-10 of (|f| + weight)·L at the defaults.
    scale = (2.0 + model.total_mass * fc.STANDARD_GRAVITY) * paper_beam.length
    assert eq.tolerance == pytest.approx(1e-10 * scale, rel=1e-12)
    moment = model.static_equilibrium(tip_moment=(0.0, 0.5, 0.0), gravity=False)
    assert moment.energy is None and moment.stability_check == statics.NONCONSERVATIVE_CHECK


def test_failed_solve_leaves_gravity_as_it_was(paper_beam: fc.Beam) -> None:
    model = fc.build(fc.FlexibleLink(paper_beam, segments=20))
    before = model.model.gravity.linear.copy()
    with pytest.raises(fc.StaticSolveError):
        model.static_equilibrium(tip_force=(0, 0, -1e4), gravity=False, max_iterations=3)
    np.testing.assert_array_equal(model.model.gravity.linear, before)
    statics.residual(model, model.neutral(), gravity=False)
    np.testing.assert_array_equal(model.model.gravity.linear, before)
