"""A start whose vibration the step cannot resolve is said so, or refused.

A kinked or random start puts most of its energy into the end segments' modes; the implicit
steps remove (SDIRK) or damp (generalized-α) those modes, so the run shows only the modes
below, and without the push the ringing gives them through the chain's nonlinear terms. The
message names the share, the frequency above which the step resolves nothing, the step that
resolves the modes holding 90 % of that energy, and the estimated push; a start whose push is
above 2 % of the resolved motion is refused unless its removal is accepted
(``rough_start="remove"``). A release, a push or a start at rest near an equilibrium puts its
energy into the first modes and is not warned about.
"""

from __future__ import annotations

import dataclasses
import math
import re
import warnings

import numpy as np
import pinocchio as pin
import pytest
import scipy.integrate
import scipy.linalg

import flexchain as fc
from flexchain.errors import SimulationError, SpecError, UnresolvedModeWarning

ROUGH = "the start puts"
#: The seed paper's strip: 500 × 80 × 1 mm steel.
BEAM = fc.Beam.rectangular(0.5, 0.08, 0.001, 200e9, 7850.0)


@pytest.fixture(scope="module")
def arm() -> fc.FlexModel:
    return fc.build(fc.FlexibleLink(BEAM, segments=20, tip_mass=0.2))


def _rough_warnings(call) -> list[str]:
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        call()
    return [str(w.message) for w in seen
            if issubclass(w.category, UnresolvedModeWarning) and ROUGH in str(w.message)]


def _tip_kink(arm: fc.FlexModel) -> np.ndarray:
    q0 = np.array(arm.static_equilibrium().q)
    q0[-1] += 0.02                                      # the last joint turned 20 mrad
    return q0


@pytest.mark.parametrize("integrator, fate", [("sdirk", "removes them"),
                                               ("implicit", "damps and detunes them"),
                                               ("newmark", "keeps them ringing")])
def test_a_kink_at_the_tip_is_refused_saying_what_to_change(arm, integrator, fate):
    with pytest.raises(SimulationError) as refused:
        arm.simulate(0.5, q0=_tip_kink(arm), integrator=integrator, progress=False)
    text = str(refused.value)
    share = int(re.search(r"puts (\d+)% of its vibration energy", text).group(1))
    assert share >= 90                                 # the kink's energy is in the end modes
    assert fate in text                                # what the step does with them
    push = float(re.search(r"about ([0-9.e+-]+) % of those modes' motion", text).group(1))
    assert push > 2.0
    for remedy in ("static_equilibrium", "integrator='radau'", "rough_start='remove'"):
        assert remedy in text
    assert refused.value.trajectory is None and refused.value.time == 0.0


@pytest.mark.parametrize("integrator", ["sdirk", "implicit", "newmark"])
def test_a_kink_whose_removal_is_accepted_runs_warned_and_the_named_step_resolves_it(
        arm, integrator):
    q0 = _tip_kink(arm)
    found = _rough_warnings(lambda: arm.simulate(0.05, q0=q0, integrator=integrator,
                                                 rough_start="remove", progress=False))
    assert len(found) == 1, found
    dt = float(re.search(r"a fixed dt <= ([0-9.e+-]+) s resolves", found[0]).group(1))
    # the step it names resolves them: neither warned nor refused at that step
    assert _rough_warnings(lambda: arm.simulate(5 * dt, dt=dt, q0=q0, integrator=integrator,
                                                progress=False)) == []


def test_rough_start_takes_raise_or_remove_and_only_the_implicit_integrators_take_it(arm):
    with pytest.raises(SpecError, match="rough_start"):
        arm.simulate(0.01, rough_start="keep", progress=False)
    with pytest.raises(SpecError, match="'implicit', 'newmark' and 'sdirk'"):
        arm.simulate(0.001, integrator="explicit", rough_start="remove", progress=False)


def test_a_single_spring_is_either_resolved_or_not(paper_beam: fc.Beam) -> None:
    # One elastic joint: one mode, all of the start's energy in it, period T = 2π/ω from the
    # model's own frequency; the warning fires for a step above T/10 and not below.
    model = fc.build(fc.FlexibleLink(paper_beam, segments=1))
    period = 1.0 / model.natural_frequencies()[0]
    for q0, dt, warned in (([1e-2], 0.2 * period, True), ([1e-6], 0.2 * period, True),
                           ([1e-2], 0.05 * period, False)):
        found = _rough_warnings(lambda q0=q0, dt=dt: model.simulate(
            3 * dt, dt=dt, q0=q0, gravity=False, progress=False))
        assert (len(found) == 1) is warned, (q0, dt / period, found)
        if warned:            # a share of a positive energy, whatever the amplitude
            assert "puts 100% of its vibration energy" in found[0]


def test_smooth_starts_are_not_warned_about(arm):
    # released straight under gravity; pushed at the tip from rest; at rest at the
    # equilibrium: the energy is in the first mode (or there is none)
    eq = arm.static_equilibrium()
    for kw in (dict(q0=np.zeros(arm.nv)), dict(gravity=False, tip_force=(0.0, 0.0, -2.0)),
               dict(q0=eq.q)):
        assert _rough_warnings(lambda kw=kw: arm.simulate(0.05, progress=False, **kw)) == [], kw


