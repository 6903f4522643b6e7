"""PD actuators on real robots with a spliced flexible link, against MuJoCo on the export.

Each robot of example-robot-data (Kinova Jaco2 j2s6s200, UR5, Panda) gets a flexible tube in
place of one rigid link (:func:`flexchain.splice`) and a :class:`flexchain.PD` on every one of
its own joints, holding the gravity pose: target = the start angles, feed-forward = the
holding torque of the static equilibrium there (the beam sagged under gravity, the robot's
joints held). A 5 N push at the end effector for 50 ms then excites it; flexchain integrates
1 s at dt = 10 ms with its default integrator ("sdirk"), MuJoCo the exported model (the same actuators:
``general``, gain kp on ``ctrl`` = target, affine bias) at 1e-4 s with implicitfast.

Why MuJoCo is the reference: independent dynamics (its own composite-rigid-body and
recursive Newton-Euler code on the MJCF the exporter writes) and an integrator with a step
100x smaller that resolves every mode of these models (the table's ``mj conv`` column: its
own change when the step is halved, a fraction of the excursion).

Measured: max over the run of the end effector's distance between the two, over the largest
excursion of the end effector from its start in MuJoCo's run; steps; Pinocchio ABA calls
(counting proxy on the pinocchio module); wall time of flexchain's run against MuJoCo's same
run (1 s at 1e-4 s). Run: ``PYTHONPATH=src python benchmarks/bench_pd_robots.py``.
"""

from __future__ import annotations

import math
import sys
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

import flexchain as fc
from flexchain.analysis import Pulse
from flexchain.export import mjcf_model
from flexchain.export.mjcf import default_timestep
from flexchain.export.source import as_tree
from flexchain.robots.data import robot_data_path

sys.path.insert(0, str(Path(__file__).parent))
from bench_statics_cost import counting  # noqa: E402

TUBE = fc.Beam.tube(0.4, 0.03, 0.027, youngs_modulus=70e9, density=2700.0)
#: robot: (URDF under example-robot-data's robots/, link replaced, end-effector frame)
ROBOTS = {
    "kinova": ("kinova", "j2s6s200_link_3",
               "j2s6s200_end_effector"),
    "ur5": ("ur5", "forearm_link", "tool0"),
    "panda": ("panda", "panda_link4", "panda_hand_tcp"),
}
PUSH = (0.0, 5.0, 0.0)         # N, world axes
PUSH_START, PUSH_TIME = 0.05, 0.05
DURATION, DT = 1.0, 0.01


def robot(name: str, segments: int = 4) -> fc.FlexModel:
    path, link, ee = ROBOTS[name]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = fc.splice(robot_data_path(path), link,
                        fc.FlexibleLink(TUBE, segments=segments, damping_ratio=0.02))
        return res.load(tip_frame=ee)


def pose(fm: fc.FlexModel) -> np.ndarray:
    """A bent, non-singular start: each robot joint at ±0.4 rad, alternating, or, when that is
    not well inside its limits (the MJCF keeps them), a quarter of its range off its middle
    (a Kinova elbow's 0.33 to 5.95 rad, the Panda's fingers' 0 to 0.04 m; these models have
    one coordinate per joint, q and v indices alike)."""
    q = fm.neutral()
    lo, hi = fm.model.lowerPositionLimit, fm.model.upperPositionLimit
    for k, i in enumerate(np.flatnonzero(~fm.elastic)):
        q[i] = 0.4 * (-1) ** k
        if not lo[i] + 0.2 < q[i] < hi[i] - 0.2:
            q[i] = 0.5 * (lo[i] + hi[i]) + 0.25 * (hi[i] - lo[i]) * (-1) ** k
    return q


def holding(fm: fc.FlexModel, kp: float, kd: float) -> tuple[np.ndarray, list[fc.PD]]:
    """The gravity equilibrium from :func:`pose` and the PDs that hold it."""
    eq = fm.static_equilibrium(q0=pose(fm), gravity=True)
    q = np.asarray(eq.q)
    tau = fm.inverse_dynamics(q, np.zeros(fm.nv), np.zeros(fm.nv))
    names = fm.joint_names
    pds = [fc.PD(names[i], kp=kp, kd=kd, target=float(q[i]), feedforward=float(tau[i]))
           for i in np.flatnonzero(~fm.elastic)]
    return q, pds


