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
    # The paper's printed I and EI (its data) against w·t³/12 and E·I: truncated, and 10× off.
    i_mm4 = 80.0 * 1.0**3 / 12.0
    assert paper.PAPER["I_mm4"] < i_mm4 < paper.PAPER["I_mm4"] + 0.01
    assert paper.PAPER["EI_N_mm2"] / (paper.PAPER["E_used_N_per_mm2"] * i_mm4) == pytest.approx(
        9.99, abs=0.01)
    # The module's corrections state the right numbers, and the Beam computes the same E·I.
    assert f"{i_mm4:.4f} mm⁴" in errata["I"].corrected and "6.66" in errata["I"].printed
    assert "1.333e+06 N·mm²" in errata["EI"].corrected and "1.3333 N·m²" in errata["EI"].corrected
    beam = fc.Beam.rectangular(0.5, 0.08, 0.001, 200e9, 7850.0)
    assert beam.EI == pytest.approx(200e9 * 0.08 * 0.001**3 / 12, rel=1e-15)


def test_erratum_load_and_consistent_reading(errata: dict) -> None:
    W, ei_paper = paper.PAPER["W"], paper.PAPER["EI_N_mm2"]
    assert W * 500**3 / (3 * ei_paper) == pytest.approx(62.56, abs=5e-3)   # the paper's
    ei = 200e9 * 0.08 * 0.001**3 / 12
    assert analytic.tip_load_deflection(2.0, 0.5, ei) == pytest.approx(0.0625, rel=1e-12)
    assert analytic.tip_load_deflection(0.2 * fc.STANDARD_GRAVITY, 0.5, ei) == pytest.approx(
        0.06129, abs=1e-5)
    assert {"load", "consistent_reading"} <= set(errata)


def test_erratum_method(report: paper.PaperReport, errata: dict) -> None:
    # y_n = W(nl)³/3EI is not the beam's deflection curve except at the tip: the report's two
    # curves against the hand formulas (P = 2 N, EI = 4/3 N·m²).
    x, ei = report.curve["x"], 200e9 * 0.08 * 0.001**3 / 12
    beam_y = 2.0 * x**2 * (3 * 0.5 - x) / (6 * ei)
    np.testing.assert_allclose(report.curve["euler_bernoulli"], beam_y, rtol=1e-13, atol=1e-18)
    np.testing.assert_allclose(report.curve["paper_method"], 2.0 * x**3 / (3 * ei), rtol=1e-13)
    inner = slice(1, -1)
    assert np.all(report.curve["paper_method"][inner] < report.curve["euler_bernoulli"][inner])
    # with the paper's own W and EI, at n = 25: 7.82 mm (its table) against 19.55 mm (the beam)
    w, ei_p = paper.PAPER["W"], paper.PAPER["EI_N_mm2"]
    assert paper.PAPER_TABLE[24][1] == pytest.approx(w * 250.0**3 / (3 * ei_p), abs=1e-4)
    assert f"{w * 250.0**2 * (1500.0 - 250.0) / (6 * ei_p):.2f} mm" in errata["method"].check


def test_erratum_theta_formula(errata: dict) -> None:
    y50 = paper.PAPER_TABLE[-1][2]
    assert math.degrees(math.atan(y50 / 10)) == pytest.approx(paper.PAPER_TABLE[-1][3], abs=1e-3)
    assert math.degrees(math.atan(y50)) == pytest.approx(74.8, abs=0.05)
    assert "theta_formula" in errata


def test_erratum_sum(report: paper.PaperReport, errata: dict) -> None:
    # The paper's total (10) is the sum of its own printed increments Y_n (each rounded to
    # 5e-5 mm), and that is its single-formula y_50: the sum restates the answer, it checks
    # nothing. Checked on the paper's printed numbers, not on arithmetic identities.
    printed_increments = [row[2] for row in paper.PAPER_TABLE]
    assert sum(printed_increments) == pytest.approx(paper.PAPER["y_total_mm"],
                                                    abs=50 * 0.5e-4)
    assert report.paper_tip_mm == pytest.approx(paper.PAPER["y_total_mm"], abs=5e-4)
    # the recomputed table's Y_n are the increments of its y_n
    ys = np.array([r.y for r in report.table])
    np.testing.assert_allclose([r.Y for r in report.table], np.diff(ys, prepend=0.0), atol=1e-12)
    assert "telescopes" in errata["sum"].corrected


def test_erratum_equation_4(report: paper.PaperReport, errata: dict) -> None:
    # Equation (3) to first order is I + [θ]×, skew-symmetric: checked on the report's matrices.
    # The chain's link end turns about +y by θ (hand Rodrigues: R_y = [[c, 0, s], [0, 1, 0],
    # [−s, 0, c]]); its small-angle form has +θ above and −θ below the diagonal.
    theta = report.chain["hencky"]["tip_angle"]
    c, s_ = math.cos(theta), math.sin(theta)
    np.testing.assert_allclose(report.link_transform_exact[:3, :3],
                               [[c, 0, s_], [0, 1, 0], [-s_, 0, c]], atol=1e-12)
    small = report.link_transform_small_angle[:3, :3]
    np.testing.assert_allclose(small, [[1, 0, theta], [0, 1, 0], [-theta, 0, 1]], atol=1e-12)
    np.testing.assert_allclose(small - np.eye(3), -(small - np.eye(3)).T, atol=0)
    assert "−θ_x" in errata["equation_4"].printed and "+θ_x" in errata["equation_4"].corrected


def test_errata_rotation(report: paper.PaperReport, errata: dict) -> None:
    printed = np.array(paper.PAPER["R_printed"])
    assert not np.allclose(printed.T @ printed, np.eye(3), atol=0.05)   # not a rotation
    # its columns have length 0.9601, not 1 (on the recorded matrix, not on typed-in numbers)
    np.testing.assert_allclose(np.linalg.norm(printed[:2, :2], axis=0), 0.9601, atol=1e-4)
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


@pytest.mark.slow
def test_flexchain_paper_command() -> None:
    out = subprocess.run([sys.executable, "-m", "flexchain", "paper"], capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    text = out.stdout
    assert re.search(r"^\s+50\s+62\.5626\s+62\.5625\s+3\.6792\s+3\.6795\s+20\.1995\s+20\.2010",
                     text, re.M)
    assert "62.5000 mm" in text and "61.5246 mm" in text
    assert "table row 23" in text and "<- erratum" in text
