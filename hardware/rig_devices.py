"""The rig's opened devices: drives per CAN bus, sensors per RS485 line, from a configuration.

:func:`open_devices` opens what a :class:`~cablekit.hardware.RigConfig`
describes:

- **drives**: one :class:`~cablekit.hardware.C610Group` per CAN bus holding
  every ESC of that bus (one writer per command frame, by construction),
  with each cable's multi-turn encoder (``lead_mm``, ``gear``), feedback
  older than three loop periods refused, and any frame that is not its
  drives' feedback refused (``strict``). Emulated
  (:class:`~cablekit.hardware.EmulatedGroup` on a python-can virtual bus),
  each cable is a :class:`~cablekit.hardware.CablePlant` of the
  configuration's stiffness; real, the bus is a python-can bus of the
  configured interface and channel;
- **sensors**: one poller per RS485 line, paced at the line's budget, whose
  samples are refused when older than ``sensor_age_margin`` times the age
  the budget allows: all lines in one child process
  (:class:`~cablekit.hardware.sensor_host.SensorHost`) or one
  :class:`~cablekit.hardware.SensorPoller` thread per line in this one.
  Emulated sensors read the plants over loopback Modbus servers.

What was opened before a failure is closed before the error propagates.
"""

from __future__ import annotations

import itertools
import os
from typing import TYPE_CHECKING, Any, NamedTuple

from cablekit.errors import HardwareError
from cablekit.hardware import realtime as rt
from cablekit.hardware.c610 import MultiTurnEncoder
from cablekit.hardware.emulator import EmulatedGroup
from cablekit.hardware.motors import C610Group
from cablekit.hardware.plant import CablePlant
from cablekit.hardware.polling import PolledSensor, SensorPoller
from cablekit.hardware.rig_config import RigConfig
from cablekit.hardware.sensor_host import SensorHost, open_line

if TYPE_CHECKING:
    import can

    from cablekit.robots.spec import CableHardware

__all__ = ["RigDevices", "open_devices"]

#: feedback older than this many loop periods is stale [-]
FEEDBACK_AGE_PERIODS = 3.0
_rigs = itertools.count()


class RigDevices(NamedTuple):
    """What :func:`open_devices` opened (the rig owns and closes it).

    Attributes:
        groups: Bus name -> its :class:`~cablekit.hardware.C610Group`.
        sensors: Cable -> its :class:`~cablekit.hardware.PolledSensor`.
        pollers: The sensor pollers (a :class:`SensorHost` or one per line).
        plants: Cable -> emulated :class:`~cablekit.hardware.CablePlant` (emulated drives only).
        servers: Line -> its loopback Modbus server (emulated sensors only).
        buses: The python-can buses of real drives.
        host: The sensor process, or ``None`` when the sensors are polled by threads.
    """

    groups: dict[str, C610Group]
    sensors: dict[str, PolledSensor]
    pollers: list[SensorPoller]
    plants: dict[str, CablePlant]
    servers: dict[int, Any]
    buses: list[can.BusABC]
    host: SensorHost | None = None


def open_devices(config: RigConfig) -> RigDevices:
    """Open the buses, drives and sensor lines (emulated or real) of ``config``.

    Raises:
        HardwareError: A bus or port that cannot be opened (what was opened is closed).
    """
    devices = RigDevices({}, {}, [], {}, {}, [])
    try:
        _open_drives(config, devices)
        host = _open_sensors(config, devices)
    except BaseException:
        _close_opened(devices)
        raise
    return devices._replace(host=host)


# -- drives ---------------------------------------------------------------------------


def _open_drives(config: RigConfig, devices: RigDevices) -> None:
    """One drive group per CAN bus with cables, into ``devices`` (and its plants or bus)."""
    hardware = config.hardware
    rig_id = f"cablekit-rig-{os.getpid()}-{next(_rigs)}"
    max_age = FEEDBACK_AGE_PERIODS / config.rate_hz
    for bus, channel in zip(hardware.buses, config.channels):
        cables = hardware.on_bus(bus)
        if not cables:
            continue
        encoders = {h.esc: MultiTurnEncoder(h.gear, h.lead_mm * 1e-3) for h in cables.values()}
        common: dict[str, Any] = dict(
            timeout=0.0, max_age=max_age, encoders=encoders, strict=True, bus_name=bus
        )
        if config.emulated_drives:
            devices.groups[bus] = _emulated_group(
                config, cables, f"{rig_id}-{bus}", common, devices.plants
            )
        else:
            devices.groups[bus] = _real_group(config, bus, channel, cables, common, devices.buses)


def _emulated_group(
    config: RigConfig,
    cables: dict[str, CableHardware],
    channel: str,
    common: dict[str, Any],
    plants: dict[str, CablePlant],
) -> EmulatedGroup:
    """Emulated C610s on a virtual bus, each cable's plant added to ``plants``."""
    emulated = EmulatedGroup([h.esc for h in cables.values()], channel, **common)
    for name, h in cables.items():
        plants[name] = CablePlant(
            emulated.emulator,
            h.esc,
            config.plant_stiffness[name],
            gear_ratio=h.gear,
            lead=h.lead_mm * 1e-3,
        )
    return emulated


def _real_group(
    config: RigConfig,
    bus: str,
    channel: str,
    cables: dict[str, CableHardware],
    common: dict[str, Any],
    buses: list[can.BusABC],
) -> C610Group:
    """The C610s of ``bus`` on a python-can bus of the configured interface (added to ``buses``)."""
    import can

    interface = config.can_interface
    try:
        host = can.Bus(interface=interface, channel=channel, bitrate=int(config.hardware.bitrate))
    except (can.CanError, OSError, ValueError, ImportError) as exc:
        raise HardwareError(
            f"cannot open bus {bus} ({interface} channel {channel!r}): {exc}"
        ) from None
    buses.append(host)
    return C610Group(host, [h.esc for h in cables.values()], **common)


# -- sensors --------------------------------------------------------------------------


def _open_sensors(config: RigConfig, devices: RigDevices) -> SensorHost | None:
    """The sensors of every line, into ``devices``; the sensor process when there is one."""
    specs = config.line_specs()
    emulated = config.serial is None
    if config.sensor_process:
        host = SensorHost(
            specs,
            priority=rt.SENSOR_PRIORITY if config.realtime else None,
            nice=config.sensor_nice,
        )
        devices.pollers.append(host)  # type: ignore[arg-type]
        devices.servers.update(host.servers)
        devices.sensors.update({s.name: s for s in host.sensors})  # type: ignore[misc]
        if emulated:
            host.publish([devices.plants[s.name].tension for s in host.sensors])
        return host
    for line, line_spec in zip(config.line_budgets, specs):
        line_plants = [devices.plants[c] for c in line_spec.names] if emulated else None
        server, line_sensors = open_line(line_spec, line_plants)
        if server is not None:
            devices.servers[line] = server
        poller = SensorPoller(line_sensors, max_age=line_spec.max_age, period=line_spec.period)
        devices.pollers.append(poller)
        for polled in poller.sensors:
            devices.sensors[polled.name] = polled
    return None


def _close_opened(devices: RigDevices) -> None:
    """Close what was opened before a failure: pollers, drives, servers, buses."""
    for poller in devices.pollers:
        poller.close()
    for group in devices.groups.values():
        try:
            group.close()
        except HardwareError:
            pass
    for server in devices.servers.values():
        server.close()
    for host in devices.buses:
        host.shutdown()
