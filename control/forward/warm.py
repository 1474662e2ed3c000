"""Along a trajectory: warm starts between solved samples, and continuing the branch.

Samples 0, s, 2s, ... and the last (s = :data:`WARM_STRIDE`) are solved from
their own starts, together; every other sample, together, from the Lagrange
interpolation in the sample index of the :data:`WARM_NODES` solutions
around it (:func:`between`); then a sample that failed, or jumped to another
equilibrium, is solved again from its predecessor's solution
(:func:`retry_from_previous`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from cablekit.arrays import BoolArray, FloatArray
from cablekit.control.forward.problem import Task
from cablekit.control.forward.result import ForwardResult, assign, concat, take
from cablekit.control.forward.solver import Branch, Solver
from cablekit.outcomes import Reasons

__all__ = [
    "DISTINCT_TOL",
    "JUMP_FACTOR",
    "WARM_NODES",
    "WARM_STRIDE",
    "between",
    "retry_from_previous",
    "warm_solve",
]

#: Distinct equilibria of a multi-start differ by more than this times the
#: robot's size in some attachment point [-].
DISTINCT_TOL = 1e-6
#: Along a trajectory, a sample whose attachment points move by more than this
#: times the largest change of the unstretched lengths found another branch [-].
JUMP_FACTOR = 20.0
#: Along a trajectory with warm start, every this many samples one is solved
#: from its own start; the samples between start from the interpolation of
#: those solutions.
WARM_STRIDE = 16
#: Solved samples whose Lagrange interpolation (in the sample index) starts a
#: sample between them: the error of the start falls as the stride to this power.
WARM_NODES = 6


def warm_solve(solver: Solver, task: Task, starts: FloatArray) -> tuple[ForwardResult, Branch]:
    """A trajectory: every :data:`WARM_STRIDE`-th sample first, the others between them.

    Samples 0, s, 2s, ... and the last are solved from their own starts,
    together; then every other sample, together, from the interpolation
    of those solutions (:func:`between`), and a sample whose interpolated
    start does not converge again from its own start.
    """
    n, ok = len(task.L0), task.ok
    coarse = np.unique(np.r_[np.arange(0, n, WARM_STRIDE), n - 1])
    fine = np.setdiff1d(np.arange(n), coarse)

    def run(
        rows: NDArray[np.int_], qs: FloatArray, p0: FloatArray | None = None
    ) -> tuple[ForwardResult, Branch]:
        return solver.solve(task.rows(rows), qs, p0)

    out_c, branch_c = run(coarse, starts[coarse])
    if not fine.size:
        return out_c, branch_c
    size = solver.platform.size
    qs, p0, usable = between(solver, coarse, fine, out_c, branch_c, task.L0, starts[fine], size)
    out_f, branch_f = run(fine, qs, p0)
    order = np.argsort(np.r_[coarse, fine])
    out = take(concat(out_c, out_f), order)
    branch = Branch(*(np.concatenate([c, f])[order] for c, f in zip(branch_c, branch_f)))
    again = fine[usable & ok[fine] & ~out_f.converged]
    if again.size:
        out_a, branch_a = run(again, starts[again])
        won = np.flatnonzero(out_a.converged)
        out = assign(out, again[won], out_a, won)
        branch.put(again[won], branch_a, won)
    return out, branch


def between(
    solver: Solver,
    coarse: NDArray[np.int_],
    fine: NDArray[np.int_],
    out_c: ForwardResult,
    branch_c: Branch,
    L0: FloatArray,
    own: FloatArray,
    size: float,
) -> tuple[FloatArray, FloatArray, BoolArray]:
    """Starts of the samples ``fine`` from the solutions ``out_c`` of the samples ``coarse``.

    Two solved samples next to one another in ``coarse`` are on one branch
    when both converged and their attachment points differ by at most
    ``JUMP_FACTOR`` times the largest change of the lengths between them
    plus ``DISTINCT_TOL`` times the robot's ``size`` [m]. A sample k starts
    from the Lagrange interpolation, in the sample index, of the
    :data:`WARM_NODES` solved samples around it (as many on either side;
    at the ends of the trajectory the nearest ones) when every two
    neighbours among them are on one branch; else of the 4, else of the 2
    around it; else from ``own`` (its own start). Interpolated: the pose
    (on the configuration space) and a catenary's chord tensions [N].

    Returns the starts ``(len(fine), nq)``, the chord tensions (NaN: a
    catenary's first-order start) and which samples start from others.
    """
    nc = len(coarse)
    points = branch_c.attach
    moved = np.abs(points[1:] - points[:-1]).max(axis=(1, 2))
    room = JUMP_FACTOR * np.abs(L0[coarse[1:]] - L0[coarse[:-1]]).max(axis=1) + DISTINCT_TOL * size
    # breaks[j]: pairs off one branch among the first j pairs of coarse samples
    on_branch = out_c.converged[1:] & out_c.converged[:-1] & (moved <= room)
    breaks = np.r_[0, np.cumsum(~on_branch)]
    i0 = np.searchsorted(coarse, fine) - 1  # coarse[i0] < fine < coarse[i0 + 1]
    qs = own.copy()
    p0 = np.full((fine.size, L0.shape[1]), np.nan)
    todo = np.ones(fine.size, dtype=bool)
    for count in (WARM_NODES, 4, 2):
        if count > nc or not todo.any():
            continue
        j0 = np.clip(i0 - (count // 2 - 1), 0, nc - count)  # the first node
        rows = np.flatnonzero(todo & (breaks[j0 + count - 1] == breaks[j0]))
        nodes = j0[rows, None] + np.arange(count)  # (k, count) into coarse
        w = _lagrange(coarse[nodes].astype(float), fine[rows].astype(float))
        qs[rows] = solver.platform.space.combine(out_c.q[nodes], w)
        p0[rows] = np.einsum("kj,kjm->km", w, branch_c.params[nodes])
        todo[rows] = False
    return qs, p0, ~todo


def _lagrange(t: FloatArray, x: FloatArray) -> FloatArray:
    """Lagrange weights ``(k, count)`` at ``x`` ``(k,)`` of the nodes ``t`` ``(k, count)``."""
    count = t.shape[1]
    w = np.ones(t.shape)
    for a in range(count):
        for b in range(count):
            if a != b:
                w[:, a] *= (x - t[:, b]) / (t[:, a] - t[:, b])
    return w


def retry_from_previous(
    solver: Solver, out: ForwardResult, branch: Branch, task: Task
) -> ForwardResult:
    """Continue the branch along a trajectory: samples that failed or jumped, from k - 1.

    A sample k (in order) is solved again from the solution of sample
    k - 1 when it did not converge from its own start, or when one of its
    attachment points is further from sample k - 1's than
    ``JUMP_FACTOR * max |L0_k - L0_(k-1)| + DISTINCT_TOL * size`` (it
    found another equilibrium). The new solution replaces the old one if
    it converged. Catenaries start from sample k - 1's chord tensions too.
    """
    L0, ok, size = task.L0, task.ok, solver.platform.size
    points, conv = branch.attach, out.converged
    n = len(L0)
    # the samples to look at (vectorised), then in order, each replacement
    # making its successor one to look at again
    moved = np.abs(points[1:] - points[:-1]).max(axis=(1, 2))
    room = JUMP_FACTOR * np.abs(L0[1:] - L0[:-1]).max(axis=1) + DISTINCT_TOL * size
    todo = set((np.flatnonzero(ok[1:] & conv[:-1] & (~conv[1:] | (moved > room))) + 1).tolist())
    if not todo:
        return out
    fields: dict[str, Any] = {
        f: (Reasons(x) if f == "reason" else np.array(x))
        for f, x in zip(ForwardResult._fields, list[Any](out))
        if f != "model"
    }
    params, points, conv = branch.params.copy(), points.copy(), fields["converged"]

    def candidate(k: int) -> bool:
        if not (ok[k] and conv[k - 1]):
            return False
        if not conv[k]:
            return True
        moved = np.abs(points[k] - points[k - 1]).max()
        room = JUMP_FACTOR * np.abs(L0[k] - L0[k - 1]).max() + DISTINCT_TOL * size
        return bool(moved > room)

    while todo:
        k = min(todo)
        todo.discard(k)
        if not candidate(k):
            continue
        one, b = _from_previous(solver, task, k, fields["q"][k - 1 : k], params[k - 1 : k])
        if one.converged[0]:
            for f, v in fields.items():
                v[k] = getattr(one, f)[0]
            params[k], points[k] = b.params[0], b.attach[0]
            if k + 1 < n:
                todo.add(k + 1)
    return ForwardResult(model=out.model, **fields)


def _from_previous(
    solver: Solver, task: Task, k: int, start: FloatArray, p0: FloatArray
) -> tuple[ForwardResult, Branch]:
    """Sample k from sample k - 1's pose ``start`` ``(1, nq)`` and chord tensions ``p0``.

    A solver with raw starts tries ``start`` as it is too where its own
    start fails.
    """
    row = slice(k, k + 1)
    one_task = Task(task.L0[row], task.ok[row], task.w_ext[row], {}, task.tol,
                    task.max_iterations)  # fmt: skip
    one, b = solver.solve(one_task, start, p0)
    if solver.raw_starts and not one.converged[0]:
        one = solver.solve_raw(one_task, start)
        b = solver.branch(one.q)
    return one, b
