"""The OSQP stage: the samples the active set leaves, one persistent QP per null-space size.

The QP is posed in the null space of W, the usual form for cable robots:
with s = D^(1/2) t, the minimum-norm particular solution s0 and an
orthonormal null-space basis N of W D^(-1/2), every t = D^(-1/2)(s0 + N z)
balances the wrench and ||s||^2 = ||s0||^2 + ||z||^2, so OSQP solves
min ||z||^2 s.t. lo <= D^(-1/2)(s0 + N z) <= hi: identity Hessian,
orthonormal constraint columns, no equality rows (the direct form with
W t = w as rows is badly conditioned for small wrenches and stalls).

One OSQP problem per null-space dimension is set up once, then ``update``
of the matrix values and bounds; before every solve its state is reset
(step size rho, iterates: zero or the caller's ``start``), so its answer
depends on that sample alone. OSQP meets ``W t = w`` only to its
tolerances, so its active set is polished by the exact stages.
"""

from __future__ import annotations

import numpy as np
import osqp
import scipy.sparse as sp
from osqp.interface import OSQPException

from cablekit.arrays import FloatArray
from cablekit.control.tension_distribution.active_set import active_set, equality_solve
from cablekit.control.tension_distribution.problem import (
    MAX_CONDITION,
    RESIDUAL_TOL,
    Objective,
    row_norms,
    tolerant,
)
from cablekit.errors import SolverError

#: OSQP's infinity: bounds beyond +-1e30 [N] mean "no bound" to OSQP.
OSQP_INFTY = 1e30
#: OSQP step size, reset before every solve so no sample inherits another's [-].
OSQP_RHO = 0.1
#: OSQP settings. No OSQP scaling: it would round-trip the data through every
#: ``update`` (a persistent problem would then remember earlier samples); the
#: constraint rows are equilibrated per sample before OSQP sees them instead.
#: A fixed rho adaptation interval (the default adapts on wall-clock time, which
#: is not reproducible). No OSQP polishing (the exact polish replaces it).
OSQP_SETTINGS: dict[str, float | int | bool] = {
    "verbose": False,
    "eps_abs": 1e-9,
    "eps_rel": 1e-9,
    "max_iter": 20000,
    "polishing": False,
    "scaling": 0,
    "adaptive_rho_interval": 25,
    "rho": OSQP_RHO,
}

#: Settings of the one retry after a stall (statuses in OSQP_RETRY_ON): a
#: smaller initial step and a slower rho adaptation.
OSQP_RETRY: dict[str, float | int | bool] = {
    **OSQP_SETTINGS,
    "rho": 0.01,
    "adaptive_rho_interval": 50,
}
OSQP_RETRY_ON = ("maximum iterations reached", "solved inaccurate", "run time limit reached")

#: OSQP's error codes (``OSQPException.args[0]``), from osqp's ``osqp_error_type``.
_OSQP_ERRORS = {
    1: "data validation",
    2: "settings validation",
    3: "linear system solver initialisation",
    4: "non-convex problem",
    5: "memory allocation",
    6: "workspace not initialised",
}


class _NullSpace:
    """One sample's QP in the null space of W (module docstring), ready for OSQP."""

    def __init__(self, t0: FloatArray, A: FloatArray, rows: FloatArray) -> None:
        self.t0, self.A, self.rows = t0, A, rows  # t = t0 + A z; A's rows scaled by rows

    @property
    def dim(self) -> int:
        return int(self.A.shape[1])


def _null_space(
    objective: Objective, W: FloatArray, w: FloatArray
) -> tuple[_NullSpace | None, str]:
    """The null-space form of one sample, or None and why there is none."""
    k, m = W.shape
    root = np.sqrt(objective.inverse)
    try:
        u, sv, vt = np.linalg.svd(W * root)
    except np.linalg.LinAlgError as exc:
        return None, f"SVD of the wrench matrix failed ({exc})"
    rank = int((sv > sv[0] / MAX_CONDITION).sum()) if sv.size and sv[0] > 0 else 0
    t0 = root * (vt[:rank].T @ ((u[:, :rank].T @ w) / sv[:rank]))
    scale = max(float(row_norms(w[None])[0]), 1.0)
    if rank == m:
        return None, "no null space"
    if not row_norms((W @ t0 - w)[None])[0] <= RESIDUAL_TOL * scale:
        return None, "inconsistent wrench"
    A = vt[rank:].T * root[:, None]  # (m, m - rank)
    size = np.abs(A).max(axis=1)
    rows = np.where(size > 1e-12 * size.max(), 1.0 / size, 1.0)
    return _NullSpace(t0, A, rows), ""


def _dense_csc(A: FloatArray) -> sp.csc_matrix:
    """CSC with every entry structural (so later value updates keep the pattern)."""
    rows, cols = A.shape
    indptr = np.arange(0, rows * (cols + 1), rows)
    indices = np.tile(np.arange(rows), cols)
    return sp.csc_matrix((A.T.ravel().copy(), indices, indptr), shape=A.shape)


