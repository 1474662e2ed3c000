"""``cablekit workspace``: a robot's workspace over a position grid, on Dask.

The grid (``--box`` x ``--step`` at one orientation) is split into chunks of
``--chunk`` poses; each chunk is one Dask task that evaluates
:func:`cablekit.control.workspace.evaluate` on its poses. By default the
tasks run on an embedded ``dask.distributed`` LocalCluster (worker processes,
one thread each, BLAS pinned to one thread inside every task); with
``--scheduler tcp://HOST:PORT`` on an existing cluster. The client writes
every finished chunk to ``DIR/workspace.zarr`` (arrays ``poses``,
``feasible``, ``margin``) and then adds it to the ``done_chunks`` attribute,
so a killed run started again computes only the chunks that are missing.
At the end: ``workspace_summary.json`` and slice plots ``workspace_z*.png``;
with ``--cloud`` also ``workspace_cloud.html``, a meshcat point cloud of the
poses coloured by margin (every k-th pose above :data:`MAX_CLOUD_POINTS`).
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import os
import shutil
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

from cablekit.commands import load_robot_arg
from cablekit.errors import CablekitError

if TYPE_CHECKING:
    import numpy as np

    from cablekit.robots import CableRobot

__all__ = [
    "Grid",
    "compute_chunk",
    "default_chunk",
    "draw_slice",
    "register",
    "run_workspace",
    "write_cloud",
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
#: Bytes of the store per pose and per nq (poses, float64) plus feasible and margin.
STORE_BYTES_PER_POSE = 8 + 1
#: Working memory of ``evaluate`` per pose of a chunk, measured for cogiro8 [bytes].
TASK_BYTES_PER_POSE = 2_000
#: Largest grid the command plans [poses].
MAX_POSES = 10**10
#: Seconds to wait for a scheduler given with ``--scheduler``.
CONNECT_TIMEOUT = 5.0
#: glibc mmap and trim thresholds a Dask worker runs its tasks with [bytes] (see ``_keep_heap``).
HEAP_THRESHOLD = 64 * 2**20
#: Most poses the summary and the cloud read from the store per call (see ``_read_block``) [-].
READ_BLOCK = 2**20
#: Dask settings of the embedded cluster, which has no dashboard to show what they
#: measure: the event-loop watchdog ticks at 1 Hz instead of 50 Hz, memory is polled at
#: 1 Hz instead of 10 Hz and the system monitor at 0.5 Hz instead of 2 Hz, and the
#: workers' 100 Hz stack profiler is off (an idle 2-worker cluster's client process:
#: 26-32 -> 7-8 ms of CPU per second, which it would take from the workers' cores).
QUIET_CLUSTER = {
    "distributed.admin.tick.interval": "1s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.worker.profile.enabled": False,
}
#: z levels drawn as slice plots (bottom, middle, top) [-].
SLICES = 3
#: Most points of a meshcat cloud; a larger grid is drawn every k-th pose [-].
MAX_CLOUD_POINTS = 200_000
#: Colour of a pose whose margin was not computed (NaN), RGB in 0..1.
NOT_COMPUTED_COLOR = (0.6, 0.6, 0.6)


class Grid(NamedTuple):
    """A position grid at one orientation, flattened with x fastest and z slowest.

    Attributes:
        axes: The x, y, z values [m].
        base: The configuration every pose starts from (its orientation) [m, rad].
        columns: Indices of the x, y, z joints in q.
    """

    axes: tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]
    base: tuple[float, ...]
    columns: tuple[int, int, int]

    @property
    def shape(self) -> tuple[int, int, int]:
        """Points along z, y, x."""
        return len(self.axes[2]), len(self.axes[1]), len(self.axes[0])

    @property
    def size(self) -> int:
        """Number of poses."""
        nz, ny, nx = self.shape
        return nz * ny * nx

    def poses(self, start: int, stop: int) -> np.ndarray:
        """Configurations ``(stop - start, nq)`` of the flat indices ``start:stop``."""
        import numpy as np

        nz, ny, nx = self.shape
        k = np.arange(start, min(stop, self.size))
        q = np.tile(np.array(self.base), (len(k), 1))
        q[:, self.columns[0]] = np.array(self.axes[0])[k % nx]
        q[:, self.columns[1]] = np.array(self.axes[1])[(k // nx) % ny]
        q[:, self.columns[2]] = np.array(self.axes[2])[k // (nx * ny)]
        return q


def _axis(name: str, lo: float, hi: float, step: float) -> tuple[float, ...]:
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi < lo:
        raise CablekitError(
            f"--box {name}: {lo!r} .. {hi!r} is empty or not finite; valid: finite, "
            f"{name}0 <= {name}1 [m]"
        )
    count = int(math.floor((hi - lo) / step + 1e-9)) + 1
    if count > MAX_POSES:
        raise CablekitError(f"--box {name} / --step: {count} points; valid: <= {MAX_POSES}")
    return tuple(lo + step * i for i in range(count))


def plan_grid(robot: CableRobot, box: list[float], step: float, rpy: list[float] | None) -> Grid:
    """The grid of ``--box X0 X1 Y0 Y1 Z0 Z1 --step S [--rpy R P Y]``.

    Raises:
        CablekitError: An empty box, a step <= 0 or not finite, a robot
            without x, y, z (and roll, pitch, yaw for ``--rpy``) joints.
    """
    if not (math.isfinite(step) and step > 0):
        raise CablekitError(f"--step {step!r} is not valid; valid: a finite step > 0 [m]")
    names = robot.joint_names
    missing = [j for j in ("x", "y", "z") if j not in names]
    if missing:
        raise CablekitError(
            f"{robot.name}: a workspace grid needs joints x, y, z; it has {', '.join(names)}"
        )
    counts = 1
    for i, axis in enumerate("xyz"):
        lo, hi = box[2 * i], box[2 * i + 1]
        if not (math.isfinite(lo) and math.isfinite(hi)) or hi < lo:
            raise CablekitError(
                f"--box {axis}: {lo!r} .. {hi!r} is empty or not finite; valid: finite, "
                f"{axis.upper()}0 <= {axis.upper()}1 [m]"
            )
        counts *= int(math.floor((hi - lo) / step + 1e-9)) + 1
    if counts > MAX_POSES:
        raise CablekitError(
            f"--box / --step give {counts:.3g} poses; valid: at most {MAX_POSES:.0e} "
            "(a larger --step or a smaller box)"
        )
    axes = tuple(_axis(a, box[2 * i], box[2 * i + 1], step) for i, a in enumerate("xyz"))
    base = [float(v) for v in robot.neutral()]
    if rpy is not None:
        angles = dict(zip(("roll", "pitch", "yaw"), rpy))
        absent = [a for a in angles if a not in names]
        if absent:
            raise CablekitError(
                f"{robot.name}: --rpy needs joints roll, pitch, yaw; it has {', '.join(names)}"
            )
        if not all(math.isfinite(v) for v in rpy):
            raise CablekitError(f"--rpy {rpy!r} is not valid; valid: finite angles [rad]")
        for joint, value in angles.items():
            base[names.index(joint)] = float(value)
    columns = (names.index("x"), names.index("y"), names.index("z"))
    return Grid(axes, tuple(base), columns)  # type: ignore[arg-type]


# -- the task ------------------------------------------------------------------------


def default_chunk(size: int) -> int:
    """Poses per task without ``--chunk``: the grid in at least :data:`DEFAULT_TASKS` tasks.

    At least :data:`MIN_DEFAULT_CHUNK` and at most :data:`DEFAULT_CHUNK` poses; it
    depends on the grid alone, so a run resumed with another ``--workers`` finds
    the same chunks.
    """
    return min(DEFAULT_CHUNK, max(MIN_DEFAULT_CHUNK, math.ceil(size / DEFAULT_TASKS)))


@functools.lru_cache(maxsize=4)
def _robot(name: str) -> CableRobot:
    """The robot of a task, loaded once per worker process and name."""
    return load_robot_arg(name)


@functools.cache
def _keep_heap() -> bool:
    """In a Dask worker process, once: glibc keeps freed memory up to :data:`HEAP_THRESHOLD`.

    A chunk's numpy temporaries (tens of MB) are freed and allocated again
    every few ms. With glibc's default trim threshold, or the 64 KiB the Dask
    nanny sets, every free returned them to the OS and the next allocation
    page-faulted them in again: a 1-worker 9.6e5-pose run spent 5.4 s of its
    24 s in the kernel (0.3 s with both thresholds at 64 MiB; a worker holds
    one chunk's memory either way). ``mallopt`` rather than the environment,
    so the workers of a cluster given with ``--scheduler`` get it too.

    Returns whether it was applied: False outside a Dask worker (a caller's
    own process is left alone) or without glibc.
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


def compute_chunk(
    robot_name: str,
    grid: Grid,
    start: int,
    stop: int,
    cable_model: str,
    condition: str,
    clearance: float | None = None,
) -> tuple[int, np.ndarray, np.ndarray]:
    """One task: verdicts and margins of the grid's poses ``start:stop`` (BLAS on one thread).

    With a ``clearance`` [m] a pose whose cables come closer than it, or pass
    through the platform, is not feasible (:func:`cablekit.control.interference.interference`).

    Returns ``(start, feasible (k,), margin (k,) [N])``.
    """
    from threadpoolctl import threadpool_limits  # type: ignore[import-untyped]

    from cablekit.control import workspace
    from cablekit.control.interference import interference

    _keep_heap()
    robot = _robot(robot_name)
    poses = grid.poses(start, stop)
    with threadpool_limits(limits=1):
        res = workspace.evaluate(robot, poses, cable_model=cable_model, condition=condition)
        feasible = res.feasible
        if clearance is not None:
            feasible = feasible & interference(robot, poses, clearance).clear
    return start, feasible, res.margin


# -- the store ------------------------------------------------------------------------


def _estimate(grid: Grid, nq: int, chunk: int, workers: int, out: Path) -> dict[str, float]:
    """Disk and memory a run needs; refuse one that does not fit (before any work)."""
    import psutil  # type: ignore[import-untyped]

    disk = grid.size * (8 * nq + STORE_BYTES_PER_POSE)
    nz, ny, nx = grid.shape
    task_memory = chunk * TASK_BYTES_PER_POSE
    client_memory = 2 * workers * chunk * (8 * nq + 9) + 4 * nx * ny * 8
    free_disk = shutil.disk_usage(out if out.exists() else out.parent).free
    available = psutil.virtual_memory().available
    if disk > free_disk:
        raise CablekitError(
            f"the grid of {grid.size:.3g} poses needs up to {disk / 1e9:.3g} GB in "
            f"workspace.zarr; {out} has {free_disk / 1e9:.3g} GB free (valid: a larger --step "
            "or a smaller --box)"
        )
    if task_memory * workers + client_memory > available:
        raise CablekitError(
            f"--chunk {chunk} with {workers} workers needs about "
            f"{(task_memory * workers + client_memory) / 1e9:.3g} GB of memory; "
            f"{available / 1e9:.3g} GB are available (valid: a smaller --chunk or fewer workers)"
        )
    return {"disk": disk, "task_memory": task_memory, "client_memory": client_memory}


def _spec(
    robot_name: str,
    grid: Grid,
    chunk: int,
    model: str,
    condition: str,
    clearance: float | None = None,
) -> dict[str, Any]:
    extra = {} if clearance is None else {"clearance": clearance}
    return extra | {
        "robot": robot_name,
        "axes": [list(a) for a in grid.axes],
        "base": list(grid.base),
        "columns": list(grid.columns),
        "chunk": chunk,
        "cable_model": model,
        "condition": condition,
    }


def _open_store(path: Path, spec: dict[str, Any], size: int, nq: int) -> Any:
    """The run's Zarr group: new, or the same grid's to resume (another grid's is refused)."""
    import numpy as np
    import zarr

    if path.exists():
        try:
            group = zarr.open_group(str(path), mode="r+")
            old = group.attrs.get("spec")
        except Exception:  # not a store zarr can read
            old = None
        if old != spec:
            raise CablekitError(
                f"{path} holds another run (a different robot, grid, chunk size or model); "
                "give another --out or delete it"
            )
        return group
    chunk = spec["chunk"]
    group = zarr.open_group(str(path), mode="w")
    create = getattr(group, "create_array", None) or group.create_dataset  # zarr 3 or 2.18
    create("poses", shape=(size, nq), chunks=(chunk, nq), dtype="f8")
    create("feasible", shape=(size,), chunks=(chunk,), dtype="bool")
    create("margin", shape=(size,), chunks=(chunk,), dtype="f8", fill_value=np.nan)
    group.attrs["spec"] = spec
    group.attrs["done_chunks"] = []
    return group


# -- the run --------------------------------------------------------------------------


class RunStats(NamedTuple):
    """What one run did (the summary's counts)."""

    chunks: int
    computed: int
    poses_per_second: float
    seconds: float


def _client(scheduler: str | None, workers: int) -> Any:
    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            return Client(scheduler, timeout=f"{CONNECT_TIMEOUT}s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise CablekitError(
                f"cannot reach the Dask scheduler at {scheduler} within {CONNECT_TIMEOUT:g} s "
                f"({type(exc).__name__}: {exc}); valid: the address of a running scheduler, "
                "tcp://HOST:PORT"
            ) from None
    from cablekit.commands.worker_exit import FreezeAtTeardown

    with dask.config.set(QUIET_CLUSTER):  # read when the scheduler, nannies, workers start
        cluster = LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
        )
        client = Client(cluster)
    client.register_plugin(FreezeAtTeardown())
    return client


