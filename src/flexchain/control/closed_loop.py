"""Runs of a link under open-loop profiles and discrete controllers, in flexchain and in MuJoCo
(SI units), and the measures of the vibration they leave.

A discrete controller (:class:`flexchain.control.lqr.DiscreteController` or anything with its
``period``, ``sensors``, ``reset()`` and ``update(y) -> u``) is sampled every ``period`` s and its
hub torque (N·m) held in between (zero-order hold). In flexchain the hold is the torque callback:
the fixed step divides the period, so that every sample time is a step boundary, and the first
call in a sample period reads the state at that boundary (the step passes qₙ + c·vₙ at tₙ + c,
undone here). In MuJoCo the time step is shortened to divide the period and the controller runs
between ``mj_step`` calls. Open-loop inputs (a :class:`~flexchain.analysis.Schedule` torque, a
tip force pulse) run the same way in both.

The MuJoCo model is :func:`flexchain.to_mjcf`'s export of the same link (its hub ``motor``, or
the PD actuators given); a tip force is applied at the tip site through ``mj_applyFT``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from flexchain.errors import SpecError
from flexchain.optional import require
from flexchain.validation import positive

__all__ = ["Run", "Sampler", "run_flexchain", "run_mujoco", "tip_deflection",
           "residual_vibration", "settling_time"]


@dataclass(frozen=True)
class Run:
    """A run's record: ``times`` (s), joint angles ``q`` (rad, columns ``joints``), ``tip``
    positions (m, world), hub ``torque`` of the controller (N·m; zeros without one) and, from
    MuJoCo, the ``acceleration`` an accelerometer at the tip site reads (m/s², site axes,
    gravity-free runs; None from flexchain)."""

    times: np.ndarray
    q: np.ndarray
    tip: np.ndarray
    torque: np.ndarray
    joints: tuple[str, ...]
    acceleration: np.ndarray | None = None

    @property
    def deflection(self) -> np.ndarray:
        """Tip displacement across the beam in the hub's rotating frame, m."""
        return tip_deflection(self.q[:, 0], self.tip)


def tip_deflection(hub_angle: np.ndarray, tip: np.ndarray, axis: str = "z") -> np.ndarray:
    """Tip displacement (m) across the beam in the frame turning with the hub (``hub_angle``,
    rad, about world ``axis``), from world tip positions ``tip`` (n, 3) m."""
    th = np.asarray(hub_angle, dtype=float)
    p = np.asarray(tip, dtype=float)
    if axis == "z":
        return -np.sin(th) * p[:, 0] + np.cos(th) * p[:, 1]
    if axis == "y":
        return np.sin(th) * p[:, 0] + np.cos(th) * p[:, 2]
    raise SpecError("axis", axis, "'z' (lateral link) or 'y' (vertical link)")


def residual_vibration(times: np.ndarray, signal: np.ndarray, after: float) -> float:
    """Half the peak-to-peak of ``signal`` for ``times`` >= ``after`` (s): its amplitude."""
    sel = np.asarray(times) >= after
    if sel.sum() < 2:
        raise SpecError("after", after, "a time before the run's last samples, s")
    x = np.asarray(signal)[sel]
    return float(0.5 * (x.max() - x.min()))


def settling_time(times: np.ndarray, signal: np.ndarray, start: float,
                  fraction: float = 0.05) -> float:
    """Time (s, from ``start``) after which |signal| stays below ``fraction`` of its largest
    |value| after ``start``; ``inf`` if it is still above at the run's end."""
    t = np.asarray(times)
    x = np.abs(np.asarray(signal))[t >= start]
    t = t[t >= start]
    above = np.flatnonzero(x > fraction * x.max())
    if above.size == 0:
        return 0.0
    if above[-1] == x.size - 1:
        return math.inf
    return float(t[above[-1] + 1] - start)


