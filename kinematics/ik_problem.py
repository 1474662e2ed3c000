"""The arm's IK problem: targets, joint limits, the tool error and the result of one solve.

Both solvers (:class:`~cablekit.kinematics.ArmIK` on placo and the
gradient-projection baseline) read their problem with :func:`formulate`,
measure the tool error with :func:`pose_error` and report an
:class:`IKResult` built by :func:`ik_result`.
"""

from __future__ import annotations

import enum
import time
from typing import NamedTuple, NoReturn

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from cablekit.arrays import FloatArray
from cablekit.errors import ConfigurationError, IKError
from cablekit.robots import CableRobot

__all__ = [
    "ACTIVE_LIMIT_TOLERANCE",
    "LIMIT_TOLERANCE",
    "IKProblem",
    "IKResult",
    "IKStatus",
    "check_joint_limits",
    "formulate",
    "ik_result",
    "pose_error",
    "target_pose",
]


#: A joint within this distance of a limit counts as active [rad].
ACTIVE_LIMIT_TOLERANCE = 1e-6
#: Configurations beyond a limit by more than this are rejected [rad].
LIMIT_TOLERANCE = 1e-9


class IKStatus(enum.IntEnum):
    """Outcome of one IK solve; 0 is success (the codes of ``IKResult.status``)."""

    #: The tool is on the target within the tolerances and the step vanished.
    CONVERGED = 0
    #: The iteration budget ran out first.
    MAX_ITERATIONS = 1
    #: The step vanished away from the target: out of reach or blocked by the joint limits.
    STALLED = 2


class IKResult(NamedTuple):
    """Result of one inverse-kinematics solve (one target, not a batch).

    ``status`` and ``reason`` are the per-sample outcome of
    :mod:`cablekit.outcomes` for a batch of one: a single :class:`IKStatus`
    and a ``str`` where a batch result carries an ``(n,)`` ``int8`` array and
    a :class:`~cablekit.outcomes.Reasons`. A list of results (one per target,
    as ``StiffnessMap.ik``) gives that shape with
    ``np.array([r.status for r in results], dtype=np.int8)`` and
    ``Reasons(r.reason for r in results)``.

    Attributes:
        q: Final configuration ``(nq,)`` [rad].
        iterations: Solver iterations used.
        position_error: Final tool position error |p - p*| [m].
        orientation_error: Final tool orientation error |log(R*^T R)| [rad].
        converged: True when both errors are within the tolerances and the
            secondary objective is stationary (the step fell below the step
            tolerance); the same as ``status == IKStatus.CONVERGED``.
        active_limits: Names of the joints at a limit at ``q``.
        elbow_distance: |elbow - elbow target| at ``q`` [m], or None.
        reason: ``""`` when converged, else why not.
        seconds: Wall time of the solve [s].
        status: Why the solve stopped (:class:`IKStatus`, 0 = converged).
    """

    q: FloatArray
    iterations: int
    position_error: float
    orientation_error: float
    converged: bool
    active_limits: tuple[str, ...]
    elbow_distance: float | None
    reason: str
    seconds: float
    status: IKStatus


def _prismatic(robot: CableRobot, index: int) -> bool:
    """Whether entry ``index`` of q is a length (a prismatic joint, a free-flyer's position)."""
    model = robot.model
    for j in range(1, model.njoints):
        start, size = model.idx_qs[j], model.nqs[j]
        if start <= index < start + size:
            short = model.joints[j].shortname()
            linear = short in ("JointModelPX", "JointModelPY", "JointModelPZ")
            linear = linear or "Prismatic" in short or "Translation" in short
            return linear or ("FreeFlyer" in short and index - start < 3)
    return False


def check_joint_limits(robot: CableRobot, q: ArrayLike, what: str = "q") -> FloatArray:
    """Return ``q`` as ``(n, nq)`` after checking it is within the model's joint limits.

    Raises:
        ConfigurationError: Wrong shape, NaN, or a joint outside its limits (the
            message names the joint, its value and the valid range).
    """
    qs, batched = robot.check_configuration(q)
    lo = robot.model.lowerPositionLimit
    hi = robot.model.upperPositionLimit
    bad = (qs < lo - LIMIT_TOLERANCE) | (qs > hi + LIMIT_TOLERANCE)
    if bad.any():
        k, j = (int(v) for v in np.argwhere(bad)[0])
        at = f" (sample {k})" if batched else ""
        name = robot.configuration_names[j]  # one per entry of q (nq may exceed nv)
        unit = "m" if _prismatic(robot, j) else "rad"
        raise ConfigurationError(
            f"{robot.name}: {what}{at} joint {name!r} = {qs[k, j]:.6g} {unit} is outside its "
            f"limits; valid: [{lo[j]:.6g}, {hi[j]:.6g}] {unit}"
        )
    return qs


def _rest_rotation(robot: CableRobot, frame: str) -> FloatArray:
    """Rotation of ``frame`` at the rest configuration, exp3(log3(R)) (kept with the robot)."""

    def build() -> FloatArray:
        rest = robot.frame_placement(robot.neutral(), frame)
        assert isinstance(rest, pin.SE3)
        return np.asarray(pin.exp3(pin.log3(rest.rotation)))

    return robot.derived(("ik_rest_rotation", frame), build)


def _non_finite(rows: FloatArray) -> NoReturn:
    raise IKError(f"target has a non-finite entry: {rows.tolist()}; every entry must be finite")


