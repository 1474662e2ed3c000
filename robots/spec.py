"""Robot specs: which URDF a robot uses and how its cables are routed.

A spec is a TOML file::

    name = "cdpr6"
    urdf = "cdpr6.urdf"        # relative to the spec file, else a bundled URDF
    gravity = 9.8              # [m/s^2] along world -z
    neutral = [0, 0, 150, 0, 0, 0]   # optional rest configuration
    euler_joints = ["yaw", "pitch", "roll"]   # optional gimbal-lock check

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

Cables can also be built in code with :class:`Cable` and passed to
:func:`cablekit.load_robot`.
"""

from __future__ import annotations

import math
import re
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cablekit.errors import SpecError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

__all__ = ["Cable", "RobotSpec", "load_spec", "parse_spec"]

_CABLE_KEYS = ("unit_weight", "ea", "ea_per_tension", "tension_min", "tension_max", "l_drive")
_TOP_KEYS = ("name", "urdf", "gravity", "neutral", "euler_joints", "cable_defaults", "cables")


@dataclass(frozen=True)
class Cable:
    """One cable: an ordered route of frames and its physical parameters.

    Attributes:
        name: Cable name, unique within a robot.
        route: Frame names the cable passes through, winch (anchor) end first
            and platform/attachment end last; at least two.
        unit_weight: Weight per unit length [N/m].
        ea: Axial stiffness E*A [N]; ``math.inf`` for an inextensible cable.
        tension_min: Lower tension bound [N].
        tension_max: Upper tension bound [N].
        l_drive: Length of cable from the winch to the first route frame [m].
        ea_per_tension: c of the tension-dependent axial stiffness
            EA(T) = ea + c T [-] (synthetic ropes stiffen under load); default 0.
    """

    name: str
    route: tuple[str, ...]
    unit_weight: float = 0.0
    ea: float = math.inf
    tension_min: float = 0.0
    tension_max: float = math.inf
    l_drive: float = 0.0
    ea_per_tension: float = 0.0

    def __post_init__(self) -> None:
        """Check the values; raise :class:`SpecError` naming the bad one."""
        object.__setattr__(self, "route", tuple(self.route))
        if not self.name:
            raise SpecError("cable name must be a non-empty string")
        if len(self.route) < 2 or not all(isinstance(f, str) and f for f in self.route):
            raise SpecError(
                f"cable {self.name!r}: route must list at least 2 frame names, got {self.route!r}"
            )
        checks = [
            ("unit_weight", self.unit_weight, "[N/m] >= 0", lambda v: v >= 0 and math.isfinite(v)),
            ("ea", self.ea, "[N] > 0 (or inf)", lambda v: v > 0),
            ("tension_min", self.tension_min, "[N] >= 0, finite", lambda v: 0 <= v < math.inf),
            ("tension_max", self.tension_max, "[N] > 0", lambda v: v > 0),
            ("l_drive", self.l_drive, "[m] >= 0, finite", lambda v: 0 <= v < math.inf),
            ("ea_per_tension", self.ea_per_tension, "[-] >= 0, finite", lambda v: 0 <= v < 1e6),
        ]
        for key, value, valid, ok in checks:
            if not isinstance(value, (int, float)) or math.isnan(value) or not ok(value):
                raise SpecError(
                    f"cable {self.name!r}: {key} = {value!r} is invalid; valid: {valid}"
                )
        if self.tension_min > self.tension_max:
            raise SpecError(
                f"cable {self.name!r}: tension_min = {self.tension_min} N > "
                f"tension_max = {self.tension_max} N; valid: tension_min <= tension_max"
            )


@dataclass(frozen=True)
class RobotSpec:
    """A parsed robot spec.

    Attributes:
        name: Robot name.
        urdf: Path of the URDF file.
        cables: The cables, in spec order.
        gravity: Magnitude of gravity along world -z [m/s^2].
        neutral: Rest configuration, or ``None`` for Pinocchio's neutral.
        euler_joints: Names of a (yaw, pitch, roll) joint triple whose middle
            joint must stay away from +-pi/2, or empty.
        source: The spec file, when read from one.
    """

    name: str
    urdf: Path
    cables: tuple[Cable, ...]
    gravity: float = 9.81
    neutral: tuple[float, ...] | None = None
    euler_joints: tuple[str, ...] = ()
    source: Path | None = field(default=None, compare=False)


def _line_of(text: str, pattern: str, start_line: int = 1) -> int | None:
    """1-based line of the first match of ``pattern`` at or after ``start_line``."""
    for number, line in enumerate(text.splitlines(), start=1):
        if number >= start_line and re.search(pattern, line):
            return number
    return None


