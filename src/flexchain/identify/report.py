"""Identify a link from a measured free decay or forced response: modes, then parameters, then
damping (SI units).

:func:`identify` chains :func:`flexchain.identify.timeseries.fit_modes` (frequencies and damping
ratios with their standard deviations), :func:`flexchain.identify.frequencies.fit_frequencies`
(Young's modulus, payload, hub inertia from the frequencies) and a weighted least-squares fit of
Rayleigh damping ζᵢ = α/(2ωᵢ) + βωᵢ/2 to the measured damping ratios. The fitted link carries
the measured first damping ratio as its ``damping_ratio`` (stiffness-proportional damping, the
model's own kind: ζᵢ = ζ₁ωᵢ/ω₁); :meth:`Identification.report` prints every value ± its 95 %
interval and the residuals, :meth:`Identification.figure` draws measured against fitted.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from flexchain.description.arm import Arm
from flexchain.description.link import FlexibleLink
from flexchain.errors import FlexchainError
from flexchain.identify.frequencies import Z95, FrequencyFit, fit_frequencies
from flexchain.identify.timeseries import ModalFit, fit_modes

__all__ = ["Identification", "identify", "rayleigh_fit", "new_figure"]

_UNITS = {"youngs_modulus": ("E", 1e-9, "GPa"), "tip_mass": ("payload", 1e3, "g"),
          "hub_inertia": ("hub inertia", 1e6, "g·cm²")}


def rayleigh_fit(frequencies: np.ndarray, ratios: np.ndarray,
                 std: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rayleigh coefficients (α 1/s, β s) fitted to damping ratios at frequencies (Hz), weighted
    by their standard deviations, and their covariance. With one mode, α = 0 (β alone)."""
    w = 2.0 * np.pi * np.asarray(frequencies, dtype=float)
    a = np.column_stack((0.5 / w, 0.5 * w)) / np.asarray(std)[:, None]
    b = np.asarray(ratios) / np.asarray(std)
    if w.size == 1:
        beta = b[0] / a[0, 1]
        return np.array([0.0, beta]), np.diag([0.0, 1.0 / a[0, 1] ** 2])
    coef, *_ = np.linalg.lstsq(a, b, rcond=None)
    return coef, np.linalg.pinv(a.T @ a)


@dataclass(frozen=True)
class Identification:
    """What :func:`identify` found (SI units).

    Attributes
    ----------
    link : FlexibleLink or Arm
        The fitted link (parameters and ``damping_ratio``), or arm (parameters, and every
        flexible part's ``damping_ratio``).
    modal : ModalFit
        Frequencies (Hz) and damping ratios of the measured modes, with standard deviations.
    parameters : FrequencyFit
        The parameters fitted to those frequencies.
    rayleigh, rayleigh_cov : numpy.ndarray
        Rayleigh damping (α 1/s, β s) fitted to the damping ratios, and its covariance.
    """

    link: FlexibleLink | Arm
    modal: ModalFit
    parameters: FrequencyFit
    rayleigh: np.ndarray
    rayleigh_cov: np.ndarray

    def report(self) -> str:
        """A plain-text report: each value ± its 95 % interval, and the residuals."""
        p, m = self.parameters, self.modal
        lines = ["parameter            fitted ± 95 %"]
        for name, v, s in zip(p.names, p.values, p.std, strict=True):
            label, scale, unit = _UNITS[name]
            lines.append(f"  {label:<16} {v * scale:12.5g} ± {Z95 * s * scale:.3g} {unit}")
        lines.append("mode  measured f (Hz)        model f (Hz)  residual/σ   damping ratio ± 95 %")
        for i, (f, sf, fm, z, sz) in enumerate(zip(m.frequencies, m.frequency_std, p.fitted,
                                                   m.damping_ratios, m.damping_std,
                                                   strict=True)):
            lines.append(f"  {p.modes[i]:<3} {f:10.5f} ± {Z95 * sf:<9.2g} {fm:10.5f} "
                         f"{(fm - f) / sf:9.2f}      {z:.5f} ± {Z95 * sz:.2g}")
        a, b = self.rayleigh
        lines.append(f"Rayleigh damping: alpha = {a:.4g} 1/s, beta = {b:.4g} s; "
                     f"model damping_ratio = {_ratio(self.link):.5f}")
        lines.append(f"time-series residual RMS {m.noise:.3g} (signal units); chi² of the "
                     f"frequency fit {p.chi2:.3g} on {len(p.modes) - len(p.names)} dof"
                     + ("" if p.identifiable else "; WARNING: parameters not separable"))
        return "\n".join(lines)

    def figure(self) -> Any:
        """A matplotlib Figure: measured signal against the fitted modes, and the residuals."""
        return _draw(new_figure(2, 1, (7.0, 6.0)), self)


