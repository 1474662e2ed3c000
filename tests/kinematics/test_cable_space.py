"""Joints -> 12 cables -> motors for arm8 (Figs. 8, 9, 12 of the arm's specification)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numerics import central_difference_atol

import cablekit
from cablekit import TrajectoryError
from cablekit.kinematics import (
    ARM8_ACTUATION,
    Actuation,
    CableSpaceTrajectory,
    check_motor_limits,
    joint_to_cable,
    plan_arm_move,
)

Q1 = np.deg2rad([10.0, -5.0, 8.0, 3.0, -6.0, 4.0, 5.0, -7.0])


@pytest.fixture(scope="module")
def arm() -> cablekit.CableRobot:
    return cablekit.load_robot("arm8")


@pytest.fixture(scope="module")
def move(arm):
    return plan_arm_move(arm, np.zeros(8), Q1, v_max=4e-3, a_max=1e-2, j_max=1e-1)


def test_actuation_of_arm8() -> None:
    # 1 mm per output turn at 416 rpm: 6.93 mm/s, above the arm's 4 mm/s requirement.
    assert ARM8_ACTUATION.max_cable_speed == pytest.approx(416e-3 / 60)
    assert ARM8_ACTUATION.gear_ratio == 36.0


def test_joint_to_cable_units_and_exact_speeds(arm) -> None:
    t = np.arange(0.0, 1.5, 2e-3)  # a smooth joint motion [rad], exact velocities
    q = np.sin(2 * t)[:, None] * Q1
    c = joint_to_cable(arm, t, q, 2 * np.cos(2 * t)[:, None] * Q1)
    assert isinstance(c, CableSpaceTrajectory)
    n = t.size
    assert c.lengths.shape == c.velocity.shape == (n, 12)
    # Lengths at q = 0: module k's cables run 0.040 + 0.104 (k - 1) m.
    np.testing.assert_allclose(c.lengths[0], np.repeat([0.040, 0.144, 0.248, 0.352], 3), atol=1e-12)
    np.testing.assert_allclose(c.lengths, arm.cable_lengths(q), rtol=0, atol=0)
    np.testing.assert_array_equal(c.displacement[0], 0.0)
    # Speeds J(q) qdot agree with central differences of the lengths, error O(dt^2).
    fd = (c.lengths[2:] - c.lengths[:-2]) / (2 * 2e-3)
    err = np.abs(c.velocity[1:-1] - fd).max()
    assert err < 1e-5 * np.abs(fd).max()
    fine = joint_to_cable(arm, t[::2], q[::2], 2 * np.cos(2 * t[::2])[:, None] * Q1)
    coarse = (fine.lengths[2:] - fine.lengths[:-2]) / (2 * 4e-3)
    assert np.abs(fine.velocity[1:-1] - coarse).max() == pytest.approx(4 * err, rel=0.05)
    # Motor side: 2 pi rad and 60 rpm per mm and per mm/s of cable.
    np.testing.assert_allclose(c.motor_angle, 2 * math.pi * c.displacement / 1e-3)
    np.testing.assert_allclose(c.motor_rpm, 60 * c.velocity / 1e-3)
    # Without velocities: np.gradient of the lengths.
    g = joint_to_cable(arm, t, q)
    # the same difference in another order: rounding of the lengths over the step
    atol = central_difference_atol(np.abs(c.lengths).max(), 2e-3)
    np.testing.assert_allclose(g.velocity[1:-1], fd, rtol=0, atol=atol)
    with pytest.raises(TrajectoryError, match="one time per q"):
        joint_to_cable(arm, t[:-1], q)
    with pytest.raises(TrajectoryError, match="one velocity per q"):
        joint_to_cable(arm, t, q, np.zeros((3, 8)))


def test_arm_move_reaches_target_together_and_within_cable_limits(arm, move) -> None:
    j = move.joints
    np.testing.assert_array_equal(j.p[0], 0.0)
    np.testing.assert_array_equal(j.p[-1], Q1)
    np.testing.assert_array_equal(j.v[-1], 0.0)
    # All joints and cables start and stop on the same samples.
    last = {int(np.flatnonzero(j.v[:, i])[-1]) for i in range(8)}
    last |= {int(np.flatnonzero(move.cables.velocity[:, i])[-1]) for i in range(12)}
    assert len(last) == 1
    # Cable speeds are the exact J(q) qdot (the planner interpolates l(s) by a spline).
    exact = joint_to_cable(arm, j.t[::25], j.p[::25], j.v[::25])
    np.testing.assert_allclose(move.cables.velocity[::25], exact.velocity, rtol=0, atol=1e-10)
    np.testing.assert_allclose(move.cables.lengths, arm.cable_lengths(j.p), rtol=0, atol=0)
    # Limits: speed, and the backward-difference acceleration and jerk of the sampled speeds.
    vel = move.cables.velocity
    acc = np.diff(vel, axis=0) / 1e-3
    jerk = np.diff(acc, axis=0) / 1e-3
    peaks = np.abs(vel).max(), np.abs(acc).max(), np.abs(jerk).max()
    np.testing.assert_allclose(move.cable_peaks, peaks, rtol=1e-12)
    ratios = [p / lim for p, lim in zip(peaks, (4e-3, 1e-2, 1e-1))]
    assert max(ratios) <= 1 + 1e-9
    assert max(ratios) >= 1 - 1e-3, "time-optimal: some cable limit is active"


def test_limiting_cable_is_the_most_loaded(move) -> None:
    vel = move.cables.velocity
    acc = np.diff(vel, axis=0) / 1e-3
    jerk = np.diff(acc, axis=0) / 1e-3
    load = np.max(
        [
            np.abs(vel).max(0) / 4e-3,
            np.abs(acc).max(0) / 1e-2,
            np.abs(jerk).max(0) / 1e-1,
        ],
        axis=0,
    )
    names = cablekit.load_robot("arm8").cable_names
    assert move.limiting_cable == names[int(np.argmax(load))]


def test_motor_check_flags_a_move_too_fast_for_the_m2006(arm, move) -> None:
    assert move.motors.within_limits
    assert move.motors.peak_rpm.max() == pytest.approx(60 * move.cable_peaks[0] / 1e-3)
    assert move.motors.rpm_limit == 416.0
    fast = plan_arm_move(arm, np.zeros(8), Q1, v_max=10e-3, a_max=1.0, j_max=100.0)
    assert not fast.motors.within_limits
    assert fast.motors.utilisation > 1
    assert fast.motors.limiting_cable == arm.cable_names[int(np.argmax(fast.motors.peak_rpm))]
    # A slower drive (half the rpm) turns the default move into a violation, same cable.
    slow = Actuation(max_output_rpm=200.0)
    check = check_motor_limits(move.cables, arm.cable_names, slow)
    assert not check.within_limits
    assert check.limiting_cable == move.motors.limiting_cable


def test_asymmetric_limits_and_zero_move(arm) -> None:
    m = plan_arm_move(arm, np.zeros(8), Q1, 4e-3, 1e-2, 1e-1, a_max_dec=5e-3, j_max_dec=5e-2)
    acc = np.diff(m.cables.velocity, axis=0) / 1e-3
    assert np.abs(acc).max() <= 1e-2 * (1 + 1e-9)
    assert m.joints.duration > plan_arm_move(arm, np.zeros(8), Q1).joints.duration
    still = plan_arm_move(arm, Q1, Q1)
    assert still.joints.t.size == 1 and still.motors.within_limits
    with pytest.raises(TrajectoryError, match="v_max"):
        plan_arm_move(arm, np.zeros(8), Q1, v_max=-1.0)


@pytest.mark.parametrize("seed", range(5))
def test_a_move_to_the_start_is_still_at_any_pose(arm, seed) -> None:
    # The batched FK rounds one configuration to lengths up to an ulp apart;
    # that noise is not a move (it used to be timed as a 2e-14 m move).
    rng = np.random.default_rng(seed)
    q = rng.uniform(-0.2, 0.2, 8)
    still = plan_arm_move(arm, q, q)
    assert still.joints.t.size == 1 and still.joints.duration == 0.0
    np.testing.assert_array_equal(still.cables.displacement, 0.0)


def test_a_micro_move_is_still_a_move(arm) -> None:
    # 1e-9 rad moves each cable by ~1e-11 m: far above the rounding threshold
    # (64 ulps of a 0.35 m length = 5e-15 m), so it is timed, not held.
    q1 = Q1 + 1e-9
    m = plan_arm_move(arm, Q1, q1, dt=1e-6)
    assert m.joints.t.size > 1
    assert np.abs(m.cables.displacement[-1]).max() > 1e-12
