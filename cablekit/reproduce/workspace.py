"""Study ``workspace``: how much sagging cables shrink the wrench-feasible workspace.

Each robot's position grid at one orientation is evaluated with
:func:`cablekit.control.workspace.evaluate` (condition ``"feasible"``:
gravity alone, the spec's tension bounds) for straight and for catenary
cables, in-process (no Dask cluster: the grids are coarse, ~2 s in all):

- cogiro8, zero orientation, x -7..7, y -5..5, z 0.5..5 m, step 0.5 m
  (29 x 21 x 10 = 6090 poses);
- cdpr6, the seed's orientation (roll = -pi), x -160..160, y -120..220,
  z 100..200 m, step 10 m (33 x 35 x 11 = 12 705 poses; the seed circle
  is at z = 150 m).

The volume of the feasible set is ``count * step^3`` [m^3]; the shrink is
``1 - V_catenary / V_straight`` (negative if sag enlarged it). The sets are
not nested: a pose can be feasible with sagging cables only (their end
forces turn), so the summary also counts the poses gained and lost.

Files:

- ``workspace_<robot>.csv``: one row per pose, x fastest, z slowest:
  ``x, y, z`` [m]; per model (suffix ``_straight``, ``_catenary``):
  ``feasible`` (1/0), ``margin`` (capacity margin [N, N m]; NaN where not
  computed), ``limiting`` (0-based index of the limiting cable, -1 where not
  computed), ``status`` (:class:`cablekit.control.workspace.Status` code);
- ``workspace_summary.json``: the grids and, per robot and model, the
  fraction feasible, volume [m^3], margin statistics [N] and status counts,
  and the shrink;
- with plots: ``workspace_<robot>.png`` (margin contours at three z
  levels, straight above catenary, black: margin 0) and
  ``workspace_cloud_cogiro8.html`` (meshcat: every cogiro8 grid pose as a
  point coloured by its straight-cable margin; red: outside).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from cablekit.arrays import FloatArray
from cablekit.control import workspace
from cablekit.control.workspace import Status, WorkspaceResult
from cablekit.control.workspace_study import Grid, plan_grid
from cablekit.io import new_figure, save_figure, write_table, write_text
from cablekit.robots import CableRobot, load_robot
from cablekit.viz.workspace import draw_slice, write_cloud

DESCRIPTION = "wrench-feasible workspace, straight vs catenary (cogiro8, cdpr6)"


#: The cable models compared.
MODELS = ("straight", "catenary")


class Case(NamedTuple):
    """One robot's grid: box ``(x0, x1, y0, y1, z0, z1)`` [m], step [m], roll, pitch, yaw [rad]."""

    robot: str
    box: tuple[float, float, float, float, float, float]
    step: float
    rpy: tuple[float, float, float]


#: The grids of the study (module docstring).
CASES = (
    Case("cogiro8", (-7.0, 7.0, -5.0, 5.0, 0.5, 5.0), 0.5, (0.0, 0.0, 0.0)),
    Case("cdpr6", (-160.0, 160.0, -120.0, 220.0, 100.0, 200.0), 10.0, (-math.pi, 0.0, 0.0)),
)


def case_grid(case: Case) -> tuple[CableRobot, Grid]:
    """The robot and its position grid (:func:`~cablekit.control.workspace_study.plan_grid`)."""
    robot = load_robot(case.robot)
    return robot, plan_grid(robot, list(case.box), case.step, list(case.rpy))


def evaluate_case(case: Case) -> tuple[CableRobot, Grid, dict[str, WorkspaceResult]]:
    """Both cable models' :func:`~cablekit.control.workspace.evaluate` on the case's grid."""
    robot, grid = case_grid(case)
    poses = grid.poses(0, grid.size)
    results = {m: workspace.evaluate(robot, poses, cable_model=m) for m in MODELS}
    return robot, grid, results


def model_numbers(res: WorkspaceResult, step: float) -> dict[str, Any]:
    """Fraction feasible, volume [m^3], margin statistics [N] and status counts."""
    margin = res.margin[np.isfinite(res.margin)]
    count = int(res.feasible.sum())
    codes = np.bincount(res.status.astype(int), minlength=len(Status))
    return {
        "feasible": count,
        "fraction_feasible": count / len(res.feasible),
        "volume_m3": count * step**3,
        "margin_N": {
            "computed": len(margin),
            "min": float(margin.min()) if margin.size else None,
            "max": float(margin.max()) if margin.size else None,
            "median_feasible": float(np.median(res.margin[res.feasible])) if count else None,
        },
        "status": {s.name.lower(): int(codes[s]) for s in Status},
    }


