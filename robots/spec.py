"""Robot specs: which URDF a robot uses and how its cables are routed.

A spec is a TOML file::

    name = "cdpr6"
    urdf = "cdpr6.urdf"        # relative to the spec file, else a bundled URDF
    num_cables = 8             # optional: how many [[cables]] tables follow
    gravity = 9.8              # [m/s^2] along world -z
    neutral = [0, 0, 150, 0, 0, 0]   # optional rest configuration
    euler_joints = ["yaw", "pitch", "roll"]   # optional gimbal-lock check
    floating_base = false      # optional: a free-flyer joint "root_joint" above the URDF's
                               # root link (q: position, quaternion x y z w; nq = nv + 1)

    [cable_defaults]           # optional; any cable key
    unit_weight = 3.7          # [N/m]
    ea = "inf"                 # [N] axial stiffness E*A ("inf": inextensible)
    tension_min = 0.0          # [N]
    tension_max = 1e5          # [N]
    l_drive = 0.0              # [m] winch-to-first-frame run
    ea_per_tension = 0.0       # [-] c in EA(T) = ea + c T ("elastic" cable model)

    [[cables]]
    name = "c1"
    route = ["anchor_1", "attach_1"]   # frames, winch end first

    [hardware]                 # optional: the rig's drives and sensors
    buses = ["can0", "can1"]   # CAN buses of the C610 ESCs
    bitrate = 1000000          # [bit/s] every bus (default 1e6)
    sensor_lines = 2           # RS485 (Modbus RTU) lines 0..n-1 (default 1)
    sensor_baud = 115200       # [bit/s] every line (default 115200)

    [hardware.cables]          # one entry per cable, every cable
    c1 = { bus = "can0", esc = 1, sensor_line = 0, sensor_unit = 1, lead_mm = 1.0, gear = 36.0 }

A platform robot may give its attachment table instead of a URDF; the
loader generates the URDF (:mod:`cablekit.robots.platform` lists the
orientation conventions and frame names)::

    name = "ipanema"
    kind = "platform"          # optional; "platform" or "serial"
    gravity = 9.81

    [platform]                 # replaces urdf = ...
    orientation = "zyx"        # "zyx" (yaw, pitch, roll), "xyz" (CASPR) or "none"
    mass = 10.0                # [kg] > 0
    com = [0.0, 0.0, 0.5]      # [m] platform frame
    inertia = [1.0, 1.0, 1.0, 0.0, 0.0, 0.0]   # [kg m^2] 3x3, or ixx, iyy, izz, ixy, ixz, iyz
    translation_limit = [[-4, -3, 0], [4, 3, 5]]   # [m] optional; default: the box of the
                                                   # anchors and the origin

    [[cables]]
    name = "c1"
    anchor = [-4.0, 3.0, 5.0]          # [m] world; route is anchor_1 -> attach_1
    attachment = [-0.65, 0.125, 0.25]  # [m] platform frame

``kind`` is optional: a spec without it (and a URDF loaded without a spec)
gets the kind of its geometry -- ``"platform"`` when every cable is one span
from a world-fixed frame to a frame on one moving body, else ``"serial"``.
A spec may say ``"serial"`` of any robot, ``"platform"`` only of such a one.

Cables can also be built in code with :class:`Cable` and passed to
:func:`cablekit.load_robot`.
"""

from __future__ import annotations

import enum
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cablekit.errors import SpecError
from cablekit.robots.cable import Cable, check_cables
from cablekit.robots.hardware_spec import (
    BAUD_RANGE,
    BITRATE_RANGE,
    GEAR_RANGE,
    LEAD_MM_RANGE,
    MAX_ESCS_PER_BUS,
    MAX_SENSOR_LINES,
    MAX_UNIT_ID,
    CableHardware,
    HardwareSpec,
    parse_hardware,
)
from cablekit.robots.platform import PlatformBody
from cablekit.robots.platform import shown as short_repr
from cablekit.robots.reading import read_text
from cablekit.robots.spec_tables import parse_cables, parse_platform
from cablekit.robots.spec_text import (
    SpecLines,
    check_count,
    is_number,
    load_toml,
    number,
    resolve_urdf,
)

__all__ = [
    "BAUD_RANGE",
    "BITRATE_RANGE",
    "GEAR_RANGE",
    "LEAD_MM_RANGE",
    "MAX_ESCS_PER_BUS",
    "MAX_SENSOR_LINES",
    "MAX_UNIT_ID",
    "Cable",
    "CableHardware",
    "HardwareSpec",
    "RobotKind",
    "RobotSpec",
    "check_cables",
    "invalid_gravity",
    "load_spec",
    "parse_spec",
    "short_repr",
]

_TOP_KEYS = (
    "name",
    "urdf",
    "platform",
    "kind",
    "floating_base",
    "num_cables",
    "gravity",
    "neutral",
    "euler_joints",
    "cable_defaults",
    "cables",
    "hardware",
)


