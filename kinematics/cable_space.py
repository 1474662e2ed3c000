"""Joint-space moves mapped to cable lengths and to the motors that wind them.

After Figs. 8, 9 and 12 of the specification of the variable-stiffness
hyper-redundant cable-driven arm (arm8's source): an arm move ``q(t)`` gives every cable a length
``l_i(q(t))`` (straight segments through its disc holes,
:meth:`CableRobot.cable_lengths`) and a speed ``dl_i/dt = J_l(q) qdot``.
Each cable is wound by a lead screw driven by a geared motor (arm8: DJI
M2006 P36, 36:1, 1 mm lead; one output-shaft turn moves the cable 1 mm), so

* output-shaft angle ``theta = 2 pi (l - l(0)) / lead`` [rad],
* output-shaft speed ``n = 60 (dl/dt) / lead`` [rpm], rotor speed ``gear_ratio n``.

:func:`plan_arm_move` plans ``q0 -> q1`` as a straight joint-space line timed
by the convolution S-curve, with the velocity, acceleration and jerk limits
given for the cables, and names the cable that limits the move.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from cablekit import validate
from cablekit.arrays import FloatArray
from cablekit.errors import TrajectoryError
from cablekit.kinematics.ik import check_joint_limits
from cablekit.kinematics.limits import TrajectoryLimits, resolve_limits
from cablekit.kinematics.scurve import (
    SCurvePlan,
    Trajectory,
    optimal_duration,
    plan_s_curve,
    sample_times,
    unit_profile,
)
from cablekit.robots import CableRobot

__all__ = [
    "ARM8_ACTUATION",
    "ARM_LIMITS",
    "Actuation",
    "ArmMove",
    "CableSpaceTrajectory",
    "MotorCheck",
    "check_motor_limits",
    "joint_to_cable",
    "plan_arm_move",
]


#: Points on the joint-space line used to bound d(length)/ds before timing [-].
PATH_SAMPLES = 201
#: Re-timing rounds when the path's curvature pushes a cable over a limit [-].
MAX_RETIMING = 8
#: Largest number of samples of a planned move [-] (its arrays must also fit
#: in :data:`cablekit.validate.MAX_WORK_BYTES`).
MAX_MOVE_SAMPLES = 10_000_000
#: A cable whose length varies along the path by at most this many units in the
#: last place of its length is still [-]: the batched forward kinematics rounds
#: the same configuration to lengths a few ulps apart (seen: 1 ulp), and the
#: spline of that noise has a slope ~PATH_SAMPLES times larger, which the
#: S-curve would time as a real move.
STILL_ULPS = 64


class Actuation(NamedTuple):
    """Lead screw, gearbox and motor limit of every cable's drive.

    Attributes:
        lead: Cable travel per output-shaft turn [m/rev].
        gear_ratio: Rotor turns per output-shaft turn [-].
        max_output_rpm: Output-shaft speed at rated torque [rpm].
    """

    lead: float = 1e-3
    gear_ratio: float = 36.0
    max_output_rpm: float = 416.0

    @property
    def max_cable_speed(self) -> float:
        """Cable speed at ``max_output_rpm`` [m/s]."""
        return self.max_output_rpm * self.lead / 60.0


#: arm8 drives: DJI M2006 P36, 36:1, 1 mm lead, 416 rpm at the output.
ARM8_ACTUATION = Actuation()
#: Default cable limits of :func:`plan_arm_move` [m/s, m/s^2, m/s^3]: the arm's
#: 4 mm/s, 10 mm/s^2 and 100 mm/s^3.
ARM_LIMITS = TrajectoryLimits(v_max=4e-3, a_max=1e-2, j_max=1e-1)


class CableSpaceTrajectory(NamedTuple):
    """Cable and motor profiles of a sampled joint trajectory (``n`` samples, ``m`` cables).

    Motor quantities are at the gearbox output shaft (the lead screw); the
    rotor turns ``gear_ratio`` times faster. Positive = cable paying out.

    Attributes:
        t: Sample times [s], ``(n,)``.
        lengths: Cable lengths [m], ``(n, m)``.
        displacement: ``lengths - lengths[0]`` [m], ``(n, m)``.
        velocity: Cable speed ``dl/dt`` [m/s], ``(n, m)``.
        motor_angle: Output-shaft angle from the start [rad], ``(n, m)``.
        motor_rpm: Output-shaft speed [rpm], ``(n, m)``.
    """

    t: FloatArray
    lengths: FloatArray
    displacement: FloatArray
    velocity: FloatArray
    motor_angle: FloatArray
    motor_rpm: FloatArray


class MotorCheck(NamedTuple):
    """Peak motor speeds of a move against the drive's limit.

    Attributes:
        within_limits: Every cable's peak output speed is at most the limit.
        peak_rpm: Peak |output-shaft speed| per cable [rpm], ``(m,)``.
        rpm_limit: The limit [rpm].
        limiting_cable: Name of the cable with the highest peak speed.
        limiting_index: Its index in the robot's cable order.
        utilisation: Its peak speed over the limit [-].
    """

    within_limits: bool
    peak_rpm: FloatArray
    rpm_limit: float
    limiting_cable: str
    limiting_index: int
    utilisation: float


class ArmMove(NamedTuple):
    """A planned joint-space move and its cable/motor profiles.

    Attributes:
        joints: Joint trajectory; ``p`` is the configuration ``q(t)`` [rad],
            ``(n, nq)``, ``v``/``a``/``j`` its derivatives.
        cables: Cable lengths, speeds and motor profiles.
        motors: Peak motor speeds against the drive's limit.
        limiting_cable: The cable whose velocity, acceleration or jerk limit
            sets the duration (the fastest cable).
        cable_peaks: Peak |velocity|, |acceleration|, |jerk| over all cables
            [m/s, m/s^2, m/s^3] (backward differences of the sampled speeds).
    """

    joints: Trajectory
    cables: CableSpaceTrajectory
    motors: MotorCheck
    limiting_cable: str
    cable_peaks: tuple[float, float, float]


def joint_to_cable(
    robot: CableRobot,
    t: ArrayLike,
    q: ArrayLike,
    v: ArrayLike | None = None,
    actuation: Actuation = ARM8_ACTUATION,
) -> CableSpaceTrajectory:
    """Map a sampled joint trajectory to cable lengths, speeds and motor angles/speeds.

    Args:
        robot: The cable robot (e.g. ``load_robot("arm8")``).
        t: Sample times [s], ``(n,)``, increasing.
        q: Configurations [rad], ``(n, nq)``.
        v: Joint velocities [rad/s], ``(n, nv)``; cable speeds are then
            ``J_l(q) v`` exactly. ``None``: ``np.gradient`` of the lengths.
        actuation: Lead screw and gearbox of the drives.

    Returns:
        The cable-space trajectory.
    """
    ts = np.asarray(t, dtype=float)
    qs, _ = robot.check_configuration(q)
    if ts.ndim != 1 or ts.shape[0] != qs.shape[0]:
        raise TrajectoryError(
            "t", f"array of shape {ts.shape}", f"shape ({qs.shape[0]},), one time per q"
        )
    if ts.shape[0] > 1 and not np.all(np.diff(ts) > 0):
        raise TrajectoryError("t", "non-increasing times", "strictly increasing sample times")
    lengths = robot.cable_lengths(qs)
    if v is None:
        velocity = np.gradient(lengths, ts, axis=0) if ts.shape[0] > 1 else np.zeros_like(lengths)
    else:
        vs, _ = robot.check_velocity(v)
        if vs.shape[0] != qs.shape[0]:
            raise TrajectoryError(
                "v", f"{vs.shape[0]} samples", f"{qs.shape[0]} samples, one velocity per q"
            )
        velocity = np.einsum("nmv,nv->nm", robot.cable_jacobian(qs), vs)
    displacement = lengths - lengths[:1]  # an empty batch stays empty
    motor_angle = 2.0 * math.pi * displacement / actuation.lead
    motor_rpm = 60.0 * velocity / actuation.lead
    return CableSpaceTrajectory(ts, lengths, displacement, velocity, motor_angle, motor_rpm)


def check_motor_limits(
    cables: CableSpaceTrajectory,
    names: Sequence[str],
    actuation: Actuation = ARM8_ACTUATION,
) -> MotorCheck:
    """Compare the peak output-shaft speed of every cable with the drive's limit.

    Args:
        cables: Cable-space trajectory (e.g. from :func:`joint_to_cable`).
        names: Cable names in the same order (``robot.cable_names``).
        actuation: The drives; ``max_output_rpm`` is the limit.
    """
    peak = np.abs(cables.motor_rpm).max(axis=0, initial=0.0)  # 0 for no samples
    i = int(np.argmax(peak))
    limit = float(actuation.max_output_rpm)
    return MotorCheck(
        bool(np.all(peak <= limit)), peak, limit, str(names[i]), i, float(peak[i] / limit)
    )


def _cable_derivatives(velocity: FloatArray, dt: float) -> tuple[FloatArray, FloatArray]:
    """Backward-difference acceleration and jerk of sampled cable speeds."""
    acc = np.zeros_like(velocity)
    acc[1:] = (velocity[1:] - velocity[:-1]) / dt
    jerk = np.zeros_like(velocity)
    jerk[1:] = (acc[1:] - acc[:-1]) / dt
    return acc, jerk


def plan_arm_move(
    robot: CableRobot,
    q0: ArrayLike,
    q1: ArrayLike,
    v_max: float | None = None,
    a_max: float | None = None,
    j_max: float | None = None,
    dt: float = 1e-3,
    a_max_dec: float | None = None,
    j_max_dec: float | None = None,
    actuation: Actuation = ARM8_ACTUATION,
    *,
    limits: TrajectoryLimits | None = None,
) -> ArmMove:
    """Plan ``q0 -> q1`` along a joint-space line, timed by the cables' limits.

    The path ``q(s) = q0 + s (q1 - q0)`` is timed by one S-curve ``s(t)``
    from 0 to 1 (all joints and cables start and stop together). Cable
    lengths along the path, ``l(s)``, are tabulated on :data:`PATH_SAMPLES`
    points and interpolated by a cubic spline, so a cable's speed is
    ``l'(s) sdot``; its acceleration and jerk are backward differences of
    the sampled speeds. The shape's limits are scaled (a few re-timing
    rounds) until the most loaded cable sits at its velocity, acceleration
    or jerk limit and none is above.

    Args:
        robot: The cable robot.
        q0: Start configuration [rad], ``(nq,)``.
        q1: End configuration [rad], ``(nq,)``.
        v_max: Cable speed limit [m/s]; ``None`` -> 4 mm/s (the arm's
            specification), or from ``limits``.
        a_max: Cable acceleration limit [m/s^2]; ``None`` -> 10 mm/s^2.
        j_max: Cable jerk limit [m/s^3]; ``None`` -> 100 mm/s^3.
        dt: Sample period [s].
        a_max_dec: Cable deceleration limit [m/s^2]; ``None`` -> ``a_max``.
        j_max_dec: Cable jerk limit while decelerating [m/s^3]; ``None`` -> ``j_max``.
        actuation: The drives, for motor angles, speeds and the speed check.
        limits: The cables' limits as one value (numbers, common to every
            cable), instead of the keywords ``v_max`` ... ``j_max_dec``;
            ``None`` and no keywords: :data:`ARM_LIMITS`.

    Returns:
        The move, with the limiting cable and the motor check.

    Raises:
        ConfigurationError: ``q0`` or ``q1`` of the wrong shape, not finite or
            outside the joint limits (the message names the joint, its value
            and its limits).
        TrajectoryError: a limit or ``dt`` that is not a finite number > 0,
            ``dt`` longer than the move, a platform robot (not an arm), or
            both ``limits`` and keyword limits.
        WorkTooLargeError: the estimated samples (duration / dt, times the
            values per sample for the memory) exceed :data:`MAX_MOVE_SAMPLES`
            or 1 GB (:data:`cablekit.validate.MAX_WORK_BYTES`); the message
            gives the estimate and its memory. Checked before any allocation.
    """
    ctx = "plan_arm_move"
    _check_arm(robot, ctx)
    qa = check_joint_limits(robot, q0, "q0")[0]
    qb = check_joint_limits(robot, q1, "q1")[0]
    keywords = {"v_max": v_max, "a_max": a_max, "j_max": j_max}
    keywords |= {"a_max_dec": a_max_dec, "j_max_dec": j_max_dec}
    cable_limits = _arm_limits(limits, keywords, ctx)
    dt = validate.positive("dt", dt, "s", error=TrajectoryError)
    path = _CablePath.along(robot, qa, qb)
    _check_move_work(robot, path.reach, cable_limits.scalars(ctx, "m"), dt)
    timing = _retime(robot, path, cable_limits, dt, ctx)
    return _arm_move(robot, qa, qb, timing, actuation)


def _arm_limits(
    limits: TrajectoryLimits | None, keywords: dict[str, float | None], context: str
) -> TrajectoryLimits:
    """The cable limits of the call: ``limits``, the keywords, or :data:`ARM_LIMITS`."""
    if limits is None:
        for name, default in zip(("v_max", "a_max", "j_max"), ARM_LIMITS.scalars()):
            if keywords[name] is None:
                keywords[name] = default
    resolved = resolve_limits(limits, dict(keywords), context, unit="m")
    resolved.scalars(context, "m")  # one limit for every cable
    return resolved


def _check_arm(robot: CableRobot, context: str) -> None:
    """Refuse a platform robot: its cables are not wound by the arm's lead-screw drives."""
    if robot.is_platform:
        raise TrajectoryError(
            "robot",
            robot.name,
            "a cable-driven serial arm (its cables wound by lead-screw drives); "
            f"{robot.name!r} is a platform robot: plan its cable lengths with s_curve",
            context,
        )


