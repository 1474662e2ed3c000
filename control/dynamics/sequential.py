"""Redundant robots with a nonlinear cable model: the globalised sequential QP."""

from __future__ import annotations

from cablekit.arrays import FloatArray
from cablekit.control.cable_forces import (
    CableForces,
)
from cablekit.control.dynamics.assemble import _converged_result
from cablekit.control.dynamics.newton import _initial
from cablekit.control.dynamics.result import InverseDynamicsResult, InverseDynamicsStatus
from cablekit.control.redundant_sqp import solve_redundant
from cablekit.kinematics.cables import (
    CableModel,
)
from cablekit.robots.robot import CableRobot


def _sequential_qp(
    robot: CableRobot,
    model: CableModel,
    cables: CableForces,
    tau: FloatArray,
    scale: FloatArray,
    t_lin: FloatArray,
    p_start: FloatArray | None,
    lo: FloatArray,
    hi: FloatArray,
    tol: float,
    max_iterations: int,
) -> InverseDynamicsResult:
    """Redundant robot: the globalised SQP of :mod:`cablekit.control.redundant_sqp`.

    Minimises the attachment-end tensions sum T_B^2 subject to the
    equilibrium and the bounds at both ends, started from the straight-line
    distribution (or ``p_start``); a sample is infeasible with a reason that
    blames a bound only when the infeasibility is proven.
    """
    p, _ = _initial(model, cables, t_lin, p_start, lo)
    out = solve_redundant(
        model, cables, tau, scale, p, lo, hi, robot.cable_names, tol, max_iterations
    )
    reasons = {k: (_status(why), why) for k, why in out.reasons.items()}
    return _converged_result(
        robot, model, cables, tau, scale, out.parameters, out.solved, reasons, out.iterations,
        lo, hi,
    )  # fmt: skip


#: How the SQP's reason for a sample it could not prove infeasible begins.
_NOT_PROVEN = "no equilibrium within the tension bounds found"


def _status(reason: str) -> InverseDynamicsStatus:
    """The status of an SQP failure: a bound when proven (or no tension fits), else none found."""
    if reason.startswith(_NOT_PROVEN):
        return InverseDynamicsStatus.NO_CONVERGENCE
    return InverseDynamicsStatus.TENSION_BOUND