class RobotKind(str, enum.Enum):
    """What a robot is, for the viewer and the solvers: a spec's ``kind``."""

    PLATFORM = "platform"  #: fixed anchors, attachments on one moving body
    SERIAL = "serial"  #: cables routed along a chain of bodies (an arm)


@dataclass(frozen=True)
class RobotSpec:
    """A parsed robot spec.

    Attributes:
        name: Robot name.
        urdf: Path of the URDF file, or ``None`` for a platform table.
        cables: The cables, in spec order.
        gravity: Magnitude of gravity along world -z [m/s^2].
        neutral: Rest configuration, or ``None`` for Pinocchio's neutral.
        euler_joints: Names of a (yaw, pitch, roll) joint triple whose middle
            joint must stay away from +-pi/2, or empty.
        hardware: The ``[hardware]`` table, or ``None``.
        platform: The ``[platform]`` table with every cable's anchor and
            attachment (the URDF is generated from it), or ``None``.
        kind: The spec's ``kind``, or ``None`` (derived from the geometry).
        floating_base: Attach the URDF's root link to the world by a
            free-flyer joint (``floating_base = true``).
        source: The spec file, when read from one.
        lines: 1-based line of each top-level key (``"neutral"``, ...) and of
            each cable's table (``"cables[0]"``, ...) in ``source``.
    """

    name: str
    urdf: Path | None
    cables: tuple[Cable, ...]
    gravity: float = 9.81
    neutral: tuple[float, ...] | None = None
    euler_joints: tuple[str, ...] = ()
    hardware: HardwareSpec | None = None
    platform: PlatformBody | None = None
    kind: RobotKind | None = None
    floating_base: bool = False
    source: Path | None = field(default=None, compare=False)
    lines: Mapping[str, int] = field(default_factory=dict, compare=False, repr=False)

    def where(self, key: str) -> str:
        """``"path:line: "`` of ``key`` in the spec file (``""`` for an in-memory spec)."""
        if self.source is None:
            return ""
        line = self.lines.get(key)
        return f"{self.source}:{line}: " if line is not None else f"{self.source}: "


def invalid_gravity(value: object) -> str | None:
    """The message for an invalid gravity magnitude, or ``None`` if ``value`` is valid."""
    if is_number(value):
        try:
            number = float(value)  # type: ignore[arg-type]
        except OverflowError:
            number = math.inf
        if number >= 0 and math.isfinite(number):
            return None
    return f"gravity = {short_repr(value)} m/s^2 is invalid; valid: finite, >= 0"


def parse_spec(
    text: str, path: Path | None = None, bundled_urdf_dir: Path | None = None
) -> RobotSpec:
    """Parse the TOML ``text`` of a robot spec.

    Args:
        text: TOML source.
        path: File the text came from (for messages and relative URDF paths).
        bundled_urdf_dir: Where to look for ``urdf`` when it is not found next
            to the spec file.

    Raises:
        SpecError: Malformed TOML or a missing, unknown or invalid key; the
            message gives the file and line.
    """
    lines = SpecLines(text)
    raw = load_toml(text, path, lines)
    found = _top_level_lines(raw, lines, path)
    table = _check_source(raw, found, path)
    name = _name(raw, found, path)
    kind = _kind(raw, found, path)
    floating_base = _floating_base(raw, found, path, table)
    urdf = None
    if not table:
        urdf = resolve_urdf(raw["urdf"], path, bundled_urdf_dir, found.get("urdf"))
    gravity = _gravity(raw, found, path)
    neutral = _neutral(raw, found, path)
    euler = _euler_joints(raw, found, path)
    defaults = raw.get("cable_defaults", {})
    if not isinstance(defaults, Mapping):
        raise SpecError("cable_defaults must be a table", path, found.get("cable_defaults"))
    cables = parse_cables(raw["cables"], defaults, lines, path, table)
    found.update({f"cables[{i}]": n for i, n in enumerate(lines.cable_headers)})
    check_count(raw.get("num_cables"), len(cables), path, found.get("num_cables"))
    platform = None
    if table:
        platform = parse_platform(name, raw["platform"], raw["cables"], lines, path)
        euler = list(platform.orientation.euler_joints)
        kind = _platform_kind(kind, found, path)
    hardware = None
    if "hardware" in raw:
        hardware = parse_hardware(raw["hardware"], [c.name for c in cables], lines, path)
    return RobotSpec(
        name=name,
        urdf=urdf,
        cables=cables,
        gravity=gravity,
        neutral=neutral,
        euler_joints=tuple(euler),
        hardware=hardware,
        platform=platform,
        kind=kind,
        floating_base=floating_base,
        source=path,
        lines=found,
    )


