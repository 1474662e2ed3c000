"""The drives of ``cablekit hw``: a bus of C610s (emulated or real) and the self-tests.

:func:`open_drives` opens a python-can bus with its :class:`~cablekit.hardware.C610Group`
(and, on the ``virtual`` interface, the C610 emulator); :func:`selftest` runs
the PASS/FAIL checks of ``hw selftest`` on it; :func:`rig_selftest` runs the
whole emulated rig of ``hw selftest --json``.
"""

from __future__ import annotations

import itertools
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import TYPE_CHECKING, NamedTuple

from cablekit.errors import CablekitError, HardwareError

if TYPE_CHECKING:
    import can

    from cablekit.hardware.emulator import C610Emulator
    from cablekit.hardware.motors import C610Group
    from cablekit.robots import CableRobot

__all__ = ["DT", "INTERFACES", "MAX_SELFTEST", "Check", "Drives", "open_drives", "rig_selftest",
           "rig_robot", "selftest"]  # fmt: skip

INTERFACES = ("virtual", "socketcan")
DT = 1e-3  #: [s] the drives' feedback period
MAX_SELFTEST = 3600.0  #: [s] longest ``--duration`` of ``hw selftest``
_channels = itertools.count()


class Check(NamedTuple):
    """One self-test result."""

    name: str
    passed: bool
    detail: str


class Drives(NamedTuple):
    """An open bus of drives: the group, one-sample ``tick``, the emulator if virtual."""

    motors: C610Group
    tick: Callable[[], None]
    emulator: C610Emulator | None


@contextmanager
def open_drives(
    interface: str, channel: str | None, esc_ids: Sequence[int], *, commanding: bool = True
) -> Iterator[Drives]:
    """Open the bus (and, for ``virtual``, an emulator on it); shut everything down after.

    ``commanding=False`` (a monitor that sends nothing): the drives' currents
    are another writer's, so a drive away from our (never sent) zero command
    is not one that ignores its commands.

    Raises:
        HardwareError: The bus cannot be opened (with the interface, channel and reason).
    """
    import can

    from cablekit.hardware.emulator import C610Emulator
    from cablekit.hardware.motors import C610Group

    buses: list[can.BusABC] = []
    emulator = None
    try:
        if interface == "virtual":
            name = channel or f"cablekit-hw-{os.getpid()}-{next(_channels)}"
            host = can.Bus(interface="virtual", channel=name)
            drives = can.Bus(interface="virtual", channel=name, preserve_timestamps=True)
            buses += [host, drives]
            emulator = C610Emulator(drives, esc_ids)
        elif interface == "socketcan":
            if not channel:
                raise CablekitError("--interface socketcan needs --channel (e.g. can0)")
            host = can.Bus(interface="socketcan", channel=channel)
            buses.append(host)
        else:
            raise CablekitError(f"unknown interface {interface!r}; valid: {', '.join(INTERFACES)}")
    except (OSError, can.CanError) as exc:
        for bus in buses:
            bus.shutdown()
        raise HardwareError(f"cannot open {interface} channel {channel!r}: {exc}") from None

    # Ctrl-C stops the run at the next sample, never inside the bus or the
    # emulator (an exception raised while they hold a lock can leave the
    # process blocked): the handler only records it, tick() raises it.
    interrupted = [False]

    def on_sigint(signum: int, frame: object) -> None:
        interrupted[0] = True

    def tick() -> None:
        if interrupted[0]:
            raise KeyboardInterrupt
        if emulator is not None:
            emulator.step(DT)

    in_main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, on_sigint) if in_main else None
    try:
        clock = time.time if emulator is None else emulator.clock  # emulated feedback: its time
        ignored_after = 100 if commanding else None  # reads away from the command: a fault
        group = C610Group(host, esc_ids, timeout=0.05, clock=clock, ignored_after=ignored_after)
        yield Drives(group, tick, emulator)
    finally:
        for bus in buses:
            bus.shutdown()
        if in_main:
            signal.signal(signal.SIGINT, previous)


