"""A deterministic emulator of C610 ESCs with M2006 motors on a python-can bus.

It stands in for the drives in tests and dry runs: :meth:`C610Emulator.step`
reads the command frames waiting on its bus, advances each motor by ``dt``
and sends one feedback frame per ESC, as the real ESCs do every millisecond.

Motor model (an assumption, not a datasheet fit): the rotor speed follows
the commanded current through a first-order lag, ``tau dw/dt = k i - w``,
with ``k`` = 1000 rpm/A and ``tau`` = 20 ms; the torque current reported is
the command.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass

import can

from cablekit.hardware.c610 import COUNTS_PER_TURN, command_id, feedback_id

__all__ = ["C610Emulator", "MotorState"]


@dataclass
class MotorState:
    """State of one emulated motor.

    Attributes:
        counts: Unwrapped rotor position [counts].
        rpm: Rotor speed [rpm].
        current: Last commanded current [A].
    """

    counts: float = 0.0
    rpm: float = 0.0
    current: float = 0.0


class C610Emulator:
    """Emulated ESCs ``esc_ids`` answering on ``bus``.

    Args:
        bus: A python-can bus (e.g. ``can.Bus(interface="virtual", channel=...)``).
        esc_ids: ESC ids 1..8 to emulate.
        rpm_per_ampere: Steady-state rotor speed per ampere [rpm/A].
        time_constant: Speed lag [s].
    """

    def __init__(
        self,
        bus: can.BusABC,
        esc_ids: Sequence[int],
        rpm_per_ampere: float = 1000.0,
        time_constant: float = 0.02,
    ) -> None:
        self.bus = bus
        self.motors = {esc: MotorState() for esc in esc_ids}
        for esc in esc_ids:
            feedback_id(esc)
        self.rpm_per_ampere = rpm_per_ampere
        self.time_constant = time_constant
        self.commands_seen = 0

    def _apply(self, message: can.Message) -> None:
        if message.is_extended_id or message.arbitration_id not in (0x200, 0x1FF):
            return
        currents = struct.unpack(">4h", bytes(message.data))
        base = 1 if message.arbitration_id == 0x200 else 5
        for slot, counts in enumerate(currents):
            esc = base + slot
            if esc in self.motors and command_id(esc) == message.arbitration_id:
                self.motors[esc].current = counts / 1000.0
        self.commands_seen += 1

    def step(self, dt: float = 1e-3) -> None:
        """Apply waiting commands, advance the motors by ``dt`` [s], send feedback."""
        while (message := self.bus.recv(timeout=0.0)) is not None:
            self._apply(message)
        for esc, motor in self.motors.items():
            target = self.rpm_per_ampere * motor.current
            motor.rpm += (target - motor.rpm) * min(1.0, dt / self.time_constant)
            motor.counts += motor.rpm / 60.0 * dt * COUNTS_PER_TURN
            angle = math.floor(motor.counts) % COUNTS_PER_TURN
            data = struct.pack(">Hhhxx", angle, int(round(motor.rpm)), round(motor.current * 1000))
            self.bus.send(
                can.Message(arbitration_id=feedback_id(esc), data=data, is_extended_id=False)
            )
