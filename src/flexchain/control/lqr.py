"""LQR with a Kalman observer on the modally reduced model of a hub link, as a discrete-time
controller (SI units).

The plant is the link's linear model about the straight shape (no gravity), with the hub's own
PD servo (:class:`~flexchain.PD`, if any) closed in the second-order form:
M q̈ + (D + kd·e eᵀ) q̇ + (K + kp·e eᵀ) q = e·u + Jᵀf, e the hub coordinate, u the controller's
added hub torque (N·m), f a tip force (N, the disturbance). It is truncated to its first
``modes`` undamped modes (mass-normalized: η̈ + Φᵀ D Φ η̇ + Ω² η = Φᵀ(e u + Jᵀ f)), discretized
with a zero-order hold at ``rate`` (Hz), and

- the state feedback u = −K x̂ minimizes Σ (xᵀ Q x + R u²) with Q = diag(Ω², 1) (twice the
  modal energy, J) and R = ``effort`` (J/(N·m)²), from the discrete Riccati equation;
- the observer is the current-estimate Kalman filter for a white tip force of standard
  deviation ``disturbance`` (N), an optional white hub torque ``torque_noise`` (N·m) and white
  sensor noise ``noise`` (each sensor's unit):
  x̂ₖ = x̂ₖ⁻ + L(yₖ − C x̂ₖ⁻ − D uₖ₋₁), x̂ₖ₊₁⁻ = A x̂ₖ + B uₖ (D: see below);
- the torque is clipped to ±``torque_limit`` N·m, and the observer is fed the clipped torque.

Sensors, linear in the joint angles: ``"root_strain"`` (surface strain at the first elastic
joint, c·θ₁/ℓ with c the half depth across the bending plane and ℓ the joint spacing: the
curvature of the first cell), ``"hub_angle"`` (rad; quantize it in the run for an encoder).
And ``"tip_acceleration"`` (m/s², an accelerometer at the tip reading across the beam in its
bending plane), which is not a function of the angles alone: from the second-order form,
a = c q̈ = c M⁻¹(e u − D q̇ − K q) with c the tip Jacobian's row across the beam, so on the
reduced model y = C x + D u with C = [−cΦΩ², −cΦ(ΦᵀDΦ)] and D = cΦΦᵀe. The reading at a
sample is taken before the new torque, with the torque held over the past period:
yₖ = C xₖ + D uₖ₋₁.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg

from flexchain.description.actuator import PD
from flexchain.description.link import FlexibleLink
from flexchain.description.section import Circular, Rectangular, Tube
from flexchain.errors import FlexchainError, SpecError
from flexchain.validation import positive, positive_int

__all__ = ["DiscreteController", "design_lqr", "sensor_gains", "SENSORS", "plant"]

#: Sensors a controller can read.
SENSORS = ("root_strain", "hub_angle", "tip_acceleration")


def _is_numbers(value: Any) -> bool:
    """Whether ``value`` is a real number or a flat sequence of them."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return False
    return arr.ndim <= 1 and not isinstance(value, (str, bytes, bool))


def _half_depth(link: FlexibleLink) -> float:
    sec = getattr(link.beam, "section", None)
    if isinstance(sec, Rectangular):
        return 0.5 * (sec.thickness if link.plane == "vertical" else sec.width)
    if isinstance(sec, Circular):
        return 0.5 * sec.diameter
    if isinstance(sec, Tube):
        return 0.5 * sec.outer_diameter
    raise SpecError("link.beam", link.beam, "a uniform Beam with a rectangular or round section "
                    "(for a root strain gauge)")


def sensor_gains(link: FlexibleLink, sensors: Sequence[str]) -> dict[str, dict[str, float]]:
    """{sensor: {joint name: gain}}: each sensor as a sum of joint angles (rad) times gains
    (``"tip_acceleration"``, m/s², reads no angle: an empty map)."""
    out: dict[str, dict[str, float]] = {}
    prefix = link.name_prefix
    for s in sensors:
        if s == "root_strain":
            spacing = float(link.spacing)
            out[s] = {f"{prefix}j1": _half_depth(link) / spacing}
        elif s == "hub_angle":
            if link.hub is None:
                raise SpecError("sensors", s, "a sensor of this link: it has no hub")
            out[s] = {f"{prefix}hub": 1.0}
        elif s == "tip_acceleration":
            out[s] = {}
        else:
            raise SpecError("sensors", s, "one of " + ", ".join(SENSORS))
    return out


