"""The rig: a robot's drives and tension sensors from the ``[hardware]`` table of its spec.

:meth:`Rig.from_spec` builds, from :attr:`CableRobot.hardware
<cablekit.robots.CableRobot>` (DESIGN.md section 12):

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

The configuration is checked against the physical budget first: a bus
whose load at ``rate_hz`` cannot fit is refused with the computed load.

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

import itertools
import math
import os
import re
import warnings
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from cablekit.arrays import FloatArray
from cablekit.control.measurements import Measurements
from cablekit.errors import (
    CablekitWarning,
    CommandRangeError,
    FrameDecodeError,
    HardwareError,
    HardwareTimeout,
)
from cablekit.hardware import budget
from cablekit.hardware import realtime as rt
from cablekit.hardware.c610 import MAX_CURRENT, MultiTurnEncoder
from cablekit.hardware.closing import Closing
from cablekit.hardware.emulator import EmulatedGroup
from cablekit.hardware.motors import C610Group
from cablekit.hardware.plant import CablePlant
from cablekit.hardware.polling import PolledSensor, SensorPoller
from cablekit.hardware.realtime import RealtimeGrant
from cablekit.hardware.sensor_host import LineSpec, SensorHost, open_line
from cablekit.hardware.sensors import RegisterMap

if TYPE_CHECKING:
    import can

    from cablekit.hardware.modbus_server import LoopbackModbusServer
    from cablekit.robots import CableRobot
    from cablekit.robots.spec import HardwareSpec

__all__ = ["Drive", "Measurements", "Rig", "SensorSlot"]

DRIVE_PERIOD = 1e-3  #: [s] C610 feedback period (the emulated drives step at it)
_rigs = itertools.count()


class Drive(NamedTuple):
    """Where a cable's drive is: its CAN bus and ESC id."""

    bus: str
    esc: int


class SensorSlot(NamedTuple):
    """Where a cable's tension sensor is: its RS485 line and Modbus unit id."""

    line: int
    unit: int


