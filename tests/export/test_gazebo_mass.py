"""Gazebo's point masses (the default URDF, ``gazebo=True``): massless links get a point mass
without changing the dynamics; ``gazebo=False`` is the plain URDF.

References, none sharing code with :mod:`flexchain.chain.point_mass`: Pinocchio's CRBA, RNEA
and gravity torques of the plain URDF (whose masses are the spec's, written by code that does
not know about the moves); SDFormat's own URDF converter (``ign sdf -p``), which drops a
massless link with everything below it; ``check_urdf`` and yourdfpy; MuJoCo's mass matrix.
"""

from __future__ import annotations

import math
import subprocess
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg
import yourdfpy
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_export import SPATIAL_CASES, _close, _ign, _sdf_model

import flexchain as fc
import mujoco_reference
from conftest import require_module, require_tool
from flexchain.chain.chain import Body, Chain, Joint
from flexchain.chain.point_mass import SDFORMAT_MIN_MASS, gazebo_chain
from flexchain.cli.main import main
from flexchain.errors import ExportError

REPO = Path(__file__).resolve().parents[2]

CASES: dict[str, Callable[[], Any]] = {
    "hub": lambda: fc.FlexibleLink(fc.Beam.rectangular(0.5, 0.03, 0.002, 200e9, 7850.0),
                                   segments=6, hub=fc.Hub(5e-3), tip_mass=0.1),
    "uniform_hub": lambda: fc.FlexibleLink(fc.Beam.rectangular(0.5, 0.03, 0.002, 200e9, 7850.0),
                                           segments=5, layout="uniform", plane="lateral",
                                           hub=fc.Hub(2e-3, axis="z")),
    "spatial_axial": lambda: fc.FlexibleLink(fc.Beam.circular(0.5, 0.01, 70e9, 2700.0),
                                             segments=4, bending="spatial", axial=True,
                                             tip_mass=0.05),
    **{k: make for k, (make, _) in SPATIAL_CASES.items()},
}


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


@pytest.mark.parametrize("kind", sorted(CASES))
def test_dynamics_equal_the_plain_urdfs(kind: str) -> None:
    # Pinocchio on both files: M(q) (CRBA), gravity torques and RNEA at random states, and the
    # total mass; measured <= 1.5e-15 relative (rounding of the moved masses' parallel axes).
    src = CASES[kind]()
    plain = pin.buildModelFromXML(fc.urdf_string(src, gazebo=False))
    gz = pin.buildModelFromXML(fc.urdf_string(src))
    for m in (plain, gz):     # oblique, so that a lateral link feels it too
        m.gravity.linear = np.array([1.5, -2.0, -9.81])
    dp, dg = plain.createData(), gz.createData()
    rng = np.random.default_rng(7)
    for _ in range(4):
        q = rng.uniform(-1.0, 1.0, plain.nq)
        v, a = rng.uniform(-2.0, 2.0, plain.nv), rng.uniform(-5.0, 5.0, plain.nv)
        assert _rel(pin.crba(gz, dg, q), pin.crba(plain, dp, q)) < 1e-12
        assert _rel(pin.computeGeneralizedGravity(gz, dg, q),
                    pin.computeGeneralizedGravity(plain, dp, q)) < 1e-12
        assert _rel(pin.rnea(gz, dg, q, v, a), pin.rnea(plain, dp, q, v, a)) < 1e-12
    total = math.fsum(i.mass for i in plain.inertias)
    assert math.isclose(math.fsum(i.mass for i in gz.inertias), total, rel_tol=1e-12)
    # every body of the file that moves now has a mass libsdformat keeps
    assert min(i.mass for i in gz.inertias[1:]) > SDFORMAT_MIN_MASS


