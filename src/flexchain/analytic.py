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
