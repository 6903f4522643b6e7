"""Beam and link specs: derived quantities against closed forms, and validation messages."""

from __future__ import annotations

import math

import numpy as np
import pytest

import flexchain as fc
from flexchain.description.section import saint_venant_torsion_constant


def test_rectangular_section_properties(paper_beam: fc.Beam) -> None:
    b = paper_beam
    assert b.area == pytest.approx(0.08 * 0.001, rel=1e-15)
    assert b.I_y == pytest.approx(0.08 * 0.001**3 / 12, rel=1e-15)
    assert b.I_z == pytest.approx(0.001 * 0.08**3 / 12, rel=1e-15)
    assert b.EI == pytest.approx(200e9 * 0.08e-9 / 12, rel=1e-15)   # 1.3333 N·m²
    assert b.mass_per_length == pytest.approx(7850 * 8e-5, rel=1e-15)
    assert b.shear_modulus == pytest.approx(200e9 / 2.6, rel=1e-15)
    assert b.GJ == pytest.approx(b.shear_modulus * b.J, rel=1e-15)


@pytest.mark.parametrize("ratio, coefficient", [(1.0, 0.1406), (2.0, 0.229), (4.0, 0.281),
                                                (10.0, 0.312)])
def test_saint_venant_against_roark_table(ratio: float, coefficient: float) -> None:
    # Roark's table: J = β a b³ with β(a/b); 3–4 significant digits.
    j = saint_venant_torsion_constant(ratio, 1.0)
    assert j == pytest.approx(coefficient * ratio, rel=2e-3)


def test_saint_venant_thin_strip_limit() -> None:
    # a/b → ∞: J → a b³/3 (1 − 0.630 b/a)
    a, b = 80.0, 1.0
    assert saint_venant_torsion_constant(a, b) == pytest.approx(a * b**3 / 3 * (1 - 0.630 / a),
                                                                rel=1e-4)


def test_circular_and_tube() -> None:
    rod = fc.Beam.circular(length=1.0, diameter=0.02, youngs_modulus=70e9, density=2700.0,
                           poisson_ratio=0.33)
    assert rod.I_y == pytest.approx(math.pi * 0.02**4 / 64, rel=1e-15)
    assert rod.J == pytest.approx(2 * rod.I_y, rel=1e-15)
    assert rod.shear_modulus == pytest.approx(70e9 / 2.66, rel=1e-15)
    tube = fc.Beam.tube(length=1.0, outer_diameter=0.02, inner_diameter=0.016,
                        youngs_modulus=70e9, density=2700.0, shear_modulus=26e9)
    assert tube.area == pytest.approx(math.pi * (0.02**2 - 0.016**2) / 4, rel=1e-15)
    assert tube.I_z == pytest.approx(math.pi * (0.02**4 - 0.016**4) / 64, rel=1e-15)
    assert tube.GJ == pytest.approx(26e9 * math.pi * (0.02**4 - 0.016**4) / 32, rel=1e-15)
    assert tube.poisson_ratio == pytest.approx(70 / 52 - 1)