class Sampler:
    """The zero-order hold of a discrete controller over a plant's joint angles.

    ``rows`` (n_sensors, n_joints) maps the joint angles (rad) to the controller's sensors;
    ``reading(t, q, v, u)``, if given, returns the sensors that are not functions of the angles
    (the tip accelerometer's, m/s², zero in the other rows) at time ``t`` (s), angles ``q``
    (rad), velocities ``v`` (rad/s) under the held torque ``u`` (N·m), added to ``rows @ q``;
    ``noise`` (one standard deviation per sensor, their units) and ``resolution`` (quantization
    step per sensor, 0 for none) model the measurement; ``limit`` clips the torque, N·m.
    """

    def __init__(self, controller: Any, rows: np.ndarray, noise: Sequence[float] | None = None,
                 resolution: Sequence[float] | None = None, seed: int = 0,
                 reading: Callable[[float, np.ndarray, np.ndarray, float], np.ndarray]
                 | None = None) -> None:
        self.controller = controller
        self.period = positive("controller.period", controller.period)
        self.rows = np.atleast_2d(np.asarray(rows, dtype=float))
        ns = self.rows.shape[0]
        self.noise = np.zeros(ns) if noise is None else np.broadcast_to(
            np.asarray(noise, dtype=float), (ns,))
        self.resolution = np.zeros(ns) if resolution is None else np.broadcast_to(
            np.asarray(resolution, dtype=float), (ns,))
        self.reading = reading
        self.rng = np.random.default_rng(seed)
        self.k = -1
        self.u = 0.0
        self.log: list[tuple[float, float]] = []
        controller.reset()

    def measure(self, q: np.ndarray, extra: np.ndarray | float = 0.0) -> np.ndarray:
        y = self.rows @ q + extra + self.noise * self.rng.standard_normal(self.rows.shape[0])
        res = self.resolution
        return np.where(res > 0, np.round(y / np.where(res > 0, res, 1.0)) * res, y)

    def due(self, t: float) -> bool:
        """Whether time ``t`` (s) starts a new sample period."""
        return int(math.floor(t / self.period + 1e-9)) > self.k

    def at(self, t: float, q: np.ndarray, v: np.ndarray | None = None,
           extra: np.ndarray | float | None = None) -> float:
        """The held torque at time ``t`` (s), updating at a new sample time with angles ``q``
        (rad), velocities ``v`` (rad/s) and the non-angle readings ``extra`` (default from
        ``reading``)."""
        k = int(math.floor(t / self.period + 1e-9))
        if k > self.k:
            self.k = k
            if extra is None:
                extra = (0.0 if self.reading is None or v is None
                         else self.reading(t, q, v, self.u))
            self.u = float(np.asarray(self.controller.update(self.measure(q, extra)))
                           .reshape(-1)[0])
            self.log.append((k * self.period, self.u))
        return self.u

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> float:
        k = int(math.floor(t / self.period + 1e-9))
        if k > self.k:                         # undo the step's predictor q + c·v at t = tₖ + c
            q = q - (t - k * self.period) * v
            t = k * self.period
        return self.at(t, q, v)


def _rows(controller: Any, joints: Sequence[str]) -> np.ndarray:
    """Sensor rows over ``joints`` from the controller's ``sensor_gains`` {sensor: {joint: g}}."""
    gains = controller.sensor_gains
    rows = np.zeros((len(gains), len(joints)))
    for i, (name, per_joint) in enumerate(gains.items()):
        for joint, g in per_joint.items():
            if joint not in joints:
                raise SpecError("sensor", name, f"a sensor on the plant's joints ({joint!r} "
                                "is not one)")
            rows[i, list(joints).index(joint)] = g
    return rows


def _across(source: Any) -> int:
    """Index of the axis across the beam in its bending plane: 1 (y, lateral), 2 (z)."""
    links = getattr(getattr(source, "info", None), "links", None)
    link = links[0] if links else source
    return 1 if getattr(link, "plane", "vertical") == "lateral" else 2


