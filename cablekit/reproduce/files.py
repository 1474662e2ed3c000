"""How studies write their files: atomically, so that a killed run leaves no half file.

:func:`atomic_write` writes into ``<name>.part`` beside the target and renames
it over the target (``os.replace``) only when the writing finished; a failure
removes the part file and leaves any older target untouched. A long writer
that flushes as it goes (the ``tension`` study) leaves its rows so far in the
part file if the process is killed.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, Literal

from cablekit.errors import CablekitError

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["PART_SUFFIX", "atomic_write", "save_figure", "write_text"]

#: Suffix of the file being written beside its target.
PART_SUFFIX = ".part"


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
    """Save a matplotlib figure [``dpi``: dots per inch] atomically and close it."""
    import matplotlib.pyplot as plt

    target = Path(path)
    try:
        with atomic_write(target, "wb") as handle:
            fig.savefig(handle, format=target.suffix.lstrip(".") or "png", dpi=dpi)
    finally:
        plt.close(fig)
    return target
