"""Telemetry of a rig run that loses nothing: decoded CSV, raw CAN logs, and their replay.

:class:`Telemetry` writes ``decoded.csv`` through :class:`~cablekit.hardware.CsvLog`
(one row per cycle) and each bus' raw traffic, every frame received and
sent, through python-can's own writers (BLF or ASC). Both are handed to the
OS together (the raw frames first) at the first row and then whenever a row
comes ``max_delay`` = 0.5 s after the last flushed one (by its ``t``) or
0.5 s of wall time have passed, so a ``kill -9`` loses less than 0.5 s of
rows and of raw frames, and leaves files that read: whole CSV rows, ASC
lines, BLF containers (barring a kill inside a write call itself).
python-can's BLF writer would otherwise hold up to 128 KiB of frames in
memory, some 0.4 s of a 6-drive bus and more on a quieter one; the BLF
header keeps its placeholder sizes, which python-can's reader ignores,
until :meth:`Telemetry.close`.

:func:`replay` decodes raw logs back into the CAN columns of
``decoded.csv`` (travel, speed, reported current, command) the way the rig
does: every feedback frame feeds its ESC's multi-turn encoder in order, a
row is the state when a complete set of command frames is sent after new
feedback, and travel is homed at the first row (the runner homes at its
first cycle). Commands come back quantised to the C610's 1 mA.
"""

from __future__ import annotations

import math
import re
import struct
import threading
import time
import zlib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from cablekit.errors import FrameDecodeError, HardwareError, RawLogError
from cablekit.hardware.c610 import MAX_ESCS, MultiTurnEncoder, command_id, decode_feedback
from cablekit.hardware.closing import Closing

if TYPE_CHECKING:
    import can

    from cablekit.control.measurements import Measurements
    from cablekit.hardware.rig import Rig
    from cablekit.robots.spec import HardwareSpec

__all__ = ["CAN_QUANTITIES", "QUANTITIES", "Telemetry", "decoded_columns", "raw_logs", "replay"]


class Telemetry(Closing):
    """Decoded samples to CSV (flushed at least every 0.5 s) and each bus' raw CAN traffic.

    Files in ``directory``: ``decoded.csv`` (:data:`decoded_columns`) and
    ``raw-<bus>.<raw_format>`` written by python-can's ``BLFWriter`` or
    ``ASCWriter`` (every frame received and sent on that bus). :func:`replay`
    decodes the raw logs back into the CAN columns of ``decoded.csv``.

    Args:
        rig: The rig whose buses are recorded (attached at once: open the
            telemetry before the run, after the rig).
        directory: Folder to write (created).
        raw_format: ``"blf"`` or ``"asc"``.
        max_delay: Longest a decoded row (and a raw frame) waits for its flush [s].

    Raises:
        HardwareError: An unknown ``raw_format``, a ``max_delay`` not finite and
            > 0, or a file that cannot be written.
    """

    def __init__(
        self, rig: Rig, directory: str | Path, raw_format: str = "blf", max_delay: float = 0.5
    ) -> None:
        import can

        from cablekit.hardware.log import CsvLog

        if raw_format not in ("blf", "asc"):
            raise HardwareError(f"raw_format {raw_format!r}; valid: blf, asc")
        self.directory = Path(directory)
        self.rig = rig
        self.columns = decoded_columns(rig.cables)
        self.log = CsvLog(
            self.directory / "decoded.csv", self.columns, flush_every=10**9, max_delay=max_delay
        )
        self.max_delay = self.log.max_delay
        self.raw: dict[str, Path] = {}
        self._loggers: list[can.BLFWriter | can.ASCWriter] = []
        self._locks: list[threading.Lock] = []  # each writer's group's record_lock
        kind = can.BLFWriter if raw_format == "blf" else can.ASCWriter
        for bus, group in rig.groups.items():
            path = self.directory / f"raw-{bus}.{raw_format}"
            try:
                writer = kind(str(path))
            except OSError as exc:
                self.close()
                raise HardwareError(f"cannot write the raw log {path}: {exc.strerror}") from None
            self.raw[bus] = path
            self._loggers.append(writer)
            self._locks.append(group.record_lock)
            group.recorder = writer
        self._flushed_t = math.inf  # t of the last flushed row (inf: none yet)
        self._deadline = time.monotonic() + self.max_delay
        self._flush_raw()  # the headers: a run killed before its first row still reads

    def write(self, cycle: int, t: float, m: Measurements, sent: NDArray[np.float64]) -> None:
        """One decoded row."""
        row: list[object] = [cycle, t]
        for k in range(len(self.rig.cables)):
            row += [m.travel[k], m.speed[k], m.current[k], sent[k], m.tension[k]]
        due = (
            not self._flushed_t <= t < self._flushed_t + self.max_delay
            or time.monotonic() >= self._deadline
        )
        if due:
            self._flush_raw()  # this cycle's frames are recorded already: raw first
        self.log.write(row)
        if due:
            self._flush_rows()
            self._flushed_t = t

    def flush(self) -> None:
        """Hand the raw frames, then the decoded rows, to the OS.

        Raises:
            HardwareError: A write fails (disk full, file gone).
        """
        self._flush_raw()
        self._flush_rows()

    def _flush_rows(self) -> None:
        self._deadline = time.monotonic() + self.max_delay
        self.log.flush()

    def _flush_raw(self) -> None:
        import can

        for writer, lock in zip(self._loggers, self._locks):
            if writer.file.closed:
                continue
            try:
                with lock:  # a watchdog's zero frames may be recorded from its thread
                    if isinstance(writer, can.BLFWriter):
                        # python-can 4.6 has no public flush: the pending container, compressed
                        writer._flush()
                    writer.file.flush()
            except OSError as exc:
                raise HardwareError(f"cannot write a raw log: {exc.strerror}") from None

    def close(self) -> None:
        """Detach from the buses, flush and close every file (idempotent)."""
        for group in self.rig.groups.values():
            group.recorder = None
        for writer in self._loggers:
            writer.stop()
        self._loggers.clear()
        self._locks.clear()
        self.log.close()