def plant(model: Any, pd: PD | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                     np.ndarray, np.ndarray, tuple[str, ...]]:
    """(M, K, D, b_hub, b_tip, names) of the hub link's linear model (no gravity) with the hub
    PD closed: kg·m², N·m/rad, N·m·s/rad, the hub-torque and tip-force input columns."""
    lin = model.linearize(inputs=["hub_torque", _tip_input(model)], gravity=False)
    n = len(lin.M)
    names = tuple(lin.states[:n])
    k, d = lin.K.copy(), lin.Dm.copy()
    hub = int(np.argmax(np.abs(lin.Bq[:, 0])))
    if pd is not None:
        k[hub, hub] += pd.kp
        d[hub, hub] += pd.kd
    return lin.M, k, d, lin.Bq[:, 0], lin.Bq[:, 1], names


def _tip_input(model: Any) -> str:
    links = model.info.links
    return "tip_force_z" if not links or links[0].plane == "vertical" else "tip_force_y"


@dataclass
class DiscreteController:
    """A discrete observer-based state feedback: ``update(y) -> u`` every ``period`` s.

    Attributes
    ----------
    period : float
        Sample time, s.
    A, B, C : numpy.ndarray
        The discrete reduced model x⁺ = A x + B u, y = C x + D u.
    K : numpy.ndarray
        State-feedback gain (1, n), N·m per state unit.
    L : numpy.ndarray
        Current-estimate observer gain (n, n_sensors).
    sensors : tuple of str
        The sensors read, in the order of ``y``.
    sensor_gains : dict
        {sensor: {joint: gain}} (see :func:`sensor_gains`).
    torque_limit : float
        |u| <= torque_limit, N·m.
    frequencies, damping_ratios : numpy.ndarray
        Of the reduced model's modes, open and closed loop (Hz; ``closed_*``).
    D : numpy.ndarray, optional
        Feedthrough (n_sensors, 1) of the held torque into the sensors, each sensor's unit per
        N·m (a tip accelerometer's); default zero.
    """

    period: float
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    K: np.ndarray
    L: np.ndarray
    sensors: tuple[str, ...]
    sensor_gains: dict[str, dict[str, float]]
    torque_limit: float
    frequencies: np.ndarray
    closed_frequencies: np.ndarray
    closed_damping: np.ndarray
    D: np.ndarray | None = None
    x: np.ndarray = field(init=False, repr=False)
    held: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.D is None:
            self.D = np.zeros((self.C.shape[0], 1))
        self.reset()

    def reset(self) -> None:
        """Zero the state estimate and the held torque."""
        self.x = np.zeros(self.A.shape[0])
        self.held = 0.0

    def update(self, y: np.ndarray) -> float:
        """The torque (N·m) for the measurement ``y`` taken now, under the torque held since
        the last sample; advances the estimate."""
        yv = np.asarray(y, dtype=float).reshape(-1)
        assert self.D is not None
        innovation = yv - self.C @ self.x - self.D[:, 0] * self.held
        xk = self.x + self.L @ innovation
        u = float(np.clip(-(self.K @ xk)[0], -self.torque_limit, self.torque_limit))
        self.x = self.A @ xk + self.B[:, 0] * u
        self.held = u
        return u


