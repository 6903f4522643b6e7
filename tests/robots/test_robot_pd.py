"""PD actuators on real robots: a UR5 (its forearm) and a Kinova Jaco2 (its upper arm) with a
link spliced into a flexible tube, every one of their joints held by a PD at the gravity pose,
pushed at the tool by 5 N for 50 ms.

flexchain: the implicit step at dt = 10 ms. Reference: MuJoCo on the exported model (the same
actuators, ``ctrl`` = the targets) at the export's step (below 1e-4 s: half the explicit limit
of the springs, which MuJoCo integrates explicitly), an independent model and integrator at a
step 300-1000x smaller, whose own change from halving it is below 0.01 % of the excursion.
Agreement of the tool's path: 2 % of its largest excursion (measured 0.07 % on the UR5 at
kp = 100, 0.45 % on the Kinova at kp = 10; the full table over three robots and kp 10-1000 is
benchmarks/bench_pd_robots.py's).
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

import flexchain as fc
import mujoco_reference
from conftest import require_module
from flexchain.analysis import Pulse
from flexchain.export.mjcf import default_timestep, mjcf_model
from flexchain.export.source import as_tree

TUBE = fc.Beam.tube(0.4, 0.03, 0.027, youngs_modulus=70e9, density=2700.0)
PUSH, START, LENGTH, DT, DURATION = (0.0, 5.0, 0.0), 0.05, 0.05, 0.01, 1.0


def _robot(name: str, link: str, tool: str) -> fc.FlexModel:
    try:
        path = fc.robots.data.robot_data_path(name)
    except fc.errors.RobotDataNotFoundError:
        pytest.skip("example-robot-data is not installed (pip install example-robot-data)")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")            # the tube's length is the link's span
        res = fc.splice(path, link, fc.FlexibleLink(TUBE, segments=4, damping_ratio=0.02))
    return res.load(tip_frame=tool)


def _holding(fm: fc.FlexModel, kp: float, kd: float) -> tuple[np.ndarray, list[fc.PD]]:
    q = fm.neutral()
    lo, hi = fm.model.lowerPositionLimit, fm.model.upperPositionLimit
    for k, i in enumerate(np.flatnonzero(~fm.elastic)):   # inside the limits MuJoCo enforces
        q[i] = 0.4 * (-1) ** k
        if not lo[i] + 0.2 < q[i] < hi[i] - 0.2:          # a Kinova elbow's 0.33 to 5.95 rad
            q[i] = 0.5 * (lo[i] + hi[i]) + 0.25 * (hi[i] - lo[i]) * (-1) ** k
    q = np.asarray(fm.static_equilibrium(q0=q, gravity=True).q)
    tau = fm.inverse_dynamics(q, np.zeros(fm.nv), np.zeros(fm.nv))
    return q, [fc.PD(fm.joint_names[i], kp=kp, kd=kd, target=float(q[i]),
                     feedforward=float(tau[i])) for i in np.flatnonzero(~fm.elastic)]


def _tool(fm: fc.FlexModel, qs: np.ndarray) -> np.ndarray:
    fid = fm.model.getFrameId(fm.tip_frame)
    out = []
    for q in qs:
        pin.framesForwardKinematics(fm.model, fm.data, q)
        out.append(fm.data.oMf[fid].translation.copy())
    return np.array(out)


@pytest.mark.parametrize("name,link,tool,kp,kd", [
    ("ur5", "forearm_link", "tool0", 100.0, 5.0),
    ("kinova", "j2s6s200_link_3", "j2s6s200_end_effector", 10.0, 0.5)])
def test_a_pd_held_robot_holds_its_pose_and_takes_a_push_as_mujoco(
        name: str, link: str, tool: str, kp: float, kd: float) -> None:
    mujoco: Any = require_module("mujoco", "mujoco")
    fm = _robot(name, link, tool)
    q, pds = _holding(fm, kp, kd)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fc.errors.UnresolvedModeWarning)
        still = fm.simulate(DURATION, DT, q0=q, actuators=pds, progress=False)
        pushed = fm.simulate(DURATION, DT, q0=q, actuators=pds, progress=False,
                             tip_force=Pulse(PUSH, START, LENGTH))
    x_still = _tool(fm, still.q)
    assert np.linalg.norm(x_still - x_still[0], axis=1).max() < 1e-9        # holds it
    x_fc = _tool(fm, pushed.q)

    h = DT / math.ceil(DT / min(1e-4, default_timestep(as_tree(fm))[0]))
    m = mjcf_model(fm, timestep=h, actuators=pds)
    d = mujoco_reference.held_state(mujoco, m, fm.joint_names, q, pds)
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, fm.tip_frame)
    jacp = np.zeros((3, m.nv))
    mujoco.mj_forward(m, d)
    x_mj = [d.site_xpos[site].copy()]
    every = int(round(DT / h))
    for n in range(int(round(DURATION / h))):
        d.qfrc_applied[:] = 0.0
        if START <= n * h < START + LENGTH:       # the dead load at the moving tool point
            mujoco.mj_jacSite(m, d, jacp, None, site)
            d.qfrc_applied[:] = jacp.T @ np.asarray(PUSH)
        mujoco.mj_step(m, d)
        if (n + 1) % every == 0:
            x_mj.append(d.site_xpos[site].copy())
    x_ref = np.array(x_mj)
    excursion = np.linalg.norm(x_ref - x_ref[0], axis=1).max()
    assert excursion > 1e-3                                   # 7 mm, 11 mm
    assert np.linalg.norm(x_fc - x_ref, axis=1).max() <= 0.02 * excursion


def test_a_robot_held_at_its_gravity_pose_is_not_a_rough_start() -> None:
    # held by PDs whose feed-forward is the holding torque, the start is an equilibrium up to
    # the static solve's tolerance: its residual's modal energy is no start to warn about
    fm = _robot("ur5", "forearm_link", "tool0")
    q, pds = _holding(fm, 100.0, 5.0)
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        fm.simulate(0.05, DT, q0=q, actuators=pds, progress=False)
    assert not [w for w in seen if "the start puts" in str(w.message)]
    kinked = q.copy()
    kinked[np.flatnonzero(fm.elastic)[-1]] += 0.01        # the same start, its last joint kinked
    with pytest.warns(fc.errors.UnresolvedModeWarning, match="the start puts"):
        fm.simulate(0.05, DT, q0=kinked, actuators=pds, progress=False)
