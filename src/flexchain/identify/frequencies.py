"""Fit a link's Young's modulus, payload and hub inertia to measured natural frequencies (SI).

The model's bending frequencies come from the chain's planar mass and stiffness matrices about
the straight shape (:func:`flexchain.chain.chain.planar_matrices`, no Pinocchio), so a fit costs
a few small eigenproblems per iteration. The fit is weighted least squares on the logarithms of
the parameters (they stay positive), residuals (f_model − f_measured)/σ; the covariance of the
parameters is (JᵀJ)⁻¹ from the Jacobian J of the weighted residuals at the solution (linearized,
with the measured σ taken as they are), and a 95 % interval is ±1.96 standard deviations. When
there are fewer frequencies than parameters, J's condition number exceeds ``CONDITION_WARN`` or
a parameter's relative standard deviation reaches 1, the data cannot separate the parameters
and :class:`IdentifiabilityWarning` says so.

An :class:`~flexchain.Arm` is fitted the same way: ``youngs_modulus`` scales the Young's (and
shear) modulus of every flexible part's uniform Beam by one factor (its value is the first
flexible part's modulus), ``tip_mass`` is the arm's ``payload_mass``; the model frequencies are
those of the loaded Pinocchio model (:func:`flexchain.build`, driven joints locked, about the
straight shape, no gravity), a model built per evaluation.
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.optimize

from flexchain.chain.chain import planar_matrices
from flexchain.description.arm import Arm
from flexchain.description.beam import Beam
from flexchain.description.link import FlexibleLink
from flexchain.errors import FlexchainError, SpecError

__all__ = ["FrequencyFit", "fit_frequencies", "model_frequencies", "IdentifiabilityWarning",
           "PARAMETERS", "CONDITION_WARN", "Z95"]

#: Parameters that can be fitted: Young's modulus (Pa), payload (kg), hub inertia (kg·m²).
PARAMETERS = ("youngs_modulus", "tip_mass", "hub_inertia")
#: Condition number of the weighted Jacobian (log parameters) above which the data cannot
#: separate the parameters.
CONDITION_WARN = 1e6
#: Two-sided 95 % quantile of the normal distribution.
Z95 = 1.959963984540054


class IdentifiabilityWarning(UserWarning):
    """The measurements cannot separate the fitted parameters (too few frequencies, or two
    parameters that move the frequencies alike, so that a parameter's standard deviation
    reaches its value)."""


def _with(link: FlexibleLink, names: Sequence[str], values: np.ndarray) -> FlexibleLink:
    """``link`` with the named parameters replaced."""
    out = link
    for name, value in zip(names, values, strict=True):
        if name == "youngs_modulus":
            beam = out.beam
            assert isinstance(beam, Beam)
            out = dataclasses.replace(out, beam=_scaled(beam, float(value) / beam.youngs_modulus))
        elif name == "tip_mass":
            out = dataclasses.replace(out, tip_mass=float(value))
        else:
            assert out.hub is not None
            out = dataclasses.replace(out, hub=dataclasses.replace(out.hub, inertia=float(value)))
    return out


def _scaled(beam: Beam, scale: float) -> Beam:
    """``beam`` with its Young's and shear moduli times ``scale``."""
    return dataclasses.replace(beam, youngs_modulus=float(beam.youngs_modulus) * scale,
                               shear_modulus=float(beam.shear_modulus) * scale)


def _arm_with(arm: Arm, names: Sequence[str], values: np.ndarray) -> Arm:
    """``arm`` with the named parameters replaced (E: every flexible part's, by one factor)."""
    out = arm
    for name, value in zip(names, values, strict=True):
        if name == "youngs_modulus":
            scale = float(value) / _value(out, name)
            out = dataclasses.replace(out, parts=tuple(
                dataclasses.replace(p, beam=_scaled(p.beam, scale))
                if isinstance(p, FlexibleLink) and isinstance(p.beam, Beam) else p
                for p in out.parts))
        else:
            out = dataclasses.replace(out, payload_mass=float(value))
    return out


def _replaced(link: FlexibleLink | Arm, names: Sequence[str],
              values: np.ndarray) -> FlexibleLink | Arm:
    return _arm_with(link, names, values) if isinstance(link, Arm) else _with(link, names, values)


def _value(link: FlexibleLink | Arm, name: str) -> float:
    if isinstance(link, Arm):
        if name == "youngs_modulus":
            beam = link.flexible_links[0].beam
            assert isinstance(beam, Beam)
            return float(beam.youngs_modulus)
        return float(link.payload_mass)
    if name == "youngs_modulus":
        assert isinstance(link.beam, Beam)
        return float(link.beam.youngs_modulus)
    if name == "tip_mass":
        return float(link.tip_mass)
    assert link.hub is not None
    return float(link.hub.inertia)


