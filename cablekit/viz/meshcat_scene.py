"""meshcat backend of :class:`~cablekit.viz.viewer.Viewer`.

Scene tree (under meshcat's ``/meshcat``): ``<robot>/anchors``, ``posts``,
``platform`` (cdpr6: a frustum whose rims pass through the bottom and top
attachment circles, as in the seed paper's Fig. 1; other platforms: the
convex hull of their attachments), ``attachments``, ``cables/<name>/sNN``
(tube segments); for the arm ``links``, ``ujoints``, ``discs``, ``tool``.
Every drawn part is a unit primitive placed by a transform (position,
quaternion, scale), so an animation only animates transforms and colours:
a cable polyline of fixed point count becomes a chain of cylinder segments
whose transforms follow the changing shape (sagging cables included).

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
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from cablekit.errors import ViewerError
from cablekit.robots import CableRobot
from cablekit.viz.cable_state import check_cable_points, static_tensions
from cablekit.viz.colors import TensionColorScale
from cablekit.viz.framing import CameraView, fit_camera
from cablekit.viz.static_html import EmbeddedScene, SceneRecorder, scene_page
from cablekit.viz.viewer import Viewer

__all__ = ["MeshcatViewer"]

FloatArray = NDArray[np.float64]

#: Frame of a platform robot's moving body.
PLATFORM_FRAME = "platform"
#: meshcat's scene root is rotated so that z is up (three.js is y-up).
_Z_UP = np.array([[1.0, 0, 0, 0], [0, 0, 1, 0], [0, -1, 0, 0], [0, 0, 0, 1]])
#: Side of meshcat's default grid [m].
_GRID_SIZE = 20.0
#: Length of meshcat's default axes [m].
_AXES_SIZE = 0.5
#: Frames per second of the animation clock.
_FPS = 30.0

_STRUCTURE = 0x9AA3AD
_PLATFORM = 0xC8793A
_LINK = 0x5B6B7B
_DISC = 0xD8DEE6
_JOINT = 0x34495E


class _Part(NamedTuple):
    """A primitive placed in the world at each of n frames."""

    path: str
    geometry: Any
    color: int
    opacity: float
    position: FloatArray  # (n, 3) [m]
    quaternion: FloatArray  # (n, 4) x, y, z, w
    scale: FloatArray  # (n, 3) [-]
    rgb: FloatArray | None = None  # (n, 3) per-frame colour, or None
    basic: bool = False  # unlit material (exact colours)


def _quaternions(rotations: FloatArray) -> FloatArray:
    """(n, 3, 3) rotation matrices -> (n, 4) quaternions x, y, z, w."""
    return np.array([pin.Quaternion(np.asarray(r)).coeffs() for r in rotations]).reshape(-1, 4)


def _y_to(direction: FloatArray) -> FloatArray:
    """Quaternions (x, y, z, w) of the shortest rotations taking +y to ``direction``."""
    d = direction / np.maximum(np.linalg.norm(direction, axis=-1, keepdims=True), 1e-300)
    # q = (y x d, 1 + y . d), normalised; y x d = (d_z, 0, -d_x)
    q = np.stack([d[..., 2], np.zeros_like(d[..., 0]), -d[..., 0], 1.0 + d[..., 1]], axis=-1)
    flip = q[..., 3] < 1e-9
    q[flip] = (1.0, 0.0, 0.0, 0.0)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def _matrix(position: FloatArray, quaternion: FloatArray, scale: FloatArray) -> FloatArray:
    """Homogeneous transform of one pose (position, quaternion x y z w, scale)."""
    x, y, z, w = quaternion
    rot = pin.Quaternion(w, x, y, z).toRotationMatrix()
    out = np.eye(4)
    out[:3, :3] = rot * scale[None, :]
    out[:3, 3] = position
    return out


def _segments(path: str, a: FloatArray, b: FloatArray, radius: float, **kw: Any) -> _Part:
    """A cylinder of ``radius`` from ``a`` to ``b`` ((n, 3) each) at every frame."""
    import meshcat.geometry as mg

    delta = b - a
    length = np.maximum(np.linalg.norm(delta, axis=-1), 1e-9)
    scale = np.stack([np.ones_like(length), length, np.ones_like(length)], axis=-1)
    return _Part(
        path, mg.Cylinder(1.0, radius), position=0.5 * (a + b), quaternion=_y_to(delta),
        scale=scale, **kw,
    )  # fmt: skip


def _fixed(path: str, geometry: Any, color: int, placements: FloatArray, **kw: Any) -> _Part:
    """A primitive rigidly placed by ``placements`` ((n, 4, 4) world transforms)."""
    n = len(placements)
    return _Part(
        path, geometry, color, kw.pop("opacity", 1.0), placements[:, :3, 3],
        _quaternions(placements[:, :3, :3]), np.ones((n, 3)), **kw,
    )  # fmt: skip


def _translations(points: FloatArray) -> FloatArray:
    out = np.tile(np.eye(4), (len(points), 1, 1))
    out[:, :3, 3] = points
    return out


class _Kinematics:
    """World placements of frames and joints of ``robot`` over a batch of q."""

    def __init__(self, robot: CableRobot, qs: FloatArray) -> None:
        self.robot = robot
        model = robot.model
        data = model.createData()
        n = len(qs)
        self.oMf = np.empty((n, model.nframes, 4, 4))
        self.oMi = np.empty((n, model.njoints, 4, 4))
        for k, q in enumerate(qs):
            pin.framesForwardKinematics(model, data, q)
            for f in range(model.nframes):
                self.oMf[k, f] = data.oMf[f].homogeneous
            for j in range(model.njoints):
                self.oMi[k, j] = data.oMi[j].homogeneous

    def frame(self, name: str) -> FloatArray:
        """(n, 4, 4) placements of frame ``name``."""
        return self.oMf[:, self.robot.frame_id(name)]

    def position(self, name: str) -> FloatArray:
        """(n, 3) positions of frame ``name``."""
        return self.frame(name)[:, :3, 3]


def _has_frames(robot: CableRobot, *names: str) -> bool:
    return all(robot.model.existFrame(n) for n in names)


def _rot(axis: str, angle: float) -> FloatArray:
    out = np.eye(4)
    out[:3, :3] = {"x": pin.utils.rotate("x", angle), "z": pin.utils.rotate("z", angle)}[axis]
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
        self.vis["/Cameras/default"].set_transform(_translations(cam.target[None])[0])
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

    def _draw(self, root: str, parts: list[_Part]) -> None:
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
            node.set_object(part.geometry, kind(color=color, opacity=part.opacity))
            node.set_transform(_matrix(part.position[0], part.quaternion[0], part.scale[0]))
            self._points[root].append(part.position)
        self._points[root].extend(self._extra_points)

    def _parts(
        self,
        robot: CableRobot,
        qs: FloatArray,
        tensions: FloatArray | None,
        cable_points: Sequence[ArrayLike] | None,
    ) -> list[_Part]:
        n = len(qs)
        kin = _Kinematics(robot, qs)
        if cable_points is None:
            routes = robot.route_points(qs) if robot.num_cables else []
            points = [np.asarray(r) for r in routes]
        else:
            points = check_cable_points(robot, cable_points, n)
        if tensions is None:
            tensions = static_tensions(robot, qs)
        if tensions.shape != (n, robot.num_cables):
            raise ViewerError(
                f"{robot.name}: tensions have shape {tensions.shape}; valid: "
                f"({robot.num_cables},) for one configuration or ({n}, {robot.num_cables})"
            )
        everything: list[NDArray[np.float64]] = [
            np.asarray(p, dtype=float).reshape(-1, 3) for p in points
        ] + [np.asarray(kin.oMi[:, 1:, :3, 3], dtype=float).reshape(-1, 3)]
        if _has_frames(robot, PLATFORM_FRAME):
            everything.append(self._ground_points(robot, kin))
        self._extra_points = everything
        extent = float(np.ptp(np.vstack(everything), axis=0).max())
        extent = max(extent, 1e-3)
        if _has_frames(robot, PLATFORM_FRAME, "anchor_1"):
            parts = self._platform_parts(robot, kin, extent)
        elif _has_frames(robot, "j1_prox", "tool"):
            parts = self._arm_parts(robot, kin)
        else:
            parts = self._skeleton_parts(robot, kin, extent)
        if robot.num_cables:
            radius = self.cable_radius or extent / 700.0
            parts += self._cable_parts(robot, points, tensions, radius)
        return parts

    @staticmethod
    def _ground_points(robot: CableRobot, kin: _Kinematics) -> FloatArray:
        anchors = [f for f in robot.frame_names if f.startswith("anchor_")]
        pts = np.array([kin.position(a)[0] for a in anchors]).reshape(-1, 3)
        ground = pts.copy()
        ground[:, 2] = 0.0
        return np.vstack([pts, ground])

    def _cable_parts(
        self,
        robot: CableRobot,
        points: list[FloatArray],
        tensions: FloatArray,
        radius: float,
    ) -> list[_Part]:
        per_segment = _segment_tensions(robot, points, tensions)
        self._scale = TensionColorScale.for_tensions(
            np.concatenate([t.ravel() for t in per_segment])
        )
        parts = []
        for name, pts, seg_t in zip(robot.cable_names, points, per_segment):
            pts3 = pts if pts.ndim == 3 else pts[None]
            rgb = self._scale.rgb(seg_t)  # (n, k - 1, 3)
            for s in range(pts3.shape[1] - 1):
                parts.append(
                    _segments(
                        f"cables/{name}/s{s:02d}",
                        pts3[:, s],
                        pts3[:, s + 1],
                        radius,
                        color=0,
                        opacity=1.0,
                        rgb=rgb[:, s],
                        basic=True,
                    )  # fmt: skip
                )
        return parts

    def _platform_parts(self, robot: CableRobot, kin: _Kinematics, extent: float) -> list[_Part]:
        import meshcat.geometry as mg

        parts: list[_Part] = []
        anchors = sorted(
            (f for f in robot.frame_names if f.startswith("anchor_")),
            key=lambda f: int(f.split("_")[1]) if f.split("_")[1].isdigit() else 0,
        )
        size = extent / 120.0
        for a in anchors:
            p = kin.position(a)
            parts.append(_fixed(f"anchors/{a}", mg.Sphere(size), _JOINT, _translations(p)))
            foot = p.copy()
            foot[:, 2] = 0.0
            parts.append(_segments(f"posts/{a}", foot, p, size / 3, color=_STRUCTURE, opacity=1.0))
        platform = kin.frame(PLATFORM_FRAME)
        attach = [f for f in robot.frame_names if f.startswith("attach_")]
        inv = np.linalg.inv(platform[0])
        local = np.array([(inv @ kin.frame(f)[0])[:3, 3] for f in attach]).reshape(-1, 3)
        span = float(np.ptp(local, axis=0).max()) if len(local) > 1 else size
        knob = min(size / 2, 0.06 * span)
        for f in attach:
            parts.append(
                _fixed(f"attachments/{f}", mg.Sphere(knob), _JOINT, _translations(kin.position(f)))
            )
        frustum = _frustum(local)
        if frustum is not None:
            radius_bottom, radius_top, z_bottom, z_top = frustum
            height = z_top - z_bottom
            shape = mg.Cylinder(height, radiusTop=radius_top, radiusBottom=radius_bottom)
            offset = _rot("x", math.pi / 2)
            offset[2, 3] = 0.5 * (z_top + z_bottom)
            parts.append(_fixed("platform", shape, _PLATFORM, platform @ offset))
        elif len(local) >= 4:
            from scipy.spatial import ConvexHull, QhullError

            try:
                hull = ConvexHull(local)
                shape = mg.TriangularMeshGeometry(local, hull.simplices)
            except QhullError:
                shape = mg.Box(np.ptp(local, axis=0) + size)
            parts.append(_fixed("platform", shape, _PLATFORM, platform, opacity=0.9))
        else:
            parts.append(_fixed("platform", mg.Box([size * 4] * 3), _PLATFORM, platform))
        return parts

    def _arm_parts(self, robot: CableRobot, kin: _Kinematics) -> list[_Part]:
        import meshcat.geometry as mg

        model = robot.model
        parts: list[_Part] = []
        names = robot.frame_names
        modules = sorted(
            {int(f[1:].split("_")[0]) for f in names if f.startswith("j") and f.endswith("_prox")}
        )
        hole = 0.018  # [m], the spec's hole radius when the hole frames are missing
        if "j1_prox_h00" in names:
            local = np.linalg.inv(kin.frame("j1_prox")[0]) @ kin.frame("j1_prox_h00")[0]
            hole = float(np.linalg.norm(local[:3, 3]))
        disc_radius = 1.35 * hole
        disc_thickness = 0.15 * hole
        to_x = _rot("z", -math.pi / 2)  # cylinder axis (y) along the frame's x
        disc = mg.Cylinder(disc_thickness, disc_radius)
        for k in modules:
            for side in ("prox", "dist"):
                frame = f"j{k}_{side}"
                parts.append(
                    _fixed(f"discs/{frame}", disc, _DISC, kin.frame(frame) @ to_x, opacity=0.75)
                )
        # links: from each distal disc to the next proximal disc (or the tool)
        for k in modules:
            start = kin.position(f"j{k}_dist")
            stop = kin.position(f"j{k + 1}_prox") if k + 1 in modules else kin.position("tool")
            parts.append(
                _segments(f"links/link{k}", start, stop, 0.3 * hole, color=_LINK, opacity=1.0)
            )
        base = kin.frame("j1_prox")
        back = base @ _translation(-0.12 * disc_radius * 8, 0, 0)
        parts.append(
            _segments(
                "links/base",
                back[:, :3, 3],
                base[:, :3, 3],
                0.9 * disc_radius,
                color=_LINK,
                opacity=1.0,
            )
        )
        # universal joints: a sphere at the centre and a bar along each axis
        for j in range(1, model.njoints):
            name = model.names[j]
            centre = kin.oMi[:, j, :3, 3]
            axis = _joint_axis(model, j)
            if axis is None:
                continue
            placement = kin.oMi[:, j]
            direction = np.einsum("nij,j->ni", placement[:, :3, :3], axis)
            half = 0.7 * hole * direction
            parts.append(
                _segments(
                    f"ujoints/{name}",
                    centre - half,
                    centre + half,
                    0.18 * hole,
                    color=_JOINT,
                    opacity=1.0,
                )
            )
            parts.append(_fixed(f"ujoints/{name}_centre", mg.Sphere(0.3 * hole), _JOINT, placement))
        parts.append(_fixed("tool", mg.Sphere(0.35 * hole), 0xE74C3C, kin.frame("tool")))
        return parts

    def _skeleton_parts(self, robot: CableRobot, kin: _Kinematics, extent: float) -> list[_Part]:
        import meshcat.geometry as mg

        model = robot.model
        parts: list[_Part] = []
        radius = extent / 80.0
        for j in range(1, model.njoints):
            parent = model.parents[j]
            a, b = kin.oMi[:, parent, :3, 3], kin.oMi[:, j, :3, 3]
            if np.linalg.norm(b - a, axis=-1).max() > 1e-9:
                parts.append(
                    _segments(f"links/{model.names[j]}", a, b, radius / 2, color=_LINK, opacity=1.0)
                )
            parts.append(
                _fixed(f"joints/{model.names[j]}", mg.Sphere(radius), _JOINT, kin.oMi[:, j])
            )
        return parts


def _segment_tensions(
    robot: CableRobot, points: list[FloatArray], tensions: FloatArray
) -> list[FloatArray]:
    """Tension of every drawn segment, ``(n, k - 1)`` per cable [N].

    ``tensions`` are at the attachment end B (a polyline's last point). Along
    a heavy cable drawn with more than two points the tension grows with
    height, T = T_B + w (z - z_B) (exact for a catenary); weightless cables
    carry the same tension throughout.
    """
    out = []
    for c, (cable, pts) in enumerate(zip(robot.cables, points)):
        pts3 = pts if pts.ndim == 3 else pts[None]
        t_b = tensions[:, c, None]
        if cable.unit_weight > 0 and pts3.shape[1] > 2:
            z_mid = 0.5 * (pts3[:, 1:, 2] + pts3[:, :-1, 2])
            out.append(t_b + cable.unit_weight * (z_mid - pts3[:, -1:, 2]))
        else:
            out.append(np.repeat(t_b, pts3.shape[1] - 1, axis=1))
    return out


def _translation(x: float, y: float, z: float) -> FloatArray:
    out = np.eye(4)
    out[:3, 3] = (x, y, z)
    return out


def _joint_axis(model: pin.Model, j: int) -> FloatArray | None:
    """Axis of revolute joint ``j`` in its own frame, or ``None`` for other joints."""
    short = model.joints[j].shortname()
    for suffix, axis in (("RX", (1.0, 0, 0)), ("RY", (0, 1.0, 0)), ("RZ", (0, 0, 1.0))):
        if short.endswith(suffix):
            return np.array(axis)
    if "RevoluteUnaligned" in short:
        return np.asarray(model.joints[j].extract().axis, dtype=float)
    return None


def _frustum(local: FloatArray) -> tuple[float, float, float, float] | None:
    """Rims of a frustum through the attachments, or ``None``.

    Returns (radius_bottom, radius_top, z_bottom, z_top) when the attachments
    lie on two horizontal circles centred on the platform's z axis, each with
    at least 3 points.
    """
    if len(local) < 6:
        return None
    z = local[:, 2]
    z_bottom, z_top = z.min(), z.max()
    if z_top - z_bottom < 1e-6:
        return None
    bottom = np.abs(z - z_bottom) < 1e-6 * max(1.0, abs(z_bottom))
    top = np.abs(z - z_top) < 1e-6 * max(1.0, abs(z_top))
    if bottom.sum() < 3 or top.sum() < 3 or not (bottom | top).all():
        return None
    radii = np.linalg.norm(local[:, :2], axis=1)
    rb, rt = radii[bottom], radii[top]
    if np.ptp(rb) > 0.02 * rb.mean() or np.ptp(rt) > 0.02 * rt.mean():
        return None
    return float(rb.mean()), float(rt.mean()), float(z_bottom), float(z_top)


class _TeeWindow:
    """Sends meshcat commands to a recorder and to a live meshcat server."""

    def __init__(self, recorder: SceneRecorder, live: Any) -> None:
        self.recorder = recorder
        self.live = live
        self.web_url = live.web_url

    def send(self, command: Any) -> None:
        self.recorder.send(command)
        self.live.send(command)
