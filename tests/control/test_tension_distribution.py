import warnings

import numpy as np
import pytest
import qpsolvers

from cablekit.control.tension_distribution import TensionDistributor, TensionResult
from cablekit.errors import TensionBoundsError


def _problems(n, k=6, m=8, seed=0):
    rng = np.random.default_rng(seed)
    W = rng.normal(size=(n, k, m))
    t_true = rng.uniform(100.0, 2000.0, size=(n, m))
    return W, np.einsum("nkm,nm->nk", W, t_true)


def _reference(W, w, lo, hi):
    """Min-norm optimum by an independent solver (qpsolvers + OSQP, very tight)."""
    m = W.shape[1]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return qpsolvers.solve_qp(
            2.0 * np.eye(m),
            np.zeros(m),
            A=W,
            b=w,
            lb=np.full(m, lo),
            ub=np.full(m, hi),
            solver="osqp",
            eps_abs=1e-11,
            eps_rel=1e-11,
            max_iter=200000,
            polishing=True,
        )


def test_analytic_two_cables():
    td = TensionDistributor(2, [0.0, 0.0], [100.0, 100.0])
    r = td.solve(np.array([[1.0, 1.0]]), np.array([10.0]))
    np.testing.assert_allclose(r.tensions[0], [5.0, 5.0], rtol=1e-14)
    td = TensionDistributor(2, [6.0, 0.0], [100.0, 100.0])
    r = td.solve(np.array([[1.0, 1.0]]), np.array([10.0]))
    np.testing.assert_allclose(r.tensions[0], [6.0, 4.0], rtol=1e-14)
    assert r.feasible[0] and r.reason == [""]


def test_weighted_analytic():
    # min 1 t1^2 + 4 t2^2 s.t. t1 + t2 = 10 -> t = (8, 2)
    td = TensionDistributor(2, 0.0, 100.0, weights=[1.0, 4.0])
    r = td.solve(np.array([[1.0, 1.0]]), np.array([10.0]))
    np.testing.assert_allclose(r.tensions[0], [8.0, 2.0], rtol=1e-14)


def test_random_redundant_matches_independent_qp():
    W, w = _problems(60)
    td = TensionDistributor(8, 100.0, 5000.0)
    r = td.solve(W, w)
    assert r.feasible.all()
    assert r.residual.max() <= 1e-9
    assert (r.tensions >= 100.0 - 1e-7).all() and (r.tensions <= 5000.0 + 1e-7).all()
    assert td.stats["active_set"] + td.stats["osqp"] > 0  # bounds were active somewhere
    for i in range(0, 60, 6):
        ref = _reference(W[i], w[i], 100.0, 5000.0)
        f, f_ref = r.tensions[i] @ r.tensions[i], ref @ ref
        assert f <= f_ref * (1 + 1e-8)  # never worse than the reference optimum
        assert abs(f - f_ref) <= 1e-8 * f_ref


class _OsqpOnly(TensionDistributor):
    """Skips the batched active-set stage, so every bounded sample goes through OSQP."""

    def solve(self, W, w, bounds=None, start=None):
        original = self._active_set
        calls = {"n": 0}

        def stage(Ws, ws, at_lo, at_hi, lo, hi):
            calls["n"] += 1
            if calls["n"] == 1:  # the batched stage 2
                return np.zeros(at_lo.shape), np.zeros(len(ws), dtype=bool)
            return original(Ws, ws, at_lo, at_hi, lo, hi)

        self._active_set = stage
        try:
            return super().solve(W, w, bounds, start)
        finally:
            del self._active_set


def test_osqp_path_is_exact_after_polish():
    W, w = _problems(20, seed=3)
    td = _OsqpOnly(8, 100.0, 5000.0)
    r = td.solve(W, w)
    assert td.stats["osqp"] > 0
    assert r.feasible.all() and r.residual.max() <= 1e-9
    ref = TensionDistributor(8, 100.0, 5000.0).solve(W, w)
    np.testing.assert_allclose(r.tensions, ref.tensions, rtol=1e-9, atol=1e-7)