#: Per-cable quantities of the decoded log, in column order (``travel`` ... ``tension``).
QUANTITIES = ("travel", "speed", "current", "command", "tension")
#: Those a raw CAN log holds (tension comes over RS485, not CAN).
CAN_QUANTITIES = ("travel", "speed", "current", "command")


def decoded_columns(cables: list[str], quantities: tuple[str, ...] = QUANTITIES) -> list[str]:
    """``cycle, t, <cable>_travel [m], <cable>_speed [m/s], <cable>_current [A], ...``."""
    return ["cycle", "t"] + [f"{c}_{q}" for c in cables for q in quantities]


def replay(
    raw: Mapping[str, str | Path], hardware: HardwareSpec
) -> tuple[list[str], NDArray[np.float64]]:
    """Decode raw CAN logs (bus name -> file) into the CAN columns of the decoded log.

    Returns:
        The columns (``cycle``, then ``<cable>_<q>`` for q in :data:`CAN_QUANTITIES`,
        cables of the given buses in spec order) and one row per cycle.

    Raises:
        RawLogError: An unknown bus, a file that cannot be read or decoded
            (not a log, a flipped byte: BLF's zlib check fails, a BLF header
            longer than the file, an ASC line that is not a frame), or buses
            with different numbers of cycles (exit code 2). A whole log without
            a cycle (a run killed before its first) gives an empty table.
    """
    per_bus: dict[str, NDArray[np.float64]] = {}
    for bus, path in raw.items():
        cables = hardware.on_bus(bus)
        if bus not in hardware.buses or not cables:
            raise RawLogError(
                f"raw log {path}: bus {bus!r} has no drives; valid: {', '.join(hardware.buses)}"
            )
        escs = {h.esc: name for name, h in cables.items()}
        encoders = {h.esc: MultiTurnEncoder(h.gear, h.lead_mm * 1e-3) for h in cables.values()}
        scale = {h.esc: h.lead_mm * 1e-3 / (60.0 * h.gear) for h in cables.values()}
        frames = {command_id(esc) for esc in escs}
        rpm = dict.fromkeys(escs, 0)
        current = dict.fromkeys(escs, 0.0)
        command = dict.fromkeys(escs, 0.0)
        seen: set[int] = set()
        fresh, homed = False, False
        rows: list[list[float]] = []
        messages = _read_raw(Path(path))
        for message in messages:
            if message.is_error_frame or message.is_extended_id or message.is_remote_frame:
                continue
            ident = message.arbitration_id
            if message.is_rx and 1 <= ident - 0x200 <= MAX_ESCS and ident - 0x200 in escs:
                try:
                    fb = decode_feedback(message.data, ident)
                except FrameDecodeError:
                    continue
                esc = ident - 0x200
                encoders[esc].update(fb.angle)
                rpm[esc], current[esc] = fb.rpm, fb.current
                fresh = True
            elif not message.is_rx and ident in frames and len(message.data) == 8:
                base = 1 if ident == 0x200 else 5
                for slot, counts in enumerate(struct.unpack(">4h", bytes(message.data))):
                    if base + slot in command:
                        command[base + slot] = counts / 1000.0
                seen.add(ident)
                if seen == frames:
                    seen = set()
                    if fresh:
                        if not homed:
                            for encoder in encoders.values():
                                encoder.home()
                            homed = True
                        row: list[float] = []
                        for esc in escs:
                            row += [
                                encoders[esc].travel,
                                rpm[esc] * scale[esc],
                                current[esc],
                                command[esc],
                            ]
                        rows.append(row)
                    fresh = False
        order = sorted(escs, key=lambda e: list(hardware.cables).index(escs[e]))
        if order != list(escs):
            raise HardwareError("internal: ESC order")  # pragma: no cover
        per_bus[bus] = np.array(rows, dtype=float).reshape(len(rows), 4 * len(escs))
    counts = {bus: len(rows) for bus, rows in per_bus.items()}
    if len(set(counts.values())) > 1:
        raise RawLogError(f"the raw logs hold different numbers of cycles {counts}; valid: equal")
    buses = [b for b in hardware.buses if b in per_bus]
    names = [name for name, h in hardware.cables.items() if h.bus in per_bus]
    columns = ["cycle"] + [f"{c}_{q}" for c in names for q in CAN_QUANTITIES]
    n = next(iter(counts.values()), 0)
    blocks = {bus: per_bus[bus] for bus in buses}
    # reorder the per-bus blocks into spec cable order
    by_cable: dict[str, NDArray[np.float64]] = {}
    for bus in buses:
        for j, name in enumerate(hardware.on_bus(bus)):
            by_cable[name] = blocks[bus][:, 4 * j : 4 * j + 4]
    table = np.column_stack([np.arange(n, dtype=float)] + [by_cable[c] for c in names])
    return columns, table.reshape(n, len(columns))


