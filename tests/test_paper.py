"""The seed paper's worked example: its table, one test per erratum, and beam theory."""

from __future__ import annotations

import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import flexchain as fc
from flexchain import analytic, paper

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def report() -> paper.PaperReport:
    return paper.reproduce()


@pytest.fixture(scope="module")
def errata() -> dict[str, paper.Erratum]:
    return {e.key: e for e in paper.errata()}


def test_table_recomputed_with_the_papers_formulas(report: paper.PaperReport) -> None:
    flagged = {"row3", "row4", "row8", "row18", "row23", "row26", "row50"}
    for row in report.table:
        y, big_y, theta = row.printed
        if f"row{row.n}" in flagged:
            continue
        assert row.y == pytest.approx(y, abs=1.5e-4)
        assert row.Y == pytest.approx(big_y, abs=1.5e-4)
        # the paper's θ_n are computed from its own rounded Y_n
        own = math.degrees(math.atan(big_y / 10.0))
        assert theta == pytest.approx(own, abs=1.5e-4) or theta == pytest.approx(row.theta, abs=1.5e-4)
    assert report.paper_tip_mm == pytest.approx(62.5628, abs=5e-4)   # its total


def test_erratum_modulus(errata: dict) -> None:
    # 2e5 N/mm² is 200 GPa, not the stated 20 GPa.
    assert paper.PAPER["E_used_N_per_mm2"] * 1e6 == 200e9 != paper.PAPER["E_stated_GPa"] * 1e9
    assert "200 GPa" in errata["modulus"].corrected


def test_erratum_I_and_EI(errata: dict) -> None:
    i = 80 * 1**3 / 12
    assert i == pytest.approx(6.6667, abs=1e-4) and paper.PAPER["I_mm4"] < i
    ei = 2e5 * i
    assert ei == pytest.approx(1.3333e6, rel=1e-4)
    assert paper.PAPER["EI_N_mm2"] / ei == pytest.approx(9.99, abs=0.01)   # 10× too large
    assert fc.Beam.rectangular(0.5, 0.08, 0.001, 200e9, 7850.0).EI == pytest.approx(ei * 1e-6)
    assert {"I", "EI"} <= set(errata)


def test_erratum_load_and_consistent_reading(errata: dict) -> None:
    W, ei_paper = paper.PAPER["W"], paper.PAPER["EI_N_mm2"]
    assert W * 500**3 / (3 * ei_paper) == pytest.approx(62.56, abs=5e-3)   # the paper's
    ei = 200e9 * 0.08 * 0.001**3 / 12
    assert analytic.tip_load_deflection(2.0, 0.5, ei) == pytest.approx(0.0625, rel=1e-12)
    assert analytic.tip_load_deflection(0.2 * fc.STANDARD_GRAVITY, 0.5, ei) == pytest.approx(
        0.06129, abs=1e-5)
    assert {"load", "consistent_reading"} <= set(errata)


def test_erratum_method(errata: dict) -> None:
    # y_n = W(nl)³/3EI is not the beam's deflection curve except at the tip.
    W, ei = paper.PAPER["W"], paper.PAPER["EI_N_mm2"]
    x = np.arange(1, 51) * 10.0
    paper_y = W * x**3 / (3 * ei)
    beam_y = W * x**2 * (3 * 500 - x) / (6 * ei)
    assert paper_y[-1] == pytest.approx(beam_y[-1], rel=1e-12)
    assert np.all(paper_y[:-1] < beam_y[:-1])
    assert beam_y[24] == pytest.approx(19.55, abs=0.01) and paper_y[24] == pytest.approx(7.82, abs=0.01)
    assert "method" in errata


def test_erratum_theta_formula(errata: dict) -> None:
    y50 = paper.PAPER_TABLE[-1][2]
    assert math.degrees(math.atan(y50 / 10)) == pytest.approx(paper.PAPER_TABLE[-1][3], abs=1e-3)
    assert math.degrees(math.atan(y50)) == pytest.approx(74.8, abs=0.05)
    assert "theta_formula" in errata