def test_square_negative_is_infeasible_and_named():
    A = np.eye(3)
    td = TensionDistributor(3, 0.0, 10.0, cable_names=["a", "b", "c"])
    r = td.solve(A, np.array([1.0, -2.0, 3.0]))
    assert not r.feasible[0]
    assert "cable 'b'" in r.reason[0] and "-2 N, below its minimum 0 N" in r.reason[0]
    r = td.solve(A, np.array([1.0, 2.0, 30.0]))
    assert "cable 'c'" in r.reason[0] and "above its maximum 10 N" in r.reason[0]


def test_redundant_infeasible_is_flagged():
    # t1 + t2 = 10 with both t <= 4 is impossible
    td = TensionDistributor(2, 0.0, 4.0)
    r = td.solve(np.array([[1.0, 1.0]]), np.array([10.0]))
    assert not r.feasible[0]
    assert "above its maximum 4 N" in r.reason[0]


def test_per_call_bounds():
    td = TensionDistributor(2, 0.0, 100.0)
    W = np.array([[[1.0, 1.0]], [[1.0, 1.0]]])
    r = td.solve(W, np.array([[10.0], [10.0]]), bounds=([[6.0, 0.0], [0.0, 7.0]], 100.0))
    np.testing.assert_allclose(r.tensions, [[6.0, 4.0], [3.0, 7.0]], rtol=1e-14)


def test_inverted_per_sample_bounds_make_only_that_sample_infeasible():
    td = TensionDistributor(2, 0.0, 100.0)
    W = np.array([[[1.0, 1.0]], [[1.0, 1.0]]])
    r = td.solve(W, np.array([[10.0], [10.0]]), bounds=([[0.0, 0.0], [200.0, 0.0]], 100.0))
    assert r.feasible.tolist() == [True, False]
    np.testing.assert_allclose(r.tensions[0], [5.0, 5.0], rtol=1e-14)
    assert r.reason[0] == ""
    assert r.reason[1] == (
        "cable 'c1': per-sample bounds t_min = 200.0 N, t_max = 100.0 N; valid: numbers with "
        "t_min <= t_max"
    )
    assert np.isnan(r.tensions[1]).all() and np.isnan(r.residual[1])
    r = td.solve(W, np.array([[10.0], [10.0]]), bounds=([[0.0, np.nan], [0.0, 0.0]], 100.0))
    assert r.feasible.tolist() == [False, True]
    assert "cable 'c2': per-sample bounds t_min = nan N" in r.reason[0]
    with pytest.raises(TensionBoundsError, match=r"bounds must broadcast to \(2, 2\)"):
        td.solve(W, np.array([[10.0], [10.0]]), bounds=(np.zeros(3), 100.0))


def test_bad_input():
    with pytest.raises(TensionBoundsError, match=r"cable 'c2': t_min = 5.0 N > t_max = 1.0 N"):
        TensionDistributor(2, [0.0, 5.0], [1.0, 1.0])
    with pytest.raises(TensionBoundsError, match="weight -1.0 is not valid"):
        TensionDistributor(2, 0.0, 1.0, weights=[1.0, -1.0])
    with pytest.raises(
        TensionBoundsError, match=r"t_min has shape \(3,\); valid: a scalar or \(2,\)"
    ):
        TensionDistributor(2, [0.0, 1.0, 2.0], 5.0)
    with pytest.raises(TensionBoundsError, match="t_max contains NaN"):
        TensionDistributor(2, 0.0, [1.0, np.nan])
    td = TensionDistributor(2, 0.0, 1.0)
    with pytest.raises(TensionBoundsError, match=r"W must be \(k, 2\)"):
        td.solve(np.ones((1, 3)), np.ones(1))
    with pytest.raises(TensionBoundsError, match=r"start must be \(2,\) or \(1, 2\)"):
        td.solve(np.ones((1, 2)), np.ones(1), start=np.ones(3))


