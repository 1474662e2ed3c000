"""Sample logs as CSV, flushed block by block so a crash loses (almost) nothing.

Rows are written as they come and the file is flushed to the operating
system every ``flush_every`` rows, on :meth:`CsvLog.flush` and on close: a
Python exception (handled by the control loop or the ``with`` block) loses
no row; a killed process loses at most the rows of the unfinished block.
``fsync=True`` also asks the OS to put each block on disk (power loss).
"""

from __future__ import annotations

import csv
import os
from collections.abc import Sequence
from pathlib import Path
from types import TracebackType

from cablekit.errors import HardwareError

__all__ = ["CsvLog"]


class CsvLog:
    """A CSV file with a fixed header, written row by row.

    Args:
        path: File to create (parent folders too); an existing file is replaced.
        columns: Header names; every row has one value per column.
        flush_every: Rows per block [-] (>= 1).
        fsync: Also ``os.fsync`` after each block.

    Raises:
        HardwareError: The file cannot be created, or ``flush_every`` < 1.
    """

    def __init__(
        self, path: str | Path, columns: Sequence[str], flush_every: int = 100, fsync: bool = False
    ) -> None:
        if isinstance(flush_every, bool) or not isinstance(flush_every, int) or flush_every < 1:
            raise HardwareError(f"CsvLog flush_every = {flush_every!r}; valid: an integer >= 1")
        self.path = Path(path)
        self.columns = tuple(columns)
        self.flush_every = flush_every
        self.fsync = fsync
        self.rows = 0
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = self.path.open("w", newline="")
        except OSError as exc:
            raise HardwareError(f"cannot write the log {self.path}: {exc.strerror}") from None
        self._writer = csv.writer(self._file)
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
        self._writer.writerow(row)
        self.rows += 1
        if self.rows % self.flush_every == 0:
            self.flush()

    def flush(self) -> None:
        """Hand the rows written so far to the operating system (and the disk with ``fsync``)."""
        if self._file.closed:
            return
        self._file.flush()
        if self.fsync:
            os.fsync(self._file.fileno())

    def close(self) -> None:
        """Flush and close (idempotent)."""
        if not self._file.closed:
            self.flush()
            self._file.close()

    def __enter__(self) -> CsvLog:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()
