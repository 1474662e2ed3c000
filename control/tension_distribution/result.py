"""The named result of a tension distribution and the per-sample verdicts.

A sample is *feasible* only when the returned tensions satisfy the bounds
and ``||W t - w|| <= tol ||w||``; an infeasible sample keeps the unbounded
minimum-norm tensions (which balance the wrench but break a bound; NaN where
no tensions balance it), a :class:`TensionStatus` and a reason that names the
cable, its value and the violated bound.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from cablekit.arrays import BoolArray, FloatArray
from cablekit.control.tension_distribution.problem import RESIDUAL_TOL, row_norms, tolerant
from cablekit.outcomes import Reasons


class TensionStatus(enum.IntEnum):
    """Per-sample outcome of :meth:`TensionDistributor.solve` (``TensionResult.status``)."""

    OK = 0  #: within the bounds, balancing the wrench to the tolerance
    INFEASIBLE = 1  #: no tensions within the bounds balance the wrench (a cable named)
    RESIDUAL = 2  #: within the bounds, but the wrench balanced only to a larger residual
    SINGULAR = 3  #: W is rank deficient (a singular pose): no tensions balance the wrench
    OVERFLOW = 4  #: the entries of W overflow W W^T: no tensions computed
    NON_FINITE = 5  #: a NaN or infinite entry in this sample's W or w
    INVALID_BOUNDS = 6  #: per-sample bounds with t_min > t_max, NaN, t_min = inf or t_max = -inf


class TensionResult(NamedTuple):
    """Tensions of a batch of tension-distribution problems.

    Attributes:
        tensions: ``(n, m)`` cable tensions [N]; for an infeasible sample the
            unbounded minimum-norm tensions, NaN where none balance the wrench.
        feasible: ``(n,)`` True where the tensions are within the bounds and
            balance the wrench to the tolerance.
        residual: ``(n,)`` relative equilibrium residual ||W t - w|| / ||w|| [-]
            (absolute [N] where w = 0); NaN where no tensions balance the wrench.
        reason: Per sample, ``""`` when feasible, else why (cable, value,
            bound); ``reason[k]`` or ``reason(k)``.
        status: ``(n,)`` ``int8`` :class:`TensionStatus` codes (0 where feasible).
    """

    tensions: FloatArray
    feasible: BoolArray
    residual: FloatArray
    reason: Reasons
    status: NDArray[np.int8]


class StageResult(NamedTuple):
    """What the stages found for a batch (leading axis ``n``).

    Attributes:
        tensions: ``(n, m)`` the stages' tensions [N] (NaN where none).
        done: ``(n,)`` True where a stage solved the sample.
        unbounded: ``(n, m)`` the unbounded minimum-norm tensions [N].
        solvable: ``(n,)`` True where some tensions balance the wrench.
        status: The OSQP status of the samples OSQP saw, by index.
    """

    tensions: FloatArray
    done: BoolArray
    unbounded: FloatArray
    solvable: BoolArray
    status: dict[int, str]


def invalid_samples(
    Ws: FloatArray,
    ws: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    names: Sequence[str],
    *,
    per_sample_bounds: bool,
) -> dict[int, tuple[TensionStatus, str]]:
    """Verdicts of the samples with a non-finite entry or impossible bounds."""
    bad_W = ~np.asarray(np.isfinite(Ws).all(axis=(1, 2)))
    bad_w = ~np.asarray(np.isfinite(ws).all(axis=1))
    bad_b = np.zeros(len(ws), dtype=bool)
    if per_sample_bounds:
        bad_b = ~np.asarray(((lo <= hi) & (lo < np.inf) & (hi > -np.inf)).all(axis=1))
    out: dict[int, tuple[TensionStatus, str]] = {}
    for s in np.flatnonzero(bad_W | bad_w | bad_b).tolist():
        if bad_W[s] or bad_w[s]:
            name, arr = ("W", Ws[s]) if bad_W[s] else ("w", ws[s])
            idx = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
            out[s] = (
                TensionStatus.NON_FINITE,
                f"{name} has a non-finite entry {arr[idx]} at index {idx} of this sample; "
                "entries must be finite",
            )
        else:
            i = int(np.argmax(~((lo[s] <= hi[s]) & (lo[s] < np.inf) & (hi[s] > -np.inf))))
            valid = (
                "numbers with t_min <= t_max"
                if not lo[s, i] <= hi[s, i]
                else "t_min < inf and t_max > -inf"
            )
            out[s] = (
                TensionStatus.INVALID_BOUNDS,
                f"cable {names[i]!r}: per-sample bounds t_min = {lo[s, i]} N, "
                f"t_max = {hi[s, i]} N; valid: {valid}",
            )
    return out


def explain(
    t: FloatArray,
    solvable: bool,
    redundant: bool,
    lo: FloatArray,
    hi: FloatArray,
    residual: float,
    status: str,
    W: FloatArray,
    names: Sequence[str],
) -> tuple[TensionStatus, str]:
    """Why one solved sample ``t`` ``(m,)`` [N] is infeasible: its status and reason.

    Args:
        t: Its (unbounded minimum-norm) tensions [N].
        solvable: Whether any tensions balance the wrench.
        redundant: More cables than wrench rows.
        lo: t_min ``(m,)`` [N].
        hi: t_max ``(m,)`` [N].
        residual: Its relative residual [-].
        status: The OSQP status of the sample (``""`` if none).
        W: Its wrench matrix ``(k, m)``.
        names: The cable names.
    """
    if not solvable:
        if not np.isfinite(W @ W.T).all():
            return TensionStatus.OVERFLOW, (
                f"the wrench matrix entries (up to {np.abs(W).max():.3g}) overflow "
                "W W^T; no tensions computed"
            )
        return TensionStatus.SINGULAR, (
            "the wrench matrix W is rank deficient (a singular pose); no tensions balance "
            "the wrench"
        )
    solver = ""
    if status and "infeasible" not in status.lower():
        solver = f" (the QP solver ended with {status})"
    lo_tol, hi_tol = tolerant(lo, hi)
    below = lo - t
    above = t - hi
    i = int(np.argmax(np.maximum(below, above)))
    if not ((t < lo_tol) | (t > hi_tol)).any():
        return TensionStatus.RESIDUAL, (
            f"the tensions balance the wrench only to a relative residual {residual:.3g} "
            f"> {RESIDUAL_TOL:g}{solver}"
        )
    if below[i] >= above[i]:
        what = f"{t[i]:.6g} N, below its minimum {lo[i]:.6g} N"
    else:
        what = f"{t[i]:.6g} N, above its maximum {hi[i]:.6g} N"
    where = (
        "no tensions within the bounds balance the wrench (outside the wrench-feasible workspace)"
    )
    lead = "minimum-norm tension" if redundant else "tension"
    return TensionStatus.INFEASIBLE, f"cable {names[i]!r}: {lead} {what}; {where}{solver}"


def single_result(t: FloatArray, residual: float) -> TensionResult:
    """The result of one feasible sample ``t`` ``(m,)`` [N]."""
    return TensionResult(
        t[None], np.ones(1, dtype=bool), np.array([residual]), Reasons([""]), np.zeros(1, np.int8)
    )


def scatter(
    n: int,
    good: NDArray[np.intp],
    t: FloatArray,
    feasible: BoolArray,
    residual: FloatArray,
    verdicts: dict[int, tuple[TensionStatus, str]],
) -> TensionResult:
    """The result of ``n`` samples from those solved (``good``) and every verdict.

    Args:
        n: Samples of the batch.
        good: The indices of the solved samples.
        t: Their tensions ``(len(good), m)`` [N].
        feasible: Their feasibility.
        residual: Their relative residuals [-].
        verdicts: Status and reason of every sample that is not feasible, by index.
    """
    reasons = Reasons([""] * n)
    status = np.zeros(n, dtype=np.int8)
    for i, (code, why) in verdicts.items():
        status[i], reasons[i] = code, why
    if len(good) == n:
        return TensionResult(t, feasible, residual, reasons, status)
    t_all = np.full((n, t.shape[1]), np.nan)
    feasible_all = np.zeros(n, dtype=bool)
    residual_all = np.full(n, np.nan)
    t_all[good], feasible_all[good], residual_all[good] = t, feasible, residual
    return TensionResult(t_all, feasible_all, residual_all, reasons, status)


def assess(
    stage: StageResult,
    Ws: FloatArray,
    ws: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    names: Sequence[str],
) -> tuple[FloatArray, BoolArray, FloatArray, dict[int, tuple[TensionStatus, str]]]:
    """Tensions, feasibility, residuals and the verdicts of the infeasible samples.

    An infeasible sample gets the unbounded minimum-norm tensions back.
    """
    n, k, m = Ws.shape
    t = stage.tensions
    scale = row_norms(ws)
    scale = np.where(scale > 0, scale, 1.0)
    residual = row_norms(np.einsum("nkm,nm->nk", Ws, t) - ws) / scale
    lo_tol, hi_tol = tolerant(lo, hi)
    within = ((t >= lo_tol) & (t <= hi_tol)).all(axis=1)
    feasible = stage.done & within & (residual <= RESIDUAL_TOL)
    bad = np.flatnonzero(~feasible)
    verdicts: dict[int, tuple[TensionStatus, str]] = {}
    if bad.size:
        t[bad] = stage.unbounded[bad]
        residual[bad] = row_norms(np.einsum("nkm,nm->nk", Ws[bad], t[bad]) - ws[bad]) / scale[bad]
        for j in bad.tolist():
            verdicts[j] = explain(
                t[j],
                bool(stage.solvable[j]),
                m > k,
                lo[j],
                hi[j],
                float(residual[j]),
                stage.status.get(j, ""),
                Ws[j],
                names,
            )
    return t, feasible, residual, verdicts
