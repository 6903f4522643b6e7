"""Input shapers for rest-to-rest moves of a flexible link (SI units).

A shaper is a train of impulses (amplitudes Aᵢ summing to 1 at times tᵢ, s); convolving a
reference or a torque profile with it cancels the residual vibration of the modes it was designed
for. ZV (two impulses, half a damped period long), ZVD (three, a whole period; zero derivative of
the residual with frequency, so robust to a frequency error) and EI (extra-insensitive: the
residual is ``vtol`` at the design frequency and zero on either side, about ±14 % at vtol = 5 %
undamped) follow Singer & Seering (1990) and Singhose et al. (1994). The damped forms scale the
undamped amplitudes by exp(−ζωₙtᵢ) and use the damped period, which is exact for ZV and ZVD and
keeps EI's value vtol at the design frequency.

The residual vibration of a shaper (its vibration left over, as a fraction of the unshaped one)
at frequency ω and damping ζ is

    V = exp(−ζωt_N) · |Σᵢ Aᵢ exp(ζωtᵢ) exp(jω_d tᵢ)|,   ω_d = ω√(1 − ζ²).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from flexchain.analysis.schedules import Schedule
from flexchain.errors import SpecError
from flexchain.validation import non_negative, positive

__all__ = ["Shaper", "zv", "zvd", "ei", "robust", "for_modes", "bang_bang", "KINDS"]

#: Shaper kinds, shortest (least robust) first.
KINDS = ("zv", "zvd", "ei")


@dataclass(frozen=True)
class Shaper:
    """A train of impulses: ``amplitudes`` (dimensionless, summing to 1) at ``times`` (s, from 0).

    Convolving an input with it (:meth:`shape`) delays the input's end by :attr:`duration`.
    """

    amplitudes: np.ndarray
    times: np.ndarray

    def __post_init__(self) -> None:
        a = np.asarray(self.amplitudes, dtype=float)
        t = np.asarray(self.times, dtype=float)
        if a.ndim != 1 or a.shape != t.shape or a.size == 0:
            raise SpecError("amplitudes/times", (a.shape, t.shape), "two 1-D arrays of one size")
        if not (np.isfinite(a).all() and np.isfinite(t).all()) or abs(a.sum() - 1.0) > 1e-9:
            raise SpecError("amplitudes", a.tolist(), "finite values summing to 1")
        if t[0] < 0.0 or np.any(np.diff(t) < 0.0):
            raise SpecError("times", t.tolist(), "non-decreasing times >= 0 s")
        object.__setattr__(self, "amplitudes", a)
        object.__setattr__(self, "times", t)

    @property
    def duration(self) -> float:
        """Time of the last impulse, s (the delay the shaper adds to a move)."""
        return float(self.times[-1])

    def residual(self, frequency: float | np.ndarray, damping_ratio: float = 0.0
                 ) -> np.ndarray | float:
        """Residual vibration V (fraction of the unshaped one) of a mode at ``frequency`` (Hz)
        with ``damping_ratio`` (0 <= ζ < 1)."""
        zeta = non_negative("damping_ratio", damping_ratio)
        if zeta >= 1.0:
            raise SpecError("damping_ratio", damping_ratio, "a value in [0, 1)")
        w = 2.0 * np.pi * np.asarray(frequency, dtype=float)
        wd = w * math.sqrt(1.0 - zeta * zeta)
        t = self.times
        decay = np.exp(zeta * np.multiply.outer(w, t - t[-1]))
        phase = np.exp(1j * np.multiply.outer(wd, t))
        v = np.abs((self.amplitudes * decay * phase).sum(axis=-1))
        return float(v) if np.ndim(v) == 0 else v

    def convolve(self, other: Shaper) -> Shaper:
        """The shaper of both in series (for two modes: one shaper per mode)."""
        t = np.add.outer(self.times, other.times).ravel()
        a = np.multiply.outer(self.amplitudes, other.amplitudes).ravel()
        order = np.argsort(t, kind="stable")
        t, a = t[order], a[order]
        keep = np.concatenate(([True], np.diff(t) > 1e-12))
        groups = np.cumsum(keep) - 1
        merged = np.bincount(groups, weights=a)
        return Shaper(merged / merged.sum(), t[keep])

    def shape(self, signal: Any) -> Any:
        """``signal`` convolved with the shaper: Σᵢ Aᵢ·signal(t − tᵢ).

        A :class:`~flexchain.analysis.Schedule` (a torque profile, N·m) gives a Schedule whose
        switch times are all the shifted ones (the simulator steps on them); a function of time
        ``f(t)`` (a reference angle, rad) gives a function of time, with ``switch_times`` if the
        function had them; a number is returned as it is.
        """
        if isinstance(signal, Schedule):
            times = np.unique(np.add.outer(self.times, signal.switch_times).ravel())
            times = times[np.concatenate(([True], np.diff(times) > 1e-12))]
            # each piece's value at its middle (at its start, rounding can fall either side
            # of a switch of the input)
            probe = np.append(0.5 * (times[:-1] + times[1:]), times[-1] + 1.0)
            values = [sum(a * np.asarray(signal(t - ti)) for a, ti in
                          zip(self.amplitudes, self.times, strict=True)) for t in probe]
            return Schedule(times, values, signal(float(times[0]) - 1.0))
        if callable(signal):
            return _Shaped(self, signal)
        return signal


class _Shaped:
    """A function of time convolved with a shaper (see :meth:`Shaper.shape`)."""

    def __init__(self, shaper: Shaper, signal: Callable[..., Any]) -> None:
        self.shaper = shaper
        self.signal = signal
        if hasattr(signal, "switch_times"):
            self.switch_times = np.unique(np.add.outer(
                shaper.times, np.asarray(signal.switch_times, dtype=float)).ravel())

    def __call__(self, t: float, *args: Any) -> Any:
        return sum(a * np.asarray(self.signal(t - ti, *args), dtype=float)
                   for a, ti in zip(self.shaper.amplitudes, self.shaper.times, strict=True))


def _mode(frequency: float, damping_ratio: float) -> tuple[float, float, float]:
    """(ωₙ rad/s, ζ, damped period s) after validation."""
    f = positive("frequency", frequency)
    zeta = non_negative("damping_ratio", damping_ratio)
    if zeta >= 1.0:
        raise SpecError("damping_ratio", damping_ratio, "an underdamped mode, in [0, 1)")
    w = 2.0 * math.pi * f
    return w, zeta, 2.0 * math.pi / (w * math.sqrt(1.0 - zeta * zeta))


def _damped(base: Sequence[float], fractions: Sequence[float], frequency: float,
            damping_ratio: float) -> Shaper:
    w, zeta, period = _mode(frequency, damping_ratio)
    t = np.asarray(fractions, dtype=float) * period
    a = np.asarray(base, dtype=float) * np.exp(-zeta * w * t)
    return Shaper(a / a.sum(), t)


def zv(frequency: float, damping_ratio: float = 0.0) -> Shaper:
    """Zero-vibration shaper of a mode at ``frequency`` (Hz, undamped) with ``damping_ratio``."""
    return _damped((1.0, 1.0), (0.0, 0.5), frequency, damping_ratio)


def zvd(frequency: float, damping_ratio: float = 0.0) -> Shaper:
    """Zero-vibration-and-derivative shaper (Hz, ζ): three impulses over one damped period."""
    return _damped((1.0, 2.0, 1.0), (0.0, 0.5, 1.0), frequency, damping_ratio)


def ei(frequency: float, damping_ratio: float = 0.0, vtol: float = 0.05) -> Shaper:
    """Extra-insensitive shaper (Hz, ζ): residual ``vtol`` (a fraction, e.g. 0.05) at the design
    frequency, zero on either side; robust to about ±14 % at vtol = 0.05."""
    v = non_negative("vtol", vtol)
    if v >= 1.0:
        raise SpecError("vtol", vtol, "a fraction in [0, 1)")
    return _damped(((1.0 + v) / 4.0, (1.0 - v) / 2.0, (1.0 + v) / 4.0), (0.0, 0.5, 1.0),
                   frequency, damping_ratio)


def robust(frequency: float, damping_ratio: float = 0.0, error: float = 0.0,
           vtol: float = 0.05) -> Shaper:
    """The shortest shaper of :data:`KINDS` whose residual stays below ``vtol`` over the
    frequency band ``frequency``·(1 ± ``error``) (Hz, ζ, fractions).

    Raises SpecError if none does (the band is too wide for an EI shaper at that ``vtol``).
    """
    err = non_negative("error", error)
    if err >= 1.0:
        raise SpecError("error", error, "a fraction in [0, 1)")
    band = positive("frequency", frequency) * np.linspace(1.0 - err, 1.0 + err, 41)
    for make in (zv, zvd, lambda f, z: ei(f, z, 0.5 * vtol)):
        s = make(frequency, damping_ratio)
        if np.max(s.residual(band, damping_ratio)) <= vtol:
            return s
    raise SpecError("error", error, f"a frequency error an EI shaper keeps below vtol = {vtol}")


def for_modes(frequencies: Sequence[float], damping_ratios: Sequence[float] | float = 0.0,
              kind: str = "zvd") -> Shaper:
    """One shaper of ``kind`` per mode (Hz, ζ), convolved."""
    if kind not in KINDS:
        raise SpecError("kind", kind, "one of " + ", ".join(KINDS))
    make = {"zv": zv, "zvd": zvd, "ei": ei}[kind]
    try:
        f = np.atleast_1d(np.asarray(frequencies, dtype=float))
        z_in = np.asarray(damping_ratios, dtype=float)
    except (TypeError, ValueError):
        raise SpecError("frequencies/damping_ratios", (frequencies, damping_ratios),
                        "real numbers: Hz, dimensionless") from None
    if f.ndim != 1 or f.size == 0:
        raise SpecError("frequencies", frequencies, "a flat sequence of one or more frequencies, "
                        "Hz")
    if z_in.ndim > 1 or (z_in.ndim == 1 and z_in.size != f.size):
        raise SpecError("damping_ratios", damping_ratios, f"one damping ratio or {f.size} (one "
                        "per frequency)")
    z = np.broadcast_to(z_in, f.shape)
    out = make(float(f[0]), float(z[0]))
    for fi, zi in zip(f[1:], z[1:], strict=True):
        out = out.convolve(make(float(fi), float(zi)))
    return out


def bang_bang(inertia: float, angle: float, duration: float) -> Schedule:
    """The rigid rest-to-rest torque (N·m) turning ``inertia`` (kg·m²) by ``angle`` (rad) in
    ``duration`` (s): +τ for half the time, −τ for the other half, τ = 4·J·θ/T²."""
    j = positive("inertia", inertia)
    t = positive("duration", duration)
    if not math.isfinite(angle):
        raise SpecError("angle", angle, "a finite angle, rad")
    tau = 4.0 * j * float(angle) / (t * t)
    return Schedule([0.0, 0.5 * t, t], [tau, -tau, 0.0])
