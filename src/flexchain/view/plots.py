"""Matplotlib figures (Agg backend): deflection against theory, convergence, mode shapes, and
tip motion. Each function returns the Figure; :func:`save_figure` writes PNG/SVG atomically.

Needs matplotlib (``pip install "flexchain[plot]"``). Lengths are plotted in mm, time in s,
frequencies in Hz; the functions take SI units.
"""

from __future__ import annotations

import io
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from flexchain import analytic
from flexchain.analysis import modes as modes_mod
from flexchain.analysis import statics
from flexchain.description.beam import Beam
from flexchain.io.atomic import write_bytes_atomic
from flexchain.io.urdf_read import read_urdf
from flexchain.io.urdf_write import urdf_string
from flexchain.model.core import ChainModel
from flexchain.validation import positive_int

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

    from flexchain.analysis.modes import Modes
    from flexchain.analysis.statics import StaticResult
    from flexchain.analysis.trajectory import Trajectory

__all__ = ["deflection_figure", "convergence_figure", "modes_figure", "tip_figure",
           "save_figure", "convergence_order"]


def _figure(rows: int = 1, cols: int = 1,
            size: tuple[float, float] = (7.0, 4.2)) -> tuple[Any, Any]:
    try:
        from matplotlib.figure import Figure
    except ImportError as exc:  # pragma: no cover - optional dependency
        raise ImportError("flexchain.view.plots needs matplotlib: "
                          "pip install 'flexchain[plot]'") from exc
    fig = Figure(figsize=size, layout="constrained")   # no pyplot: no global state, Agg canvas
    axes = fig.subplots(rows, cols, squeeze=False)
    return fig, axes


def save_figure(fig: Figure, path: str | os.PathLike[str], dpi: int = 120) -> Path:
    """Save ``fig`` as PNG or SVG (by the suffix of ``path``), atomically."""
    p = Path(path)
    fmt = p.suffix.lstrip(".").lower() or "png"
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=dpi)
    return write_bytes_atomic(p, buf.getvalue())


def deflection_figure(model: ChainModel, result: StaticResult) -> Figure:
    """The chain's deflected centreline against Euler-Bernoulli and the elastica.

    The references are those of a single clamped link bending vertically, for the result's load
    (a vertical tip force, plus self-weight and payload weight when gravity was on; the elastica
    only without self-weight). Deflection is plotted downwards, in mm.
    """
    fig, ax = _figure()
    ax = ax[0, 0]
    line = model.centerline(result.q)
    ax.plot(line[:, 0] * 1e3, -line[:, 2] * 1e3, "o-", ms=3, lw=1.2, label="chain (joints and tip)")
    link = model.link
    length, ei = link.beam.length, link.flexural_rigidity
    assert isinstance(link.beam, Beam)       # flexural_rigidity refuses the other kinds
    g = -float(model.gravity[2]) if result.gravity else 0.0   # the model's, down z (m/s²)
    p = -float(result.tip_force[2]) + link.tip_mass * g
    w = link.beam.mass_per_length * g
    x = np.linspace(0.0, length, 201)
    eb = analytic.tip_load_curve(x, p, length, ei) + analytic.uniform_load_curve(x, w, length, ei)
    ax.plot(x * 1e3, eb * 1e3, "--", lw=1.5, label="Euler-Bernoulli (linear)")
    if w == 0.0 and p != 0.0:
        sol = analytic.elastica(length, ei, tip_force=(0.0, -p))
        ax.plot(sol.x * 1e3, -sol.z * 1e3, "-", lw=1.0, label="elastica (exact)")
    ax.invert_yaxis()
    ax.set_xlabel("x along the undeformed beam (mm)")
    ax.set_ylabel("deflection, down (mm)")
    ax.set_title(f"{link.segments} segments, {link.layout} layout: tip "
                 f"{-result.tip_displacement[2] * 1e3:.3f} mm, linear theory "
                 f"{eb[-1] * 1e3:.3f} mm")
    ax.grid(True, alpha=0.3)
    ax.legend()
    return fig


def convergence_order(n: Sequence[int], errors: Sequence[float] | np.ndarray) -> float:
    """Least-squares slope of log|error| against log N (the convergence order is −slope)."""
    slope = np.polyfit(np.log(np.asarray(n, dtype=float)), np.log(np.abs(errors)), 1)[0]
    return float(-slope)


