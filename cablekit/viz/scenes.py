"""The standard scenes: each bundled robot at rest, the seed trajectories, any URDF.

Each function returns a :class:`MeshcatViewer` holding the scene; save it
with ``viewer.save_html(path)`` or embed it with ``viewer.embedded(key)``.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from cablekit.arrays import FloatArray
from cablekit.errors import ViewerError
from cablekit.robots import CableRobot, example_robot_data_dir, example_robot_urdf, load_robot
from cablekit.viz.cable_state import heavy_cables
from cablekit.viz.meshcat_scene import MeshcatViewer
from cablekit.viz.parts import robot_kind

__all__ = [
    "Trajectory",
    "arm_scene",
    "platform_scene",
    "read_trajectory_csv",
    "seed_circle",
    "urdf_scene",
]


#: Columns of a platform trajectory file, and their q index (q = x, y, z, yaw, pitch, roll).
PLATFORM_COLUMNS = {"x": 0, "y": 1, "z": 2, "yaw": 3, "pitch": 4, "roll": 5}
#: Time between configurations of a file without a ``t`` column [s].
DEFAULT_STEP = 1.0


class Trajectory(NamedTuple):
    """Samples of a robot's motion.

    Attributes:
        t: ``(n,)`` times [s].
        q: ``(n, nq)`` configurations.
        v: ``(n, nv)`` velocities (``None``: derive by finite differences).
        a: ``(n, nv)`` accelerations (``None``: derive by finite differences).
        tensions: ``(n, m)`` tensions from the file [N], or ``None``.
    """

    t: FloatArray
    q: FloatArray
    v: FloatArray | None = None
    a: FloatArray | None = None
    tensions: FloatArray | None = None


def seed_circle(samples: int = 121) -> Trajectory:
    """The circle of Yan & Shang 2015, with its exact velocities and accelerations.

    x = 20 + 3 sin(0.1 t), y = 20 + 3 cos(0.1 t), z = 150 m, roll = -pi,
    for t in [0, 20 pi] s.
    """
    t = np.linspace(0.0, 20.0 * math.pi, samples)
    q = np.zeros((samples, 6))
    q[:, 0] = 20 + 3 * np.sin(0.1 * t)
    q[:, 1] = 20 + 3 * np.cos(0.1 * t)
    q[:, 2] = 150.0
    q[:, 5] = -math.pi
    v = np.zeros_like(q)
    v[:, 0] = 0.3 * np.cos(0.1 * t)
    v[:, 1] = -0.3 * np.sin(0.1 * t)
    a = np.zeros_like(q)
    a[:, 0] = -0.03 * np.sin(0.1 * t)
    a[:, 1] = -0.03 * np.cos(0.1 * t)
    return Trajectory(np.asarray(t, dtype=float), q, v, a)


def _is_platform(robot: CableRobot) -> bool:
    return robot_kind(robot) == "platform"


def platform_scene(
    robot: CableRobot | str,
    q: ArrayLike | None = None,
    trajectory: Trajectory | None = None,
    *,
    speed: float = 4.0,
    title: str | None = None,
    serve: bool = False,
) -> MeshcatViewer:
    """A platform robot (cdpr6, cogiro8) at ``q`` or along ``trajectory``.

    Cables hang as catenaries (tensions from catenary inverse dynamics) when
    they have weight and the solve succeeds, else they are straight.

    Args:
        robot: The robot or its name.
        q: Configuration (default: the neutral one); ignored with a trajectory.
        trajectory: Motion to animate; its velocities/accelerations default
            to finite differences of q.
        speed: Playback speed factor of the animation [-].
        title: Scene title.
        serve: Also start a live meshcat server (see :class:`MeshcatViewer`).
    """
    bot = load_robot(robot) if isinstance(robot, str) else robot
    if trajectory is None:
        qs = np.atleast_2d(bot.neutral() if q is None else np.asarray(q, dtype=float))
        drawing = heavy_cables(bot, qs)
        viewer = MeshcatViewer(serve=serve, title=title or f"{bot.name}: {drawing.model} cables")
        viewer.show(
            bot, qs[0], tensions=drawing.tensions[0], cable_points=[p[0] for p in drawing.points]
        )
        return viewer
    v, a = _derivatives(trajectory)
    drawing = heavy_cables(bot, trajectory.q, v, a)
    viewer = MeshcatViewer(
        serve=serve, title=title or f"{bot.name}: trajectory, {drawing.model} cables"
    )
    viewer.animate(
        bot,
        trajectory.t,
        trajectory.q,
        tensions=drawing.tensions,
        cable_points=drawing.points,
        speed=speed,
    )
    return viewer


def arm_scene(
    q: ArrayLike | None = None,
    trajectory: Trajectory | None = None,
    *,
    robot: CableRobot | None = None,
    title: str | None = None,
    serve: bool = False,
) -> MeshcatViewer:
    """The arm at ``q`` or stepping through ``trajectory``'s configurations.

    Tensions come from the trajectory when it has them, else from static
    equilibrium (:func:`~cablekit.viz.cable_state.static_tensions`).
    """
    bot = robot or load_robot("arm8")
    if trajectory is None:
        config = bot.neutral() if q is None else np.asarray(q, dtype=float)
        viewer = MeshcatViewer(serve=serve, title=title or f"{bot.name}: static tensions")
        viewer.show(bot, config)
        return viewer
    viewer = MeshcatViewer(
        serve=serve, title=title or f"{bot.name}: {len(trajectory.t)} configurations"
    )
    viewer.animate(bot, trajectory.t, trajectory.q, tensions=trajectory.tensions)
    return viewer


def urdf_scene(
    name_or_path: str | Path = "ur5", q: ArrayLike | None = None, *, meshes: str = "visual"
) -> MeshcatViewer:
    """Any URDF through Pinocchio's ``MeshcatVisualizer`` (default: example-robot-data's UR5).

    ``meshes="collision"`` draws the (usually much smaller) collision meshes.
    """
    path = Path(name_or_path)
    if not path.is_file():
        path = example_robot_urdf(str(name_or_path))
    share = example_robot_data_dir().parent.parent
    viewer = MeshcatViewer(title=f"{path.stem} ({meshes} meshes, Pinocchio MeshcatVisualizer)")
    viewer.show_urdf(path, q, package_dirs=[share, path.parent], meshes=meshes)
    return viewer


def _derivatives(tr: Trajectory) -> tuple[FloatArray, FloatArray]:
    if tr.v is not None and tr.a is not None:
        return tr.v, tr.a
    if len(tr.t) < 3:
        zeros = np.zeros_like(tr.q)
        return zeros, zeros
    v = np.gradient(tr.q, tr.t, axis=0)
    return v, np.gradient(v, tr.t, axis=0)


def _read_rows(file: Path) -> list[tuple[int, list[str]]]:
    """The CSV rows of ``file`` with their 1-based line numbers (blank data rows dropped)."""
    try:
        data = file.read_bytes()
    except OSError as exc:
        raise ViewerError(f"cannot read the trajectory: {exc.strerror}", file) from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise ViewerError(
            f"the trajectory is not UTF-8 text (byte 0x{data[exc.start]:02x}: {exc.reason}); "
            "save it as UTF-8",
            file,
            line,
        ) from None
    reader = csv.reader(text.splitlines())
    rows: list[tuple[int, list[str]]] = []
    for row in reader:
        if not rows or any(cell.strip() for cell in row):
            rows.append((reader.line_num, row))
    return rows


def read_trajectory_csv(path: str | Path, robot: CableRobot) -> Trajectory:
    """Read a trajectory file for ``robot``.

    Platform robots need columns ``t,x,y,z,roll,pitch,yaw`` (``cdpr_circle.csv``);
    other robots need ``q1..q<nq>`` (``arm_stiffness_map.csv``), with ``t``
    optional (default one configuration per second) and tensions ``t1..t<m>``
    optional. Other columns are ignored. Every value read must be finite,
    each configuration within the model's joint limits and each tension >= 0.

    Raises:
        ViewerError: Unreadable or non-UTF-8 file, missing columns, non-numeric
            or non-finite values, a configuration outside the joint limits, a
            negative tension (each with ``file:line``).
    """
    file = Path(path)
    rows = _read_rows(file)
    if not rows or not rows[0][1]:
        raise ViewerError("the trajectory file is empty; it needs a header row", file)
    header = [h.strip() for h in rows[0][1]]
    body = rows[1:]
    if not body:
        raise ViewerError("the trajectory file has a header but no data rows", file)
    platform = _is_platform(robot)
    if platform:
        needed = ["t", *PLATFORM_COLUMNS]
    else:
        needed = [f"q{i + 1}" for i in range(robot.nq)]
    missing = [c for c in needed if c not in header]
    if missing:
        raise ViewerError(
            f"missing columns {', '.join(missing)} for {robot.name}; the file has "
            f"{', '.join(header)}; needed: {', '.join(needed)}",
            file,
        )
    index = {name: k for k, name in enumerate(header)}
    tension_cols = [f"t{i + 1}" for i in range(robot.num_cables)]
    wanted = needed + (["t"] if "t" in index and "t" not in needed else [])
    if not platform and all(c in index for c in tension_cols):
        wanted += tension_cols
    values = np.empty((len(body), len(wanted)))
    for r, (line, row) in enumerate(body):
        for k, name in enumerate(wanted):
            cell = row[index[name]] if index[name] < len(row) else "<missing>"
            try:
                values[r, k] = float(cell)
            except ValueError:
                raise ViewerError(
                    f"column {name!r}: {cell!r} is not a number", file, line
                ) from None
            if not math.isfinite(values[r, k]):
                raise ViewerError(
                    f"column {name!r}: {cell.strip()!r}; valid: a finite number", file, line
                )
    col = {name: values[:, k] for k, name in enumerate(wanted)}
    lines = [line for line, _ in body]
    if platform:
        q: FloatArray = np.zeros((len(body), robot.nq))
        names = [""] * robot.nq
        for name, j in PLATFORM_COLUMNS.items():
            q[:, j] = col[name]
            names[j] = name
    else:
        names = [f"q{i + 1}" for i in range(robot.nq)]
        q = np.stack([col[name] for name in names], axis=1)
    _check_limits(q, robot, names, file, lines)
    t = col["t"] if "t" in col else DEFAULT_STEP * np.arange(len(body), dtype=float)
    if len(t) > 1 and np.any(np.diff(t) <= 0):
        r = int(np.argmax(np.diff(t) <= 0)) + 1
        raise ViewerError("column 't' must increase from row to row", file, lines[r])
    tensions = (
        np.stack([col[c] for c in tension_cols], axis=1)
        if not platform and all(c in col for c in tension_cols)
        else None
    )
    if tensions is not None and np.any(tensions < 0):
        r, c = np.argwhere(tensions < 0)[0]
        raise ViewerError(
            f"column {tension_cols[c]!r}: tension {tensions[r, c]:g} N; valid: >= 0 "
            "(a cable can only pull)",
            file,
            lines[r],
        )
    robot.check_configuration(q)
    return Trajectory(t, q, tensions=tensions)


def _check_limits(
    q: FloatArray, robot: CableRobot, names: list[str], file: Path, lines: list[int]
) -> None:
    """Refuse configurations outside the model's joint limits (``names``: the file's columns)."""
    lower = np.asarray(robot.model.lowerPositionLimit, dtype=float)
    upper = np.asarray(robot.model.upperPositionLimit, dtype=float)
    slack = 1e-9 * (1.0 + np.maximum(np.abs(lower), np.abs(upper)))  # rounding of the file
    outside = (q < lower - slack) | (q > upper + slack)
    if outside.any():
        r, j = np.argwhere(outside)[0]
        raise ViewerError(
            f"column {names[j]!r} (joint {robot.joint_names[j]}): {q[r, j]:g} is outside "
            f"the joint limits [{lower[j]:g}, {upper[j]:g}]",
            file,
            lines[r],
        )
