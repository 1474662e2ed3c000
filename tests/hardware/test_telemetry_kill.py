"""``kill -9`` of a 12-motor rig run: the telemetry keeps all but < 0.5 s, and it replays.

A child process runs the arm8 rig (12 emulated drives on 2 virtual buses)
at 500 Hz with :class:`~cablekit.hardware.Telemetry` and a sink that writes,
in place, the last cycle handed to the telemetry. The parent kills it with
SIGKILL just before a flush is due (the worst case: rows of almost
``max_delay`` are in memory), then checks that every row of ``decoded.csv``
parses, that less than 0.5 s of rows (by their ``t``) and of raw frames
were lost, and that the raw logs replay to the CAN columns of the rows they
cover. Timing is asserted on the rows' own ``t``; the wall-clock waits are
generous (the machine is shared).
"""

import csv
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from cablekit.hardware.telemetry import CAN_QUANTITIES, decoded_columns, raw_logs, replay
from cablekit.robots import load_robot

MAX_DELAY = 0.5  #: [s] Telemetry's default: the loss bound under test
KILL_AT = 1.95  #: [s] of the run: just before the flush due at t = 2.0 s
RECORD = 52  #: bytes of the progress record: cycle (20), space, t (31)

CHILD = textwrap.dedent(
    """
    import os
    import sys

    import numpy as np

    from cablekit.hardware import HoldPosition, LoopRunner, Rig, Telemetry

    run, raw_format, progress = sys.argv[1:4]
    fd = os.open(progress, os.O_WRONLY)


    class Progress:
        # handed each sample after the telemetry: the last cycle it has, in place
        def write(self, cycle, t, measurements, sent):
            os.pwrite(fd, b"%20d %31r" % (cycle, t), 0)


    hold = HoldPosition()
    phase = np.arange(12.0)


    def control(t, measurements):
        # a hold plus 0.3 A at 3 Hz: every CAN column changes
        return hold(t, measurements) + 0.3 * np.sin(2 * np.pi * 3.0 * t + phase)


    # the log is under test, not the sensors' timing on a shared machine: generous ages
    with Rig.from_spec("arm8", sensor_timeout=0.1, sensor_age_margin=10) as rig:
        for poller in rig.pollers:
            poller.wait_ready(10.0)
        telemetry = Telemetry(rig, run, raw_format=raw_format)
        runner = LoopRunner(
            rig, control, 500.0, telemetry=telemetry, sinks=[Progress()], handle_signals=False
        )
        result = runner.run(60.0)
        print(f"the run ended before the kill: {result.status} {result.fault}", file=sys.stderr)
        sys.exit(3)
    """
)


def _progress(path: Path) -> tuple[int, float] | None:
    """The child's last record (cycle, t), or None before the first (or a torn read)."""
    fields = path.read_bytes().split()
    try:
        return int(fields[0]), float(fields[1])
    except (IndexError, ValueError):
        return None


def _kill_at(tmp_path: Path, raw_format: str, run: Path, progress: Path) -> tuple[int, float]:
    """Run the child until its t >= KILL_AT, SIGKILL it; its last (cycle, t)."""
    script = tmp_path / "child.py"
    script.write_text(CHILD)
    progress.write_bytes(b" " * RECORD)
    stderr = tmp_path / "stderr.txt"
    with stderr.open("wb") as err:
        process = subprocess.Popen(
            [sys.executable, str(script), str(run), raw_format, str(progress)],
            cwd=tmp_path,
            stdout=subprocess.DEVNULL,
            stderr=err,
        )
        try:
            deadline = time.monotonic() + 60.0  # start-up (imports, sensors) on a loaded machine
            while time.monotonic() < deadline and process.poll() is None:
                last = _progress(progress)
                again = _progress(progress)  # read twice: a read racing the write may mix them
                if last is not None and again is not None and KILL_AT <= last[1] <= again[1]:
                    break
                time.sleep(0.005)
            assert process.poll() is None, f"the child ended: {stderr.read_text()}"
            process.send_signal(signal.SIGKILL)
            process.wait(30)
        finally:
            if process.poll() is None:
                process.kill()
                process.wait(30)
    assert process.returncode == -signal.SIGKILL, stderr.read_text()
    last = _progress(progress)  # the child is dead: no torn read
    assert last is not None and last[1] >= KILL_AT, last
    return last


