"""Independent beam-theory references, written from the textbooks (SI units).

Nothing here imports flexchain: these are the numbers the tests hold the code to. Formulas:
Euler-Bernoulli cantilever (Timoshenko & Gere), the elastica by shooting on the exact
curvature equation, the cantilever frequency equations (Blevins), rigid-body inertias of a
box, a solid cylinder and a thick tube, and the discrete chain's own closed forms for a tip
load (sums of the spring rotations, derived in the docstrings).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

# -- Euler-Bernoulli cantilever, clamped at x = 0 ---------------------------------------------------


def tip_load_deflection(p: float, length: float, ei: float) -> float:
    """δ = P L³ / (3 E I), m."""
    return p * length**3 / (3.0 * ei)


def tip_load_slope(p: float, length: float, ei: float) -> float:
    """Tip slope P L² / (2 E I), rad."""
    return p * length**2 / (2.0 * ei)


def tip_load_curve(x: np.ndarray, p: float, length: float, ei: float) -> np.ndarray:
    """Deflection curve y(x) = P x² (3L − x) / (6 E I), m."""
    x = np.asarray(x, dtype=float)
    return p * x**2 * (3.0 * length - x) / (6.0 * ei)


def uniform_load_deflection(w: float, length: float, ei: float) -> float:
    """Tip deflection under a distributed load w (N/m): w L⁴ / (8 E I), m."""
    return w * length**4 / (8.0 * ei)


def uniform_load_curve(x: np.ndarray, w: float, length: float, ei: float) -> np.ndarray:
    """Deflection curve under a distributed load w (N/m): w x² (6L² − 4Lx + x²) / (24 E I), m."""
    x = np.asarray(x, dtype=float)
    return w * x**2 * (6.0 * length**2 - 4.0 * length * x + x**2) / (24.0 * ei)


def moment_arc_tip(moment: float, length: float, ei: float) -> tuple[float, float, float]:
    """Exact tip of a cantilever under a pure end moment: a circular arc of radius EI/M.

    Returns (x along the beam, deflection towards the bending side, tip angle), m, m, rad.
    """
    phi = moment * length / ei
    if phi == 0.0:
        return length, 0.0, 0.0
    radius = ei / moment
    return radius * math.sin(phi), radius * (1.0 - math.cos(phi)), phi


# -- the discrete chain under a tip load, in closed form ---------------------------------------------


def hencky_positions(length: float, n: int) -> np.ndarray:
    """Joint positions of the Hencky layout, x_i = (i − ½) L / N, m."""
    return (np.arange(1, n + 1) - 0.5) * length / n


def uniform_positions(length: float, n: int) -> np.ndarray:
    """Joint positions of the seed paper's layout, x_i = (i − 1) L / N, m."""
    return np.arange(n) * length / n


def chain_tip_load_deflection(p: float, length: float, ei: float, n: int, layout: str) -> float:
    """Small-load tip deflection of the chain, m.

    Joint i turns by q_i = P (L − x_i) l / EI (the bending moment over the joint stiffness EI/l),
    and the tip drops by Σ q_i (L − x_i). Hencky: Σ_{j=1..N} (j − ½)² l³ = PL³/3EI·(1 − 1/4N²);
    uniform: Σ_{j=1..N} j² l³ = PL³/3EI·(N+1)(2N+1)/(2N²).
    """
    ratio = (1.0 - 1.0 / (4.0 * n * n)) if layout == "hencky" else (n + 1) * (2 * n + 1) / (2.0 * n * n)
    return tip_load_deflection(p, length, ei) * ratio


def chain_tip_load_slope(p: float, length: float, ei: float, n: int, layout: str) -> float:
    """Small-load tip rotation of the chain Σ q_i, rad (Hencky: exactly PL²/2EI)."""
    x = hencky_positions(length, n) if layout == "hencky" else uniform_positions(length, n)
    return float(np.sum(p * (length - x) * (length / n) / ei))


# -- the elastica (large deflection under a vertical dead tip load) -------------------------------


def elastica_tip(p: float, length: float, ei: float) -> tuple[float, float, float]:
    """Exact large-deflection tip of a cantilever under a dead transverse tip load P.

    EI θ'' = −P cos θ with θ(0) = 0 and θ'(L) = 0 (no moment at the free end); θ is the slope
    angle towards the load. Solved by shooting on θ'(0) with Brent's method.

    Returns (x of the tip, deflection along the load, tip angle), m, m, rad.
    """
    a = p / ei

    def rhs(_s: float, y: np.ndarray) -> list[float]:
        th, k = y[0], y[1]
        return [k, -a * math.cos(th), math.cos(th), math.sin(th)]

    def end(k0: float) -> np.ndarray:
        sol = solve_ivp(rhs, (0.0, length), [0.0, k0, 0.0, 0.0], rtol=1e-12, atol=1e-14,
                        method="DOP853")
        return sol.y[:, -1]

    if p == 0.0:
        return length, 0.0, 0.0
    k0 = brentq(lambda k: end(k)[1], 0.0, 1.0001 * a * length, xtol=1e-15, rtol=1e-14)
    th, _, x, z = end(k0)
    return float(x), float(z), float(th)