def test_erratum_sum(report: paper.PaperReport, errata: dict) -> None:
    ys = [r.y for r in report.table]
    increments = np.diff(np.concatenate(([0.0], ys)))
    assert increments.sum() == pytest.approx(ys[-1], rel=1e-14)
    assert "sum" in errata


def test_erratum_equation_4(errata: dict) -> None:
    # Equation (3) to first order is I + [θ]×: its (3, 2) entry is +θ_x.
    th = np.array([1e-4, 2e-4, 3e-4])
    rot = pin.exp3(th)
    first_order = np.eye(3) + pin.skew(th)
    assert np.abs(rot - first_order).max() < 1e-7
    assert first_order[2, 1] == pytest.approx(+th[0])
    assert "equation_4" in errata


def test_errata_rotation(report: paper.PaperReport, errata: dict) -> None:
    printed = np.array(paper.PAPER["R_printed"])
    assert not np.allclose(printed.T @ printed, np.eye(3), atol=0.05)   # not a rotation
    assert math.hypot(0.337, 0.899) == pytest.approx(0.9601, abs=1e-4)
    # FK of the paper's chain with the relative angles: the tip turns by θ₅₀.
    assert math.degrees(pin.log3(report.rotation_fk)[1]) == pytest.approx(
        paper.PAPER_TABLE[-1][3], abs=1e-9)
    literal = math.degrees(math.atan2(report.rotation_literal[1, 0], report.rotation_literal[0, 0]))
    assert literal % 360 == pytest.approx(sum(r[3] for r in paper.PAPER_TABLE) % 360, abs=1e-6)
    assert {"rotation_label", "rotation_matrix"} <= set(errata)


@pytest.mark.parametrize("key, printed, corrected", [
    ("row3_y", 1.0130, 0.0135), ("row3_Y", 0.0090, 0.0095), ("row4_Y", 0.0190, 0.0185),
    ("row8_y", 0.262, 0.2563), ("row18_y", 2.9181, 2.9189), ("row23_theta", 3.9711, 4.3473),
    ("row26_theta", 5.5596, 5.5767), ("row50_Y", 3.6795, 3.6792)])
def test_table_errata(errata: dict, key: str, printed: float, corrected: float) -> None:
    e = errata[key]
    assert f"{printed:g}" in e.printed.replace("°", "").replace(" mm", "")
    assert f"{corrected:.4f}" in e.corrected


def test_every_erratum_is_documented(errata: dict) -> None:
    doc = (REPO / "docs" / "paper_errata.md").read_text(encoding="utf-8")
    documented = set(re.findall(r"\| `([a-zA-Z0-9_]+)` \|", doc))
    assert documented == set(errata)


def test_beam_theory_beside_the_paper(report: paper.PaperReport) -> None:
    assert report.consistent["tip_deflection"] == pytest.approx(0.0625, rel=1e-12)
    el = report.elastica["tip_deflection"]
    assert el == pytest.approx(0.061525, abs=2e-6)
    assert report.chain["hencky"]["tip_deflection"] == pytest.approx(el, rel=2e-4)
    assert report.chain["uniform"]["tip_deflection"] == pytest.approx(el * 1.0296, rel=2e-3)
    assert report.elastica["linear_error"] == pytest.approx(0.0159, abs=2e-4)
    # Equation (4) vs (3): the small-angle transform differs at second order in the tip angle.
    angle = report.elastica["tip_angle"]
    diff = np.abs(report.link_transform_exact - report.link_transform_small_angle)[:3, :3].max()
    assert diff == pytest.approx(1 - math.cos(angle), rel=1e-3)


def test_flexchain_paper_command() -> None:
    out = subprocess.run([sys.executable, "-m", "flexchain", "paper"], capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    text = out.stdout
    assert re.search(r"^\s+50\s+62\.5626\s+62\.5625\s+3\.6792\s+3\.6795\s+20\.1995\s+20\.2010",
                     text, re.M)
    assert "62.5000 mm" in text and "61.5246 mm" in text
    assert "table row 23" in text and "<- erratum" in text
