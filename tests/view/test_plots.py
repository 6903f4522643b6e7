"""Plots show the model's numbers (checked on the plotted data), and are saved atomically."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import flexchain as fc
import reference_beam as rb
from conftest import require_module
from flexchain.view import plots

require_module("matplotlib", "plot")


@pytest.fixture
def arm(paper_beam: fc.Beam) -> fc.FlexModel:
    return fc.build(fc.FlexibleLink(paper_beam, segments=20, tip_mass=0.2))


def test_deflection_figure_data(arm: fc.FlexModel, tmp_path: Path) -> None:
    eq = arm.static_equilibrium(tip_force=(0, 0, -4.0), gravity=False)
    fig = plots.deflection_figure(arm, eq)
    chain, eb, el = fig.axes[0].get_lines()
    line = arm.centerline(eq.q)
    np.testing.assert_allclose(chain.get_xydata(), np.column_stack((line[:, 0], -line[:, 2])) * 1e3)
    x = eb.get_xdata() / 1e3
    ei = 200e9 * 0.08 * 0.001**3 / 12
    np.testing.assert_allclose(eb.get_ydata() / 1e3, rb.tip_load_curve(x, 4.0, 0.5, ei), rtol=1e-12)
    _, drop, _ = rb.elastica_tip(4.0, 0.5, ei)        # shooting, independent of analytic.py
    np.testing.assert_allclose(el.get_ydata()[-1] / 1e3, drop, rtol=1e-7)
    path = plots.save_figure(fig, tmp_path / "d.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert plots.save_figure(fig, tmp_path / "d.svg").read_text().lstrip().startswith("<?xml")


def test_convergence_figure_orders(paper_beam: fc.Beam) -> None:
    fig, data = plots.convergence_figure(paper_beam, segments=(5, 10, 20, 40))
    for key, order in data["orders"].items():
        assert 1.9 < order < 2.1, (key, order)
    tip_line = fig.axes[0].get_lines()[0]
    np.testing.assert_allclose(tip_line.get_ydata(), np.abs(data["tip_error"]))
    np.testing.assert_allclose(data["tip_error"], [-1 / (4 * n * n) for n in (5, 10, 20, 40)],
                               rtol=2e-2)
    assert "order 2.0" in fig.axes[0].get_title()


def test_modes_and_tip_figures(arm: fc.FlexModel) -> None:
    md = arm.modes(3)
    fig = plots.modes_figure(arm, md)
    for k, line in enumerate(fig.axes[0].get_lines()[:3]):
        np.testing.assert_allclose(line.get_ydata(), md.displacements[k][:, 2])
        assert f"{md.frequencies[k]:.4g} Hz" in line.get_label()
    traj = arm.simulate(0.2, dt=0.01, progress=False)
    fig = plots.tip_figure(traj)
    line = fig.axes[0].get_lines()[0]
    np.testing.assert_allclose(line.get_ydata(),
                               (traj.tip_positions[:, 2] - traj.tip_positions[0, 2]) * 1e3)
