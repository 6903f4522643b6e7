"""A trajectory says whether it can be trusted.

Every accuracy warning a run gives (a step too long for a mode it excites, a rough start,
numerical damping, an input that jumped inside a step) is kept in ``Trajectory.warnings``,
each message saying what to change, and ``trusted`` is False; the warnings are still given to
the caller, through the caller's filters, so that ``simplefilter("error", AccuracyWarning)``
makes such a run raise. A run repeated in a loop keeps its warnings each time, though Python
shows a warning from one place once.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import flexchain as fc
from flexchain.errors import AccuracyWarning, UnresolvedModeWarning

STEEL = fc.Beam.rectangular(0.5, 0.08, 0.001, 200e9, 7850.0)


@pytest.fixture(scope="module")
def strip() -> fc.FlexModel:
    return fc.build(fc.FlexibleLink(STEEL, segments=8, tip_mass=0.05))


def _first_period(model: fc.FlexModel) -> float:
    return 2 * math.pi / float(model.modes(1, gravity=False).omegas[0])


def test_a_release_at_the_default_step_is_trusted(strip):
    eq = strip.static_equilibrium()
    with warnings.catch_warnings():
        warnings.simplefilter("error", AccuracyWarning)
        traj = strip.simulate(0.5, q0=0.5 * np.asarray(eq.q), progress=False)
    assert traj.trusted and traj.warnings == ()


def test_a_step_too_long_for_the_first_mode_is_kept_in_the_trajectory_each_time(strip):
    h = _first_period(strip) / 4          # four steps per period: below the ten checked
    kept = []
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("default")  # Python's own: a place warns once
        for _ in range(2):
            kept.append(strip.simulate(10 * h, dt=h, gravity=False, progress=False))
    for traj in kept:
        assert not traj.trusted
        assert any("dt" in w and "period" in w for w in traj.warnings)
    assert sum(issubclass(w.category, UnresolvedModeWarning) for w in seen) >= 1


def test_an_accuracy_warning_turned_into_an_error_raises(strip):
    h = _first_period(strip) / 4
    with warnings.catch_warnings():
        warnings.simplefilter("error", AccuracyWarning)
        with pytest.raises(UnresolvedModeWarning):
            strip.simulate(10 * h, dt=h, gravity=False, progress=False)


def test_an_input_that_jumps_inside_a_step_is_an_accuracy_warning(strip):
    def push(t, q, v):            # 5 N from 3 ms on: a switch inside the first 10 ms step
        return np.array([0.0, 0.0, -5.0]) if t >= 0.003 else np.zeros(3)

    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        traj = strip.simulate(0.05, 0.01, tip_force=push, gravity=False, progress=False)
    assert not traj.trusted


def test_the_warnings_are_saved_and_loaded_with_the_trajectory(strip, tmp_path):
    h = _first_period(strip) / 4
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        traj = strip.simulate(10 * h, dt=h, gravity=False, progress=False)
    back = fc.Trajectory.load(traj.save(tmp_path / "run.npz"))
    assert back.warnings == traj.warnings and not back.trusted
