"""Cross-sections against tabulated values, and their validation messages."""

from __future__ import annotations

import math

import numpy as np
import pytest

import flexchain as fc
from flexchain.description.section import saint_venant_torsion_constant

#: Saint-Venant torsion J = β·a·b³ of a solid a × b rectangle (a ≥ b): Timoshenko & Goodier,
#: Theory of Elasticity, table of §109 (also Roark's): a/b → β.
BETA = {1.0: 0.1406, 1.5: 0.196, 2.0: 0.229, 2.5: 0.249, 3.0: 0.263, 4.0: 0.281, 5.0: 0.291,
        10.0: 0.312}


@pytest.mark.parametrize("ratio, beta", sorted(BETA.items()))
def test_saint_venant_torsion_against_the_table(ratio: float, beta: float) -> None:
    b = 0.004
    a = ratio * b
    j = saint_venant_torsion_constant(a, b)
    # The table is printed to 3-4 digits: half a unit of its last digit.
    assert j / (a * b**3) == pytest.approx(beta, abs=6e-4)
    assert saint_venant_torsion_constant(b, a) == j                  # either order
    assert fc.description.section.Rectangular(width=b, thickness=a).J == j


def test_thin_strip_torsion_tends_to_ab3_over_3() -> None:
    # a/b → ∞: J → a b³/3 (1 − 0.630 b/a)
    a, b = 1.0, 0.001
    assert saint_venant_torsion_constant(a, b) == pytest.approx(a * b**3 / 3 * (1 - 0.630 * b / a),
                                                                rel=1e-6)


def test_round_section_constants() -> None:
    d = 0.012
    c = fc.description.section.Circular(d)
    assert c.I_y == c.I_z == pytest.approx(math.pi * d**4 / 64, rel=1e-15)
    assert c.J == pytest.approx(math.pi * d**4 / 32, rel=1e-15)
    t = fc.description.section.Tube(0.02, 0.015)
    assert t.J == pytest.approx(math.pi * (0.02**4 - 0.015**4) / 32, rel=1e-15)
    assert t.I_z == pytest.approx(math.pi * (0.02**4 - 0.015**4) / 64, rel=1e-15)


def test_dimensions_are_stored_as_python_floats() -> None:
    # NumPy scalars or ints in, plain floats out: the URDF writer prints them with repr().
    sections = [fc.description.section.Rectangular(np.float64(0.08), 1), fc.description.section.Circular(np.float32(0.5)),
                fc.description.section.Tube(np.float64(0.02), np.float32(0.01))]
    for sec in sections:
        for name, value in sec.parameters().items():
            assert type(getattr(sec, name)) is float and type(value) is float, (sec, name)
    beam = fc.Beam.rectangular(np.float64(0.5), np.float64(0.08), np.float64(0.001), 200e9, 7850)
    text = fc.urdf_string(fc.FlexibleLink(beam, segments=2))
    assert "np.float" not in text and "float64" not in text
    assert fc.load(text).link == fc.FlexibleLink(beam, segments=2)


@pytest.mark.parametrize("make, match", [
    (lambda: fc.description.section.Rectangular(-0.08, 0.001), r"^width = -0\.08\b"),
    (lambda: fc.description.section.Rectangular(0.08, 0.0), r"^thickness = 0\.0\b"),
    (lambda: fc.description.section.Circular(math.nan), r"^diameter = nan\b"),
    (lambda: fc.description.section.Tube(-0.02, 0.01), r"^outer_diameter = -0\.02\b"),
    (lambda: fc.description.section.Tube(0.02, -0.01), r"^inner_diameter = -0\.01\b"),
    (lambda: fc.description.section.Tube(0.02, 0.03), r"^inner_diameter = 0\.03.*\(0, outer_diameter = 0\.02\)"),
    (lambda: fc.description.section.Tube(0.02, 0.02), r"^inner_diameter = 0\.02.*\(0, outer_diameter = 0\.02\)"),
])
def test_bad_dimensions_name_the_field_value_and_range(make, match: str) -> None:
    with pytest.raises(fc.SpecError, match=match):
        make()
