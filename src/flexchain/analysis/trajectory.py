"""A simulated motion: sampled times, joint states and tip positions (SI units), saved as .npz."""

from __future__ import annotations

import dataclasses
import io
import os
import warnings
import zipfile
import zlib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flexchain.errors import FileFormatError
from flexchain.io.atomic import write_bytes_atomic
from flexchain.summary import summary_repr
from flexchain.validation import file_path

__all__ = ["Trajectory", "StepStatistics", "UNRECORDED"]

#: The warning of a trajectory read from a file of a version that did not record warnings.
UNRECORDED = ("saved by a flexchain that did not record a run's accuracy warnings: whether "
              "it can be trusted is not known")


@dataclass(frozen=True, repr=False, eq=False)
class StepStatistics(Mapping[str, float]):
    """What the integrator's steps cost and what its checks saw; None where the method does not
    record it (explicit: ``steps`` only; ``"radau"``/``"bdf"``: ``nfev``, ``njev``, ``nlu``).

    Attributes
    ----------
    steps : int or None
        Steps taken (accepted ones, with error control).
    rejected, jumps : int or None
        Error-controlled implicit steps: trial steps refused, and jumps of the inputs found
        inside a trial step and ended on.
    iterations, newton_iterations, fallbacks, cuts : int or None
        Implicit integrators: ABA calls of the fixed-point iteration, Newton iterations (full
        tangent), steps that fell back to Newton, step cuts.
    energy_cuts, energy_balance_cuts : int or None
        Converged steps the energy check refused, and how many of them the bound on the balance
        since the start refused.
    energy_gain_max, energy_balance_max : float or None
        Largest energy gain of an accepted step, and largest energy balance since the start,
        over the motion's energy (dimensionless; NaN with ``energy_tol=None``).
    energy_removed : float or None
        Energy the implicit steps of the run's second half removed beyond the dampers' (the
        model's and the actuators') and the inputs' work, over the motion's energy
        (dimensionless; NaN with ``energy_tol=None``): the scheme's steady numerical damping
        of the modes the run excites, once the unresolved vibration of the start and of the
        input jumps is gone. Above :data:`flexchain.analysis.methods.LOSS_WARNING` the run
        warns.
    rho_inf : float or None
        Spectral radius of the generalized-α step.
    rtol : float or None
        The relative tolerance the steps were error-controlled to (None: fixed steps):
        ``simulate``'s ``rtol``, or :data:`flexchain.analysis.methods.REDO_RTOL` when a run at
        the default fixed step removed more than
        :data:`~flexchain.analysis.methods.LOSS_WARNING` of the motion's energy and was
        redone with error control.
    iterations_per_step : float or None
        ``iterations`` / ``steps``.
    nfev, njev, nlu : int or None
        ``solve_ivp``'s right-hand side and Jacobian evaluations, LU decompositions.

    Reading it as a mapping (``traj.info["steps"]``, the keys being the recorded fields) is
    deprecated: use the attributes (``traj.info.steps``).
    """

    steps: int | None = None
    rejected: int | None = None
    jumps: int | None = None
    iterations: int | None = None
    newton_iterations: int | None = None
    fallbacks: int | None = None
    cuts: int | None = None
    energy_cuts: int | None = None
    energy_gain_max: float | None = None
    energy_balance_max: float | None = None
    energy_balance_cuts: int | None = None
    energy_removed: float | None = None
    rho_inf: float | None = None
    rtol: float | None = None
    iterations_per_step: float | None = None
    nfev: int | None = None
    njev: int | None = None
    nlu: int | None = None

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> StepStatistics:
        """From ``{name: value}`` (what earlier versions held in ``Trajectory.info``)."""
        if isinstance(values, StepStatistics):
            return values
        kinds = {f.name: str(f.type).split()[0] for f in dataclasses.fields(cls)}  # int, float
        unknown = sorted(set(values) - set(kinds))
        if unknown:
            raise TypeError(f"unknown step statistics {unknown}; known: {sorted(kinds)}")
        converted: dict[str, Any] = {
            k: None if v is None else int(v) if kinds[k] == "int" else float(v)
            for k, v in values.items()}
        return cls(**converted)

    def as_dict(self) -> dict[str, float]:
        """The recorded fields (not None), ``{name: value}``."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                if getattr(self, f.name) is not None}

    def __getitem__(self, key: str) -> float:
        warnings.warn("reading Trajectory.info as a mapping is deprecated; use its attributes "
                      f"(info.{key})", DeprecationWarning, stacklevel=2)
        value = self.as_dict().get(key) if isinstance(key, str) else None
        if value is None:
            raise KeyError(key)
        return value

    def __iter__(self) -> Iterator[str]:
        return iter(self.as_dict())

    def __len__(self) -> int:
        return len(self.as_dict())

    def __eq__(self, other: object) -> bool:
        if isinstance(other, StepStatistics):
            return self.as_dict() == other.as_dict()
        if isinstance(other, Mapping):
            return self.as_dict() == {k: other[k] for k in other}
        return NotImplemented

    def __repr__(self) -> str:
        fields = ", ".join(f"{k}={v!r}" for k, v in self.as_dict().items())
        return f"{type(self).__name__}({fields})"


@dataclass(frozen=True)
class Trajectory:
    """A sampled motion.

    Attributes
    ----------
    times : numpy.ndarray
        Sample times, s, shape (n,).
    q, v : numpy.ndarray
        Joint angles (rad) and velocities (rad/s), shape (n, nv).
    tip_positions : numpy.ndarray
        Tip position in the world frame, m, shape (n, 3).
    integrator : str
        Integrator that produced it.
    dt : float
        Integration step, s (for error-controlled runs and Radau/BDF: the output interval).
    info : StepStatistics
        What the steps cost (steps taken, rejected, iterations, function evaluations, ...); a
        ``dict`` given here is converted.
    warnings : tuple of str
        The messages of the :class:`~flexchain.errors.AccuracyWarning` the run gave (a step
        too long for a mode it excites, a rough start, numerical damping, an input that jumped
        inside a step), each saying what to change; empty for a run that met its step's or
        tolerance's promise (:attr:`trusted`).
    """

    __repr__ = summary_repr  # a one-line summary, not every array in full

    times: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tip_positions: np.ndarray
    integrator: str = ""
    dt: float = float("nan")
    info: StepStatistics = field(default_factory=StepStatistics)
    warnings: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "info", StepStatistics.from_mapping(self.info))
        object.__setattr__(self, "warnings", tuple(str(w) for w in self.warnings))

    @property
    def trusted(self) -> bool:
        """Whether the run gave no :class:`~flexchain.errors.AccuracyWarning`."""
        return not self.warnings

    def __len__(self) -> int:
        return int(self.times.size)

    @property
    def duration(self) -> float:
        """Time spanned, s."""
        return float(self.times[-1] - self.times[0]) if self.times.size else 0.0

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the trajectory to an ``.npz`` file, atomically; returns the path."""
        buf = io.BytesIO()
        np.savez_compressed(buf, times=self.times, q=self.q, v=self.v,
                            tip_positions=self.tip_positions,
                            integrator=np.array(self.integrator), dt=np.array(self.dt),
                            info_keys=np.array(list(self.info.as_dict()), dtype=str),
                            info_values=np.array([float(x) for x in
                                                  self.info.as_dict().values()]),
                            warnings=np.array(self.warnings, dtype=str))
        return write_bytes_atomic(path, buf.getvalue())

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Trajectory:
        """Read a trajectory written by :meth:`save`; one an earlier version saved, which did
        not record its warnings, carries :data:`UNRECORDED` (not trusted)."""
        path = file_path("path", path)
        try:
            with np.load(path, allow_pickle=False) as z:
                info = dict(zip(z["info_keys"].tolist(), z["info_values"].tolist(), strict=True))
                return cls(times=z["times"], q=z["q"], v=z["v"], tip_positions=z["tip_positions"],
                           integrator=str(z["integrator"]), dt=float(z["dt"]),
                           info=StepStatistics.from_mapping(info),
                           warnings=tuple(z["warnings"].tolist()) if "warnings" in z
                           else (UNRECORDED,))
        except (KeyError, ValueError, OSError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
            raise FileFormatError(f"{str(path)!r} is not a flexchain trajectory: {exc}") from None
