"""simulate.py's drivers against closed-form physics: tests written from mutmut's survivors.

Each test holds a run to numbers computed here by hand (or by ``tests/reference_planar.py``,
``tests/reference_beam.py``), never by flexchain. The models are the smallest that carry the
physics, so that every test takes a fraction of a second:

- a one-joint chain (Hencky layout, N = 1): the joint at L/2, one moving piece of length
  l = L/2 and mass m_p = ρA·L/2 on a spring k = EI/L. Its inertia about the joint is
  J_e = m_p (l²/3 + c²/12) + m_t l² (a box piece of side c across the bending plane, and the
  payload m_t at the tip), so without gravity J_e q̈ + k q = 0 exactly (the piece turns about a
  fixed axis: M is constant, no Coriolis term), ω² = k/J_e, and with gravity
  J_e q̈ + k q = M_g cos q, M_g = g (m_p l/2 + m_t l);
- the same beam on a hub about z (lateral plane): rigid inertia about the hub axis
  J = J_hub + ρA L³/3 + ρA L c²/12, and the angular momentum about the hub axis,
  h = M(q)[0]·v (M from the independent planar chain), grows by exactly the applied torque
  plus the tip moment about z: ḣ = τ + m_z, whatever the beam's flexibility.

References for the scipy integrators (``"radau"``, ``"bdf"``) use solve_ivp's error control
only through ``rtol``/``atol``: bounds are stated against the measured error.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

import flexchain as fc
import reference_beam as rb
import reference_planar as rp
from flexchain.simulate import STEPS_PER_PERIOD, _Implicit

G = rp.GRAVITY
SCIPY = ("radau", "bdf")
METHOD = {"radau": "Radau", "bdf": "BDF"}

# -- the stiff steel arm on a hub about z (lateral plane), 10 mm square, 0.3 m -------------------
L, C, E_ST, RHO_ST, J_HUB = 0.3, 0.01, 200e9, 7850.0, 5e-3
EI_ARM = E_ST * C**4 / 12.0
RHO_A = RHO_ST * C * C
J_RIGID = J_HUB + RHO_A * L**3 / 3.0 + RHO_A * L * C**2 / 12.0      # kg·m² about the hub axis


def _hub_arm(n: int = 1) -> fc.FlexModel:
    return fc.build(fc.FlexibleLink(fc.Beam.rectangular(L, C, C, E_ST, RHO_ST), segments=n,
                                    plane="lateral", hub=fc.Hub(inertia=J_HUB, axis="z")))


def _hub_chain(n: int = 1) -> rp.PlanarChain:
    return rp.straight_chain(L, EI_ARM, RHO_A, n, "hencky",
                             lambda m, l: rb.box_inertia(m, l, C, C)[2], hub_inertia=J_HUB)


def _momentum(chain: rp.PlanarChain, traj: fc.Trajectory) -> np.ndarray:
    """Angular momentum about the hub axis at each sample, M(q)[0]·v, kg·m²/s."""
    return np.array([chain.mass_matrix(q)[0] @ v for q, v in zip(traj.q, traj.v)])


def _one_joint(length: float, c: float, ei: float, rho_a: float, tip_mass: float):
    """k (N·m/rad), J_e (kg·m²) and M_g (N·m) of the one-joint Hencky chain (module docstring)."""
    l, m_p = length / 2.0, rho_a * length / 2.0
    k = ei / length
    j_e = m_p * (l**2 / 3.0 + c**2 / 12.0) + tip_mass * l**2
    m_g = G * (m_p * l / 2.0 + tip_mass * l)
    return k, j_e, m_g


# -- a constant hub torque: the rigid-body motion and the exact angular momentum ------------------
@pytest.mark.parametrize("integrator", SCIPY)
def test_constant_hub_torque_turns_the_arm_as_theory_says(integrator: str) -> None:
    # τ = 0.02 N·m on the one-joint arm from rest, no gravity, 45 ms with 10 ms output (the
    # last interval is a short one: the grid must end on the duration).
    model, chain, tau = _hub_arm(), _hub_chain(), 0.02
    traj = model.simulate(0.045, dt=0.01, torque=tau, integrator=integrator, rtol=1e-6,
                          gravity=False, progress=False)
    np.testing.assert_allclose(traj.times, [0.0, 0.01, 0.02, 0.03, 0.04, 0.045], rtol=0,
                               atol=1e-15)
    t = traj.times
    # Angular momentum: exactly τ·t (measured within 3.4e-15 relative; bound 1e-12).
    np.testing.assert_allclose(_momentum(chain, traj), tau * t, rtol=1e-12, atol=1e-15)
    # Linear modal solution of M₀ q̈ + K q = τ e₀ from rest (M₀: the planar chain's straight
    # mass matrix): the rigid mode t²/2, each elastic mode (1 − cos ωt)/ω². The nonlinear terms
    # (centrifugal, M(q)) are O(θ̇²/ω²) ≈ 1e-9 here; measured error 8.1e-10 (radau, fifth
    # order) and 9.3e-7 (bdf) of the largest angle at rtol 1e-6; bounds 5e-9 and 5e-6.
    m0, k = chain.mass_matrix(np.zeros(2)), np.diag(chain.stiffness_vector())
    w2, phi = scipy.linalg.eigh(k, m0)
    assert abs(w2[0]) < 1e-9 * w2[1]
    force = np.array([tau, 0.0])
    linear = np.zeros_like(traj.q)
    for i in range(2):
        g = phi[:, i] @ force
        shape = t**2 / 2.0 if i == 0 else (1.0 - np.cos(math.sqrt(w2[i]) * t)) / w2[i]
        linear += np.outer(g * shape, phi[:, i])
    bound = {"radau": 5e-9, "bdf": 5e-6}[integrator]
    assert np.abs(traj.q - linear).max() <= bound * np.abs(linear).max()
    # Rigid body: θ = τt²/(2J), J by hand. The beam's share is the elastic modes' term above,
    # τ Σ φ_i[0]² (1 − cos ω_i t)/ω_i² ∈ [0, 2τ cᵀK⁻¹c/J²] (c: the hub's coupling row of M₀,
    # the static share doubled by the step response: 0.14 % of the angle at 45 ms); measured
    # 0.946 of that bound (allowed: 1.02, for the solver's and the nonlinear terms' share).
    assert chain.mass_matrix(np.zeros(2))[0, 0] == pytest.approx(J_RIGID, rel=1e-12)
    c = m0[0, 1:]
    flex = 2.0 * tau * float(c @ np.linalg.solve(k[1:, 1:], c)) / J_RIGID**2
    rigid = tau * t**2 / (2.0 * J_RIGID)
    assert np.all(np.abs(traj.q[:, 0] - rigid) <= 1.02 * flex)
    assert flex < 0.01 * rigid[-1]                                     # the arm is stiff
    for key in ("nfev", "njev", "nlu"):
        assert isinstance(traj.info[key], (int, np.integer)) and traj.info[key] >= 1


def test_hub_torque_and_tip_moment_as_functions_of_t_q_v() -> None:
    # τ(t, q, v) = a + b t − c θ̇ − κ θ on the hub and a tip moment m_z(t, q, v) = d t − e θ̇ − μ θ
    # about z (world axes): ḣ = τ + m_z, so h(t) = a t + (b + d) t²/2 − (c + e)(θ(t) − θ(0))
    # − (κ + μ) ∫θ dt, the integral by Simpson's rule on the 2 ms output grid (its error,
    # T h⁴ max|θ''''|/180, is below 1e-12 of h here).
    model, chain = _hub_arm(), _hub_chain()
    a, b, c, kappa, d, e, mu = 0.02, 0.5, 1e-3, 0.05, 0.3, 2e-3, 0.02

    def torque(t, q, v):
        return a + b * t - c * v[0] - kappa * q[0]

    def wrench(t, q, v):
        return (0.0, 0.0, 0.0, 0.0, 0.0, d * t - e * v[0] - mu * q[0])

    traj = model.simulate(0.04, dt=0.002, torque=torque, tip_wrench=wrench, integrator="bdf",
                          rtol=1e-6, gravity=False, progress=False)
    t, theta = traj.times, traj.q[:, 0]
    assert t.size == 21
    integral = np.array([0.0] + [scipy.integrate.simpson(theta[:i + 1], x=t[:i + 1])
                                 for i in range(1, t.size)])
    expected = (a * t + (b + d) * t**2 / 2.0 - (c + e) * (theta - theta[0])
                - (kappa + mu) * integral)
    # measured within 7.8e-8 of the largest h (bdf at rtol 1e-6); bound 1e-6
    h = _momentum(chain, traj)
    assert np.abs(h - expected).max() <= 1e-6 * np.abs(expected).max()
    # the inputs' state terms weigh 0.5 % of h: far more than that bound
    assert np.abs((a * t + (b + d) * t**2 / 2.0) - expected).max() > 1e-3 * np.abs(expected).max()


# -- gravity, from rest: the step response about the static sag -----------------------------------
@pytest.mark.parametrize("integrator", SCIPY)
def test_gravity_step_response_about_the_static_sag(integrator: str) -> None:
    # A 0.1 m steel square with a 10 g payload, one joint, released straight: J_e q̈ + k q =
    # M_g cos q, i.e. q = q_s (1 − cos ωt) with q_s = M_g/k (the cos q correction is q_s²/2
    # ≈ 1e-11 relative). Output every 0.25 ms over 2.6 ms (a short last interval).
    length, tip = 0.1, 0.01
    model = fc.build(fc.FlexibleLink(fc.Beam.rectangular(length, C, C, E_ST, RHO_ST),
                                     segments=1, tip_mass=tip))
    k, j_e, m_g = _one_joint(length, C, EI_ARM, RHO_A, tip)
    q_s, w = m_g / k, math.sqrt(k / j_e)
    # the payload's share of the sag is the chain's tip-load deflection (reference_beam)
    assert tip * G * (length / 2.0) / k * (length / 2.0) == pytest.approx(
        rb.chain_tip_load_deflection(tip * G, length, EI_ARM, 1, "hencky"), rel=1e-12)
    traj = model.simulate(2.6e-3, dt=2.5e-4, integrator=integrator, rtol=1e-6, progress=False)
    assert traj.times.size == 12 and traj.times[-1] == 2.6e-3
    np.testing.assert_allclose(np.diff(traj.times[:-1]), 2.5e-4, rtol=1e-9)
    t = traj.times
    # measured: 1.6e-7 and 1.3e-7 (radau), 6.6e-5 and 5.4e-5 (bdf) of q_s and q_s·ω at rtol
    # 1e-6; bounds 1e-6 and 2e-4
    bound = {"radau": 1e-6, "bdf": 2e-4}[integrator]
    assert np.abs(traj.q[:, 0] - q_s * (1.0 - np.cos(w * t))).max() <= bound * q_s
    assert np.abs(traj.v[:, 0] - q_s * w * np.sin(w * t)).max() <= bound * q_s * w


# -- the absolute tolerance of the scipy solvers --------------------------------------------------
def _strip() -> tuple[fc.FlexModel, float]:
    """An aluminium strip (0.5 m × 30 mm × 1 mm, 50 g payload) on one joint, and its ω (rad/s)."""
    b, t, e, rho, tip = 0.03, 0.001, 70e9, 2700.0, 0.05
    model = fc.build(fc.FlexibleLink(fc.Beam.rectangular(0.5, b, t, e, rho), segments=1,
                                     tip_mass=tip))
    k, j_e, _ = _one_joint(0.5, t, e * b * t**3 / 12.0, rho * b * t, tip)
    return model, math.sqrt(k / j_e)


@pytest.mark.parametrize("rtol, atol", [(1e-6, None), (1e-3, 1e-12)])
def test_bdf_absolute_tolerance_on_a_micro_radian_vibration(rtol: float,
                                                            atol: float | None) -> None:
    # q = A cos ωt exactly (no gravity: the equation is linear). A = 1e-6 rad and ω ≈ 10 rad/s
    # put both q and v near 1e-6, where the absolute tolerance decides the accuracy: the
    # default atol (rtol × 1e-3) and an explicit atol must be used (measured errors 1.3e-3 and
    # 2.0e-3 of A; with atol = 1e-6 instead, 0.23 and 0.24). Bound 1e-2 of A.
    model, w = _strip()
    amplitude = 1e-6
    traj = model.simulate(0.2, dt=0.02, q0=[amplitude], integrator="bdf", rtol=rtol, atol=atol,
                          gravity=False, progress=False)
    exact = amplitude * np.cos(w * traj.times)
    assert np.abs(traj.q[:, 0] - exact).max() <= 1e-2 * amplitude


# -- what solve_ivp is given: the method, the Jacobian, the output grid ---------------------------
@pytest.mark.parametrize("integrator", SCIPY)
def test_solve_ivp_gets_the_method_and_the_jacobian_of_its_right_hand_side(
        integrator: str, monkeypatch: pytest.MonkeyPatch) -> None:
    # The module docstring's claim: Radau or BDF with the analytic Jacobian. The Jacobian must be
    # the derivative of the right-hand side it is given, hub torque and tip wrench included
    # (∂(M⁻¹τ)/∂q and ∂(M⁻¹Jᵀw)/∂q are what a bent soft strip makes visible), by central
    # differences (measured 1.0e-10 of the largest entry, their rounding; bound 1e-9; without the
    # torque or the wrench the Jacobian is off by 1e-2 and 6e-3 of it). A follower wrench: for a dead
    # (world-axes) wrench the analytic Jacobian leaves out the turning of the load relative to
    # the joints (1.3 % of the largest entry here; ``derivatives`` holds w fixed in the tip).
    seen: dict = {}
    real = scipy.integrate.solve_ivp

    def spy(fun, t_span, y0, **kw):
        seen.update(fun=fun, **kw)
        return real(fun, t_span, y0, **kw)

    monkeypatch.setattr(scipy.integrate, "solve_ivp", spy)
    model = fc.build(fc.FlexibleLink(fc.Beam.rectangular(0.5, 0.001, 0.08, E_ST, RHO_ST),
                                     segments=2, plane="lateral",
                                     hub=fc.Hub(inertia=J_HUB, axis="z")))
    wrench = (0.5, 1.0, 0.0, 0.0, 0.0, 0.05)
    model.simulate(0.002, dt=0.001, torque=1.0, tip_wrench=wrench, follower=True,
                   integrator=integrator, rtol=1e-4, gravity=False, progress=False)
    assert seen["method"] == METHOD[integrator]
    assert callable(seen["jac"])
    np.testing.assert_array_equal(seen["t_eval"], [0.0, 0.001, 0.002])
    fun, jac = seen["fun"], seen["jac"]
    y = np.array([0.3, 0.4, -0.3, 1.0, -2.0, 3.0])
    analytic = jac(0.0, y)
    eps = 1e-6
    numeric = np.column_stack([(fun(0.0, y + eps * e) - fun(0.0, y - eps * e)) / (2 * eps)
                               for e in np.eye(6)])
    assert np.abs(analytic - numeric).max() <= 1e-9 * np.abs(numeric).max()


@pytest.mark.parametrize("integrator", SCIPY)
def test_record_every_keeps_every_kth_output_sample(integrator: str) -> None:
    # 40 ms at 10 ms, every 2nd sample kept: 0, 20, 40 ms, each the state at its own time
    # (angular momentum τ·t, as above).
    model, chain, tau = _hub_arm(), _hub_chain(), 0.02
    traj = model.simulate(0.04, dt=0.01, torque=tau, integrator=integrator, rtol=1e-6,
                          gravity=False, record_every=2, progress=False)
    np.testing.assert_allclose(traj.times, [0.0, 0.02, 0.04], rtol=0, atol=1e-15)
    np.testing.assert_allclose(_momentum(chain, traj), tau * traj.times, rtol=1e-12, atol=1e-15)


# 3 × 0.1 = 0.30000000000000004 > 0.3: the last output time must still be the duration (solve_ivp
# refuses a t_eval past its span), and each sample is the state at its own time (momentum τ·t).
@pytest.mark.parametrize("integrator", SCIPY)
def test_output_grid_whose_last_product_rounds_past_the_duration(integrator: str) -> None:
    model, chain, tau = _hub_arm(), _hub_chain(), 0.02
    traj = model.simulate(0.3, dt=0.1, torque=tau, integrator=integrator, rtol=1e-6,
                          gravity=False, progress=False)
    np.testing.assert_allclose(traj.times, [0.0, 0.1, 0.2, 0.3], rtol=0, atol=1e-15)
    assert traj.times[-1] == 0.3
    np.testing.assert_allclose(_momentum(chain, traj), tau * traj.times, rtol=1e-12, atol=1e-15)


# record_every = 2 on the 6 samples 0..50 ms: 0, 20, 40 ms and the run's end, 50 ms, as the
# implicit drivers keep it; the same check of the states as above.
@pytest.mark.parametrize("integrator", SCIPY + ("implicit",))
def test_record_every_keeps_the_end_of_the_run(integrator: str) -> None:
    model, chain, tau = _hub_arm(), _hub_chain(), 0.02
    traj = model.simulate(0.05, dt=0.01, torque=tau, integrator=integrator,
                          rtol=1e-6 if integrator in SCIPY else None,
                          gravity=False, record_every=2, progress=False)
    np.testing.assert_allclose(traj.times, [0.0, 0.02, 0.04, 0.05], rtol=0, atol=1e-15)
    np.testing.assert_allclose(_momentum(chain, traj), tau * traj.times, rtol=1e-9, atol=1e-15)


def test_progress_bar_of_a_scipy_run(capsys: pytest.CaptureFixture[str]) -> None:
    # The bar is display only: the same numbers with and without it.
    model, tau = _hub_arm(), 0.02
    shown = model.simulate(0.02, dt=0.005, torque=tau, integrator="bdf", rtol=1e-4,
                           gravity=False, progress=True)
    assert "simulating" in capsys.readouterr().err
    quiet = model.simulate(0.02, dt=0.005, torque=tau, integrator="bdf", rtol=1e-4,
                           gravity=False, progress=False)
    np.testing.assert_array_equal(shown.q, quiet.q)


# -- failures: what the error says and carries ----------------------------------------------------
@pytest.mark.parametrize("integrator", SCIPY)
def test_failed_scipy_run_names_its_method_and_keeps_the_samples_before(integrator: str) -> None:
    # τ = 1e-3/(t₀ − t)² on the hub has no finite impulse at t₀ = 35.5 ms: the solver's step
    # shrinks to nothing there. The error names the method and the last output time reached
    # (30 ms), and carries the samples up to it, each with h = ∫τ = 1e-3 (1/(t₀ − t) − 1/t₀)
    # (measured within 1.8e-5 (radau) and 1.0e-4 (bdf) at rtol 1e-3; bound 5e-4).
    model, chain, t0 = _hub_arm(), _hub_chain(), 0.0355
    with pytest.raises(fc.SimulationError) as info:
        model.simulate(0.05, dt=0.01, torque=lambda t, q, v: 1e-3 / abs(t0 - t) ** 2,
                       integrator=integrator, rtol=1e-3, gravity=False, progress=False)
    err = info.value
    text = str(err)
    assert text.startswith(f"solve_ivp ({METHOD[integrator]}) failed at t = 0.03 s")
    assert err.time == pytest.approx(0.03, abs=1e-15)
    traj = err.trajectory
    assert traj.integrator == integrator
    np.testing.assert_allclose(traj.times, [0.0, 0.01, 0.02, 0.03], rtol=0, atol=1e-15)
    impulse = 1e-3 * (1.0 / (t0 - traj.times) - 1.0 / t0)
    np.testing.assert_allclose(_momentum(chain, traj), impulse, rtol=5e-4, atol=1e-12)


@pytest.mark.parametrize("integrator", ["implicit", "newmark"])
def test_implicit_step_that_never_converges_says_how_far_it_was_cut(integrator: str) -> None:
    # One iteration of each kind to a tolerance no iterate meets: every step fails, is halved
    # MAX_CUT_DEPTH times (2⁸ pieces of 10 ms: 39.1 µs), then the run stops at t = 0 with what
    # to try. Error-controlled steps instead shrink below 1e-9 of the duration.
    model = _hub_arm()
    depth = _Implicit.MAX_CUT_DEPTH
    with pytest.raises(fc.SimulationError) as info:
        model.simulate(0.05, dt=0.01, q0=[0.0, 0.01], integrator=integrator, gravity=False,
                       max_newton=1, newton_tol=1e-300, progress=False)
    text = str(info.value)
    assert info.value.time == 0.0 and len(info.value.trajectory) == 1
    assert (f"the implicit step did not converge even cut {2**depth} times "
            f"(to {0.01 / 2**depth:.3g} s)") in text
    assert f"integrator={integrator!r}" in text
    for hint in ("use a smaller dt", "error-controlled steps (rtol=1e-4, no dt)",
                 "more numerical damping of the unresolved modes (integrator='implicit' with "
                 f"rho_inf below the default {fc.simulate.DEFAULT_RHO_INF:g}, e.g. rho_inf=0.5)",
                 "The trajectory up to the last good sample is in .trajectory"):
        assert hint in text
    with pytest.raises(fc.SimulationError) as info:
        model.simulate(0.05, dt=0.01, q0=[0.0, 0.01], integrator=integrator, gravity=False,
                       max_newton=1, newton_tol=1e-300, rtol=1e-4, progress=False)
    text = str(info.value)
    assert "the implicit step did not converge down to h = " in text
    h = float(text.split("down to h = ")[1].split(" s)")[0])
    assert 0.0 < h < 1e-9 * 0.05


def test_explicit_blow_up_keeps_only_the_samples_before_the_runaway() -> None:
    # The strip at 1.005 × its explicit limit 2/ω: the mode grows by |λ| ≈ 1.2 a step (the
    # roots of λ² − (2 − (hω)²) λ + 1), the swing by 1.3–1.6 a step from the start. The partial trajectory must stop before the energy ran
    # away (the documented threshold: a rise above the start by 100 × the largest of the start's
    # energy and every joint bent by 0.1 rad), not at the first sample past π; energy by hand,
    # ½ J_e v² + ½ k q².
    model, w = _strip()
    k, j_e, _ = _one_joint(0.5, 0.001, 70e9 * 0.03 * 0.001**3 / 12.0, 2700.0 * 0.03 * 0.001,
                           0.05)
    q0 = 0.05
    with pytest.raises(fc.SimulationError) as info:
        model.simulate(100 * 1.005 * 2.0 / w, dt=1.005 * 2.0 / w, q0=[q0],
                       integrator="explicit", gravity=False, progress=False)
    traj = info.value.trajectory
    energy = 0.5 * j_e * traj.v[:, 0] ** 2 + 0.5 * k * traj.q[:, 0] ** 2
    e0 = 0.5 * k * q0**2
    limit = 100.0 * max(e0, 0.5 * k * 0.1**2)
    # the amplitude grows 0.05 → 0.85 rad (past the bound) in 6 steps, past π in 13
    assert len(traj) >= 3
    assert np.all(energy - e0 <= limit)
    assert np.all(np.abs(traj.q) <= math.pi)
    assert traj.times[-1] < info.value.time


# -- error-controlled implicit steps: the output grid and its interpolation -----------------------
def _free_hinge() -> tuple[fc.FlexModel, float]:
    """One 0.1 kg piece on a hinge about y with no spring (k = 0), written out by hand; its
    inertia about the hinge J = I_yy + m x_c² (kg·m²)."""
    mass, iyy, x_c = 0.1, 1e-4, 0.05
    urdf = ('<robot name="hinge"><link name="base"/>'
            f'<link name="p"><inertial><origin xyz="{x_c} 0 0"/><mass value="{mass}"/>'
            f'<inertia ixx="1e-6" iyy="{iyy}" izz="{iyy}" ixy="0" ixz="0" iyz="0"/></inertial>'
            '</link><joint name="j" type="revolute"><parent link="base"/><child link="p"/>'
            '<axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>'
            '<gazebo reference="j"><springStiffness>0</springStiffness></gazebo></robot>')
    return fc.load(urdf), iyy + mass * x_c**2


@pytest.mark.parametrize("duration, every, times", [
    (0.045, None, [0.0, 0.01, 0.02, 0.03, 0.04, 0.045]),
    (0.05, 2, [0.0, 0.02, 0.04, 0.05])])
def test_rtol_output_samples_of_a_constant_acceleration_are_exact(duration: float,
                                                                  every: int | None,
                                                                  times: list) -> None:
    # A constant torque on a free rigid hinge: θ = τt²/(2J), θ̇ = τt/J. Generalized-α is exact
    # for a constant acceleration at any step (for any rho_inf), and the cubic Hermite
    # interpolant through exact end values of a quadratic is exact, so every output sample,
    # between steps or on them, is exact to rounding (measured 3e-16; bound 1e-12). The grid:
    # every 10 ms, a short last interval, every k-th sample and the end of the run kept. (The
    # first step is the output interval, 10 ms, and the steps grow from there while the error
    # estimate, (β − 1/6) h² Δa, is zero: most samples fall between steps, where the
    # interpolant, not the step, gives q and v.)
    model, inertia = _free_hinge()
    tau = 0.01
    traj = model.simulate(duration, dt=0.01, rtol=1e-4, torque=np.array([tau]), gravity=False,
                          record_every=every, progress=False)
    np.testing.assert_allclose(traj.times, times, rtol=0, atol=1e-15)
    t = traj.times
    np.testing.assert_allclose(traj.q[:, 0], tau * t**2 / (2 * inertia), rtol=1e-12,
                               atol=1e-12 * tau * duration**2 / inertia)
    np.testing.assert_allclose(traj.v[:, 0], tau * t / inertia, rtol=1e-12,
                               atol=1e-12 * tau * duration / inertia)


# -- the default step: the locked first period over STEPS_PER_PERIOD ------------------------------
def test_default_implicit_step_is_the_locked_first_period_over_its_count() -> None:
    # The hub arm's first mode with the hub locked is the one-joint cantilever's: ω² = k/J_e.
    model = _hub_arm()
    k, j_e, _ = _one_joint(L, C, EI_ARM, RHO_A, 0.0)
    step = 2.0 * math.pi / math.sqrt(k / j_e) / STEPS_PER_PERIOD
    traj = model.simulate(200 * step, gravity=False, progress=False)
    # a whole number of steps ends on the duration: 200 (or 201 by rounding)
    assert traj.dt == pytest.approx(step, rel=1e-2)
    assert len(traj.times) in (201, 202)


def test_error_controlled_steps_land_on_a_breakpoint_of_the_torque() -> None:
    # A hub torque that switches on at t_b = 13.7 ms, told as a breakpoint: the steps must end
    # there, so the impulse is exactly τ·(t − t_b) and the hub's angular momentum (about the
    # axis, conserved otherwise: no gravity in the plane of a lateral link) is that at every
    # sample. A step straddling t_b would sample the torque on one side of the jump and be off by
    # up to τ·h (8.7 % here if the breakpoint is ignored). Measured 2.3e-12 relative; bound 1e-9.
    model, chain, tau, t_b = _hub_arm(), _hub_chain(), 0.02, 0.0137
    traj = model.simulate(0.05, dt=0.01, torque=lambda t, q, v: tau if t >= t_b else 0.0,
                          rtol=1e-3, breakpoints=[t_b], gravity=False, progress=False)
    expected = tau * np.maximum(traj.times - t_b, 0.0)
    np.testing.assert_allclose(_momentum(chain, traj), expected, rtol=1e-9, atol=1e-15)


# == the open survivors of the integrator's sample (branch mutsim3) ==============================
# Each test below names the mutants it was written against; every kill was checked by putting the
# mutant into simulate.py by hand (docs/testing.md, "simulate: the open survivors").

import flexchain.simulate as sim_mod                                    # noqa: E402
from flexchain.integrators import StepSolver                            # noqa: E402


def _spring_hinge(k: float, q_ref: float) -> tuple[fc.FlexModel, float]:
    """The hinge of :func:`_free_hinge` with a spring k (N·m/rad) about the reference q_ref
    (rad): without gravity J q̈ + k (q − q_ref) = 0 exactly (one body about a fixed axis)."""
    mass, iyy, x_c = 0.1, 1e-4, 0.05
    urdf = ('<robot name="hinge"><link name="base"/>'
            f'<link name="p"><inertial><origin xyz="{x_c} 0 0"/><mass value="{mass}"/>'
            f'<inertia ixx="1e-6" iyy="{iyy}" izz="{iyy}" ixy="0" ixz="0" iyz="0"/></inertial>'
            '</link><joint name="j" type="revolute"><parent link="base"/><child link="p"/>'
            '<axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>'
            f'<gazebo reference="j"><springStiffness>{k!r}</springStiffness>'
            f'<springReference>{q_ref!r}</springReference></gazebo></robot>')
    return fc.load(urdf), iyy + mass * x_c**2


# -- refusals: each names its field, the value given and the valid range --------------------------
@pytest.mark.parametrize("kwargs, error, start, valid", [
    (dict(integrator="IMPL"), fc.SpecError, "integrator = 'IMPL' is invalid",
     "one of 'implicit', 'newmark', 'explicit', 'radau', 'bdf'"),
    (dict(q0=[1.0, 2.0, 3.0]), fc.InputShapeError, "q0 has shape (3,)", "expected (2,) (rad)"),
    (dict(q0=[0.0, 3.5]), fc.SpecError, "q0 = \"3.5 rad at joint 'j1'\" is invalid",
     "finite angles within π rad of each elastic joint's spring reference (a joint bent past π "
     "is beyond what the chain represents)"),
    (dict(rtol=1.5), fc.SpecError, "rtol = 1.5 is invalid", "a positive number below 1"),
    (dict(rtol=1.0), fc.SpecError, "rtol = 1.0 is invalid", "a positive number below 1"),
    (dict(max_newton=0), fc.SpecError, "max_newton = 0 is invalid", "an integer >= 1"),
    (dict(integrator="explicit", max_newton=5), fc.SpecError, "max_newton = 5 is invalid",
     "its default (20): the 'explicit' integrator does not use it (only 'implicit' and "
     "'newmark' do)"),
    (dict(rho_inf="abc"), fc.SpecError, "rho_inf = 'abc' is invalid", "a number in [0, 1]"),
    (dict(breakpoints=[0.004]), fc.SpecError, "breakpoints = [0.004] is invalid",
     "None unless the steps are error-controlled (integrator 'implicit' or 'newmark' with "
     "rtol)"),
    (dict(rtol=1e-3, breakpoints="x"), fc.SpecError, "breakpoints = 'x' is invalid",
     "a sequence of finite times, s"),
    (dict(torque=np.nan), fc.InputShapeError, "torque is not finite", "[nan  0.]"),
])
def test_refusals_name_the_field_the_value_and_the_range(kwargs: dict, error: type, start: str,
                                                         valid: str) -> None:
    # mutants: simulate 12, 42, 87, 132, 145, 171; _check_representable 26; _scheme 23;
    # _breakpoints 9, 28; _Inputs._torque 23
    with pytest.raises(error) as info:
        _hub_arm().simulate(0.01, dt=0.005, progress=False, **kwargs)
    text = str(info.value)
    assert text.startswith(start) and valid in text


def test_the_simulate_function_defaults_to_the_implicit_integrator() -> None:
    # flexchain.simulate.simulate called without integrator (FlexModel.simulate passes its own
    # default): the implicit integrator, with the hub's angular momentum τ·t (mutant simulate 2).
    model, chain, tau = _hub_arm(), _hub_chain(), 0.02
    traj = sim_mod.simulate(model, 0.03, dt=0.01, torque=tau, gravity=False, progress=False)
    assert traj.integrator == "implicit"
    np.testing.assert_allclose(_momentum(chain, traj), tau * traj.times, rtol=1e-9, atol=1e-15)
