"""The meshcat view: a real browser renders the static HTML; the server's scene is read back.

What the viewer draws is read back from the meshcat server (``static_html`` holds the server's
scene as msgpack drawing commands) and compared with numbers computed here by hand: the moment
colours by linear interpolation between the five viridis anchors (themselves checked against
matplotlib's viridis), the spring moments as k·q with k = EI·N/L, the URDF's own material
colours, the side camera's framing, and the frames of an animation at the trajectory's own
samples. A fake clock (no real time) checks the live playback's schedule.
"""

from __future__ import annotations

import math
import re
import subprocess
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from lxml import etree

import flexchain as fc
from meshcat_scene import (colour_bytes, html_commands, scene_objects, scene_properties, scene_transforms,
                           strip_beam)
from conftest import require_module, require_tool


@pytest.fixture
def paper_arm(paper_beam: fc.Beam) -> fc.FlexModel:
    return fc.build(fc.FlexibleLink(paper_beam, segments=20, tip_mass=0.2))


def _commands(html: str) -> list[dict]:
    """Decode the msgpack drawing commands embedded in meshcat's static HTML (shared mesh
    files put back in place)."""
    return html_commands(html)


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


@pytest.mark.slow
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


# -- colours, server address, motion, camera and meshes against hand-made references -----------


G = 9.80665
OVERLAY = "/meshcat/flexchain/overlays"
E, RHO, L, WIDTH, THICK = 200e9, 7850.0, 0.5, 0.08, 0.001
EI = E * WIDTH * THICK**3 / 12                        # 1.333 N·m²
#: The five anchors of the moment colour map: viridis at 0, 1/4, 1/2, 3/4, 1 (3 decimals).
ANCHORS = np.array([[0.267, 0.005, 0.329], [0.229, 0.322, 0.546], [0.128, 0.567, 0.551],
                    [0.369, 0.789, 0.383], [0.993, 0.906, 0.144]])


def _points(cmd: dict) -> np.ndarray:
    array = cmd["object"]["geometries"][0]["data"]["attributes"]["position"]["array"]
    return np.frombuffer(array.data, dtype=np.float32).reshape(-1, 3).astype(float)


@pytest.fixture(scope="module")
def strip4() -> fc.FlexModel:
    return fc.build(fc.FlexibleLink(strip_beam(), segments=4, tip_mass=0.05))


def _color(cmd: dict) -> int:
    return int(cmd["object"]["materials"][0]["color"])


# -- hand-made references ---------------------------------------------------------------------------

def _viridis5(t: float) -> np.ndarray:
    """Linear interpolation between the five anchors, t in [0, 1]."""
    s = 4.0 * t
    i = min(int(math.floor(s)), 3)
    return ANCHORS[i] + (s - i) * (ANCHORS[i + 1] - ANCHORS[i])


def _hex_of(rgb) -> int:
    """0xRRGGBB of an RGB triple in 0..1, each channel rounded to the nearest of 0..255."""
    return int("".join(f"{round(255 * float(c)):02x}" for c in rgb), 16)


def _urdf_colors(text: str) -> dict[str, np.ndarray]:
    """The RGB colour (0..255) of each link's visual, from the URDF's <material> definitions
    (Pinocchio's viewer truncates 255·c where flexchain rounds: compare within one unit)."""
    root = etree.fromstring(text.encode())
    rgba = {m.get("name"): [float(v) for v in m.find("color").get("rgba").split()]
            for m in root.findall("material")}
    out = {}
    for link in root.findall("link"):
        for visual in link.findall("visual"):
            name = visual.find("material").get("name")
            out[link.get("name")] = 255 * np.array(rgba[name][:3])
    return out


# -- the colour map --------------------------------------------------------------------------------

def test_colormap_anchors_are_viridis() -> None:
    cm = require_module("matplotlib", "plot").colormaps["viridis"]
    for t, anchor in zip((0.0, 0.25, 0.5, 0.75, 1.0), ANCHORS):
        np.testing.assert_allclose(cm(t)[:3], anchor, atol=1e-3)
    np.testing.assert_allclose(np.array(fc.view.viewer.COLORMAP), ANCHORS, atol=0)


