"""Chunked batch execution: a long computation split into chunks, on Dask or in-process.

The pieces a batch study is built from (the workspace study,
:mod:`cablekit.control.workspace_study`, is one; an ensemble of simulations
would be another):

- :func:`run_chunks` runs a task once per chunk index and yields each
  result as it finishes: in the calling process (``client=None``) or on a
  Dask client with a bounded number of tasks in flight;
- :func:`connect` gives that client: an embedded ``dask.distributed``
  LocalCluster (worker processes, one thread each, quiet monitors) or an
  existing scheduler; :func:`close` ends it;
- :func:`keep_heap`, called at the start of each task, keeps a Dask
  worker's freed memory (``mallopt``) instead of returning it to the OS
  between chunks;
- :class:`ProgressLine` prints one line of progress (chunks, rate, time left).

Nothing here imports Dask until it is used.
"""

from cablekit.control.batch.chunks import run_chunks
from cablekit.control.batch.cluster import CONNECT_TIMEOUT, QUIET_CLUSTER, close, connect
from cablekit.control.batch.heap import HEAP_THRESHOLD, keep_heap
from cablekit.control.batch.progress import Progress, ProgressLine

__all__ = [
    "CONNECT_TIMEOUT",
    "HEAP_THRESHOLD",
    "QUIET_CLUSTER",
    "Progress",
    "ProgressLine",
    "close",
    "connect",
    "keep_heap",
    "run_chunks",
]
