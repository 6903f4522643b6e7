"""Time simulation against the model's own modal analysis, energy, damping theory and Radau.

Free vibrations start from the gravity equilibrium of the paper arm (0.2 kg payload) displaced
along its first mode, which keeps the response close to a single mode so that the period and
the amplitude can be read off the tip motion.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import flexchain as fc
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


# (rho_inf = 0.8 at N = 50 on this very run: test_dynamics_integrators.py::test_rho_08_keeps_...)
@pytest.mark.parametrize("n, rho", [(50, None), (200, None), (50, 1.0)])
def test_implicit_far_above_the_explicit_limit(paper_beam: fc.Beam, n: int,
                                               rho: float | None) -> None:
    model = _arm(paper_beam, n)
    eq, md, q0 = _first_mode_start(model)
    dt = 0.01
    assert dt > 400 * model.critical_time_step()
    period = md.periods[0]
    traj = model.simulate(10 * period, dt=dt, q0=q0, rho_inf=rho, progress=False)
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
    traj = model.simulate(8 * md.periods[0], dt=md.periods[0] / 200, q0=q0, rho_inf=rho,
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
    with pytest.raises(fc.SimulationError) as info:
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
                            tip_wrench=lambda t, q, v: (0.0, 0.01, 0.0, 0.0, 0.0, 0.0))
    assert pushed.tip_positions[-1, 1] > 0


def test_trajectory_round_trip(tmp_path, paper_beam: fc.Beam) -> None:
    model = _arm(paper_beam, 5)
    traj = model.simulate(0.05, dt=1e-3, progress=False)
    path = traj.save(tmp_path / "run.npz")
    back = fc.Trajectory.load(path)
    for name in ("times", "q", "v", "tip_positions"):
        np.testing.assert_array_equal(getattr(back, name), getattr(traj, name))
    assert back.integrator == "implicit" and back.dt == 1e-3 and back.info == traj.info
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(fc.FileFormatError):
        fc.Trajectory.load(tmp_path / "junk.npz")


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


def test_progress_bar(capsys, paper_beam: fc.Beam) -> None:
    model = _arm(paper_beam, 5)
    model.simulate(0.05, dt=1e-3, progress=True)
    assert "simulating" in capsys.readouterr().err
    model.simulate(0.05, dt=1e-3, progress=False)
    assert capsys.readouterr().err == ""


def test_bad_simulation_input(paper_beam: fc.Beam) -> None:
    model = _arm(paper_beam, 5)
    with pytest.raises(fc.SpecError, match="integrator"):
        model.simulate(0.1, integrator="rk4")
    with pytest.raises(fc.SpecError, match="duration"):
        model.simulate(-1.0)
    with pytest.raises(fc.InputShapeError, match="torque"):
        model.simulate(0.01, dt=1e-3, torque=1.0, progress=False)     # no actuated joint
    with pytest.raises(fc.InputShapeError, match="q0"):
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
    for k in range(5):
        e = np.zeros(5)
        e[k] = h
        fq = (model.forward_dynamics(q + e, v, tip_wrench=w, follower=True)
              - model.forward_dynamics(q - e, v, tip_wrench=w, follower=True)) / (2 * h)
        fv = (model.forward_dynamics(q, v + e, tip_wrench=w, follower=True)
              - model.forward_dynamics(q, v - e, tip_wrench=w, follower=True)) / (2 * h)
        assert np.abs(da_dq[:, k] - fq).max() < 1e-6 * np.abs(da_dq).max()
        assert np.abs(da_dv[:, k] - fv).max() < 1e-6 * np.abs(da_dv).max()