@pytest.mark.parametrize("kind", sorted(CASES))
def test_sdformat_keeps_every_link_and_agrees_with_write_sdf(kind: str, tmp_path: Path) -> None:
    src = CASES[kind]()
    plain_path = fc.write_urdf(src, tmp_path / "plain.urdf", world=True, gazebo=False)
    path = fc.write_urdf(src, tmp_path / "gz.urdf", world=True)
    model = fc.build(src)
    converted = _ign("-p", str(path))
    assert converted.returncode == 0, converted.stderr
    a = _sdf_model(converted.stdout)
    # the reason for the option: the plain file loses joints in SDFormat's converter
    lost = _sdf_model(_ign("-p", str(plain_path)).stdout)
    assert len(lost["joints"]) < model.nv + 1
    # with it every movable joint survives, with its spring, reference and damping ...
    movable = {n: j for n, j in a["joints"].items() if j["type"] != "fixed"}
    assert set(movable) == set(model.joint_names)
    info = fc.read_urdf(plain_path)
    for n, j in movable.items():
        assert j["stiffness"] == pytest.approx((info.stiffness.get(n, 0.0),), rel=1e-15, abs=0)
        assert j["damping"] == pytest.approx((info.damping[n],), rel=1e-15, abs=0)
        assert j["reference"] == pytest.approx((info.reference.get(n, 0.0),), abs=0)
    total = math.fsum(lk["mass"] for lk in a["links"].values() if lk["mass"] is not None)
    assert total == pytest.approx(math.fsum(info.masses.values()), rel=1e-12)
    # ... and flexchain's SDF (through the same parser) is the same model, link for link
    sdf_path = fc.write_sdf(src, tmp_path / "gz.sdf")
    check = _ign("-k", str(sdf_path))
    assert check.returncode == 0 and "Valid" in check.stdout, check.stdout + check.stderr
    b = _sdf_model(_ign("-p", str(sdf_path)).stdout)
    # the same names too (the hub's joint "hub", its link "hub_link", in both)
    assert set(a["joints"]) == set(b["joints"]) and set(a["links"]) == set(b["links"])
    _close(a, b)
    tip = fc.build(src).tip_frame
    assert tip in a["frames"]


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["hub", "spatial_rectangular", "two_link_arm"])
def test_urdf_tools_accept_it_and_mujoco_gives_the_same_frequencies(kind: str,
                                                                    tmp_path: Path) -> None:
    mujoco = require_module("mujoco", "mujoco")
    check_urdf = require_tool("check_urdf", "apt-get install liburdfdom-tools")
    src = CASES[kind]()
    path = fc.write_urdf(src, tmp_path / "gz.urdf", gazebo=True)
    out = subprocess.run([check_urdf, str(path)], capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr
    assert yourdfpy.URDF.load(str(path)).validate()
    # flexchain reads it back as the plain spec: same masses, same frequencies
    plain_info = fc.read_urdf(fc.write_urdf(src, tmp_path / "plain.urdf", gazebo=False))
    info = fc.read_urdf(path)
    assert info.masses.keys() >= {k for k, m in plain_info.masses.items() if m > 0}
    for name, mass in info.masses.items():
        assert mass == pytest.approx(plain_info.masses.get(name, 0.0), rel=1e-12, abs=1e-18)
    loaded, built = fc.load(path), fc.build(src)
    ours = built.natural_frequencies(3)
    # the centreline skips a spatial node's stacked joints also when they carry the point mass
    q = np.random.default_rng(1).uniform(-0.5, 0.5, built.nv)
    assert np.allclose(loaded.centerline(q), built.centerline(q), rtol=0, atol=1e-14)
    # M(q) agrees to ~2e-16 relative; the eigenvalues of K φ = ω² M φ move by up to
    # cond(M) · eps under such a change (cond of the elastic block: 1.8e7 for the arm, whose
    # payload and rotor-free tip pieces are tiny beside the links), measured 3.8e-9 for the arm
    # (cond · eps = 3.9e-9) and 1.1e-12 for the rectangular strip: 10 cond · eps allowed
    el = np.flatnonzero(built.elastic)
    mass = built.equations_of_motion(built.neutral(), np.zeros(built.nv)).M[np.ix_(el, el)]
    rtol = 10 * np.linalg.cond(mass) * np.finfo(float).eps
    assert np.allclose(loaded.natural_frequencies(3), ours, rtol=max(rtol, 1e-12), atol=0)
    # MuJoCo on the MJCF exported from that URDF: its own mass matrix, driven joints locked
    m = mujoco.MjModel.from_xml_string(fc.to_mjcf(path))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    full = mujoco_reference.full_mass(mujoco, m, d)
    el = np.asarray(loaded.elastic, dtype=bool)
    k = m.jnt_stiffness[m.dof_jntid]
    w2 = scipy.linalg.eigh(np.diag(k[el]), full[np.ix_(el, el)], eigvals_only=True)
    # measured <= 5e-9 relative (MuJoCo's 1e-12 stand-ins where a body is massless are gone)
    assert np.allclose(np.sqrt(w2[:3]) / (2 * math.pi), ours, rtol=1e-7, atol=0)


def test_no_common_point_or_no_valid_donor_is_refused() -> None:
    # a massless root whose only joint slides: no point is fixed on both bodies
    body = Body("seg", 0.5, (0.1, 0.0, 0.0), (1e-4, 2e-3, 2e-3, 0.0, 0.0, 0.0))
    slide = Chain("c", (Body("base"), body, Body("tip")),
                  (Joint("s", "base", "seg", (0.0, 0.0, 0.0), "elastic", axis=(1.0, 0.0, 0.0),
                         stiffness=10.0, kind="prismatic"),
                   Joint("tip_fixed", "seg", "tip", (0.2, 0.0, 0.0), "fixed")), "tip")
    with pytest.raises(ExportError, match="no point common"):
        gazebo_chain(slide)
    # a point mass swinging about the joint: taking mass at the pivot would leave it a
    # negative second moment (not a physical inertia)
    point = Body("seg", 0.5, (0.3, 0.0, 0.0))
    pend = Chain("c", (Body("base"), point, Body("tip")),
                 (Joint("j", "base", "seg", (0.0, 0.0, 0.0), "elastic", stiffness=10.0),
                  Joint("tip_fixed", "seg", "tip", (0.3, 0.0, 0.0), "fixed")), "tip")
    with pytest.raises(ExportError, match="not a physical inertia"):
        gazebo_chain(pend)
    with pytest.raises(ExportError, match="'base'"):
        fc.urdf_string(pend, gazebo=True)
    # the default writes such a chain plain, saying what Gazebo will drop
    with pytest.warns(UserWarning, match="without Gazebo's point masses.*drops that link"):
        assert fc.urdf_string(pend) == fc.urdf_string(pend, gazebo=False)
    with pytest.raises(ExportError, match="point_masses=False"):
        fc.to_sdf(pend)
    assert "<link name=\"base\"/>" in fc.to_sdf(pend, point_masses=False)   # no <inertial>
    # a silicon micro-cantilever (2e-11 kg): every link is below SDFormat's 1e-6 kg, no donor
    micro = fc.FlexibleLink(fc.Beam.rectangular(200e-6, 20e-6, 2e-6, 169e9, 2329.0),
                            segments=4, hub=fc.Hub(1e-15))
    with pytest.raises(ExportError, match="1e-06 kg"):
        fc.urdf_string(micro, gazebo=True)


def test_nothing_moves_when_no_link_is_massless(paper_beam: fc.Beam) -> None:
    link = fc.FlexibleLink(paper_beam, segments=5, tip_mass=0.2)
    assert fc.urdf_string(link) == fc.urdf_string(link, gazebo=False)


def test_cli_gazebo_flag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = REPO / "examples" / "two_link_arm.toml"
    from flexchain.io.spec import load_spec

    arm = load_spec(spec)
    out = tmp_path / "arm.urdf"
    assert main(["export", str(spec), "--format", "urdf", "--gazebo", "-o", str(out)]) == 0
    assert out.read_text() == fc.urdf_string(arm, gazebo=True)
    assert "gazebo_point_mass" in out.read_text()
    gen = tmp_path / "gen.urdf"
    assert main(["generate", str(spec), "--gazebo", "-o", str(gen)]) == 0
    assert gen.read_text() == fc.urdf_string(arm, gazebo=True)
    # the default is Gazebo's; --no-gazebo the plain file
    assert main(["generate", str(spec), "-o", str(gen)]) == 0
    assert gen.read_text() == fc.urdf_string(arm) == fc.urdf_string(arm, gazebo=True)
    assert main(["generate", str(spec), "--no-gazebo", "-o", str(gen)]) == 0
    assert gen.read_text() == fc.urdf_string(arm, gazebo=False)
    assert "gazebo_point_mass" not in gen.read_text()
    assert "wrote" in capsys.readouterr().out


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(length=st.floats(0.1, 2.0), width=st.floats(0.005, 0.05), rect=st.booleans(),
       segments=st.integers(2, 6), uniform=st.booleans(), hub=st.sampled_from([None, "y", "z"]),
       spatial=st.booleans(), axial=st.booleans(), tip=st.sampled_from([0.0, 1e-3, 0.3]),
       seed=st.integers(0, 2**16))
def test_dynamics_unchanged_for_any_link(length: float, width: float, rect: bool, segments: int,
                                         uniform: bool, hub: str | None, spatial: bool,
                                         axial: bool, tip: float, seed: int) -> None:
    # Invariant: whatever the layout, hub, bending and payload, gazebo=True leaves Pinocchio's
    # M(q) and gravity torques (oblique gravity) at a random q and the total mass as they were,
    # and every moving body heavier than SDFormat's 1e-6 kg.
    beam = (fc.Beam.rectangular(length, width, width / 10, 200e9, 7850.0) if rect
            else fc.Beam.circular(length, width, 70e9, 2700.0))
    link = fc.FlexibleLink(beam, segments=segments, layout="uniform" if uniform else "hencky",
                           hub=None if hub is None else fc.Hub(1e-3, axis=hub),
                           bending="spatial" if spatial else "planar",
                           axial=spatial and axial, tip_mass=tip,
                           plane="lateral" if hub == "z" else "vertical")
    if uniform and spatial and axial:
        # the first node sits on the massless root and ends in a slide: no point is fixed on
        # both the root (or j1_a..c) and seg1, so no exact move exists: refused
        with pytest.raises(ExportError, match="no point common"):
            fc.urdf_string(link, gazebo=True)
        return
    plain = pin.buildModelFromXML(fc.urdf_string(link, gazebo=False))
    gz = pin.buildModelFromXML(fc.urdf_string(link, gazebo=True))
    for m in (plain, gz):
        m.gravity.linear = np.array([1.5, -2.0, -9.81])
    q = np.random.default_rng(seed).uniform(-1.5, 1.5, plain.nq)
    dp, dg = plain.createData(), gz.createData()
    assert _rel(pin.crba(gz, dg, q), pin.crba(plain, dp, q)) < 1e-12
    assert _rel(pin.computeGeneralizedGravity(gz, dg, q),
                pin.computeGeneralizedGravity(plain, dp, q)) < 1e-12
    assert math.isclose(math.fsum(i.mass for i in gz.inertias),
                        math.fsum(i.mass for i in plain.inertias), rel_tol=1e-12)
    assert min(i.mass for i in gz.inertias[1:]) > SDFORMAT_MIN_MASS
