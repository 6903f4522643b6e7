"""The exporters carry the model's gravity vector: MJCF's ``<option gravity>``, and MuJoCo's own
statics of the exported model under a tilted gravity agree with flexchain's.

MuJoCo is the independent reference: its equilibrium is root-solved on its own generalized
forces (springs ``qfrc_passive``, gravity in ``qfrc_bias``), sharing nothing with flexchain's
statics. URDF and SDFormat models hold no gravity (SDFormat only in a ``<world>``, which
flexchain's SDF does not write): nothing to check there.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from lxml import etree

import flexchain as fc
import mujoco_reference
from conftest import require_module
from flexchain.errors import ExportError
from flexchain.export import mjcf_spec, to_mjcf

TILTED = (1.5, -4.0, -8.5)           # m/s², off every axis (|g| = 9.51)


@pytest.fixture
def mujoco() -> Any:
    return require_module("mujoco", "mujoco")


def _rod(**kw: Any) -> fc.FlexibleLink:
    return fc.FlexibleLink(fc.Beam.circular(0.5, 0.006, 70e9, 2700.0), segments=8,
                           bending="spatial", tip_mass=0.1, **kw)


def _option_gravity(text: str) -> np.ndarray:
    return np.array(etree.fromstring(text.encode()).find("option").get("gravity").split(),
                    dtype=float)


def test_mjcf_option_gravity_is_the_sources() -> None:
    link = _rod()
    assert np.array_equal(_option_gravity(to_mjcf(link)), (0.0, 0.0, -9.80665))
    assert np.array_equal(_option_gravity(to_mjcf(_rod(gravity=TILTED))), TILTED)
    assert np.array_equal(_option_gravity(to_mjcf(fc.build(link, gravity=TILTED))), TILTED)
    assert np.array_equal(_option_gravity(to_mjcf(link, gravity=(0.0, 0.0, -1.62))),
                          (0.0, 0.0, -1.62))
    assert np.array_equal(_option_gravity(to_mjcf(fc.build(link, gravity=TILTED),
                                                  gravity=False)), np.zeros(3))


@pytest.mark.parametrize("bad", [(0.0, 9.8), (0.0, 0.0, float("nan")), "down", None])
def test_a_bad_mjcf_gravity_names_the_value_and_the_range(bad: Any) -> None:
    with pytest.raises(ExportError, match=r"gravity = .* a finite 3-vector .*True / False"):
        to_mjcf(_rod(), gravity=bad)


def test_mujoco_statics_under_a_tilted_gravity_agree(mujoco: Any) -> None:
    # A spatial rod under its weight along TILTED: it bends both ways (and its axial weight
    # share loads it along the beam). MuJoCo's spatial nodes carry MIN_MASS intermediate bodies,
    # whose weight the comparison's bound covers (measured 5e-11 of the deflection).
    model = fc.build(_rod(), gravity=TILTED)
    spec = mjcf_spec(model)
    assert np.array_equal(spec.option.gravity, TILTED)
    m = spec.compile()
    d = mujoco.MjData(m)
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tip")
    assert site >= 0
    mujoco.mj_forward(m, d)
    straight = d.site_xpos[site].copy()
    _, worst, mj_tip = mujoco_reference.equilibrium(mujoco, m, site, tol=1e-13)
    assert worst < 1e-10
    eq = model.static_equilibrium()
    deflection = mj_tip - straight
    assert abs(deflection[1]) > 1e-3 and abs(deflection[2]) > 1e-3     # both ways: mm
    # the default-gravity export tests' bound (0.05 % of the deflection)
    assert np.linalg.norm(mj_tip - eq.tip_position) <= 5e-4 * np.linalg.norm(deflection)
