"""LQR with a Kalman observer from a root strain gauge or a tip accelerometer, run as a discrete
controller on the nonlinear model and in MuJoCo; python-control conversion."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import scipy.linalg

import flexchain as fc
from flexchain.analysis import Pulse
from flexchain.control import closed_loop, lqr, pcontrol

from conftest import require_module

LIMIT, RUN = 0.5, 2.0                     # N·m, s
TAP = Pulse([0.0, 5.0, 0.0], 0.0, 0.01)   # a 5 N tip push for 10 ms, across the beam


@pytest.fixture(scope="module")
def link() -> fc.FlexibleLink:
    beam = fc.Beam.rectangular(length=0.5, width=0.001, thickness=0.08,
                               youngs_modulus=200e9, density=7850.0)
    return fc.FlexibleLink(beam, segments=20, plane="lateral",
                           hub=fc.Hub(inertia=5e-3, axis="z"), damping_ratio=0.01)


@pytest.fixture(scope="module")
def arm(link: fc.FlexibleLink) -> fc.FlexModel:
    return fc.build(link)


@pytest.fixture(scope="module")
def servo() -> fc.PD:
    """The hub's own soft, lightly damped position servo (the open loop)."""
    return fc.PD("hub", kp=1.0, kd=0.01, target=0.0)


@pytest.fixture(scope="module")
def controller(arm: fc.FlexModel, link: fc.FlexibleLink, servo: fc.PD) -> Any:
    return lqr.design_lqr(arm, link, sensors=("root_strain",), rate=500.0, modes=4, pd=servo,
                          effort=1e-3, floor=5.0, noise=1e-6, torque_limit=LIMIT)


def test_root_strain_gain_is_the_first_cell_curvature(link: fc.FlexibleLink) -> None:
    """Strain c·κ with κ = θ₁/ℓ; here c = 0.5 mm (the 1 mm depth in the lateral plane)."""
    gains = lqr.sensor_gains(link, ["root_strain"])
    assert gains["root_strain"]["j1"] == pytest.approx(0.5e-3 / (0.5 / 20))


def _full_loop_radius(arm: fc.FlexModel, servo: fc.PD, ctl: Any, c: np.ndarray,
                      d_u: float) -> float:
    """Spectral radius of the reduced-order controller on every mode of the linear plant
    (spillover included): plant x⁺ = A x + B u, sensor y = c x + d_u·u held, estimate and
    held torque as states."""
    m, k, d, b_hub, _, _ = lqr.plant(arm, servo)
    n = len(m)
    a = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-np.linalg.solve(m, k), -np.linalg.solve(m, d)]])
    b = np.concatenate((np.zeros(n), np.linalg.solve(m, b_hub)))
    aug = np.zeros((2 * n + 1, 2 * n + 1))
    aug[:2 * n, :2 * n], aug[:2 * n, -1] = a, b
    e = scipy.linalg.expm(aug * ctl.period)
    ad, bd = e[:2 * n, :2 * n], e[:2 * n, -1:]
    nr = ctl.A.shape[0]
    dc = 0.0 if ctl.D is None else float(ctl.D[0, 0])
    # filtered estimate x̂ₖ = (I − LC) x̂ₖ⁻ + L c xₖ + L (d_u − D) uₖ₋₁, uₖ = −K x̂ₖ
    fx, fh, fu = ctl.L @ c[None, :], np.eye(nr) - ctl.L @ ctl.C, ctl.L[:, 0] * (d_u - dc)
    ux, uh, uu = -ctl.K @ fx, -ctl.K @ fh, -ctl.K @ fu[:, None]
    loop = np.block([[ad + bd @ ux, bd @ uh, bd @ uu],
                     [ctl.A @ fx + ctl.B @ ux, ctl.A @ fh + ctl.B @ uh,
                      ctl.A @ fu[:, None] + ctl.B @ uu],
                     [ux, uh, uu]])
    return float(np.abs(np.linalg.eigvals(loop)).max())


