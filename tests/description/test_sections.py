"""Cross-sections against tabulated values, and their validation messages.

Dimensions whose area, second moments or torsion constant overflow (to inf, or with
``OverflowError`` from ``**``) or underflow (to 0) are refused; the references are the textbook
formulas written out here (A = w·t, I_y = w·t³/12, A = πd²/4, I = πd⁴/64, tube:
π(do⁴ − di⁴)/64) evaluated in Python floats, so each test states *why* the section is refused.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import flexchain as fc
from flexchain.description.section import Circular, Rectangular, Tube, saint_venant_torsion_constant
from flexchain.errors import SpecError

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
    with pytest.raises(fc.errors.SpecError, match=match):
        make()


# -- sections at the edge of the float range ---------------------------------------------------


def _refusal(make, *args: float) -> SpecError:
    with pytest.raises(SpecError) as info:
        make(*args)
    return info.value


def test_rectangle_whose_area_overflows_names_the_largest_dimension() -> None:
    w, t = 1e200, 1e150
    assert math.isinf(w * t)                          # A = w·t overflows (no exception: a product)
    err = _refusal(Rectangular, w, t)
    assert err.field == "width" and err.value == w
    assert err.valid == ("dimensions whose area is a finite number > 0 m² "
                         f"(width = {w!r} m, thickness = {t!r} m give area = inf)")
    assert str(err).startswith(f"width = {w!r} is invalid: expected dimensions whose area")


def test_rectangle_whose_area_underflows_names_the_smallest_dimension() -> None:
    w, t = 1e-170, 1e-200
    assert w * t == 0.0                               # A = w·t underflows to 0
    err = _refusal(Rectangular, w, t)
    assert err.field == "thickness" and err.value == t
    assert err.valid == ("dimensions whose area is a finite number > 0 m² "
                         f"(width = {w!r} m, thickness = {t!r} m give area = 0.0)")


def test_rectangle_whose_I_y_overflows_in_a_power_is_refused_not_crashed() -> None:
    # A = w·t = 1e105 is fine; t³ raises OverflowError in Python (float ** does, * does not).
    w, t = 1e-5, 1e110
    assert math.isfinite(w * t)
    with pytest.raises(OverflowError):
        t ** 3
    err = _refusal(Rectangular, w, t)
    assert err.field == "thickness" and err.value == t
    assert err.valid.startswith("dimensions whose I_y is a finite number > 0 m⁴ (")
    assert err.valid.endswith("give I_y = inf)")


def test_rectangle_whose_I_z_underflows_names_the_smallest_dimension() -> None:
    # A = 1e-105, I_y = w·t³/12 ≈ 8e-96 are fine; I_z = t·w³/12 = 1e-345/12 underflows to 0.
    w, t = 1e-115, 1e10
    assert w * t > 0.0 and w * t**3 / 12.0 > 0.0 and t * w**3 / 12.0 == 0.0
    err = _refusal(Rectangular, w, t)
    assert err.field == "width" and err.value == w
    assert err.valid == ("dimensions whose I_z is a finite number > 0 m⁴ "
                         f"(width = {w!r} m, thickness = {t!r} m give I_z = 0.0)")


def test_circle_whose_area_overflows_is_refused_on_its_diameter() -> None:
    d = 1e200
    with pytest.raises(OverflowError):
        d ** 2                                        # A = πd²/4: the power overflows
    err = _refusal(Circular, d)
    assert err.field == "diameter" and err.value == d
    assert err.valid == ("dimensions whose area is a finite number > 0 m² "
                         f"(diameter = {d!r} m give area = inf)")


def test_circle_whose_second_moment_underflows_is_refused_on_its_diameter() -> None:
    d = 1e-90                                         # A = πd²/4 ≈ 8e-181 > 0, πd⁴/64 = 0
    assert math.pi * d**2 / 4.0 > 0.0 and math.pi * d**4 / 64.0 == 0.0
    err = _refusal(Circular, d)
    assert err.field == "diameter" and err.value == d
    assert err.valid == ("dimensions whose I_y is a finite number > 0 m⁴ "
                         f"(diameter = {d!r} m give I_y = 0.0)")


def test_tube_overflow_names_the_outer_and_underflow_the_inner_diameter() -> None:
    do, di = 1e200, 1e100
    err = _refusal(Tube, do, di)                      # do² overflows in A = π(do² − di²)/4
    assert err.field == "outer_diameter" and err.value == do
    assert "(outer_diameter = 1e+200 m, inner_diameter = 1e+100 m give area = inf)" in err.valid
    do, di = 1e-90, 1e-200                            # A ≈ πdo²/4 > 0, π(do⁴ − di⁴)/64 = 0
    assert math.pi * (do**2 - di**2) / 4.0 > 0.0
    assert math.pi * (do**4 - di**4) / 64.0 == 0.0
    err = _refusal(Tube, do, di)
    assert err.field == "inner_diameter" and err.value == di
    assert err.valid == ("dimensions whose I_y is a finite number > 0 m⁴ "
                         f"(outer_diameter = {do!r} m, inner_diameter = {di!r} m give I_y = 0.0)")


def test_sections_at_the_edge_of_the_float_range_are_accepted_with_textbook_values() -> None:
    # The refusal is not over-eager: tiny and huge but representable sections are kept, and
    # their properties are the textbook formulas.
    w, t = 1e-60, 1e-70
    r = Rectangular(w, t)
    assert r.area == pytest.approx(w * t, rel=1e-15)
    assert r.I_y == pytest.approx(w * t**3 / 12.0, rel=1e-15)
    assert r.I_z == pytest.approx(t * w**3 / 12.0, rel=1e-15)
    d = 1e70
    c = Circular(d)
    assert c.I_y == pytest.approx(math.pi * d**4 / 64.0, rel=1e-15)
    assert c.J == pytest.approx(math.pi * d**4 / 32.0, rel=1e-15)


def test_torsion_constant_of_square_and_strip_against_tabulated_values() -> None:
    # Timoshenko & Goodier, Theory of Elasticity, §109 (the k1 table): J = k1·a·b³ with
    # k1 = 0.1406 for a square (0.140577 to six digits) and k1 → 1/3 for a thin strip,
    # J = a·b³/3·(1 − 0.630·b/a). The side order does not matter. Tolerances: the six
    # digits given (square) and the O((b/a)^5) neglected in the strip formula.
    a = 0.02
    for sides in ((a, a), (a, a * (1 + 1e-12))):
        assert saint_venant_torsion_constant(*sides) == pytest.approx(0.140577 * a**4, rel=4e-6)
    long, short = 0.08, 0.001
    strip = long * short**3 / 3.0 * (1.0 - 0.630 * short / long)
    assert saint_venant_torsion_constant(long, short) == pytest.approx(strip, rel=1e-5)
    assert saint_venant_torsion_constant(short, long) == pytest.approx(strip, rel=1e-5)
