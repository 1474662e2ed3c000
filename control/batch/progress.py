"""One line of progress for a chunked run: chunks stored of all, poses per second, time left."""

from __future__ import annotations

import sys
from typing import IO, NamedTuple

__all__ = ["Progress", "ProgressLine"]


class Progress(NamedTuple):
    """Where a chunked run is, after a chunk was stored.

    Attributes:
        done: Chunks stored, by this run and by the runs it resumes [-].
        total: Chunks of the whole computation [-].
        computed: Chunks this run computed [-].
        items: Items (poses, samples) this run computed [-].
        elapsed: Seconds since this run started [s].
    """

    done: int
    total: int
    computed: int
    items: int
    elapsed: float


class ProgressLine:
    """Prints each :class:`Progress` as ``chunks D/T  R poses/s  ETA S s``.

    On a terminal the line is rewritten in place (a carriage return) and :meth:`end` ends
    it; elsewhere (a log file) every update is a line of its own.

    Args:
        stream: Where to print (default ``sys.stderr`` at the time of each call).
    """

    def __init__(self, stream: IO[str] | None = None) -> None:
        self._stream = stream
        self._open = False  # a line printed in place and not ended yet

    @property
    def stream(self) -> IO[str]:
        """The stream the line goes to."""
        return self._stream if self._stream is not None else sys.stderr

    def __call__(self, progress: Progress) -> None:
        """Print the line of ``progress``: this run's rate [poses/s] and the time left [s]."""
        elapsed = progress.elapsed
        rate = progress.items / elapsed if elapsed > 0 else 0.0
        eta = (progress.total - progress.done) * elapsed / progress.computed
        line = f"chunks {progress.done}/{progress.total}  {rate:.3g} poses/s  ETA {eta:.0f} s"
        tty = self.stream.isatty()
        self._open = tty
        print(("\r" + line) if tty else line, end="" if tty else "\n", file=self.stream,
              flush=True)  # fmt: skip

    def end(self) -> None:
        """End a line printed in place on a terminal (nothing elsewhere)."""
        if self._open:
            print(file=self.stream)
            self._open = False
