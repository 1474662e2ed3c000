"""DJI C610 ESC protocol (RM2006 / M2006 P36 motors) over CAN.

As the RoboMaster C610 user guide (2019.03 v1.0) specifies it in its CAN
protocol section: 1 Mbit/s, standard 11-bit identifiers, big-endian fields,
1 kHz:

- command ``0x200`` carries currents for ESC 1-4 and ``0x1FF`` for ESC 5-8:
  four int16, -10000..10000 <-> -10..10 A;
- feedback ``0x200 + id`` (``0x201``..``0x208``): rotor angle uint16
  0..8191 (one rotor turn), rotor speed int16 [rpm], torque current int16
  (same scale as the command: 1 count = 1 mA), two reserved bytes.

The output shaft turns once per 36 rotor turns and, on the arm, drives a
1 mm-lead screw: :class:`MultiTurnEncoder` unwraps the rotor angle into
output angle and cable travel.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence
from typing import NamedTuple

from cablekit.errors import CommandRangeError, FrameDecodeError

__all__ = [
    "COUNTS_PER_TURN",
    "GEAR_RATIO",
    "LEAD",
    "MAX_CURRENT",
    "MAX_ESCS",
    "Feedback",
    "MultiTurnEncoder",
    "command_id",
    "decode_feedback",
    "encode_currents",
    "feedback_id",
]

MAX_CURRENT = 10.0  #: [A] command range of the C610
COUNTS_PER_AMPERE = 1000.0  #: [1/A] command and feedback current scale
COUNTS_PER_TURN = 8192  #: rotor encoder counts per rotor turn
GEAR_RATIO = 36.0  #: rotor turns per output-shaft turn (M2006 P36)
LEAD = 1e-3  #: [m] cable travel per output-shaft turn (arm lead screws)
MAX_ESCS = 8  #: ESC ids 1..8 share one bus


class Feedback(NamedTuple):
    """One feedback frame of an ESC.

    Attributes:
        angle: Rotor angle [counts], 0..8191 per rotor turn.
        rpm: Rotor speed [rpm].
        current: Torque current [A].
    """

    angle: int
    rpm: int
    current: float


def _check_id(esc_id: int) -> int:
    if isinstance(esc_id, bool) or not isinstance(esc_id, int) or not 1 <= esc_id <= MAX_ESCS:
        raise CommandRangeError("ESC id", esc_id, f"an integer 1..{MAX_ESCS}")
    return esc_id


def command_id(esc_id: int) -> int:
    """Arbitration id of the command frame that carries ESC ``esc_id`` (1-8)."""
    return 0x200 if _check_id(esc_id) <= 4 else 0x1FF


def feedback_id(esc_id: int) -> int:
    """Arbitration id of the feedback frames of ESC ``esc_id`` (1-8)."""
    return 0x200 + _check_id(esc_id)


def encode_currents(currents: Sequence[float]) -> bytes:
    """Data of one command frame: four currents [A], each within +-10 A.

    Raises:
        CommandRangeError: Not four values, a NaN, or |current| > 10 A.
    """
    values = list(currents)
    if len(values) != 4:
        raise CommandRangeError("number of currents", len(values), "exactly 4 (one frame)")
    counts = []
    for k, current in enumerate(values):
        value = float(current)
        if not math.isfinite(value) or abs(value) > MAX_CURRENT:
            raise CommandRangeError(
                f"current[{k}] [A]", current, f"finite, -{MAX_CURRENT:g}..{MAX_CURRENT:g} A"
            )
        counts.append(int(round(value * COUNTS_PER_AMPERE)))
    return struct.pack(">4h", *counts)


def decode_feedback(data: bytes | bytearray, arbitration_id: int | None = None) -> Feedback:
    """Decode the data of a feedback frame.

    Raises:
        FrameDecodeError: Not 8 bytes, or an angle above 8191.
    """
    raw = bytes(data)
    if len(raw) != 8:
        raise FrameDecodeError(f"feedback has {len(raw)} bytes; valid: 8", arbitration_id, raw)
    angle, rpm, current = struct.unpack(">Hhh", raw[:6])
    if angle >= COUNTS_PER_TURN:
        raise FrameDecodeError(
            f"rotor angle {angle} counts; valid: 0..{COUNTS_PER_TURN - 1}", arbitration_id, raw
        )
    return Feedback(angle=angle, rpm=rpm, current=current / COUNTS_PER_AMPERE)


class MultiTurnEncoder:
    """Unwraps the rotor angle into output angle and cable travel, with homing.

    Consecutive samples must be less than half a rotor turn apart: at 1 kHz
    that allows 30 000 rotor rpm, twice the M2006's no-load speed.

    Args:
        gear_ratio: Rotor turns per output turn.
        lead: Cable travel per output turn [m].
    """

    def __init__(self, gear_ratio: float = GEAR_RATIO, lead: float = LEAD) -> None:
        if not gear_ratio > 0 or not lead > 0:
            raise CommandRangeError("gear_ratio, lead", (gear_ratio, lead), "both > 0")
        self.gear_ratio = gear_ratio
        self.lead = lead
        self._last: int | None = None
        self._counts = 0
        self._home = 0

    def update(self, angle: int) -> float:
        """Feed one rotor angle [counts]; return the cable travel from home [m]."""
        if not 0 <= angle < COUNTS_PER_TURN:
            raise FrameDecodeError(f"rotor angle {angle} counts; valid: 0..{COUNTS_PER_TURN - 1}")
        if self._last is None:
            self._counts = angle
        else:
            half = COUNTS_PER_TURN // 2
            self._counts += (angle - self._last + half) % COUNTS_PER_TURN - half
        self._last = angle
        return self.travel

    def home(self) -> None:
        """Make the current position the zero of travel and output angle."""
        self._home = self._counts

    @property
    def rotor_turns(self) -> float:
        """Rotor turns since home."""
        return (self._counts - self._home) / COUNTS_PER_TURN

    @property
    def output_angle(self) -> float:
        """Output-shaft angle since home [rad]."""
        return 2.0 * math.pi * self.rotor_turns / self.gear_ratio

    @property
    def travel(self) -> float:
        """Cable travel since home [m]."""
        return self.rotor_turns / self.gear_ratio * self.lead
