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
import math
from pathlib import Path

from cablekit.commands import finite
from cablekit.commands.hw_drives import (
    DT,
    INTERFACES,
    MAX_SELFTEST,
    Check,
    Drives,
    open_drives,
    rig_robot,
    rig_selftest,
    selftest,
)
from cablekit.commands.hw_monitor import (
    MAX_MONITOR,
    MAX_RATE,
    MONITOR_DURATION,
    ServeOptions,
    check_monitor_options,
    run_monitor,
    serve_options,
)
from cablekit.errors import HardwareError

__all__ = [
    "DT",
    "INTERFACES",
    "MAX_MONITOR",
    "MAX_RATE",
    "MAX_SELFTEST",
    "MONITOR_DURATION",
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


def _run_selftest(args: argparse.Namespace) -> int:
    from cablekit.hardware.realtime import RealtimeGrant

    finite(args.duration, "--duration", f"0 < s <= {MAX_SELFTEST:g} s", 0.0, MAX_SELFTEST)
    if args.json is not None:
        import json

        duration = args.duration if args.duration != 0.2 else 2.0
        report = rig_selftest(rig_robot(args.robot), duration)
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

    hardware = rig_robot(args.robot).hardware
    assert hardware is not None  # checked by rig_robot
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
    mon.set_defaults(run=run_monitor)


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
