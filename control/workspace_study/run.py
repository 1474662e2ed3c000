"""A workspace run: the grid's chunks evaluated on Dask or in-process, into the store.

Each chunk of the grid is one task (:func:`compute_chunk`) that evaluates
:func:`cablekit.control.workspace.evaluate` on its poses;
:func:`run_workspace` runs the chunks the store does not hold yet
(:func:`cablekit.control.batch.run_chunks`) and stores each as it finishes,
so a run killed at any point and started again computes only what is missing.
"""

from __future__ import annotations

import functools
import math
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

from cablekit.control import batch
from cablekit.control.workspace_study.grid import Grid
from cablekit.control.workspace_study.store import STORE_NAME, estimate, open_store, store_spec
from cablekit.errors import CablekitError

if TYPE_CHECKING:
    from cablekit.arrays import BoolArray, FloatArray
    from cablekit.robots import CableRobot

__all__ = [
    "DEFAULT_CHUNK",
    "DEFAULT_TASKS",
    "MIN_DEFAULT_CHUNK",
    "RunStats",
    "cached_robot",
    "compute_chunk",
    "default_chunk",
    "run_workspace",
]

#: Most poses per task by default (~0.7 s of work for cogiro8 with straight cables).
#: The client spends ~16 ms per task (Dask's messages ~7, the store's four writes ~6):
#: with 0.35 s tasks that was 4.6 % of a core per worker, taken from the workers on a
#: laptop and enough to keep the client busy with ~20 workers on a cluster.
DEFAULT_CHUNK = 40_000
#: Fewest poses per task by default [-].
MIN_DEFAULT_CHUNK = 5_000
#: Fewest tasks a grid is split into by default, so that the last round of tasks,
#: where some workers wait, is a small part of the run [-].
DEFAULT_TASKS = 24


class RunStats(NamedTuple):
    """What one run did (the summary's counts).

    Attributes:
        chunks: Chunks of the grid [-].
        computed: Chunks this run computed (the others were in the store) [-].
        poses_per_second: This run's rate [poses/s].
        seconds: This run's wall time [s].
    """

    chunks: int
    computed: int
    poses_per_second: float
    seconds: float


def default_chunk(size: int) -> int:
    """Poses per task by default: a grid of ``size`` poses in at least :data:`DEFAULT_TASKS` tasks.

    At least :data:`MIN_DEFAULT_CHUNK` and at most :data:`DEFAULT_CHUNK` poses; it
    depends on the grid alone, so a run resumed with another worker count finds
    the same chunks.
    """
    return min(DEFAULT_CHUNK, max(MIN_DEFAULT_CHUNK, math.ceil(size / DEFAULT_TASKS)))


@functools.lru_cache(maxsize=4)
def cached_robot(name: str) -> CableRobot:
    """The robot called ``name`` (bundled name or spec file), loaded once per process.

    A Dask worker loads a run's robot at its first task, not at each.

    Raises:
        CablekitError: Any failure to load; a file that is not UTF-8 names itself.
    """
    from cablekit.robots import load_robot

    try:
        return load_robot(name)
    except UnicodeDecodeError as exc:
        raise CablekitError(
            f"{name}: not UTF-8 text ({exc.reason} at byte {exc.start}); save it as UTF-8"
        ) from None


def compute_chunk(
    robot_name: str,
    grid: Grid,
    start: int,
    stop: int,
    cable_model: str,
    condition: str,
    clearance: float | None = None,
) -> tuple[int, BoolArray, FloatArray]:
    """One task: verdicts and margins of the grid's poses ``start:stop`` (BLAS on one thread).

    With a ``clearance`` [m] a pose whose cables come closer than it, or pass
    through the platform, is not feasible (:func:`cablekit.control.interference.interference`).

    Returns:
        ``(start, feasible (k,), margin (k,) [N])``.
    """
    from threadpoolctl import threadpool_limits  # type: ignore[import-untyped]

    from cablekit.control import workspace
    from cablekit.control.interference import interference

    batch.keep_heap()
    robot = cached_robot(robot_name)
    poses = grid.poses(start, stop)
    with threadpool_limits(limits=1):
        res = workspace.evaluate(robot, poses, cable_model=cable_model, condition=condition)
        feasible = res.feasible
        if clearance is not None:
            feasible = feasible & interference(robot, poses, clearance).clear
    return start, feasible, res.margin