def test_non_finite_sample_is_infeasible_not_an_error():
    W, w = _problems(6, seed=11)
    td = TensionDistributor(8, 100.0, 5000.0)
    clean = td.solve(W, w)
    Wb, wb = W.copy(), w.copy()
    Wb[2, 3, 5] = np.nan
    wb[4, 1] = -np.inf
    r = td.solve(Wb, wb)
    assert not r.feasible[2] and not r.feasible[4]
    assert r.reason[2] == (
        "W has a non-finite entry nan at index (3, 5) of this sample; entries must be finite"
    )
    assert r.reason[4] == (
        "w has a non-finite entry -inf at index (1,) of this sample; entries must be finite"
    )
    assert np.isnan(r.tensions[[2, 4]]).all() and np.isnan(r.residual[[2, 4]]).all()
    others = [0, 1, 3, 5]
    np.testing.assert_array_equal(r.tensions[others], clean.tensions[others])
    np.testing.assert_array_equal(r.feasible[others], clean.feasible[others])
    # the single-pose path hands non-finite input to the same per-sample verdict
    one = td.solve(Wb[2], wb[2])
    assert not one.feasible[0] and one.reason[0] == r.reason[2]


def test_one_pose_calls_match_the_batch():
    W, w = _problems(40, seed=5)
    td = TensionDistributor(8, 100.0, 5000.0)
    batch = td.solve(W, w)
    assert batch.feasible.all()
    stages = set()
    for k in range(40):
        one = td.solve(W[k], w[k])
        stages.add(max(td.stats, key=td.stats.get))
        assert one.tensions.shape == (1, 8) and one.feasible[0]
        np.testing.assert_allclose(one.tensions[0], batch.tensions[k], rtol=1e-10, atol=1e-8)
    assert {"direct", "active_set"} <= stages


def test_arm_gravity_balance_small_wrench_against_independent_solvers():
    """The arm's wrenches are ~1 N m against tensions of tens of N, and with the
    lower bound active fewer cables stay free than there are equations: the
    direct QP form stalls in OSQP there. Feasibility must match an LP and the
    objective an independent SLSQP solve."""
    from scipy.optimize import linprog, minimize

    import cablekit

    arm = cablekit.load_robot("arm8")
    rng = np.random.default_rng(0)
    qs = np.vstack([arm.neutral(), rng.uniform(-0.6, 0.6, (24, 8))])
    W = -np.transpose(arm.cable_jacobian(qs), (0, 2, 1))
    w = arm.generalized_gravity(qs)
    for t_min in (1.0, 20.0):
        result = TensionDistributor(12, t_min, 800.0).solve(W, w)
        lp = [
            linprog(np.zeros(12), A_eq=W[i], b_eq=w[i], bounds=[(t_min, 800.0)] * 12).status == 0
            for i in range(len(qs))
        ]
        np.testing.assert_array_equal(result.feasible, lp)
        assert result.feasible[0]  # the straight arm can be held with every cable taut
        assert result.residual[result.feasible].max() <= 1e-9
        for i in np.flatnonzero(result.feasible)[:8]:
            t = result.tensions[i]
            assert (t >= t_min - 1e-9).all() and (t <= 800 + 1e-9).all()
            ref = minimize(
                lambda x: x @ x,
                np.clip(t + 1.0, t_min, 800.0),
                jac=lambda x: 2 * x,
                constraints=[
                    {
                        "type": "eq",
                        "fun": lambda x, i=i: W[i] @ x - w[i],
                        "jac": lambda x, i=i: W[i],
                    }
                ],
                bounds=[(t_min, 800.0)] * 12,
                method="SLSQP",
                options={"ftol": 1e-15, "maxiter": 1000},
            )
            assert t @ t <= ref.fun * (1 + 1e-8)


