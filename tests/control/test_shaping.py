"""Input shapers: their residual vibration against the closed forms, and a 90° hub slew whose
residual tip vibration the ZVD shaper cancels, in flexchain and in MuJoCo."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

import flexchain as fc
from flexchain.chain.chain import planar_matrices
from flexchain.control import closed_loop, shaping

from conftest import require_module


@pytest.mark.parametrize("zeta", [0.0, 0.05])
def test_zv_and_zvd_leave_no_vibration_at_their_frequency(zeta: float) -> None:
    for make in (shaping.zv, shaping.zvd):
        s = make(4.0, zeta)
        assert s.amplitudes.sum() == pytest.approx(1.0)
        assert s.residual(4.0, zeta) < 1e-12


def test_undamped_residuals_match_the_closed_forms() -> None:
    """Undamped, at frequency ratio r: ZV |cos(πr/2)|, ZVD cos²(πr/2) (Singer & Seering)."""
    r = np.linspace(0.5, 1.5, 11)
    assert np.allclose(shaping.zv(2.0).residual(2.0 * r), np.abs(np.cos(np.pi * r / 2)))
    assert np.allclose(shaping.zvd(2.0).residual(2.0 * r), np.cos(np.pi * r / 2) ** 2)


def test_ei_leaves_vtol_at_its_frequency_and_zeros_either_side() -> None:
    s = shaping.ei(3.0, 0.0, vtol=0.05)
    assert s.residual(3.0) == pytest.approx(0.05)
    band = 3.0 * np.linspace(0.85, 1.15, 301)
    assert s.residual(band).min() < 1e-3 and s.residual(band).max() <= 0.05 + 1e-9


def test_zvd_is_flat_at_its_damped_frequency() -> None:
    s, f, zeta, h = shaping.zvd(5.0, 0.1), 5.0, 0.1, 1e-4
    slope = (s.residual(f + h, zeta) - s.residual(f - h, zeta)) / (2 * h)
    assert abs(slope) < 1e-6


def test_robust_picks_the_shortest_shaper_for_the_band() -> None:
    assert len(shaping.robust(2.0, 0.0, 0.0).times) == 2           # ZV
    assert shaping.robust(2.0, 0.0, 0.1).duration == pytest.approx(0.5)   # ZVD, one period
    with pytest.raises(fc.errors.SpecError, match="error"):
        shaping.robust(2.0, 0.0, 0.9)


def test_two_shapers_in_series_cancel_both_modes() -> None:
    s = shaping.for_modes([2.0, 7.0], [0.01, 0.02], kind="zv")
    assert s.residual(2.0, 0.01) < 1e-12 and s.residual(7.0, 0.02) < 1e-12


def test_a_shaped_schedule_keeps_the_move() -> None:
    """A shaper sums to 1: the shaped bang-bang has the same impulse moments (same angle)."""
    bb = shaping.bang_bang(0.5, 1.0, 0.8)
    s = shaping.zvd(3.0, 0.02)
    shaped = s.shape(bb)
    t = np.linspace(-0.1, 1.5, 160001)
    dt = t[1] - t[0]

    def angle(f: Any) -> float:          # θ(T) = ∫∫τ/J = ∫(T − t)τ(t) dt / J
        tau = np.array([f(x) for x in t])
        return float(np.sum((t[-1] - t) * tau) * dt / 0.5)

    assert angle(shaped) == pytest.approx(angle(bb), rel=1e-3)
    assert angle(bb) == pytest.approx(1.0, rel=1e-3)


def test_a_shaped_reference_is_the_impulse_sum() -> None:
    """A reference angle f(t) (rad) for a PD target: Σ Aᵢ f(t − tᵢ), ramp to ramp."""
    s = shaping.zv(2.0)                                   # ½, ½ at 0 and 0.25 s

    def ramp(t: float) -> float:
        return min(max(t, 0.0), 1.0)

    shaped = s.shape(ramp)
    for t in (0.1, 0.5, 1.1, 2.0):
        assert float(shaped(t)) == pytest.approx(0.5 * ramp(t) + 0.5 * ramp(t - 0.25))
    pulse = s.shape(fc.analysis.Pulse(1.0, 0.0, 0.1))
    assert list(pulse.switch_times) == pytest.approx([0.0, 0.1, 0.25, 0.35])


# --- the slew ------------------------------------------------------------------------------

MOVE, TIME, RUN = math.pi / 2, 1.0, 1.8      # rad, s, s


@pytest.fixture(scope="module")
def slew_link() -> fc.FlexibleLink:
    """The paper-arm-sized strip on edge on a hub (examples/hub_slew.py), N = 20."""
    beam = fc.Beam.rectangular(length=0.5, width=0.001, thickness=0.08,
                               youngs_modulus=200e9, density=7850.0)
    return fc.FlexibleLink(beam, segments=20, plane="lateral",
                           hub=fc.Hub(inertia=5e-3, axis="z"), damping_ratio=0.01)


@pytest.fixture(scope="module")
def slews(slew_link: fc.FlexibleLink) -> dict[str, tuple[float, float]]:
    """Residual tip vibration (flexchain, MuJoCo) after the move, m, per torque profile."""
    require_module("mujoco", "mujoco")
    arm = fc.build(slew_link)
    inertia = planar_matrices(slew_link, hub=True)[0][0, 0]     # rigid, about the hub, kg·m²
    lin = arm.linearize(inputs=["hub_torque"], outputs=["tip_y"], gravity=False)
    p = lin.poles()
    p = p[p.imag > 1e-6]
    first = p[np.argmin(np.abs(p))]
    f1, z1 = abs(first) / (2 * math.pi), -first.real / abs(first)
    out = {}
    profiles = {"unshaped": shaping.bang_bang(inertia, MOVE, TIME)}
    for scale in (1.0, 0.9, 1.1):          # a shaper designed with a wrong frequency
        s = shaping.zvd(scale * f1, z1)
        profiles[f"zvd{scale}"] = s.shape(shaping.bang_bang(inertia, MOVE, TIME - s.duration))
    for name, torque in profiles.items():
        a = closed_loop.run_flexchain(arm, RUN, torque=torque)
        b = closed_loop.run_mujoco(slew_link, RUN, torque=torque)
        assert a.q[-1, 0] == pytest.approx(MOVE, abs=5e-3)      # ± the ringing
        assert b.q[-1, 0] == pytest.approx(MOVE, abs=5e-3)
        out[name] = (closed_loop.residual_vibration(a.times, a.deflection, TIME),
                     closed_loop.residual_vibration(b.times, b.deflection, TIME))
    return out


@pytest.mark.parametrize("sim", [0, 1], ids=["flexchain", "mujoco"])
def test_zvd_cancels_the_residual_vibration_of_a_slew(slews: dict, sim: int) -> None:
    unshaped = slews["unshaped"][sim]
    assert unshaped > 1e-3                                   # a millimetre-scale ringing
    assert slews["zvd1.0"][sim] <= 0.05 * unshaped
    assert slews["zvd0.9"][sim] <= 0.20 * unshaped
    assert slews["zvd1.1"][sim] <= 0.20 * unshaped


def test_flexchain_and_mujoco_agree_on_the_unshaped_ringing(slews: dict) -> None:
    a, b = slews["unshaped"]
    assert a == pytest.approx(b, rel=0.02)


def test_bad_shaper_input_names_the_field() -> None:
    with pytest.raises(fc.errors.SpecError, match="frequency"):
        shaping.zvd(-1.0)
    with pytest.raises(fc.errors.SpecError, match="damping_ratio"):
        shaping.zv(2.0, 1.5)
    with pytest.raises(fc.errors.SpecError, match="kind"):
        shaping.for_modes([2.0], kind="zvdd")