def _tip_reading(model: Any, controller: Any, torque: Any, tip_force: Any,
                 actuators: Any) -> Callable[[float, np.ndarray, np.ndarray, float], np.ndarray]:
    """The controller's readings that are not functions of the angles, from the model: the tip
    accelerometer (m/s², tip frame axes, across the beam), by one forward dynamics (ABA) at the
    sample state under the held inputs and the classical acceleration of the tip frame."""
    import pinocchio as pin

    names = list(controller.sensor_gains)
    row = names.index("tip_acceleration")
    axis = _across(model)
    joints = list(model.joint_names)
    hub = np.flatnonzero(~np.asarray(model.elastic))
    pds = list(model.actuators if actuators is None else actuators)
    data = model.model.createData()

    def reading(t: float, q: np.ndarray, v: np.ndarray, u: float) -> np.ndarray:
        tau = np.zeros(len(joints))
        base = 0.0 if torque is None else (torque(t, q, v) if callable(torque) else torque)
        tau[hub] += u + np.asarray(base, dtype=float)
        for pd in pds:
            j = joints.index(pd.joint)
            tau[j] += pd.torque(t, float(q[j]), float(v[j]))
        f = None if tip_force is None else (tip_force(t, q, v) if callable(tip_force)
                                            else tip_force)
        a = model.forward_dynamics(q, v, tau, tip_force=f, gravity=False)
        pin.forwardKinematics(model.model, data, q, v, a)
        acc = pin.getFrameClassicalAcceleration(model.model, data, model.tip_frame_id,
                                                pin.ReferenceFrame.LOCAL).linear
        out = np.zeros(len(names))
        out[row] = acc[axis]
        return out

    return reading


def _pushes(tip_force: Any, t: float, span: float) -> bool:
    """Whether ``tip_force`` acts over [t, t + span] s (a Schedule that is zero at t and does not
    switch inside does not)."""
    if tip_force is None:
        return False
    if not (callable(tip_force) and hasattr(tip_force, "switch_times")):
        return True
    sw = np.asarray(tip_force.switch_times)
    inside = bool(np.any((sw > t) & (sw < t + span)))
    return inside or bool(np.any(np.asarray(tip_force(t, None, None)) != 0.0))


def run_flexchain(model: Any, duration: float, *, controller: Any = None, torque: Any = None,
                  tip_force: Any = None, actuators: Any = None, dt: float | None = None,
                  noise: Sequence[float] | None = None,
                  resolution: Sequence[float] | None = None, seed: int = 0) -> Run:
    """Run a :class:`~flexchain.FlexModel` for ``duration`` s (no gravity) under an open-loop hub
    ``torque`` (N·m, a Schedule or f(t, q, v)), a ``tip_force`` (N), PD ``actuators`` and a
    discrete ``controller`` sampled with a zero-order hold (its torque adds to ``torque``).

    ``dt`` (s) defaults to the first free-hub period over 60 (the simulator's default), shortened
    to divide the controller period.
    """
    joints = tuple(model.joint_names)
    sampler = None
    if controller is not None:
        reading = (_tip_reading(model, controller, torque, tip_force, actuators)
                   if "tip_acceleration" in controller.sensor_gains else None)
        sampler = Sampler(controller, _rows(controller, joints), noise, resolution, seed,
                          reading)
        per = sampler.period
        if dt is None:                 # the simulator's own default: the first period / 60
            f = model.natural_frequencies(2, actuated="free")
            f = f[f > 1e-6]
            dt = 1.0 / (60.0 * float(f[0])) if f.size else per
        step = min(positive("dt", dt), per)
        dt = per / math.ceil(per / step - 1e-9)
    total: Any = torque
    if sampler is not None:
        base = torque

        def total(t: float, q: np.ndarray, v: np.ndarray) -> Any:
            u = sampler(t, q, v)
            if base is None:
                return u
            return (base(t, q, v) if callable(base) else base) + u

    traj = model.simulate(duration, dt=dt, torque=total, tip_force=tip_force, gravity=False,
                          progress=False, actuators=actuators)
    u = np.zeros(len(traj.times))
    if sampler is not None and sampler.log:
        ts, us = np.array(sampler.log).T
        idx = np.clip(np.searchsorted(ts, traj.times - 1e-12, side="right") - 1, 0, None)
        u = us[idx]
    return Run(np.asarray(traj.times), np.asarray(traj.q), np.asarray(traj.tip_positions), u,
               joints)


def _drive(d: Any, loads: np.ndarray, hub_dof: int, u: float, applied: bool) -> None:
    """Set the hub torque ``u`` (N·m) in MuJoCo's data: as an applied force on the hub's dof
    over the other ``loads`` (with PD actuators or no motor), else as the motor's control."""
    d.qfrc_applied[:] = loads
    if applied:
        d.qfrc_applied[hub_dof] += u
    else:
        d.ctrl[0] = u


