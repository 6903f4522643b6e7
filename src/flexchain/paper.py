"""The seed paper's worked example, reproduced and checked (Makwana & Nakiya, "An Application
of 2d Rigid Link Theory in Flexible Link Manipulator: Kinematics").

A 500 × 80 × 1 mm steel strip with a point load at the tip, discretized into 50 links of 10 mm.
The paper's own numbers are inconsistent (:func:`errata`): it states E = 20 GPa but uses
E = 2×10⁵ N/mm² (200 GPa), prints EI = 13.32×10⁶ N·mm² where E·I = 1.333×10⁶ N·mm², and uses a
load "W = 20 KN/m" for a 0.200 kg payload. Its 62.56 mm comes out of W = 20 N with the 10× too
large EI; the consistent reading, E = 200 GPa (EI = 1.3333 N·m²) with P = 2 N (≈ 0.2 kg × g),
gives PL³/3EI = 62.5 mm as well. This module recomputes the paper's table with the paper's own
formulas, lists every inconsistency, and sets beside it beam theory, the chain and the elastica.
Units: the paper's table is in mm and degrees; everything else here is SI.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TypedDict

import numpy as np
import pinocchio as pin

from flexchain import analytic
from flexchain.description.beam import Beam
from flexchain.description.link import FlexibleLink
from flexchain.flexmodel import build
from flexchain.units import STANDARD_GRAVITY

__all__ = ["PAPER_TABLE", "PAPER", "PaperRow", "Erratum", "PaperReport", "paper_table", "errata",
           "reproduce", "format_report"]

#: The paper's table as printed: (n, y_n mm, Y_n mm, θ_n deg).
PAPER_TABLE: tuple[tuple[int, float, float, float], ...] = (
    (1, 0.0005, 0.0005, 0.0028), (2, 0.0040, 0.0035, 0.0200), (3, 1.0130, 0.0090, 0.0515),
    (4, 0.0320, 0.0190, 0.1088), (5, 0.0625, 0.0305, 0.1747), (6, 0.1081, 0.0456, 0.2612),
    (7, 0.1716, 0.0635, 0.3638), (8, 0.262, 0.0846, 0.4847), (9, 0.3648, 0.1086, 0.6222),
    (10, 0.5005, 0.1357, 0.7774), (11, 0.6661, 0.1656, 0.9487), (12, 0.8648, 0.1987, 1.1383),
    (13, 1.0995, 0.2347, 1.3444), (14, 1.3733, 0.2738, 1.5683), (15, 1.6891, 0.3158, 1.8087),
    (16, 2.0500, 0.3609, 2.0669), (17, 2.4589, 0.40879, 2.3415), (18, 2.9181, 0.4600, 2.6337),
    (19, 3.4329, 0.5140, 2.9424), (20, 4.0040, 0.5711, 3.2686), (21, 4.6351, 0.6311, 3.6111),
    (22, 5.3293, 0.6942, 3.9711), (23, 6.0895, 0.7602, 3.9711), (24, 6.9189, 0.8294, 4.7412),
    (25, 7.8203, 0.9014, 5.1507), (26, 8.7967, 0.9764, 5.5596), (27, 9.8513, 1.0546, 6.0201),
    (28, 10.9869, 1.1356, 6.4787), (29, 12.2067, 1.2198, 6.9545), (30, 13.5135, 1.3068, 7.4452),
    (31, 14.9104, 1.3969, 7.9521), (32, 16.4004, 1.4900, 8.4747), (33, 17.9864, 1.5860, 9.0120),
    (34, 19.6716, 1.6852, 9.5656), (35, 21.4589, 1.7873, 10.1334), (36, 23.3513, 1.8924, 10.7159),
    (37, 25.3518, 2.0005, 11.3126), (38, 27.4634, 2.1116, 11.9234), (39, 29.6891, 2.2257, 12.5477),
    (40, 32.0320, 2.3429, 13.1859), (41, 34.4949, 2.4629, 13.8360), (42, 37.0810, 2.5861, 14.4995),
    (43, 39.7932, 2.7122, 15.1747), (44, 42.6346, 2.8414, 15.8619), (45, 45.6081, 2.9735, 16.5598),
    (46, 48.7167, 3.1086, 17.2683), (47, 51.9634, 3.2467, 17.9870), (48, 55.3513, 3.3879, 18.7158),
    (49, 58.8833, 3.5320, 19.4532), (50, 62.5625, 3.6795, 20.2010),
)

class _Printed(TypedDict):
    """The type of :data:`PAPER`: a number per key, the rotation matrix as rows."""

    length_mm: float
    width_mm: float
    thickness_mm: float
    links: int
    link_mm: float
    E_stated_GPa: float
    E_used_N_per_mm2: float
    payload_kg: float
    W: float
    I_mm4: float
    EI_N_mm2: float
    y_b_mm: float
    y_1_mm: float
    y_total_mm: float
    ansys_mm: float
    R_printed: tuple[tuple[float, float, float], ...]


#: The paper's other printed numbers (its units: mm, N, N/mm², degrees).
PAPER: _Printed = {
    "length_mm": 500.0, "width_mm": 80.0, "thickness_mm": 1.0, "links": 50, "link_mm": 10.0,
    "E_stated_GPa": 20.0, "E_used_N_per_mm2": 2e5, "payload_kg": 0.200, "W": 20.0,
    "I_mm4": 6.66, "EI_N_mm2": 13.32e6, "y_b_mm": 62.56, "y_1_mm": 0.0005,
    "y_total_mm": 62.5628, "ansys_mm": 62.563,
    "R_printed": ((0.337, -0.899, 0.0), (0.899, 0.337, 0.0), (0.0, 0.0, 1.0)),
}

#: Rounding allowance of the printed four-decimal values.
TABLE_TOLERANCE = 1.5e-4


@dataclass(frozen=True)
class PaperRow:
    """One row recomputed with the paper's formulas, beside the printed one (mm, deg)."""

    n: int
    y: float
    Y: float
    theta: float
    printed: tuple[float, float, float]


