"""The inputs of forward kinematics, checked: the robot, the lengths, the starts, the wrench.

Bad arguments raise a :class:`~cablekit.errors.ConfigurationError` naming the
robot and the valid shape; a sample whose unstretched lengths cannot be
solved (NaN, not > 0) is not an error but a :class:`Failure` of that sample.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from cablekit.arrays import BoolArray, FloatArray
from cablekit.control.forward.result import Failure, ForwardStatus
from cablekit.errors import ConfigurationError
from cablekit.robots.robot import CableRobot

__all__ = ["Task", "check_platform", "read_lengths", "read_starts", "read_wrench"]


class Task(NamedTuple):
    """The samples of one solve and its limits: what every solver takes."""

    L0: FloatArray  # (n, m) unstretched lengths [m] (placeholders where not ok)
    ok: BoolArray  # (n,) the samples to solve
    w_ext: FloatArray  # (n, 6) extra wrench [N, N m]
    reasons: dict[int, Failure]  # why a sample did not converge (a solver adds to it)
    tol: float  # relative tolerance of the residual [-]
    max_iterations: int

    def fresh(self) -> Task:
        """This task with a copy of its reasons (a solve adds to its own)."""
        return self._replace(reasons=dict(self.reasons))

    def rows(self, rows: ArrayLike) -> Task:
        """The samples ``rows`` (integer indices), their reasons renumbered."""
        idx = np.asarray(rows)
        why = self.reasons
        sub = {j: why[int(k)] for j, k in enumerate(idx) if int(k) in why}
        return Task(self.L0[idx], self.ok[idx], self.w_ext[idx], sub, self.tol,
                    self.max_iterations)  # fmt: skip

    def repeat(self, s: int) -> Task:
        """One sample (the first) ``s`` times."""
        why = {k: self.reasons[0] for k in range(s)} if 0 in self.reasons else {}
        L0, ok, w = np.repeat(self.L0, s, 0), np.repeat(self.ok, s, 0), np.repeat(self.w_ext, s, 0)
        return Task(L0, ok, w, why, self.tol, self.max_iterations)


def check_platform(robot: CableRobot) -> None:
    """Raise unless ``robot`` is a platform robot with all its mass on the platform body."""
    if not robot.is_platform:
        raise ConfigurationError(
            f"{robot.name}: forward_kinematics solves platform robots (every cable one span "
            "from a fixed anchor to an attachment on one moving body); for a routed robot "
            "use cablekit.control.statics.solve_equilibrium"
        )
    rmodel = robot.model
    joint = robot.platform_joint()
    heavy = [
        rmodel.names[j]
        for j in range(1, rmodel.njoints)
        if j != joint and rmodel.inertias[j].mass > 0
    ]
    if heavy:
        raise ConfigurationError(
            f"{robot.name}: forward_kinematics needs all mass on the platform body (joint "
            f"{rmodel.names[joint]!r}); the bodies of joints {heavy} have mass"
        )


def read_lengths(
    robot: CableRobot, unstretched: ArrayLike
) -> tuple[FloatArray, BoolArray, dict[int, Failure]]:
    """Lengths as ``(n, m)`` [m], which samples are usable and why the others are not."""
    m = robot.num_cables
    arr = _numbers(robot, "unstretched", unstretched, "m")
    if arr.ndim not in (1, 2) or arr.shape[-1] != m:
        raise ConfigurationError(
            f"{robot.name}: unstretched must have shape ({m},) or (n, {m}) [m]; got {arr.shape}"
        )
    L0 = np.array(arr.reshape(-1, m))
    good = np.isfinite(L0) & (L0 > 0)
    ok = np.asarray(good.all(axis=1))
    why = {}
    for k in np.flatnonzero(~ok):
        i = int(np.argmin(good[k]))
        why[int(k)] = Failure(
            ForwardStatus.INVALID_LENGTH,
            f"cable {robot.cable_names[i]!r}: unstretched length {L0[k, i]!r} m is not "
            "valid (finite and > 0)",
        )
    L0[~ok] = 1.0  # placeholders, never used for a result
    return L0, ok, why


def read_starts(robot: CableRobot, q0: ArrayLike | None, n: int) -> FloatArray:
    """The start ``(n, nq)`` of every sample: ``q0`` (one or one per sample) or the neutral."""
    if q0 is None:
        return np.tile(robot.neutral(), (n, 1))
    qs, batched = robot.check_configuration(q0)
    if batched and len(qs) != n:
        raise ConfigurationError(
            f"{robot.name}: q0 has {len(qs)} samples and unstretched {n}; give one "
            f"configuration ({robot.nq},) or one per sample"
        )
    return np.array(np.broadcast_to(qs, (n, robot.nq)))


def read_wrench(robot: CableRobot, wrench: ArrayLike | None, n: int) -> FloatArray:
    """The extra wrench ``(n, 6)`` [N, N m] of every sample (zero by default)."""
    if wrench is None:
        return np.zeros((n, 6))
    arr = _numbers(robot, "wrench", wrench, "N, N m")
    if arr.ndim not in (1, 2) or arr.shape[-1] != 6 or (arr.ndim == 2 and len(arr) != n):
        raise ConfigurationError(
            f"{robot.name}: wrench must have shape (6,) or ({n}, 6) [N, N m]; got {arr.shape}"
        )
    if not np.isfinite(arr).all():
        k, j = (int(i) for i in np.argwhere(~np.isfinite(arr.reshape(-1, 6)))[0])
        raise ConfigurationError(
            f"{robot.name}: wrench has a non-finite value at sample {k}, index {j}; every "
            "entry must be finite"
        )
    return np.array(np.broadcast_to(arr, (n, 6)))


def _numbers(robot: CableRobot, name: str, value: ArrayLike, unit: str) -> FloatArray:
    """``value`` as a float array, or a ConfigurationError naming ``name`` and its ``unit``."""
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigurationError(
            f"{robot.name}: {name} must be an array of numbers [{unit}], got {type(value).__name__}"
        ) from None