def selftest(drives: Drives, current: float = 0.5, duration: float = 0.2) -> list[Check]:
    """Run the checks (see the module docstring); the motors end at zero current.

    Args:
        drives: The open drives.
        current: Test current [A] (0 < current <= 10).
        duration: How long the current is applied [s] (0 < duration <= :data:`MAX_SELFTEST`).

    Raises:
        HardwareError: ``current`` or ``duration`` out of range (NaN included).
    """
    from cablekit.hardware.c610 import MAX_CURRENT

    if not 0 < current <= MAX_CURRENT:
        raise CablekitError(f"test current {current!r} A; valid: 0 < current <= {MAX_CURRENT:g}")
    if not 0 < duration <= MAX_SELFTEST:
        raise CablekitError(
            f"--duration {duration!r} s is not valid; valid: 0 < duration <= {MAX_SELFTEST:g} s"
        )
    motors, tick = drives.motors, drives.tick
    checks: list[Check] = []
    ids = motors.esc_ids
    try:
        with motors:
            motors.stop()
            tick()
            motors.read_feedback()
            checks.append(Check("feedback", True, f"a frame from every ESC {ids}"))
            motors.home()
            samples = max(1, int(round(duration / DT)))
            for _ in range(samples):
                motors.send_currents([current] * len(ids))
                tick()
                feedback = motors.read_feedback()
            rpms = {esc: feedback[esc].rpm for esc in ids}
            slow = [esc for esc, rpm in rpms.items() if rpm <= 0]
            checks.append(
                Check(
                    "rpm responds",
                    not slow,
                    f"rotor rpm after {current:g} A for {samples * DT:g} s: "
                    + ", ".join(f"ESC {esc} {rpm:+d}" for esc, rpm in rpms.items())
                    + (f"; not turning forward: {slow}" if slow else ""),
                )
            )
            travel = dict(zip(ids, motors.travel()))
            back = [esc for esc, x in travel.items() if x <= 0]
            checks.append(
                Check(
                    "encoder",
                    not back,
                    "travel "
                    + ", ".join(f"ESC {esc} {x * 1e6:+.1f} um" for esc, x in travel.items()),
                )
            )
    except HardwareError as exc:
        checks.append(Check("drives answer", False, str(exc)))
    checks.append(_zero_check(drives))
    return checks


def _zero_check(drives: Drives) -> Check:
    """After the group's exit: the drives report (and, emulated, hold) zero current."""
    motors, tick = drives.motors, drives.tick
    try:
        tick()
        feedback = motors.read_feedback()
    except HardwareError as exc:
        return Check("zero on exit", False, str(exc))
    reported = {esc: fb.current for esc, fb in feedback.items()}
    passed = all(abs(i) <= 0.05 for i in reported.values())
    detail = "reported current " + ", ".join(f"ESC {e} {i:+.3f} A" for e, i in reported.items())
    if drives.emulator is not None:
        held = [m.current for m in drives.emulator.motors.values()]
        passed = passed and all(i == 0.0 for i in held)
        detail += "; emulator holds " + ", ".join(f"{i:g}" for i in held) + " A"
    return Check("zero on exit", passed, detail)


def rig_selftest(
    robot: str | CableRobot = "arm8", duration: float = 2.0, rate_hz: float = 500.0
) -> dict:
    """Run the whole emulated rig of ``robot`` holding 5 N, then e-stop it; the statistics.

    Keys: ``motors, buses, cycles, period_ms, period_p50_ms, period_jitter_p99_ms,
    overruns, missed_feedback, estop_latency_ms, bus_load`` (bus -> nominal
    fraction), ``sensor_rate_hz`` (cable -> samples per second), ``status``,
    ``fault``, ``realtime`` (task -> its
    :class:`~cablekit.hardware.realtime.RealtimeGrant` as a dict: ``policy``,
    ``priority``, ``memory_locked``, ``cpus``, ``refused``).
    """
    from cablekit.hardware import HoldTension, LoopRunner, Rig

    with Rig.from_spec(robot, rate_hz=rate_hz) as rig:
        for poller in rig.pollers:
            poller.wait_ready(5.0)
        before = {c: s.samples for c, s in rig.sensors.items()}
        runner = LoopRunner(rig, HoldTension(5.0), rate_hz)
        timer = threading.Timer(duration, runner.estop, ("selftest end",))
        start = time.perf_counter()
        timer.start()
        result = runner.run(duration + 1.0)
        elapsed = time.perf_counter() - start
        timer.cancel()
        rates = {c: (s.samples - before[c]) / elapsed for c, s in rig.sensors.items()}
        return {
            "motors": sum(len(g.esc_ids) for g in rig.groups.values()),
            "buses": len(rig.groups),
            "cycles": result.cycles,
            "period_ms": 1e3 / rate_hz,
            "period_p50_ms": result.period_p50 * 1e3,
            "period_jitter_p99_ms": result.jitter_p99 * 1e3,
            "overruns": result.overruns,
            "missed_feedback": result.missed_feedback,
            "estop_latency_ms": None
            if result.estop_latency is None
            else result.estop_latency * 1e3,
            "bus_load": {bus: load.nominal for bus, load in rig.bus_loads.items()},
            "bus_load_worst_case": {bus: load.worst_case for bus, load in rig.bus_loads.items()},
            "sensor_rate_hz": rates,
            "status": result.status.value,
            "fault": result.fault,
            "realtime": {who: grant.as_dict() for who, grant in rig.realtime.items()},
        }


def rig_robot(name: str) -> CableRobot:
    """The robot of ``--robot``; one without a ``[hardware]`` table is bad input (exit 2)."""
    from cablekit.robots import load_robot

    robot = load_robot(name)
    if robot.hardware is None:
        raise CablekitError(
            f"--robot {name!r} has no [hardware] table in its spec; valid: a spec with "
            "[hardware] (buses and each cable's bus, esc, sensor_line, sensor_unit; see the "
            "bundled arm8)"
        )
    return robot