def case_numbers(case: Case, grid: Grid, results: dict[str, WorkspaceResult]) -> dict[str, Any]:
    """The summary of one case (the grid, each model, the shrink)."""
    straight, catenary = results["straight"], results["catenary"]
    v_straight = float(straight.feasible.sum())
    shrink = 1.0 - float(catenary.feasible.sum()) / v_straight if v_straight else None
    return {
        "box_m": list(case.box),
        "step_m": case.step,
        "rpy_rad": list(case.rpy),
        "grid_shape_zyx": list(grid.shape),
        "poses": grid.size,
        **{model: model_numbers(res, case.step) for model, res in results.items()},
        "volume_shrink": shrink,
        "gained_with_sag": int((catenary.feasible & ~straight.feasible).sum()),
        "lost_with_sag": int((straight.feasible & ~catenary.feasible).sum()),
    }


def _table(grid: Grid, results: dict[str, WorkspaceResult]) -> tuple[list[str], FloatArray]:
    poses = grid.poses(0, grid.size)
    columns, data = ["x", "y", "z"], [poses[:, list(grid.columns)]]
    for model, res in results.items():
        columns += [f"{c}_{model}" for c in ("feasible", "margin", "limiting", "status")]
        data.append(np.column_stack([res.feasible, res.margin, res.limiting_cable, res.status]))
    return columns, np.hstack(data)


def _plot(path: Path, robot: CableRobot, grid: Grid, results: dict[str, WorkspaceResult]) -> None:
    nz, ny, nx = grid.shape
    levels = sorted({0, nz // 2, nz - 1})
    x, y = np.array(grid.axes[0]), np.array(grid.axes[1])
    fig = new_figure(figsize=(4.2 * len(levels), 3.8 * len(results)))
    axes = fig.subplots(len(results), len(levels), squeeze=False)
    for row, (model, res) in enumerate(results.items()):
        for col, k in enumerate(levels):
            margin = res.margin[k * nx * ny : (k + 1) * nx * ny].reshape(ny, nx)
            inside = res.feasible[k * nx * ny : (k + 1) * nx * ny].mean()
            title = f"{model}, z = {grid.axes[2][k]:.3g} m: {100 * inside:.0f} %"
            filled = draw_slice(axes[row, col], x, y, margin, title)
            if filled is not None:
                fig.colorbar(filled, ax=axes[row, col], label="capacity margin [N]")
    fig.suptitle(
        f"{robot.name}: capacity margin (black: 0; blank: not computed; %: share feasible)"
    )
    fig.tight_layout()
    save_figure(fig, path, dpi=80)


def run(out: Path, plots: bool = True) -> str:
    """Run the study into ``out``; return its summary."""
    out = Path(out)
    numbers: dict[str, Any] = {}
    lines = []
    for case in CASES:
        robot, grid, results = evaluate_case(case)
        numbers[case.robot] = summary = case_numbers(case, grid, results)
        columns, table = _table(grid, results)
        write_table(out / f"workspace_{case.robot}.csv", columns, table)
        nz, ny, nx = grid.shape
        lines.append(
            f"{case.robot}: {nx} x {ny} x {nz} = {grid.size} poses, step {case.step:g} m, "
            f"rpy {tuple(round(a, 4) for a in case.rpy)} rad"
        )
        for model in MODELS:
            m = summary[model]
            lines.append(
                f"  {model:9s} {100 * m['fraction_feasible']:5.1f} % feasible, volume "
                f"{m['volume_m3']:.4g} m^3, margin max {m['margin_N']['max']:.4g} N"
            )
        shrink = summary["volume_shrink"]
        lines.append(
            "  sag shrinks the feasible volume by "
            + ("n/a (none feasible)" if shrink is None else f"{100 * shrink:.2f} %")
            + f" ({summary['lost_with_sag']} poses lost, {summary['gained_with_sag']} gained)"
        )
        if plots:
            _plot(out / f"workspace_{case.robot}.png", robot, grid, results)
            if case.robot == "cogiro8":
                res = results["straight"]
                write_cloud(
                    out / "workspace_cloud_cogiro8.html", robot, np.array(grid.base),
                    grid.poses(0, grid.size)[:, list(grid.columns)], res.margin,
                    title="cogiro8: wrench-feasible workspace, straight cables",
                    note="straight-cable margin under gravity, zero orientation",
                )  # fmt: skip
    write_text(out / "workspace_summary.json", json.dumps(numbers, indent=2) + "\n")
    return "\n".join(lines + ["files: workspace_*.csv, workspace_summary.json"])
