"""The ``[hardware]`` table of a spec: CAN buses, RS485 lines and each cable's place on them.

:class:`HardwareSpec` checks the table at construction (a known bus, ESC ids
and Modbus unit ids without repeats, bit rates and screw ratios in range);
:func:`parse_hardware` reads it from a spec's TOML with the line of every
error.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cablekit.errors import SpecError
from cablekit.robots.platform import as_float
from cablekit.robots.platform import shown as short_repr
from cablekit.robots.spec_text import SpecLines

__all__ = [
    "BAUD_RANGE",
    "BITRATE_RANGE",
    "GEAR_RANGE",
    "LEAD_MM_RANGE",
    "MAX_ESCS_PER_BUS",
    "MAX_SENSOR_LINES",
    "MAX_UNIT_ID",
    "CableHardware",
    "HardwareSpec",
    "parse_hardware",
]

_HARDWARE_KEYS = ("buses", "bitrate", "sensor_lines", "sensor_baud", "cables")
_CABLE_HARDWARE_KEYS = ("bus", "esc", "sensor_line", "sensor_unit", "lead_mm", "gear")
MAX_ESCS_PER_BUS = 8  #: C610 ESC ids 1..8 share one CAN bus
MAX_UNIT_ID = 247  #: Modbus unit ids 1..247
MAX_SENSOR_LINES = 64  #: RS485 lines (serial ports) one rig polls
#: CAN 2.0 bit rates [bit/s]: CiA's slowest to the high-speed maximum the C610 runs at
BITRATE_RANGE = (10_000, 1_000_000)
#: RS485 baud rates [bit/s]: the slowest UART rate to TIA-485's 10 Mbit/s
BAUD_RANGE = (300, 10_000_000)
#: lead_mm [mm] (cable per output turn; 10 m is a drum of 1.6 m radius) and gear [-]
LEAD_MM_RANGE = (1e-3, 1e4)
GEAR_RANGE = (1e-3, 1e4)


@dataclass(frozen=True)
class CableHardware:
    """Where one cable's drive and tension sensor are.

    Attributes:
        bus: The CAN bus of its C610 ESC (one of :attr:`HardwareSpec.buses`).
        esc: The ESC id on that bus, 1..8.
        sensor_line: Its tension sensor's RS485 line, 0..``sensor_lines - 1``.
        sensor_unit: The sensor's Modbus unit id on that line, 1..247.
        lead_mm: Cable travel per output-shaft turn of the lead screw [mm], 0.001..10 000.
        gear: Rotor turns per output-shaft turn [-], 0.001..10 000.
    """

    bus: str
    esc: int
    sensor_line: int = 0
    sensor_unit: int = 1
    lead_mm: float = 1.0
    gear: float = 36.0


@dataclass(frozen=True)
class HardwareSpec:
    """The ``[hardware]`` table: CAN buses, RS485 lines and each cable's place on them.

    Construction checks it (:class:`SpecError` naming the cable and the valid
    range): a known bus, ESC ids 1..8 without repeats on a bus (so at most 8
    drives a bus), sensor lines in range, Modbus unit ids 1..247 without
    repeats on a line, ``lead_mm`` and ``gear`` in :data:`LEAD_MM_RANGE` and
    :data:`GEAR_RANGE`, whole bit rates in :data:`BITRATE_RANGE` (CAN) and
    :data:`BAUD_RANGE` (RS485), 1..:data:`MAX_SENSOR_LINES` sensor lines.

    Attributes:
        buses: CAN bus names, in order.
        cables: Cable name -> its :class:`CableHardware`, in spec cable order.
        bitrate: Every CAN bus' bitrate [bit/s], a whole number 10 000..1 000 000.
        sensor_lines: Number of RS485 lines [-], 1..64.
        sensor_baud: Every RS485 line's baud rate [bit/s], a whole number 300..10 000 000.
    """

    buses: tuple[str, ...]
    cables: Mapping[str, CableHardware]
    bitrate: float = 1e6
    sensor_lines: int = 1
    sensor_baud: float = 115200.0

    def __post_init__(self) -> None:
        """Check the table; raise :class:`SpecError` naming the bad value."""
        buses = self.buses
        if (
            isinstance(buses, (str, bytes))
            or not isinstance(buses, Iterable)
            or not (buses := tuple(buses))
            or not all(isinstance(b, str) and b for b in buses)
            or len(set(buses)) != len(buses)
        ):
            raise SpecError(
                f"hardware: buses = {short_repr(self.buses)} is invalid; valid: a non-empty "
                'list of distinct bus names (e.g. ["can0", "can1"])'
            )
        object.__setattr__(self, "buses", buses)
        for key, value, (low, high) in (
            ("bitrate", self.bitrate, BITRATE_RANGE),
            ("sensor_baud", self.sensor_baud, BAUD_RANGE),
        ):
            number = as_float(value)
            if number is None or not (low <= number <= high and number == int(number)):
                raise SpecError(
                    f"hardware: {key} = {short_repr(value)} is invalid; valid: a whole number "
                    f"of bit/s {low}..{high}"
                )
        lines = self.sensor_lines
        if (
            isinstance(lines, bool)
            or not isinstance(lines, int)
            or not 1 <= lines <= MAX_SENSOR_LINES
        ):
            raise SpecError(
                f"hardware: sensor_lines = {short_repr(lines)} is invalid; valid: an integer "
                f"1..{MAX_SENSOR_LINES}"
            )
        drives: dict[tuple[str, int], str] = {}
        sensors: dict[tuple[int, int], str] = {}
        for name, cable in self.cables.items():
            self._check_cable(name, cable)
            owner = drives.setdefault((cable.bus, cable.esc), name)
            if owner != name:
                raise SpecError(
                    f"hardware cable {name!r}: bus {cable.bus!r} ESC {cable.esc} is already the "
                    f"drive of cable {owner!r}; valid: one cable per (bus, ESC id)"
                )
            owner = sensors.setdefault((cable.sensor_line, cable.sensor_unit), name)
            if owner != name:
                raise SpecError(
                    f"hardware cable {name!r}: sensor line {cable.sensor_line} unit "
                    f"{cable.sensor_unit} is already the sensor of cable {owner!r}; valid: one "
                    "cable per (sensor_line, sensor_unit)"
                )

    def _check_cable(self, name: str, cable: CableHardware) -> None:
        where = f"hardware cable {name!r}"
        if cable.bus not in self.buses:
            raise SpecError(
                f"{where}: unknown bus {short_repr(cable.bus)}; valid: {', '.join(self.buses)}"
            )
        integers = (
            ("esc", cable.esc, 1, MAX_ESCS_PER_BUS),
            ("sensor_line", cable.sensor_line, 0, self.sensor_lines - 1),
            ("sensor_unit", cable.sensor_unit, 1, MAX_UNIT_ID),
        )
        for key, value, low, high in integers:
            if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
                raise SpecError(
                    f"{where}: {key} = {short_repr(value)} is invalid; valid: an integer "
                    f"{low}..{high}"
                )
        for key, amount, unit, (least, most) in (
            ("lead_mm", cable.lead_mm, "[mm]", LEAD_MM_RANGE),
            ("gear", cable.gear, "[-]", GEAR_RANGE),
        ):
            number = as_float(amount)
            if number is None or not least <= number <= most:
                raise SpecError(
                    f"{where}: {key} = {short_repr(amount)} is invalid; valid: {unit} "
                    f"{least:g}..{most:g}"
                )

    def on_bus(self, bus: str) -> dict[str, CableHardware]:
        """The cables driven on ``bus``, in spec order."""
        return {name: c for name, c in self.cables.items() if c.bus == bus}

    def on_line(self, line: int) -> dict[str, CableHardware]:
        """The cables whose sensors are on RS485 line ``line``, in spec order."""
        return {name: c for name, c in self.cables.items() if c.sensor_line == line}


def parse_hardware(
    raw: Any, cable_names: list[str], lines: SpecLines, path: Path | None
) -> HardwareSpec:
    """The ``[hardware]`` table; every cable of the spec, and only those, must have an entry."""
    header = lines.find(r"^\s*\[\s*hardware\s*\]")
    table = lines.find(r"^\s*\[\s*hardware\.cables\s*\]") or header

    def cable_line(name: str) -> int | None:
        return lines.find(rf"^\s*{re.escape(name)}\s*=", table or 1) or table

    if not isinstance(raw, Mapping):
        raise SpecError("hardware must be a table ([hardware])", path, header)
    unknown = [k for k in raw if k not in _HARDWARE_KEYS]
    if unknown:
        raise SpecError(
            f"hardware: unknown key {unknown[0]!r}; valid: {', '.join(_HARDWARE_KEYS)}",
            path,
            lines.find(rf"^\s*{re.escape(unknown[0])}\s*=", header or 1) or header,
        )
    for key in ("buses", "cables"):
        if key not in raw:
            raise SpecError(f"hardware: missing required key {key!r}", path, header)
    entries = raw["cables"]
    if not isinstance(entries, Mapping):
        raise SpecError(
            "hardware.cables must be a table: cable = { bus = ..., esc = ..., ... }", path, table
        )
    missing = [name for name in cable_names if name not in entries]
    if missing:
        raise SpecError(
            f"hardware.cables: no entry for cable {missing[0]!r}; valid: one entry for every "
            f"cable ({', '.join(cable_names)})",
            path,
            table,
        )
    cables: dict[str, CableHardware] = {}
    for name in cable_names:
        entry = entries[name]
        if not isinstance(entry, Mapping):
            raise SpecError(
                f"hardware cable {name!r} must be a table {{ bus = ..., esc = ... }}",
                path,
                cable_line(name),
            )
        bad = [k for k in entry if k not in _CABLE_HARDWARE_KEYS]
        if bad or "bus" not in entry or "esc" not in entry:
            what = f"unknown key {bad[0]!r}" if bad else "missing key 'bus' or 'esc'"
            raise SpecError(
                f"hardware cable {name!r}: {what}; valid: {', '.join(_CABLE_HARDWARE_KEYS)} "
                "(bus and esc required)",
                path,
                cable_line(name),
            )
        cables[name] = CableHardware(**entry)
    extra = [name for name in entries if name not in cable_names]
    if extra:
        raise SpecError(
            f"hardware.cables: unknown cable {extra[0]!r}; valid: {', '.join(cable_names)}",
            path,
            cable_line(extra[0]),
        )
    settings = {k: raw[k] for k in ("bitrate", "sensor_lines", "sensor_baud") if k in raw}
    try:
        return HardwareSpec(buses=raw["buses"], cables=cables, **settings)
    except SpecError as exc:
        line = header
        for key in ("buses", "bitrate", "sensor_lines", "sensor_baud"):
            if exc.message.startswith(f"hardware: {key} ="):
                line = lines.find(rf"^\s*{key}\s*=", header or 1) or header
        for name in cables:
            if f"cable {name!r}" in exc.message:
                line = cable_line(name)
                break
        raise SpecError(exc.message, path, line) from None
