"""Read the loaders' text files: OS and encoding errors become located cablekit errors.

Every file under :mod:`cablekit.robots` that reads text (specs, URDFs) goes
through :func:`read_text`, so a missing file, a directory or a file saved in
another encoding is reported as ``path:line: ...`` with the offending byte.
"""

from __future__ import annotations

from pathlib import Path

from cablekit.errors import _LocatedError

__all__ = ["decode_text", "read_text"]

_BOM = b"\xef\xbb\xbf"


def decode_text(data: bytes, path: Path | None, error: type[_LocatedError], what: str) -> str:
    """Decode ``data`` as UTF-8 (a leading byte-order mark is dropped).

    Args:
        data: The file's bytes.
        path: Where they came from (for the message).
        error: The located error class to raise (``SpecError``, ``URDFError``).
        what: What the file is, e.g. ``"spec file"``.

    Raises:
        _LocatedError: ``error`` with the line of the first invalid byte and its offset.
    """
    skip = len(_BOM) if data.startswith(_BOM) else 0
    try:
        return data[skip:].decode("utf-8")
    except UnicodeDecodeError as exc:
        start = exc.start + skip
        line = data.count(b"\n", 0, start) + 1
        raise error(
            f"{what} is not valid UTF-8: byte 0x{data[start]:02x} at offset {start} "
            f"({exc.reason}); save the file as UTF-8",
            path,
            line,
        ) from None


def read_text(path: Path, error: type[_LocatedError], what: str) -> str:
    """Read the UTF-8 text file at ``path``.

    Args:
        path: The file.
        error: The located error class to raise (``SpecError``, ``URDFError``).
        what: What the file is, e.g. ``"URDF file"``.

    Raises:
        _LocatedError: ``error`` naming the file: it cannot be read (missing,
            a directory, no permission) or is not valid UTF-8 (with the line).
    """
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise error(f"cannot read {what}: {exc.strerror or exc}", path) from None
    return decode_text(data, path, error, what)
