"""An independent planar chain: layout, masses, mass matrix, potential and statics from scratch.

Nothing here imports flexchain or Pinocchio. A :class:`PlanarChain` is built from the numbers a
user gives (length, E·I, mass per length, section inertia formula, tip mass, N, layout) with the
layout and piece formulas written out again; its mass matrix comes from the body Jacobians of a
hand-written planar forward kinematics, M = Σ_b m_b J_bᵀ J_b + I_b s_b s_bᵀ, at any
configuration (not only the straight one), and its statics from the gradient of the potential
energy (scipy's root finder), so none of it shares code with what it checks.

Sign convention (the world's): in the vertical plane a positive joint angle turns the beam from
+x towards −z (a rotation about +y); in the lateral plane from +x towards +y (about +z).
Coordinates in the plane are (along x, across) with across = −z (vertical) or +y (lateral).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import root

GRAVITY = 9.80665


@dataclass
class PlanarChain:
    """Bodies of a planar chain: joint i at arc length ``x[i]`` (m), one body per piece.

    Attributes
    ----------
    x : joint positions along the straight beam, m (shape (n,))
    k : joint stiffness, N·m/rad (shape (n,)); ``r``: spring references, rad
    masses, com, inertia : per body: mass (kg), arc-length position of its centre (m) and its
        rotational inertia about the bending axis through its centre (kg·m²)
    owner : per body, how many joints lie between it and the clamp (0: the clamp piece)
    hub_inertia : if not None, a hub joint at x = 0 is coordinate 0 (kg·m²)
    """

    x: np.ndarray
    k: np.ndarray
    masses: np.ndarray
    com: np.ndarray
    inertia: np.ndarray
    owner: np.ndarray
    r: np.ndarray = field(default_factory=lambda: np.zeros(0))
    hub_inertia: float | None = None

    def __post_init__(self) -> None:
        if self.r.size == 0:
            self.r = np.zeros(self.x.size)

    @property
    def n(self) -> int:
        return int(self.x.size) + (0 if self.hub_inertia is None else 1)

    def _split(self, q: np.ndarray) -> tuple[float, np.ndarray]:
        q = np.asarray(q, dtype=float)
        return (0.0, q) if self.hub_inertia is None else (float(q[0]), q[1:])

    def points(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Joint points (n+1, 2) (clamp first), body centres (b, 2) and body angles (b,)."""
        hub, qe = self._split(q)
        phi = hub + np.concatenate(([0.0], np.cumsum(qe)))       # angle of piece k
        pts = [np.zeros(2)]
        xs = np.concatenate(([0.0], self.x))
        for i in range(1, xs.size):
            pts.append(pts[-1] + (xs[i] - xs[i - 1]) * _dir(phi[i - 1]))
        pts = np.array(pts)
        centres = np.array([pts[o] + (c - xs[o]) * _dir(phi[o])
                            for c, o in zip(self.com, self.owner)])
        return pts, centres, phi[self.owner]

    def tip(self, q: np.ndarray, length: float) -> tuple[np.ndarray, float]:
        """Tip point (2,) and tip angle, for a beam of ``length`` m."""
        pts, _, _ = self.points(q)
        hub, qe = self._split(q)
        phi = hub + qe.sum()
        return pts[-1] + (length - self.x[-1]) * _dir(phi), phi

    def _jacobian(self, q: np.ndarray, point: np.ndarray, owner: int) -> np.ndarray:
        """∂point/∂q (2, n) for a point carried by the body after ``owner`` joints."""
        pts, _, _ = self.points(q)
        jac = np.zeros((2, self.n))
        off = 0 if self.hub_inertia is None else 1
        if off:
            jac[:, 0] = _perp(point - pts[0])
        for i in range(owner):
            jac[:, off + i] = _perp(point - pts[i + 1])
        return jac

    def _spin(self, owner: int) -> np.ndarray:
        s = np.zeros(self.n)
        off = 0 if self.hub_inertia is None else 1
        s[:off] = 1.0
        s[off:off + owner] = 1.0
        return s

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q) = Σ_b m_b J_bᵀ J_b + I_b s_b s_bᵀ (+ hub inertia), kg·m²."""
        _, centres, _ = self.points(q)
        m = np.zeros((self.n, self.n))
        for mass, inertia, c, o in zip(self.masses, self.inertia, centres, self.owner):
            jac = self._jacobian(q, c, int(o))
            s = self._spin(int(o))
            m += mass * jac.T @ jac + inertia * np.outer(s, s)
        if self.hub_inertia is not None:
            m[0, 0] += self.hub_inertia
        return m

    def stiffness_vector(self) -> np.ndarray:
        return self.k if self.hub_inertia is None else np.concatenate(([0.0], self.k))

    def reference_vector(self) -> np.ndarray:
        return self.r if self.hub_inertia is None else np.concatenate(([0.0], self.r))

    def residual(self, q: np.ndarray, length: float, force: np.ndarray, moment: float,
                 gravity=0.0, follower: bool = False) -> np.ndarray:
        """K(q − r) + ∂V_g/∂q − J_tipᵀ F − s_tip M (force in plane coordinates, N; moment N·m
        about the bending axis, positive in the sense of positive joint angles).

        ``gravity``: acceleration towards +across (vertical plane: g pulls along −z, i.e.
        +across), m/s²; or a pair (along, across) for a gravity with a component along the
        straight beam. ``follower``: ``force`` is given in the tip's own axes.
        """
        q = np.asarray(q, dtype=float)
        g = np.array([0.0, gravity]) if np.ndim(gravity) == 0 else np.asarray(gravity, float)
        tip, phi = self.tip(q, length)
        res = self.stiffness_vector() * (q - self.reference_vector())
        _, centres, _ = self.points(q)
        for mass, c, o in zip(self.masses, centres, self.owner):
            res -= mass * (g @ self._jacobian(q, c, int(o)))
        f = np.asarray(force, dtype=float)
        if follower:
            f = f[0] * _dir(phi) + f[1] * _perp(_dir(phi))
        last = self.x.size
        res -= self._jacobian(q, tip, last).T @ f
        res -= self._spin(last) * moment
        return res

    def solve(self, length: float, force=(0.0, 0.0), moment: float = 0.0, gravity=0.0,
              follower: bool = False, steps: int = 20, locked_hub: bool = True) -> np.ndarray:
        """Static equilibrium by load continuation and scipy's hybrid Powell root finder.

        With a hub, ``locked_hub`` holds it at 0 (its row is the torque the hub must supply).
        """
        q = self.reference_vector().copy()
        free = np.ones(self.n, dtype=bool)
        if self.hub_inertia is not None and locked_hub:
            free[0] = False
        for lam in np.linspace(0.0, 1.0, steps + 1)[1:]:
            def fun(z: np.ndarray) -> np.ndarray:
                full = q.copy()
                full[free] = z
                return self.residual(full, length, lam * np.asarray(force, dtype=float),
                                     lam * moment, lam * np.asarray(gravity, dtype=float),
                                     follower)[free]
            sol = root(fun, q[free], method="hybr", options={"xtol": 1e-13})
            scale = float(np.abs(self.stiffness_vector()).max())
            if np.abs(fun(sol.x)).max() > 1e-10 * scale:
                raise RuntimeError(f"planar reference did not converge: {sol.message}")
            q[free] = sol.x
        return q


def _dir(phi: float) -> np.ndarray:
    """Unit vector of a piece at angle ``phi`` in (along, across) coordinates."""
    return np.array([np.cos(phi), np.sin(phi)])


def _perp(v: np.ndarray) -> np.ndarray:
    """d/dφ of a vector turned by φ: (a, c) → (−c, a)."""
    return np.array([-v[1], v[0]])


def straight_chain(length: float, ei: float, mass_per_length: float, n: int, layout: str,
                   section_inertia, tip_mass: float = 0.0, tip_inertia: float = 0.0,
                   hub_inertia: float | None = None, k: np.ndarray | None = None,
                   r: np.ndarray | None = None) -> PlanarChain:
    """The chain of a uniform beam, from the layout formulas of DESIGN.md §3 written afresh.

    ``section_inertia(mass, piece_length)`` gives a piece's inertia about the bending axis.
    """
    ell = length / n
    x = (np.arange(1, n + 1) - 0.5) * ell if layout == "hencky" else np.arange(n) * ell
    edges = np.concatenate(([0.0], x, [length]))
    masses, com, inertia, owner = [], [], [], []
    for b in range(n + 1):
        piece = edges[b + 1] - edges[b]
        if piece <= 0.0:
            continue
        mass = mass_per_length * piece
        masses.append(mass)
        com.append(0.5 * (edges[b] + edges[b + 1]))
        inertia.append(section_inertia(mass, piece))
        owner.append(b)
    masses.append(tip_mass)
    com.append(length)
    inertia.append(tip_inertia)
    owner.append(n)
    stiffness = np.full(n, ei / ell) if k is None else np.asarray(k, dtype=float)
    return PlanarChain(x=x, k=stiffness, masses=np.array(masses), com=np.array(com),
                       inertia=np.array(inertia), owner=np.array(owner),
                       r=np.zeros(n) if r is None else np.asarray(r, dtype=float),
                       hub_inertia=hub_inertia)