def model_frequencies(link: FlexibleLink | Arm, count: int, hub: bool = False) -> np.ndarray:
    """The first ``count`` bending frequencies (Hz) of ``link`` in its plane, about the straight
    shape without gravity: hub held (``hub=False``) or free (rigid-body mode left out). Of an
    :class:`~flexchain.Arm`: its first ``count`` natural frequencies (Hz) with the driven
    joints locked (``hub`` must be False), from the Pinocchio model."""
    if isinstance(link, Arm):
        return _arm_frequencies(link, count, hub)
    m, k = planar_matrices(link, hub=hub)
    w2 = scipy.linalg.eigh(k, m, eigvals_only=True)
    w2 = w2[w2 > 1e-9 * max(1.0, float(np.max(np.abs(w2))))]
    if w2.size < count:
        raise SpecError("count", count, f"at most {w2.size} bending modes")
    return np.sqrt(w2[:count]) / (2.0 * np.pi)


def _arm_frequencies(arm: Arm, count: int, hub: bool) -> np.ndarray:
    from flexchain.flexmodel import build

    if hub:
        raise SpecError("hub", hub, "False for an Arm (its driven joints are held)")
    # the dampings do not move the undamped frequencies: leave them out (no modal solve)
    bare = dataclasses.replace(arm, parts=tuple(
        dataclasses.replace(p, damping_ratio=None, joint_damping=None)
        if isinstance(p, FlexibleLink) else p for p in arm.parts))
    model = build(bare)
    dofs = int(np.count_nonzero(model.elastic))
    if count > dofs:
        raise SpecError("count", count, f"at most {dofs} modes of the arm")
    return np.asarray(model.natural_frequencies(count, actuated="locked", gravity=False))


def _check_arm(arm: Arm, names: tuple[str, ...], hub: bool) -> None:
    """The parameters an Arm can be fitted for."""
    if "hub_inertia" in names:
        raise SpecError("parameters", "hub_inertia", "youngs_modulus or tip_mass for an Arm "
                        "(its payload_mass; a driven joint's inertia is its rotor_inertia)")
    if hub:
        raise SpecError("hub", hub, "False for an Arm (its driven joints are held)")
    if "youngs_modulus" in names:
        if not arm.flexible_links:
            raise SpecError("parameters", "youngs_modulus", "an Arm with a flexible part")
        for k, part in enumerate(arm.parts):
            if isinstance(part, FlexibleLink) and not isinstance(part.beam, Beam):
                raise SpecError(f"parts[{k}].beam", type(part.beam).__name__,
                                "a uniform Beam on every flexible part to fit youngs_modulus")


@dataclass(frozen=True)
class FrequencyFit:
    """A fit of link parameters to measured frequencies (SI units).

    Attributes
    ----------
    link : FlexibleLink or Arm
        The link (or arm) with the fitted parameters.
    names : tuple of str
        The fitted parameters (from :data:`PARAMETERS`).
    values, std : numpy.ndarray
        Their values and standard deviations (Pa, kg, kg·m²).
    covariance : numpy.ndarray
        Their covariance.
    modes : tuple of int
        The measured modes (1 = first bending mode).
    measured, sigma, fitted : numpy.ndarray
        Measured frequencies, their standard deviations and the fitted model's, Hz.
    chi2 : float
        Σ((fitted − measured)/σ)², to compare with its degrees of freedom len(modes) − len(names).
    identifiable : bool
        False when the data cannot separate the parameters (an IdentifiabilityWarning was given).
    """

    link: FlexibleLink | Arm
    names: tuple[str, ...]
    values: np.ndarray
    std: np.ndarray
    covariance: np.ndarray
    modes: tuple[int, ...]
    measured: np.ndarray
    sigma: np.ndarray
    fitted: np.ndarray
    chi2: float
    identifiable: bool

    def interval(self, name: str, level: float = 0.95) -> tuple[float, float]:
        """The ``level`` confidence interval of parameter ``name`` (its unit)."""
        if name not in self.names:
            raise SpecError("name", name, "one of " + ", ".join(self.names))
        z = Z95 if level == 0.95 else _quantile(level)
        i = self.names.index(name)
        return (float(self.values[i] - z * self.std[i]), float(self.values[i] + z * self.std[i]))

    def correlation(self) -> np.ndarray:
        """The parameters' correlation matrix."""
        s = np.sqrt(np.diag(self.covariance))
        return self.covariance / np.outer(s, s)


def _quantile(level: float) -> float:
    """Two-sided normal quantile of ``level`` (0 < level < 1)."""
    import scipy.stats

    if not 0.0 < level < 1.0:
        raise SpecError("level", level, "a probability in (0, 1)")
    return float(scipy.stats.norm.ppf(0.5 + 0.5 * level))