@pytest.mark.parametrize("vmax", [None, 2.0, 0.8])
def test_moment_colors_interpolate_between_the_anchors(vmax: float | None) -> None:
    values = np.array([0.0, -0.1, 0.25, 0.4, -0.5, 0.6, 0.75, 0.9, -1.0, 1.5, 3.0])
    top = 3.0 if vmax is None else vmax
    expected = np.array([_viridis5(min(abs(v) / top, 1.0)) for v in values])
    np.testing.assert_allclose(fc.view.viewer.moment_colors(values, vmax), expected, atol=1e-12)


def test_moment_colors_of_no_moment_are_the_first_anchor() -> None:
    np.testing.assert_allclose(fc.view.viewer.moment_colors(np.zeros(3)), np.tile(ANCHORS[0], (3, 1)),
                               atol=0)
    np.testing.assert_allclose(fc.view.viewer.moment_colors([0, 1, 2]),
                               [ANCHORS[0], _viridis5(0.5), ANCHORS[4]], atol=1e-12)


# -- pieces coloured by the moment in their root spring ----------------------------------------------

#: Joint angles (rad) of the 4 springs; k = EI·N/L = 10.667 N·m/rad, so the moments are
#: 0.32, -0.16, 0.08, 0 N·m: t = 1, 1/2, 1/4, 0 on the colour map.
Q4 = np.array([0.03, -0.015, 0.0075, 0.0])


def test_pieces_are_coloured_by_their_spring_moment(strip4: fc.FlexModel) -> None:
    k = EI * 4 / L
    moments = k * Q4
    with fc.view.viewer.Viewer(strip4) as viewer:
        viewer.display(Q4, color_by="moment")
        coloured = _commands(viewer.static_html())
        viewer.display(Q4)                                     # back to the URDF's colours
        plain = _commands(viewer.static_html())
        plain_html = viewer.static_html()
    urdf = _urdf_colors(strip4.info.text)
    objects = scene_objects(coloured)
    for i in range(4):
        cmd = objects[f"/meshcat/flexchain/arm/visuals/seg{i + 1}_0"]
        assert _color(cmd) == _hex_of(_viridis5(abs(moments[i]) / abs(moments).max())), i
        assert cmd["object"]["materials"][0]["opacity"] == 1.0
    for name in ("base", "clamp", "tip"):                   # no spring at their root: URDF colour
        shown = colour_bytes(_color(objects[f"/meshcat/flexchain/arm/visuals/{name}_0"]))
        assert np.abs(shown - urdf[name]).max() <= 1.0, name
    objects = scene_objects(plain)
    for name in ("base", "clamp", "seg1", "seg2", "seg3", "seg4", "tip"):
        shown = colour_bytes(_color(objects[f"/meshcat/flexchain/arm/visuals/{name}_0"]))
        assert np.abs(shown - urdf[name]).max() <= 1.0, name
    assert "flexchain-colorbar" not in plain_html


def _colorbar(html: str) -> tuple[list[str], list[tuple[tuple[int, int, int], str]]]:
    bar = re.search(r'<div id="flexchain-colorbar".*?</div></div>', html, re.S)
    assert bar is not None
    labels = re.findall(r"<span>([^<]*)</span>", bar.group(0))
    stops = re.findall(r"rgb\((\d+),(\d+),(\d+)\) (\d+)%", bar.group(0))
    return labels, [((int(r), int(g), int(b)), p) for r, g, b, p in stops]


def test_colorbar_labels_and_stops(strip4: fc.FlexModel) -> None:
    with fc.view.viewer.Viewer(strip4) as viewer:
        viewer.display(Q4, color_by="moment")
        html = viewer.static_html()
    assert html.index('id="flexchain-colorbar"') < html.index("</body>")
    assert html.count('id="flexchain-colorbar"') == 1
    labels, stops = _colorbar(html)
    assert labels == ["0", "0.16", "0.32"]                      # 0, vmax/2, vmax in N·m
    assert [p for _, p in stops] == ["0", "25", "50", "75", "100"]
    stop = r"rgb\(\d+,\d+,\d+\) \d+%"
    assert re.search(rf"background:linear-gradient\(to right, {stop}(, {stop}){{4}}\)", html)
    for (rgb, _), anchor in zip(stops, ANCHORS):
        assert np.abs(np.array(rgb) - 255 * anchor).max() <= 1.0, (rgb, anchor)
    assert "bending moment" in html


