"""meshcat backend of :class:`~cablekit.viz.viewer.Viewer`.

What is drawn comes from :func:`cablekit.viz.parts.scene_parts` (the same
for any backend); this module turns its shapes into meshcat objects and its
placements into transforms. Scene tree (under meshcat's ``/meshcat``):
``<robot>/<part path>``: ``anchors``, ``posts``, ``platform``,
``attachments``, ``cables/<name>/sNN`` (tube segments); for the arm
``links``, ``ujoints``, ``discs``, ``tool``. An animation only animates
transforms and colours.

Camera (meshcat 0.3.2 has no camera helpers and its orbit controls always
look at the world origin): the scene root ``/`` gets meshcat's z-up rotation
times a translation by -target, ``/Cameras/default`` the translation by
+target, and ``/Cameras/default/rotated/<object>`` the position, field of
view and clipping planes from :func:`~cablekit.viz.framing.fit_camera`.
The orbit centre is then the robot's centre, and meshcat coordinates stay
the robot's world coordinates.

Static output needs no server (:class:`~cablekit.viz.static_html.SceneRecorder`);
``serve=True`` also starts meshcat's server for a live browser view.
"""

from __future__ import annotations

import html
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from cablekit.arrays import FloatArray
from cablekit.errors import ViewerError
from cablekit.robots import CableRobot
from cablekit.viz.colors import TensionColorScale
from cablekit.viz.framing import CameraView, fit_camera
from cablekit.viz.parts import PLATFORM_FRAME, Part, Shape, scene_parts, translations
from cablekit.viz.static_html import EmbeddedScene, SceneRecorder, scene_page
from cablekit.viz.viewer import Viewer

__all__ = ["PLATFORM_FRAME", "MeshcatViewer"]


#: meshcat's scene root is rotated so that z is up (three.js is y-up).
_Z_UP = np.array([[1.0, 0, 0, 0], [0, 0, 1, 0], [0, -1, 0, 0], [0, 0, 0, 1]])
#: Side of meshcat's default grid [m].
_GRID_SIZE = 20.0
#: Length of meshcat's default axes [m].
_AXES_SIZE = 0.5
#: Frames per second of the animation clock.
_FPS = 30.0


def _matrix(position: FloatArray, quaternion: FloatArray, scale: FloatArray) -> FloatArray:
    """Homogeneous transform of one pose (position, quaternion x y z w, scale)."""
    x, y, z, w = quaternion
    rot = pin.Quaternion(w, x, y, z).toRotationMatrix()
    out = np.eye(4)
    out[:3, :3] = rot * scale[None, :]
    out[:3, 3] = position
    return out


