"""Helpers shared by the benchmark scripts: median timing and the result table."""

import statistics
import time
from collections.abc import Callable, Sequence
from typing import Any


def median_time(fn: Callable[[], object], repeat: int = 15, number: int = 1) -> float:
    """Median wall time of ``number`` calls of ``fn`` over ``repeat`` runs [s per call]."""
    fn()  # warm-up
    runs = []
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(number):
            fn()
        runs.append((time.perf_counter() - start) / number)
    return statistics.median(runs)


def print_table(header: Sequence[Any], rows: Sequence[Any]) -> None:
    """Rows in aligned columns, the verdict last.

    ``header`` and each row are tuples of the same fields whose last one,
    ``ok``, is True, False or None (no target); the header's is ignored.
    """
    cells = [[str(c) for c in r[:-1]] for r in [header, *rows]]
    width = [max(len(c) for c in col) for col in zip(*cells, strict=True)]
    verdicts = ["verdict"] + ["" if r[-1] is None else "PASS" if r[-1] else "FAIL" for r in rows]
    lines = [
        " | ".join(c.ljust(w) for c, w in zip(line, width, strict=True)) + " | " + v
        for line, v in zip(cells, verdicts, strict=True)
    ]
    rule = "-" * max(len(line) for line in lines)
    print("\n".join([rule, lines[0], rule, *lines[1:], rule]))
