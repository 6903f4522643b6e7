"""Natural frequencies and damping ratios from the response to a known input (SI units).

An output-error fit: the response is modelled as a sum of damped second-order modes driven by
the known input u, plus an offset c and a direct term d·u (the quasi-static response of the
modes above the band: residual flexibility),

    y = c + d·u + Σᵢ (bᵢ·yᵢ + eᵢ·ẏᵢ),   ÿᵢ + 2ζᵢωᵢ ẏᵢ + ωᵢ² yᵢ = u,   yᵢ = ẏᵢ = 0 at first,

(the ẏᵢ terms let any sensor in: displacement, strain, velocity, acceleration, whose modes
all read (bᵢ + eᵢs)/(s² + 2ζᵢωᵢs + ωᵢ²)),

each mode simulated exactly for an input linear between the samples (first-order hold, the
natural reading of a sampled smooth signal; sample a switching input finely). The linear
coefficients (c, d, bᵢ) are solved for every trial (ωᵢ, ζᵢ) (variable projection), the poles
start at the peaks of the measured frequency response |Y/U| and are refined by nonlinear least
squares. With white output noise the covariance s²(JᵀJ)⁻¹ of every parameter, J the full
Jacobian at the solution, gives each mode's standard deviations, as for a free decay.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.signal

from flexchain.errors import FlexchainError, SpecError

__all__ = ["ForcedFit", "fit_forced", "responses"]


def responses(u: np.ndarray, dt: float, omega: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """Responses (n, 2m) of the modes 1/(s² + 2ζωs + ω²) and s/(s² + 2ζωs + ω²) (s², s per
    input unit) to the input ``u`` sampled every ``dt`` s, from rest, first-order hold."""
    out = np.empty((u.size, 2 * omega.size))
    for i, (w, z) in enumerate(zip(omega, zeta, strict=True)):
        den = [1.0, 2.0 * z * w, w * w]
        for j, num in enumerate(([1.0], [1.0, 0.0])):
            nd, dd, _ = scipy.signal.cont2discrete((num, den), dt, method="foh")
            out[:, 2 * i + j] = scipy.signal.lfilter(np.ravel(nd), dd, u)
    return out


def _basis(u: np.ndarray, dt: float, omega: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    return np.column_stack((np.ones(u.size), u, responses(u, dt, omega, zeta)))


def _candidates(y: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
    """Candidate frequencies (rad/s): the peaks of the measured gain |Y/U| where the input has
    energy, most prominent first."""
    n = 1 << int(np.ceil(np.log2(4 * y.size)))           # zero-padded: finer peak positions
    yf, uf = np.fft.rfft(y - y.mean(), n), np.fft.rfft(u - u.mean(), n)
    f = np.fft.rfftfreq(n, dt)
    band = (np.abs(uf) > 1e-2 * np.abs(uf).max()) & (f > 0)
    if band.sum() < 3:
        return np.zeros(0)
    gain = np.log(np.abs(yf[band]) + 1e-300) - np.log(np.abs(uf[band]))
    idx, props = scipy.signal.find_peaks(gain, prominence=0.5)    # 1.65x over the flanks
    return 2 * np.pi * f[band][idx[np.argsort(props["prominences"])[::-1]]]


def _refine(y: np.ndarray, u: np.ndarray, dt: float, w0: np.ndarray,
            z0: np.ndarray) -> scipy.optimize.OptimizeResult:
    """Nonlinear least squares over the poles (ω, ζ), the linear coefficients projected out."""
    m = w0.size

    def residual(p: np.ndarray) -> np.ndarray:
        a = _basis(u, dt, p[:m], p[m:])
        lin, *_ = np.linalg.lstsq(a, y, rcond=None)
        return a @ lin - y

    lo = np.concatenate((0.5 * w0, np.full(m, 1e-5)))
    hi = np.concatenate((2.0 * w0, np.full(m, 0.9)))
    return scipy.optimize.least_squares(residual, np.concatenate((w0, np.clip(z0, 2e-5, 0.8))),
                                        bounds=(lo, hi),
                                        x_scale=np.concatenate((w0, np.full(m, 0.01))),
                                        xtol=1e-12, ftol=1e-12, diff_step=1e-7)


def _rss(y: np.ndarray, a: np.ndarray) -> float:
    lin, *_ = np.linalg.lstsq(a, y, rcond=None)
    r = a @ lin - y
    return float(r @ r)


class ForcedFit:
    """The fitted parameters of :func:`fit_forced` (SI units): ``omega`` (rad/s), ``zeta``,
    ``gains`` (bᵢ, eᵢ) interleaved (signal unit·s² and ·s per input unit), ``offset``,
    ``direct`` and their covariance ``cov`` over (ω, ζ, c, d, b₁, e₁, ...), the ``fitted``
    response and the residual RMS ``noise``."""

    def __init__(self, omega: np.ndarray, zeta: np.ndarray, linear: np.ndarray,
                 cov: np.ndarray, fitted: np.ndarray, noise: float) -> None:
        self.omega, self.zeta = omega, zeta
        self.offset, self.direct, self.gains = float(linear[0]), float(linear[1]), linear[2:]
        self.cov, self.fitted, self.noise = cov, fitted, noise


def fit_forced(times: np.ndarray, signal: np.ndarray,
               input: np.ndarray | Callable[[float], float], modes: int,
               extra: int = 2) -> ForcedFit:
    """Fit ``modes`` (up to ``modes + extra`` where the response shows them) damped modes
    driven by the known ``input`` to ``signal``, both sampled at the evenly spaced ``times``
    (s); ``input`` is an array of those samples or a function of time t (s).

    Raises
    ------
    SpecError
        An input of the wrong length or not finite. FlexchainError: fewer resonances in the
        response than modes asked, or no convergence.
    """
    t = np.asarray(times, dtype=float).ravel()
    y = np.asarray(signal, dtype=float).ravel()
    step = np.diff(t)
    if (t.size != y.size or t.size < 20 or not np.isfinite(y).all()
            or np.any(step <= 0) or np.ptp(step) > 1e-6 * step.mean()):
        raise SpecError("times/signal", f"{t.size}/{y.size} samples", "two finite arrays of one "
                        "length, at least 20 samples, at evenly spaced increasing times (s)")
    u = (np.array([float(input(ti)) for ti in t]) if callable(input)
         else np.asarray(input, dtype=float).ravel())
    if u.size != t.size or not np.isfinite(u).all() or not np.any(u != 0.0):
        raise SpecError("input", f"{u.size} samples", f"{t.size} finite samples of the known "
                        "input (not all zero), or a function of time")
    dt = float(step.mean())
    cands = _candidates(y, u, dt)
    # forward selection: add the candidate peak that explains most of what is left (at a
    # trial damping ratio of 2 %), refine every pole, stop when a mode explains no more than
    # the noise would (25 residual variances)
    omega, zeta = np.zeros(0), np.zeros(0)
    sol = None
    rss = _rss(y, _basis(u, dt, omega, zeta))
    while omega.size < modes + extra and cands.size:
        base = _basis(u, dt, omega, zeta)
        trial = [_rss(y, np.column_stack((base, responses(u, dt, np.array([w]),
                                                          np.array([0.02])))))
                 for w in cands]
        j = int(np.argmin(trial))
        s2 = rss / max(1, y.size - base.shape[1])
        if rss - trial[j] < 25.0 * s2:
            break
        sol = _refine(y, u, dt, np.append(omega, cands[j]), np.append(zeta, 0.02))
        if not sol.success:
            raise FlexchainError(f"the forced-response fit did not converge: {sol.message}")
        m = omega.size + 1
        omega, zeta = sol.x[:m], sol.x[m:]
        rss = float(sol.fun @ sol.fun)
        near = np.abs(cands[:, None] - omega[None, :]).min(axis=1) < 0.02 * cands
        cands = cands[~near]
    if omega.size < modes or sol is None:
        raise FlexchainError(f"the response shows {omega.size} resonances, fewer than the "
                             f"{modes} modes asked (excite a wider band or record longer)")
    m = omega.size
    omega, zeta = sol.x[:m], sol.x[m:]
    a = _basis(u, dt, omega, zeta)
    lin, *_ = np.linalg.lstsq(a, y, rcond=None)
    res = a @ lin - y
    # the full Jacobian over (ω, ζ, c, d, b, e): central differences in the poles, the basis in
    # the linear coefficients
    cols = []
    for j in range(2 * m):
        eps = 1e-6 * max(abs(sol.x[j]), 1e-3)
        up, dn = sol.x.copy(), sol.x.copy()
        up[j] += eps
        dn[j] -= eps
        cols.append((_basis(u, dt, up[:m], up[m:]) @ lin - _basis(u, dt, dn[:m], dn[m:]) @ lin)
                    / (2 * eps))
    jac = np.column_stack((*cols, a))
    s2 = float(res @ res) / max(1, y.size - jac.shape[1])
    cov = s2 * scipy.linalg.pinv(jac.T @ jac)
    return ForcedFit(omega, zeta, lin, cov, a @ lin, float(np.sqrt(s2)))
