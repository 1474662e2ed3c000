"""Inverse kinematics of the arm: QP IK on placo, and the gradient-projection baseline.

:func:`solve_ik` drives the ``tool`` frame to a target pose with placo's
``KinematicsSolver`` (the floating base placo adds is masked, the joint
limits are on) and, in the null space of that primary task, pulls the
``elbow`` frame toward a point and/or the joints toward a posture. It runs in
two phases:

1. *reach*: the tool task is soft (weighted least squares, damped by a small
   regularization) and the elbow pulls with a hundredth of its weight; this
   is well posed at the straight arm, where the tool Jacobian loses rank (no
   motion along the arm's axis, no roll) and a hard task fails ("QR
   decomposition failed");
2. *refine*: once the tool is within ``switch_tolerance`` of the target, the
   tool task becomes hard (an equality of the QP; ``Priority.SCALED`` makes
   it scaled) and the secondary tasks move the arm in its null space until
   the step vanishes. Near the solution that iteration converges linearly
   (the step's regularization damps a nearly flat direction of the elbow
   objective): when two successive steps are parallel, their ratio r gives
   the limit, and the next step is stretched by 1 / (1 - r) (Aitken's
   extrapolation; the hard tool task takes the tool back to the target at the
   next step). Where placo cannot solve the hard task (a singular Jacobian,
   or a conflict with the joint limits) that iteration is a tool-only soft
   step.

The loop reads the errors from placo's own tasks (their error at the
configuration they were linearised at), so an iteration is one QP and one
kinematics update; a configuration is accepted when its errors are within the
tolerances and the step placo computes from it is below the step tolerance.

The loop is :class:`_TwoPhase`, one object per solve whose methods are the
steps above: the phase's tasks, the QP step (or its recovery), the
convergence and stall check, the phase switch and the extrapolation.

:func:`solve_ik_gradient_projection` (:mod:`cablekit.kinematics.ik_gradient`)
is the classic ``dq = J^+ e + k_p (I - J^+ J) grad H``, with the distance
objective H = |elbow - C| (descended) and the joint limits enforced by
clamping. Both return an :class:`IKResult` (the problem and the result are
in :mod:`cablekit.kinematics.ik_problem`).
"""

from __future__ import annotations

import math
import time
from enum import Enum
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from cablekit import validate
from cablekit.arrays import FloatArray
from cablekit.errors import IKError
from cablekit.kinematics.ik_gradient import RANK_TOLERANCE, solve_ik_gradient_projection
from cablekit.kinematics.ik_problem import (
    ACTIVE_LIMIT_TOLERANCE,
    LIMIT_TOLERANCE,
    IKProblem,
    IKResult,
    IKStatus,
    check_joint_limits,
    formulate,
    ik_error,
    ik_result,
    pose_error,
    target_pose,
)
from cablekit.robots import CableRobot

__all__ = [
    "ACTIVE_LIMIT_TOLERANCE",
    "LIMIT_TOLERANCE",
    "RANK_TOLERANCE",
    "ArmIK",
    "IKResult",
    "IKStatus",
    "Priority",
    "check_joint_limits",
    "pose_error",
    "target_pose",
    "solve_ik",
    "solve_ik_gradient_projection",
]


#: Regularization weight of the reach phase [cost] / [rad^2].
REACH_DAMPING = 1e-4
#: Elbow weight of the reach phase, relative to ``elbow_weight`` [-].
REACH_ELBOW_FACTOR = 1e-2
#: Largest regularization weight of the refine phase [cost] / [rad^2].
MAX_DAMPING = 10.0
#: Reach steps that reduce the tool error by less than this factor count as a
#: stall of the soft tool task against the elbow pull (which is then dropped) [-].
REACH_STALL_RATIO = 0.9
#: Factor of the refine regularization after a cycle (see ``CYCLE_RATIO``) [-].
DAMPING_GROWTH = 4.0
#: A step back along the last one, longer than this fraction of it, is a cycle [-].
CYCLE_RATIO = 0.9
#: Smallest |cos| of the angle between two steps that are extrapolated [-].
EXTRAPOLATION_COSINE = 0.99
#: Largest stretch factor 1 / (1 - r) of an extrapolated step [-].
MAX_EXTRAPOLATION = 10.0


