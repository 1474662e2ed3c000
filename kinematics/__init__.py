"""Cable geometry (straight, catenary), inverse kinematics and trajectories."""

from cablekit.kinematics.cable_space import (
    ARM8_ACTUATION,
    ARM_LIMITS,
    Actuation,
    ArmMove,
    CableSpaceTrajectory,
    MotorCheck,
    check_motor_limits,
    joint_to_cable,
    plan_arm_move,
)
from cablekit.kinematics.cables import (
    CableModel,
    CableState,
    Catenary,
    CatenaryProfile,
    Elastic,
    Straight,
    catenary_shape,
    elastic_catenary,
    elastic_catenary_from_h,
    inelastic_catenary,
)
from cablekit.kinematics.forward import ForwardResult, forward_kinematics
from cablekit.kinematics.ik import (
    ArmIK,
    IKResult,
    IKStatus,
    Priority,
    solve_ik,
    solve_ik_gradient_projection,
)
from cablekit.kinematics.limits import TrajectoryLimits
from cablekit.kinematics.polynomial import PolynomialStream, polynomial_s_curve
from cablekit.kinematics.scurve import SCurvePlan, Trajectory, plan_s_curve, s_curve
from cablekit.kinematics.streaming import SCurveInput, SCurveOutput, SCurveStream, StreamStatus

__all__ = [
    "CableModel",
    "CableState",
    "Catenary",
    "CatenaryProfile",
    "Elastic",
    "Straight",
    "catenary_shape",
    "elastic_catenary",
    "elastic_catenary_from_h",
    "inelastic_catenary",
    "ARM8_ACTUATION",
    "ARM_LIMITS",
    "Actuation",
    "ArmMove",
    "CableSpaceTrajectory",
    "MotorCheck",
    "PolynomialStream",
    "SCurveInput",
    "SCurveOutput",
    "SCurvePlan",
    "SCurveStream",
    "StreamStatus",
    "Trajectory",
    "TrajectoryLimits",
    "check_motor_limits",
    "joint_to_cable",
    "plan_arm_move",
    "plan_s_curve",
    "polynomial_s_curve",
    "s_curve",
    "ForwardResult",
    "forward_kinematics",
    "IKResult",
    "IKStatus",
    "Priority",
    "ArmIK",
    "solve_ik",
    "solve_ik_gradient_projection",
]
