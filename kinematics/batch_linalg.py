"""Small linear algebra over a batch of samples (leading axis n): a norm and a safe solve."""

from __future__ import annotations

import numpy as np

from cablekit.arrays import FloatArray

__all__ = ["row_norm", "solve_each"]


def row_norm(x: FloatArray) -> FloatArray:
    """The Euclidean norm over the last axis of ``x``."""
    return np.asarray(np.sqrt(np.einsum("...k,...k->...", x, x)))


def solve_each(M: FloatArray, b: FloatArray) -> FloatArray:
    """``M^-1 b`` per sample, ``M`` ``(n, k, k)``, ``b`` ``(n, k)``; never raises.

    Where ``M`` is singular (or the solve is not finite) the pseudo-inverse
    gives the minimum-norm least-squares solution; rows with non-finite
    entries get 0.
    """
    with np.errstate(all="ignore"):
        try:
            x = np.linalg.solve(M, b[..., None])[..., 0]
        except np.linalg.LinAlgError:
            x = np.full(b.shape, np.nan)
        bad = ~np.isfinite(x).all(axis=1)
        if bad.any():
            fin = bad & np.isfinite(M).all(axis=(1, 2)) & np.isfinite(b).all(axis=1)
            x[bad] = 0.0
            if fin.any():
                x[fin] = np.einsum("nij,nj->ni", np.linalg.pinv(M[fin]), b[fin])
    return np.asarray(x)