def paper_table() -> list[PaperRow]:
    """The table recomputed: y_n = W(n·l)³/(3EI), Y_n = y_n − y_{n−1}, θ_n = atan(Y_n/l) (deg).

    The paper prints "θ_n = tan⁻¹ Y_n"; its numbers are atan(Y_n/l) in degrees (l = 10 mm),
    computed from its own rounded Y_n. The paper's inputs are used: W = 20, EI = 13.32×10⁶.
    """
    w, ei, ell = PAPER["W"], PAPER["EI_N_mm2"], PAPER["link_mm"]
    rows = []
    prev = 0.0
    for n, y_p, big_y_p, th_p in PAPER_TABLE:
        y = w * (n * ell) ** 3 / (3.0 * ei)
        big_y = y - prev
        rows.append(PaperRow(n, y, big_y, math.degrees(math.atan(big_y / ell)),
                             (y_p, big_y_p, th_p)))
        prev = y
    return rows


@dataclass(frozen=True)
class Erratum:
    """An inconsistency in the paper: what it prints, the corrected value and how it was checked."""

    key: str
    what: str
    printed: str
    corrected: str
    check: str


def errata() -> list[Erratum]:
    """Every inconsistency found in the paper's numbers, each with its check."""
    e_used = PAPER["E_used_N_per_mm2"]
    i_true = PAPER["width_mm"] * PAPER["thickness_mm"] ** 3 / 12.0
    ei_true = e_used * i_true
    ei_si = ei_true * 1e-6      # N·m²
    out = [
        Erratum("modulus", "Young's modulus in the problem statement",
                f"{PAPER['E_stated_GPa']:g} GPa", "200 GPa (= 2×10⁵ N/mm², the value the "
                "solution uses; steel)", "E = 2×10⁵ N/mm² × 10⁶ mm²/m² = 2×10¹¹ Pa"),
        Erratum("I", "second moment of area w·t³/12", f"{PAPER['I_mm4']} mm⁴",
                f"{i_true:.4f} mm⁴ (truncated, not rounded)", "80 × 1³ / 12"),
        Erratum("EI", "flexural rigidity E·I", f"{PAPER['EI_N_mm2']:.4g} N·mm²",
                f"{ei_true:.4g} N·mm² = {ei_true * 1e-6:.4f} N·m² (10× smaller)",
                "2×10⁵ N/mm² × 6.667 mm⁴"),
        Erratum("load", "the tip load", "0.200 kg, then W = 20 KN/m, used as W = 20 (N)",
                f"P = 0.2 kg × g = {0.2 * STANDARD_GRAVITY:.4f} N (≈ 2 N); kN/m is a "
                "distributed-load unit", "W·L³/3EI with W = 20 N only gives 62.56 mm with the "
                "10× too large EI"),
        Erratum("consistent_reading", "which reading gives the 62.5 mm",
                "62.56 mm from W = 20 N, EI = 13.32×10⁶ N·mm²",
                f"P = 2 N, EI = {ei_si:.4f} N·m² gives PL³/3EI = "
                f"{analytic.tip_load_deflection(2.0, 0.5, ei_si) * 1e3:.4f} mm; "
                f"P = 0.2 kg × g gives "
                f"{analytic.tip_load_deflection(0.2 * STANDARD_GRAVITY, 0.5, ei_si) * 1e3:.2f} mm",
                "both errors (W 10× too large, EI 10× too large) cancel"),
        Erratum("method", "the link deflections y_n", "y_n = W(n·l)³/3EI, the tip deflection "
                "of a shorter cantilever of length n·l",
                "the deflection of point x = n·l of the loaded beam, y(x) = Px²(3L − x)/6EI; "
                "the two agree only at the tip (n = 50)",
                "Euler-Bernoulli curve; e.g. at n = 25 the paper has 7.82 mm, the beam "
                f"{_eb_mm(250.0):.2f} mm (with the paper's W and EI)"),
        Erratum("theta_formula", "the link angle formula", "θ_n = tan⁻¹ Y_n",
                "θ_n = tan⁻¹(Y_n / l) in degrees, l = 10 mm (what the table computes)",
                "row 50: tan⁻¹(3.6795/10) = 20.20°, while tan⁻¹ 3.6795 = 74.8°"),
        Erratum("sum", "the total deflection (10)", "y_total = Σ (y_n − y_{n−1}) = 62.5628 mm",
                "the sum telescopes to y_50: it restates the single-formula answer, it does not "
                "check it", "Σ_{n=1}^{50} (y_n − y_{n−1}) = y_50 − y_0"),
        Erratum("equation_4", "the small-angle link transform (4), row 3 column 2", "−θ_x",
                "+θ_x (cos(π/2 − θ_x) = sin θ_x in (3); a rotation's small-angle form is "
                "I + [θ]×, skew-symmetric)", "(4) must equal (3) to first order"),
        Erratum("rotation_label", "the composed rotation", "⁰R₁₀ after announcing ⁰R₅₀",
                "⁰R₅₀", "the text composes ⁰R₁ ¹R₂ … ⁴⁹R₅₀"),
        Erratum("rotation_matrix", "the printed rotation matrix",
                "[[0.337, −0.899], [0.899, 0.337]]", f"not a rotation: its columns have length "
                f"{math.hypot(0.337, 0.899):.4f}, not 1; composing the links' relative angles "
                f"gives R_z(θ₅₀) = R_z({PAPER_TABLE[-1][3]}°)", "RᵀR = I fails by 8 %"),
    ]
    out += _table_errata()
    return out


