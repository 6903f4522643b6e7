"""The meshcat browser view of a FlexModel: the deformed arm, overlays, animations, static HTML.

Built on Pinocchio's ``MeshcatVisualizer`` and the URDF's own visual geometry (boxes or
cylinders per piece, the clamp, the payload). The default camera looks at the arm from the side,
normal to its bending plane, and frames the whole arm. Overlays: the undeformed arm (ghost),
the Euler-Bernoulli and/or elastica centreline for the same load, force arrows, and a colouring
of every piece by the bending moment in its root joint (with a colour bar in the HTML export).

A viewer that started its own meshcat server stops it when closed, when garbage-collected and
at interpreter exit: no stray processes. Viewers work in forked processes (``multiprocessing``'s
"fork" start method) after a viewer ran in the parent; a forked child never stops its parent's
server. SI units throughout.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import time
import warnings
import weakref
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from flexchain import analytic
from flexchain.analysis.load_frame import link_alone
from flexchain.description.beam import Beam
from flexchain.errors import FlexchainError
from flexchain.io.atomic import write_text_atomic
from flexchain.view.meshcat_server import check_zmq_url, fork_safe_window, stop_server
from flexchain.view.meshes import mesh_corners, visual_geometry
from flexchain.view.shared_html import share_assets

if TYPE_CHECKING:  # pragma: no cover
    from flexchain.analysis.trajectory import Trajectory
    from flexchain.model.core import ChainModel

__all__ = ["Viewer", "moment_colors", "COLORMAP", "check_zmq_url"]

#: Everything flexchain draws hangs below SCENE, whose transform centres the arm on the camera's
#: orbit target (meshcat's camera always looks at the world origin).
SCENE = "flexchain"
ROOT = f"{SCENE}/arm"
GHOST = f"{SCENE}/ghost"
OVERLAYS = f"{SCENE}/overlays"
#: Colour and opacity (RGBA, 0..1) of the undeformed arm drawn under the deformed one.
GHOST_RGBA = (0.6, 0.6, 0.6, 0.25)
#: Anchor colours (RGB 0..1) of the moment colour map, from low to high |M| (perceptually ordered).
COLORMAP = ((0.267, 0.005, 0.329), (0.229, 0.322, 0.546), (0.128, 0.567, 0.551),
            (0.369, 0.789, 0.383), (0.993, 0.906, 0.144))


def moment_colors(values: np.ndarray, vmax: float | None = None) -> np.ndarray:
    """RGB colours (n × 3, 0..1) of ``|values|`` on :data:`COLORMAP`, 0 → first, vmax → last."""
    v = np.abs(np.asarray(values, dtype=float))
    top = float(v.max()) if vmax is None else float(vmax)
    t = np.zeros_like(v) if top <= 0 else np.clip(v / top, 0.0, 1.0)
    anchors = np.array(COLORMAP)
    pos = t * (len(anchors) - 1)
    i = np.minimum(pos.astype(int), len(anchors) - 2)
    frac = (pos - i)[:, None]
    return anchors[i] * (1 - frac) + anchors[i + 1] * frac


def _hex(rgb: Sequence[float]) -> int:
    r, g, b = (int(round(255 * max(0.0, min(1.0, c)))) for c in rgb[:3])
    return (r << 16) | (g << 8) | b


class Viewer:
    """A meshcat view of a :class:`~flexchain.FlexModel`.

    Parameters
    ----------
    model : FlexModel
        The model to show.
    zmq_url : str, optional
        A running meshcat server (``tcp://127.0.0.1:6000``); default: start one, which this viewer
        then owns and stops when it is closed.
    open : bool
        Open the browser at the viewer's URL.
    package_dirs : sequence of path, optional
        Folders holding the packages that ``package://`` meshes name, and where relative mesh
        paths are looked up (Pinocchio's convention): a robot's own meshes are then drawn with
        the flexible link. example-robot-data's folder is added when it is installed. A mesh
        found nowhere is left out with a :class:`~flexchain.errors.MissingMeshWarning`.

    Notes
    -----
    A viewer always needs a server, even to export static HTML (the server holds the scene).
    """

    def __init__(self, model: ChainModel, zmq_url: str | None = None, open: bool = False,
                 package_dirs: Sequence[str | os.PathLike[str]] | None = None) -> None:
        import meshcat
        from pinocchio.visualize import MeshcatVisualizer

        self.model = model
        if zmq_url is not None:
            check_zmq_url(zmq_url)                      # meshcat would wait forever otherwise
        with contextlib.redirect_stdout(io.StringIO()):   # meshcat prints the URL itself
            self._vis = meshcat.Visualizer(window=fork_safe_window(zmq_url))
        self._proc = getattr(self._vis.window, "server_proc", None)
        self._finalizer = weakref.finalize(self, stop_server, self._proc, os.getpid())
        try:
            self._visual = visual_geometry(model.model, model.info.text, package_dirs)
        except (RuntimeError, ValueError) as exc:
            self.close()
            raise FlexchainError(f"could not read the URDF's visual geometry: {exc}") from None
        # visuals only: meshcat would hold a hidden second copy of every mesh as "collisions"
        self._viz = MeshcatVisualizer(model.model, None, self._visual)
        self._viz.initViewer(viewer=self._vis)
        self._viz.loadViewerModel(rootNodeName=ROOT)
        for clutter in ("/Grid", "/Axes"):              # they hide the side view of the arm
            self._vis[clutter].set_property("visible", False)
        self._ghost: Any = None
        self._colorbar: tuple[float, str] | None = None
        self._q = model.neutral()
        self._camera_set = False
        print(f"flexchain viewer: {self.url}")
        if open:
            self.open()

    # -- basics ---------------------------------------------------------------------------------
    @property
    def url(self) -> str:
        """The web address of the view."""
        return str(self._vis.url())

    @property
    def meshcat(self) -> Any:
        """The underlying ``meshcat.Visualizer``."""
        return self._vis

    def open(self) -> None:
        """Open the view in the browser."""
        self._vis.open()

    def close(self) -> None:
        """Close the connection, and stop the server if this viewer started it."""
        with contextlib.suppress(Exception):
            self._vis.window.zmq_socket.close(linger=0)
        self._finalizer()

    def wait(self) -> None:  # pragma: no cover - interactive
        """Keep serving the view until Ctrl-C, then return (the caller still closes it)."""
        try:
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            pass

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    # -- camera -----------------------------------------------------------------------------------
    def set_camera(self, target: Sequence[float], offset: Sequence[float]) -> None:
        """Look at ``target`` (world, m) from ``target + offset`` (m).

        meshcat's camera always looks at the world origin, so the flexchain scene is shifted by
        −target instead (``viewer.meshcat["flexchain"]``); the camera sits at ``offset``.
        """
        import meshcat.transformations as tf

        self._vis[SCENE].set_transform(tf.translation_matrix(-np.asarray(target, dtype=float)))
        dx, dy, dz = (float(c) for c in offset)
        # meshcat's camera sits in a frame rotated to three.js's y-up convention.
        self._vis["/Cameras/default/rotated/<object>"].set_property("position", [dx, dz, -dy])

    def side_camera(self, q: Any = None) -> None:
        """Frame the whole arm, seen along the normal of its bending plane (a robot's meshes
        included)."""
        fm = self.model
        shown = self._q if q is None else fm.check_q(q)
        rest = np.where(fm.elastic, fm.q_ref, shown)
        line = np.vstack((fm.centerline(rest), fm.centerline(shown),
                          mesh_corners(fm.model, self._visual, shown)))
        lo, hi = line.min(axis=0), line.max(axis=0)
        centre = 0.5 * (lo + hi)
        size = float(max(np.ptp(line, axis=0).max(), 1e-3))
        lateral = bool(fm.links) and fm.links[0].plane == "lateral"
        # Along the bending plane's normal, raised by 20° so that the strip's width shows too.
        normal = np.array([0.0, 0.0, 1.0]) if lateral else np.array([0.0, -1.0, 0.0])
        up = np.array([0.0, -1.0, 0.0]) if lateral else np.array([0.0, 0.0, 1.0])
        view = math.cos(math.radians(20)) * normal + math.sin(math.radians(20)) * up
        self.set_camera(centre, view * 0.95 * size)

    # -- display ----------------------------------------------------------------------------------
    def display(self, q: Any = None, *, ghost: bool = False, reference: str | None = None,
                tip_force: Sequence[float] | None = None, gravity: bool | None = None,
                color_by: str | None = None, camera: bool = True) -> None:
        """Show the arm at ``q`` (rad; default the reference shape).

        Parameters
        ----------
        q : array_like, optional
            Joint angles, rad.
        ghost : bool
            Overlay the undeformed arm, translucent.
        reference : {None, "none", "euler-bernoulli", "elastica", "both"}
            Overlay beam theory's centreline for the load (``tip_force``, and gravity).
        tip_force : sequence of 3 float, optional
            The tip load (N, world axes): drawn as an arrow, and used by ``reference``.
        gravity : bool, optional
            Whether the reference includes self-weight and payload weight (default: when the
            shown configuration is not the tip-load-only one, i.e. when no tip force is given).
        color_by : {None, "moment"}
            Colour each piece by the bending moment k·(q − q_ref) of its root joint, N·m.
        camera : bool
            Frame the shown arm with the side camera the first time the arm is shown (later
            calls leave the camera where the user put it; :meth:`side_camera` frames again).
            False: leave the camera alone.
        """
        fm = self.model
        self._q = fm.neutral() if q is None else fm.check_q(q).copy()
        if color_by not in (None, "moment"):
            raise FlexchainError(f"color_by = {color_by!r} is invalid: expected None or 'moment'")
        self._color(color_by == "moment")
        self._viz.display(self._q)
        self._set_ghost(ghost)
        self._vis[OVERLAYS].delete()
        if reference not in (None, "none"):
            self._references(reference, tip_force, gravity)
        if tip_force is not None and np.any(tip_force):
            self._arrow(np.asarray(tip_force, dtype=float))
        if camera and not self._camera_set:
            self.side_camera(self._q)
            self._camera_set = True

    def _set_ghost(self, on: bool) -> None:
        from pinocchio.visualize import MeshcatVisualizer
        from pinocchio.visualize.meshcat_visualizer import hasMeshFileInfo

        if on and self._ghost is None:
            self._ghost = MeshcatVisualizer(self.model.model, None, self._visual.copy())
            self._ghost.initViewer(viewer=self._vis)
            self._ghost.loadViewerModel(rootNodeName=GHOST, visual_color=list(GHOST_RGBA))
            for geom in self._ghost.visual_model.geometryObjects:
                if hasMeshFileInfo(geom):    # a mesh file keeps its own colours unless told
                    path = self._ghost.getViewerNodeName(geom, pin.GeometryType.VISUAL)
                    self._vis[f"{path}/<object>"].set_property("color", list(GHOST_RGBA))
        if self._ghost is not None:
            self._vis[GHOST].set_property("visible", bool(on))
            if on:   # the unloaded shape in the same pose (springs at rest, driven joints held)
                fm = self.model
                self._ghost.display(np.where(fm.elastic, fm.q_ref, self._q))

    def _color(self, on: bool) -> None:
        import meshcat.geometry as mg

        if not on and self._colorbar is None:
            return                                  # the URDF colours are already shown
        fm = self.model
        moments = fm.passive_torque(self._q)                 # k (q − q_ref), N·m
        vmax = float(np.abs(moments).max())
        joint_of_body = {}
        for jid in range(1, fm.model.njoints):
            idx = fm.model.idx_vs[jid]
            if fm.elastic[idx]:
                joint_of_body[jid] = moments[idx]
        colors = {}
        for k, geom in enumerate(self._visual.geometryObjects):
            jid = geom.parentJoint
            is_piece = geom.geometry.__class__.__name__ in ("Box", "Cylinder")   # not the payload
            if jid in joint_of_body and is_piece:
                colors[k] = joint_of_body[jid]
        if not colors:
            return
        rgb = moment_colors(np.array(list(colors.values())), vmax if vmax > 0 else None)
        for (k, _), c in zip(colors.items(), rgb, strict=True):
            geom = self._visual.geometryObjects[k]
            path = self._viz.getViewerNodeName(geom, pin.GeometryType.VISUAL)
            shape = self._viz.loadPrimitive(geom)
            color = c if on else geom.meshColor[:3]
            material = mg.MeshPhongMaterial(color=_hex(color), opacity=float(geom.meshColor[3]))
            self._vis[path].set_object(shape, material)
        self._colorbar = (vmax, "bending moment |M|, N·m") if on else None

    def _references(self, which: str, tip_force: Sequence[float] | None,
                    gravity: bool | None) -> None:
        import meshcat.geometry as mg

        fm = self.model
        if which not in ("euler-bernoulli", "elastica", "both"):
            raise FlexchainError(f"reference = {which!r} is invalid: expected 'none', "
                                 "'euler-bernoulli', 'elastica' or 'both'")
        if (not link_alone(fm)            # one link and nothing else (not an arm or a robot)
                or fm.links[0].plane != "vertical" or fm.links[0].hub is not None
                or not fm.links[0].uniform_beam):
            warnings.warn("beam-theory overlays need a single clamped uniform link bending "
                          "vertically",
                          stacklevel=3)
            return
        link = fm.links[0]
        assert isinstance(link.beam, Beam)       # link.uniform_beam, checked above
        length, ei = link.beam.length, link.flexural_rigidity
        force = np.zeros(3) if tip_force is None else np.asarray(tip_force, dtype=float)
        with_gravity = (tip_force is None) if gravity is None else gravity
        g = -float(fm.gravity[2]) if with_gravity else 0.0   # the model's, down z (m/s²)
        p = -force[2] + link.tip_mass * g
        w = link.beam.mass_per_length * g
        x = np.linspace(0.0, length, 101)
        lines = {}
        if which in ("euler-bernoulli", "both"):
            z = -(analytic.tip_load_curve(x, p, length, ei)
                  + analytic.uniform_load_curve(x, w, length, ei))
            lines["euler_bernoulli"] = (np.column_stack((x, np.zeros_like(x), z)), 0xD62728)
        if which in ("elastica", "both"):
            if w > 0 or force[0] or force[1]:
                warnings.warn("the elastica overlay needs a vertical tip load without self-weight",
                              stacklevel=3)
            else:
                sol = analytic.elastica(length, ei, tip_force=(0.0, -p))
                lines["elastica"] = (np.column_stack((sol.x, np.zeros_like(sol.x), sol.z)),
                                     0x2CA02C)
        for name, (pts, color) in lines.items():
            pts = pts + np.array([0.0, -0.6 * link.beam.section.extent_y, 0.0])  # in front
            self._vis[f"{OVERLAYS}/{name}"].set_object(
                mg.Line(mg.PointsGeometry(pts.T.astype(np.float32)),
                        mg.LineBasicMaterial(color=color, linewidth=3)))

    def _arrow(self, force: np.ndarray) -> None:
        import meshcat.geometry as mg

        fm = self.model
        tip = fm.tip_position(self._q)
        size = max(float(np.ptp(fm.centerline(fm.neutral()), axis=0).max()), 1e-3)
        direction = force / np.linalg.norm(force)
        length = 0.25 * size
        start = tip - direction * length
        head = 0.06 * size
        shaft = np.array([start, tip - direction * head])
        self._vis[f"{OVERLAYS}/force/shaft"].set_object(
            mg.Line(mg.PointsGeometry(shaft.T.astype(np.float32)),
                    mg.LineBasicMaterial(color=0xD62728, linewidth=4)))
        # cone head: a fan of triangles around the arrow axis
        side = np.cross(direction, [0.0, 1.0, 0.0] if abs(direction[1]) < 0.9 else [1.0, 0.0, 0.0])
        side /= np.linalg.norm(side)
        other = np.cross(direction, side)
        base = tip - direction * head
        ring = [base + 0.35 * head * (math.cos(a) * side + math.sin(a) * other)
                for a in np.linspace(0, 2 * math.pi, 13)[:-1]]
        vertices = np.array([tip, base] + ring, dtype=np.float32)
        faces = []
        for i in range(12):
            a, b = 2 + i, 2 + (i + 1) % 12
            faces += [[0, a, b], [1, b, a]]
        self._vis[f"{OVERLAYS}/force/head"].set_object(
            mg.TriangularMeshGeometry(vertices, np.array(faces, dtype=np.uint32)),
            mg.MeshLambertMaterial(color=0xD62728))

    # -- motion ------------------------------------------------------------------------------------
    def play(self, trajectory: Trajectory, speed: float = 1.0) -> None:
        """Play a trajectory live in the browser, ``speed`` × real time."""
        if speed <= 0 or not math.isfinite(speed):
            raise FlexchainError(f"speed = {speed!r} is invalid: expected a number > 0")
        start = time.perf_counter()
        t0 = float(trajectory.times[0])
        for t, q in zip(trajectory.times, trajectory.q, strict=True):
            lag = (float(t) - t0) / speed - (time.perf_counter() - start)
            if lag > 0:
                time.sleep(lag)
            self._viz.display(q)

    def animate(self, trajectory: Trajectory, fps: float = 30.0, speed: float = 1.0) -> int:
        """Record a trajectory as a meshcat animation (scrubbable in the browser and kept in the
        HTML export); returns the number of frames. ``fps`` in frames per second."""
        from meshcat.animation import Animation

        fm = self.model
        times = np.asarray(trajectory.times, dtype=float)
        duration = (times[-1] - times[0]) / speed
        frames = max(1, int(round(duration * fps)) + 1)
        data = fm.model.createData()
        vdata = pin.GeometryData(self._visual)
        paths = [self._viz.getViewerNodeName(g, pin.GeometryType.VISUAL)
                 for g in self._visual.geometryObjects]
        anim = Animation(default_framerate=fps)
        for k in range(frames):
            t = times[0] + k / fps * speed
            q = np.array([np.interp(t, times, trajectory.q[:, j]) for j in range(fm.nv)])
            pin.forwardKinematics(fm.model, data, q)
            pin.updateGeometryPlacements(fm.model, data, self._visual, vdata)
            with anim.at_frame(self._vis, k) as frame:
                # the placements Pinocchio's display sends (it turns cylinders, which are
                # along y in meshcat, in the object it loads, not in the transform)
                for path, placement in zip(paths, vdata.oMg, strict=True):
                    frame[path].set_transform(placement.homogeneous)
        self._vis.set_animation(anim, play=False)
        return frames

    # -- export ------------------------------------------------------------------------------------
    def static_html(self) -> str:
        """Self-contained HTML of the current scene (and animation), with a colour bar when
        the pieces are coloured by bending moment.

        Every mesh file is embedded once, compressed, however many objects draw it (the arm and
        its ghost): :func:`flexchain.view.shared_html.share_assets`."""
        html = share_assets(self._vis.static_html())
        if self._colorbar is not None:
            html = html.replace("</body>", _colorbar_html(*self._colorbar) + "</body>", 1)
        return html

    def save_html(self, path: str | os.PathLike[str]) -> Path:
        """Write :meth:`static_html` to ``path`` atomically; it opens with no server running."""
        return write_text_atomic(path, self.static_html())


def _colorbar_html(vmax: float, label: str) -> str:
    stops = ", ".join(f"rgb({int(255 * r)},{int(255 * g)},{int(255 * b)}) "
                      f"{100 * i / (len(COLORMAP) - 1):.0f}%"
                      for i, (r, g, b) in enumerate(COLORMAP))
    return (
        '<div id="flexchain-colorbar" style="position:absolute;right:24px;top:24px;'
        'font:13px sans-serif;color:#222;background:rgba(255,255,255,0.85);padding:8px;'
        'border-radius:4px;z-index:10">'
        f'<div style="margin-bottom:4px">{label}</div>'
        f'<div style="width:220px;height:16px;background:linear-gradient(to right, {stops})"></div>'
        '<div style="display:flex;justify-content:space-between;width:220px">'
        f'<span>0</span><span>{vmax / 2:.3g}</span><span>{vmax:.3g}</span></div></div>'
    )
