"""Forward kinematics and statics: the pose of a platform from its cables' unstretched lengths.

Given what the winches paid out (unstretched lengths L0 [m]), find the pose q
where the platform is in static equilibrium::

    J(q)^T (w_cables(q; L0) + wrench + w_gravity(q)) = 0

with J the platform Jacobian (world-aligned at the platform origin, linear
rows first), ``w_cables`` the wrench of the held cables
(:func:`~cablekit.control.cable_forces.held_wrench`), ``wrench`` an extra
wrench on the platform and ``w_gravity = [M g; (c - o) x M g]`` the weight of
the platform (mass M at its centre of mass c, o its origin;
``J^T w_gravity = -g(q)``, Pinocchio's generalized gravity).

One file per concept:

- ``problem``: the inputs, checked, and the :class:`~.problem.Task` of a solve;
- ``platform``: the platform's mass, weight wrench and size;
- ``solver``: the family's base; ``straight`` (inextensible straight
  cables: Levenberg-Marquardt on the lengths, then the tensions),
  ``held`` (elastic straight cables and catenaries off a 6-DOF platform:
  damped Newton on the pose from a first-order start) and ``chord``
  (catenaries on a 6-DOF platform: Newton on the pose and every cable's
  chord tension together, residual and Jacobian in ``chord_residual``);
- ``newton``: the damped Newton loop; ``stability``: the tangent stiffness;
- ``warm``: warm starts along a trajectory; ``multistart``: several equilibria;
- ``result``: :class:`ForwardResult` and :class:`ForwardStatus`;
- ``solve``: :func:`forward_kinematics`.

Stability of a held-cable equilibrium: the tangent stiffness
``K = -J^T (d r / d twist) J`` (the Hessian of the potential energy in q at an
equilibrium of a 6-DOF platform) is positive definite. The straight
inextensible model has no stiffness of its own (its lengths fix the pose):
its eigenvalues are reported as ``inf`` and ``stable`` means converged with
every cable in tension.

Every sample is solved on its own: a sample that cannot be solved (a NaN or
non-positive length, an inextensible cable shorter than its chord allows, no
convergence, a slack cable) gets ``converged = False``, a status and a
reason naming the cable and the value, never an exception.
"""

from cablekit.control.forward.held import START_ITERATIONS, START_TOL
from cablekit.control.forward.newton import MAX_HALVINGS, STALL_TOL
from cablekit.control.forward.result import ForwardResult, ForwardStatus
from cablekit.control.forward.solve import FORWARD_TOL, forward_kinematics
from cablekit.control.forward.stability import STABLE_TOL
from cablekit.control.forward.warm import DISTINCT_TOL, JUMP_FACTOR, WARM_NODES, WARM_STRIDE

__all__ = [
    "DISTINCT_TOL",
    "FORWARD_TOL",
    "JUMP_FACTOR",
    "MAX_HALVINGS",
    "STABLE_TOL",
    "STALL_TOL",
    "START_ITERATIONS",
    "START_TOL",
    "WARM_NODES",
    "WARM_STRIDE",
    "ForwardResult",
    "ForwardStatus",
    "forward_kinematics",
]
