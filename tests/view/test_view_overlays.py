"""The viewer's overlays checked on their geometry (read back from meshcat's drawing commands).

The beam-theory curve's tip is PL³/3EI (+ qL⁴/8EI with self-weight), the ghost sits on the
straight beam (piece centres computed by hand), and the force arrow points along the force and
ends at the tip.
"""

from __future__ import annotations

import base64
import re

import numpy as np
import pytest

import flexchain as fc
import reference_beam as rb

G = 9.80665


def _commands(html: str) -> list[dict]:
    import umsgpack

    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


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
