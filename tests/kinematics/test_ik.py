"""Arm IK on placo (tool task first, elbow in its null space) and the gradient-projection baseline."""

import numpy as np
import pinocchio as pin
import pytest

import cablekit
from cablekit.control.stiffness_planning import PLANNING_TARGET, control_points
from cablekit.errors import ConfigurationError, IKError
from cablekit.kinematics import ArmIK, IKResult, Priority, solve_ik, solve_ik_gradient_projection
from cablekit.kinematics.ik import ACTIVE_LIMIT_TOLERANCE


@pytest.fixture(scope="module")
def solutions(arm):
    return [solve_ik(arm, PLANNING_TARGET, elbow=c) for c in control_points()]


def tool_errors(robot, q, target):
    cur = robot.frame_placement(q, "tool")
    return (
        np.linalg.norm(cur.translation - target.translation),
        np.linalg.norm(pin.log3(target.rotation.T @ cur.rotation)),
    )


def test_control_points_match_the_specification():
    pts = control_points()
    assert pts.shape == (24, 3)
    alpha = np.radians(15.0 * np.arange(24))
    assert np.allclose(pts[:, 0], 0.208)
    assert np.allclose(pts[:, 1], 0.1 * np.sin(alpha))
    assert np.allclose(pts[:, 2], 0.1 * np.cos(alpha))


def test_all_24_solutions_reach_the_target_within_limits(arm, solutions):
    target = pin.SE3(np.eye(3), np.array(PLANNING_TARGET))  # rest orientation is identity
    limit = arm.model.upperPositionLimit
    for res, c in zip(solutions, control_points()):
        assert isinstance(res, IKResult)
        assert res.converged, res.reason
        pe, oe = tool_errors(arm, res.q, target)  # independent forward kinematics
        assert pe <= 1e-6 and oe <= 1e-6
        assert res.position_error <= 1e-9 and res.orientation_error <= 1e-9
        assert (np.abs(res.q) <= limit + 1e-12).all()
        assert np.abs(res.q).max() <= np.radians(35.0) + 5e-5  # limit 0.6109 rad
        assert res.elbow_distance == pytest.approx(
            np.linalg.norm(arm.frame_position(res.q, "elbow") - c), abs=1e-12
        )


def test_solutions_are_constrained_stationary_points(arm, solutions):
    """First-order optimality: the elbow-distance gradient has no component in the
    null space of the tool Jacobian restricted to the joints that are not at a limit."""
    lo, hi = arm.model.lowerPositionLimit, arm.model.upperPositionLimit
    for res, c in zip(solutions, control_points()):
        q = res.q
        free = (q > lo + ACTIVE_LIMIT_TOLERANCE) & (q < hi - ACTIVE_LIMIT_TOLERANCE)
        jt = arm.frame_jacobian(q, "tool")[:, free]
        je = arm.frame_jacobian(q, "elbow")[:3, free]
        grad = je.T @ (arm.frame_position(q, "elbow") - c)
        null = np.eye(free.sum()) - np.linalg.pinv(jt) @ jt
        assert np.linalg.norm(null @ grad) <= 1e-6


def test_active_limits_are_reported(arm, solutions):
    lo, hi = arm.model.lowerPositionLimit, arm.model.upperPositionLimit
    for res in solutions:
        at = (res.q <= lo + ACTIVE_LIMIT_TOLERANCE) | (res.q >= hi - ACTIVE_LIMIT_TOLERANCE)
        assert res.active_limits == tuple(np.array(arm.joint_names)[at])
    assert any(res.active_limits for res in solutions)


def test_elbow_target_changes_the_configuration(solutions):
    qs = np.array([r.q for r in solutions])
    assert np.ptp(qs, axis=0).max() > 0.5


def test_straight_arm_start_with_every_priority(arm):
    """q = 0 is singular (no x motion, no roll): a hard task there fails in placo; the
    reach phase is soft, so every priority solves the planning move from q = 0."""
    for prio in (Priority.HARD, Priority.SCALED):
        res = solve_ik(arm, PLANNING_TARGET, elbow=(0.208, 0.0, 0.1), priority=prio)
        assert res.converged, (prio, res.reason)
        assert res.position_error <= 1e-9, prio
    # SOFT keeps the tool task a weighted least-squares term: a compromise with the
    # elbow, reported as such (no exception).
    soft = solve_ik(arm, PLANNING_TARGET, elbow=(0.208, 0.0, 0.1), priority=Priority.SOFT)
    assert 0.0 < soft.position_error < 0.05
    lone = solve_ik(arm, PLANNING_TARGET, priority=Priority.SOFT)
    assert lone.converged and lone.position_error <= 1e-9


