"""Median timing helper shared by the benchmark scripts."""

import statistics
import time
from collections.abc import Callable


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
