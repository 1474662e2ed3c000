"""``cablekit hw monitor``: print the drives' feedback, or serve the live page of the rig."""

from __future__ import annotations

import argparse
import math
import signal
import threading
import time
from typing import TYPE_CHECKING, NamedTuple

from cablekit.commands import finite
from cablekit.errors import CablekitError, HardwareError

if TYPE_CHECKING:
    from cablekit.robots import CableRobot

from cablekit.commands.hw_drives import DT, open_drives

__all__ = ["MAX_MONITOR", "MAX_RATE", "MONITOR_DURATION", "ServeOptions", "check_monitor_options",
           "run_monitor", "serve_options"]  # fmt: skip

MAX_MONITOR = 86400.0  #: [s] longest ``--duration`` of ``hw monitor``
MAX_RATE = 1.0 / DT  #: [lines/s] ``hw monitor --rate``: at most one line per feedback sample
MONITOR_DURATION = 1.0  #: [s] default ``--duration`` of ``hw monitor`` (printing)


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


def run_monitor(args: argparse.Namespace) -> int:
    """``hw monitor``: feedback lines at ``--rate``, or with ``--serve`` the live page."""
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
