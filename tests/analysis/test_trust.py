"""A trajectory says whether it can be trusted.

Every accuracy warning a run gives (a step too long for a mode it excites, a rough start,
numerical damping, an input that jumped inside a step) is kept in ``Trajectory.warnings``,
each message saying what to change, and ``trusted`` is False; the warnings are still given to
the caller as any warning is (a filter may ignore them, or make them raise). A run repeated in
a loop keeps its warnings each time, though Python shows a warning from one place once; runs
in threads keep their own; a run that failed is not trusted, nor is a file saved by a version
that did not record them.
"""

from __future__ import annotations

import math
import warnings
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import flexchain as fc
from flexchain.analysis.trajectory import UNRECORDED
from flexchain.errors import AccuracyWarning, SimulationError, UnresolvedModeWarning
from flexchain.limits import Limits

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
        warnings.simplefilter("default")  # Python's own: one place warns once
        for _ in range(2):
            kept.append(strip.simulate(10 * h, dt=h, gravity=False, progress=False))
    for traj in kept:
        assert not traj.trusted
        assert any("dt" in w and "period" in w for w in traj.warnings)
    shown = [w for w in seen if issubclass(w.category, UnresolvedModeWarning)]
    assert len(shown) == 1 and shown[0].filename == __file__


def test_a_filter_that_ignores_the_warning_leaves_the_trajectory_untrusted(strip):
    h = _first_period(strip) / 4
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        warnings.filterwarnings("ignore", category=UnresolvedModeWarning, module=__name__)
        traj = strip.simulate(10 * h, dt=h, gravity=False, progress=False)
    assert not [w for w in seen if issubclass(w.category, UnresolvedModeWarning)]
    assert not traj.trusted


def test_runs_in_threads_keep_their_own_warnings_and_leave_the_filters_alone(strip):
    # one model per thread (a model holds Pinocchio's data: it is not shared across threads)
    h = _first_period(strip) / 4
    filters, show = list(warnings.filters), warnings.showwarning

    def runs(coarse: bool) -> list[bool]:
        own = fc.build(fc.FlexibleLink(STEEL, segments=8, tip_mass=0.05))
        kw = {"dt": h} if coarse else {}
        return [own.simulate(10 * h, gravity=False, progress=False, **kw).trusted
                for _ in range(20)]

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AccuracyWarning)
        with ThreadPoolExecutor(2) as pool:
            clean, coarse = pool.submit(runs, False), pool.submit(runs, True)
            assert clean.result() == [True] * 20 and coarse.result() == [False] * 20
        assert warnings.filters[1:] == filters and warnings.showwarning is show


def test_a_failed_run_is_not_trusted(strip):
    # error control at a tolerance whose steps exceed the run's step limit
    with warnings.catch_warnings(), pytest.raises(SimulationError) as failed:
        warnings.simplefilter("ignore", AccuracyWarning)
        strip.simulate(1.0, dt=0.1, rtol=1e-7, gravity=False, progress=False,
                       q0=strip.q_ref + 1e-3, limits=Limits(max_steps=60))
    traj = failed.value.trajectory
    assert traj is not None and not traj.trusted
    assert traj.warnings[-1].startswith("the run failed")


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


def test_a_file_from_a_version_that_kept_no_warnings_loads_untrusted(strip, tmp_path):
    traj = strip.simulate(0.1, gravity=False, progress=False)
    with np.load(traj.save(tmp_path / "run.npz")) as z:
        fields = {k: z[k] for k in z.files if k != "warnings"}
    np.savez(tmp_path / "old.npz", **fields)
    old = fc.Trajectory.load(tmp_path / "old.npz")
    assert traj.trusted and not old.trusted and old.warnings == (UNRECORDED,)


def test_the_warnings_come_in_the_order_the_run_gave_them(strip):
    # the step is judged before the run, the input jump seen during it, the energy after it
    h = _first_period(strip) / 4

    def push(t, q, v):
        return np.array([0.0, 0.0, -5.0]) if t >= 1.5 * h else np.zeros(3)

    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        traj = strip.simulate(10 * h, dt=h, tip_force=push, gravity=False, progress=False)
    assert [str(w.message) for w in seen if issubclass(w.category, AccuracyWarning)] == list(
        traj.warnings)
    first, during, after = traj.warnings
    assert first.startswith("dt = ") and "changes inside the step" in during
    assert "removed" in after and "energy" in after