def ee_positions(fm: fc.FlexModel, qs: np.ndarray) -> np.ndarray:
    fid = fm.model.getFrameId(fm.tip_frame)
    out = []
    for q in qs:
        pin.framesForwardKinematics(fm.model, fm.data, q)
        out.append(fm.data.oMf[fid].translation.copy())
    return np.array(out)


def run_flexchain(fm: fc.FlexModel, q: np.ndarray, pds: list[fc.PD], push: Any,
                  dt: float = DT, **options: Any) -> tuple[np.ndarray, Any, int, float]:
    """The end effector every DT s of flexchain's run at step ``dt`` (a divisor of DT)."""
    with counting() as counts:
        t0 = time.perf_counter()
        traj = fm.simulate(DURATION, dt, q0=q, tip_force=push, actuators=pds, progress=False,
                           record_every=int(round(DT / dt)), **options)
        wall = time.perf_counter() - t0
    return ee_positions(fm, traj.q), traj, sum(counts.values()), wall


def mujoco_step(fm: fc.FlexModel) -> float:
    """MuJoCo's step, s: 1e-4 or less, DT over a whole number, below the export's default
    (half its explicit stability limit for the springs, which MuJoCo integrates explicitly)."""
    limit = default_timestep(as_tree(fm))[0]
    return DT / math.ceil(DT / min(1e-4, limit))


def run_mujoco(fm: fc.FlexModel, q: np.ndarray, pds: list[fc.PD], push: bool,
               h: float, integrator: str = "implicitfast") -> tuple[np.ndarray, float]:
    """The end effector every DT s of MuJoCo's run of the exported model with step ``h`` s."""
    import mujoco

    m = mjcf_model(fm, timestep=h, integrator=integrator, actuators=pds)
    d = mujoco.MjData(m)
    def adr(name: str) -> int:
        return int(m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)])

    for i, name in enumerate(fm.joint_names):
        d.qpos[adr(name)] = q[i]
    for follower, (leader, mult, offset) in fm.mimic_joints.items():   # the Panda's finger
        d.qpos[adr(follower)] = mult * d.qpos[adr(leader)] + offset
    for a in pds:
        d.ctrl[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a.joint)] = a.target
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, fm.tip_frame)
    jacp = np.zeros((3, m.nv))
    every = int(round(DT / h))
    mujoco.mj_forward(m, d)
    out = [d.site_xpos[site].copy()]
    t0 = time.perf_counter()
    for n in range(int(round(DURATION / h))):
        t = n * h
        if push and PUSH_START <= t < PUSH_START + PUSH_TIME:
            mujoco.mj_jacSite(m, d, jacp, None, site)
            d.qfrc_applied[:] = jacp.T @ np.asarray(PUSH)
        else:
            d.qfrc_applied[:] = 0.0
        mujoco.mj_step(m, d)
        if (n + 1) % every == 0:
            out.append(d.site_xpos[site].copy())
    return np.array(out), time.perf_counter() - t0


def compare(name: str, kp: float, kd: float, dt: float = DT) -> dict[str, Any]:
    fm = robot(name)
    q, pds = holding(fm, kp, kd)
    push = Pulse(PUSH, PUSH_START, PUSH_TIME)
    x_fc, traj, aba, wall = run_flexchain(fm, q, pds, push, dt)
    h = mujoco_step(fm)
    x_mj, wall_mj = run_mujoco(fm, q, pds, True, h)
    x_mj2, _ = run_mujoco(fm, q, pds, True, h / 2)
    excursion = float(np.linalg.norm(x_mj - x_mj[0], axis=1).max())
    err = float(np.linalg.norm(x_fc - x_mj, axis=1).max())
    conv = float(np.linalg.norm(x_mj2 - x_mj, axis=1).max())
    hold_fc, *_ = run_flexchain(fm, q, pds, None)
    return dict(robot=name, kp=kp, kd=kd, err=err / excursion, excursion=excursion,
                conv=conv / excursion, hold=float(np.linalg.norm(hold_fc - hold_fc[0],
                                                                 axis=1).max()),
                steps=traj.info.steps, aba=aba, wall=wall, wall_mj=wall_mj, mj_dt=h)


