"""Bounded tension distribution: min ||t||_D^2 s.t. W t = w, t_min <= t <= t_max.

:class:`TensionDistributor` solves a batch of these small QPs in three stages:

1. the unbounded minimum-norm solution ``t = D^-1 W^T (W D^-1 W^T)^-1 w``,
   vectorised over the batch; samples whose solution lies within the bounds
   are done (no QP);
2. a primal-dual active-set iteration (vectorised over the batch), started
   from the bounds that stage 1 violates; each iterate solves the equality
   QP on the current free set exactly, so a converged sample satisfies
   ``W t = w`` to rounding error and the KKT sign conditions exactly;
3. the rest go to one persistent OSQP problem (set up once, then ``update``
   of the matrix values and bounds and a warm start per sample); OSQP's
   active set is then polished exactly by stage 2's equality solve, because
   OSQP alone meets ``W t = w`` only to its tolerances (1e-3 by default).

A sample is *feasible* only when the returned tensions satisfy the bounds
and ``||W t - w|| <= tol ||w||``; an infeasible sample keeps the unbounded
minimum-norm tensions (which balance the wrench but break a bound) and a
reason that names the cable, its value and the violated bound.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import osqp
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray
from scipy.linalg.lapack import dposv

from cablekit.errors import TensionBoundsError

__all__ = ["TensionDistributor", "TensionResult"]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Relative equilibrium tolerance of a feasible sample, ||W t - w|| / ||w|| [-].
RESIDUAL_TOL = 1e-9
#: Bound tolerance relative to max(1, |bound|) [-].
BOUND_TOL = 1e-9
#: Condition number above which an active-set system counts as singular [-].
MAX_CONDITION = 1e12
#: Iterations of the primal-dual active-set stage.
ACTIVE_SET_ITERATIONS = 12


class TensionResult(NamedTuple):
    """Tensions of a batch of tension-distribution problems.

    Attributes:
        tensions: ``(n, m)`` cable tensions [N].
        feasible: ``(n,)`` True where the tensions are within the bounds and
            balance the wrench to the tolerance.
        residual: ``(n,)`` relative equilibrium residual ||W t - w|| / ||w|| [-]
            (absolute [N] where w = 0).
        reason: Per sample, ``""`` when feasible, else why (cable, value, bound).
    """

    tensions: FloatArray
    feasible: BoolArray
    residual: FloatArray
    reason: list[str]


def _as_bounds(value: ArrayLike, m: int, what: str) -> FloatArray:
    arr = np.broadcast_to(np.asarray(value, dtype=float), (m,)).copy()
    if np.isnan(arr).any():
        raise TensionBoundsError(f"{what} contains NaN: {arr.tolist()}; bounds must be numbers")
    return arr


def _tolerant(lo: FloatArray, hi: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Bounds widened by the bound tolerance (relative to max(1, |bound|))."""
    tol_lo = BOUND_TOL * np.maximum(1.0, np.abs(np.nan_to_num(lo, neginf=0.0)))
    tol_hi = BOUND_TOL * np.maximum(1.0, np.abs(np.nan_to_num(hi, posinf=0.0)))
    return lo - tol_lo, hi + tol_hi


