"""The rig: a robot's drives and tension sensors from the ``[hardware]`` table of its spec.

:meth:`Rig.from_spec` builds it in two steps: :meth:`RigConfig.from_spec
<cablekit.hardware.RigConfig.from_spec>` reads :attr:`CableRobot.hardware
<cablekit.robots.CableRobot>` and the options into one value (checked
against the physical budget first: a bus whose load at ``rate_hz`` cannot
fit is refused with the computed load), and :meth:`Rig.from_config` opens
the devices it describes (:func:`~cablekit.hardware.rig_devices.open_devices`):

- one :class:`~cablekit.hardware.C610Group` per CAN bus holding every ESC of
  that bus (one writer per command frame, by construction), with each
  cable's multi-turn encoder (``lead_mm``, ``gear``), feedback older than
  three loop periods refused, and any frame that is not its drives'
  feedback refused (``strict``);
- one :class:`~cablekit.hardware.SensorPoller` per RS485 line, paced at the
  line's budget (:func:`~cablekit.hardware.budget.rs485_budget`), whose
  samples are refused when older than ``sensor_age_margin`` (3) times the
  age the budget allows;
- the maps cable -> (bus, ESC) and cable -> (line, unit).

Scheduling (``realtime=True``, the default): the sensor process and the
loop's thread (for each :class:`~cablekit.hardware.LoopRunner` run, through
:meth:`Rig.scheduling`) ask for ``SCHED_FIFO``, locked memory and CPUs of
their own (:mod:`cablekit.hardware.realtime`); what they were granted is
:attr:`Rig.realtime`, and a refusal is a logged warning, not an error. A
simulated rig in lockstep asks for nothing (it never waits, so at
``SCHED_FIFO`` it would hold its core).

By default (``can_interface="virtual"``) the drives are
:class:`~cablekit.hardware.C610Emulator` instances on python-can virtual
buses, each cable a :class:`~cablekit.hardware.CablePlant` of the spec's
stiffness ``EA / (l_drive + l(q0))``, and the sensors are read over Modbus
RTU from one :class:`~cablekit.hardware.modbus_server.LoopbackModbusServer`
per line. ``can_interface="socketcan"`` with ``channels`` (one per spec
bus, default the spec's names) and ``serial`` (one port per line) drives
the real rig.

Limits: commands are clipped to ``max_current`` (<= 10 A) and a NaN
command is refused; a tension above the cable's ``tension_max`` or a travel
outside ``travel_limits`` is a fault (:meth:`Rig.check`). Every fault
message names the cable, its bus and ESC or its line and unit.

``with rig:`` zeroes every drive and closes everything on exit;
:meth:`Rig.close` is idempotent.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from cablekit.arrays import FloatArray
from cablekit.control.measurements import Measurements
from cablekit.errors import CommandRangeError, HardwareError
from cablekit.hardware import budget
from cablekit.hardware import realtime as rt
from cablekit.hardware.c610 import MAX_CURRENT
from cablekit.hardware.closing import Closing
from cablekit.hardware.emulator import EmulatedGroup
from cablekit.hardware.motors import C610Group
from cablekit.hardware.plant import CablePlant
from cablekit.hardware.polling import PolledSensor, SensorPoller
from cablekit.hardware.realtime import RealtimeGrant
from cablekit.hardware.rig_config import RigConfig
from cablekit.hardware.rig_devices import RigDevices, open_devices
from cablekit.hardware.sensor_host import SensorHost
from cablekit.hardware.sensors import RegisterMap
from cablekit.hardware.wiring import Drive, SensorSlot, Wiring, with_cable

if TYPE_CHECKING:
    import can

    from cablekit.robots import CableRobot
    from cablekit.robots.spec import HardwareSpec

__all__ = ["Drive", "Measurements", "Rig", "SensorSlot"]

DRIVE_PERIOD = 1e-3  #: [s] C610 feedback period (the emulated drives step at it)


class Rig(Closing):
    """Drives and sensors of one robot; build it with :meth:`from_spec` or :meth:`from_config`.

    Attributes:
        config: The :class:`~cablekit.hardware.RigConfig` the rig was built from.
        name: The robot's name.
        cables: Cable names, in spec order (the order of every array).
        drives: Cable -> :class:`Drive`.
        sensor_slots: Cable -> :class:`SensorSlot`.
        groups: Bus name -> its :class:`~cablekit.hardware.C610Group`.
        sensors: Cable -> its :class:`~cablekit.hardware.PolledSensor`.
        bus_loads: Bus name -> its :class:`~cablekit.hardware.budget.BusLoad` at ``rate_hz``.
        line_budgets: Line -> its :class:`~cablekit.hardware.budget.LineBudget`.
        rate_hz: Loop rate the buses were checked for [Hz].
        tension_max: Upper tension bound of each cable [N].
        travel_limits: Soft travel limits ``(low, high)`` from home [m].
        max_current: Command limit [A].
        plants: Cable -> emulated :class:`~cablekit.hardware.CablePlant` (emulated drives only).
        servers: The loopback Modbus servers (emulated sensors only), by line
            (their ``delay`` and ``corrupt_crc`` inject faults).
        host: The sensor process (:class:`~cablekit.hardware.sensor_host.SensorHost`),
            or ``None`` when the sensors are polled by threads of this process.
        simulated: True when the robot itself is simulated (a twin): the
            :class:`~cablekit.hardware.LoopRunner` then runs in lockstep with
            it (simulated time, no waiting) instead of on the wall clock.
        use_realtime: The loop's thread asks for real-time scheduling
            (:meth:`scheduling`).
        realtime: Task (``"the loop"``, ``"the sensor host"``) -> what its
            scheduling request was granted (the loop's: of the latest run).
    """

    simulated: bool = False

    def __init__(
        self,
        name: str,
        hardware: HardwareSpec,
        groups: Mapping[str, C610Group],
        sensors: Mapping[str, PolledSensor],
        pollers: Sequence[SensorPoller],
        *,
        rate_hz: float,
        tension_max: ArrayLike,
        travel_limits: tuple[float, float],
        max_current: float,
        bus_loads: Mapping[str, budget.BusLoad],
        line_budgets: Mapping[int, budget.LineBudget],
        plants: Mapping[str, CablePlant] | None = None,
        servers: Mapping[int, Any] | None = None,
        buses: Sequence[can.BusABC] = (),
        host: SensorHost | None = None,
        use_realtime: bool = False,
    ) -> None:
        """A rig of devices opened by the caller (:meth:`from_config` opens them itself).

        Its :attr:`config` holds these values and the default opening options.
        """
        config = RigConfig(
            name=name,
            hardware=hardware,
            rate_hz=float(rate_hz),
            tension_max=tuple(np.asarray(tension_max, dtype=float).reshape(-1).tolist()),
            travel_limits=(float(travel_limits[0]), float(travel_limits[1])),
            max_current=float(max_current),
            bus_loads=dict(bus_loads),
            line_budgets=dict(line_budgets),
            realtime=use_realtime,
        )
        devices = RigDevices(
            dict(groups),
            dict(sensors),
            list(pollers),
            dict(plants or {}),
            dict(servers or {}),
            list(buses),
            host,
        )
        self._assemble(config, devices)

    # -- construction ----------------------------------------------------------------

    @classmethod
    def from_config(cls, config: RigConfig, devices: RigDevices | None = None) -> Rig:
        """The rig ``config`` describes, on ``devices`` (default: opened from ``config``).

        Raises:
            HardwareError: A bus or port that cannot be opened.
        """
        if devices is None:
            devices = open_devices(config)
        rig = cls.__new__(cls)
        rig._assemble(config, devices)
        return rig

    @classmethod
    def from_spec(
        cls,
        robot: CableRobot | str | os.PathLike[str],
        *,
        can_interface: str = "virtual",
        channels: Sequence[str] | None = None,
        serial: str | Sequence[str] | None = None,
        register_map: RegisterMap | None = None,
        rate_hz: float = 500.0,
        travel_limits: tuple[float, float] = (-0.025, 0.025),
        max_current: float = MAX_CURRENT,
        sensor_timeout: float = 0.02,
        sensor_noise: float = 0.02,
        check_budget: bool = True,
        sensor_age_margin: float = 3.0,
        sensor_process: bool = True,
        sensor_nice: int = 0,
        realtime: bool = True,
    ) -> Rig:
        """The rig of ``robot`` (a :class:`~cablekit.robots.CableRobot`, a bundled name or a spec).

        ``Rig.from_config(RigConfig.from_spec(robot, ...))``: the arguments
        are :meth:`RigConfig.from_spec <cablekit.hardware.RigConfig.from_spec>`'s.

        Raises:
            HardwareError: No ``[hardware]`` table, a bus over budget (with the
                computed load), bad limits, or a bus or port that cannot be opened.
        """
        config = RigConfig.from_spec(
            robot,
            can_interface=can_interface,
            channels=channels,
            serial=serial,
            register_map=register_map,
            rate_hz=rate_hz,
            travel_limits=travel_limits,
            max_current=max_current,
            sensor_timeout=sensor_timeout,
            sensor_noise=sensor_noise,
            check_budget=check_budget,
            sensor_age_margin=sensor_age_margin,
            sensor_process=sensor_process,
            sensor_nice=sensor_nice,
            realtime=realtime,
        )
        return cls.from_config(config)

    def _assemble(self, config: RigConfig, devices: RigDevices) -> None:
        """Take ``devices`` over and index them by cable, in ``config``'s spec order."""
        hardware = config.hardware
        self.config = config
        self.name = config.name
        self.hardware = hardware
        self.cables = list(hardware.cables)
        self.wiring = wiring = Wiring(hardware)
        self.drives = wiring.drives
        self.sensor_slots = wiring.sensor_slots
        self.groups = dict(devices.groups)
        self.sensors = dict(devices.sensors)
        self.pollers = list(devices.pollers)
        self.rate_hz = config.rate_hz
        self.tension_max = np.asarray(config.tension_max, dtype=float)
        self.travel_limits = config.travel_limits
        self.max_current = config.max_current
        self.bus_loads = dict(config.bus_loads)
        self.line_budgets = dict(config.line_budgets)
        self.plants = dict(devices.plants)
        self.servers = dict(devices.servers)
        self._buses = list(devices.buses)
        self.host = host = devices.host
        self.use_realtime = config.realtime
        self.realtime: dict[str, RealtimeGrant] = {}
        if host is not None:
            self.realtime[host.realtime.who] = host.realtime
        #: the cables whose plant tension the host's emulated sensors read, in its order
        self._published = (
            [sensor.name for sensor in host.sensors if sensor.name in self.plants]
            if host is not None
            else []
        )
        self.closed = False
        index = {c: k for k, c in enumerate(self.cables)}
        #: per bus: the cable indices in the group's ESC order
        self._slots = {
            bus: np.array([index[wiring.cable_at(bus, esc)] for esc in group.esc_ids], dtype=int)
            for bus, group in self.groups.items()
        }
        self._gear = np.array([hardware.cables[c].gear for c in self.cables])
        self._lead = np.array([hardware.cables[c].lead_mm * 1e-3 for c in self.cables])
        self._stamps: dict[str, dict[int, float]] = {bus: {} for bus in self.groups}

    # -- names -----------------------------------------------------------------------

    def where(self, cable: str) -> str:
        """``cable m1_c0 (bus can0, ESC 1; sensor line 0, unit 1)``: a cable as messages name it."""
        return self.wiring.where(cable)

    # -- scheduling ------------------------------------------------------------------

    @contextmanager
    def scheduling(self) -> Iterator[RealtimeGrant]:
        """Real-time scheduling of the calling (loop) thread for the block, restored after.

        ``SCHED_FIFO`` at :data:`~cablekit.hardware.realtime.LOOP_PRIORITY`,
        locked memory and the loop's CPU of
        :func:`~cablekit.hardware.realtime.cpu_plan`, unless the rig is
        simulated or built with ``realtime=False``; the grant is also
        ``realtime["the loop"]``.
        """
        if self.simulated or not self.use_realtime:
            grant = rt.not_requested("the loop")
            self.realtime[grant.who] = grant
            yield grant
            return
        with rt.realtime(rt.LOOP_PRIORITY, cpus=rt.cpu_plan().loop, who="the loop") as grant:
            self.realtime[grant.who] = grant
            yield grant

    # -- the cycle -------------------------------------------------------------------

    def tick(self, dt: float) -> None:
        """Advance the emulated drives by ``dt`` [s] in 1 ms steps (no-op on real drives).

        Emulated sensors in a :class:`~cablekit.hardware.sensor_host.SensorHost`
        then get the plants' new tensions.
        """
        steps = max(1, int(round(dt / DRIVE_PERIOD)))
        for group in self.groups.values():
            if isinstance(group, EmulatedGroup):
                for _ in range(steps):
                    group.emulator.step(dt / steps)
        self.publish()

    def publish(self) -> None:
        """Hand the emulated plants' tensions to the sensor host's emulated sensors."""
        host = self.host
        if host is not None and self._published:
            plants = self.plants
            host.publish([plants[c].tension for c in self._published])

    def read(self) -> Measurements:
        """The newest feedback of every drive and the newest sample of every sensor.

        Raises:
            HardwareError: A drive's or sensor's error, its message naming the cable.
        """
        n = len(self.cables)
        travel, speed, current = np.empty(n), np.empty(n), np.empty(n)
        missed = 0
        for bus, group in self.groups.items():
            try:
                feedback = group.read_feedback()
            except HardwareError as exc:
                raise self.wiring.named(bus, exc) from exc
            slots = self._slots[bus]
            stamps = group.stamps
            previous = self._stamps[bus]
            for slot, esc in zip(slots, group.esc_ids):
                fb = feedback[esc]
                travel[slot] = group.encoders[esc].travel
                speed[slot] = fb.rpm
                current[slot] = fb.current
                if previous.get(esc) == stamps.get(esc):
                    missed += 1
            self._stamps[bus] = stamps
        speed *= self._lead / (60.0 * self._gear)
        tension, age = np.empty(n), np.empty(n)
        for k, cable in enumerate(self.cables):
            sensor = self.sensors[cable]
            try:
                tension[k] = sensor.read()
            except HardwareError as exc:
                raise self.wiring.about(k, exc) from exc
            age[k] = sensor.age()
        return Measurements(travel, speed, current, tension, age, missed)

    def check(self, measurements: Measurements) -> None:
        """Refuse a tension above its bound or a travel outside the soft limits.

        Raises:
            HardwareError: Naming the cable, the value and the valid range.
        """
        fault = _limit_fault(self.wiring, measurements, self.tension_max, self.travel_limits)
        if fault is not None:
            raise fault

    def send(self, currents: ArrayLike) -> FloatArray:
        """Command one current per cable [A] (spec order), clipped to ``max_current``.

        Returns:
            The currents sent [A].

        Raises:
            CommandRangeError: Wrong count or a NaN (nothing is sent), naming the cable.
            HardwareError: A bus fails.
        """
        values = _checked_currents(self.wiring, currents)
        sent = np.clip(values, -self.max_current, self.max_current)
        for bus, group in self.groups.items():
            try:
                group.send_currents(sent[self._slots[bus]].tolist())
            except HardwareError as exc:
                raise self.wiring.named(bus, exc) from exc
        return sent

    def zero(self) -> list[HardwareError]:
        """Command zero current on every bus and frame, each tried whatever the others do.

        Returns:
            The sends that failed, each naming its bus (empty: every drive zeroed).
        """
        failures: list[HardwareError] = []
        for bus, group in self.groups.items():
            try:
                if not group.closed:
                    group.stop()
            except HardwareError as exc:
                failures.append(self.wiring.named(bus, exc))
        return failures

    def stop(self) -> None:
        """Command zero current on every bus (each is tried; the first error is raised after)."""
        failures = self.zero()
        if failures:
            raise failures[0]

    def home(self) -> None:
        """Make every drive's current position the zero of its travel."""
        for group in self.groups.values():
            group.home()

    def close(self) -> None:
        """Zero current on every drive, then close the drives, sensors and buses (idempotent)."""
        if self.closed:
            return
        self.closed = True
        try:
            self.stop()
        finally:
            self._close_devices()

    def _close_devices(self) -> None:
        """Close the drives, the pollers, the sensors, the servers and the buses, in that order."""
        for group in self.groups.values():
            try:
                group.close()
            except HardwareError:
                pass
        for poller in self.pollers:
            poller.close()
        for polled in self.sensors.values():
            close = getattr(polled.sensor, "close", None)
            if close is not None:
                close()
        for server in self.servers.values():
            server.close()
        for bus in self._buses:
            bus.shutdown()


def _limit_fault(
    wiring: Wiring,
    measurements: Measurements,
    tension_max: FloatArray,
    travel_limits: tuple[float, float],
) -> HardwareError | None:
    """The first tension above its bound or travel outside the soft limits, as a fault."""
    over = np.flatnonzero(measurements.tension > tension_max)
    if over.size:
        k = int(over[0])
        return wiring.about(
            k,
            HardwareError(""),
            f"tension {measurements.tension[k]:.6g} N; "
            f"valid: <= {tension_max[k]:g} N (tension_max)",
        )
    low, high = travel_limits
    out = np.flatnonzero((measurements.travel < low) | (measurements.travel > high))
    if out.size:
        k = int(out[0])
        return wiring.about(
            k,
            HardwareError(""),
            f"travel {measurements.travel[k] * 1e3:+.4g} mm "
            f"from home; valid: {low * 1e3:+g}..{high * 1e3:+g} mm (soft travel limits)",
        )
    return None


def _checked_currents(wiring: Wiring, currents: ArrayLike) -> FloatArray:
    """``currents`` as one finite float per cable [A], or the error naming the first bad one."""
    values = np.asarray(currents, dtype=float).reshape(-1)
    if values.shape != (len(wiring.cables),):
        raise CommandRangeError(
            "number of currents", values.size, f"{len(wiring.cables)} (one per cable)"
        )
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        k = int(bad[0])
        raise with_cable(
            CommandRangeError(
                f"current of {wiring.where(wiring.cables[k])} [A]", values[k], "finite"
            ),
            None,
            [wiring.cables[k]],
        )
    return values
