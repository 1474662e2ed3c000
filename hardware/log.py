"""Sample logs as CSV, flushed block by block so a crash loses (almost) nothing.

Rows are kept in memory and handed to the operating system in one
unbuffered write per block: every ``flush_every`` rows, whenever
``max_delay`` seconds have passed since the last flush, on
:meth:`CsvLog.flush` and on close. Flushed means flushed: nothing sits in a
Python buffer after a flush, so a killed process (``kill -9``) loses only
the rows of the unfinished block (at most ``max_delay`` of them) and the
file always ends on a whole row. A Python exception (handled by the control
loop or the ``with`` block) loses no row. ``fsync=True`` also asks the OS to
put each block on disk (power loss).
"""

from __future__ import annotations

import csv
import io
import math
import os
import time
from collections.abc import Sequence
from pathlib import Path

from cablekit.errors import HardwareError
from cablekit.hardware.closing import Closing

__all__ = ["CsvLog"]


class CsvLog(Closing):
    """A CSV file with a fixed header, written row by row.

    Args:
        path: File to create (parent folders too); an existing file is replaced.
        columns: Header names; every row has one value per column.
        flush_every: Rows per block [-] (>= 1).
        fsync: Also ``os.fsync`` after each block.
        max_delay: Longest time a written row waits for its flush [s] (> 0),
            checked at each write.

    Raises:
        HardwareError: The file cannot be created, ``flush_every`` < 1 or ``max_delay`` <= 0.
    """

    def __init__(
        self,
        path: str | Path,
        columns: Sequence[str],
        flush_every: int = 100,
        fsync: bool = False,
        max_delay: float = 0.5,
    ) -> None:
        if isinstance(flush_every, bool) or not isinstance(flush_every, int) or flush_every < 1:
            raise HardwareError(f"CsvLog flush_every = {flush_every!r}; valid: an integer >= 1")
        if not (math.isfinite(max_delay) and max_delay > 0):
            raise HardwareError(f"CsvLog max_delay = {max_delay!r} s; valid: finite and > 0")
        self.path = Path(path)
        self.columns = tuple(columns)
        self.flush_every = flush_every
        self.fsync = fsync
        self.max_delay = float(max_delay)
        self.rows = 0
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = self.path.open("wb", buffering=0)
        except OSError as exc:
            raise HardwareError(f"cannot write the log {self.path}: {exc.strerror}") from None
        self._pending = io.StringIO()
        self._writer = csv.writer(self._pending)
        self._writer.writerow(self.columns)
        self.flush()

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` has run."""
        return self._file.closed

    def write(self, row: Sequence[object]) -> None:
        """Append one row (floats are written with ``repr``, exactly)."""
        if len(row) != len(self.columns):
            raise HardwareError(
                f"log row has {len(row)} values; valid: {len(self.columns)} "
                f"({', '.join(self.columns)})"
            )
        if self._file.closed:
            raise HardwareError(f"the log {self.path} is closed; valid: an open log")
        self._writer.writerow(row)
        self.rows += 1
        if self.rows % self.flush_every == 0 or time.monotonic() >= self._deadline:
            self.flush()

    def flush(self) -> None:
        """Hand the rows written so far to the operating system (and the disk with ``fsync``).

        Raises:
            HardwareError: The write fails (disk full, file gone).
        """
        self._deadline = time.monotonic() + self.max_delay
        if self._file.closed:
            return
        block = self._pending.getvalue().encode()
        self._pending.seek(0)
        self._pending.truncate()
        view = memoryview(block)
        try:
            while view:  # a raw write may be partial
                written = self._file.write(view)
                view = view[written or 0 :]
            if self.fsync:
                os.fsync(self._file.fileno())
        except OSError as exc:
            raise HardwareError(f"cannot write the log {self.path}: {exc.strerror}") from None

    def close(self) -> None:
        """Flush and close (idempotent)."""
        if not self._file.closed:
            self.flush()
            self._file.close()
