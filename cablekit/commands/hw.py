"""``cablekit hw``: check and watch the C610 drives.

``hw selftest`` runs a :class:`~cablekit.hardware.C610Group` through a few
checks and prints PASS/FAIL for each: feedback arrives from every ESC, the
speed answers a small current in its direction, the encoder turns that way,
and the drives are left at zero current. ``hw monitor`` prints the decoded
feedback (angle, rpm, current, travel) without sending anything.

``hw monitor --serve`` runs the whole rig of ``--robot`` instead (emulated
by default) under a :class:`~cablekit.hardware.LoopRunner` holding
``--tension`` and serves the live monitor page
(:mod:`cablekit.hardware.monitor`, a Bokeh server on 127.0.0.1 by default):
plots of every cable's travel, speed, current and tension, the drives, the
loop's statistics, the bus load, and Start / Stop / E-STOP. Ctrl-C or
SIGTERM e-stops and ends it; so does ``--duration``. The page's URL carries
a token made at start (``/monitor?token=...``, printed); the page and its
websocket refuse every request without it.

By default both run against the C610 emulator on a python-can ``virtual``
bus (no hardware needed). ``--interface socketcan --channel can0`` talks to
real drives (the bus at 1 Mbit/s, set up with ``ip link``); the selftest
then turns the motors briefly: leave the cables slack or the arm free.

``hw selftest --json FILE`` runs the whole emulated rig instead (12 motors
on 2 buses, 2 s at 500 Hz, then an e-stop) and writes its timing and budget
statistics, and what the operating system granted the loop and the sensor
process (``realtime``: ``SCHED_FIFO`` and its priority, locked memory, CPUs,
and why anything was refused; a refusal is also a warning on stderr).
``hw replay FILE...`` decodes raw CAN logs of a rig run.

``hw budget`` prints the physical budget (:mod:`cablekit.hardware.budget`):
each CAN bus' load, nominal and with worst-case bit stuffing, for the given
drives per bus and command rates, and each RS485 line's per-sensor sample
rate and age for the given sensors and line counts. Exit code 1 when a row
is refused (worst case > 100 % or nominal > 90 %, or a sensor rate below
``--sensor-rate``).
"""

from __future__ import annotations

import argparse
import itertools
import math
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

from cablekit.commands import finite
from cablekit.errors import CablekitError, HardwareError

if TYPE_CHECKING:
    import can

    from cablekit.hardware.emulator import C610Emulator
    from cablekit.hardware.motors import C610Group
    from cablekit.robots import CableRobot

__all__ = [
    "Check",
    "Drives",
    "ServeOptions",
    "check_monitor_options",
    "open_drives",
    "register",
    "rig_selftest",
    "selftest",
    "serve_options",
]

INTERFACES = ("virtual", "socketcan")
DT = 1e-3  #: [s] the drives' feedback period
MAX_SELFTEST = 3600.0  #: [s] longest ``--duration`` of ``hw selftest``
MAX_MONITOR = 86400.0  #: [s] longest ``--duration`` of ``hw monitor``
MAX_RATE = 1.0 / DT  #: [lines/s] ``hw monitor --rate``: at most one line per feedback sample
MONITOR_DURATION = 1.0  #: [s] default ``--duration`` of ``hw monitor`` (printing)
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


def _rig_robot(name: str) -> CableRobot:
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


def _run_selftest(args: argparse.Namespace) -> int:
    from cablekit.hardware.realtime import RealtimeGrant

    finite(args.duration, "--duration", f"0 < s <= {MAX_SELFTEST:g} s", 0.0, MAX_SELFTEST)
    if args.json is not None:
        import json

        duration = args.duration if args.duration != 0.2 else 2.0
        report = rig_selftest(_rig_robot(args.robot), duration)
        args.json.write_text(json.dumps(report, indent=2) + "\n")
        print(
            f"rig selftest: {report['motors']} motors on {report['buses']} buses, "
            f"{report['cycles']} cycles, p99 jitter {report['period_jitter_p99_ms']:.3f} ms, "
            f"e-stop {report['estop_latency_ms']} ms, {report['status']} -> {args.json}"
        )
        for grant in report["realtime"].values():
            print(RealtimeGrant.from_dict(grant).describe())
        return 0 if report["status"] == "estop" and report["missed_feedback"] == 0 else 1
    with open_drives(args.interface, args.channel, args.esc) as drives:
        checks = selftest(drives, args.current, args.duration)
    where = f"{args.interface}" + (f" {args.channel}" if args.channel else " (C610 emulator)")
    print(f"C610 selftest on {where}, ESC {' '.join(map(str, args.esc))}")
    for check in checks:
        print(f"{'PASS' if check.passed else 'FAIL'} {check.name}: {check.detail}")
    failed = sum(not c.passed for c in checks)
    print(f"{len(checks) - failed} passed, {failed} failed")
    return 1 if failed else 0