def _eb_mm(x_mm: float) -> float:
    w, ei, length = PAPER["W"], PAPER["EI_N_mm2"], PAPER["length_mm"]
    return w * x_mm**2 * (3.0 * length - x_mm) / (6.0 * ei)


def _table_errata() -> list[Erratum]:
    out = []
    ell = PAPER["link_mm"]
    for row in paper_table():
        y_p, big_y_p, th_p = row.printed
        if abs(y_p - row.y) > TABLE_TOLERANCE:
            out.append(Erratum(f"row{row.n}_y", f"table row {row.n}, y_n", f"{y_p} mm",
                               f"{row.y:.4f} mm", "W(n·l)³/3EI with the paper's W and EI"))
        if abs(big_y_p - row.Y) > TABLE_TOLERANCE:
            out.append(Erratum(f"row{row.n}_Y", f"table row {row.n}, Y_n", f"{big_y_p} mm",
                               f"{row.Y:.4f} mm", "y_n − y_{n−1}"))
        own = math.degrees(math.atan(big_y_p / ell))     # from the paper's own printed Y_n
        if abs(th_p - own) > TABLE_TOLERANCE and abs(th_p - row.theta) > TABLE_TOLERANCE:
            out.append(Erratum(f"row{row.n}_theta", f"table row {row.n}, θ_n", f"{th_p}°",
                               f"{own:.4f}° (from its own Y_n = {big_y_p})", "tan⁻¹(Y_n/l)"))
    return out