class TensionDistributor:
    """Minimum (weighted) 2-norm cable tensions within bounds for given wrenches.

    Args:
        num_cables: Number of cables m.
        t_min: Lower tension bounds, scalar or ``(m,)`` [N].
        t_max: Upper tension bounds, scalar or ``(m,)`` [N] (``inf`` allowed).
        weights: Positive weights d of the objective sum d_i t_i^2, scalar or
            ``(m,)`` [1/N^2]; default all ones.
        cable_names: Names used in the infeasibility reasons (default c1..cm).

    Raises:
        TensionBoundsError: A bound with t_min > t_max, NaN bounds, or a weight <= 0.
    """

    def __init__(
        self,
        num_cables: int,
        t_min: ArrayLike,
        t_max: ArrayLike,
        weights: ArrayLike | None = None,
        *,
        cable_names: Sequence[str] | None = None,
    ) -> None:
        m = int(num_cables)
        if m < 1:
            raise TensionBoundsError(f"num_cables must be >= 1, got {num_cables}")
        self.num_cables = m
        self.cable_names = (
            list(cable_names) if cable_names is not None else [f"c{i + 1}" for i in range(m)]
        )
        if len(self.cable_names) != m:
            raise TensionBoundsError(
                f"cable_names has {len(self.cable_names)} names; num_cables = {m}"
            )
        self.t_min = _as_bounds(t_min, m, "t_min")
        self.t_max = _as_bounds(t_max, m, "t_max")
        bad = self.t_min > self.t_max
        if bad.any():
            i = int(np.argmax(bad))
            raise TensionBoundsError(
                f"cable {self.cable_names[i]!r}: t_min = {self.t_min[i]} N > t_max = "
                f"{self.t_max[i]} N; valid: t_min <= t_max"
            )
        d = _as_bounds(1.0 if weights is None else weights, m, "weights")
        if (d <= 0).any() or not np.isfinite(d).all():
            i = int(np.argmax((d <= 0) | ~np.isfinite(d)))
            raise TensionBoundsError(
                f"cable {self.cable_names[i]!r}: weight {d[i]} is not valid; weights must be "
                "finite and > 0"
            )
        self.weights = d
        self._d_inv = 1.0 / d
        self._unit_weights = bool((d == 1.0).all())
        self._lo_tol, self._hi_tol = _tolerant(self.t_min, self.t_max)
        self._solver: osqp.OSQP | None = None
        self._shape: tuple[int, int] | None = None
        self._last_x: FloatArray | None = None
        self._last_y: FloatArray | None = None
        #: Status string of the last OSQP solve ("" before any).
        self.last_status = ""
        #: Number of samples solved by each stage in the last call (for benchmarks).
        self.stats = {"direct": 0, "active_set": 0, "osqp": 0}

    # -- public ------------------------------------------------------------

    def solve(
        self,
        W: ArrayLike,
        w: ArrayLike,
        bounds: tuple[ArrayLike, ArrayLike] | None = None,
    ) -> TensionResult:
        """Solve min sum d_i t_i^2 s.t. W t = w, t_min <= t <= t_max.

        Args:
            W: Wrench matrix ``(k, m)`` or ``(n, k, m)`` [-, m].
            w: Required wrench ``(k,)`` or ``(n, k)`` [N, N m].
            bounds: Optional per-sample ``(t_min, t_max)``, each broadcastable
                to ``(n, m)`` [N], replacing the constructor's bounds for this
                call (sequential QPs change them at every iteration).

        Returns:
            A :class:`TensionResult` with a leading sample axis ``n`` (1 for
            unbatched input).

        Raises:
            TensionBoundsError: Shapes that do not fit, or non-finite entries.
        """
        if (
            bounds is None
            and isinstance(W, np.ndarray)
            and isinstance(w, np.ndarray)
            and W.ndim == 2
            and W.shape[0] < W.shape[1] == self.num_cables
            and w.shape == W.shape[:1]
            and W.dtype == w.dtype == np.float64
            and np.isfinite(W).all()
            and np.isfinite(w).all()
        ):
            # one pose, as a control loop calls it: skip the batch machinery
            fast = self._solve_single(W, w)
            if fast is not None:
                return fast
        Ws, ws = self._check(W, w)
        n, k, m = Ws.shape
        lo, hi = self._sample_bounds(bounds, n)
        scale = np.linalg.norm(ws, axis=1)
        scale = np.where(scale > 0, scale, 1.0)
        self.stats = {"direct": 0, "active_set": 0, "osqp": 0}

        free = np.ones((n, m), dtype=bool)
        zero = np.zeros((n, m), dtype=bool)
        t, _, ok = self._equality_solve(Ws, ws, free, zero, zero, lo, hi)
        inside = ok & self._within(t, lo, hi)
        self.stats["direct"] = int(inside.sum())
        t_unbounded = t.copy()
        done = inside.copy()

        todo = np.flatnonzero(~done & ok & (m > k))
        if todo.size:
            t0 = t[todo]
            t_as, conv = self._active_set(
                Ws[todo], ws[todo], t0 < lo[todo], t0 > hi[todo], lo[todo], hi[todo]
            )
            t[todo[conv]] = t_as[conv]
            done[todo[conv]] = True
            self.stats["active_set"] = int(conv.sum())

        statuses: dict[int, str] = {}
        for i in np.flatnonzero(~done & (m > k)):
            ti = self._osqp(Ws[i], ws[i], lo[i], hi[i])
            statuses[int(i)] = self.last_status
            if ti is not None:
                t[i] = ti
                done[i] = True
                self.stats["osqp"] += 1

        residual = np.linalg.norm(np.einsum("nkm,nm->nk", Ws, t) - ws, axis=1) / scale
        feasible = done & self._within(t, lo, hi) & (residual <= RESIDUAL_TOL)
        reasons = []
        for i in range(n):
            if feasible[i]:
                reasons.append("")
                continue
            t[i] = t_unbounded[i]
            status = statuses.get(i, "")
            reasons.append(self._reason(t_unbounded[i], bool(ok[i]), m > k, lo[i], hi[i], status))
        residual = np.linalg.norm(np.einsum("nkm,nm->nk", Ws, t) - ws, axis=1) / scale
        return TensionResult(t, feasible, residual, reasons)

    # -- stages ------------------------------------------------------------

    def _check(self, W: ArrayLike, w: ArrayLike) -> tuple[FloatArray, FloatArray]:
        Wa = np.asarray(W, dtype=float)
        wa = np.asarray(w, dtype=float)
        m = self.num_cables
        if Wa.ndim == 2:
            Wa = Wa[None]
        if wa.ndim == 1:
            wa = wa[None]
        if Wa.ndim != 3 or Wa.shape[2] != m or wa.ndim != 2 or wa.shape != Wa.shape[:2]:
            raise TensionBoundsError(
                f"W must be (k, {m}) or (n, k, {m}) and w (k,) or (n, k) to match; got W "
                f"{np.shape(W)} and w {np.shape(w)}"
            )
        for name, arr in (("W", Wa), ("w", wa)):
            if not np.isfinite(arr).all():
                idx = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
                raise TensionBoundsError(
                    f"{name} has a non-finite entry {arr[idx]} at index {idx}; entries must be "
                    "finite"
                )
        return Wa, wa

    def _solve_single(self, W: FloatArray, w: FloatArray) -> TensionResult | None:
        """One sample with the constructor's bounds: stages 1-2 on plain 2-D arrays.

        The same mathematics as the batched stages with less overhead per call
        (a control loop solves one pose at a time); None hands the sample to
        the general path (singular system, no convergence, or OSQP needed).
        """
        lo, hi, lo_tol, hi_tol = self.t_min, self.t_max, self._lo_tol, self._hi_tol
        Wd = W if self._unit_weights else W * self._d_inv
        # LAPACK's Cholesky solve directly: ~1 us against ~4 us for np.linalg.solve
        _, lam, info = dposv(Wd @ W.T, w)
        if info != 0:
            return None
        t = lam @ Wd
        stage = "direct"
        below, above = t < lo_tol, t > hi_tol
        if (below | above).any():
            stage = "active_set"
            at_lo, at_hi = below, above
            for _ in range(ACTIVE_SET_ITERATIONS):
                fixed = np.where(at_lo, lo, 0.0) + np.where(at_hi, hi, 0.0)
                Wd = W * np.where(at_lo | at_hi, 0.0, self._d_inv)
                _, lam, info = dposv(Wd @ W.T, w - W @ fixed)
                if info != 0:
                    return None
                t = fixed + lam @ Wd
                free = ~(at_lo | at_hi)
                viol_lo = free & (t < lo_tol)
                viol_hi = free & (t > hi_tol)
                wl = lam @ W
                tol = -1e-12 * np.maximum(1.0, np.abs(wl))
                bad_lo = at_lo & (self.weights * lo - wl < tol)
                bad_hi = at_hi & (wl - self.weights * hi < tol)
                if not (viol_lo | viol_hi | bad_lo | bad_hi).any():
                    break
                at_lo = (at_lo & ~bad_lo) | viol_lo
                at_hi = (at_hi & ~bad_hi) | viol_hi
            else:
                return None
            if (t < lo_tol).any() or (t > hi_tol).any():
                return None
        r = W @ t - w
        ww = float(w @ w)
        residual = math.sqrt(float(r @ r) / ww) if ww > 0 else math.sqrt(float(r @ r))
        if residual > RESIDUAL_TOL:
            return None
        self.stats = {"direct": 0, "active_set": 0, "osqp": 0}
        self.stats[stage] = 1
        return TensionResult(t[None], np.ones(1, dtype=bool), np.array([residual]), [""])

    def _sample_bounds(
        self, bounds: tuple[ArrayLike, ArrayLike] | None, n: int
    ) -> tuple[FloatArray, FloatArray]:
        m = self.num_cables
        if bounds is None:
            return np.broadcast_to(self.t_min, (n, m)), np.broadcast_to(self.t_max, (n, m))
        try:
            lo = np.broadcast_to(np.asarray(bounds[0], dtype=float), (n, m))
            hi = np.broadcast_to(np.asarray(bounds[1], dtype=float), (n, m))
        except ValueError:
            raise TensionBoundsError(
                f"bounds must broadcast to ({n}, {m}); got shapes {np.shape(bounds[0])} and "
                f"{np.shape(bounds[1])}"
            ) from None
        bad = ~(lo <= hi)
        if bad.any():
            s, i = (int(x) for x in np.argwhere(bad)[0])
            raise TensionBoundsError(
                f"cable {self.cable_names[i]!r} (sample {s}): t_min = {lo[s, i]} N > t_max = "
                f"{hi[s, i]} N; valid: t_min <= t_max"
            )
        return lo, hi

    @staticmethod
    def _within(t: FloatArray, lo: FloatArray, hi: FloatArray) -> BoolArray:
        lo_tol, hi_tol = _tolerant(lo, hi)
        return np.asarray(((t >= lo_tol) & (t <= hi_tol)).all(axis=-1))

    def _equality_solve(
        self,
        Ws: FloatArray,
        ws: FloatArray,
        free: BoolArray,
        at_lo: BoolArray,
        at_hi: BoolArray,
        lo: FloatArray,
        hi: FloatArray,
    ) -> tuple[FloatArray, FloatArray, BoolArray]:
        """Exact minimiser with the fixed cables at their bounds.

        Returns:
            The tensions ``(n, m)``, the scaled multipliers ``(n, k)`` (with
            D t_free = W_free^T lam) and whether each system was solvable.
        """
        fixed = np.where(at_lo, lo, 0.0) + np.where(at_hi, hi, 0.0)
        rhs = ws - np.einsum("nkm,nm->nk", Ws, fixed)
        scale = free / self.weights  # (n, m): D_F^-1 on the free set, 0 elsewhere
        Wd = Ws * scale[:, None, :]
        M = np.einsum("nkm,njm->nkj", Wd, Ws)
        eig = np.linalg.eigvalsh(M)
        ok = eig[:, 0] > eig[:, -1] / MAX_CONDITION
        t = np.full_like(fixed, np.nan)
        lam = np.zeros_like(ws)
        if ok.any():
            lam[ok] = np.linalg.solve(M[ok], rhs[ok][..., None])[..., 0]
            t[ok] = fixed[ok] + np.einsum("nkm,nk->nm", Wd[ok], lam[ok])
        singular = ~ok
        if singular.any():
            # Fewer free cables than wrench components (or a singular pose): the
            # system may still be consistent; take the minimum-norm solution and
            # keep it only where it balances the wrench.
            pinv = np.linalg.pinv(M[singular], rcond=1.0 / MAX_CONDITION)
            lam[singular] = np.einsum("nkj,nj->nk", pinv, rhs[singular])
            t[singular] = fixed[singular] + np.einsum("nkm,nk->nm", Wd[singular], lam[singular])
            err = np.linalg.norm(
                np.einsum("nkm,nm->nk", Ws[singular], t[singular]) - ws[singular], axis=1
            )
            size = np.maximum(np.linalg.norm(ws[singular], axis=1), 1.0)
            consistent = err <= RESIDUAL_TOL * size
            ok[singular] = consistent
            t[np.flatnonzero(singular)[~consistent]] = np.nan
        return t, lam, ok

    def _active_set(
        self,
        Ws: FloatArray,
        ws: FloatArray,
        at_lo: BoolArray,
        at_hi: BoolArray,
        lo: FloatArray,
        hi: FloatArray,
    ) -> tuple[FloatArray, BoolArray]:
        """Primal-dual active-set iteration from the given fixed bounds."""
        d = self.weights
        t = np.full(at_lo.shape, np.nan)
        conv = np.zeros(len(ws), dtype=bool)
        for _ in range(ACTIVE_SET_ITERATIONS):
            free = ~(at_lo | at_hi)
            t, lam, ok = self._equality_solve(Ws, ws, free, at_lo, at_hi, lo, hi)
            # bound multipliers (halved) from the stationarity D t - W^T lam = mu_lo - mu_hi
            wl = np.einsum("nkm,nk->nm", Ws, lam)
            mu_lo = d * lo - wl  # >= 0 at an optimal lower bound
            mu_hi = wl - d * hi  # >= 0 at an optimal upper bound
            tol = 1e-12 * np.maximum(1.0, np.abs(wl))
            viol_lo = free & (t < lo)
            viol_hi = free & (t > hi)
            bad_lo = at_lo & (mu_lo < -tol)
            bad_hi = at_hi & (mu_hi < -tol)
            conv = ok & ~(viol_lo | viol_hi | bad_lo | bad_hi).any(axis=1)
            if conv.all():
                break
            new_lo = (at_lo & ~bad_lo) | viol_lo
            new_hi = (at_hi & ~bad_hi) | viol_hi
            keep = conv | ~ok
            at_lo = np.where(keep[:, None], at_lo, new_lo)
            at_hi = np.where(keep[:, None], at_hi, new_hi)
        return t, conv & self._within(t, lo, hi)

    def _osqp(
        self, W: FloatArray, w: FloatArray, lo: FloatArray, hi: FloatArray
    ) -> FloatArray | None:
        """One OSQP solve (persistent problem), polished exactly; None if it fails.

        The QP is posed in the null space of W, the usual form for cable
        robots: with s = D^(1/2) t, the minimum-norm particular solution s0 and
        an orthonormal null-space basis N of W D^(-1/2), every t = D^(-1/2)(s0 + N z)
        balances the wrench and ||s||^2 = ||s0||^2 + ||z||^2, so OSQP solves
        min ||z||^2 s.t. lo <= D^(-1/2)(s0 + N z) <= hi: identity Hessian,
        orthonormal constraint columns, no equality rows (the direct form with
        W t = w as rows is badly conditioned for small wrenches and stalls).
        """
        k, m = W.shape
        root = np.sqrt(self._d_inv)
        u, sv, vt = np.linalg.svd(W * root)
        rank = int((sv > sv[0] / MAX_CONDITION).sum()) if sv.size and sv[0] > 0 else 0
        t0 = root * (vt[:rank].T @ ((u[:, :rank].T @ w) / sv[:rank]))
        scale = max(float(np.linalg.norm(w)), 1.0)
        if rank == m or np.linalg.norm(W @ t0 - w) > RESIDUAL_TOL * scale:
            self.last_status = "no null space" if rank == m else "inconsistent wrench"
            return None
        A = vt[rank:].T * root[:, None]  # (m, m - rank)
        lower, upper = lo - t0, hi - t0
        dim = m - rank
        if self._solver is None or self._shape != (m, dim):
            self._solver = osqp.OSQP()
            self._solver.setup(
                sp.csc_matrix(2.0 * np.eye(dim)),
                np.zeros(dim),
                self._dense_csc(A),
                lower,
                upper,
                verbose=False,
                eps_abs=1e-9,
                eps_rel=1e-9,
                max_iter=20000,
                polishing=True,
            )
            self._shape = (m, dim)
            self._last_x = self._last_y = None
        else:
            # column-major values of the dense pattern set up by _dense_csc
            self._solver.update(Ax=A.T.ravel(), l=lower, u=upper)
        if self._last_x is not None:
            self._solver.warm_start(x=self._last_x, y=self._last_y)
        res = self._solver.solve(raise_error=False)
        self.last_status = str(res.info.status)
        if res.x is None or not np.isfinite(res.x).all():
            self._last_x = self._last_y = None
            return None
        z, y = np.array(res.x), np.array(res.y)
        self._last_x, self._last_y = z, y
        x = t0 + A @ z
        # Polish OSQP's active set exactly: the bounds OSQP (almost) meets are
        # fixed and the equality problem on the free cables is solved exactly.
        gap = 1e-6 * np.maximum(1.0, np.abs(x))
        at_lo = (x - lo < gap) & np.isfinite(lo)
        at_hi = (hi - x < gap) & ~at_lo & np.isfinite(hi)
        lo_tol, hi_tol = _tolerant(lo, hi)
        for _ in range(m):
            # OSQP's point is near-optimal: a free cable the exact solve pushes
            # past a bound belongs at that bound (primal-only refinement).
            free = ~(at_lo | at_hi)
            t_eq, _, ok = self._equality_solve(
                W[None], w[None], free[None], at_lo[None], at_hi[None], lo[None], hi[None]
            )
            if not ok[0]:
                break
            below, above = free & (t_eq[0] < lo_tol), free & (t_eq[0] > hi_tol)
            if not (below | above).any():
                return t_eq[0]
            at_lo, at_hi = at_lo | below, at_hi | above
        t_as, conv = self._active_set(
            W[None], w[None], at_lo[None], at_hi[None], lo[None], hi[None]
        )
        return t_as[0] if conv[0] else None

    @staticmethod
    def _dense_csc(A: FloatArray) -> sp.csc_matrix:
        """CSC with every entry structural (so later value updates keep the pattern)."""
        rows, cols = A.shape
        indptr = np.arange(0, rows * (cols + 1), rows)
        indices = np.tile(np.arange(rows), cols)
        return sp.csc_matrix((A.T.ravel().copy(), indices, indptr), shape=A.shape)

    def _reason(
        self,
        t: FloatArray,
        solvable: bool,
        redundant: bool,
        lo: FloatArray,
        hi: FloatArray,
        status: str,
    ) -> str:
        if not solvable:
            return (
                "the wrench matrix W is rank deficient (a singular pose); no tensions balance "
                "the wrench"
            )
        below = lo - t
        above = t - hi
        i = int(np.argmax(np.maximum(below, above)))
        if below[i] >= above[i]:
            what = f"{t[i]:.6g} N, below its minimum {lo[i]:.6g} N"
        else:
            what = f"{t[i]:.6g} N, above its maximum {hi[i]:.6g} N"
        where = (
            "no tensions within the bounds balance the wrench (outside the wrench-feasible "
            "workspace)"
        )
        lead = "minimum-norm tension" if redundant else "tension"
        solver = ""
        if status and "infeasible" not in status.lower():
            solver = f" (the QP solver ended with {status})"
        return f"cable {self.cable_names[i]!r}: {lead} {what}; {where}{solver}"
