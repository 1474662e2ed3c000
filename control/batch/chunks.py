"""Run a task once per chunk, in the calling process or on Dask, results as they finish."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Iterator
from typing import Any, TypeVar

__all__ = ["IN_FLIGHT_PER_WORKER", "run_chunks"]

#: Tasks in flight per Dask worker: one running, one waiting to start [-].
IN_FLIGHT_PER_WORKER = 2

T = TypeVar("T")


def run_chunks(
    task: Callable[..., T],
    chunks: Iterable[int],
    arguments: Callable[[int], tuple[Any, ...]],
    *,
    client: Any = None,
    workers: int = 1,
    name: str = "chunk",
) -> Iterator[tuple[int, T]]:
    """``(index, task(*arguments(index)))`` for each chunk index, as each finishes.

    Args:
        task: A module-level function (Dask pickles it by name); it should do
            one chunk's work and return what the caller stores.
        chunks: The chunk indices to compute, in the order they are submitted.
        arguments: The task's positional arguments for a chunk index (small
            values: they travel to a worker with each task).
        client: A ``distributed.Client`` (:func:`~cablekit.control.batch.connect`),
            or ``None`` to run every task in the calling process, in order.
        workers: The client's worker count: at most :data:`IN_FLIGHT_PER_WORKER`
            tasks per worker are submitted at a time, so the client holds a
            bounded number of results however many chunks there are [-].
        name: Prefix of the Dask task keys (``<name>-chunk-<index>-<time>``).

    Yields:
        The chunk index and the task's result. On Dask the order is the order
        of completion, and a result is released from the cluster before the
        next task is submitted.
    """
    if client is None:
        for index in chunks:
            yield index, task(*arguments(index))
        return
    yield from _on_dask(task, iter(chunks), arguments, client, workers, name)


def _on_dask(
    task: Callable[..., T],
    pending: Iterator[int],
    arguments: Callable[[int], tuple[Any, ...]],
    client: Any,
    workers: int,
    name: str,
) -> Iterator[tuple[int, T]]:
    """The Dask side of :func:`run_chunks`: keep the queue full, yield as results arrive."""
    from distributed import as_completed

    queue = as_completed()
    indices: dict[str, int] = {}

    def submit() -> bool:
        index = next(pending, None)
        if index is None:
            return False
        key = f"{name}-chunk-{index}-{time.time()}"
        indices[key] = index
        queue.add(client.submit(task, *arguments(index), pure=False, key=key))
        return True

    for _ in range(IN_FLIGHT_PER_WORKER * workers):
        if not submit():
            break
    for future in queue:
        result = future.result()
        index = indices.pop(future.key)
        future.release()
        submit()
        yield index, result
