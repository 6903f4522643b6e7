"""What the user specifies: sections, beams (uniform, stepped, tapered), links, hubs, arms
(SI units, validated)."""

from __future__ import annotations

import importlib
from typing import Any

#: Submodules, imported on first access (``flexchain.description.arm``, ...).
_SUBMODULES = ("arm", "beam", "link", "nonuniform", "section")


def __getattr__(name: str) -> Any:
    """Import a submodule on first access."""
    if name in _SUBMODULES:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
