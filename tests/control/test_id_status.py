"""InverseDynamicsResult.status: one code per sample, 0 exactly where feasible, and reason(k)."""

import numpy as np
import pytest

from cablekit.control import inverse_dynamics
from cablekit.control.inverse_dynamics import InverseDynamicsStatus as S
from cablekit.outcomes import Reasons


def _consistent(sol):
    assert sol.status.dtype == np.int8 and sol.status.shape == sol.feasible.shape
    np.testing.assert_array_equal(sol.status == S.FEASIBLE, sol.feasible)
    assert isinstance(sol.reason, Reasons)
    for k in range(len(sol.feasible)):
        assert sol.reason(k) == sol.reason[k]
        assert (sol.reason[k] == "") == bool(sol.feasible[k])
        S(int(sol.status[k]))  # a known code


def _grid(n, seed):
    rng = np.random.default_rng(seed)
    q = np.zeros((n, 6))
    q[:, 0], q[:, 1], q[:, 2] = (
        rng.uniform(-7, 7, n),
        rng.uniform(-5.5, 5.5, n),
        rng.uniform(0.2, 5, n),
    )
    return q


@pytest.mark.parametrize("model", ["straight", "elastic", "catenary"])
def test_redundant_statuses_match_feasibility(cogiro, model):
    sol = inverse_dynamics(cogiro, _grid(60, 3), 0, 0, model)
    _consistent(sol)
    assert sol.feasible.any() and not sol.feasible.all()
    assert set(sol.status[~sol.feasible].tolist()) <= {
        S.TENSION_BOUND,
        S.NO_CONVERGENCE,
        S.SINGULAR,
    }


@pytest.mark.parametrize("model", ["straight", "catenary"])
def test_a_tension_bound_is_its_own_code(cdpr, model):
    q = np.tile(cdpr.neutral(), (4, 1))
    q[:, 0] += [0.0, 1.0, 2.0, 3.0]
    sol = inverse_dynamics(cdpr, q, 0, 0, model, tension_bounds=(0.0, 1.0))
    _consistent(sol)
    assert (sol.status == S.TENSION_BOUND).all()
    assert "above its maximum" in sol.reason(0)
    alone = inverse_dynamics(cdpr, q[1], 0, 0, model, tension_bounds=(0.0, 1.0))
    assert alone.status.tolist() == [S.TENSION_BOUND] and alone.reason == [sol.reason[1]]


def test_no_convergence_and_feasible_one_pose(cdpr):
    q0, z = cdpr.neutral(), np.zeros(6)
    stuck = inverse_dynamics(cdpr, q0, z, z, "catenary", tol=1e-18, max_iterations=5)
    _consistent(stuck)
    assert stuck.status.tolist() == [S.NO_CONVERGENCE]
    fine = inverse_dynamics(cdpr, q0, z, z, "catenary")
    _consistent(fine)
    assert fine.status.tolist() == [S.FEASIBLE]


def test_chunks_keep_the_statuses(cogiro, monkeypatch):
    import importlib

    limits = importlib.import_module("cablekit.control.dynamics.limits")
    q = _grid(20, 5)
    whole = inverse_dynamics(cogiro, q, 0, 0, "catenary")
    monkeypatch.setattr(limits, "CHUNK", 6)
    chunked = inverse_dynamics(cogiro, q, 0, 0, "catenary")
    np.testing.assert_array_equal(whole.status, chunked.status)
    assert isinstance(chunked.reason, Reasons) and chunked.reason == whole.reason
