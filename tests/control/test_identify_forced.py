"""Identification from the response to a known input (not a free decay): modes of a hub link
driven by a chirp torque, and a clamped strip's Young's modulus and payload from its response
to a chirp tip force, each simulated by flexchain's nonlinear model with measurement noise."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import pytest

import flexchain as fc
from flexchain.control import lqr
from flexchain.identify import fit_modes, identify
from flexchain.identify.frequencies import model_frequencies


def chirp(amplitude: float, f0: float, f1: float, sweep: float) -> Callable[[float], float]:
    """A linear sine sweep from f0 to f1 (Hz) over ``sweep`` s, then nothing."""
    def u(t: float) -> float:
        if t >= sweep:
            return 0.0
        return amplitude * float(np.sin(2 * np.pi * (f0 * t + (f1 - f0) * t * t / (2 * sweep))))
    return u


def noisy(y: np.ndarray, seed: int) -> np.ndarray:
    """1 % of the signal's range in white noise."""
    return y + 0.01 * np.abs(y).max() * np.random.default_rng(seed).standard_normal(y.size)


def test_a_chirp_torque_response_gives_the_hub_links_modes() -> None:
    """The hub link with a soft PD servo (its hub mode and first bending mode) driven by a
    known 0.3-20 Hz torque sweep; the truth is the poles of the linear model's first-order
    form (eigenvalues, which the fit never sees). Frequencies within 1 %, damping within 15 %,
    both within 5 of their standard deviations."""
    beam = fc.Beam.rectangular(length=0.5, width=0.001, thickness=0.08,
                               youngs_modulus=200e9, density=7850.0)
    link = fc.FlexibleLink(beam, segments=20, plane="lateral",
                           hub=fc.Hub(inertia=5e-3, axis="z"), damping_ratio=0.01)
    arm = fc.build(link)
    servo = fc.PD("hub", kp=1.0, kd=0.01, target=0.0)
    m, k, d, *_ = lqr.plant(arm, servo)
    n = len(m)
    a = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-np.linalg.solve(m, k), -np.linalg.solve(m, d)]])
    lam = np.linalg.eigvals(a)
    lam = lam[lam.imag > 0]
    lam = lam[np.argsort(np.abs(lam))][:2]
    f_true, z_true = np.abs(lam) / (2 * np.pi), -lam.real / np.abs(lam)
    u = chirp(0.02, 0.3, 20.0, 4.0)                       # N·m
    traj = arm.simulate(5.0, dt=1e-3, torque=lambda t, q, v: u(t), gravity=False,
                        progress=False, actuators=[servo])
    t = np.asarray(traj.times)
    y = noisy(np.asarray(traj.tip_positions)[:, 1], 0)    # tip across the beam, m
    fit = fit_modes(t, y, 2, input=u)
    assert fit.frequencies == pytest.approx(f_true, rel=0.01)
    assert fit.damping_ratios == pytest.approx(z_true, rel=0.15)
    assert np.all(np.abs(fit.frequencies - f_true) < 5 * fit.frequency_std)
    assert np.all(np.abs(fit.damping_ratios - z_true) < 5 * fit.damping_std)
    # the sampled input does as well as the function
    again = fit_modes(t, y, 2, input=np.array([u(ti) for ti in t]))
    assert again.frequencies == pytest.approx(fit.frequencies, rel=1e-9)


def test_identify_takes_a_forced_response() -> None:
    """The clamped paper strip (212 GPa, 0.23 kg payload; believed 200 GPa, 0.2 kg) driven
    by a known 0.5-30 Hz tip-force sweep: E and the payload within 1 % from the first two
    modes of its first joint angle (the root curvature a strain gauge reads)."""
    beam = fc.Beam.rectangular(0.5, 0.08, 0.001, 200e9, 7850.0)
    nominal = fc.FlexibleLink(beam, segments=20, tip_mass=0.2, damping_ratio=0.01)
    true_beam = dataclasses.replace(beam, youngs_modulus=212e9,
                                    shear_modulus=beam.shear_modulus * 212 / 200)
    true = dataclasses.replace(nominal, beam=true_beam, tip_mass=0.23, damping_ratio=0.007)
    u = chirp(0.05, 0.5, 30.0, 3.0)                       # N, across the strip
    traj = fc.build(true).simulate(4.0, dt=1e-3, tip_force=lambda t, q, v: [0.0, 0.0, u(t)],
                                   gravity=False, progress=False)
    t = np.asarray(traj.times)
    y = noisy(np.asarray(traj.q)[:, 0], 1)               # root curvature: a strain gauge
    ident = identify(nominal, t, y, modes=2, input=u)
    assert ident.parameters.values == pytest.approx([212e9, 0.23], rel=0.01)
    assert ident.modal.frequencies == pytest.approx(model_frequencies(true, 2), rel=0.01)


def test_an_input_of_the_wrong_length_names_the_field() -> None:
    t = np.arange(200) * 1e-3
    with pytest.raises(fc.errors.SpecError, match="input"):
        fit_modes(t, np.sin(30 * t), 1, input=np.ones(10))
