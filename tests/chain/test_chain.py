"""The chain's bodies, joints and springs, away from the defaults.

References: the independent planar chain of ``tests/reference_planar.py`` and the textbook box
inertia of ``tests/reference_beam.py``; nothing here takes a number from flexchain's layout.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg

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


@pytest.mark.parametrize("plane", fc.description.link.PLANES)
@pytest.mark.parametrize("tip_mass", [0.0, 0.3])
@pytest.mark.parametrize("layout", fc.description.link.LAYOUTS)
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
    chain = fc.chain.discretize(link)
    assert chain.name == "flexchain"                        # the documented robot name
    assert chain.tip_frame == "a_tip"
    assert chain.metadata() == {"tip_frame": "a_tip", "links": [link.metadata()]}
    arm = fc.Arm((fc.DrivenJoint("shoulder", "y"), fc.RigidLink("upper", 0.3, 1.2), link))
    arm_chain = fc.chain.arm.discretize_arm(arm)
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
    m, k = fc.chain.chain.planar_matrices(link)
    np.testing.assert_allclose(m, held.mass_matrix(np.zeros(4)), rtol=1e-12, atol=1e-16)
    np.testing.assert_allclose(np.diag(k), np.full(4, ei / (L / 4)), rtol=1e-12)
    m, k = fc.chain.chain.planar_matrices(link, hub=True)
    np.testing.assert_allclose(m, free.mass_matrix(np.zeros(5)), rtol=1e-12, atol=1e-16)
    np.testing.assert_allclose(k, np.diag(np.concatenate(([0.0], np.full(4, ei / (L / 4))))),
                               rtol=1e-12, atol=0)


@pytest.mark.parametrize("axis, diag", [("z", (0.5, 0.5, 1.0)), ("y", (0.5, 1.0, 0.5))])
def test_hub_body_is_a_thin_disc_about_its_axis(axis, diag) -> None:
    # The hub drum's inertia: j about its axis and j/2 about each diameter (a thin disc,
    # I_diameter = I_axis / 2), which matters once the link is mounted on a moving robot.
    j = 3e-3
    chain = fc.chain.discretize(fc.FlexibleLink(fc.Beam.rectangular(L, W, T, E, RHO), segments=2,
                                          hub=fc.Hub(inertia=j, axis=axis)))
    hub = next(b for b in chain.bodies if b.name == "hub_link")
    assert hub.inertia == pytest.approx(tuple(j * d for d in diag) + (0.0, 0.0, 0.0), rel=1e-15)


def test_spatial_nodes_alternate_their_joint_order_and_axial_adds_a_prismatic_spring() -> None:
    # Documented order (chain.node_joints): bending y, torsion x, bending z at odd nodes, the
    # reverse at even ones; axial=True adds the stretch joint last, k = E·A/l along x.
    n = 4
    link = fc.FlexibleLink(fc.Beam.rectangular(L, W, T, E, RHO), segments=n, bending="spatial",
                           axial=True)
    chain = fc.chain.discretize(link)
    elastic = chain.elastic_joints
    names = [j.name for j in elastic]
    assert names == ["j1_y", "j1_x", "j1_z", "j1_s", "j2_z", "j2_x", "j2_y", "j2_s",
                     "j3_y", "j3_x", "j3_z", "j3_s", "j4_z", "j4_x", "j4_y", "j4_s"]
    unit = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0), "s": (1.0, 0.0, 0.0)}
    assert [tuple(j.axis) for j in elastic] == [unit[name[-1]] for name in names]
    stretch = [j for j in elastic if j.name.endswith("_s")]
    assert all(j.kind == "prismatic" and (j.lower, j.upper) == (-L, L) for j in stretch)
    assert all(j.kind == "revolute" for j in elastic if not j.name.endswith("_s"))
    np.testing.assert_allclose([j.stiffness for j in stretch], E * W * T / (L / n), rtol=1e-12)
    bend_y = [j.stiffness for j in elastic if j.name.endswith("_y")]
    np.testing.assert_allclose(bend_y, E * W * T**3 / 12 / (L / n), rtol=1e-12)


def test_hub_joint_is_actuated_at_the_clamp() -> None:
    link = fc.FlexibleLink(fc.Beam.rectangular(L, W, T, E, RHO), segments=3,
                           hub=fc.Hub(inertia=2e-3, axis="z"))
    chain = fc.chain.discretize(link)
    hub = next(j for j in chain.joints if j.name == "hub")
    assert (hub.role, hub.parent, hub.child, tuple(hub.axis), tuple(hub.origin)) == (
        "actuated", "base", "hub_link", (0.0, 0.0, 1.0), (0.0, 0.0, 0.0))
    fixed = [(j.name, j.parent, j.child) for j in chain.joints if j.role == "fixed"]
    assert fixed == [("clamp_fixed", "hub_link", "clamp"), ("tip_fixed", "seg3", "tip")]
    line = fc.build(link).centerline(np.zeros(4))
    np.testing.assert_allclose(line[0], 0.0, atol=1e-15)
    np.testing.assert_allclose(line[-1], (L, 0.0, 0.0), atol=1e-15)


def test_piece_shapes_are_the_beam_they_stand_for() -> None:
    # The beam pieces' shapes are also their collision geometry: a box (piece length × width ×
    # thickness) or a cylinder along x (radius d/2), centred on the piece; the uniform layout's
    # zero-length clamp piece has none. A tapered beam's piece is drawn with the section at its
    # middle (every dimension linear in x).
    n = 4
    ell = L / n
    hencky = fc.chain.discretize(fc.FlexibleLink(fc.Beam.rectangular(L, W, T, E, RHO), segments=n))
    edges = [0.0] + [(i + 0.5) * ell for i in range(n)] + [L]
    pieces = [b for b in hencky.bodies if b.name == "clamp" or b.name.startswith("seg")]
    for body, a, b in zip(pieces, edges[:-1], edges[1:], strict=True):
        (vis,) = body.visuals
        assert (vis.shape, vis.collision, vis.material) == ("box", True, "flexchain_beam")
        assert vis.size == pytest.approx((b - a, W, T), rel=1e-12)
        assert vis.origin == pytest.approx(((b - a) / 2, 0.0, 0.0), rel=1e-12)
        assert body.length == pytest.approx(b - a, rel=1e-12)
    uniform = fc.chain.discretize(fc.FlexibleLink(fc.Beam.rectangular(L, W, T, E, RHO), segments=n,
                                            layout="uniform"))
    clamp = next(b for b in uniform.bodies if b.name == "clamp")
    assert (clamp.mass, clamp.visuals, clamp.length) == (0.0, (), 0.0)
    rod = fc.chain.discretize(fc.FlexibleLink(fc.Beam.circular(L, 0.01, E, RHO), segments=n,
                                        name_prefix="r_"))
    (vis,) = next(b for b in rod.bodies if b.name == "r_seg2").visuals
    assert (vis.shape, vis.size, vis.rpy) == ("cylinder", pytest.approx((0.005, ell)),
                                              pytest.approx((0.0, np.pi / 2, 0.0)))
    assert (vis.origin, vis.material, vis.collision) == (pytest.approx((ell / 2, 0.0, 0.0)),
                                                         "r_flexchain_beam", True)
    boxed = fc.chain.discretize(fc.FlexibleLink(fc.Beam.rectangular(L, W, T, E, RHO), segments=n,
                                          name_prefix="b_"))
    assert next(b for b in boxed.bodies if b.name == "b_seg1").visuals[0].material == (
        "b_flexchain_beam")
    taper = fc.TaperedBeam(L, fc.Rectangular(0.04, 0.006), fc.Rectangular(0.02, 0.002), E, RHO)
    chain = fc.chain.discretize(fc.FlexibleLink(taper, segments=n))
    (vis,) = next(b for b in chain.bodies if b.name == "seg2").visuals   # [1.5 l, 2.5 l]
    u = 2.0 * ell / L
    assert vis.size == pytest.approx((ell, 0.04 + (0.02 - 0.04) * u, 0.006 + (0.002 - 0.006) * u),
                                     rel=1e-12)


def test_append_link_with_another_spatial_order() -> None:
    # The order and alternation of a spatial node can be chosen (to measure the default): with
    # order (x, y, z), odd nodes are x, y, z and even ones z, y, x; alternate=False keeps x, y, z.
    from flexchain.chain.chain import append_link

    link = fc.FlexibleLink(fc.Beam.rectangular(L, W, T, E, RHO), segments=2, bending="spatial")
    for alternate, second in ((True, ["j2_z", "j2_y", "j2_x"]), (False, ["j2_x", "j2_y", "j2_z"])):
        bodies, joints = [fc.chain.Body("base")], []
        append_link(link, bodies, joints, "base", order=("x", "y", "z"), alternate=alternate)
        names = [j.name for j in joints if j.role == "elastic"]
        assert names == ["j1_x", "j1_y", "j1_z"] + second


@pytest.mark.parametrize("axis, rpy", [("z", (0.0, 0.0, 0.0)), ("y", (np.pi / 2, 0.0, 0.0))])
def test_hub_drum_is_drawn_along_its_axis_and_never_collides(axis, rpy) -> None:
    # A cylinder's axis is its local z: rpy turns it onto the hub axis (a roll of π/2 takes z
    # to −y). Drawing only: no collision geometry, the clamp material.
    chain = fc.chain.discretize(fc.FlexibleLink(fc.Beam.rectangular(L, W, T, E, RHO), segments=2,
                                          hub=fc.Hub(inertia=1e-3, axis=axis), name_prefix="h_"))
    (vis,) = next(b for b in chain.bodies if b.name == "h_hub_link").visuals
    assert (vis.shape, vis.collision, vis.material) == ("cylinder", False, "h_flexchain_clamp")
    assert vis.rpy == pytest.approx(rpy) and vis.origin == (0.0, 0.0, 0.0)


def test_tapered_link_with_a_payload() -> None:
    # The payload's drawn sphere takes the tip section of a tapered beam (section_at its end).
    taper = fc.TaperedBeam(L, fc.Rectangular(0.04, 0.006), fc.Rectangular(0.02, 0.002), E, RHO)
    chain = fc.chain.discretize(fc.FlexibleLink(taper, segments=3, tip_mass=0.2))
    tip = next(b for b in chain.bodies if b.name == "tip")
    assert tip.mass == 0.2 and tip.inertia == (0.0,) * 6
    (vis,) = tip.visuals
    assert (vis.shape, vis.collision, vis.material) == ("sphere", False, "flexchain_payload")
    # no payload: no inertial and nothing drawn
    bare = fc.chain.discretize(fc.FlexibleLink(taper, segments=3))
    assert next(b for b in bare.bodies if b.name == "tip") == fc.chain.Body("tip")


def test_spatial_damping_ratio_uses_the_weaker_bending_plane() -> None:
    # A strip on edge (width 2 mm along y, thickness 30 mm along z) bends most easily about z,
    # in the lateral plane: its stiffness-proportional damping β = 2ζ/ω₁ takes ω₁ of that plane
    # (the planar reference's clamped chain), whatever the link's nominal plane.
    n, w, t, zeta = 4, 0.002, 0.03, 0.02
    link = fc.FlexibleLink(fc.Beam.rectangular(L, w, t, E, RHO), segments=n, bending="spatial",
                           damping_ratio=zeta)
    lateral = rp.straight_chain(L, 0.0, RHO * w * t, n, "hencky",
                                lambda m, l: rb.box_inertia(m, l, w, t)[2])
    k = E * t * w**3 / 12 / (L / n)
    omega1 = math.sqrt(float(scipy.linalg.eigh(np.eye(n) * k, lateral.mass_matrix(np.zeros(n)),
                                               eigvals_only=True)[0]))
    beta = 2 * zeta / omega1
    for joint in fc.chain.discretize(link).elastic_joints:
        assert joint.damping == pytest.approx(beta * joint.stiffness, rel=1e-9)