class Priority(str, Enum):
    """Priority of placo's tool task in the refine phase (placo's strings, typed)."""

    SOFT = "soft"
    HARD = "hard"
    SCALED = "scaled"


def _index(offsets: list[int]) -> slice | NDArray[np.int_]:
    """Offsets as a slice (a view, no copy) when contiguous, as in a URDF chain."""
    if offsets == list(range(offsets[0], offsets[0] + len(offsets))):
        return slice(offsets[0], offsets[0] + len(offsets))
    return np.array(offsets)


class _PlacoIK:
    """placo wrapper, solver and tasks for one robot (built once, reused)."""

    def __init__(self, robot: CableRobot, frame: str, elbow_frame: str) -> None:
        import placo

        if robot.urdf_path is None:
            raise IKError(f"{robot.name}: placo needs the robot's URDF file; urdf_path is None")
        self.wrapper = placo.RobotWrapper(str(robot.urdf_path), placo.Flags.ignore_collisions)
        self.solver = placo.KinematicsSolver(self.wrapper)
        self.solver.mask_fbase(True)
        self.solver.enable_joint_limits(True)
        for name, lo, hi in zip(
            robot.joint_names, robot.model.lowerPositionLimit, robot.model.upperPositionLimit
        ):
            self.wrapper.set_joint_limits(name, float(lo), float(hi))
        self.tool = self.solver.add_frame_task(frame, np.eye(4))
        # The frame task's two parts; their error is placo's tool error at the
        # configuration of the last solve (position [m], log3 of R* R^T [rad]).
        self.tool_position = self.tool.position()
        self.tool_orientation = self.tool.orientation()
        self.elbow = self.solver.add_position_task(elbow_frame, np.zeros(3))
        self.posture = self.solver.add_joints_task()
        self.regularization = self.solver.add_regularization_task(1.0)
        self.names = robot.joint_names
        self.offsets = _index([self.wrapper.get_joint_offset(n) for n in self.names])
        # The joints in placo's step (after the masked floating base).
        self.v_index = _index([self.wrapper.get_joint_v_offset(n) for n in self.names])

    def set_q(self, q: FloatArray) -> None:
        full = np.array(self.wrapper.state.q)
        full[self.offsets] = q
        self.wrapper.state.q = full
        self.wrapper.update_kinematics()


