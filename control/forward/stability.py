"""Stability of a held-cable equilibrium, and the result of a held-cable solve.

The tangent stiffness ``K = -J^T (d r / d twist) J`` (the Hessian of the
potential energy in q at an equilibrium of a 6-DOF platform) is positive
definite at a stable equilibrium: its smallest eigenvalue is above
:data:`STABLE_TOL` times its largest.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from cablekit.arrays import BoolArray, FloatArray
from cablekit.control.forward.problem import Task
from cablekit.control.forward.result import ForwardResult, outcomes
from cablekit.kinematics.batch_linalg import row_norm

__all__ = ["STABLE_TOL", "held_result", "tangent_stiffness"]

#: Smallest eigenvalue relative to the largest that counts as positive [-].
STABLE_TOL = 1e-10


class HeldCables(Protocol):
    """The cable state of a held-cable evaluation, as the result reports it."""

    @property
    def tensions(self) -> FloatArray:
        """``(n, m)`` tension at the attachments [N]."""

    @property
    def anchor_tensions(self) -> FloatArray:
        """``(n, m)`` tension at the anchors [N]."""

    @property
    def residual(self) -> FloatArray:
        """``(n,)`` relative residual [-]."""

    @property
    def lengths(self) -> FloatArray:
        """``(n, m)`` stretched lengths [m]."""


def tangent_stiffness(
    K: FloatArray, converged: BoolArray
) -> tuple[FloatArray, FloatArray, BoolArray]:
    """Eigenvalues ``(n, nv)`` of ``-sym(K)`` for ``K = dR/dq``, the asymmetry, and stability."""
    n, nv = K.shape[0], K.shape[1]
    Ks = 0.5 * (K + K.transpose(0, 2, 1))
    stiff = -Ks  # K = -dR/dq
    with np.errstate(invalid="ignore"):
        asym = row_norm((K - K.transpose(0, 2, 1)).reshape(n, -1)) / row_norm(K.reshape(n, -1))
    eig = np.full((n, nv), np.nan)
    fin = np.isfinite(stiff).all(axis=(1, 2))
    if fin.any():
        eig[fin] = np.linalg.eigvalsh(stiff[fin])
    with np.errstate(invalid="ignore"):
        stable = converged & (eig[:, 0] > STABLE_TOL * np.abs(eig).max(axis=1))
    return eig, np.asarray(asym), np.asarray(stable)


def held_result(
    ev: HeldCables,
    K: FloatArray,
    q: FloatArray,
    task: Task,
    converged: BoolArray,
    iterations: NDArray[np.int_],
    model: str,
) -> ForwardResult:
    """The result of a held-cable solve: stability from ``K = dR/dq`` ``(n, nv, nv)``."""
    eig, asym, stable = tangent_stiffness(K, converged)
    nan = ~converged
    reason, status = outcomes(converged, stable, task.reasons)
    return ForwardResult(
        q=q,
        tensions=np.where(nan[:, None], np.nan, ev.tensions),
        anchor_tensions=np.where(nan[:, None], np.nan, ev.anchor_tensions),
        residual=np.where(task.ok, ev.residual, np.nan),
        converged=converged,
        stable=stable,
        reason=reason,
        iterations=iterations,
        stiffness=eig,
        asymmetry=asym,
        lengths=np.where(nan[:, None], np.nan, ev.lengths),
        model=model,
        status=status,
    )
