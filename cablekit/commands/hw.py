"""``cablekit hw``: check and watch the C610 drives.

``hw selftest`` runs a :class:`~cablekit.hardware.C610Group` through a few
checks and prints PASS/FAIL for each: feedback arrives from every ESC, the
speed answers a small current in its direction, the encoder turns that way,
and the drives are left at zero current. ``hw monitor`` prints the decoded
feedback (angle, rpm, current, travel) without sending anything.

By default both run against the C610 emulator on a python-can ``virtual``
bus (no hardware needed). ``--interface socketcan --channel can0`` talks to
real drives (the bus at 1 Mbit/s, set up with ``ip link``); the selftest
then turns the motors briefly: leave the cables slack or the arm free.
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
from typing import TYPE_CHECKING, NamedTuple

from cablekit.commands import finite
from cablekit.errors import HardwareError

if TYPE_CHECKING:
    import can

    from cablekit.hardware.emulator import C610Emulator
    from cablekit.hardware.motors import C610Group

__all__ = ["Check", "Drives", "open_drives", "register", "selftest"]

INTERFACES = ("virtual", "socketcan")
DT = 1e-3  #: [s] the drives' feedback period
MAX_SELFTEST = 3600.0  #: [s] longest ``--duration`` of ``hw selftest``
MAX_MONITOR = 86400.0  #: [s] longest ``--duration`` of ``hw monitor``
MAX_RATE = 1.0 / DT  #: [lines/s] ``hw monitor --rate``: at most one line per feedback sample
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
def open_drives(interface: str, channel: str | None, esc_ids: Sequence[int]) -> Iterator[Drives]:
    """Open the bus (and, for ``virtual``, an emulator on it); shut everything down after.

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
            drives = can.Bus(interface="virtual", channel=name)
            buses += [host, drives]
            emulator = C610Emulator(drives, esc_ids)
        elif interface == "socketcan":
            if not channel:
                raise HardwareError("--interface socketcan needs --channel (e.g. can0)")
            host = can.Bus(interface="socketcan", channel=channel)
            buses.append(host)
        else:
            raise HardwareError(f"unknown interface {interface!r}; valid: {', '.join(INTERFACES)}")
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
        yield Drives(C610Group(host, esc_ids, timeout=0.05), tick, emulator)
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
        raise HardwareError(f"test current {current!r} A; valid: 0 < current <= {MAX_CURRENT:g}")
    if not 0 < duration <= MAX_SELFTEST:
        raise HardwareError(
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


def _run_selftest(args: argparse.Namespace) -> int:
    finite(args.duration, "--duration", f"0 < s <= {MAX_SELFTEST:g} s", 0.0, MAX_SELFTEST)
    with open_drives(args.interface, args.channel, args.esc) as drives:
        checks = selftest(drives, args.current, args.duration)
    where = f"{args.interface}" + (f" {args.channel}" if args.channel else " (C610 emulator)")
    print(f"C610 selftest on {where}, ESC {' '.join(map(str, args.esc))}")
    for check in checks:
        print(f"{'PASS' if check.passed else 'FAIL'} {check.name}: {check.detail}")
    failed = sum(not c.passed for c in checks)
    print(f"{len(checks) - failed} passed, {failed} failed")
    return 1 if failed else 0


def _run_monitor(args: argparse.Namespace) -> int:
    from cablekit.hardware.c610 import MAX_CURRENT

    finite(args.duration, "--duration", f"0 < s <= {MAX_MONITOR:g} s", 0.0, MAX_MONITOR)
    finite(args.rate, "--rate", f"0 < lines/s <= {MAX_RATE:g}", 0.0, MAX_RATE)
    if not abs(args.current) <= MAX_CURRENT:
        raise HardwareError(f"--current {args.current!r} A; valid: -10..10 A")
    if args.current and args.interface != "virtual":
        raise HardwareError("--current drives the emulated motors only (--interface virtual)")
    every = max(1, int(round(1.0 / (args.rate * DT))))
    samples = int(math.ceil(args.duration / DT))
    with open_drives(args.interface, args.channel, args.esc) as drives:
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
        description="Self-test and monitor DJI C610 ESCs over CAN (DESIGN.md section 8).",
    )
    sub = parser.add_subparsers(dest="what", required=True, metavar="WHAT")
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
    test.set_defaults(run=_run_selftest)
    mon = sub.add_parser(
        "monitor",
        help="print decoded feedback (angle, rpm, current, travel); sends nothing",
        description="Print the drives' decoded feedback at --rate lines per second.",
    )
    _bus_options(mon)
    mon.add_argument(
        "--duration",
        type=float,
        default=1.0,
        help=f"how long [s] (default 1, at most {MAX_MONITOR:g})",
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
    mon.set_defaults(run=_run_monitor)
