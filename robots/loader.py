"""Locate bundled robots and load any robot into a :class:`CableRobot`."""

from __future__ import annotations

import importlib.metadata
import importlib.resources
from collections.abc import Sequence
from pathlib import Path

from cablekit.errors import CablekitError, SpecError, UnknownRobotError
from cablekit.robots.robot import CableRobot
from cablekit.robots.spec import Cable, RobotSpec, load_spec
from cablekit.robots.urdf import is_urdf_text

__all__ = [
    "BUNDLED_ROBOTS",
    "bundled_spec_path",
    "bundled_urdf_path",
    "example_robot_data_dir",
    "example_robot_urdf",
    "load_robot",
    "robot_from_spec",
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


def robot_from_spec(spec: RobotSpec) -> CableRobot:
    """Build the robot a parsed spec describes."""
    return CableRobot.from_urdf(
        spec.urdf,
        spec.cables,
        name=spec.name,
        gravity=spec.gravity,
        neutral=spec.neutral,
        euler_joints=spec.euler_joints,
    )


def load_robot(
    robot: str | Path,
    cables: Sequence[Cable] = (),
    *,
    gravity: float = 9.81,
) -> CableRobot:
    """Load a robot by name, spec file, URDF file or URDF text.

    Args:
        robot: ``"cdpr6"``, ``"cogiro8"``, ``"arm8"``; the path of a robot spec
            (``.toml``) or of a URDF (``.urdf``/``.xml``); or URDF XML text.
        cables: Cables for a URDF (a spec file brings its own).
        gravity: Magnitude of gravity along -z for a URDF [m/s^2].

    Returns:
        The robot with its Pinocchio model, data and cables.

    Raises:
        UnknownRobotError: ``robot`` is neither a known name nor a file.
        SpecError, URDFError: The spec or URDF is malformed.
        FrameNotFoundError: A cable route names a missing frame.
    """
    if isinstance(robot, str) and robot in BUNDLED_ROBOTS:
        if cables:
            raise SpecError(f"{robot!r} brings its own cables; pass a URDF to give cables")
        return robot_from_spec(load_spec(bundled_spec_path(robot), _urdf_dir()))
    if isinstance(robot, str) and is_urdf_text(robot):
        return CableRobot.from_urdf(robot, cables, gravity=gravity)
    path = Path(robot)
    if not path.is_file():
        raise UnknownRobotError(str(robot), BUNDLED_ROBOTS)
    if path.suffix == ".toml":
        if cables:
            raise SpecError("a spec file brings its own cables; do not also pass cables", path)
        return robot_from_spec(load_spec(path, _urdf_dir()))
    if path.suffix in (".urdf", ".xml"):
        return CableRobot.from_urdf(path, cables, name=path.stem, gravity=gravity)
    raise SpecError(f"unknown file type {path.suffix!r}; valid: .toml (spec), .urdf or .xml", path)
