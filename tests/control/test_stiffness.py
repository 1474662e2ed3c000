"""Arm stiffness (seed 002 eq. 43, every term) against finite differences of the static model."""

import numpy as np
import pinocchio as pin
import pytest

import cablekit
from cablekit.control import Stiffness, balancing_tensions, stiffness
from cablekit.control.stiffness import (
    cable_axial_stiffness,
    joint_stiffness,
    point_hessians,
    seed_tensions,
)
from cablekit.errors import ConfigurationError, StiffnessError


@pytest.fixture(scope="module")
def arm():
    return cablekit.load_robot("arm8")


def residual(robot, q, tensions, wrench):
    """Static residual J_l^T t + g - J_p^T F from the robot's public methods only."""
    jl = robot.cable_jacobian(q)
    jp = robot.frame_jacobian(q, "tool")
    return jl.T @ tensions + robot.generalized_gravity(q) - jp.T @ wrench


def fd_stiffness(robot, q, t0, kc, wrench, h=1e-5):
    """Central differences of the residual with the cables as springs around q."""
    l0 = robot.cable_lengths(q)
    cols = []
    for j in range(robot.nv):
        e = np.zeros(robot.nv)
        e[j] = h
        rp = residual(robot, q + e, t0 + kc * (robot.cable_lengths(q + e) - l0), wrench)
        rm = residual(robot, q - e, t0 + kc * (robot.cable_lengths(q - e) - l0), wrench)
        cols.append((rp - rm) / (2 * h))
    return np.column_stack(cols)


@pytest.mark.parametrize("seed", range(6))
def test_joint_stiffness_matches_finite_differences(arm, seed):
    rng = np.random.default_rng(seed)
    q = rng.uniform(-0.55, 0.55, arm.nq)
    t = rng.uniform(5.0, 80.0, arm.num_cables)
    wrench = np.concatenate([rng.normal(size=3), 0.1 * rng.normal(size=3)])
    s = stiffness(arm, q, t, wrench)
    kc = cable_axial_stiffness(arm, q)
    fd = fd_stiffness(arm, q, t, kc, wrench)
    assert np.abs(s.joint - fd).max() <= 1e-6 * np.abs(fd).max()


def test_each_term_separately(arm):
    """Gravity, tension and wrench terms alone (zero cable stiffness) against FD."""
    rng = np.random.default_rng(42)
    q = rng.uniform(-0.5, 0.5, arm.nq)
    zero_k = np.zeros(arm.num_cables)
    zero_t = np.zeros(arm.num_cables)
    for t, f in [
        (zero_t, np.zeros(6)),  # dg/dq only
        (rng.uniform(10, 50, arm.num_cables), np.zeros(6)),  # + tension Hessians
        (zero_t, np.array([0.0, 0.0, 0.0, 0.3, -0.2, 0.1])),  # moment (non-symmetric)
        (zero_t, np.array([2.0, -1.0, 3.0, 0.0, 0.0, 0.0])),  # force
    ]:
        k_theta, _ = joint_stiffness(arm, q, t, f, zero_k)
        fd = fd_stiffness(arm, q, t, zero_k, f)
        assert np.abs(k_theta - fd).max() <= 1e-6 * max(np.abs(fd).max(), 1e-3)


def test_point_hessians_against_finite_differences(arm):
    """d^2 p / dq^2 of a hole frame from the Jacobian formula vs FD of frame Jacobians."""
    rng = np.random.default_rng(3)
    q = rng.uniform(-0.5, 0.5, arm.nq)
    frame = "j4_dist_h07"
    j6 = arm.frame_jacobian(q, frame)
    hess = point_hessians(j6[None, :3], j6[None, 3:])[0]
    h = 1e-6
    for k in range(arm.nv):
        e = np.zeros(arm.nv)
        e[k] = h
        djk = (arm.frame_jacobian(q + e, frame)[:3] - arm.frame_jacobian(q - e, frame)[:3]) / (
            2 * h
        )
        assert np.allclose(hess[:, :, k], djk, atol=1e-8)


def test_elastic_term_analytic_at_rest(arm):
    """m4_yaw at q = 0 with no tension: K = 1.5 k r^2, k = EA / (l_drive + 0.352 m)."""
    s = stiffness(arm, np.zeros(arm.nq), 0.0)
    k = 2.8e4 / (0.5 + 0.352)
    assert s.joint[7, 7] == pytest.approx(1.5 * k * 0.018**2, rel=1e-9)


def test_compliance_and_cartesian_stiffness(arm):
    q = np.full(arm.nq, 0.2)
    s = stiffness(arm, q, seed_tensions(arm))
    jp = arm.frame_jacobian(q, "tool")
    assert np.allclose(s.compliance, jp @ np.linalg.solve(s.joint, jp.T), rtol=1e-12, atol=0)
    assert np.allclose(s.compliance, s.compliance.T, atol=1e-14)  # no moment: symmetric
    assert s.k_z == pytest.approx(1.0 / s.compliance[2, 2], rel=1e-12)
    assert s.translational is not None
    assert np.allclose(s.translational @ s.compliance[:3, :3], np.eye(3), atol=1e-9)
    assert s.trace_Kt == pytest.approx(np.trace(s.translational), rel=1e-12)
    assert s.rigid_directions.shape == (0, 6)
    assert isinstance(s, Stiffness)