def callback(name: str, kp: float, kd: float) -> str:
    """The same PD law as a torque callback (sampled once per step and held): how it ends."""
    fm = robot(name)
    q, pds = holding(fm, kp, kd)
    driven = np.flatnonzero(~fm.elastic)
    target = np.array([a.target for a in pds])
    ff = np.array([a.feedforward for a in pds])

    def law(t: float, qq: np.ndarray, vv: np.ndarray) -> np.ndarray:
        return ff + kp * (target - qq[driven]) - kd * vv[driven]

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            traj = fm.simulate(DURATION, DT, q0=q, torque=law, progress=False,
                               tip_force=Pulse(PUSH, PUSH_START, PUSH_TIME))
    except fc.errors.SimulationError as exc:
        return f"SimulationError at t = {1e3 * exc.time:.3g} ms"
    moved = float(np.abs(traj.q - q).max())
    return f"ran, max |q - q0| = {moved:.3g} rad"


def main() -> None:
    warnings.simplefilter("ignore", fc.errors.UnresolvedModeWarning)
    print(f"{'robot':7} {'kp':>6} {'kd':>5} {'err/exc':>8} {'exc mm':>7} {'mj conv':>8} "
          f"{'hold um':>8} {'steps':>6} {'pin':>6} {'wall s':>7} {'vs MuJoCo':>9} {'mj dt':>7}")
    for name in ROBOTS:
        for kp, kd in ((10.0, 0.5), (100.0, 5.0), (1000.0, 10.0)):
            r = compare(name, kp, kd)
            print(f"{r['robot']:7} {r['kp']:6g} {r['kd']:5g} {r['err']:8.2%} "
                  f"{1e3 * r['excursion']:7.3f} {r['conv']:8.2%} {1e6 * r['hold']:8.3f} "
                  f"{r['steps']:6d} {r['aba']:6d} {r['wall']:7.3f} "
                  f"{r['wall'] / r['wall_mj']:8.2f}x {r['mj_dt']:7.1e}", flush=True)
    print("\nkp = 1000, kd = 10: err/exc against flexchain's step:")
    for name in ROBOTS:
        errs = [compare(name, 1000.0, 10.0, dt)["err"] for dt in (DT, DT / 2, DT / 4)]
        print(f"  {name:7} dt 10 / 5 / 2.5 ms: " + " / ".join(f"{e:.2%}" for e in errs),
              flush=True)
    print("\nthe same law as a held torque callback, dt = 10 ms:")
    for name in ROBOTS:
        for kp, kd in ((10.0, 0.5), (100.0, 5.0), (1000.0, 10.0)):
            print(f"  {name:7} kp {kp:6g} kd {kd:5g}: {callback(name, kp, kd)}", flush=True)
    print("\n90 deg hub slew of the lateral strip (N = 10), PD with a cycloid target, 2 s;"
          " MuJoCo RK4:")
    print(f"{'kp':>6} {'kd':>5} {'dt':>8} {'steps':>6} {'pin':>6} {'track mrad':>10} "
          f"{'track err':>9} {'ring mm':>8} {'ring err':>8} {'mj conv':>8} {'vs MuJoCo':>9}")
    for kp, kd in ((20.0, 1.0), (100.0, 3.0)):
        for dt in (None, 0.01):
            r = slew(10, kp, kd, dt)
            print(f"{kp:6g} {kd:5g} {'default' if dt is None else f'{dt:g}':>8} "
                  f"{r['steps']:6d} {r['aba']:6d} {1e3 * r['track']:10.3f} "
                  f"{r['track_err']:9.2%} {1e3 * r['residual']:8.3f} {r['residual_err']:8.2%} "
                  f"{r['mj_conv']:8.2%} {r['wall'] / r['wall_mj']:8.2f}x", flush=True)



# -- a 90° hub slew tracked by the PD --------------------------------------------------------------
SLEW_TIME, SLEW_RUN = 1.0, 2.0


def slew_target(t: float) -> tuple[float, float]:
    """A 90° rest-to-rest cycloid over SLEW_TIME: angle (rad) and velocity (rad/s)."""
    s = min(max(t / SLEW_TIME, 0.0), 1.0)
    angle = 0.5 * math.pi * (s - math.sin(2.0 * math.pi * s) / (2.0 * math.pi))
    speed = (0.5 * math.pi * (1.0 - math.cos(2.0 * math.pi * s)) / SLEW_TIME
             if t < SLEW_TIME else 0.0)
    return angle, speed