def fit_frequencies(link: FlexibleLink | Arm, frequencies: Sequence[float] | np.ndarray,
                    sigma: Sequence[float] | np.ndarray | float, *,
                    modes: Sequence[int] | None = None,
                    parameters: Sequence[str] = ("youngs_modulus", "tip_mass"),
                    hub: bool = False) -> FrequencyFit:
    """Fit ``parameters`` of ``link`` to measured bending ``frequencies`` (Hz) with standard
    deviations ``sigma`` (Hz).

    Parameters
    ----------
    link : FlexibleLink or Arm
        The nominal link (its values start the fit); a uniform :class:`~flexchain.Beam` to fit
        ``youngs_modulus``, a hub to fit ``hub_inertia``. Or an arm: its natural frequencies
        with the driven joints locked; ``youngs_modulus`` (a uniform Beam on every flexible
        part, all scaled by one factor) and ``tip_mass`` (its ``payload_mass``, kg).
    frequencies, sigma : sequence of float
        Measured frequencies and their standard deviations, Hz (any subset of the modes).
    modes : sequence of int, optional
        Which bending mode each frequency is (1 = first); default 1, 2, ...
    parameters : sequence of str
        From :data:`PARAMETERS`.
    hub : bool
        The hub turns freely during the measurement (else it is held); False for an arm.

    Raises
    ------
    SpecError
        Bad input. FlexchainError: the fit did not converge.
    """
    f = np.atleast_1d(np.asarray(frequencies, dtype=float))
    if f.ndim != 1 or f.size == 0 or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise SpecError("frequencies", frequencies, "positive frequencies, Hz")
    s_in = np.asarray(sigma, dtype=float)
    if s_in.ndim > 1 or (s_in.ndim == 1 and s_in.size != f.size):
        raise SpecError("sigma", sigma, f"one standard deviation, Hz, or {f.size} (one per "
                        "frequency)")
    s = np.broadcast_to(s_in, f.shape).copy()
    if not np.all(np.isfinite(s)) or np.any(s <= 0):
        raise SpecError("sigma", sigma, "positive standard deviations, Hz")
    if modes is None:
        idx = tuple(range(1, f.size + 1))
    else:
        given = list(modes)
        if not all(isinstance(i, (int, np.integer)) and not isinstance(i, bool) for i in given):
            raise SpecError("modes", modes, "integer mode numbers >= 1")
        idx = tuple(int(i) for i in given)
    if len(idx) != f.size or min(idx) < 1 or len(set(idx)) != len(idx):
        raise SpecError("modes", modes, f"{f.size} distinct mode numbers >= 1")
    if modes is None and np.any(np.diff(f) <= 0):
        raise SpecError("frequencies", frequencies, "increasing frequencies (modes 1, 2, ... "
                        "in order), or give their mode numbers with modes=")
    names = tuple(parameters)
    if not names or len(set(names)) != len(names):
        raise SpecError("parameters", parameters, "one or more distinct names of "
                        + ", ".join(PARAMETERS))
    for name in names:
        if name not in PARAMETERS:
            raise SpecError("parameters", name, "one of " + ", ".join(PARAMETERS))
    if isinstance(link, Arm):
        _check_arm(link, names, hub)
        small = 1e-3 * link.total_mass
    else:
        if "youngs_modulus" in names and not isinstance(link.beam, Beam):
            raise SpecError("parameters", "youngs_modulus", "a link on a uniform Beam")
        if "hub_inertia" in names and link.hub is None:
            raise SpecError("parameters", "hub_inertia", "a link with a hub")
        small = 1e-3 * link.beam.mass if hasattr(link.beam, "mass") else 1e-3
    p0 = np.array([_value(link, n) for n in names])
    if "tip_mass" in names and p0[names.index("tip_mass")] <= 0.0:
        p0[names.index("tip_mass")] = small
    count = max(idx)
    sel = np.array(idx) - 1

    def residuals(logp: np.ndarray) -> np.ndarray:
        model = model_frequencies(_replaced(link, names, np.exp(logp)), count, hub)
        return (model[sel] - f) / s

    method = "lm" if f.size >= len(names) else "trf"    # LM needs as many data as unknowns
    sol = scipy.optimize.least_squares(residuals, np.log(p0), method=method, xtol=1e-12,
                                       ftol=1e-12)
    if not sol.success:
        raise FlexchainError(f"the frequency fit did not converge: {sol.message}")
    jac = sol.jac
    values = np.exp(sol.x)
    sv = scipy.linalg.svdvals(jac)
    cov_log = scipy.linalg.pinv(jac.T @ jac)
    cov = cov_log * np.outer(values, values)
    std = np.sqrt(np.diag(cov))
    identifiable = bool(f.size >= len(names) and sv[-1] > sv[0] / CONDITION_WARN
                        and np.all(np.sqrt(np.diag(cov_log)) < 1.0))
    if not identifiable:
        warnings.warn(f"the {f.size} measured frequencies cannot separate the parameters "
                      f"{', '.join(names)} (Jacobian singular values {np.round(sv, 6).tolist()}); "
                      "measure more modes or fit fewer parameters", IdentifiabilityWarning,
                      stacklevel=2)
    best = _replaced(link, names, values)
    fitted = model_frequencies(best, count, hub)[sel]
    return FrequencyFit(link=best, names=names, values=values, std=std,
                        covariance=cov, modes=idx, measured=f, sigma=s, fitted=fitted,
                        chi2=float(np.sum(((fitted - f) / s) ** 2)), identifiable=identifiable)

