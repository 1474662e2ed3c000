"""Tension sensors polled round-robin in the background, read without blocking.

A Modbus read blocks until the answer or its timeout (50 ms by default), so
a loop that reads its sensor directly takes that long to notice a silent
one. :class:`SensorPoller` reads the sensors of one RS485 line in turn from
a thread and keeps each sensor's newest sample and its time; the loop reads
:class:`PolledSensor` objects (each a :class:`~cablekit.hardware.TensionSensor`)
that return the newest sample at once, or raise when it is older than
``max_age`` or the sensor's last read failed. The time to a fault is then
the loop's period, whatever the line does. ``max_age`` comes from the line's
budget (:func:`cablekit.hardware.budget.rs485_budget`: the round-robin
period of ``N`` sensors plus margin).

Usage::

    with SensorPoller([sensor_a, sensor_b], max_age=0.02) as poller:
        poller.wait_ready(1.0)
        loop = TensionLoop(motors, poller["m1_c0"], admittance)
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

from cablekit.errors import HardwareError, HardwareTimeout
from cablekit.hardware.closing import Closing
from cablekit.hardware.sensors import TensionSensor

__all__ = ["PolledSensor", "SensorPoller"]


def wait_for_samples(sensors: Sequence[Any], timeout: float) -> None:
    """Wait until every one of ``sensors`` (each with ``name`` and ``samples``) has a sample.

    Raises:
        HardwareTimeout: Some sensor had none within ``timeout`` [s], naming them.
    """
    deadline = time.monotonic() + timeout
    while (waiting := [p.name for p in sensors if p.samples == 0]) and (
        time.monotonic() < deadline
    ):
        time.sleep(1e-3)
    if waiting:
        raise HardwareTimeout("tension sensor", waiting, timeout)


class PolledSensor:
    """The newest sample of one polled sensor (a :class:`~cablekit.hardware.TensionSensor`).

    Attributes:
        name: The sensor's name.
        max_age: Oldest sample :meth:`read` returns [s].
        samples: Readings taken so far [-].
        clock: The time base of the samples' stamps and ages [s] (a
            simulated robot may set its simulated time).
    """

    def __init__(self, sensor: TensionSensor, max_age: float, clock: Callable[[], float]) -> None:
        self.sensor = sensor
        self.name = sensor.name
        self.max_age = max_age
        self.samples = 0
        self.clock = clock
        self._value: float | None = None
        self._stamp: float | None = None
        self._error: BaseException | None = None

    def _poll(self) -> None:
        try:
            value = float(self.sensor.read())
        except HardwareError as exc:
            self._error = exc
            return
        self._value, self._stamp, self._error = value, self.clock(), None
        self.samples += 1

    def age(self) -> float:
        """Age of the newest sample [s] (infinite before the first)."""
        return math.inf if self._stamp is None else self.clock() - self._stamp

    def read(self) -> float:
        """The newest tension sample [N], without waiting.

        Raises:
            HardwareError: The sensor's last read failed (its own error, e.g. a SensorError).
            HardwareTimeout: No sample yet, or the newest is older than ``max_age``.
        """
        error, value, age = self._error, self._value, self.age()
        if error is not None:
            raise error
        if value is None or age > self.max_age:
            why = "no sample yet" if value is None else f"newest sample {age * 1e3:.3g} ms old"
            raise HardwareTimeout(
                "tension sensor",
                [f"{self.name!r} ({why}; valid: <= {self.max_age * 1e3:g} ms)"],
                self.max_age,
            )
        return value


class SensorPoller(Closing):
    """Reads ``sensors`` (one RS485 line) in turn from a background thread.

    Args:
        sensors: The line's sensors, each a :class:`~cablekit.hardware.TensionSensor`
            with a distinct ``name``.
        max_age: Oldest sample a reader accepts [s] (> 0).
        period: Shortest round of the line [s] (the thread sleeps out the
            rest, so instant sensors do not spin a core).
        clock: Time base [s] (``time.monotonic``).

    Raises:
        HardwareError: No sensors, repeated names, or ``max_age`` not > 0.
    """

    def __init__(
        self,
        sensors: Sequence[TensionSensor],
        *,
        max_age: float,
        period: float = 1e-3,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        names = [s.name for s in sensors]
        if not names or len(set(names)) != len(names):
            raise HardwareError(f"SensorPoller sensors {names}; valid: one or more distinct names")
        if not (math.isfinite(max_age) and max_age > 0):
            raise HardwareError(f"SensorPoller max_age = {max_age!r} s; valid: finite and > 0")
        self.sensors = [PolledSensor(s, float(max_age), clock) for s in sensors]
        self._by_name = {p.name: p for p in self.sensors}
        self.period = float(period)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="cablekit-sensor-poller")
        self._thread.daemon = True
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            start = time.monotonic()
            for polled in self.sensors:
                if self._stop.is_set():
                    return
                polled._poll()
            self._stop.wait(max(0.0, self.period - (time.monotonic() - start)))

    def __getitem__(self, name: str) -> PolledSensor:
        try:
            return self._by_name[name]
        except KeyError:
            valid = ", ".join(self._by_name)
            raise HardwareError(f"no polled sensor {name!r}; valid: {valid}") from None

    def wait_ready(self, timeout: float) -> None:
        """Wait until every sensor has a sample.

        Raises:
            HardwareTimeout: Some sensor had none within ``timeout`` [s].
        """
        wait_for_samples(self.sensors, timeout)

    def close(self) -> None:
        """Stop the thread (after the read in progress; idempotent)."""
        self._stop.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join()
