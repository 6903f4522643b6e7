"""LQR with a Kalman observer from a root strain gauge, run as a discrete controller on the
nonlinear model and in MuJoCo; python-control conversion."""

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


def test_the_full_order_loop_is_stable(arm: fc.FlexModel, link: fc.FlexibleLink, servo: fc.PD,
                                       controller: Any) -> None:
    """Reduced-order controller on every mode of the linear plant (spillover included)."""
    m, k, d, b_hub, _, names = lqr.plant(arm, servo)
    n = len(m)
    a = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-np.linalg.solve(m, k), -np.linalg.solve(m, d)]])
    b = np.concatenate((np.zeros(n), np.linalg.solve(m, b_hub)))
    c = np.zeros(2 * n)
    c[names.index("j1")] = controller.sensor_gains["root_strain"]["j1"]
    aug = np.zeros((2 * n + 1, 2 * n + 1))
    aug[:2 * n, :2 * n], aug[:2 * n, -1] = a, b
    e = scipy.linalg.expm(aug * controller.period)
    ad, bd = e[:2 * n, :2 * n], e[:2 * n, -1:]
    ctl = controller
    nr = ctl.A.shape[0]
    ux = -ctl.K @ ctl.L @ c[None, :]
    um = -ctl.K @ (np.eye(nr) - ctl.L @ ctl.C)
    loop = np.block([[ad + bd @ ux, bd @ um],
                     [ctl.A @ ctl.L @ c[None, :] + ctl.B @ ux,
                      ctl.A @ (np.eye(nr) - ctl.L @ ctl.C) + ctl.B @ um]])
    assert np.abs(np.linalg.eigvals(loop)).max() < 1.0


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


@pytest.mark.parametrize("sim", [0, 1], ids=["flexchain", "mujoco"])
def test_lqr_settles_the_tip_five_times_faster(runs: dict, sim: int) -> None:
    closed, opened = runs["lqr"][sim], runs["open"][sim]
    t_cl = closed_loop.settling_time(closed.times, closed.deflection, TAP.switch_times[-1])
    assert t_cl < RUN / 5
    # the open loop is still above 5 % of its peak at 5·t_cl: it settles more than 5x slower
    d = np.abs(opened.deflection)
    assert d[opened.times >= 5 * t_cl].max() > 0.05 * d.max()
    assert np.abs(closed.torque).max() <= LIMIT + 1e-12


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
