"""The summary of a workspace run, read back from its store a block at a time."""

from __future__ import annotations

import math
from typing import Any

from cablekit.control.workspace_study.grid import Grid
from cablekit.control.workspace_study.run import RunStats
from cablekit.control.workspace_study.store import read_block

__all__ = ["summarize"]


def summarize(group: Any, grid: Grid, step: float, stats: RunStats) -> dict[str, Any]:
    """Fraction feasible, volume [m^3], margin statistics [N] of a run's store (JSON values).

    The store is read a block at a time (:func:`~cablekit.control.workspace_study.read_block`),
    so the memory stays bounded for any grid.

    Args:
        group: The run's Zarr group (:func:`~cablekit.control.workspace_study.open_store`).
        grid: The run's grid.
        step: The grid step [m] (the volume of a pose is ``step**3``).
        stats: What the run did (:func:`~cablekit.control.workspace_study.run_workspace`).

    Returns:
        ``robot``, ``cable_model``, ``condition``, ``poses``, ``grid_shape_zyx``,
        ``step_m``, ``fraction_feasible``, ``volume_m3``, ``margin_N``
        (``computed``, ``min``, ``max``, ``mean``, ``mean_feasible``; ``None``
        where nothing was computed) and the run's ``chunks``,
        ``chunks_computed_this_run``, ``poses_per_second``, ``seconds``.
    """
    import numpy as np

    block = read_block(group)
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
