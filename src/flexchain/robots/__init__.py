"""Flexible links inside real robots' URDFs (``attach``, ``splice``) and example-robot-data
paths."""

from __future__ import annotations

import importlib
from typing import Any

#: Submodules, imported on first access (``flexchain.robots.data``, ...).
_SUBMODULES = ("data", "mount")


def __getattr__(name: str) -> Any:
    """Import a submodule on first access."""
    if name in _SUBMODULES:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
