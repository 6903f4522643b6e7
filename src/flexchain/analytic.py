"""Closed-form beam theory and an independent elastica solver (SI units).

These are the references flexchain is tested against; nothing here uses Pinocchio or the chain.

Conventions: a cantilever of length L (m) and flexural rigidity EI (N·m²) clamped at x = 0.
Loads P (N), q (N/m) and M (N·m) are magnitudes; deflections (m) and slopes (rad) are in the
direction of the load.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.integrate

from ._checks import positive, positive_int
from .errors import SpecError

__all__ = [
    "tip_load_deflection",
    "tip_load_slope",
    "tip_load_curve",
    "uniform_load_deflection",
    "uniform_load_slope",
    "uniform_load_curve",
    "tip_moment_rotation",
    "tip_moment_deflection",
    "tip_moment_arc",
    "chain_tip_load_ratio",
    "ElasticaSolution",
    "elastica",
]


# -- linear Euler-Bernoulli ------------------------------------------------------------------------
def tip_load_deflection(force: float, length: float, EI: float) -> float:
    """Tip deflection under a tip load, P·L³/(3·EI), m."""
    return force * length**3 / (3.0 * EI)


def tip_load_slope(force: float, length: float, EI: float) -> float:
    """Tip slope under a tip load, P·L²/(2·EI), rad."""
    return force * length**2 / (2.0 * EI)


def tip_load_curve(x: np.ndarray | float, force: float, length: float, EI: float) -> np.ndarray:
    """Deflection curve under a tip load, P·x²·(3L − x)/(6·EI), m (x in m)."""
    x = np.asarray(x, dtype=float)
    return force * x**2 * (3.0 * length - x) / (6.0 * EI)


def uniform_load_deflection(load: float, length: float, EI: float) -> float:
    """Tip deflection under a uniform load q (N/m), q·L⁴/(8·EI), m."""
    return load * length**4 / (8.0 * EI)


def uniform_load_slope(load: float, length: float, EI: float) -> float:
    """Tip slope under a uniform load q (N/m), q·L³/(6·EI), rad."""
    return load * length**3 / (6.0 * EI)


def uniform_load_curve(x: np.ndarray | float, load: float, length: float, EI: float) -> np.ndarray:
    """Deflection curve under a uniform load, q·x²·(6L² − 4Lx + x²)/(24·EI), m."""
    x = np.asarray(x, dtype=float)
    return load * x**2 * (6.0 * length**2 - 4.0 * length * x + x**2) / (24.0 * EI)


def tip_moment_rotation(moment: float, length: float, EI: float) -> float:
    """Tip rotation under a tip moment, M·L/EI, rad (exact, any deflection)."""
    return moment * length / EI


def tip_moment_deflection(moment: float, length: float, EI: float) -> float:
    """Linear tip deflection under a tip moment, M·L²/(2·EI), m."""
    return moment * length**2 / (2.0 * EI)


def tip_moment_arc(moment: float, length: float, EI: float) -> tuple[float, float]:
    """Exact tip position under a tip moment: the beam bends into a circular arc.

    Returns
    -------
    (axial, transverse) : tuple of float
        Tip coordinates along the undeformed axis and across it (towards the bending side), m:
        (R·sin(L/R), R·(1 − cos(L/R))) with R = EI/M.
    """
    phi = moment * length / EI
    if phi == 0.0:
        return length, 0.0
    radius = length / phi
    return radius * math.sin(phi), radius * (1.0 - math.cos(phi))


def chain_tip_load_ratio(segments: int, layout: str) -> float:
    """Tip-load deflection of the rigid-segment chain over P·L³/(3·EI) (small loads).

    ``"hencky"``: 1 − 1/(4N²); ``"uniform"``: (N+1)(2N+1)/(2N²).
    """
    n = positive_int("segments", segments)
    if layout == "hencky":
        return 1.0 - 1.0 / (4.0 * n * n)
    if layout == "uniform":
        return (n + 1) * (2 * n + 1) / (2.0 * n * n)
    raise SpecError("layout", layout, "'hencky' or 'uniform'")


# -- the elastica -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class ElasticaSolution:
    """Large-deflection shape of a cantilever in the x-z plane (world axes, SI units).

    Attributes
    ----------
    s : numpy.ndarray
        Arc length, m.
    x, z : numpy.ndarray
        Centreline coordinates, m (x along the undeformed beam, z up).
    angle : numpy.ndarray
        Rotation of the section about +y, rad (positive turns x towards −z).
    tip : numpy.ndarray
        Tip position (x, 0, z), m.
    tip_angle : float
        Tip rotation about +y, rad.
    """

    s: np.ndarray
    x: np.ndarray
    z: np.ndarray
    angle: np.ndarray
    tip: np.ndarray
    tip_angle: float

    def horizontal_shortening(self, length: float) -> float:
        """u = L − x_tip, m."""
        return float(length - self.tip[0])

    def vertical_deflection(self) -> float:
        """v = −z_tip (positive downwards), m."""
        return float(-self.tip[2])


def elastica(length: float, EI: float, tip_force: tuple[float, float] = (0.0, 0.0),
             tip_moment: float = 0.0, tol: float = 1e-10, steps: int | None = None,
             points: int = 201) -> ElasticaSolution:
    """Solve the inextensible elastica of a cantilever under a dead tip load in the x-z plane.

    The section angle ψ(s) (rotation about +y) obeys EI ψ'' = F_x sin ψ + F_z cos ψ with
    ψ(0) = 0 and EI ψ'(L) = M_y, and x' = cos ψ, z' = −sin ψ. Solved in dimensionless form with
    :func:`scipy.integrate.solve_bvp`, continuing in the load from the unloaded beam.

    Parameters
    ----------
    length : float
        Beam length L, m.
    EI : float
        Flexural rigidity, N·m².
    tip_force : (float, float)
        Dead tip force (F_x, F_z) in world axes, N (a hanging weight P is ``(0, -P)``).
    tip_moment : float
        Dead tip moment about +y, N·m.
    tol : float
        Tolerance of ``solve_bvp``.
    steps : int, optional
        Continuation steps (default: from the load size).
    points : int
        Output samples along the beam.

    Returns
    -------
    ElasticaSolution

    Raises
    ------
    RuntimeError
        ``solve_bvp`` did not converge.
    """
    length = positive("length", length)
    EI = positive("EI", EI)
    ax, az = (float(c) * length**2 / EI for c in tip_force)
    mu = float(tip_moment) * length / EI
    size = math.hypot(ax, az) + abs(mu)
    n_steps = steps if steps is not None else max(1, int(math.ceil(size / 0.5)))

    mesh = np.linspace(0.0, 1.0, 101)
    y = np.zeros((4, mesh.size))
    y[2] = mesh                                    # unloaded: psi = 0, x = s, z = 0

    for k in range(1, n_steps + 1):
        lam = k / n_steps
        cx, cz, cm = lam * ax, lam * az, lam * mu

        def rhs(s: np.ndarray, u: np.ndarray, cx: float = cx, cz: float = cz) -> np.ndarray:
            psi, dpsi = u[0], u[1]
            return np.vstack((dpsi, cx * np.sin(psi) + cz * np.cos(psi), np.cos(psi),
                              -np.sin(psi)))

        def bc(ua: np.ndarray, ub: np.ndarray, cm: float = cm) -> np.ndarray:
            return np.array([ua[0], ub[1] - cm, ua[2], ua[3]])

        sol = scipy.integrate.solve_bvp(rhs, bc, mesh, y, tol=tol, max_nodes=200_000)
        if not sol.success:
            raise RuntimeError(f"elastica: solve_bvp did not converge at load fraction {lam:.3g}: "
                               f"{sol.message}")
        mesh, y = sol.x, sol.y

    s = np.linspace(0.0, 1.0, points)
    u = sol.sol(s)
    tip = sol.sol(1.0)
    return ElasticaSolution(s=s * length, x=u[2] * length, z=u[3] * length, angle=u[0],
                            tip=np.array([tip[2] * length, 0.0, tip[3] * length]),
                            tip_angle=float(tip[0]))


# -- Euler-Bernoulli vibration -----------------------------------------------------------------------
#: βₙL of the uniform clamped-free beam (first four roots of 1 + cos λ cosh λ = 0).
CANTILEVER_BETA_L = (1.87510407, 4.69409113, 7.85475744, 10.99554073)


def tip_mass_frequency_equation(lam: float, mass_ratio: float) -> float:
    """The clamped-free beam with a tip point mass: zero at λ = βL of each mode.

    1 + cos λ cosh λ + μ λ (cos λ sinh λ − sin λ cosh λ), with μ = m_tip/(ρ·A·L).
    """
    c, s, ch, sh = math.cos(lam), math.sin(lam), math.cosh(lam), math.sinh(lam)
    return 1.0 + c * ch + mass_ratio * lam * (c * sh - s * ch)


def _frequency_matrix(lam: float, hub: float | None, mu: float, jt: float) -> np.ndarray:
    """Boundary-condition matrix on (A, B, C, D) of w = A cosh λξ + B sinh λξ + C cos λξ + D sin λξ.

    Root: w = 0 and either w' = 0 (clamped, ``hub=None``) or w'' + j_h λ³ w' = 0 (a rigid hub
    of inertia ratio j_h = J_h/(ρAL³), free to turn). Tip: w'' − j_t λ³ w' = 0 and
    w''' + μ λ w = 0 (derivatives in ξ = x/L divided by the matching power of λ).
    """
    c, s, ch, sh = math.cos(lam), math.sin(lam), math.cosh(lam), math.sinh(lam)
    l3 = lam**3
    if hub is None:
        root = [0.0, 1.0, 0.0, 1.0]
    else:
        g = hub * l3
        root = [1.0 / (1.0 + g), g / (1.0 + g), -1.0 / (1.0 + g), g / (1.0 + g)]
    rows = np.array([
        [1.0, 0.0, 1.0, 0.0],
        root,
        [ch - jt * l3 * sh, sh - jt * l3 * ch, -c + jt * l3 * s, -s - jt * l3 * c],
        [sh + mu * lam * ch, ch + mu * lam * sh, s + mu * lam * c, -c + mu * lam * s],
    ])
    return rows


def beam_beta_l(count: int, hub_inertia_ratio: float | None = None, mass_ratio: float = 0.0,
                tip_inertia_ratio: float = 0.0) -> np.ndarray:
    """First ``count`` roots βₙL of a uniform Euler-Bernoulli beam's frequency equation.

    Parameters
    ----------
    count : int
        Number of roots.
    hub_inertia_ratio : float, optional
        J_h/(ρ·A·L³) of a rigid hub the beam is clamped to, free to rotate about its root;
        ``None`` (default) clamps the root. 0 gives a pinned root, ∞ the clamped one. The
        rigid-body mode of a free hub (λ = 0) is not counted.
    mass_ratio : float
        Tip mass ratio μ = m_tip/(ρ·A·L).
    tip_inertia_ratio : float
        Tip rotary inertia J_tip/(ρ·A·L³).

    Returns
    -------
    numpy.ndarray
        λₙ = βₙL, increasing; ωₙ = λₙ² √(EI/(ρ·A·L⁴)).
    """
    import scipy.optimize

    count = positive_int("count", count)

    def det(lam: float) -> float:
        # Divided by cosh λ (> 0) to keep the hyperbolic growth out; the roots are unchanged.
        return float(np.linalg.det(_frequency_matrix(lam, hub_inertia_ratio, mass_ratio,
                                                     tip_inertia_ratio))) / math.cosh(lam)

    roots: list[float] = []
    step = 0.02
    lo, f_lo = 1e-3, det(1e-3)
    while len(roots) < count:
        hi = lo + step
        f_hi = det(hi)
        if f_lo == 0.0:
            roots.append(lo)
        elif f_lo * f_hi < 0.0:
            roots.append(scipy.optimize.brentq(det, lo, hi, xtol=1e-14, rtol=1e-15))
        lo, f_lo = hi, f_hi
        if lo > 50.0 * (count + 1):
            raise RuntimeError("beam_beta_l: roots not found")  # pragma: no cover
    return np.array(roots[:count])


def beam_frequencies(length: float, EI: float, mass_per_length: float, count: int = 3,
                     hub_inertia: float | None = None, tip_mass: float = 0.0,
                     tip_inertia: float = 0.0) -> np.ndarray:
    """Natural angular frequencies of a uniform cantilever (optionally on a free hub), rad/s.

    Parameters
    ----------
    length : float
        L, m.
    EI : float
        Flexural rigidity, N·m².
    mass_per_length : float
        ρ·A, kg/m.
    count : int
        Number of bending modes.
    hub_inertia : float, optional
        Inertia of a hub the root is clamped to, free to rotate, kg·m² (``None``: clamped root).
    tip_mass : float
        Point payload at the tip, kg.
    tip_inertia : float
        Rotary inertia of the payload about the bending axis, kg·m².

    Returns
    -------
    numpy.ndarray
        ωₙ = (βₙL)² √(EI/(ρ·A·L⁴)), rad/s.
    """
    length, EI = positive("length", length), positive("EI", EI)
    rho_a = positive("mass_per_length", mass_per_length)
    beam_mass = rho_a * length
    lam = beam_beta_l(count, None if hub_inertia is None else hub_inertia / (beam_mass * length**2),
                      tip_mass / beam_mass, tip_inertia / (beam_mass * length**2))
    return lam**2 * math.sqrt(EI / (rho_a * length**4))
