"""A deterministic emulator of C610 ESCs with M2006 motors on a python-can bus.

It stands in for the drives in tests and dry runs: :meth:`C610Emulator.step`
reads the command frames waiting on its bus, advances each motor by ``dt``
and sends one feedback frame per ESC, as the real ESCs do every millisecond.

Motor model (an assumption, not a datasheet fit): the rotor speed follows
the commanded current through a first-order lag, ``tau dw/dt = k i - w``,
with ``k`` = 1000 rpm/A and ``tau`` = 20 ms; the torque current reported is
the command.

Fault injection: ESCs in :attr:`C610Emulator.silent` send no feedback, ESCs in
:attr:`C610Emulator.deaf` ignore their commands (and report zero current).
A command frame that is not 8 bytes is ignored and counted in
:attr:`C610Emulator.malformed`, as a drive would drop it.

The emulator keeps its own clock (:attr:`C610Emulator.time`, advanced by each
:meth:`~C610Emulator.step`) and stamps its frames with it; a bus created with
``preserve_timestamps=True`` delivers those stamps, so a group reading with
``clock=emulator.clock`` judges feedback age in emulated time, whatever the
host's load. :class:`EmulatedGroup` wires this up.
"""

from __future__ import annotations

import itertools
import math
import os
import struct
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import can

from cablekit.hardware.c610 import COUNTS_PER_TURN, MultiTurnEncoder, feedback_id
from cablekit.hardware.motors import C610Group

__all__ = ["C610Emulator", "EmulatedGroup", "MotorState"]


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
        self.malformed = 0  #: command frames dropped for a length other than 8 bytes
        self.time = 0.0  #: [s] emulated time, the timestamp of the frames sent
        self.silent: set[int] = set()  #: ESCs that send no feedback
        self.deaf: set[int] = set()  #: ESCs that ignore their commands

    def clock(self) -> float:
        """Emulated time [s] (a ``clock`` for :class:`~cablekit.hardware.C610Group`)."""
        return self.time

    def _apply(self, message: can.Message) -> None:
        if message.is_extended_id or message.arbitration_id not in (0x200, 0x1FF):
            return
        if message.is_error_frame or message.is_remote_frame or len(message.data) != 8:
            self.malformed += 1
            return
        currents = struct.unpack(">4h", bytes(message.data))
        base = 1 if message.arbitration_id == 0x200 else 5
        for slot, counts in enumerate(currents):
            esc = base + slot
            if esc in self.motors and esc not in self.deaf:
                self.motors[esc].current = counts / 1000.0
        self.commands_seen += 1

    def step(self, dt: float = 1e-3) -> None:
        """Apply waiting commands, advance the motors by ``dt`` [s], send feedback."""
        self.receive()
        self.time += dt
        for motor in self.motors.values():
            target = self.rpm_per_ampere * motor.current
            motor.rpm += (target - motor.rpm) * min(1.0, dt / self.time_constant)
            motor.counts += motor.rpm / 60.0 * dt * COUNTS_PER_TURN
        self.publish()

    def receive(self) -> None:
        """Apply the command frames waiting on the bus (the first part of :meth:`step`)."""
        while (message := self.bus.recv(timeout=0.0)) is not None:
            self._apply(message)

    def publish(self) -> None:
        """Send one feedback frame per answering ESC, stamped :attr:`time`.

        The last part of :meth:`step`; a plant that moves the motors itself
        calls :meth:`receive`, sets :attr:`motors` and :attr:`time`, then this.
        """
        for esc, motor in self.motors.items():
            angle = math.floor(motor.counts) % COUNTS_PER_TURN
            if esc in self.silent:
                continue
            data = struct.pack(">Hhhxx", angle, int(round(motor.rpm)), round(motor.current * 1000))
            self.bus.send(
                can.Message(
                    arbitration_id=feedback_id(esc),
                    data=data,
                    is_extended_id=False,
                    timestamp=self.time,
                )
            )


class EmulatedGroup(C610Group):
    """A :class:`~cablekit.hardware.C610Group` of emulated ESCs on a fresh virtual bus.

    The host end of the bus is the group's, the drives' end the
    :class:`C610Emulator`'s; feedback age is judged in emulated time. Call
    :meth:`tick` once per drive period; :meth:`close` zeroes the currents
    and shuts both ends down.

    Args:
        esc_ids: The ESC ids (1..8).
        channel: The virtual channel's name (default: a new one).
        rpm_per_ampere: The emulated motors' speed per ampere [rpm/A].
        time_constant: Their speed lag [s].
        timeout: See :class:`~cablekit.hardware.C610Group` [s].
        max_age: See :class:`~cablekit.hardware.C610Group` (emulated time) [s].
        current_tolerance: See :class:`~cablekit.hardware.C610Group` [A].
        ignored_after: See :class:`~cablekit.hardware.C610Group` [-].
        encoders: See :class:`~cablekit.hardware.C610Group`.
        strict: See :class:`~cablekit.hardware.C610Group`.
        recorder: See :class:`~cablekit.hardware.C610Group`.
        bus_name: See :class:`~cablekit.hardware.C610Group`.
    """

    _channels = itertools.count()

    def __init__(
        self,
        esc_ids: Sequence[int],
        channel: str | None = None,
        *,
        rpm_per_ampere: float = 1000.0,
        time_constant: float = 0.02,
        timeout: float = 1e-3,
        max_age: float = 3e-3,
        current_tolerance: float = 1.0,
        ignored_after: int | None = 100,
        encoders: Mapping[int, MultiTurnEncoder] | None = None,
        strict: bool = False,
        recorder: Callable[[can.Message], object] | None = None,
        bus_name: str | None = None,
    ) -> None:
        name = channel or f"cablekit-emulated-{os.getpid()}-{next(self._channels)}"
        self.host = can.Bus(interface="virtual", channel=name)
        self.drives = can.Bus(interface="virtual", channel=name, preserve_timestamps=True)
        self.emulator = C610Emulator(self.drives, esc_ids, rpm_per_ampere, time_constant)
        try:
            super().__init__(
                self.host,
                esc_ids,
                timeout=timeout,
                max_age=max_age,
                clock=self.emulator.clock,
                current_tolerance=current_tolerance,
                ignored_after=ignored_after,
                encoders=encoders,
                strict=strict,
                recorder=recorder,
                bus_name=bus_name,
            )
        except BaseException:
            self.host.shutdown()
            self.drives.shutdown()
            raise

    def tick(self, dt: float = 1e-3) -> None:
        """Advance the emulated drives by ``dt`` [s]; they apply the commands and send feedback."""
        self.emulator.step(dt)

    def close(self) -> None:
        """Zero current, release the frames and shut the bus down (idempotent)."""
        if self.closed:
            return
        try:
            super().close()
            self.tick(0.0)  # the drives apply the zero
        finally:
            self.host.shutdown()
            self.drives.shutdown()