class _CablePath(NamedTuple):
    """The cable lengths along the joint-space line ``q(s) = q0 + s (q1 - q0)``.

    Attributes:
        slope: Spline of ``dl/ds`` [m] over ``s`` in [0, 1], ``(m,)`` per point.
        reach: Largest ``|dl/ds|`` on the tabulated points [m]: the distance of
            the unit shape for the fastest cable (its speed is ``reach sdot``).
    """

    slope: Any
    reach: float

    @classmethod
    def along(cls, robot: CableRobot, qa: FloatArray, qb: FloatArray) -> _CablePath:
        from scipy.interpolate import CubicSpline

        s_grid = np.linspace(0.0, 1.0, PATH_SAMPLES)
        table = _hold_still_cables(robot.cable_lengths(qa + s_grid[:, None] * (qb - qa)))
        slope = CubicSpline(s_grid, table, axis=0).derivative()  # dl/ds [m]
        return cls(slope, float(np.abs(slope(s_grid)).max()))


def _retime(
    robot: CableRobot, path: _CablePath, limits: TrajectoryLimits, dt: float, context: str
) -> _Timing:
    """Scale the shape's limits until the most loaded cable sits at its limit, none above."""
    bounds = limits.scalars(context, "m")
    g = path.reach
    scale = 1.0
    best: _Timing | None = None
    for _ in range(MAX_RETIMING):
        plan = plan_s_curve(g, dt=dt, limits=limits.scaled(scale))
        _check_work(robot, plan.num_samples)
        shape = unit_profile(plan)
        velocity = path.slope(shape[0]) * shape[1][:, None]
        ratio = _limit_ratios(velocity, dt, plan.decel_start, bounds)
        over = float(ratio.max(initial=0.0))
        if over <= 1.0 + 1e-9:
            best = _Timing(plan, shape, velocity, ratio)
        if g == 0.0 or (best is not None and over >= 1.0 - 1e-3):
            break
        scale /= over
    if best is None:  # pragma: no cover - the re-timing converges in 2-3 rounds
        raise TrajectoryError("limits", bounds, "limits the re-timing can satisfy")
    return best


