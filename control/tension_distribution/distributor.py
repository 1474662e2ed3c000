"""The facade: :class:`TensionDistributor` runs the stages in order on a batch."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from cablekit.arrays import BoolArray, FloatArray
from cablekit.control.tension_distribution import problem
from cablekit.control.tension_distribution.active_set import active_set, equality_solve
from cablekit.control.tension_distribution.osqp_stage import OsqpStage
from cablekit.control.tension_distribution.problem import tolerant
from cablekit.control.tension_distribution.result import (
    StageResult,
    TensionResult,
    assess,
    invalid_samples,
    scatter,
    single_result,
)
from cablekit.control.tension_distribution.single import solve_single
from cablekit.errors import TensionBoundsError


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
        self.t_min, self.t_max = problem.cable_bounds(t_min, t_max, self.cable_names)
        self._objective = problem.objective(weights, self.cable_names)
        self.weights = self._objective.weights
        self._lo_tol, self._hi_tol = tolerant(self.t_min, self.t_max)
        self._osqp = OsqpStage(self._objective)
        #: Number of samples solved by each stage in the last call (for benchmarks).
        self.stats = {"direct": 0, "active_set": 0, "osqp": 0}

    @property
    def last_status(self) -> str:
        """Status string of the last OSQP solve (``""`` before any)."""
        return self._osqp.last_status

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
        if bounds is None:
            fast = self._try_single(W, w, start)
            if fast is not None:
                return fast
        m = self.num_cables
        Ws, ws = problem.wrenches(W, w, m)
        n = len(Ws)
        lo, hi = problem.sample_bounds(bounds, self.t_min, self.t_max, n)
        starts = problem.starts(start, n, m)
        self.stats = {"direct": 0, "active_set": 0, "osqp": 0}
        verdicts = invalid_samples(
            Ws, ws, lo, hi, self.cable_names, per_sample_bounds=bounds is not None
        )
        good = np.arange(n)
        if verdicts:
            good = np.setdiff1d(good, np.fromiter(verdicts, int, len(verdicts)))
            Ws, ws, lo, hi = Ws[good], ws[good], lo[good], hi[good]
            starts = starts[good] if starts is not None else None
        Ws, ws = problem.equilibrate(Ws, ws)
        stage = self._solve_batch(Ws, ws, lo, hi, starts)
        t, feasible, residual, bad = assess(stage, Ws, ws, lo, hi, self.cable_names)
        for j, verdict in bad.items():
            verdicts[int(good[j])] = verdict
        return scatter(n, good, t, feasible, residual, verdicts)

    def _try_single(
        self, W: ArrayLike, w: ArrayLike, start: ArrayLike | None
    ) -> TensionResult | None:
        """The single-pose path for unbatched float64 arrays (None: take the general path)."""
        if not (
            isinstance(W, np.ndarray)
            and isinstance(w, np.ndarray)
            and W.ndim == 2
            and 0 < W.shape[0] < W.shape[1] == self.num_cables
            and w.shape == W.shape[:1]
            and W.dtype == w.dtype == np.float64
        ):
            return None
        problem.starts(start, 1, self.num_cables)  # the same shape check as the general path
        one = solve_single(
            self._objective, self.t_min, self.t_max, self._lo_tol, self._hi_tol, W, w
        )
        if one is None:
            return None
        t, residual, stage = one
        self.stats = {"direct": 0, "active_set": 0, "osqp": 0}
        self.stats[stage] = 1
        return single_result(t, residual)

    def _solve_batch(
        self,
        Ws: FloatArray,
        ws: FloatArray,
        lo: FloatArray,
        hi: FloatArray,
        starts: FloatArray | None,
    ) -> StageResult:
        """Stages 1-3 on finite samples with consistent bounds."""
        n, k, m = Ws.shape
        none = np.zeros((n, m), dtype=bool)
        t, _, solvable = equality_solve(self._objective, Ws, ws, none, none, lo, hi)
        unbounded = t.copy()
        lo_tol, hi_tol = tolerant(lo, hi)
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
            ti, status[int(i)] = self._osqp.solve(Ws[i], ws[i], lo[i], hi[i], start)
            if ti is not None:
                t[i] = ti
                done[i] = True
                self.stats["osqp"] += 1
        return StageResult(t, done, unbounded, solvable, status)

    def _active_set(
        self,
        Ws: FloatArray,
        ws: FloatArray,
        at_lo: BoolArray,
        at_hi: BoolArray,
        lo: FloatArray,
        hi: FloatArray,
    ) -> tuple[FloatArray, BoolArray]:
        """Stage 2 (:func:`~.active_set.active_set` with this distributor's weights)."""
        return active_set(self._objective, Ws, ws, at_lo, at_hi, lo, hi)
