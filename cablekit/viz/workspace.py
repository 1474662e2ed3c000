"""Pictures of a workspace: margin contours of z slices and a meshcat point cloud.

:func:`draw_slice` draws one z slice of capacity margins on a matplotlib
axis; :func:`plot_slices` writes a run's ``workspace_z<k>.png`` from its
store; :func:`write_cloud` writes a static meshcat page of the robot and one
point per pose coloured by margin, and :func:`cloud_from_store` the page of
a run's store (every k-th pose above :data:`MAX_CLOUD_POINTS`).
"""

from __future__ import annotations

import functools
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cablekit.arrays import FloatArray

if TYPE_CHECKING:
    from cablekit.control.workspace_study import Grid
    from cablekit.robots import CableRobot

__all__ = [
    "MAX_CLOUD_POINTS",
    "NOT_COMPUTED_COLOR",
    "SLICES",
    "cloud_from_store",
    "draw_slice",
    "plot_slices",
    "write_cloud",
]

#: z levels drawn as slice plots (bottom, middle, top) [-].
SLICES = 3
#: Most points of a meshcat cloud; a larger grid is drawn every k-th pose [-].
MAX_CLOUD_POINTS = 200_000
#: Colour of a pose whose margin was not computed (NaN), RGB in 0..1.
NOT_COMPUTED_COLOR = (0.6, 0.6, 0.6)


def draw_slice(ax: Any, x: FloatArray, y: FloatArray, margin: FloatArray, title: str) -> Any:
    """Margin contours of one z slice on ``ax``: ``margin`` ``(len(y), len(x))`` [N].

    Filled contours (NaN left blank), the margin-0 line in black; a grid
    with a single row or column is drawn as coloured points.

    Args:
        ax: A matplotlib axis.
        x: The slice's x values ``(nx,)`` [m].
        y: The slice's y values ``(ny,)`` [m].
        margin: Capacity margins ``(ny, nx)`` [N]; NaN where not computed.
        title: The axis title.

    Returns:
        The mappable for a colour bar (``None`` when nothing was computed).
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
    """Margin contours at up to :data:`SLICES` z levels of a run's store, ``workspace_z<k>.png``.

    Returns:
        The files written, into ``out``.
    """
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
    q: FloatArray,
    points: FloatArray,
    margin: FloatArray,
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

    Returns:
        The page written, ``path``.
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
    """``workspace_cloud.html`` of a run's store: every k-th pose when above the point limit.

    Returns:
        The page and the stride k (1: every pose).
    """
    import numpy as np

    from cablekit.control.workspace_study import read_block

    stride = max(1, math.ceil(grid.size / MAX_CLOUD_POINTS))
    block = read_block(group)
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
