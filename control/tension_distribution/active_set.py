"""The exact stages: the equality solve on a free set and the primal-dual active set.

:func:`equality_solve` is the minimiser of the objective with some cables
fixed at their bounds and ``W t = w`` (stage 1 with no cable fixed: the
unbounded minimum-norm tensions ``t = D^-1 W^T (W D^-1 W^T)^-1 w``).
:func:`active_set` iterates it, moving cables between the free set and the
bounds until the KKT sign conditions hold, so a converged sample satisfies
``W t = w`` to rounding error. Both are vectorised over the samples with one
LAPACK call per sample.
"""

from __future__ import annotations

import numpy as np

from cablekit.arrays import BoolArray, FloatArray
from cablekit.control.tension_distribution.problem import (
    MAX_CONDITION,
    RESIDUAL_TOL,
    Objective,
    per_matrix,
    row_norms,
    tolerant,
)

#: Iterations of the primal-dual active-set stage.
ACTIVE_SET_ITERATIONS = 12


def equality_solve(
    objective: Objective,
    Ws: FloatArray,
    ws: FloatArray,
    at_lo: BoolArray,
    at_hi: BoolArray,
    lo: FloatArray,
    hi: FloatArray,
) -> tuple[FloatArray, FloatArray, BoolArray]:
    """Exact minimiser with the fixed cables at their bounds.

    Returns:
        The tensions ``(n, m)`` [N] (NaN where no solution balances the
        wrench), the scaled multipliers ``(n, k)`` (with D t_free =
        W_free^T lam) and whether each system was solvable.
    """
    n, k, _ = Ws.shape
    fixed = np.where(at_lo, lo, 0.0) + np.where(at_hi, hi, 0.0)
    rhs = ws - np.einsum("nkm,nm->nk", Ws, fixed)
    fixed_any = at_lo | at_hi
    if objective.unit and not fixed_any.any():
        Wd = Ws  # = Ws * 1.0 exactly, without an (n, k, m) copy
    else:
        Wd = Ws * (~fixed_any * objective.inverse)[:, None, :]  # W D_F^-1, zero on fixed cables
    M = np.einsum("nkm,njm->nkj", Wd, Ws)
    finite = np.isfinite(M).all(axis=(1, 2)) & np.isfinite(rhs).all(axis=1)
    eig = np.full((n, k), np.nan)
    if finite.all():
        eig = per_matrix(np.linalg.eigvalsh, M, None, (k,))
    elif finite.any():
        eig[finite] = per_matrix(np.linalg.eigvalsh, M[finite], None, (k,))
    ok = eig[:, 0] > eig[:, -1] / MAX_CONDITION
    singular = np.flatnonzero(~ok & finite)
    M_singular, rhs_singular = M[singular], rhs[singular]
    if not ok.all():
        # identity placeholders keep the stack whole: no copies of the solvable rows
        M[~ok] = np.eye(k)
        rhs[~ok] = 0.0
    lam = per_matrix(np.linalg.solve, M, rhs, (k, 1))[..., 0]
    t = fixed + np.einsum("nkm,nk->nm", Wd, lam)
    if singular.size:
        _minimum_norm(Ws, ws, Wd, fixed, M_singular, rhs_singular, singular, t, lam, ok)
    ok &= np.isfinite(t).all(axis=1)
    t[~ok] = np.nan
    lam[~ok] = 0.0
    return t, lam, ok


def _minimum_norm(
    Ws: FloatArray,
    ws: FloatArray,
    Wd: FloatArray,
    fixed: FloatArray,
    M: FloatArray,
    rhs: FloatArray,
    singular: np.ndarray,
    t: FloatArray,
    lam: FloatArray,
    ok: BoolArray,
) -> None:
    """Fill ``t``, ``lam`` and ``ok`` of the ``singular`` samples in place.

    Fewer free cables than wrench components (or a singular pose): the
    system may still be consistent; take the minimum-norm solution and keep
    it only where it balances the wrench.
    """
    pinv = per_matrix(lambda a: np.linalg.pinv(a, rcond=1.0 / MAX_CONDITION), M, None, M.shape[1:])
    lam[singular] = np.einsum("nkj,nj->nk", pinv, rhs)
    t[singular] = fixed[singular] + np.einsum("nkm,nk->nm", Wd[singular], lam[singular])
    err = row_norms(np.einsum("nkm,nm->nk", Ws[singular], t[singular]) - ws[singular])
    size = np.maximum(row_norms(ws[singular]), 1.0)  # an overflow made this check vacuous
    ok[singular] = err <= RESIDUAL_TOL * size


def active_set(
    objective: Objective,
    Ws: FloatArray,
    ws: FloatArray,
    at_lo: BoolArray,
    at_hi: BoolArray,
    lo: FloatArray,
    hi: FloatArray,
) -> tuple[FloatArray, BoolArray]:
    """Primal-dual active-set iteration from the given fixed bounds.

    Only the samples still open are iterated; a sample leaves when it
    converges or its free-set system is singular.

    Returns:
        The tensions ``(n, m)`` [N] (NaN where not converged) and whether
        each sample converged to tensions within the bounds.
    """
    d = objective.weights
    n, m = at_lo.shape
    at_lo, at_hi = at_lo.copy(), at_hi.copy()
    t = np.full((n, m), np.nan)
    conv = np.zeros(n, dtype=bool)
    live = np.arange(n)
    for _ in range(ACTIVE_SET_ITERATIONS):
        a_lo, a_hi, l_lo, l_hi = at_lo[live], at_hi[live], lo[live], hi[live]
        W_l = Ws[live]
        tl, lam, ok = equality_solve(objective, W_l, ws[live], a_lo, a_hi, l_lo, l_hi)
        free = ~(a_lo | a_hi)
        # bound multipliers (halved) from the stationarity D t - W^T lam = mu_lo - mu_hi
        wl = np.einsum("nkm,nk->nm", W_l, lam)
        tol = 1e-12 * np.maximum(1.0, np.abs(wl))
        viol_lo = free & (tl < l_lo)
        viol_hi = free & (tl > l_hi)
        bad_lo = a_lo & (d * l_lo - wl < -tol)
        bad_hi = a_hi & (wl - d * l_hi < -tol)
        c = ok & ~(viol_lo | viol_hi | bad_lo | bad_hi).any(axis=1)
        t[live[c]] = tl[c]
        conv[live[c]] = True
        step = ok & ~c
        at_lo[live[step]] = ((a_lo & ~bad_lo) | viol_lo)[step]
        at_hi[live[step]] = ((a_hi & ~bad_hi) | viol_hi)[step]
        live = live[step]
        if live.size == 0:
            break
    lo_tol, hi_tol = tolerant(lo, hi)
    return t, conv & ((t >= lo_tol) & (t <= hi_tol)).all(axis=1)
