"""Cable geometry (straight, catenary), inverse kinematics and trajectories."""

from cablekit.kinematics.cable_space import (
    ARM8_ACTUATION,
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
    Straight,
    catenary_shape,
    elastic_catenary,
    elastic_catenary_from_h,
    inelastic_catenary,
)
from cablekit.kinematics.scurve import SCurvePlan, Trajectory, plan_s_curve, s_curve

__all__ = [
    "CableModel",
    "CableState",
    "Catenary",
    "CatenaryProfile",
    "Straight",
    "catenary_shape",
    "elastic_catenary",
    "elastic_catenary_from_h",
    "inelastic_catenary",
    "ARM8_ACTUATION",
    "Actuation",
    "ArmMove",
    "CableSpaceTrajectory",
    "MotorCheck",
    "SCurvePlan",
    "Trajectory",
    "check_motor_limits",
    "joint_to_cable",
    "plan_arm_move",
    "plan_s_curve",
    "s_curve",
]
