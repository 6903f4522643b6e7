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


def test_chain_name_and_metadata() -> None:
    link = fc.FlexibleLink(fc.Beam.rectangular(L, W, T, E, RHO), segments=3, name_prefix="a_")
    chain = fc.discretize(link)
    assert chain.name == "flexchain"                        # the documented robot name
    assert chain.tip_frame == "a_tip"
    assert chain.metadata() == {"tip_frame": "a_tip", "links": [link.metadata()]}
    arm = fc.Arm((fc.DrivenJoint("shoulder", "y"), fc.RigidLink("upper", 0.3, 1.2), link))
    arm_chain = fc.discretize_arm(arm)
    assert arm_chain.metadata() == {"tip_frame": arm_chain.tip_frame,
                                    "links": [link.metadata()], "arm": arm.metadata()}


def test_planar_matrices_hold_the_hub_unless_asked_and_put_no_spring_on_it() -> None:
    # A slewing link (hub about z, bending in the lateral plane): by default the hub is held
    # (N coordinates); hub=True adds it as coordinate 0, with its inertia and no spring.
    hub = 4e-3
    link = fc.FlexibleLink(fc.Beam.rectangular(L, W, T, E, RHO), segments=4, plane="lateral",
                           hub=fc.Hub(inertia=hub, axis="z"))
    ei = E * T * W**3 / 12
    held = rp.straight_chain(L, ei, RHO * W * T, 4, "hencky",
                             lambda m, l: rb.box_inertia(m, l, W, T)[2])
    free = rp.straight_chain(L, ei, RHO * W * T, 4, "hencky",
                             lambda m, l: rb.box_inertia(m, l, W, T)[2], hub_inertia=hub)
    m, k = fc.planar_matrices(link)
    np.testing.assert_allclose(m, held.mass_matrix(np.zeros(4)), rtol=1e-12, atol=1e-16)
    np.testing.assert_allclose(np.diag(k), np.full(4, ei / (L / 4)), rtol=1e-12)
    m, k = fc.planar_matrices(link, hub=True)
    np.testing.assert_allclose(m, free.mass_matrix(np.zeros(5)), rtol=1e-12, atol=1e-16)
    np.testing.assert_allclose(k, np.diag(np.concatenate(([0.0], np.full(4, ei / (L / 4))))),
                               rtol=1e-12, atol=0)
