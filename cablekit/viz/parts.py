"""What a viewer draws of a cable robot, independent of the drawing backend.

:func:`scene_parts` turns a robot and its configurations into parts
(:class:`Part`): unit primitives (:class:`Shape`: a sphere, a cylinder or
frustum, a box, a triangle mesh) placed by a position, a quaternion and a
scale at every configuration, with a colour (per frame for the cables,
coloured by tension). A backend (meshcat:
:class:`~cablekit.viz.meshcat_scene.MeshcatViewer`) only turns shapes into
its objects and placements into its transforms, so an animation moves
transforms and colours alone (a cable polyline of fixed point count is a
chain of cylinder segments that follows the changing shape).

What is drawn follows :func:`robot_kind`: ``"platform"`` (the fixed anchors
and posts, the platform — cdpr6: a frustum whose rims pass through the
attachment circles, as in Fig. 1 of Yan & Shang 2015; others: the convex hull of
the attachments —, the attachments), ``"arm"`` (discs, links, universal
joints and the tool of the arm spec's modules) or ``"serial"`` (a skeleton
of the joints).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from cablekit.arrays import FloatArray
from cablekit.errors import ViewerError
from cablekit.robots import CableRobot
from cablekit.viz.cable_state import check_cable_points, static_tensions
from cablekit.viz.colors import TensionColorScale

__all__ = [
    "PLATFORM_FRAME",
    "Kinematics",
    "Part",
    "Scene",
    "Shape",
    "box",
    "cylinder",
    "mesh",
    "robot_kind",
    "scene_parts",
    "sphere",
    "translations",
]


#: Frame of a platform robot's moving body.
PLATFORM_FRAME = "platform"

_STRUCTURE = 0x9AA3AD
_PLATFORM = 0xC8793A
_LINK = 0x5B6B7B
_DISC = 0xD8DEE6
_JOINT = 0x34495E


class Shape(NamedTuple):
    """A unit primitive, before placement (backend-neutral).

    ``kind`` is ``"sphere"`` (``size = (radius,)``), ``"cylinder"`` along its
    local y axis (``size = (height, radius_top, radius_bottom)``; a frustum
    when the radii differ), ``"box"`` (``size`` = the three side lengths) or
    ``"mesh"`` (``vertices`` ``(k, 3)``, ``faces`` ``(f, 3)`` indices) [m].
    """

    kind: str
    size: tuple[float, ...] = ()
    vertices: FloatArray | None = None
    faces: NDArray[np.int_] | None = None


def sphere(radius: float) -> Shape:
    """A sphere of ``radius`` [m]."""
    return Shape("sphere", (float(radius),))


def cylinder(height: float, radius_top: float, radius_bottom: float | None = None) -> Shape:
    """A cylinder (a frustum when ``radius_bottom`` differs) along local y [m]."""
    bottom = radius_top if radius_bottom is None else radius_bottom
    return Shape("cylinder", (float(height), float(radius_top), float(bottom)))


def box(sides: ArrayLike) -> Shape:
    """A box of the three ``sides`` [m]."""
    return Shape("box", tuple(float(x) for x in np.asarray(sides, dtype=float).reshape(3)))


def mesh(vertices: ArrayLike, faces: ArrayLike) -> Shape:
    """A triangle mesh of ``vertices`` ``(k, 3)`` [m] and ``faces`` ``(f, 3)``."""
    return Shape(
        "mesh", vertices=np.asarray(vertices, dtype=float), faces=np.asarray(faces, dtype=int)
    )


class Part(NamedTuple):
    """A primitive placed in the world at each of n frames."""

    path: str
    shape: Shape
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


def _segments(path: str, a: FloatArray, b: FloatArray, radius: float, **kw: Any) -> Part:
    """A cylinder of ``radius`` from ``a`` to ``b`` ((n, 3) each) at every frame."""
    delta = b - a
    length = np.maximum(np.linalg.norm(delta, axis=-1), 1e-9)
    scale = np.stack([np.ones_like(length), length, np.ones_like(length)], axis=-1)
    return Part(
        path, cylinder(1.0, radius), position=0.5 * (a + b), quaternion=_y_to(delta),
        scale=scale, **kw,
    )  # fmt: skip


def _fixed(path: str, shape: Shape, color: int, placements: FloatArray, **kw: Any) -> Part:
    """A primitive rigidly placed by ``placements`` ((n, 4, 4) world transforms)."""
    n = len(placements)
    return Part(
        path, shape, color, kw.pop("opacity", 1.0), placements[:, :3, 3],
        _quaternions(placements[:, :3, :3]), np.ones((n, 3)), **kw,
    )  # fmt: skip


def translations(points: FloatArray) -> FloatArray:
    """(n, 4, 4) pure translations to ``points`` (n, 3) [m]."""
    out = np.tile(np.eye(4), (len(points), 1, 1))
    out[:, :3, 3] = points
    return out


def _rot(axis: str, angle: float) -> FloatArray:
    out = np.eye(4)
    out[:3, :3] = {"x": pin.utils.rotate("x", angle), "z": pin.utils.rotate("z", angle)}[axis]
    return out


class Kinematics:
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


class Scene(NamedTuple):
    """The parts of a robot, the points a camera should frame, the cables' colour scale."""

    parts: list[Part]
    points: list[FloatArray]
    scale: TensionColorScale | None


