"""Files, written one way: atomically, and CSV tables in one full-precision format.

:func:`atomic_write` writes into ``<name>.part`` beside the target and renames
it over the target (``os.replace``) only when the writing finished; a failure
removes the part file and leaves any older target untouched. A long writer
that flushes as it goes (the ``tension`` study) leaves its rows so far in the
part file if the process is killed.

Tables (:func:`write_table`, :func:`read_table`) are CSV: one header line
of column names, then numbers in :data:`FLOAT_FORMAT` (17 significant
digits, so every float64 reads back bit-identical). Each study documents
its tables' columns in its module docstring. Figures are matplotlib
:class:`~matplotlib.figure.Figure` objects (:func:`new_figure`), never
pyplot's global state.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from cablekit.arrays import FloatArray
from cablekit.errors import CablekitError

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "FLOAT_FORMAT",
    "PART_SUFFIX",
    "Table",
    "atomic_write",
    "format_rows",
    "new_figure",
    "read_table",
    "save_figure",
    "write_rows",
    "write_table",
    "write_text",
]


#: Suffix of the file being written beside its target.
PART_SUFFIX = ".part"
#: Number format of every table: 17 significant digits round-trip a float64.
FLOAT_FORMAT = "%.17g"


@contextmanager
def atomic_write(path: str | Path, mode: Literal["w", "wb"] = "w") -> Iterator[IO[Any]]:
    """Context manager: a file handle whose contents replace ``path`` when the block ends.

    Text mode (``"w"``) is UTF-8 with ``newline=""`` (what :mod:`csv` wants);
    ``"wb"`` is binary. The part file is ``path`` + :data:`PART_SUFFIX`.

    Raises:
        CablekitError: ``path`` is not a regular file, or it cannot be written
            (with the reason); an exception inside the block propagates. Either
            way the part file is removed and ``path`` is left as it was.
    """
    if mode not in ("w", "wb"):
        raise CablekitError(f"atomic_write mode {mode!r}; valid: 'w', 'wb'")
    target = Path(path)
    if target.exists() and not target.is_file():  # a device or a fifo: no rename over it
        raise CablekitError(f"cannot write {target}: it is not a regular file")
    part = target.with_name(target.name + PART_SUFFIX)
    try:
        handle: IO[Any] = (
            open(part, "wb")  # noqa: SIM115 (closed below, before the rename)
            if mode == "wb"
            else open(part, "w", encoding="utf-8", newline="")  # noqa: SIM115
        )
    except OSError as exc:
        raise CablekitError(f"cannot write {target}: {exc.strerror}") from None
    try:
        try:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        finally:
            handle.close()
        os.replace(part, target)
    except OSError as exc:
        part.unlink(missing_ok=True)
        raise CablekitError(f"cannot write {target}: {exc.strerror}") from None
    except BaseException:
        part.unlink(missing_ok=True)
        raise


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; return ``path``."""
    with atomic_write(path) as handle:
        handle.write(text)
    return Path(path)


def save_figure(fig: Figure, path: str | Path, dpi: float) -> Path:
    """Save a matplotlib :class:`~matplotlib.figure.Figure` [``dpi``: dots per inch] atomically.

    Figures made with the object-oriented API (``Figure()``, not pyplot) are
    not kept by any global registry, so nothing needs closing.
    """
    target = Path(path)
    with atomic_write(target, "wb") as handle:
        fig.savefig(handle, format=target.suffix.lstrip(".") or "png", dpi=dpi)
    return target


def new_figure(**kwargs: Any) -> Figure:
    """A matplotlib :class:`~matplotlib.figure.Figure` with its Agg canvas (no pyplot state)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig


def format_rows(data: ArrayLike) -> str:
    """Rows of numbers as CSV lines in :data:`FLOAT_FORMAT` (each line ends in a newline)."""
    rows = np.atleast_2d(np.asarray(data, dtype=float))
    if rows.size == 0:
        return ""
    return "".join(",".join(FLOAT_FORMAT % x for x in row) + "\n" for row in rows)


def write_table(path: str | Path, columns: Sequence[str], data: ArrayLike) -> Path:
    """A CSV table: a header of ``columns`` and the rows of ``data`` ``(n, len(columns))``.

    Numbers in :data:`FLOAT_FORMAT` (they read back bit-identical), written
    atomically. Raises CablekitError if ``data`` does not have one column per name.
    """
    rows = np.asarray(data, dtype=float)
    rows = rows.reshape(0, len(columns)) if rows.size == 0 else np.atleast_2d(rows)
    if rows.ndim != 2 or rows.shape[1] != len(columns):
        raise CablekitError(
            f"cannot write {path}: {len(columns)} columns named, data of shape {rows.shape}"
        )
    with atomic_write(path) as handle:
        handle.write(",".join(columns) + "\n")
        handle.write(format_rows(rows))
    return Path(path)


def write_rows(path: str | Path, columns: Sequence[str], rows: Sequence[Sequence[object]]) -> Path:
    """A CSV file of mixed rows (names, flags and numbers), atomically.

    Floats in :data:`FLOAT_FORMAT`, integers as integers, anything else as
    its ``str`` (quoted by :mod:`csv` where it needs to be); ``None`` as an
    empty field. For all-number tables use :func:`write_table`.
    """
    import csv

    def cell(value: object) -> str:
        if value is None:
            return ""
        if isinstance(value, (bool, np.bool_)):
            return str(bool(value))
        if isinstance(value, (int, np.integer)):
            return str(int(value))
        if isinstance(value, (float, np.floating)):
            return FLOAT_FORMAT % float(value)
        return str(value)

    with atomic_write(path) as handle:
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(columns)
        writer.writerows([cell(v) for v in row] for row in rows)
    return Path(path)


class Table(NamedTuple):
    """A CSV table read back: column names and an ``(n, k)`` array."""

    columns: tuple[str, ...]
    data: FloatArray

    def column(self, name: str) -> FloatArray:
        """The column called ``name`` ``(n,)``; raises CablekitError naming the valid ones."""
        try:
            return np.asarray(self.data[:, self.columns.index(name)])
        except ValueError:
            raise CablekitError(f"no column {name!r}; valid: {', '.join(self.columns)}") from None


def read_table(path: str | Path) -> Table:
    """Read a table written by :func:`write_table` (a header line, then numbers).

    Raises:
        CablekitError: The file cannot be read, has no header, or a row with
            a wrong number of fields or a field that is not a number (the
            message gives the file and the line).
    """
    target = Path(path)
    try:
        lines = target.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise CablekitError(f"cannot read {target}: {exc}") from None
    if not lines or not lines[0].strip():
        raise CablekitError(f"{target}: no header line")
    columns = tuple(c.strip() for c in lines[0].split(","))
    rows = []
    for number, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        fields = line.split(",")
        if len(fields) != len(columns):
            raise CablekitError(
                f"{target}, line {number}: {len(fields)} fields; valid: {len(columns)} "
                f"({', '.join(columns)})"
            )
        try:
            rows.append([float(x) for x in fields])
        except ValueError:
            raise CablekitError(f"{target}, line {number}: a field is not a number") from None
    data = np.array(rows, dtype=float).reshape(len(rows), len(columns))
    return Table(columns, data)
