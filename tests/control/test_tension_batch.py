"""Batch properties of TensionDistributor: LP-exact verdicts, batch-independent answers."""

import os

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from cablekit.control.tension_distribution import TensionDistributor

#: make fuzz (HYPOTHESIS_PROFILE=fuzz) runs 20 times the property examples.
FUZZ = 20 if os.environ.get("HYPOTHESIS_PROFILE") == "fuzz" else 1

#: LP margins closer to the feasibility boundary than this are not judged [-].
MARGIN = 1e-6


def _lp_margin(W, w, lo, hi):
    """Largest s with W t = w, lo + s r <= t <= hi - s r, r = hi - lo (finite) or 1.

    s >= 0 iff the problem is feasible; |s| is the relative distance to the
    feasibility boundary.
    """
    k, m = W.shape
    r = np.where(np.isfinite(hi), hi - lo, np.maximum(1.0, np.abs(lo)))
    finite_hi = np.isfinite(hi)
    A_ub = np.vstack(
        [
            np.hstack([-np.eye(m), r[:, None]]),
            np.hstack([np.eye(m), r[:, None]])[finite_hi],
        ]
    )
    b_ub = np.concatenate([-lo, hi[finite_hi]])
    res = linprog(
        np.r_[np.zeros(m), -1.0],
        A_ub=A_ub,
        b_ub=b_ub,
        A_eq=np.hstack([W, np.zeros((k, 1))]),
        b_eq=w,
        bounds=[(None, None)] * m + [(None, 0.5)],
        method="highs",
    )
    assert res.status == 0, res.message
    return -res.fun


def _same(a, b, i, j):
    return (
        np.array_equal(a.tensions[i], b.tensions[j], equal_nan=True)
        and a.feasible[i] == b.feasible[j]
        and np.array_equal(a.residual[i], b.residual[j], equal_nan=True)
        and a.reason[i] == b.reason[j]
    )


@settings(max_examples=300 * FUZZ, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    m=st.sampled_from([6, 7, 8, 10]),
    n=st.integers(1, 5),
    seed=st.integers(0, 2**32 - 1),
    spread=st.floats(0.0, 0.6),
    wrench_scale=st.sampled_from([1e-3, 1.0, 1e3]),
    open_top=st.booleans(),
    weighted=st.booleans(),
)
def test_verdict_matches_lp_and_batch_equals_alone(
    m, n, seed, spread, wrench_scale, open_top, weighted
):
    rng = np.random.default_rng(seed)
    k = 6
    W = rng.normal(size=(n, k, m)) * wrench_scale
    lo = rng.uniform(0.0, 500.0, (n, m))
    hi = lo + rng.uniform(50.0, 5000.0, (n, m))
    if open_top:
        hi[rng.uniform(size=(n, m)) < 0.5] = np.inf
    width = np.where(np.isfinite(hi), hi - lo, 2000.0)
    t_true = lo + width * rng.uniform(-spread, 1.0 + spread, (n, m))
    w = np.einsum("nkm,nm->nk", W, t_true)
    weights = rng.uniform(0.5, 2.0, m) if weighted else None
    td = TensionDistributor(m, 0.0, np.inf, weights)
    batch = td.solve(W, w, bounds=(lo, hi))

    margins = [_lp_margin(W[i], w[i], lo[i], hi[i]) for i in range(n)]
    assume(all(abs(s) > MARGIN for s in margins))
    np.testing.assert_array_equal(batch.feasible, [s > 0 for s in margins])
    for i in np.flatnonzero(batch.feasible):
        assert batch.reason[i] == ""
        assert batch.residual[i] <= 1e-9
    for i in np.flatnonzero(~batch.feasible):
        assert batch.reason[i]

    for i in range(n):
        alone = td.solve(W[i : i + 1], w[i : i + 1], bounds=(lo[i : i + 1], hi[i : i + 1]))
        assert _same(batch, alone, i, 0), (i, batch.reason[i], alone.reason[0])
    fresh = TensionDistributor(m, 0.0, np.inf, weights).solve(
        W[::-1], w[::-1], bounds=(lo[::-1], hi[::-1])
    )
    for i in range(n):
        assert _same(batch, fresh, i, n - 1 - i)


def test_vectorised_numpy_stages_are_bitwise_stable_across_batch_sizes():
    """The numpy operations the batched stages rely on give, per sample, the same
    bits for a batch of one, a slice and the full batch (numpy's stacked linear
    algebra calls LAPACK per matrix; einsum loops per sample on contiguous data)."""
    rng = np.random.default_rng(7)
    n, k, m = 3000, 6, 8
    W = rng.normal(size=(n, k, m)) * rng.uniform(0.1, 10.0, (n, 1, 1))
    t = rng.normal(size=(n, m)) * 1e3
    lam = rng.normal(size=(n, k))
    free = rng.uniform(size=(n, m)) > 0.3
    ops = {
        "W D_F W^T": lambda W, t, lam, f: np.einsum("nkm,njm->nkj", W * f[:, None, :], W),
        "W t": lambda W, t, lam, f: np.einsum("nkm,nm->nk", W, t),
        "W^T lam": lambda W, t, lam, f: np.einsum("nkm,nk->nm", W, lam),
        "eigvalsh": lambda W, t, lam, f: np.linalg.eigvalsh(np.einsum("nkm,njm->nkj", W, W)),
        "solve": lambda W, t, lam, f: np.linalg.solve(
            np.einsum("nkm,njm->nkj", W, W), lam[..., None]
        ),
        "pinv": lambda W, t, lam, f: np.linalg.pinv(
            np.einsum("nkm,njm->nkj", W * f[:, None, :], W), rcond=1e-12
        ),
        "row norm": lambda W, t, lam, f: np.linalg.norm(t, axis=1),
    }
    for name, op in ops.items():
        full = op(W, t, lam, free)
        for i in range(0, n, 97):
            for lo_, hi_ in ((i, i + 1), (max(0, i - 5), i + 3)):
                part = op(W[lo_:hi_], t[lo_:hi_], lam[lo_:hi_], free[lo_:hi_])
                assert np.array_equal(part[i - lo_], full[i]), (name, i, lo_, hi_)


def test_an_osqp_stall_is_retried():
    """A feasible problem (LP margin 0.026) on which OSQP's first schedule stalls."""
    m, n, k = 8, 4, 6
    rng = np.random.default_rng(213020)
    W = rng.normal(size=(n, k, m)) * 0.001
    lo = rng.uniform(0.0, 500.0, (n, m))
    hi = lo + rng.uniform(50.0, 5000.0, (n, m))
    t_true = lo + (hi - lo) * rng.uniform(0.0, 1.0, (n, m))
    w = np.einsum("nkm,nm->nk", W, t_true)
    assert _lp_margin(W[2], w[2], lo[2], hi[2]) > 0.02
    sol = TensionDistributor(m, 0.0, np.inf).solve(W[2:3], w[2:3], bounds=(lo[2:3], hi[2:3]))
    assert sol.feasible[0], sol.reason[0]
