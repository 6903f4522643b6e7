"""Showing results: the meshcat browser view (:mod:`~flexchain.view.viewer`) and matplotlib
figures (:mod:`~flexchain.view.plots`)."""

from __future__ import annotations

import importlib
from typing import Any

from flexchain.view.viewer import Viewer

__all__ = ["Viewer"]


#: Submodules, imported on first access (``flexchain.view.plots``, ...).
_SUBMODULES = ("plots", "viewer", "meshes", "shared_html")


def __getattr__(name: str) -> Any:
    """Import a submodule on first access."""
    if name in _SUBMODULES:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