def slew_mujoco(fm: fc.FlexModel, pd: fc.PD, kd: float, times: np.ndarray, h: float,
                integrator: str) -> tuple[np.ndarray, float, float]:
    """MuJoCo's run of the slew at ``times`` (s): q at each, wall time, the step (s; ``h`` or
    the export's default if smaller). The target is set at each step's midpoint (the value a
    step holds, second order in h)."""
    import mujoco

    m = mjcf_model(fm, gravity=False, actuators=[pd], integrator=integrator)
    h = min(h, m.opt.timestep)
    m.opt.timestep = h
    d = mujoco.MjData(m)
    act = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, "hub")
    adr = [m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)]
           for n in fm.joint_names]
    ts, qs = [0.0], [d.qpos[adr].copy()]
    t0 = time.perf_counter()
    for n in range(int(math.ceil(times[-1] / h)) + 1):
        angle, speed = slew_target((n + 0.5) * h)
        d.ctrl[act] = angle
        m.actuator_biasprm[act, 0] = kd * speed
        mujoco.mj_step(m, d)
        ts.append((n + 1) * h)
        qs.append(d.qpos[adr].copy())
    wall = time.perf_counter() - t0
    qa = np.array(qs)       # linear interpolation to the samples: an O(h²) error
    return np.column_stack([np.interp(times, ts, qa[:, i]) for i in range(fm.nv)]), wall, h


def slew(segments: int = 10, kp: float = 20.0, kd: float = 1.0, dt: float | None = None,
         integrator: str = "RK4") -> dict[str, Any]:
    """The lateral hub link (benchmarks/dynamics_grid.py) slewed 90° by a PD on its hub:
    tracking error q_hub − q* over the slew and the tip's lateral deflection after it, flexchain
    (implicit, default dt: the first period over 60) against MuJoCo (its export's step)."""
    from dynamics_grid import lateral_link

    fm = fc.build(lateral_link(segments))
    pd = fc.PD("hub", kp=kp, kd=kd, target=lambda t: slew_target(t)[0],
               velocity=lambda t: slew_target(t)[1])
    with counting() as counts:
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", fc.errors.UnresolvedModeWarning)
            traj = fm.simulate(SLEW_RUN, dt, actuators=[pd], gravity=False, progress=False)
        wall = time.perf_counter() - t0
    times = traj.times
    target = np.array([slew_target(t)[0] for t in times])

    def deflection(qs: np.ndarray) -> np.ndarray:
        """The tip's distance off the hub's rigid line, m (signed, in the plane)."""
        out = []
        fid = fm.model.getFrameId(fm.tip_frame)
        for q in qs:
            pin.framesForwardKinematics(fm.model, fm.data, q)
            p = fm.data.oMf[fid].translation
            out.append(-math.sin(q[0]) * p[0] + math.cos(q[0]) * p[1])
        return np.array(out)

    q_mj_a, wall_mj, h = slew_mujoco(fm, pd, kd, times, 1e-4, integrator)
    q_mj2, _, _ = slew_mujoco(fm, pd, kd, times, 5e-5, integrator)
    during = times <= SLEW_TIME
    after = times >= SLEW_TIME
    e_fc, e_mj = traj.q[:, 0] - target, q_mj_a[:, 0] - target
    w_fc, w_mj = deflection(traj.q), deflection(q_mj_a)
    return dict(segments=segments, kp=kp, kd=kd, steps=traj.info.steps, aba=sum(counts.values()),
                track=float(np.abs(e_mj[during]).max()),
                track_err=float(np.abs(e_fc - e_mj)[during].max() / np.abs(e_mj[during]).max()),
                residual=float(np.abs(w_mj[after]).max()),
                residual_err=float(np.abs(w_fc - w_mj)[after].max() / np.abs(w_mj[after]).max()),
                mj_conv=float(max(np.abs(q_mj2[:, 0] - q_mj_a[:, 0])[during].max()
                                  / np.abs(e_mj[during]).max(),
                                  np.abs(deflection(q_mj2) - w_mj)[after].max()
                                  / np.abs(w_mj[after]).max())),
                wall=wall, wall_mj=wall_mj, mj_dt=h)


if __name__ == "__main__":
    main()