def check_monitor_options(args: argparse.Namespace) -> None:
    """Check the options of the printing ``hw monitor`` (``--duration`` defaults to 1 s here).

    Raises:
        CablekitError: An option out of its range (exit code 2), naming it and the range.
    """
    from cablekit.hardware.c610 import MAX_CURRENT

    if args.duration is None:
        args.duration = MONITOR_DURATION
    finite(args.duration, "--duration", f"0 < s <= {MAX_MONITOR:g} s", 0.0, MAX_MONITOR)
    finite(args.rate, "--rate", f"0 < lines/s <= {MAX_RATE:g}", 0.0, MAX_RATE)
    if not abs(args.current) <= MAX_CURRENT:
        raise CablekitError(
            f"--current {args.current!r} A is not valid; valid: -{MAX_CURRENT:g}..{MAX_CURRENT:g} A"
        )
    if args.current and args.interface != "virtual":
        raise CablekitError("--current drives the emulated motors only (--interface virtual)")


def _run_monitor(args: argparse.Namespace) -> int:
    if args.serve:
        return _serve(args)
    check_monitor_options(args)
    every = max(1, int(round(1.0 / (args.rate * DT))))
    samples = int(math.ceil(args.duration / DT))
    # the monitor sends nothing: what the drives run at is another writer's (here the
    # emulator's --current), not a command of ours they could be ignoring
    with open_drives(args.interface, args.channel, args.esc, commanding=False) as drives:
        if drives.emulator is not None:
            for motor in drives.emulator.motors.values():
                motor.current = args.current
        start = time.monotonic()
        for k in range(samples):
            drives.tick()
            feedback = drives.motors.read_feedback()
            if k % every == 0 or k == samples - 1:
                travel = dict(zip(drives.motors.esc_ids, drives.motors.travel()))
                for esc, fb in feedback.items():
                    print(
                        f"t={k * DT:7.3f} s  ESC {esc}: angle {fb.angle:4d}  rpm {fb.rpm:+6d}  "
                        f"current {fb.current:+7.3f} A  travel {travel[esc] * 1e3:+9.5f} mm"
                    )
        elapsed = time.monotonic() - start
    print(f"{samples} feedback samples from {len(args.esc)} ESC(s) in {elapsed:.2f} s")
    return 0


class ServeOptions(NamedTuple):
    """The checked options of ``hw monitor --serve``.

    Attributes:
        robot: The robot whose rig runs (its spec has a ``[hardware]`` table).
        duration: How long the page is served [s].
        loop_rate: The loop's rate [Hz].
        tension: The tension the loop holds [N].
        port: TCP port (0: any free one).
        address: Address to listen on (it resolves).
    """

    robot: CableRobot
    duration: float
    loop_rate: float
    tension: float
    port: int
    address: str


def serve_options(args: argparse.Namespace) -> ServeOptions:
    """Check the options of ``hw monitor --serve`` before anything is opened.

    Raises:
        CablekitError: An option out of its range (exit code 2), naming it and the range.
    """
    from cablekit.hardware.monitor import check_address
    from cablekit.hardware.runner import MAX_RATE as MAX_LOOP_RATE
    from cablekit.robots import load_robot

    duration = MAX_MONITOR if args.duration is None else args.duration
    finite(duration, "--duration", f"0 < s <= {MAX_MONITOR:g} s", 0.0, MAX_MONITOR)
    finite(args.loop_rate, "--loop-rate", f"0 < Hz <= {MAX_LOOP_RATE:g}", 0.0, MAX_LOOP_RATE)
    if not 0 <= args.port <= 65535:
        raise CablekitError(f"--port {args.port}; valid: 0..65535 (0: any free port)")
    check_address(args.address, "--address")  # the server warns if it is not loopback
    robot = load_robot(args.robot)
    if robot.hardware is None:
        raise CablekitError(
            f"--robot {args.robot!r} has no [hardware] table in its spec; valid: a spec with "
            "[hardware] (buses and each cable's bus, esc, sensor_line, sensor_unit; see arm8)"
        )
    low = max(c.tension_min for c in robot.cables)
    high = min(c.tension_max for c in robot.cables)
    if not low <= args.tension <= high:
        raise CablekitError(
            f"--tension {args.tension!r} N is not valid; valid: {low:g}..{high:g} N (the "
            f"tension_min..tension_max of {robot.name}'s cables)"
        )
    return ServeOptions(robot, duration, args.loop_rate, args.tension, args.port, args.address)


