"""Compare two ``cablekit reproduce all --out`` folders number by number.

A restructuring must not change what the studies compute. This tool reads
every CSV and JSON file present in both folders and compares each numeric
cell with a relative tolerance (``|a - b| <= rtol * max(|a|, |b|)``, exact
for zeros, NaN equal to NaN) and every other cell as text. Text summaries
(``summary_*.txt``, ``robots.txt``) are compared number by number in the
order the numbers appear, with the words between them equal.

Usage (from any folder)::

    python tests/compare_outputs.py OLD NEW [--rtol 1e-12] [--skip NAME ...]

Exit status 0 when every compared value agrees, 1 otherwise (each
difference is printed as ``file: row, column: old -> new``).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import re
import sys
from collections.abc import Iterator
from pathlib import Path

#: A number as the studies print it (integers, decimals, exponents, inf, nan).
NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*(?:[eE][-+]?\d+)?|\.\d+(?:[eE][-+]?\d+)?|inf|nan)")


def close(a: float, b: float, rtol: float) -> bool:
    """Whether ``a`` and ``b`` agree to ``rtol`` relative (NaN equals NaN)."""
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    if math.isinf(a) or math.isinf(b):
        return a == b
    return abs(a - b) <= rtol * max(abs(a), abs(b))


def _number(text: str) -> float | None:
    try:
        return float(text)
    except ValueError:
        return None


def compare_cells(old: str, new: str, rtol: float) -> bool:
    """Two cells agree: both numbers within ``rtol``, or equal text."""
    a, b = _number(old), _number(new)
    if a is not None and b is not None:
        return close(a, b, rtol)
    return old == new


def compare_csv(old: Path, new: Path, rtol: float) -> Iterator[str]:
    """Differences between two CSV files, one line each."""
    with old.open(newline="") as f:
        rows_a = list(csv.reader(f))
    with new.open(newline="") as f:
        rows_b = list(csv.reader(f))
    if len(rows_a) != len(rows_b):
        yield f"{old.name}: {len(rows_a)} rows -> {len(rows_b)}"
        return
    header = rows_a[0] if rows_a else []
    for i, (ra, rb) in enumerate(zip(rows_a, rows_b)):
        if len(ra) != len(rb):
            yield f"{old.name}: row {i}: {len(ra)} cells -> {len(rb)}"
            continue
        for j, (a, b) in enumerate(zip(ra, rb)):
            if not compare_cells(a, b, rtol):
                column = header[j] if j < len(header) else str(j)
                yield f"{old.name}: row {i}, column {column}: {a} -> {b}"


def _walk(a: object, b: object, where: str, rtol: float) -> Iterator[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b)):
            if key not in a or key not in b:
                yield f"{where}.{key}: only in {'old' if key in a else 'new'}"
            else:
                yield from _walk(a[key], b[key], f"{where}.{key}", rtol)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            yield f"{where}: {len(a)} items -> {len(b)}"
        for k, (x, y) in enumerate(zip(a, b)):
            yield from _walk(x, y, f"{where}[{k}]", rtol)
    elif isinstance(a, bool) or isinstance(b, bool) or not isinstance(a, int | float):
        if a != b:
            yield f"{where}: {a!r} -> {b!r}"
    elif not isinstance(b, int | float) or not close(float(a), float(b), rtol):
        yield f"{where}: {a!r} -> {b!r}"


def compare_json(old: Path, new: Path, rtol: float) -> Iterator[str]:
    """Differences between two JSON files, numbers within ``rtol``."""
    yield from _walk(json.loads(old.read_text()), json.loads(new.read_text()), old.name, rtol)


def compare_text(old: Path, new: Path, rtol: float) -> Iterator[str]:
    """Differences between two text reports: numbers within ``rtol``, words equal."""
    lines_a, lines_b = old.read_text().splitlines(), new.read_text().splitlines()
    if len(lines_a) != len(lines_b):
        yield f"{old.name}: {len(lines_a)} lines -> {len(lines_b)}"
        return
    for i, (a, b) in enumerate(zip(lines_a, lines_b)):
        words_a, words_b = NUMBER.split(a), NUMBER.split(b)
        nums_a, nums_b = NUMBER.findall(a), NUMBER.findall(b)
        same = words_a == words_b and len(nums_a) == len(nums_b)
        if not same or not all(compare_cells(x, y, rtol) for x, y in zip(nums_a, nums_b)):
            yield f"{old.name}: line {i + 1}: {a!r} -> {b!r}"


COMPARERS = {".csv": compare_csv, ".json": compare_json, ".txt": compare_text}


def compare_folders(
    old: Path, new: Path, rtol: float = 1e-12, skip: tuple[str, ...] = ()
) -> tuple[list[str], list[str]]:
    """Compare every CSV, JSON and text file of ``old`` with ``new``.

    Returns:
        The names compared and the differences found (missing files included).
    """
    compared, differences = [], []
    for path in sorted(old.iterdir()):
        compare = COMPARERS.get(path.suffix)
        if compare is None or path.name in skip:
            continue
        other = new / path.name
        if not other.is_file():
            differences.append(f"{path.name}: missing in {new}")
            continue
        compared.append(path.name)
        differences.extend(compare(path, other, rtol))
    return compared, differences


def main(argv: list[str] | None = None) -> int:
    """Command-line entry: print the differences, exit 1 if there are any."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("old", type=Path)
    parser.add_argument("new", type=Path)
    parser.add_argument("--rtol", type=float, default=1e-12)
    parser.add_argument("--skip", nargs="*", default=(), help="file names not to compare")
    args = parser.parse_args(argv)
    compared, differences = compare_folders(args.old, args.new, args.rtol, tuple(args.skip))
    for line in differences:
        print(line)
    print(f"{len(compared)} files compared, {len(differences)} differences (rtol {args.rtol:g})")
    return 1 if differences else 0


if __name__ == "__main__":
    sys.exit(main())
