"""Bounded tension distribution: min ||t||_D^2 s.t. W t = w, t_min <= t <= t_max.

:class:`TensionDistributor` solves a batch of these small QPs in three stages:

1. the unbounded minimum-norm solution ``t = D^-1 W^T (W D^-1 W^T)^-1 w``,
   vectorised over the batch; samples whose solution lies within the bounds
   are done (no QP);
2. a primal-dual active-set iteration (vectorised over the samples still
   open), started from the bounds that stage 1 violates; each iterate solves
   the equality QP on the current free set exactly, so a converged sample
   satisfies ``W t = w`` to rounding error and the KKT sign conditions exactly;
3. the rest go, one at a time, to a persistent OSQP problem (set up once per
   null-space dimension, then ``update`` of the matrix values and bounds).
   Before every solve the solver's state is reset (step size rho, iterates:
   zero or the caller's ``start``), so its answer depends on that sample
   alone. OSQP's active set is then polished exactly by stage 2's equality
   solve, because OSQP alone meets ``W t = w`` only to its tolerances.

Every stage computes each sample from that sample's data only, with per-sample
LAPACK calls and element-wise or per-row numpy operations on contiguous
arrays, so a sample's tensions, verdict and reason are bit-identical whether it
is solved in a batch or alone (as a batch of one).

A sample is *feasible* only when the returned tensions satisfy the bounds
and ``||W t - w|| <= tol ||w||``; an infeasible sample keeps the unbounded
minimum-norm tensions (which balance the wrench but break a bound; NaN where no
tensions balance it), a :class:`TensionStatus` and a reason that names the
cable, its value and the violated bound. Bad data in one sample (a non-finite
entry, per-sample bounds with t_min > t_max) makes that sample infeasible,
never the whole batch.

One concept per module:

- :mod:`~.problem`: the objective, tolerances, bounds and input checks;
- :mod:`~.active_set`: the exact stages (equality solve, active set);
- :mod:`~.single`: the closed-form single-pose path (Cholesky);
- :mod:`~.osqp_stage`: the OSQP stage in the null space of W and its polish;
- :mod:`~.result`: :class:`TensionResult`, :class:`TensionStatus` and the reasons;
- :mod:`~.distributor`: :class:`TensionDistributor`, the stages in order.
"""

from cablekit.control.tension_distribution.active_set import ACTIVE_SET_ITERATIONS
from cablekit.control.tension_distribution.distributor import TensionDistributor
from cablekit.control.tension_distribution.osqp_stage import OSQP_INFTY, OSQP_RHO
from cablekit.control.tension_distribution.problem import BOUND_TOL, MAX_CONDITION, RESIDUAL_TOL
from cablekit.control.tension_distribution.result import TensionResult, TensionStatus

__all__ = [
    "ACTIVE_SET_ITERATIONS",
    "BOUND_TOL",
    "MAX_CONDITION",
    "OSQP_INFTY",
    "OSQP_RHO",
    "RESIDUAL_TOL",
    "TensionDistributor",
    "TensionResult",
    "TensionStatus",
]
