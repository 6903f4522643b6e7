"""Natural frequencies against Euler-Bernoulli theory and the independent planar chain.

Tolerances: the Hencky chain's frequencies converge as e_k(N) ≈ c_k/N². The constants c_k were
measured at N = 25, 50, 100 (cantilever: c = 0.229, 0.794, 1.299 at N = 25, falling to 0.222,
0.743, 1.179 at N = 100 as the 1/N⁴ term fades); each test allows 2.5 × c_k/N² with c_k the
largest value seen, so a 1/N² error of the size theory predicts passes and a bug that adds a
relative error above ~1e-4 at N = 100 does not.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg

import flexchain as fc
from flexchain import analytic
import reference_beam as rb
import reference_planar as rp

#: Largest measured c_k = e_k·N² (see the module docstring), per mode.
C_CANTILEVER = (0.23, 0.80, 1.30)
C_TIP_MASS = (0.18, 0.69)
C_FREE_HUB = (0.15, 0.82)
MARGIN = 2.5


def _slewing_beam() -> fc.Beam:
    # The paper's strip standing on edge: thin horizontally, so it bends in the lateral plane.
    return fc.Beam.rectangular(length=0.5, width=0.001, thickness=0.08, youngs_modulus=200e9,
                               density=7850.0)


def test_analytic_frequency_equations() -> None:
    # The clamped-free roots of 1 + cos λ cosh λ = 0 as tabulated (e.g. Blevins), written here
    # rather than taken from the module's own table.
    clamped = (1.87510407, 4.69409113, 7.85475744, 10.99554073)
    np.testing.assert_allclose(analytic.beam_beta_l(4), clamped, atol=1e-8)
    np.testing.assert_allclose(analytic.CANTILEVER_BETA_L, clamped, atol=1e-8)
    # hub inertia → ∞ is the clamped beam, → 0 the pinned-free one (βL = 3.9266).
    np.testing.assert_allclose(analytic.beam_beta_l(3, hub_inertia_ratio=1e12), clamped[:3],
                               atol=1e-6)
    assert analytic.beam_beta_l(1, hub_inertia_ratio=0.0)[0] == pytest.approx(3.9266, abs=1e-4)
    for mu in (0.2, 1.0, 5.0):
        for lam in analytic.beam_beta_l(3, mass_ratio=mu):
            # the tip-mass frequency equation, written out here (not the module's function)
            f = (1 + math.cos(lam) * math.cosh(lam)
                 + mu * lam * (math.cos(lam) * math.sinh(lam) - math.sin(lam) * math.cosh(lam)))
            assert abs(f) < 1e-9 * math.cosh(lam)
        for lam in (0.5, 2.0, 3.3):                      # and the module's equation off its roots
            f = (1 + math.cos(lam) * math.cosh(lam)
                 + mu * lam * (math.cos(lam) * math.sinh(lam) - math.sin(lam) * math.cosh(lam)))
            assert analytic.tip_mass_frequency_equation(lam, mu) == pytest.approx(f, rel=1e-12)
    # Tabulated: μ = 1 gives β₁L = 1.2479 (e.g. Blevins, Formulas for natural frequency).
    assert analytic.beam_beta_l(1, mass_ratio=1.0)[0] == pytest.approx(1.2479, abs=1e-4)
    # ... and every equation against the independent roots of tests/reference_beam.py
    for mu in (0.0, 0.2, 1.0, 5.0):
        np.testing.assert_allclose(analytic.beam_beta_l(3, mass_ratio=mu),
                                   rb.cantilever_beta_l(3, mu), rtol=1e-9)
    for r in (1e-3, 0.1, 0.5, 10.0):
        np.testing.assert_allclose(analytic.beam_beta_l(2, hub_inertia_ratio=r),
                                   rb.hub_beam_beta_l(2, r), rtol=1e-9)


def test_cantilever_frequencies_and_order(paper_beam: fc.Beam) -> None:
    ref = rb.cantilever_frequencies(paper_beam.length, paper_beam.EI,
                                    paper_beam.mass_per_length, 3) / (2 * math.pi)
    errors = {}
    for n in (25, 50, 100):
        f = fc.build(fc.FlexibleLink(paper_beam, segments=n)).natural_frequencies(3)
        errors[n] = f / ref - 1
        bound = MARGIN * np.array(C_CANTILEVER) / n**2
        assert np.all((0 < errors[n]) & (errors[n] < bound)), (n, errors[n], bound)
    for n in (25, 50):
        ratio = errors[n] / errors[2 * n]
        assert np.all((3.8 <= ratio) & (ratio <= 4.4)), ratio  # second order (measured 4.03–4.33)


@pytest.mark.parametrize("mu", [0.2, 1.0, 5.0])
def test_tip_mass_frequencies(paper_beam: fc.Beam, mu: float) -> None:
    m = mu * paper_beam.mass
    ref = rb.cantilever_frequencies(paper_beam.length, paper_beam.EI, paper_beam.mass_per_length,
                                    2, tip_mass=m) / (2 * math.pi)
    f = fc.build(fc.FlexibleLink(paper_beam, segments=100, tip_mass=m)).natural_frequencies(2)
    error = f / ref - 1
    assert np.all((0 < error) & (error < MARGIN * np.array(C_TIP_MASS) / 100**2)), error


def test_locked_hub_gives_clamped_frequencies() -> None:
    beam = _slewing_beam()
    clamped = fc.build(fc.FlexibleLink(beam, segments=40, plane="lateral", tip_mass=0.1))
    hub = fc.build(fc.FlexibleLink(beam, segments=40, plane="lateral", tip_mass=0.1,
                                   hub=fc.Hub(inertia=2e-3, axis="z")))
    np.testing.assert_allclose(hub.natural_frequencies(5, actuated="locked"),
                               clamped.natural_frequencies(5), rtol=1e-10)


@pytest.mark.parametrize("hub_inertia", [1e-4, 1e-3, 1e-2])
def test_free_hub_frequencies(hub_inertia: float) -> None:
    beam = _slewing_beam()
    model = fc.build(fc.FlexibleLink(beam, segments=100, plane="lateral",
                                     hub=fc.Hub(inertia=hub_inertia, axis="z")))
    f = model.natural_frequencies(3, actuated="free")
    assert f[0] == 0.0                                        # the rigid slewing mode
    mu = beam.mass_per_length
    lam = rb.hub_beam_beta_l(2, hub_inertia / (mu * beam.length**3))
    ref = lam**2 * math.sqrt(beam.EI_z / (mu * beam.length**4)) / (2 * math.pi)
    error = f[1:] / ref - 1
    assert np.all(np.abs(error) < MARGIN * np.array(C_FREE_HUB) / 100**2), error


def test_hub_mass_matrix_matches_planar_formula() -> None:
    link = fc.FlexibleLink(_slewing_beam(), segments=7, plane="lateral", tip_mass=0.3,
                           tip_inertia=(1e-5, 2e-5, 3e-5), hub=fc.Hub(inertia=1e-3, axis="z"))
    model = fc.build(link)
    m = pin.crba(model.model, model.data, model.neutral())
    m = np.triu(m) + np.triu(m, 1).T
    beam = link.beam
    ref = rp.straight_chain(beam.length, beam.EI_z, beam.mass_per_length, 7, "hencky",
                            lambda mm, ll: rb.box_inertia(mm, ll, 0.001, 0.08)[2], 0.3, 3e-5,
                            hub_inertia=1e-3)
    np.testing.assert_allclose(m, ref.mass_matrix(np.zeros(8)), rtol=1e-12, atol=1e-16)
    np.testing.assert_allclose(model.stiffness, ref.stiffness_vector(), rtol=1e-14)
    # the code's own planar formula (used for ω₁ of the damping ratio) agrees too
    np.testing.assert_allclose(fc.chain.chain.planar_matrices(link, hub=True)[0], m, rtol=1e-12, atol=1e-16)


def test_modes_about_gravity_equilibrium(paper_beam: fc.Beam) -> None:
    model = fc.build(fc.FlexibleLink(paper_beam, segments=30, tip_mass=0.2))
    eq = model.static_equilibrium()
    straight = model.modes(2)
    loaded = model.modes(2, about=eq)
    # The sagging tip tilts the weight along the beam, which then hangs partly in tension: the
    # gravity stiffness raises the first frequency a little (checked against a nonlinear
    # simulation in test_simulate.py).
    assert 1.0 < loaded.frequencies[0] / straight.frequencies[0] < 1.05
    # The result's load is used: about=eq equals about=q with gravity (no tip load here).
    np.testing.assert_allclose(model.natural_frequencies(2, about=eq.q), loaded.frequencies,
                               rtol=1e-12)


def test_mode_shapes_and_modal_mass(paper_beam: fc.Beam) -> None:
    link = fc.FlexibleLink(paper_beam, segments=60, tip_mass=0.0)
    model = fc.build(link)
    md = model.modes(2)
    # First mode: tip moves most, normalized to 1 m; its modal mass is that of the continuous
    # cantilever normalized at the tip: ρAL/4.
    np.testing.assert_allclose(md.displacements[0][-1], [0, 0, 1], atol=1e-12)
    assert md.modal_masses[0] == pytest.approx(paper_beam.mass / 4, rel=1e-3)
    # Euler-Bernoulli mode shape of the first mode.
    lam = rb.cantilever_beta_l(1)[0]
    x = model.centerline(model.neutral())[:, 0] / paper_beam.length
    sigma = (math.cosh(lam) + math.cos(lam)) / (math.sinh(lam) + math.sin(lam))
    shape = (np.cosh(lam * x) - np.cos(lam * x) - sigma * (np.sinh(lam * x) - np.sin(lam * x)))
    shape /= shape[-1]
    np.testing.assert_allclose(md.displacements[0][:, 2], shape, atol=2e-4)
    # Mass orthogonality
    m = pin.crba(model.model, model.data, model.neutral())
    m = np.triu(m) + np.triu(m, 1).T
    assert abs(md.shapes[:, 0] @ m @ md.shapes[:, 1]) < 1e-10 * md.modal_masses[0]


def test_critical_step_grows_like_n_squared(paper_beam: fc.Beam) -> None:
    steps = {n: fc.build(fc.FlexibleLink(paper_beam, segments=n, tip_mass=0.2))
             .critical_time_step() for n in (25, 50, 100)}
    assert 3.6 < steps[25] / steps[50] < 4.4 and 3.6 < steps[50] / steps[100] < 4.4
    # 2/ω_max of the independent planar chain (its highest, zigzag mode)
    ref = rp.straight_chain(paper_beam.length, paper_beam.EI, paper_beam.mass_per_length, 50,
                            "hencky", lambda m, l: rb.box_inertia(m, l, 0.08, 0.001)[1], 0.2)
    w2 = scipy.linalg.eigh(np.diag(ref.k), ref.mass_matrix(np.zeros(50)), eigvals_only=True)
    assert steps[50] == pytest.approx(2 / math.sqrt(w2[-1]), rel=1e-9)


def test_bad_mode_arguments(paper_beam: fc.Beam) -> None:
    model = fc.build(fc.FlexibleLink(paper_beam, segments=5))
    with pytest.raises(fc.errors.SpecError, match="count"):
        model.modes(0)
    with pytest.raises(fc.errors.SpecError, match="actuated"):
        model.modes(2, actuated="loose")


def test_unstable_configuration_is_reported(paper_beam: fc.Beam) -> None:
    # A vertical arm on a free hub under gravity falls over: no stable modes.
    link = fc.FlexibleLink(paper_beam, segments=5, tip_mass=0.2, hub=fc.Hub(1e-3, axis="y"))
    model = fc.build(link)
    upright = model.neutral()
    upright[0] = -math.pi / 2                                   # hub turned: the beam points up
    with pytest.raises(fc.analysis.modes.UnstableConfigurationError, match="not a stable"):
        model.modes(2, about=upright, actuated="free")
    model.modes(2, about=upright, actuated="locked")            # held by the motor: fine
