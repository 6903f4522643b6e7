"""Analyses of a loaded chain: statics, modes, linear models, simulation, trajectories,
load frames (SI units)."""

from __future__ import annotations

import importlib
from typing import Any

#: Submodules, imported on first access (``flexchain.analysis.energy_guard``, ...).
_SUBMODULES = ("energy_guard", "horizon", "integrators", "linearize", "load_frame", "modes",
               "simulate", "statics", "trajectory")


def __getattr__(name: str) -> Any:
    """Import a submodule on first access."""
    if name in _SUBMODULES:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
