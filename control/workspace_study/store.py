"""The Zarr store of a workspace run: its arrays, its spec, what a run needs, resume.

``DIR/workspace.zarr`` holds the arrays ``poses`` ``(n, nq)`` [m, rad],
``feasible`` ``(n,)`` and ``margin`` ``(n,)`` [N] (NaN where not computed),
chunked like the run's tasks, and two attributes: ``spec`` (the robot, grid,
chunk size, cable model and condition: a store answers only a run of the same
spec) and ``done_chunks`` (the indices of the chunks stored, written after
their data, so a chunk listed there is whole).
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

from cablekit.control.workspace_study.grid import Grid
from cablekit.errors import CablekitError

__all__ = [
    "READ_BLOCK",
    "STORE_BYTES_PER_POSE",
    "STORE_NAME",
    "TASK_BYTES_PER_POSE",
    "estimate",
    "open_store",
    "read_block",
    "store_spec",
]

#: Folder name of the store inside a run's output folder.
STORE_NAME = "workspace.zarr"
#: Bytes of the store per pose and per nq (poses, float64) plus feasible and margin.
STORE_BYTES_PER_POSE = 8 + 1
#: Working memory of ``evaluate`` per pose of a chunk, measured for cogiro8 [bytes].
TASK_BYTES_PER_POSE = 2_000
#: Most poses a reader of the store reads per call (see :func:`read_block`) [-].
READ_BLOCK = 2**20


def estimate(grid: Grid, nq: int, chunk: int, workers: int, out: Path) -> dict[str, float]:
    """Disk and memory a run needs [bytes]; refuse one that does not fit, before any work.

    Returns:
        ``disk`` (the store), ``task_memory`` (one task's) and ``client_memory``
        (the results in flight and the slices of the plots) [bytes].

    Raises:
        CablekitError: The store would not fit on the disk of ``out``, or the
            tasks of ``workers`` workers and the client not in the available memory.
    """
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
            f"{STORE_NAME}; {out} has {free_disk / 1e9:.3g} GB free (valid: a larger --step "
            "or a smaller --box)"
        )
    if task_memory * workers + client_memory > available:
        raise CablekitError(
            f"--chunk {chunk} with {workers} workers needs about "
            f"{(task_memory * workers + client_memory) / 1e9:.3g} GB of memory; "
            f"{available / 1e9:.3g} GB are available (valid: a smaller --chunk or fewer workers)"
        )
    return {"disk": disk, "task_memory": task_memory, "client_memory": client_memory}


def store_spec(
    robot_name: str,
    grid: Grid,
    chunk: int,
    model: str,
    condition: str,
    clearance: float | None = None,
) -> dict[str, Any]:
    """The ``spec`` attribute of a run's store (JSON values): what makes two runs the same."""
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


def open_store(path: Path, spec: dict[str, Any], size: int, nq: int) -> Any:
    """The run's Zarr group: new, or the same spec's to resume.

    Args:
        path: The store's folder.
        spec: :func:`store_spec` of the run.
        size: Poses of the grid [-].
        nq: Configuration size of the robot [-].

    Raises:
        CablekitError: ``path`` holds a store of another spec, or something
            that is not a store.
    """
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


def read_block(group: Any) -> int:
    """Poses per read of the store: the largest multiple of its chunk up to :data:`READ_BLOCK`.

    At least one chunk: a reader's memory stays bounded, and zarr decodes a
    block's chunks in one call (3x faster than chunk by chunk for 9.6e5 poses).
    """
    chunk = int(group.attrs["spec"]["chunk"])
    return chunk * max(1, READ_BLOCK // chunk)
