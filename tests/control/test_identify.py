"""Identification: frequencies and damping from a free decay, then Young's modulus and payload
from the frequencies, checked on synthetic decays and on a link measured in MuJoCo."""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import numpy as np
import pytest

import flexchain as fc
from flexchain.analysis import Pulse
from flexchain.control import closed_loop
from flexchain.identify import IdentifiabilityWarning, fit_frequencies, fit_modes, identify
from flexchain.identify.frequencies import model_frequencies

from conftest import require_module

TRUE_E, TRUE_PAYLOAD, TRUE_ZETA = 212e9, 0.23, 0.007     # Pa, kg, first-mode damping ratio


@pytest.fixture(scope="module")
def nominal() -> fc.FlexibleLink:
    """The paper strip (N = 20) as the user believes it is: 200 GPa, 0.2 kg, ζ = 0.01."""
    beam = fc.Beam.rectangular(0.5, 0.08, 0.001, 200e9, 7850.0)
    return fc.FlexibleLink(beam, segments=20, tip_mass=0.2, damping_ratio=0.01)


@pytest.fixture(scope="module")
def true_link(nominal: fc.FlexibleLink) -> fc.FlexibleLink:
    beam = dataclasses.replace(nominal.beam, youngs_modulus=TRUE_E,
                               shear_modulus=nominal.beam.shear_modulus * TRUE_E / 200e9)
    return dataclasses.replace(nominal, beam=beam, tip_mass=TRUE_PAYLOAD,
                               damping_ratio=TRUE_ZETA)


def test_model_frequencies_match_pinocchio(true_link: fc.FlexibleLink) -> None:
    """The fit's matrix path against the loaded model's eigenproblem (Pinocchio's CRBA)."""
    ref = fc.build(true_link).natural_frequencies(3)
    assert np.allclose(model_frequencies(true_link, 3), ref, rtol=1e-9)


def test_exact_frequencies_give_back_the_parameters(nominal: fc.FlexibleLink,
                                                    true_link: fc.FlexibleLink) -> None:
    f = model_frequencies(true_link, 3)
    fit = fit_frequencies(nominal, f, 1e-4 * f, modes=[1, 2, 3])
    assert fit.values == pytest.approx([TRUE_E, TRUE_PAYLOAD], rel=1e-7)
    assert fit.identifiable and fit.chi2 < 1e-6


def test_a_subset_of_modes_will_do(nominal: fc.FlexibleLink, true_link: fc.FlexibleLink) -> None:
    f = model_frequencies(true_link, 3)[[0, 2]]
    fit = fit_frequencies(nominal, f, 1e-4 * f, modes=[1, 3])
    assert fit.values == pytest.approx([TRUE_E, TRUE_PAYLOAD], rel=1e-7)


def test_free_hub_frequencies_give_the_hub_inertia() -> None:
    """The hub link turning freely: E and the hub inertia from its first two bending modes;
    the matrix path against Pinocchio's free-hub modes."""
    beam = fc.Beam.rectangular(0.5, 0.001, 0.08, 200e9, 7850.0)
    nominal = fc.FlexibleLink(beam, segments=20, plane="lateral", hub=fc.Hub(5e-3, "z"))
    true = dataclasses.replace(nominal, hub=fc.Hub(6.5e-3, "z"),
                               beam=dataclasses.replace(beam, youngs_modulus=195e9))
    f = model_frequencies(true, 2, hub=True)
    assert np.allclose(f, fc.build(true).natural_frequencies(3, actuated="free")[1:], rtol=1e-9)
    fit = fit_frequencies(nominal, f, 1e-4 * f, parameters=["youngs_modulus", "hub_inertia"],
                          hub=True)
    assert fit.values == pytest.approx([195e9, 6.5e-3], rel=1e-6)


def test_one_frequency_cannot_separate_two_parameters(nominal: fc.FlexibleLink) -> None:
    with pytest.warns(IdentifiabilityWarning, match="cannot separate"):
        fit = fit_frequencies(nominal, [1.7], 0.01)
    assert not fit.identifiable


def test_damped_sinusoids_are_recovered_with_their_uncertainty() -> None:
    """Two closed-form damped modes in white noise: estimates within 4 σ, σ from the fit."""
    t = np.arange(3000) * 2e-3
    f, z = np.array([2.0, 11.0]), np.array([0.01, 0.05])
    wn = 2 * np.pi * f
    y = sum(a * np.exp(-zi * w * t) * np.cos(w * np.sqrt(1 - zi ** 2) * t + ph)
            for a, zi, w, ph in zip((1.0, 0.6), z, wn, (0.3, -1.0), strict=True))
    noisy = y + 0.01 * np.random.default_rng(1).standard_normal(t.size)
    fit = fit_modes(t, noisy, 2)
    assert np.all(np.abs(fit.frequencies - f) < 4 * fit.frequency_std)
    assert np.all(np.abs(fit.damping_ratios - z) < 4 * fit.damping_std)
    assert fit.noise == pytest.approx(0.01, rel=0.1)