def _progress(done: int, total: int, computed: int, poses: int, start: float, tty: bool) -> None:
    """One progress line: chunks stored of all, this run's poses/s, the time left [s]."""
    elapsed = time.perf_counter() - start
    rate = poses / elapsed if elapsed > 0 else 0.0
    eta = (total - done) * elapsed / computed
    line = f"chunks {done}/{total}  {rate:.3g} poses/s  ETA {eta:.0f} s"
    print(("\r" + line) if tty else line, end="" if tty else "\n", file=sys.stderr, flush=True)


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
) -> RunStats:
    """Compute the missing chunks of a grid into ``out/workspace.zarr`` (resumable).

    ``chunk`` is the poses per task and per chunk of the store (default
    :func:`default_chunk`). ``on_chunk`` is called with each chunk's index once it
    is stored; with a ``clearance`` [m], cable interference makes a pose infeasible
    (:func:`compute_chunk`).

    Raises:
        CablekitError: A grid that does not fit on disk or in memory, a store
            of another run, an unreachable scheduler.
    """
    robot = _robot(robot_name)
    n_workers = workers or os.cpu_count() or 1
    chunk = chunk or default_chunk(grid.size)
    out.mkdir(parents=True, exist_ok=True)
    _estimate(grid, robot.nq, chunk, n_workers, out)
    spec = _spec(robot_name, grid, chunk, cable_model, condition, clearance)
    group = _open_store(out / "workspace.zarr", spec, grid.size, robot.nq)
    total = math.ceil(grid.size / chunk)
    done = set(int(c) for c in group.attrs["done_chunks"])
    todo = [c for c in range(total) if c not in done]
    start_time = time.perf_counter()
    tty = sys.stderr.isatty()
    computed = poses = 0
    if todo:
        arrays = {name: group[name] for name in ("poses", "feasible", "margin")}  # opened once
        client = _client(scheduler, n_workers)
        try:
            for index, feasible, margin in _results(client, robot_name, grid, todo, chunk,
                                                    cable_model, condition, n_workers,
                                                    clearance):  # fmt: skip
                lo = index * chunk
                hi = lo + len(margin)
                arrays["poses"][lo:hi] = grid.poses(lo, hi)
                arrays["feasible"][lo:hi] = feasible
                arrays["margin"][lo:hi] = margin
                done.add(index)
                group.attrs["done_chunks"] = sorted(done)  # after the data: a chunk is whole
                computed += 1
                poses += hi - lo
                _progress(len(done), total, computed, poses, start_time, tty)
                if on_chunk is not None:
                    on_chunk(index)
        finally:
            _close(client, scheduler)
            if tty:
                print(file=sys.stderr)
    seconds = time.perf_counter() - start_time
    return RunStats(total, computed, poses / seconds if seconds > 0 else 0.0, seconds)


