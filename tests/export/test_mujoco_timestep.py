"""MuJoCo at a 1 ms step on the full chains: stable, and the same statics and first modes.

flexchain's MJCF at ``timestep=1e-3`` (the paper's link, N = 50, whose explicit spring limit is
20 µs; the two-link arm, N = 20 + 20, 4.6 µs) is run in MuJoCo and compared with flexchain's own
model at its full N, code the export does not share (Pinocchio, flexchain's statics and modes):

* stability: 10 s from the straight pose under gravity, no non-finite state, no MuJoCo
  warning, and the total energy (MuJoCo's own, springs and gravity) never above its start by
  more than 1 % of the peak kinetic energy: the springs' step is dissipative (backward Euler),
  gravity is explicit (semi-implicit Euler, whose energy error on the arm's free swing is O(h),
  bounded, not growing);
* statics: started at flexchain's gravity equilibrium at rest (the arm's motors held by PDs at
  their equilibrium angles and torques), MuJoCo stays there: an equilibrium is a fixed point of
  any step, so the tip moves by round-off and the equilibrium's solve tolerance only
  (1e-6 of the sag);
* first mode: MuJoCo's linearized 1 ms step (``mjd_transitionFD``, about q = 0, no gravity)
  against flexchain's ``modes(actuated="free", gravity=False)``: within 2 % (the scheme's error
  is −(ωh)²/3 ≈ 4e-5 for the link, 0.3 % for the arm, whose damping ratio it also changes); and
  :func:`mjcf_step_report` predicts MuJoCo's frequencies and damping ratios (its closed form
  against MuJoCo's finite differences: 1e-5);
* PD actuators: their gains stiffen and damp their joints in the report as in MuJoCo's step
  (Euler takes an actuator's damping explicitly), so a stiff PD shortens the default step and
  a step too long for it is warned about.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import flexchain as fc
import mujoco_reference
from conftest import require_module
from flexchain.export.mjcf import mjcf_model, mjcf_step_report
from flexchain.io.spec import load_spec

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
H = 1e-3      # s


@pytest.fixture(scope="module")
def mujoco() -> Any:
    return require_module("mujoco", "mujoco")


@pytest.fixture(scope="module", params=["paper_arm", "two_link_arm"])
def case(request: pytest.FixtureRequest) -> tuple[str, Any, fc.FlexModel]:
    spec = load_spec(EXAMPLES / f"{request.param}.toml")
    return request.param, spec, fc.build(spec)


def _bad(mujoco: Any, d: Any) -> int:
    w = mujoco.mjtWarning
    return sum(int(d.warning[int(k)].number)
               for k in (w.mjWARN_BADQACC, w.mjWARN_BADQVEL, w.mjWARN_BADQPOS))


def test_one_millisecond_is_stable_for_ten_seconds_with_bounded_energy(
        mujoco: Any, case: tuple[str, Any, fc.FlexModel]) -> None:
    name, spec, _ = case
    m = mjcf_model(spec, timestep=H)
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_DISCRETE
    m.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    energies, kinetic = [d.energy.sum()], [d.energy[1]]
    for _ in range(1000):                # 10 s, sampled every 10 ms
        mujoco.mj_step(m, d, nstep=10)
        energies.append(d.energy.sum())
        kinetic.append(d.energy[1])
    e, peak = np.array(energies), max(kinetic)
    print(f"{name}: 10 s at 1 ms, energy {e[0]:.6g} J at start, in [{e.min():.6g}, "
          f"{e.max():.6g}] J; peak kinetic energy {peak:.6g} J")
    assert _bad(mujoco, d) == 0 and np.isfinite(d.qpos).all() and np.isfinite(e).all()
    assert e.max() <= e[0] + 0.01 * peak


def _holding(fm: fc.FlexModel) -> tuple[np.ndarray, np.ndarray, list[fc.PD]]:
    """flexchain's gravity equilibrium (q, tip m) and the PDs that hold its motors there."""
    eq = fm.static_equilibrium(gravity=True, rtol=1e-12)
    q = np.asarray(eq.q)
    tau = fm.inverse_dynamics(q, np.zeros(fm.nv), np.zeros(fm.nv))
    pds = [fc.PD(fm.joint_names[i], kp=100.0, kd=5.0, target=float(q[i]),
                 feedforward=float(tau[i])) for i in np.flatnonzero(~fm.elastic)]
    return q, np.asarray(eq.tip_position), pds