class MeshcatViewer(Viewer):
    """Cable-robot scenes in meshcat, exported as self-contained HTML.

    Args:
        serve: Also start meshcat's server for a live browser view (see
            :attr:`url`); :meth:`close` stops it. Static HTML never needs it.
        title: Page title of the exported HTML.
        cable_radius: Radius of the cable tubes [m]; default 1/700 of the
            scene's extent so they stay visible at any scale.

    Raises:
        ViewerError: meshcat is missing or its server cannot start.
    """

    def __init__(
        self,
        *,
        serve: bool = False,
        title: str = "cablekit scene",
        cable_radius: float | None = None,
    ) -> None:
        try:
            import meshcat
        except ImportError:  # pragma: no cover - meshcat is a dependency
            raise ViewerError("meshcat is not installed; `pip install meshcat==0.3.2`") from None
        self.title = title
        self.cable_radius = cable_radius
        self.recorder = SceneRecorder()
        self._live: Any = None
        window: Any = self.recorder
        if serve:
            try:
                self._live = meshcat.visualizer.ViewerWindow(
                    zmq_url=None, start_server=True, server_args=[]
                )
            except (RuntimeError, OSError) as exc:
                raise ViewerError(f"cannot start the meshcat server: {exc}") from None
            window = _TeeWindow(self.recorder, self._live)
        self.vis = meshcat.Visualizer(window=window)
        self._points: dict[str, list[FloatArray]] = {}
        self._scale: TensionColorScale | None = None
        self._extra_points: list[FloatArray] = []
        self._notes: list[str] = []
        self.camera: CameraView | None = None
        self._set_background()

    # -- lifetime ----------------------------------------------------------

    @property
    def url(self) -> str | None:
        """URL of the live view (``serve=True``), else ``None``."""
        return None if self._live is None else str(self._live.web_url)

    @property
    def server_process(self) -> Any:
        """The meshcat server's ``subprocess.Popen`` (``serve=True``), else ``None``."""
        return None if self._live is None else self._live.server_proc

    def close(self) -> None:
        """Stop the meshcat server, if any (meshcat 0.3.2's own ``close`` is broken)."""
        live, self._live = self._live, None
        if live is None:
            return
        proc = live.server_proc
        if proc is not None and proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
        for stream in (proc.stdout, proc.stderr):
            if stream is not None:
                stream.close()
        live.zmq_socket.close(linger=0)

    # -- drawing -----------------------------------------------------------

    def show(
        self,
        robot: CableRobot,
        q: ArrayLike,
        *,
        tensions: ArrayLike | None = None,
        cable_points: Sequence[ArrayLike] | None = None,
    ) -> None:
        """Draw ``robot`` at ``q``; see :meth:`Viewer.show`."""
        q1, batched = robot.check_configuration(q)
        if batched:
            raise ViewerError(f"{robot.name}: show takes one configuration; use animate for many")
        t = None if tensions is None else np.asarray(tensions, dtype=float).reshape(1, -1)
        pts = None if cable_points is None else [np.asarray(p, dtype=float) for p in cable_points]
        parts = self._parts(robot, q1, t, pts)
        self._draw(robot.name, parts)
        self.frame()

    def animate(
        self,
        robot: CableRobot,
        times: ArrayLike,
        qs: ArrayLike,
        *,
        tensions: ArrayLike | None = None,
        cable_points: Sequence[ArrayLike] | None = None,
        speed: float = 1.0,
    ) -> None:
        """Draw ``robot`` moving through ``qs``; see :meth:`Viewer.animate`."""
        import meshcat.animation as ma

        q2, _ = robot.check_configuration(np.atleast_2d(np.asarray(qs, dtype=float)))
        t = np.asarray(times, dtype=float).reshape(-1)
        if t.shape != (len(q2),) or not np.isfinite(t).all() or np.any(np.diff(t) <= 0):
            raise ViewerError(
                f"{robot.name}: times must be {len(q2)} finite increasing values (one per "
                f"configuration); got shape {np.shape(times)}"
            )
        if not speed > 0:
            raise ViewerError(f"speed = {speed} is not valid; valid: speed > 0")
        tens = None if tensions is None else np.asarray(tensions, dtype=float)
        if tens is not None and tens.shape != (len(q2), robot.num_cables):
            raise ViewerError(
                f"{robot.name}: tensions have shape {tens.shape}; valid: "
                f"({len(q2)}, {robot.num_cables})"
            )
        parts = self._parts(robot, q2, tens, cable_points)
        self._draw(robot.name, parts)
        anim = ma.Animation(default_framerate=_FPS)
        keys = (t - t[0]) / speed * _FPS
        for part in parts:
            path = self.vis[f"{robot.name}/{part.path}"]
            moving = (
                np.ptp(part.position, axis=0).max() > 0 or np.ptp(part.quaternion, axis=0).max() > 0
            )
            moving = moving or np.ptp(part.scale, axis=0).max() > 0
            if moving:
                clip = anim.at_frame(path, 0).get_clip()
                for k, key in enumerate(keys):
                    clip.set_property(float(key), "position", "vector3", part.position[k].tolist())
                    clip.set_property(
                        float(key), "quaternion", "quaternion", part.quaternion[k].tolist()
                    )
                    clip.set_property(float(key), "scale", "vector3", part.scale[k].tolist())
            if part.rgb is not None and np.ptp(part.rgb, axis=0).max() > 0:
                clip = anim.at_frame(path["<object>"], 0).get_clip()
                for k, key in enumerate(keys):
                    clip.set_property(float(key), "material.color", "color", part.rgb[k].tolist())
        self.vis.set_animation(anim, play=True, repetitions=1000)
        duration = (t[-1] - t[0]) / speed
        self._notes.append(
            f"animation: {len(t)} samples over {t[-1] - t[0]:.4g} s, played in {duration:.3g} s "
            "(looping; Open Controls &rarr; Animations to pause or scrub)"
        )
        self.frame()

    def show_urdf(
        self,
        urdf: str | Path,
        q: ArrayLike | None = None,
        *,
        package_dirs: Sequence[str | Path] = (),
        meshes: str = "visual",
    ) -> None:
        """Draw a URDF with its meshes through Pinocchio's ``MeshcatVisualizer``.

        Args:
            urdf: URDF file.
            q: Configuration (default: neutral).
            package_dirs: Folders that ``package://`` mesh paths resolve against.
            meshes: ``"visual"`` or ``"collision"`` (often far smaller files).
        """
        if meshes not in ("visual", "collision"):
            raise ViewerError(f"meshes = {meshes!r} is not valid; valid: 'visual', 'collision'")
        from pinocchio.visualize import MeshcatVisualizer

        path = Path(urdf)
        if not path.is_file():
            raise ViewerError("URDF file not found; give the path of a .urdf file", path)
        dirs = [str(d) for d in package_dirs]
        try:
            model, collision, visual = pin.buildModelsFromUrdf(str(path), package_dirs=dirs)
        except ValueError as exc:
            raise ViewerError(f"cannot load the URDF: {exc}", path) from None
        config = pin.neutral(model) if q is None else np.asarray(q, dtype=float)
        if config.shape != (model.nq,):
            raise ViewerError(f"q has shape {config.shape}; the model has nq = {model.nq}", path)
        geometry = visual if meshes == "visual" else collision
        viz = MeshcatVisualizer(model, None, geometry)
        viz.initViewer(viewer=self.vis)
        # collision meshes carry no colour: draw them light grey
        color = None if meshes == "visual" else [0.62, 0.66, 0.72, 1.0]
        viz.loadViewerModel(rootNodeName=model.name or path.stem, visual_color=color)
        viz.display(config)
        placements = [
            viz.visual_data.oMg[i].translation for i in range(len(geometry.geometryObjects))
        ]
        joints = [viz.data.oMi[j].translation for j in range(model.njoints)]
        pts = np.array(placements + joints)
        pad = 0.1 * max(float(np.ptp(pts, axis=0).max()), 0.1)
        self._points[model.name or path.stem] = [np.vstack([pts - pad, pts + pad])]
        self.frame()

    def frame(
        self,
        *,
        azimuth: float = -60.0,
        elevation: float = 25.0,
        around: ArrayLike | None = None,
    ) -> None:
        """Fit the camera to everything drawn so far; see :func:`fit_camera`.

        Args:
            azimuth: Camera bearing about world z [deg].
            elevation: Camera height angle [deg].
            around: ``(k, 3)`` points to frame instead [m] (a close-up); the far
                plane still reaches everything drawn.
        """
        if not self._points:
            raise ViewerError("nothing drawn yet: call show, animate or show_urdf first")
        pts = np.vstack([p.reshape(-1, 3) for group in self._points.values() for p in group])
        focus = pts if around is None else np.asarray(around, dtype=float).reshape(-1, 3)
        cam = fit_camera(focus, azimuth=azimuth, elevation=elevation)
        if around is not None:
            reach = float(np.linalg.norm(pts - cam.position, axis=1).max())
            cam = cam._replace(far=max(cam.far, 1.5 * reach))
        self.camera = cam
        root = _Z_UP.copy()
        root[:3, 3] = _Z_UP[:3, :3] @ -cam.target
        self.vis["/"].set_transform(root)
        self.vis["/Cameras/default"].set_transform(translations(cam.target[None])[0])
        offset = cam.position - cam.target
        node = self.vis["/Cameras/default/rotated/<object>"]
        # the camera's parent is rotated +90 deg about x: (x, y, z) -> (x, z, -y)
        node.set_property("position", [offset[0], offset[2], -offset[1]])
        node.set_property("fov", cam.fov)
        node.set_property("near", cam.near)
        node.set_property("far", cam.far)
        node.set_property("zoom", 1.0)
        lo = pts.min(axis=0)
        grid = np.eye(4) * (1.4 * cam.extent / _GRID_SIZE)
        grid[3, 3] = 1.0
        grid[:3, 3] = [cam.target[0], cam.target[1], min(lo[2], 0.0) - 0.02 * cam.extent]
        self.vis["/Grid"].set_transform(grid)
        axes = np.eye(4) * (0.1 * cam.extent / _AXES_SIZE)
        axes[3, 3] = 1.0
        self.vis["/Axes"].set_transform(axes)
        lights = np.eye(4) * (0.5 * cam.extent)
        lights[3, 3] = 1.0
        lights[:3, 3] = cam.target
        self.vis["/Lights"].set_transform(lights)
        for light in ("PointLightNegativeX", "PointLightPositiveX"):
            self.vis[f"/Lights/{light}/<object>"].set_property("distance", 0.0)

    # -- export ------------------------------------------------------------

    def legend_html(self) -> str:
        """HTML of the colour scale and notes shown over the scene."""
        parts = [f"<b>{html.escape(self.title)}</b>"]
        if self._scale is not None:
            s = self._scale
            parts.append(
                f"<div>cable tension [N] (viridis, linear; red = negative)</div>"
                f'<div class="ck-bar" style="background: {s.css_gradient()}"></div>'
                f'<div class="ck-ends"><span>{s.low:g}</span><span>{0.5 * (s.low + s.high):g}'
                f"</span><span>{s.high:g}</span></div>"
            )
        parts.extend(f"<div>{note}</div>" for note in self._notes)
        return "".join(parts)

    def embedded(self, key: str) -> EmbeddedScene:
        """This scene for a multi-scene page (:func:`~cablekit.viz.static_html.scene_page`)."""
        return EmbeddedScene(key, self.title, tuple(self.recorder.commands()), self.legend_html())

    def static_html(self) -> str:
        """The scene as one self-contained HTML page (no server needed)."""
        return scene_page(self.title, [self.embedded("main")])

    # -- internals ---------------------------------------------------------

    def _set_background(self) -> None:
        # meshcat 0.3.2 garbles background colours sent as commands; hide its
        # gradient instead and let the page's CSS paint behind the canvas.
        self.vis["/Background"].set_property("visible", False)

    def _parts(
        self,
        robot: CableRobot,
        qs: FloatArray,
        tensions: FloatArray | None,
        cable_points: Sequence[ArrayLike] | None,
    ) -> list[Part]:
        scene = scene_parts(robot, qs, tensions, cable_points, self.cable_radius)
        self._extra_points = scene.points
        if scene.scale is not None:
            self._scale = scene.scale
        return scene.parts

    def _draw(self, root: str, parts: list[Part]) -> None:
        import meshcat.geometry as mg

        self.vis[root].delete()
        self._points[root] = []
        for part in parts:
            node = self.vis[f"{root}/{part.path}"]
            color = part.color
            if part.rgb is not None:
                r, g, b = (int(round(255 * c)) for c in part.rgb[0])
                color = (r << 16) | (g << 8) | b
            kind = mg.MeshBasicMaterial if part.basic else mg.MeshLambertMaterial
            node.set_object(_geometry(part.shape), kind(color=color, opacity=part.opacity))
            node.set_transform(_matrix(part.position[0], part.quaternion[0], part.scale[0]))
            self._points[root].append(part.position)
        self._points[root].extend(self._extra_points)


def _geometry(shape: Shape) -> Any:
    """The meshcat object of a backend-neutral shape."""
    import meshcat.geometry as mg

    if shape.kind == "sphere":
        return mg.Sphere(shape.size[0])
    if shape.kind == "cylinder":
        height, top, bottom = shape.size
        if top == bottom:
            return mg.Cylinder(height, top)
        return mg.Cylinder(height, radiusTop=top, radiusBottom=bottom)
    if shape.kind == "box":
        return mg.Box(list(shape.size))
    if shape.kind == "mesh":
        return mg.TriangularMeshGeometry(shape.vertices, shape.faces)
    raise ViewerError(f"unknown shape {shape.kind!r}; valid: sphere, cylinder, box, mesh")


class _TeeWindow:
    """Sends meshcat commands to a recorder and to a live meshcat server."""

    def __init__(self, recorder: SceneRecorder, live: Any) -> None:
        self.recorder = recorder
        self.live = live
        self.web_url = live.web_url

    def send(self, command: Any) -> None:
        self.recorder.send(command)
        self.live.send(command)
