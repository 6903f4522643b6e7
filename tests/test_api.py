"""The public surface: a short top level, lazy imports, and one release of deprecated aliases."""

from __future__ import annotations

import inspect
import subprocess
import sys
import warnings
from collections.abc import Callable

import numpy as np
import pytest

import flexchain as fc
from flexchain.deprecation import positional_keywords


def test_top_level_is_short_and_every_name_resolves() -> None:
    assert len(fc.__all__) <= 42
    for name in fc.__all__:
        assert getattr(fc, name) is not None, name
    assert fc.errors.FlexchainError is fc.FlexchainError
    assert set(fc.__all__) <= set(dir(fc))
    assert set(fc.__all__) == {"__version__", *fc._NAMES, *fc._SUBPACKAGES}


def test_import_flexchain_loads_no_heavy_dependency() -> None:
    code = ("import sys, flexchain; "
            "print(sorted(m for m in ('scipy', 'pinocchio', 'jinja2', 'lxml', "
            "'flexchain.flexmodel') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_facade_does_not_load_scipy_integrate_or_optimize() -> None:
    code = ("import sys, flexchain; flexchain.FlexModel; flexchain.Viewer; "
            "print(sorted(m for m in ('scipy.integrate', 'scipy.optimize', 'matplotlib', 'meshcat')"
            " if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


@pytest.mark.parametrize("name", sorted(fc._MOVED))
def test_moved_name_warns_with_its_new_path_and_is_the_same_object(name: str) -> None:
    module, attr = fc._MOVED[name]
    new = module if attr is None else f"{module}.{attr}"
    with pytest.warns(DeprecationWarning, match=f"flexchain.{name} is deprecated.*use {new}$"):
        old = getattr(fc, name)
    target = sys.modules[module] if attr is None else getattr(sys.modules[module], attr)
    assert old is target
    assert name not in fc.__all__


def test_unknown_name_is_an_attribute_error() -> None:
    with pytest.raises(AttributeError, match="has no attribute 'nope'"):
        fc.nope  # noqa: B018
    with pytest.raises(AttributeError, match="has no attribute 'nope'"):
        fc.analysis.nope  # noqa: B018


def test_subpackages_import_their_modules_on_access() -> None:
    assert fc.analysis.statics.StaticResult is fc.StaticResult
    assert fc.chain.memory.data_bytes is sys.modules["flexchain.chain.memory"].data_bytes


def test_export_integrators_renamed() -> None:
    assert fc.export.MJCF_INTEGRATORS == ("Euler", "RK4", "implicit", "implicitfast", "discrete")
    with pytest.warns(DeprecationWarning, match="use flexchain.export.MJCF_INTEGRATORS"):
        assert fc.export.INTEGRATORS is fc.export.MJCF_INTEGRATORS
    assert "INTEGRATORS" not in fc.export.__all__


@pytest.mark.parametrize("method, flags", [
    ("static_equilibrium", ("gravity", "follower")), ("modes", ("gravity",)),
    ("natural_frequencies", ("gravity",)), ("critical_time_step", ("gravity",)),
    ("view", ("open",)), ("inverse_dynamics", ("gravity", "follower")),
    ("forward_dynamics", ("gravity", "follower")), ("equations_of_motion", ("gravity",)),
    ("energy", ("gravity",))])
def test_booleans_are_keyword_only(method: str, flags: tuple[str, ...]) -> None:
    params = inspect.signature(getattr(fc.FlexModel, method)).parameters
    for flag in flags:
        assert params[flag].kind is inspect.Parameter.KEYWORD_ONLY, (method, flag)


def test_positional_booleans_still_work_for_one_release(paper_beam: fc.Beam) -> None:
    model = fc.build(fc.FlexibleLink(paper_beam, segments=4))
    q, v, a = np.full(4, 0.1), np.full(4, 0.2), np.full(4, 0.3)
    w = (0.0, 0.0, -1.0, 0.0, 0.0, 0.0)
    with (pytest.warns(DeprecationWarning, match="tip_wrench is deprecated"),
          pytest.warns(DeprecationWarning, match="passing tip_wrench, gravity, follower "
                       "positionally")):
        old = model.inverse_dynamics(q, v, a, w, False, True)
    np.testing.assert_array_equal(old, model.inverse_dynamics(
        q, v, a, tip_force=w[:3], tip_moment=w[3:], gravity=False, follower=True))
    with pytest.warns(DeprecationWarning, match="pass gravity=...$"):
        old_e = model.energy(q, v, False)
    assert old_e == model.energy(q, v, gravity=False)
    with pytest.warns(DeprecationWarning):
        eq = model.static_equilibrium((0, 0, -0.1), (0, 0, 0), False)
    np.testing.assert_array_equal(eq.q, model.static_equilibrium((0, 0, -0.1), gravity=False).q)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        model.energy(q, v, gravity=False)


def test_positional_keywords_refuses_a_value_given_twice() -> None:
    @positional_keywords("flag")
    def f(x: int, *, flag: bool = False) -> tuple[int, bool]:
        return x, flag

    with pytest.raises(TypeError, match="multiple values for argument 'flag'"):
        f(1, True, flag=False)
    with pytest.raises(TypeError):
        f(1, True, False)
    assert f(2, flag=True) == (2, True)


def test_tip_wrench_still_works_for_one_release_and_warns(paper_beam: fc.Beam) -> None:
    model = fc.build(fc.FlexibleLink(paper_beam, segments=4))
    q, v, a = np.full(4, 0.1), np.full(4, 0.2), np.full(4, 0.3)
    w = np.array([0.3, -0.2, -1.0, 0.05, 0.02, -0.01])
    new = dict(tip_force=w[:3], tip_moment=w[3:])
    message = r"^tip_wrench is deprecated .*pass tip_force=.*tip_moment="
    with pytest.warns(DeprecationWarning, match=message) as record:
        fd = model.forward_dynamics(q, v, tip_wrench=w, follower=True)
    assert record[0].filename == __file__          # the caller's line, not flexchain's
    np.testing.assert_array_equal(fd, model.forward_dynamics(q, v, **new, follower=True))
    with pytest.warns(DeprecationWarning, match=message):
        tau = model.inverse_dynamics(q, v, a, tip_wrench=w)
    np.testing.assert_array_equal(tau, model.inverse_dynamics(q, v, a, **new))
    with (pytest.warns(DeprecationWarning, match=message),
          pytest.warns(DeprecationWarning, match="passing tip_wrench positionally")):
        old = model.forward_dynamics(q, v, None, w)
    np.testing.assert_array_equal(old, model.forward_dynamics(q, v, **new))
    # simulate: a constant and a function of (t, q, v), the method and the analysis function
    fn = lambda t, q, v: w * (t > 0.004)                                       # noqa: E731
    run = dict(dt=0.002, progress=False)
    with pytest.warns(DeprecationWarning, match=message) as record:
        old = model.simulate(0.01, tip_wrench=w, **run)
    assert record[0].filename == __file__
    np.testing.assert_array_equal(old.q, model.simulate(0.01, **new, **run).q)
    with pytest.warns(DeprecationWarning, match=message) as record:
        old = fc.analysis.simulate.simulate(model, 0.01, tip_wrench=fn, **run)
    assert record[0].filename == __file__
    np.testing.assert_array_equal(old.q, model.simulate(
        0.01, tip_force=lambda t, q, v: fn(t, q, v)[:3],
        tip_moment=lambda t, q, v: fn(t, q, v)[3:], **run).q)
    with (pytest.warns(DeprecationWarning, match=message),
          pytest.warns(DeprecationWarning, match="passing tip_wrench, integrator positionally")):
        old = model.simulate(0.01, 0.002, None, None, None, w, "explicit", progress=False)
    np.testing.assert_array_equal(old.q, model.simulate(0.01, dt=0.002, **new,
                                                        integrator="explicit", progress=False).q)
    # both spellings at once: refused, whichever part is given
    for part in ({"tip_force": w[:3]}, {"tip_moment": w[3:]}):
        with pytest.raises(fc.errors.SpecError, match="tip_wrench"):
            model.forward_dynamics(q, v, tip_wrench=w, **part)
        with pytest.raises(fc.errors.SpecError, match="tip_wrench"):
            model.simulate(0.01, tip_wrench=w, **part, **run)
    with pytest.warns(DeprecationWarning), pytest.raises(fc.errors.InputShapeError,
                                                         match="tip_wrench"):
        model.inverse_dynamics(q, v, a, tip_wrench=w[:3])


def test_tip_force_and_moment_are_the_wrench_stacked(paper_beam: fc.Beam) -> None:
    model = fc.build(fc.FlexibleLink(paper_beam, segments=4))
    q, v = np.full(4, 0.1), np.full(4, 0.2)
    force, moment = np.array([0.3, -0.2, -1.0]), np.array([0.05, 0.02, -0.01])
    both = model.forward_dynamics(q, v, tip_force=force, tip_moment=moment)
    np.testing.assert_array_equal(model.forward_dynamics(q, v, tip_force=force),
                                  model.forward_dynamics(q, v, tip_force=force,
                                                         tip_moment=(0, 0, 0)))
    assert not np.array_equal(both, model.forward_dynamics(q, v, tip_force=force))
    # simulate: a function for one part, a constant for the other; two functions are called
    # once each per sample
    calls: dict[str, list[float]] = {"force": [], "moment": []}

    def part(name: str, value: np.ndarray) -> Callable[..., np.ndarray]:
        def f(t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
            calls[name].append(t)
            return value * (t > 0.004) if name == "force" else value
        return f

    run = dict(dt=0.002, progress=False)
    traj = model.simulate(0.01, tip_force=part("force", force), tip_moment=moment, **run)
    np.testing.assert_array_equal(traj.q, model.simulate(
        0.01, tip_force=part("force", force), tip_moment=part("moment", moment), **run).q)
    assert len(calls["force"]) == 2 * len(calls["moment"]) > 0
    with pytest.raises(fc.errors.InputShapeError, match="tip_force has shape"):
        model.simulate(0.01, tip_force=lambda t, q, v: np.r_[force, moment], **run)
    with pytest.raises(fc.errors.InputShapeError, match="tip_moment"):
        model.forward_dynamics(q, v, tip_moment=(0.0, np.nan, 0.0))


def test_every_exception_and_warning_is_in_flexchain_errors() -> None:
    assert fc.analysis.modes.UnstableConfigurationError is fc.errors.UnstableConfigurationError
    assert fc.model.mimic.MimicJointWarning is fc.errors.MimicJointWarning
    for name in fc.errors.__all__:
        assert getattr(fc.errors, name).__module__ == "flexchain.errors"
    for name in ("UnstableConfigurationError", "MimicJointWarning"):
        with pytest.warns(DeprecationWarning, match=f"use flexchain.errors.{name}"):
            assert getattr(fc, name) is getattr(fc.errors, name)


def test_a_missing_optional_package_is_named_with_how_to_install_it() -> None:
    from flexchain.optional import require

    with pytest.raises(fc.errors.MissingDependencyError) as info:
        require("flexchain_no_such_package.sub", "the thing asked for", "'flexchain[extra]'")
    text = str(info.value)
    assert "the thing asked for needs flexchain_no_such_package" in text
    assert "pip install 'flexchain[extra]'" in text
    assert isinstance(info.value, ImportError)           # an ImportError handler still sees it
