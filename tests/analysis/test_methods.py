"""The integrators as a registry of methods (flexchain.analysis.methods): one list of names,
each method's options refused by the others naming who takes them, and the removed options."""

from __future__ import annotations

import time

import pytest

import flexchain as fc
from flexchain.analysis import methods
from flexchain.cli.main import build_parser

E_ST, RHO_ST = 200e9, 7850.0


def _model() -> fc.FlexModel:
    return fc.build(fc.FlexibleLink(fc.Beam.rectangular(0.5, 0.01, 0.01, E_ST, RHO_ST),
                                    segments=2, plane="lateral",
                                    hub=fc.Hub(inertia=1e-3, axis="z")))


def test_the_integrator_names_are_the_registrys_everywhere() -> None:
    names = ("implicit", "newmark", "explicit", "radau", "bdf", "sdirk")
    assert tuple(methods.METHODS) == names
    assert fc.analysis.simulate.INTEGRATORS == names
    simulate = build_parser()._subparsers._group_actions[0].choices["simulate"]
    choices = next(a.choices for a in simulate._actions if a.dest == "integrator")
    assert tuple(choices) == names
    with pytest.raises(fc.errors.SpecError) as info:
        _model().simulate(0.01, integrator="rk4", progress=False)
    assert str(info.value).endswith("one of " + ", ".join(map(repr, names)))


@pytest.mark.parametrize("integrator, option, value, takers", [
    ("explicit", "rtol", 1e-3, "'implicit', 'newmark', 'radau', 'bdf' or 'sdirk'"),
    ("explicit", "atol", 1e-6, "'implicit', 'newmark', 'radau', 'bdf' or 'sdirk'"),
    ("radau", "rho_inf", 0.5, "'implicit' and 'newmark'"),
    ("sdirk", "rho_inf", 0.5, "'implicit' and 'newmark'"),
    ("bdf", "newton_tol", 1e-8, "'implicit', 'newmark' and 'sdirk'"),
    ("explicit", "max_newton", 5, "'implicit', 'newmark' and 'sdirk'"),
    ("radau", "energy_tol", None, "'implicit', 'newmark' and 'sdirk'"),
    ("bdf", "breakpoints", [0.005], "'implicit', 'newmark' or 'sdirk' with rtol"),
    ("implicit", "breakpoints", [0.005], "'implicit', 'newmark' or 'sdirk' with rtol"),
])
def test_an_option_the_method_does_not_take_is_refused_naming_those_that_do(
        integrator: str, option: str, value: object, takers: str) -> None:
    with pytest.raises(fc.errors.SpecError) as info:
        _model().simulate(0.01, dt=0.005, integrator=integrator, progress=False,
                          **{option: value})
    text = str(info.value)
    assert text.startswith(f"{option} = {value!r} is invalid") and takers in text


def test_an_option_at_its_default_is_accepted_by_every_method() -> None:
    # FlexModel.simulate passes every option with its default: no method refuses that
    model = _model()
    for name in methods.METHODS:
        traj = model.simulate(0.005, dt=0.0025, integrator=name, progress=False,
                              **methods.OPTIONS)
        assert traj.integrator == name and traj.times[-1] == pytest.approx(0.005)


def test_each_method_takes_only_the_options_it_uses() -> None:
    implicit = {"rtol", "atol", "rho_inf", "newton_tol", "max_newton", "breakpoints",
                "energy_tol", "rough_start"}
    taken = {name: set(cls.options()) for name, cls in methods.METHODS.items()}
    assert taken == {"implicit": implicit, "newmark": implicit, "explicit": set(),
                     "radau": {"rtol", "atol"}, "bdf": {"rtol", "atol"},
                     "sdirk": implicit - {"rho_inf"}}


@pytest.mark.parametrize("option, value", [("horizon", True), ("horizon", False),
                                           ("motion", [0.1, 0.0, 0.0])])
def test_the_removed_horizon_and_motion_are_refused_saying_what_to_use(option: str,
                                                                        value: object) -> None:
    model = _model()
    start = time.perf_counter()
    for call in (model.simulate, lambda *a, **k: fc.analysis.simulate.simulate(model, *a, **k)):
        with pytest.raises(fc.errors.SpecError) as info:
            call(0.01, rtol=1e-3, progress=False, **{option: value})
        text = str(info.value)
        assert text.startswith(f"{option} = {value!r} is invalid")
        assert "removed in this release" in text and "rtol alone" in text
    assert time.perf_counter() - start < 10.0           # refused up front, not run


def test_an_unknown_option_of_the_analysis_function_is_a_type_error() -> None:
    with pytest.raises(TypeError, match="unexpected keyword argument 'rtoll'"):
        fc.analysis.simulate.simulate(_model(), 0.01, rtoll=1e-3, progress=False)


def test_the_cli_has_no_horizon_or_motion_flag(tmp_path, capsys) -> None:
    from flexchain.cli.main import main

    urdf = tmp_path / "link.urdf"
    assert main(["generate", "--segments", "2", "-o", str(urdf)]) == 0
    for flag in (["--horizon"], ["--motion", "0.1", "0", "0"]):
        with pytest.raises(SystemExit) as exc:
            main(["simulate", str(urdf), "--duration", "0.01", "--rtol", "1e-3",
                  "--no-progress", "-o", str(tmp_path / "x.npz"), *flag])
        assert exc.value.code == 2
        assert "unrecognized arguments: " + flag[0] in capsys.readouterr().err
    assert not (tmp_path / "x.npz").exists()