def test_unloaded_pieces_all_take_the_first_colour(strip4: fc.FlexModel) -> None:
    with fc.view.viewer.Viewer(strip4) as viewer:
        viewer.display(strip4.neutral(), color_by="moment")
        html = viewer.static_html()
    objects = scene_objects(_commands(html))
    for i in range(1, 5):
        assert _color(objects[f"/meshcat/flexchain/arm/visuals/seg{i}_0"]) == 0x440154
    assert _colorbar(html)[0] == ["0", "0", "0"]


# -- the server address --------------------------------------------------------------------------

@pytest.mark.parametrize("url", [6000, None, "localhost:6000", "tcp://127.0.0.1", "ipc://",
                                 "http://127.0.0.1:7000"])
def test_a_malformed_server_address_is_refused_by_name(url) -> None:
    with pytest.raises(fc.errors.SpecError) as info:
        fc.view.viewer.check_zmq_url(url)
    assert info.value.field == "zmq_url" and info.value.value == url
    assert "tcp://HOST:PORT" in info.value.valid
    assert str(info.value).startswith(f"zmq_url = {url!r} is invalid")


@pytest.mark.parametrize("port", [0, 65536, 99999])
def test_a_port_out_of_range_is_refused_by_name(port: int) -> None:
    url = f"tcp://127.0.0.1:{port}"
    with pytest.raises(fc.errors.SpecError) as info:
        fc.view.viewer.check_zmq_url(url, timeout=0.2)
    assert info.value.field == "zmq_url" and info.value.value == url
    assert "1..65535" in info.value.valid


@pytest.mark.parametrize("port", [1, 65535])
def test_the_ends_of_the_port_range_are_tried(port: int) -> None:
    """Ports 1 and 65535 are valid: nobody answers there, which is a connection error."""
    url = f"tcp://127.0.0.1:{port}"
    with pytest.raises(fc.errors.ViewerConnectionError) as info:
        fc.view.viewer.check_zmq_url(url, timeout=0.2)
    assert repr(url) in str(info.value) and "0.2 s" in str(info.value)


def test_an_address_zmq_rejects_is_a_spec_error() -> None:
    with pytest.raises(fc.errors.SpecError) as info:
        fc.view.viewer.check_zmq_url("tcp://-:5000", timeout=0.2)
    assert info.value.field == "zmq_url" and info.value.value == "tcp://-:5000"
    assert "zmq accepts" in info.value.valid


# -- motion ------------------------------------------------------------------------------------------

def _trajectory(n: int = 11, dt: float = 0.02, t0: float = 0.1, nv: int = 3) -> fc.Trajectory:
    times = t0 + dt * np.arange(n)
    k = np.arange(n)[:, None]
    q = 0.01 * k * np.array([1.0, 2.0, -1.0][:nv]) + 0.002 * k**2 * np.array([0.0, -1.0, 1.0][:nv])
    return fc.Trajectory(times=times, q=q, v=np.zeros_like(q), tip_positions=np.zeros((n, 3)))


