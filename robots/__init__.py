"""Robot descriptions: specs, cable routing and the :class:`CableRobot` loader."""

from cablekit.robots.loader import (
    BUNDLED_ROBOTS,
    EXAMPLE_ROBOT_ALIASES,
    UnknownExampleRobotError,
    bundled_spec_path,
    bundled_urdf_path,
    example_robot_data_dir,
    example_robot_urdf,
    example_robots,
    load_robot,
    robot_from_spec,
    spec_urdf,
)
from cablekit.robots.platform import Orientation, PlatformBody
from cablekit.robots.robot import CableRobot
from cablekit.robots.spec import Cable, RobotKind, RobotSpec, load_spec, parse_spec

__all__ = [
    "BUNDLED_ROBOTS",
    "EXAMPLE_ROBOT_ALIASES",
    "Cable",
    "CableRobot",
    "Orientation",
    "PlatformBody",
    "RobotKind",
    "RobotSpec",
    "UnknownExampleRobotError",
    "bundled_spec_path",
    "bundled_urdf_path",
    "example_robot_data_dir",
    "example_robot_urdf",
    "example_robots",
    "load_robot",
    "load_spec",
    "parse_spec",
    "robot_from_spec",
    "spec_urdf",
]
