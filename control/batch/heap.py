"""A Dask worker's heap: keep freed memory for the next chunk instead of returning it."""

from __future__ import annotations

import functools

__all__ = ["HEAP_THRESHOLD", "keep_heap"]

#: glibc mmap and trim thresholds a Dask worker runs its tasks with [bytes].
HEAP_THRESHOLD = 64 * 2**20


@functools.cache
def keep_heap() -> bool:
    """In a Dask worker process, once: glibc keeps freed memory up to :data:`HEAP_THRESHOLD`.

    A chunk's numpy temporaries (tens of MB) are freed and allocated again
    every few ms. With glibc's default trim threshold, or the 64 KiB the Dask
    nanny sets, every free returned them to the OS and the next allocation
    page-faulted them in again: a 1-worker 9.6e5-pose workspace run spent
    5.4 s of its 24 s in the kernel (0.3 s with both thresholds at 64 MiB; a
    worker holds one chunk's memory either way). ``mallopt`` rather than the
    environment, so the workers of a cluster given by its address get it too.
    A task calls it first; it is cached, so it costs nothing after the first.

    Returns:
        Whether it was applied: False outside a Dask worker (a caller's own
        process is left alone) or without glibc.
    """
    import ctypes

    from distributed import get_worker

    try:
        get_worker()
        mallopt = ctypes.CDLL(None).mallopt
    except (ValueError, OSError, AttributeError, TypeError):  # not a worker; no glibc
        return False
    trim, mmap = -1, -3  # M_TRIM_THRESHOLD, M_MMAP_THRESHOLD (malloc.h)
    return bool(mallopt(trim, HEAP_THRESHOLD)) and bool(mallopt(mmap, HEAP_THRESHOLD))
