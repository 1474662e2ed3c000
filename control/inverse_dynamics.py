"""Inverse dynamics of cable robots: the public names of :mod:`cablekit.control.dynamics`.

``from cablekit.control import inverse_dynamics`` is the function;
``cablekit.control.inverse_dynamics.InverseDynamicsResult`` (and the other
names below) keep reading from this module, which re-exports the package
that implements them.
"""

from cablekit.control.dynamics import (
    BOUND_TOL,
    CATENARY_TOL,
    CHUNK,
    LINEAR_TOL,
    MAX_ITERATIONS,
    CableModelKind,
    InverseDynamicsResult,
    InverseDynamicsStatus,
    inverse_dynamics,
)

__all__ = ["CableModelKind", "InverseDynamicsResult", "InverseDynamicsStatus", "inverse_dynamics"]
__all__ += ["BOUND_TOL", "CATENARY_TOL", "CHUNK", "LINEAR_TOL", "MAX_ITERATIONS"]
