"""TrajectoryLimits: one value for the limits of every planner, the same plans as the keywords."""

import dataclasses

import numpy as np
import pytest

import cablekit
from cablekit.errors import TrajectoryError
from cablekit.kinematics import (
    ARM_LIMITS,
    PolynomialStream,
    SCurveInput,
    SCurveStream,
    TrajectoryLimits,
    plan_arm_move,
    plan_s_curve,
    polynomial_s_curve,
    s_curve,
)
from cablekit.kinematics.polynomial import plan_polynomial

KEYWORDS = {"v_max": 0.5, "a_max": 2.0, "j_max": 7.0, "a_max_dec": 1.0, "j_max_dec": 3.0}
CABLES = np.linspace(-0.02, 0.02, 5)
PER_AXIS = {"v_max": np.linspace(3e-3, 5e-3, 5), "a_max": 1e-2, "j_max": np.full(5, 0.1)}


def same(a, b) -> bool:
    return all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


@pytest.mark.parametrize(
    ("distance", "keywords"),
    [(0.3, KEYWORDS), (-0.7, {**KEYWORDS, "a_max_dec": None}), (CABLES, PER_AXIS)],
)
def test_every_planner_gives_the_same_plan_from_both_spellings(distance, keywords) -> None:
    limits = TrajectoryLimits(**keywords)
    for planner in (s_curve, plan_s_curve, polynomial_s_curve, plan_polynomial):
        assert same(
            planner(distance, dt=1e-3, limits=limits), planner(distance, dt=1e-3, **keywords)
        )
    for stream in (SCurveStream, PolynomialStream):
        a = stream(SCurveInput(distance, dt=1e-3, start=0.1, limits=limits))
        b = stream(SCurveInput(distance, dt=1e-3, start=0.1, **keywords))
        while not a.finished:
            assert same(a.update()[1:], b.update()[1:])
        assert b.finished


def test_plan_arm_move_same_move_from_both_spellings() -> None:
    arm = cablekit.load_robot("arm8")
    q1 = np.deg2rad([10.0, -5.0, 8.0, 3.0, -6.0, 4.0, 5.0, -7.0])
    default = plan_arm_move(arm, np.zeros(8), q1)
    for move in (
        plan_arm_move(arm, np.zeros(8), q1, limits=ARM_LIMITS),
        plan_arm_move(arm, np.zeros(8), q1, v_max=4e-3, a_max=1e-2, j_max=1e-1),
    ):
        assert same(move.joints, default.joints) and same(move.cables, default.cables)
        assert move.limiting_cable == default.limiting_cable
        assert move.cable_peaks == default.cable_peaks
    fast = TrajectoryLimits(5e-3, 2e-2, 3e-1, a_max_dec=1e-2, j_max_dec=1e-1)
    a = plan_arm_move(arm, np.zeros(8), q1, dt=2e-3, limits=fast)
    b = plan_arm_move(arm, np.zeros(8), q1, 5e-3, 2e-2, 3e-1, 2e-3, 1e-2, 1e-1)
    assert same(a.joints, b.joints) and same(a.cables, b.cables)
    with pytest.raises(TrajectoryError, match=r"plan_arm_move: v_max .* a number \[m/s\]"):
        plan_arm_move(arm, np.zeros(8), q1, limits=TrajectoryLimits((1e-3, 2e-3), 1e-2, 1e-1))


def test_defaults_and_broadcasting() -> None:
    lim = TrajectoryLimits(1, 2.0, np.float32(4.0))
    assert lim.values() == (1.0, 2.0, 4.0, 2.0, 4.0)
    assert lim == TrajectoryLimits(1.0, 2.0, 4.0, 2.0, 4.0) and hash(lim) == hash(lim.values())
    axes = TrajectoryLimits(np.array([1.0, 2.0]), 3.0, 4.0).per_axis(2)
    assert axes["v_max"].shape == (2,) and axes["a_max_dec"].shape == ()
    with pytest.raises(dataclasses.FrozenInstanceError):
        lim.v_max = 3.0  # type: ignore[misc]
    assert lim.scaled(0.5).values() == (0.5, 1.0, 2.0, 1.0, 2.0)


@pytest.mark.parametrize("name", ["v_max", "a_max", "j_max", "a_max_dec", "j_max_dec"])
@pytest.mark.parametrize("value", [np.nan, np.inf, -1.0, 0.0, [1.0, -2.0]])
def test_bad_values_name_the_field_and_the_range(name, value) -> None:
    kwargs = {"v_max": 1.0, "a_max": 1.0, "j_max": 1.0, name: value}
    with pytest.raises(TrajectoryError) as info:
        TrajectoryLimits(**kwargs)
    msg = str(info.value)
    assert (
        msg.startswith(f"TrajectoryLimits: {name} = ") and "valid: a finite number > 0 [u/s" in msg
    )
    assert info.value.name == name


def test_bad_shapes_and_types() -> None:
    with pytest.raises(TrajectoryError, match=r"v_max = 'array of shape \(1, 2\)'.*1-D"):
        TrajectoryLimits([[1.0, 2.0]], 1.0, 1.0)
    with pytest.raises(TrajectoryError, match="a_max = True"):
        TrajectoryLimits(1.0, True, 1.0)
    with pytest.raises(TrajectoryError, match="j_max = 'fast'"):
        TrajectoryLimits(1.0, 1.0, "fast")
    with pytest.raises(TrajectoryError, match=r"s_curve: v_max .* shape \(3,\).*\(2,\)"):
        s_curve([1.0, 2.0], limits=TrajectoryLimits([1.0, 2.0, 3.0], 1.0, 1.0))


def test_mixing_both_spellings_or_neither_is_an_error() -> None:
    limits = TrajectoryLimits(1.0, 1.0, 1.0)
    with pytest.raises(TrajectoryError, match=r"s_curve: limits = .*not both") as info:
        s_curve(1.0, v_max=2.0, j_max_dec=3.0, limits=limits)
    assert "v_max, j_max_dec" in str(info.value)
    with pytest.raises(TrajectoryError, match="not both"):
        SCurveStream(SCurveInput(1.0, 1.0, limits=limits))
    with pytest.raises(TrajectoryError, match="plan_arm_move: limits = .*not both"):
        arm = cablekit.load_robot("arm8")
        plan_arm_move(arm, np.zeros(8), np.zeros(8), v_max=1e-3, limits=limits)
    with pytest.raises(TrajectoryError, match=r"s_curve: j_max = None .*limits=TrajectoryLimits"):
        s_curve(1.0, 1.0, 1.0)
    with pytest.raises(TrajectoryError, match="limits = .*a TrajectoryLimits"):
        s_curve(1.0, limits=(1.0, 1.0, 1.0))  # type: ignore[arg-type]
