"""``forward_kinematics``: the platform poses where cables of given unstretched lengths hold it."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from cablekit import validate
from cablekit.control.forward.chord import ChordSolver
from cablekit.control.forward.held import HeldSolver
from cablekit.control.forward.multistart import multi_start
from cablekit.control.forward.platform import Platform
from cablekit.control.forward.problem import (
    Task,
    check_platform,
    read_lengths,
    read_starts,
    read_wrench,
)
from cablekit.control.forward.result import ForwardResult
from cablekit.control.forward.solver import Solver
from cablekit.control.forward.straight import StraightSolver
from cablekit.control.forward.warm import retry_from_previous, warm_solve
from cablekit.errors import ConfigurationError
from cablekit.kinematics.cables import CableModel, Catenary, cable_model
from cablekit.robots.robot import CableRobot

__all__ = ["FORWARD_TOL", "forward_kinematics", "solver_for"]

#: Default relative equilibrium / length tolerance [-].
FORWARD_TOL = 1e-10


def forward_kinematics(
    robot: CableRobot,
    unstretched: ArrayLike,
    q0: ArrayLike | None = None,
    cable_model: str | CableModel = "straight",
    wrench: ArrayLike | None = None,
    n_starts: int = 1,
    *,
    warm_start: bool = True,
    tol: float = FORWARD_TOL,
    max_iterations: int = 50,
    seed: int = 0,
) -> ForwardResult:
    """The platform poses where cables of unstretched lengths ``unstretched`` hold it.

    Args:
        robot: A platform robot (:attr:`~cablekit.robots.CableRobot.is_platform`).
        unstretched: Unstretched cable lengths ``(m,)`` or ``(n, m)`` [m]
            (an elastic cable's whole run, ``l_drive`` included). A sample
            with a NaN or non-positive length is not solved (``converged``
            False, the reason names the cable).
        q0: Start configuration ``(nq,)`` of every sample, or ``(n, nq)``
            one per sample [m, rad]; default ``robot.neutral()``.
        cable_model: ``"straight"`` (inextensible, needs m >= nv),
            ``"elastic"`` (needs a finite EA), ``"catenary"`` (elastic or
            inextensible) built from the spec's cable parameters, or a
            :class:`~cablekit.kinematics.cables.CableModel` instance.
        wrench: Extra wrench on the platform ``(6,)`` or ``(n, 6)``, world
            frame, force [N] then moment about the platform origin [N m]
            (held constant as the platform moves: a force at the origin and a
            couple). Pass ``J^-T (g - rnea(q, v, a))`` to balance a motion.
        n_starts: Starts of a multi-start solve of one pose (n = 1): ``q0``
            and ``n_starts - 1`` random configurations around it. The result
            then has one row per distinct equilibrium found (converged, the
            platform's origin or axes, scaled by the robot's size, differing
            by more than :data:`~cablekit.control.forward.warm.DISTINCT_TOL`
            times that size), sorted by residual; one row (the best attempt,
            not converged) if none was found.
        warm_start: Along a trajectory (``n > 1``), continue the branch:
            samples 0, s, 2s, ... and the last (s =
            :data:`~cablekit.control.forward.warm.WARM_STRIDE`) are solved
            from their own starts, together; every other sample, together,
            from the Lagrange interpolation in the sample index of the
            :data:`~cablekit.control.forward.warm.WARM_NODES` solutions
            around it (fewer where those are not one converged branch: 4,
            then the 2 on either side; pose, and a catenary's chord
            tensions; its own start where even those two are not, or where
            that start fails); then, in order, a sample k that did not
            converge, or whose attachment points moved by more than
            ``JUMP_FACTOR`` times the largest change of its lengths from
            sample k - 1's (it found another equilibrium), is solved again
            from sample k - 1's solution. So a sample's answer depends on
            the other samples only through these starts (every answer is an
            equilibrium to ``tol``); with ``warm_start=False`` it depends on
            that sample alone.
        tol: Relative tolerance of the residual [-].
        max_iterations: Newton / Levenberg-Marquardt iterations per sample.
        seed: Seed of the multi-start's random starts.

    Returns:
        A :class:`~cablekit.control.forward.result.ForwardResult`.

    Raises:
        ConfigurationError: Not a platform robot, mass outside the platform
            body, ``unstretched``/``q0``/``wrench`` of the wrong shape, a
            non-finite ``q0`` or ``wrench``, too few cables for the straight
            model, ``n_starts > 1`` with a batch.
        CableModelError: An unknown cable model name.
        ArgumentError: ``tol``, ``max_iterations`` or ``n_starts`` not valid.
    """
    tol = validate.tolerance("tol", tol)
    max_iterations = validate.iterations("max_iterations", max_iterations, minimum=1)
    n_starts = validate.iterations("n_starts", n_starts, minimum=1, maximum=100_000)
    solver = solver_for(robot, cable_model)
    L0, ok, why = read_lengths(robot, unstretched)
    n = len(L0)
    starts = read_starts(robot, q0, n)
    task = Task(L0, ok, read_wrench(robot, wrench, n), why, tol, max_iterations)
    if n_starts > 1:
        if n != 1:
            raise ConfigurationError(
                f"{robot.name}: n_starts = {n_starts} solves one pose; unstretched has {n} "
                "samples (give one row, or n_starts = 1)"
            )
        return multi_start(solver, task, starts[0], n_starts, seed)
    if warm_start and n > 2:
        out, branch = warm_solve(solver, task, starts)
    else:
        out, branch = solver.solve(task, starts, points=warm_start and n > 1)
    if warm_start and n > 1:
        out = retry_from_previous(solver, out, branch, task)
    return out


def solver_for(robot: CableRobot, name: str | CableModel) -> Solver:
    """The solver of ``robot`` held by the cable model ``name`` (checked).

    Straight inextensible cables fix the pose by their lengths (they need
    m >= nv); catenaries on a 6-DOF platform take the joint (pose, chord
    tension) Newton; every other model needs a force law for held cables.

    Raises:
        ConfigurationError: Not a platform robot, mass off the platform
            body, or too few cables for the straight model.
        CableModelError: An unknown model, or one with no force law for
            held cables.
    """
    check_platform(robot)
    model = cable_model(name, robot.cables)
    if model.rigid:
        if robot.num_cables < robot.nv:
            raise ConfigurationError(
                f"{robot.name}: the straight inextensible model needs at least nv = "
                f"{robot.nv} cables to fix the pose; the robot has {robot.num_cables} "
                "(use 'elastic' or 'catenary')"
            )
        return StraightSolver(Platform(robot))
    if not model.holds:
        model.held(np.zeros((1, 3)), np.ones((1, 3)), np.ones(1))  # raises: no force law
    platform = Platform(robot)
    if isinstance(model, Catenary) and platform.twist:
        return ChordSolver(platform, model)
    return HeldSolver(platform, model)