def test_mujoco_holds_flexchains_gravity_equilibrium(
        mujoco: Any, case: tuple[str, Any, fc.FlexModel]) -> None:
    name, spec, fm = case
    q, tip0, pds = _holding(fm)
    m = mjcf_model(fm, timestep=H, actuators=pds)
    d = mujoco_reference.held_state(mujoco, m, fm.joint_names, q, pds)
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, fm.tip_frame)
    mujoco.mj_forward(m, d)
    straight = mjcf_model(fm, timestep=H)
    ds = mujoco.MjData(straight)
    mujoco.mj_kinematics(straight, ds)
    sag = float(np.linalg.norm(d.site_xpos[site] - ds.site_xpos[site]))
    drift = 0.0
    for _ in range(100):                 # 10 s
        mujoco.mj_step(m, d, nstep=100)
        drift = max(drift, float(np.linalg.norm(d.site_xpos[site] - tip0)))
    print(f"{name}: gravity sag {sag * 1e3:.4g} mm; MuJoCo's tip off flexchain's equilibrium "
          f"over 10 s: {drift * 1e3:.3g} mm ({drift / sag:.2e} of the sag)")
    assert drift <= 1e-6 * sag


def test_first_mode_at_one_millisecond_within_two_percent_and_as_reported(
        mujoco: Any, case: tuple[str, Any, fc.FlexModel]) -> None:
    name, spec, fm = case
    m = mjcf_model(spec, timestep=H, gravity=False)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    a = np.zeros((2 * m.nv, 2 * m.nv))
    mujoco.mjd_transitionFD(m, d, 1e-7, True, a, None, None, None)
    s = np.log(np.linalg.eigvals(a).astype(complex)) / H
    s = s[s.imag > 1e-3]
    s = s[np.argsort(np.abs(s))][:2]
    mj_f, mj_zeta = np.abs(s) / (2 * math.pi), -s.real / np.abs(s)
    modes = fm.modes(4, actuated="free", gravity=False)
    flexible = np.asarray(modes.frequencies)
    flexible = flexible[flexible > 1e-6 * flexible.max()][:2]
    err = mj_f / flexible - 1.0
    print(f"{name}: first modes, flexchain N full {flexible} Hz, MuJoCo 1 ms {mj_f} Hz, "
          f"error {err}")
    assert abs(err[0]) <= 0.02
    report = mjcf_step_report(spec, timestep=H)
    assert report.stable and report.integrator == "discrete"
    np.testing.assert_allclose(report.mujoco_frequencies[:2], mj_f, rtol=1e-5)
    np.testing.assert_allclose(report.mujoco_damping_ratios[:2], mj_zeta, rtol=1e-4, atol=1e-7)
    # the report's are the damped chain's |λ|: as the undamped modes' to second order in ζ
    zeta = report.damping_ratios[0]
    assert report.frequencies[0] == pytest.approx(flexible[0], rel=max(zeta**2, 1e-7))


def test_an_explicit_spring_integrator_above_its_limit_is_warned_and_blows_up(
        mujoco: Any) -> None:
    # implicitfast integrates the springs explicitly: 1 ms is 50 x the paper link's 2/omega_max
    spec = load_spec(EXAMPLES / "paper_arm.toml")
    with pytest.warns(fc.errors.UnstableStepWarning, match="UNSTABLE.*integrator='discrete'"):
        m = mjcf_model(spec, timestep=H, integrator="implicitfast")
    assert not mjcf_step_report(spec, timestep=H, integrator="implicitfast").stable
    d = mujoco.MjData(m)
    mujoco.mj_step(m, d, nstep=1000)
    assert _bad(mujoco, d) > 0            # MuJoCo met a diverging state (and reset it)


def _transition_eigenvalues(mujoco: Any, m: Any, eps: float = 1e-6) -> np.ndarray:
    """Eigenvalues of MuJoCo's step linearized about rest at q = 0: central differences of
    ``mj_step`` itself (``mjd_transitionFD`` returns an identity velocity block for the
    ``discrete`` integrator with actuators, which ``mj_step`` does not take)."""
    n = m.nv
    columns = []
    for k in range(2 * n):
        out = []
        for sign in (1.0, -1.0):
            d = mujoco.MjData(m)
            x = np.zeros(2 * n)
            x[k] = sign * eps
            d.qpos[:], d.qvel[:] = x[:n], x[n:]
            mujoco.mj_step(m, d)
            out.append(np.concatenate([d.qpos, d.qvel]))
        columns.append((out[0] - out[1]) / (2 * eps))
    return np.linalg.eigvals(np.array(columns).T)