def test_the_full_order_loop_is_stable(arm: fc.FlexModel, link: fc.FlexibleLink, servo: fc.PD,
                                       controller: Any) -> None:
    """Reduced-order controller on every mode of the linear plant (spillover included)."""
    names = lqr.plant(arm, servo)[-1]
    c = np.zeros(2 * len(names))
    c[names.index("j1")] = controller.sensor_gains["root_strain"]["j1"]
    assert _full_loop_radius(arm, servo, controller, c, 0.0) < 1.0


@pytest.fixture(scope="module")
def runs(arm: fc.FlexModel, link: fc.FlexibleLink, servo: fc.PD, controller: Any) -> dict:
    require_module("mujoco", "mujoco")
    out = {}
    for name, ctl in (("open", None), ("lqr", controller)):
        kw = {"controller": ctl, "tip_force": TAP, "actuators": [servo],
              "noise": None if ctl is None else [1e-6]}
        out[name] = (closed_loop.run_flexchain(arm, RUN, **kw),
                     closed_loop.run_mujoco(link, RUN, **kw))
    return out


def _settles_five_times_faster(closed, opened, tap_end: float, limit: float) -> None:
    """The closed loop settles within RUN/5 after the tap ends (s); the open loop is still above
    5 % of its peak at 5·t_cl, so it settles more than 5x slower; the torque within ``limit``
    (N·m)."""
    t_cl = closed_loop.settling_time(closed.times, closed.deflection, tap_end)
    assert t_cl < RUN / 5
    d = np.abs(opened.deflection)
    assert d[opened.times >= 5 * t_cl].max() > 0.05 * d.max()
    assert np.abs(closed.torque).max() <= limit + 1e-12


@pytest.mark.parametrize("sim", [0, 1], ids=["flexchain", "mujoco"])
def test_lqr_settles_the_tip_five_times_faster(runs: dict, sim: int) -> None:
    _settles_five_times_faster(runs["lqr"][sim], runs["open"][sim], TAP.switch_times[-1], LIMIT)


def test_strain_and_a_quantized_encoder_settle_the_tap_in_mujoco(link: fc.FlexibleLink,
                                                                arm: fc.FlexModel,
                                                                servo: fc.PD) -> None:
    """Root strain (noise 1e-6) and a 4096-count hub encoder, at 500 Hz. The filter is told
    the encoder is worth 1e-2 rad, so that it reads the vibration from the strain and only the
    slow hub motion from the encoder (trusting the counts makes the quantization ring)."""
    require_module("mujoco", "mujoco")
    count = 2 * np.pi / 4096                                   # rad per encoder count
    ctl = lqr.design_lqr(arm, link, sensors=("root_strain", "hub_angle"), modes=4, pd=servo,
                         effort=1e-3, floor=5.0, noise=[1e-6, 1e-2], torque_limit=LIMIT)
    run = closed_loop.run_mujoco(link, RUN, controller=ctl, tip_force=TAP, actuators=[servo],
                                 noise=[1e-6, 0.0], resolution=[0.0, count])
    assert closed_loop.settling_time(run.times, run.deflection, 0.01) < RUN / 5
    assert np.abs(run.torque).max() <= LIMIT + 1e-12


# --- a tip accelerometer ----------------------------------------------------------------------

ACC_LIMIT, ACC_NOISE = 2.0, 1e-2          # N·m; m/s², the accelerometer's noise
# The same tap, 1 ms later: its edges fall between the 500 Hz samples. A force that switches on
# or off exactly at a sample shows there as a spike of ~2000 m/s² (the tip point's own mass,
# before the high modes respond), which the observer, whose noise model has no direct path
# from the tip force to the accelerometer, reads as a large state: the runs then depend on
# which of the two simulators puts the switch on which side of the sample.
ACC_TAP = Pulse([0.0, 5.0, 0.0], 0.001, 0.01)


@pytest.fixture(scope="module")
def accel_controller(arm: fc.FlexModel, link: fc.FlexibleLink, servo: fc.PD) -> Any:
    """From the tip accelerometer alone. The observer allows for a hub torque disturbance
    (10 N·m per sample) besides the tip force: with the tip force alone, the force-to-
    acceleration path has a lightly damped zero next to the slow hub mode, and the filter
    leaves that mode unestimated (it rings at the servo's own damping)."""
    return lqr.design_lqr(arm, link, sensors=("tip_acceleration",), modes=4, pd=servo,
                          effort=1e-2, floor=5.0, noise=ACC_NOISE, torque_noise=10.0,
                          torque_limit=ACC_LIMIT)


