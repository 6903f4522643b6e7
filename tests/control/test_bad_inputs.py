"""Bad input to the identification and control design is refused, naming the field.

A measurement, a weight or a sensor list that cannot give a result raises a FlexchainError
(SpecError for a malformed value) that says what to change, not a NumPy or SciPy error from
inside the fit or the Riccati solve.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import flexchain as fc
from flexchain.control import lqr, shaping
from flexchain.errors import FlexchainError, SpecError
from flexchain.identify import fit_frequencies, fit_modes

BEAM = fc.Beam.rectangular(0.5, 0.001, 0.08, youngs_modulus=200e9, density=7850.0)
LINK = fc.FlexibleLink(BEAM, segments=6, plane="lateral", tip_mass=0.05)
MEASURED = np.array([3.0, 20.0, 60.0])                     # Hz


@pytest.mark.parametrize("kwargs, field", [
    ({"sigma": [0.1, 0.1]}, "sigma"),                      # two for three frequencies
    ({"sigma": []}, "sigma"),
    ({"sigma": 0.1, "modes": [1, math.nan, 3]}, "modes"),
    ({"sigma": 0.1, "modes": [1.7, 2, 3]}, "modes"),
    ({"sigma": 0.1, "parameters": ["tip_mass", "tip_mass"]}, "parameters"),
    ({"sigma": 0.1, "parameters": []}, "parameters"),
])
def test_a_malformed_frequency_fit_names_its_field(kwargs, field):
    with pytest.raises(SpecError) as info:
        fit_frequencies(LINK, MEASURED, **kwargs)
    assert info.value.field == field


def test_frequencies_out_of_order_without_mode_numbers_are_refused():
    with pytest.raises(SpecError, match="increasing frequencies"):
        fit_frequencies(LINK, [34.0, 4.8], 0.1)


def test_a_noise_free_decay_gives_its_two_modes_not_a_spurious_one():
    # two modes, no noise at all: an extra pole fitted along must not stand in for the second
    t = np.arange(0.0, 2.0, 1e-3)

    def mode(f: float, zeta: float) -> np.ndarray:       # natural frequency f, Hz
        w = 2 * math.pi * f
        return np.exp(-zeta * w * t) * np.cos(w * math.sqrt(1 - zeta * zeta) * t)

    y = mode(5.0, 0.02) + 0.3 * mode(31.0, 0.01)
    fit = fit_modes(t, y, 2)
    assert fit.frequencies == pytest.approx([5.0, 31.0], rel=1e-6)
    assert fit.damping_ratios == pytest.approx([0.02, 0.01], rel=1e-4)


@pytest.mark.parametrize("kwargs, field", [({"extra": 1.5}, "extra"), ({"extra": -1}, "extra")])
def test_a_malformed_decay_fit_names_its_field(kwargs, field):
    t = np.arange(0.0, 1.0, 1e-3)
    with pytest.raises(SpecError) as info:
        fit_modes(t, np.sin(20 * t) * np.exp(-t), 1, **kwargs)
    assert info.value.field == field


def test_a_flat_signal_is_refused():
    t = np.arange(0.0, 1.0, 1e-3)
    with pytest.raises(SpecError) as info:
        fit_modes(t, np.ones_like(t), 1)
    assert info.value.field == "signal"


def test_a_shaper_for_three_modes_wants_one_damping_ratio_or_three():
    with pytest.raises(SpecError) as info:
        shaping.for_modes([5.0, 30.0, 70.0], [0.01, 0.02])
    assert info.value.field == "damping_ratios"


@pytest.fixture(scope="module")
def hub_link() -> fc.FlexibleLink:
    return fc.FlexibleLink(BEAM, segments=6, plane="lateral", tip_mass=0.05,
                           hub=fc.Hub(0.01, damping=0.01, axis="z"), damping_ratio=0.01)


def test_a_strain_gauge_alone_on_a_free_hub_says_what_to_add(hub_link):
    # a root strain gauge cannot see the free hub's rotation: no Kalman filter exists
    with pytest.raises(FlexchainError, match="hub_angle"):
        lqr.design_lqr(fc.build(hub_link), hub_link, modes=2)


@pytest.mark.parametrize("kwargs, field", [({"noise": [1e-6, 1e-6]}, "noise"),
                                           ({"noise": []}, "noise"),
                                           ({"torque_noise": "x"}, "torque_noise"),
                                           ({"sensors": ()}, "sensors")])
def test_malformed_observer_settings_name_their_field(hub_link, kwargs, field):
    servo = fc.PD("hub", kp=1.0, kd=0.01, target=0.0)
    with pytest.raises(SpecError) as info:
        lqr.design_lqr(fc.build(hub_link), hub_link, modes=2, pd=servo, **kwargs)
    assert info.value.field == field
