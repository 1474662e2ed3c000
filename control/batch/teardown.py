"""A Dask worker plugin of the embedded cluster: the worker process exits quickly.

Imported only when :func:`cablekit.control.batch.connect` starts its own
cluster (it imports ``distributed``).
"""

from __future__ import annotations

import gc
from typing import Any

from distributed.diagnostics.plugin import WorkerPlugin

__all__ = ["FreezeAtTeardown"]


class FreezeAtTeardown(WorkerPlugin):
    """At the worker's close, take every object out of the garbage collector's reach.

    The process then ends without the collections the interpreter's exit makes
    over its imports (Dask, numpy, Pinocchio, cablekit): 0.10-0.15 s of CPU ->
    0.01-0.02 s, on the close of every run. Only at teardown, and only on the
    embedded cluster: a worker of a cluster given by its address serves
    others after this run, and freezing would keep their garbage forever.
    """

    name = "cablekit-freeze-at-teardown"

    def teardown(self, worker: Any) -> None:
        """Freeze the collector (``gc.freeze``); Dask calls it as the worker closes."""
        gc.freeze()