#: Size of a BLF file header [bytes] (python-can's ``FILE_HEADER_SIZE``, Vector's).
_BLF_HEADER = 144
_BLF_CONTAINER = 10  #: BLF object type of a log container
_BLF_ZLIB = 2  #: its compression method: zlib deflate
#: A frame line as python-can's ASCWriter writes it: time, channel, id, Rx/Tx, d, dlc, data.
_ASC_FRAME = re.compile(
    r"\d+\.\d+ \d+ +[0-9A-F]{1,8}x? +(?:Rx|Tx) +(?P<kind>[dr]) (?P<dlc>\d)(?P<data>( [0-9A-F]{2})*)"
)
#: Lines of an ASC log that are not frames: header, trigger block, start, error frames.
_ASC_OTHER = re.compile(
    r"date .*|base hex +timestamps (absolute|relative)|(no )?internal events logged|"
    r"Begin Triggerblock.*|End TriggerBlock|\d+\.\d+ Start of measurement|"
    r"\d+\.\d+ \d+ +ErrorFrame.*|//.*|"
)


def _check_asc(path: Path, text: str) -> None:
    """Every line of an ASC log is a header line or a whole frame (its data as long as its dlc).

    python-can's reader skips a line it cannot parse; a flipped byte would
    then silently drop a frame (a cycle, a feedback). ASC has no checksum: a
    flipped hex digit is another valid frame and cannot be told (BLF can).
    """
    if not text.startswith("date "):
        raise RawLogError(
            f"raw log {path}:1: {text[:60]!r} is not the header of an ASC log; valid: a log "
            "that starts with its 'date ...' line, as python-can's ASCWriter writes it"
        )
    for number, line in enumerate(text.splitlines(), 1):
        line = line.strip()
        match = _ASC_FRAME.fullmatch(line)
        size = 0 if match is None or match["kind"] == "r" else int(match["dlc"])
        if match is not None and len(match["data"]) == 3 * size and size <= 8:
            continue
        if match is None and _ASC_OTHER.fullmatch(line):
            continue
        raise RawLogError(
            f"raw log {path}:{number}: {line[:60]!r} is not a CAN frame of an ASC log; valid: "
            "the lines python-can's ASCWriter writes (time, channel, id, Rx/Tx, d, dlc, data)"
        )


