"""Regression tests of issue 10: hostile numbers to the control modules."""

import numpy as np
import pytest

import cablekit
from cablekit.control.admittance import Admittance
from cablekit.control.statics import cable_springs, solve_equilibrium
from cablekit.control.stiffness import balancing_tensions, stiffness
from cablekit.control.stiffness_planning import maximize_stiffness
from cablekit.control.tension_distribution import TensionDistributor
from cablekit.errors import AdmittanceError, CablekitError, StiffnessError, TensionBoundsError


@pytest.fixture(scope="module")
def arm8():
    return cablekit.load_robot("arm8")


# --- admittance ---------------------------------------------------------------------


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_admittance_step_refuses_non_finite_input_and_keeps_its_state(bad):
    adm, ref = Admittance(1.0, 20.0, 100.0, 1e-3), Admittance(1.0, 20.0, 100.0, 1e-3)
    for _ in range(10):
        adm.step(1.0)
        ref.step(1.0)
    with pytest.raises(AdmittanceError) as info:
        adm.step(bad)
    assert "force_error" in str(info.value) and repr(float(bad)) in str(info.value)
    assert adm.step(1.0) == ref.step(1.0)  # continues from the state before the error


def test_admittance_array_step_names_the_channel():
    adm = Admittance(1.0, 20.0, 100.0, 1e-3)
    adm.step(np.ones(3))
    with pytest.raises(AdmittanceError, match=r"force_error\[1\]"):
        adm.step(np.array([1.0, np.nan, 1.0]))
    assert np.isfinite(adm.step(np.ones(3))).all()


def test_admittance_filter_refuses_non_finite_input():
    adm = Admittance(1.0, 20.0, 100.0, 1e-3)
    with pytest.raises(AdmittanceError, match="force_errors"):
        adm.filter(np.array([1.0, np.nan]))
    assert adm.step(1.0) == Admittance(1.0, 20.0, 100.0, 1e-3).step(1.0)


def test_admittance_set_output_refuses_nan():
    adm = Admittance(1.0, 20.0, 100.0, 1e-3)
    adm.step(1.0)
    with pytest.raises(AdmittanceError, match="displacement"):
        adm.set_output(np.nan)


# --- tension distribution ------------------------------------------------------------


@pytest.mark.parametrize(("lo", "hi"), [(np.inf, np.inf), (-np.inf, -np.inf), (np.inf, 1.0)])
def test_distributor_refuses_infinite_t_min_or_minus_inf_t_max(lo, hi):
    # was: accepted, then OSQPException (or t_min > t_max)
    with pytest.raises(TensionBoundsError, match="t_min|t_max"):
        TensionDistributor(8, lo, hi)


def test_distributor_empty_batch():
    td = TensionDistributor(8, 0.0, 100.0)
    res = td.solve(np.zeros((0, 6, 8)), np.zeros((0, 6)))
    assert res.tensions.shape == (0, 8) and res.feasible.shape == (0,)
    assert res.residual.shape == (0,) and res.reason == []


@pytest.mark.parametrize("scale", [1e-300, 1e-200, 1e160, 1e200, 1e300])
@pytest.mark.parametrize("batched", [False, True])
def test_distributor_scaled_wrench_matrix(scale, batched):
    # was: LinAlgError / "overflow" verdicts: W t = w is invariant to scaling both
    rng = np.random.default_rng(0)
    W = rng.normal(size=(6, 8))
    w = W @ rng.uniform(10.0, 90.0, 8)
    td = TensionDistributor(8, 0.0, 100.0)
    ref = td.solve(W, w)
    Ws, ws = W * scale, w * scale
    res = td.solve(Ws[None], ws[None]) if batched else td.solve(Ws, ws)
    assert ref.feasible[0] and res.feasible[0], res.reason
    np.testing.assert_allclose(res.tensions[0], ref.tensions[0], rtol=1e-9, atol=1e-9)
    assert res.residual[0] <= 1e-9


def test_distributor_residual_of_a_wrench_whose_square_overflows():
    # was: |w|^2 overflowed to inf in the one-sample path and the residual read 0.0
    rng = np.random.default_rng(0)
    W = rng.normal(size=(6, 8))
    w = W @ rng.uniform(10.0, 90.0, 8) * 1e154 / 60  # |w| ~ 1e155: w @ w = inf
    res = TensionDistributor(8, 0.0, 1e160).solve(W, w)
    scaled = (W @ res.tensions[0] - w) / 1e154, w / 1e154
    expected = np.linalg.norm(scaled[0]) / np.linalg.norm(scaled[1])
    assert res.feasible[0] and 0.0 < expected <= 1e-12
    # a residual at rounding level, as computed independently (not a vacuous 0.0)
    assert expected / 4 <= res.residual[0] <= 4 * expected


def test_distributor_huge_wrench_is_infeasible_with_a_finite_residual():
    rng = np.random.default_rng(0)
    W = rng.normal(size=(6, 8))
    w = W @ rng.uniform(10.0, 90.0, 8) * 1e300
    res = TensionDistributor(8, 0.0, 100.0).solve(W, w)
    assert not res.feasible[0] and "above its maximum" in res.reason[0]
    assert np.isfinite(res.residual[0])


# --- stiffness and statics -------------------------------------------------------------


@pytest.mark.parametrize("bad", [np.nan, np.inf, -1.0])
def test_stiffness_refuses_bad_cable_stiffness(arm8, bad):
    kc = np.full(arm8.num_cables, 1e4)
    kc[3] = bad
    with pytest.raises(StiffnessError, match="cable_stiffness") as info:
        stiffness(arm8, np.zeros(8), 20.0, cable_stiffness=kc)
    assert arm8.cable_names[3] in str(info.value)


def test_stiffness_scalar_cable_stiffness(arm8):
    s = stiffness(arm8, np.zeros(8), 20.0, cable_stiffness=1e4)
    t = stiffness(arm8, np.zeros(8), 20.0, cable_stiffness=np.full(arm8.num_cables, 1e4))
    np.testing.assert_array_equal(s.joint, t.joint)


def test_stiffness_empty_batch(arm8):
    # was: ValueError: attempt to get argmin of an empty sequence
    assert stiffness(arm8, np.zeros((0, 8)), 20.0) == []
    res = balancing_tensions(arm8, np.zeros((0, 8)))
    assert res.tensions.shape == (0, arm8.num_cables)


@pytest.mark.parametrize("bad", [-1, 0, 1.5, np.nan])
def test_solve_equilibrium_refuses_bad_iteration_counts(arm8, bad):
    springs = cable_springs(arm8, np.zeros(8), np.full(arm8.num_cables, 20.0))
    with pytest.raises(CablekitError, match="max_iterations"):
        solve_equilibrium(arm8, springs, np.zeros(8), max_iterations=bad)


def test_solve_equilibrium_refuses_a_nan_wrench(arm8):
    springs = cable_springs(arm8, np.zeros(8), np.full(arm8.num_cables, 20.0))
    with pytest.raises(StiffnessError, match="wrench"):
        solve_equilibrium(arm8, springs, np.zeros(8), wrench=[0, 0, np.nan, 0, 0, 0])


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("max_iterations", -1),
        ("step", np.nan),
        ("min_step", -1.0),
        ("fd_step", 0.0),
    ],
)
def test_maximize_stiffness_refuses_bad_numbers(arm8, name, value):
    with pytest.raises(CablekitError, match=name):
        maximize_stiffness(arm8, (0.39, -0.05, 0.05), np.zeros(8), **{name: value})
