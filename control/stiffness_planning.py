"""Variable-stiffness planning of the arm.

After sections 7 (3)-(4) and 8 (1) of the specification of the
variable-stiffness hyper-redundant cable-driven arm (arm8's source).
Among the configurations that put the tool at the same pose, pick a stiff
one. :func:`stiffness_map` follows that specification: for each control point
``C_N = (0.208, 0.1 sin a_N, 0.1 cos a_N)`` m, ``a_N = 15 deg (N - 1)``,
``N = 1..24`` (a circle of radius 0.1 m around the elbow at rest, in the y-z
plane) it solves the IK with the elbow pulled toward C_N (placo,
:func:`cablekit.kinematics.ik.solve_ik`) and evaluates the stiffness there;
the best sample is the one of largest ``trace_Kt`` (or ``k_z``).
:func:`maximize_stiffness` goes beyond the specification:
it climbs the stiffness itself in the null space of the tool task, by
projected gradient ascent (the gradient by forward differences of the exact
stiffness; each step is projected back onto the tool target by the IK with a
posture task) with a backtracking step, so it never ends below its start.
"""

from __future__ import annotations

import time
from enum import Enum
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from cablekit import validate
from cablekit.arrays import FloatArray
from cablekit.control.stiffness import SEED_TENSION, Stiffness, stiffness
from cablekit.errors import ArgumentError, StiffnessError
from cablekit.kinematics.ik import IKResult, pose_error, solve_ik, target_pose
from cablekit.robots import CableRobot

__all__ = [
    "ELBOW_REST",
    "PLANNING_TARGET",
    "StiffnessMap",
    "StiffnessMaximum",
    "StiffnessObjective",
    "control_points",
    "maximize_stiffness",
    "stiffness_map",
]


#: The specification's tool target position [m] (orientation: the rest orientation).
PLANNING_TARGET = (0.390, -0.050, 0.050)
#: The elbow (centre of module 3's joint) at rest [m].
ELBOW_REST = (0.208, 0.0, 0.0)


class StiffnessObjective(str, Enum):
    """The stiffness measure that planning maximises."""

    TRACE_KT = "trace_Kt"
    K_Z = "k_z"


class StiffnessMap(NamedTuple):
    """IK and stiffness for each control point.

    Attributes:
        points: Control points ``(n, 3)`` [m].
        ik: The IK result of each point.
        stiffness: The stiffness at each IK solution.
        objective: Value of the objective at each point [N/m].
        best: Index of the largest objective.
        seconds: Wall time [s].
    """

    points: FloatArray
    ik: list[IKResult]
    stiffness: list[Stiffness]
    objective: FloatArray
    best: int
    seconds: float


class StiffnessMaximum(NamedTuple):
    """Result of the direct null-space maximisation.

    Attributes:
        q: Final configuration ``(nq,)`` [rad].
        stiffness: Its stiffness.
        objective: Final objective value [N/m].
        start_objective: Objective at the start configuration [N/m].
        history: Objective after each accepted step [N/m].
        iterations: Gradient steps tried.
        position_error: Tool position error at ``q`` [m].
        orientation_error: Tool orientation error at ``q`` [rad].
        seconds: Wall time [s].
    """

    q: FloatArray
    stiffness: Stiffness
    objective: float
    start_objective: float
    history: list[float]
    iterations: int
    position_error: float
    orientation_error: float
    seconds: float


def control_points(
    count: int = 24,
    radius: float = 0.1,
    center: ArrayLike = ELBOW_REST,
) -> FloatArray:
    """Control points C_N = center + (0, R sin a_N, R cos a_N), a_N = 2 pi (N - 1)/count.

    With the defaults, a_N = 15 deg (N - 1), N = 1..24 (the specification's eq. 55).

    Returns:
        ``(count, 3)`` [m].
    """
    if count < 1 or not np.isfinite(radius) or radius <= 0:
        raise StiffnessError(
            f"control_points needs count >= 1 and radius > 0 [m], got {count}, {radius}"
        )
    alpha = 2.0 * np.pi * np.arange(count) / count
    c = np.asarray(center, dtype=float)
    return c + radius * np.stack([np.zeros(count), np.sin(alpha), np.cos(alpha)], axis=1)


def _objective(s: Stiffness, objective: StiffnessObjective) -> float:
    return float(s.trace_Kt if objective is StiffnessObjective.TRACE_KT else s.k_z)


