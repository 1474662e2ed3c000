"""Where each cable of a rig is wired (drive: bus and ESC; sensor: line and unit), by name.

Every fault the rig reports names the cable it is about as
:meth:`Wiring.where` spells it (``cable m1_c0 (bus can0, ESC 1; sensor line
0, unit 1)``), and carries the cables in its ``cables`` attribute.
"""

from __future__ import annotations

import re
from typing import TYPE_CHECKING, NamedTuple

from cablekit.errors import FrameDecodeError, HardwareError, HardwareTimeout

if TYPE_CHECKING:
    from cablekit.robots.spec import HardwareSpec

__all__ = ["Drive", "SensorSlot", "Wiring", "with_cable"]


class Drive(NamedTuple):
    """Where a cable's drive is: its CAN bus and ESC id."""

    bus: str
    esc: int


class SensorSlot(NamedTuple):
    """Where a cable's tension sensor is: its RS485 line and Modbus unit id."""

    line: int
    unit: int


class Wiring:
    """The drive and sensor of every cable of a ``[hardware]`` table.

    Attributes:
        cables: Cable names, in spec order.
        drives: Cable -> :class:`Drive`.
        sensor_slots: Cable -> :class:`SensorSlot`.
    """

    def __init__(self, hardware: HardwareSpec) -> None:
        self.cables = list(hardware.cables)
        self.drives = {c: Drive(h.bus, h.esc) for c, h in hardware.cables.items()}
        self.sensor_slots = {
            c: SensorSlot(h.sensor_line, h.sensor_unit) for c, h in hardware.cables.items()
        }

    def cable_at(self, bus: str, esc: int) -> str:
        """The cable driven by ESC ``esc`` on ``bus``."""
        for cable, drive in self.drives.items():
            if drive == (bus, esc):
                return cable
        raise HardwareError(f"no cable on bus {bus} ESC {esc}")

    def where(self, cable: str) -> str:
        """``cable m1_c0 (bus can0, ESC 1; sensor line 0, unit 1)``: a cable as messages name it."""
        drive, slot = self.drives[cable], self.sensor_slots[cable]
        return (
            f"cable {cable} (bus {drive.bus}, ESC {drive.esc}; "
            f"sensor line {slot.line}, unit {slot.unit})"
        )

    def named(self, bus: str, exc: HardwareError) -> HardwareError:
        """``exc`` of ``bus`` with the cables of the drives it is about named first."""
        escs: list[int] = []
        if isinstance(exc, HardwareTimeout):
            escs = [int(m.group()) for m in (re.match(r"\d+", str(x)) for x in exc.missing) if m]
        elif isinstance(exc, FrameDecodeError) and exc.arbitration_id is not None:
            esc = exc.arbitration_id - 0x200
            escs = [esc] if (bus, esc) in self.drives.values() else []
        else:
            escs = [int(e) for e in re.findall(r"ESC (\d+)", str(exc))[:1]]
        cables = [c for c, d in self.drives.items() if d.bus == bus and d.esc in escs]
        who = ", ".join(self.where(c) for c in cables) if cables else f"bus {bus}"
        return with_cable(exc, f"{who}: {exc}", cables)

    def about(self, k: int, exc: HardwareError, message: str | None = None) -> HardwareError:
        """``exc`` about cable ``k`` (spec order): its name, then ``message`` (or ``exc``'s)."""
        cable = self.cables[k]
        text = f"{self.where(cable)}: {exc if message is None else message}"
        return with_cable(exc, text, [cable])


def with_cable(exc: HardwareError, message: str | None, cables: list[str]) -> HardwareError:
    """A copy of ``exc`` (same type and data) with ``message`` and the ``cables`` it is about."""
    named = type(exc).__new__(type(exc))
    HardwareError.__init__(named, message if message is not None else str(exc))
    named.__dict__.update(exc.__dict__)
    named.cables = cables  # type: ignore[attr-defined]
    return named
