"""Time simulation against the model's own modal analysis, energy, damping theory and Radau.

Free vibrations start from the gravity equilibrium of the paper arm (0.2 kg payload) displaced
along its first mode, which keeps the response close to a single mode so that the period and
the amplitude can be read off the tip motion.
"""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

import flexchain as fc
import flexchain.analysis.inputs as inputs_mod
import flexchain.analysis.recorder as recorder_mod
import flexchain.analysis.simulate as sim_mod
from flexchain.analysis.integrators import StepSolver
from flexchain.analysis.implicit import ImplicitDriver
from flexchain.analysis.simulate import STEPS_PER_PERIOD
import reference_beam as rb
import reference_planar as rp


def _arm(beam: fc.Beam, n: int, **kw) -> fc.FlexModel:
    return fc.build(fc.FlexibleLink(beam, segments=n, tip_mass=0.2, **kw))


def _first_mode_start(model: fc.FlexModel, tip_amplitude: float = 0.005):
    eq = model.static_equilibrium()
    md = model.modes(1, about=eq)
    q0 = eq.q + tip_amplitude * md.shapes[:, 0]
    return eq, md, q0


def _crossings(t: np.ndarray, z: np.ndarray) -> np.ndarray:
    s = np.sign(z)
    i = np.flatnonzero((s[:-1] < 0) & (s[1:] >= 0))
    return t[i] - z[i] * (t[i + 1] - t[i]) / (z[i + 1] - z[i])


def _peaks(z: np.ndarray) -> np.ndarray:
    i = np.flatnonzero((z[1:-1] > z[:-2]) & (z[1:-1] >= z[2:])) + 1
    return z[i]


def _energy_drift(model: fc.FlexModel, traj: fc.Trajectory, eq: fc.StaticResult) -> float:
    """(max − min) of kinetic + gravity + spring energy over the vibration energy."""
    e = np.array([sum(model.energy(q, v)) for q, v in zip(traj.q, traj.v)])
    e_rest = sum(model.energy(eq.q, np.zeros(model.nv)))
    return float((e.max() - e.min()) / (e[0] - e_rest))


@pytest.mark.parametrize("integrator, dt, rho", [("implicit", 5e-3, 1.0), ("newmark", 5e-3, None),
                                                 ("implicit", 5e-3, None)])
def test_free_vibration_frequency_and_energy(paper_beam: fc.Beam, integrator: str,
                                             dt: float, rho: float | None) -> None:
    model = _arm(paper_beam, 50)
    eq, md, q0 = _first_mode_start(model)
    period = md.periods[0]
    traj = model.simulate(10 * period, dt=dt, q0=q0, integrator=integrator, rho_inf=rho,
                          progress=False)
    z = traj.tip_positions[:, 2] - eq.tip_position[2]
    measured = np.diff(_crossings(traj.times, z)).mean()
    assert measured == pytest.approx(period, rel=5e-3)                 # frequency within 0.5 %
    assert _energy_drift(model, traj, eq) < 1e-3                        # energy within 0.1 %


def test_explicit_energy_at_its_stable_step(paper_beam: fc.Beam) -> None:
    # N = 20 keeps the explicit run short (its step scales as 1/N²); default dt = ½·2/ω_max.
    model = _arm(paper_beam, 20)
    eq, md, q0 = _first_mode_start(model)
    traj = model.simulate(10 * md.periods[0], q0=q0, integrator="explicit", progress=False)
    assert traj.dt == pytest.approx(0.5 * model.critical_time_step(), rel=1e-4)
    assert _energy_drift(model, traj, eq) < 1e-3
    z = traj.tip_positions[:, 2] - eq.tip_position[2]
    assert np.diff(_crossings(traj.times, z)).mean() == pytest.approx(md.periods[0], rel=5e-3)


# (rho_inf = 0.8 at N = 50 on this very run: test_integrators.py::test_rho_08_keeps_...)
@pytest.mark.parametrize("n, rho", [(50, None), (200, None), (50, 1.0)])
def test_implicit_far_above_the_explicit_limit(paper_beam: fc.Beam, n: int,
                                               rho: float | None) -> None:
    model = _arm(paper_beam, n)
    eq, md, q0 = _first_mode_start(model)
    dt = 0.01
    assert dt > 400 * model.critical_time_step()
    period = md.periods[0]
    traj = model.simulate(10 * period, dt=dt, q0=q0, integrator="implicit", rho_inf=rho, progress=False)
    z = traj.tip_positions[:, 2] - eq.tip_position[2]
    assert np.diff(_crossings(traj.times, z)).mean() == pytest.approx(period, rel=1e-2)
    peaks = _peaks(z)
    assert len(peaks) >= 9
    assert peaks[-1] == pytest.approx(peaks[0], rel=1e-2)               # no amplitude loss


@pytest.mark.parametrize("rho", [None, 1.0, 0.8])
def test_damped_logarithmic_decrement(paper_beam: fc.Beam, rho: float | None) -> None:
    zeta = 0.02
    model = _arm(paper_beam, 30, damping_ratio=zeta)
    eq, md, q0 = _first_mode_start(model)
    traj = model.simulate(8 * md.periods[0], dt=md.periods[0] / 200, q0=q0, integrator="implicit", rho_inf=rho,
                          progress=False)
    z = traj.tip_positions[:, 2] - eq.tip_position[2]
    peaks = _peaks(z)
    delta = np.log(peaks[:-1] / peaks[1:]).mean()
    assert delta == pytest.approx(2 * math.pi * zeta / math.sqrt(1 - zeta**2), rel=0.05)


def test_integrators_converge_to_radau_at_their_orders(paper_beam: fc.Beam) -> None:
    # Light stiffness-proportional damping (ζ₁ = 1 %) makes the fastest modes die out, so the
    # errors measured are those of the motion and not of the phase of modes no fixed step at
    # this size resolves.
    model = _arm(paper_beam, 6, damping_ratio=0.01)
    eq, md, q0 = _first_mode_start(model, tip_amplitude=0.02)
    duration = md.periods[0]
    ref = model.simulate(duration, dt=duration / 8, q0=q0, integrator="radau", rtol=1e-8,
                         progress=False)
    assert ref.times[-1] == pytest.approx(duration)

    def error(integrator: str, dt: float, rho: float | None = None) -> float:
        traj = model.simulate(duration, dt=dt, q0=q0, integrator=integrator, rho_inf=rho,
                              progress=False)
        assert traj.times[-1] == pytest.approx(duration, rel=1e-12)
        return float(np.abs(traj.q[-1] - ref.q[-1]).max())

    h = duration / 200
    implicit = [error("implicit", h / 2**k) for k in range(3)]
    trapezoidal = [error("implicit", h / 2**k, 1.0) for k in range(3)]
    alpha = [error("implicit", h / 2**k, 0.8) for k in range(3)]
    newmark = [error("newmark", h / 2**k) for k in range(3)]
    h_e = 0.5 * model.critical_time_step()
    explicit = [error("explicit", h_e / 2**k) for k in range(3)]
    for errs, order in ((implicit, 2), (trapezoidal, 2), (alpha, 2), (newmark, 2),
                        (explicit, 1)):
        ratios = np.array(errs[:-1]) / np.array(errs[1:])
        assert np.all(np.abs(np.log2(ratios) - order) < 0.2), (errs, ratios)
    assert implicit[-1] < 1e-6 * np.abs(q0 - eq.q).max() * 1e3         # well below the motion
    # The converged step solves the same equations as Newton: the same answer to its tolerance.
    assert abs(trapezoidal[-1] - newmark[-1]) < 1e-3 * newmark[-1]
    bdf = model.simulate(duration, dt=duration / 8, q0=q0, integrator="bdf", rtol=1e-9,
                         atol=1e-12, progress=False)
    assert np.abs(bdf.q[-1] - ref.q[-1]).max() < 1e-5 * np.abs(q0 - eq.q).max()