def _arm_move(
    robot: CableRobot, qa: FloatArray, qb: FloatArray, timing: _Timing, actuation: Actuation
) -> ArmMove:
    """The joint and cable profiles of a timed move, its peaks and its motor check."""
    plan, (s, sd, sdd, sddd), velocity, ratio = timing
    dt = plan.dt
    delta = qb - qa
    t = sample_times(plan.num_samples, dt)
    q = qa + s[:, None] * delta
    q[s == 1.0] = qb  # exactly on target (qa + (qb - qa) may differ from qb by an ulp)
    joints = Trajectory(
        t, q, sd[:, None] * delta, sdd[:, None] * delta, sddd[:, None] * delta, plan.duration
    )
    lengths = robot.cable_lengths(q)
    displacement = lengths - lengths[0]
    cables = CableSpaceTrajectory(
        t,
        lengths,
        displacement,
        velocity,
        2.0 * math.pi * displacement / actuation.lead,
        60.0 * velocity / actuation.lead,
    )
    acc, jerk = _cable_derivatives(cables.velocity, dt)
    peaks = (
        float(np.abs(cables.velocity).max(initial=0.0)),
        float(np.abs(acc).max(initial=0.0)),
        float(np.abs(jerk).max(initial=0.0)),
    )
    limiting = int(np.argmax(ratio))
    motors = check_motor_limits(cables, robot.cable_names, actuation)
    return ArmMove(joints, cables, motors, robot.cable_names[limiting], peaks)


