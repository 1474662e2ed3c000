"""The closed-form single-pose path: stages 1-2 on plain 2-D arrays, Cholesky solves.

A control loop solves one pose at a time with the constructor's bounds;
this path runs the same active-set sequence as the batched stages with less
overhead per call, but a Cholesky solve (LAPACK ``dposv``, ~1 us) instead of
the batched LU: its tensions agree with the batched path to rounding error,
not bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg.lapack import dposv

from cablekit.arrays import BoolArray, FloatArray
from cablekit.control.tension_distribution.active_set import ACTIVE_SET_ITERATIONS
from cablekit.control.tension_distribution.problem import RESIDUAL_TOL, Objective


def solve_single(
    objective: Objective,
    lo: FloatArray,
    hi: FloatArray,
    lo_tol: FloatArray,
    hi_tol: FloatArray,
    W: FloatArray,
    w: FloatArray,
) -> tuple[FloatArray, float, str] | None:
    """One sample ``W`` ``(k, m)``, ``w`` ``(k,)`` within ``lo <= t <= hi`` [N].

    Args:
        objective: The weights.
        lo: t_min ``(m,)`` [N].
        hi: t_max ``(m,)`` [N].
        lo_tol: ``lo`` widened by the bound tolerance [N].
        hi_tol: ``hi`` widened by the bound tolerance [N].
        W: The wrench matrix [-, m].
        w: The wrench [N, N m].

    Returns:
        The tensions ``(m,)`` [N], the relative residual [-] and the stage
        that solved it (``"direct"`` or ``"active_set"``); None hands the
        sample to the general path (non-finite data, a singular system, no
        convergence, or OSQP needed).
    """
    # huge entries (|W| ~ 1e160) overflow W W^T: the NaN that follows makes this
    # path hand the sample on (None); the general path equilibrates first
    with np.errstate(over="ignore", invalid="ignore"):
        Wd = W if objective.unit else W * objective.inverse
        _, lam, info = dposv(Wd @ W.T, w)
        if info != 0:
            return None
        t = lam @ Wd
        stage = "direct"
        at_lo, at_hi = t < lo, t > hi
        if at_lo.any() or at_hi.any():
            stage = "active_set"
            t = _active_set(objective, lo, hi, W, w, at_lo, at_hi)
            if t is None or (t < lo_tol).any() or (t > hi_tol).any():
                return None
        r = W @ t - w
        ww = float(w @ w)
        if not math.isfinite(ww):  # |w| > 1e154: r / |w| needs the general path's norms
            return None
        residual = math.sqrt(float(r @ r) / ww) if ww > 0 else math.sqrt(float(r @ r))
        if not residual <= RESIDUAL_TOL:
            return None
        return t, residual, stage


def _active_set(
    objective: Objective,
    lo: FloatArray,
    hi: FloatArray,
    W: FloatArray,
    w: FloatArray,
    at_lo: BoolArray,
    at_hi: BoolArray,
) -> FloatArray | None:
    """The batched active-set iteration on one sample (None: singular or not converged)."""
    for _ in range(ACTIVE_SET_ITERATIONS):
        fixed = np.where(at_lo, lo, 0.0) + np.where(at_hi, hi, 0.0)
        free = ~(at_lo | at_hi)
        Wd = W * np.where(free, objective.inverse, 0.0)
        _, lam, info = dposv(Wd @ W.T, w - W @ fixed)
        if info != 0:
            return None
        t = fixed + lam @ Wd
        wl = lam @ W
        tol = -1e-12 * np.maximum(1.0, np.abs(wl))
        viol_lo = free & (t < lo)
        viol_hi = free & (t > hi)
        bad_lo = at_lo & (objective.weights * lo - wl < tol)
        bad_hi = at_hi & (wl - objective.weights * hi < tol)
        if not (viol_lo.any() or viol_hi.any() or bad_lo.any() or bad_hi.any()):
            return np.asarray(t)
        at_lo = (at_lo & ~bad_lo) | viol_lo
        at_hi = (at_hi & ~bad_hi) | viol_hi
    return None
