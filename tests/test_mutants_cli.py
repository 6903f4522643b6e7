"""CLI text output the mutation run of ``cli`` showed unchecked (docs/testing.md, "Mutation testing").

Each printed number is read back from the text and compared with the hand formulas of
tests/reference_beam.py or the independent planar chain of tests/reference_planar.py, never with
the CLI's own JSON. The CLI runs in-process.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

import reference_beam as rb
import reference_planar as rp
from flexchain.cli import main

E, RHO = 200e9, 7850.0
W, T, L, N, TIP = 0.03, 0.002, 0.4, 6, 0.05
EI = E * W * T**3 / 12


def _run(capsys, *args: object) -> str:
    assert main([str(a) for a in args]) == 0
    return capsys.readouterr().out


@pytest.fixture
def arm(tmp_path: Path, capsys) -> Path:
    target = tmp_path / "arm.urdf"
    _run(capsys, "generate", "--length", L, "--width", W, "--thickness", T, "--segments", N,
         "--tip-mass", TIP, "-o", target)
    return target


def _chain() -> rp.PlanarChain:
    return rp.straight_chain(L, EI, RHO * W * T, N, "hencky",
                             lambda m, l: rb.box_inertia(m, l, W, T)[1], TIP)


def _mm(line: str, before: str) -> float:
    """The number printed just before ``mm`` after the label ``before`` in ``line``."""
    return float(re.search(re.escape(before) + r"\s*([-+]?\d+\.\d+) mm", line).group(1))


def test_static_text_prints_the_load_and_link_frames(arm, capsys) -> None:
    # A 2 N dead load straight down on the horizontal strip, no gravity: the load is along -z,
    # perpendicular to the link, so the displacement along the load is the deflection.
    text = _run(capsys, "static", arm, "--tip-force", 0, 0, -2.0, "--no-gravity")
    lines = {ln.split("  ")[0]: ln for ln in text.splitlines()}
    chain = _chain()
    tip, _ = chain.tip(chain.solve(L, force=(0.0, 2.0)), L)   # (along the link, down), m
    theory = rb.tip_load_deflection(2.0, L, EI)
    # printed to 1e-4 mm: half a unit of the last digit is the tolerance
    along = lines["along the load"]
    assert _mm(along, "along the load") == pytest.approx(tip[1] * 1e3, abs=5e-5)
    assert _mm(along, "link end:") == pytest.approx(theory * 1e3, abs=5e-5)
    frame = lines["link frame"]
    assert _mm(frame, "deflection") == pytest.approx(tip[1] * 1e3, abs=5e-5)
    assert _mm(frame, "shortening") == pytest.approx((L - tip[0]) * 1e3, abs=5e-5)
    vec = re.search(r"link-end displacement \(([^)]*)\) m", frame).group(1)
    np.testing.assert_allclose([float(x) for x in vec.split(",")],
                               [tip[0] - L, 0.0, -tip[1]], rtol=1e-5, atol=1e-12)
    eb = next(ln for ln in text.splitlines() if ln.startswith("Euler-Bernoulli   deflection"))
    assert _mm(eb, "deflection") == pytest.approx(theory * 1e3, abs=5e-5)


def test_modes_text_numbers_its_rows_from_one(arm, capsys) -> None:
    text = _run(capsys, "modes", arm, "--count", 3)
    lines = text.splitlines()
    assert lines[0].split() == ["mode", "frequency", "(Hz)", "Euler-Bernoulli", "(Hz)", "modal",
                                "mass", "(kg)"]
    rows = [ln.split() for ln in lines if re.match(r"^\s+\d+\s", ln)]
    chain = _chain()
    w2 = scipy.linalg.eigh(np.diag(chain.stiffness_vector()), chain.mass_matrix(np.zeros(N)),
                           eigvals_only=True)
    ref = rb.cantilever_frequencies(L, EI, RHO * W * T, 3, tip_mass=TIP) / (2 * math.pi)
    assert [int(r[0]) for r in rows] == [1, 2, 3]
    for row, w, f_eb in zip(rows, np.sqrt(w2[:3]), ref):
        assert float(row[1]) == pytest.approx(w / (2 * math.pi), rel=1e-5)   # 6 digits printed
        assert float(row[2]) == pytest.approx(f_eb, rel=1e-5)


def test_modes_at_a_pose_are_springs_only(tmp_path: Path, capsys) -> None:
    # `modes --pose`: the robot held at its pose by the hub's motor, springs only (no gravity).
    # Tilting the clamped strip about its hub then changes nothing: the planar chain's
    # clamped frequencies, and the explicit step limit 2/ω_max of the chain with its hub joint
    # free (the explicit integrator's limit counts the driven joint as a degree of freedom).
    target = tmp_path / "hub.urdf"
    _run(capsys, "generate", "--length", L, "--width", W, "--thickness", T, "--segments", N,
         "--tip-mass", TIP, "--hub-inertia", 0.002, "--hub-axis", "y", "-o", target)
    data = json.loads(_run(capsys, "modes", target, "--count", 3, "--pose", "hub=0.5", "--json"))
    chain = _chain()
    w2 = scipy.linalg.eigh(np.diag(chain.stiffness_vector()), chain.mass_matrix(np.zeros(N)),
                           eigvals_only=True)
    np.testing.assert_allclose(data["frequencies_hz"], np.sqrt(w2[:3]) / (2 * math.pi), rtol=1e-9)
    free = rp.straight_chain(L, EI, RHO * W * T, N, "hencky",
                             lambda m, l: rb.box_inertia(m, l, W, T)[1], TIP, hub_inertia=0.002)
    w2 = scipy.linalg.eigh(np.diag(free.stiffness_vector()), free.mass_matrix(np.zeros(N + 1)),
                           eigvals_only=True)
    assert data["critical_time_step_s"] == pytest.approx(2 / math.sqrt(w2[-1]), rel=1e-9)
