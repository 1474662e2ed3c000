"""Static equilibrium of the arm on elastic cables, and the seed's hanging-weight test.

With the motors held, the run of cable i (winch run ``l_drive`` plus path
``l_i(q)``) keeps the unstretched length ``L0_i`` that makes it carry
``t_ref_i`` at the reference configuration, and its tension follows the
:class:`~cablekit.kinematics.cables.Elastic` law (axial stiffness
``EA(T) = EA0 + c T``, strain on the current length):
``t_i(q) = run_tension(l_i(q), L0_i)``, i.e. ``EA0 ln((l_drive + l_i)/L0_i)``
for c = 0. Its rate is ``dt_i/dl_i = k_i(T_i) = EA(T_i) / (l_drive + l_i(q))``,
the cable stiffness of :func:`~cablekit.control.stiffness.stiffness`. Under
gravity and a tool wrench F the arm settles where the residual of
:func:`cablekit.control.stiffness.static_residual`,
``r(q) = J_l^T t(q) + g(q) - J_p^T F``, vanishes. :func:`solve_equilibrium`
finds that q by Newton's method with the exact Jacobian ``dr/dq`` (the joint
stiffness of :func:`~cablekit.control.stiffness.stiffness` at t(q)).

:func:`weight_test` is the seed's experiment (section 8 (2)): hang a mass on
the tool, measure the tool's displacement, and compare k = m g / |dz| with
the analytic ``k_z = 1 / C[2, 2]``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from cablekit import validate
from cablekit.arrays import FloatArray
from cablekit.control.stiffness import (
    SEED_TENSION,
    _check_wrench,
    balancing_tensions,
    elastic_cables,
    joint_stiffness,
    static_residual,
    stiffness,
)
from cablekit.errors import ArgumentError, StiffnessError
from cablekit.kinematics.cables import Elastic
from cablekit.kinematics.ik import check_joint_limits
from cablekit.robots import CableRobot

__all__ = [
    "CableSprings",
    "Equilibrium",
    "WeightTest",
    "cable_springs",
    "solve_equilibrium",
    "weight_test",
]


#: Newton stops when ||r|| is below this [N m].
RESIDUAL_TOLERANCE = 1e-12
#: Largest Newton iteration budget of :func:`solve_equilibrium` [-].
MAX_NEWTON_ITERATIONS = 100_000


class CableSprings(NamedTuple):
    """The cables as springs with the motors held.

    Attributes:
        model: The elastic law of every cable (EA0, c, l_drive).
        rest_length: Unstretched length L0_i of the whole run (winch run plus
            path) that each held winch keeps ``(m,)`` [m].
        stiffness: k_i = EA(t_ref_i) / (l_drive + l_i(q_ref)) at the reference
            ``(m,)`` [N/m].
    """

    model: Elastic
    rest_length: FloatArray
    stiffness: FloatArray

    def tensions(self, robot: CableRobot, q: ArrayLike) -> FloatArray:
        """Spring tensions at ``q`` [N] (negative where a cable would be slack)."""
        return self.tensions_at(robot.cable_lengths(q))

    def tensions_at(self, lengths: ArrayLike) -> FloatArray:
        """Spring tensions [N] at cable path lengths ``lengths`` ``(m,)`` [m]."""
        return self.model.run_tension(lengths, self.rest_length)


class Equilibrium(NamedTuple):
    """A static equilibrium of the arm.

    Attributes:
        q: Configuration ``(nq,)`` [rad].
        tensions: Cable tensions at ``q`` ``(m,)`` [N].
        tool_position: Tool origin ``(3,)`` [m].
        residual: ||r(q)|| [N m].
        iterations: Newton iterations.
        converged: True when ||r|| <= tolerance.
        reason: ``""`` or why not.
        slack: Names of the cables that went slack (they carry no tension).
    """

    q: FloatArray
    tensions: FloatArray
    tool_position: FloatArray
    residual: float
    iterations: int
    converged: bool
    reason: str
    slack: tuple[str, ...]


class WeightTest(NamedTuple):
    """The hanging-weight test at one configuration.

    Attributes:
        mass: Hanging mass [kg].
        q_ref: Unloaded configuration ``(nq,)`` [rad].
        q_loaded: Loaded equilibrium ``(nq,)`` [rad].
        displacement: Tool displacement ``(3,)`` [m].
        sag: Downward tool displacement -dz [m].
        k_measured: m g / sag [N/m].
        k_z: Analytic 1 / C[2, 2] at ``q_ref`` with the reference tensions [N/m].
        tensions: Reference (gravity-balancing) tensions ``(m,)`` [N].
        converged: Whether the loaded equilibrium converged.
        slack: Cables that went slack under the load (k_z then no longer applies).
    """

    mass: float
    q_ref: FloatArray
    q_loaded: FloatArray
    displacement: FloatArray
    sag: float
    k_measured: float
    k_z: float
    tensions: FloatArray
    converged: bool
    slack: tuple[str, ...]


def cable_springs(robot: CableRobot, q_ref: ArrayLike, tensions: ArrayLike) -> CableSprings:
    """Held cables that carry ``tensions`` [N] at ``q_ref`` [rad].

    Each run keeps ``L0_i = unstretched_run(l_i(q_ref), t_i)`` of the
    :class:`~cablekit.kinematics.cables.Elastic` model of the spec's cables.

    Raises:
        StiffnessError: Tensions not ``(m,)`` finite values >= 0, or an
            inextensible cable.
        ConfigurationError: ``q_ref`` outside the joint limits.
    """
    q = check_joint_limits(robot, q_ref, "q_ref")[0]
    t = np.asarray(tensions, dtype=float)
    if t.shape != (robot.num_cables,) or not np.isfinite(t).all() or (t < 0).any():
        raise StiffnessError(
            f"tensions must be {robot.num_cables} finite values >= 0 [N], got {t.tolist()}"
        )
    model = elastic_cables(robot)
    lengths = robot.cable_lengths(q)
    return CableSprings(
        model=model,
        rest_length=model.unstretched_run(lengths, t),
        stiffness=model.axial_stiffness(lengths, t),
    )


def solve_equilibrium(
    robot: CableRobot,
    springs: CableSprings,
    q0: ArrayLike,
    wrench: ArrayLike | None = None,
    max_iterations: int = 50,
) -> Equilibrium:
    """Newton's method on r(q) = J_l^T t(q) + g(q) - J_p^T F = 0 from ``q0``.

    Args:
        robot: The arm.
        springs: The held cables (:func:`cable_springs`).
        q0: Start configuration ``(nq,)`` [rad].
        wrench: Tool wrench ``(6,)`` [N, N m] (a hanging mass m: (0, 0, -m g, 0, 0, 0)).
        max_iterations: Newton iteration budget, an integer in [1, 100000].

    Returns:
        An :class:`Equilibrium`; a cable that goes slack carries no tension
        (listed in ``slack``); ``converged`` is False (with a reason) when the
        residual does not vanish.

    Raises:
        ArgumentError: ``max_iterations`` not an integer in [1, 100000].
        StiffnessError: A wrench that is not 6 finite numbers.
        ConfigurationError: ``q0`` outside the joint limits.
    """
    max_iterations = validate.iterations(
        "max_iterations", max_iterations, maximum=MAX_NEWTON_ITERATIONS, error=ArgumentError
    )
    q = check_joint_limits(robot, q0, "q0")[0].copy()
    f = _check_wrench(wrench)
    reason = f"no convergence in {max_iterations} Newton iterations"
    converged = False
    it = 0
    lengths = robot.cable_lengths(q)
    t = springs.tensions_at(lengths)
    res = static_residual(robot, q, np.maximum(t, 0.0), f)
    for it in range(1, max_iterations + 1):
        # A slack cable (run shorter than its rest length) carries nothing.
        taut = t > 0.0
        t_taut = np.where(taut, t, 0.0)
        k = np.where(taut, springs.model.axial_stiffness(lengths, t_taut), 0.0)
        k_theta, _ = joint_stiffness(robot, q, t_taut, f, k)
        try:
            dq = np.linalg.solve(k_theta, res)
        except np.linalg.LinAlgError:
            reason = "the joint stiffness is singular: too many cables went slack"
            break
        # Backtracking on ||r||: the residual has kinks where cables go slack.
        norm0 = float(np.linalg.norm(res))
        for _ in range(30):
            q_try = q - dq
            l_try = robot.cable_lengths(q_try)
            t_try = springs.tensions_at(l_try)
            res_try = static_residual(robot, q_try, np.maximum(t_try, 0.0), f)
            if float(np.linalg.norm(res_try)) < norm0 or norm0 <= RESIDUAL_TOLERANCE:
                break
            dq = 0.5 * dq
        q, lengths, t, res = q_try, l_try, t_try, res_try
        if not np.isfinite(res).all() or np.abs(q).max() > np.pi:
            reason = "Newton diverged: the load is beyond what the held cables can carry"
            break
        if float(np.linalg.norm(res)) <= RESIDUAL_TOLERANCE:
            converged, reason = True, ""
            break
    slack = tuple(n for n, ti in zip(robot.cable_names, t) if ti <= 0.0)
    return Equilibrium(
        q=q,
        tensions=np.maximum(t, 0.0),
        tool_position=robot.frame_position(q, "tool"),
        residual=float(np.linalg.norm(res)),
        iterations=it,
        converged=converged,
        reason=reason,
        slack=slack,
    )


def weight_test(
    robot: CableRobot,
    q_ref: ArrayLike,
    mass: float,
    t_min: float = SEED_TENSION,
    tensions: ArrayLike | None = None,
) -> WeightTest:
    """Hang ``mass`` [kg] on the tool at ``q_ref`` and measure the tool's sag.

    The reference tensions balance gravity at ``q_ref`` (min-norm, every cable
    >= ``t_min`` [N]) unless ``tensions`` are given; the motors then hold the
    cables and the arm settles under the load.

    Raises:
        StiffnessError: ``mass`` negative or not finite, or no balancing tensions.
    """
    if not np.isfinite(mass) or mass < 0:
        raise StiffnessError(f"mass must be finite and >= 0 [kg], got {mass!r}")
    q = check_joint_limits(robot, q_ref, "q_ref")[0]
    if tensions is None:
        bal = balancing_tensions(robot, q, t_min=t_min)
        if not bal.feasible[0]:
            raise StiffnessError(f"no tensions >= {t_min} N balance gravity: {bal.reason[0]}")
        t_ref = bal.tensions[0]
    else:
        t_ref = np.asarray(tensions, dtype=float)
    springs = cable_springs(robot, q, t_ref)
    load = np.array([0.0, 0.0, -mass * robot.gravity, 0.0, 0.0, 0.0])
    eq = solve_equilibrium(robot, springs, q, load)
    p0 = robot.frame_position(q, "tool")
    disp = eq.tool_position - p0
    sag = float(-disp[2])
    k = stiffness(robot, q, t_ref, cable_stiffness=springs.stiffness)
    assert not isinstance(k, list)
    return WeightTest(
        mass=float(mass),
        q_ref=q,
        q_loaded=eq.q,
        displacement=disp,
        sag=sag,
        k_measured=mass * robot.gravity / sag if sag > 0 else np.inf,
        k_z=k.k_z,
        tensions=t_ref,
        converged=eq.converged,
        slack=eq.slack,
    )