class Rig(Closing):
    """Drives and sensors of one robot; build it with :meth:`from_spec`.

    Attributes:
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
        self.name = name
        self.hardware = hardware
        self.cables = list(hardware.cables)
        self.drives = {c: Drive(h.bus, h.esc) for c, h in hardware.cables.items()}
        self.sensor_slots = {
            c: SensorSlot(h.sensor_line, h.sensor_unit) for c, h in hardware.cables.items()
        }
        self.groups = dict(groups)
        self.sensors = dict(sensors)
        self.pollers = list(pollers)
        self.rate_hz = float(rate_hz)
        self.tension_max = np.asarray(tension_max, dtype=float)
        self.travel_limits = (float(travel_limits[0]), float(travel_limits[1]))
        self.max_current = float(max_current)
        self.bus_loads = dict(bus_loads)
        self.line_budgets = dict(line_budgets)
        self.plants = dict(plants or {})
        self.servers = dict(servers or {})
        self._buses = list(buses)
        self.host = host
        self.use_realtime = use_realtime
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
            bus: np.array([index[self._cable(bus, esc)] for esc in group.esc_ids], dtype=int)
            for bus, group in self.groups.items()
        }
        self._gear = np.array([hardware.cables[c].gear for c in self.cables])
        self._lead = np.array([hardware.cables[c].lead_mm * 1e-3 for c in self.cables])
        self._stamps: dict[str, dict[int, float]] = {bus: {} for bus in self.groups}

    # -- construction ----------------------------------------------------------------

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

        Args:
            robot: The robot; its spec must have a ``[hardware]`` table.
            can_interface: ``"virtual"`` (emulated drives, the default) or a
                python-can interface for real drives (``"socketcan"``).
            channels: One channel per spec bus, in spec order (default: the
                spec's bus names, e.g. ``can0``, ``can1``; ignored when virtual).
            serial: One serial port per RS485 line (a single string for one
                line); ``None``: emulated sensors on loopback Modbus servers.
            register_map: The sensors' register map (its unit id is replaced by
                each cable's ``sensor_unit``).
            rate_hz: Highest loop rate the rig will run at [Hz]; the buses are
                checked for it.
            travel_limits: Soft travel limits from home ``(low, high)`` [m].
            max_current: Command limit [A], 0 < i <= 10.
            sensor_timeout: Modbus answer timeout [s].
            sensor_noise: Noise of the emulated sensors [N] (standard deviation).
            sensor_age_margin: A sample older than this many times the line's
                budgeted age is a fault [-] (>= 1).
            check_budget: Refuse a bus that cannot carry its load (turn off only
                to time emulated buses, which have no bit budget).
            sensor_process: Poll the sensors (and run the emulated ones) in a
                child process (:class:`~cablekit.hardware.sensor_host.SensorHost`):
                the loop's process then has its core to itself (p99 jitter at
                500 Hz 0.4-0.96 ms with poller threads beside the loop). ``False``:
                poller threads in this process (what a simulated rig in lockstep uses).
            sensor_nice: Niceness of that process when it runs at the normal
                scheduler (0..19; see ``SensorHost``).
            realtime: The sensor process and the loop ask for ``SCHED_FIFO``,
                locked memory and CPUs of their own (see the module docstring);
                ``False``: the normal scheduler.

        Raises:
            HardwareError: No ``[hardware]`` table, a bus over budget (with the
                computed load), bad limits, or a bus or port that cannot be opened.
        """
        from cablekit.robots import CableRobot, load_robot

        if not isinstance(robot, CableRobot):
            robot = load_robot(robot)
        hardware = robot.hardware
        if hardware is None:
            raise HardwareError(
                f"robot {robot.name!r} has no [hardware] table in its spec; valid: a spec "
                "with [hardware] (buses and each cable's bus, esc, sensor_line, sensor_unit; "
                "see the bundled arm8)"
            )
        if not (math.isfinite(rate_hz) and 0 < rate_hz <= 1000.0):
            raise HardwareError(f"rig rate_hz = {rate_hz!r}; valid: 0 < rate_hz <= 1000 Hz")
        if not 0 < max_current <= MAX_CURRENT:
            raise HardwareError(
                f"max_current = {max_current!r} A; valid: 0 < i <= {MAX_CURRENT:g} A"
            )
        low, high = travel_limits
        if not (math.isfinite(low) and math.isfinite(high) and low < 0 < high):
            raise HardwareError(
                f"travel_limits = {travel_limits!r} m; valid: finite, low < 0 < high (from home)"
            )
        loads = {}
        for bus in hardware.buses:
            escs = [h.esc for h in hardware.on_bus(bus).values()]
            if not escs:
                continue
            load = budget.can_bus_load(
                escs, command_rate=rate_hz, bitrate=hardware.bitrate, bus=bus
            )
            if check_budget:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", CablekitWarning)
                    budget.check_bus_load(load)
            loads[bus] = load
        lines = {}
        for line in range(hardware.sensor_lines):
            count = len(hardware.on_line(line))
            if count:
                lines[line] = budget.rs485_budget(count, hardware.sensor_baud)[0]._replace(
                    line=line
                )
        tension_max = [c.tension_max for c in robot.cables]
        return _build(
            cls,
            robot,
            hardware,
            can_interface=can_interface,
            channels=channels,
            serial=serial,
            register_map=register_map or RegisterMap(),
            rate_hz=rate_hz,
            loads=loads,
            lines=lines,
            tension_max=tension_max,
            travel_limits=(float(low), float(high)),
            max_current=max_current,
            sensor_timeout=sensor_timeout,
            sensor_noise=sensor_noise,
            sensor_age_margin=max(1.0, float(sensor_age_margin)),
            sensor_process=bool(sensor_process),
            sensor_nice=sensor_nice,
            realtime=bool(realtime),
        )

    # -- names -----------------------------------------------------------------------

    def _cable(self, bus: str, esc: int) -> str:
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

    def _named(self, bus: str, exc: HardwareError) -> HardwareError:
        """``exc`` with the cables of the drives it is about named first."""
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
        return _with_cable(exc, f"{who}: {exc}", cables)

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
                raise self._named(bus, exc) from exc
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
                raise _with_cable(exc, f"{self.where(cable)}: {exc}", [cable]) from exc
            age[k] = sensor.age()
        return Measurements(travel, speed, current, tension, age, missed)

    def check(self, measurements: Measurements) -> None:
        """Refuse a tension above its bound or a travel outside the soft limits.

        Raises:
            HardwareError: Naming the cable, the value and the valid range.
        """
        over = np.flatnonzero(measurements.tension > self.tension_max)
        if over.size:
            k = int(over[0])
            raise _with_cable(
                HardwareError(""),
                f"{self.where(self.cables[k])}: tension {measurements.tension[k]:.6g} N; "
                f"valid: <= {self.tension_max[k]:g} N (tension_max)",
                [self.cables[k]],
            )
        low, high = self.travel_limits
        out = np.flatnonzero((measurements.travel < low) | (measurements.travel > high))
        if out.size:
            k = int(out[0])
            raise _with_cable(
                HardwareError(""),
                f"{self.where(self.cables[k])}: travel {measurements.travel[k] * 1e3:+.4g} mm "
                f"from home; valid: {low * 1e3:+g}..{high * 1e3:+g} mm (soft travel limits)",
                [self.cables[k]],
            )

    def send(self, currents: ArrayLike) -> FloatArray:
        """Command one current per cable [A] (spec order), clipped to ``max_current``.

        Returns:
            The currents sent [A].

        Raises:
            CommandRangeError: Wrong count or a NaN (nothing is sent), naming the cable.
            HardwareError: A bus fails.
        """
        values = np.asarray(currents, dtype=float).reshape(-1)
        if values.shape != (len(self.cables),):
            raise CommandRangeError(
                "number of currents", values.size, f"{len(self.cables)} (one per cable)"
            )
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            k = int(bad[0])
            raise _with_cable(
                CommandRangeError(
                    f"current of {self.where(self.cables[k])} [A]", values[k], "finite"
                ),
                None,
                [self.cables[k]],
            )
        sent = np.clip(values, -self.max_current, self.max_current)
        for bus, group in self.groups.items():
            try:
                group.send_currents(sent[self._slots[bus]].tolist())
            except HardwareError as exc:
                raise self._named(bus, exc) from exc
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
                failures.append(self._named(bus, exc))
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


