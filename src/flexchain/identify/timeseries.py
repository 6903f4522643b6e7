"""Natural frequencies and damping ratios from a measured free decay (SI units).

Two steps, both standard: the eigensystem realization algorithm (ERA, Juang & Pappa 1985) on
the Hankel matrix of the samples gives the poles (no starting guess needed), then a nonlinear
least-squares fit of a sum of exponentially damped sinusoids (plus an offset),

    y(t) = c + Σᵢ exp(−σᵢ t)·(aᵢ cos ωᵢt + bᵢ sin ωᵢt),

refines them on every sample. With white measurement noise the fit is the maximum-likelihood
estimate and its covariance s²(JᵀJ)⁻¹ (s² the residual variance) gives the standard deviations
of each mode's natural frequency fₙ = √(σ² + ω²)/2π and damping ratio ζ = σ/(2πfₙ), propagated
through their Jacobian. The signal can be any sensor that sees the modes linearly (tip or root
acceleration, root strain, hub angle), from a free decay: start it after the excitation ends.
Or from the response to a known input (:mod:`flexchain.identify.forced`): ``input=``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.optimize

from flexchain.errors import FlexchainError, SpecError
from flexchain.validation import positive_int

__all__ = ["ModalFit", "era", "fit_modes", "SIGNIFICANCE"]

#: A fitted oscillation counts as a mode when its amplitude exceeds this many of its standard
#: deviations (the rest are the realization's noise poles).
SIGNIFICANCE = 5.0


@dataclass(frozen=True)
class ModalFit:
    """Modes fitted to a free decay or a forced response, lowest first (SI units).

    Attributes
    ----------
    frequencies, frequency_std : numpy.ndarray
        Undamped natural frequencies and their standard deviations, Hz.
    damping_ratios, damping_std : numpy.ndarray
        Damping ratios and their standard deviations.
    amplitudes : numpy.ndarray
        Each mode's amplitude at t = 0 (the signal's unit); of a forced response, its static
        gain (signal unit per input unit).
    times, signal, fitted : numpy.ndarray
        The samples fitted (s; signal unit) and the fitted model at those times.
    noise : float
        RMS of the residuals (the signal's unit).
    """

    frequencies: np.ndarray
    frequency_std: np.ndarray
    damping_ratios: np.ndarray
    damping_std: np.ndarray
    amplitudes: np.ndarray
    times: np.ndarray
    signal: np.ndarray
    fitted: np.ndarray
    noise: float


def era(signal: np.ndarray, dt: float, order: int, rows: int | None = None) -> np.ndarray:
    """Continuous-time poles (rad/s) of a free decay sampled every ``dt`` s, by ERA with a
    realization of ``order`` states (twice the number of modes, or more to absorb noise)."""
    y = np.asarray(signal, dtype=float).ravel()
    n = y.size
    r = min(n // 3, 100) if rows is None else rows
    c = min(n - r - 1, 4 * r)
    if r <= order or c <= order:
        raise SpecError("signal", f"{n} samples", f"more than {4 * order} samples for order "
                        f"{order}")
    idx = np.arange(r)[:, None] + np.arange(c)[None, :]
    h0, h1 = y[idx], y[idx + 1]
    u, sv, vt = scipy.linalg.svd(h0, full_matrices=False)
    u, sv, vt = u[:, :order], sv[:order], vt[:order]
    w = 1.0 / np.sqrt(sv)
    a = (w[:, None] * u.T) @ h1 @ (vt.T * w[None, :])
    z = np.linalg.eigvals(a)
    return np.log(z.astype(complex)) / dt


def _model(p: np.ndarray, t: np.ndarray, m: int) -> np.ndarray:
    sigma, omega, a, b = p[:m], p[m:2 * m], p[2 * m:3 * m], p[3 * m:4 * m]
    e = np.exp(-np.outer(t, sigma))
    return p[-1] + (e * (a * np.cos(np.outer(t, omega)) + b * np.sin(np.outer(t, omega)))).sum(1)


def _amplitudes(t: np.ndarray, y: np.ndarray, sigma: np.ndarray,
                omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares (a, b, c) for fixed poles, and which poles are significant."""
    e = np.exp(-np.outer(t, sigma))
    basis = np.hstack([e * np.cos(np.outer(t, omega)), e * np.sin(np.outer(t, omega)),
                       np.ones((t.size, 1))])
    lin, res, *_ = np.linalg.lstsq(basis, y, rcond=None)
    m = sigma.size
    r = y - basis @ lin
    cov = (r @ r) / max(1, t.size - lin.size) * scipy.linalg.pinv(basis.T @ basis)
    amp = np.hypot(lin[:m], lin[m:2 * m])
    std = np.sqrt(np.diag(cov)[:m] + np.diag(cov)[m:2 * m])
    return lin, amp > SIGNIFICANCE * std


def _jacobian(p: np.ndarray, t: np.ndarray, m: int) -> np.ndarray:
    sigma, omega, a, b = p[:m], p[m:2 * m], p[2 * m:3 * m], p[3 * m:4 * m]
    e = np.exp(-np.outer(t, sigma))
    c, s = np.cos(np.outer(t, omega)), np.sin(np.outer(t, omega))
    osc = e * (a * c + b * s)
    return np.hstack((-t[:, None] * osc, t[:, None] * e * (b * c - a * s), e * c, e * s,
                      np.ones((t.size, 1))))


def fit_modes(times: np.ndarray, signal: np.ndarray, modes: int = 2, *,
              extra: int = 2, input: np.ndarray | Callable[[float], float] | None = None
              ) -> ModalFit:
    """Fit the ``modes`` lowest modes of a free decay ``signal`` sampled at ``times`` (s, evenly
    spaced); ``extra`` more modes are fitted along (higher modes the sensor sees) and dropped.

    With ``input`` (the known input driving the response, e.g. a hub torque in N·m: its samples
    at ``times`` or a function of time t, s), the signal is a forced response from rest instead,
    fitted by output error (:func:`flexchain.identify.forced.fit_forced`); ``amplitudes`` are
    then each mode's static gain bᵢ/ωᵢ² (signal unit per input unit).

    Raises
    ------
    SpecError
        Bad samples. FlexchainError: fewer oscillating modes than asked, or no convergence.
    """
    m_req = positive_int("modes", modes)
    if isinstance(extra, bool) or not isinstance(extra, (int, np.integer)) or extra < 0:
        raise SpecError("extra", extra, "an integer >= 0 (modes fitted along and dropped)")
    t = np.asarray(times, dtype=float).ravel()
    y = np.asarray(signal, dtype=float).ravel()
    if t.size != y.size or t.size < 20 or not (np.isfinite(t).all() and np.isfinite(y).all()):
        raise SpecError("times/signal", f"{t.size}/{y.size} samples",
                        "two finite arrays of one length, at least 20 samples")
    dt = np.diff(t)
    if np.any(dt <= 0) or np.ptp(dt) > 1e-6 * dt.mean():
        raise SpecError("times", "uneven", "evenly spaced, increasing sample times, s")
    h = float(dt.mean())
    if not np.ptp(y) > 0.0:
        raise SpecError("signal", "constant", "a signal that varies (a decay or a response)")
    if input is not None:
        return _forced(t, y, input, m_req, extra)
    tt = t - t[0]
    poles = era(y - y.mean(), h, 2 * (m_req + extra) + 2)
    nyquist = np.pi / h
    osc = poles[(poles.imag > 1e-6) & (poles.imag < 0.95 * nyquist) & (poles.real < 0)]
    osc = osc[np.argsort(osc.imag)]
    if osc.size < m_req:
        raise FlexchainError(f"the signal shows {osc.size} decaying oscillations, fewer than "
                             f"the {m_req} modes asked (record longer or excite more)")
    # linear amplitudes for these poles; the insignificant ones (noise poles) are dropped
    sigma0, omega0 = -osc.real, osc.imag
    for _ in range(2):
        m = sigma0.size
        lin, keep = _amplitudes(tt, y, sigma0, omega0)
        if keep.all() or keep.sum() < m_req:
            break
        sigma0, omega0 = sigma0[keep], omega0[keep]
    m = sigma0.size
    # then every parameter together
    p0 = np.concatenate((sigma0, omega0, lin[:m], lin[m:2 * m], lin[-1:]))
    sol = scipy.optimize.least_squares(lambda p: _model(p, tt, m) - y, p0,
                                       jac=lambda p: _jacobian(p, tt, m), method="lm",
                                       xtol=1e-10, ftol=1e-10)
    if not sol.success:
        raise FlexchainError(f"the damped-sinusoid fit did not converge: {sol.message}")
    p = sol.x
    res = sol.fun
    dof = max(1, y.size - p.size)
    s2 = float(res @ res) / dof
    cov = s2 * scipy.linalg.pinv(sol.jac.T @ sol.jac)
    sig, om = p[:m], np.abs(p[m:2 * m])
    wn = np.hypot(sig, om)
    amp_all = np.hypot(p[2 * m:3 * m], p[3 * m:4 * m])
    amp_std = np.sqrt(np.diag(cov)[2 * m:3 * m] + np.diag(cov)[3 * m:4 * m])
    # noise poles out: amplitudes within SIGNIFICANCE standard deviations of zero, or, on a
    # signal without noise (σ ≈ 0), below the rounding of the largest amplitude
    floor = np.maximum(SIGNIFICANCE * amp_std, 1e-9 * float(amp_all.max(initial=0.0)))
    real = np.flatnonzero((amp_all > floor) & (sig > 0))
    if real.size < m_req:
        raise FlexchainError(f"the signal shows {real.size} significant decaying oscillations, "
                             f"fewer than the {m_req} modes asked (record longer or excite more)")
    order = real[np.argsort(wn[real])][:m_req]
    f, std_f, z, std_z, amp = [], [], [], [], []
    for i in order:
        ci = cov[np.ix_([i, m + i], [i, m + i])]
        # fn = √(σ² + ω²)/2π, ζ = σ/√(σ² + ω²)
        g_f = np.array([sig[i], om[i]]) / (wn[i] * 2 * np.pi)
        g_z = np.array([om[i] ** 2, -sig[i] * om[i]]) / wn[i] ** 3
        f.append(wn[i] / (2 * np.pi))
        z.append(sig[i] / wn[i])
        std_f.append(np.sqrt(g_f @ ci @ g_f))
        std_z.append(np.sqrt(g_z @ ci @ g_z))
        amp.append(np.hypot(p[2 * m + i], p[3 * m + i]))
    return ModalFit(frequencies=np.array(f), frequency_std=np.array(std_f),
                    damping_ratios=np.array(z), damping_std=np.array(std_z),
                    amplitudes=np.array(amp), times=t, signal=y, fitted=_model(p, tt, m),
                    noise=float(np.sqrt(s2)))


def _forced(t: np.ndarray, y: np.ndarray, input: np.ndarray | Callable[[float], float],
            m_req: int, extra: int) -> ModalFit:
    from flexchain.identify.forced import fit_forced

    fit = fit_forced(t, y, input, m_req, extra)
    m = fit.omega.size
    var = np.diag(fit.cov)
    gains = fit.gains.reshape(m, 2)
    g_var = var[2 * m + 2:].reshape(m, 2)
    # significant: (b, e) beyond SIGNIFICANCE standard deviations; a damping ratio at the
    # fit's bounds is no resonance of the data
    chi = np.sqrt(((gains ** 2) / np.maximum(g_var, 1e-300)).sum(axis=1))
    real = np.flatnonzero((chi > SIGNIFICANCE) & (fit.zeta > 2e-5) & (fit.zeta < 0.89))
    if real.size < m_req:
        raise FlexchainError(f"the response shows {real.size} significant modes, fewer than "
                             f"the {m_req} asked (excite a wider band or record longer)")
    order = real[np.argsort(fit.omega[real])][:m_req]
    w = fit.omega[order]
    return ModalFit(frequencies=w / (2 * np.pi), frequency_std=np.sqrt(var[order]) / (2 * np.pi),
                    damping_ratios=fit.zeta[order], damping_std=np.sqrt(var[m + order]),
                    amplitudes=gains[order, 0] / w ** 2, times=t, signal=y, fitted=fit.fitted,
                    noise=fit.noise)