def _serve(args: argparse.Namespace) -> int:
    """``hw monitor --serve``: the rig under a loop runner and the live page until the end."""
    from cablekit.hardware import HoldTension, Rig
    from cablekit.hardware.monitor import INSTALL_HINT, Monitor, make_server

    checked = serve_options(args)
    duration = checked.duration
    try:
        from tornado.ioloop import IOLoop
    except ImportError:
        raise HardwareError(INSTALL_HINT) from None
    options: dict = {"rate_hz": checked.loop_rate}
    if args.interface != "virtual":
        options.update(can_interface=args.interface, serial=args.serial)
    with Rig.from_spec(checked.robot, **options) as rig:
        for poller in rig.pollers:
            poller.wait_ready(5.0)
        monitor = Monitor(rig, HoldTension(checked.tension), checked.loop_rate, run_for=duration)
        loop = IOLoop(make_current=False)
        servers = []

        async def begin() -> None:
            served = make_server(monitor, checked.port, checked.address, io_loop=loop)
            servers.append(served.server)
            print(
                f"monitor of {rig.name} ({len(rig.cables)} cables, {checked.loop_rate:g} Hz) "
                f"for {duration:g} s; Ctrl-C e-stops; open (the token is this run's, keep it "
                f"private):\n    {served.url}",
                flush=True,
            )
            if args.start:
                monitor.start()
            loop.call_later(duration, loop.stop)

        def on_signal(signum: int, frame: object) -> None:
            monitor.estop(signal.Signals(signum).name)
            loop.add_callback_from_signal(loop.stop)

        in_main = threading.current_thread() is threading.main_thread()
        previous = {}
        if in_main:
            for sig in (signal.SIGINT, signal.SIGTERM):
                previous[sig] = signal.signal(sig, on_signal)
        try:
            loop.run_sync(begin)
            loop.start()
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
            for server in servers:
                server.stop()
            monitor.close()
            loop.close(all_fds=True)
        state = monitor.state()
    result = state.result
    summary = f"monitor: {state.status}"
    if result is not None:
        summary += (
            f", {result.cycles} cycles, period p50 {result.period_p50 * 1e3:.3f} ms, "
            f"p99 {result.period_p99 * 1e3:.3f} ms, {result.overruns} overruns, "
            f"{result.missed_feedback} missed feedback"
        )
        if result.estop_latency is not None:
            summary += f", e-stop latency {result.estop_latency * 1e3:.3f} ms"
        if result.fault:
            summary += f", fault: {result.fault}"
    print(summary)
    return 1 if state.fault or monitor.error is not None else 0


def _run_budget(args: argparse.Namespace) -> int:
    import warnings

    from cablekit.hardware import budget

    refused = 0
    print(
        f"CAN bus load: {args.bitrate / 1e3:g} kbit/s, C610 feedback {budget.FEEDBACK_RATE:g} Hz "
        f"per drive, 8-byte frames {budget.can_frame_bits(8)} bits nominal, "
        f"{budget.can_frame_bits(8, worst_case=True)} worst case"
    )
    print(
        f"{'drives/bus':>10} {'command Hz':>10} {'frames/s':>9} {'nominal':>8} "
        f"{'worst':>8}  verdict"
    )
    for drives in args.drives:
        for rate in args.command_rate:
            load = budget.can_bus_load(drives, command_rate=rate, bitrate=args.bitrate)
            verdict = load.verdict
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    budget.check_bus_load(load)
            except HardwareError:
                refused += 1
                over = []
                if load.worst_case > budget.WORST_LIMIT:
                    over.append(f"worst case > {budget.WORST_LIMIT:.0%}")
                if load.nominal > budget.NOMINAL_LIMIT:
                    over.append(f"nominal > {budget.NOMINAL_LIMIT:.0%}")
                verdict = f"REFUSED ({', '.join(over)})"
            print(
                f"{drives:>10} {rate:>10g} {load.frames_per_second:>9g} {load.nominal:>8.1%} "
                f"{load.worst_case:>8.1%}  {verdict}"
            )
    period = budget.modbus_transaction_time(args.baud)
    print(
        f"\nRS485 Modbus RTU: {args.sensors} sensors at {args.baud:g} baud, 2-register reads "
        f"(8 + 9 bytes, 3.5-character gaps, 11 bits/character): {period * 1e3:.3f} ms per read"
    )
    print(
        f"{'lines':>5} {'sensors/line':>12} {'reads/s':>8} {'Hz/sensor':>10} "
        f"{'max age ms':>10}  verdict"
    )
    for lines in args.lines:
        rows = budget.rs485_budget(args.sensors, args.baud, lines)
        worst = min(rows, key=lambda r: r.sample_rate)
        verdict = "ok"
        if args.sensor_rate is not None and worst.sample_rate < args.sensor_rate:
            refused += 1
            verdict = f"REFUSED (below {args.sensor_rate:g} Hz)"
        print(
            f"{lines:>5} {worst.sensors:>12} {worst.line_rate:>8.1f} {worst.sample_rate:>10.1f} "
            f"{worst.max_age * 1e3:>10.1f}  {verdict}"
        )
    return 1 if refused else 0