# -- cantilever frequencies -------------------------------------------------------------------------


def cantilever_beta_l(count: int, mass_ratio: float = 0.0) -> np.ndarray:
    """Roots λ = βL of 1 + cos λ cosh λ + μ λ (cos λ sinh λ − sin λ cosh λ) = 0 (Blevins).

    ``mass_ratio`` μ = m_tip / (ρ A L); μ = 0 is the bare cantilever (1.8751, 4.6941, ...).
    """
    def f(lam: float) -> float:
        c, s, ch, sh = math.cos(lam), math.sin(lam), math.cosh(lam), math.sinh(lam)
        return (1.0 + c * ch + mass_ratio * lam * (c * sh - s * ch)) / ch

    roots: list[float] = []
    grid = np.linspace(1e-6, 4.0 * count + 4.0, 4000 * count)
    values = [f(g) for g in grid]
    for a, b, fa, fb in zip(grid[:-1], grid[1:], values[:-1], values[1:]):
        if fa * fb < 0:
            roots.append(brentq(f, a, b, xtol=1e-15))
            if len(roots) == count:
                break
    return np.array(roots)


def cantilever_frequencies(length: float, ei: float, mass_per_length: float, count: int,
                           tip_mass: float = 0.0) -> np.ndarray:
    """ω_n = (β_n L)² √(EI / (ρA L⁴)), rad/s."""
    lam = cantilever_beta_l(count, tip_mass / (mass_per_length * length))
    return lam**2 * math.sqrt(ei / (mass_per_length * length**4))


# -- rigid-body inertias of a beam piece about its centre, axis of the piece along x -------------


def box_inertia(mass: float, length: float, width: float, thickness: float) -> np.ndarray:
    """Solid box, sides length (x) × width (y) × thickness (z): m(b² + c²)/12 per axis, kg·m²."""
    return mass / 12.0 * np.array([width**2 + thickness**2, length**2 + thickness**2,
                                   length**2 + width**2])


def cylinder_inertia(mass: float, length: float, radius: float) -> np.ndarray:
    """Solid cylinder along x: Ixx = m r²/2, Iyy = Izz = m (3r² + l²)/12, kg·m²."""
    t = mass * (3.0 * radius**2 + length**2) / 12.0
    return np.array([mass * radius**2 / 2.0, t, t])


def tube_inertia(mass: float, length: float, outer_radius: float, inner_radius: float) -> np.ndarray:
    """Thick tube along x: Ixx = m (R² + r²)/2, Iyy = Izz = m (3(R² + r²) + l²)/12, kg·m²."""
    s = outer_radius**2 + inner_radius**2
    t = mass * (3.0 * s + length**2) / 12.0
    return np.array([mass * s / 2.0, t, t])


def hub_beam_beta_l(count: int, hub_inertia_ratio: float) -> np.ndarray:
    """Roots λ = βL of a beam clamped to a free hub of inertia J (r = J / (ρA L³)), elastic modes.

    Hub: J θ̈ = EI w''(0) with θ = w'(0) (from the variation of the elastic energy), so
    w_ξξ(0) = −r λ⁴ w_ξ(0); with w = A ch + B sh + C cos + D sin, w(0) = 0 gives C = −A and the
    free end w_ξξ(1) = w_ξξξ(1) = 0: the determinant of the 3×3 system in (A, B, D) vanishes.
    r → ∞ gives the cantilever, r → 0 the pinned-free beam (λ₁ = 3.9266).
    """
    r = hub_inertia_ratio

    def det(lam: float) -> float:
        c, s, ch, sh = math.cos(lam), math.sin(lam), math.cosh(lam), math.sinh(lam)
        m = np.array([[2.0, r * lam**3, r * lam**3],
                      [ch + c, sh, -s],
                      [sh - s, ch, -c]])
        return float(np.linalg.det(m)) / (ch * ch * (1.0 + r * lam**3))

    roots: list[float] = []
    grid = np.linspace(0.5, 4.0 * count + 6.0, 4000 * count)
    values = [det(g) for g in grid]
    for a, b, fa, fb in zip(grid[:-1], grid[1:], values[:-1], values[1:]):
        if fa * fb < 0:
            roots.append(brentq(det, a, b, xtol=1e-15))
            if len(roots) == count:
                break
    return np.array(roots)