def run_workspace(
    robot_name: str,
    grid: Grid,
    out: Path,
    *,
    chunk: int | None = None,
    cable_model: str = "straight",
    condition: str = "feasible",
    scheduler: str | None = None,
    workers: int | None = None,
    on_chunk: Callable[[int], None] | None = None,
    clearance: float | None = None,
    in_process: bool = False,
    progress: Callable[[batch.Progress], None] | None = None,
) -> RunStats:
    """Compute the missing chunks of a grid into ``out/workspace.zarr`` (resumable).

    Args:
        robot_name: A bundled robot's name or a spec file (the workers load it).
        grid: The poses (:func:`~cablekit.control.workspace_study.plan_grid`).
        out: The output folder (created).
        chunk: Poses per task and per chunk of the store (default
            :func:`default_chunk`).
        cable_model: ``"straight"`` or ``"catenary"``.
        condition: ``"feasible"`` (wrench-feasible under gravity) or ``"closure"``.
        scheduler: A Dask scheduler's address; ``None``: an embedded local cluster.
        workers: Worker processes of the embedded cluster (default: the cores).
        on_chunk: Called with each chunk's index once it is stored.
        clearance: With a clearance [m], cable interference makes a pose
            infeasible (:func:`compute_chunk`).
        in_process: Compute the chunks in this process, in order, without Dask.
        progress: Called after each stored chunk (e.g. a
            :class:`~cablekit.control.batch.ProgressLine`).

    Raises:
        CablekitError: A grid that does not fit on disk or in memory, a store
            of another run, an unreachable scheduler.
    """
    robot = cached_robot(robot_name)
    n_workers = workers or os.cpu_count() or 1
    chunk = chunk or default_chunk(grid.size)
    out.mkdir(parents=True, exist_ok=True)
    estimate(grid, robot.nq, chunk, n_workers, out)
    spec = store_spec(robot_name, grid, chunk, cable_model, condition, clearance)
    group = open_store(out / STORE_NAME, spec, grid.size, robot.nq)
    total = math.ceil(grid.size / chunk)
    done = set(int(c) for c in group.attrs["done_chunks"])
    todo = [c for c in range(total) if c not in done]
    start_time = time.perf_counter()
    computed = poses = 0
    if todo:
        arrays = {name: group[name] for name in ("poses", "feasible", "margin")}  # opened once
        client = None if in_process else batch.connect(scheduler, n_workers)

        def arguments(index: int) -> tuple[Any, ...]:
            lo = index * chunk
            return robot_name, grid, lo, lo + chunk, cable_model, condition, clearance

        try:
            results = batch.run_chunks(compute_chunk, todo, arguments, client=client,
                                       workers=n_workers, name="workspace")  # fmt: skip
            for index, (lo, feasible, margin) in results:
                hi = lo + len(margin)
                arrays["poses"][lo:hi] = grid.poses(lo, hi)
                arrays["feasible"][lo:hi] = feasible
                arrays["margin"][lo:hi] = margin
                done.add(index)
                group.attrs["done_chunks"] = sorted(done)  # after the data: a chunk is whole
                computed += 1
                poses += hi - lo
                if progress is not None:
                    elapsed = time.perf_counter() - start_time
                    progress(batch.Progress(len(done), total, computed, poses, elapsed))
                if on_chunk is not None:
                    on_chunk(index)
        finally:
            if client is not None:
                batch.close(client, scheduler)
    seconds = time.perf_counter() - start_time
    return RunStats(total, computed, poses / seconds if seconds > 0 else 0.0, seconds)
