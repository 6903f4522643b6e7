"""Closed-form beam theory and an independent elastica solver (SI units).

These are the references flexchain is tested against; nothing here uses Pinocchio or the chain.

Conventions: a cantilever of length L (m) and flexural rigidity EI (N·m²) clamped at x = 0.
Loads P (N), q (N/m) and M (N·m) are magnitudes; deflections (m) and slopes (rad) are in the
direction of the load.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from flexchain.errors import SpecError
from flexchain.validation import positive, positive_int

__all__ = ["tip_load_deflection", "tip_load_slope", "tip_load_curve", "uniform_load_deflection",
           "uniform_load_slope", "uniform_load_curve", "tip_moment_rotation",
           "tip_moment_deflection", "tip_moment_arc", "chain_tip_load_ratio", "ElasticaSolution",
           "elastica", "EllipticTipLoad", "elastica_tip_load"]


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


# -- the elastica ----------------------------------------------------------------------------------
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
    strain_energy : float
        ∫ ½ EI ψ'² ds, J.
    energy : float
        Total potential energy, J: strain energy − F·p_tip − M ψ_tip − ∫ w·p ds (zero for the
        straight unloaded beam at z = 0).
    load_steps : int
        Continuation steps ``solve_bvp`` took.
    """

    s: np.ndarray
    x: np.ndarray
    z: np.ndarray
    angle: np.ndarray
    tip: np.ndarray
    tip_angle: float
    strain_energy: float = math.nan
    energy: float = math.nan
    load_steps: int = 0

    def horizontal_shortening(self, length: float) -> float:
        """u = L − x_tip, m."""
        return float(length - self.tip[0])

    def vertical_deflection(self) -> float:
        """v = −z_tip (positive downwards), m."""
        return float(-self.tip[2])