def target_pose(robot: CableRobot, target: object, frame: str = "tool") -> pin.SE3:
    """A tool target as SE3: an SE3, a (4, 4) transform, or a (3,) position (rest orientation)."""
    if isinstance(target, pin.SE3):
        m = np.asarray(target.homogeneous, dtype=float)
    else:
        try:
            m = np.asarray(target, dtype=float)
        except (TypeError, ValueError):
            raise IKError(
                f"target must be a pinocchio.SE3, a (4, 4) transform or a (3,) position [m], "
                f"got {type(target).__name__}"
            ) from None
        if m.shape == (3,):
            rest = _rest_rotation(robot, frame)  # a rotation already: no check needed
            if not np.isfinite(m).all():
                _non_finite(np.column_stack([rest, m]))
            return pin.SE3(rest, m.copy())
        if m.shape != (4, 4):
            raise IKError(
                f"target has shape {m.shape}; valid: a pinocchio.SE3, a (4, 4) transform or "
                "a (3,) position [m]"
            )
    if not np.isfinite(m).all():
        _non_finite(m[:3])
    rot = m[:3, :3]
    if np.abs(rot.T @ rot - np.eye(3)).max() > 1e-6 or np.linalg.det(rot) < 0:
        raise IKError("target rotation is not a rotation matrix (R^T R = I, det R = 1)")
    return pin.SE3(pin.exp3(pin.log3(rot)), m[:3, 3].copy())


def _point(value: ArrayLike | None, what: str) -> FloatArray | None:
    if value is None:
        return None
    p = np.asarray(value, dtype=float)
    if p.shape != (3,) or not np.isfinite(p).all():
        raise IKError(f"{what} must be 3 finite numbers [m], got {np.asarray(value).tolist()}")
    return p


def pose_error(robot: CableRobot, q: FloatArray, target: pin.SE3, frame: str) -> FloatArray:
    """Tool error ``[p* - p, log3(R* R^T)]`` in world-aligned axes ``(6,)`` [m, rad]."""
    data = robot.scratch_data()
    pin.forwardKinematics(robot.model, data, q)
    return _frame_error(robot, data, target, frame)


def _frame_error(robot: CableRobot, data: pin.Data, target: pin.SE3, frame: str) -> FloatArray:
    """``[p* - p, log3(R* R^T)]`` of ``frame`` from the joint placements in ``data``."""
    cur = pin.updateFramePlacement(robot.model, data, robot.frame_id(frame))
    return np.concatenate(
        [target.translation - cur.translation, pin.log3(target.rotation @ cur.rotation.T)]
    )


class IKProblem(NamedTuple):
    """The checked input of one solve.

    Attributes:
        goal: Tool target pose.
        elbow: Point the elbow frame is pulled toward ``(3,)`` [m], or None.
        posture: Joint posture ``(nq,)`` [rad], or None.
        q: Start configuration ``(nq,)`` [rad] (a copy the solver may change).
    """

    goal: pin.SE3
    elbow: FloatArray | None
    posture: FloatArray | None
    q: FloatArray


def formulate(
    robot: CableRobot,
    target: object,
    elbow: ArrayLike | None,
    posture: ArrayLike | None,
    q0: ArrayLike | None,
    frame: str,
) -> IKProblem:
    """Check a solve's target, elbow point, posture and start (in that order).

    Raises:
        IKError: A target/elbow with NaN or of the wrong shape.
        ConfigurationError: ``q0`` or ``posture`` outside the joint limits.
    """
    goal = target_pose(robot, target, frame)
    elbow_p = _point(elbow, "elbow")
    post = None if posture is None else check_joint_limits(robot, posture, "posture")[0]
    q = robot.neutral() if q0 is None else q0
    return IKProblem(goal, elbow_p, post, check_joint_limits(robot, q, "q0")[0].copy())


def ik_error(name: str, value: object, valid: str) -> IKError:
    """The IK's error for a bad numeric argument (the ``error`` of :mod:`cablekit.validate`)."""
    return IKError(f"{name} = {value!r} is not valid; valid: {valid}")


def _active(robot: CableRobot, q: FloatArray) -> tuple[str, ...]:
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    on = (q <= lo + ACTIVE_LIMIT_TOLERANCE) | (q >= hi - ACTIVE_LIMIT_TOLERANCE)
    if not on.any():
        return ()
    return tuple(n for n, a in zip(robot.joint_names, on) if a)


def ik_result(
    robot: CableRobot,
    q: FloatArray,
    problem: IKProblem,
    frames: tuple[str, str],
    iterations: int,
    status: IKStatus,
    reason: str,
    start: float,
) -> IKResult:
    """The :class:`IKResult` at ``q``: tool errors, elbow distance, active limits, wall time.

    Args:
        robot: The arm.
        q: Final configuration ``(nq,)`` [rad].
        problem: The solve's input.
        frames: The tool frame and the elbow frame.
        iterations: Iterations used.
        status: Why the solve stopped.
        reason: ``""`` when converged, else why not.
        start: ``time.perf_counter()`` at the start of the solve [s].
    """
    frame, elbow_frame = frames
    data = robot.scratch_data()
    pin.forwardKinematics(robot.model, data, q)  # for both frames
    err = _frame_error(robot, data, problem.goal, frame)
    dist = None
    if problem.elbow is not None:
        at = pin.updateFramePlacement(robot.model, data, robot.frame_id(elbow_frame))
        dist = float(np.linalg.norm(at.translation - problem.elbow))
    return IKResult(
        q=q,
        iterations=iterations,
        position_error=float(np.linalg.norm(err[:3])),
        orientation_error=float(np.linalg.norm(err[3:])),
        converged=status is IKStatus.CONVERGED,
        active_limits=_active(robot, q),
        elbow_distance=dist,
        reason=reason,
        seconds=time.perf_counter() - start,
        status=status,
    )
