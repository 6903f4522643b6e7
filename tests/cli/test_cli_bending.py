"""``flexchain generate --bending {planar,spatial} --axial``: the written URDF's joints.

The file is read with lxml (not flexchain's reader); joint counts, axes and spring stiffnesses
are compared with closed-form values for a circular steel rod: bending E·I/l, torsion G·J/l,
axial E·A/l, with I = πd⁴/64, J = πd⁴/32, A = πd²/4, G = E/(2(1+ν)) and l = L/N.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

import flexchain as fc
from flexchain.cli.main import main

L, D, E, NU, RHO = 0.5, 0.004, 200e9, 0.3, 7850.0


def _generate(tmp_path: Path, *flags: str, segments: int = 4) -> etree._Element:
    out = tmp_path / "link.urdf"
    assert main(["generate", "--section", "circular", "--length", str(L), "--diameter", str(D),
                 "--youngs-modulus", str(E), "--poisson-ratio", str(NU), "--density", str(RHO),
                 "--segments", str(segments), *flags, "-o", str(out)]) == 0
    return etree.parse(str(out)).getroot()


def _movable(root: etree._Element) -> list[tuple[str, str, np.ndarray, float]]:
    """(name, type, axis, springStiffness) of every non-fixed joint, in document order."""
    springs = {g.get("reference"): float(g.findtext("springStiffness"))
               for g in root.findall("gazebo") if g.find("springStiffness") is not None}
    out = []
    for j in root.findall("joint"):
        if j.get("type") == "fixed":
            continue
        axis = np.array([float(v) for v in j.find("axis").get("xyz").split()])
        out.append((j.get("name"), j.get("type"), axis, springs[j.get("name")]))
    return out


def _stiffness() -> dict[str, float]:
    l = L / 4
    inertia, polar, area = math.pi * D**4 / 64, math.pi * D**4 / 32, math.pi * D**2 / 4
    shear = E / (2 * (1 + NU))
    return {"bend": E * inertia / l, "torsion": shear * polar / l, "axial": E * area / l}


@pytest.mark.parametrize("axial", [False, True])
def test_spatial_link_writes_three_rotations_per_node(tmp_path: Path, axial: bool) -> None:
    joints = _movable(_generate(tmp_path, "--bending", "spatial", *(["--axial"] * axial)))
    per_node = 4 if axial else 3
    assert len(joints) == 4 * per_node
    k = _stiffness()
    for node in range(4):
        group = joints[node * per_node:(node + 1) * per_node]
        revolute = [g for g in group if g[1] == "revolute"]
        # one rotation about each of x (torsion), y and z (bending), in some order
        axes = sorted(tuple(np.abs(g[2]).round(12)) for g in revolute)
        assert axes == [(0.0, 0.0, 1.0), (0.0, 1.0, 0.0), (1.0, 0.0, 0.0)]
        for _, _, axis, stiff in revolute:
            ref = k["torsion"] if abs(axis[0]) == 1.0 else k["bend"]
            assert stiff == pytest.approx(ref, rel=1e-12)
        prismatic = [g for g in group if g[1] == "prismatic"]
        assert len(prismatic) == (1 if axial else 0)
        for _, _, axis, stiff in prismatic:
            np.testing.assert_array_equal(np.abs(axis), (1.0, 0.0, 0.0))
            assert stiff == pytest.approx(k["axial"], rel=1e-12)
    # the file loads: nv is every joint, all of them elastic
    fm = fc.load(tmp_path / "link.urdf")
    assert fm.nv == 4 * per_node and fm.elastic.all()


@pytest.mark.parametrize("plane,axis", [("vertical", (0.0, 1.0, 0.0)),
                                        ("lateral", (0.0, 0.0, 1.0))])
def test_planar_link_is_the_default_and_axial_adds_a_stretch(tmp_path: Path, plane: str,
                                                             axis: tuple[float, ...]) -> None:
    joints = _movable(_generate(tmp_path, "--plane", plane))
    assert [j[1] for j in joints] == ["revolute"] * 4
    for _, _, got, stiff in joints:
        np.testing.assert_array_equal(got, axis)
        assert stiff == pytest.approx(_stiffness()["bend"], rel=1e-12)
    joints = _movable(_generate(tmp_path, "--plane", plane, "--bending", "planar", "--axial"))
    assert [j[1] for j in joints] == ["revolute", "prismatic"] * 4


def test_bad_bending_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["generate", "--bending", "helical", "-o", "x.urdf"])
    assert exc.value.code == 2
    assert "--bending" in capsys.readouterr().err