def elastica(length: float, EI: float, tip_force: tuple[float, float] = (0.0, 0.0),
             tip_moment: float = 0.0, tol: float = 1e-8, steps: int | None = None,
             points: int = 201, distributed_load: tuple[float, float] = (0.0, 0.0),
             max_nodes: int = 20_000) -> ElasticaSolution:
    """Solve the inextensible elastica of a cantilever under dead loads in the x-z plane.

    The section angle ψ(s) (rotation about +y) obeys EI ψ'' = n_x(s) sin ψ + n_z(s) cos ψ, with
    n(s) = F + w·(L − s) the force the outer part transmits, ψ(0) = 0 and EI ψ'(L) = M_y, and
    x' = cos ψ, z' = −sin ψ. Solved in dimensionless form with
    :func:`scipy.integrate.solve_bvp`, continuing in the load from the unloaded beam with
    geometrically growing, adaptive steps (a failed step is retried smaller), each warm-started
    from the last shape, so that huge loads (α = PL²/EI of 10⁴ and more) take a few seconds.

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
        Tolerance of ``solve_bvp`` (relative collocation residual; the tip position comes out
        far more accurate, about 1e-12 of L against the closed form).
    steps : int, optional
        Smallest number of continuation steps (default: as few as converge).
    points : int
        Output samples along the beam.
    distributed_load : (float, float)
        Dead load per unit length (w_x, w_z), N/m (self-weight: ``(0, -ρ·A·g)``).
    max_nodes : int
        Largest mesh ``solve_bvp`` may use.

    Returns
    -------
    ElasticaSolution

    Raises
    ------
    RuntimeError
        ``solve_bvp`` did not converge even with small load steps.
    """
    length = positive("length", length)
    EI = positive("EI", EI)
    ax, az = (float(c) * length**2 / EI for c in tip_force)
    wx, wz = (float(c) * length**3 / EI for c in distributed_load)
    mu = float(tip_moment) * length / EI
    size = math.hypot(ax, az) + math.hypot(wx, wz) + abs(mu)
    min_steps = 1 if steps is None else positive_int("steps", steps)
    points = positive_int("points", points)

    def solve_at(lam: float, mesh: np.ndarray, y: np.ndarray, tol_now: float) -> Any:
        cx, cz, dx, dz, cm = lam * ax, lam * az, lam * wx, lam * wz, lam * mu

        def rhs(s: np.ndarray, u: np.ndarray) -> np.ndarray:
            psi, dpsi = u[0], u[1]
            nx, nz = cx + dx * (1.0 - s), cz + dz * (1.0 - s)
            sn, cs = np.sin(psi), np.cos(psi)
            # states: ψ, ψ', x, z, strain energy ∫½ψ'², work of the distributed load ∫w·p
            return np.vstack((dpsi, nx * sn + nz * cs, cs, -sn, 0.5 * dpsi**2,
                              dx * u[2] + dz * u[3]))

        def jac(s: np.ndarray, u: np.ndarray) -> np.ndarray:
            psi, dpsi = u[0], u[1]
            nx, nz = cx + dx * (1.0 - s), cz + dz * (1.0 - s)
            sn, cs = np.sin(psi), np.cos(psi)
            j = np.zeros((6, 6, s.size))
            j[0, 1] = 1.0
            j[1, 0] = nx * cs - nz * sn
            j[2, 0] = -sn
            j[3, 0] = -cs
            j[4, 1] = dpsi
            j[5, 2], j[5, 3] = dx, dz
            return j

        def bc(ua: np.ndarray, ub: np.ndarray) -> np.ndarray:
            return np.array([ua[0], ub[1] - cm, ua[2], ua[3], ua[4], ua[5]])

        def bc_jac(ua: np.ndarray, ub: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            ja, jb = np.zeros((6, 6)), np.zeros((6, 6))
            ja[0, 0] = ja[2, 2] = ja[3, 3] = ja[4, 4] = ja[5, 5] = 1.0
            jb[1, 1] = 1.0
            return ja, jb

        import scipy.integrate
        return scipy.integrate.solve_bvp(rhs, bc, mesh, y, fun_jac=jac, bc_jac=bc_jac,
                                         tol=tol_now, max_nodes=max_nodes)

    mesh = np.linspace(0.0, 1.0, 101)
    y = np.zeros((6, mesh.size))
    y[2] = mesh                                    # unloaded: psi = 0, x = s, z = 0
    # First step: a load whose linear response is small, then grow geometrically; the steps on
    # the way use a looser tolerance and a thinned mesh (solve_bvp only ever refines), and the
    # full load is solved once more at ``tol``.
    loose = max(tol, 1e-5)
    lam = 1.0 if size <= 1.0 else 1.0 / size
    lam = min(lam, 1.0 / min_steps)
    growth = 4.0
    done = 0.0
    n_steps = 0
    failures = 0
    sol = None
    while done < 1.0:
        trial = solve_at(lam, mesh, y, loose)
        if trial.success:
            sol, done, n_steps, failures = trial, lam, n_steps + 1, 0
            keep = np.unique(np.r_[np.arange(0, trial.x.size, max(1, trial.x.size // 300)),
                                   trial.x.size - 1])
            mesh, y = trial.x[keep], trial.y[:, keep]
            growth = min(growth * 1.5, 8.0)
            lam = min(1.0, done * growth, done + 1.0 / min_steps)
        else:
            failures += 1
            if failures > 6:
                raise RuntimeError(f"elastica: solve_bvp did not converge beyond load fraction "
                                   f"{done:.6g}: {trial.message}")
            growth = math.sqrt(growth)
            lam = min(1.0, done * growth) if done > 0.0 else lam / 4.0
    assert sol is not None
    if tol < loose:
        sol = solve_at(1.0, sol.x, sol.y, tol)
        if not sol.success:
            raise RuntimeError(f"elastica: solve_bvp did not reach tol = {tol:g} at the full load "
                               f"({sol.message}); pass a larger tol or max_nodes")
        n_steps += 1
    assert sol is not None

    s = np.linspace(0.0, 1.0, points)
    u = sol.sol(s)
    tip = sol.sol(1.0)
    strain = float(tip[4]) * EI / length
    work = (ax * tip[2] + az * tip[3] + mu * tip[0] + tip[5]) * EI / length
    return ElasticaSolution(s=s * length, x=u[2] * length, z=u[3] * length, angle=u[0],
                            tip=np.array([tip[2] * length, 0.0, tip[3] * length]),
                            tip_angle=float(tip[0]), strain_energy=strain,
                            energy=strain - float(work), load_steps=n_steps)


class EllipticTipLoad(NamedTuple):
    """The elastica of a cantilever under a tip force across it, in closed form (SI units).

    Attributes
    ----------
    axial : float
        Tip coordinate along the undeformed beam, m.
    deflection : float
        Tip deflection in the direction of the force, m.
    tip_angle : float
        Tip rotation, rad (towards the force).
    strain_energy : float
        ∫ ½ EI ψ'² ds, J.
    energy : float
        Total potential energy: strain energy − P·deflection, J.
    """

    axial: float
    deflection: float
    tip_angle: float
    strain_energy: float
    energy: float


def elastica_tip_load(force: float, length: float, EI: float) -> EllipticTipLoad:
    """Elastica of a cantilever under a dead tip force P across the beam, by elliptic integrals.

    With α = PL²/EI, k² = (1 + sin θ_L)/2 and sin²φ₁ = 1/(2k²) (Bisshopp & Drucker, 1945):
    √α = K(k) − F(φ₁, k), x_L/L = √(2 sin θ_L/α), v/L = 1 − 2 (E(k) − E(φ₁, k))/√α (for α < 1
    the same integral in a form without cancellation, by quadrature), and from the first
    integral the strain energy is P (L sin θ_L − v). The modulus is found through p = 1 − k²
    (with ``scipy.special.ellipkm1``), so α up to 10⁵ and beyond is exact to round-off.
    Independent of :func:`elastica` and of the chain.

    Parameters
    ----------
    force : float
        P ≥ 0, N.
    length, EI : float
        L (m) and the flexural rigidity (N·m²).
    """
    import scipy.optimize
    import scipy.special as sp

    length, EI = positive("length", length), positive("EI", EI)
    if not (math.isfinite(force) and force >= 0.0):
        raise SpecError("force", force, "a finite number >= 0")
    alpha = force * length**2 / EI
    if alpha == 0.0:
        return EllipticTipLoad(length, 0.0, 0.0, 0.0, 0.0)
    root = math.sqrt(alpha)

    def parts(p: float) -> tuple[float, float, float, float]:
        m = 1.0 - p                                  # k²
        ph = math.atan2(1.0, math.sqrt(max(0.0, 1.0 - 2.0 * p)))   # sin²φ₁ = 1/(2k²)
        big_k = float(sp.ellipkm1(p))
        return big_k, float(sp.ellipkinc(ph, m)), float(sp.ellipe(m)), float(sp.ellipeinc(ph, m))

    def f(logp: float) -> float:
        big_k, small_f, _, _ = parts(math.exp(logp))
        return big_k - small_f - root

    hi = math.log(0.5)                                # k² = 1/2: no load
    lo = math.log(1e-300)
    if f(lo) < 0.0:                                   # pragma: no cover - α beyond ~5e5
        raise SpecError("force", force, f"PL²/EI below about 5e5 (got {alpha:.3g})")
    logp = scipy.optimize.brentq(f, lo, hi, xtol=1e-14, rtol=1e-15, maxiter=500)
    p = math.exp(logp)
    _, _, big_e, small_e = parts(p)
    theta = math.pi / 2.0 - 2.0 * math.asin(math.sqrt(p))   # sin θ = 1 − 2p
    sin_t = 1.0 - 2.0 * p
    axial = math.sqrt(2.0 * sin_t / alpha) * length
    if alpha >= 1.0:
        deflection = (1.0 - 2.0 * (big_e - small_e) / root) * length
    else:
        # v/L = (2k²/√α) ∫ sin(φ − φ₁) sin(φ + φ₁)/Δ dφ over [φ₁, π/2]: the same integral
        # without the cancellation in 1 − 2ΔE/√α, which loses digits as α → 0.
        import scipy.integrate

        m = 1.0 - p
        ph = math.atan2(1.0, math.sqrt(sin_t))
        val, _ = scipy.integrate.quad(
            lambda f: math.sin(f - ph) * math.sin(f + ph) / math.sqrt(1.0 - m * math.sin(f)**2),
            ph, math.pi / 2, epsabs=0.0, epsrel=1e-13, limit=200)
        deflection = 2.0 * m * val / root * length
    # First integral ψ'² = 2α (sin θ_L − sin ψ): U = P (L sin θ_L − v).
    strain = force * (length * sin_t - deflection)
    return EllipticTipLoad(axial, deflection, theta, strain, strain - force * deflection)


# -- Euler-Bernoulli vibration ---------------------------------------------------------------------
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
