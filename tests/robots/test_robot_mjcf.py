"""A spliced robot's MJCF keeps the URDF's meshes, joint limits, actuators and mimic coupling.

The Panda of example-robot-data with a flexible link 4 (its fingers: panda_finger_joint2 mimics
panda_finger_joint1), compiled by MuJoCo:

* meshes: one mesh geom per STL the URDF names (its COLLADA visuals MuJoCo cannot read);
* limits: every driven joint's MuJoCo range is the URDF's ``<limit lower upper>``;
* actuators: a motor on each driven joint with a coordinate in flexchain (the follower has
  none, as in flexchain's model, which has one coordinate for both fingers);
* mimic: pushed by a force on the leading finger, the follower moves with it. MuJoCo's equality
  is a critically damped spring of time constant τ = 2h = 0.2 ms: tracking a motion of
  acceleration a it lags by about a·τ²/(1 − d) (d ≈ 0.99, the export's impedance), 1e-6 of the
  0.2 s travel here: 1e-3 is asked; and the leader's motion is flexchain's (one coordinate,
  M = GᵀMG), to 1e-3 (flexchain's 1 ms step on a uniformly accelerated slide: round-off).
"""

from __future__ import annotations

import re
import warnings
from typing import Any

import numpy as np
import pytest

import flexchain as fc
from conftest import require_module
from flexchain.export.mjcf import mjcf_model

TUBE = fc.Beam.tube(0.4, 0.03, 0.027, youngs_modulus=70e9, density=2700.0)


@pytest.fixture(scope="module")
def panda() -> tuple[Any, fc.FlexModel, Any]:
    mujoco = require_module("mujoco", "mujoco")
    try:
        path = fc.robots.data.robot_data_path("panda")
        package = fc.robots.data.robot_data_package_dir()
    except fc.errors.RobotDataNotFoundError:
        pytest.skip("example-robot-data is not installed (pip install example-robot-data)")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")            # the tube's length is the link's span
        res = fc.splice(path, "panda_link4", fc.FlexibleLink(TUBE, segments=4))
    fm = res.load(tip_frame="panda_hand_tcp")
    m = mjcf_model(fm, timestep=1e-4, gravity=False, package_dirs=[package])
    return mujoco, fm, m


def test_meshes_limits_and_motors_are_kept(panda: tuple[Any, fc.FlexModel, Any]) -> None:
    mujoco, fm, m = panda
    text = fm.info.text
    stl = [f for f in re.findall(r'filename="([^"]+)"', text) if f.lower().endswith(".stl")]
    assert m.nmesh == len(set(stl)) and int(np.sum(m.geom_type == mujoco.mjtGeom.mjGEOM_MESH)) \
        == len(stl)
    for el in re.finditer(r'<joint name="([^"]+)" type="(?:revolute|prismatic)">(.*?)</joint>',
                          text, re.S):
        name, body = el.groups()
        if name in fm.mimic_joints or "flex" in name:
            continue
        lim = re.search(r'lower="([^"]+)" upper="([^"]+)"', body)
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        assert m.jnt_limited[jid] and np.allclose(m.jnt_range[jid],
                                                  [float(lim[1]), float(lim[2])])
    driven = [fm.joint_names[i] for i in np.flatnonzero(~fm.elastic)]
    assert sorted(m.actuator(i).name for i in range(m.nu)) == sorted(driven)


def test_the_mimic_finger_follows_its_leader_as_in_flexchain(
        panda: tuple[Any, fc.FlexModel, Any]) -> None:
    mujoco, fm, m = panda
    (follower, (leader, mult, offset)), = fm.mimic_joints.items()
    assert m.neq == 1 and m.eq_type[0] == mujoco.mjtEq.mjEQ_JOINT
    d = mujoco.MjData(m)
    q0 = fm.neutral()
    i = fm.joint_names.index(leader)
    q0[i] = 0.01                                   # mid-stroke, off both limits (0, 0.04 m)
    adr = {n: m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)]
           for n in (*fm.joint_names, follower)}
    for k, n in enumerate(fm.joint_names):
        d.qpos[adr[n]] = q0[k]
    d.qpos[adr[follower]] = mult * q0[i] + offset
    dof = m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, leader)]
    force = 0.01                                   # N on the leading finger's slide
    d.qfrc_applied[dof] = force
    mujoco.mj_step(m, d, nstep=2000)               # 0.2 s
    travel = d.qpos[adr[leader]] - q0[i]
    lag = d.qpos[adr[follower]] - (mult * d.qpos[adr[leader]] + offset)
    tau = np.zeros(fm.nv)
    tau[i] = force
    traj = fm.simulate(0.2, 1e-3, q0=q0, torque=tau, gravity=False, progress=False)
    fc_travel = traj.q[-1, i] - q0[i]
    print(f"finger travel in 0.2 s: MuJoCo {travel * 1e3:.4f} mm, flexchain "
          f"{fc_travel * 1e3:.4f} mm; follower lag {lag * 1e3:.2e} mm")
    assert travel > 1e-3
    assert abs(lag) <= 1e-3 * travel
    assert travel == pytest.approx(fc_travel, rel=1e-3)


def test_the_mjcf_text_and_the_mjspec_hold_the_same_robot(
        panda: tuple[Any, fc.FlexModel, Any]) -> None:
    from flexchain.export.mjcf import to_mjcf

    mujoco, fm, m = panda
    text = to_mjcf(fm, timestep=1e-4, gravity=False,
                   package_dirs=[fc.robots.data.robot_data_package_dir()])
    x = mujoco.MjModel.from_xml_string(text)
    assert (x.nmesh, x.ngeom, x.neq, x.nu, x.njnt) == (m.nmesh, m.ngeom, m.neq, m.nu, m.njnt)
    np.testing.assert_array_equal(x.jnt_limited, m.jnt_limited)
    np.testing.assert_allclose(x.jnt_range, m.jnt_range, rtol=0, atol=1e-15)
    np.testing.assert_allclose(x.eq_data, m.eq_data, rtol=0, atol=1e-15)
    np.testing.assert_allclose(x.eq_solref, m.eq_solref, rtol=1e-15)
