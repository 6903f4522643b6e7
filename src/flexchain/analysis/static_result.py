"""The result of a static solve: a converged equilibrium with its stability (SI units)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from flexchain.summary import summary_repr

__all__ = ["StaticResult", "CONSERVATIVE_CHECK", "NONCONSERVATIVE_CHECK"]

#: ``StaticResult.stability_check`` of a conservative load and of one without potential.
CONSERVATIVE_CHECK = "energy minimum: the symmetric tangent is positive definite"
NONCONSERVATIVE_CHECK = ("undamped linearisation: every eigenvalue of M^-1 T has a positive real "
                         "part (no divergence) and is real up to a growth that 0.1 % modal damping "
                         "suppresses (no flutter)")


@dataclass(frozen=True)
class StaticResult:
    """A converged static equilibrium (SI units).

    Attributes
    ----------
    q : numpy.ndarray
        Joint angles, rad.
    tip_position : numpy.ndarray
        Tip position in the world frame, m.
    tip_rotation : numpy.ndarray
        Tip orientation in the world frame (3×3 rotation matrix).
    tip_rotation_vector : numpy.ndarray
        Rotation vector of the tip relative to the world axes, rad, followed continuously along
        the chain from the clamp (not wrapped into [0, π]: a tip moment with ML/EI = 2π gives
        2π about y).
    converged : bool
        Always True (a solve that does not converge raises :class:`StaticSolveError`).
    stable : bool
        Whether the equilibrium is stable (see ``stability_check``). A statically unstable one
        (an energy saddle, or divergence under a load without potential) raises unless
        ``allow_unstable=True``; flutter (a dynamic instability of the undamped linearisation
        under a follower load or a 3-D dead moment, whose onset depends on mass and damping) is
        reported here with ``stable=False`` and explained in ``stability_detail``, and so is a
        kinetic divergence (a real ω² < 0 of M^-1 T while no eigenvalue of T has a resolved
        negative real part: no static instability). An eigenvalue within what the chain
        resolves of 0 is neutral, not unstable (``neutral_directions``;
        :func:`flexchain.analysis.stability.resolution`).
    stability_detail : str
        What the stability check found (smallest eigenvalue, or the flutter eigenvalue), and the
        neutral directions with the threshold, N·m/rad.
    neutral_directions : int
        Eigenvalues of the tangent within what the chain resolves of 0 (as many of the smallest
        ω² are left out of the kinetic check): directions of neutral equilibrium, e.g. the
        rotation of an isotropic rod's buckled shape about the load axis.
    min_eigenvalue : float
        Smallest eigenvalue of the (symmetric part of the) tangent stiffness on the elastic
        joints, N·m/rad. For a conservative load, stable ⇔ > 0.
    stability_check : str
        What ``stable`` means for this load (energy minimum, or no divergence/flutter of the
        undamped linearisation for follower loads and tip moments).
    energy : float or None
        Total potential energy (springs + gravity − f·p_tip), J; the gravity part −Σ m g·c is
        zero with every centre of mass c at the base origin; ``None`` for loads without a
        potential (follower load, tip moment).
    iterations : int
        Newton iterations in total, every load step (and fallback) included.
    residual_norm : float
        Max-norm of the residual on the elastic joints, N·m.
    tolerance : float
        Residual tolerance used, N·m: ``atol + rtol·max(‖K(q − q_ref)‖∞, ‖τ_load‖∞, G)``
        with G the size of the load's moments (:func:`flexchain.analysis.statics.solve`).
    load_steps : int
        Accepted load increments (1 when the full load was reached at once).
    rejected_steps : int
        Load increments tried and cut (Newton failure, energy check, instability).
    method : str
        ``"continuation"`` or ``"direct"`` (Newton at the full load from ``q0``).
    fallbacks : tuple of str
        What went beyond plain continuation, in words (branch switch at a bifurcation,
        snap-through at a limit point, a direct solve replaced by continuation).
    actuator_torque : numpy.ndarray
        Torque the actuated (locked) joints must give to hold the equilibrium, N·m (zero on
        elastic joints).
    tip_position_unloaded : numpy.ndarray
        Tip position at the reference configuration, m.
    tip_force, tip_moment : numpy.ndarray
        The load that was solved for, N and N·m.
    gravity, follower : bool
        Whether gravity acted, and whether the tip load was a follower load.
    """

    __repr__ = summary_repr  # a one-line summary, not every array in full

    q: np.ndarray
    tip_position: np.ndarray
    tip_rotation: np.ndarray
    converged: bool
    iterations: int
    residual_norm: float
    load_steps: int
    actuator_torque: np.ndarray
    tip_position_unloaded: np.ndarray
    tip_force: np.ndarray
    tip_moment: np.ndarray
    gravity: bool
    follower: bool
    stable: bool = True
    stability_detail: str = ""
    neutral_directions: int = 0
    min_eigenvalue: float = math.nan
    stability_check: str = CONSERVATIVE_CHECK
    energy: float | None = None
    tolerance: float = 0.0
    rejected_steps: int = 0
    method: str = "continuation"
    fallbacks: tuple[str, ...] = ()
    tip_rotation_vector: np.ndarray = field(default_factory=lambda: np.zeros(3))

    @property
    def tip_displacement(self) -> np.ndarray:
        """Tip displacement from the unloaded shape, world frame, m."""
        return self.tip_position - self.tip_position_unloaded

    @property
    def tip_rotation_angle(self) -> float:
        """Angle of the tip rotation relative to the world axes, rad (unwrapped, ≥ 0)."""
        return float(np.linalg.norm(self.tip_rotation_vector))
