"""Energy the implicit steps remove, beyond the dampers' share, is measured and said.

An L-stable step loses a little of every mode's amplitude per period, more the fewer steps the
period holds. With no damper in the model, or with the dampers' dissipation counted, the
energy that leaves the chain over a run is that numerical damping: ``Trajectory.info``'s
``energy_removed`` holds it for the run's second half (once a start's or an input jump's
unresolved vibration is gone), and above ``LOSS_WARNING`` the run warns with what to change,
or, at the default step, is redone with error-controlled steps.
On one linear mode it is the closed form of the scheme's stability function R(iωh): the
energy after n steps is |R|²ⁿ of the start's.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pinocchio as pin
import pytest

import flexchain as fc
from flexchain.analysis.methods import LOSS_WARNING, REDO_RTOL
from flexchain.errors import UnresolvedModeWarning
from flexchain.limits import Limits

LOSS = "of the motion's energy beyond the dampers' share"
#: The seed paper's strip: 500 × 80 × 1 mm steel.
STEEL = fc.Beam.rectangular(0.5, 0.08, 0.001, 200e9, 7850.0)


def alexander_r(z: complex) -> complex:
    """Stability function of Alexander's 3-stage L-stable SDIRK (his 1977 tableau, written
    here from the paper's constants): R(z) = 1 + z bᵀ (I − zA)⁻¹ 1."""
    g = 0.43586652150845899942
    b1, b2 = -(6 * g * g - 16 * g + 1) / 4, (6 * g * g - 20 * g + 5) / 4
    a = np.array([[g, 0, 0], [(1 - g) / 2, g, 0], [b1, b2, g]])
    b = a[2]
    return complex(1 + z * b @ np.linalg.solve(np.eye(3) - z * a, np.ones(3)))


def _run(model: fc.FlexModel, duration: float, **kw) -> tuple[fc.Trajectory, list[str]]:
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        traj = model.simulate(duration, progress=False, **kw)
    return traj, [str(w.message) for w in seen
                  if issubclass(w.category, UnresolvedModeWarning) and LOSS in str(w.message)]


@pytest.fixture(scope="module")
def strip() -> fc.FlexModel:
    return fc.build(fc.FlexibleLink(STEEL, segments=10, tip_mass=0.05))


@pytest.mark.parametrize("per_period", [8, 12, 40])
def test_the_energy_one_mode_loses_is_the_schemes_stability_function(strip, per_period):
    modes = strip.modes(1, gravity=False)
    omega = float(modes.omegas[0])
    h = 2 * math.pi / omega / per_period
    periods = 6
    q0 = 1e-4 * np.asarray(modes.shapes)[:, 0] / np.abs(modes.shapes[:, 0]).max()
    traj, _ = _run(strip, periods * per_period * h, dt=h, q0=q0, gravity=False)
    n = periods * per_period
    decay = abs(alexander_r(1j * omega * h)) ** 2            # energy factor per step
    expected = decay ** (n / 2) - decay ** n                  # lost in the second half, of E₀
    # small amplitude: the nonlinear terms are O(1e-4) of the linear ones
    assert traj.info.energy_removed == pytest.approx(expected, rel=1e-3, abs=1e-7)


def test_a_mode_twelve_steps_per_period_long_is_warned_about_with_what_to_change(strip):
    # above the ten steps per period a given step and a start are checked against, yet
    # losing 4 % of the energy per period
    modes = strip.modes(1, gravity=False)
    h = 2 * math.pi / float(modes.omegas[0]) / 12
    q0 = 1e-4 * np.asarray(modes.shapes)[:, 0] / np.abs(modes.shapes[:, 0]).max()
    traj, found = _run(strip, 12 * 12 * h, dt=h, q0=q0, gravity=False)
    assert traj.info.energy_removed > LOSS_WARNING
    assert len(found) == 1
    assert "rtol=1e-3" in found[0] and f"{h:.3g} s" in found[0]


def test_the_default_step_on_a_small_vibration_is_not_warned_about(strip):
    eq = strip.static_equilibrium()
    traj, found = _run(strip, 1.0, q0=0.5 * np.asarray(eq.q))   # released halfway up
    assert found == []
    assert traj.info.energy_removed < LOSS_WARNING


def test_the_dampers_dissipation_is_not_counted_as_numerical_damping():
    damped = fc.build(fc.FlexibleLink(STEEL, segments=10, tip_mass=0.05, damping_ratio=0.05))
    modes = damped.modes(1, gravity=False)
    omega = float(modes.omegas[0])
    h = 2 * math.pi / omega / 60
    q0 = 1e-4 * np.asarray(modes.shapes)[:, 0] / np.abs(modes.shapes[:, 0]).max()
    traj, found = _run(damped, 360 * h, dt=h, q0=q0, gravity=False)
    # ζ = 0.05 takes 1 − exp(−2ζω t) ≈ 90 % of the energy over the six periods; the scheme's own
    # share is the closed form's, a few 1e-6 at 60 steps per period
    decay = abs(alexander_r(1j * omega * h)) ** 2
    assert found == []
    assert abs(traj.info.energy_removed) < 10 * (1 - decay ** 180) + 1e-6


def _total_energy(model: fc.FlexModel, q: np.ndarray, v: np.ndarray) -> float:
    """Kinetic + spring + gravity energy, J, from raw Pinocchio and the joint stiffnesses."""
    m = pin.crba(model.model, model.data, q)
    m = np.triu(m) + np.triu(m, 1).T
    spring = 0.5 * float(np.sum(model.stiffness * (q - model.q_ref) ** 2))
    return 0.5 * float(v @ m @ v) + spring + float(
        pin.computePotentialEnergy(model.model, model.data, q))


def test_a_soft_strip_released_straight_is_redone_with_error_control_and_keeps_its_energy():
    # 0.3 × 0.02 × 0.005 m rubber, E = 5 MPa, released straight: its large swing feeds the
    # higher modes, which the default step (taken from the first mode) damps away. At the
    # default step the run is redone with error-controlled steps; at that step given as dt
    # it is warned about. No damper: the true motion keeps its energy
    rubber = fc.build(fc.FlexibleLink(fc.Beam.rectangular(0.3, 0.02, 0.005, 5e6, 1100.0),
                                      segments=8))
    traj, found = _run(rubber, 2.0)
    assert found == [] and traj.info.rtol == REDO_RTOL
    energy = np.array([_total_energy(rubber, q, v) for q, v in zip(traj.q, traj.v,
                                                                     strict=True)])
    swing = energy[0] - min(float(pin.computePotentialEnergy(rubber.model, rubber.data, q))
                            + 0.5 * float(np.sum(rubber.stiffness * (q - rubber.q_ref) ** 2))
                            for q in traj.q)   # the largest kinetic energy's worth, J
    assert np.abs(energy - energy[0]).max() <= 0.01 * swing
    fixed, found = _run(rubber, 2.0, dt=traj.dt)
    assert len(found) == 1 and fixed.info.rtol is None
    assert fixed.info.energy_removed > LOSS_WARNING
    # a redo the limits refuse (a step budget, an rtol floor) gives that first run, warned
    for limits in (Limits(max_steps=1000), Limits(min_rtol=1e-2)):
        first, found = _run(rubber, 2.0, limits=limits)
        assert len(found) == 1 and first.info.rtol is None and not first.trusted
