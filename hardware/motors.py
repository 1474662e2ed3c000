"""A group of C610 ESCs on one CAN bus: send currents, read feedback, fail safe.

Used as a context manager, the group commands zero current on exit, also
when the body raises, so a crash never leaves a motor driven::

    with C610Group(can.Bus(interface="socketcan", channel="can0"), [1, 2, 3, 4, 5, 6]) as motors:
        motors.send_currents([0.5, 0, 0, 0, 0, -0.5])  # [A]
        feedback = motors.read_feedback()
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from types import TracebackType

import can

from cablekit.errors import CommandRangeError, HardwareTimeout
from cablekit.hardware.c610 import (
    MAX_CURRENT,
    Feedback,
    MultiTurnEncoder,
    command_id,
    decode_feedback,
    encode_currents,
    feedback_id,
)

__all__ = ["C610Group"]


class C610Group:
    """ESCs ``esc_ids`` (1..8, at most 8 per bus) on ``bus``.

    Args:
        bus: An open python-can bus.
        esc_ids: The ESC ids in the order currents are given.
        timeout: How long :meth:`read_feedback` waits for every ESC [s].
    """

    def __init__(self, bus: can.BusABC, esc_ids: Sequence[int], timeout: float = 0.01) -> None:
        ids = list(esc_ids)
        if not ids or len(set(ids)) != len(ids):
            raise CommandRangeError("esc_ids", ids, "1 to 8 distinct ids in 1..8")
        for esc in ids:
            command_id(esc)
        self.bus = bus
        self.esc_ids = ids
        self.timeout = timeout
        self.encoders = {esc: MultiTurnEncoder() for esc in ids}
        self.last_feedback: dict[int, Feedback] = {}

    def send_currents(self, currents: Sequence[float]) -> None:
        """Command one current [A] per ESC, in ``esc_ids`` order (|i| <= 10 A)."""
        values = list(currents)
        if len(values) != len(self.esc_ids):
            raise CommandRangeError(
                "number of currents", len(values), f"{len(self.esc_ids)} (one per ESC)"
            )
        for esc, current in zip(self.esc_ids, values):
            value = float(current)
            if not math.isfinite(value) or abs(value) > MAX_CURRENT:
                raise CommandRangeError(
                    f"current of ESC {esc} [A]",
                    current,
                    f"finite, -{MAX_CURRENT:g}..{MAX_CURRENT:g} A",
                )
        frames = {0x200: [0.0] * 4, 0x1FF: [0.0] * 4}
        for esc, current in zip(self.esc_ids, values):
            frames[command_id(esc)][(esc - 1) % 4] = current
        payloads = {fid: encode_currents(frame) for fid, frame in frames.items()}
        for fid, payload in payloads.items():
            if any(command_id(esc) == fid for esc in self.esc_ids):
                self.bus.send(can.Message(arbitration_id=fid, data=payload, is_extended_id=False))

    def stop(self) -> None:
        """Command zero current to every ESC."""
        self.send_currents([0.0] * len(self.esc_ids))

    def read_feedback(self) -> dict[int, Feedback]:
        """Wait for one feedback frame from every ESC; update the encoders.

        Raises:
            HardwareTimeout: Some ESC did not report within ``timeout``.
            FrameDecodeError: A corrupt feedback frame.
        """
        wanted = {feedback_id(esc): esc for esc in self.esc_ids}
        got: dict[int, Feedback] = {}
        deadline = time.monotonic() + self.timeout
        while len(got) < len(wanted):
            remaining = deadline - time.monotonic()
            message = self.bus.recv(timeout=max(0.0, remaining))
            if message is None:
                if remaining <= 0:
                    missing = sorted(esc for fid, esc in wanted.items() if esc not in got)
                    raise HardwareTimeout("ESC", missing, self.timeout)
                continue
            esc_id = wanted.get(message.arbitration_id)
            if esc_id is None or message.is_extended_id:
                continue
            feedback = decode_feedback(message.data, message.arbitration_id)
            self.encoders[esc_id].update(feedback.angle)
            got[esc_id] = feedback
        self.last_feedback.update(got)
        return got

    def travel(self) -> list[float]:
        """Cable travel of every ESC's lead screw since homing [m]."""
        return [self.encoders[esc].travel for esc in self.esc_ids]

    def home(self) -> None:
        """Make the current positions the zero of travel."""
        for encoder in self.encoders.values():
            encoder.home()

    def __enter__(self) -> C610Group:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.stop()
