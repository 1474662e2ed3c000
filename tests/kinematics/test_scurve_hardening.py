"""Regression tests: hostile numbers to the S-curve planners and plan_arm_move."""

import numpy as np
import pytest

import cablekit
from cablekit.errors import CablekitError, ConfigurationError, TrajectoryError, WorkTooLargeError
from cablekit.kinematics.cable_space import plan_arm_move
from cablekit.kinematics.polynomial import polynomial_s_curve
from cablekit.kinematics.scurve import s_curve
from cablekit.kinematics.streaming import SCurveInput, SCurveStream


def _check_move(traj, distance, v, a, j, rel=1e-9):
    assert np.isfinite(traj.p).all() and np.isfinite(traj.v).all()
    assert traj.p[-1] == distance
    assert traj.v[0] == traj.v[-1] == 0.0
    assert traj.a[0] == traj.a[-1] == 0.0
    assert np.abs(traj.v).max() <= v * (1 + rel)
    assert np.abs(traj.a).max() <= a * (1 + rel)
    assert np.abs(traj.j).max() <= j * (1 + rel)


@pytest.mark.parametrize("distance", [1e-300, 5e-324, -1e-300, 1e-30])
def test_tiny_distance_is_a_clean_answer_or_error(distance):
    # was: ZeroDivisionError in _ramp_time
    try:
        traj = s_curve(distance, 1.0, 1.0, 1.0)
    except TrajectoryError as exc:
        assert "dt" in str(exc) and "shorter than one sample" in str(exc)
    else:
        _check_move(traj, distance, 1.0, 1.0, 1.0)


@pytest.mark.parametrize(
    "limits",
    [(1e300, 1e300, 1e300), (1e300, 1.0, 1.0), (1.0, 1e300, 1.0), (1.0, 1.0, 1e300)],
)
def test_huge_limits(limits):
    # was: ZeroDivisionError and "math domain error" (NaN in math.ceil)
    try:
        traj = s_curve(1.0, *limits, dt=1e-3)
    except TrajectoryError as exc:
        assert "dt" in str(exc)
    else:
        _check_move(traj, 1.0, *limits)


def test_huge_jerk_limit_gives_the_acceleration_limited_move():
    traj = s_curve(1.0, 1.0, 1.0, 1e300, dt=1e-3)
    _check_move(traj, 1.0, 1.0, 1.0, 1e300)
    assert traj.duration == pytest.approx(2.0, abs=5e-3)


@pytest.mark.parametrize("name", ["v_max", "a_max", "j_max", "a_max_dec", "j_max_dec", "dt"])
@pytest.mark.parametrize("value", [np.nan, np.inf, -1.0, 0.0])
def test_bad_limits_name_the_argument(name, value):
    kwargs = {"v_max": 1.0, "a_max": 1.0, "j_max": 1.0, "dt": 1e-3, name: value}
    with pytest.raises(TrajectoryError, match=name):
        s_curve(1.0, **kwargs)


def test_too_many_samples_says_how_many_and_the_memory():
    with pytest.raises(TrajectoryError) as info:
        s_curve(1e300, 1.0, 1.0, 1.0)
    msg = str(info.value)
    assert "samples" in msg and "GB" in msg


def test_tiny_limits_with_huge_duration_refused():
    with pytest.raises(TrajectoryError, match="samples"):
        s_curve(1.0, 1e-300, 1e-300, 1e-300)


def test_extreme_values_in_streaming_and_polynomial():
    for fn in (
        lambda: SCurveStream(SCurveInput(1.0, 1e300, 1e300, 1e300)),
        lambda: polynomial_s_curve(1.0, 1e300, 1.0, 1.0),
        lambda: polynomial_s_curve(1e-300, 1.0, 1.0, 1.0),
    ):
        try:
            fn()
        except CablekitError:
            pass


@pytest.fixture(scope="module")
def arm8():
    return cablekit.load_robot("arm8")


def test_plan_arm_move_refuses_q_outside_the_joint_limits(arm8):
    q1 = np.full(arm8.nq, 5.0)
    with pytest.raises(ConfigurationError) as info:
        plan_arm_move(arm8, np.zeros(arm8.nq), q1)
    msg = str(info.value)
    assert "'m1_yaw' = 5 rad" in msg and "[-0.6109, 0.6109]" in msg


def test_plan_arm_move_refuses_a_platform_robot_fast():
    cdpr = cablekit.load_robot("cdpr6")
    # was: 106 s and 6.7 GB before failing
    with pytest.raises(TrajectoryError, match="platform robot"):
        plan_arm_move(cdpr, np.zeros(6), np.array([20, 23, 150, 0, 0, 0], dtype=float))


def test_plan_arm_move_refuses_work_that_cannot_fit(arm8):
    with pytest.raises(WorkTooLargeError) as info:
        plan_arm_move(arm8, np.zeros(8), np.full(8, 0.5), v_max=1e-8)
    msg = str(info.value)
    assert "5.92e+09 samples" in msg and "5.73e+03 GB" in msg
    assert info.value.samples > 1e9


def test_plan_arm_move_bad_limit_named(arm8):
    with pytest.raises(TrajectoryError, match="v_max"):
        plan_arm_move(arm8, np.zeros(arm8.nq), np.zeros(arm8.nq), v_max=np.nan)


def test_joint_to_cable_and_motor_check_accept_an_empty_batch(arm8):
    # was: IndexError (lengths[0] of no samples)
    from cablekit.kinematics.cable_space import check_motor_limits, joint_to_cable

    cables = joint_to_cable(arm8, np.zeros(0), np.zeros((0, 8)))
    assert cables.lengths.shape == cables.motor_rpm.shape == (0, arm8.num_cables)
    check = check_motor_limits(cables, arm8.cable_names)
    assert check.within_limits and check.peak_rpm.shape == (arm8.num_cables,)
