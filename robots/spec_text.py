"""Reading a spec's TOML text: its lines (for messages), numbers, counts and the URDF path.

Every error is a :class:`~cablekit.errors.SpecError` with the file and the
line of the key it is about.
"""

from __future__ import annotations

import math
import re
import sys
from pathlib import Path
from typing import Any

from cablekit.errors import SpecError
from cablekit.robots.platform import shown as short_repr

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

__all__ = ["SpecLines", "check_count", "is_number", "load_toml", "number", "resolve_urdf"]

_CABLES_HEADER = re.compile(r"^\s*\[\[\s*cables\s*\]\]")


def is_number(value: object) -> bool:
    """An int or a float, not a bool."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


class SpecLines:
    """The lines of a spec, split once: lookups cost one scan, never a re-split."""

    def __init__(self, text: str) -> None:
        self.lines = text.splitlines()
        self.cable_headers = [
            number for number, line in enumerate(self.lines, start=1) if _CABLES_HEADER.match(line)
        ]

    def find(self, pattern: str, start_line: int = 1) -> int | None:
        """1-based line of the first match of ``pattern`` at or after ``start_line``."""
        compiled = re.compile(pattern)
        for number in range(max(start_line, 1), len(self.lines) + 1):
            if compiled.search(self.lines[number - 1]):
                return number
        return None

    def cable(self, index: int) -> int | None:
        """Line of the ``index``-th ``[[cables]]`` header."""
        return self.cable_headers[index] if index < len(self.cable_headers) else None


def number(value: Any, where: str, path: Path | None, line: int | None) -> float:
    """``value`` as a float; ``"inf"`` is infinity.

    Raises:
        SpecError: Not a number, or too large for a float.
    """
    if isinstance(value, str) and value.strip().lower() in ("inf", "+inf", "infinity"):
        return math.inf
    if not is_number(value):
        raise SpecError(f"{where} must be a number, got {short_repr(value)}", path, line)
    try:
        return float(value)
    except OverflowError:
        raise SpecError(
            f"{where} = {short_repr(value, 30)} is invalid; valid: a finite number", path, line
        ) from None


def load_toml(text: str, path: Path | None, lines: SpecLines) -> dict[str, Any]:
    """The TOML table of ``text``.

    Raises:
        SpecError: Malformed TOML (with its line when TOML names one).
    """
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        match = re.search(r"line (\d+)", str(exc))
        line = int(match.group(1)) if match else None
        if line is None and "end of document" in str(exc):
            line = max(1, len(lines.lines))
        raise SpecError(f"invalid TOML: {exc}", path, line) from None
    except (RecursionError, MemoryError) as exc:
        raise SpecError(
            f"invalid TOML: nested too deeply or too large to parse ({type(exc).__name__})", path
        ) from None
    except ValueError as exc:  # e.g. an integer beyond Python's digit limit
        raise SpecError(f"invalid TOML: {exc}", path) from None


def check_count(declared: Any, read: int, path: Path | None, line: int | None) -> None:
    """Compare the optional ``num_cables`` with the number of ``[[cables]]`` tables read."""
    if declared is None:
        return
    if not isinstance(declared, int) or isinstance(declared, bool) or declared < 1:
        raise SpecError(
            f"num_cables must be a positive integer, got {short_repr(declared)}", path, line
        )
    if declared != read:
        plural = "cable was" if read == 1 else "cables were"
        raise SpecError(
            f"num_cables = {short_repr(declared)} but {read} {plural} read ([[cables]] tables); "
            "the file may be truncated",
            path,
            line,
        )


def resolve_urdf(value: Any, path: Path | None, bundled: Path | None, line: int | None) -> Path:
    """The URDF file ``value`` names: next to the spec, else in ``bundled``.

    Raises:
        SpecError: Not a file name, or no such file.
    """
    if not isinstance(value, str) or not value or "\0" in value:
        raise SpecError(f"urdf must be a file name, got {short_repr(value)}", path, line)
    candidates = []
    given = Path(value)
    if given.is_absolute():
        candidates.append(given)
    else:
        candidates.append(given if path is None else path.parent / given)
        if bundled is not None:
            candidates.append(bundled / given)
    for candidate in candidates:
        try:
            if candidate.is_file():
                return candidate
        except OSError:  # a name too long for the file system
            pass
    tried = ", ".join(str(c) for c in candidates) or value
    raise SpecError(f"urdf file {value!r} not found (looked at {tried})", path, line)
