"""Every CLI option whose value changes a number, checked on the number printed or written.

The CLI runs in-process (``flexchain.cli.main.main``) so each check is cheap; the references are the
hand formulas of tests/reference_beam.py and the independent planar chain of
tests/reference_planar.py.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg

import flexchain as fc
import reference_beam as rb
import reference_planar as rp
from flexchain.cli.main import main

E, RHO, G = 200e9, 7850.0, 9.80665
W, T, L = 0.03, 0.002, 0.4          # a strip whose width and thickness differ by 15×


def _run(capsys, *args: str) -> str:
    assert main([str(a) for a in args]) == 0
    return capsys.readouterr().out


def _json(capsys, *args: str) -> dict:
    return json.loads(_run(capsys, *args, "--json"))


def _generate(tmp_path: Path, capsys, *extra: str, name: str = "arm.urdf") -> Path:
    target = tmp_path / name
    _run(capsys, "generate", "--length", L, "--width", W, "--thickness", T, "--segments", 6,
         *extra, "-o", target)
    return target


def _planar(n: int = 6, tip_mass: float = 0.0, layout: str = "hencky", plane: str = "vertical",
            hub: float | None = None) -> rp.PlanarChain:
    ei = E * (W * T**3 if plane == "vertical" else T * W**3) / 12
    axis = 1 if plane == "vertical" else 2
    return rp.straight_chain(L, ei, RHO * W * T, n, layout,
                             lambda m, l: rb.box_inertia(m, l, W, T)[axis], tip_mass,
                             hub_inertia=hub)


def _omegas(chain: rp.PlanarChain, q: np.ndarray | None = None,
            stiffness: np.ndarray | None = None) -> np.ndarray:
    q = np.zeros(chain.n) if q is None else q
    k = np.diag(chain.stiffness_vector()) if stiffness is None else stiffness
    w2 = scipy.linalg.eigh(k, chain.mass_matrix(q), eigvals_only=True)
    return np.sqrt(np.clip(w2, 0.0, None))


# -- generate ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("plane", fc.PLANES)
def test_generate_width_thickness_length_modulus_density(tmp_path, capsys, plane) -> None:
    out = _run(capsys, "generate", "--length", L, "--width", W, "--thickness", T, "--segments", 6,
               "--youngs-modulus", 7e10, "--density", 2700, "--plane", plane,
               "-o", tmp_path / "a.urdf")
    info = fc.read_urdf(tmp_path / "a.urdf")
    second = W * T**3 / 12 if plane == "vertical" else T * W**3 / 12
    k = 7e10 * second / (L / 6)
    np.testing.assert_allclose(list(info.stiffness.values()), k, rtol=1e-14)
    assert f"k = {k:.6g} N*m/rad" in out
    assert f"mass {2700 * W * T * L:.6g} kg" in out
    assert info.masses["seg3"] == pytest.approx(2700 * W * T * L / 6, rel=1e-14)
    assert info.masses["clamp"] == pytest.approx(2700 * W * T * L / 12, rel=1e-14)


@pytest.mark.parametrize("args, second, area", [
    (("--section", "circular", "--diameter", 0.01), math.pi * 0.01**4 / 64, math.pi * 0.005**2),
    (("--section", "tube", "--outer-diameter", 0.02, "--inner-diameter", 0.016),
     math.pi * (0.02**4 - 0.016**4) / 64, math.pi * (0.01**2 - 0.008**2))])
def test_generate_round_sections(tmp_path, capsys, args, second, area) -> None:
    info = fc.read_urdf(_generate(tmp_path, capsys, *args))
    np.testing.assert_allclose(list(info.stiffness.values()), E * second / (L / 6), rtol=1e-14)
    assert info.masses["seg2"] == pytest.approx(RHO * area * L / 6, rel=1e-14)


def test_generate_layout_segments_tip_mass_prefix(tmp_path, capsys) -> None:
    path = _generate(tmp_path, capsys, "--layout", "uniform", "--segments", 4, "--tip-mass", 0.3,
                     "--name-prefix", "fore_")
    model = fc.load(path)
    assert model.joint_names == ("fore_j1", "fore_j2", "fore_j3", "fore_j4")
    np.testing.assert_allclose(model.centerline(model.neutral())[1:-1, 0],
                               rb.uniform_positions(L, 4), atol=1e-15)
    assert model.info.masses["fore_tip"] == 0.3
    np.testing.assert_allclose(list(model.info.stiffness.values()), E * W * T**3 / 12 / (L / 4),
                               rtol=1e-14)


def test_generate_damping_options(tmp_path, capsys) -> None:
    info = fc.read_urdf(_generate(tmp_path, capsys, "--joint-damping", 0.0125, name="d.urdf"))
    assert set(info.damping.values()) == {0.0125}
    info = fc.read_urdf(_generate(tmp_path, capsys, "--damping-ratio", 0.05, "--tip-mass", 0.1,
                                  name="z.urdf"))
    chain = _planar(tip_mass=0.1)
    omega1 = _omegas(chain)[0]
    k = E * W * T**3 / 12 / (L / 6)
    np.testing.assert_allclose(list(info.damping.values()), 2 * 0.05 / omega1 * k, rtol=1e-10)


def test_generate_material_options(tmp_path, capsys) -> None:
    nu = fc.read_urdf(_generate(tmp_path, capsys, "--poisson-ratio", 0.25, name="nu.urdf"))
    assert nu.links[0].beam.shear_modulus == pytest.approx(E / 2.5, rel=1e-14)
    g = fc.read_urdf(_generate(tmp_path, capsys, "--shear-modulus", 3e10, name="g.urdf"))
    assert g.links[0].beam.shear_modulus == 3e10


@pytest.mark.parametrize("axis, plane", [("y", "vertical"), ("z", "lateral"), ("z", "vertical")])
def test_generate_hub(tmp_path, capsys, axis, plane) -> None:
    model = fc.load(_generate(tmp_path, capsys, "--hub-inertia", 0.004, "--hub-axis", axis,
                              "--plane", plane))
    assert not model.elastic[0] and model.link.hub == fc.Hub(0.004, axis)
    assert model.model.joints[1].shortname() == "JointModelR" + axis.upper()
    # M₀₀ at the straight shape: hub + Σ pieces (m c² + own inertia about the axis), by hand.
    about = "xyz".index(axis)
    x = rb.hencky_positions(L, 6)
    edges = np.concatenate(([0.0], x, [L]))
    expected = 0.004
    for a, b in zip(edges[:-1], edges[1:]):
        m = RHO * W * T * (b - a)
        expected += m * ((a + b) / 2) ** 2 + rb.box_inertia(m, b - a, W, T)[about]
    m00 = pin.crba(model.model, model.data, model.neutral())[0, 0]
    assert m00 == pytest.approx(expected, rel=1e-12)


# -- static --------------------------------------------------------------------------------------------
@pytest.fixture
def arm(tmp_path, capsys) -> Path:
    return _generate(tmp_path, capsys, "--tip-mass", 0.05)


def test_static_tip_force_without_gravity(arm, capsys) -> None:
    data = _json(capsys, "static", arm, "--tip-force", 0.5, 0, -2.0, "--no-gravity")
    q = _planar(tip_mass=0.05).solve(L, force=(0.5, 2.0))
    tip, _ = _planar(tip_mass=0.05).tip(q, L)
    np.testing.assert_allclose(data["tip_position"], [tip[0], 0.0, -tip[1]], atol=1e-10)
    ei = E * W * T**3 / 12
    assert data["euler_bernoulli_tip_deflection"] == pytest.approx(
        rb.tip_load_deflection(2.0, L, ei), rel=1e-13)
    assert "elastica_tip_deflection" not in data            # an axial force: no elastica reference


def test_static_tip_force_with_gravity(arm, capsys) -> None:
    data = _json(capsys, "static", arm, "--tip-force", 0, 0, -1.0)
    chain = _planar(tip_mass=0.05)
    tip, _ = chain.tip(chain.solve(L, force=(0.0, 1.0), gravity=G), L)
    np.testing.assert_allclose(data["tip_position"], [tip[0], 0.0, -tip[1]], atol=1e-10)
    ei = E * W * T**3 / 12
    assert data["euler_bernoulli_tip_deflection"] == pytest.approx(
        rb.tip_load_deflection(1.0 + 0.05 * G, L, ei)
        + rb.uniform_load_deflection(RHO * W * T * G, L, ei), rel=1e-13)


def test_static_elastica_reference(arm, capsys) -> None:
    data = _json(capsys, "static", arm, "--tip-force", 0, 0, -3.0, "--no-gravity")
    x, z, _ = rb.elastica_tip(3.0, L, E * W * T**3 / 12)
    assert data["elastica_tip_deflection"] == pytest.approx(z, rel=1e-6)
    assert data["elastica_shortening"] == pytest.approx(L - x, rel=1e-5)


def test_static_tip_moment(arm, capsys) -> None:
    data = _json(capsys, "static", arm, "--tip-moment", 0, 0.3, 0, "--no-gravity")
    ei = E * W * T**3 / 12
    # The chain's tip turns by exactly ML/EI (every joint by Ml/EI), about +y: downwards.
    assert data["tip_rotation_vector"][1] == pytest.approx(0.3 * L / ei, rel=1e-10)
    chain = _planar(tip_mass=0.05)
    tip, _ = chain.tip(chain.solve(L, moment=0.3), L)
    np.testing.assert_allclose(data["tip_position"], [tip[0], 0.0, -tip[1]], atol=1e-10)
    _, drop, _ = rb.moment_arc_tip(0.3, L, ei)
    assert -data["tip_displacement"][2] == pytest.approx(drop, rel=0.01)   # the arc, to O(1/N²)


def test_static_follower(arm, capsys) -> None:
    data = _json(capsys, "static", arm, "--tip-force", 0, 0, -30.0, "--no-gravity", "--follower")
    chain = _planar(tip_mass=0.05)
    tip, _ = chain.tip(chain.solve(L, force=(0.0, 30.0), follower=True), L)
    np.testing.assert_allclose(data["tip_position"], [tip[0], 0.0, -tip[1]], atol=1e-10)
    dead = _json(capsys, "static", arm, "--tip-force", 0, 0, -30.0, "--no-gravity")
    assert abs(dead["tip_position"][2] - data["tip_position"][2]) > 1e-2


def test_static_text_output_prints_the_numbers(arm, capsys) -> None:
    text = _run(capsys, "static", arm, "--tip-force", 0, 0, -2.0, "--no-gravity")
    ei = E * W * T**3 / 12
    assert f"Euler-Bernoulli   {rb.tip_load_deflection(2.0, L, ei) * 1e3:.4f} mm" in text
    chain = _planar(tip_mass=0.05)
    tip, _ = chain.tip(chain.solve(L, force=(0.0, 2.0)), L)
    line = next(ln for ln in text.splitlines() if ln.startswith("tip position"))
    assert f"{-tip[1]:+.6g}) m" in line and f"({tip[0]:+.6g}," in line


# -- modes ----------------------------------------------------------------------------------------------
def test_modes_count_and_values(arm, capsys) -> None:
    data = _json(capsys, "modes", arm, "--count", 3)
    omegas = _omegas(_planar(tip_mass=0.05))
    np.testing.assert_allclose(data["frequencies_hz"], omegas[:3] / (2 * math.pi), rtol=1e-9)
    assert data["critical_time_step_s"] == pytest.approx(2 / omegas[-1], rel=1e-9)
    ref = rb.cantilever_frequencies(L, E * W * T**3 / 12, RHO * W * T, 3, tip_mass=0.05)
    np.testing.assert_allclose(data["euler_bernoulli_hz"], ref / (2 * math.pi), rtol=1e-9)


def test_modes_about_gravity(arm, capsys) -> None:
    data = _json(capsys, "modes", arm, "--count", 2, "--about-gravity")
    chain = _planar(tip_mass=0.05)
    q = chain.solve(L, gravity=G)
    # tangent stiffness of the independent residual, by central differences
    h = 1e-7
    tangent = np.column_stack([
        (chain.residual(q + h * e, L, np.zeros(2), 0.0, G)
         - chain.residual(q - h * e, L, np.zeros(2), 0.0, G)) / (2 * h) for e in np.eye(6)])
    omegas = _omegas(chain, q, 0.5 * (tangent + tangent.T))
    np.testing.assert_allclose(data["frequencies_hz"], omegas[:2] / (2 * math.pi), rtol=1e-6)
    straight = _omegas(chain)[:2] / (2 * math.pi)
    assert abs(data["frequencies_hz"][0] / straight[0] - 1) > 1e-4   # gravity changes it
    # the explicit step limit about the same equilibrium, and no straight-beam reference
    assert data["critical_time_step_s"] == pytest.approx(2 / omegas[-1], rel=1e-6)
    assert "euler_bernoulli_hz" not in data


def test_modes_actuated_free(tmp_path, capsys) -> None:
    path = _generate(tmp_path, capsys, "--hub-inertia", 0.002, "--hub-axis", "z", "--plane",
                     "lateral")
    free = _json(capsys, "modes", path, "--count", 3, "--actuated", "free")
    locked = _json(capsys, "modes", path, "--count", 2)
    assert free["frequencies_hz"][0] == 0.0
    hub = _omegas(_planar(plane="lateral", hub=0.002)) / (2 * math.pi)
    np.testing.assert_allclose(free["frequencies_hz"][1:], hub[1:3], rtol=1e-8)
    np.testing.assert_allclose(locked["frequencies_hz"], _omegas(_planar(plane="lateral"))[:2]
                               / (2 * math.pi), rtol=1e-9)
    # Beam theory beside them: the beam on a free hub (two elastic modes), or clamped.
    mu, ei = RHO * W * T, E * T * W**3 / 12
    scale = math.sqrt(ei / (mu * L**4)) / (2 * math.pi)
    np.testing.assert_allclose(free["euler_bernoulli_hz"],
                               rb.hub_beam_beta_l(2, 0.002 / (mu * L**3)) ** 2 * scale, rtol=1e-9)
    np.testing.assert_allclose(locked["euler_bernoulli_hz"], rb.cantilever_beta_l(2) ** 2 * scale,
                               rtol=1e-9)
    text = _run(capsys, "modes", path, "--count", 3, "--actuated", "free")
    rows = [ln.split() for ln in text.splitlines() if re.match(r"^\s+\d+\s", ln)]
    assert len(rows[0]) == 3 and len(rows[1]) == 4               # no beam-theory value for 0 Hz
    assert float(rows[1][2]) == pytest.approx(free["euler_bernoulli_hz"][0], rel=1e-5)
    assert float(rows[2][2]) == pytest.approx(free["euler_bernoulli_hz"][1], rel=1e-5)


def test_modes_text_lists_count_rows(arm, capsys) -> None:
    text = _run(capsys, "modes", arm, "--count", 4)
    rows = [ln for ln in text.splitlines() if re.match(r"^\s+\d+\s", ln)]
    assert len(rows) == 4
    omegas = _omegas(_planar(tip_mass=0.05))
    ref = rb.cantilever_frequencies(L, E * W * T**3 / 12, RHO * W * T, 4, tip_mass=0.05)
    for k in range(4):
        assert f"{omegas[k] / (2 * math.pi):>14.6g}" in rows[k]
        assert f"{ref[k] / (2 * math.pi):>20.6g}" in rows[k]
    assert f"explicit integrator stability limit: {2 / omegas[-1]:.4g} s" in text


# -- simulate --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("gravity", [False, True])
def test_simulate_release_sign_duration_dt(arm, tmp_path, capsys, gravity) -> None:
    out = tmp_path / "r.npz"
    extra = () if gravity else ("--no-gravity",)
    _run(capsys, "simulate", arm, "--duration", 0.05, "--dt", 0.005, "--release", 0, 0, -0.8,
         *extra, "--no-progress", "-o", out)
    traj = fc.Trajectory.load(out)
    assert len(traj) == 11 and traj.times[-1] == pytest.approx(0.05)
    chain = _planar(tip_mass=0.05)
    q0 = chain.solve(L, force=(0.0, 0.8), gravity=G if gravity else 0.0)
    np.testing.assert_allclose(traj.q[0], q0, atol=1e-10)
    tip, _ = chain.tip(q0, L)
    np.testing.assert_allclose(traj.tip_positions[0], [tip[0], 0.0, -tip[1]], atol=1e-10)
    assert traj.tip_positions[0][2] < 0                           # released from below
    # Released without the force, the tip rises (with or without gravity, 0.8 N is removed).
    assert traj.tip_positions[-1][2] > traj.tip_positions[0][2]


def test_simulate_tip_loads_follower_integrator(tmp_path, capsys) -> None:
    path = _generate(tmp_path, capsys, "--damping-ratio", 1.0)
    out = tmp_path / "f.npz"
    _run(capsys, "simulate", path, "--duration", 1.5, "--dt", 0.002, "--tip-force", 0, 0, -2.0,
         "--tip-moment", 0, 0.05, 0, "--no-gravity", "--follower", "--integrator", "radau",
         "--no-progress", "-o", out)
    traj = fc.Trajectory.load(out)
    assert traj.integrator == "radau"
    chain = _planar()
    tip, _ = chain.tip(chain.solve(L, force=(0.0, 2.0), moment=0.05, follower=True), L)
    # Critically damped first mode: the transient has decayed to e^(−40); 1e-6 m covers the
    # integrator's tolerance (measured 3e-10 m for the same kind of run in test_off_defaults).
    np.testing.assert_allclose(traj.tip_positions[-1], [tip[0], 0.0, -tip[1]], atol=1e-6)


def test_simulate_hub_torque(tmp_path, capsys) -> None:
    path = _generate(tmp_path, capsys, "--hub-inertia", 0.002, "--hub-axis", "z", "--plane",
                     "lateral")
    out = tmp_path / "h.npz"
    _run(capsys, "simulate", path, "--duration", 0.1, "--dt", 0.001, "--hub-torque", 0.02,
         "--no-progress", "-o", out)
    traj = fc.Trajectory.load(out)
    # Gravity has no moment about the vertical hub axis and the springs are internal: the
    # angular momentum about the axis is τ·t. The implicit integrator keeps it to 3.8e-10
    # (measured); tolerance 1e-9.
    chain = _planar(plane="lateral", hub=0.002)
    for k in (25, 50, 100):
        momentum = (chain.mass_matrix(traj.q[k]) @ traj.v[k])[0]
        assert momentum == pytest.approx(0.02 * traj.times[k], rel=1e-9)
    assert traj.q[-1][0] > 0


# -- view and paper ------------------------------------------------------------------------------------------
def test_view_html_overlays(arm, tmp_path, capsys) -> None:
    import base64

    import umsgpack

    html = tmp_path / "v.html"
    _run(capsys, "view", arm, "--tip-force", 0, 0, -1.0, "--ghost", "--reference",
         "euler-bernoulli", "--html", html)
    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)",
                       html.read_text())
    cmds = [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]
    objs = {c["path"]: c for c in cmds if c["type"] == "set_object"}
    pts = np.frombuffer(objs["/meshcat/flexchain/overlays/euler_bernoulli"]["object"]
                        ["geometries"][0]["data"]["attributes"]["position"]["array"].data,
                        dtype=np.float32).reshape(-1, 3)
    ei = E * W * T**3 / 12
    # The equilibrium shown includes gravity, so does the beam-theory curve beside it.
    expected = (rb.tip_load_deflection(1.0 + 0.05 * G, L, ei)
                + rb.uniform_load_deflection(RHO * W * T * G, L, ei))
    assert -float(pts[-1][2]) == pytest.approx(expected, rel=1e-6)
    assert any(p.startswith("/meshcat/flexchain/ghost/") for p in objs)
    assert "/meshcat/flexchain/overlays/force/shaft" in objs


def test_paper_segments(capsys) -> None:
    data = _json(capsys, "paper", "--segments", 8)
    beam = fc.Beam.rectangular(0.5, 0.08, 0.001, E, RHO)
    for layout in fc.LAYOUTS:
        chain = rp.straight_chain(0.5, beam.EI, beam.mass_per_length, 8, layout, lambda m, l: 0.0)
        tip, _ = chain.tip(chain.solve(0.5, force=(0.0, 2.0)), 0.5)
        assert data["chain"][layout]["tip_deflection"] == pytest.approx(tip[1], rel=1e-10)


@pytest.mark.parametrize("value", ["-1e-1", "-1E-01", "-1.0e-1", "-.1", "-0.1"])
def test_negative_numbers_in_scientific_notation_are_values(arm, capsys, value) -> None:
    # argparse alone read "-1e-1" as an unknown option ("expected 3 arguments")
    data = _json(capsys, "static", arm, "--tip-force", 0, 0, value, "--no-gravity")
    chain = _planar(tip_mass=0.05)
    tip, _ = chain.tip(chain.solve(L, force=(0.0, 0.1)), L)
    np.testing.assert_allclose(data["tip_position"], [tip[0], 0.0, -tip[1]], atol=1e-12)


def test_negative_infinity_reaches_the_named_check(arm, capsys) -> None:
    assert main(["static", str(arm), "--tip-force", "0", "0", "-inf"]) != 0
    err = capsys.readouterr().err
    assert "tip_force[2] = -inf" in err and "expected 3 arguments" not in err


def test_simulate_energy_tol(arm, tmp_path, capsys) -> None:
    # The undamped trapezoidal step (rho_inf = 1: no allowance beyond the tolerance) of a
    # release gains at most 2.6e-7 of the motion's energy per step here (measured): the default
    # 1e-3 never cuts; 1e-9 cuts steps (measured 9), which changes the trajectory; 'off' turns
    # the check off and reports the gain as not measured (NaN).
    runs = {}
    for tol in ("default", "1e-9", "off"):
        out = tmp_path / f"e{tol}.npz"
        extra = () if tol == "default" else ("--energy-tol", tol)
        _run(capsys, "simulate", arm, "--duration", 0.05, "--dt", 0.005, "--release", 0, 0,
             -0.8, "--rho-inf", 1, *extra, "--no-progress", "-o", out)
        runs[tol] = fc.Trajectory.load(out)
    assert runs["default"].info["energy_cuts"] == 0
    assert 0 < runs["default"].info["energy_gain_max"] <= 1e-3
    assert runs["1e-9"].info["energy_cuts"] > 0
    # accepted steps gain at most the tolerance plus the scheme's allowance, 2 × linear_gain
    # (1.3e-8 at rho_inf = 1: rounding of the oscillator recurrence at ωh up to 1e4), and less
    # than the default run's largest gain
    assert runs["1e-9"].info["energy_gain_max"] <= 1e-9 + 3e-8
    assert runs["1e-9"].info["energy_gain_max"] < runs["default"].info["energy_gain_max"]
    assert math.isnan(runs["off"].info["energy_gain_max"])
    assert runs["off"].info["energy_cuts"] == 0
    np.testing.assert_array_equal(runs["off"].q, runs["default"].q)   # nothing was cut either
    assert np.abs(runs["1e-9"].q[-1] - runs["default"].q[-1]).max() > 1e-6


@pytest.mark.parametrize("bad", ["0", "-1e-3", "inf", "x"])
def test_simulate_energy_tol_refused(arm, tmp_path, capsys, bad) -> None:
    with pytest.raises(SystemExit):
        main(["simulate", str(arm), "--duration", "0.01", "--energy-tol", bad,
              "-o", str(tmp_path / "x.npz")])
    assert "--energy-tol" in capsys.readouterr().err


def test_simulate_energy_tol_only_for_the_implicit_integrators(arm, tmp_path, capsys) -> None:
    # --energy-tol is passed on only when given: the explicit integrator runs without it, and
    # refuses it (it has no energy check) with an error naming the option and the integrator.
    out = tmp_path / "explicit.npz"
    _run(capsys, "simulate", arm, "--duration", 0.002, "--integrator", "explicit",
         "--no-progress", "-o", out)
    assert len(fc.Trajectory.load(out)) >= 2
    assert main(["simulate", str(arm), "--duration", "0.002", "--integrator", "explicit",
                 "--energy-tol", "1e-2", "--no-progress", "-o", str(tmp_path / "x.npz")]) != 0
    err = capsys.readouterr().err
    assert "energy_tol" in err and "'explicit'" in err