class OsqpStage:
    """Persistent OSQP problems of one distributor (one per null-space dimension).

    Args:
        objective: The distributor's weights.

    Attributes:
        last_status: Status string of the last OSQP solve (``""`` before any).
    """

    def __init__(self, objective: Objective) -> None:
        self.objective = objective
        self._solvers: dict[int, osqp.OSQP] = {}
        self.last_status = ""

    def solve(
        self,
        W: FloatArray,
        w: FloatArray,
        lo: FloatArray,
        hi: FloatArray,
        start: FloatArray | None,
    ) -> tuple[FloatArray | None, str]:
        """One sample, retried once with :data:`OSQP_RETRY` after a stall.

        Returns:
            The polished tensions ``(m,)`` [N] (None if OSQP failed) and its status.
        """
        t, status = self.solve_once(W, w, lo, hi, start)
        if t is None and status in OSQP_RETRY_ON:
            # a rare ADMM stall: once more with another step-size schedule
            # (a fresh problem, so nothing carries over to other samples)
            t, status = self.solve_once(W, w, lo, hi, start, settings=OSQP_RETRY)
        return t, status

    def solve_once(
        self,
        W: FloatArray,
        w: FloatArray,
        lo: FloatArray,
        hi: FloatArray,
        start: FloatArray | None,
        settings: dict[str, float | int | bool] | None = None,
    ) -> tuple[FloatArray | None, str]:
        """One OSQP solve, polished exactly; the tensions (None if it fails) and a status.

        ``settings`` (other than the default) solve on a fresh OSQP problem.
        Shifted bounds are clipped to +-OSQP_INFTY, which keeps them ordered.

        Raises:
            SolverError: OSQP failed in a way that no single sample explains.
        """
        qp, why = _null_space(self.objective, W, w)
        if qp is None:
            return None, why
        lower = np.clip(qp.rows * (lo - qp.t0), -OSQP_INFTY, OSQP_INFTY)
        upper = np.clip(qp.rows * (hi - qp.t0), -OSQP_INFTY, OSQP_INFTY)
        x0 = np.zeros(qp.dim)
        if start is not None and np.isfinite(start).all():
            x0 = qp.A.T @ (self.objective.weights * (start - qp.t0))
        res = self._run(qp, lower, upper, x0, settings)
        if isinstance(res, str):
            return None, res
        status = str(res.info.status)
        self.last_status = status
        if status == "primal infeasible" or res.x is None or not np.isfinite(res.x).all():
            return None, status
        return polish(self.objective, W, w, lo, hi, qp.t0 + qp.A @ np.asarray(res.x)), status

    def _run(
        self,
        qp: _NullSpace,
        lower: FloatArray,
        upper: FloatArray,
        x0: FloatArray,
        settings: dict[str, float | int | bool] | None,
    ) -> osqp.interface.OSQPResult | str:
        """OSQP's result, or the status string of an OSQP error of this sample."""
        dim, m = qp.dim, len(qp.t0)
        A_rows = qp.A * qp.rows[:, None]
        try:
            solver = self._solvers.get(dim) if settings is None else None
            if solver is None:
                solver = osqp.OSQP()
                solver.setup(
                    sp.csc_matrix(2.0 * np.eye(dim)),
                    np.zeros(dim),
                    _dense_csc(A_rows),
                    lower,
                    upper,
                    **(OSQP_SETTINGS if settings is None else settings),
                )
                if settings is None:
                    self._solvers[dim] = solver
            else:
                # column-major values of the dense pattern set up by _dense_csc
                solver.update(Ax=A_rows.T.ravel(), l=lower, u=upper)
                solver.update_settings(rho=OSQP_RHO)
            solver.warm_start(x=x0, y=np.zeros(m))
            return solver.solve(raise_error=False)
        except (OSQPException, ValueError) as exc:
            self._solvers.pop(dim, None)
            code = exc.args[0] if exc.args else None
            what = _OSQP_ERRORS.get(code, repr(exc)) if isinstance(code, int) else repr(exc)
            self.last_status = f"OSQP error {code}: {what}"
            return self.last_status
        except Exception as exc:
            self._solvers.pop(dim, None)
            raise SolverError(
                f"OSQP failed on a {m}-cable tension QP with a {dim}-dimensional null space: "
                f"{type(exc).__name__}: {exc}",
                solver="osqp",
                status=str(exc),
            ) from exc


def polish(
    objective: Objective,
    W: FloatArray,
    w: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    x: FloatArray,
) -> FloatArray | None:
    """OSQP's point ``x`` [N] polished exactly (None: the active set did not converge).

    The bounds OSQP (almost) meets are fixed and the equality problem on the
    free cables is solved exactly; a free cable the exact solve pushes past
    a bound belongs at that bound (primal-only refinement, OSQP's point is
    near-optimal); the active-set iteration finishes what that leaves.
    """
    m = len(x)
    gap = 1e-6 * np.maximum(1.0, np.abs(x))
    at_lo = (x - lo < gap) & np.isfinite(lo)
    at_hi = (hi - x < gap) & ~at_lo & np.isfinite(hi)
    lo_tol, hi_tol = tolerant(lo, hi)
    for _ in range(m):
        free = ~(at_lo | at_hi)
        t_eq, _, ok = equality_solve(
            objective, W[None], w[None], at_lo[None], at_hi[None], lo[None], hi[None]
        )
        if not ok[0]:
            break
        below, above = free & (t_eq[0] < lo_tol), free & (t_eq[0] > hi_tol)
        if not (below | above).any():
            return np.asarray(t_eq[0])
        at_lo, at_hi = at_lo | below, at_hi | above
    t_as, conv = active_set(
        objective, W[None], w[None], at_lo[None], at_hi[None], lo[None], hi[None]
    )
    return np.asarray(t_as[0]) if conv[0] else None