def robot_kind(robot: CableRobot) -> str:
    """What to draw: ``"platform"``, ``"arm"`` or ``"serial"``.

    The robot's kind comes from its spec (``CableRobot.kind``: ``"platform"``
    or ``"serial"``); a serial robot with the arm spec's module frames
    (``j1_prox`` ... and a ``tool``) is drawn as the arm, any other as a
    skeleton of its joints.
    """
    if robot.kind == "platform":
        return "platform"
    return "arm" if {"j1_prox", "tool"} <= set(robot.frame_names) else "serial"


def scene_parts(
    robot: CableRobot,
    qs: FloatArray,
    tensions: FloatArray | None,
    cable_points: Sequence[ArrayLike] | None,
    cable_radius: float | None = None,
) -> Scene:
    """Everything to draw of ``robot`` over the configurations ``qs`` ``(n, nq)``.

    What is drawn follows :func:`robot_kind`; then the cables, coloured by
    ``tensions`` ``(n, m)`` [N] (default: statics), along ``cable_points``
    (per cable ``(n, k, 3)`` polylines) or their routes.

    Raises:
        ViewerError: Tensions or cable points of the wrong shape.
    """
    n = len(qs)
    kin = Kinematics(robot, qs)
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
    kind = robot_kind(robot)
    if kind == "platform":
        everything.append(ground_points(robot, kin))
    extent = float(np.ptp(np.vstack(everything), axis=0).max())
    extent = max(extent, 1e-3)
    if kind == "platform":
        parts = platform_parts(robot, kin, extent)
    elif kind == "arm":
        parts = arm_parts(robot, kin)
    else:
        parts = skeleton_parts(robot, kin, extent)
    scale = None
    if robot.num_cables:
        radius = cable_radius or extent / 700.0
        cables, scale = cable_parts(robot, points, tensions, radius)
        parts += cables
    return Scene(parts, everything, scale)


def ground_points(robot: CableRobot, kin: Kinematics) -> FloatArray:
    anchors = [f for f in robot.frame_names if f.startswith("anchor_")]
    pts = np.array([kin.position(a)[0] for a in anchors]).reshape(-1, 3)
    ground = pts.copy()
    ground[:, 2] = 0.0
    return np.vstack([pts, ground])


def cable_parts(
    robot: CableRobot,
    points: list[FloatArray],
    tensions: FloatArray,
    radius: float,
) -> tuple[list[Part], TensionColorScale]:
    """Tube segments of every cable polyline, coloured by tension, and the colour scale."""
    per_segment = _segment_tensions(robot, points, tensions)
    scale = TensionColorScale.for_tensions(np.concatenate([t.ravel() for t in per_segment]))
    parts = []
    for name, pts, seg_t in zip(robot.cable_names, points, per_segment):
        pts3 = pts if pts.ndim == 3 else pts[None]
        rgb = scale.rgb(seg_t)  # (n, k - 1, 3)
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
    return parts, scale


def platform_parts(robot: CableRobot, kin: Kinematics, extent: float) -> list[Part]:
    parts: list[Part] = []
    anchors = sorted(
        (f for f in robot.frame_names if f.startswith("anchor_")),
        key=lambda f: int(f.split("_")[1]) if f.split("_")[1].isdigit() else 0,
    )
    size = extent / 120.0
    for a in anchors:
        p = kin.position(a)
        parts.append(_fixed(f"anchors/{a}", sphere(size), _JOINT, translations(p)))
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
            _fixed(f"attachments/{f}", sphere(knob), _JOINT, translations(kin.position(f)))
        )
    frustum = _frustum(local)
    if frustum is not None:
        radius_bottom, radius_top, z_bottom, z_top = frustum
        height = z_top - z_bottom
        shape = cylinder(height, radius_top, radius_bottom)
        offset = _rot("x", math.pi / 2)
        offset[2, 3] = 0.5 * (z_top + z_bottom)
        parts.append(_fixed("platform", shape, _PLATFORM, platform @ offset))
    elif len(local) >= 4:
        from scipy.spatial import ConvexHull, QhullError

        try:
            hull = ConvexHull(local)
            shape = mesh(local, hull.simplices)
        except QhullError:
            shape = box(np.ptp(local, axis=0) + size)
        parts.append(_fixed("platform", shape, _PLATFORM, platform, opacity=0.9))
    else:
        parts.append(_fixed("platform", box([size * 4] * 3), _PLATFORM, platform))
    return parts


def arm_parts(robot: CableRobot, kin: Kinematics) -> list[Part]:
    model = robot.model
    parts: list[Part] = []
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
    disc = cylinder(disc_thickness, disc_radius)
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
        parts.append(_segments(f"links/link{k}", start, stop, 0.3 * hole, color=_LINK, opacity=1.0))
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
        parts.append(_fixed(f"ujoints/{name}_centre", sphere(0.3 * hole), _JOINT, placement))
    parts.append(_fixed("tool", sphere(0.35 * hole), 0xE74C3C, kin.frame("tool")))
    return parts


def skeleton_parts(robot: CableRobot, kin: Kinematics, extent: float) -> list[Part]:
    model = robot.model
    parts: list[Part] = []
    radius = extent / 80.0
    for j in range(1, model.njoints):
        parent = model.parents[j]
        a, b = kin.oMi[:, parent, :3, 3], kin.oMi[:, j, :3, 3]
        if np.linalg.norm(b - a, axis=-1).max() > 1e-9:
            parts.append(
                _segments(f"links/{model.names[j]}", a, b, radius / 2, color=_LINK, opacity=1.0)
            )
        parts.append(_fixed(f"joints/{model.names[j]}", sphere(radius), _JOINT, kin.oMi[:, j]))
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