class ArmIK:
    """Inverse kinematics of one arm on placo: the solver and its tasks, owned by the caller.

    Built once per (robot, tool frame, elbow frame) and reused: the placo
    robot wrapper, its kinematics solver (floating base masked, joint limits
    on) and its tool, elbow, posture and regularization tasks. Each
    :meth:`solve` configures the tasks for its target and runs the two
    phases described in this module's documentation.

    Args:
        robot: The arm (a :class:`CableRobot` with a URDF file).
        frame: The tool frame.
        elbow_frame: The frame pulled toward ``elbow`` in :meth:`solve`.

    Raises:
        IKError: The robot has no URDF file (placo reads it).
        FrameNotFoundError: An unknown frame.
    """

    def __init__(self, robot: CableRobot, frame: str = "tool", elbow_frame: str = "elbow") -> None:
        robot.frame_id(frame, "ArmIK frame")
        robot.frame_id(elbow_frame, "ArmIK elbow_frame")
        self.robot, self.frame, self.elbow_frame = robot, frame, elbow_frame
        self._placo = _PlacoIK(robot, frame, elbow_frame)

    def solve(
        self,
        target: pin.SE3 | ArrayLike,
        *,
        elbow: ArrayLike | None = None,
        posture: ArrayLike | None = None,
        q0: ArrayLike | None = None,
        priority: Priority = Priority.HARD,
        elbow_weight: float = 1.0,  # [cost] / [m^2]
        posture_weight: float = 1e-3,  # [cost] / [rad^2]
        damping: float = 1e-3,  # [cost] / [rad^2]
        position_tolerance: float = 1e-9,  # [m]
        orientation_tolerance: float = 1e-9,  # [rad]
        step_tolerance: float = 1e-10,  # [rad]
        switch_tolerance: float = 1e-3,  # [m] and [rad]
        max_iterations: int = 500,
    ) -> IKResult:
        """Solve the IK: the tool pose first, the elbow and the posture in its null space.

        Args:
            target: Tool pose: a ``pinocchio.SE3``, a ``(4, 4)`` transform, or a
                ``(3,)`` position [m] with the tool's rest orientation.
            elbow: Point the elbow frame is pulled toward ``(3,)`` [m], or None.
            posture: Joint posture ``(nq,)`` [rad] the joints are pulled toward, or None.
            q0: Start configuration (default the rest configuration q = 0).
            priority: Priority of the tool task in the refine phase.
            elbow_weight: Weight of the elbow task.
            posture_weight: Weight of the posture task.
            damping: Weight of placo's regularization of the step in the refine
                phase; it grows by ``DAMPING_GROWTH`` (up to ``MAX_DAMPING``) after
                a step that goes back nearly as far as the one before it, a sign
                that the damped iteration cycles (the reach phase uses
                ``REACH_DAMPING``).
            position_tolerance: Tool position tolerance [m].
            orientation_tolerance: Tool orientation tolerance [rad].
            step_tolerance: Largest joint step [rad] at which the secondary
                objective counts as stationary.
            switch_tolerance: Tool error [m, rad] below which the refine phase starts.
            max_iterations: Iteration budget (both phases).

        Returns:
            An :class:`IKResult`; an unreachable target gives ``converged=False``,
            a status and a reason, not an exception.

        Raises:
            IKError: A target/elbow with NaN or of the wrong shape.
            ConfigurationError: ``q0`` or ``posture`` outside the joint limits.
        """
        start = time.perf_counter()
        robot = self.robot
        damping = validate.nonnegative("damping", damping, "cost/rad^2", error=ik_error)
        step_tolerance = validate.tolerance("step_tolerance", step_tolerance, "rad", error=ik_error)
        max_iterations = validate.iterations("max_iterations", max_iterations, error=ik_error)
        problem = formulate(robot, target, elbow, posture, q0, self.frame)
        settings = _Settings(
            Priority(priority),
            elbow_weight,
            posture_weight,
            damping,
            _Tolerances(
                position_tolerance, orientation_tolerance, step_tolerance, switch_tolerance
            ),
        )
        loop = _TwoPhase(self._placo, (self.frame, self.elbow_frame), problem, settings, robot)
        q_k, it, status, reason = loop.run(max_iterations)
        q = np.clip(q_k[self._placo.offsets], *loop.limits)
        frames = (self.frame, self.elbow_frame)
        return ik_result(robot, q, problem, frames, it, status, reason, start)


class _Tolerances(NamedTuple):
    """When :class:`_TwoPhase` stops and when it switches phase."""

    position: float  # [m]
    orientation: float  # [rad]
    step: float  # [rad]
    switch: float  # [m] and [rad]


class _Settings(NamedTuple):
    """The tasks' priority and weights and the tolerances of one :meth:`ArmIK.solve`."""

    priority: Priority
    elbow_weight: float  # [cost] / [m^2]
    posture_weight: float  # [cost] / [rad^2]
    damping: float  # [cost] / [rad^2]
    tolerances: _Tolerances