def test_damped_critical_step(paper_beam: fc.Beam) -> None:
    # Stiffness-proportional damping overdamps the fast modes and lowers the explicit limit to
    # min 2(√(1+ζ²) − ζ)/ω. Check it against the spectral radius of the explicit integrator's
    # own linearized step map (v ← v + h·a, q ← q + h·v) about the straight configuration.
    model = _arm(paper_beam, 8, damping_ratio=0.05)
    crit = model.critical_time_step(gravity=False)
    assert crit < _arm(paper_beam, 8).critical_time_step()
    eom = model.equations_of_motion(model.neutral(), np.zeros(8), gravity=False)
    minv = np.linalg.inv(eom.M)
    eye = np.eye(8)

    def radius(h: float) -> float:
        av, avx = eye - h * minv @ eom.D, -h * minv @ eom.K
        step = np.block([[eye + h * avx, h * av], [avx, av]])
        return float(np.abs(np.linalg.eigvals(step)).max())

    assert radius(0.99 * crit) <= 1.0 + 1e-9
    assert radius(1.01 * crit) > 1.0 + 1e-3


def test_explicit_blow_up_is_caught_with_the_partial_trajectory(paper_beam: fc.Beam) -> None:
    model = _arm(paper_beam, 10)
    crit = model.critical_time_step()
    q0 = model.static_equilibrium(tip_force=(0, 0, -0.5)).q
    with pytest.raises(fc.errors.SimulationError) as info:
        model.simulate(0.5, dt=3 * crit, q0=q0, integrator="explicit", progress=False)
    err = info.value
    assert "smaller dt" in str(err) and "implicit" in str(err) and f"{crit:.3g}" in str(err)
    assert 0 < err.time < 0.5
    assert len(err.trajectory) >= 1 and np.isfinite(err.trajectory.q).all()
    assert err.trajectory.times[-1] <= err.time


def test_forcing_torque_and_wrench_callables() -> None:
    beam = fc.Beam.rectangular(0.5, 0.001, 0.08, 200e9, 7850.0)
    model = fc.build(fc.FlexibleLink(beam, segments=10, plane="lateral", tip_mass=0.1,
                                     hub=fc.Hub(inertia=1e-2, axis="z")))
    torque = 0.02                                                       # N·m on the hub
    traj = model.simulate(0.5, dt=1e-3, torque=lambda t, q, v: torque, gravity=False,
                          progress=False)
    # Rigid-body check: the angular momentum about the hub axis grows as torque × t.
    # M(q)[0]·v from the independent planar chain (tests/reference_planar.py), at the end state
    # (measured 8.5e-11 relative; bound 1e-9).
    chain = rp.straight_chain(0.5, 0.0, 7850.0 * 0.001 * 0.08, 10, "hencky",
                              lambda m, l: rb.box_inertia(m, l, 0.001, 0.08)[2], tip_mass=0.1,
                              hub_inertia=1e-2)
    h_end = chain.mass_matrix(traj.q[-1])[0] @ traj.v[-1]
    assert h_end == pytest.approx(torque * 0.5, rel=1e-9)
    const = model.simulate(0.5, dt=1e-3, torque=torque, gravity=False, progress=False)
    np.testing.assert_allclose(const.q, traj.q, atol=1e-14)
    pushed = model.simulate(0.2, dt=1e-3, gravity=False, progress=False,
                            tip_force=lambda t, q, v: (0.0, 0.01, 0.0))
    assert pushed.tip_positions[-1, 1] > 0


def test_trajectory_round_trip(tmp_path, paper_beam: fc.Beam) -> None:
    model = _arm(paper_beam, 5)
    traj = model.simulate(0.05, dt=1e-3, progress=False)
    path = traj.save(tmp_path / "run.npz")
    back = fc.Trajectory.load(path)
    for name in ("times", "q", "v", "tip_positions"):
        np.testing.assert_array_equal(getattr(back, name), getattr(traj, name))
    assert back.integrator == traj.integrator == "sdirk"
    assert back.dt == 1e-3 and back.info == traj.info
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(fc.errors.FileFormatError):
        fc.Trajectory.load(tmp_path / "junk.npz")


def test_progress_bar(capsys, paper_beam: fc.Beam) -> None:
    model = _arm(paper_beam, 5)
    model.simulate(0.05, dt=1e-3, progress=True)
    assert "simulating" in capsys.readouterr().err
    model.simulate(0.05, dt=1e-3, progress=False)
    assert capsys.readouterr().err == ""


def test_bad_simulation_input(paper_beam: fc.Beam) -> None:
    model = _arm(paper_beam, 5)
    with pytest.raises(fc.errors.SpecError, match="integrator"):
        model.simulate(0.1, integrator="rk4")
    with pytest.raises(fc.errors.SpecError, match="duration"):
        model.simulate(-1.0)
    with pytest.raises(fc.errors.InputShapeError, match="torque"):
        model.simulate(0.01, dt=1e-3, torque=1.0, progress=False)     # no actuated joint
    with pytest.raises(fc.errors.InputShapeError, match="q0"):
        model.simulate(0.01, q0=np.zeros(3))


def test_simulation_leaves_the_model_as_it_was(paper_beam: fc.Beam) -> None:
    model = _arm(paper_beam, 5)
    q = np.full(5, 0.02)
    before = model.forward_dynamics(q, q)
    model.simulate(0.02, dt=1e-3, gravity=False, progress=False)
    np.testing.assert_array_equal(model.forward_dynamics(q, q), before)
    assert not model.model.armature.any()


def test_integrator_jacobian_matches_finite_differences(paper_beam: fc.Beam) -> None:
    # ∂a/∂q and ∂a/∂v used by "newmark" and by Radau/BDF, springs and dampers included.
    from flexchain.analysis.integrators import derivatives

    model = _arm(paper_beam, 5, damping_ratio=0.05)
    rng = np.random.default_rng(7)
    q, v = rng.normal(scale=0.2, size=5), rng.normal(size=5)
    w = np.array([0.0, 0.1, -1.0, 0.0, 0.02, 0.0])
    da_dq, da_dv = derivatives(model, q, v, None, w, True)      # follower: fixed in the tip
    h = 1e-6
    load = dict(tip_force=w[:3], tip_moment=w[3:], follower=True)
    for k in range(5):
        e = np.zeros(5)
        e[k] = h
        fq = (model.forward_dynamics(q + e, v, **load)
              - model.forward_dynamics(q - e, v, **load)) / (2 * h)
        fv = (model.forward_dynamics(q, v + e, **load)
              - model.forward_dynamics(q, v - e, **load)) / (2 * h)
        assert np.abs(da_dq[:, k] - fq).max() < 1e-6 * np.abs(da_dq).max()
        assert np.abs(da_dv[:, k] - fv).max() < 1e-6 * np.abs(da_dv).max()


# -- the drivers against closed-form physics on the smallest models ----------------------------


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
    for count in (traj.info.nfev, traj.info.njev, traj.info.nlu):
        assert isinstance(count, (int, np.integer)) and count >= 1


