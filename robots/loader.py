"""Locate bundled robots and load any robot into a :class:`CableRobot`."""

from __future__ import annotations

import importlib.metadata
import importlib.resources
import math
import os
from collections.abc import Sequence
from pathlib import Path

import pinocchio as pin

from cablekit.errors import (
    CablekitError,
    ConfigurationError,
    FrameNotFoundError,
    SpecError,
    UnknownRobotError,
)
from cablekit.robots.reading import read_text
from cablekit.robots.robot import CableRobot
from cablekit.robots.spec import (
    Cable,
    RobotSpec,
    check_cables,
    invalid_gravity,
    load_spec,
    short_repr,
)
from cablekit.robots.urdf import build_model, is_urdf_text

__all__ = [
    "BUNDLED_ROBOTS",
    "bundled_spec_path",
    "bundled_urdf_path",
    "example_robot_data_dir",
    "example_robot_urdf",
    "load_robot",
    "robot_from_spec",
    "spec_urdf",
]

#: Names accepted by :func:`load_robot` besides file paths.
BUNDLED_ROBOTS = ("cdpr6", "cogiro8", "arm8")

#: example-robot-data URDFs by short name (relative to its ``robots`` folder).
_EXAMPLE_ROBOTS = {
    "ur3": "ur_description/urdf/ur3_robot.urdf",
    "ur5": "ur_description/urdf/ur5_robot.urdf",
    "ur10": "ur_description/urdf/ur10_robot.urdf",
    "panda": "panda_description/urdf/panda.urdf",
    "double_pendulum": "double_pendulum_description/urdf/double_pendulum.urdf",
}


def _urdf_dir() -> Path:
    return Path(str(importlib.resources.files("cablekit.urdf")))


def bundled_urdf_path(name: str) -> Path:
    """Path of a bundled URDF (``"cdpr6"``, ``"cogiro8"`` or ``"arm8"``)."""
    if name not in BUNDLED_ROBOTS:
        raise UnknownRobotError(name, BUNDLED_ROBOTS)
    return _urdf_dir() / f"{name}.urdf"


def bundled_spec_path(name: str) -> Path:
    """Path of a bundled robot spec."""
    if name not in BUNDLED_ROBOTS:
        raise UnknownRobotError(name, BUNDLED_ROBOTS)
    return Path(str(importlib.resources.files("cablekit.robots"))) / "specs" / f"{name}.toml"


def example_robot_data_dir() -> Path:
    """The ``robots`` folder of the installed example-robot-data package.

    Located from the distribution's install path (6.x ships the robot files
    under ``cmeel.prefix/share/example-robot-data/robots``).
    """
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        raise CablekitError(
            "example-robot-data is not installed; `pip install example-robot-data`"
        ) from None
    path = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))
    if not path.is_dir():
        raise CablekitError(f"example-robot-data has no robots folder at {path}")
    return path


def example_robot_urdf(name: str) -> Path:
    """URDF path of an example-robot-data robot (``"ur5"``, ``"panda"``, ...)."""
    root = example_robot_data_dir()
    if name in _EXAMPLE_ROBOTS:
        return root / _EXAMPLE_ROBOTS[name]
    matches = sorted(root.glob(f"*/urdf/{name}.urdf"))
    if matches:
        return matches[0]
    raise UnknownRobotError(name, sorted(_EXAMPLE_ROBOTS))


def spec_urdf(spec: RobotSpec) -> str:
    """The URDF text of a spec: generated from its ``[platform]`` table, else its file's text.

    Raises:
        URDFError: The spec's URDF file cannot be read.
    """
    if spec.platform is not None:
        from cablekit.robots.generate import platform_urdf

        return platform_urdf(spec.platform)
    assert spec.urdf is not None  # parse_spec requires urdf or [platform]
    from cablekit.errors import URDFError

    return read_text(spec.urdf, URDFError, "URDF file")


def robot_from_spec(spec: RobotSpec, *, urdf_path: Path | None = None) -> CableRobot:
    """Build the robot a parsed spec describes.

    A ``[platform]`` spec's URDF is generated (:func:`spec_urdf`); its robot
    has ``urdf_path = None`` unless ``urdf_path`` names a file that holds
    exactly that text (the bundled cdpr6 and cogiro8 do, so placo and other
    tools that want a file get one).

    Errors found only once the model exists (a neutral of the wrong length,
    an unknown Euler joint, a route through a missing frame, a ``kind`` the
    geometry contradicts) carry the spec file and the line of the offending
    key or ``[[cables]]`` table.

    Raises:
        URDFError: The spec's URDF is malformed.
        SpecError: ``neutral``, ``euler_joints`` or ``kind`` do not fit the model.
        FrameNotFoundError: An Euler joint or a route frame is not in the
            model; the message starts with the spec's ``path:line``.
    """
    if spec.platform is not None:
        text = spec_urdf(spec)
        model, _ = build_model(text)
        path = urdf_path if urdf_path is not None and _holds(urdf_path, text) else None
    else:
        assert spec.urdf is not None
        model, path = build_model(spec.urdf)
    _check_spec_against_model(spec, model)
    try:
        return CableRobot(
            model,
            spec.cables,
            name=spec.name,
            gravity=spec.gravity,
            neutral=spec.neutral,
            euler_joints=spec.euler_joints,
            urdf_path=path,
            hardware=spec.hardware,
            kind=spec.kind,
        )
    except FrameNotFoundError:
        raise
    except SpecError as exc:
        if exc.path is not None or spec.source is None:
            raise
        raise type(exc)(exc.message, spec.source) from exc
    except ConfigurationError as exc:
        if spec.source is None:
            raise
        line = spec.lines.get("kind") if "kind =" in str(exc) else None
        raise SpecError(str(exc), spec.source, line) from exc