def _check_blf(path: Path, data: bytes) -> None:
    """A BLF log is its header, then whole zlib (or stored) containers, the last maybe cut.

    python-can skips what it does not know (a header longer than the file,
    an object that is not a container, an unknown compression) and a deflate
    stream cut short: a flipped bit there would drop frames silently.
    """

    def bad(what: str) -> RawLogError:
        return RawLogError(
            f"raw log {path}: {what}; valid: a BLF log written by Telemetry (a {_BLF_HEADER}-byte "
            "header, then log containers)"
        )

    if len(data) < 8:
        return  # python-can refuses it
    position = int.from_bytes(data[4:8], "little")
    if not _BLF_HEADER <= position <= len(data):
        raise bad(f"BLF header of {position} bytes in a file of {len(data)}")
    while position + 16 <= len(data):
        signature, size, kind = (
            data[position : position + 4],
            *struct.unpack_from("<2I", data, position + 8),
        )
        end = position + size
        if signature != b"LOBJ" or kind != _BLF_CONTAINER or size < 32:
            raise bad(f"object at byte {position} is not a log container")
        if end > len(data):
            return  # the last container, cut by a kill: python-can reads what is whole
        method = int.from_bytes(data[position + 16 : position + 18], "little")
        if method == _BLF_ZLIB:
            stream = zlib.decompressobj()
            stream.decompress(data[position + 32 : end])
            if not stream.eof:
                raise bad(f"the container at byte {position} ends inside its zlib stream")
        elif method != 0:
            raise bad(f"the container at byte {position} has compression method {method}")
        position = end + size % 4


def _read_raw(path: Path) -> list[can.Message]:
    """Every frame of a BLF or ASC raw log; any corruption is a :class:`RawLogError`."""
    import can
    from can.io.blf import BLFParseError

    try:
        data = path.read_bytes()
        text = data.decode("ascii") if path.suffix == ".asc" else ""
    except (OSError, UnicodeDecodeError) as exc:
        raise RawLogError(f"cannot read the raw log {path}: {exc}") from None
    try:
        if path.suffix == ".asc":
            _check_asc(path, text)
        else:
            _check_blf(path, data)
    except zlib.error as exc:
        raise RawLogError(
            f"cannot read the raw log {path}: {exc}; valid: a BLF or ASC log written by "
            "Telemetry, whole"
        ) from None
    try:
        with can.LogReader(str(path)) as reader:
            return list(reader)
    except (OSError, ValueError, struct.error, zlib.error, BLFParseError) as exc:
        raise RawLogError(
            f"cannot read the raw log {path}: {exc}; valid: a BLF or ASC log written by "
            "Telemetry, whole"
        ) from None


def raw_logs(paths: Sequence[str | Path]) -> dict[str, Path]:
    """Bus name -> file for raw logs named ``raw-<bus>.<blf|asc>`` (folders: the logs in them)."""
    found: dict[str, Path] = {}
    for given in map(Path, paths):
        files = sorted(given.glob("raw-*.*")) if given.is_dir() else [given]
        for file in files:
            stem = file.stem
            if not stem.startswith("raw-") or file.suffix not in (".blf", ".asc"):
                raise RawLogError(
                    f"raw log {file}: valid: a file named raw-<bus>.blf or raw-<bus>.asc "
                    "(as Telemetry writes them) or a folder of them"
                )
            found[stem[4:]] = file
    if not found:
        raise RawLogError(f"no raw logs in {', '.join(map(str, paths))}; valid: raw-<bus>.blf")
    return found
