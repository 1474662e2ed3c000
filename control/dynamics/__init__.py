"""Inverse dynamics of cable robots: cable tensions that produce a motion.

The generalized forces come from Pinocchio, tau = M(q) a + C(q, v) v + g(q)
(``rnea``); the cables must supply tau = sum_s J_Bs^T F_s + J_As^T F_As over
every cable span s, with F_s the force of the span on its far end B_s, F_As
the force on its winch-side end A_s and J the points' Jacobians
(world-aligned). The geometry comes from the robot's one geometry path
(:meth:`~cablekit.robots.CableRobot.platform_geometry` for platform robots,
:meth:`~cablekit.robots.CableRobot.span_geometry` for any route). Each cable
model has one parameter per cable p_i (the chord tension: the tension of a
straight or elastic cable, ``H chord / span`` of a catenary), so the
equilibrium is r(p) = sum_i J^T F_i(p_i) - tau = 0:

- straight and elastic cables: r is linear in p; one solve for a square
  robot (m = nv), a bounded minimum-norm QP
  (:class:`~cablekit.control.tension_distribution.TensionDistributor`) for a
  redundant one;
- catenary: Newton on r(p) with the analytic Jacobian, started from the
  straight-line solution (or ``start``), converged when ||r|| <= tol ||tau||;
  for redundant robots a globalised SQP minimising the attachment-end
  tensions (:mod:`cablekit.control.redundant_sqp`: the bounds as an exact
  box of chord tensions on the taut branch, a feasibility phase, a feasible
  SQP with a line search, convergence on the KKT conditions, and a reason
  that blames a bound only when a separating plane proves the pose
  infeasible).

Bounds apply to the tension magnitude at both ends of every cable,
``t_min <= T_B, T_A <= t_max``, for every model. Every sample is solved on
its own: one that cannot be solved (singular, slack, not converged,
infeasible) gets ``feasible = False`` and a reason, and the other samples
are bit-identical to solving them alone.

The package, one concept per file: :mod:`.inputs` (the checks of q, v, a,
the bounds and the start), :mod:`.linear` (the straight-line solve every
model starts from), :mod:`.newton` (square robots, nonlinear models),
:mod:`.sequential` (redundant robots, nonlinear models), :mod:`.one_pose`
(a control loop's call), :mod:`.reasons` (the verdicts), :mod:`.assemble`
(the named result) and :mod:`.solve` (the entry point). The public names are
also those of :mod:`cablekit.control.inverse_dynamics`.
"""

from cablekit.control.dynamics.limits import (
    BOUND_TOL,
    CATENARY_TOL,
    CHUNK,
    LINEAR_TOL,
    MAX_ITERATIONS,
)
from cablekit.control.dynamics.result import (
    CableModelKind,
    InverseDynamicsResult,
    InverseDynamicsStatus,
)
from cablekit.control.dynamics.solve import inverse_dynamics

__all__ = [
    "BOUND_TOL",
    "CATENARY_TOL",
    "CHUNK",
    "LINEAR_TOL",
    "MAX_ITERATIONS",
    "CableModelKind",
    "InverseDynamicsResult",
    "InverseDynamicsStatus",
    "inverse_dynamics",
]