def _rot_z(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class PaperReport:
    """The example reproduced (m, rad unless a name says mm or deg)."""

    table: list[PaperRow]
    errata: list[Erratum]
    paper_tip_mm: float
    consistent: dict[str, float]
    chain: dict[str, dict[str, float]]
    elastica: dict[str, float]
    rotation_literal: np.ndarray
    rotation_fk: np.ndarray
    fk_tip_deflection_mm: float
    link_transform_exact: np.ndarray
    link_transform_small_angle: np.ndarray
    curve: dict[str, np.ndarray] = field(default_factory=dict)


def reproduce(segments: int = 50) -> PaperReport:
    """Recompute the example: the paper's method, then beam theory, the chain and the elastica.

    The consistent reading: E = 200 GPa, 500 × 80 × 1 mm (EI = 1.3333 N·m²), P = 2 N at the tip,
    no gravity (the paper ignores self-weight).
    """
    table = paper_table()
    beam = Beam.rectangular(length=0.5, width=0.08, thickness=0.001, youngs_modulus=200e9,
                            density=7850.0)
    length, ei, force = beam.length, beam.EI, 2.0
    linear = analytic.tip_load_deflection(force, length, ei)
    consistent = {"EI": ei, "P": force, "tip_deflection": linear,
                  "tip_slope": analytic.tip_load_slope(force, length, ei),
                  "tip_deflection_0.2kg_g": analytic.tip_load_deflection(
                      0.2 * STANDARD_GRAVITY, length, ei)}
    exact = analytic.elastica(length, ei, tip_force=(0.0, -force))
    elastica = {"tip_deflection": exact.vertical_deflection(),
                "shortening": exact.horizontal_shortening(length), "tip_angle": exact.tip_angle,
                "linear_error": linear / exact.vertical_deflection() - 1.0}
    chain: dict[str, dict[str, float]] = {}
    models = {}
    for layout in ("hencky", "uniform"):
        model = build(FlexibleLink(beam, segments=segments, layout=layout))
        eq = model.static_equilibrium(tip_force=(0.0, 0.0, -force), gravity=False)
        models[layout] = (model, eq)
        chain[layout] = {"tip_deflection": float(-eq.tip_displacement[2]),
                         "shortening": float(-eq.tip_displacement[0]),
                         "tip_angle": float(pin.log3(eq.tip_rotation)[1]),
                         "iterations": float(eq.iterations)}

    # The paper's composition ⁰R₅₀ = ⁰R₁ ¹R₂ … with its absolute link angles θ_n, literally:
    literal = np.eye(3)
    for _, _, _, th in PAPER_TABLE:
        literal = literal @ _rot_z(th)
    # Forward kinematics on the paper's own chain (uniform layout, 50 links of 10 mm), each joint
    # turned by the relative angle θ_n − θ_{n−1} so that link n lies at the paper's θ_n.
    paper_chain = build(FlexibleLink(beam, segments=50, layout="uniform"))
    angles = np.radians([row[3] for row in PAPER_TABLE])
    q = np.diff(np.concatenate(([0.0], angles)))
    pose = paper_chain.tip_pose(q)
    # Equation (3)/(4): the link's end transform from the chain's static solution.
    model, eq = models["hencky"]
    exact_t = model.tip_pose(eq.q).homogeneous
    theta = pin.log3(exact_t[:3, :3])
    small = np.eye(4)
    small[:3, :3] += pin.skew(theta)
    small[:3, 3] = exact_t[:3, 3]
    x = np.linspace(0.0, length, 51)
    curve = {"x": x, "euler_bernoulli": analytic.tip_load_curve(x, force, length, ei),
             "paper_method": force * x**3 / (3.0 * ei)}
    return PaperReport(table=table, errata=errata(), paper_tip_mm=table[-1].y,
                       consistent=consistent, chain=chain, elastica=elastica,
                       rotation_literal=literal, rotation_fk=pose.rotation.copy(),
                       fk_tip_deflection_mm=float(-pose.translation[2] * 1e3),
                       link_transform_exact=exact_t, link_transform_small_angle=small,
                       curve=curve)


def format_report(report: PaperReport) -> str:
    """The report as text (what ``flexchain paper`` prints)."""
    lines = ["The seed paper's worked example: 500 x 80 x 1 mm steel strip, 50 links of 10 mm",
             "",
             "Table recomputed with the paper's formulas (W = 20, EI = 13.32e6 N·mm², mm, deg):",
             f"{'n':>3} {'y_n':>9} {'printed':>9} {'Y_n':>8} {'printed':>9} {'θ_n':>8} "
             f"{'printed':>9}"]
    flagged = {e.key.split("_")[0] for e in report.errata if e.key.startswith("row")}
    for r in report.table:
        mark = "  <- erratum" if f"row{r.n}" in flagged else ""
        lines.append(f"{r.n:>3} {r.y:>9.4f} {r.printed[0]:>9.4f} {r.Y:>8.4f} {r.printed[1]:>9.4f} "
                     f"{r.theta:>8.4f} {r.printed[2]:>9.4f}{mark}")
    c, el = report.consistent, report.elastica
    lines += ["", f"paper's total: y_50 = {report.paper_tip_mm:.4f} mm (printed "
              f"{PAPER['y_total_mm']} mm)",
              "", "Consistent reading: E = 200 GPa, EI = 1.3333 N·m², P = 2 N, no gravity:",
              f"  Euler-Bernoulli PL³/3EI      {c['tip_deflection'] * 1e3:9.4f} mm, "
              f"tip slope PL²/2EI = {math.degrees(c['tip_slope']):.4f}°",
              f"  (P = 0.2 kg × g instead:     {c['tip_deflection_0.2kg_g'] * 1e3:9.4f} mm)",
              f"  elastica (exact)             {el['tip_deflection'] * 1e3:9.4f} mm, "
              f"tip angle {math.degrees(el['tip_angle']):.4f}°, shortening "
              f"{el['shortening'] * 1e3:.4f} mm; linear theory is "
              f"{100 * el['linear_error']:+.2f} % off"]
    lines += ["", "The deflection curve: the paper's y_n = W(n·l)³/3EI against the beam's "
              "y(x) = Px²(3L − x)/6EI and slope Px(2L − x)/2EI (P = 2 N, EI = 1.3333 N·m²):",
              f"  {'x (mm)':>7} {'paper (mm)':>11} {'beam (mm)':>10} {'slope (deg)':>12}"]
    length, ei, force = 0.5, c["EI"], c["P"]
    for x in np.linspace(0.1, 0.5, 5):
        lines.append(f"  {x * 1e3:>7.0f} {force * x**3 / (3 * ei) * 1e3:>11.4f} "
                     f"{analytic.tip_load_curve(x, force, length, ei) * 1e3:>10.4f} "
                     f"{math.degrees(force * x * (2 * length - x) / (2 * ei)):>12.4f}")
    for layout, res in report.chain.items():
        lines.append(f"  chain, {layout:<8} N = {len(report.table)}    "
                     f"{res['tip_deflection'] * 1e3:9.4f} mm, "
                     f"tip angle {math.degrees(res['tip_angle']):.4f}° "
                     f"({100 * (res['tip_deflection'] / el['tip_deflection'] - 1):+.3f} % "
                     "vs elastica)")
    literal = report.rotation_literal
    lines += ["", "Rotation composition ⁰R₅₀ = ⁰R₁ ¹R₂ … ⁴⁹R₅₀:",
              f"  paper's absolute angles composed literally: rotation by "
              f"{math.degrees(math.atan2(literal[1, 0], literal[0, 0])):.4f}° (mod 360)",
              f"  forward kinematics of the chain with relative angles: rotation by "
              f"{math.degrees(pin.log3(report.rotation_fk)[1]):.4f}° = θ₅₀, tip down "
              f"{report.fk_tip_deflection_mm:.4f} mm",
              f"  printed ⁰R₁₀ = {PAPER['R_printed'][0][:2]}, {PAPER['R_printed'][1][:2]} "
              "(not orthogonal)",
              "", "Link transform E (eq. 3) from the chain's static solution, exact vs small-angle "
              "(eq. 4):"]
    for name, mat in (("exact", report.link_transform_exact),
                      ("small-angle", report.link_transform_small_angle)):
        lines.append(f"  {name}:")
        lines += ["    " + " ".join(f"{v:+.6f}" for v in row) for row in mat[:3]]
    diff = np.abs(report.link_transform_exact - report.link_transform_small_angle)[:3, :3].max()
    lines += [f"  largest difference {diff:.2e} (second order in the tip angle)", "",
              f"Errata ({len(report.errata)}; docs/paper_errata.md):"]
    lines += [f"  - {e.what}: printed {e.printed}; corrected {e.corrected}" for e in report.errata]
    return "\n".join(lines)
