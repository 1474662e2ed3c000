"""Globalisation: the backtracking line searches of both phases.

Phase 1 backtracks on |r|^2 (Armijo on the Gauss-Newton model's predicted
decrease); phase 2 backtracks on f, restoring every trial point to r = 0 by
phase 1's steps first (a second-order correction: the full step is kept
near the solution, so convergence stays quadratic).
"""

from __future__ import annotations

import numpy as np

from cablekit.arrays import FloatArray, IntArray
from cablekit.control.cable_forces import CableForces
from cablekit.control.redundant_sqp.problem import Evaluation, Problem, evaluate
from cablekit.kinematics.cables import CableState

#: Halvings of a step in either line search.
MAX_HALVINGS = 12
#: Restoration steps of a phase-2 trial point.
RESTORATIONS = 4


def backtrack_residual(
    problem: Problem, p: FloatArray, d: FloatArray, err: FloatArray, pred: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """The point p + alpha d with |r|^2 down by 1e-4 alpha of the predicted decrease.

    Args:
        problem: The problem at the samples of ``p``.
        p: The points ``(k, m)`` [N].
        d: The steps ``(k, m)`` [N].
        err: |r| at p [N, N m].
        pred: The predicted decrease of |r|^2 by the full step.

    Returns:
        The point (NaN rows where no step is accepted) and its |r|.
    """
    model, sub, tau, a, b = problem.model, problem.cables, problem.tau, problem.a, problem.b
    out = np.full(p.shape, np.nan)
    out_err = np.full(len(p), np.nan)
    alpha = np.ones(len(p))
    pending = np.arange(len(p))
    for _ in range(MAX_HALVINGS + 1):
        if pending.size == 0:
            break
        trial = np.clip(p[pending] + alpha[pending, None] * d[pending], a[pending], b[pending])
        ev = evaluate(model, sub.take(pending), tau[pending], trial)
        target = err[pending] ** 2 - 1e-4 * alpha[pending] * pred[pending]
        good = ev.valid & (ev.err**2 <= target)
        out[pending[good]], out_err[pending[good]] = trial[good], ev.err[good]
        pending = pending[~good]
        alpha[pending] *= 0.5
    return out, out_err


def backtrack_objective(
    problem: Problem, p: FloatArray, d: FloatArray, f: FloatArray, slope: FloatArray
) -> FloatArray:
    """Balanced p + alpha d (restored to r = 0) with f down by Armijo's rule (NaN rows: none).

    Args:
        problem: The problem at the samples of ``p``.
        p: The balanced points ``(k, m)`` [N].
        d: The steps ``(k, m)`` [N].
        f: The objective at p [N^2].
        slope: grad f . d [N^2].
    """
    sub, goal, a, b = problem.cables, problem.goal, problem.a, problem.b
    out = np.full(p.shape, np.nan)
    alpha = np.ones(len(p))
    pending = np.arange(len(p))
    descent = np.minimum(slope, 0.0)
    for _ in range(MAX_HALVINGS + 1):
        if pending.size == 0:
            break
        trial = np.clip(p[pending] + alpha[pending, None] * d[pending], a[pending], b[pending])
        part = sub.take(pending)
        ev = _restored(problem, part, pending, trial)
        T = ev.state.tension
        f_new = 0.5 * np.einsum("nm,nm->n", T, T)
        allowance = 1e-4 * alpha[pending] * descent[pending] + 1e-14 * f[pending]
        good = ev.valid & (ev.err <= goal[pending]) & (f_new <= f[pending] + allowance)
        good &= (trial != p[pending]).any(axis=1)
        out[pending[good]] = trial[good]
        pending = pending[~good]
        alpha[pending] *= 0.5
    return out


def _restored(
    problem: Problem, part: CableForces, pending: IntArray, trial: FloatArray
) -> Evaluation:
    """The trial points (updated in place) after up to :data:`RESTORATIONS` steps to r = 0."""
    model, tau, goal, a, b = problem.model, problem.tau, problem.goal, problem.a, problem.b
    ev = evaluate(model, part, tau[pending], trial)
    for _ in range(RESTORATIONS):
        fix = ev.valid & (ev.err > goal[pending])
        if not fix.any():
            break
        rows = np.flatnonzero(fix)
        J = part.take(rows).matrix(CableState._make(x[rows] for x in ev.state))
        dd, _, _ = problem.qp.least_squares(J, ev.r[rows], a[pending][rows] - trial[rows],
                                            b[pending][rows] - trial[rows])  # fmt: skip
        trial[rows] = np.clip(trial[rows] + dd, a[pending][rows], b[pending][rows])
        ev = evaluate(model, part, tau[pending], trial)
    return ev