class _FakeClock:
    """A stand-in for the ``time`` module: its clock moves only when something sleeps."""

    def __init__(self) -> None:
        self.now = 1000.0
        self.sleeps: list[float] = []

    def perf_counter(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.sleeps.append(seconds)
        self.now += seconds


@pytest.fixture(scope="module")
def rod3() -> fc.FlexModel:
    return fc.build(fc.FlexibleLink(fc.Beam.circular(L, 0.004, E, RHO), segments=3,
                                    tip_mass=0.05))


@pytest.mark.parametrize("speed", [0.5, None, 4.0])
def test_play_shows_each_sample_on_schedule_and_ends_on_the_last(
        rod3: fc.FlexModel, monkeypatch: pytest.MonkeyPatch, speed: float | None) -> None:
    """speed None: the default, real time."""
    traj = _trajectory()
    clock = _FakeClock()
    with fc.view.viewer.Viewer(rod3) as viewer:
        monkeypatch.setattr(fc.view.viewer, "time", clock)
        viewer.play(traj) if speed is None else viewer.play(traj, speed=speed)
        speed = speed or 1.0
        monkeypatch.undo()
        played = scene_transforms(_commands(viewer.static_html()))
        viewer.display(traj.q[-1])                       # Pinocchio's own drawing of the last q
        last = scene_transforms(_commands(viewer.static_html()))
    # one sleep before each sample after the first, of the sample spacing over the speed
    np.testing.assert_allclose(clock.sleeps, np.full(10, 0.02 / speed), rtol=1e-9)
    for path, matrix in last.items():
        if "/arm/visuals/" in path:
            np.testing.assert_allclose(played[path], matrix, atol=1e-12)


@pytest.mark.parametrize("speed", [0.0, -1.0, math.inf, math.nan])
def test_play_refuses_a_speed_that_is_not_a_positive_number(rod3: fc.FlexModel,
                                                            speed: float) -> None:
    with fc.view.viewer.Viewer(rod3) as viewer:
        with pytest.raises(fc.FlexchainError, match="speed"):
            viewer.play(_trajectory(), speed=speed)


def test_animation_runs_at_30_frames_a_second_in_real_time_by_default(rod3: fc.FlexModel) -> None:
    traj = _trajectory()                                   # 0.2 s
    with fc.view.viewer.Viewer(rod3) as viewer:
        frames = viewer.animate(traj)
        anim = [c for c in _commands(viewer.static_html()) if c["type"] == "set_animation"]
    assert frames == 7                                     # 0.2 s × 30 /s, and the first
    assert {a["clip"]["fps"] for a in anim[0]["animations"]} == {30}


def _rotation(quaternion_xyzw) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_quat(quaternion_xyzw).as_matrix()


@pytest.mark.parametrize(("fps", "speed", "step"), [(50.0, 1.0, 1), (50.0, 2.0, 2), (25.0, 1.0, 2)])
def test_animation_frames_are_the_trajectory_samples(rod3: fc.FlexModel, fps: float,
                                                     speed: float, step: int) -> None:
    """Frame k is at t0 + k·speed/fps: with these fps and speeds, exactly every step-th sample.
    Each frame's pose of each piece (cylinders included) is what Pinocchio's own display of
    that sample puts on the server."""
    traj = _trajectory()
    with fc.view.viewer.Viewer(rod3) as viewer:
        frames = viewer.animate(traj, fps=fps, speed=speed)
        cmds = _commands(viewer.static_html())
        expected = []
        for q in traj.q[::step]:
            viewer.display(q)
            expected.append(scene_transforms(_commands(viewer.static_html())))
    assert frames == 10 // step + 1 == len(expected)
    anim = [c for c in cmds if c["type"] == "set_animation"]
    assert len(anim) == 1 and anim[0]["options"]["play"] is False
    tracks = {a["path"]: a["clip"] for a in anim[0]["animations"]}
    assert {p for p in expected[0] if "/arm/visuals/" in p} == set(tracks)
    for path, clip in tracks.items():
        assert clip["fps"] == fps
        keys = {t["name"]: t["keys"] for t in clip["tracks"]}
        assert [k["time"] for k in keys[".position"]] == list(range(frames))
        for k, shown in enumerate(expected):
            np.testing.assert_allclose(keys[".position"][k]["value"], shown[path][:3, 3],
                                       atol=1e-12, err_msg=f"{path} frame {k}")
            np.testing.assert_allclose(_rotation(keys[".quaternion"][k]["value"]),
                                       shown[path][:3, :3], atol=1e-9, err_msg=f"{path} frame {k}")


# -- camera and scene set-up ---------------------------------------------------------------------------

CAMERA = "/Cameras/default/rotated/<object>"


def _framing(model: fc.FlexModel, q: np.ndarray, normal, up) -> tuple[np.ndarray, np.ndarray]:
    """Where the side camera must look (the centre of the box around the straight and the
    shown centrelines) and sit (0.95 × the box's largest side away, along the bending plane's
    normal raised 20° towards ``up``), in meshcat's y-up camera frame."""
    line = np.vstack((model.centerline(model.neutral()), model.centerline(q)))
    centre = 0.5 * (line.min(axis=0) + line.max(axis=0))
    size = (line.max(axis=0) - line.min(axis=0)).max()
    a = math.radians(20.0)
    dx, dy, dz = 0.95 * size * (math.cos(a) * np.array(normal) + math.sin(a) * np.array(up))
    return centre, np.array([dx, dz, -dy])


@pytest.mark.parametrize("plane", ["vertical", "lateral"])
def test_side_camera_frames_the_straight_and_the_bent_arm(plane: str) -> None:
    model = fc.build(fc.FlexibleLink(strip_beam(), segments=4, tip_mass=0.05, plane=plane))
    # the strip is (width/thickness)² = 6400 times stiffer in its own plane
    force = (0.0, 0.0, -3.0) if plane == "vertical" else (0.0, -3.0 * 6400, 0.0)
    q = model.static_equilibrium(tip_force=force, gravity=False).q
    assert abs(q.sum()) > 0.2                                      # visibly bent (tip slope)
    normal, up = ((0, -1, 0), (0, 0, 1)) if plane == "vertical" else ((0, 0, 1), (0, -1, 0))
    centre, position = _framing(model, q, normal, up)
    with fc.view.viewer.Viewer(model) as viewer:
        viewer.display(model.neutral(), camera=False)               # the camera left alone
        untouched = _commands(viewer.static_html())
        viewer.side_camera(q)                                       # framed for q, not the shown
        cmds = _commands(viewer.static_html())
        viewer.display(q, camera=False)
        viewer.set_camera([0.0, 0.0, 0.0], [1.0, 1.0, 1.0])
        viewer.side_camera()                                        # framed for the shown q
        shown = _commands(viewer.static_html())
    assert "/meshcat/flexchain" not in scene_transforms(untouched)
    assert (CAMERA, "position") not in scene_properties(untouched)
    for framed in (cmds, shown):
        np.testing.assert_allclose(scene_transforms(framed)["/meshcat/flexchain"][:3, 3], -centre,
                                   atol=1e-12)
        np.testing.assert_allclose(scene_properties(framed)[(CAMERA, "position")], position,
                                   atol=1e-12)


def test_display_frames_the_first_shape_and_keeps_the_camera_after(strip4: fc.FlexModel) -> None:
    q = strip4.static_equilibrium(tip_force=(0.0, 0.0, -3.0), gravity=False).q
    centre, position = _framing(strip4, q, (0, -1, 0), (0, 0, 1))
    with fc.view.viewer.Viewer(strip4) as viewer:
        viewer.display(q)
        viewer.display(strip4.neutral())                            # the user's view stays
        cmds = _commands(viewer.static_html())
    np.testing.assert_allclose(scene_transforms(cmds)["/meshcat/flexchain"][:3, 3], -centre, atol=1e-12)
    np.testing.assert_allclose(scene_properties(cmds)[(CAMERA, "position")], position, atol=1e-12)


def test_set_camera_shifts_the_scene_and_places_the_camera(strip4: fc.FlexModel) -> None:
    with fc.view.viewer.Viewer(strip4) as viewer:
        viewer.set_camera([0.1, 0.2, 0.3], [1.0, -2.0, 0.5])
        cmds = _commands(viewer.static_html())
    np.testing.assert_allclose(scene_transforms(cmds)["/meshcat/flexchain"],
                               [[1, 0, 0, -0.1], [0, 1, 0, -0.2], [0, 0, 1, -0.3], [0, 0, 0, 1]],
                               atol=0)
    assert scene_properties(cmds)[(CAMERA, "position")] == [1.0, 0.5, 2.0]   # y-up: (x, z, −y)


def test_grid_and_axes_are_hidden(strip4: fc.FlexModel) -> None:
    with fc.view.viewer.Viewer(strip4) as viewer:
        props = scene_properties(_commands(viewer.static_html()))
    assert props[("/Grid", "visible")] is False
    assert props[("/Axes", "visible")] is False


def test_round_pieces_are_coloured_too(rod3: fc.FlexModel) -> None:
    q = np.array([0.02, 0.01, 0.0])
    with fc.view.viewer.Viewer(rod3) as viewer:
        viewer.display(q, color_by="moment")
        objects = scene_objects(_commands(viewer.static_html()))
    for i, t in enumerate([1.0, 0.5, 0.0]):
        cmd = objects[f"/meshcat/flexchain/arm/visuals/seg{i + 1}_0"]
        assert cmd["object"]["geometries"][0]["type"] == "CylinderGeometry"
        assert _color(cmd) == _hex_of(_viridis5(t)), i


def test_display_defaults_draw_the_arm_alone(strip4: fc.FlexModel) -> None:
    """No ghost, no overlay, no arrow unless asked; reference="none" is the same as None."""
    with fc.view.viewer.Viewer(strip4) as viewer:
        viewer.display(Q4)
        plain = scene_objects(_commands(viewer.static_html()))
        viewer.display(Q4, reference="none")
        none = scene_objects(_commands(viewer.static_html()))
    for objects in (plain, none):
        assert not any(p.startswith(("/meshcat/flexchain/ghost", OVERLAY)) for p in objects)
        assert "/meshcat/flexchain/arm/visuals/seg1_0" in objects


# -- the browser, a robot's own meshes, a spring without a piece -------------------------------------

def test_no_browser_opens_unless_asked(strip4: fc.FlexModel, monkeypatch: pytest.MonkeyPatch) -> None:
    """A viewer made by a library call or by ``model.view()`` opens no browser (a script, a test
    or a notebook on a server would start one); ``open=True`` and ``open()`` do, at its URL."""
    import webbrowser

    opened: list[str] = []
    monkeypatch.setattr(webbrowser, "open", lambda url, *args, **kwargs: opened.append(url))
    with fc.view.viewer.Viewer(strip4):
        pass
    strip4.view().close()
    assert opened == []
    with fc.view.viewer.Viewer(strip4, open=True) as viewer:
        assert opened == [viewer.url]
        viewer.open()
        assert opened == [viewer.url] * 2


#: A hand-written two-spring robot: j1 (about y, 20 N·m/rad) swings link "a", a 0.3 m box
#: hanging down; j2 (about y, 50 N·m/rad) at (0.1, 0, −0.3) holds link "b", drawn only by a
#: mesh from a package folder, turned 0.5 rad about z and scaled (2, 0.5, 3) in its visual.
SEA = """<robot name="sea">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="3"/></joint>
  <link name="a">
    <inertial><origin xyz="0.05 0 -0.15"/><mass value="1"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <visual><origin xyz="0.05 0 -0.15"/><geometry><box size="0.02 0.02 0.3"/></geometry></visual>
  </link>
  <joint name="j2" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0.1 0 -0.3"/>
    <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="10" velocity="3"/></joint>
  <link name="b">
    <inertial><mass value="0.5"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <visual><origin xyz="0.1 0 0.05" rpy="0 0 0.5"/>
      <geometry><mesh filename="package://pkg/meshes/b.stl" scale="2 0.5 3"/></geometry></visual>
  </link>
  <gazebo reference="j1"><springStiffness>20</springStiffness></gazebo>
  <gazebo reference="j2"><springStiffness>50</springStiffness></gazebo>
</robot>"""
SEA_K = (20.0, 50.0)
SEA_J2 = np.array([0.1, 0.0, -0.3])
SEA_BOX = np.array([0.05, 0.0, -0.15])                  # the box's centre in a's frame
SEA_MESH, SEA_MESH_TURN = np.array([0.1, 0.0, 0.05]), 0.5
SEA_SCALE = np.array([2.0, 0.5, 3.0])
STL = b"solid b\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n" \
      b"endloop\nendfacet\nendsolid b\n"


@pytest.fixture(scope="module")
def sea(tmp_path_factory: pytest.TempPathFactory) -> tuple[fc.FlexModel, str]:
    """The robot, and the folder holding its package ``pkg``."""
    share = tmp_path_factory.mktemp("sea") / "share"
    (share / "pkg" / "meshes").mkdir(parents=True)
    (share / "pkg" / "meshes" / "b.stl").write_bytes(STL)
    return fc.load(SEA), str(share)


def _about_y(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _about_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _sea_mesh(q) -> tuple[np.ndarray, np.ndarray]:
    """World rotation and position of b's mesh frame at q = (q1, q2), by hand (unscaled)."""
    rotation = _about_y(q[0] + q[1]) @ _about_z(SEA_MESH_TURN)
    position = _about_y(q[0]) @ SEA_J2 + _about_y(q[0] + q[1]) @ SEA_MESH
    return rotation, position


MESH_NODE = "/meshcat/flexchain/arm/visuals/b_0"
BOX_NODE = "/meshcat/flexchain/arm/visuals/a_0"


def test_a_robots_mesh_is_found_in_its_package_folder_and_drawn_to_scale(sea) -> None:
    """The mesh is read from ``package_dirs`` (its bytes are the file's) and placed at its
    visual origin, turned and scaled as the URDF says; the box rides on j1 alone."""
    model, share = sea
    q = np.array([0.4, -0.7])
    with fc.view.viewer.Viewer(model, package_dirs=[share]) as viewer:
        viewer.display(q)
        cmds = _commands(viewer.static_html())
    mesh = scene_objects(cmds)[MESH_NODE]["object"]["geometries"][0]
    assert mesh["type"] == "_meshfile" and mesh["format"] == "stl"
    assert bytes(mesh["data"].data) == STL
    rotation, position = _sea_mesh(q)
    shown = scene_transforms(cmds)
    np.testing.assert_allclose(shown[MESH_NODE][:3, :3], rotation @ np.diag(SEA_SCALE), atol=1e-12)
    np.testing.assert_allclose(shown[MESH_NODE][:3, 3], position, atol=1e-12)
    np.testing.assert_allclose(shown[BOX_NODE][:3, :3], _about_y(q[0]), atol=1e-12)
    np.testing.assert_allclose(shown[BOX_NODE][:3, 3], _about_y(q[0]) @ SEA_BOX, atol=1e-12)


def test_a_mesh_not_found_is_left_out_with_a_warning(sea, tmp_path) -> None:
    """The rest is drawn: the box, and the link that holds the missing mesh still moves."""
    model, _ = sea
    for dirs in (None, [str(tmp_path)]):
        with pytest.warns(fc.errors.MissingMeshWarning) as record:
            viewer = fc.view.viewer.Viewer(model, package_dirs=dirs)
        with viewer:
            viewer.display(np.array([0.4, -0.7]))
            objects = scene_objects(_commands(viewer.static_html()))
        message = str(record[0].message)
        assert "package://pkg/meshes/b.stl" in message and "package_dirs=" in message
        assert (str(tmp_path) in message) == (dirs is not None)
        assert BOX_NODE in objects and MESH_NODE not in objects


def test_an_animation_keeps_a_meshs_scale(sea) -> None:
    """meshcat's keyframes carry a position and a quaternion only; three.js keeps the node's
    scale, last set by a transform (Pinocchio's, when it loads the model) — or by a ``.scale``
    track, if one is sent. Either way, each frame composed as three.js does (T·R·S) must be the
    mesh's placement at that sample, scaled: checked against the hand placement. (A headless
    chromium render of such an animation, stopped at its end, matched ``display`` at the same
    q pixel for pixel, and differed from the same mesh at another scale.)"""
    model, share = sea
    times = np.array([0.0, 0.1, 0.2])
    qs = np.array([[0.0, 0.0], [0.3, -0.2], [0.8, 0.5]])
    traj = fc.Trajectory(times=times, q=qs, v=np.zeros_like(qs), tip_positions=np.zeros((3, 3)))
    with fc.view.viewer.Viewer(model, package_dirs=[share]) as viewer:
        assert viewer.animate(traj, fps=10) == 3
        cmds = _commands(viewer.static_html())
    held = scene_transforms(cmds)[MESH_NODE][:3, :3]
    anim = [c for c in cmds if c["type"] == "set_animation"][0]
    keys = {t["name"]: t["keys"] for a in anim["animations"] if a["path"] == MESH_NODE
            for t in a["clip"]["tracks"]}
    for k, q in enumerate(qs):
        scale = (np.array(keys[".scale"][k]["value"]) if ".scale" in keys
                 else np.linalg.norm(held, axis=0))
        rotation, position = _sea_mesh(q)
        drawn = _rotation(keys[".quaternion"][k]["value"]) @ np.diag(scale)
        np.testing.assert_allclose(drawn, rotation @ np.diag(SEA_SCALE), atol=1e-9, err_msg=k)
        np.testing.assert_allclose(keys[".position"][k]["value"], position, atol=1e-12)


def test_the_colour_scale_is_the_largest_spring_moment_even_without_a_piece(sea) -> None:
    """j2's moment (50 × 0.3 = 15 N·m) is the largest, but its link is a mesh, not a piece:
    the box on j1 (20 × 0.1 = 2 N·m) takes 2/15 of the colour map, and the bar reads 0–15."""
    model, share = sea
    q = np.array([0.1, 0.3])
    moments = np.array(SEA_K) * q
    with fc.view.viewer.Viewer(model, package_dirs=[share]) as viewer:
        viewer.display(q, color_by="moment")
        html = viewer.static_html()
    objects = scene_objects(_commands(html))
    assert _color(objects[BOX_NODE]) == _hex_of(_viridis5(moments[0] / moments[1]))
    assert _colorbar(html)[0] == ["0", "7.5", "15"]


def test_force_arrow_of_a_robot_is_a_quarter_of_its_largest_extent(sea) -> None:
    """The arrow's scale is the largest side of the box around the straight centreline:
    (0, 0, 0) to j2 at (0.1, 0, −0.3), so 0.3 m (not the 0.4 m from x's top to z's bottom)."""
    model, share = sea
    force = np.array([2.0, 0.0, 0.0])
    with fc.view.viewer.Viewer(model, package_dirs=[share]) as viewer:
        viewer.display(model.neutral(), tip_force=force)
        objects = scene_objects(_commands(viewer.static_html()))
    shaft = _points(objects[f"{OVERLAY}/force/shaft"])
    size, d = 0.3, force / np.linalg.norm(force)
    np.testing.assert_allclose(shaft, [SEA_J2 - 0.25 * size * d, SEA_J2 - 0.06 * size * d],
                               atol=1e-7)


def test_side_camera_frames_a_robots_meshes_too(sea) -> None:
    """The box the side camera frames holds the mesh's corners as well as the centrelines:
    the STL's triangle (0,0,0), (1,0,0), (0,1,0) scaled by SEA_SCALE spans [0, 2] × [0, 0.5]
    × 0 in its frame, whose 8 box corners are placed by hand (``_sea_mesh``)."""
    model, share = sea
    q = np.array([0.4, -0.7])
    rotation, position = _sea_mesh(q)
    box = np.array([[x, y, 0.0] for x in (0.0, 2.0) for y in (0.0, 0.5) for _ in (0, 1)])
    corners = box @ rotation.T + position
    rest = np.where(model.elastic, model.q_ref, q)
    points = np.vstack((model.centerline(rest), model.centerline(q), corners))
    centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
    assert np.abs(centre - 0.5 * (np.vstack(points[:-8]).min(axis=0)
                                  + np.vstack(points[:-8]).max(axis=0))).max() > 0.1
    with fc.view.viewer.Viewer(model, package_dirs=[share]) as viewer:
        viewer.display(q)
        cmds = _commands(viewer.static_html())
    np.testing.assert_allclose(scene_transforms(cmds)["/meshcat/flexchain"][:3, 3], -centre,
                               atol=1e-12)
