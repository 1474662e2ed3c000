import warnings

import numpy as np
import pytest
import qpsolvers

from cablekit.control.tension_distribution import TensionDistributor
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

    def solve(self, W, w):
        original = self._active_set
        calls = {"n": 0}

        def stage(Ws, ws, at_lo, at_hi, lo, hi):
            calls["n"] += 1
            if calls["n"] == 1:  # the batched stage 2
                return np.zeros(at_lo.shape), np.zeros(len(ws), dtype=bool)
            return original(Ws, ws, at_lo, at_hi, lo, hi)

        self._active_set = stage
        try:
            return super().solve(W, w)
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
    with pytest.raises(TensionBoundsError, match=r"cable 'c1' \(sample 1\): t_min = 200.0 N"):
        td.solve(W, np.array([[10.0], [10.0]]), bounds=([[0.0, 0.0], [200.0, 0.0]], 100.0))


def test_bad_input():
    with pytest.raises(TensionBoundsError, match=r"cable 'c2': t_min = 5.0 N > t_max = 1.0 N"):
        TensionDistributor(2, [0.0, 5.0], [1.0, 1.0])
    with pytest.raises(TensionBoundsError, match="weight -1.0 is not valid"):
        TensionDistributor(2, 0.0, 1.0, weights=[1.0, -1.0])
    td = TensionDistributor(2, 0.0, 1.0)
    with pytest.raises(TensionBoundsError, match="non-finite entry nan"):
        td.solve(np.array([[1.0, np.nan]]), np.array([1.0]))
    with pytest.raises(TensionBoundsError, match=r"W must be \(k, 2\)"):
        td.solve(np.ones((1, 3)), np.ones(1))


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