class _TwoPhase:
    """One :meth:`ArmIK.solve` on placo: the reach phase, then the refine phase.

    Holds the state the iteration carries from step to step (the phase, the
    tasks' current weights, the stall count, the last refine step) and changes
    placo's tasks only through its methods, each one step of the loop in
    :meth:`run`.
    """

    def __init__(
        self,
        ik: _PlacoIK,
        frames: tuple[str, str],
        problem: IKProblem,
        settings: _Settings,
        robot: CableRobot,
    ) -> None:
        self.ik, (self.frame, self.elbow_frame) = ik, frames
        self.elbow, self.posture = problem.elbow, problem.posture
        self.settings, self.tol = settings, settings.tolerances
        priority = settings.priority
        self.hard = priority.value if priority is not Priority.SOFT else "soft"
        self.limits = (robot.model.lowerPositionLimit, robot.model.upperPositionLimit)
        self.small = robot.nv * self.tol.step**2  # |d|^2 above this: max |d_i| > step tolerance
        self.secondary = self.elbow is not None or self.posture is not None
        self.refine, self.stalls, self.mode = False, 0, "soft"
        self.lam, self.lam_set = float(settings.damping), REACH_DAMPING
        self.reach_error = math.inf
        self.last: FloatArray | None = None  # the previous refine step, for the extrapolation
        self.reach_weight = 0.0
        self._start(problem)

    def _start(self, problem: IKProblem) -> None:
        """Set the start configuration and the reach phase's tasks."""
        ik = self.ik
        ik.set_q(problem.q)
        ik.tool.T_world_frame = problem.goal.homogeneous
        ik.tool.configure(self.frame, "soft", 1.0, 1.0)
        ik.elbow.target_world = np.zeros(3) if self.elbow is None else self.elbow
        if self.elbow is not None:
            self.reach_weight = REACH_ELBOW_FACTOR * float(self.settings.elbow_weight)
        ik.elbow.configure(self.elbow_frame, "soft", self.reach_weight)
        if self.posture is not None:
            ik.posture.set_joints({n: float(v) for n, v in zip(ik.names, self.posture)})
        ik.posture.configure("posture", "soft", 0.0)
        ik.regularization.configure("regularization", "soft", REACH_DAMPING)

    def run(self, max_iterations: int) -> tuple[FloatArray, int, IKStatus, str]:
        """Iterate; return the last linearisation point (placo's full q), iterations, outcome."""
        ik = self.ik
        state = ik.wrapper.state
        status, reason = IKStatus.MAX_ITERATIONS, f"no convergence in {max_iterations} iterations"
        q_k = np.array(state.q)
        it = 0
        for it in range(1, max_iterations + 1):
            q_k = np.array(state.q)  # the configuration placo linearises at
            self._phase_tasks()
            dq, plain = self._step()
            # The tasks' errors are those at q_k, where placo linearised them.
            pe = ik.tool_position.error_norm()
            oe = ik.tool_orientation.error_norm()
            d = dq[ik.v_index]
            dd = float(d @ d)
            moving = dd > self.small or float(np.abs(d).max()) > self.tol.step
            if moving:
                self.stalls = 0
            else:
                stop = self._stationary(pe, oe)
                if stop is not None:
                    status, reason = stop
                    break
            if not self.refine:
                self._reach(pe, oe)
            elif moving and plain:
                self._refine(d, dd)
            else:
                self.last = None
            ik.wrapper.update_kinematics()
        return q_k, it, status, reason

    def _phase_tasks(self) -> None:
        """The refine phase's damping and the tool task's priority for this phase."""
        if self.refine and self.lam != self.lam_set:
            self.ik.regularization.configure("regularization", "soft", self.lam)
            self.lam_set = self.lam
        want = self.hard if self.refine else "soft"
        if want != self.mode:
            self.ik.tool.configure(self.frame, want, 1.0, 1.0)
            self.mode = want

    def _step(self) -> tuple[FloatArray, bool]:
        """Placo's step and whether it is a step of the iteration (not a recovery step)."""
        try:
            return self.ik.solver.solve(True), True
        except RuntimeError:
            # placo could not solve the hard task: a singular tool Jacobian ("QR
            # decomposition failed") or a conflict with the joint limits
            # ("infeasible QP"); the configuration is unchanged. Take a tool-only
            # soft step instead (this happens in the refine phase only).
            return self._recovery_step(), False

    def _recovery_step(self) -> FloatArray:
        ik = self.ik
        ik.tool.configure(self.frame, "soft", 1.0, 1.0)
        self.mode = "soft"
        ik.elbow.configure(self.elbow_frame, "soft", 0.0)
        ik.posture.configure("posture", "soft", 0.0)
        ik.regularization.configure("regularization", "soft", REACH_DAMPING)
        self.lam_set = REACH_DAMPING
        dq = ik.solver.solve(True)
        self._pull_secondary()
        return np.asarray(dq)

    def _stationary(self, pe: float, oe: float) -> tuple[IKStatus, str] | None:
        """The convergence check of a vanishing step; the outcome if the loop stops."""
        if pe <= self.tol.position and oe <= self.tol.orientation:
            if self.refine or not self.secondary:
                return IKStatus.CONVERGED, ""
        self.stalls += 1
        if not self.refine and self.reach_weight > 0.0:
            self._drop_elbow_pull()  # the soft elbow pull balances the soft tool task
            self.stalls = 0
        elif self.stalls >= 3:
            return IKStatus.STALLED, (
                f"stalled {pe:.3g} m / {oe:.3g} rad from the target: out of reach or "
                "blocked by the joint limits"
            )
        return None

    def _reach(self, pe: float, oe: float) -> None:
        """Switch to the refine phase near the target; drop an elbow pull that holds it back."""
        if pe < self.tol.switch and oe < self.tol.switch:
            self.refine = True
            self.stalls = 0
            self._pull_secondary()
        elif self.reach_weight > 0.0 and max(pe, oe) > REACH_STALL_RATIO * self.reach_error:
            self._drop_elbow_pull()  # the tool barely approaches: the elbow pull holds it back
        self.reach_error = max(pe, oe)

    def _refine(self, d: FloatArray, dd: float) -> None:
        """Damp a cycling iteration, or extrapolate a linearly converging one."""
        plain = True
        last = self.last
        if last is not None:
            ll = float(last @ last)
            r = float(d @ last) / ll
            if r < 0.0 and (dd > ll or r < -CYCLE_RATIO):
                # A step back nearly as long as the last one, or longer: the damped
                # iteration cycles.
                self.lam = min(self.lam * DAMPING_GROWTH, MAX_DAMPING)
            elif dd <= ll and r * r * ll >= EXTRAPOLATION_COSINE**2 * dd and r < 1.0:
                self._extrapolate(d, r)
                plain = False  # the next step starts a new pair
        self.last = d if plain else None

    def _extrapolate(self, d: FloatArray, r: float) -> None:
        """Linear convergence d_{k+1} = r d_k along one direction: jump to q_k + d / (1 - r).

        ``|r| <= 1`` here, as ``|d| <= |last|``; the stretch is capped by
        ``MAX_EXTRAPOLATION``, the result clipped to the joint limits.
        """
        ik = self.ik
        lo, hi = self.limits
        stretch = min(1.0 / (1.0 - r), MAX_EXTRAPOLATION) - 1.0
        moved = np.array(ik.wrapper.state.q)
        moved[ik.offsets] = np.clip(moved[ik.offsets] + stretch * d, lo, hi)
        ik.wrapper.state.q = moved

    def _pull_secondary(self) -> None:
        """The elbow and posture tasks at their full weights."""
        if self.elbow is not None:
            self.ik.elbow.configure(self.elbow_frame, "soft", float(self.settings.elbow_weight))
        if self.posture is not None:
            self.ik.posture.configure("posture", "soft", float(self.settings.posture_weight))

    def _drop_elbow_pull(self) -> None:
        self.reach_weight = 0.0
        self.ik.elbow.configure(self.elbow_frame, "soft", 0.0)


def solve_ik(
    robot: CableRobot,
    target: pin.SE3 | ArrayLike,
    *,
    frame: str = "tool",
    elbow_frame: str = "elbow",
    **options: Any,
) -> IKResult:
    """:meth:`ArmIK.solve` with the robot's own :class:`ArmIK` for these frames.

    ``options`` are :meth:`ArmIK.solve`'s keyword arguments (``elbow``,
    ``posture``, ``q0``, ``priority``, the weights and tolerances). The solver
    is kept with the robot (``robot.derived``), so repeated calls do not
    rebuild placo's model; hold an :class:`ArmIK` to own it instead.
    """
    ik = robot.derived(("arm_ik", frame, elbow_frame), lambda: ArmIK(robot, frame, elbow_frame))
    return ik.solve(target, **options)
