"""The meshcat view: a real browser renders the static HTML; the server's scene is read back."""

from __future__ import annotations

import base64
import re
import subprocess
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import flexchain as fc
from conftest import require_tool


@pytest.fixture
def paper_arm(paper_beam: fc.Beam) -> fc.FlexModel:
    return fc.build(fc.FlexibleLink(paper_beam, segments=20, tip_mass=0.2))


def _commands(html: str) -> list[dict]:
    """Decode the msgpack drawing commands embedded in meshcat's static HTML."""
    import umsgpack

    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def _screenshot(html: Path, png: Path, tmp_path: Path) -> np.ndarray:
    from PIL import Image

    exe = require_tool("chromium", "apt-get install chromium")
    cmd = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--use-angle=swiftshader",
           "--enable-unsafe-swiftshader", "--disable-background-networking",
           "--disable-component-update", "--disable-sync", "--no-first-run",
           f"--user-data-dir={tmp_path / 'chromium-profile'}", "--window-size=1000,700",
           "--virtual-time-budget=10000", f"--screenshot={png}", html.resolve().as_uri()]
    subprocess.run(cmd, capture_output=True, timeout=120, check=False)
    assert png.is_file(), "chromium wrote no screenshot"
    return np.asarray(Image.open(png).convert("RGB")).astype(int)


def test_static_html_renders_the_deformed_arm(paper_arm: fc.FlexModel, tmp_path: Path) -> None:
    eq = paper_arm.static_equilibrium(tip_force=(0, 0, -3.0))
    with fc.view.viewer.Viewer(paper_arm) as viewer:
        viewer.display(eq.q)
        html = viewer.save_html(tmp_path / "arm.html")
    img = _screenshot(html, tmp_path / "arm.png", tmp_path)
    h, w, _ = img.shape
    # meshcat's background is a vertical gradient: constant along each row. Whatever differs
    # from its row's median is drawn geometry.
    background = np.median(img, axis=1, keepdims=True)
    drawn = np.abs(img - background).sum(axis=2) > 40
    drawn[:40] = False                                   # meshcat's "Open Controls" bar
    fraction = drawn.mean()
    assert 0.003 < fraction < 0.3, fraction
    # The clamp is dark grey, the payload orange (the URDF's materials).
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    grey = drawn & (np.abs(r - g) < 16) & (np.abs(g - b) < 16) & (r < 110)
    orange = drawn & (r > 150) & (b < 110) & (r - b > 90)
    assert grey.sum() > 50 and orange.sum() > 30, (grey.sum(), orange.sum())
    clamp = np.argwhere(grey).mean(axis=0)               # (row, column)
    payload = np.argwhere(orange).mean(axis=0)
    assert payload[1] > clamp[1] + 0.2 * w               # the tip is to the right of the clamp
    assert payload[0] > clamp[0] + 0.04 * h              # and lower: the arm bends down
    cols = np.flatnonzero(drawn.any(axis=0))
    assert cols.min() <= clamp[1] and cols.max() >= payload[1]   # one arm from clamp to tip


def test_moment_colors_and_colorbar(paper_arm: fc.FlexModel, tmp_path: Path) -> None:
    eq = paper_arm.static_equilibrium(tip_force=(0, 0, -3.0), gravity=False)
    with fc.view.viewer.Viewer(paper_arm) as viewer:
        viewer.display(eq.q, color_by="moment", ghost=True, reference="both",
                       tip_force=(0, 0, -3.0))
        html = viewer.static_html()
    moments = np.abs(paper_arm.passive_torque(eq.q))
    assert 'id="flexchain-colorbar"' in html and f"{moments.max():.3g}" in html
    cmds = _commands(html)
    lines = {c["path"] for c in cmds if c["type"] == "set_object" and "overlays" in c["path"]}
    assert any("euler_bernoulli" in p for p in lines) and any("elastica" in p for p in lines)
    assert any("force" in p for p in lines)
    # The piece at the clamp carries the largest moment: it gets the colour map's top colour.
    colors = [c for c in cmds if c["type"] == "set_object" and "/arm/" in c["path"]
              and "seg1_0" in c["path"]]
    top = fc.view.viewer.moment_colors(np.array([moments.max()]), moments.max())[0]
    assert colors and colors[-1]["object"]["materials"][0]["color"] == fc.view.viewer._hex(top)


def test_server_scene_matches_forward_kinematics(paper_arm: fc.FlexModel) -> None:
    q = paper_arm.static_equilibrium(tip_force=(0, 0, -2.0)).q
    viewer = fc.view.viewer.Viewer(paper_arm)
    try:
        proc = viewer._proc
        assert proc is not None and proc.poll() is None
        viewer.display(q)
        cmds = _commands(viewer.meshcat.static_html())    # the scene as the server holds it
    finally:
        viewer.close()
    assert proc.poll() is not None                         # the server it started is gone
    transforms = {c["path"]: np.array(c["matrix"], dtype=float).reshape(4, 4).T
                  for c in cmds if c["type"] == "set_transform"}
    scene = transforms["/meshcat/flexchain"]
    tip = [p for p in transforms if p.startswith("/meshcat/flexchain/arm/") and "tip" in p]
    assert tip, sorted(transforms)[:10]
    world = scene @ transforms[tip[0]]
    expected = scene @ np.eye(4)
    expected[:3, 3] = scene[:3, :3] @ paper_arm.tip_position(q) + scene[:3, 3]
    np.testing.assert_allclose(world[:3, 3], expected[:3, 3], atol=1e-6)


