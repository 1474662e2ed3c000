"""The physical budget of the rig: CAN bus load and RS485 (Modbus RTU) sample rates.

CAN. A classic standard-id data frame with ``n``
data bytes is ``47 + 8 n`` bits on the wire: SOF 1, identifier 11, RTR 1,
IDE 1, r0 1, DLC 4, data ``8 n``, CRC 15, CRC delimiter 1, ACK 2, EOF 7
and the 3-bit intermission before the next frame. Bit stuffing (a
complementary bit after five equal ones) covers SOF through CRC,
``34 + 8 n`` bits; ``m`` stuffed bits carry at most ``floor((m - 1) / 4)``
stuff bits (the first run needs five bits, every later one four, as the
stuff bit starts it). For 8 data bytes: 111 bits nominal, 135 worst case.
Each bus carries the feedback of its drives (C610: fixed at 1 kHz, one
8-byte frame each) and one command frame per period for each of
``0x200`` (ESC 1-4) and ``0x1FF`` (ESC 5-8) in use. At 1 Mbit/s one
drive's feedback is 11.1 % of the bus nominal, 13.5 % worst case; six
drives with both command frames at 500 Hz (an arm8 bus) are ``(6 * 1000 +
2 * 500) * 111`` bits/s, 77.7 % nominal, and 94.5 % worst case. :func:`check_bus_load`
refuses a load above :data:`WORST_LIMIT` worst case or :data:`NOMINAL_LIMIT`
nominal and warns above :data:`NOMINAL_WARN` nominal.

RS485. A Modbus RTU read of ``r`` registers is an 8-byte request and a
``5 + 2 r``-byte response, each preceded by a 3.5-character silent gap; a
character is 11 bits (start, 8 data, parity or a second stop, stop). At
``baud`` bit/s one transaction takes ``(8 + 5 + 2 r + 7) 11 / baud`` s, the
sensor's reply latency excluded (``turnaround``). ``N`` sensors polled
round-robin on a line are each sampled every ``N`` transactions; a sample
is at most one round plus its own transaction old when the next arrives.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from typing import NamedTuple

from cablekit.errors import CablekitWarning, HardwareError
from cablekit.hardware.c610 import MAX_ESCS, command_id

__all__ = [
    "NOMINAL_LIMIT",
    "NOMINAL_WARN",
    "WORST_LIMIT",
    "BusLoad",
    "LineBudget",
    "can_bus_load",
    "can_frame_bits",
    "check_bus_load",
    "modbus_transaction_time",
    "rs485_budget",
]

WORST_LIMIT = 1.0  #: refuse a bus whose worst-case load exceeds this [-]
NOMINAL_LIMIT = 0.9  #: refuse a bus whose nominal load exceeds this [-]
NOMINAL_WARN = 0.8  #: warn when the nominal load exceeds this [-]
FEEDBACK_RATE = 1000.0  #: [Hz] C610 feedback rate per drive (fixed by the drive)
BITS_PER_CHARACTER = 11  #: RTU character: start, 8 data, parity/stop, stop
GAP_CHARACTERS = 3.5  #: RTU silent interval before each frame [characters]


def can_frame_bits(data_bytes: int = 8, worst_case: bool = False) -> int:
    """Bits on the wire of a classic standard-id data frame, intermission included.

    Args:
        data_bytes: Data length 0..8 [bytes].
        worst_case: Add the most stuff bits the frame can carry.

    Raises:
        HardwareError: ``data_bytes`` outside 0..8.
    """
    if isinstance(data_bytes, bool) or not isinstance(data_bytes, int) or not 0 <= data_bytes <= 8:
        raise HardwareError(f"CAN data length {data_bytes!r} bytes; valid: an integer 0..8")
    bits = 47 + 8 * data_bytes
    if worst_case:
        stuffed = 34 + 8 * data_bytes  # SOF through CRC
        bits += (stuffed - 1) // 4
    return bits


class BusLoad(NamedTuple):
    """The load of one CAN bus.

    Attributes:
        bus: The bus' name.
        drives: Drives on the bus [-].
        command_frames: Command frames per period (1 or 2) [-].
        command_rate: Command rate [Hz].
        frames_per_second: Feedback plus command frames [1/s].
        bitrate: [bit/s].
        nominal: Load without stuff bits [-] (1 = 100 %).
        worst_case: Load with worst-case stuffing [-].
    """

    bus: str
    drives: int
    command_frames: int
    command_rate: float
    frames_per_second: float
    bitrate: float
    nominal: float
    worst_case: float

    @property
    def verdict(self) -> str:
        """``"ok"``, ``"warn"`` (above 80 % nominal) or ``"refused"``."""
        if self.worst_case > WORST_LIMIT or self.nominal > NOMINAL_LIMIT:
            return "refused"
        return "warn" if self.nominal > NOMINAL_WARN else "ok"

    def describe(self) -> str:
        """One line: drives, rates and both loads."""
        return (
            f"bus {self.bus}: {self.drives} drives x {FEEDBACK_RATE:g} Hz feedback + "
            f"{self.command_frames} command frame(s) x {self.command_rate:g} Hz = "
            f"{self.frames_per_second:g} frames/s at {self.bitrate / 1e3:g} kbit/s: "
            f"{self.nominal:.1%} nominal, {self.worst_case:.1%} worst case"
        )


def _positive(name: str, value: float) -> float:
    if not (math.isfinite(value) and value > 0):
        raise HardwareError(f"{name} = {value!r}; valid: finite and > 0")
    return float(value)


def can_bus_load(
    esc_ids: Sequence[int] | int,
    *,
    command_rate: float,
    bitrate: float = 1e6,
    feedback_rate: float = FEEDBACK_RATE,
    bus: str = "can",
) -> BusLoad:
    """The load of a bus of C610 drives.

    Args:
        esc_ids: The drives' ESC ids 1..8, or their number ``n`` (ESC 1..n).
        command_rate: Rate of the command frames (the loop's rate) [Hz].
        bitrate: [bit/s].
        feedback_rate: Feedback frames per drive per second [Hz].
        bus: The bus' name in messages.

    Raises:
        HardwareError: No drives, more than 8, or a rate not > 0.
    """
    if isinstance(esc_ids, int):
        if not 1 <= esc_ids <= MAX_ESCS:
            raise HardwareError(f"{esc_ids} drives on bus {bus}; valid: 1..{MAX_ESCS}")
        ids = list(range(1, esc_ids + 1))
    else:
        ids = list(esc_ids)
        if not ids or len(set(ids)) != len(ids):
            raise HardwareError(f"ESC ids {ids} on bus {bus}; valid: 1..8 distinct ids in 1..8")
    frames = len({command_id(esc) for esc in ids})
    rate = _positive("command rate [Hz]", command_rate)
    per_second = len(ids) * _positive("feedback rate [Hz]", feedback_rate) + frames * rate
    bits = _positive("bitrate [bit/s]", bitrate)
    return BusLoad(
        bus,
        len(ids),
        frames,
        rate,
        per_second,
        bits,
        per_second * can_frame_bits(8) / bits,
        per_second * can_frame_bits(8, worst_case=True) / bits,
    )


def check_bus_load(load: BusLoad) -> BusLoad:
    """Return ``load`` if the bus can carry it; warn above 80 % nominal.

    Raises:
        HardwareError: Worst case above 100 % or nominal above 90 % (the
            message has both loads and the configuration).
    """
    if load.verdict == "refused":
        raise HardwareError(
            f"{load.describe()}; valid: worst case <= {WORST_LIMIT:.0%} and nominal <= "
            f"{NOMINAL_LIMIT:.0%} (fewer drives per bus, or a lower command rate)"
        )
    if load.verdict == "warn":
        warnings.warn(
            f"{load.describe()}: above {NOMINAL_WARN:.0%} nominal, little margin",
            CablekitWarning,
            stacklevel=2,
        )
    return load


def modbus_transaction_time(baudrate: float, registers: int = 2, turnaround: float = 0.0) -> float:
    """Line time of one Modbus RTU read of ``registers`` registers [s] (gaps included).

    Args:
        baudrate: [bit/s].
        registers: Registers read (1..125).
        turnaround: The sensor's reply latency, added as is [s].
    """
    if isinstance(registers, bool) or not isinstance(registers, int) or not 1 <= registers <= 125:
        raise HardwareError(f"Modbus registers per read {registers!r}; valid: an integer 1..125")
    characters = 8 + (5 + 2 * registers) + 2 * GAP_CHARACTERS
    if not (math.isfinite(turnaround) and turnaround >= 0):
        raise HardwareError(f"Modbus turnaround = {turnaround!r} s; valid: finite and >= 0")
    return characters * BITS_PER_CHARACTER / _positive("baud rate [bit/s]", baudrate) + turnaround


class LineBudget(NamedTuple):
    """What one RS485 line delivers to each of its sensors, polled round-robin.

    Attributes:
        line: The line's index [-].
        sensors: Sensors on the line [-].
        baudrate: [bit/s].
        transaction_time: One read [s].
        line_rate: Reads per second on the line [Hz].
        sample_rate: Samples per second of each sensor [Hz].
        max_age: Oldest a sample gets before the next arrives [s].
    """

    line: int
    sensors: int
    baudrate: float
    transaction_time: float
    line_rate: float
    sample_rate: float
    max_age: float


def rs485_budget(
    sensors: int,
    baudrate: float,
    lines: int = 1,
    *,
    registers: int = 2,
    turnaround: float = 0.0,
    required_rate: float | None = None,
) -> list[LineBudget]:
    """Per-line sample rate and age of ``sensors`` spread evenly over ``lines`` lines.

    Args:
        sensors: Sensors in all [-] (>= 1).
        baudrate: Each line's baud rate [bit/s].
        lines: RS485 lines [-] (1..sensors).
        registers: Registers per read.
        turnaround: Each sensor's reply latency [s].
        required_rate: Samples per second each sensor must give [Hz], or None.

    Raises:
        HardwareError: Bad counts, or a line that cannot give ``required_rate``.
    """
    for name, value in (("sensors", sensors), ("lines", lines)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise HardwareError(f"RS485 {name} = {value!r}; valid: an integer >= 1")
    if lines > sensors:
        raise HardwareError(f"RS485 lines = {lines} for {sensors} sensors; valid: 1..{sensors}")
    period = modbus_transaction_time(baudrate, registers, turnaround)
    budgets = []
    for line in range(lines):
        count = sensors // lines + (1 if line < sensors % lines else 0)
        budgets.append(
            LineBudget(
                line,
                count,
                float(baudrate),
                period,
                1 / period,
                1 / (count * period),
                (count + 1) * period,
            )
        )
    if required_rate is not None:
        slow = [b for b in budgets if b.sample_rate < required_rate]
        if slow:
            worst = min(slow, key=lambda b: b.sample_rate)
            raise HardwareError(
                f"{worst.sensors} sensors on one {baudrate:g}-baud RS485 line give "
                f"{worst.sample_rate:.1f} Hz each ({worst.transaction_time * 1e3:.3f} ms per "
                f"read); valid: >= {required_rate:g} Hz (more lines, fewer sensors per line, "
                "or a higher baud rate)"
            )
    return budgets
