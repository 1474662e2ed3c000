"""Phase 2: a feasible SQP from phase 1's balanced points to the minimum tensions.

Each iteration solves the QP ``min 1/2 dp^T H dp + grad f . dp`` s.t.
``J dp = -r`` and the box (:meth:`BoxQPs.newton <.qp.BoxQPs.newton>`), with
H the exact Lagrangian Hessian (diagonal: every cable's force depends on its
own p only; its derivatives along p by one forward difference, clipped
below to keep the QP convex), then a backtracking line search on f
(:func:`~.line_search.backtrack_objective`). Converged when the KKT
conditions hold (:func:`kkt_error`).
"""

from __future__ import annotations

import numpy as np

from cablekit.arrays import BoolArray, FloatArray, IntArray
from cablekit.control.cable_forces import CableForces
from cablekit.control.redundant_sqp.line_search import backtrack_objective
from cablekit.control.redundant_sqp.problem import Evaluation, Problem, evaluate
from cablekit.kinematics.cables import CableModel

#: Stationarity tolerance relative to the largest |d f / d p_i| [-]. A step
#: that cuts a stationarity error s lowers f by ~ s^2 / (2 h): with f known to
#: ~1e-14 relative (and the equilibrium held to tol = 1e-10 along the line
#: search), errors below ~sqrt(1e-13) ~ 3e-7 of |grad f| are beyond what the
#: line search can resolve, so the test asks for 1e-6.
KKT_TOL = 1e-6
#: Lower clip of the Hessian diagonal relative to max_i g_i^2 [-].
HESSIAN_FLOOR = 1e-3


def optimise(problem: Problem, p: FloatArray) -> tuple[FloatArray, BoolArray, IntArray]:
    """Feasible SQP from balanced points p: (p, KKT converged, iterations)."""
    n = len(p)
    converged = np.zeros(n, dtype=bool)
    iterations = np.zeros(n, dtype=int)
    open_ = np.ones(n, dtype=bool)
    for it in range(problem.max_iterations + 1):
        idx = np.flatnonzero(open_)
        if idx.size == 0:
            break
        sub = problem.cables.take(idx)
        ev = evaluate(problem.model, sub, problem.tau[idx], p[idx])
        J = sub.matrix(ev.state)
        grad = ev.state.tension * ev.state.dtension
        kkt, lam = kkt_error(J, grad, p[idx], problem.a[idx], problem.b[idx])
        done = ev.valid & (kkt <= KKT_TOL) & (ev.err <= problem.goal[idx])
        converged[idx[done]] = True
        go = ev.valid & ~done
        if it == problem.max_iterations:
            break
        open_[idx[~go]] = False
        if not go.any():
            break
        sel = np.flatnonzero(go)
        idx = idx[go]
        new = _step(problem.take(idx), sub.take(sel), ev.take(sel), J[sel], grad[sel], lam[sel],
                    p[idx])  # fmt: skip
        iterations[idx] += 1
        moved = np.isfinite(new).all(axis=1)
        p[idx[moved]] = new[moved]
        open_[idx[~moved]] = False  # no better balanced point: p stays a solution
    return p, converged, iterations


def _step(
    problem: Problem,
    sub: CableForces,
    ev: Evaluation,
    J: FloatArray,
    grad: FloatArray,
    lam: FloatArray,
    pk: FloatArray,
) -> FloatArray:
    """The next balanced points of one SQP step from ``pk`` (NaN rows: none better)."""
    a, b = problem.a, problem.b
    h = hessian(problem.model, sub, ev, J, pk, lam)
    d, ok = problem.qp.newton(J, ev.r, grad, h, a - pk, b - pk)
    d = np.where(ok[:, None], d, 0.0)
    T = ev.state.tension
    f = 0.5 * np.einsum("nm,nm->n", T, T)
    slope = np.einsum("nm,nm->n", grad, d)
    return backtrack_objective(problem._replace(cables=sub), pk, d, f, slope)


def kkt_error(
    J: FloatArray, grad: FloatArray, p: FloatArray, a: FloatArray, b: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """KKT error of the NLP at p relative to max |grad| and the multipliers lambda ``(k, nv)``.

    lambda solves the stationarity of the cables off their bounds in the
    least-squares sense (grad_F + J_F^T lambda = 0); a cable at a bound then
    needs a multiplier grad_i + J_i . lambda of the right sign (>= 0 at its
    lower bound, <= 0 at its upper one). Complementarity holds by
    construction: a bound's multiplier is nonzero only at that bound.
    """
    slack = 1e-10 * np.maximum(np.abs(p), 1.0)
    at_low, at_high = p - a <= slack, b - p <= slack
    free = ~(at_low | at_high)
    Jf = J * free[:, None, :]
    M = np.einsum("nkm,njm->nkj", Jf, Jf)
    ridge = np.maximum(1e-14 * np.trace(M, axis1=1, axis2=2), 1e-300)
    M = M + ridge[:, None, None] * np.eye(M.shape[1])
    lam = -np.linalg.solve(M, np.einsum("nkm,nm->nk", Jf, grad)[..., None])[..., 0]
    s = grad + np.einsum("nkm,nk->nm", J, lam)
    err = np.where(free, np.abs(s), np.where(at_low, np.maximum(-s, 0.0), np.maximum(s, 0.0)))
    size = np.maximum(np.abs(grad).max(axis=1), 1e-300)
    return err.max(axis=1) / size, lam


def hessian(
    model: CableModel,
    sub: CableForces,
    ev: Evaluation,
    J: FloatArray,
    p: FloatArray,
    lam: FloatArray,
) -> FloatArray:
    """Diagonal of the Lagrangian Hessian, g^2 + T g' + lambda . J_i', clipped to stay convex."""
    T, g = ev.state.tension, ev.state.dtension
    step = 1e-6 * np.maximum(np.abs(p), 1.0)
    ahead = model.state(sub.anchor, sub.attach, p + step)
    dJ = (sub.matrix(ahead) - J) / step[:, None, :]
    dg = (ahead.dtension - g) / step
    h = g * g + T * dg + np.einsum("nk,nkm->nm", lam, dJ)
    size = np.maximum((g * g).max(axis=1, keepdims=True), 1e-300)
    h = np.where(np.isfinite(h), h, size)
    return np.asarray(np.clip(h, HESSIAN_FLOOR * size, 1e6 * size))
