"""Inverse dynamics, tension distribution, stiffness, admittance and simulation."""

from cablekit.control.inverse_dynamics import (
    CableModelKind,
    InverseDynamicsResult,
    inverse_dynamics,
)
from cablekit.control.tension_distribution import TensionDistributor, TensionResult

__all__ = [
    "CableModelKind",
    "InverseDynamicsResult",
    "TensionDistributor",
    "TensionResult",
    "inverse_dynamics",
]
