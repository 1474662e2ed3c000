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
    close_matches,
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
    "EXAMPLE_ROBOT_ALIASES",
    "UnknownExampleRobotError",
    "bundled_spec_path",
    "bundled_urdf_path",
    "example_robot_data_dir",
    "example_robot_urdf",
    "example_robots",
    "load_robot",
    "robot_from_spec",
    "spec_urdf",
]

#: Names accepted by :func:`load_robot` besides file paths.
BUNDLED_ROBOTS = ("cdpr6", "cogiro8", "arm8")

#: Short names of example-robot-data robots whose file is named otherwise (the
#: names its own loaders use); every other robot is known by its file's stem.
EXAMPLE_ROBOT_ALIASES = {
    "ur3": "ur3_robot",
    "ur5": "ur5_robot",
    "ur10": "ur10_robot",
    "talos": "talos_reduced",
    "talos_full": "talos_full_v2",
}
#: Suffixes dropped from an example-robot-data package folder to name its robots.
_PACKAGE_SUFFIXES = ("_description", "_data")


class UnknownExampleRobotError(UnknownRobotError):
    """A name that is not one of the installed example-robot-data robots.

    Attributes:
        name: The name given.
        known: Every name :func:`example_robots` lists.
        matches: The known names that look like ``name`` (best first).
    """

    def __init__(self, name: str, known: Sequence[str]) -> None:
        super().__init__(name, known)
        stems = [k for k in self.known if k.rpartition("/")[2] == name]  # "anymal" -> both
        self.matches = stems + [m for m in close_matches(name, self.known) if m not in stems]

    def __str__(self) -> str:
        hint = (
            f"close matches: {', '.join(self.matches)}"
            if self.matches
            else f"known robots ({len(self.known)}) include " + ", ".join(self.known[:8])
        )
        return (
            f"unknown example-robot-data robot {self.name!r}; {hint} "
            "(cablekit.robots.example_robots() lists them all)"
        )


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


def _package(folder: str) -> str:
    for suffix in _PACKAGE_SUFFIXES:
        if folder.endswith(suffix):
            return folder[: -len(suffix)]
    return folder


def _example_files() -> list[Path]:
    root = example_robot_data_dir()
    return sorted(p for p in root.glob("*/*/*.urdf") if p.parent.name in ("urdf", "robots"))


def example_robots() -> dict[str, Path]:
    """Every URDF the installed example-robot-data ships, by name, sorted by name.

    Listed from the package's ``robots`` folder (``<package>/urdf/*.urdf`` and
    ``<package>/robots/*.urdf``), not from a fixed list. A robot is named by
    its file's stem (``"panda"``, ``"so100"``, ``"talos_reduced"``); a stem
    that two packages ship is qualified by the package
    (``"anymal_b_simple/anymal"``, ``"anymal_c_simple/anymal"``); the
    :data:`EXAMPLE_ROBOT_ALIASES` (``"ur5"``, ``"talos"``, ...) are listed
    too, and win over a stem (6.0's ``ur3.urdf``, an empty ``<robot>``, is
    then only ``"ur/ur3"``). Some of these URDFs have defects that :func:`load_robot` refuses,
    with the file, the line and the reason.

    Raises:
        CablekitError: example-robot-data is not installed.
    """
    files = _example_files()
    stems: dict[str, list[Path]] = {}
    for path in files:
        stems.setdefault(path.stem, []).append(path)
    found: dict[str, Path] = {}
    for stem, paths in stems.items():
        for path in paths:
            name = stem if len(paths) == 1 else f"{_package(path.parents[1].name)}/{stem}"
            found[name] = path
    for alias, stem in EXAMPLE_ROBOT_ALIASES.items():
        if stem in found:
            found[alias] = found[stem]
    return dict(sorted(found.items()))


def example_robot_urdf(name: str) -> Path:
    """URDF path of an example-robot-data robot (``"ur5"``, ``"panda"``, ``"talos"``, ...).

    Args:
        name: A name of :func:`example_robots`; a robot may also be named
            ``"<package>/<stem>"`` (``"ur/ur5_robot"``).

    Raises:
        UnknownRobotError: No such robot; the message gives close matches
            and the known names.
        CablekitError: example-robot-data is not installed.
    """
    robots = example_robots()
    if isinstance(name, str) and name in robots:
        return robots[name]
    if isinstance(name, str) and name.count("/") == 1:
        package, stem = name.split("/")
        for path in _example_files():
            if path.stem == stem and _package(path.parents[1].name) == package:
                return path
    raise UnknownExampleRobotError(str(name), list(robots))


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
        model, path = build_model(spec.urdf, floating_base=spec.floating_base)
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
    floating_base: bool = False,
) -> CableRobot:
    """Load a robot by name, spec file, URDF file or URDF text.

    Args:
        robot: ``"cdpr6"``, ``"cogiro8"``, ``"arm8"``; the path of a robot spec
            (``.toml``) or of a URDF (``.urdf``/``.xml``); or URDF XML text.
        cables: Cables for a URDF (a spec file brings its own).
        gravity: Magnitude of gravity along -z for a URDF [m/s^2]; finite, >= 0.
        floating_base: For a URDF: attach its root link to the world by a
            free-flyer joint ``"root_joint"`` (q gains a position [m] and a
            unit quaternion (x, y, z, w); nq = nv + 1). A spec says it with
            ``floating_base = true``. The only world-fixed frame is then
            ``"universe"``; route cables between body frames, or from it.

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
    if not isinstance(floating_base, bool):
        raise ConfigurationError(
            f"floating_base = {short_repr(floating_base)} is invalid; valid: True or False"
        )
    if not isinstance(robot, (str, os.PathLike)) or not isinstance(os.fspath(robot), str):
        raise UnknownRobotError(short_repr(robot), BUNDLED_ROBOTS, type(robot).__name__)
    cables = check_cables(cables)
    if isinstance(robot, str) and robot in BUNDLED_ROBOTS:
        if cables:
            raise SpecError(f"{robot!r} brings its own cables; pass a URDF to give cables")
        if floating_base:
            raise SpecError(f"{robot!r} has no floating base; pass a URDF to give one")
        spec = load_spec(bundled_spec_path(robot), _urdf_dir())
        return robot_from_spec(spec, urdf_path=bundled_urdf_path(robot))
    urdf = isinstance(robot, str) and is_urdf_text(robot)
    path = Path(robot)
    if not urdf and not _is_file(path):
        raise UnknownRobotError(short_repr(str(robot), 200)[1:-1], BUNDLED_ROBOTS)
    if not urdf and path.suffix == ".toml":
        if cables:
            raise SpecError("a spec file brings its own cables; do not also pass cables", path)
        if floating_base:
            raise SpecError(
                "a spec file says whether its base floats (floating_base = true); do not "
                "also pass floating_base",
                path,
            )
        return robot_from_spec(load_spec(path, _urdf_dir()))
    if not urdf and path.suffix not in (".urdf", ".xml"):
        raise SpecError(
            f"unknown file type {path.suffix!r}; valid: .toml (spec), .urdf or .xml", path
        )
    problem = invalid_gravity(gravity)
    if problem:
        raise ConfigurationError(problem)
    if urdf:
        return CableRobot.from_urdf(
            str(robot), cables, gravity=gravity, floating_base=floating_base
        )
    return CableRobot.from_urdf(
        path, cables, name=path.stem, gravity=gravity, floating_base=floating_base
    )