# --- measured in MuJoCo ---------------------------------------------------------------------

SAMPLE, RECORD, START = 2e-3, 6.0, 0.05       # s: sampling, length, the decay fitted from
SEEDS = range(50)


@pytest.fixture(scope="module")
def decay(true_link: fc.FlexibleLink) -> tuple[np.ndarray, np.ndarray]:
    """Tip acceleration (m/s², accelerometer at the tip site) after a 5 N, 4 ms tip tap, from
    MuJoCo on the exported true link; the noise is added per seed."""
    require_module("mujoco", "mujoco")
    run = closed_loop.run_mujoco(true_link, RECORD, tip_force=Pulse([0.0, 0.0, 5.0], 0.0, 4e-3),
                                 sample=SAMPLE)
    assert run.acceleration is not None
    keep = run.times >= START
    return run.times[keep], run.acceleration[keep, 2]


@pytest.fixture(scope="module")
def fits(nominal: fc.FlexibleLink, decay: tuple[np.ndarray, np.ndarray]) -> list:
    t, a = decay
    noise = 0.01 * np.abs(a).max()            # 1 % of the accelerometer's range
    out = []
    with warnings.catch_warnings():
        warnings.simplefilter("error", IdentifiabilityWarning)
        for seed in SEEDS:
            y = a + noise * np.random.default_rng(seed).standard_normal(a.size)
            out.append(identify(nominal, t, y, modes=2))
    return out


def test_identification_recovers_the_true_link(fits: list, true_link: fc.FlexibleLink) -> None:
    ratio = model_frequencies(true_link, 2) / model_frequencies(true_link, 1)[0]
    zeta_true = TRUE_ZETA * ratio                  # stiffness-proportional: ζᵢ = ζ₁ωᵢ/ω₁
    for ident in fits:
        e, m = ident.parameters.values
        assert e == pytest.approx(TRUE_E, rel=0.01)
        assert m == pytest.approx(TRUE_PAYLOAD, rel=0.01)
        assert ident.modal.damping_ratios == pytest.approx(zeta_true, rel=0.15)
        assert ident.link.damping_ratio == pytest.approx(TRUE_ZETA, rel=0.15)


def test_the_95_percent_intervals_hold_the_truth(fits: list, true_link: fc.FlexibleLink) -> None:
    ratio = model_frequencies(true_link, 2) / model_frequencies(true_link, 1)[0]
    zeta_true = TRUE_ZETA * ratio
    inside = np.zeros(4)
    for ident in fits:
        lo_e, hi_e = ident.parameters.interval("youngs_modulus")
        lo_m, hi_m = ident.parameters.interval("tip_mass")
        z, sz = ident.modal.damping_ratios, ident.modal.damping_std
        inside += [lo_e <= TRUE_E <= hi_e, lo_m <= TRUE_PAYLOAD <= hi_m,
                   *(np.abs(z - zeta_true) <= 1.959964 * sz)]
    assert np.all(inside >= 0.9 * len(fits)), inside


def test_report_and_figure(fits: list, tmp_path: Path) -> None:
    require_module("matplotlib", "plot")
    from flexchain.view.plots import save_figure

    ident = fits[0]
    text = ident.report()
    assert "E" in text and "payload" in text and "GPa" in text and "Rayleigh" in text
    path = save_figure(ident.figure(), tmp_path / "fit.png")
    assert path.stat().st_size > 1000


def test_bad_input_names_the_field(nominal: fc.FlexibleLink) -> None:
    with pytest.raises(fc.errors.SpecError, match="parameters"):
        fit_frequencies(nominal, [1.7, 16.0], 0.01, parameters=["density"])
    with pytest.raises(fc.errors.SpecError, match="hub_inertia"):
        fit_frequencies(nominal, [1.7, 16.0], 0.01, parameters=["hub_inertia"])
    with pytest.raises(fc.errors.SpecError, match="sigma"):
        fit_frequencies(nominal, [1.7, 16.0], [0.01, -1.0])
    with pytest.raises(fc.errors.SpecError, match="times"):
        fit_modes(np.r_[0.0, 1.0, 3.0, *np.arange(4.0, 30.0)], np.zeros(29))
