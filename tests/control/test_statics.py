"""Static equilibrium on elastic cables and the hanging-weight test against k_z."""

import dataclasses

import numpy as np
import pytest

import cablekit
from cablekit.control import balancing_tensions, stiffness, weight_test
from cablekit.control.statics import cable_springs, solve_equilibrium
from cablekit.errors import ConfigurationError, StiffnessError
from cablekit.robots import bundled_urdf_path

EA = 2.8e4  # [N] arm8 spec
L_DRIVE = 0.5  # [m] arm8 spec


@pytest.fixture(scope="module")
def arm_c5():
    """arm8 with EA(T) = EA0 + 5 T."""
    base = cablekit.load_robot("arm8")
    cables = [dataclasses.replace(cable, ea_per_tension=5.0) for cable in base.cables]
    return cablekit.CableRobot.from_urdf(
        bundled_urdf_path("arm8"), cables, name="arm8", gravity=base.gravity
    )


def log_spring(robot, q, rest):
    """c = 0 held run: T = EA ln((l_drive + l(q)) / L0) [N]."""
    return EA * np.log((L_DRIVE + robot.cable_lengths(q)) / rest)


def residual(robot, q, tensions, wrench):
    jl = robot.cable_jacobian(q)
    jp = robot.frame_jacobian(q, "tool")
    return jl.T @ tensions + robot.generalized_gravity(q) - jp.T @ wrench


def test_springs_carry_the_reference_tensions(arm):
    q = np.full(arm.nq, 0.1)
    t = balancing_tensions(arm, q).tensions[0]
    springs = cable_springs(arm, q, t)
    assert np.allclose(springs.tensions(arm, q), t, rtol=0, atol=1e-9)
    run = L_DRIVE + arm.cable_lengths(q)
    assert np.allclose(springs.rest_length, run * np.exp(-t / EA), rtol=1e-15, atol=0)
    assert np.allclose(springs.stiffness, EA / run, rtol=1e-15, atol=0)


def test_spring_rate_is_the_cable_stiffness(arm_c5):
    """d t_i / d l_i of the held run = EA(T_i) / (l_drive + l_i) (FD on the law, c = 5)."""
    q = np.full(arm_c5.nq, 0.1)
    t = balancing_tensions(arm_c5, q).tensions[0]
    springs = cable_springs(arm_c5, q, t)
    lengths = arm_c5.cable_lengths(q)
    h = 1e-7
    rate = (springs.tensions_at(lengths + h) - springs.tensions_at(lengths - h)) / (2 * h)
    assert np.allclose(rate, (EA + 5.0 * t) / (L_DRIVE + lengths), rtol=1e-6, atol=0)
    assert np.allclose(springs.stiffness, (EA + 5.0 * t) / (L_DRIVE + lengths), rtol=1e-15)


def test_unloaded_arm_stays_put(arm):
    q = np.full(arm.nq, 0.1)
    t = balancing_tensions(arm, q).tensions[0]
    eq = solve_equilibrium(arm, cable_springs(arm, q, t), q)
    assert eq.converged
    assert np.abs(eq.q - q).max() < 1e-12


@pytest.mark.parametrize("q", [np.zeros(8), np.full(8, 0.1), np.linspace(-0.2, 0.3, 8)])
def test_small_weight_matches_analytic_k_z(arm, q):
    """The seed's experiment with 10 g: k = m g / sag within 2 % of 1 / C[2, 2]."""
    w = weight_test(arm, q, 0.01)
    assert w.converged
    assert w.sag > 0
    assert abs(w.k_measured / w.k_z - 1.0) < 0.02
    # and much closer: the load is small, so the response is linear
    assert abs(w.k_measured / w.k_z - 1.0) < 1e-3


def test_loaded_equilibrium_balances_every_force(arm):
    """Independent check of the Newton result with the robot's public kinematics."""
    q = np.full(arm.nq, 0.1)
    t = balancing_tensions(arm, q).tensions[0]
    springs = cable_springs(arm, q, t)
    load = np.array([0.0, 0.0, -0.2 * arm.gravity, 0.0, 0.0, 0.0])
    eq = solve_equilibrium(arm, springs, q, load)
    assert eq.converged
    t_eq = log_spring(arm, eq.q, springs.rest_length)
    assert np.allclose(eq.tensions, t_eq, rtol=1e-12, atol=0)
    assert np.abs(residual(arm, eq.q, t_eq, load)).max() < 1e-10


