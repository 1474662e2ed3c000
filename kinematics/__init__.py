"""Cable geometry (straight, catenary), inverse kinematics and trajectories.

Forward kinematics (the pose from unstretched lengths) needs statics and
lives in the control layer: :func:`cablekit.control.forward_kinematics`.
"""

import importlib as _importlib
import warnings as _warnings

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
    "IKResult",
    "IKStatus",
    "Priority",
    "ArmIK",
    "solve_ik",
    "solve_ik_gradient_projection",
]

# Deprecated aliases, to be removed in 0.2: forward kinematics moved up to the
# control layer (cablekit.control.forward). This is the one bridge from this
# layer to an upper one: the name is resolved by importlib when it is read,
# never imported here (the layer contract in pyproject.toml).
_MOVED = {"ForwardResult": "cablekit.control", "forward_kinematics": "cablekit.control"}


def moved_to_control(name: str, old: str, new_module: str) -> object:
    """``name`` of ``new_module``, with a DeprecationWarning that ``old`` moved there.

    The deprecated alias of ``cablekit.kinematics`` and of its old module
    ``cablekit.kinematics.forward`` (to be removed in 0.2).
    """
    value = getattr(_importlib.import_module(new_module), name)
    _warnings.warn(
        f"{old} is deprecated and will be removed in 0.2: forward kinematics moved to the "
        f"control layer, use {new_module}.{name}",
        DeprecationWarning,
        stacklevel=3,
    )
    return value


def __getattr__(name: str) -> object:
    """The deprecated names of forward kinematics (see :data:`_MOVED`)."""
    if name in _MOVED:
        return moved_to_control(name, f"{__name__}.{name}", _MOVED[name])
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