def test_hub_torque_and_tip_moment_as_functions_of_t_q_v() -> None:
    # τ(t, q, v) = a + b t − c θ̇ − κ θ on the hub and a tip moment m_z(t, q, v) = d t − e θ̇ − μ θ
    # about z (world axes): ḣ = τ + m_z, so h(t) = a t + (b + d) t²/2 − (c + e)(θ(t) − θ(0))
    # − (κ + μ) ∫θ dt, the integral by Simpson's rule on the 2 ms output grid (its error,
    # T h⁴ max|θ''''|/180, is below 1e-12 of h here).
    model, chain = _hub_arm(), _hub_chain()
    a, b, c, kappa, d, e, mu = 0.02, 0.5, 1e-3, 0.05, 0.3, 2e-3, 0.02

    def torque(t, q, v):
        return a + b * t - c * v[0] - kappa * q[0]

    def moment(t, q, v):
        return (0.0, 0.0, d * t - e * v[0] - mu * q[0])

    traj = model.simulate(0.04, dt=0.002, torque=torque, tip_moment=moment, integrator="bdf",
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
    model.simulate(0.002, dt=0.001, torque=1.0, tip_force=(0.5, 1.0, 0.0),
                   tip_moment=(0.0, 0.0, 0.05), follower=True,
                   integrator=integrator, rtol=1e-4, gravity=False, progress=False)
    assert issubclass(seen["method"], getattr(scipy.integrate, METHOD[integrator]))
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
    with pytest.raises(fc.errors.SimulationError) as info:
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
    # to try. Error-controlled steps instead shrink to the floor of the model's time scale
    # (1e-6 of its shortest period, 1e-6 of its first here: one spring).
    model = _hub_arm()
    depth = ImplicitDriver.MAX_CUT_DEPTH
    with pytest.raises(fc.errors.SimulationError) as info:
        model.simulate(0.05, dt=0.01, q0=[0.0, 0.01], integrator=integrator, gravity=False,
                       max_newton=1, newton_tol=1e-300, progress=False)
    text = str(info.value)
    assert info.value.time == 0.0 and len(info.value.trajectory) == 1
    assert (f"the implicit step did not converge even cut {2**depth} times "
            f"(to {0.01 / 2**depth:.3g} s)") in text
    assert f"integrator={integrator!r}" in text
    for hint in ("use a smaller dt", "error-controlled steps (rtol=1e-4, no dt)",
                 "more numerical damping of the unresolved modes (integrator='implicit' with "
                 f"rho_inf below the default {fc.analysis.simulate.DEFAULT_RHO_INF:g}, e.g. rho_inf=0.5)",
                 "The trajectory up to the last good sample is in .trajectory"):
        assert hint in text
    with pytest.raises(fc.errors.SimulationError) as info:
        model.simulate(0.05, dt=0.01, q0=[0.0, 0.01], integrator=integrator, gravity=False,
                       max_newton=1, newton_tol=1e-300, rtol=1e-4, progress=False)
    text = str(info.value)
    assert "the implicit step did not converge down to h = " in text
    assert "the floor (limits.min_dt, limits.min_dt_per_period" in text
    h = float(text.split("down to h = ")[1].split(" s,")[0])
    assert 0.0 < h < 1e-5 / model.natural_frequencies()[0]      # Hz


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
    with pytest.raises(fc.errors.SimulationError) as info:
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
    return _hinge("<springStiffness>0</springStiffness>")


def _hinge(spring: str) -> tuple[fc.FlexModel, float]:
    """The 0.1 kg piece on its hinge about y with the given spring records, and J (kg·m²)."""
    mass, iyy, x_c = 0.1, 1e-4, 0.05
    urdf = ('<robot name="hinge"><link name="base"/>'
            f'<link name="p"><inertial><origin xyz="{x_c} 0 0"/><mass value="{mass}"/>'
            f'<inertia ixx="1e-6" iyy="{iyy}" izz="{iyy}" ixy="0" ixz="0" iyz="0"/></inertial>'
            '</link><joint name="j" type="revolute"><parent link="base"/><child link="p"/>'
            '<axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>'
            f'<gazebo reference="j">{spring}</gazebo></robot>')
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


# -- the default step: the first flexible period, hub free, over STEPS_PER_PERIOD --------------
def test_default_implicit_step_is_the_free_hub_first_period_over_its_count() -> None:
    # The run turns the hub (its torque, or the link's reaction): the mode it excites is the
    # free hub's. Hub angle and one elastic joint, K = diag(0, k): det(K − ω² M) = 0 gives
    # ω² = k·M₀₀ / det M, with M from the independent planar reference at q = 0 (the locked
    # mode, ω² = k/J_e = k/M₁₁, is lower: the old default step was too long for this run).
    model, chain = _hub_arm(), _hub_chain()
    k, _, _ = _one_joint(L, C, EI_ARM, RHO_A, 0.0)
    m = chain.mass_matrix(np.zeros(2))
    omega = math.sqrt(k * m[0, 0] / np.linalg.det(m))
    assert omega > math.sqrt(k / m[1, 1])
    step = 2.0 * math.pi / omega / STEPS_PER_PERIOD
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


def _spring_hinge(k: float, q_ref: float) -> tuple[fc.FlexModel, float]:
    """The hinge of :func:`_free_hinge` with a spring k (N·m/rad) about the reference q_ref
    (rad): without gravity J q̈ + k (q − q_ref) = 0 exactly (one body about a fixed axis)."""
    return _hinge(f"<springStiffness>{k!r}</springStiffness>"
                  f"<springReference>{q_ref!r}</springReference>")


# -- refusals: each names its field, the value given and the valid range --------------------------
@pytest.mark.parametrize("kwargs, error, start, valid", [
    (dict(integrator="IMPL"), fc.errors.SpecError, "integrator = 'IMPL' is invalid",
     "one of 'implicit', 'newmark', 'explicit', 'radau', 'bdf'"),
    (dict(q0=[1.0, 2.0, 3.0]), fc.errors.InputShapeError, "q0 has shape (3,)", "expected (2,) (rad)"),
    (dict(q0=[0.0, 3.5]), fc.errors.SpecError, "q0 = \"3.5 rad at joint 'j1'\" is invalid",
     "finite angles within π rad of each elastic joint's spring reference (a joint bent past π "
     "is beyond what the chain represents)"),
    (dict(rtol=1.5), fc.errors.SpecError, "rtol = 1.5 is invalid", "a positive number below 1"),
    (dict(rtol=1.0), fc.errors.SpecError, "rtol = 1.0 is invalid", "a positive number below 1"),
    (dict(max_newton=0), fc.errors.SpecError, "max_newton = 0 is invalid", "an integer >= 1"),
    (dict(integrator="explicit", max_newton=5), fc.errors.SpecError, "max_newton = 5 is invalid",
     "its default (20): the 'explicit' integrator does not use it (only 'implicit', "
     "'newmark' and 'sdirk' do)"),
    (dict(rho_inf="abc", integrator="implicit"), fc.errors.SpecError, "rho_inf = 'abc' is invalid", "a number in [0, 1]"),
    (dict(breakpoints=[0.004]), fc.errors.SpecError, "breakpoints = [0.004] is invalid",
     "None unless the steps are error-controlled (integrator 'implicit', 'newmark' or "
     "'sdirk' with rtol)"),
    (dict(rtol=1e-3, breakpoints="x"), fc.errors.SpecError, "breakpoints = 'x' is invalid",
     "a sequence of finite times, s"),
    (dict(torque=np.nan), fc.errors.InputShapeError, "torque is not finite", "[nan  0.]"),
], ids=["integrator", "q0-shape", "q0-past-pi", "rtol-1.5", "rtol-1", "max_newton-0",
        "max_newton-explicit", "rho_inf", "breakpoints-fixed", "breakpoints-text", "torque-nan"])
def test_refusals_name_the_field_the_value_and_the_range(kwargs: dict, error: type, start: str,
                                                         valid: str) -> None:
    with pytest.raises(error) as info:
        _hub_arm().simulate(0.01, dt=0.005, progress=False, **kwargs)
    text = str(info.value)
    assert text.startswith(start) and valid in text


def test_the_simulate_function_defaults_to_the_l_stable_sdirk() -> None:
    # flexchain.analysis.simulate.simulate called without integrator (FlexModel.simulate passes
    # its own default): "sdirk", with the hub's angular momentum τ·t.
    model, chain, tau = _hub_arm(), _hub_chain(), 0.02
    traj = sim_mod.simulate(model, 0.03, dt=0.01, torque=tau, gravity=False, progress=False)
    assert traj.integrator == "sdirk" == sim_mod.DEFAULT_INTEGRATOR
    np.testing.assert_allclose(_momentum(chain, traj), tau * traj.times, rtol=1e-9, atol=1e-15)
    # FlexModel.simulate checks q0 itself; the function names it too
    with pytest.raises(fc.errors.InputShapeError, match=r"^q0 has shape \(3,\), expected \(2,\)"):
        sim_mod.simulate(model, 0.01, q0=[1.0, 2.0, 3.0], progress=False)


# -- the held inputs: sampled once per step at tₙ + h/(1 + ρ∞) -----------------------------------
@pytest.mark.parametrize("rho", [1.0, 0.7, 0.5])
def test_time_dependent_tip_moment_is_held_at_the_schemes_intermediate_time(rho: float) -> None:
    # A tip moment m_z = d·t about the hub axis (a function of t): each step holds it at
    # tₙ + c·h, c = 1 − α_f = 1/(1 + ρ∞), so the angular momentum at step n is the sum of the
    # held impulses, Σ d (t_k + c h) h = d (tₙ²/2 + (c − ½) h tₙ) (the midpoint rule, exact,
    # for ρ∞ = 1). Measured within 1.6e-12 of the largest (ρ∞ = 1, 0.7, 0.5); bound 1e-10.
    model, chain, d, h = _hub_arm(), _hub_chain(), 0.3, 0.005
    traj = model.simulate(0.03, dt=h, tip_moment=lambda t, q, v: (0, 0, d * t),
                          integrator="implicit", rho_inf=rho, gravity=False, progress=False)
    t, c = traj.times, 1.0 / (1.0 + rho)
    expected = d * (t**2 / 2.0 + (c - 0.5) * h * t)
    assert np.abs(_momentum(chain, traj) - expected).max() <= 1e-10 * expected.max()


def test_held_sample_reports_a_change_only_when_the_inputs_change() -> None:
    # Held.sample's contract: True at t = 0 and where the held values changed (then the step's
    # start acceleration is recomputed, one forward dynamics more), False otherwise, for
    # constant inputs and for functions; the function is called at t + h/(1 + ρ∞).
    model = _hub_arm()
    rho, h = 0.7, 0.01
    alpha_f = rho / (1.0 + rho)
    seen: list = []

    def steady(t, q, v):
        seen.append(t)
        return 0.02

    for torque in (0.02, steady, lambda t, q, v: 0.02 * t):
        held = inputs_mod.Held(inputs_mod.Inputs(model, torque, None), alpha_f)
        q, v = np.zeros(2), np.zeros(2)
        assert held.sample(0.0, h, q, v) is True
        assert held.sample(0.01, h, q, v) is (torque not in (0.02, steady))
        assert held.sample(0.02, h, q, v) is (torque not in (0.02, steady))
    np.testing.assert_allclose(seen, [h / (1.0 + rho), 0.01 + h / (1.0 + rho),
                                      0.02 + h / (1.0 + rho)], rtol=1e-12)
    tips: list = []
    held = inputs_mod.Held(inputs_mod.Inputs(model, None, lambda t, q, v: tips.append(t) or
                                               (0, 0, 0, 0, 0, 0.1)), alpha_f)
    held.sample(0.0, h, np.zeros(2), np.zeros(2))
    assert tips == [pytest.approx(h / (1.0 + rho), rel=1e-12)]


# -- step cutting and the fallback to Newton: the physics of the pieces, and the counts ----------
@pytest.mark.parametrize("longest, pieces", [(0.75, 2), (0.3, 4)])
def test_cut_steps_keep_the_held_torques_impulse(longest: float, pieces: int,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    # The iteration made to fail on every step longer than `longest`·dt: each 10 ms step is cut
    # into `pieces` halves (or quarters), each of its own length, so the hub's angular momentum
    # is still τ·t exactly (measured within 3.9e-12 relative; bound 1e-9), and info counts
    # pieces − 1 cuts per step and every piece as a step (the leaves of the cutting tree).
    real = StepSolver.step

    def step(self, s, h, tau, w):
        return None if h > longest * 0.01 else real(self, s, h, tau, w)

    monkeypatch.setattr(StepSolver, "step", step)
    model, chain, tau, n = _hub_arm(), _hub_chain(), 0.02, 5
    traj = model.simulate(n * 0.01, integrator="implicit", dt=0.01, torque=tau, gravity=False, progress=False)
    np.testing.assert_allclose(traj.times, 0.01 * np.arange(n + 1), rtol=0, atol=1e-15)
    np.testing.assert_allclose(_momentum(chain, traj), tau * traj.times, rtol=1e-9, atol=1e-15)
    assert traj.info.cuts == n * (pieces - 1)
    assert traj.info.steps == n * pieces == n + traj.info.cuts


def test_stalled_iteration_falls_back_to_newton_and_says_so(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # The O(N) iteration made to stall on every step: each falls back to Newton, which the
    # info reports (fallbacks = steps, Newton iterations ≥ 1 a step), with the same physics
    # (momentum τ·t). Unpatched, "implicit" converges without Newton here and "newmark" uses
    # only Newton.
    model, chain, tau = _hub_arm(), _hub_chain(), 0.02
    for integrator in ("implicit", "newmark"):
        info = model.simulate(0.05, dt=0.01, torque=tau, integrator=integrator, gravity=False,
                              progress=False).info
        assert info.fallbacks == 0
        if integrator == "implicit":
            assert info.newton_iterations == 0
        else:
            assert info.newton_iterations >= info.steps == 5
    monkeypatch.setattr(StepSolver, "_fixed_point", lambda self, *args: None)
    traj = model.simulate(0.05, integrator="implicit", dt=0.01, torque=tau, gravity=False, progress=False)
    np.testing.assert_allclose(_momentum(chain, traj), tau * traj.times, rtol=1e-9, atol=1e-15)
    assert traj.info.fallbacks == traj.info.steps == 5
    assert traj.info.newton_iterations >= 5


# -- a run the energy check stops: what the error says -------------------------------------------
@pytest.mark.parametrize("kind", ["step", "balance"])
@pytest.mark.parametrize("rtol", [None, 1e-3])
def test_energy_refusal_report_names_the_bound_and_what_to_try(
        kind: str, rtol: float | None, monkeypatch: pytest.MonkeyPatch) -> None:
    # An energy check that refuses every step, as the per-step bound or as the bound on the
    # balance since the start (a gain of 0.5 of the motion's energy): the run stops at t = 0 and
    # the error says which bound, by how much, the allowance (ρ∞ = 1: the scheme's own swing is
    # 0, so both bounds are energy_tol itself), and what to try for an energy gain, not the
    # default hint.
    from flexchain.analysis.energy_guard import EnergyGuard

    def refuse(self, s0, s1, h, tau, w, **_):
        self.last_gain, self.last_kind = 0.5, kind
        return False

    monkeypatch.setattr(EnergyGuard, "accept", refuse)
    with pytest.raises(fc.errors.SimulationError) as info:
        _hub_arm().simulate(0.05, dt=0.01, torque=0.02, integrator="implicit", rho_inf=1.0, energy_tol=2e-3, rtol=rtol,
                            gravity=False, progress=False)
    text = str(info.value)
    assert info.value.time == 0.0 and len(info.value.trajectory) == 1
    cut = ("even cut 256 times (to 3.91e-05 s)" if rtol is None else "down to h = ")
    assert f"every implicit step {cut}" in text
    if kind == "balance":
        assert ("converged to a state whose energy since the start exceeds the inputs' work by "
                "0.5 of the motion's energy (small gains that added up, for example spurious "
                "roots of the step equations; allowed: 0.002 with energy_tol = 0.002)") in text
    else:
        assert ("converged to a state that gained 0.5 of the motion's energy beyond the inputs' "
                "work (for example a spurious root of the step equations; allowed: 0.002 with "
                "energy_tol = 0.002)") in text
    assert ("use a smaller dt, more numerical damping of the unresolved modes (a smaller rho_inf "
            "than 1, e.g. 0.3), or, if the gain is physical (an input the check does not see), a "
            "larger energy_tol or energy_tol=None") in text
    assert "error-controlled steps (rtol=1e-4, no dt)" not in text      # not the default hint


# -- error-controlled steps: invariants of the counts, whatever the controller -------------------
def _spy_driver(monkeypatch: pytest.MonkeyPatch) -> dict:
    """Records the ImplicitDriver of the next run and counts its StepSolver.step calls."""
    store: dict = {"calls": 0}
    real_adaptive, real_step = ImplicitDriver.adaptive, StepSolver.step

    def adaptive(self, *args, **kwargs):
        store["driver"] = self
        return real_adaptive(self, *args, **kwargs)

    def step(self, *args, **kwargs):
        store["calls"] += 1
        return real_step(self, *args, **kwargs)

    monkeypatch.setattr(ImplicitDriver, "adaptive", adaptive)
    monkeypatch.setattr(StepSolver, "step", step)
    return store


@pytest.mark.parametrize("case", ["hinge", "vibration"])
def test_rtol_step_counts_add_up(case: str, monkeypatch: pytest.MonkeyPatch) -> None:
    # Every attempt of an error-controlled step solves one step: attempts = steps + rejected; the
    # accepted steps' lengths (h_history) are info.steps in number and sum to the duration.
    # On the free hinge under a constant torque the error estimate (β − 1/6) h² Δa is zero (the
    # acceleration is constant), so nothing is rejected. No count of the controller's is encoded.
    store = _spy_driver(monkeypatch)
    if case == "hinge":
        model, _ = _free_hinge()
        traj = model.simulate(0.05, integrator="implicit", dt=0.01, rtol=1e-4, torque=np.array([0.01]), gravity=False,
                              progress=False)
        assert traj.info.rejected == 0
    else:
        model, w = _strip()
        traj = model.simulate(2.0 * math.pi / w, integrator="implicit", dt=0.05, q0=[0.05], rtol=1e-3, gravity=False,
                              progress=False)
    h = np.array(store["driver"].h_history, dtype=float)
    assert store["calls"] == traj.info.steps + traj.info.rejected
    assert h.size == traj.info.steps >= 1
    assert h.sum() == pytest.approx(traj.times[-1], rel=1e-12)


def test_rtol_on_a_pre_curved_link_scales_with_the_motion_not_the_curvature() -> None:
    # A hinge whose spring holds it at q_ref = 0.5 rad, released from q_ref + A, A = 1e-3 rad:
    # q = q_ref + A cos ωt exactly. The error tolerance scales with |q − q_ref| and |q − q0|
    # (the motion), not with q_ref itself (atol 1e-15, so that rtol decides): over two periods
    # at rtol 1e-3 the error is 3.4e-3 of A (measured, with the horizon-weighted tolerance);
    # bound 1e-2 of A. With the start's scale taken from q + q_ref (1000× the motion) it is 0.17
    # of A.
    q_ref, amplitude = 0.5, 1e-3
    model, inertia = _spring_hinge(1.0, q_ref)
    w = math.sqrt(1.0 / inertia)
    traj = model.simulate(4.0 * math.pi / w, dt=0.01, q0=[q_ref + amplitude], rtol=1e-3,
                          atol=1e-15, gravity=False, progress=False)
    exact = q_ref + amplitude * np.cos(w * traj.times)
    assert np.abs(traj.q[:, 0] - exact).max() <= 1e-2 * amplitude


@pytest.mark.parametrize("t_b", [0.01 * (1.0 - 5e-4), 0.0137])
def test_rtol_steps_land_on_a_breakpoint_near_a_steps_end(t_b: float) -> None:
    # The free hinge, a torque switched on at t_b. Its first step is the output interval, 10 ms
    # (no vibration: the stand-in period 1 s over 60 is longer): a breakpoint 5e-6 s before that
    # step's end must shorten it (the step may stretch by 0.1 % to reach a breakpoint, not stop
    # 0.1 % short of it), and one 3.7 ms into the second step must not be dropped as already
    # passed. Then J θ̇ = τ (t − t_b)⁺ and θ = τ ((t − t_b)⁺)²/(2J) at every sample (measured
    # within 2e-16 of the largest; bound 1e-9; a step stopping short of the first breakpoint is
    # off by 2.5e-4 of θ̇ and 5.0e-4 of θ, one dropping the second by 0.23 and 0.51).
    model, inertia = _free_hinge()
    tau = 0.01
    traj = model.simulate(0.03, dt=0.01, rtol=1e-4, breakpoints=[t_b], gravity=False,
                          torque=lambda t, q, v: np.array([tau if t >= t_b else 0.0]),
                          progress=False)
    after = np.maximum(traj.times - t_b, 0.0)
    v_exact = tau * after / inertia
    np.testing.assert_allclose(traj.v[:, 0], v_exact, rtol=0, atol=1e-9 * v_exact.max())
    q_exact = tau * after**2 / (2.0 * inertia)
    np.testing.assert_allclose(traj.q[:, 0], q_exact, rtol=0, atol=1e-9 * q_exact.max())


# -- the default step: the first period's, for a very soft link and for one that does not vibrate
def test_default_step_of_a_link_slower_than_one_radian_per_second() -> None:
    # A hinge with ω = √(k/J) = 0.5 rad/s: its first period 4π s over STEPS_PER_PERIOD is the
    # default step, whatever the size of ω (no stand-in 1 s period below 1 rad/s). One period from A returns to it (measured 4.2e-5 of A; bound 1e-2).
    inertia = _spring_hinge(1.0, 0.0)[1]
    k = 0.25 * inertia
    model, _ = _spring_hinge(k, 0.0)
    period = 2.0 * math.pi / 0.5
    traj = model.simulate(period, q0=[1e-3], gravity=False, progress=False)
    assert traj.dt == pytest.approx(period / STEPS_PER_PERIOD, rel=1e-12)
    assert len(traj.times) == STEPS_PER_PERIOD + 1
    assert abs(traj.q[-1, 0] - 1e-3) <= 1e-2 * 1e-3


def test_default_step_of_a_chain_of_free_hinges_is_finite() -> None:
    # No spring (k = 0): the locked first frequency is 0 and there is no period; the default
    # step must still be a finite one (not 2π/0), and the constant
    # acceleration is exact at it (θ = τt²/(2J)).
    model, inertia = _free_hinge()
    tau = 0.01
    traj = model.simulate(0.05, torque=np.array([tau]), gravity=False, progress=False)
    assert 0.0 < traj.dt <= 0.05
    np.testing.assert_allclose(traj.q[:, 0], tau * traj.times**2 / (2.0 * inertia), rtol=1e-12,
                               atol=1e-15)


# -- the progress bar: its total is the run's steps and it ends full ------------------------------
class _FakeBar:
    def __init__(self, total) -> None:
        self.total, self.updates, self.closed = total, [], False

    def update(self, n: int) -> None:
        self.updates.append(n)

    def close(self) -> None:
        self.closed = True


@pytest.mark.parametrize("integrator, rtol", [("explicit", None), ("implicit", None),
                                              ("implicit", 1e-3)])
def test_progress_bar_counts_every_step_once(integrator: str, rtol: float | None,
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    # 2⁻⁴ s in steps (or output intervals, with rtol) of 2⁻¹⁰ s (explicit, 64 steps, checked
    # every 32) and 2⁻⁷ s (implicit, 8; with 40 steps of 2⁻⁹·0.8 s the last check is a partial
    # one): the bar's total is the count and its updates add up to it. Display only; the
    # numbers the run returns do not depend on it. The ticks of a partial check interval and of
    # the output intervals passed count too.
    bars: list = []

    def make(progress, steps, duration):
        bars.append(_FakeBar(steps))
        return bars[-1]

    monkeypatch.setattr(recorder_mod, "progress_bar", make)
    model = _hub_arm()
    runs = ([(2.0**-4, 2.0**-10, 64)] if integrator == "explicit" else
            [(2.0**-4, 2.0**-7, 8)] + ([(40 * 2.0**-9 * 0.8, 2.0**-9 * 0.8, 40)]
                                       if rtol is None else []))
    for duration, dt, steps in runs:
        model.simulate(duration, dt=dt, integrator=integrator, rtol=rtol, torque=0.02,
                       gravity=False, progress=True)
        bar = bars.pop()
        assert bar.total == steps and bar.closed
        assert sum(bar.updates) == steps


# -- the runaway check's allowance for the torques' work -----------------------------------------
@pytest.mark.parametrize("rtol", [None, 1e-4])
def test_runaway_allowance_counts_the_torques_work_once(rtol: float | None,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    # The blow-up check allows the energy to rise by 100 × the work the applied torques have
    # done (Recorder.set_energy_scale); that work is ∫|τ·q̇| dt. On the free hinge under a
    # constant torque from rest, θ̇ = τt/J ≥ 0, so the work at the end is τ θ(T) =
    # τ² T²/(2J) (generalized-α is exact here, the trapezoid of the step's end velocities
    # too: measured 1.1e-16 relative; bound 1e-12).
    seen: list = []
    real = recorder_mod.Recorder.check

    def check(self, t, q, v):
        seen.append((t, self.work))
        return real(self, t, q, v)

    monkeypatch.setattr(recorder_mod.Recorder, "check", check)
    model, inertia = _free_hinge()
    tau, duration = 0.01, 0.05
    model.simulate(duration, dt=0.01, rtol=rtol, torque=np.array([tau]), gravity=False,
                   progress=False)
    t_end, work = seen[-1]
    assert t_end == pytest.approx(duration, rel=1e-12)
    assert work == pytest.approx(tau**2 * duration**2 / (2.0 * inertia), rel=1e-12)


# -- the runaway threshold with gravity and with a tip force -------------------------------------
@pytest.mark.parametrize("load", ["gravity", "tip-force"])
def test_explicit_blow_up_stops_at_the_documented_threshold_under_a_load(load: str) -> None:
    # A 0.4 m aluminium square (10 mm, 50 g payload) on one joint, at 1.005 × its explicit limit
    # 2/ω: the swing grows until the check stops the run. The threshold
    # (Recorder.set_energy_scale): the energy may rise above the start by 100 × the largest of
    # the start's kinetic + elastic energy, every joint bent by 0.1 rad, the gravity energy of
    # the whole mass falling by the reach 2L (the tip at L from the clamp), plus what the tip
    # force can supply, |F|·2L. The symplectic Euler steps are reproduced here by hand on
    # J_e q̈ + k q = M cos q (M = M_g with gravity, F·l with a dead tip force F down, l = L/2:
    # the module docstring's one-joint chain), the energy ½J_e v² + ½k q² − M_g sin q (the tip
    # force's work is not part of it). The partial trajectory is the hand steps up to the first
    # past that threshold (here one of ≤ 3 rad: the energy decides, not the π bound).
    length, c, e, rho, tip, force = 0.4, 0.01, 70e9, 2700.0, 0.05, 2.0
    model = fc.build(fc.FlexibleLink(fc.Beam.rectangular(length, c, c, e, rho), segments=1,
                                     tip_mass=tip))
    k, j_e, m_g = _one_joint(length, c, e * c**4 / 12.0, rho * c * c, tip)
    gravity = load == "gravity"
    moment = m_g if gravity else force * length / 2.0
    h = 1.005 * 2.0 / math.sqrt(k / j_e)
    q0, steps = 0.05, 40
    tip_force = None if gravity else np.array([0.0, 0.0, -force])
    with pytest.raises(fc.errors.SimulationError) as info:
        model.simulate(steps * h, dt=h, q0=[q0], tip_force=tip_force, integrator="explicit",
                       gravity=gravity, progress=False)
    traj = info.value.trajectory
    qs, vs = [q0], [0.0]
    for _ in range(steps):
        v = vs[-1] + h * (moment * math.cos(qs[-1]) - k * qs[-1]) / j_e
        vs.append(v)
        qs.append(qs[-1] + h * v)
    q, v = np.array(qs), np.array(vs)
    rise = 0.5 * j_e * v**2 + 0.5 * k * (q**2 - q0**2)
    if gravity:
        rise -= m_g * (np.sin(q) - math.sin(q0))
    mass = rho * c * c * length + tip
    supply = mass * G * 2.0 * length if gravity else 0.0
    bent = max(0.5 * k * 0.1**2, supply) + (0.0 if gravity else force * 2.0 * length)
    limit = 100.0 * max(0.5 * k * q0**2, bent)
    first = int(np.argmax(rise > limit))
    assert rise[first] > limit and np.abs(q[:first + 1]).max() < 3.0
    assert len(traj) == first
    np.testing.assert_allclose(traj.q[:, 0], q[:first], rtol=1e-9, atol=1e-12)


# -- explicit steps' inputs, record_every, refusals, defaults, the energy scale and the bar -------
def _strip_k_j() -> tuple[fc.FlexModel, float, float, float]:
    """The strip of :func:`_strip` with its k (N·m/rad), J_e (kg·m²) and M_g (N·m)."""
    model, _ = _strip()
    k, j_e, m_g = _one_joint(0.5, 0.001, 70e9 * 0.03 * 0.001**3 / 12.0, 2700.0 * 0.03 * 0.001,
                             0.05)
    return model, k, j_e, m_g


@pytest.mark.parametrize("case", ["torque-of-t", "feedback-torque", "tip-moment-of-t"])
def test_explicit_steps_sample_the_inputs_at_the_steps_start(case: str) -> None:
    # The strip without gravity: J_e q̈ + k q = τ(t, q, v) + m_y(t) exactly (one piece about a
    # fixed axis; a tip moment about the joint axis y enters whole). The symplectic Euler steps
    # by hand, v += h (τ(tₙ, qₙ, vₙ) + m(tₙ) − k qₙ)/J_e, q += h v, with tₙ = n·h the step's
    # start: a torque c·t, a feedback torque −k_p q − c_d q̇ (the PD law a user writes), a tip
    # moment ramp d·t (40 steps of h = 0.1 s, half the limit 2/ω). Measured within 3.7e-15 of
    # the largest |q| (the feedback case); bound 1e-12 of it.
    # A ramp taken two steps late or one early moves q by 9.8 % and 4.9 % of it.
    model, k, j_e, _ = _strip_k_j()
    h, steps = 0.5 * model.critical_time_step(), 40
    c, k_p, c_d, d = 2e-3, 0.2, 1e-3, 3e-3
    torque = moment = None
    if case == "torque-of-t":
        def torque(t, q, v):
            return np.array([c * t])
    elif case == "feedback-torque":
        def torque(t, q, v):
            return np.array([c - k_p * q[0] - c_d * v[0]])
    else:
        def moment(t, q, v):
            return (0.0, d * t, 0.0)
    traj = model.simulate(steps * h, dt=h, torque=torque, tip_moment=moment,
                          integrator="explicit", gravity=False, progress=False)
    q, v, qs = 0.0, 0.0, [0.0]
    for n in range(steps):
        t = n * h
        load = {"torque-of-t": c * t, "feedback-torque": c - k_p * q - c_d * v,
                "tip-moment-of-t": d * t}[case]
        v += h * (load - k * q) / j_e
        q += h * v
        qs.append(q)
    assert traj.times.size == steps + 1
    np.testing.assert_allclose(traj.q[:, 0], qs, rtol=1e-12, atol=1e-12 * max(map(abs, qs)))


def test_record_every_one_keeps_every_step_and_the_info_names_the_balance_cuts() -> None:
    # record_every=1 is the documented "keep every step" (an integer >= 1): 5 implicit steps of
    # 6 ms keep 6 samples at k·6 ms, with the hub's angular momentum τ·t (exact for a constant
    # torque, as above). info names "energy_balance_cuts" (documented in simulate's Returns):
    # an int, 0 here, and never more than the energy cuts.
    model, chain, tau = _hub_arm(), _hub_chain(), 0.02
    traj = model.simulate(0.03, dt=0.006, torque=tau, record_every=1, gravity=False,
                          progress=False)
    np.testing.assert_allclose(traj.times, 0.006 * np.arange(6), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(_momentum(chain, traj), tau * traj.times, rtol=1e-9, atol=1e-15)
    cuts = traj.info.energy_balance_cuts
    assert isinstance(cuts, int) and 0 == cuts <= traj.info.energy_cuts


@pytest.mark.parametrize("kwargs, start, valid", [
    (dict(rtol=1e-3, atol=-1.0), "atol = -1.0 is invalid", "a finite number > 0"),
    (dict(newton_tol=0.0), "newton_tol = 0.0 is invalid", "a finite number > 0"),
    (dict(record_every=0), "record_every = 0 is invalid", "an integer >= 1"),
    (dict(torque=[1.0, 2.0, 3.0]), "torque has shape (3,); expected ",
     "a vector of 2 joint torques, or 1 actuated-joint torque(s) (N·m)"),
], ids=["atol", "newton_tol", "record_every", "torque-shape"])
def test_more_refusals_name_the_field_the_value_and_the_range(kwargs: dict, start: str,
                                                              valid: str) -> None:
    with pytest.raises((fc.errors.SpecError, fc.errors.InputShapeError)) as info:
        _hub_arm().simulate(0.01, dt=0.005, progress=False, **kwargs)
    text = str(info.value)
    assert text.startswith(start) and text.endswith(valid)


def test_refusals_of_a_model_without_actuated_joint_and_of_the_functions_q0() -> None:
    # The strip has no hub: a scalar torque has nowhere to go, and the refusal says why; the
    # module function's own q0 check names the unit.
    model, _, _, _ = _strip_k_j()
    with pytest.raises(fc.errors.InputShapeError) as info:
        model.simulate(0.01, dt=0.005, torque=0.5, progress=False)
    assert str(info.value) == ("torque has shape (); expected a vector of 1 joint torques (this "
                               "model has no actuated joint) (N·m)")
    with pytest.raises(fc.errors.InputShapeError) as info:
        sim_mod.simulate(model, 0.01, q0=[1.0, 2.0], progress=False)
    assert str(info.value) == "q0 has shape (2,), expected (1,) (rad)"


def test_the_simulate_function_defaults_to_gravity_and_a_dead_tip_load() -> None:
    # flexchain.analysis.simulate.simulate (public: flexchain.analysis.simulate is the module) without gravity
    # and follower: gravity on, the tip force fixed in the world. On the strip with a tip force
    # P down from rest: J_e q̈ + k q = (M_g + P l) cos q (l = L/2), solved here by solve_ivp at
    # rtol 1e-11; q reaches 1.19 rad in 0.3 s, where gravity off or a follower force (moment
    # P l, not P l cos q) move it by 0.58 and 0.17 rad. Radau at rtol 1e-9: measured within
    # 4.1e-11 rad; bound 1e-9 rad.
    model, k, j_e, m_g = _strip_k_j()
    force, l, duration = 0.5, 0.25, 0.3
    traj = sim_mod.simulate(model, duration, dt=0.05, tip_force=(0.0, 0.0, -force),
                            integrator="radau", rtol=1e-9, progress=False)

    def rhs(t, y):
        return [y[1], ((m_g + force * l) * math.cos(y[0]) - k * y[0]) / j_e]

    ref = scipy.integrate.solve_ivp(rhs, (0.0, duration), [0.0, 0.0], t_eval=traj.times,
                                    rtol=1e-11, atol=1e-13, method="DOP853")
    assert ref.y[0].max() > 1.1
    assert np.abs(traj.q[:, 0] - ref.y[0]).max() <= 1e-9


def test_newmark_takes_the_spectral_radius_it_is_given() -> None:
    # integrator="newmark" with rho_inf=0.5 (documented: a spectral radius in [0, 1] for both
    # implicit integrators): the step uses it, and the hub's angular momentum is τ·t.
    model, chain, tau = _hub_arm(), _hub_chain(), 0.02
    traj = model.simulate(0.03, dt=0.01, torque=tau, integrator="newmark", rho_inf=0.5,
                          gravity=False, progress=False)
    assert traj.info.rho_inf == 0.5
    np.testing.assert_allclose(_momentum(chain, traj), tau * traj.times, rtol=1e-9, atol=1e-15)


def test_error_controlled_steps_do_not_skip_a_late_smooth_torque() -> None:
    # The hub arm at rest for 8 first (locked) periods P, then a smooth torque bump
    # τ₀ sin²(π(t − 8P)/2P) over two periods, no breakpoints: the error estimate is zero while
    # nothing moves, so the steps grow at 1.2× a step up to their cap h_max = P/8; they must
    # not outgrow the bump. The hub's angular momentum at the end is the impulse τ₀·P exactly
    # (ḣ = τ). Measured -1.0e-3 of it at rtol 1e-3 (105 steps); bound 3e-3. With h_max = 8P
    # the steps reach 1.5P by the bump, which two held samples cover: +54 % with no step
    # rejected.
    model, chain = _hub_arm(), _hub_chain()
    period = 2.0 * math.pi / model.modes(1, actuated="locked").omegas[0]
    tau0, t0, width = 0.02, 8.0 * period, 2.0 * period

    def torque(t, q, v):
        return tau0 * math.sin(math.pi * (t - t0) / width) ** 2 if t0 <= t <= t0 + width else 0.0

    traj = model.simulate(12.0 * period, dt=period / 4.0, torque=torque, rtol=1e-3,
                          gravity=False, progress=False)
    impulse = tau0 * width / 2.0
    assert abs(_momentum(chain, traj)[-1] - impulse) <= 3e-3 * impulse


def test_energy_scale_samples_a_tabulated_tip_moment_at_the_start() -> None:
    # A tip moment tabulated over the run, scipy's interp1d (which refuses times outside its
    # table): m_z = d·t on [0, 20 ms] about the hub axis. The runaway threshold reads the tip
    # load at t = 0 (what it can supply from the start); the run gives the hub's angular
    # momentum ∫m_z dt held per step at tₙ + c h (c = 1/(1 + ρ∞)): d (t²/2 + (c − ½) h t), as
    # in the held-input test above (measured 1.6e-12; bound 1e-10). Read at t = 1 s, outside the
    # table, the wrench would be wrong.
    import scipy.interpolate

    model, chain, d, h, duration = _hub_arm(), _hub_chain(), 0.3, 0.005, 0.02
    table = scipy.interpolate.interp1d([0.0, duration], [0.0, d * duration])
    traj = model.simulate(duration, integrator="implicit", dt=h, progress=False, gravity=False,
                          tip_moment=lambda t, q, v: (0, 0, float(table(t))))
    t, c = traj.times, 1.0 / (1.0 + fc.analysis.simulate.DEFAULT_RHO_INF)
    expected = d * (t**2 / 2.0 + (c - 0.5) * h * t)
    assert np.abs(_momentum(chain, traj) - expected).max() <= 1e-10 * expected.max()


def test_explicit_blow_up_says_what_to_try(monkeypatch: pytest.MonkeyPatch) -> None:
    # The strip at 1.005 × its explicit limit (see the blow-up test above): the message names
    # the limit 2/ω_max and the two remedies.
    model, w = _strip()
    with pytest.raises(fc.errors.SimulationError) as info:
        model.simulate(100 * 1.005 * 2.0 / w, dt=1.005 * 2.0 / w, q0=[0.05],
                       integrator="explicit", gravity=False, progress=False)
    limit = model.critical_time_step()
    assert limit == pytest.approx(2.0 / w, rel=1e-9)
    assert (f"; use a smaller dt (the explicit limit here is 2/ω_max = {limit:.3g} s) or "
            "integrator='implicit'. The trajectory") in str(info.value)


@pytest.mark.parametrize("progress, delay", [(None, 1.0), (True, 0.0), (False, None)])
def test_automatic_progress_bar_waits_one_second(progress: bool | None, delay: float | None,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    # Documented: progress=None shows the bar only for runs longer than a second (tqdm's
    # ``delay``, s), True at once, False never. Display only.
    import tqdm.auto

    made: list[dict] = []

    class Bar(_FakeBar):
        def __init__(self, **kwargs) -> None:
            super().__init__(kwargs["total"])
            made.append(kwargs)

    monkeypatch.setattr(tqdm.auto, "tqdm", Bar)
    _hub_arm().simulate(0.01, dt=0.005, torque=0.02, gravity=False, progress=progress)
    assert [m["delay"] for m in made] == ([] if delay is None else [delay])


# -- the energy check's refusals in the step counts -----------------------------------------------
@pytest.mark.parametrize("refused", [(2,), (2, 3, 7)])
def test_energy_refusals_are_counted_once_and_not_as_steps(refused: tuple[int, ...],
                                                           monkeypatch: pytest.MonkeyPatch) -> None:
    # An energy check that refuses the given trial steps (by their order, counted here) of a fixed
    # step run of the one-joint hub arm and accepts the rest: info.energy_cuts is the number it
    # refused and info.steps the number it accepted, both counted by the stand-in itself, not
    # by the driver; every refusal is a cut, counted once, and not as a step.
    from flexchain.analysis.energy_guard import EnergyGuard

    real = EnergyGuard.accept
    seen = {"calls": 0, "accepted": 0, "refused": 0}

    def accept(self, s0, s1, h, tau, w, **kw):
        seen["calls"] += 1
        if seen["calls"] in refused:
            self.last_gain, self.last_kind = 0.5, "step"
            seen["refused"] += 1
            return False
        ok = real(self, s0, s1, h, tau, w, **kw)
        seen["accepted" if ok else "refused"] += 1
        return ok

    monkeypatch.setattr(EnergyGuard, "accept", accept)
    traj = _hub_arm().simulate(0.05, dt=0.01, torque=0.02, gravity=False, progress=False)
    assert seen["refused"] == len(refused)
    assert traj.info.energy_cuts == len(refused)
    assert traj.info.steps == seen["accepted"]
    assert traj.info.cuts >= len(refused)
    assert traj.times[-1] == pytest.approx(0.05, rel=1e-12)


def test_step_statistics_are_attributes_and_a_deprecated_mapping(paper_beam: fc.Beam) -> None:
    # Trajectory.info is a frozen record of what the method recorded (None elsewhere); reading
    # it as the mapping of earlier versions still works, with a DeprecationWarning.
    model = _arm(paper_beam, 5)
    info = model.simulate(0.05, dt=0.01, rtol=1e-3, progress=False).info
    assert info.steps >= 5 and info.rejected is not None and info.nfev is None
    with pytest.raises(dataclasses.FrozenInstanceError):
        info.steps = 0                                   # type: ignore[misc]
    with pytest.warns(DeprecationWarning, match="info.steps"):
        assert info["steps"] == info.steps
    with pytest.warns(DeprecationWarning), pytest.raises(KeyError):
        info["nfev"]
    assert "nfev" not in list(info) and info == info.as_dict()
    explicit = model.simulate(0.001, integrator="explicit", progress=False).info
    assert explicit.as_dict() == {"steps": explicit.steps}


def test_a_given_step_too_long_for_the_first_flexible_mode_is_warned_about() -> None:
    # A 3 mm strip on a free hub: its first flexible mode (hub free) is Euler-Bernoulli's
    # pinned-hub frequency, 31.7 Hz; dt = 10 ms is 3 steps per period, which the damped
    # implicit step wipes out. The warning names the mode and the step that resolves it.
    beam = fc.Beam.rectangular(0.5, 0.003, 0.08, 200e9, 7850.0)
    link = fc.FlexibleLink(beam, segments=20, plane="lateral",
                           hub=fc.Hub(inertia=5e-3, axis="z"))
    f1 = fc.analytic.beam_frequencies(0.5, link.flexural_rigidity, beam.mass_per_length, 1,
                                      hub_inertia=5e-3)[0] / (2.0 * math.pi)
    model = fc.build(link)
    with pytest.warns(fc.errors.UnresolvedModeWarning) as caught:
        model.simulate(0.1, dt=0.01, gravity=False, progress=False)
    message = str(caught[0].message)
    named = float(message.split(" Hz")[0].split("(")[-1])
    assert named == pytest.approx(f1, rel=0.01)       # Hencky chain, N = 20: 0.1 % low
    advised = float(message.split("dt <= ")[1].split(" s")[0])
    assert advised == pytest.approx(1.0 / f1 / 60, rel=0.01)
    assert caught[0].filename == __file__                # at the user's line
    with warnings.catch_warnings():
        warnings.simplefilter("error", fc.errors.UnresolvedModeWarning)
        model.simulate(0.02, dt=1.0 / f1 / 20, gravity=False, progress=False)
        model.simulate(0.02, gravity=False, progress=False)