def _top_level_lines(raw: Mapping[str, Any], lines: SpecLines, path: Path | None) -> dict[str, int]:
    """The line of every top-level key; raise for an unknown one."""
    found: dict[str, int] = {}
    for key in raw:
        line = lines.find(rf"^\s*\[?\[?{re.escape(key)}\b")
        if key not in _TOP_KEYS:
            raise SpecError(f"unknown key {key!r}; valid keys: {', '.join(_TOP_KEYS)}", path, line)
        if line is not None:
            found[key] = line
    return found


def _check_source(raw: Mapping[str, Any], found: Mapping[str, int], path: Path | None) -> bool:
    """Whether the robot is a ``[platform]`` table (else a URDF); the required keys are there."""
    for key in ("name", "cables"):
        if key not in raw:
            raise SpecError(f"missing required key {key!r}", path)
    table = "platform" in raw
    if table == ("urdf" in raw):
        both = "both urdf = ... and" if table else "neither urdf = ... nor"
        raise SpecError(
            f"the spec has {both} a [platform] table; valid: exactly one of them (a URDF file, "
            "or a platform robot's attachment table)",
            path,
            found.get("urdf") or found.get("platform"),
        )
    if table and "euler_joints" in raw:
        raise SpecError(
            "euler_joints is derived from [platform] orientation; remove it",
            path,
            found.get("euler_joints"),
        )
    return table


def _name(raw: Mapping[str, Any], found: Mapping[str, int], path: Path | None) -> str:
    name = raw["name"]
    if not isinstance(name, str) or not name:
        raise SpecError(
            f"name must be a non-empty string, got {short_repr(name)}", path, found.get("name")
        )
    return name


def _kind(raw: Mapping[str, Any], found: Mapping[str, int], path: Path | None) -> RobotKind | None:
    if "kind" not in raw:
        return None
    try:
        return RobotKind(raw["kind"])
    except (ValueError, TypeError):
        raise SpecError(
            f"kind = {short_repr(raw['kind'])} is invalid; valid: "
            + ", ".join(repr(k.value) for k in RobotKind),
            path,
            found.get("kind"),
        ) from None


def _platform_kind(
    kind: RobotKind | None, found: Mapping[str, int], path: Path | None
) -> RobotKind:
    """The kind of a ``[platform]`` robot: ``"platform"``, whatever else the spec says."""
    if kind is RobotKind.SERIAL:
        raise SpecError(
            "kind = 'serial' but the spec has a [platform] table; valid: 'platform'",
            path,
            found.get("kind"),
        )
    return RobotKind.PLATFORM


def _floating_base(
    raw: Mapping[str, Any], found: Mapping[str, int], path: Path | None, table: bool
) -> bool:
    floating_base = raw.get("floating_base", False)
    if not isinstance(floating_base, bool):
        raise SpecError(
            f"floating_base = {short_repr(floating_base)} is invalid; valid: true or false",
            path,
            found.get("floating_base"),
        )
    if table and floating_base:
        raise SpecError(
            "floating_base = true with a [platform] table: the generated platform already has "
            "its joints; valid: floating_base with urdf = ... only",
            path,
            found.get("floating_base"),
        )
    return floating_base


def _gravity(raw: Mapping[str, Any], found: Mapping[str, int], path: Path | None) -> float:
    line = found.get("gravity")
    gravity = number(raw.get("gravity", 9.81), "gravity", path, line)
    problem = invalid_gravity(gravity)
    if problem:
        raise SpecError(problem, path, line)
    return gravity


def _neutral(
    raw: Mapping[str, Any], found: Mapping[str, int], path: Path | None
) -> tuple[float, ...] | None:
    neutral = raw.get("neutral")
    if neutral is None:
        return None
    line = found.get("neutral")
    if not isinstance(neutral, list):
        raise SpecError(f"neutral must be a list of numbers, got {short_repr(neutral)}", path, line)
    values = tuple(number(v, f"neutral[{i}]", path, line) for i, v in enumerate(neutral))
    for i, value in enumerate(values):
        if not math.isfinite(value):
            raise SpecError(
                f"neutral[{i}] = {value} is invalid; valid: a finite number", path, line
            )
    return values


def _euler_joints(raw: Mapping[str, Any], found: Mapping[str, int], path: Path | None) -> list[str]:
    euler = raw.get("euler_joints", [])
    if not (
        isinstance(euler, list) and len(euler) in (0, 3) and all(isinstance(e, str) for e in euler)
    ):
        raise SpecError(
            f"euler_joints must list 3 joint names (yaw, pitch, roll), got {short_repr(euler)}",
            path,
            found.get("euler_joints"),
        )
    return euler


def load_spec(path: str | Path, bundled_urdf_dir: Path | None = None) -> RobotSpec:
    """Read and parse the robot spec file at ``path``.

    Raises:
        SpecError: The file cannot be read, is not UTF-8, or is not a valid
            spec; the message gives the file and line.
    """
    path = Path(path)
    return parse_spec(read_text(path, SpecError, "spec file"), path, bundled_urdf_dir)
