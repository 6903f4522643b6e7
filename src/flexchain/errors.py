"""The flexchain exception hierarchy.

Every error flexchain raises on purpose derives from :class:`FlexchainError`, and also from the
built-in class a caller would expect (``ValueError`` for bad input, ``RuntimeError`` for a
computation that failed), so ``except ValueError`` keeps working for code that does not know
flexchain. The warnings flexchain issues on purpose are here too (:class:`MimicJointWarning`).
"""

from __future__ import annotations

import reprlib
from typing import Any

import numpy as np

__all__ = [
    "FlexchainError",
    "SpecError",
    "URDFError",
    "NameClashError",
    "ModelTooLargeError",
    "InputShapeError",
    "SingularInertiaError",
    "StaticSolveError",
    "SimulationError",
    "FileFormatError",
    "OutputPathError",
    "OutputFolderNotFoundError",
    "ViewerConnectionError",
    "RobotDataNotFoundError",
    "UnstableConfigurationError",
    "ExportError",
    "MimicJointWarning",
    "MissingMeshWarning",
    "UnstableStepWarning",
    "AccuracyWarning",
    "UnresolvedModeWarning",
    "MissingDependencyError",
]


class FlexchainError(Exception):
    """Base class of every error raised by flexchain."""


class SpecError(FlexchainError, ValueError):
    """A beam, section, link or payload parameter is invalid.

    The message names the field, the value given and the valid range.
    """

    def __init__(self, field: str, value: Any, valid: str) -> None:
        self.field = field
        self.value = value
        self.valid = valid
        try:
            shown = repr(value)
        except RecursionError:        # a hostile nesting thousands of levels deep
            shown = reprlib.repr(value)
        super().__init__(f"{field} = {shown} is invalid: expected {valid}")


class URDFError(FlexchainError, ValueError):
    """A URDF could not be read as a flexchain model (malformed, hostile or without springs)."""


class NameClashError(URDFError):
    """A name flexchain would add to a robot's URDF is already used there."""


class MissingDependencyError(FlexchainError, ImportError):
    """An optional package a function needs is not installed; the message says how to install
    it."""


class RobotDataNotFoundError(FlexchainError, FileNotFoundError):
    """example-robot-data (PyPI) is not installed, or lacks the robot asked for."""


class ModelTooLargeError(FlexchainError, ValueError):
    """Building the Pinocchio model would need more memory than the machine has available."""

    def __init__(self, nv: int, required_bytes: int, available_bytes: int, max_nv: int,
                 limit: str = "available memory", at_least: bool = False,
                 hint: str | None = None) -> None:
        self.nv = nv
        self.max_nv = max_nv
        self.required_bytes = required_bytes
        self.available_bytes = available_bytes
        self.limit = limit
        self.at_least = at_least
        self.hint = hint
        more = "at least " if at_least else ""
        super().__init__(
            f"a model with nv {'>=' if at_least else '='} {nv} degrees of freedom needs "
            f"{more or 'about '}{required_bytes / 2**30:.2f} GiB for Pinocchio's Data (it grows "
            f"as nv^3, "
            f"upstream issue stack-of-tasks/pinocchio#2949), but only "
            f"{available_bytes / 2**30:.2f} GiB is available ({limit}): use fewer segments "
            f"(nv <= {max_nv}"
            + (f"; {hint}" if hint else "") + ") or pass max_memory= to override"
        )


class InputShapeError(FlexchainError, ValueError):
    """An array argument (q, v, a, tau, wrench) has the wrong shape or is not finite."""


class SingularInertiaError(FlexchainError, ValueError):
    """The joint-space inertia of a model is singular: some coordinate moves no mass.

    Forward dynamics, simulation, free modes and linear models need M (Gᵀ M_full G + armature
    with mimic joints) positive definite; kinematics and statics do not. The message names the
    coordinates with no inertia (a zero diagonal entry of M, kg·m² or kg).

    Attributes
    ----------
    coordinates : tuple of str
        The coordinates with no inertia (empty when M is singular with every diagonal entry
        positive: then the message names the coordinates of its null vector).
    """

    def __init__(self, message: str, coordinates: tuple[str, ...]) -> None:
        self.coordinates = coordinates
        super().__init__(message)


class StaticSolveError(FlexchainError, RuntimeError):
    """The static equilibrium solver did not converge.

    Attributes
    ----------
    q : numpy.ndarray
        The last iterate, rad.
    residual_norm : float
        Max-norm of the equilibrium residual at ``q``, N·m.
    iterations : int
        Newton iterations spent, load steps included.
    load_fraction : float
        Fraction of the requested load at which the last converged equilibrium was found.
    """

    def __init__(
        self,
        message: str,
        q: np.ndarray,
        residual_norm: float,
        iterations: int,
        load_fraction: float,
    ) -> None:
        self.q = np.array(q, dtype=float)
        self.residual_norm = float(residual_norm)
        self.iterations = int(iterations)
        self.load_fraction = float(load_fraction)
        super().__init__(
            f"{message} (after {iterations} Newton iterations, residual {residual_norm:.3e} N·m, "
            f"last converged load fraction {load_fraction:.4g}); the last iterate is in .q"
        )


class FileFormatError(FlexchainError, ValueError):
    """A file is not what flexchain expected (e.g. not a saved trajectory)."""


class OutputPathError(FlexchainError, OSError):
    """An output path cannot be written: empty, a directory, a missing or read-only folder."""


class OutputFolderNotFoundError(OutputPathError, FileNotFoundError):
    """The folder an output file should go to does not exist."""


class ViewerConnectionError(FlexchainError, ConnectionError):
    """No meshcat server answered at the given ``zmq_url``."""


class SimulationError(FlexchainError, RuntimeError):
    """A simulation blew up (non-finite state or a joint bent past its range).

    Attributes
    ----------
    time : float
        Simulated time at which the failure was detected, s.
    trajectory : Trajectory
        Everything computed up to the last good sample.
    """

    def __init__(self, message: str, time: float, trajectory: Any) -> None:
        self.time = float(time)
        self.trajectory = trajectory
        super().__init__(message)


class ExportError(FlexchainError, ValueError):
    """A model cannot be written in the requested format (the message says why and what to do)."""


class UnstableConfigurationError(FlexchainError, ValueError):
    """The tangent stiffness is not positive: the configuration is not a stable equilibrium."""


class MimicJointWarning(UserWarning):
    """A URDF's mimic joints are loaded as independent joints (``mimic="independent"``)."""


class MissingMeshWarning(UserWarning):
    """A URDF's mesh file is in none of the folders searched: the view leaves it out."""


class AccuracyWarning(UserWarning):
    """A simulated motion that may be off by more than its step or tolerance promises: the
    message says where and what to change, and the trajectory keeps it
    (:attr:`flexchain.Trajectory.warnings`). ``warnings.simplefilter("error",
    AccuracyWarning)`` makes every such run raise instead."""


class UnresolvedModeWarning(AccuracyWarning):
    """A time step too long for a mode the run excites: a user-chosen step for the first
    flexible mode, a rough start's energy in modes no step resolves, or steps that removed a
    share of the motion's energy no damper took. The implicit scheme damps those modes and
    shifts their phase, so their vibration is lost."""


class UnstableStepWarning(UserWarning):
    """An exported MuJoCo model whose time step its integrator cannot keep stable (joint springs
    integrated explicitly above the chain's limit 2/ω_max); the message gives the limit."""
