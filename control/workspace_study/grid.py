"""The position grid of a workspace study: a box at one orientation, flattened."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, NamedTuple

from cablekit.arrays import FloatArray
from cablekit.errors import CablekitError

if TYPE_CHECKING:
    from cablekit.robots import CableRobot

__all__ = ["MAX_POSES", "Grid", "plan_grid"]

#: Largest grid a study plans [poses].
MAX_POSES = 10**10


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

    def poses(self, start: int, stop: int) -> FloatArray:
        """Configurations ``(stop - start, nq)`` of the flat indices ``start:stop``."""
        import numpy as np

        nz, ny, nx = self.shape
        k = np.arange(start, min(stop, self.size))
        q = np.tile(np.array(self.base), (len(k), 1))
        q[:, self.columns[0]] = np.array(self.axes[0])[k % nx]
        q[:, self.columns[1]] = np.array(self.axes[1])[(k // nx) % ny]
        q[:, self.columns[2]] = np.array(self.axes[2])[k // (nx * ny)]
        return q


def plan_grid(
    robot: CableRobot, box: Sequence[float], step: float, rpy: Sequence[float] | None
) -> Grid:
    """The grid of a box ``(x0, x1, y0, y1, z0, z1)`` [m] at ``step`` [m] and orientation ``rpy``.

    Args:
        robot: A platform robot with joints ``x``, ``y``, ``z`` (and ``roll``,
            ``pitch``, ``yaw`` for ``rpy``).
        box: The position box [m]; each axis holds ``x0, x0 + step, ...`` up to ``x1``.
        step: The grid step [m], finite and > 0.
        rpy: Roll, pitch, yaw of every pose [rad]; ``None``: the robot's neutral
            orientation.

    Raises:
        CablekitError: An empty box, a step <= 0 or not finite, more than
            :data:`MAX_POSES` poses, a robot without x, y, z (and roll, pitch,
            yaw for ``rpy``) joints. The messages name the command line's
            options (``--box``, ``--step``, ``--rpy``).
    """
    _check_step(step)
    names = robot.joint_names
    missing = [j for j in ("x", "y", "z") if j not in names]
    if missing:
        raise CablekitError(
            f"{robot.name}: a workspace grid needs joints x, y, z; it has {', '.join(names)}"
        )
    _check_box(box, step)
    axes = tuple(_axis(a, box[2 * i], box[2 * i + 1], step) for i, a in enumerate("xyz"))
    base = [float(v) for v in robot.neutral()]
    if rpy is not None:
        _orient(robot, base, rpy)
    columns = (names.index("x"), names.index("y"), names.index("z"))
    return Grid(axes, tuple(base), columns)  # type: ignore[arg-type]


def _check_step(step: float) -> None:
    if not (math.isfinite(step) and step > 0):
        raise CablekitError(f"--step {step!r} is not valid; valid: a finite step > 0 [m]")


def _check_box(box: Sequence[float], step: float) -> None:
    """Each axis finite and not empty; at most :data:`MAX_POSES` poses in all."""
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


def _orient(robot: CableRobot, base: list[float], rpy: Sequence[float]) -> None:
    """Set the roll, pitch, yaw joints of ``base`` to ``rpy`` [rad], in place."""
    names = robot.joint_names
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