def test_reusing_a_running_server(paper_arm: fc.FlexModel) -> None:
    owner = fc.view.viewer.Viewer(paper_arm)
    try:
        guest = fc.view.viewer.Viewer(paper_arm, zmq_url=owner.meshcat.window.zmq_url)
        assert guest._proc is None
        guest.display(paper_arm.neutral())
        guest.close()
        assert owner._proc.poll() is None                  # the guest did not stop it
    finally:
        owner.close()
    assert owner._proc.poll() is not None


def test_animation_is_kept_in_the_html(paper_arm: fc.FlexModel, tmp_path: Path) -> None:
    q0 = paper_arm.static_equilibrium(tip_force=(0, 0, -1.0)).q
    traj = paper_arm.simulate(0.5, dt=0.01, q0=q0, progress=False)
    with fc.view.viewer.Viewer(paper_arm) as viewer:
        frames = viewer.animate(traj, fps=20)
        html = viewer.static_html()
    assert frames == 11
    anims = [c for c in _commands(html) if c["type"] == "set_animation"]
    assert anims and len(anims[0]["animations"]) > 10


def test_model_view_shortcut_and_bad_options(paper_arm: fc.FlexModel) -> None:
    viewer = paper_arm.view()
    try:
        assert viewer.url.startswith("http://127.0.0.1")
        with pytest.raises(fc.FlexchainError, match="color_by"):
            viewer.display(color_by="stress")
        with pytest.raises(fc.FlexchainError, match="speed"):
            viewer.play(paper_arm.simulate(0.02, dt=0.01, progress=False), speed=0)
    finally:
        viewer.close()


def _tip_in_scene(cmds: list[dict]) -> np.ndarray:
    """The payload's position in the world frame, from the server's set_transform commands."""
    transforms = {c["path"]: np.array(c["matrix"], dtype=float).reshape(4, 4).T
                  for c in cmds if c["type"] == "set_transform"}
    scene = transforms["/meshcat/flexchain"]
    tip = [p for p in transforms if p.startswith("/meshcat/flexchain/arm/") and "tip" in p]
    return (scene @ transforms[tip[0]])[:3, 3] - scene[:3, 3]


def _run_forked(target, timeout: float = 60.0) -> object:
    """Run ``target()`` in a child made by multiprocessing's "fork"; its return value, or fail
    (the child is killed) when it does not finish within ``timeout`` s."""
    import multiprocessing as mp

    ctx = mp.get_context("fork")
    receive, send = ctx.Pipe(duplex=False)

    def child() -> None:
        try:
            send.send(("ok", target()))
        except BaseException as exc:            # noqa: BLE001 - reported to the parent
            send.send(("error", repr(exc)))

    proc = ctx.Process(target=child)
    proc.start()
    try:
        assert receive.poll(timeout), f"the forked child hung (no answer in {timeout:g} s)"
        status, value = receive.recv()
    finally:
        proc.join(5)
        if proc.is_alive():
            proc.kill()
            proc.join()
    assert status == "ok", value
    return value


def test_a_viewer_in_a_forked_child_after_one_in_the_parent(paper_arm: fc.FlexModel) -> None:
    """meshcat's sockets come from one zmq context made at import; it does not survive fork,
    so a child's viewer used to wait forever for the server's first reply."""
    q = paper_arm.static_equilibrium(tip_force=(0, 0, -2.0), gravity=False).q
    with fc.view.viewer.Viewer(paper_arm) as viewer:                 # uses meshcat's zmq in the parent
        viewer.display(paper_arm.neutral())

    def child() -> tuple[list[float], bool]:
        with fc.view.viewer.Viewer(paper_arm) as inner:
            inner.display(q)
            cmds = _commands(inner.meshcat.static_html())
            proc = inner._proc
        return _tip_in_scene(cmds).tolist(), proc.poll() is not None

    tip, stopped = _run_forked(child)
    np.testing.assert_allclose(tip, paper_arm.tip_position(q), atol=1e-6)
    assert stopped                                             # the child stopped its own server


def test_a_viewer_inherited_by_a_forked_child_draws_on_the_parents_server(
        paper_arm: fc.FlexModel) -> None:
    """The child's copy reconnects to the same server; closing it leaves the parent's server."""
    q = paper_arm.static_equilibrium(tip_force=(0, 0, -2.0), gravity=False).q
    viewer = fc.view.viewer.Viewer(paper_arm)
    try:
        viewer.display(paper_arm.neutral())

        def child() -> None:
            viewer.display(q)
            viewer.close()

        _run_forked(child)
        assert viewer._proc.poll() is None                     # still the parent's, still running
        tip = _tip_in_scene(_commands(viewer.meshcat.static_html()))
    finally:
        viewer.close()
    np.testing.assert_allclose(tip, paper_arm.tip_position(q), atol=1e-6)