def _holds(path: Path, text: str) -> bool:
    try:
        return path.read_text(encoding="utf-8") == text
    except (OSError, UnicodeDecodeError):
        return False


def _check_spec_against_model(spec: RobotSpec, model: pin.Model) -> None:
    """Raise located errors for the parts of ``spec`` that only the model can check."""
    source, lines = spec.source, spec.lines
    if spec.neutral is not None and len(spec.neutral) != model.nq:
        raise SpecError(
            f"neutral has {len(spec.neutral)} values; the model "
            f"{spec.urdf.name if spec.urdf else spec.name} has "
            f"nq = {model.nq} (joints {', '.join(list(model.names)[1:])})",
            source,
            lines.get("neutral"),
        )
    if spec.neutral is not None:
        for name, joint in zip(list(model.names)[1:], list(model.joints)[1:]):
            if joint.nq != 1:  # a quaternion's limits are not a box
                continue
            k = int(joint.idx_q)
            value, low, high = (
                spec.neutral[k],
                model.lowerPositionLimit[k],
                model.upperPositionLimit[k],
            )
            if not low <= value <= high:
                raise SpecError(
                    f"neutral[{k}] = {value} is outside the limits of joint {name!r}; "
                    f"valid: {low:g} <= neutral[{k}] <= {high:g}",
                    source,
                    lines.get("neutral"),
                )
            if len(spec.euler_joints) == 3 and name == spec.euler_joints[1]:
                if abs(value) >= math.pi / 2:
                    raise SpecError(
                        f"neutral[{k}] = {value} puts euler joint {name!r} at gimbal lock; "
                        f"valid: |neutral[{k}]| < pi/2",
                        source,
                        lines.get("neutral"),
                    )
    joint_names = list(model.names)[1:]
    for index, joint in enumerate(spec.euler_joints):
        if not model.existJointName(joint):
            raise FrameNotFoundError(
                joint, joint_names, context=f"{spec.where('euler_joints')}{spec.name}: euler joint"
            )
        if index == 1 and model.joints[model.getJointId(joint)].nq != 1:
            raise SpecError(
                f"euler joint {joint!r} must have nq = 1", source, lines.get("euler_joints")
            )
    frames: list[str] | None = None
    for index, cable in enumerate(spec.cables):
        for frame in cable.route:
            if not model.existFrame(frame):
                frames = frames or [f.name for f in model.frames]
                where = spec.where(f"cables[{index}]")
                raise FrameNotFoundError(
                    frame, frames, context=f"{where}{spec.name}: cable {cable.name!r}"
                )


def _is_file(path: Path) -> bool:
    try:
        return path.is_file()
    except (OSError, ValueError):  # a name too long for the file system, a NUL byte
        return False


def load_robot(
    robot: str | os.PathLike[str],
    cables: Sequence[Cable] = (),
    *,
    gravity: float = 9.81,
) -> CableRobot:
    """Load a robot by name, spec file, URDF file or URDF text.

    Args:
        robot: ``"cdpr6"``, ``"cogiro8"``, ``"arm8"``; the path of a robot spec
            (``.toml``) or of a URDF (``.urdf``/``.xml``); or URDF XML text.
        cables: Cables for a URDF (a spec file brings its own).
        gravity: Magnitude of gravity along -z for a URDF [m/s^2]; finite, >= 0.

    Returns:
        The robot with its Pinocchio model, data and cables.

    Raises:
        UnknownRobotError: ``robot`` is neither a known name nor a file (or
            not a string or path at all).
        SpecError, URDFError: The spec or URDF is malformed, or ``cables`` is
            not a sequence of :class:`Cable`.
        ConfigurationError: ``gravity`` is not finite and >= 0.
        FrameNotFoundError: A cable route names a missing frame.
    """
    if not isinstance(robot, (str, os.PathLike)) or not isinstance(os.fspath(robot), str):
        raise UnknownRobotError(short_repr(robot), BUNDLED_ROBOTS, type(robot).__name__)
    cables = check_cables(cables)
    if isinstance(robot, str) and robot in BUNDLED_ROBOTS:
        if cables:
            raise SpecError(f"{robot!r} brings its own cables; pass a URDF to give cables")
        spec = load_spec(bundled_spec_path(robot), _urdf_dir())
        return robot_from_spec(spec, urdf_path=bundled_urdf_path(robot))
    urdf = isinstance(robot, str) and is_urdf_text(robot)
    path = Path(robot)
    if not urdf and not _is_file(path):
        raise UnknownRobotError(short_repr(str(robot), 200)[1:-1], BUNDLED_ROBOTS)
    if not urdf and path.suffix == ".toml":
        if cables:
            raise SpecError("a spec file brings its own cables; do not also pass cables", path)
        return robot_from_spec(load_spec(path, _urdf_dir()))
    if not urdf and path.suffix not in (".urdf", ".xml"):
        raise SpecError(
            f"unknown file type {path.suffix!r}; valid: .toml (spec), .urdf or .xml", path
        )
    problem = invalid_gravity(gravity)
    if problem:
        raise ConfigurationError(problem)
    if urdf:
        return CableRobot.from_urdf(str(robot), cables, gravity=gravity)
    return CableRobot.from_urdf(path, cables, name=path.stem, gravity=gravity)
