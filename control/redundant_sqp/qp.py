"""The box-constrained QPs of both phases: Gauss-Newton and Newton steps within the box.

Both are tension distributions (a least-norm or diagonal-Hessian objective,
the linearised balance as ``W t = w``, the box as bounds), solved by one
:class:`~cablekit.control.tension_distribution.TensionDistributor`; a
Gauss-Newton step whose balance the box does not allow falls back to a
damped bounded least-squares solve (scipy's BVLS) for that sample.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import lsq_linear

from cablekit.arrays import BoolArray, FloatArray
from cablekit.control.tension_distribution import TensionDistributor

#: Levenberg-Marquardt damping relative to the mean squared Jacobian entry
#: [-]: each step cuts the residual by ~ this over sigma_min^2 / |J|^2.
LM_DAMPING = 1e-10


class BoxQPs:
    """The box-constrained QPs of both phases, solved by one tension distributor each.

    Args:
        m: Number of cables (parameters).
        nv: Number of balance rows (the robot's velocity dimension).
    """

    def __init__(self, m: int, nv: int) -> None:
        self.m, self.nv = m, nv
        self.sqp = TensionDistributor(m, -np.inf, np.inf)

    def least_squares(
        self, J: FloatArray, r: FloatArray, low: FloatArray, high: FloatArray
    ) -> tuple[FloatArray, FloatArray, BoolArray]:
        """A Gauss-Newton step within low <= d <= high: (d, r + J d, solved).

        The least-norm d with J d = -r where the box allows one (the QP of
        unit weights), else min |r + J d|^2 + mu |d|^2 over the box.
        """
        k, nv, m = J.shape
        exact = self.sqp.solve(J, -r, bounds=(low, high))
        d = np.clip(exact.tensions, low, high)
        ok = np.asarray(exact.feasible & np.isfinite(d).all(axis=1))
        for j in np.flatnonzero(~ok).tolist():
            d[j], ok[j] = _bounded_least_squares(J[j], r[j], low[j], high[j])
        return d, r + np.einsum("nvm,nm->nv", J, d), ok

    def newton(
        self,
        J: FloatArray,
        r: FloatArray,
        grad: FloatArray,
        h: FloatArray,
        low: FloatArray,
        high: FloatArray,
    ) -> tuple[FloatArray, BoolArray]:
        """Solve min 1/2 sum h_i d_i^2 + grad . d s.t. J d = -r, low <= d <= high: (d, solved)."""
        root = np.sqrt(h)
        shift = grad / h  # z = sqrt(h) (d + shift)
        W = J / root[:, None, :]
        w = -r + np.einsum("nvm,nm->nv", J, shift)
        sol = self.sqp.solve(W, w, bounds=(root * (low + shift), root * (high + shift)))
        d = np.clip(sol.tensions / root - shift, low, high)
        return d, np.asarray(sol.feasible & np.isfinite(d).all(axis=1))


def _bounded_least_squares(
    J: FloatArray, r: FloatArray, low: FloatArray, high: FloatArray
) -> tuple[FloatArray, bool]:
    """Solve min |r + J d|^2 + mu |d|^2 s.t. low <= d <= high for one sample (scipy's BVLS)."""
    nv, m = J.shape
    mu = LM_DAMPING * float(np.einsum("vm,vm->", J, J)) / (nv * m)
    A = np.vstack([J, np.sqrt(mu if mu > 0 else 1.0) * np.eye(m)])
    rhs = np.concatenate([-r, np.zeros(m)])
    try:
        sol = lsq_linear(A, rhs, bounds=(low, high), method="bvls", tol=1e-14)
    except (ValueError, np.linalg.LinAlgError):
        return np.zeros(m), False
    d = np.clip(sol.x, low, high)
    return d, bool(np.isfinite(d).all())