def test_target_at_the_singularity(arm):
    """The straight-arm pose itself: reached without a rank-deficient hard task."""
    rest = arm.frame_placement(arm.neutral(), "tool")
    res = solve_ik(arm, rest, q0=np.full(arm.nq, 0.05))
    assert res.converged and res.position_error <= 1e-9 and res.orientation_error <= 1e-9


def test_posture_task(arm):
    posture = np.array([0.1, -0.2, 0.2, 0.1, -0.1, 0.2, -0.2, 0.1])
    res = solve_ik(arm, PLANNING_TARGET, posture=posture)
    assert res.converged and res.position_error <= 1e-9
    free = solve_ik(arm, PLANNING_TARGET)
    assert np.linalg.norm(res.q - posture) < np.linalg.norm(free.q - posture)


def test_priority_wraps_placo_strings():
    assert [p.value for p in Priority] == ["soft", "hard", "scaled"]
    assert Priority("hard") is Priority.HARD


def test_unreachable_target_reports_non_convergence(arm):
    res = solve_ik(arm, (1.0, 0.0, 0.0), elbow=(0.208, 0.0, 0.1))
    assert not res.converged
    assert "out of reach" in res.reason or "no convergence" in res.reason
    assert res.position_error > 0.5
    assert (np.abs(res.q) <= arm.model.upperPositionLimit + 1e-12).all()
    base = solve_ik_gradient_projection(arm, (1.0, 0.0, 0.0), max_iterations=300)
    assert not base.converged and base.position_error > 0.5


def test_nan_target(arm):
    with pytest.raises(IKError, match="target has a non-finite entry"):
        solve_ik(arm, (0.39, np.nan, 0.05))
    with pytest.raises(IKError, match="target has a non-finite entry"):
        solve_ik_gradient_projection(arm, (0.39, np.nan, 0.05))


def test_bad_target_shape_and_elbow(arm):
    with pytest.raises(IKError, match=r"target has shape \(2,\)"):
        solve_ik(arm, (0.39, 0.0))
    with pytest.raises(IKError, match="elbow must be 3 finite numbers"):
        solve_ik(arm, PLANNING_TARGET, elbow=(0.2, np.inf, 0.0))
    with pytest.raises(IKError, match="not a rotation matrix"):
        solve_ik(arm, 2.0 * np.eye(4))


def test_start_outside_the_limits(arm):
    q0 = np.zeros(8)
    q0[1] = -1.0
    with pytest.raises(ConfigurationError, match=r"q0 joint 'm1_pitch' = -1 rad is outside"):
        solve_ik(arm, PLANNING_TARGET, q0=q0)


def test_gradient_projection_baseline_same_interface(arm, solutions):
    c = control_points()[0]
    base = solve_ik_gradient_projection(arm, PLANNING_TARGET, elbow=c, gain=0.5)
    assert isinstance(base, IKResult)
    assert base.converged and base.position_error <= 1e-9 and base.orientation_error <= 1e-9
    # N = 1: both methods find the same constrained minimum of the elbow distance.
    assert np.abs(base.q - solutions[0].q).max() < 1e-6
    assert base.elbow_distance == pytest.approx(solutions[0].elbow_distance, abs=1e-9)
    assert base.iterations > 5 * solutions[0].iterations


def test_extrapolation_keeps_the_solution_and_saves_iterations(arm, solutions, monkeypatch):
    """Aitken's extrapolation of the refine iteration changes the path, not the limit:
    without it (stretch factor capped at 1) the same elbow distances, more iterations."""
    from cablekit.kinematics import ik

    picks = (2, 9, 14)
    monkeypatch.setattr(ik, "MAX_EXTRAPOLATION", 1.0)
    plain = [solve_ik(arm, PLANNING_TARGET, elbow=control_points()[i]) for i in picks]
    for i, res in zip(picks, plain):
        assert res.converged, res.reason
        assert res.elbow_distance == pytest.approx(solutions[i].elbow_distance, abs=1e-12)
    assert sum(r.iterations for r in plain) > sum(solutions[i].iterations for i in picks)


