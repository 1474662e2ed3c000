"""Bounded tension distribution: min ||t||_D^2 s.t. W t = w, t_min <= t <= t_max.

:class:`TensionDistributor` solves a batch of these small QPs in three stages:

1. the unbounded minimum-norm solution ``t = D^-1 W^T (W D^-1 W^T)^-1 w``,
   vectorised over the batch; samples whose solution lies within the bounds
   are done (no QP);
2. a primal-dual active-set iteration (vectorised over the samples still
   open), started from the bounds that stage 1 violates; each iterate solves
   the equality QP on the current free set exactly, so a converged sample
   satisfies ``W t = w`` to rounding error and the KKT sign conditions exactly;
3. the rest go, one at a time, to a persistent OSQP problem (set up once per
   null-space dimension, then ``update`` of the matrix values and bounds).
   Before every solve the solver's state is reset (step size rho, iterates:
   zero or the caller's ``start``), so its answer depends on that sample
   alone. OSQP's active set is then polished exactly by stage 2's equality
   solve, because OSQP alone meets ``W t = w`` only to its tolerances.

Every stage computes each sample from that sample's data only, with per-sample
LAPACK calls and element-wise or per-row numpy operations on contiguous
arrays, so a sample's tensions, verdict and reason are bit-identical whether it
is solved in a batch or alone (as a batch of one).

A sample is *feasible* only when the returned tensions satisfy the bounds
and ``||W t - w|| <= tol ||w||``; an infeasible sample keeps the unbounded
minimum-norm tensions (which balance the wrench but break a bound; NaN where no
tensions balance it) and a reason that names the cable, its value and the
violated bound. Bad data in one sample (a non-finite entry, per-sample bounds
with t_min > t_max) makes that sample infeasible, never the whole batch.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np
import osqp
import scipy.sparse as sp
from numpy.typing import ArrayLike
from osqp.interface import OSQPException
from scipy.linalg.lapack import dposv

from cablekit.arrays import BoolArray, FloatArray
from cablekit.errors import SolverError, TensionBoundsError

__all__ = ["TensionDistributor", "TensionResult"]


#: Relative equilibrium tolerance of a feasible sample, ||W t - w|| / ||w|| [-].
RESIDUAL_TOL = 1e-9
#: Bound tolerance relative to max(1, |bound|) [-].
BOUND_TOL = 1e-9
#: Condition number above which an active-set system counts as singular [-].
MAX_CONDITION = 1e12
#: Samples whose largest |W| entry is outside [below, above] are rescaled by a
#: power of two before solving (W W^T must neither overflow nor underflow) [-].
_EQUILIBRATE_ABOVE = 2.0**64
_EQUILIBRATE_BELOW = 2.0**-64
#: Iterations of the primal-dual active-set stage.
ACTIVE_SET_ITERATIONS = 12
#: OSQP's infinity: bounds beyond +-1e30 [N] mean "no bound" to OSQP.
OSQP_INFTY = 1e30
#: OSQP step size, reset before every solve so no sample inherits another's [-].
OSQP_RHO = 0.1
#: OSQP settings. No OSQP scaling: it would round-trip the data through every
#: ``update`` (a persistent problem would then remember earlier samples); the
#: constraint rows are equilibrated per sample before OSQP sees them instead.
#: A fixed rho adaptation interval (the default adapts on wall-clock time, which
#: is not reproducible). No OSQP polishing (the exact polish replaces it).
_OSQP_SETTINGS: dict[str, float | int | bool] = {
    "verbose": False,
    "eps_abs": 1e-9,
    "eps_rel": 1e-9,
    "max_iter": 20000,
    "polishing": False,
    "scaling": 0,
    "adaptive_rho_interval": 25,
    "rho": OSQP_RHO,
}

#: Settings of the one retry after a stall (statuses in _OSQP_RETRY_ON): a
#: smaller initial step and a slower rho adaptation.
_OSQP_RETRY: dict[str, float | int | bool] = {
    **_OSQP_SETTINGS,
    "rho": 0.01,
    "adaptive_rho_interval": 50,
}
_OSQP_RETRY_ON = ("maximum iterations reached", "solved inaccurate", "run time limit reached")

#: OSQP's error codes (``OSQPException.args[0]``), from osqp's ``osqp_error_type``.
_OSQP_ERRORS = {
    1: "data validation",
    2: "settings validation",
    3: "linear system solver initialisation",
    4: "non-convex problem",
    5: "memory allocation",
    6: "workspace not initialised",
}


class TensionResult(NamedTuple):
    """Tensions of a batch of tension-distribution problems.

    Attributes:
        tensions: ``(n, m)`` cable tensions [N]; for an infeasible sample the
            unbounded minimum-norm tensions, NaN where none balance the wrench.
        feasible: ``(n,)`` True where the tensions are within the bounds and
            balance the wrench to the tolerance.
        residual: ``(n,)`` relative equilibrium residual ||W t - w|| / ||w|| [-]
            (absolute [N] where w = 0); NaN where no tensions balance the wrench.
        reason: Per sample, ``""`` when feasible, else why (cable, value, bound).
    """

    tensions: FloatArray
    feasible: BoolArray
    residual: FloatArray
    reason: list[str]


def _as_bounds(value: ArrayLike, m: int, what: str) -> FloatArray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(m, arr)
    elif arr.shape == (m,):
        arr = arr.copy()
    else:
        try:
            arr = np.broadcast_to(arr, (m,)).copy()
        except ValueError:
            raise TensionBoundsError(
                f"{what} has shape {arr.shape}; valid: a scalar or ({m},)"
            ) from None
    if np.isnan(arr).any():
        raise TensionBoundsError(f"{what} contains NaN: {arr.tolist()}; bounds must be numbers")
    return arr


def _row_norms(x: FloatArray) -> FloatArray:
    """Euclidean norm of each row of ``(n, k)`` ``x``, without overflow or underflow.

    The plain norm where it is representable (the same bits as
    ``np.linalg.norm``), else ``max|x| * ||x / max|x|||``.
    """
    with np.errstate(over="ignore"):  # an overflow is redone below
        out = np.linalg.norm(x, axis=1)
    redo = ~np.isfinite(out) | ((out == 0.0) & (x != 0.0).any(axis=1))
    if redo.any():
        big = np.abs(x[redo]).max(axis=1)
        safe = np.where((big > 0) & np.isfinite(big), big, 1.0)
        out[redo] = safe * np.linalg.norm(x[redo] / safe[:, None], axis=1)
    return out


def _equilibrate(Ws: FloatArray, ws: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Scale each sample's ``W`` and ``w`` by one power of two when ``W`` is far from 1.

    ``W t = w`` and the relative residual are invariant to the scaling, and a
    power of two scales exactly, so a sample with entries near the ends of the
    float range (1e300, 1e-300: ``W W^T`` would overflow or underflow) is solved
    like its scaled copy; other samples are not touched.
    """
    if not Ws.size:
        return Ws, ws
    big = np.abs(Ws).max(axis=(1, 2))
    far = (big > _EQUILIBRATE_ABOVE) | ((big < _EQUILIBRATE_BELOW) & (big > 0))
    if not far.any():
        return Ws, ws
    Ws, ws = Ws.copy(), ws.copy()
    factor = np.ldexp(1.0, -np.frexp(big[far])[1])
    Ws[far] *= factor[:, None, None]
    with np.errstate(over="ignore"):
        ws[far] *= factor[:, None]
    return Ws, ws