def test_the_accelerometer_reads_the_tip_acceleration(arm: fc.FlexModel, servo: fc.PD,
                                                      accel_controller: Any) -> None:
    """C·x + D·u of the reduced model against the tip acceleration J q̈ of the nonlinear
    model's forward dynamics (ABA), at rest in a small modal shape (where D Φ η̇ = 0); D is
    the kept modes' acceleration under a torque from rest."""
    m, k, _, b_hub, _, names = lqr.plant(arm, servo)
    phi = scipy.linalg.eigh(k, m)[1][:, :4]
    eta = 1e-6 * np.array([1.0, -2.0, 0.5, 0.3])
    q = np.zeros(arm.nv)
    idx = [list(arm.joint_names).index(j) for j in names]
    q[idx] = phi @ eta
    hub = list(arm.joint_names).index("hub")
    tau = np.zeros(arm.nv)
    tau[hub] = servo.torque(0.0, q[hub], 0.0)
    qdd = arm.forward_dynamics(q, np.zeros(arm.nv), tau, gravity=False)
    j_across = arm.equations_of_motion(q, np.zeros(arm.nv), gravity=False).J_tip[1]
    ctl = accel_controller
    assert ctl.C[0, :4] @ eta == pytest.approx(j_across @ qdd, rel=1e-4)
    assert ctl.D[0, 0] == pytest.approx(j_across[idx] @ phi @ phi.T @ b_hub, rel=1e-9)


def test_the_full_order_loop_is_stable_from_the_accelerometer(arm: fc.FlexModel, servo: fc.PD,
                                                              accel_controller: Any) -> None:
    """The accelerometer on the full linear plant, a = c M⁻¹(e u − D v − K q)."""
    m, k, d, b_hub, b_tip, _ = lqr.plant(arm, servo)
    c = b_tip @ np.hstack((-np.linalg.solve(m, k), -np.linalg.solve(m, d)))
    assert _full_loop_radius(arm, servo, accel_controller, c,
                             float(b_tip @ np.linalg.solve(m, b_hub))) < 1.0


@pytest.fixture(scope="module")
def accel_runs(arm: fc.FlexModel, link: fc.FlexibleLink, servo: fc.PD,
               accel_controller: Any) -> dict:
    require_module("mujoco", "mujoco")
    out = {}
    for name, ctl in (("open", None), ("accelerometer", accel_controller)):
        kw = {"controller": ctl, "tip_force": ACC_TAP, "actuators": [servo],
              "noise": None if ctl is None else [ACC_NOISE]}
        out[name] = (closed_loop.run_flexchain(arm, RUN, **kw),
                     closed_loop.run_mujoco(link, RUN, **kw))
    return out


@pytest.mark.parametrize("sim", [0, 1], ids=["flexchain", "mujoco"])
def test_the_accelerometer_settles_the_tip_five_times_faster(accel_runs: dict,
                                                             sim: int) -> None:
    """The accelerometer read from one forward dynamics per sample in flexchain, from the MJCF
    accelerometer at the tip site in MuJoCo."""
    _settles_five_times_faster(accel_runs["accelerometer"][sim], accel_runs["open"][sim],
                               ACC_TAP.switch_times[-1], ACC_LIMIT)


def test_python_control_round_trip(arm: fc.FlexModel) -> None:
    require_module("control", "control")
    lin = arm.linearize(inputs=["hub_torque"], outputs=["tip_y", "hub_angle"], gravity=False)
    small = lin.reduce(3)
    back = pcontrol.from_control(pcontrol.to_control(small))
    assert np.allclose(back.A, small.A) and back.inputs == small.inputs
    assert back.states == small.states
    k, _, poles = pcontrol.lqr(small, np.eye(6), np.eye(1))
    assert np.all(poles.real < 0) and k.shape == (1, 6)
    kd, _, zp = pcontrol.dlqr(small, 2e-3, np.eye(6), np.eye(1))
    assert np.all(np.abs(zp) < 1) and kd.shape == (1, 6)