def _close(client: Any, scheduler: str | None) -> None:
    """Close the client, and the embedded cluster (not a cluster given with --scheduler)."""
    cluster = getattr(client, "cluster", None)
    client.close()
    if scheduler is None and cluster is not None:
        cluster.close()


def _results(
    client: Any,
    robot_name: str,
    grid: Grid,
    todo: list[int],
    chunk: int,
    cable_model: str,
    condition: str,
    workers: int,
    clearance: float | None = None,
) -> Iterator[tuple[int, np.ndarray, np.ndarray]]:
    """Results of the chunks ``todo`` as they finish, at most 2 per worker in flight."""
    from distributed import as_completed

    pending = iter(todo)
    queue = as_completed()

    def submit() -> bool:
        index = next(pending, None)
        if index is None:
            return False
        queue.add(
            client.submit(
                compute_chunk,
                robot_name,
                grid,
                index * chunk,
                (index + 1) * chunk,
                cable_model,
                condition,
                clearance,
                pure=False,
                key=f"workspace-chunk-{index}-{time.time()}",
            )  # fmt: skip
        )
        return True

    for _ in range(2 * workers):
        if not submit():
            break
    for future in queue:
        start, feasible, margin = future.result()
        future.release()
        submit()
        yield start // chunk, feasible, margin