def stiffness_map(
    robot: CableRobot,
    target: pin.SE3 | ArrayLike = PLANNING_TARGET,
    points: ArrayLike | None = None,
    tensions: ArrayLike = SEED_TENSION,
    objective: StiffnessObjective = StiffnessObjective.TRACE_KT,
    q0: ArrayLike | None = None,
) -> StiffnessMap:
    """The specification's planning: IK toward every control point, then the stiffness.

    Args:
        robot: The arm.
        target: Tool target (as :func:`~cablekit.kinematics.ik.solve_ik`).
        points: Control points ``(n, 3)`` [m]; default :func:`control_points`.
        tensions: Cable tensions [N] (default: 20 N in every cable).
        objective: What "best" maximises.
        q0: IK start (default q = 0).
    """
    start = time.perf_counter()
    pts = control_points() if points is None else np.asarray(points, dtype=float)
    obj = StiffnessObjective(objective)
    iks = [solve_ik(robot, target, elbow=p, q0=q0) for p in pts]
    stiff = []
    for r in iks:
        s = stiffness(robot, r.q, tensions)
        assert not isinstance(s, list)
        stiff.append(s)
    values = np.array([_objective(s, obj) for s in stiff])
    ok = np.array([r.converged for r in iks])
    best = int(np.argmax(np.where(ok, values, -np.inf)))
    return StiffnessMap(pts, iks, stiff, values, best, time.perf_counter() - start)


def maximize_stiffness(
    robot: CableRobot,
    target: pin.SE3 | ArrayLike,
    q0: ArrayLike,
    tensions: ArrayLike = SEED_TENSION,
    objective: StiffnessObjective = StiffnessObjective.TRACE_KT,
    step: float = 0.05,  # [rad]
    min_step: float = 1e-4,  # [rad]
    max_iterations: int = 40,
    fd_step: float = 1e-6,  # [rad]
) -> StiffnessMaximum:
    """Climb the stiffness in the tool task's null space from ``q0``.

    Each iteration takes the gradient of the objective (forward differences
    of the exact stiffness), proposes ``q + step * grad / |grad|`` as a
    posture, and lets the placo IK (tool task hard, posture soft) return the
    nearest configuration on the tool target within the joint limits. A
    proposal that raises the objective is accepted and the step grows by
    1.5; otherwise the step halves. Stops when the step is below
    ``min_step`` or after ``max_iterations``.

    Args:
        robot: The arm.
        target: Tool target.
        q0: Start configuration on the target (e.g. the best map sample) [rad].
        tensions: Cable tensions [N].
        objective: What to maximise.
        step: Initial joint-space step [rad].
        min_step: Smallest step [rad].
        max_iterations: Iteration budget.
        fd_step: Forward-difference step of the gradient [rad].

    Raises:
        ArgumentError: ``step``, ``min_step`` or ``fd_step`` not a finite
            number > 0, ``max_iterations`` not an integer in [0, 100000].
    """
    start = time.perf_counter()
    step = validate.positive("step", step, "rad", error=ArgumentError)
    min_step = validate.positive("min_step", min_step, "rad", error=ArgumentError)
    fd_step = validate.positive("fd_step", fd_step, "rad", error=ArgumentError)
    max_iterations = validate.iterations(
        "max_iterations", max_iterations, minimum=0, maximum=100_000, error=ArgumentError
    )
    obj = StiffnessObjective(objective)
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    q = np.asarray(q0, dtype=float).copy()

    def value(x: FloatArray) -> float:
        s = stiffness(robot, x, tensions)
        assert not isinstance(s, list)
        return _objective(s, obj)

    best = value(q)
    first = best
    history = [best]
    it = 0
    for it in range(1, max_iterations + 1):
        if step < min_step:
            break
        grad = np.zeros(robot.nv)
        for j in range(robot.nv):
            e = np.zeros(robot.nv)
            e[j] = fd_step if q[j] + fd_step <= hi[j] else -fd_step
            grad[j] = (value(q + e) - best) / e[j]
        norm = float(np.linalg.norm(grad))
        if norm == 0.0 or not np.isfinite(norm):
            break
        while step >= min_step:
            posture = np.clip(q + step * grad / norm, lo, hi)
            res = solve_ik(robot, target, posture=posture, q0=q, posture_weight=1.0)
            if res.position_error <= 1e-9 and res.orientation_error <= 1e-9:
                trial = value(res.q)
                if trial > best:
                    q, best = res.q, trial
                    history.append(best)
                    step *= 1.5
                    break
            step *= 0.5
    s = stiffness(robot, q, tensions)
    assert not isinstance(s, list)
    err = pose_error(robot, q, target_pose(robot, target), "tool")
    return StiffnessMaximum(
        q=q,
        stiffness=s,
        objective=_objective(s, obj),
        start_objective=first,
        history=history,
        iterations=it,
        position_error=float(np.linalg.norm(err[:3])),
        orientation_error=float(np.linalg.norm(err[3:])),
        seconds=time.perf_counter() - start,
    )
