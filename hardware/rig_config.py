"""The rig's configuration: one value built from a robot's spec, before anything is opened.

:meth:`RigConfig.from_spec` reads the ``[hardware]`` table of a
:class:`~cablekit.robots.CableRobot` and the rig's options, checks them
(limits, one channel per bus, one port per line) and computes what the
devices are opened with: each CAN bus' load at ``rate_hz``
(:func:`~cablekit.hardware.budget.can_bus_load`, a bus that cannot carry it
refused), each RS485 line's budget
(:func:`~cablekit.hardware.budget.rs485_budget`) and, for emulated drives,
each cable's stiffness ``EA / (l_drive + l(q0))`` at the neutral
configuration. :meth:`cablekit.hardware.Rig.from_config` then opens the
devices it describes.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from cablekit.errors import CablekitWarning, HardwareError
from cablekit.hardware import budget
from cablekit.hardware.c610 import MAX_CURRENT
from cablekit.hardware.sensor_host import LineSpec
from cablekit.hardware.sensors import RegisterMap

if TYPE_CHECKING:
    from cablekit.robots import CableRobot
    from cablekit.robots.spec import HardwareSpec

__all__ = ["RigConfig"]

#: [N] reading step of the emulated tension sensors
SENSOR_RESOLUTION = 0.01
#: [N/m] stiffness of an emulated cable whose ``EA / (l_drive + l)`` is not finite
FALLBACK_STIFFNESS = 1e6


@dataclass(frozen=True)
class RigConfig:
    """What a :class:`~cablekit.hardware.Rig` is built from; build it with :meth:`from_spec`.

    Attributes:
        name: The robot's name.
        hardware: The spec's ``[hardware]`` table.
        rate_hz: Highest loop rate the buses were checked for [Hz].
        tension_max: Upper tension bound of each cable, in spec order [N].
        travel_limits: Soft travel limits ``(low, high)`` from home [m].
        max_current: Command limit [A].
        bus_loads: Bus name -> its :class:`~cablekit.hardware.budget.BusLoad` at ``rate_hz``.
        line_budgets: Line -> its :class:`~cablekit.hardware.budget.LineBudget`.
        realtime: The sensor process and the loop ask for real-time scheduling.
        can_interface: ``"virtual"`` (emulated drives) or a python-can interface.
        channels: One CAN channel per spec bus, in spec order.
        serial: One serial port per RS485 line, or ``None``: emulated sensors.
        register_map: The sensors' register map (its unit id is each cable's).
        sensor_timeout: Modbus answer timeout [s].
        sensor_noise: Noise of the emulated sensors [N] (standard deviation).
        sensor_age_margin: A sample older than this many times the line's
            budgeted age is a fault [-] (>= 1).
        sensor_process: Poll the sensors in a child process.
        sensor_nice: Niceness of that process at the normal scheduler (0..19).
        plant_stiffness: Cable -> axial stiffness of its emulated plant [N/m]
            (empty unless the drives are emulated).
    """

    name: str
    hardware: HardwareSpec
    rate_hz: float
    tension_max: tuple[float, ...]
    travel_limits: tuple[float, float]
    max_current: float
    bus_loads: Mapping[str, budget.BusLoad]
    line_budgets: Mapping[int, budget.LineBudget]
    realtime: bool = False
    can_interface: str = "virtual"
    channels: tuple[str, ...] = ()
    serial: tuple[str, ...] | None = None
    register_map: RegisterMap = field(default_factory=RegisterMap)
    sensor_timeout: float = 0.02
    sensor_noise: float = 0.02
    sensor_age_margin: float = 3.0
    sensor_process: bool = True
    sensor_nice: int = 0
    plant_stiffness: Mapping[str, float] = field(default_factory=dict)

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
    ) -> RigConfig:
        """The configuration of ``robot``'s rig (a robot, a bundled name or a spec).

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
            check_budget: Refuse a bus that cannot carry its load (turn off only
                to time emulated buses, which have no bit budget).
            sensor_age_margin: A sample older than this many times the line's
                budgeted age is a fault [-] (>= 1).
            sensor_process: Poll the sensors (and run the emulated ones) in a
                child process (:class:`~cablekit.hardware.sensor_host.SensorHost`):
                the loop's process then has its core to itself (p99 jitter at
                500 Hz 0.4-0.96 ms with poller threads beside the loop). ``False``:
                poller threads in this process (what a simulated rig in lockstep uses).
            sensor_nice: Niceness of that process when it runs at the normal
                scheduler (0..19; see ``SensorHost``).
            realtime: The sensor process and the loop ask for ``SCHED_FIFO``,
                locked memory and CPUs of their own; ``False``: the normal scheduler.

        Raises:
            HardwareError: No ``[hardware]`` table, a bus over budget (with the
                computed load), bad limits, or channels or ports that do not
                match the spec's buses and lines.
        """
        robot, hardware = _robot_hardware(robot)
        limits = _checked_limits(rate_hz, max_current, travel_limits)
        loads = _bus_loads(hardware, rate_hz, check_budget)
        lines = _line_budgets(hardware)
        tension_max = tuple(float(c.tension_max) for c in robot.cables)
        buses = _channels(hardware, channels)
        ports = _ports(hardware, serial)
        stiffness = _plant_stiffness(robot, hardware) if can_interface == "virtual" else {}
        if ports is None:
            _check_emulated_sensors(hardware, lines, stiffness)
        return cls(
            name=robot.name,
            hardware=hardware,
            rate_hz=float(rate_hz),
            tension_max=tension_max,
            travel_limits=limits,
            max_current=float(max_current),
            bus_loads=loads,
            line_budgets=lines,
            realtime=bool(realtime),
            can_interface=can_interface,
            channels=buses,
            serial=ports,
            register_map=register_map or RegisterMap(),
            sensor_timeout=sensor_timeout,
            sensor_noise=sensor_noise,
            sensor_age_margin=max(1.0, float(sensor_age_margin)),
            sensor_process=bool(sensor_process),
            sensor_nice=sensor_nice,
            plant_stiffness=stiffness,
        )

    @property
    def emulated_drives(self) -> bool:
        """The drives are C610 emulators on python-can virtual buses."""
        return self.can_interface == "virtual"

    def line_specs(self) -> list[LineSpec]:
        """Each RS485 line with sensors as its poller opens it, in line order."""
        hardware, ports = self.hardware, self.serial
        specs = []
        for line, line_budget in self.line_budgets.items():
            on_line = hardware.on_line(line)
            specs.append(
                LineSpec(
                    names=tuple(on_line),
                    units=tuple(h.sensor_unit for h in on_line.values()),
                    register_map=self.register_map,
                    timeout=float(self.sensor_timeout),
                    max_age=self.sensor_age_margin * line_budget.max_age,
                    period=line_budget.sensors * line_budget.transaction_time,
                    serial=None if ports is None else ports[line],
                    baudrate=int(hardware.sensor_baud),
                    noise=float(self.sensor_noise),
                    resolution=SENSOR_RESOLUTION,
                    seeds=tuple(h.sensor_line * 256 + h.sensor_unit for h in on_line.values()),
                )
            )
        return specs


def _robot_hardware(
    robot: CableRobot | str | os.PathLike[str],
) -> tuple[CableRobot, HardwareSpec]:
    """The robot (loaded when named) and its ``[hardware]`` table."""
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
    return robot, hardware


def _checked_limits(
    rate_hz: float, max_current: float, travel_limits: tuple[float, float]
) -> tuple[float, float]:
    """Refuse a loop rate, current limit or travel limits out of range; the travel limits [m]."""
    if not (math.isfinite(rate_hz) and 0 < rate_hz <= 1000.0):
        raise HardwareError(f"rig rate_hz = {rate_hz!r}; valid: 0 < rate_hz <= 1000 Hz")
    if not 0 < max_current <= MAX_CURRENT:
        raise HardwareError(f"max_current = {max_current!r} A; valid: 0 < i <= {MAX_CURRENT:g} A")
    low, high = travel_limits
    if not (math.isfinite(low) and math.isfinite(high) and low < 0 < high):
        raise HardwareError(
            f"travel_limits = {travel_limits!r} m; valid: finite, low < 0 < high (from home)"
        )
    return float(low), float(high)


def _bus_loads(
    hardware: HardwareSpec, rate_hz: float, check_budget: bool
) -> dict[str, budget.BusLoad]:
    """The load of every bus with drives at ``rate_hz``, refused over budget when checked."""
    loads = {}
    for bus in hardware.buses:
        escs = [h.esc for h in hardware.on_bus(bus).values()]
        if not escs:
            continue
        load = budget.can_bus_load(escs, command_rate=rate_hz, bitrate=hardware.bitrate, bus=bus)
        if check_budget:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", CablekitWarning)
                budget.check_bus_load(load)
        loads[bus] = load
    return loads


def _line_budgets(hardware: HardwareSpec) -> dict[int, budget.LineBudget]:
    """The budget of every RS485 line with sensors."""
    lines = {}
    for line in range(hardware.sensor_lines):
        count = len(hardware.on_line(line))
        if count:
            lines[line] = budget.rs485_budget(count, hardware.sensor_baud)[0]._replace(line=line)
    return lines


def _channels(hardware: HardwareSpec, channels: Sequence[str] | None) -> tuple[str, ...]:
    """One CAN channel per spec bus (default: the buses' names)."""
    resolved = list(channels or hardware.buses)
    if len(resolved) != len(hardware.buses):
        raise HardwareError(
            f"channels = {resolved}; valid: one channel per spec bus ({', '.join(hardware.buses)})"
        )
    return tuple(resolved)


def _ports(hardware: HardwareSpec, serial: str | Sequence[str] | None) -> tuple[str, ...] | None:
    """One serial port per RS485 line, or ``None`` (emulated sensors)."""
    if serial is None:
        return None
    ports = [serial] if isinstance(serial, str) else list(serial)
    if len(ports) != hardware.sensor_lines:
        raise HardwareError(
            f"serial = {ports}; valid: one port per RS485 line ({hardware.sensor_lines})"
        )
    return tuple(ports)


def _plant_stiffness(robot: CableRobot, hardware: HardwareSpec) -> dict[str, float]:
    """Each driven cable's stiffness ``EA / (l_drive + l(q0))`` at the neutral pose [N/m]."""
    lengths = robot.cable_lengths(robot.neutral())
    stiffness = {}
    for bus in hardware.buses:
        for name in hardware.on_bus(bus):
            spec = robot.cables[robot.cable_names.index(name)]
            length = float(lengths[robot.cable_names.index(name)])
            k = float(spec.ea) / (float(spec.l_drive) + length)
            stiffness[name] = k if math.isfinite(k) else FALLBACK_STIFFNESS
    return stiffness


def _check_emulated_sensors(
    hardware: HardwareSpec, lines: Mapping[int, budget.LineBudget], plants: Mapping[str, float]
) -> None:
    """Refuse emulated sensors on a cable without an emulated drive (its plant)."""
    for line in lines:
        for name in hardware.on_line(line):
            if name not in plants:
                raise HardwareError(
                    f"emulated sensors need emulated drives (cable {name}); valid: "
                    "serial=[...] with real drives"
                )
