"""A simulated motion: sampled times, joint states and tip positions (SI units), saved as .npz."""

from __future__ import annotations

import io
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flexchain.io.atomic import write_bytes_atomic
from flexchain.summary import summary_repr
from flexchain.errors import FileFormatError

__all__ = ["Trajectory"]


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
    info : dict
        Further facts (steps taken, function evaluations, ...).
    """

    __repr__ = summary_repr  # a one-line summary, not every array in full

    times: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tip_positions: np.ndarray
    integrator: str = ""
    dt: float = float("nan")
    info: dict[str, Any] = field(default_factory=dict)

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
                            info_keys=np.array(list(self.info), dtype=str),
                            info_values=np.array([float(x) for x in self.info.values()]))
        return write_bytes_atomic(path, buf.getvalue())

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> "Trajectory":
        """Read a trajectory written by :meth:`save`."""
        try:
            with np.load(path, allow_pickle=False) as z:
                info = dict(zip(z["info_keys"].tolist(), z["info_values"].tolist()))
                return cls(times=z["times"], q=z["q"], v=z["v"], tip_positions=z["tip_positions"],
                           integrator=str(z["integrator"]), dt=float(z["dt"]), info=info)
        except (KeyError, ValueError, OSError) as exc:
            raise FileFormatError(f"{str(path)!r} is not a flexchain trajectory: {exc}") from None