def _hold_still_cables(table: FloatArray) -> FloatArray:
    """``table`` (samples, m) with each cable that moves by rounding only held at its start."""
    resolution = STILL_ULPS * np.finfo(float).eps * np.abs(table).max(axis=0)
    still = np.ptp(table, axis=0) <= resolution
    table[:, still] = table[0, still]
    return table


def _check_work(robot: CableRobot, samples: float) -> None:
    """Refuse a move of ``samples`` samples whose arrays would not fit (before allocating)."""
    # Per sample: t, 4 joint arrays (nq), 5 cable arrays and 2 derivatives (m), shape (4).
    values = 5 + 4 * robot.nq + 7 * robot.num_cables
    validate.check_work(
        f"plan_arm_move on {robot.name!r}: the move",
        samples,
        channels=values,
        max_samples=MAX_MOVE_SAMPLES,
        hint="raise the limits or dt, or plan a shorter move",
    )


def _check_move_work(robot: CableRobot, g: float, limits: tuple[float, ...], dt: float) -> None:
    """Estimate the samples of the move (continuous optimum / dt) and refuse what cannot fit."""
    if g == 0.0:
        return
    huge = float(np.finfo(float).max)
    with np.errstate(over="ignore"):
        shape = [min(x / g, huge) for x in limits]  # limits of the unit shape
    _check_work(robot, optimal_duration(*shape) / dt)


class _Timing(NamedTuple):
    plan: SCurvePlan
    shape: tuple[FloatArray, FloatArray, FloatArray, FloatArray]
    velocity: FloatArray
    ratio: FloatArray


def _limit_ratios(
    velocity: FloatArray, dt: float, decel_start: int, limits: Sequence[float]
) -> FloatArray:
    """Per cable, the largest peak/limit over velocity, acceleration and jerk."""
    v_max, a_max, j_max, a_dec, j_dec = limits
    acc, jerk = _cable_derivatives(velocity, dt)
    half = decel_start + 1  # the accelerating half runs to the start of the deceleration

    def peak(x: FloatArray) -> FloatArray:
        return np.abs(x).max(axis=0, initial=0.0)

    return np.max(
        [
            peak(velocity) / v_max,
            peak(acc[:half]) / a_max,
            peak(jerk[:half]) / j_max,
            peak(acc[half:]) / a_dec,
            peak(jerk[half:]) / j_dec,
        ],
        axis=0,
    )