def _cogiro8_grid():
    """1e4 cogiro8 poses (x, y in a box around the centre, z varied, no rotation)."""
    import cablekit

    robot = cablekit.load_robot("cogiro8")
    x, y, z = np.meshgrid(
        np.linspace(-6.0, 6.0, 25),
        np.linspace(-4.0, 4.0, 20),
        np.linspace(0.2, 5.0, 20),
        indexing="ij",
    )
    qs = np.tile(robot.neutral(), (x.size, 1))
    qs[:, 0], qs[:, 1], qs[:, 2] = x.ravel(), y.ravel(), z.ravel()
    W = -np.transpose(robot.cable_jacobian(qs), (0, 2, 1))
    lo, hi = robot.tension_bounds
    return W, robot.generalized_gravity(qs), lo, hi


def _assert_sample_equal(batch, k, alone):
    np.testing.assert_array_equal(alone.tensions[0], batch.tensions[k], err_msg=f"sample {k}")
    assert alone.feasible[0] == batch.feasible[k], (k, batch.reason[k], alone.reason[0])
    np.testing.assert_array_equal(alone.residual[0], batch.residual[k])
    assert alone.reason[0] == batch.reason[k]


def test_cogiro8_grid_answers_do_not_depend_on_the_batch():
    """Regression: OSQP was warm-started from the previous (unrelated) sample, so
    poses of this grid (5622, 6022, 6406, 6806, 8762, 9586) were infeasible in
    the batch and feasible alone."""
    W, w, lo, hi = _cogiro8_grid()
    td = TensionDistributor(8, lo, hi)
    batch = td.solve(W, w)
    assert batch.feasible[[5622, 6022, 6406, 6806, 8762, 9586]].all()
    assert 7900 < batch.feasible.sum() < 8100
    check = np.union1d(np.flatnonzero(~batch.feasible), np.arange(0, len(w), 25))
    for k in check:
        _assert_sample_equal(batch, k, td.solve(W[k : k + 1], w[k : k + 1]))
    fresh = TensionDistributor(8, lo, hi)
    for k in check[::20]:
        _assert_sample_equal(batch, k, fresh.solve(W[k : k + 1], w[k : k + 1]))


def _boundary_problems(n, m=8, seed=2):
    """Small wrenches, per-sample bounds, half the upper bounds infinite, about
    half the samples infeasible: the samples that reach OSQP."""
    rng = np.random.default_rng(seed)
    W = rng.normal(size=(n, 6, m)) * 1e-3
    lo = rng.uniform(0.0, 500.0, (n, m))
    hi = lo + rng.uniform(50.0, 5000.0, (n, m))
    hi[rng.uniform(size=(n, m)) < 0.5] = np.inf
    width = np.where(np.isfinite(hi), hi - lo, 2000.0)
    t = lo + width * rng.uniform(-0.5, 1.5, (n, m))
    return W, np.einsum("nkm,nm->nk", W, t), lo, hi


def test_osqp_answers_do_not_depend_on_the_batch():
    """Regression: with the cross-sample warm start, samples 3 and 20 were feasible
    in this batch and infeasible alone, and the reasons of samples 0, 2, 22 and
    23 differed."""
    W, w, lo, hi = _boundary_problems(30)
    td = TensionDistributor(8, 0.0, np.inf)
    batch = td.solve(W, w, bounds=(lo, hi))
    assert td.stats["osqp"] > 0 and 0 < batch.feasible.sum() < 30
    for k in range(30):
        one = td.solve(W[k : k + 1], w[k : k + 1], bounds=(lo[k : k + 1], hi[k : k + 1]))
        _assert_sample_equal(batch, k, one)
    reverse = TensionDistributor(8, 0.0, np.inf).solve(
        W[::-1], w[::-1], bounds=(lo[::-1], hi[::-1])
    )
    for k in range(30):
        _assert_sample_equal(batch, k, TensionResult(*(x[29 - k : 30 - k] for x in reverse)))
    W, w = _problems(30, seed=4)
    td = _OsqpOnly(8, 100.0, 5000.0)
    batch = td.solve(W, w)
    assert td.stats["osqp"] > 10
    for k in range(30):
        _assert_sample_equal(batch, k, td.solve(W[k : k + 1], w[k : k + 1]))