@pytest.mark.parametrize("raw_format", ["blf", "asc"])
def test_kill_9_loses_under_half_a_second_and_the_raw_logs_replay(
    tmp_path: Path, raw_format: str
) -> None:
    run, progress = tmp_path / "run", tmp_path / "progress"
    cycle_last, t_last = _kill_at(tmp_path, raw_format, run, progress)
    hardware = load_robot("arm8").hardware
    assert hardware is not None
    cables = list(hardware.cables)

    # every remaining row parses: whole rows, the header's column count, finite floats
    data = (run / "decoded.csv").read_bytes()
    assert data.endswith(b"\r\n"), data[-200:]
    with (run / "decoded.csv").open(newline="") as fh:
        header, *text = list(csv.reader(fh))
    assert header == decoded_columns(cables)
    assert all(len(row) == len(header) for row in text)
    rows = np.array([[float(v) for v in row] for row in text]).reshape(len(text), len(header))
    assert np.isfinite(rows).all()
    cycle, t = rows[:, 0], rows[:, 1]
    assert np.array_equal(cycle, np.arange(len(rows)))  # every cycle, in order, none torn
    assert np.all(np.diff(t) > 0)

    # less than max_delay of rows lost (by their t), however many cycles that is
    lost = t_last - t[-1]
    assert 0 <= lost < MAX_DELAY, (lost, cycle_last - cycle[-1])

    # the raw logs read (whole ASC lines, BLF containers) and replay to the rows they cover
    if raw_format == "asc":
        for path in run.glob("raw-*.asc"):
            assert path.read_bytes().endswith(b"\n"), path
    raw = raw_logs([run])
    assert sorted(raw) == ["can0", "can1"]
    columns, table = replay(raw, hardware)
    assert columns == ["cycle"] + [f"{c}_{q}" for c in cables for q in CAN_QUANTITIES]
    assert np.array_equal(table[:, 0], np.arange(len(table)))
    # the raw frames were flushed before the rows: they lose less than max_delay too
    assert len(table) >= 1
    if len(table) < len(rows):
        assert t_last - t[len(table) - 1] < MAX_DELAY, (len(table), len(rows))
    n = min(len(table), len(rows))
    assert t[n - 1] >= KILL_AT - MAX_DELAY  # the overlap is most of the run
    for k, name in enumerate(columns[1:], start=1):
        decoded = rows[:n, header.index(name)]
        # commands come back quantised to the C610's 1 mA; the rest exactly
        tol = 5e-4 if name.endswith("_command") else 0.0
        assert np.allclose(table[:n, k], decoded, rtol=0, atol=tol), name
    for quantity, spread in (("command", 0.02), ("current", 0.02), ("travel", 1e-7)):
        block = rows[:n, [header.index(f"{c}_{quantity}") for c in cables]]
        assert np.ptp(block, axis=0).min() > spread, quantity  # compared values that change


@pytest.mark.parametrize("raw_format", ["blf", "asc"])
def test_raw_logs_read_before_the_first_row(tmp_path: Path, raw_format: str) -> None:
    from cablekit.hardware import Rig, Telemetry

    with Rig.from_spec("arm8") as rig, Telemetry(rig, tmp_path, raw_format=raw_format) as tel:
        # a run killed now leaves logs that read: their headers are on disk already
        columns, table = replay(raw_logs([tmp_path]), rig.hardware)
        assert table.shape == (0, len(columns)) and sorted(tel.raw) == ["can0", "can1"]
        assert (tmp_path / "decoded.csv").read_text().splitlines() == [",".join(tel.columns)]