# -- outputs ------------------------------------------------------------------------------


def _read_block(group: Any) -> int:
    """Poses per read of the store: the largest multiple of its chunk up to :data:`READ_BLOCK`."""
    chunk = int(group.attrs["spec"]["chunk"])
    return chunk * max(1, READ_BLOCK // chunk)


def summarize(group: Any, grid: Grid, step: float, stats: RunStats) -> dict[str, Any]:
    """Fraction feasible, volume [m^3], margin statistics, read back a block of chunks at a time.

    A block is the largest multiple of the chunk size up to :data:`READ_BLOCK`
    poses (at least one chunk): the memory stays bounded, and zarr decodes a
    block's chunks in one call (3x faster than chunk by chunk for 9.6e5 poses).
    """
    import numpy as np

    block = _read_block(group)
    feasible_array, margin_array = group["feasible"], group["margin"]
    count = feasible = computed = 0
    total = total_feasible = 0.0
    lo, hi = math.inf, -math.inf
    for start in range(0, grid.size, block):
        f = np.asarray(feasible_array[start : start + block])
        m = np.asarray(margin_array[start : start + block])
        count += len(f)
        feasible += int(f.sum())
        ok = np.isfinite(m)
        computed += int(ok.sum())
        if ok.any():
            total += float(m[ok].sum())
            total_feasible += float(m[f & ok].sum())
            lo, hi = min(lo, float(m[ok].min())), max(hi, float(m[ok].max()))
    spec = group.attrs["spec"]
    return {
        "robot": spec["robot"],
        "cable_model": spec["cable_model"],
        "condition": spec["condition"],
        "poses": count,
        "grid_shape_zyx": list(grid.shape),
        "step_m": step,
        "fraction_feasible": feasible / count if count else 0.0,
        "volume_m3": feasible * step**3,
        "margin_N": {
            "computed": computed,
            "min": lo if computed else None,
            "max": hi if computed else None,
            "mean": total / computed if computed else None,
            "mean_feasible": total_feasible / feasible if feasible else None,
        },
        "chunks": stats.chunks,
        "chunks_computed_this_run": stats.computed,
        "poses_per_second": stats.poses_per_second,
        "seconds": stats.seconds,
    }


def draw_slice(ax: Any, x: np.ndarray, y: np.ndarray, margin: np.ndarray, title: str) -> Any:
    """Margin contours of one z slice on ``ax``: ``margin`` ``(len(y), len(x))`` [N].

    Filled contours (NaN left blank), the margin-0 line in black; a grid
    with a single row or column is drawn as coloured points. Returns the
    mappable for a colour bar (``None`` when nothing was computed).
    """
    import numpy as np

    ny, nx = margin.shape
    filled = None
    if nx > 1 and ny > 1 and np.isfinite(margin).any():
        filled = ax.contourf(x, y, np.ma.masked_invalid(margin), levels=20)  # NaN: blank
        if np.nanmin(margin) < 0 < np.nanmax(margin):
            ax.contour(x, y, margin, levels=[0.0], colors="k", linewidths=1.5)
    else:
        filled = ax.scatter(np.repeat(x[None], ny, 0), np.repeat(y[:, None], nx, 1), c=margin)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title)
    ax.set_aspect("equal")
    return filled


