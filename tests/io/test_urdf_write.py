"""URDF generation: validity in three independent parsers, exact round trips, atomic writes.

The options (``world``, ``gazebo`` and their defaults, passed on by ``write_urdf``), a chain or an
arm given instead of a link, the default robot name, the version and the Gazebo tip frame, the
template folder's lookup and the number filters are read back with xml.etree and compared with
hand formulas (stiffness EI/l, piece mass ρ·A·l, the Hencky layout's end pieces of l/2).
"""

from __future__ import annotations

import importlib.metadata
import math
import os
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg
import yourdfpy
from hypothesis import HealthCheck, given, settings

import flexchain as fc
import flexchain.io.urdf_write as uw
from flexchain import Arm, DrivenJoint, RigidLink
from conftest import IN_CI, require_tool
import reference_beam as rb
import reference_planar as rp
from strategies import links


def _check_urdf(path: Path) -> None:
    exe = require_tool("check_urdf", "apt-get install liburdfdom-tools")
    out = subprocess.run([exe, str(path)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "Successfully Parsed XML" in out.stdout


@pytest.mark.slow
def test_paper_arm_urdf_passes_all_parsers(paper_beam: fc.Beam, tmp_path: Path) -> None:
    link = fc.FlexibleLink(paper_beam, segments=50, tip_mass=0.2, damping_ratio=0.02)
    path = fc.write_urdf(link, tmp_path / "arm.urdf")
    robot = yourdfpy.URDF.load(str(path))
    assert robot.validate()
    assert len([j for j in robot.robot.joints if j.type == "revolute"]) == 50
    model = pin.buildModelFromUrdf(str(path))
    assert model.nq == 50
    assert robot.robot.name == "flexchain"                       # the default robot name
    named = yourdfpy.URDF.load(str(fc.write_urdf(link, tmp_path / "n.urdf", robot_name="forearm")))
    assert named.robot.name == "forearm"
    _check_urdf(path)


def test_urdf_contents(paper_beam: fc.Beam) -> None:
    link = fc.FlexibleLink(paper_beam, segments=4, tip_mass=0.2, joint_damping=0.01,
                           name_prefix="forearm_")
    text = fc.urdf_string(link)
    assert '<joint name="forearm_j3" type="revolute">' in text
    assert '<gazebo reference="forearm_j3">' in text
    k = paper_beam.EI / (0.5 / 4)
    assert f"<springStiffness>{k!r}</springStiffness>" in text
    assert '<dynamics damping="0.01"' in text
    assert "<flexchain version=" in text
    info = fc.read_urdf(text)
    assert info.tip_frame == "forearm_tip"
    assert set(info.stiffness) == {f"forearm_j{i}" for i in range(1, 5)}


def _hand_section(link: fc.FlexibleLink) -> tuple[float, float]:
    """(area m², second moment m⁴ about the bending axis), from the textbook formulas."""
    p = link.beam.parameters()
    kind = link.beam.section.kind
    if kind == "rectangular":
        w, t = p["width"], p["thickness"]
        return w * t, (w * t**3 if link.plane == "vertical" else t * w**3) / 12.0
    if kind == "circular":
        d = p["diameter"]
        return math.pi * d**2 / 4.0, math.pi * d**4 / 64.0
    do, di = p["outer_diameter"], p["inner_diameter"]
    return math.pi * (do**2 - di**2) / 4.0, math.pi * (do**4 - di**4) / 64.0


def _hand_damping(link: fc.FlexibleLink, k: float, area: float) -> np.ndarray:
    n = link.segments
    if link.joint_damping is not None:
        return np.broadcast_to(np.asarray(link.joint_damping, dtype=float), (n,))
    if not link.damping_ratio:
        return np.zeros(n)
    axis = 1 if link.plane == "vertical" else 2
    rho, length = link.beam.density, link.beam.length
    tip_i = link.tip_inertia[axis] if link.tip_inertia else 0.0
    prm, kind = link.beam.parameters(), link.beam.section.kind

    def inertia(m: float, ell: float) -> float:
        if kind == "rectangular":
            return rb.box_inertia(m, ell, prm["width"], prm["thickness"])[axis]
        if kind == "circular":
            return rb.cylinder_inertia(m, ell, prm["diameter"] / 2)[axis]
        return rb.tube_inertia(m, ell, prm["outer_diameter"] / 2, prm["inner_diameter"] / 2)[axis]

    chain = rp.straight_chain(length, k * length / n, rho * area, n, link.layout, inertia,
                              link.tip_mass, tip_i)
    w2 = scipy.linalg.eigh(np.diag(chain.k), chain.mass_matrix(np.zeros(n)), eigvals_only=True)
    return np.full(n, 2.0 * link.damping_ratio / math.sqrt(w2[0]) * k)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(link=links())
def test_round_trip_is_exact(link: fc.FlexibleLink) -> None:
    """What the loaded model holds equals the spec, by hand formulas (not discretize())."""
    model = fc.load(fc.urdf_string(link))
    assert model.link == link                      # every spec field, float for float
    n, p = link.segments, link.name_prefix
    names = ((f"{p}hub",) if link.hub else ()) + tuple(f"{p}j{i}" for i in range(1, n + 1))
    assert model.joint_names == names              # the hub, then one joint per elastic node
    area, second = _hand_section(link)
    ell = link.beam.length / n
    k = link.beam.youngs_modulus * second / ell
    off = 1 if link.hub else 0
    np.testing.assert_allclose(model.stiffness[off:], k, rtol=1e-13)
    assert np.all(model.stiffness[off:] == link.joint_stiffness)   # written and read bit for bit
    # ω₁ of a chain whose payload outweighs the beam 10⁶:1 is only good to κ(M)·ε: 1e-7.
    np.testing.assert_allclose(model.damping[off:], _hand_damping(link, k, area),
                               rtol=1e-7, atol=0)
    assert np.all(model.elastic[off:]) and not np.any(model.elastic[:off])
    if link.hub:
        assert model.stiffness[0] == 0.0 and model.damping[0] == link.hub.damping
    assert np.all(model.q_ref == 0.0)
    # Masses: ρA times the piece lengths of the layout, written out by hand.
    mu = link.beam.density * area
    pieces = ([ell / 2] + [ell] * (n - 1) + [ell / 2] if link.layout == "hencky"
              else [0.0] + [ell] * n)
    expected = {f"{p}clamp": pieces[0]} | {f"{p}seg{i}": pieces[i] for i in range(1, n + 1)}
    expected = {name: mu * piece for name, piece in expected.items() if piece > 0}
    if link.tip_mass > 0 or link.tip_inertia is not None:
        expected[f"{p}tip"] = link.tip_mass
    if link.hub is not None and link.hub.inertia > 0:
        expected[f"{p}hub_link"] = 0.0
    # (a massless link given Gazebo's point mass is reported with its spec's 0 kg)
    assert {n for n, m in model.info.masses.items() if m} == {n for n, m in expected.items() if m}
    for name, mass in expected.items():
        assert model.info.masses[name] == pytest.approx(mass, rel=1e-13, abs=0.0), name
    # Pinocchio read the same damping (no rounding in either direction).
    for jid in range(1, model.model.njoints):
        idx = model.model.idx_vs[jid]
        assert model.model.damping[idx] == model.damping[idx]


@pytest.mark.slow
@settings(max_examples=8, deadline=None)
@given(link=links(max_segments=6))
def test_random_specs_pass_yourdfpy_and_check_urdf(link: fc.FlexibleLink, tmp_path_factory) -> None:
    path = fc.write_urdf(link, tmp_path_factory.mktemp("u") / "r.urdf")
    assert yourdfpy.URDF.load(str(path)).validate()
    _check_urdf(path)


def test_total_mass_independent_of_n_and_layout(paper_beam: fc.Beam) -> None:
    expected = paper_beam.density * paper_beam.area * paper_beam.length + 0.2
    for layout in fc.description.link.LAYOUTS:
        for n in (1, 2, 7, 50, 200):
            link = fc.FlexibleLink(paper_beam, segments=n, layout=layout, tip_mass=0.2)
            model = fc.build(link)
            assert model.total_mass == pytest.approx(expected, rel=1e-12)
            # Pinocchio's bodies: the moving ones plus what is welded to the world.
            pin_mass = sum(model.model.inertias[i].mass for i in range(model.model.njoints))
            assert pin_mass == pytest.approx(expected, rel=1e-12)


def test_write_is_atomic(paper_beam: fc.Beam, tmp_path: Path, monkeypatch) -> None:
    target = tmp_path / "arm.urdf"
    fc.write_urdf(fc.FlexibleLink(paper_beam, segments=3), target)
    before = target.read_bytes()

    def disk_full(fd: int) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", disk_full)
    with pytest.raises(OSError, match="No space"):
        fc.write_urdf(fc.FlexibleLink(paper_beam, segments=30), target)
    assert target.read_bytes() == before             # the old file is untouched
    assert sorted(os.listdir(tmp_path)) == ["arm.urdf"]  # and no temporary is left


def test_chain_bodies_are_validated() -> None:
    with pytest.raises(fc.errors.SpecError, match="mass"):
        fc.chain.Body("base", mass=math.nan)
    with pytest.raises(fc.errors.SpecError, match="stiffness"):
        fc.chain.Joint("j", "a", "b", (0.0, 0.0, 0.0), "elastic", stiffness=-1.0)


def test_write_into_missing_folder_leaves_nothing(paper_beam: fc.Beam, tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        fc.write_urdf(fc.FlexibleLink(paper_beam, segments=3), tmp_path / "no" / "arm.urdf")
    assert list(tmp_path.iterdir()) == []


def test_segment_geometry(paper_beam: fc.Beam) -> None:
    # Straight chain: joint origins at x_i, tip at L, for both layouts.
    for layout in fc.description.link.LAYOUTS:
        link = fc.FlexibleLink(paper_beam, segments=5, layout=layout)
        model = fc.build(link)
        line = model.centerline(model.neutral())
        np.testing.assert_allclose(line[1:-1, 0], link.joint_positions(), atol=1e-15)
        np.testing.assert_allclose(line[-1], [paper_beam.length, 0, 0], atol=1e-15)
        np.testing.assert_allclose(line[0], [0, 0, 0], atol=1e-15)
        frames = model.forward_kinematics(model.neutral())
        assert list(frames) == list(model.frame_names)
        assert model.frame_names[-1] == "tip" and "seg5" in model.frame_names


def test_templates_ship_with_the_package() -> None:
    folder = fc.io.urdf_write.template_dir()
    assert (folder / "chain.urdf.j2").is_file()
    if IN_CI:
        # CI runs the tests against a non-editable install: the wheel must carry the templates.
        assert "site-packages" in str(folder), folder


@pytest.mark.parametrize("axis", ["z", "y"])
def test_hub_and_clamp_visuals_fit_the_beam(paper_beam: fc.Beam, axis: str) -> None:
    link = fc.FlexibleLink(paper_beam, segments=3, hub=fc.Hub(1e-3, axis=axis))
    import lxml.etree as et

    root = et.fromstring(fc.urdf_string(link).encode())
    hub = root.find("link[@name='hub_link']/visual")
    rpy = [float(v) for v in hub.find("origin").get("rpy").split()]
    rot = pin.rpy.rpyToMatrix(*rpy)
    cylinder = hub.find("geometry/cylinder")
    # the hub's drum turns about the hub axis: the cylinder's own axis (z) maps onto it
    np.testing.assert_allclose(np.abs(rot[:, 2]), fc.description.link.AXES[axis], atol=1e-12)
    radius, height = float(cylinder.get("radius")), float(cylinder.get("length"))
    section = paper_beam.section
    assert radius >= max(section.extent_y, section.extent_z) and height >= 2 * radius
    # ... and no bigger than it needs to be (a drum around the strip, at the clamp)
    assert radius <= max(2 * max(section.extent_y, section.extent_z), 0.1 * paper_beam.length)
    assert height <= 2.5 * radius
    np.testing.assert_array_equal([float(v) for v in hub.find("origin").get("xyz").split()], 0.0)
    clamp = root.find("link[@name='base']/visual")
    box = [float(v) for v in clamp.find("geometry/box").get("size").split()]
    x0 = float(clamp.find("origin").get("xyz").split()[0])
    assert x0 + box[0] / 2 == pytest.approx(0.0, abs=1e-15)      # the clamp ends at x = 0
    assert box[1] > section.extent_y and box[2] > section.extent_z


# -- options, inputs other than a link, templates and number filters ---------------------------


L, W, T, E, RHO, N = 0.5, 0.08, 0.001, 200e9, 7850.0, 2
EI = E * W * T**3 / 12.0                 # vertical bending, I_y = w·t³/12
SEG = L / N                              # Hencky: interior pieces L/N, end pieces L/(2N)


def _link(**kw: object) -> fc.FlexibleLink:
    beam = fc.Beam.rectangular(length=L, width=W, thickness=T, youngs_modulus=E, density=RHO)
    return fc.FlexibleLink(beam, segments=N, **kw)


def _stiffness(root: ET.Element) -> dict[str, float]:
    return {g.get("reference"): float(g.findtext("springStiffness"))
            for g in root.findall("gazebo") if g.get("reference")}


def _masses(root: ET.Element) -> dict[str, float]:
    out = {}
    for link in root.findall("link"):
        m = link.find("inertial/mass")
        out[link.get("name")] = 0.0 if m is None else float(m.get("value"))
    return out


def _world_joint(root: ET.Element) -> ET.Element | None:
    return root.find("joint[@name='world_fixed']")


def test_defaults_write_no_world_and_gazebo_masses(tmp_path: Path) -> None:
    link = _link(bending="spatial")
    for text in (fc.urdf_string(link),
                 fc.write_urdf(link, tmp_path / "a.urdf").read_text(encoding="utf-8")):
        root = ET.fromstring(text)
        assert root.get("name") == "flexchain"                 # the default robot name
        assert root.find("link[@name='world']") is None and _world_joint(root) is None
        # spatial bending: the link between a joint's two axes gets Gazebo's point mass
        assert _masses(root)["j1_a"] > 0.0
        assert root.find("flexchain/gazebo_point_mass") is not None
    # gazebo=False: the plain file, that link massless
    for text in (fc.urdf_string(link, gazebo=False),
                 fc.write_urdf(link, tmp_path / "b.urdf", gazebo=False).read_text()):
        root = ET.fromstring(text)
        assert _masses(root)["j1_a"] == 0.0
        assert root.find("flexchain/gazebo_point_mass") is None


@pytest.mark.parametrize("how", ["string", "file"])
def test_world_fixes_the_root_to_a_world_link(how: str, tmp_path: Path) -> None:
    link = _link()
    text = (fc.urdf_string(link, world=True) if how == "string" else
            fc.write_urdf(link, tmp_path / "w.urdf", world=True).read_text(encoding="utf-8"))
    root = ET.fromstring(text)
    assert root.find("link[@name='world']") is not None
    joint = _world_joint(root)
    assert joint is not None and joint.get("type") == "fixed"
    assert joint.find("parent").get("link") == "world"
    assert joint.find("child").get("link") == "base"


@pytest.mark.parametrize("how", ["string", "file"])
def test_gazebo_gives_massless_links_a_mass_and_keeps_the_total(how: str, tmp_path: Path) -> None:
    link = _link(bending="spatial", tip_mass=0.1)
    text = (fc.urdf_string(link, gazebo=True) if how == "string" else
            fc.write_urdf(link, tmp_path / "g.urdf", gazebo=True).read_text(encoding="utf-8"))
    root = ET.fromstring(text)
    masses = _masses(root)
    # the links between a joint's two axes now carry a mass; only the root may stay massless
    assert all(m > 0.0 for name, m in masses.items() if name != "base"), masses
    assert masses["j1_a"] > 0.0 and masses["j2_b"] > 0.0
    # total: ρ·A·L + tip mass (hand formula), to rounding
    assert sum(masses.values()) == pytest.approx(RHO * W * T * L + 0.1, rel=1e-12)
    assert len(root.findall("flexchain/gazebo_point_mass")) == 2 * N
    # the springs are untouched: EI_y/l about y, the lateral EI_z/l about z and GJ/l about x,
    # G = E/(2(1 + 0.3)), J = w·t³/3·(1 − 0.630·t/w) (thin strip; its O((t/w)⁵) error < 1e-5)
    k = _stiffness(root)
    G = E / (2.0 * 1.3)
    for i in range(1, N + 1):
        assert k[f"j{i}_y"] == pytest.approx(EI / SEG, rel=1e-14)
        assert k[f"j{i}_z"] == pytest.approx(E * T * W**3 / 12.0 / SEG, rel=1e-14)
        assert k[f"j{i}_x"] == pytest.approx(G * W * T**3 / 3.0 * (1 - 0.630 * T / W) / SEG,
                                             rel=1e-5)


def test_a_chain_and_an_arm_are_written_like_a_link() -> None:
    chain = fc.chain.discretize(_link(), "given_chain")
    root = ET.fromstring(fc.urdf_string(chain))
    assert root.get("name") == "given_chain"
    assert _stiffness(root) == {f"j{i}": pytest.approx(EI / SEG, rel=1e-14)
                                for i in range(1, N + 1)}
    arm = Arm((DrivenJoint("shoulder", "y"), RigidLink("upper", 0.3, 1.2),
               DrivenJoint("elbow", "y"), _link(name_prefix="fore_")), name="my_arm")
    root = ET.fromstring(fc.urdf_string(arm))
    assert root.get("name") == "my_arm"
    joints = {j.get("name"): j.get("type") for j in root.findall("joint")}
    assert joints["shoulder"] == joints["elbow"] == "revolute"
    assert _stiffness(root) == {f"fore_j{i}": pytest.approx(EI / SEG, rel=1e-14)
                                for i in range(1, N + 1)}
    assert fc.read_urdf(fc.urdf_string(arm)).masses["upper"] == pytest.approx(1.2, rel=1e-14)
    assert _masses(ET.fromstring(fc.urdf_string(arm, gazebo=False)))["upper"] == \
        pytest.approx(1.2, rel=1e-14)


def test_version_and_gazebo_tip_frame_are_written() -> None:
    text = fc.urdf_string(_link())
    root = ET.fromstring(text)
    version = importlib.metadata.version("flexchain")
    assert root.find("flexchain").get("version") == version
    assert f"Generated by flexchain {version}." in text
    frames = root.findall("gazebo/frame")
    assert len(frames) == 1
    frame = frames[0]
    assert frame.get("name") == "tip" and frame.get("attached_to") == f"seg{N}"
    pose = frame.find("pose")
    assert pose.get("relative_to") == f"seg{N}"
    # Hencky: the last piece ends L/(2N) past the last joint, straight along x
    assert [float(v) for v in pose.text.split()] == pytest.approx([L / (2 * N), 0, 0, 0, 0, 0],
                                                                  abs=1e-15)


def test_number_filters() -> None:
    assert uw.format_number(-0.0) == "0.0"                  # no "-0.0" in a URDF
    assert uw.format_number(0.1) == "0.1" and float(uw.format_number(1 / 3)) == 1 / 3
    assert uw.format_numbers(0.25) == "0.25"                # a scalar through the list filter
    assert uw.format_numbers([1, 2.5]) == "1.0 2.5"
    for bad in (math.inf, -math.inf, math.nan):
        with pytest.raises(ValueError, match=r"refusing to write a non-finite number \(.*\) "
                                             r"into a URDF"):
            uw.format_number(bad)


def test_template_dir_prefers_the_packaged_folder(tmp_path: Path,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    package = tmp_path / "pkg"
    (package / "urdf_templates").mkdir(parents=True)
    monkeypatch.setattr(uw.resources, "files", lambda name: package)
    assert uw.template_dir() == package / "urdf_templates"


def test_template_dir_falls_back_to_the_source_tree_then_refuses(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(uw.resources, "files", lambda name: tmp_path / "no_package")
    checkout = tmp_path / "checkout"
    (checkout / "src" / "flexchain" / "io").mkdir(parents=True)
    monkeypatch.setattr(uw, "__file__", str(checkout / "src" / "flexchain" / "io" / "urdf_write.py"))
    (checkout / "urdf_templates").mkdir()          # <checkout>/urdf_templates, beside src/
    assert uw.template_dir() == checkout / "urdf_templates"
    (checkout / "urdf_templates").rmdir()
    with pytest.raises(FileNotFoundError, match=r"flexchain's URDF templates are missing \("
                                                r"looked in .*no_package.*checkout.*\); "
                                                r"reinstall flexchain"):
        uw.template_dir()
