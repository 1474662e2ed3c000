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
from cablekit.kinematics.scurve import SCurvePlan, Trajectory, plan_s_curve, s_curve

__all__ = [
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