def _closed_modes(a: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
    z = np.linalg.eigvals(a)
    s = np.log(z.astype(complex)) / period
    s = s[s.imag > 1e-9]
    s = s[np.argsort(np.abs(s))]
    return np.abs(s) / (2 * math.pi), -s.real / np.abs(s)


def design_lqr(model: Any, link: FlexibleLink, *, sensors: Sequence[str] = ("root_strain",),
               rate: float = 500.0, modes: int = 2, pd: PD | None = None,
               effort: float = 1e-2, disturbance: float = 1.0,
               noise: Sequence[float] | float = 1e-6, torque_limit: float = 1.0,
               floor: float = 0.0, torque_noise: float = 0.0) -> DiscreteController:
    """Design the discrete LQR + Kalman controller of a hub link (see the module docstring).

    Parameters
    ----------
    model : FlexModel
        The link's model (``fc.build(link)``).
    link : FlexibleLink
        Its spec (for the sensors' gains).
    sensors : sequence of str
        From :data:`SENSORS`.
    rate : float
        Sample rate, Hz.
    modes : int
        Modes kept (of the plant with the hub PD closed; a free hub's rigid mode counts).
    pd : PD, optional
        The hub's own servo, which the runs apply too.
    effort : float
        R, the weight of u² against twice the modal energy, J/(N·m)²: smaller is more
        aggressive.
    disturbance : float
        Standard deviation of the tip-force disturbance per sample, N.
    noise : float or sequence of float
        Sensor noise standard deviations (each sensor's unit).
    torque_limit : float
        Clip of the controller torque, N·m.
    floor : float
        Frequency, Hz, added in quadrature to every mode's in Q (ωᵢ² + (2π·floor)²): weights
        the slow modes (the hub's) more than their energy would (0: energy alone).
    torque_noise : float
        Standard deviation per sample, N·m, of an unmeasured hub torque the observer allows
        for besides the tip force (input noise: it keeps the observer from cancelling the
        plant's lightly damped zeros, which a tip accelerometer alone needs to estimate the
        slow hub mode; 0: the tip force alone).
    """
    rate = positive("rate", rate)
    count = positive_int("modes", modes)
    r = positive("effort", effort)
    w = positive("disturbance", disturbance)
    limit = positive("torque_limit", torque_limit)
    gains = sensor_gains(link, sensors)
    m, k, d, b_hub, b_tip, names = plant(model, pd)
    if count > len(m):
        raise SpecError("modes", modes, f"an integer in [1, {len(m)}]")
    rows = np.zeros((len(gains), len(m)))
    for i, per in enumerate(gains.values()):
        for joint, g in per.items():
            rows[i, names.index(joint)] = g
    w2, phi = scipy.linalg.eigh(k, m)
    phi = phi[:, :count]
    om2 = np.clip(w2[:count], 0.0, None)
    dr = phi.T @ d @ phi
    n = 2 * count
    ac = np.block([[np.zeros((count, count)), np.eye(count)], [-np.diag(om2), -dr]])
    bc = np.zeros((n, 2))
    bc[count:, 0] = phi.T @ b_hub
    bc[count:, 1] = phi.T @ b_tip
    cc = np.hstack((rows @ phi, np.zeros((len(gains), count))))
    dc = np.zeros((len(gains), 1))
    if "tip_acceleration" in gains:      # a = c Φ η̈, c the tip row (the tip force's column)
        i = list(gains).index("tip_acceleration")
        cphi = b_tip @ phi
        cc[i] = cphi @ ac[count:]
        dc[i, 0] = cphi @ bc[count:, 0]
    h = 1.0 / rate
    aug = np.zeros((n + 2, n + 2))
    aug[:n, :n], aug[:n, n:] = ac, bc
    e = scipy.linalg.expm(aug * h)
    ad, bd = e[:n, :n], e[:n, n:]
    floor = (2.0 * math.pi * positive("floor", floor)) ** 2 if floor else 0.0
    q = np.diag(np.concatenate((np.maximum(om2, 1e-6 * max(om2.max(), 1.0)) + floor,
                                np.ones(count))))
    bu = bd[:, :1]
    if not gains:
        raise SpecError("sensors", sensors, "one or more of the sensors the observer reads")
    try:
        p = scipy.linalg.solve_discrete_are(ad, bu, q, np.array([[r]]))
    except (np.linalg.LinAlgError, ValueError):
        raise FlexchainError(f"no LQR gain for these weights (effort = {effort:g}): the "
                             "regulator's Riccati equation has no stabilizing solution; "
                             "raise effort or give the hub a servo (pd=)") from None
    gain = np.linalg.solve(r + bu.T @ p @ bu, bu.T @ p @ ad)
    noise_in = np.asarray(noise, dtype=float) if _is_numbers(noise) else None
    if noise_in is None or noise_in.ndim > 1 or (noise_in.ndim == 1
                                                 and noise_in.size != len(gains)):
        raise SpecError("noise", noise, f"one standard deviation or {len(gains)} (one per "
                        "sensor), each sensor's unit")
    sig = np.broadcast_to(noise_in, (len(gains),))
    if np.any(sig <= 0) or not np.all(np.isfinite(sig)):
        raise SpecError("noise", noise, "positive sensor noise standard deviations")
    tq = float(torque_noise) if _is_numbers(torque_noise) else math.nan
    if not (math.isfinite(tq) and tq >= 0.0):
        raise SpecError("torque_noise", torque_noise, "a standard deviation >= 0, N·m")
    qn = (w * w * np.outer(bd[:, 1], bd[:, 1]) + tq * tq * np.outer(bd[:, 0], bd[:, 0])
          + 1e-12 * np.eye(n))
    rn = np.diag(sig ** 2)
    try:
        pf = scipy.linalg.solve_discrete_are(ad.T, cc.T, qn, rn)
    except (np.linalg.LinAlgError, ValueError):
        raise FlexchainError(f"no Kalman filter from the sensors {tuple(gains)}: they do not "
                             "observe every mode of the loop (a strain gauge or an "
                             "accelerometer cannot see a free hub's rotation); add "
                             "'hub_angle' to sensors or give the hub a servo (pd=)") from None
    obs = pf @ cc.T @ np.linalg.inv(cc @ pf @ cc.T + rn)
    closed = ad - bu @ gain
    cf, cz = _closed_modes(closed, h)
    return DiscreteController(period=h, A=ad, B=bu, C=cc, K=gain, L=obs,
                              sensors=tuple(gains), sensor_gains=gains, torque_limit=limit,
                              frequencies=np.sqrt(om2) / (2 * math.pi), closed_frequencies=cf,
                              closed_damping=cz, D=dc)
