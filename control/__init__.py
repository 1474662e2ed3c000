"""Inverse dynamics, tensions, stiffness, admittance, simulation and the arm's controller."""

from cablekit.control.admittance import Admittance
from cablekit.control.arm_control import (
    ArmController,
    CableReference,
    LoopGains,
    cable_reference,
    hold_reference,
    stiffening,
)
from cablekit.control.inverse_dynamics import (
    CableModelKind,
    InverseDynamicsResult,
    inverse_dynamics,
)
from cablekit.control.simulation import Simulation, Stepper, simulate
from cablekit.control.statics import weight_test
from cablekit.control.stiffness import Stiffness, balancing_tensions, stiffness
from cablekit.control.stiffness_planning import maximize_stiffness, stiffness_map
from cablekit.control.tension_distribution import TensionDistributor, TensionResult

__all__ = [
    "Admittance",
    "ArmController",
    "CableReference",
    "LoopGains",
    "cable_reference",
    "hold_reference",
    "stiffening",
    "CableModelKind",
    "InverseDynamicsResult",
    "TensionDistributor",
    "TensionResult",
    "inverse_dynamics",
    "Simulation",
    "Stepper",
    "Stiffness",
    "balancing_tensions",
    "maximize_stiffness",
    "simulate",
    "stiffness",
    "stiffness_map",
    "weight_test",
]