def _tolerant(lo: FloatArray, hi: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Bounds widened by the bound tolerance (relative to max(1, |bound|)); inf stays inf.

    A finite bound stays finite: one within the tolerance of the float range
    is widened to the range's end, not overflowed to infinity.
    """
    big = float(np.finfo(float).max)
    with np.errstate(over="ignore"):
        wide_lo = lo - BOUND_TOL * np.maximum(1.0, np.abs(lo))
        wide_hi = hi + BOUND_TOL * np.maximum(1.0, np.abs(hi))
    return (
        np.where(np.isfinite(lo), np.maximum(wide_lo, -big), lo),
        np.where(np.isfinite(hi), np.minimum(wide_hi, big), hi),
    )


def _per_matrix(
    fn: Callable[..., FloatArray],
    stack: FloatArray,
    rhs: FloatArray | None,
    shape: tuple[int, ...],
) -> FloatArray:
    """``fn(stack[, rhs])`` over a stack of matrices; one LAPACK rejects gets NaN.

    numpy's stacked linear algebra calls LAPACK once per matrix, so the
    one-at-a-time retry gives the same bits as the stacked call.
    """
    args = (stack,) if rhs is None else (stack, rhs[..., None])
    try:
        return fn(*args)
    except np.linalg.LinAlgError:
        out = np.full((len(stack), *shape), np.nan)
        for i in range(len(stack)):
            with contextlib.suppress(np.linalg.LinAlgError):
                out[i] = fn(*(a[i : i + 1] for a in args))[0]
        return out


class _Batch(NamedTuple):
    """Stage results of :meth:`TensionDistributor._solve_batch` (all ``(n, ...)``)."""

    tensions: FloatArray
    done: BoolArray
    unbounded: FloatArray
    solvable: BoolArray
    status: dict[int, str]


class TensionDistributor:
    """Minimum (weighted) 2-norm cable tensions within bounds for given wrenches.

    Construction only validates and stores the bounds (a few microseconds);
    OSQP is set up on the first sample that needs it.

    Args:
        num_cables: Number of cables m.
        t_min: Lower tension bounds, scalar or ``(m,)`` [N] (``-inf`` allowed).
        t_max: Upper tension bounds, scalar or ``(m,)`` [N] (``inf`` allowed).
        weights: Positive weights d of the objective sum d_i t_i^2, scalar or
            ``(m,)`` [1/N^2]; default all ones.
        cable_names: Names used in the infeasibility reasons (default c1..cm).

    Raises:
        TensionBoundsError: A bound with t_min > t_max, NaN bounds, t_min =
            inf or t_max = -inf, bounds or weights of the wrong shape, or a
            weight <= 0.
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
        for name, arr, bad_value, valid in (
            ("t_min", self.t_min, np.inf, "a finite number or -inf (no lower bound)"),
            ("t_max", self.t_max, -np.inf, "a finite number or inf (no upper bound)"),
        ):
            if (arr == bad_value).any():
                i = int(np.argmax(arr == bad_value))
                raise TensionBoundsError(
                    f"cable {self.cable_names[i]!r}: {name} = {arr[i]} N is not valid; "
                    f"valid: {valid} [N]"
                )
        bad = self.t_min > self.t_max
        if bad.any():
            i = int(np.argmax(bad))
            raise TensionBoundsError(
                f"cable {self.cable_names[i]!r}: t_min = {self.t_min[i]} N > t_max = "
                f"{self.t_max[i]} N; valid: t_min <= t_max"
            )
        if weights is None:
            d = np.ones(m)
            self._unit_weights = True
        else:
            d = _as_bounds(weights, m, "weights")
            if (d <= 0).any() or not np.isfinite(d).all():
                i = int(np.argmax((d <= 0) | ~np.isfinite(d)))
                raise TensionBoundsError(
                    f"cable {self.cable_names[i]!r}: weight {d[i]} is not valid; weights "
                    "must be finite and > 0"
                )
            self._unit_weights = bool((d == 1.0).all())
        self.weights = d
        self._d_inv = 1.0 / d
        self._lo_tol, self._hi_tol = _tolerant(self.t_min, self.t_max)
        self._solvers: dict[int, osqp.OSQP] = {}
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
        start: ArrayLike | None = None,
    ) -> TensionResult:
        """Solve min sum d_i t_i^2 s.t. W t = w, t_min <= t <= t_max.

        Each sample's result depends on that sample's ``W``, ``w``, bounds and
        ``start`` only: it is bit-identical to solving the sample alone as a
        batch of one, ``solve(W[k:k+1], w[k:k+1])``. Unbatched 2-D input with
        the constructor's bounds takes a faster single-pose path (a Cholesky
        instead of an LU solve) that agrees with the batched path to rounding
        error (~1e-12 relative), not bit for bit.

        Args:
            W: Wrench matrix ``(k, m)`` or ``(n, k, m)`` [-, m].
            w: Required wrench ``(k,)`` or ``(n, k)`` [N, N m].
            bounds: Optional per-sample ``(t_min, t_max)``, each broadcastable
                to ``(n, m)`` [N], replacing the constructor's bounds for this
                call (sequential QPs change them at every iteration). A sample
                whose bounds are NaN, have t_min > t_max, t_min = inf or
                t_max = -inf is infeasible. A sample whose ``W`` entries are
                near the ends of the float range is rescaled (exactly, by a
                power of two) before solving; an empty batch (n = 0) gives
                empty results.
            start: Optional previous tensions ``(m,)`` or ``(n, m)`` [N] (e.g.
                the last solution of a sequence), used as the warm start of the
                OSQP stage of the same sample only; rows with a non-finite
                entry are ignored.

        Returns:
            A :class:`TensionResult` with a leading sample axis ``n`` (1 for
            unbatched input).

        Raises:
            TensionBoundsError: ``W``, ``w``, ``bounds`` or ``start`` of shapes
                that do not fit, or ``W`` without rows (k = 0) (non-finite
                entries only make their sample infeasible).
            SolverError: OSQP failed in a way that no single sample explains
                (a per-sample OSQP error makes that sample infeasible instead).
        """
        if (
            bounds is None
            and isinstance(W, np.ndarray)
            and isinstance(w, np.ndarray)
            and W.ndim == 2
            and 0 < W.shape[0] < W.shape[1] == self.num_cables
            and w.shape == W.shape[:1]
            and W.dtype == w.dtype == np.float64
        ):
            self._starts(start, 1)  # the same shape check as the general path
            fast = self._solve_single(W, w)
            if fast is not None:
                return fast
        Ws, ws = self._check(W, w)
        n, k, m = Ws.shape
        lo, hi = self._sample_bounds(bounds, n)
        starts = self._starts(start, n)
        self.stats = {"direct": 0, "active_set": 0, "osqp": 0}

        invalid = self._invalid(Ws, ws, lo, hi, per_sample_bounds=bounds is not None)
        reasons = [""] * n
        for i, why in invalid.items():
            reasons[i] = why
        good = np.arange(n)
        if invalid:
            good = np.setdiff1d(good, np.fromiter(invalid, int, len(invalid)))
            Ws, ws, lo, hi = Ws[good], ws[good], lo[good], hi[good]
            starts = starts[good] if starts is not None else None

        Ws, ws = _equilibrate(Ws, ws)
        stage = self._solve_batch(Ws, ws, lo, hi, starts)
        t = stage.tensions
        scale = _row_norms(ws)
        scale = np.where(scale > 0, scale, 1.0)
        residual = _row_norms(np.einsum("nkm,nm->nk", Ws, t) - ws) / scale
        lo_tol, hi_tol = _tolerant(lo, hi)
        within = ((t >= lo_tol) & (t <= hi_tol)).all(axis=1)
        feasible = stage.done & within & (residual <= RESIDUAL_TOL)
        bad = np.flatnonzero(~feasible)
        if bad.size:
            t[bad] = stage.unbounded[bad]
            residual[bad] = (
                _row_norms(np.einsum("nkm,nm->nk", Ws[bad], t[bad]) - ws[bad]) / scale[bad]
            )
            for j in bad.tolist():
                reasons[int(good[j])] = self._reason(
                    t[j],
                    bool(stage.solvable[j]),
                    m > k,
                    lo[j],
                    hi[j],
                    float(residual[j]),
                    stage.status.get(j, ""),
                    Ws[j],
                )
        if not invalid:
            return TensionResult(t, feasible, residual, reasons)
        t_all = np.full((n, m), np.nan)
        feasible_all = np.zeros(n, dtype=bool)
        residual_all = np.full(n, np.nan)
        t_all[good], feasible_all[good], residual_all[good] = t, feasible, residual
        return TensionResult(t_all, feasible_all, residual_all, reasons)

    # -- input -------------------------------------------------------------

    def _check(self, W: ArrayLike, w: ArrayLike) -> tuple[FloatArray, FloatArray]:
        Wa = np.ascontiguousarray(W, dtype=float)
        wa = np.ascontiguousarray(w, dtype=float)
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
        if Wa.shape[1] == 0:
            raise TensionBoundsError(
                f"W {np.shape(W)} has no wrench rows (k = 0); valid: k >= 1 rows of the wrench "
                "balance W t = w (an empty batch is n = 0: W (0, k, m))"
            )
        return Wa, wa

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
        return lo, hi

    def _starts(self, start: ArrayLike | None, n: int) -> FloatArray | None:
        if start is None:
            return None
        m = self.num_cables
        arr = np.asarray(start, dtype=float)
        if arr.shape not in ((m,), (n, m)):
            raise TensionBoundsError(
                f"start must be ({m},) or ({n}, {m}) previous tensions [N]; got shape {arr.shape}"
            )
        return np.ascontiguousarray(np.broadcast_to(arr, (n, m)))

    def _invalid(
        self,
        Ws: FloatArray,
        ws: FloatArray,
        lo: FloatArray,
        hi: FloatArray,
        *,
        per_sample_bounds: bool,
    ) -> dict[int, str]:
        """Reasons of the samples with a non-finite entry or impossible bounds."""
        bad_W = ~np.asarray(np.isfinite(Ws).all(axis=(1, 2)))
        bad_w = ~np.asarray(np.isfinite(ws).all(axis=1))
        bad_b = np.zeros(len(ws), dtype=bool)
        if per_sample_bounds:
            bad_b = ~np.asarray(((lo <= hi) & (lo < np.inf) & (hi > -np.inf)).all(axis=1))
        out: dict[int, str] = {}
        for s in np.flatnonzero(bad_W | bad_w | bad_b).tolist():
            if bad_W[s] or bad_w[s]:
                name, arr = ("W", Ws[s]) if bad_W[s] else ("w", ws[s])
                idx = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
                out[s] = (
                    f"{name} has a non-finite entry {arr[idx]} at index {idx} of this sample; "
                    "entries must be finite"
                )
            else:
                i = int(np.argmax(~((lo[s] <= hi[s]) & (lo[s] < np.inf) & (hi[s] > -np.inf))))
                valid = (
                    "numbers with t_min <= t_max"
                    if not lo[s, i] <= hi[s, i]
                    else "t_min < inf and t_max > -inf"
                )
                out[s] = (
                    f"cable {self.cable_names[i]!r}: per-sample bounds t_min = {lo[s, i]} N, "
                    f"t_max = {hi[s, i]} N; valid: {valid}"
                )
        return out

    # -- stages ------------------------------------------------------------

    def _solve_single(self, W: FloatArray, w: FloatArray) -> TensionResult | None:
        """One sample with the constructor's bounds: stages 1-2 on plain 2-D arrays.

        The same active-set sequence as the batched stages with less overhead
        per call (a control loop solves one pose at a time), but a Cholesky
        solve (LAPACK ``dposv``, ~1 us) instead of the batched LU: the tensions
        agree with the batched path to rounding error, not bit for bit. None
        hands the sample to the general path (non-finite data, a singular
        system, no convergence, or OSQP needed).
        """
        # huge entries (|W| ~ 1e160) overflow W W^T: the NaN that follows makes this
        # path hand the sample on (None); the general path equilibrates first
        with np.errstate(over="ignore", invalid="ignore"):
            lo, hi = self.t_min, self.t_max
            Wd = W if self._unit_weights else W * self._d_inv
            _, lam, info = dposv(Wd @ W.T, w)
            if info != 0:
                return None
            t = lam @ Wd
            stage = "direct"
            at_lo, at_hi = t < lo, t > hi
            if at_lo.any() or at_hi.any():
                stage = "active_set"
                for _ in range(ACTIVE_SET_ITERATIONS):
                    fixed = np.where(at_lo, lo, 0.0) + np.where(at_hi, hi, 0.0)
                    free = ~(at_lo | at_hi)
                    Wd = W * np.where(free, self._d_inv, 0.0)
                    _, lam, info = dposv(Wd @ W.T, w - W @ fixed)
                    if info != 0:
                        return None
                    t = fixed + lam @ Wd
                    wl = lam @ W
                    tol = -1e-12 * np.maximum(1.0, np.abs(wl))
                    viol_lo = free & (t < lo)
                    viol_hi = free & (t > hi)
                    bad_lo = at_lo & (self.weights * lo - wl < tol)
                    bad_hi = at_hi & (wl - self.weights * hi < tol)
                    if not (viol_lo.any() or viol_hi.any() or bad_lo.any() or bad_hi.any()):
                        break
                    at_lo = (at_lo & ~bad_lo) | viol_lo
                    at_hi = (at_hi & ~bad_hi) | viol_hi
                else:
                    return None
                if (t < self._lo_tol).any() or (t > self._hi_tol).any():
                    return None
            r = W @ t - w
            ww = float(w @ w)
            if not math.isfinite(ww):  # |w| > 1e154: r / |w| needs the general path's norms
                return None
            residual = math.sqrt(float(r @ r) / ww) if ww > 0 else math.sqrt(float(r @ r))
            if not residual <= RESIDUAL_TOL:
                return None
            self.stats = {"direct": 0, "active_set": 0, "osqp": 0}
            self.stats[stage] = 1
            return TensionResult(t[None], np.ones(1, dtype=bool), np.array([residual]), [""])

    def _solve_batch(
        self,
        Ws: FloatArray,
        ws: FloatArray,
        lo: FloatArray,
        hi: FloatArray,
        starts: FloatArray | None,
    ) -> _Batch:
        """Stages 1-3 on finite samples with consistent bounds."""
        n, k, m = Ws.shape
        none = np.zeros((n, m), dtype=bool)
        t, _, solvable = self._equality_solve(Ws, ws, none, none, lo, hi)
        unbounded = t.copy()
        lo_tol, hi_tol = _tolerant(lo, hi)
        done = solvable & ((t >= lo_tol) & (t <= hi_tol)).all(axis=1)
        self.stats["direct"] = int(done.sum())

        todo = np.flatnonzero(~done & solvable & (m > k))
        if todo.size:
            t0 = t[todo]
            t_as, conv = self._active_set(
                Ws[todo], ws[todo], t0 < lo[todo], t0 > hi[todo], lo[todo], hi[todo]
            )
            t[todo[conv]] = t_as[conv]
            done[todo[conv]] = True
            self.stats["active_set"] = int(conv.sum())

        status: dict[int, str] = {}
        for i in np.flatnonzero(~done & (m > k)):
            start = None if starts is None else starts[i]
            ti, status[int(i)] = self._osqp(Ws[i], ws[i], lo[i], hi[i], start)
            if ti is None and status[int(i)] in _OSQP_RETRY_ON:
                # a rare ADMM stall: once more with another step-size schedule
                # (a fresh problem, so nothing carries over to other samples)
                ti, status[int(i)] = self._osqp(
                    Ws[i], ws[i], lo[i], hi[i], start, settings=_OSQP_RETRY
                )
            if ti is not None:
                t[i] = ti
                done[i] = True
                self.stats["osqp"] += 1
        return _Batch(t, done, unbounded, solvable, status)

    def _equality_solve(
        self,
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
        if self._unit_weights and not fixed_any.any():
            Wd = Ws  # = Ws * 1.0 exactly, without an (n, k, m) copy
        else:
            Wd = Ws * (~fixed_any * self._d_inv)[:, None, :]  # W D_F^-1, zero on fixed cables
        M = np.einsum("nkm,njm->nkj", Wd, Ws)
        finite = np.isfinite(M).all(axis=(1, 2)) & np.isfinite(rhs).all(axis=1)
        eig = np.full((n, k), np.nan)
        if finite.all():
            eig = _per_matrix(np.linalg.eigvalsh, M, None, (k,))
        elif finite.any():
            eig[finite] = _per_matrix(np.linalg.eigvalsh, M[finite], None, (k,))
        ok = eig[:, 0] > eig[:, -1] / MAX_CONDITION
        singular = np.flatnonzero(~ok & finite)
        M_singular, rhs_singular = M[singular], rhs[singular]
        if not ok.all():
            # identity placeholders keep the stack whole: no copies of the solvable rows
            M[~ok] = np.eye(k)
            rhs[~ok] = 0.0
        lam = _per_matrix(np.linalg.solve, M, rhs, (k, 1))[..., 0]
        t = fixed + np.einsum("nkm,nk->nm", Wd, lam)
        if singular.size:
            # Fewer free cables than wrench components (or a singular pose): the
            # system may still be consistent; take the minimum-norm solution and
            # keep it only where it balances the wrench.
            pinv = _per_matrix(
                lambda a: np.linalg.pinv(a, rcond=1.0 / MAX_CONDITION), M_singular, None, (k, k)
            )
            lam[singular] = np.einsum("nkj,nj->nk", pinv, rhs_singular)
            t[singular] = fixed[singular] + np.einsum("nkm,nk->nm", Wd[singular], lam[singular])
            err = _row_norms(np.einsum("nkm,nm->nk", Ws[singular], t[singular]) - ws[singular])
            size = np.maximum(_row_norms(ws[singular]), 1.0)  # an overflow made this check vacuous
            ok[singular] = err <= RESIDUAL_TOL * size
        ok &= np.isfinite(t).all(axis=1)
        t[~ok] = np.nan
        lam[~ok] = 0.0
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
        """Primal-dual active-set iteration from the given fixed bounds.

        Only the samples still open are iterated; a sample leaves when it
        converges or its free-set system is singular.

        Returns:
            The tensions ``(n, m)`` [N] (NaN where not converged) and whether
            each sample converged to tensions within the bounds.
        """
        d = self.weights
        n, m = at_lo.shape
        at_lo, at_hi = at_lo.copy(), at_hi.copy()
        t = np.full((n, m), np.nan)
        conv = np.zeros(n, dtype=bool)
        live = np.arange(n)
        for _ in range(ACTIVE_SET_ITERATIONS):
            a_lo, a_hi, l_lo, l_hi = at_lo[live], at_hi[live], lo[live], hi[live]
            W_l = Ws[live]
            tl, lam, ok = self._equality_solve(W_l, ws[live], a_lo, a_hi, l_lo, l_hi)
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
        lo_tol, hi_tol = _tolerant(lo, hi)
        return t, conv & ((t >= lo_tol) & (t <= hi_tol)).all(axis=1)

    def _osqp(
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

        The QP is posed in the null space of W, the usual form for cable
        robots: with s = D^(1/2) t, the minimum-norm particular solution s0 and
        an orthonormal null-space basis N of W D^(-1/2), every t = D^(-1/2)(s0 + N z)
        balances the wrench and ||s||^2 = ||s0||^2 + ||z||^2, so OSQP solves
        min ||z||^2 s.t. lo <= D^(-1/2)(s0 + N z) <= hi: identity Hessian,
        orthonormal constraint columns, no equality rows (the direct form with
        W t = w as rows is badly conditioned for small wrenches and stalls).
        Shifted bounds are clipped to +-OSQP_INFTY, which keeps them ordered.
        """
        k, m = W.shape
        root = np.sqrt(self._d_inv)
        try:
            u, sv, vt = np.linalg.svd(W * root)
        except np.linalg.LinAlgError as exc:
            return None, f"SVD of the wrench matrix failed ({exc})"
        rank = int((sv > sv[0] / MAX_CONDITION).sum()) if sv.size and sv[0] > 0 else 0
        t0 = root * (vt[:rank].T @ ((u[:, :rank].T @ w) / sv[:rank]))
        scale = max(float(_row_norms(w[None])[0]), 1.0)
        if rank == m:
            return None, "no null space"
        if not _row_norms((W @ t0 - w)[None])[0] <= RESIDUAL_TOL * scale:
            return None, "inconsistent wrench"
        A = vt[rank:].T * root[:, None]  # (m, m - rank)
        size = np.abs(A).max(axis=1)
        rows = np.where(size > 1e-12 * size.max(), 1.0 / size, 1.0)
        lower = np.clip(rows * (lo - t0), -OSQP_INFTY, OSQP_INFTY)
        upper = np.clip(rows * (hi - t0), -OSQP_INFTY, OSQP_INFTY)
        A_rows = A * rows[:, None]
        dim = m - rank
        x0 = np.zeros(dim)
        if start is not None and np.isfinite(start).all():
            x0 = A.T @ (self.weights * (start - t0))
        try:
            solver = self._solvers.get(dim) if settings is None else None
            if solver is None:
                solver = osqp.OSQP()
                solver.setup(
                    sp.csc_matrix(2.0 * np.eye(dim)),
                    np.zeros(dim),
                    self._dense_csc(A_rows),
                    lower,
                    upper,
                    **(_OSQP_SETTINGS if settings is None else settings),
                )
                if settings is None:
                    self._solvers[dim] = solver
            else:
                # column-major values of the dense pattern set up by _dense_csc
                solver.update(Ax=A_rows.T.ravel(), l=lower, u=upper)
                solver.update_settings(rho=OSQP_RHO)
            solver.warm_start(x=x0, y=np.zeros(m))
            res = solver.solve(raise_error=False)
        except (OSQPException, ValueError) as exc:
            self._solvers.pop(dim, None)
            code = exc.args[0] if exc.args else None
            what = _OSQP_ERRORS.get(code, repr(exc)) if isinstance(code, int) else repr(exc)
            self.last_status = f"OSQP error {code}: {what}"
            return None, self.last_status
        except Exception as exc:
            self._solvers.pop(dim, None)
            raise SolverError(
                f"OSQP failed on a {m}-cable tension QP with a {dim}-dimensional null space: "
                f"{type(exc).__name__}: {exc}",
                solver="osqp",
                status=str(exc),
            ) from exc
        status = str(res.info.status)
        self.last_status = status
        if status == "primal infeasible" or res.x is None or not np.isfinite(res.x).all():
            return None, status
        x = t0 + A @ np.asarray(res.x)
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
                W[None], w[None], at_lo[None], at_hi[None], lo[None], hi[None]
            )
            if not ok[0]:
                break
            below, above = free & (t_eq[0] < lo_tol), free & (t_eq[0] > hi_tol)
            if not (below | above).any():
                return t_eq[0], status
            at_lo, at_hi = at_lo | below, at_hi | above
        t_as, conv = self._active_set(
            W[None], w[None], at_lo[None], at_hi[None], lo[None], hi[None]
        )
        return (t_as[0] if conv[0] else None), status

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
        residual: float,
        status: str,
        W: FloatArray,
    ) -> str:
        if not solvable:
            if not np.isfinite(W @ W.T).all():
                return (
                    f"the wrench matrix entries (up to {np.abs(W).max():.3g}) overflow "
                    "W W^T; no tensions computed"
                )
            return (
                "the wrench matrix W is rank deficient (a singular pose); no tensions balance "
                "the wrench"
            )
        solver = ""
        if status and "infeasible" not in status.lower():
            solver = f" (the QP solver ended with {status})"
        lo_tol, hi_tol = _tolerant(lo, hi)
        below = lo - t
        above = t - hi
        i = int(np.argmax(np.maximum(below, above)))
        if not ((t < lo_tol) | (t > hi_tol)).any():
            return (
                f"the tensions balance the wrench only to a relative residual {residual:.3g} "
                f"> {RESIDUAL_TOL:g}{solver}"
            )
        if below[i] >= above[i]:
            what = f"{t[i]:.6g} N, below its minimum {lo[i]:.6g} N"
        else:
            what = f"{t[i]:.6g} N, above its maximum {hi[i]:.6g} N"
        where = (
            "no tensions within the bounds balance the wrench (outside the wrench-feasible "
            "workspace)"
        )
        lead = "minimum-norm tension" if redundant else "tension"
        return f"cable {self.cable_names[i]!r}: {lead} {what}; {where}{solver}"
