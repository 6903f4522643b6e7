"""The start of a simulation against its step (SI units): how much of the start's vibration
energy lies in modes the step does not resolve, and the warning that says so.

A kinked or random start puts most of its energy into the end segments' modes, which an
implicit step of the first mode's scale removes (L-stable SDIRK), damps (generalized-α) or
detunes (the trapezoidal rule); the run then shows the modes below, and the warning names the
share, the frequency above which the step resolves nothing and the step that would.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg

from flexchain.analysis.integrators import GeneralizedAlpha
from flexchain.analysis.sdirk import Tableau
from flexchain.errors import UnresolvedModeWarning

if TYPE_CHECKING:  # pragma: no cover
    from flexchain.model.core import ChainModel

__all__ = ["rough_start", "ROUGH_START_SHARE", "NEGLIGIBLE_START"]

#: A start that puts more than this share of its vibration energy into modes the step does not
#: resolve is warned about (measured on the vibration grid at the default step: random and
#: kinked starts 0.30–1.0, a swinging link 0.009, a soft strip released straight 0.008).
ROUGH_START_SHARE = 0.1
#: A start whose vibration energy is below this fraction of its own elastic and kinetic energy
#: sits at an equilibrium (up to the tolerance it was solved to): not judged.
NEGLIGIBLE_START = 1e-6


def rough_start(fm: ChainModel, m: np.ndarray, q: np.ndarray, v: np.ndarray,
                a: np.ndarray, h: float, scheme: GeneralizedAlpha | Tableau,
                steps: int) -> UnresolvedModeWarning | None:
    """The warning for a start that puts more than :data:`ROUGH_START_SHARE` of its vibration
    energy into modes of fewer than ``steps`` steps ``h`` (s) per period, else None.

    The modes are those of the springs with the start's inertia ``m`` (M-orthonormal φᵢ,
    ωᵢ > 0); mode i holds ½ ((φᵢᵀ M a)² / ωᵢ² + (φᵢᵀ M v)²), the energy of its distance from
    the (linearized) static equilibrium under the forces at t = 0 (its acceleration ``a``,
    rad/s²: gravity, actuators, constant loads) and of its velocity ``v`` (rad/s): a kink or
    a random start holds most of it in the end segments' modes, a release or a push in the
    first ones."""
    if not fm.elastic.any():
        return None
    try:
        w2, phi = scipy.linalg.eigh(np.diag(fm.stiffness), m)
    except (np.linalg.LinAlgError, ValueError):
        return None
    flexible = w2 > 1e-12 * max(float(w2.max()), 0.0)
    if not flexible.any():
        return None
    w2, phi = w2[flexible], phi[:, flexible]
    energy = 0.5 * ((phi.T @ (m @ a)) ** 2 / w2 + (phi.T @ (m @ v)) ** 2)
    total = float(energy.sum())
    # a start at an equilibrium up to the solver's tolerance holds only the energy of that
    # residual: no share to judge against the start's own elastic and kinetic energy
    dq = q - fm.q_ref
    own = 0.5 * float(dq @ (fm.stiffness * dq) + v @ (m @ v))
    if total <= NEGLIGIBLE_START * own:
        return None
    omega = np.sqrt(w2)
    unresolved = omega * h * steps > 2.0 * math.pi
    share = float(energy[unresolved].sum()) / total if total > 0.0 else 0.0
    if not share > ROUGH_START_SHARE:
        return None
    # the lowest modes that hold all but ROUGH_START_SHARE of it, and the step that resolves them
    k = int(np.searchsorted(np.cumsum(energy) / total, 1.0 - ROUGH_START_SHARE))
    w_k = float(omega[min(k, omega.size - 1)])
    cut = 2.0 * math.pi / (h * steps)
    if isinstance(scheme, Tableau):
        what = "L-stable SDIRK step removes them, so the run shows the modes below"
    elif scheme.rho_inf < 1.0:
        what = (f"generalized-α step (rho_inf = {scheme.rho_inf:g}) damps and detunes them, "
                "so the run shows the modes below")
    else:                 # the trapezoidal rule keeps their amplitude, not their frequency
        what = "trapezoidal step (rho_inf = 1) keeps them ringing at the wrong frequencies"
    f_cut, f_k = cut / (2.0 * math.pi), w_k / (2.0 * math.pi)
    dt_k = 1.0 / (f_k * steps)
    return UnresolvedModeWarning(
        f"the start puts {share:.0%} of its vibration energy (about the static equilibrium "
        "under gravity, the actuators and the constant loads at t = 0) into modes above "
        f"{f_cut:.4g} Hz, which a step of {h:.3g} s does not resolve (fewer than "
        f"{steps} steps per period): the {what}; pass a fixed "
        f"dt <= {dt_k:.3g} s to resolve the modes "
        f"that hold {1.0 - ROUGH_START_SHARE:.0%} of it (up to {f_k:.4g} Hz), or start "
        "nearer an equilibrium (FlexModel.static_equilibrium)")
