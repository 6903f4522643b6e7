"""Shared fixtures: the seed paper's steel strip, guards for external tools and test extras,
and the hypothesis profiles (``ci``: more examples, derandomized; ``dev``: the default)."""

from __future__ import annotations

import importlib
import os
import shutil
from types import ModuleType

import pytest
from hypothesis import HealthCheck, settings

import flexchain as fc

#: Under CI=true a missing external tool fails the run instead of skipping.
IN_CI = os.environ.get("CI", "").lower() in {"1", "true", "yes"}


@pytest.hookimpl(tryfirst=True)
def pytest_cmdline_main(config: pytest.Config) -> None:
    """A whole-suite run (no paths given) uses pytest-xdist's ``-n auto`` when it is installed.

    Runs of chosen files or tests stay in one process (start-up of the workers would dominate);
    ``-n 0`` forces a serial whole-suite run, ``-n N`` any other count. Every test is parallel
    safe: files go to ``tmp_path``, meshcat servers bind the first free port themselves, and
    hypothesis's example database is a directory of files.
    """
    if (not config.pluginmanager.hasplugin("xdist") or os.environ.get("PYTEST_XDIST_WORKER")
            or config.getoption("numprocesses", None) is not None):
        return
    if config.args_source is pytest.Config.ArgsSource.TESTPATHS:
        # what xdist's own pytest_cmdline_main makes of "-n auto" (it may have run already)
        workers = int(config.hook.pytest_xdist_auto_num_workers(config=config))
        if workers > 1 and not config.getoption("usepdb", False):
            config.option.numprocesses = workers
            config.option.dist = "load" if config.option.dist == "no" else config.option.dist
            config.option.tx = ["popen"] * workers


def require_tool(name: str, install_hint: str) -> str:
    """Path of an external program, or skip (fail under CI) with the reason."""
    path = shutil.which(name)
    if path is None:
        message = f"{name} not found ({install_hint})"
        if IN_CI:
            pytest.fail(message + "; CI must install it")
        pytest.skip(message)
    return path


def require_module(name: str, extra: str) -> ModuleType:
    """Import an optional test dependency, or skip (fail under CI) naming the extra to install."""
    try:
        return importlib.import_module(name)
    except ImportError as exc:
        message = f"the optional module {name!r} is missing ({exc}); pip install \"flexchain[{extra}]\""
        if IN_CI:
            pytest.fail(message + "; CI installs the test extra, so this is an error")
        pytest.skip(message, allow_module_level=True)


#: CI: derandomized (the same examples on every run, so a failure reproduces). Local runs keep
#: hypothesis's random search and its example database. Select with HYPOTHESIS_PROFILE.
settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("dev", deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci" if IN_CI else "dev"))


@pytest.fixture
def paper_beam() -> fc.Beam:
    """The seed paper's strip: 500 × 80 × 1 mm steel, E = 200 GPa, ρ = 7850 kg/m³."""
    return fc.Beam.rectangular(length=0.5, width=0.08, thickness=0.001,
                               youngs_modulus=200e9, density=7850.0)