def test_single_pose_path_agrees_with_the_batch_to_rounding():
    W, w, lo, hi = _cogiro8_grid()
    td = TensionDistributor(8, lo, hi)
    idx = np.arange(0, len(w), 37)
    batch = td.solve(W[idx], w[idx])
    for j, k in enumerate(idx):
        one = td.solve(W[k], w[k])
        assert one.feasible[0] == batch.feasible[j]
        if one.feasible[0]:
            t = batch.tensions[j]
            np.testing.assert_allclose(one.tensions[0], t, rtol=0, atol=1e-12 * np.abs(t).max())


def test_start_warm_starts_only_its_own_sample():
    W, w = _problems(12, seed=8)
    td = _OsqpOnly(8, 100.0, 5000.0)
    cold = td.solve(W, w)
    start = cold.tensions + np.random.default_rng(1).normal(0.0, 5.0, cold.tensions.shape)
    warm = td.solve(W, w, start=start)
    np.testing.assert_array_equal(warm.feasible, cold.feasible)
    np.testing.assert_allclose(warm.tensions, cold.tensions, rtol=1e-9, atol=1e-7)
    moved = start.copy()
    moved[3] = 4000.0
    moved[5] = np.nan  # ignored: no warm start for that sample
    other = td.solve(W, w, start=moved)
    for k in set(range(12)) - {3, 5}:
        _assert_sample_equal(warm, k, TensionResult(*(x[k : k + 1] for x in other)))
        one = td.solve(W[k : k + 1], w[k : k + 1], start=start[k])
        _assert_sample_equal(warm, k, one)
    _assert_sample_equal(cold, 5, TensionResult(*(x[5:6] for x in other)))


def test_huge_and_infinite_bounds_never_raise():
    """Regression: osqp.interface.OSQPException escaped ("Lower bound at index 7 is
    greater than upper bound: 3.1000e+61 > 1.0000e+30")."""
    W, w = _problems(40, seed=0)
    td = TensionDistributor(8, 0.0, np.inf)
    for lo, hi in (
        (np.r_[np.full(7, 100.0), 3.1e61], np.inf),
        (1e35, np.inf),
        (-np.inf, 1e40),
        (-np.inf, np.inf),
    ):
        r = td.solve(W, w, bounds=(np.broadcast_to(lo, (40, 8)), np.broadcast_to(hi, (40, 8))))
        assert all(bool(f) != bool(s) for f, s in zip(r.feasible, r.reason))
    open_top = TensionDistributor(8, 100.0, np.inf).solve(W, w)
    capped = TensionDistributor(8, 100.0, 1e7).solve(W, w)
    assert open_top.feasible.all() and capped.feasible.all()
    np.testing.assert_allclose(open_top.tensions, capped.tensions, rtol=1e-9)