def test_error_controlled_steps_warn_from_their_first_step(arm):
    rng = np.random.default_rng(0)
    q0 = 1e-3 * rng.standard_normal(arm.nv)
    found = _rough_warnings(lambda: arm.simulate(0.05, q0=q0, rtol=1e-3, gravity=False,
                                                 progress=False))
    assert len(found) == 1 and "a step of" in found[0]


@pytest.mark.parametrize("integrator", ["explicit", "radau"])
def test_integrators_that_resolve_every_mode_do_not_warn(arm, integrator):
    q0 = np.zeros(arm.nv)
    q0[-1] = 0.01
    duration = 2e-3 if integrator == "explicit" else 1e-3
    assert _rough_warnings(lambda: arm.simulate(duration, q0=q0, gravity=False,
                                                integrator=integrator, progress=False)) == []


# -- the estimated push against a run that keeps the ringing --------------------------------------

#: The paper arm's numbers, written out for the reference.
L, W, T, E, RHO, TIP = 0.5, 0.08, 0.001, 200e9, 7850.0, 0.2


@pytest.mark.parametrize("n, joint, angle", [(8, "root", 0.1), (12, "root", 0.1),
                                             (8, "tip", 0.02), (12, "middle", 0.05)])
def test_the_estimated_push_is_the_band_error_of_the_run_without_the_ringing(n, joint, angle):
    # Kinked at its gravity equilibrium, 1 s: the run that removes the ringing against DOP853
    # on raw Pinocchio ABA (k = EI/l written out), both projected on the modes of 10 steps per
    # period of the run's step (springs and gravity's stiffness, M at the equilibrium). The
    # estimate is second-order averaging: it leaves out the push of the start's still
    # coherent ringing (low where the modes below hardly move: a tip kink) and lets the
    # frequency shift act the whole run (high for a root kink); within a factor of 2.5 each way
    # (measured 0.5-1.8 here, 0.8-2.0 on the vibration grid).
    link = fc.FlexibleLink(fc.Beam.rectangular(L, W, T, E, RHO), segments=n, tip_mass=TIP)
    fm = fc.build(link)
    q_eq = np.array(fm.static_equilibrium().q)
    q0 = q_eq.copy()
    q0[{"root": 0, "middle": n // 2, "tip": n - 1}[joint]] += angle
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        run = fm.simulate(1.0, q0=q0, rough_start="remove", progress=False)
    text = next(str(w.message) for w in seen if ROUGH in str(w.message))
    push = float(re.search(r"about ([0-9.e+-]+) % of their motion", text).group(1)) / 100.0

    model = pin.buildModelFromXML(fc.urdf_string(link))
    data = model.createData()
    model.gravity.linear = np.array([0.0, 0.0, -9.80665])
    k = E * W * T**3 / 12.0 / (L / n)
    ref = scipy.integrate.solve_ivp(
        lambda t, y: np.concatenate([y[n:], pin.aba(model, data, y[:n], y[n:], -k * y[:n])]),
        (0.0, 1.0), np.concatenate([q0, np.zeros(n)]), method="DOP853", rtol=1e-10,
        atol=1e-12, t_eval=run.times)
    m = pin.crba(model, data, q_eq)
    m = np.triu(m) + np.triu(m, 1).T
    dg = pin.computeGeneralizedGravityDerivatives(model, data, q_eq)
    w2, phi = scipy.linalg.eigh(k * np.eye(n) + 0.5 * (dg + dg.T), m)
    band = phi[:, np.sqrt(np.maximum(w2, 0.0)) < 2.0 * math.pi / (10.0 * run.dt)]
    low_run, low_ref = (run.q - q_eq) @ m @ band, (ref.y[:n].T - q_eq) @ m @ band
    error = math.sqrt(np.mean(np.sum((low_run - low_ref) ** 2, axis=1))
                      / np.mean(np.sum(low_ref ** 2, axis=1)))
    assert push / 2.5 <= error <= 2.5 * push, (error, push)


def test_a_release_from_an_equilibrium_under_a_tip_moment_runs(arm):
    # a common start: most of its energy in the first mode, but over 10 % above it; the push
    # of that ringing is small (measured on N = 20: 0.8 % of the first mode's motion)
    eq = arm.static_equilibrium(tip_moment=(0.0, 1.0, 0.0))
    arm.simulate(1.0, q0=eq.q, progress=False)


def test_the_ringing_of_a_damped_link_dies_out_and_pushes_little() -> None:
    # damping_ratio's stiffness-proportional dampers overdamp the end modes: the same tip kink
    # that an undamped link refuses runs on a damped one (measured against explicit steps:
    # 0.11 % of the first mode's motion)
    link = fc.FlexibleLink(BEAM, segments=8, tip_mass=0.2)
    for damping, refused in ((None, True), (0.02, False)):
        fm = fc.build(dataclasses.replace(link, damping_ratio=damping))
        q0 = np.array(fm.static_equilibrium().q)
        q0[-1] += 0.03
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UnresolvedModeWarning)
                fm.simulate(1.0, q0=q0, progress=False)
            ran = True
        except SimulationError:
            ran = False
        assert ran is not refused, damping
