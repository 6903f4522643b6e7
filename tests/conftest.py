"""Shared fixtures: the seed paper's steel strip, and a guard for external tools."""

from __future__ import annotations

import os
import shutil

import pytest

import flexchain as fc

#: Under CI=true a missing external tool fails the run instead of skipping.
IN_CI = os.environ.get("CI", "").lower() in {"1", "true", "yes"}


def require_tool(name: str, install_hint: str) -> str:
    """Path of an external program, or skip (fail under CI) with the reason."""
    path = shutil.which(name)
    if path is None:
        message = f"{name} not found ({install_hint})"
        if IN_CI:
            pytest.fail(message + "; CI must install it")
        pytest.skip(message)
    return path


@pytest.fixture
def paper_beam() -> fc.Beam:
    """The seed paper's strip: 500 × 80 × 1 mm steel, E = 200 GPa, ρ = 7850 kg/m³."""
    return fc.Beam.rectangular(length=0.5, width=0.08, thickness=0.001,
                               youngs_modulus=200e9, density=7850.0)


def require_module(name: str, install_hint: str):  # -> module
    """Import an optional Python package, or skip (fail under CI) with the reason."""
    import importlib

    try:
        return importlib.import_module(name)
    except ImportError as exc:
        message = f"Python package {name} not importable ({exc}; {install_hint})"
        if IN_CI:
            pytest.fail(message + "; CI must install it")
        pytest.skip(message)