def _run_replay(args: argparse.Namespace) -> int:
    import csv
    import sys

    from cablekit.hardware.telemetry import raw_logs, replay

    hardware = _rig_robot(args.robot).hardware
    assert hardware is not None  # checked by _rig_robot
    columns, table = replay(raw_logs(args.files), hardware)
    out = args.out.open("w", newline="") if args.out else sys.stdout
    try:
        writer = csv.writer(out)
        writer.writerow(columns)
        for row in table:
            writer.writerow([int(row[0]), *(repr(float(v)) for v in row[1:])])
    finally:
        if args.out:
            out.close()
    return 0


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value}; valid: an integer >= 1")
    return value


def _positive_float(text: str) -> float:
    value = float(text)
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{value!r}; valid: finite and > 0")
    return value


def _esc_id(text: str) -> int:
    from cablekit.hardware.c610 import MAX_ESCS

    value = int(text)
    if not 1 <= value <= MAX_ESCS:
        raise argparse.ArgumentTypeError(f"ESC id {value}; valid: 1..{MAX_ESCS}")
    return value


def _bus_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--interface",
        choices=INTERFACES,
        default="virtual",
        help="python-can interface: virtual (the C610 emulator, default) or socketcan",
    )
    parser.add_argument("--channel", default=None, help="CAN channel, e.g. can0 (socketcan)")
    parser.add_argument(
        "--esc", type=_esc_id, nargs="+", default=[1], metavar="ID", help="ESC ids 1..8 (default 1)"
    )


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``hw`` to the command line."""
    parser = subparsers.add_parser(
        "hw",
        help="check and monitor the C610 motor drives (emulated by default)",
        description="Self-test and monitor DJI C610 ESCs over CAN: 1 Mbit/s, current commands "
        "in frames 0x200 (ESCs 1-4) and 0x1FF (ESCs 5-8), feedback (angle, rpm, current) in "
        "frame 0x200 + id at 1 kHz, at most 8 ESCs per bus.",
    )
    sub = parser.add_subparsers(dest="what", required=True, metavar="WHAT")
    _add_selftest(sub)
    _add_replay(sub)
    _add_monitor(sub)
    _add_budget(sub)


def _add_selftest(sub: argparse._SubParsersAction) -> None:
    """``hw selftest``: PASS/FAIL checks of the drives, or the emulated rig's statistics."""
    test = sub.add_parser(
        "selftest",
        help="feedback, rpm response, encoder, zero current on exit: PASS/FAIL each",
        description="Send a small current, check the drives answer and turn, and that they "
        "are left at zero current. Exit code 1 if a check fails. On real drives the motors "
        "turn briefly.",
    )
    _bus_options(test)
    test.add_argument("--current", type=float, default=0.5, help="test current [A] (default 0.5)")
    test.add_argument(
        "--duration",
        type=float,
        default=0.2,
        help=f"how long it is applied [s] (default 0.2, at most {MAX_SELFTEST:g})",
    )
    test.add_argument(
        "--json",
        type=Path,
        default=None,
        metavar="FILE",
        help="run the whole emulated rig of --robot (12 motors, 2 buses, 2 s at 500 Hz) "
        "and write its statistics to FILE",
    )
    test.add_argument("--robot", default="arm8", help="robot of --json (default arm8)")
    test.set_defaults(run=_run_selftest)


def _add_replay(sub: argparse._SubParsersAction) -> None:
    """``hw replay``: raw CAN logs back to the decoded columns."""
    rep = sub.add_parser(
        "replay",
        help="decode raw CAN logs (raw-<bus>.blf/.asc) back to the decoded columns",
        description="Decode the raw CAN logs a rig run wrote (files raw-<bus>.blf or .asc, "
        "or their folder) into the CAN columns of decoded.csv: per cable travel [m], speed "
        "[m/s], current [A], command [A], one row per cycle.",
    )
    rep.add_argument("files", nargs="+", type=Path, metavar="FILE")
    rep.add_argument("--robot", default="arm8", help="robot whose [hardware] maps the ESCs")
    rep.add_argument("--out", type=Path, default=None, help="CSV to write (default stdout)")
    rep.set_defaults(run=_run_replay)


