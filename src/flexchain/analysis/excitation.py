"""The start of a simulation against its step (SI units): how much of the start's vibration
energy lies in modes the step does not resolve, and the error (or, when the caller accepts
their removal, the warning) that says so.

A kinked or random start puts most of its energy into the end segments' modes (up to kHz),
which an implicit step of the first mode's scale removes (L-stable SDIRK), damps
(generalized-α) or detunes (the trapezoidal rule). Their ringing also pushes the modes below
through the chain's nonlinear (centrifugal, geometric) terms, which no treatment of the start
keeps short of resolving the ringing, to its phase, for the whole run: the paper arm kinked by
0.1 rad at its root comes out 5-9 % off in the modes below with the ringing removed
(``benchmarks/vibration_grid.md``). So a start whose push :func:`coupling` estimates above
:data:`COUPLING_LIMIT` is refused unless the caller accepts the removal
(``rough_start="remove"``); a rough start below it is run and warned about (not trusted).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg

from flexchain.analysis.integrators import GeneralizedAlpha
from flexchain.analysis.sdirk import Tableau
from flexchain.errors import SimulationError, UnresolvedModeWarning

if TYPE_CHECKING:  # pragma: no cover
    from flexchain.model.core import ChainModel

__all__ = ["rough_start", "coupling", "ROUGH_START_SHARE", "NEGLIGIBLE_START", "COUPLING_LIMIT",
           "SHIFTED_MODES"]

#: A start that puts more than this share of its vibration energy into modes the step does not
#: resolve is warned about (measured on the vibration grid at the default step: random and
#: kinked starts 0.30–1.0, a swinging link 0.009, a soft strip released straight 0.008).
ROUGH_START_SHARE = 0.1
#: A start whose vibration energy is below this fraction of its own elastic and kinetic energy
#: sits at an equilibrium (up to the tolerance it was solved to): not judged.
NEGLIGIBLE_START = 1e-6
#: A rough start is refused (unless its removal is accepted) when its ringing would move the
#: resolved modes by more than this fraction of their RMS motion (:func:`coupling`).
COUPLING_LIMIT = 0.02


def rough_start(fm: ChainModel, m: np.ndarray, q: np.ndarray, v: np.ndarray,
                a: np.ndarray, h: float, scheme: GeneralizedAlpha | Tableau,
                steps: int, duration: float, remove: bool = False) -> UnresolvedModeWarning | None:
    """For a start that puts more than :data:`ROUGH_START_SHARE` of its vibration energy into
    modes of fewer than ``steps`` steps ``h`` (s) per period: the warning that the run removes
    them, or :class:`~flexchain.errors.SimulationError` (raised) where their ringing's push on
    the modes below (:func:`coupling`, over the run's ``duration``, s) exceeds
    :data:`COUPLING_LIMIT` of their motion and ``remove`` is False; None for a smoother start.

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
    eta = -(phi.T @ (m @ a)) / w2          # each mode's distance from the equilibrium
    speed = phi.T @ (m @ v)
    energy = 0.5 * (w2 * eta**2 + speed**2)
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
        what = "L-stable SDIRK step removes them"
    elif scheme.rho_inf < 1.0:
        what = f"generalized-α step (rho_inf = {scheme.rho_inf:g}) damps and detunes them"
    else:                 # the trapezoidal rule keeps their amplitude, not their frequency
        what = "trapezoidal step (rho_inf = 1) keeps them ringing at the wrong frequencies"
    f_cut, f_k = cut / (2.0 * math.pi), w_k / (2.0 * math.pi)
    head = (f"the start puts {share:.0%} of its vibration energy (about the static equilibrium "
            "under gravity, the actuators and the constant loads at t = 0) into modes above "
            f"{f_cut:.4g} Hz, which a step of {h:.3g} s does not resolve (fewer than {steps} "
            f"steps per period; a fixed dt <= {_down(0.999 / (f_k * steps)):.3g} s resolves "
            f"the modes that hold {1.0 - ROUGH_START_SHARE:.0%} of it, up to {f_k:.4g} Hz): "
            f"the {what}")
    push = coupling(fm, q, w2, phi, eta, speed, unresolved, duration)
    said = "all" if math.isinf(push) else f"about {100.0 * push:.2g} %"
    # the estimate is that of a removal (SDIRK); generalized-α's damped, detuned ringing also
    # passes energy into the modes below over the steps it lasts
    leak = "" if isinstance(scheme, Tableau) else (
        "; this step also passes some of their energy into the modes below (the default "
        "integrator='sdirk' removes them at once)")
    if remove or not push > COUPLING_LIMIT:
        return UnresolvedModeWarning(
            f"{head}, so the run shows the modes below; their ringing's push on those, which "
            f"goes with it, moves them by {said} of their motion{leak}")
    raise SimulationError(
        f"{head}, and with them the push their ringing gives the modes below through the "
        f"chain's nonlinear terms: {said} of those modes' motion over the run{leak}; start "
        "nearer an equilibrium (FlexModel.static_equilibrium), resolve every mode "
        "(integrator='radau': error-controlled, slow), or pass rough_start='remove' to "
        "simulate the modes below without that push (warned, not trusted)", 0.0, None)


def _down(x: float) -> float:
    """``x`` > 0 rounded down to three significant digits (a step that stays below a limit)."""
    scale = 10.0 ** (math.floor(math.log10(x)) - 2)
    return math.floor(x / scale) * scale


#: The push of the ringing on at most this many resolved modes (the largest) is weighed for
#: its frequency shift: each costs one more round of the mean force.
SHIFTED_MODES = 4


def coupling(fm: ChainModel, q: np.ndarray, w2: np.ndarray, phi: np.ndarray,
             eta: np.ndarray, speed: np.ndarray, unresolved: np.ndarray,
             duration: float) -> float:
    """How far the ringing of the ``unresolved`` modes moves the others, as a fraction of their
    RMS motion over ``duration`` s (T): second-order averaging over each unresolved mode's
    phase, for a run that removes the ringing at once (L-stable SDIRK).

    With the modes ``phi`` (M-orthonormal, ω² ``w2``, rad²/s²) of the start ``q`` (rad), each
    mode's distance ``eta`` from the linearized equilibrium q_e and its speed ``speed`` (modal
    coordinates, φᵀM(q − q_e) and φᵀMv, as in :func:`rough_start`), mode k rings about q_e
    with the amplitude A_k of its distance and speed, for about τ_k = 1/(φₖᵀ D φₖ) s (D the
    joint dampers: its energy's time constant). Its nonlinear (centrifugal,
    geometric, gravity's) terms give, averaged over the phase (four phases, exact up to the
    cubic terms; RNEA is even in v), a mean force F̄ = ⟨RNEA + K (q − q_ref)⟩ − its value at
    q_e, summed over the modes (the cross terms of different frequencies average out), each
    weighted by the share w_k = min(1, τ_k/T) of the run it rings. On each resolved mode i it is
    a static shift dᵢ = φᵢᵀF̄/ωᵢ² (weights √w_k: a shift that lasts w T of the run), and its
    derivative along φᵢ a stiffness change, a frequency shift δωᵢ whose phase error grows to
    δωᵢ·T (weights w_k). A run without the ringing misses both: the RMS error of a shift
    switched on at rest, d (1 − cos ωt), is √(3/2)·d, that of a phase drift A·δω·T/√6, both
    against the mode's RMS A/√2 and summed in quadrature (a phase error of at most √6: fully
    decorrelated). The frequency shift is weighed on the :data:`SHIFTED_MODES` resolved modes of
    largest amplitude. External loads and the resolved modes' own speed are left out. Cost: (1 +
    3U)(1 + R) RNEA calls, U the unresolved modes, R ≤ SHIFTED_MODES. The error of a run that
    removes the ringing, in the modes of 10 steps per period, measured against DOP853 (paper
    arm, kinks and random starts, N = 8–100): 0.5–2.0× the estimate.
    """
    band = ~unresolved
    amp = np.hypot(eta, speed / np.sqrt(w2))
    if not band.any() or not (amp[unresolved] > 0.0).any():
        return 0.0
    q_eq = q - phi @ eta
    model, data, rnea = fm.model, fm.data, fm.algorithms.rnea
    zero = np.zeros(fm.nv)
    lives = np.einsum("ik,i,ik->k", phi, fm.damping, phi)       # 1/τ_k, 1/s
    share = np.minimum(1.0, 1.0 / np.maximum(lives * duration, 1e-300))

    def residual(qc: np.ndarray, vc: np.ndarray, ac: np.ndarray) -> np.ndarray:
        return rnea(model, data, qc, vc, ac) + fm.stiffness * (qc - fm.q_ref)

    rings = [(phi[:, k] * amp[k], math.sqrt(w2[k]), share[k])
             for k in np.flatnonzero(unresolved) if amp[k] > 0.0]

    def mean_force(qc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """F̄ at qc, weighted by √w_k and by w_k."""
        base = residual(qc, zero, zero)
        lasting, total = np.zeros(fm.nv), np.zeros(fm.nv)
        for shape, w, ringing in rings:       # the phases 0 and π; π/2 and 3π/2 in one call
            part = (0.25 * (residual(qc + shape, zero, -w * w * shape)
                            + residual(qc - shape, zero, w * w * shape))
                    + 0.5 * residual(qc, w * shape, zero) - base)   # RNEA is even in v
            lasting += math.sqrt(ringing) * part
            total += ringing * part
        return lasting, total

    lasting, total = mean_force(q_eq)
    shift = (phi[:, band].T @ lasting) / w2[band]
    error = 1.5 * float(shift @ shift)
    eps = 1e-3 * float(np.linalg.norm(amp))
    resolved = np.flatnonzero(band)
    for i in resolved[np.argsort(-amp[resolved])][:SHIFTED_MODES]:
        if not amp[i] > 0.0:
            break
        stiffer = phi[:, i] @ (mean_force(q_eq + eps * phi[:, i])[1] - total) / eps
        phase = min(abs(stiffer) / (2.0 * math.sqrt(w2[i])) * duration, math.sqrt(6.0))
        error += (phase * amp[i]) ** 2 / 6.0
    size = float(np.linalg.norm(amp[band])) / math.sqrt(2.0)
    if size == 0.0:
        return math.inf if error > 0.0 else 0.0
    return math.sqrt(error) / size