def test_random_reachable_targets_converge(arm):
    """Poses of random configurations, with an elbow point or a posture: every solve
    converges onto the pose within the limits and stops at a stationary point."""
    rng = np.random.default_rng(7)
    hi = arm.model.upperPositionLimit
    for k in range(12):
        qt = rng.uniform(-0.8, 0.8, arm.nq) * hi
        goal = arm.frame_placement(qt, "tool")
        if k % 2:
            res = solve_ik(arm, goal, posture=rng.uniform(-1.0, 1.0, arm.nq) * hi)
        else:
            res = solve_ik(arm, goal, elbow=arm.frame_position(qt, "elbow") + 0.03)
        assert res.converged, (k, res.reason)
        pe, oe = tool_errors(arm, res.q, goal)
        assert pe <= 1e-9 and oe <= 1e-9
        assert (np.abs(res.q) <= hi + 1e-12).all()


@pytest.mark.parametrize(
    "kwargs", [{"damping": float("nan")}, {"step_tolerance": -1.0}, {"max_iterations": -1}]
)
def test_ik_arguments_are_validated(kwargs):
    arm = cablekit.load_robot("arm8")
    with pytest.raises(IKError, match=next(iter(kwargs))):
        solve_ik(arm, [0.39, -0.05, 0.05], **kwargs)


def test_an_armik_the_caller_holds_is_the_solver_of_solve_ik(arm, solutions):
    """Two ArmIK objects are independent and give solve_ik's answers; no module-level cache."""
    first, second = ArmIK(arm), ArmIK(arm)
    c = control_points()
    for ik, k in ((first, 0), (second, 3), (first, 7), (second, 11)):  # interleaved
        res = ik.solve(PLANNING_TARGET, elbow=c[k])
        np.testing.assert_allclose(res.q, solutions[k].q, atol=1e-12)
    with pytest.raises(cablekit.FrameNotFoundError, match="tol"):
        ArmIK(arm, frame="tol")


def test_no_state_keyed_by_object_identity():
    """No module keeps per-robot state in a dict keyed by id(robot) (no hidden state)."""
    import pathlib
    import re

    root = pathlib.Path(cablekit.__file__).resolve().parent
    here = pathlib.Path(__file__).resolve().parents[2]
    dirs = [root] + [here / d for d in ("robots", "kinematics", "control", "hardware")]
    found = [
        f"{path}:{n}"
        for d in dirs
        if d.is_dir()
        for path in d.rglob("*.py")
        for n, line in enumerate(path.read_text().splitlines(), 1)
        if re.search(r"\bid\((robot|self)\)", line)
    ]
    assert found == []


def test_status_names_the_reason_class(arm, solutions):
    """One solve reports an IKStatus (0 = converged) beside its reason string."""
    from cablekit.kinematics import IKStatus

    assert IKStatus.CONVERGED == 0
    assert all(r.status is IKStatus.CONVERGED and r.reason == "" for r in solutions)
    assert IKResult._fields[-1] == "status"
    out = solve_ik(arm, (1.0, 0.0, 0.0), elbow=(0.208, 0.0, 0.1))
    few = solve_ik(arm, (1.0, 0.0, 0.0), max_iterations=2)
    assert few.status is IKStatus.MAX_ITERATIONS and few.reason == "no convergence in 2 iterations"
    assert out.status is (
        IKStatus.STALLED if "out of reach" in out.reason else IKStatus.MAX_ITERATIONS
    )
    base = solve_ik_gradient_projection(arm, (1.0, 0.0, 0.0), max_iterations=300)
    assert base.status in (IKStatus.STALLED, IKStatus.MAX_ITERATIONS) and not base.converged
    assert ("stalled" in base.reason) == (base.status is IKStatus.STALLED)
    ok = solve_ik_gradient_projection(arm, PLANNING_TARGET, elbow=control_points()[0], gain=0.5)
    assert ok.status is IKStatus.CONVERGED and ok.converged
