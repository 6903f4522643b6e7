"""``ChainModel``: the Pinocchio model and data plus the springs K (N·m/rad), dampers
D (N·m·s/rad) and q_ref (rad); kinematics, dynamics, energy, mimic joints."""

from __future__ import annotations

import importlib
from typing import Any

#: Submodules, imported on first access (``flexchain.model.core``, ...).
_SUBMODULES = ("core", "deformation", "dynamics", "kinematics", "mimic")


def __getattr__(name: str) -> Any:
    """Import a submodule on first access."""
    if name in _SUBMODULES:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
