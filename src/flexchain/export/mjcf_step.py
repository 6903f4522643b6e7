"""MuJoCo's time step for a chain: which integrator keeps it stable, and what that step costs.

MuJoCo's ``Euler``, ``implicit`` and ``implicitfast`` integrate joint springs explicitly (they
are implicit in velocity, or in damping, only), so a chain is stable only below its explicit
limit 2/ω_max, which grows like N² (9.96 µs for the paper's link at N = 50). MuJoCo's
``discrete`` integrator (MuJoCo >= 3.13) takes the velocity step in the metric M + hD + h²K:
for joint springs and dampers it is the linearly implicit (backward) Euler step, stable at any
step, so the chain keeps all its segments (the same statics, the same modes) at a 1 ms step.
Its price is numerical damping and a frequency shift of each mode, known in closed form: a mode
of continuous eigenvalue λ becomes z = 1/(1 − hλ) per step, i.e. the effective eigenvalue
ln(z)/h, a damping ratio ≈ ωh/2 and a frequency error ≈ −(ωh)²/3 when ωh ≪ 1 (0.54 % damping and
−0.004 % frequency for the paper link's first mode at 1 ms).

The alternatives measured (``benchmarks/bench_mujoco.py``): fewer segments with an explicit-spring
integrator (the same physics at lower N, first-frequency error O(1/N²); the paper link needs
N <= 7 for 1 ms, 1 % on the first mode at N = 5, and that error is in the statics too) and added
armature (lowers ω_max only by adding inertia that changes every mode). :func:`step_report`
states the cost of the choice for the chain's first modes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from flexchain.chain.tree import Tree

__all__ = ["StepReport", "step_report", "explicit_limit", "choose_integrator", "EXPLICIT_SPRINGS",
           "TIMESTEP_SAFETY"]

#: MuJoCo's integrators that integrate joint springs explicitly.
EXPLICIT_SPRINGS = ("Euler", "implicit", "implicitfast", "RK4")
#: Default time step as a fraction of the explicit stability limit 2/ω_max.
TIMESTEP_SAFETY = 0.5


@dataclass(frozen=True)
class StepReport:
    """What a MuJoCo time step and integrator do to a chain's first modes (SI units).

    Attributes
    ----------
    timestep : float
        MuJoCo's step, s.
    integrator : str
        MuJoCo's integrator.
    explicit_limit : float
        The chain's explicit stability limit 2/ω_max about q = 0, the actuators' kp included,
        s (inf without springs).
    stable : bool
        Every mode of the linearized step decays or keeps its amplitude.
    frequencies : tuple of float
        The chain's first natural frequencies |λ|/2π (springs and dampers, about q = 0, no
        gravity, driven joints held by their PD actuators' gains or free), Hz: flexchain's
        model at its full N.
    mujoco_frequencies : tuple of float
        The same modes' frequencies in MuJoCo's linearized step, Hz (nan for an unstable mode).
    damping_ratios, mujoco_damping_ratios : tuple of float
        The modes' damping ratios, the chain's and MuJoCo's step's (numerical damping added).
    tip_deflection_error : float
        Relative change of the static tip deflection: 0, the MJCF keeps every segment and a
        step's fixed point is the static equilibrium whatever the step.
    """

    timestep: float
    integrator: str
    explicit_limit: float
    stable: bool
    frequencies: tuple[float, ...]
    mujoco_frequencies: tuple[float, ...]
    damping_ratios: tuple[float, ...]
    mujoco_damping_ratios: tuple[float, ...]
    tip_deflection_error: float = 0.0

    @property
    def frequency_errors(self) -> tuple[float, ...]:
        """Relative frequency error of each mode, MuJoCo's step against flexchain's chain."""
        return tuple(m / f - 1.0 for m, f in zip(self.mujoco_frequencies, self.frequencies,
                                                   strict=True))

    def summary(self) -> str:
        """One paragraph: the step, its stability and its cost on the first modes."""
        head = (f"timestep = {self.timestep:.6g} s, integrator = {self.integrator} (explicit "
                f"spring limit 2/omega_max = {self.explicit_limit:.6g} s)")
        if math.isnan(self.explicit_limit):
            return (f"timestep = {self.timestep:.6g} s, integrator = {self.integrator}: "
                    "stability and modes not known (the mass matrix at q = 0 is singular).")
        if not self.stable:
            return (f"{head}: UNSTABLE, MuJoCo's {self.integrator} integrates the joint "
                    "springs explicitly; use integrator='discrete' (MuJoCo >= 3.13) or a step "
                    "below the limit.")
        modes = "; ".join(
            f"mode {k + 1}: {f:.6g} Hz -> {m:.6g} Hz ({e:+.3%}), damping ratio "
            f"{z:.3g} -> {mz:.3g}"
            for k, (f, m, e, z, mz) in enumerate(zip(
                self.frequencies, self.mujoco_frequencies, self.frequency_errors,
                self.damping_ratios, self.mujoco_damping_ratios, strict=True)))
        return (f"{head}: stable; all segments kept, tip deflection error "
                f"{self.tip_deflection_error:.3g}; against flexchain (linear, about q = 0, no "
                "gravity, driven joints free unless a PD actuator holds them): "
                f"{modes or 'no flexible mode'}.")


def explicit_limit(tree: Tree, integrator: str, kp: np.ndarray | None = None,
                   kd: np.ndarray | None = None, undamped: float | None = None) -> float:
    """The step, s, above which MuJoCo's ``integrator`` cannot keep ``tree`` stable about
    q = 0 with the actuators' gains ``kp`` (N·m/rad) and ``kd`` (N·m·s/rad) on each movable
    joint: 2/ω_max (``undamped``, s, when already known), or with the damping it takes
    explicitly, every damping for RK4 and an actuator's for Euler
    (:meth:`Tree.critical_time_step`)."""
    euler = integrator == "Euler" and kd is not None and bool(np.any(kd))
    if integrator == "RK4" or euler:
        return tree.critical_time_step(damped=True, kp=kp, kd=kd, joint_damping=not euler)[0]
    return tree.critical_time_step(kp=kp)[0] if undamped is None else undamped


def choose_integrator(tree: Tree, timestep: float | None, limit: float | None = None) -> str:
    """``implicitfast`` when ``timestep`` (s) is None or within TIMESTEP_SAFETY × the chain's
    explicit limit 2/ω_max (``limit``, s, when known), else ``discrete`` (implicit in the
    springs, stable at any step)."""
    if timestep is None:
        return "implicitfast"
    if limit is None:
        limit, _ = tree.critical_time_step()
    return "implicitfast" if timestep <= TIMESTEP_SAFETY * limit else "discrete"


#: Largest joint count whose report uses the exact damped step (a 2n × 2n eigenproblem); above
#: it, each undamped mode with its modal damping ratio φᵀDφ/(2ω) (exact for proportional damping).
EXACT_UP_TO = 400


def _step_matrix(mass: np.ndarray, k: np.ndarray, d: np.ndarray, h: float,
                 integrator: str, d_explicit: np.ndarray | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
    """(continuous A, MuJoCo's linearized step S) of M q̈ + (D + Dₑ) q̇ + K q = 0, state
    (q, q̇); Dₑ (``d_explicit``) is damping that Euler takes explicitly (an actuator's)."""
    n = k.size
    d_e = np.zeros(n) if d_explicit is None else d_explicit
    if integrator != "Euler":         # the others treat an actuator's damping like a joint's
        d, d_e = d + d_e, np.zeros(n)
    minv_k, minv_d = np.linalg.solve(mass, np.diag(k)), np.linalg.solve(mass, np.diag(d + d_e))
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-minv_k, -minv_d]])
    if integrator == "discrete":      # backward Euler: (M + hD + h²K) v⁺ = M v − hK q
        return a, np.linalg.inv(np.eye(2 * n) - h * a)
    if integrator == "RK4":
        x = h * a
        x2 = x @ x
        return a, np.eye(2 * n) + x + x2 / 2 + x2 @ x / 6 + x2 @ x2 / 24
    # semi-implicit Euler, joint damping implicit: (M + hD) v⁺ = M v − h(Kq + Dₑv), q⁺ = q + h v⁺
    hat_k = np.linalg.solve(mass + h * np.diag(d), np.diag(k))
    hat_m = np.linalg.solve(mass + h * np.diag(d), mass - h * np.diag(d_e))
    v_row = np.hstack([-h * hat_k, hat_m])
    return a, np.vstack([np.hstack([np.eye(n), np.zeros((n, n))]) + h * v_row, v_row])