def test_straight_arm_is_rigid_along_x_and_roll(arm):
    s = stiffness(arm, np.zeros(arm.nq), 20.0)
    assert s.translational is None
    assert s.trace_Kt == np.inf
    assert np.isfinite(s.k_z) and s.k_z > 0
    # The rigid directions span x translation and roll exactly.
    basis = s.rigid_directions
    assert basis.shape == (2, 6)
    proj = basis.T @ basis
    expected = np.zeros((6, 6))
    expected[0, 0] = expected[3, 3] = 1.0
    assert np.allclose(proj, expected, atol=1e-9)


def test_batch_returns_one_result_per_configuration(arm):
    qs = np.array([np.zeros(arm.nq), np.full(arm.nq, 0.1)])
    out = stiffness(arm, qs, np.full((2, arm.num_cables), 20.0))
    assert isinstance(out, list) and len(out) == 2
    single = stiffness(arm, qs[1], 20.0)
    assert np.allclose(out[1].joint, single.joint)


@pytest.mark.parametrize("q", [np.zeros(8), np.full(8, 0.1), np.linspace(-0.3, 0.3, 8)])
def test_consistent_tensions_balance_gravity(arm, q):
    res = balancing_tensions(arm, q, t_min=20.0)
    assert res.feasible[0], res.reason[0]
    t = res.tensions[0]
    assert (t >= 20.0 - 1e-9).all()
    assert np.abs(residual(arm, q, t, np.zeros(6))).max() <= 1e-9


def test_seed_mode_does_not_balance_gravity(arm):
    """20 N in every cable leaves a torque at q = 0: seed mode is not an equilibrium."""
    r = residual(arm, np.zeros(arm.nq), seed_tensions(arm), np.zeros(6))
    assert np.abs(r).max() > 0.1


def test_wrong_tension_shape(arm):
    with pytest.raises(
        StiffnessError, match=r"tensions have shape \(11,\); valid: a scalar, \(12,\)"
    ):
        stiffness(arm, np.zeros(8), np.full(11, 20.0))


def test_negative_tension_names_the_cable(arm):
    t = np.full(12, 20.0)
    t[4] = -1.0
    with pytest.raises(
        StiffnessError, match=r"cable 'm2_c1' has tension -1.0 N; valid: finite and >= 0"
    ):
        stiffness(arm, np.zeros(8), t)


def test_nan_tension(arm):
    t = np.full(12, 20.0)
    t[0] = np.nan
    with pytest.raises(StiffnessError, match="cable 'm1_c0' has tension nan N"):
        stiffness(arm, np.zeros(8), t)


def test_configuration_outside_limits(arm):
    q = np.zeros(8)
    q[3] = 0.7
    with pytest.raises(
        ConfigurationError,
        match=r"joint 'm2_yaw' = 0.7 rad is outside its limits; valid: \[-0.6109, 0.6109\]",
    ):
        stiffness(arm, q, 20.0)


def test_bad_wrench(arm):
    with pytest.raises(StiffnessError, match="wrench must be 6 finite numbers"):
        stiffness(arm, np.zeros(8), 20.0, wrench=[0.0, 0.0, 1.0])


def test_robot_without_tool_frame_is_rejected():
    robot = cablekit.load_robot("cdpr6")
    with pytest.raises(cablekit.FrameNotFoundError, match="frame 'tool' is not in the model"):
        stiffness(robot, np.array([20.0, 20.0, 150.0, 0.0, 0.0, 0.0]), 1000.0)


def test_gravity_derivative_matches_pinocchio_sign(arm):
    """K with no cables at all is dg/dq (Pinocchio), i.e. FD of generalized_gravity."""
    q = np.full(arm.nq, 0.3)
    k_theta, _ = joint_stiffness(arm, q, np.zeros(12), np.zeros(6), np.zeros(12))
    dg = pin.computeGeneralizedGravityDerivatives(arm.model, arm.model.createData(), q)
    assert np.allclose(k_theta, dg, atol=1e-12)
    h = 1e-6
    fd = np.column_stack(
        [
            (arm.generalized_gravity(q + h * e) - arm.generalized_gravity(q - h * e)) / (2 * h)
            for e in np.eye(arm.nv)
        ]
    )
    assert np.allclose(k_theta, fd, atol=1e-8)


def test_singular_joint_stiffness_is_reported(arm):
    """No cables stiffness and no tension: a mechanism, reported, not a crash."""
    with pytest.raises(StiffnessError, match="the joint stiffness is singular"):
        stiffness(arm, np.zeros(8), 0.0, cable_stiffness=np.zeros(12))
