"""TOML specs carry every material constant into the beam: E, ρ and G = E/(2(1 + ν)).

References are the isotropic-elasticity relation G = E/(2(1 + ν)), the torsion constant of a
circle J = π d⁴/32 and the series-spring compliance of a chain, Σ 1/k_i = L/(G J) for a uniform
beam in any layout (each cell of length l has k = G J/l): all to round-off.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from flexchain.io.spec import load_spec

E_AL, NU_AL, RHO_AL = 70e9, 0.33, 2700.0


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "spec.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_the_poisson_ratio_of_a_spec_sets_the_shear_modulus(tmp_path: Path) -> None:
    link = load_spec(_write(tmp_path, f"""
[beam]
section = "circular"
length = 0.6
diameter = 0.012
youngs_modulus = {E_AL!r}
density = {RHO_AL!r}
poisson_ratio = {NU_AL!r}

[link]
segments = 12
bending = "spatial"
"""))
    g = E_AL / (2 * (1 + NU_AL))                         # 26.3 GPa, not 26.9 (ν = 0.3)
    assert link.beam.shear_modulus == pytest.approx(g, rel=1e-15)
    assert link.beam.youngs_modulus == E_AL and link.beam.density == RHO_AL
    j = math.pi * 0.012**4 / 32
    compliance = math.fsum(1.0 / k for k in link.joint_stiffnesses("torsion"))
    assert compliance == pytest.approx(0.6 / (g * j), rel=1e-12)


def test_a_spec_shear_modulus_is_used_as_given(tmp_path: Path) -> None:
    link = load_spec(_write(tmp_path, """
[beam]
section = "tube"
length = 0.4
outer_diameter = 0.02
inner_diameter = 0.016
youngs_modulus = 70e9
density = 2700.0
shear_modulus = 25e9
"""))
    assert link.beam.shear_modulus == 25e9
    assert link.beam.GJ == pytest.approx(25e9 * math.pi * (0.02**4 - 0.016**4) / 32, rel=1e-15)


def test_every_piece_of_a_stepped_spec_keeps_its_own_material(tmp_path: Path) -> None:
    link = load_spec(_write(tmp_path, """
[[beam.piece]]
section = "circular"
length = 0.3
diameter = 0.02
youngs_modulus = 200e9
density = 7850.0
poisson_ratio = 0.29

[[beam.piece]]
section = "circular"
length = 0.2
diameter = 0.01
youngs_modulus = 70e9
density = 2700.0
shear_modulus = 26e9
"""))
    steel, alu = link.beam.pieces
    assert (steel.length, alu.length) == (0.3, 0.2)
    assert steel.shear_modulus == pytest.approx(200e9 / 2.58, rel=1e-15)
    assert alu.shear_modulus == 26e9
    assert (steel.density, alu.density) == (7850.0, 2700.0)
    assert link.beam.mass == pytest.approx(
        7850.0 * math.pi * 0.02**2 / 4 * 0.3 + 2700.0 * math.pi * 0.01**2 / 4 * 0.2, rel=1e-14)


def test_a_tapered_spec_keeps_the_roots_shear_modulus(tmp_path: Path) -> None:
    link = load_spec(_write(tmp_path, f"""
[beam]
section = "rectangular"
length = 0.5
width = 0.04
thickness = 0.004
youngs_modulus = {E_AL!r}
density = {RHO_AL!r}
poisson_ratio = {NU_AL!r}

[beam.tip]
width = 0.02
thickness = 0.002
"""))
    assert link.beam.shear_modulus == pytest.approx(E_AL / (2 * (1 + NU_AL)), rel=1e-15)
    assert link.beam.youngs_modulus == E_AL
    # the mass of a linear taper of both dimensions: ρ L (A0 + √(A0 A1) + A1)/3 with A ∝ s²
    a0, a1 = 0.04 * 0.004, 0.02 * 0.002
    assert link.beam.mass == pytest.approx(RHO_AL * 0.5 * (a0 + math.sqrt(a0 * a1) + a1) / 3,
                                           rel=1e-12)
