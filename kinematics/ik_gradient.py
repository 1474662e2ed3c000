"""The gradient-projection IK baseline: ``dq = J^+ e + k_p (I - J^+ J) theta_v``.

The classic redundancy resolution of the arm's specification (its eq. 54):
the tool pose error ``e`` is reduced through the pseudo-inverse of the tool
Jacobian ``J``, and the negative gradient ``theta_v = -grad H`` of a secondary
objective moves the arm in the null space of ``J``. H is the distance
|elbow - C| to a control point C (descended), plus ``|q - posture|^2 / 2``
when a posture is given; the joint limits are enforced by clamping. The
placo solver :class:`~cablekit.kinematics.ArmIK` is measured against it.
"""

from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from cablekit import validate
from cablekit.arrays import BoolArray, FloatArray
from cablekit.kinematics.ik_problem import (
    ACTIVE_LIMIT_TOLERANCE,
    IKProblem,
    IKResult,
    IKStatus,
    formulate,
    ik_error,
    ik_result,
    pose_error,
)
from cablekit.robots import CableRobot

__all__ = ["RANK_TOLERANCE", "solve_ik_gradient_projection"]

#: Relative singular-value cut-off of the baseline's pseudo-inverse [-].
RANK_TOLERANCE = 1e-9


class _Options(NamedTuple):
    """The checked numeric options of one solve (see :func:`solve_ik_gradient_projection`)."""

    gain: float  # k_p [rad/m] for H = distance, [-] for the posture
    max_step: float  # [rad]
    position_tolerance: float  # [m]
    orientation_tolerance: float  # [rad]
    step_tolerance: float  # [rad]
    max_iterations: int


def solve_ik_gradient_projection(
    robot: CableRobot,
    target: pin.SE3 | ArrayLike,
    *,
    elbow: ArrayLike | None = None,
    posture: ArrayLike | None = None,
    q0: ArrayLike | None = None,
    gain: float = 4.0,  # k_p [rad/m] for H = distance, [-] for the posture
    max_step: float = 0.1,  # [rad]
    position_tolerance: float = 1e-9,  # [m]
    orientation_tolerance: float = 1e-9,  # [rad]
    step_tolerance: float = 1e-10,  # [rad]
    max_iterations: int = 20000,
    frame: str = "tool",
    elbow_frame: str = "elbow",
) -> IKResult:
    """The gradient-projection IK (the specification's eq. 54) with its distance objective.

    Each iteration: ``dq = J^+ e + (I - J^+ J) theta_v`` with e the tool pose
    error, ``theta_v = -k_p grad H``, H = |elbow - C| (minimised) plus
    ``|q - posture|^2 / 2`` when a posture is given; the primary step is
    limited to ``max_step``; joints pushed past a limit are clamped and
    removed from J for the next step.

    Args:
        robot: The arm.
        target: Tool pose (as :func:`~cablekit.kinematics.solve_ik`).
        elbow: Elbow control point C ``(3,)`` [m], or None.
        posture: Joint posture ``(nq,)`` [rad], or None.
        q0: Start configuration (default q = 0).
        gain: Null-space gain k_p.
        max_step: Largest primary step [rad].
        position_tolerance: Tool position tolerance [m].
        orientation_tolerance: Tool orientation tolerance [rad].
        step_tolerance: Step [rad] below which the loop counts as converged.
        max_iterations: Iteration budget.
        frame: The tool frame.
        elbow_frame: The frame pulled toward ``elbow``.

    Returns:
        An :class:`~cablekit.kinematics.IKResult`, as ``solve_ik``.
    """
    start = time.perf_counter()
    options = _Options(
        validate.nonnegative("gain", gain, error=ik_error),
        validate.positive("max_step", max_step, "rad", error=ik_error),
        validate.tolerance("position_tolerance", position_tolerance, "m", error=ik_error),
        validate.tolerance("orientation_tolerance", orientation_tolerance, "rad", error=ik_error),
        validate.tolerance("step_tolerance", step_tolerance, "rad", error=ik_error),
        validate.iterations("max_iterations", max_iterations, error=ik_error),
    )
    problem = formulate(robot, target, elbow, posture, q0, frame)
    q, it, status, reason = _iterate(robot, problem, options, frame, elbow_frame)
    return ik_result(robot, q, problem, (frame, elbow_frame), it, status, reason, start)