def test_osqp_errors_become_per_sample_reasons(monkeypatch):
    import osqp
    from osqp.interface import OSQPException

    from cablekit.errors import SolverError

    W, w = _problems(4, seed=3)
    real_solve = osqp.OSQP.solve
    calls = {"n": 0}

    def flaky(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 2:
            raise OSQPException(1)
        return real_solve(self, *args, **kwargs)

    monkeypatch.setattr(osqp.OSQP, "solve", flaky)
    r = _OsqpOnly(8, 100.0, 5000.0).solve(W, w)
    assert r.feasible.sum() == 3 and not r.feasible[1]
    assert r.reason[1].endswith("(the QP solver ended with OSQP error 1: data validation)")

    def broken(self, *args, **kwargs):
        raise RuntimeError("linear system solver crashed")

    monkeypatch.setattr(osqp.OSQP, "solve", broken)
    with pytest.raises(SolverError, match="linear system solver crashed") as info:
        _OsqpOnly(8, 100.0, 5000.0).solve(W, w)
    assert info.value.solver == "osqp"


def test_no_solution_has_nan_residual():
    rng = np.random.default_rng(2)
    W = np.zeros((2, 6, 8))
    W[:, :3] = rng.normal(size=(2, 3, 8))
    w = np.ones((2, 6))
    w[1, 3:] = 0.0  # consistent: in the range of the rank-3 W
    r = TensionDistributor(8, -1e4, 1e4).solve(W, w)
    assert not r.feasible[0] and np.isnan(r.residual[0]) and np.isnan(r.tensions[0]).all()
    assert "rank deficient" in r.reason[0]
    assert r.feasible[1] and r.residual[1] <= 1e-9 and r.reason[1] == ""
    one = TensionDistributor(8, -1e4, 1e4).solve(W[0], w[0])
    assert np.isnan(one.residual[0]) and one.reason[0] == r.reason[0]


def test_an_empty_batch_gives_empty_results_and_no_wrench_rows_is_refused() -> None:
    td = TensionDistributor(8, 0.0, 100.0)
    result = td.solve(np.zeros((0, 6, 8)), np.zeros((0, 6)), start=np.zeros((0, 8)))
    assert result.tensions.shape == (0, 8) and result.feasible.shape == (0,)
    assert result.residual.shape == (0,)
    for W, w in ((np.zeros((0, 8)), np.zeros(0)), (np.zeros((3, 0, 8)), np.zeros((3, 0)))):
        with pytest.raises(TensionBoundsError) as info:
            td.solve(W, w)  # the single-pose path raised a raw LAPACK error, the batch IndexError
        assert str(info.value) == (
            f"W {W.shape} has no wrench rows (k = 0); valid: k >= 1 rows of the wrench balance "
            "W t = w (an empty batch is n = 0: W (0, k, m))"
        )


def test_bounds_at_the_end_of_the_float_range_stay_finite_and_raise_no_warning() -> None:
    # hypothesis found t_max = 1.797e308: widening it by the tolerance overflowed
    big = float(np.finfo(float).max)
    td = TensionDistributor(8, 0.0, big * (1 - 1e-12))
    assert np.isfinite(td._hi_tol).all() and (td._hi_tol >= td.t_max).all()
    td = TensionDistributor(8, -big * (1 - 1e-12), 0.0)
    assert np.isfinite(td._lo_tol).all() and (td._lo_tol <= td.t_min).all()


def test_status_names_each_samples_outcome_and_reason_is_callable():
    from cablekit.control.tension_distribution import TensionStatus
    from cablekit.outcomes import Reasons

    W, w = _problems(7, seed=11)
    W[2, 0, 0] = np.nan
    W[3, :, 3:] = 0.0  # rank 3 < 6: a singular pose
    w[4] *= 1e3  # far outside the bounds
    td = TensionDistributor(8, 100.0, 5000.0)
    r = td.solve(W, w)
    assert r.status.dtype == np.int8 and r.status.shape == (7,)
    assert [TensionStatus(int(s)) for s in r.status] == [
        TensionStatus.OK,
        TensionStatus.OK,
        TensionStatus.NON_FINITE,
        TensionStatus.SINGULAR,
        TensionStatus.INFEASIBLE,
        TensionStatus.OK,
        TensionStatus.OK,
    ]
    assert isinstance(r.reason, Reasons)
    assert all(r.reason(k) == r.reason[k] for k in range(7))
    assert (r.status == 0).tolist() == r.feasible.tolist() == [x == "" for x in r.reason]
    lo = np.full((7, 8), 100.0)
    lo[1, 0] = 6000.0
    bad = td.solve(W, w, bounds=(lo, 5000.0))
    assert bad.status[1] == TensionStatus.INVALID_BOUNDS and "per-sample bounds" in bad.reason(1)
    one = td.solve(W[0], w[0])  # the single-pose path
    assert one.status.tolist() == [0] and one.reason == [""] and one.reason(0) == ""
