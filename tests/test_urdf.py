"""URDF generation: validity in three independent parsers, exact round trips, atomic writes."""

from __future__ import annotations

import math
import os
import subprocess
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy
from hypothesis import HealthCheck, given, settings

import flexchain as fc
from conftest import require_tool
from strategies import links


def _check_urdf(path: Path) -> None:
    exe = require_tool("check_urdf", "apt-get install liburdfdom-tools")
    out = subprocess.run([exe, str(path)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "Successfully Parsed XML" in out.stdout


def test_paper_arm_urdf_passes_all_parsers(paper_beam: fc.Beam, tmp_path: Path) -> None:
    link = fc.FlexibleLink(paper_beam, segments=50, tip_mass=0.2, damping_ratio=0.02)
    path = fc.write_urdf(link, tmp_path / "arm.urdf")
    robot = yourdfpy.URDF.load(str(path))
    assert robot.validate()
    assert len([j for j in robot.robot.joints if j.type == "revolute"]) == 50
    model = pin.buildModelFromUrdf(str(path))
    assert model.nq == 50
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


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(link=links())
def test_round_trip_is_exact(link: fc.FlexibleLink) -> None:
    chain = fc.discretize(link)
    model = fc.load(fc.urdf_string(link))
    assert model.link == link                      # every spec field, float for float
    by_name = {j.name: j for j in chain.joints if j.role != "fixed"}
    assert model.joint_names == tuple(by_name)     # the hub, then one joint per elastic node
    assert int(model.elastic.sum()) == link.segments
    for i, name in enumerate(model.joint_names):
        assert model.stiffness[i] == by_name[name].stiffness
        assert model.damping[i] == by_name[name].damping
        assert model.elastic[i] == (by_name[name].role == "elastic")
        assert model.q_ref[i] == 0.0
    assert model.info.masses == {b.name: b.mass for b in chain.bodies if b.mass > 0 or any(b.inertia)}
    # Pinocchio read the same numbers (no rounding in either direction).
    for jid in range(1, model.model.njoints):
        name = model.model.names[jid]
        assert model.model.damping[model.model.idx_vs[jid]] == by_name[name].damping


@settings(max_examples=8, deadline=None)
@given(link=links(max_segments=6))
def test_random_specs_pass_yourdfpy_and_check_urdf(link: fc.FlexibleLink, tmp_path_factory) -> None:
    path = fc.write_urdf(link, tmp_path_factory.mktemp("u") / "r.urdf")
    assert yourdfpy.URDF.load(str(path)).validate()
    _check_urdf(path)


def test_total_mass_independent_of_n_and_layout(paper_beam: fc.Beam) -> None:
    expected = paper_beam.density * paper_beam.area * paper_beam.length + 0.2
    for layout in fc.LAYOUTS:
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
    with pytest.raises(fc.SpecError, match="mass"):
        fc.Body("base", mass=math.nan)
    with pytest.raises(fc.SpecError, match="stiffness"):
        fc.Joint("j", "a", "b", (0.0, 0.0, 0.0), "elastic", stiffness=-1.0)


def test_write_into_missing_folder_leaves_nothing(paper_beam: fc.Beam, tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        fc.write_urdf(fc.FlexibleLink(paper_beam, segments=3), tmp_path / "no" / "arm.urdf")
    assert list(tmp_path.iterdir()) == []


def test_segment_geometry(paper_beam: fc.Beam) -> None:
    # Straight chain: joint origins at x_i, tip at L, for both layouts.
    for layout in fc.LAYOUTS:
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
    folder = fc.urdf_write.template_dir()
    assert (folder / "chain.urdf.j2").is_file()
    if os.environ.get("CI"):
        # CI runs the tests against a non-editable install: the wheel must carry the templates.
        assert "site-packages" in str(folder), folder
