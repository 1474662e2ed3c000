"""The family of forward solvers: one per way the cables hold the platform.

A solver takes a :class:`~cablekit.control.forward.problem.Task` and starts
and returns the :class:`~cablekit.control.forward.result.ForwardResult` and
the :class:`Branch` (what the next samples of a trajectory start from):

- :class:`~cablekit.control.forward.straight.StraightSolver`: inextensible
  straight cables (their lengths fix the pose);
- :class:`~cablekit.control.forward.held.HeldSolver`: cables with a force
  law for held lengths (elastic straight cables; catenaries off a 6-DOF
  platform), Newton on the pose;
- :class:`~cablekit.control.forward.chord.ChordSolver`: catenaries on a
  6-DOF platform, Newton on the pose and the chord tensions together.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar, NamedTuple

import numpy as np
from numpy.typing import NDArray

from cablekit.arrays import FloatArray
from cablekit.control.forward.platform import Platform
from cablekit.control.forward.problem import Task
from cablekit.control.forward.result import ForwardResult

__all__ = ["Branch", "Solver"]


class Branch(NamedTuple):
    """What a solve hands on along a trajectory, per sample: the next samples' starts."""

    params: FloatArray  # (n, m) catenary chord tensions [N] (NaN: not converged, other models)
    attach: FloatArray  # (n, m, 3) attachment points at the poses returned [m]

    def put(self, idx: NDArray[np.int_], other: Branch, rows: NDArray[np.int_]) -> None:
        """Rows ``rows`` of ``other`` into rows ``idx`` of this branch (in place)."""
        for mine, theirs in zip(self, other):
            mine[idx] = theirs[rows]


class Solver(ABC):
    """The forward solve of one platform and cable model, every sample on its own."""

    #: the solve also runs from starts as given (not only from its own first-order
    #: start) in a multi-start and when a trajectory's sample is retried
    raw_starts: ClassVar[bool] = False

    def __init__(self, platform: Platform) -> None:
        self.platform = platform
        self.robot = platform.robot

    @abstractmethod
    def solve(
        self, task: Task, qs: FloatArray, p0: FloatArray | None = None, *, points: bool = True
    ) -> tuple[ForwardResult, Branch]:
        """Every usable sample of ``task`` from its own start ``qs`` ``(n, nq)``.

        ``p0``: the catenaries' chord tensions ``(n, m)`` [N] to start from
        (default: a first-order start at ``qs``). ``points=False`` may skip
        the attachment points of the branch (NaN).
        """

    def solve_raw(self, task: Task, qs: FloatArray) -> ForwardResult:
        """Every usable sample from ``qs`` exactly as given (see :attr:`raw_starts`)."""
        raise NotImplementedError(f"{type(self).__name__} has no raw starts")

    def branch(self, qs: FloatArray, points: bool = True) -> Branch:
        """No chord tensions, and the attachment points at ``qs`` (NaN without ``points``)."""
        n, m = len(qs), self.robot.num_cables
        attach = (
            self.robot.platform_geometry(qs, jacobian=False).attach
            if points
            else np.full((n, m, 3), np.nan)
        )
        return Branch(np.full((n, m), np.nan), attach)