def _ratio(link: FlexibleLink | Arm) -> float:
    first = link.flexible_links[0] if isinstance(link, Arm) else link
    return float(first.damping_ratio or 0.0)


def _damped(link: FlexibleLink | Arm, ratio: float) -> FlexibleLink | Arm:
    """``link`` (every flexible part of an arm) with the damping ratio ``ratio``."""
    if isinstance(link, Arm):
        return dataclasses.replace(link, parts=tuple(
            dataclasses.replace(p, damping_ratio=ratio, joint_damping=None)
            if isinstance(p, FlexibleLink) else p for p in link.parts))
    return dataclasses.replace(link, damping_ratio=ratio, joint_damping=None)


def new_figure(rows: int, cols: int, size: tuple[float, float]) -> Any:
    """A matplotlib Figure (no pyplot, no global state) with rows × cols axes."""
    try:
        from matplotlib.figure import Figure
    except ImportError as exc:  # pragma: no cover - optional dependency
        raise FlexchainError("plots need matplotlib: pip install 'flexchain[plot]'") from exc
    fig = Figure(figsize=size, layout="constrained")
    fig.subplots(rows, cols, squeeze=False)
    return fig


def _draw(fig: Any, ident: Identification) -> Any:
    ax1, ax2 = fig.axes
    m, p = ident.modal, ident.parameters
    ax1.plot(m.times, m.signal, ".", ms=2, color="0.6", label="measured")
    ax1.plot(m.times, m.fitted, "-", lw=0.8, color="C0", label="fitted modes")
    ax1.set_xlabel("time (s)")
    ax1.set_ylabel("signal")
    ax1.legend(loc="upper right")
    ax1.set_title("  ".join(f"mode {i}: {f:.4g} Hz (model {fm:.4g}), ζ {z:.3g}" for i, f, fm, z
                            in zip(p.modes, m.frequencies, p.fitted, m.damping_ratios,
                                   strict=True)), fontsize=8)
    ax2.plot(m.times, m.signal - m.fitted, ".", ms=2, color="0.4")
    ax2.axhline(Z95 * m.noise, color="C3", lw=0.8, label="±95 % of the noise")
    ax2.axhline(-Z95 * m.noise, color="C3", lw=0.8)
    ax2.set_xlabel("time (s)")
    ax2.set_ylabel("measured − fitted")
    ax2.legend(loc="upper right")
    return fig


def identify(link: FlexibleLink | Arm, times: Sequence[float] | np.ndarray,
             signal: Sequence[float] | np.ndarray, *, modes: int = 2,
             parameters: Sequence[str] = ("youngs_modulus", "tip_mass"),
             hub: bool = False,
             input: np.ndarray | Callable[[float], float] | None = None) -> Identification:
    """Identify ``parameters`` and damping of ``link`` from a free decay ``signal`` sampled at
    ``times`` (s, evenly spaced; any sensor that sees the bending modes linearly, in its unit).

    Parameters
    ----------
    link : FlexibleLink or Arm
        The nominal link (geometry and density are taken as known), or arm: its natural
        modes with the driven joints held, its ``payload_mass`` as ``tip_mass``, every
        flexible part given the measured first damping ratio (each part's ``damping_ratio``
        then names the arm's first mode dominated by that part).
    times, signal : array_like
        The free decay (start it after the excitation ends).
    modes : int
        How many of the lowest bending modes to fit.
    parameters : sequence of str
        From :data:`flexchain.identify.frequencies.PARAMETERS`.
    hub : bool
        The hub turned freely during the measurement (else it was held); False for an arm.
    input : array_like or callable, optional
        The known input that drove the response from rest (e.g. a tip force, N, or a hub
        torque, N·m): its samples at ``times`` or a function of time t (s). Then ``signal`` is
        that forced response, fitted by output error (see
        :func:`~flexchain.identify.timeseries.fit_modes`), not a free decay.
    """
    modal = fit_modes(np.asarray(times), np.asarray(signal), modes,
                      input=input if input is None or callable(input) else np.asarray(input))
    fit = fit_frequencies(link, modal.frequencies, modal.frequency_std, parameters=parameters,
                          hub=hub)
    coef, cov = rayleigh_fit(modal.frequencies, modal.damping_ratios, modal.damping_std)
    fitted = _damped(fit.link, float(modal.damping_ratios[0]))
    return Identification(link=fitted, modal=modal, parameters=fit, rayleigh=coef,
                          rayleigh_cov=cov)