def plot_slices(group: Any, grid: Grid, out: Path) -> list[Path]:
    """Margin contours at up to :data:`SLICES` z levels, ``workspace_z<k>.png``."""
    import numpy as np

    from cablekit.io import new_figure, save_figure

    nz, ny, nx = grid.shape
    levels = sorted({0, nz // 2, nz - 1})[:SLICES]
    paths = []
    x, y = np.array(grid.axes[0]), np.array(grid.axes[1])
    for k in levels:
        start = k * nx * ny
        margin = np.asarray(group["margin"][start : start + nx * ny]).reshape(ny, nx)
        fig = new_figure(figsize=(6, 5))
        ax = fig.add_subplot()
        title = f"z = {grid.axes[2][k]:.3g} m (black: margin 0; blank: not computed)"
        filled = draw_slice(ax, x, y, margin, title)
        if filled is not None:
            fig.colorbar(filled, ax=ax, label="capacity margin [N]")
        paths.append(save_figure(fig, out / f"workspace_z{k}.png", dpi=80))
    return paths


def write_cloud(
    path: Path,
    robot: CableRobot,
    q: np.ndarray,
    points: np.ndarray,
    margin: np.ndarray,
    *,
    title: str,
    note: str = "",
) -> Path:
    """A static meshcat page: ``robot`` at ``q`` and one point per row of ``points``.

    ``points`` ``(n, 3)`` [m] are coloured by ``margin`` ``(n,)`` [N] on the
    tension scale of :mod:`cablekit.viz.colors` (viridis from 0 to the round
    ceiling of the largest margin; negative, i.e. outside: red; NaN, not
    computed: grey). The point size is a third of the smallest spacing of
    the points along any axis, so a grid reads as a solid.
    """
    import meshcat.geometry as mg
    import numpy as np

    from cablekit.viz import TensionColorScale

    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    values = np.asarray(margin, dtype=float).reshape(-1)
    scale = TensionColorScale.for_tensions(values[np.isfinite(values)])
    rgb = scale.rgb(values)
    rgb[~np.isfinite(values)] = NOT_COMPUTED_COLOR
    gaps = [np.diff(np.unique(pts[:, k])) for k in range(3)]
    spacing = min((float(g.min()) for g in gaps if g.size), default=0.1)
    legend = (
        "<div>capacity margin [N] (viridis, linear; red: outside, margin &lt; 0; grey: not "
        f'computed)</div><div class="ck-bar" style="background: {scale.css_gradient()}">'
        f'</div><div class="ck-ends"><span>{scale.low:g}</span><span>'
        f"{0.5 * (scale.low + scale.high):g}</span><span>{scale.high:g}</span></div>"
        f"<div>{len(pts)} poses{'; ' + note if note else ''}</div>"
    )
    viewer = _cloud_viewer_class()(legend, title=title)
    with viewer:
        viewer.show(robot, q)
        cloud = mg.PointCloud(
            pts.T.astype(np.float32), rgb.T.astype(np.float32), size=spacing / 3.0
        )
        viewer.vis["workspace/cloud"].set_object(cloud)
        geo = robot.platform_geometry(np.asarray(q, dtype=float)[None], jacobian=False)
        viewer.frame(around=np.vstack([pts.min(0), pts.max(0), geo.anchor.reshape(-1, 3)]))
        return viewer.save_html(path)


@functools.cache
def _cloud_viewer_class() -> Any:
    """A MeshcatViewer whose legend adds the cloud's margin scale.

    Made on first use: the viewer imports meshcat, which ``cablekit --help``
    does not need.
    """
    from cablekit.viz import MeshcatViewer

    class CloudViewer(MeshcatViewer):
        """A meshcat viewer whose legend also shows the cloud's margin scale."""

        def __init__(self, cloud_legend: str, *, title: str) -> None:
            super().__init__(title=title)
            self.cloud_legend = cloud_legend

        def legend_html(self) -> str:
            return super().legend_html() + self.cloud_legend

    return CloudViewer


def cloud_from_store(group: Any, grid: Grid, robot: CableRobot, path: Path) -> tuple[Path, int]:
    """``workspace_cloud.html`` from a store: every k-th pose when above the point limit.

    Returns the page and the stride k (1: every pose).
    """
    import numpy as np

    stride = max(1, math.ceil(grid.size / MAX_CLOUD_POINTS))
    block = _read_block(group)
    poses_array, margin_array = group["poses"], group["margin"]
    points, margins = [], []
    for start in range(0, grid.size, block):
        first = (-start) % stride  # the next multiple of the stride in this block
        rows = slice(start + first, min(start + block, grid.size), stride)
        points.append(np.asarray(poses_array[rows])[:, list(grid.columns)])
        margins.append(np.asarray(margin_array[rows]))
    pts, margin = np.vstack(points), np.concatenate(margins)
    spec = group.attrs["spec"]
    note = (
        f"every {stride}-th of {grid.size} poses (above {MAX_CLOUD_POINTS} points)"
        if stride > 1
        else ""
    )
    page = write_cloud(
        path, robot, np.array(grid.base), pts, margin,
        title=f"{robot.name}: {spec['condition']} workspace, {spec['cable_model']} cables",
        note=note,
    )  # fmt: skip
    return page, stride


def _run(args: argparse.Namespace) -> int:
    import zarr

    from cablekit.io import write_text

    if args.chunk is not None and args.chunk < 1:
        raise CablekitError(f"--chunk {args.chunk} is not valid; valid: >= 1 poses")
    if args.workers is not None and args.workers < 1:
        raise CablekitError(f"--workers {args.workers} is not valid; valid: >= 1")
    if args.clearance is not None and not (math.isfinite(args.clearance) and args.clearance >= 0):
        raise CablekitError(f"--clearance {args.clearance} is not valid; valid: >= 0 m")
    robot = _robot(args.robot)
    grid = plan_grid(robot, args.box, args.step, args.rpy)
    out = Path(args.out)
    stats = run_workspace(
        args.robot, grid, out, chunk=args.chunk, cable_model=args.cable_model,
        condition=args.condition, scheduler=args.scheduler, workers=args.workers,
        clearance=args.clearance,
    )  # fmt: skip
    group = zarr.open_group(str(out / "workspace.zarr"), mode="r")
    summary = summarize(group, grid, args.step, stats)
    write_text(out / "workspace_summary.json", json.dumps(summary, indent=2) + "\n")
    plots = plot_slices(group, grid, out)
    if args.cloud:
        page, stride = cloud_from_store(group, grid, robot, out / "workspace_cloud.html")
        plots.append(page)
        if stride > 1:
            print(
                f"workspace_cloud.html: every {stride}-th pose of {grid.size} "
                f"(at most {MAX_CLOUD_POINTS} points)",
                flush=True,
            )
    print(
        f"{robot.name} {args.cable_model} {args.condition}: {summary['poses']} poses, "
        f"{100 * summary['fraction_feasible']:.1f} % feasible, volume "
        f"{summary['volume_m3']:.4g} m^3; computed {stats.computed} of {stats.chunks} chunks "
        f"in {stats.seconds:.1f} s ({stats.poses_per_second:.3g} poses/s)\n"
        f"wrote {out / 'workspace.zarr'}, {out / 'workspace_summary.json'}, "
        f"{', '.join(p.name for p in plots)}",
        flush=True,
    )
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``workspace`` to the command line."""
    parser = subparsers.add_parser(
        "workspace",
        help="wrench-feasible / closure workspace over a position grid, on Dask",
        description="Evaluate the workspace condition and capacity margin of a platform "
        "robot over a position grid at one orientation. The grid is split into chunks, one "
        "Dask task each, on an embedded local cluster or --scheduler; results go to "
        "DIR/workspace.zarr chunk by chunk (a killed run resumes with the missing chunks), "
        "with workspace_summary.json and slice plots workspace_z*.png.",
    )
    parser.add_argument("robot", metavar="ROBOT", help="cdpr6, cogiro8 or a robot spec file")
    parser.add_argument(
        "--box", nargs=6, type=float, required=True,
        metavar=("X0", "X1", "Y0", "Y1", "Z0", "Z1"), help="position box [m]",
    )  # fmt: skip
    parser.add_argument("--step", type=float, required=True, metavar="S", help="grid step [m]")
    parser.add_argument(
        "--rpy", nargs=3, type=float, metavar=("R", "P", "Y"),
        help="orientation: roll, pitch, yaw [rad] (default: the robot's rest orientation)",
    )  # fmt: skip
    parser.add_argument(
        "--cable-model", choices=("straight", "catenary"), default="straight",
        help="cable model (default straight)",
    )  # fmt: skip
    parser.add_argument(
        "--condition", choices=("feasible", "closure"), default="feasible",
        help="wrench-feasible under gravity (default) or wrench closure",
    )  # fmt: skip
    parser.add_argument(
        "--clearance", type=float, metavar="D",
        help="also require every two cables D m apart and none through the platform "
        "(straight chords; default: no interference check)",
    )  # fmt: skip
    parser.add_argument("--out", required=True, metavar="DIR", help="output folder")
    parser.add_argument(
        "--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, tcp://HOST:PORT"
    )
    parser.add_argument(
        "--workers", type=int, metavar="N", help="local worker processes (default: cores)"
    )
    parser.add_argument(
        "--chunk", type=int, metavar="N",
        help=f"poses per task (default: the grid in at least {DEFAULT_TASKS} tasks of "
        f"{MIN_DEFAULT_CHUNK}-{DEFAULT_CHUNK} poses)",
    )  # fmt: skip
    parser.add_argument(
        "--cloud", action="store_true",
        help="also write DIR/workspace_cloud.html: a meshcat point cloud coloured by margin "
        f"(every k-th pose above {MAX_CLOUD_POINTS} points)",
    )  # fmt: skip
    parser.set_defaults(run=_run)