def test_newton_converges_quadratically_with_tension_dependent_ea(arm_c5):
    """The exact Jacobian (eq. 43 with k_i(T_i)): ||r|| after step 2 <= ||r||^2 after step 1.

    With the tension term of k_i left out (k_i = EA0 / run) the rate is
    linear, ~6e-3 per step: 3e-5 N m after step 2 where this reaches 3e-9 N m.
    """
    q = np.full(arm_c5.nq, 0.1)
    t = balancing_tensions(arm_c5, q).tensions[0]
    springs = cable_springs(arm_c5, q, t)
    load = np.array([0.0, 0.0, -0.2 * arm_c5.gravity, 0.0, 0.0, 0.0])
    r1, r2 = (
        solve_equilibrium(arm_c5, springs, q, load, max_iterations=n).residual for n in (1, 2)
    )
    assert r2 <= r1**2
    eq = solve_equilibrium(arm_c5, springs, q, load)
    assert eq.converged and not eq.slack
    assert eq.iterations <= 3
    t_eq = springs.model.run_tension(arm_c5.cable_lengths(eq.q), springs.rest_length)
    assert np.abs(residual(arm_c5, eq.q, t_eq, load)).max() < 1e-10


def test_sag_is_linear_for_small_loads(arm):
    a = weight_test(arm, np.zeros(arm.nq), 0.01)
    b = weight_test(arm, np.zeros(arm.nq), 0.02)
    assert b.sag / a.sag == pytest.approx(2.0, rel=1e-3)


def test_seed_experiment_numbers(arm):
    """100 g on the horizontal arm: cablekit's k is 438.6 N/m (seed: 526.3 measured).

    The logarithmic spring law of the held runs moved k by -2.5e-6 relative
    from the linear law's 438.623 N/m (a second-order effect of the strain).
    """
    w = weight_test(arm, np.zeros(arm.nq), 0.1)
    assert w.converged
    assert w.k_measured == pytest.approx(438.6, rel=1e-3)
    assert w.sag == pytest.approx(0.1 * 9.81 / 438.6, rel=1e-3)
    s = stiffness(arm, np.zeros(arm.nq), w.tensions)
    assert w.k_z == pytest.approx(s.k_z, rel=1e-3)


def test_pretension_softens_this_model(arm):
    """With EA independent of tension, the tension term of eq. 43 is destabilising."""
    low = weight_test(arm, np.zeros(arm.nq), 0.1, t_min=20.0)
    high = weight_test(arm, np.zeros(arm.nq), 0.1, t_min=100.0)
    assert high.sag > low.sag


def test_heavy_load_reports_slack_cable(arm):
    q = np.full(arm.nq, 0.1)
    t = balancing_tensions(arm, q).tensions[0]
    load = np.array([0.0, 0.0, -50.0 * arm.gravity, 0.0, 0.0, 0.0])
    eq = solve_equilibrium(arm, cable_springs(arm, q, t), q, load)
    assert not eq.converged
    assert "beyond what the held cables can carry" in eq.reason
    assert len(eq.slack) > 0


def test_moderate_load_with_slack_cables_converges(arm):
    """1 kg at q = 0.1 rad: some cables go slack and carry nothing; the rest hold."""
    q = np.full(arm.nq, 0.1)
    t = balancing_tensions(arm, q).tensions[0]
    springs = cable_springs(arm, q, t)
    load = np.array([0.0, 0.0, -1.0 * arm.gravity, 0.0, 0.0, 0.0])
    eq = solve_equilibrium(arm, springs, q, load)
    assert eq.converged and eq.slack
    spring = log_spring(arm, eq.q, springs.rest_length)
    assert np.allclose(eq.tensions, np.maximum(spring, 0.0), rtol=1e-12, atol=1e-12)
    for name in eq.slack:
        assert eq.tensions[arm.cable_names.index(name)] == 0.0
    assert np.abs(residual(arm, eq.q, eq.tensions, load)).max() < 1e-10


def test_bad_input(arm):
    with pytest.raises(StiffnessError, match="mass must be finite and >= 0"):
        weight_test(arm, np.zeros(8), -0.1)
    with pytest.raises(StiffnessError, match="tensions must be 12 finite values >= 0"):
        cable_springs(arm, np.zeros(8), np.full(3, 20.0))
    with pytest.raises(ConfigurationError, match="outside its limits"):
        weight_test(arm, np.full(8, 0.7), 0.01)