def run_mujoco(source: Any, duration: float, *, controller: Any = None, torque: Any = None,
               tip_force: Any = None, actuators: Any = (), sample: float = 1e-3,
               noise: Sequence[float] | None = None,
               resolution: Sequence[float] | None = None, seed: int = 0,
               timestep: float | None = None) -> Run:
    """The same run as :func:`run_flexchain` in MuJoCo, on :func:`flexchain.to_mjcf`'s export of
    ``source`` (a link or model) without gravity, recorded every ``sample`` s.

    A PD actuator's target (a function of time) is set in ``ctrl`` before each step. The time
    step (default the export's) is shortened to divide ``sample`` and the controller period.
    """
    mujoco = require("mujoco", "run_mujoco", "mujoco")
    from flexchain.export.mjcf import to_mjcf

    xml = to_mjcf(source, gravity=False, actuators=actuators, timestep=timestep)
    site_name = xml.split("<site name=\"", 1)[1].split("\"", 1)[0]
    xml = xml.replace("</mujoco>", f'<sensor><accelerometer site="{site_name}"/></sensor>'
                      "</mujoco>")
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    joints = tuple(m.joint(i).name for i in range(m.njnt))
    adr = np.array([m.joint(i).qposadr[0] for i in range(m.njnt)])
    hub_dof = int(m.joint(0).dofadr[0])
    if (controller is not None or torque is not None) and m.nu == 0:
        raise SpecError("source", getattr(source, "name_prefix", source),
                        "a link with a driven hub (a controller or torque drives the hub)")
    sample = positive("sample", sample)
    sampler = None
    if controller is not None:
        sampler = Sampler(controller, _rows(controller, joints), noise, resolution, seed)
        sample = sampler.period / math.ceil(sampler.period / sample - 1e-9)
    row = (list(controller.sensor_gains).index("tip_acceleration") if controller is not None
           and "tip_acceleration" in controller.sensor_gains else None)
    axis = _across(source)
    h = m.opt.timestep
    sub = max(1, math.ceil(sample / h - 1e-9))
    m.opt.timestep = sample / sub
    site = m.site(0)
    body = int(site.bodyid[0])
    pds = list(actuators or ())
    n_out = int(round(duration / sample)) + 1
    times = np.arange(n_out) * sample
    qs = np.empty((n_out, len(joints)))
    tips = np.empty((n_out, 3))
    us = np.zeros(n_out)
    acc = np.empty((n_out, 3))
    zero3 = np.zeros(3)
    quiet = sampler is None and torque is None and not pds
    applied = bool(pds) or m.nu == 0        # the hub torque as an applied force, else ctrl
    for i in range(n_out):
        mujoco.mj_forward(m, d)
        acc[i] = d.sensordata[:3]
        qs[i] = d.qpos[adr]
        tips[i] = d.site_xpos[site.id]
        if i == n_out - 1:
            break
        if quiet and not _pushes(tip_force, d.time, sample):
            d.qfrc_applied[:] = 0.0
            mujoco.mj_step(m, d, nstep=sub)        # no input over this sample: step in C
            continue
        for _ in range(sub):
            t = d.time
            q = d.qpos[adr]
            for j, pd in enumerate(pds):
                target, velocity, ff = pd.setpoint(t)
                d.ctrl[j] = target
                m.actuator_biasprm[j, 0] = pd.kd * velocity + ff
            d.qfrc_applied[:] = 0.0
            if tip_force is not None:
                f = np.asarray(tip_force(t, q, d.qvel) if callable(tip_force) else tip_force,
                               dtype=float)
                if f.any():
                    mujoco.mj_kinematics(m, d)
                    mujoco.mj_applyFT(m, d, f, zero3, d.site_xpos[site.id].copy(), body,
                                      d.qfrc_applied)
            loads = d.qfrc_applied.copy()
            base = 0.0 if torque is None else float(
                np.asarray(torque(t, q, d.qvel) if callable(torque) else torque))
            extra = None
            if sampler is not None and row is not None and sampler.due(t):
                _drive(d, loads, hub_dof, sampler.u + base, applied)
                mujoco.mj_forward(m, d)            # the accelerometer under the held torque
                extra = np.zeros(len(controller.sensor_gains))
                extra[row] = d.sensordata[axis]
            u = base + (0.0 if sampler is None else sampler.at(t, q, extra=extra))
            _drive(d, loads, hub_dof, u, applied)
            mujoco.mj_step(m, d)
        us[i + 1] = u
    return Run(times, qs, tips, us, joints, acc)
