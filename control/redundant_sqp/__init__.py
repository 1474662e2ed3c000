"""Redundant robots with nonlinear cables: a globalised SQP on the chord tensions.

Per sample, with p the chord tensions (one per cable, the cable model's
parameter), T_i(p_i) the attachment-end tension and c_i(p_i) the generalized
force of cable i, the problem is

    min  f(p) = 1/2 sum_i T_i(p_i)^2
    s.t. r(p) = sum_i c_i(p_i) - tau = 0,    a_i <= p_i <= b_i.

**The box.** A heavy cable's end tensions are not monotone in p: below a
turning point ``p_turn`` (where dT/dp = 0) the cable sags so far that its own
weight raises the tension again, and paying cable out *raises* the tension
(a tension controller there pulls the wrong way). The solve keeps every
cable on the taut branch p >= p_turn, where both end tensions rise with p;
the bounds ``t_min <= T_B, T_A <= t_max`` are then exactly the interval
``[a_i, b_i]`` of p (:func:`taut_intervals`: bracketed 1-D root solves of the
cable model, no linearisation). An empty interval proves the pose
infeasible for that cable alone.

**Phase 1** finds a point of the box with r(p) = 0: bounded Levenberg-
Marquardt, each step the QP ``min |r + J dp|^2 + mu |dp|^2`` over the box
with a backtracking line search on |r|. If it stalls at r* != 0 the
separable structure gives a proof: with v = r*, psi(p) = v . r(p) =
sum_i v . c_i(p_i) - v . tau is a sum of 1-D functions, and when each
v . c_i attains its minimum over [a_i, b_i] at p*_i (checked on
:data:`CERTIFICATE_POINTS` points per cable, with the sampling error bounded
from the second differences), psi > 0 on the whole box, so no p balances
the wrench: only then does the reason blame a bound (the cable whose bound
carries the largest multiplier v . J_i). A stall without that proof is
restarted from the better grid points, and reported as not proven if it
stalls again.

**Phase 2** is a feasible SQP from phase 1's point: the QP ``min 1/2 dp^T
H dp + grad f . dp`` s.t. ``J dp = -r`` and the box, with H the exact
Lagrangian Hessian (diagonal: every cable's force depends on its own p
only; its derivatives along p by one forward difference, clipped below to
keep the QP convex), then a backtracking line search on f in which every
trial point is first restored to r = 0 by phase 1's steps (a second-order
correction: the full step is kept near the solution, so convergence stays
quadratic). Converged when the KKT conditions hold: primal feasibility
``|r| <= tol |tau|`` and the box (by construction), stationarity and the
multiplier signs of the bounds to :data:`KKT_TOL` relative to ``|grad f|``
(complementarity holds by construction: a bound's multiplier is nonzero
only at that bound). A feasible point that runs out of iterations before
the KKT test passes is still a solution of the balance within the bounds
and is returned as feasible.

Every operation is per sample (row-wise numpy, per-sample LAPACK and QP
solves), so a sample's result does not depend on the rest of its batch.

One concept per module: :mod:`~.intervals` (the box), :mod:`~.problem` (the
program and its evaluation), :mod:`~.qp` (the QPs of both phases),
:mod:`~.feasible` (phase 1), :mod:`~.certificate` (the proof of
infeasibility), :mod:`~.optimise` (phase 2), :mod:`~.line_search` (the
globalisation), :mod:`~.reasons` and :mod:`~.solve` (the phases in order).
"""

from cablekit.control.redundant_sqp.certificate import BRANCH_BOXES, CERTIFICATE_POINTS
from cablekit.control.redundant_sqp.feasible import SLOW_PHASE1
from cablekit.control.redundant_sqp.intervals import (
    ROOT_ITERATIONS,
    ROOT_TOL,
    Intervals,
    taut_intervals,
)
from cablekit.control.redundant_sqp.line_search import MAX_HALVINGS, RESTORATIONS
from cablekit.control.redundant_sqp.optimise import HESSIAN_FLOOR, KKT_TOL
from cablekit.control.redundant_sqp.qp import LM_DAMPING
from cablekit.control.redundant_sqp.solve import RESTARTS, Outcome, solve_redundant

__all__ = ["KKT_TOL", "Intervals", "Outcome", "solve_redundant", "taut_intervals"]
__all__ += [
    "BRANCH_BOXES",
    "CERTIFICATE_POINTS",
    "HESSIAN_FLOOR",
    "LM_DAMPING",
    "MAX_HALVINGS",
    "RESTARTS",
    "RESTORATIONS",
    "ROOT_ITERATIONS",
    "ROOT_TOL",
    "SLOW_PHASE1",
]
