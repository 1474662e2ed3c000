"""What inverse dynamics returns: the named result, its status codes and the model names."""

from __future__ import annotations

import enum
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from cablekit.arrays import BoolArray, FloatArray
from cablekit.outcomes import Reasons


class CableModelKind(str, enum.Enum):
    """The cable models ``inverse_dynamics`` knows by name (see ``CABLE_MODELS``)."""

    STRAIGHT = "straight"
    ELASTIC = "elastic"
    CATENARY = "catenary"


class InverseDynamicsStatus(enum.IntEnum):
    """Per-sample outcome of inverse dynamics (``InverseDynamicsResult.status``)."""

    FEASIBLE = 0  #: tensions within the bounds at both ends balance the dynamics
    TENSION_BOUND = 1  #: a tension outside its bounds, or none within them balance the wrench
    SINGULAR = 2  #: the cable wrench matrix (or Newton's Jacobian) is singular at the pose
    DEGENERATE = 3  #: a cable with coinciding ends: its direction is undefined
    SLACK = 4  #: no equilibrium with every cable taut (slack, or an unbounded tension)
    INVALID_STATE = 5  #: the cable model has no valid state at an iterate of the solve
    NO_CONVERGENCE = 6  #: no equilibrium found within ``max_iterations``


class InverseDynamicsResult(NamedTuple):
    """Cable tensions along a trajectory (leading axis n = samples, m = cables).

    Attributes:
        tensions: ``(n, m)`` tension at the platform attachment [N].
        anchor_tensions: ``(n, m)`` tension at the anchor (winch) end [N].
        horizontal: ``(n, m)`` horizontal component H of the tension [N].
        lengths: ``(n, m)`` cable arc lengths (stretched) [m].
        unstretched: ``(n, m)`` unstretched lengths L0 [m] (= lengths if inextensible).
        feasible: ``(n,)`` True where the tensions are within the bounds at
            both ends and balance the dynamics to the tolerance.
        reason: Per sample, ``""`` when feasible, else why (the cable, its value
            and the violated bound, or why no solution exists); a
            :class:`~cablekit.outcomes.Reasons`, so ``reason(k)`` reads it too.
        residual: ``(n,)`` ||sum J^T F - tau|| / ||tau|| [-]; NaN where no
            solution exists (singular pose, no convergence).
        iterations: ``(n,)`` Newton / sequential-QP iterations (0 for linear models).
        wrench: ``(n, nv)`` generalized forces tau = M a + C v + g [N, N m].
        model: Name of the cable model used.
        parameters: ``(n, m)`` the model parameters (chord tensions) [N]: pass
            the result as ``start=`` to warm-start the next call, or to a
            model's ``shape``.
        platform_wrench: ``(n, 6)`` wrench of the cables on the platform,
            world frame, force [N] then moment about the platform origin [N m]
            (``robot.wrench_matrix(q) @ tensions`` for straight cables); NaN
            for robots that are not platforms.
        straight_tensions: ``(n, m)`` the straight-line model's tensions at
            the same motion [N] (NaN where no straight tensions balance the
            dynamics).
        first_order_parameters: ``(n, m)`` the first-order sag solution
            [N]: chord tensions of straight cables that each also carry half
            their own weight at the attachment
            (:meth:`~cablekit.kinematics.cables.CableModel.weight_share`),
            where the nonlinear solves of a square robot start (on the cdpr6
            circle typically 1e-3 from the catenary's ``parameters``, where
            the straight line is 0.2 off). ``straight_tensions`` for
            weightless models; NaN for redundant robots (m > nv) with a
            nonlinear model, whose solves start from the straight-line
            distribution.
        status: ``(n,)`` ``int8`` :class:`InverseDynamicsStatus` codes, 0
            (``FEASIBLE``) exactly where ``feasible``; the others name the
            reason's class.
    """

    tensions: FloatArray
    anchor_tensions: FloatArray
    horizontal: FloatArray
    lengths: FloatArray
    unstretched: FloatArray
    feasible: BoolArray
    reason: Reasons
    residual: FloatArray
    iterations: NDArray[np.int_]
    wrench: FloatArray
    model: str
    parameters: FloatArray
    platform_wrench: FloatArray
    straight_tensions: FloatArray
    first_order_parameters: FloatArray
    status: NDArray[np.int8]
