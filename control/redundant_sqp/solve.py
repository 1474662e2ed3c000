"""The solve: the box, phase 1 with its certificate and restarts, then phase 2."""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from cablekit.arrays import BoolArray, FloatArray, IntArray
from cablekit.control.cable_forces import CableForces
from cablekit.control.redundant_sqp.certificate import certify
from cablekit.control.redundant_sqp.feasible import feasible_point
from cablekit.control.redundant_sqp.intervals import Intervals, taut_intervals
from cablekit.control.redundant_sqp.optimise import optimise
from cablekit.control.redundant_sqp.problem import Problem, evaluate
from cablekit.control.redundant_sqp.qp import BoxQPs
from cablekit.control.redundant_sqp.reasons import empty_reason, proven_reason, unproven_reason
from cablekit.kinematics.cables import CableModel

#: Restarts of phase 1 from a failed certificate's better points.
RESTARTS = 3


class Outcome(NamedTuple):
    """What :func:`solve_redundant` found.

    Attributes:
        parameters: ``(n, m)`` chord tensions [N]; NaN where none were found.
        solved: ``(n,)`` True where the parameters balance the wrench within the box.
        reasons: Why, for the samples that are not solved.
        iterations: ``(n,)`` phase-1 plus phase-2 iterations.
        converged: ``(n,)`` True where the KKT test passed.
    """

    parameters: FloatArray
    solved: BoolArray
    reasons: dict[int, str]
    iterations: IntArray
    converged: BoolArray


class _Report(NamedTuple):
    """What the reasons of a batch name: its box, bounds [N], cable names and |tau| [N]."""

    box: Intervals
    lo: FloatArray
    hi: FloatArray
    names: Sequence[str]
    scale: FloatArray


def solve_redundant(
    model: CableModel,
    cables: CableForces,
    tau: FloatArray,
    scale: FloatArray,
    start: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    names: Sequence[str],
    tol: float,
    max_iterations: int,
) -> Outcome:
    """The minimum-tension balance of every sample (the package docstring).

    Args:
        model: The cable model.
        cables: The batch's cable geometry.
        tau: Generalized forces ``(n, nv)`` [N, N m].
        scale: ``(n,)`` |tau| (1 where 0) [N].
        start: Start parameters ``(n, m)`` [N] (NaN rows: start at the box's lower end).
        lo: t_min ``(m,)`` [N].
        hi: t_max ``(m,)`` [N].
        names: Cable names (for the reasons).
        tol: Relative equilibrium tolerance [-].
        max_iterations: Iterations of each phase.

    Returns:
        The :class:`Outcome`.
    """
    n, m = start.shape
    nv = tau.shape[1]
    box = taut_intervals(model, cables.anchor, cables.attach, lo, hi)
    a, b = box.lower, box.upper
    reasons: dict[int, str] = {}
    empty = ~(a <= b).all(axis=1)
    for k in np.flatnonzero(empty):
        reasons[int(k)] = empty_reason(box, int(k), lo, hi, names)
    p = np.where(np.isfinite(start), start, a)
    problem = Problem(model, cables, tau, tol * scale, a, b, BoxQPs(m, nv), max_iterations)
    report = _Report(box, lo, hi, names, scale)
    solved, iterations = _balance(problem, np.flatnonzero(~empty), p, report, reasons)
    done = np.flatnonzero(solved)
    converged = np.zeros(n, dtype=bool)
    if done.size:
        p_opt, conv, it2 = optimise(problem.take(done), p[done])
        p[done], converged[done] = p_opt, conv
        iterations[done] += it2
    p = np.where(solved[:, None], p, np.nan)
    return Outcome(p, solved, reasons, iterations, converged)


def _balance(
    problem: Problem, todo: IntArray, p: FloatArray, report: _Report, reasons: dict[int, str]
) -> tuple[BoolArray, IntArray]:
    """Phase 1 on the samples ``todo`` (``p`` and ``reasons`` in place): (solved, iterations).

    A stalled sample is proven infeasible by the certificate, restarted from
    its better points (at most :data:`RESTARTS` times), or reported as not
    proven.
    """
    n = len(p)
    solved = np.zeros(n, dtype=bool)
    iterations = np.zeros(n, dtype=int)
    for attempt in range(RESTARTS + 1):
        if todo.size == 0:
            break
        one = feasible_point(problem.take(todo), p[todo])
        p[todo] = one.p
        iterations[todo] += one.iterations
        solved[todo[one.found]] = True
        rest = ~one.found
        if not rest.any():
            break
        idx = todo[rest]
        todo = _stalled(problem, idx, p, attempt, iterations, report, reasons)
    return solved, iterations


def _stalled(
    problem: Problem,
    idx: IntArray,
    p: FloatArray,
    attempt: int,
    iterations: IntArray,
    report: _Report,
    reasons: dict[int, str],
) -> IntArray:
    """The certificate on the stalled samples ``idx``: the reasons, and those to restart.

    The restarts start from the certificate's better points (``p`` in place).
    """
    sub = problem.take(idx)
    residual = evaluate(sub.model, sub.cables, sub.tau, p[idx]).err / report.scale[idx]
    cert = certify(sub, p[idx], attempt == RESTARTS)
    for j in np.flatnonzero(cert.proven):
        k = int(idx[j])
        reasons[k] = proven_reason(
            report.box, k, p[k], cert.blame[j], residual[j], report.lo, report.hi, report.names
        )
    retry = ~cert.proven & (attempt < RESTARTS)
    for j in np.flatnonzero(~cert.proven & ~retry):
        k = int(idx[j])
        reasons[k] = unproven_reason(int(iterations[k]), float(residual[j]))
    p[idx[retry]] = cert.better[retry]
    return np.asarray(idx[retry])