def convergence_figure(beam: Beam, segments: Sequence[int] = (5, 10, 20, 40, 80),
                       modes: int = 3) -> tuple[Figure, dict[str, Any]]:
    """Tip-deflection and frequency errors of the Hencky chain against N, log-log.

    Tip deflection under a small tip load (α = PL²/EI = 1e-3) against PL³/3EI; the first
    ``modes`` frequencies against Euler-Bernoulli. The fitted slopes are annotated.

    Returns
    -------
    (Figure, dict)
        The figure and the plotted data: ``segments``, ``tip_error``, ``frequency_error``
        (len(segments) × modes) and the fitted ``orders``.
    """
    from flexchain.description.link import FlexibleLink

    length, ei = beam.length, beam.EI
    force = 1e-3 * ei / length**2
    linear = analytic.tip_load_deflection(force, length, ei)
    ref = analytic.beam_frequencies(length, ei, beam.mass_per_length, modes) / (2 * math.pi)
    tip_err, freq_err = [], []
    for n in segments:
        model = ChainModel(read_urdf(urdf_string(FlexibleLink(beam, segments=n), gazebo=False)))
        eq = statics.solve(model, tip_force=(0.0, 0.0, -force), gravity=False)
        tip_err.append(-eq.tip_displacement[2] / linear - 1.0)
        count = positive_int("count", modes, model.nv)        # as FlexModel checks it
        freq_err.append(modes_mod.natural_frequencies(model, count) / ref - 1.0)
    tip_err_a, freq_err_a = np.array(tip_err), np.array(freq_err)
    orders = {"tip": convergence_order(segments, tip_err_a)}
    fig, axes = _figure(1, 2, (10.0, 4.2))
    ax = axes[0, 0]
    ax.loglog(segments, np.abs(tip_err_a), "o-", label="|δ_chain/δ_EB − 1|")
    ax.set_title(f"tip deflection (α = 1e-3): order {orders['tip']:.2f}")
    ax = axes[0, 1]
    for k in range(modes):
        orders[f"mode{k + 1}"] = convergence_order(segments, freq_err_a[:, k])
        ax.loglog(segments, np.abs(freq_err_a[:, k]), "o-",
                  label=f"mode {k + 1}: order {orders[f'mode{k + 1}']:.2f}")
    ax.set_title("natural frequencies vs Euler-Bernoulli")
    for ax in axes[0]:
        ax.set_xticks(list(segments), [str(n) for n in segments])
        ax.xaxis.set_minor_locator(_null_locator())
        ax.set_xlabel("segments N")
        ax.set_ylabel("relative error")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    return fig, {"segments": np.array(segments), "tip_error": tip_err_a,
                 "frequency_error": freq_err_a, "orders": orders}


def _null_locator() -> Any:
    from matplotlib.ticker import NullLocator

    return NullLocator()


def modes_figure(model: ChainModel, modes: Modes) -> Figure:
    """Mode shapes: the centreline displacement of each mode across the beam (largest 1)."""
    fig, ax = _figure()
    ax = ax[0, 0]
    x = model.centerline(modes.q)[:, 0]
    across = 2 if not model.links or model.links[0].plane == "vertical" else 1
    for k, f in enumerate(modes.frequencies):
        ax.plot(x * 1e3, modes.displacements[k][:, across], "o-", ms=2.5,
                label=f"mode {k + 1}: {f:.4g} Hz")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlabel("x along the beam (mm)")
    ax.set_ylabel("displacement (normalized)")
    ax.set_title("mode shapes")
    ax.grid(True, alpha=0.3)
    ax.legend()
    return fig


def tip_figure(trajectory: Trajectory, axis: str = "z", reference: float | None = None) -> Figure:
    """Tip displacement along world ``axis`` over time (mm), relative to ``reference`` (m,
    default the first sample)."""
    fig, ax = _figure()
    ax = ax[0, 0]
    k = "xyz".index(axis)
    base = trajectory.tip_positions[0, k] if reference is None else reference
    ax.plot(trajectory.times, (trajectory.tip_positions[:, k] - base) * 1e3, lw=1.2)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"tip {axis} displacement (mm)")
    ax.set_title(f"tip motion ({trajectory.integrator}, dt = {trajectory.dt:.3g} s)")
    ax.grid(True, alpha=0.3)
    return fig
