"""Optional dependencies, imported when a function that needs one is called."""

from __future__ import annotations

import importlib
from types import ModuleType

from flexchain.errors import MissingDependencyError

__all__ = ["require"]


def require(module: str, needed_by: str, install: str) -> ModuleType:
    """The module ``module``, or :class:`~flexchain.errors.MissingDependencyError` naming what
    needs it (``needed_by``) and the ``pip install`` argument that provides it."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise MissingDependencyError(
            f"{needed_by} needs {module.split('.')[0]}, which is not installed ({exc}): "
            f"pip install {install}") from None
