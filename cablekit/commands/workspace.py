"""``cablekit workspace``: a robot's workspace over a position grid, on Dask.

The command parses its options and calls the library: the grid
(:func:`cablekit.control.workspace_study.plan_grid`), the resumable chunked
run into ``DIR/workspace.zarr``
(:func:`~cablekit.control.workspace_study.run_workspace`, on an embedded
local cluster or ``--scheduler``), the summary
(:func:`~cablekit.control.workspace_study.summarize`) written to
``workspace_summary.json``, and the pictures of :mod:`cablekit.viz.workspace`:
slice plots ``workspace_z*.png`` and, with ``--cloud``, ``workspace_cloud.html``.
Nothing here imports Pinocchio or Dask before the command runs.
"""

from __future__ import annotations

import argparse
import json
import math
import warnings
from pathlib import Path
from typing import Any

from cablekit.errors import CablekitError

__all__ = ["register"]

#: ``DEFAULT_TASKS``, ``MIN_DEFAULT_CHUNK`` and ``DEFAULT_CHUNK`` of
#: :mod:`cablekit.control.workspace_study.run`, for the help text, which must not import
#: Pinocchio (cablekit.control does); a test checks they agree.
_CHUNK_DEFAULTS = (24, 5_000, 40_000)
#: :data:`cablekit.viz.workspace.MAX_CLOUD_POINTS`, for the help text (a test checks it).
_MAX_CLOUD_POINTS = 200_000

#: Names this module had before the engine moved to the library: name -> new home.
_MOVED = {
    **dict.fromkeys(("Grid", "plan_grid", "MAX_POSES"), "cablekit.control.workspace_study.grid"),
    **dict.fromkeys(
        (
            "RunStats",
            "compute_chunk",
            "default_chunk",
            "run_workspace",
            "DEFAULT_CHUNK",
            "MIN_DEFAULT_CHUNK",
            "DEFAULT_TASKS",
        ),
        "cablekit.control.workspace_study.run",
    ),  # fmt: skip
    **dict.fromkeys(
        ("STORE_BYTES_PER_POSE", "TASK_BYTES_PER_POSE", "READ_BLOCK"),
        "cablekit.control.workspace_study.store",
    ),
    "summarize": "cablekit.control.workspace_study.summary",
    **dict.fromkeys(("CONNECT_TIMEOUT", "QUIET_CLUSTER"), "cablekit.control.batch.cluster"),
    "HEAP_THRESHOLD": "cablekit.control.batch.heap",
    **dict.fromkeys(
        (
            "draw_slice",
            "plot_slices",
            "write_cloud",
            "cloud_from_store",
            "SLICES",
            "MAX_CLOUD_POINTS",
            "NOT_COMPUTED_COLOR",
        ),
        "cablekit.viz.workspace",
    ),  # fmt: skip
}


def __getattr__(name: str) -> Any:
    """The engine's old names here, with a ``DeprecationWarning`` naming the new home."""
    if name not in _MOVED:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    module = _MOVED[name]
    warnings.warn(
        f"cablekit.commands.workspace.{name} is deprecated; use {module}.{name}",
        DeprecationWarning,
        stacklevel=2,
    )
    return getattr(importlib.import_module(module), name)


def _check(args: argparse.Namespace) -> None:
    """Refuse bad ``--chunk``, ``--workers``, ``--clearance`` before any work."""
    if args.chunk is not None and args.chunk < 1:
        raise CablekitError(f"--chunk {args.chunk} is not valid; valid: >= 1 poses")
    if args.workers is not None and args.workers < 1:
        raise CablekitError(f"--workers {args.workers} is not valid; valid: >= 1")
    if args.clearance is not None and not (math.isfinite(args.clearance) and args.clearance >= 0):
        raise CablekitError(f"--clearance {args.clearance} is not valid; valid: >= 0 m")


def _run(args: argparse.Namespace) -> int:
    import zarr

    from cablekit.control import batch
    from cablekit.control import workspace_study as study
    from cablekit.io import write_text
    from cablekit.viz import workspace as pictures

    _check(args)
    robot = study.cached_robot(args.robot)
    grid = study.plan_grid(robot, args.box, args.step, args.rpy)
    out = Path(args.out)
    line = batch.ProgressLine()
    try:
        stats = study.run_workspace(
            args.robot, grid, out, chunk=args.chunk, cable_model=args.cable_model,
            condition=args.condition, scheduler=args.scheduler, workers=args.workers,
            clearance=args.clearance, progress=line,
        )  # fmt: skip
    finally:
        line.end()
    group = zarr.open_group(str(out / study.STORE_NAME), mode="r")
    summary = study.summarize(group, grid, args.step, stats)
    write_text(out / "workspace_summary.json", json.dumps(summary, indent=2) + "\n")
    plots = pictures.plot_slices(group, grid, out)
    if args.cloud:
        page, stride = pictures.cloud_from_store(group, grid, robot, out / "workspace_cloud.html")
        plots.append(page)
        if stride > 1:
            print(
                f"workspace_cloud.html: every {stride}-th pose of {grid.size} "
                f"(at most {pictures.MAX_CLOUD_POINTS} points)",
                flush=True,
            )
    print(
        f"{robot.name} {args.cable_model} {args.condition}: {summary['poses']} poses, "
        f"{100 * summary['fraction_feasible']:.1f} % feasible, volume "
        f"{summary['volume_m3']:.4g} m^3; computed {stats.computed} of {stats.chunks} chunks "
        f"in {stats.seconds:.1f} s ({stats.poses_per_second:.3g} poses/s)\n"
        f"wrote {out / study.STORE_NAME}, {out / 'workspace_summary.json'}, "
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
    _grid_options(parser)
    _run_options(parser)
    parser.set_defaults(run=_run)


def _grid_options(parser: argparse.ArgumentParser) -> None:
    """The robot, the grid and what is evaluated on it."""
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


def _run_options(parser: argparse.ArgumentParser) -> None:
    """Where the run goes, where it runs and in which pieces."""
    tasks, smallest, largest = _CHUNK_DEFAULTS
    parser.add_argument("--out", required=True, metavar="DIR", help="output folder")
    parser.add_argument(
        "--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, tcp://HOST:PORT"
    )
    parser.add_argument(
        "--workers", type=int, metavar="N", help="local worker processes (default: cores)"
    )
    parser.add_argument(
        "--chunk", type=int, metavar="N",
        help=f"poses per task (default: the grid in at least {tasks} tasks of "
        f"{smallest}-{largest} poses)",
    )  # fmt: skip
    parser.add_argument(
        "--cloud", action="store_true",
        help="also write DIR/workspace_cloud.html: a meshcat point cloud coloured by margin "
        f"(every k-th pose above {_MAX_CLOUD_POINTS} points)",
    )  # fmt: skip
