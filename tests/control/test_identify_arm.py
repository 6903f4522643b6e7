"""Identification of an arm: Young's modulus and payload of a two-link flexible arm from its
natural frequencies (driven joints held), checked against an eigenproblem of the true arm's
Pinocchio mass matrix and spring stiffness solved here."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg

import flexchain as fc
from flexchain.identify import IdentifiabilityWarning, fit_frequencies, identify

E_NOMINAL, PAYLOAD_NOMINAL = 70e9, 0.1            # Pa, kg
E_TRUE, PAYLOAD_TRUE = 1.05 * E_NOMINAL, 1.2 * PAYLOAD_NOMINAL


def arm(youngs_modulus: float, payload: float) -> fc.Arm:
    """Shoulder, 0.4 m aluminium strip, elbow, 0.3 m strip, payload; both joints about y,
    both strips bending in the vertical plane, 6 segments each."""
    upper = fc.Beam.rectangular(0.4, 0.03, 0.004, youngs_modulus, 2700.0)
    fore = fc.Beam.rectangular(0.3, 0.02, 0.003, youngs_modulus, 2700.0)
    return fc.Arm((fc.DrivenJoint("shoulder", axis="y"),
                   fc.FlexibleLink(upper, segments=6, name_prefix="upper_"),
                   fc.DrivenJoint("elbow", axis="y"),
                   fc.FlexibleLink(fore, segments=6, name_prefix="fore_")),
                  payload_mass=payload)


def reference_frequencies(target: fc.Arm, count: int) -> np.ndarray:
    """The first ``count`` frequencies (Hz) of the true arm, straight, driven joints held:
    the generalized eigenproblem K φ = ω² M φ on the elastic joints, M from Pinocchio's CRBA
    of the loaded model at the straight shape, K its diagonal spring stiffness."""
    model = fc.build(target)
    mass = pin.crba(model.model, model.model.createData(), np.asarray(model.q_ref))
    keep = np.flatnonzero(model.elastic)
    m = 0.5 * (mass + mass.T)[np.ix_(keep, keep)]
    k = np.diag(np.asarray(model.stiffness)[keep])
    w2 = scipy.linalg.eigh(k, m, eigvals_only=True)
    return np.sqrt(w2[:count]) / (2.0 * math.pi)


@pytest.fixture(scope="module")
def measured() -> np.ndarray:
    return reference_frequencies(arm(E_TRUE, PAYLOAD_TRUE), 3)


def test_exact_frequencies_give_back_the_arm(measured: np.ndarray) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error", IdentifiabilityWarning)
        fit = fit_frequencies(arm(E_NOMINAL, PAYLOAD_NOMINAL), measured, 1e-4 * measured)
    assert fit.values == pytest.approx([E_TRUE, PAYLOAD_TRUE], rel=1e-6)
    assert isinstance(fit.link, fc.Arm) and fit.link.payload_mass == pytest.approx(PAYLOAD_TRUE,
                                                                                   rel=1e-6)
    for part in fit.link.flexible_links:        # one material: every strip's E and G scaled
        assert isinstance(part.beam, fc.Beam)
        assert part.beam.youngs_modulus == pytest.approx(E_TRUE, rel=1e-6)
    assert fit.identifiable and fit.chi2 < 1e-6


def test_one_frequency_cannot_separate_two_parameters(measured: np.ndarray) -> None:
    with pytest.warns(IdentifiabilityWarning, match="cannot separate"):
        fit = fit_frequencies(arm(E_NOMINAL, PAYLOAD_NOMINAL), measured[:1], 1e-3 * measured[:1])
    assert not fit.identifiable


def test_a_decay_identifies_the_arm_and_its_damping(measured: np.ndarray) -> None:
    """Two closed-form damped modes at the true arm's first two frequencies: the fitted arm
    has the true E and payload, and every strip the first mode's damping ratio."""
    t = np.arange(4000) * 2e-3                                                   # s
    zeta = (0.01, 0.02)
    y = sum(a * np.exp(-z * 2 * math.pi * f * t)
            * np.sin(2 * math.pi * f * math.sqrt(1 - z * z) * t)
            for a, z, f in zip((1.0, 0.5), zeta, measured[:2], strict=True))
    ident = identify(arm(E_NOMINAL, PAYLOAD_NOMINAL), t, y, modes=2)
    assert isinstance(ident.link, fc.Arm)
    assert ident.parameters.values == pytest.approx([E_TRUE, PAYLOAD_TRUE], rel=1e-4)
    assert all(p.damping_ratio == pytest.approx(zeta[0], rel=1e-3)
               for p in ident.link.flexible_links)
    assert "payload" in ident.report()


def test_an_arm_refuses_what_it_does_not_have() -> None:
    nominal = arm(E_NOMINAL, PAYLOAD_NOMINAL)
    with pytest.raises(fc.errors.SpecError, match="hub_inertia.*youngs_modulus or tip_mass"):
        fit_frequencies(nominal, [4.0, 27.0], 0.01, parameters=["youngs_modulus", "hub_inertia"])
    stepped = fc.Arm((fc.DrivenJoint("shoulder", axis="y"),
                      fc.FlexibleLink(fc.SteppedBeam(
                          (nominal.flexible_links[0].beam,) * 2), segments=6,
                          name_prefix="upper_")), payload_mass=0.1)
    with pytest.raises(fc.errors.SpecError, match=r"parts\[1\]\.beam"):
        fit_frequencies(stepped, [4.0, 27.0], 0.01)
