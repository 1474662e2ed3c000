"""The damped Newton loop every held-cable solve runs, every sample on its own.

A solve gives the loop its square system at the current iterates and a line
search along a step (:class:`Line`); the loop solves, backtracks, damps
(Levenberg-Marquardt where Newton stalls) and records why each sample that
did not converge stopped.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Generic, NamedTuple, Protocol, TypeVar

import numpy as np
from numpy.typing import NDArray

from cablekit.arrays import BoolArray, FloatArray
from cablekit.control.forward.problem import Task
from cablekit.control.forward.result import Failure, ForwardStatus
from cablekit.kinematics.batch_linalg import solve_each

__all__ = ["MAX_HALVINGS", "STALL_TOL", "Line", "Newton", "Trial", "damped_newton"]

#: Halvings of a Newton step before a sample stops (line search).
MAX_HALVINGS = 12
#: A held solve that stalls with its residual below this is converged (rounding) [-].
STALL_TOL = 1e-9


_T = TypeVar("_T", bound="Evaluation")


class Evaluation(Protocol):
    """What the loop reads of an evaluation of a batch at its iterates."""

    @property
    def valid(self) -> BoolArray:
        """``(n,)`` the cable states are defined and the residual finite."""

    @property
    def residual(self) -> FloatArray:
        """``(n,)`` the relative residual (inf where not valid)."""

    def put(self: _T, idx: NDArray[np.int_], other: _T, /) -> None:
        """Rows of ``other`` into rows ``idx`` (in place)."""

    def take(self: _T, rows: BoolArray, /) -> _T:
        """The rows ``rows``."""


_E = TypeVar("_E", bound=Evaluation)


@dataclass(frozen=True)
class Trial(Generic[_E]):
    """Trial iterates of a line search, one row per sample still searching."""

    point: tuple[FloatArray, ...]  # the unknowns, in the order of the solve's point
    evaluation: _E
    merit: FloatArray  # (k,) the merit to decrease


@dataclass(frozen=True)
class Line(Generic[_E]):
    """A Newton or Levenberg-Marquardt step of some samples, to be backtracked."""

    merit: FloatArray  # (k,) the merit at the current iterates
    #: the trial iterates of ``rows`` (positions among the samples stepped) a
    #: fraction ``alpha`` ``(len(rows),)`` of the way along the step
    trial: Callable[[NDArray[np.int_], FloatArray], Trial[_E]]


class Newton(NamedTuple):
    """What :func:`damped_newton` did per sample."""

    iterations: NDArray[np.int_]
    converged: BoolArray


def damped_newton(
    ev: _E,
    point: tuple[FloatArray, ...],
    task: Task,
    *,
    system: Callable[[NDArray[np.int_]], tuple[FloatArray, FloatArray]],
    line: Callable[[NDArray[np.int_], FloatArray], Line[_E]],
    why_invalid: Callable[[int], str],
    why_stalled: Callable[[int], str],
) -> Newton:
    """Damped Newton with backtracking, every sample on its own, from ``point`` evaluated in ``ev``.

    Each iteration solves the square system ``A x = b`` that ``system(rows)``
    gives at the current iterates (Levenberg-Marquardt ``(A^T A + mu
    tr(A^T A) / dim I) x = A^T b`` where Newton stalled before), and halves
    the step ``line(rows, x)`` (at most :data:`MAX_HALVINGS` times) until
    its merit falls by the Armijo factor ``1 - 1e-4 alpha`` and the trial is
    valid. The damping mu falls 100-fold on a move (to 0 below 1e-6) and
    grows 100-fold on a stall; a sample stops when ``ev.residual <= tol``,
    when it stalls with the residual at rounding (:data:`STALL_TOL`, which
    counts as converged), when mu exceeds 1e6, or after ``max_iterations``.

    ``point`` (the unknowns, arrays of n rows) and ``ev`` are updated in
    place; ``task.reasons`` gets why each usable sample (``ok``) did not
    converge: ``why_invalid(k)`` where its start is not valid and
    ``why_stalled(k)`` naming the cable at its last iterate.
    """
    ok, reasons, tol, max_iterations = task.ok, task.reasons, task.tol, task.max_iterations
    n = len(ok)
    iterations = np.zeros(n, dtype=int)
    converged = np.zeros(n, dtype=bool)
    mu = np.zeros(n)  # Levenberg-Marquardt damping (0: Newton)
    active = ok.copy()
    bad = active & ~ev.valid
    for k in np.flatnonzero(bad):
        reasons[int(k)] = Failure(ForwardStatus.INVALID_STATE, why_invalid(int(k)))
    active &= ~bad
    for _ in range(max_iterations + 1):
        done = active & (ev.residual <= tol)
        converged |= done
        active &= ~done & (iterations < max_iterations)
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        A, b = system(idx)
        pending = _backtrack(ev, point, idx, line(idx, _step(A, b, mu[idx])))
        iterations[idx] += 1
        still = np.zeros(idx.size, dtype=bool)
        still[pending] = True
        moved = idx[~still]
        mu[moved] = np.where(mu[moved] > 1e-6, mu[moved] * 0.01, 0.0)
        stalled = idx[pending]
        if stalled.size:
            _stall(ev, stalled, mu, converged, active, reasons, why_stalled)
    for k in np.flatnonzero(ok & ~converged):
        reasons.setdefault(
            int(k),
            Failure(
                ForwardStatus.NOT_CONVERGED,
                f"no equilibrium found after {iterations[k]} Newton iterations (residual "
                f"{ev.residual[k]:.3g}): " + why_stalled(int(k)),
            ),
        )
    return Newton(iterations, converged)


def _step(A: FloatArray, b: FloatArray, mu: FloatArray) -> FloatArray:
    """Newton steps ``A^-1 b``; Levenberg-Marquardt steps where the damping ``mu`` > 0."""
    step = solve_each(A, b)
    damped = mu > 0
    if damped.any():  # Levenberg-Marquardt where Newton stalled
        Ad = A[damped]
        N = Ad.transpose(0, 2, 1) @ Ad
        ridge = mu[damped] * np.einsum("nii->n", N) / N.shape[1]
        N = N + ridge[:, None, None] * np.eye(N.shape[1])
        step[damped] = solve_each(N, np.einsum("nji,nj->ni", Ad, b[damped]))
    return step


def _backtrack(
    ev: _E, point: tuple[FloatArray, ...], idx: NDArray[np.int_], search: Line[_E]
) -> NDArray[np.int_]:
    """Halve the steps of samples ``idx`` until accepted; the positions never accepted."""
    alpha = np.ones(idx.size)
    pending = np.arange(idx.size)
    for _h in range(MAX_HALVINGS + 1):
        a = alpha[pending]
        tr = search.trial(pending, a)
        trial = tr.evaluation
        accept = trial.valid & (tr.merit < search.merit[pending] * (1.0 - 1e-4 * a))
        acc = idx[pending[accept]]
        for x, x_t in zip(point, tr.point):
            x[acc] = x_t[accept]
        ev.put(acc, trial if accept.all() else trial.take(accept))
        pending = pending[~accept]
        if pending.size == 0:
            break
        alpha[pending] *= 0.5
    return pending


def _stall(
    ev: _E,
    stalled: NDArray[np.int_],
    mu: FloatArray,
    converged: BoolArray,
    active: BoolArray,
    reasons: dict[int, Failure],
    why_stalled: Callable[[int], str],
) -> None:
    """Samples whose step was refused: converged at rounding, more damping, or given up."""
    at_rounding = ev.residual[stalled] <= STALL_TOL
    converged[stalled[at_rounding]] = True
    active[stalled[at_rounding]] = False
    rest = stalled[~at_rounding]
    mu[rest] = np.maximum(mu[rest] * 100.0, 1e-6)
    give_up = rest[mu[rest] > 1e6]
    for k in give_up:
        reasons[int(k)] = Failure(
            ForwardStatus.NOT_CONVERGED,
            f"neither Newton nor Levenberg-Marquardt steps lower the residual "
            f"({ev.residual[k]:.3g}): " + why_stalled(int(k)),
        )
    active[give_up] = False