def _with_cable(exc: HardwareError, message: str | None, cables: list[str]) -> HardwareError:
    """A copy of ``exc`` (same type and data) with ``message`` and the ``cables`` it is about."""
    named = type(exc).__new__(type(exc))
    HardwareError.__init__(named, message if message is not None else str(exc))
    named.__dict__.update(exc.__dict__)
    named.cables = cables  # type: ignore[attr-defined]
    return named


def _build(cls: type[Rig], robot: CableRobot, hardware: HardwareSpec, **options: Any) -> Rig:
    """Open the buses, drives, sensor lines (emulated or real) of ``hardware``."""
    import can

    interface: str = options["can_interface"]
    rate: float = options["rate_hz"]
    max_age = 3.0 / rate  # feedback older than three loop periods is stale
    channels = list(options["channels"] or hardware.buses)
    if len(channels) != len(hardware.buses):
        raise HardwareError(
            f"channels = {channels}; valid: one channel per spec bus ({', '.join(hardware.buses)})"
        )
    groups: dict[str, C610Group] = {}
    plants: dict[str, CablePlant] = {}
    buses: list[can.BusABC] = []
    servers: dict[int, LoopbackModbusServer] = {}
    pollers: list[SensorPoller] = []
    sensors: dict[str, PolledSensor] = {}
    sensor_host: SensorHost | None = None
    rig_id = f"cablekit-rig-{os.getpid()}-{next(_rigs)}"
    lengths = robot.cable_lengths(robot.neutral())
    try:
        for bus, channel in zip(hardware.buses, channels):
            cables = hardware.on_bus(bus)
            if not cables:
                continue
            escs = [h.esc for h in cables.values()]
            encoders = {h.esc: MultiTurnEncoder(h.gear, h.lead_mm * 1e-3) for h in cables.values()}
            common = dict(
                timeout=0.0, max_age=max_age, encoders=encoders, strict=True, bus_name=bus
            )
            group: C610Group
            if interface == "virtual":
                emulated = EmulatedGroup(escs, f"{rig_id}-{bus}", **common)  # type: ignore[arg-type]
                for name, h in cables.items():
                    spec = robot.cables[robot.cable_names.index(name)]
                    length = float(lengths[robot.cable_names.index(name)])
                    stiffness = float(spec.ea) / (float(spec.l_drive) + length)
                    if not math.isfinite(stiffness):
                        stiffness = 1e6
                    plants[name] = CablePlant(
                        emulated.emulator,
                        h.esc,
                        stiffness,
                        gear_ratio=h.gear,
                        lead=h.lead_mm * 1e-3,
                    )
                group = emulated
            else:
                try:
                    host = can.Bus(
                        interface=interface, channel=channel, bitrate=int(hardware.bitrate)
                    )
                except (can.CanError, OSError, ValueError, ImportError) as exc:
                    raise HardwareError(
                        f"cannot open bus {bus} ({interface} channel {channel!r}): {exc}"
                    ) from None
                buses.append(host)
                group = C610Group(host, escs, **common)  # type: ignore[arg-type]
            groups[bus] = group
        ports = options["serial"]
        if isinstance(ports, str):
            ports = [ports]
        register_map: RegisterMap = options["register_map"]
        lines: dict[int, budget.LineBudget] = options["lines"]
        if ports is not None and len(ports) != hardware.sensor_lines:
            raise HardwareError(
                f"serial = {list(ports)}; valid: one port per RS485 line ({hardware.sensor_lines})"
            )
        specs = []
        for line, line_budget in lines.items():
            on_line = hardware.on_line(line)
            if ports is None:
                for name in on_line:
                    if name not in plants:
                        raise HardwareError(
                            f"emulated sensors need emulated drives (cable {name}); valid: "
                            "serial=[...] with real drives"
                        )
            specs.append(
                LineSpec(
                    names=tuple(on_line),
                    units=tuple(h.sensor_unit for h in on_line.values()),
                    register_map=register_map,
                    timeout=float(options["sensor_timeout"]),
                    max_age=options["sensor_age_margin"] * line_budget.max_age,
                    period=line_budget.sensors * line_budget.transaction_time,
                    serial=None if ports is None else ports[line],
                    baudrate=int(hardware.sensor_baud),
                    noise=float(options["sensor_noise"]),
                    resolution=0.01,
                    seeds=tuple(h.sensor_line * 256 + h.sensor_unit for h in on_line.values()),
                )
            )
        if options["sensor_process"]:
            sensor_host = SensorHost(
                specs,
                priority=rt.SENSOR_PRIORITY if options["realtime"] else None,
                nice=options["sensor_nice"],
            )
            pollers.append(sensor_host)  # type: ignore[arg-type]
            servers.update(sensor_host.servers)  # type: ignore[arg-type]
            sensors.update({s.name: s for s in sensor_host.sensors})  # type: ignore[misc]
            if ports is None:
                sensor_host.publish([plants[s.name].tension for s in sensor_host.sensors])
        else:
            for line, line_spec in zip(lines, specs):
                line_plants = [plants[c] for c in line_spec.names] if ports is None else None
                server, line_sensors = open_line(line_spec, line_plants)
                if server is not None:
                    servers[line] = server
                poller = SensorPoller(
                    line_sensors, max_age=line_spec.max_age, period=line_spec.period
                )
                pollers.append(poller)
                for polled in poller.sensors:
                    sensors[polled.name] = polled
    except BaseException:
        for poller in pollers:
            poller.close()
        for group in groups.values():
            try:
                group.close()
            except HardwareError:
                pass
        for server in servers.values():
            server.close()
        for host in buses:
            host.shutdown()
        raise
    return cls(
        robot.name,
        hardware,
        groups,
        sensors,
        pollers,
        rate_hz=rate,
        tension_max=options["tension_max"],
        travel_limits=options["travel_limits"],
        max_current=options["max_current"],
        bus_loads=options["loads"],
        line_budgets=lines,
        plants=plants,
        servers=servers,
        buses=buses,
        host=sensor_host,
        use_realtime=options["realtime"],
    )