def _add_monitor(sub: argparse._SubParsersAction) -> None:
    """``hw monitor``: decoded feedback lines, or with ``--serve`` the live page of the rig."""
    mon = sub.add_parser(
        "monitor",
        help="print decoded feedback (angle, rpm, current, travel); sends nothing; "
        "--serve: the live monitor page of the whole rig",
        description="Print the drives' decoded feedback at --rate lines per second. With "
        "--serve: run the rig of --robot (emulated by default) holding --tension and serve "
        "a live page (Bokeh, local resources only) with the cables' travel, speed, current "
        "and tension, the drives, the loop statistics, the bus load and Start / Stop / E-STOP "
        "buttons. The page can drive the rig: it listens on 127.0.0.1 unless --address says "
        "otherwise (an address beyond loopback is warned about), and it refuses every request "
        "without the token of the URL printed at start (/monitor?token=...). Exit code 2 for "
        "bad input (an option out of range, an address not of this machine, a taken port).",
    )
    _bus_options(mon)
    mon.add_argument(
        "--duration",
        type=float,
        default=None,
        help=f"how long [s] (default 1; --serve: until Ctrl-C; at most {MAX_MONITOR:g})",
    )
    mon.add_argument(
        "--rate",
        type=float,
        default=10.0,
        help=f"lines per second (default 10, at most {MAX_RATE:g})",
    )
    mon.add_argument(
        "--current",
        type=float,
        default=0.0,
        help="current the emulated motors run at [A] (virtual only; default 0)",
    )
    _serve_options(mon)
    mon.set_defaults(run=_run_monitor)


def _serve_options(mon: argparse.ArgumentParser) -> None:
    """The options of ``hw monitor --serve``."""
    mon.add_argument(
        "--serve", action="store_true", help="serve the live monitor page of the whole rig"
    )
    mon.add_argument(
        "--port", type=int, default=5006, help="--serve: TCP port (default 5006; 0: any free)"
    )
    mon.add_argument(
        "--address", default="127.0.0.1", help="--serve: address to listen on (default loopback)"
    )
    mon.add_argument("--robot", default="arm8", help="--serve: robot whose rig runs (default arm8)")
    mon.add_argument(
        "--loop-rate",
        type=float,
        default=500.0,
        help="--serve: loop rate [Hz] (default 500, at most 1000)",
    )
    mon.add_argument(
        "--tension", type=float, default=5.0, help="--serve: tension the loop holds [N] (default 5)"
    )
    mon.add_argument(
        "--start",
        action="store_true",
        help="--serve: start the loop at once (else: the page's Start)",
    )
    mon.add_argument(
        "--serial",
        default=None,
        help="--serve with --interface socketcan: the RS485 port of the sensors",
    )


def _add_budget(sub: argparse._SubParsersAction) -> None:
    """``hw budget``: CAN bus load and RS485 sensor rates, computed."""
    bud = sub.add_parser(
        "budget",
        help="CAN bus load and RS485 sensor rates of a rig configuration (computed, no hardware)",
        description="Print each CAN bus' load (nominal and worst-case bit stuffing) and each "
        "RS485 line's per-sensor sample rate and age. Exit code 1 if a row is refused.",
    )
    bud.add_argument(
        "--drives",
        type=_esc_id,
        nargs="+",
        default=[6],
        metavar="N",
        help="C610 drives per bus, 1..8 (default 6, the arm's 12 on 2 buses)",
    )
    bud.add_argument(
        "--command-rate",
        type=_positive_float,
        nargs="+",
        default=[500.0],
        metavar="HZ",
        help="loop (command frame) rates [Hz] (default 500)",
    )
    bud.add_argument(
        "--bitrate", type=_positive_float, default=1e6, help="CAN bitrate [bit/s] (default 1e6)"
    )
    bud.add_argument(
        "--sensors", type=_positive_int, default=12, help="tension sensors in all (default 12)"
    )
    bud.add_argument(
        "--baud", type=_positive_float, default=115200.0, help="RS485 baud rate (default 115200)"
    )
    bud.add_argument(
        "--lines",
        type=_positive_int,
        nargs="+",
        default=[1, 2, 3],
        metavar="N",
        help="RS485 line counts to tabulate (default 1 2 3)",
    )
    bud.add_argument(
        "--sensor-rate",
        type=_positive_float,
        default=None,
        metavar="HZ",
        help="refuse a line whose sensors are sampled below this rate [Hz]",
    )
    bud.set_defaults(run=_run_budget)
