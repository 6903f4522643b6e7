"""The viewer's overlays checked on their geometry (read back from meshcat's drawing commands).

The beam-theory curve's tip is PL³/3EI (+ qL⁴/8EI with self-weight), the ghost sits on the
straight beam (piece centres computed by hand), and the force arrow points along the force and
ends at the tip. The self-weight and elastica curves are checked against beam theory
(``reference_beam``), the arrow's proportions by hand, and the refusals on their wording.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import flexchain as fc
from meshcat_scene import (colour_bytes, html_commands, scene_objects, scene_properties, scene_transforms,
                           strip_beam)
import reference_beam as rb

G = 9.80665


def _commands(html: str) -> list[dict]:
    return html_commands(html)


def _points(cmd: dict) -> np.ndarray:
    array = cmd["object"]["geometries"][0]["data"]["attributes"]["position"]["array"]
    return np.frombuffer(array.data, dtype=np.float32).reshape(-1, 3).astype(float)


def _scene(beam: fc.Beam, force, gravity: bool) -> tuple[fc.FlexModel, np.ndarray, dict, dict]:
    model = fc.build(fc.FlexibleLink(beam, segments=6, tip_mass=0.05))
    q = model.static_equilibrium(tip_force=force, gravity=gravity).q
    with fc.view.viewer.Viewer(model) as viewer:
        viewer.display(q, ghost=True, reference="euler-bernoulli", tip_force=force,
                       gravity=gravity)
        cmds = _commands(viewer.static_html())
    objects = {c["path"]: c for c in cmds if c["type"] == "set_object"}
    transforms = {c["path"]: np.array(c["matrix"], dtype=float).reshape(4, 4).T
                  for c in cmds if c["type"] == "set_transform"}
    return model, q, objects, transforms


@pytest.fixture(scope="module")
def beam() -> fc.Beam:
    return fc.Beam.rectangular(0.5, 0.08, 0.001, 200e9, 7850.0)


@pytest.fixture(scope="module")
def loaded(beam: fc.Beam):
    return _scene(beam, (0.0, 0.0, -1.5), False)


def test_beam_theory_curve_tip_is_pl3_over_3ei(beam: fc.Beam, loaded) -> None:
    _, _, objects, _ = loaded
    pts = _points(objects["/meshcat/flexchain/overlays/euler_bernoulli"])
    ei = 200e9 * 0.08 * 0.001**3 / 12
    assert pts[0] == pytest.approx([0.0, pts[0][1], 0.0], abs=1e-7)
    assert pts[-1][0] == pytest.approx(0.5, abs=1e-7)
    # float32 coordinates: 6e-8 relative
    assert -pts[-1][2] == pytest.approx(rb.tip_load_deflection(1.5, 0.5, ei), rel=1e-6)
    mid = np.argmin(np.abs(pts[:, 0] - 0.25))
    assert -pts[mid][2] == pytest.approx(rb.tip_load_curve(pts[mid][0], 1.5, 0.5, ei), rel=1e-5)
    assert np.all(pts[:, 1] == pts[0, 1]) and pts[0, 1] < 0       # drawn in front of the arm


def test_beam_theory_curve_with_self_weight(beam: fc.Beam) -> None:
    _, _, objects, _ = _scene(beam, (0.0, 0.0, -0.5), True)
    pts = _points(objects["/meshcat/flexchain/overlays/euler_bernoulli"])
    ei = beam.EI
    expected = (rb.tip_load_deflection(0.5 + 0.05 * G, 0.5, ei)
                + rb.uniform_load_deflection(7850.0 * 0.08 * 0.001 * G, 0.5, ei))
    assert -pts[-1][2] == pytest.approx(expected, rel=1e-6)


def test_ghost_is_the_straight_beam(loaded) -> None:
    model, q, _, transforms = loaded
    assert np.abs(q).max() > 0.01                                  # the arm itself is bent
    edges = np.concatenate(([0.0], (np.arange(1, 7) - 0.5) * 0.5 / 6, [0.5]))
    centres = {"clamp": 0.5 * (edges[0] + edges[1])}
    centres.update({f"seg{k}": 0.5 * (edges[k] + edges[k + 1]) for k in range(1, 7)})
    centres["tip"] = 0.5
    for name, x in centres.items():
        placement = transforms[f"/meshcat/flexchain/ghost/visuals/{name}_0"]
        np.testing.assert_allclose(placement[:3, 3], [x, 0.0, 0.0], atol=1e-12)
        if name != "tip":
            np.testing.assert_allclose(placement[:3, :3], np.eye(3), atol=1e-12)


def test_force_arrow_points_along_the_force_to_the_tip(loaded) -> None:
    model, q, objects, _ = loaded
    shaft = _points(objects["/meshcat/flexchain/overlays/force/shaft"])
    head = _points(objects["/meshcat/flexchain/overlays/force/head"])
    direction = (shaft[1] - shaft[0]) / np.linalg.norm(shaft[1] - shaft[0])
    np.testing.assert_allclose(direction, [0.0, 0.0, -1.0], atol=1e-6)
    tip = model.tip_position(q)
    np.testing.assert_allclose(head[0], tip, atol=1e-6)             # the cone's point
    assert np.dot(head[0] - shaft[1], direction) > 0                # the head beyond the shaft


def test_force_arrow_of_an_oblique_force(beam: fc.Beam) -> None:
    force = np.array([0.6, 0.0, 0.8])
    _, _, objects, _ = _scene(beam, tuple(force), False)
    shaft = _points(objects["/meshcat/flexchain/overlays/force/shaft"])
    direction = (shaft[1] - shaft[0]) / np.linalg.norm(shaft[1] - shaft[0])
    np.testing.assert_allclose(direction, force, atol=1e-6)


def test_no_single_link_theory_overlay_on_an_arm(beam: fc.Beam) -> None:
    """A flexible link carried by a driven joint is not a lone cantilever: no PL³/3EI curve."""
    arm = fc.Arm([fc.DrivenJoint("shoulder", axis="y"),
                  fc.FlexibleLink(beam, segments=4, tip_mass=0.05, name_prefix="fore_")])
    model = fc.build(arm)
    with fc.view.viewer.Viewer(model) as viewer:
        with pytest.warns(UserWarning, match="beam-theory overlays need a single clamped"):
            viewer.display(model.neutral(), reference="euler-bernoulli",
                           tip_force=(0.0, 0.0, -1.0), gravity=False)


# -- curves, arrows and the ghost against hand-made references ---------------------------------


E, RHO, L, WIDTH, THICK = 200e9, 7850.0, 0.5, 0.08, 0.001
EI = E * WIDTH * THICK**3 / 12                        # 1.333 N·m²


@pytest.fixture(scope="module")
def strip4() -> fc.FlexModel:
    return fc.build(fc.FlexibleLink(strip_beam(), segments=4, tip_mass=0.05))


# -- beam-theory overlays ----------------------------------------------------------------------------

OVERLAY = "/meshcat/flexchain/overlays"


def _overlays(model: fc.FlexModel, q, **options) -> dict[str, dict]:
    with fc.view.viewer.Viewer(model) as viewer:
        viewer.display(q, **options)
        return scene_objects(_commands(viewer.static_html()))


def _line_color_dominant(cmd: dict) -> int:
    """Index (0 r, 1 g, 2 b) of the line's strongest colour channel; the others under half."""
    rgb = colour_bytes(int(cmd["object"]["materials"][0]["color"]))
    top = int(np.argmax(rgb))
    assert rgb[top] > 150 and np.delete(rgb, top).max() < 0.5 * rgb[top], rgb
    return top


