"""The chain's bodies away from the defaults: the cases mutation testing of ``chain`` found open.

References: the independent planar chain of ``tests/reference_planar.py`` and the textbook box
inertia of ``tests/reference_beam.py``; nothing here takes a number from flexchain's layout.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import flexchain as fc
import reference_beam as rb
import reference_planar as rp

L, W, T, E, RHO = 0.4, 0.03, 0.002, 200e9, 7850.0
TIP_INERTIA = (1e-5, 2e-5, 3e-5)                 # kg·m² about the tip's x, y, z


def _reference(plane: str, n: int, tip_mass: float, layout: str) -> rp.PlanarChain:
    axis = 1 if plane == "vertical" else 2
    return rp.straight_chain(L, 0.0, RHO * W * T, n, layout,
                             lambda m, l: rb.box_inertia(m, l, W, T)[axis], tip_mass,
                             tip_inertia=TIP_INERTIA[axis])


@pytest.mark.parametrize("plane", fc.PLANES)
@pytest.mark.parametrize("tip_mass", [0.0, 0.3])
@pytest.mark.parametrize("layout", fc.LAYOUTS)
def test_tip_inertia_with_or_without_a_tip_mass(plane, tip_mass, layout) -> None:
    # A payload given only by its inertia (no mass) still turns with the tip: the mass matrix at
    # a bent shape is the planar reference's with I_tip about the bending axis.
    link = fc.FlexibleLink(fc.Beam.rectangular(L, W, T, E, RHO), segments=4, plane=plane,
                           layout=layout, tip_mass=tip_mass, tip_inertia=TIP_INERTIA)
    model = fc.build(link)
    q = np.array([0.3, -0.2, 0.4, 0.1])
    m = pin.crba(model.model, model.model.createData(), q)
    m = np.triu(m) + np.triu(m, 1).T
    np.testing.assert_allclose(m, _reference(plane, 4, tip_mass, layout).mass_matrix(q),
                               rtol=1e-12, atol=1e-16)
