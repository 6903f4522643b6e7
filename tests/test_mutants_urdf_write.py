"""Tests written from the survivors of the complete mutmut run of ``urdf_write`` (branch mutsec).

The survivors were the options no selected test used (``world``, ``gazebo``, their defaults and
``write_urdf`` passing them on), a chain or an arm given instead of a link, the default robot
name, the version and the Gazebo tip frame written, the template folder's lookup, and the
number filters. Every number is read back with xml.etree and compared with a hand formula
(stiffness EI/l, piece mass ρ·A·l, the Hencky layout's end pieces of l/2); nothing is compared
with flexchain's own output.
"""

from __future__ import annotations

import importlib.metadata
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

import flexchain as fc
import flexchain.io.urdf_write as uw
from flexchain import Arm, DrivenJoint, RigidLink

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


def test_defaults_write_no_world_and_no_gazebo_masses(tmp_path: Path) -> None:
    link = _link(bending="spatial")
    for text in (fc.urdf_string(link),
                 fc.write_urdf(link, tmp_path / "a.urdf").read_text(encoding="utf-8")):
        root = ET.fromstring(text)
        assert root.get("name") == "flexchain"                 # the default robot name
        assert root.find("link[@name='world']") is None and _world_joint(root) is None
        # spatial bending: the link between a joint's two axes is massless without gazebo=True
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
    assert _masses(root)["upper"] == pytest.approx(1.2, rel=1e-14)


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
