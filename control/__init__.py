"""Inverse dynamics, tensions, stiffness, admittance, simulation and the arm's controller.

Also forward kinematics and statics (:func:`forward_kinematics`: the pose from
the cables' unstretched lengths).

The simulation, the arm's controller, statics, stiffness planning and the
admittance are imported on first use (PEP 562): ``cablekit.control.workspace``
in a Dask worker does not pay for SciPy's integrators and the controller.
"""

import importlib as _importlib
from typing import TYPE_CHECKING

# Eager: these two functions share their submodule's name, and importing a
# submodule binds its name in the package; a lazy name would then read as the
# module once anything imported ``cablekit.control.stiffness`` (or
# ``.inverse_dynamics``) directly.
from cablekit.control.inverse_dynamics import (
    CableModelKind,
    InverseDynamicsResult,
    InverseDynamicsStatus,
    inverse_dynamics,
)
from cablekit.control.stiffness import Stiffness, balancing_tensions, stiffness

if TYPE_CHECKING:
    from cablekit.control.admittance import Admittance
    from cablekit.control.arm_control import (
        ArmController,
        CableReference,
        LoopGains,
        cable_reference,
        hold_reference,
        stiffening,
    )
    from cablekit.control.forward import ForwardResult, ForwardStatus, forward_kinematics
    from cablekit.control.measurements import Measurements
    from cablekit.control.simulation import (
        Simulation,
        SimulationOptions,
        SimulationStatus,
        Stepper,
        simulate,
    )
    from cablekit.control.statics import weight_test
    from cablekit.control.stiffness_planning import maximize_stiffness, stiffness_map
    from cablekit.control.tension_distribution import (
        TensionDistributor,
        TensionResult,
        TensionStatus,
    )

__all__ = [
    "Admittance",
    "ArmController",
    "CableReference",
    "LoopGains",
    "cable_reference",
    "hold_reference",
    "stiffening",
    "CableModelKind",
    "ForwardResult",
    "ForwardStatus",
    "forward_kinematics",
    "InverseDynamicsResult",
    "InverseDynamicsStatus",
    "Measurements",
    "TensionDistributor",
    "TensionResult",
    "TensionStatus",
    "inverse_dynamics",
    "Simulation",
    "SimulationOptions",
    "SimulationStatus",
    "Stepper",
    "Stiffness",
    "balancing_tensions",
    "maximize_stiffness",
    "simulate",
    "stiffness",
    "stiffness_map",
    "weight_test",
]

#: The module of each public name.
_MODULES = {
    "Admittance": "cablekit.control.admittance",
    "ArmController": "cablekit.control.arm_control",
    "CableReference": "cablekit.control.arm_control",
    "LoopGains": "cablekit.control.arm_control",
    "cable_reference": "cablekit.control.arm_control",
    "hold_reference": "cablekit.control.arm_control",
    "stiffening": "cablekit.control.arm_control",
    "ForwardResult": "cablekit.control.forward",
    "ForwardStatus": "cablekit.control.forward",
    "forward_kinematics": "cablekit.control.forward",
    "Measurements": "cablekit.control.measurements",
    "Simulation": "cablekit.control.simulation",
    "SimulationOptions": "cablekit.control.simulation",
    "SimulationStatus": "cablekit.control.simulation",
    "Stepper": "cablekit.control.simulation",
    "simulate": "cablekit.control.simulation",
    "weight_test": "cablekit.control.statics",
    "maximize_stiffness": "cablekit.control.stiffness_planning",
    "stiffness_map": "cablekit.control.stiffness_planning",
    "TensionDistributor": "cablekit.control.tension_distribution",
    "TensionResult": "cablekit.control.tension_distribution",
    "TensionStatus": "cablekit.control.tension_distribution",
}


def __getattr__(name: str) -> object:
    """Import the submodule that defines ``name`` (one of :data:`__all__`), or is ``name``.

    ``cablekit.control.simulation`` after a bare ``import cablekit.control``
    still reads as the submodule, as it did when the package imported them all.
    """
    if name in _MODULES:
        value = getattr(_importlib.import_module(_MODULES[name]), name)
        globals()[name] = value
        return value
    try:
        return _importlib.import_module(f"{__name__}.{name}")
    except ModuleNotFoundError as exc:
        if exc.name != f"{__name__}.{name}":
            raise  # the submodule exists and failed to import one of its own
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None


def __dir__() -> list[str]:
    """The module's names, the lazy ones included."""
    return sorted({*globals(), *_MODULES})