def _modal(w: float, zeta: float) -> complex:
    """A mode's continuous eigenvalue (positive imaginary part) from ω (rad/s) and ζ."""
    return complex(-zeta * w, w * math.sqrt(max(1.0 - zeta**2, 0.0)))


def _oscillating(values: np.ndarray, floor: float, count: int | None) -> np.ndarray:
    """The eigenvalues of positive imaginary part (one of each pair), lowest |·| first, above
    ``floor`` rad/s: not the rigid modes' zeros, nor a damped rigid mode's real decay."""
    values = values[np.argsort(np.abs(values))]
    values = values[(np.abs(values) > floor) & (values.imag > 1e-9 * np.abs(values))]
    return values if count is None else values[:count]


def step_report(tree: Tree, timestep: float, integrator: str, count: int = 3,
                limit: float | None = None, kp: np.ndarray | None = None,
                kd: np.ndarray | None = None) -> StepReport:
    """The :class:`StepReport` of ``tree`` at ``timestep`` (s) with MuJoCo's ``integrator``.

    The chain's linear dynamics about q = 0 (no gravity) come from its joint-space mass matrix,
    springs and dampers (:meth:`Tree.mass_matrix`) and its PD actuators' gains ``kp``
    (N·m/rad) and ``kd`` (N·m·s/rad) on each movable joint (0 where none), which MuJoCo steps
    like a joint's spring and damper (Euler: the actuator's damping explicitly); MuJoCo's
    step of it is the linear map of its integrator (backward Euler for ``discrete``;
    semi-implicit Euler, implicit in the damping, for the others but RK4), whose eigenvalues
    z give each mode's ln(z)/h. Chains of more than :data:`EXACT_UP_TO` joints use their
    lowest undamped modes with modal damping, and are stable with ``discrete`` or below the
    explicit limit 2/ω_max (``limit``, s: :func:`explicit_limit`, computed when not given).
    """
    h = timestep
    n = len(tree.movable)
    kp = np.zeros(n) if kp is None else np.asarray(kp, dtype=float)
    kd = np.zeros(n) if kd is None else np.asarray(kd, dtype=float)
    if limit is None:
        limit = explicit_limit(tree, integrator, kp, kd)
    k = tree.stiffness() + kp
    d = np.array([j.damping for j in tree.movable])
    if not np.any(k > 0):
        return StepReport(h, integrator, limit, True, (), (), (), ())
    rigid = int(np.count_nonzero(k == 0.0))   # diag(k) has rank #springs: as many rigid modes
    mass = tree.mass_matrix()
    if k.size <= EXACT_UP_TO:
        a, step = _step_matrix(mass, k, d, h, integrator, kd)
        # the rigid modes' zeros lie far below the slowest undamped flexible mode
        w2 = scipy.linalg.eigvalsh(np.diag(k), mass)
        floor = (1e-3 * math.sqrt(max(float(w2[rigid:].min()), 0.0)) if w2.size > rigid
                 else math.inf)
        lam = _oscillating(np.linalg.eigvals(a), floor, count)
        z_all = np.linalg.eigvals(step)
        stable = bool(np.abs(z_all).max() <= 1.0 + 1e-9)
        s = _oscillating(np.log(z_all.astype(complex)) / h, floor, count)
    else:     # the lowest modes only (shift-invert Lanczos); stability from 2/ω_max
        from scipy.sparse.linalg import eigsh

        want = min(rigid + count, k.size - 1)
        shift = -1e-6 * float(k.max()) / float(np.diag(mass).max())
        w2, phi = eigsh(np.diag(k), k=want, M=mass, sigma=shift, which="LM")
        order = np.argsort(w2)[rigid:]
        w = np.sqrt(np.clip(w2[order], 0.0, None))
        phi = phi[:, order]
        zeta = np.einsum("ij,i,ij->j", phi, d + kd, phi) / (2.0 * w)
        stable = integrator == "discrete" or h <= limit
        lam = np.array([_modal(wi, zi) for wi, zi in zip(w, zeta, strict=True)])
        s = np.array([np.log(complex(z[np.argmax(z.imag)])) / h for z in (
            np.linalg.eigvals(_step_matrix(np.eye(1), np.array([wi**2]), np.array([2 * zi * wi]),
                                           h, integrator)[1])
            for wi, zi in zip(w, zeta, strict=True))])
    ok = stable and s.size == lam.size

    def ratio(x: np.ndarray) -> tuple[float, ...]:
        return tuple(float(v) if abs(v) > 1e-9 else 0.0 for v in -x.real / np.abs(x))

    return StepReport(h, integrator, limit, stable,
                      tuple(float(v) for v in np.abs(lam) / (2 * math.pi)),
                      tuple(float(v) for v in np.abs(s) / (2 * math.pi)) if ok
                      else (math.nan,) * lam.size,
                      ratio(lam), ratio(s) if ok else (math.nan,) * lam.size)