def _in_front(pts: np.ndarray, width: float) -> None:
    """Drawn in one plane just in front of the strip (y between −width and −width/2)."""
    assert np.all(pts[:, 1] == pts[0, 1]) and -width < pts[0, 1] < -0.5 * width, pts[0]


def test_self_weight_curve_when_no_tip_force_is_given(strip4: fc.FlexModel) -> None:
    """No tip force: the overlay is beam theory under self-weight and the payload's weight."""
    objects = _overlays(strip4, strip4.neutral(), reference="euler-bernoulli")
    pts = _points(objects[f"{OVERLAY}/euler_bernoulli"])
    w = RHO * WIDTH * THICK * G
    expected = rb.tip_load_curve(pts[:, 0], 0.05 * G, L, EI) + rb.uniform_load_curve(pts[:, 0], w, L, EI)
    np.testing.assert_allclose(-pts[:, 2], expected, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(pts[[0, -1], 0], [0.0, L], atol=1e-7)
    _in_front(pts, WIDTH)
    assert _line_color_dominant(objects[f"{OVERLAY}/euler_bernoulli"]) == 0        # red
    assert not any(p.startswith(f"{OVERLAY}/force") for p in objects)            # no tip force


def test_elastica_curve_ends_at_the_large_deflection_tip(strip4: fc.FlexModel) -> None:
    p = 2.0 * EI / L**2                                     # α = PL²/EI = 2: far from linear
    objects = _overlays(strip4, strip4.neutral(), reference="elastica", tip_force=(0, 0, -p),
                        gravity=False)
    assert f"{OVERLAY}/euler_bernoulli" not in objects
    pts = _points(objects[f"{OVERLAY}/elastica"])
    x_tip, v_tip, _ = rb.elastica_tip(p, L, EI)
    np.testing.assert_allclose(pts[-1, [0, 2]], [x_tip, -v_tip], atol=2e-6)   # float32 + bvp tol
    np.testing.assert_allclose(pts[0, [0, 2]], [0.0, 0.0], atol=1e-7)
    arc = np.linalg.norm(np.diff(pts[:, [0, 2]], axis=0), axis=1).sum()
    assert arc == pytest.approx(L, rel=1e-4)                # inextensible: the length is L
    _in_front(pts, WIDTH)
    assert _line_color_dominant(objects[f"{OVERLAY}/elastica"]) == 1               # green


def test_both_curves_with_a_small_load_agree_with_each_other(strip4: fc.FlexModel) -> None:
    p = 0.01 * EI / L**2                                    # α = 0.01: linear theory holds
    objects = _overlays(strip4, strip4.neutral(), reference="both", tip_force=(0, 0, -p),
                        gravity=False)
    eb = _points(objects[f"{OVERLAY}/euler_bernoulli"])
    el = _points(objects[f"{OVERLAY}/elastica"])
    assert -eb[-1, 2] == pytest.approx(rb.tip_load_deflection(p, L, EI), rel=1e-6)
    assert -el[-1, 2] == pytest.approx(rb.elastica_tip(p, L, EI)[1], rel=1e-4)
    assert el[-1, 2] == pytest.approx(eb[-1, 2], rel=0.01)


LIGHT = fc.Beam.rectangular(L, 0.01, THICK, E, RHO)          # w = 0.77 N/m: under 1 N/m


@pytest.mark.parametrize(("beam", "force", "gravity"), [
    (LIGHT, (0.0, 0.0, -0.2), True),                        # self-weight
    (strip_beam(), (0.3, 0.0, -1.0), False),                     # an axial component
    (strip_beam(), (0.0, 0.3, -1.0), False),                     # a lateral component
])
def test_elastica_overlay_is_refused_for_loads_it_does_not_solve(beam: fc.Beam, force,
                                                                 gravity: bool) -> None:
    model = fc.build(fc.FlexibleLink(beam, segments=3, tip_mass=0.01))
    with fc.view.viewer.Viewer(model) as viewer:
        with pytest.warns(UserWarning, match="elastica overlay needs a vertical tip load"):
            viewer.display(model.neutral(), reference="both", tip_force=force, gravity=gravity)
        objects = scene_objects(_commands(viewer.static_html()))
    assert f"{OVERLAY}/elastica" not in objects and f"{OVERLAY}/euler_bernoulli" in objects


@pytest.mark.parametrize("link", [
    fc.FlexibleLink(strip_beam(), segments=3, plane="lateral"),
    fc.FlexibleLink(strip_beam(), segments=3, hub=fc.Hub(inertia=0.01, axis="y")),
    fc.FlexibleLink(fc.SteppedBeam((fc.Beam.rectangular(0.25, 0.08, 0.002, E, RHO),
                                    fc.Beam.rectangular(0.25, 0.08, 0.001, E, RHO))), segments=4),
], ids=["lateral", "hub", "stepped"])
def test_theory_overlays_need_a_lone_clamped_uniform_vertical_link(link: fc.FlexibleLink) -> None:
    model = fc.build(link)
    with fc.view.viewer.Viewer(model) as viewer:
        with pytest.warns(UserWarning, match="beam-theory overlays need a single clamped"):
            viewer.display(model.neutral(), reference="both", tip_force=(0.0, 0.0, -1.0),
                           gravity=False)
        objects = scene_objects(_commands(viewer.static_html()))
    assert not any("euler_bernoulli" in p or "elastica" in p for p in objects)


def test_an_unknown_reference_is_refused_by_name(strip4: fc.FlexModel) -> None:
    with fc.view.viewer.Viewer(strip4) as viewer:
        with pytest.raises(fc.FlexchainError, match="reference = 'beam' is invalid"):
            viewer.display(reference="beam")


# -- the force arrow --------------------------------------------------------------------------------

@pytest.mark.parametrize("force", [(0.0, 0.0, -1.5), (2.0, 0.0, 0.0), (0.0, 3.0, 0.0),
                                   (1.2, 1.5, -1.6)])
def test_force_arrow_geometry(strip4: fc.FlexModel, force) -> None:
    """A shaft along the force ending in a cone at the tip: the arrow is a quarter of the arm's
    length (0.5 m), the cone 6 % long with a base of radius 35 % of that, 12 sides."""
    f = np.array(force)
    d = f / np.linalg.norm(f)
    q = strip4.static_equilibrium(tip_force=force, gravity=False).q
    objects = _overlays(strip4, q, tip_force=force, gravity=False)
    tip = strip4.tip_position(q)
    size, head, radius = L, 0.06 * L, 0.35 * 0.06 * L
    shaft = _points(objects[f"{OVERLAY}/force/shaft"])
    np.testing.assert_allclose(shaft, [tip - 0.25 * size * d, tip - head * d], atol=1e-6)
    cone = objects[f"{OVERLAY}/force/head"]["object"]["geometries"][0]["data"]
    assert cone["attributes"]["position"]["type"] == "Float32Array"
    assert cone["index"]["type"] == "Uint32Array"
    vertices = np.frombuffer(cone["attributes"]["position"]["array"].data,
                             dtype=np.float32).reshape(-1, 3)
    faces = np.frombuffer(cone["index"]["array"].data, dtype=np.uint32).reshape(-1, 3)
    base = tip - head * d
    np.testing.assert_allclose(vertices[:2], [tip, base], atol=1e-6)
    ring = vertices[2:].astype(float) - base
    assert len(ring) == 12
    np.testing.assert_allclose(np.linalg.norm(ring, axis=1), radius, rtol=1e-5)
    np.testing.assert_allclose(ring @ d, 0.0, atol=1e-7)                   # across the force
    cosines = [np.dot(ring[i], ring[(i + 1) % 12]) / radius**2 for i in range(12)]
    np.testing.assert_allclose(cosines, math.cos(math.pi / 6), atol=1e-5)  # 30° apart, in turn
    # 12 sides, each a face to the point and a face of the base; sides face outwards, base back
    assert len(faces) == 24
    edges_cone, edges_base = [], []
    for face in faces:
        a, b, c = vertices[face].astype(float)
        normal = np.cross(b - a, c - a)
        centre = (a + b + c) / 3 - base
        if 0 in face:
            edges_cone.append(frozenset(face) - {0})
            assert np.dot(normal, centre - (centre @ d) * d) > 0
        else:
            assert 1 in face
            edges_base.append(frozenset(face) - {1})
            assert np.dot(normal, d) < 0
    sides = {frozenset((2 + i, 2 + (i + 1) % 12)) for i in range(12)}
    assert set(edges_cone) == sides == set(edges_base) and len(edges_cone) == 12
    assert _line_color_dominant(objects[f"{OVERLAY}/force/shaft"]) == 0
    assert _line_color_dominant(objects[f"{OVERLAY}/force/head"]) == 0


def test_no_arrow_for_a_zero_force(strip4: fc.FlexModel) -> None:
    objects = _overlays(strip4, strip4.neutral(), tip_force=(0.0, 0.0, 0.0))
    assert not any(p.startswith(OVERLAY) for p in objects)


def test_ghost_of_a_link_on_a_hub_follows_the_hub_with_its_springs_at_rest() -> None:
    """The ghost is the unloaded arm in the same pose: the driven hub at its angle, every
    spring at rest, so the strip is straight and turned by the hub angle about y."""
    model = fc.build(fc.FlexibleLink(strip_beam(), segments=3, tip_mass=0.05,
                                     hub=fc.Hub(inertia=0.01, axis="y")))
    assert list(model.elastic) == [False, True, True, True]
    q = np.array([0.4, 0.1, -0.05, 0.2])
    c, s = math.cos(0.4), math.sin(0.4)
    turn = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])       # about +y
    edges = np.concatenate(([0.0], (np.arange(1, 4) - 0.5) * L / 3, [L]))
    with fc.view.viewer.Viewer(model) as viewer:
        viewer.display(q, ghost=True)
        on = _commands(viewer.static_html())
        viewer.display(q, ghost=False)
        off = _commands(viewer.static_html())
    transforms = scene_transforms(on)
    for k, name in enumerate(["clamp", "seg1", "seg2", "seg3"]):
        placement = transforms[f"/meshcat/flexchain/ghost/visuals/{name}_0"]
        centre = 0.5 * (edges[k] + edges[k + 1])
        np.testing.assert_allclose(placement[:3, 3], turn @ [centre, 0.0, 0.0], atol=1e-12)
        np.testing.assert_allclose(placement[:3, :3], turn, atol=1e-12)
    material = scene_objects(on)["/meshcat/flexchain/ghost/visuals/seg1_0"]["object"]["materials"][0]
    assert material["opacity"] == pytest.approx(0.25) and material["transparent"]
    assert scene_properties(on)[("/meshcat/flexchain/ghost", "visible")] is True
    assert scene_properties(off)[("/meshcat/flexchain/ghost", "visible")] is False


def test_overlay_refusals_spell_the_valid_choices(strip4: fc.FlexModel) -> None:
    """The refusal lists the values as they must be typed (lower case); the overlay warning
    says what it needs in full."""
    with fc.view.viewer.Viewer(strip4) as viewer:
        with pytest.raises(fc.FlexchainError) as info:
            viewer.display(reference="beam")
        assert str(info.value) == ("reference = 'beam' is invalid: expected 'none', "
                                   "'euler-bernoulli', 'elastica' or 'both'")
    lateral = fc.build(fc.FlexibleLink(strip_beam(), segments=3, plane="lateral"))
    with fc.view.viewer.Viewer(lateral) as viewer:
        with pytest.warns(UserWarning) as record:
            viewer.display(reference="both")
    assert [str(w.message) for w in record] == [
        "beam-theory overlays need a single clamped uniform link bending vertically"]
