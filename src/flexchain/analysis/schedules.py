"""Inputs that know their switch times: rectangular pulses and piecewise-constant schedules of a
torque (N·m), tip force (N) or tip moment (N·m), and the check that warns when a plain input
function changes inside a step.

A :class:`Schedule` (or a :class:`Pulse`) is called like an input function, ``f(t, q, v)``, and
:func:`flexchain.analysis.simulate.simulate` reads its ``switch_times``: fixed steps are split
at them, error-controlled steps end on them (as on ``breakpoints``), so that a pulse shorter
than a step (an impact hammer's 1 ms) keeps its exact impulse instead of being missed or held
over a whole step.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np

from flexchain.deprecation import outside_stacklevel
from flexchain.errors import AccuracyWarning, SimulationError, SpecError

__all__ = ["Schedule", "Pulse", "InputSwitchWarning", "switch_times", "split", "SwitchWatch",
           "SWITCH_TOL", "MISSED_IMPULSE"]

#: A plain input function is reported as changing inside a step when its sample inside the step
#: departs from the line between its samples at the step's ends by more than half of
#: min(c, 1 − c) of their difference (c: where the inside sample sits, as a fraction of the step)
#: and by more than this fraction of the largest of the three samples: a smooth input sampled
#: at 10 or more points per period stays below it.
SWITCH_TOL = 0.05
#: A plain input function that jumped inside fixed steps ends the run with an error when the
#: impulse those steps can have missed (each change times its step) exceeds this fraction of
#: the impulse its held samples gave over the run: a switch of a long input shifts its
#: response by at most a step (warned), a hammer blow shorter than the step is missed or held
#: over all of it, a sine sampled three times per period (30 Hz at 10 ms) too coarsely.
MISSED_IMPULSE = 0.5


class InputSwitchWarning(AccuracyWarning):
    """An input function changed inside a step, where the step only samples it: the impulse of
    the change is held over the wrong length (or missed)."""


class Schedule:
    """A piecewise-constant input: ``initial`` before ``times[0]``, then ``values[k]`` from
    ``times[k]`` (s) on, switching at each time (right-continuous: the new value at the time).

    Parameters
    ----------
    times : sequence of float
        Switch times, s, strictly increasing and finite.
    values : sequence
        One value per switch time, each a float or a vector of one shape (a torque, N·m, or a
        tip force, N, or moment, N·m: whatever the input it is passed as takes).
    initial : float or array_like
        The value before the first switch (default 0, of the values' shape).

    Attributes
    ----------
    switch_times : numpy.ndarray
        The switch times, s.

    Examples
    --------
    A bang-bang hub torque, +2 N·m for 0.5 s then −2 N·m for 0.5 s:
    ``Schedule([0.0, 0.5, 1.0], [2.0, -2.0, 0.0])``.
    """

    def __init__(self, times: Any, values: Any, initial: Any = 0.0) -> None:
        try:
            t = np.atleast_1d(np.asarray(times, dtype=float))
            vals = [np.asarray(x, dtype=float) for x in values]
        except (TypeError, ValueError, OverflowError):
            raise SpecError("times/values", f"{times!r:.60}/{values!r:.60}",
                            "finite switch times, s, and numeric values") from None
        if t.ndim != 1 or t.size == 0 or not np.isfinite(t).all() or np.any(np.diff(t) <= 0):
            raise SpecError("times", times, "a non-empty, strictly increasing sequence of "
                            "finite switch times, s")
        if len(vals) != t.size:
            raise SpecError("values", f"{len(vals)} values",
                            f"one value per switch time ({t.size})")
        shape = vals[0].shape
        first = np.broadcast_to(np.asarray(initial, dtype=float), shape).copy()
        table = [first] + vals
        if any(x.shape != shape for x in table) or not all(np.isfinite(x).all() for x in table):
            raise SpecError("values", values, f"finite values of one shape {shape} "
                            "(initial included)")
        self.switch_times = t
        self._values = table

    def __call__(self, t: float, q: Any = None, v: Any = None) -> np.ndarray | float:
        """The value at time ``t`` (s); ``q`` and ``v`` are ignored."""
        x = self._values[int(np.searchsorted(self.switch_times, t, side="right"))]
        return float(x) if x.ndim == 0 else x.copy()

    def __repr__(self) -> str:
        return f"Schedule({self.switch_times.tolist()}, {[x.tolist() for x in self._values[1:]]})"


class Pulse(Schedule):
    """A rectangular pulse: ``value`` from ``start`` for ``duration`` s, zero otherwise; its
    impulse is ``value × duration`` (N·s for a force, N·m·s for a torque).

    Parameters
    ----------
    value : float or array_like
        The pulse's height (N·m, or a 3-vector of N or N·m).
    start : float
        When it starts, s.
    duration : float
        How long it lasts, s (> 0).
    """

    def __init__(self, value: Any, start: float, duration: float) -> None:
        try:
            a, d = float(start), float(duration)
        except (TypeError, ValueError, OverflowError):
            raise SpecError("start/duration", f"{start!r:.40}/{duration!r:.40}",
                            "finite times, s") from None
        if not math.isfinite(a):
            raise SpecError("start", start, "a finite time, s")
        if not (math.isfinite(d) and d > 0.0 and a + d > a):
            raise SpecError("duration", duration, "a positive, finite duration, s")
        height = np.asarray(value, dtype=float)
        super().__init__([a, a + d], [height, np.zeros_like(height)], np.zeros_like(height))


def switch_times(duration: float, *inputs: Any) -> np.ndarray:
    """The switch times (s) of the inputs that are :class:`Schedule`\\ s, inside (0, duration),
    sorted and unique."""
    ts = [x.switch_times for x in inputs if isinstance(x, Schedule)]
    if not ts:
        return np.zeros(0)
    t = np.unique(np.concatenate(ts))
    return t[(t > 0.0) & (t < duration)]


def split(t: float, h: float, switches: np.ndarray) -> list[float]:
    """The pieces (s) of the step [t, t + h] cut at the switch times strictly inside it (more
    than 1e-6·h from either end: one closer moves its impulse by at most 1e-6·h)."""
    if switches.size == 0:
        return [h]
    lo, hi = np.searchsorted(switches, [t + 1e-6 * h, t + h - 1e-6 * h])
    edges = [t, *switches[lo:hi].tolist(), t + h]
    return [b - a for a, b in zip(edges[:-1], edges[1:], strict=False)]


class SwitchWatch:
    """Warns, once per input, when a plain input function (not a :class:`Schedule`) changes
    inside a fixed step: from three samples of the step, at its start, inside it and at its end
    (see :data:`SWITCH_TOL`); :meth:`finish` raises where that step can have missed most of
    the input's impulse (:data:`MISSED_IMPULSE`). Inactive (no call, no cost) when no input is
    a plain function.

    ``slices`` maps each plain input's name to its slice of the stacked inputs (torque, then
    the tip wrench: force, moment).
    """

    def __init__(self, nv: int, torque: Any, tip_force: Any, tip_moment: Any,
                 tip_wrench: Any, say: Callable[[Warning], None] | None = None) -> None:
        plain = {n: f for n, f in (("torque", torque), ("tip_force", tip_force),
                                   ("tip_moment", tip_moment), ("tip_wrench", tip_wrench))
                 if callable(f) and not isinstance(f, Schedule)}
        w = nv if torque is not None else 0     # the wrench's place in the stacked inputs
        slices = {"torque": slice(0, nv), "tip_force": slice(w, w + 3),
                  "tip_moment": slice(w + 3, w + 6), "tip_wrench": slice(w, w + 6)}
        self.slices = {n: slices[n] for n in plain}
        #: Per input: the impulse its held samples gave over the steps, ∫|held| dt (N·m·s,
        #: N·s), the impulse its jumps' steps can have missed, summed, and the worst such step
        #: (with its samples, for the message).
        self.impulse = dict.fromkeys(self.slices, 0.0)
        self.missed = dict.fromkeys(self.slices, 0.0)
        self.worst: dict[str, tuple[float, float, float, str, float]] = {}
        self.active = bool(self.slices)
        #: Whether an input is a plain function (called by the run, which may hold state).
        self.plain = self.active
        #: How a warning is given: the run's method's ``say`` (which keeps it), else warned.
        self.say = say if say is not None else _warn

    def check(self, t0: float, x0: np.ndarray, tm: float, xm: np.ndarray, t1: float,
              x1: np.ndarray) -> None:
        """Check the samples x0 at t0 (the step's start), xm at tm (inside, the held one) and
        x1 at t1 (its end) of the stacked inputs; warn for each input they show jumping, once,
        and weigh every jump."""
        c, h = (tm - t0) / (t1 - t0), t1 - t0
        for name, sl in self.slices.items():
            a, m, b = x0[sl], xm[sl], x1[sl]
            self.impulse[name] += float(np.linalg.norm(m)) * h
            defect = float(np.linalg.norm(m - ((1.0 - c) * a + c * b)))
            size = max(float(np.linalg.norm(a)), float(np.linalg.norm(m)),
                       float(np.linalg.norm(b)))
            if not (defect > 0.5 * min(c, 1.0 - c) * float(np.linalg.norm(b - a))
                    and defect > SWITCH_TOL * size):
                continue
            # the impulse the held sample can miss: up to the change times the step
            missed = max(defect, float(np.linalg.norm(b - a))) * h
            self.missed[name] += missed
            if name in self.worst and missed <= self.worst[name][0]:
                continue
            used = np.flatnonzero(np.any(np.stack([a, m, b]) != 0.0, axis=0))
            if a.size > 6 and used.size <= 6:       # a torque: the entries it sets
                a, m, b = a[used], m[used], b[used]
            shown = ", ".join(np.array2string(x, precision=4) if x.size <= 6 else
                              f"|{float(np.linalg.norm(x)):.4g}|" for x in (a, m, b))
            if name not in self.worst:
                self.say(InputSwitchWarning(
                    f"{name} changes inside the step [{t0:.6g}, {t1:.6g}] s (samples "
                    f"{shown} at t = {t0:.6g}, {tm:.6g}, {t1:.6g} s): the step "
                    "holds one sample, so the impulse of a change inside it is misplaced or "
                    "missed; pass it as flexchain.analysis.Pulse or Schedule (steps split at "
                    "their switch times), or use rtol= with breakpoints= at its switch times"))
            self.worst[name] = (missed, t0, t1, shown, tm)

    def finish(self, t: float) -> None:
        """At the run's end (``t``, s): raise :class:`~flexchain.errors.SimulationError` where
        the impulse the steps with a jump can have missed exceeds :data:`MISSED_IMPULSE` of
        the impulse the held samples gave over the run: a hammer blow shorter than a step
        (the run is the response to the wrong impulse), where a switch of a long input only
        shifts it by a step. A blow on top of a large steady load is only warned about."""
        for name, (_, t0, t1, shown, tm) in self.worst.items():
            if self.missed[name] > MISSED_IMPULSE * self.impulse[name]:
                raise SimulationError(
                    f"{name} changes inside the step [{t0:.6g}, {t1:.6g}] s (samples {shown} "
                    f"at t = {t0:.6g}, {tm:.6g}, {t1:.6g} s), and its steps with a jump can miss "
                    f"an impulse of {self.missed[name]:.3g} against the {self.impulse[name]:.3g} "
                    "its held samples gave over the run: each step holds one sample, so a pulse "
                    "shorter than it, or a change faster than it, is missed or held over the "
                    "whole step; pass it as flexchain.analysis.Pulse or Schedule (steps split at "
                    "its switch times), a dt shorter than its pulses and changes, or rtol= "
                    "(with breakpoints= at its switch times)", t, None)


def _warn(warning: Warning) -> None:
    warnings.warn(warning, stacklevel=outside_stacklevel())
