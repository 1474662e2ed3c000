"""Inverse kinematics of the arm: QP IK on placo, and the seed's gradient-projection baseline.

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

:func:`solve_ik_gradient_projection` is the seed's eq. (54),
``dq = J^+ e + k_p (I - J^+ J) grad H``, with the distance objective
H = |elbow - C| (descended) and the joint limits enforced by clamping.
Both return an :class:`IKResult`.
"""

from __future__ import annotations

import math
import time
from enum import Enum
from typing import Any, NamedTuple, NoReturn

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from cablekit import validate
from cablekit.arrays import FloatArray
from cablekit.errors import ConfigurationError, IKError
from cablekit.robots import CableRobot

__all__ = [
    "ArmIK",
    "IKResult",
    "Priority",
    "check_joint_limits",
    "pose_error",
    "target_pose",
    "solve_ik",
    "solve_ik_gradient_projection",
]


#: A joint within this distance of a limit counts as active [rad].
ACTIVE_LIMIT_TOLERANCE = 1e-6
#: Configurations beyond a limit by more than this are rejected [rad].
LIMIT_TOLERANCE = 1e-9
#: Relative singular-value cut-off of the baseline's pseudo-inverse [-].
RANK_TOLERANCE = 1e-9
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


class IKResult(NamedTuple):
    """Result of an inverse-kinematics solve.

    Attributes:
        q: Final configuration ``(nq,)`` [rad].
        iterations: Solver iterations used.
        position_error: Final tool position error |p - p*| [m].
        orientation_error: Final tool orientation error |log(R*^T R)| [rad].
        converged: True when both errors are within the tolerances and the
            secondary objective is stationary (the step fell below the step
            tolerance).
        active_limits: Names of the joints at a limit at ``q``.
        elbow_distance: |elbow - elbow target| at ``q`` [m], or None.
        reason: ``""`` when converged, else why not.
        seconds: Wall time of the solve [s].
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
    pin.forwardKinematics(robot.model, robot.data, q)
    cur = pin.updateFramePlacement(robot.model, robot.data, robot.frame_id(frame))
    return np.concatenate(
        [target.translation - cur.translation, pin.log3(target.rotation @ cur.rotation.T)]
    )


def _active(robot: CableRobot, q: FloatArray) -> tuple[str, ...]:
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    on = (q <= lo + ACTIVE_LIMIT_TOLERANCE) | (q >= hi - ACTIVE_LIMIT_TOLERANCE)
    if not on.any():
        return ()
    return tuple(n for n, a in zip(robot.joint_names, on) if a)


def _result(
    robot: CableRobot,
    q: FloatArray,
    target: pin.SE3,
    frame: str,
    elbow: FloatArray | None,
    elbow_frame: str,
    iterations: int,
    converged: bool,
    reason: str,
    start: float,
) -> IKResult:
    err = pose_error(robot, q, target, frame)  # forward kinematics at q, for both frames
    dist = None
    if elbow is not None:
        at = pin.updateFramePlacement(robot.model, robot.data, robot.frame_id(elbow_frame))
        dist = float(np.linalg.norm(at.translation - elbow))
    return IKResult(
        q=q,
        iterations=iterations,
        position_error=float(np.linalg.norm(err[:3])),
        orientation_error=float(np.linalg.norm(err[3:])),
        converged=converged,
        active_limits=_active(robot, q),
        elbow_distance=dist,
        reason=reason,
        seconds=time.perf_counter() - start,
    )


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


def _start(robot: CableRobot, q0: ArrayLike | None) -> FloatArray:
    q = robot.neutral() if q0 is None else q0
    return check_joint_limits(robot, q, "q0")[0].copy()


def _ik_error(name: str, value: object, valid: str) -> IKError:
    return IKError(f"{name} = {value!r} is not valid; valid: {valid}")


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
            An :class:`IKResult`; an unreachable target gives ``converged=False``
            and a reason, not an exception.

        Raises:
            IKError: A target/elbow with NaN or of the wrong shape.
            ConfigurationError: ``q0`` or ``posture`` outside the joint limits.
        """
        start = time.perf_counter()
        robot, frame, elbow_frame = self.robot, self.frame, self.elbow_frame
        damping = validate.nonnegative("damping", damping, "cost/rad^2", error=_ik_error)
        step_tolerance = validate.tolerance(
            "step_tolerance", step_tolerance, "rad", error=_ik_error
        )
        max_iterations = validate.iterations("max_iterations", max_iterations, error=_ik_error)
        goal = target_pose(robot, target, frame)
        elbow_p = _point(elbow, "elbow")
        post = None if posture is None else check_joint_limits(robot, posture, "posture")[0]
        q = _start(robot, q0)
        prio = Priority(priority)
        ik = self._placo
        state = ik.wrapper.state
        ik.set_q(q)
        ik.tool.T_world_frame = goal.homogeneous
        ik.tool.configure(frame, "soft", 1.0, 1.0)
        ik.elbow.target_world = np.zeros(3) if elbow_p is None else elbow_p
        reach_weight = 0.0 if elbow_p is None else REACH_ELBOW_FACTOR * float(elbow_weight)
        ik.elbow.configure(elbow_frame, "soft", reach_weight)
        if post is not None:
            ik.posture.set_joints({n: float(v) for n, v in zip(ik.names, post)})
        ik.posture.configure("posture", "soft", 0.0)
        ik.regularization.configure("regularization", "soft", REACH_DAMPING)
        secondary = elbow_p is not None or post is not None
        lam, lam_set = float(damping), REACH_DAMPING
        lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
        joints, offsets = ik.v_index, ik.offsets
        hard = prio.value if prio is not Priority.SOFT else "soft"
        small = robot.nv * step_tolerance**2  # |d|^2 above this: max |d_i| > step_tolerance
        refine = False
        stalls = 0
        reason = f"no convergence in {max_iterations} iterations"
        converged = False
        mode = "soft"
        reach_error = math.inf
        last: FloatArray | None = None  # the previous refine step, for the extrapolation
        q_k = np.array(state.q)
        it = 0
        for it in range(1, max_iterations + 1):
            q_k = np.array(state.q)  # the configuration placo linearises at
            if refine and lam != lam_set:
                ik.regularization.configure("regularization", "soft", lam)
                lam_set = lam
            want = hard if refine else "soft"
            if want != mode:
                ik.tool.configure(frame, want, 1.0, 1.0)
                mode = want
            plain = True  # a step of the refine iteration (not a recovery step)
            try:
                dq = ik.solver.solve(True)
            except RuntimeError:
                # placo could not solve the hard task: a singular tool Jacobian ("QR
                # decomposition failed") or a conflict with the joint limits
                # ("infeasible QP"); the configuration is unchanged. Take a tool-only
                # soft step instead (this happens in the refine phase only).
                ik.tool.configure(frame, "soft", 1.0, 1.0)
                mode = "soft"
                ik.elbow.configure(elbow_frame, "soft", 0.0)
                ik.posture.configure("posture", "soft", 0.0)
                ik.regularization.configure("regularization", "soft", REACH_DAMPING)
                lam_set = REACH_DAMPING
                dq = ik.solver.solve(True)
                if elbow_p is not None:
                    ik.elbow.configure(elbow_frame, "soft", float(elbow_weight))
                if post is not None:
                    ik.posture.configure("posture", "soft", float(posture_weight))
                plain = False
            # The tasks' errors are those at q_k, where placo linearised them.
            pe = ik.tool_position.error_norm()
            oe = ik.tool_orientation.error_norm()
            d = dq[joints]
            dd = float(d @ d)
            moving = dd > small or float(np.abs(d).max()) > step_tolerance
            if not moving:
                if pe <= position_tolerance and oe <= orientation_tolerance:
                    if refine or not secondary:
                        converged, reason = True, ""
                        break
                stalls += 1
                if not refine and reach_weight > 0.0:
                    # The soft elbow pull balances the soft tool task: drop it.
                    reach_weight = 0.0
                    ik.elbow.configure(elbow_frame, "soft", 0.0)
                    stalls = 0
                elif stalls >= 3:
                    reason = (
                        f"stalled {pe:.3g} m / {oe:.3g} rad from the target: out of reach or "
                        "blocked by the joint limits"
                    )
                    break
            else:
                stalls = 0
            if not refine:
                if pe < switch_tolerance and oe < switch_tolerance:
                    refine = True
                    stalls = 0
                    if elbow_p is not None:
                        ik.elbow.configure(elbow_frame, "soft", float(elbow_weight))
                    if post is not None:
                        ik.posture.configure("posture", "soft", float(posture_weight))
                elif reach_weight > 0.0 and max(pe, oe) > REACH_STALL_RATIO * reach_error:
                    # The tool barely approaches: the elbow pull holds it back.
                    reach_weight = 0.0
                    ik.elbow.configure(elbow_frame, "soft", 0.0)
                reach_error = max(pe, oe)
            elif moving and plain:
                if last is not None:
                    ll = float(last @ last)
                    r = float(d @ last) / ll
                    if r < 0.0 and (dd > ll or r < -CYCLE_RATIO):
                        # A step back nearly as long as the last one, or longer: the damped
                        # iteration cycles.
                        lam = min(lam * DAMPING_GROWTH, MAX_DAMPING)
                    elif dd <= ll and r * r * ll >= EXTRAPOLATION_COSINE**2 * dd and r < 1.0:
                        # Linear convergence d_{k+1} = r d_k along one direction: jump to
                        # its limit q_k + d / (1 - r) (|r| <= 1 here, as |d| <= |last|).
                        stretch = min(1.0 / (1.0 - r), MAX_EXTRAPOLATION) - 1.0
                        moved = np.array(state.q)
                        moved[offsets] = np.clip(moved[offsets] + stretch * d, lo, hi)
                        state.q = moved
                        plain = False  # the next step starts a new pair
                last = d if plain else None
            else:
                last = None
            ik.wrapper.update_kinematics()
        q = np.clip(q_k[offsets], lo, hi)
        return _result(robot, q, goal, frame, elbow_p, elbow_frame, it, converged, reason, start)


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
    """The seed's gradient-projection IK (eq. 54) with its distance objective.

    Each iteration: ``dq = J^+ e + (I - J^+ J) theta_v`` with e the tool pose
    error, ``theta_v = -k_p grad H``, H = |elbow - C| (seed eqs. 49-53,
    minimised) plus ``|q - posture|^2 / 2`` when a posture is given; the
    primary step is limited to ``max_step``; joints pushed past a limit are
    clamped and removed from J for the next step.

    Args:
        robot: The arm.
        target: Tool pose (as :func:`solve_ik`).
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
        An :class:`IKResult`, as :func:`solve_ik`.
    """
    start = time.perf_counter()
    gain = validate.nonnegative("gain", gain, error=_ik_error)
    max_step = validate.positive("max_step", max_step, "rad", error=_ik_error)
    position_tolerance = validate.tolerance(
        "position_tolerance", position_tolerance, "m", error=_ik_error
    )
    orientation_tolerance = validate.tolerance(
        "orientation_tolerance", orientation_tolerance, "rad", error=_ik_error
    )
    step_tolerance = validate.tolerance("step_tolerance", step_tolerance, "rad", error=_ik_error)
    max_iterations = validate.iterations("max_iterations", max_iterations, error=_ik_error)
    goal = target_pose(robot, target, frame)
    elbow_p = _point(elbow, "elbow")
    post = None if posture is None else check_joint_limits(robot, posture, "posture")[0]
    q = _start(robot, q0)
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    model, data = robot.model, robot.data
    fid, eid = robot.frame_id(frame), robot.frame_id(elbow_frame)
    lwa = pin.LOCAL_WORLD_ALIGNED
    nv = robot.nv
    blocked = np.zeros(nv, dtype=bool)
    converged, reason, stalls, it = False, f"no convergence in {max_iterations} iterations", 0, 0
    for it in range(1, max_iterations + 1):
        pin.computeJointJacobians(model, data, q)
        cur = pin.updateFramePlacement(model, data, fid)
        err = np.concatenate(
            [goal.translation - cur.translation, pin.log3(goal.rotation @ cur.rotation.T)]
        )
        jac = pin.getFrameJacobian(model, data, fid, lwa)
        grad = np.zeros(nv)
        if elbow_p is not None:
            d = pin.updateFramePlacement(model, data, eid).translation - elbow_p
            dist = float(np.linalg.norm(d))
            if dist > 0:
                je = pin.getFrameJacobian(model, data, eid, lwa)[:3]
                grad += je.T @ d / dist
        if post is not None:
            grad += q - post
        dq = np.zeros(nv)
        for _ in range(2):
            free = ~blocked
            jf = jac[:, free]
            pinv = np.linalg.pinv(jf, rcond=RANK_TOLERANCE)
            primary = pinv @ err
            norm = float(np.abs(primary).max()) if primary.size else 0.0
            if norm > max_step:
                primary *= max_step / norm
            null = -gain * (grad[free] - pinv @ (jf @ grad[free]))
            dq = np.zeros(nv)
            dq[free] = primary + null
            push = ((q >= hi - ACTIVE_LIMIT_TOLERANCE) & (dq > 0)) | (
                (q <= lo + ACTIVE_LIMIT_TOLERANCE) & (dq < 0)
            )
            if not (push & ~blocked).any():
                break
            blocked |= push
        q_new = np.clip(q + dq, lo, hi)
        blocked = ((q_new >= hi - ACTIVE_LIMIT_TOLERANCE) & (dq > 0)) | (
            (q_new <= lo + ACTIVE_LIMIT_TOLERANCE) & (dq < 0)
        )
        step = float(np.abs(q_new - q).max())
        q = q_new
        e2 = pose_error(robot, q, goal, frame)
        on_target = (
            np.linalg.norm(e2[:3]) <= position_tolerance
            and np.linalg.norm(e2[3:]) <= orientation_tolerance
        )
        if step <= step_tolerance:
            if on_target:
                converged, reason = True, ""
                break
            stalls += 1
            if stalls >= 3:
                reason = "stalled away from the target: out of reach or blocked by the limits"
                break
        else:
            stalls = 0
    return _result(robot, q, goal, frame, elbow_p, elbow_frame, it, converged, reason, start)
