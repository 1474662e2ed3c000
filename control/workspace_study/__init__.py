"""Workspace studies over a position grid: plan, run in chunks (Dask or in-process), store.

A study of a platform robot's workspace at one orientation, for grids from a
thousand poses to ten million:

1. :func:`plan_grid` gives the :class:`Grid` of a box at a step [m];
2. :func:`run_workspace` evaluates the grid's chunks
   (:func:`compute_chunk`: :func:`cablekit.control.workspace.evaluate`, and
   optionally the cable interference check) on Dask or in-process and writes
   each into a Zarr store (:mod:`~cablekit.control.workspace_study.store`);
   a run started again on the same store computes only the missing chunks;
3. :func:`summarize` reads the store back a block at a time.

A grid small enough for memory needs none of this: evaluate
``grid.poses(0, grid.size)`` at once.
"""

from cablekit.control.workspace_study.grid import MAX_POSES, Grid, plan_grid
from cablekit.control.workspace_study.run import (
    DEFAULT_CHUNK,
    DEFAULT_TASKS,
    MIN_DEFAULT_CHUNK,
    RunStats,
    cached_robot,
    compute_chunk,
    default_chunk,
    run_workspace,
)
from cablekit.control.workspace_study.store import (
    READ_BLOCK,
    STORE_NAME,
    estimate,
    open_store,
    read_block,
    store_spec,
)
from cablekit.control.workspace_study.summary import summarize

__all__ = [
    "DEFAULT_CHUNK",
    "DEFAULT_TASKS",
    "MAX_POSES",
    "MIN_DEFAULT_CHUNK",
    "READ_BLOCK",
    "STORE_NAME",
    "Grid",
    "RunStats",
    "cached_robot",
    "compute_chunk",
    "default_chunk",
    "estimate",
    "open_store",
    "plan_grid",
    "read_block",
    "run_workspace",
    "store_spec",
    "summarize",
]
