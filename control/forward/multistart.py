"""Several equilibria of one pose's lengths: a multi-start and the distinct answers."""

from __future__ import annotations

import numpy as np

from cablekit.arrays import FloatArray
from cablekit.control.forward.problem import Task
from cablekit.control.forward.result import ForwardResult, concat, take
from cablekit.control.forward.solver import Solver
from cablekit.control.forward.warm import DISTINCT_TOL
from cablekit.errors import ConfigurationError

__all__ = ["multi_start", "random_starts"]


def multi_start(
    solver: Solver, task: Task, q0: FloatArray, n_starts: int, seed: int
) -> ForwardResult:
    """Every distinct equilibrium found from ``q0`` and random starts around it.

    ``task`` holds one sample. The result has one row per distinct
    equilibrium (the platform's origin or axes, scaled by the robot's size,
    differing by more than :data:`DISTINCT_TOL` times that size), sorted by
    residual; one row (the best attempt, not converged) if none was found.
    """
    platform = solver.platform
    starts = random_starts(solver, q0, n_starts, seed)
    tasks = task.repeat(len(starts))
    out, _ = solver.solve(tasks, starts, points=False)
    if solver.raw_starts:
        # the random starts as given too, not only through their first-order start
        out = concat(out, solver.solve_raw(tasks, starts))
    found = np.flatnonzero(out.converged)
    if found.size == 0:
        with np.errstate(invalid="ignore"):
            best = int(np.nanargmin(np.where(np.isnan(out.residual), np.inf, out.residual)))
        return take(out, np.array([best]))
    order = found[np.argsort(out.residual[found], kind="stable")]
    points = platform.placements(out.q[order])
    keep: list[int] = []
    for j in range(len(order)):
        if all(np.abs(points[j] - points[i]).max() > DISTINCT_TOL * platform.size for i in keep):
            keep.append(j)
    return take(out, order[keep])


def random_starts(solver: Solver, q0: FloatArray, n_starts: int, seed: int) -> FloatArray:
    """``q0`` and ``n_starts - 1`` random configurations around it (valid ones only).

    Uniform in each coordinate: a quarter of the robot's size for a
    translation [m], pi for a rotation [rad].
    """
    robot, platform = solver.robot, solver.platform
    rmodel = robot.model
    rng = np.random.default_rng(seed)
    spread = np.zeros(robot.nv)
    for j in range(1, rmodel.njoints):
        joint = rmodel.joints[j]
        kind = joint.shortname()
        scale = 0.25 * platform.size if "P" in kind or "Translation" in kind else np.pi
        spread[joint.idx_v : joint.idx_v + joint.nv] = scale
    out = [q0]
    for _ in range(n_starts - 1):
        q = platform.space.integrate(q0[None], (rng.uniform(-1.0, 1.0, robot.nv) * spread)[None])[0]
        try:
            robot.check_configuration(q)
        except ConfigurationError:
            continue
        out.append(q)
    return np.array(out)
