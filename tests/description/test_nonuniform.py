"""Non-uniform links (stepped and tapered beams) against closed forms and an independent FE beam.

The references integrate the Euler-Bernoulli beam directly (scipy.integrate.quad of M/EI) or
solve it with cubic Hermite finite elements written here; neither uses flexchain's quadrature.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

import flexchain as fc

ROOT = fc.Beam.rectangular(0.37, 0.03, 0.004, 200e9, 7850.0)     # steel root piece
TIP = fc.Beam.rectangular(0.63, 0.03, 0.002, 70e9, 2700.0)       # thinner aluminium tip
STEPPED = fc.SteppedBeam((ROOT, TIP))
TAPER = fc.TaperedBeam(0.8, fc.Rectangular(0.04, 0.006), fc.Rectangular(0.02, 0.002),
                       200e9, 7850.0)


def _stepped_tip_deflection(p: float) -> float:
    """∫ P (L − s)² / EI(s) ds, piece by piece: P/(3EI₁)(L³ − b³) + P b³/(3EI₂)."""
    length, b = 1.0, 0.63
    ei1 = 200e9 * 0.03 * 0.004**3 / 12
    ei2 = 70e9 * 0.03 * 0.002**3 / 12
    return p / (3 * ei1) * (length**3 - b**3) + p * b**3 / (3 * ei2)


def _tip(beam: object, n: int, p: float) -> float:
    model = fc.build(fc.FlexibleLink(beam, segments=n))           # type: ignore[arg-type]
    return -float(model.static_equilibrium(tip_force=(0.0, 0.0, -p),
                                           gravity=False).tip_displacement[2])


def test_stepped_cantilever_tip_load() -> None:
    p = 1e-5 * 70e9 * 0.03 * 0.002**3 / 12
    ref = _stepped_tip_deflection(p)
    assert _tip(STEPPED, 60, p) / ref == pytest.approx(1.0, abs=5e-4)   # measured 1.2e-4


def test_stepped_cantilever_converges_at_second_order() -> None:
    # The step at 0.37 L falls at a different place inside its cell for every N, so the error
    # is not a clean power; it stays below C/N² with C = 1.02 measured (an O(1/N) scheme, e.g.
    # the node's own EI instead of the cell's compliance, grows without bound in e·N²).
    p = 1e-5 * 70e9 * 0.03 * 0.002**3 / 12
    ref = _stepped_tip_deflection(p)
    scaled = [abs(_tip(STEPPED, n, p) / ref - 1) * n * n for n in (15, 31, 61, 121)]
    assert max(scaled) < 1.2


def test_cell_across_a_piece_boundary_adds_compliances() -> None:
    link = fc.FlexibleLink(STEPPED, segments=10)
    k = link.joint_stiffnesses("bend_y")
    ei1, ei2 = ROOT.EI, TIP.EI
    l = 0.1
    # Hencky cells [(i−1)l, il]: cell 4 = [0.3, 0.4] holds the step at 0.37.
    assert k[3] == pytest.approx(1 / (0.07 / ei1 + 0.03 / ei2), rel=1e-12)
    assert k[0] == pytest.approx(ei1 / l, rel=1e-12)
    assert k[-1] == pytest.approx(ei2 / l, rel=1e-12)


def test_segment_masses_come_from_their_own_pieces() -> None:
    link = fc.FlexibleLink(STEPPED, segments=10)
    chain = fc.chain.discretize(link)
    pieces = [b for b in chain.bodies if b.name.startswith("seg") or b.name == "clamp"]
    total = ROOT.mass + TIP.mass
    assert sum(b.mass for b in pieces) == pytest.approx(total, rel=1e-12)
    moment = ROOT.mass * 0.37 / 2 + TIP.mass * (0.37 + 0.63 / 2)
    # Piece b starts at joint b (the clamp piece at 0): Hencky joints at (i − 1/2)·l, l = 0.1 m,
    # written out here rather than taken from the code's own layout.
    x0 = np.concatenate(([0.0], (np.arange(1, 11) - 0.5) * 0.1))
    assert sum(b.mass * (x + b.com[0]) for b, x in zip(pieces, x0)) == pytest.approx(moment,
                                                                                     rel=1e-12)
    seg4 = pieces[4]                                               # [0.35, 0.45]: 0.02 steel
    assert seg4.mass == pytest.approx(7850 * 0.03 * 0.004 * 0.02 + 2700 * 0.03 * 0.002 * 0.08,
                                      rel=1e-12)


def _taper_ei(s: np.ndarray | float) -> np.ndarray | float:
    u = np.asarray(s) / 0.8
    w = 0.04 + (0.02 - 0.04) * u
    t = 0.006 + (0.002 - 0.006) * u
    return 200e9 * w * t**3 / 12


def _taper_rho_a(s: np.ndarray | float) -> np.ndarray | float:
    u = np.asarray(s) / 0.8
    return 7850.0 * (0.04 - 0.02 * u) * (0.006 - 0.004 * u)


def test_taper_tip_load_against_the_integral() -> None:
    p = 1e-5 * float(_taper_ei(0.8))
    ref = scipy.integrate.quad(lambda s: p * (0.8 - s) ** 2 / _taper_ei(s), 0.0, 0.8,
                               epsabs=0, epsrel=1e-13)[0]
    e60 = _tip(TAPER, 60, p) / ref - 1
    assert abs(e60) < 5e-4                                        # measured 2.0e-4
    assert e60 / (_tip(TAPER, 120, p) / ref - 1) == pytest.approx(4.0, rel=0.05)   # O(1/N²)


def _hermite_fe_frequencies(n_el: int, count: int) -> np.ndarray:
    """Clamped-free Euler-Bernoulli beam with cubic Hermite elements, EI and ρA by 4-point Gauss
    quadrature in each element (consistent mass); rad/s."""
    length = 0.8
    h = length / n_el
    gx, gw = np.polynomial.legendre.leggauss(4)
    size = 2 * (n_el + 1)
    k_g, m_g = np.zeros((size, size)), np.zeros((size, size))
    for e in range(n_el):
        ke, me = np.zeros((4, 4)), np.zeros((4, 4))
        for x, w in zip(gx, gw):
            xi = 0.5 * (x + 1)
            s = (e + xi) * h
            n = np.array([1 - 3 * xi**2 + 2 * xi**3, h * (xi - 2 * xi**2 + xi**3),
                          3 * xi**2 - 2 * xi**3, h * (-xi**2 + xi**3)])
            b = np.array([-6 + 12 * xi, h * (-4 + 6 * xi), 6 - 12 * xi, h * (-2 + 6 * xi)]) / h**2
            ke += 0.5 * w * h * _taper_ei(s) * np.outer(b, b)
            me += 0.5 * w * h * _taper_rho_a(s) * np.outer(n, n)
        sl = slice(2 * e, 2 * e + 4)
        k_g[sl, sl] += ke
        m_g[sl, sl] += me
    w2 = scipy.linalg.eigh(k_g[2:, 2:], m_g[2:, 2:], eigvals_only=True)
    return np.sqrt(w2[:count])


def test_taper_frequencies_against_an_independent_fe_beam() -> None:
    fe = _hermite_fe_frequencies(80, 3)
    np.testing.assert_allclose(_hermite_fe_frequencies(160, 3), fe, rtol=1e-7)   # converged
    model = fc.build(fc.FlexibleLink(TAPER, segments=60))
    chain = 2 * math.pi * model.natural_frequencies(3)
    # Hencky chain: O(1/N²) in frequency, plus the rotary inertia of the sections that the
    # Euler-Bernoulli FE beam leaves out (measured 7e-5, 6e-5, 3e-5 for the first three).
    np.testing.assert_allclose(chain, fe, rtol=3e-4)


def test_round_trip_and_spatial_nonuniform() -> None:
    link = fc.FlexibleLink(TAPER, segments=8, bending="spatial", damping_ratio=0.02)
    model = fc.load(fc.urdf_string(link))
    assert model.link == link
    assert model.total_mass == pytest.approx(
        scipy.integrate.quad(_taper_rho_a, 0.0, 0.8, epsrel=1e-13)[0], rel=1e-12)
    with pytest.raises(fc.FlexchainError, match="non-uniform"):
        _ = link.joint_stiffness


def test_bad_nonuniform_specs() -> None:
    with pytest.raises(fc.errors.SpecError, match="pieces"):
        fc.SteppedBeam(())
    with pytest.raises(fc.errors.SpecError, match="tip"):
        fc.TaperedBeam(1.0, fc.Rectangular(0.02, 0.002), fc.Circular(0.01), 200e9, 7850.0)


def test_nonuniform_beams_from_toml(tmp_path) -> None:
    from flexchain.io.spec import load_spec

    path = tmp_path / "stepped.toml"
    path.write_text('''
[[beam.piece]]
section = "rectangular"
length = 0.37
width = 0.03
thickness = 0.004
youngs_modulus = 200e9
density = 7850.0
[[beam.piece]]
section = "rectangular"
length = 0.63
width = 0.03
thickness = 0.002
youngs_modulus = 70e9
density = 2700.0
[link]
segments = 12
''')
    link = load_spec(path)
    assert link.beam.pieces[1].section == fc.Rectangular(0.03, 0.002)
    assert link.beam.pieces[0].youngs_modulus == 200e9
    path.write_text('''
[beam]
section = "rectangular"
length = 0.8
width = 0.04
thickness = 0.006
youngs_modulus = 200e9
density = 7850.0
[beam.tip]
width = 0.02
thickness = 0.002
[link]
segments = 12
bending = "spatial"
''')
    link = load_spec(path)
    assert link.beam == fc.TaperedBeam(0.8, fc.Rectangular(0.04, 0.006), fc.Rectangular(0.02, 0.002),
                                       200e9, 7850.0)
    assert link.bending == "spatial"
    path.write_text(path.read_text().replace("[beam.tip]\n", "[beam.tip]\ndiameter = 1.0\n"))
    with pytest.raises(fc.errors.SpecError, match="diameter"):
        load_spec(path)