@pytest.mark.parametrize("kp", [0.0, 1e2, 1e8])
@pytest.mark.parametrize("integrator", ["Euler", "implicitfast", "discrete"])
def test_a_pd_actuators_gains_enter_the_step_report_as_mujoco_steps_them(
        mujoco: Any, integrator: str, kp: float) -> None:
    # a PD on the hub adds kp to its joint's stiffness and kd to its damping; MuJoCo's Euler
    # takes an actuator's damping explicitly, the others implicitly: the report's modes and
    # stability are those of MuJoCo's own step. kp = 0: a velocity servo, whose free hub
    # decays at kd/J = 100 rad/s, above the first flexible mode (15 rad/s)
    spec = load_spec(EXAMPLES / "hub_link.toml")
    pd = fc.PD("hub", kp=kp, kd=0.5 + 0.05 * math.sqrt(kp))
    h = 2e-5
    report = mjcf_step_report(spec, timestep=h, integrator=integrator, actuators=[pd])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        m = mjcf_model(spec, timestep=h, integrator=integrator, gravity=False, actuators=[pd])
    warned = any(issubclass(w.category, fc.errors.UnstableStepWarning) for w in caught)
    z = _transition_eigenvalues(mujoco, m)
    assert report.stable == bool(np.abs(z).max() <= 1.0 + 1e-6) == (not warned)
    if report.stable:
        s = np.log(z.astype(complex)) / h
        s = s[s.imag > 1e-3]
        s = s[np.argsort(np.abs(s))][:3]
        np.testing.assert_allclose(report.mujoco_frequencies, np.abs(s) / (2 * math.pi),
                                   rtol=1e-4)


def test_a_stiff_pd_shortens_the_default_step_so_mujoco_stays_stable(mujoco: Any) -> None:
    # 1e8 N·m/rad on a 5e-3 kg·m² hub: about 2.2 kHz, far above the strip's own spring limit
    spec = load_spec(EXAMPLES / "hub_link.toml")
    pd = fc.PD("hub", kp=1e8, kd=10.0)
    free = mjcf_step_report(spec)
    held = mjcf_step_report(spec, actuators=[pd])
    assert held.integrator == "implicitfast" and held.stable
    assert held.timestep < free.timestep
    assert np.abs(_transition_eigenvalues(
        mujoco, mjcf_model(spec, gravity=False, actuators=[pd]))).max() <= 1.0 + 1e-6
    # the step chosen without the gain diverges, and is warned about when the gain is given
    with pytest.warns(fc.errors.UnstableStepWarning, match="UNSTABLE"):
        m = mjcf_model(spec, timestep=free.timestep, integrator="implicitfast", gravity=False,
                       actuators=[pd])
    assert np.abs(_transition_eigenvalues(mujoco, m)).max() > 1.0


def test_euler_with_pd_damping_gets_the_limit_mujoco_steps_at(mujoco: Any) -> None:
    # MuJoCo's Euler is implicit in the joints' own damping and explicit in an actuator's:
    # the limit counts the actuators' kd alone, so the default step (half of it) is half the
    # step where MuJoCo's own step turns unstable, within 10 %
    spec = load_spec(EXAMPLES / "two_link_arm.toml")
    fm = fc.build(spec)
    driven = [n for n, e in zip(fm.joint_names, fm.elastic, strict=True) if not e]
    pds = [fc.PD(driven[0], kp=1e3, kd=5.0), fc.PD(driven[1], kp=5e2, kd=2.0)]
    default = mjcf_step_report(spec, integrator="Euler", actuators=pds)
    assert default.timestep == pytest.approx(0.5 * default.explicit_limit)
    for factor, stable in ((1.0, True), (1.8, True), (2.2, False)):
        h = factor * default.timestep
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", fc.errors.UnstableStepWarning)
            m = mjcf_model(spec, timestep=h, integrator="Euler", gravity=False, actuators=pds)
        z = _transition_eigenvalues(mujoco, m)
        assert bool(np.abs(z).max() <= 1.0 + 1e-6) == stable, factor
        assert mjcf_step_report(spec, timestep=h, integrator="Euler",
                                actuators=pds).stable == stable, factor