def test_piece_inertia_sums_to_beam_inertia(paper_beam: fc.Beam) -> None:
    # The pieces of any chain carry the beam's own mass and rotational inertia about the clamp.
    L, m = paper_beam.length, paper_beam.mass
    for layout in fc.description.link.LAYOUTS:
        chain = fc.chain.discretize(fc.FlexibleLink(paper_beam, segments=7, layout=layout))
        x0 = 0.0
        iyy_clamp = 0.0
        for body in chain.bodies:
            if body.length > 0:
                c = x0 + body.length / 2
                iyy_clamp += body.inertia[1] + body.mass * c * c
                x0 += body.length
        t = paper_beam.section.thickness
        assert iyy_clamp == pytest.approx(m * (L * L / 3 + t * t / 12), rel=1e-12)


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: fc.Beam.rectangular(-0.5, 0.08, 0.001, 200e9, 7850.0), "length"),
        (lambda: fc.Beam.rectangular(0.5, 0.0, 0.001, 200e9, 7850.0), "width"),
        (lambda: fc.Beam.rectangular(0.5, 0.08, float("nan"), 200e9, 7850.0), "thickness"),
        (lambda: fc.Beam.rectangular(0.5, 0.08, 0.001, float("inf"), 7850.0), "youngs_modulus"),
        (lambda: fc.Beam.rectangular(0.5, 0.08, 0.001, 200e9, -1.0), "density"),
        (lambda: fc.Beam.rectangular(0.5, 0.08, 0.001, 200e9, 7850.0, poisson_ratio=0.7),
         "poisson_ratio"),
        (lambda: fc.Beam.rectangular(0.5, 0.08, 0.001, 200e9, 7850.0, shear_modulus=1e9,
                                     poisson_ratio=0.3), "poisson_ratio"),
        (lambda: fc.Beam.circular(0.5, "thick", 200e9, 7850.0), "diameter"),
        (lambda: fc.Beam.tube(0.5, 0.01, 0.02, 200e9, 7850.0), "inner_diameter"),
    ],
)
def test_bad_beam_names_field_value_and_range(make, field: str) -> None:
    with pytest.raises(fc.errors.SpecError) as info:
        make()
    assert info.value.field == field
    message = str(info.value)
    assert field in message and "expected" in message
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"segments": 0}, "segments"),
        ({"segments": 2.5}, "segments"),
        ({"segments": True}, "segments"),
        ({"layout": "random"}, "layout"),
        ({"tip_mass": -0.1}, "tip_mass"),
        ({"tip_inertia": (1.0, -1.0, 1.0)}, "tip_inertia"),
        ({"tip_inertia": (1.0, 2.0)}, "tip_inertia"),
        ({"damping_ratio": -0.01}, "damping_ratio"),
        ({"damping_ratio": 0.02, "joint_damping": 0.1}, "joint_damping"),
        ({"joint_damping": (0.1, 0.2)}, "joint_damping"),
        ({"name_prefix": "1bad name"}, "name_prefix"),
    ],
)
def test_bad_link_names_field(paper_beam: fc.Beam, kwargs: dict, field: str) -> None:
    with pytest.raises(fc.errors.SpecError) as info:
        fc.FlexibleLink(paper_beam, **kwargs)
    assert info.value.field == field
    assert repr(info.value.value) in str(info.value)


def test_specs_are_frozen(paper_beam: fc.Beam) -> None:
    link = fc.FlexibleLink(paper_beam, segments=5)
    with pytest.raises(AttributeError):
        link.segments = 6  # type: ignore[misc]
    with pytest.raises(AttributeError):
        paper_beam.length = 1.0  # type: ignore[misc]


def test_integral_float_segments_accepted(paper_beam: fc.Beam) -> None:
    assert fc.FlexibleLink(paper_beam, segments=5.0).segments == 5


def test_tip_inertia_forms_agree(paper_beam: fc.Beam) -> None:
    a = fc.FlexibleLink(paper_beam, tip_mass=0.2, tip_inertia=(1e-5, 2e-5, 3e-5))
    b = fc.FlexibleLink(paper_beam, tip_mass=0.2, tip_inertia=np.diag([1e-5, 2e-5, 3e-5]))
    assert a.tip_inertia == b.tip_inertia == (1e-5, 2e-5, 3e-5, 0.0, 0.0, 0.0)


def test_joint_layouts(paper_beam: fc.Beam) -> None:
    n, L = 4, paper_beam.length
    h = fc.FlexibleLink(paper_beam, segments=n).joint_positions()
    u = fc.FlexibleLink(paper_beam, segments=n, layout="uniform").joint_positions()
    np.testing.assert_allclose(h, (np.arange(1, n + 1) - 0.5) * L / n, rtol=0, atol=1e-15)
    np.testing.assert_allclose(u, np.arange(n) * L / n, rtol=0, atol=1e-15)