def _iterate(
    robot: CableRobot, problem: IKProblem, options: _Options, frame: str, elbow_frame: str
) -> tuple[FloatArray, int, IKStatus, str]:
    """The solver loop: projected steps until the step vanishes (on target or stalled)."""
    q = problem.q
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    data = robot.scratch_data()
    fids = (robot.frame_id(frame), robot.frame_id(elbow_frame))
    blocked = np.zeros(robot.nv, dtype=bool)
    status, reason = (
        IKStatus.MAX_ITERATIONS,
        f"no convergence in {options.max_iterations} iterations",
    )
    stalls, it = 0, 0
    for it in range(1, options.max_iterations + 1):
        err, jac, grad = _linearise(robot, data, q, problem, fids)
        dq = _projected_step(jac, err, grad, q, blocked, options, (lo, hi))
        q_new = np.clip(q + dq, lo, hi)
        blocked = ((q_new >= hi - ACTIVE_LIMIT_TOLERANCE) & (dq > 0)) | (
            (q_new <= lo + ACTIVE_LIMIT_TOLERANCE) & (dq < 0)
        )
        step = float(np.abs(q_new - q).max())
        q = q_new
        e2 = pose_error(robot, q, problem.goal, frame)
        on_target = (
            np.linalg.norm(e2[:3]) <= options.position_tolerance
            and np.linalg.norm(e2[3:]) <= options.orientation_tolerance
        )
        if step > options.step_tolerance:
            stalls = 0
        elif on_target:
            status, reason = IKStatus.CONVERGED, ""
            break
        else:
            stalls += 1
            if stalls >= 3:
                status = IKStatus.STALLED
                reason = "stalled away from the target: out of reach or blocked by the limits"
                break
    return q, it, status, reason


def _linearise(
    robot: CableRobot, data: pin.Data, q: FloatArray, problem: IKProblem, fids: tuple[int, int]
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Tool error ``(6,)`` [m, rad], tool Jacobian ``(6, nv)`` and grad H ``(nv,)`` at ``q``."""
    model, (fid, eid) = robot.model, fids
    lwa = pin.LOCAL_WORLD_ALIGNED
    goal = problem.goal
    pin.computeJointJacobians(model, data, q)
    cur = pin.updateFramePlacement(model, data, fid)
    err = np.concatenate(
        [goal.translation - cur.translation, pin.log3(goal.rotation @ cur.rotation.T)]
    )
    jac = pin.getFrameJacobian(model, data, fid, lwa)
    grad = np.zeros(robot.nv)
    if problem.elbow is not None:
        d = pin.updateFramePlacement(model, data, eid).translation - problem.elbow
        dist = float(np.linalg.norm(d))
        if dist > 0:
            je = pin.getFrameJacobian(model, data, eid, lwa)[:3]
            grad += je.T @ d / dist
    if problem.posture is not None:
        grad += q - problem.posture
    return err, jac, grad


def _projected_step(
    jac: FloatArray,
    err: FloatArray,
    grad: FloatArray,
    q: FloatArray,
    blocked: BoolArray,
    options: _Options,
    limits: tuple[FloatArray, FloatArray],
) -> FloatArray:
    """``J^+ e`` (limited to ``max_step``) plus the null-space descent, without blocked joints.

    A joint at a limit that the step pushes further is blocked and the step
    computed again (once).
    """
    lo, hi = limits
    nv = jac.shape[1]
    dq = np.zeros(nv)
    for _ in range(2):
        free = ~blocked
        jf = jac[:, free]
        pinv = np.linalg.pinv(jf, rcond=RANK_TOLERANCE)
        primary = pinv @ err
        norm = float(np.abs(primary).max()) if primary.size else 0.0
        if norm > options.max_step:
            primary *= options.max_step / norm
        null = -options.gain * (grad[free] - pinv @ (jf @ grad[free]))
        dq = np.zeros(nv)
        dq[free] = primary + null
        push = ((q >= hi - ACTIVE_LIMIT_TOLERANCE) & (dq > 0)) | (
            (q <= lo + ACTIVE_LIMIT_TOLERANCE) & (dq < 0)
        )
        if not (push & ~blocked).any():
            break
        blocked = blocked | push
    return dq
