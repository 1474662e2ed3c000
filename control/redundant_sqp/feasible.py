"""Phase 1: a balanced point in the box, by bounded Levenberg-Marquardt on |r(p)|.

Each step is the QP ``min |r + J dp|^2 + mu |dp|^2`` over the box
(:meth:`BoxQPs.least_squares <.qp.BoxQPs.least_squares>`) with a
backtracking line search on |r|. A sample that stops moving, or moves only
slowly (Gauss-Newton on a residual that cannot vanish converges linearly),
is *stalled* and handed to the certificate of infeasibility.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from cablekit.arrays import BoolArray, FloatArray, IntArray
from cablekit.control.redundant_sqp.line_search import backtrack_residual
from cablekit.control.redundant_sqp.problem import Evaluation, Problem, evaluate

#: Relative decrease of |r|^2 in a step below which phase 1 hands over to the certificate.
SLOW_PHASE1 = 1e-2


class Phase1(NamedTuple):
    """What phase 1 found (leading axis ``n``).

    Attributes:
        p: ``(n, m)`` the last points [N].
        found: ``(n,)`` True where p balances the wrench (|r| <= goal).
        stalled: ``(n,)`` True where it stopped at r != 0 (a stationary point of |r|).
        iterations: ``(n,)`` steps taken.
    """

    p: FloatArray
    found: BoolArray
    stalled: BoolArray
    iterations: IntArray


def feasible_point(problem: Problem, p: FloatArray) -> Phase1:
    """Bounded Levenberg-Marquardt on |r(p)| from p (clipped into the box) to |r| <= goal."""
    n = len(p)
    p = np.clip(p, problem.a, problem.b)
    found = np.zeros(n, dtype=bool)
    stalled = np.zeros(n, dtype=bool)
    iterations = np.zeros(n, dtype=int)
    open_ = np.ones(n, dtype=bool)
    for it in range(problem.max_iterations + 1):
        idx = np.flatnonzero(open_)
        if idx.size == 0:
            break
        sub = problem.cables.take(idx)
        ev = evaluate(problem.model, sub, problem.tau[idx], p[idx])
        done = ev.valid & (ev.err <= problem.goal[idx])
        found[idx[done]] = True
        stalled[idx[~ev.valid]] = True
        go = ev.valid & ~done
        if it == problem.max_iterations:
            break
        open_[idx[~go]] = False
        idx = idx[go]
        if idx.size == 0:
            break
        moved, slow = _step(problem, idx, p, ev.take(np.flatnonzero(go)), iterations)
        stalled[moved[slow]] = True
        open_[moved[slow]] = False
    return Phase1(p, found, stalled & ~found, iterations)


def _step(
    problem: Problem, idx: IntArray, p: FloatArray, ev: Evaluation, iterations: IntArray
) -> tuple[IntArray, BoolArray]:
    """One damped Gauss-Newton step of the samples ``idx`` (``p``, ``iterations`` in place).

    Returns:
        The samples that took a step (the others, which could not, appended
        as stalled) and which of them are stalled or slow.
    """
    a, b = problem.a, problem.b
    r, err = ev.r, ev.err
    J = problem.cables.take(idx).matrix(ev.state)
    d, e, ok = problem.qp.least_squares(J, r, a[idx] - p[idx], b[idx] - p[idx])
    pred = err * err - np.einsum("nk,nk->n", e, e)
    moving = ok & (pred > 1e-14 * err * err)
    stuck = idx[~moving]
    idx, d, pred, err = idx[moving], d[moving], pred[moving], err[moving]
    accepted, err_new = backtrack_residual(problem.take(idx), p[idx], d, err, pred)
    iterations[idx] += 1
    ok_new = np.isfinite(accepted).all(axis=1)
    p[idx[ok_new]] = accepted[ok_new]
    # slow progress (Gauss-Newton on a residual that cannot vanish converges
    # linearly): the certificate decides, its LP needs no stationary point
    goal = problem.goal
    slow = ~ok_new | (err_new > goal[idx]) & (err_new**2 > (1.0 - SLOW_PHASE1) * err**2)
    both = np.concatenate([idx, stuck])
    return both, np.concatenate([slow, np.ones(len(stuck), dtype=bool)])