def _number(value: Any, where: str, path: Path | None, line: int | None) -> float:
    if isinstance(value, str) and value.strip().lower() in ("inf", "+inf", "infinity"):
        return math.inf
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SpecError(f"{where} must be a number, got {value!r}", path, line)
    return float(value)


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
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        match = re.search(r"line (\d+)", str(exc))
        line = int(match.group(1)) if match else None
        if line is None and "end of document" in str(exc):
            line = max(1, len(text.splitlines()))
        raise SpecError(f"invalid TOML: {exc}", path, line) from None
    for key in raw:
        if key not in _TOP_KEYS:
            raise SpecError(
                f"unknown key {key!r}; valid keys: {', '.join(_TOP_KEYS)}",
                path,
                _line_of(text, rf"^\s*\[?\[?{re.escape(key)}\b"),
            )
    for key in ("name", "urdf", "cables"):
        if key not in raw:
            raise SpecError(f"missing required key {key!r}", path)
    name = raw["name"]
    if not isinstance(name, str) or not name:
        raise SpecError(
            f"name must be a non-empty string, got {name!r}", path, _line_of(text, r"^\s*name\s*=")
        )
    urdf = _resolve_urdf(raw["urdf"], path, bundled_urdf_dir, _line_of(text, r"^\s*urdf\s*="))
    gravity = _number(raw.get("gravity", 9.81), "gravity", path, _line_of(text, r"^\s*gravity\s*="))
    if not (gravity >= 0 and math.isfinite(gravity)):
        raise SpecError(f"gravity = {gravity} m/s^2 is invalid; valid: finite, >= 0", path)
    neutral = raw.get("neutral")
    if neutral is not None:
        line = _line_of(text, r"^\s*neutral\s*=")
        if not isinstance(neutral, list):
            raise SpecError(f"neutral must be a list of numbers, got {neutral!r}", path, line)
        neutral = tuple(_number(v, "neutral entry", path, line) for v in neutral)
    euler = raw.get("euler_joints", [])
    if not (
        isinstance(euler, list) and len(euler) in (0, 3) and all(isinstance(e, str) for e in euler)
    ):
        raise SpecError(
            f"euler_joints must list 3 joint names (yaw, pitch, roll), got {euler!r}",
            path,
            _line_of(text, r"^\s*euler_joints\s*="),
        )
    defaults = raw.get("cable_defaults", {})
    if not isinstance(defaults, Mapping):
        raise SpecError("cable_defaults must be a table", path, _line_of(text, r"cable_defaults"))
    cables = _parse_cables(raw["cables"], defaults, text, path)
    return RobotSpec(
        name=name,
        urdf=urdf,
        cables=cables,
        gravity=gravity,
        neutral=neutral,
        euler_joints=tuple(euler),
        source=path,
    )


def _resolve_urdf(value: Any, path: Path | None, bundled: Path | None, line: int | None) -> Path:
    if not isinstance(value, str) or not value:
        raise SpecError(f"urdf must be a file name, got {value!r}", path, line)
    candidates = []
    given = Path(value)
    if given.is_absolute():
        candidates.append(given)
    else:
        candidates.append(given if path is None else path.parent / given)
        if bundled is not None:
            candidates.append(bundled / given)
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    tried = ", ".join(str(c) for c in candidates) or value
    raise SpecError(f"urdf file {value!r} not found (looked at {tried})", path, line)


def _parse_cables(
    raw: Any, defaults: Mapping[str, Any], text: str, path: Path | None
) -> tuple[Cable, ...]:
    if not isinstance(raw, list) or not raw:
        raise SpecError("cables must be a non-empty array of tables ([[cables]])", path)
    for key in defaults:
        if key not in _CABLE_KEYS:
            raise SpecError(
                f"unknown cable_defaults key {key!r}; valid: {', '.join(_CABLE_KEYS)}",
                path,
                _line_of(text, rf"^\s*{re.escape(key)}\s*="),
            )
    cables: list[Cable] = []
    seen: set[str] = set()
    section_line = 1
    for index, entry in enumerate(raw):
        section_line = (_line_of(text, r"^\s*\[\[\s*cables\s*\]\]", section_line) or 0) + 1
        line = section_line - 1 or None
        if not isinstance(entry, Mapping):
            raise SpecError(f"cables[{index}] must be a table", path, line)
        unknown = [k for k in entry if k not in ("name", "route", *_CABLE_KEYS)]
        if unknown:
            raise SpecError(
                f"cables[{index}]: unknown key {unknown[0]!r}; valid: name, route, "
                + ", ".join(_CABLE_KEYS),
                path,
                _line_of(text, rf"^\s*{re.escape(unknown[0])}\s*=", section_line) or line,
            )
        name = entry.get("name", f"cable{index + 1}")
        if not isinstance(name, str):
            raise SpecError(f"cables[{index}]: name must be a string, got {name!r}", path, line)
        if name in seen:
            raise SpecError(f"duplicate cable name {name!r}", path, line)
        seen.add(name)
        route = entry.get("route")
        if not isinstance(route, list):
            raise SpecError(f"cable {name!r}: route must be a list of frame names", path, line)
        values: dict[str, float] = {}
        for key in _CABLE_KEYS:
            if key in entry or key in defaults:
                value = entry.get(key, defaults.get(key))
                values[key] = _number(value, f"cable {name!r}: {key}", path, line)
        try:
            cables.append(Cable(name=name, route=tuple(route), **values))
        except SpecError as exc:
            raise SpecError(exc.message, path, line) from None
    return tuple(cables)


def load_spec(path: str | Path, bundled_urdf_dir: Path | None = None) -> RobotSpec:
    """Read and parse the robot spec file at ``path``."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise SpecError(f"cannot read spec file: {exc.strerror}", path) from None
    return parse_spec(text, path, bundled_urdf_dir)


def check_cables(cables: Sequence[Cable]) -> tuple[Cable, ...]:
    """Check that cable names are unique; return the cables as a tuple."""
    names = [c.name for c in cables]
    for name in names:
        if names.count(name) > 1:
            raise SpecError(f"duplicate cable name {name!r}")
    return tuple(cables)
