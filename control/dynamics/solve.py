"""inverse_dynamics: the entry point, chunking, and the dispatch to each cable model's solve."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from cablekit import validate
from cablekit.arrays import BoolArray, FloatArray
from cablekit.control.cable_forces import (
    CableForces,
    cable_forces,
)
from cablekit.control.dynamics import limits
from cablekit.control.dynamics.assemble import _finish, _with_bounds
from cablekit.control.dynamics.inputs import (
    _bounds,
    _check_inputs,
    _loop_inputs,
    _resolve_model,
    _rnea,
    _start_parameters,
)
from cablekit.control.dynamics.limits import CATENARY_TOL, MAX_ITERATIONS
from cablekit.control.dynamics.linear import _STRAIGHT, _first_order, _linear_solve
from cablekit.control.dynamics.newton import _newton
from cablekit.control.dynamics.one_pose import _one_pose
from cablekit.control.dynamics.reasons import Failures
from cablekit.control.dynamics.result import CableModelKind, InverseDynamicsResult
from cablekit.control.dynamics.sequential import _sequential_qp
from cablekit.kinematics.cables import (
    CableModel,
    CableState,
)
from cablekit.outcomes import Reasons
from cablekit.robots.robot import CableRobot


def inverse_dynamics(
    robot: CableRobot,
    q: ArrayLike,
    v: ArrayLike,
    a: ArrayLike,
    cable_model: str | CableModelKind | CableModel = "straight",
    tension_bounds: tuple[ArrayLike, ArrayLike] | None = None,
    *,
    start: InverseDynamicsResult | ArrayLike | None = None,
    tol: float = CATENARY_TOL,
    max_iterations: int = MAX_ITERATIONS,
) -> InverseDynamicsResult:
    """Cable tensions that make the robot follow (q, v, a).

    Args:
        robot: The cable robot.
        q: Configurations ``(nq,)`` or ``(n, nq)`` [m, rad].
        v: Velocities ``(nv,)`` or ``(n, nv)`` [m/s, rad/s].
        a: Accelerations ``(nv,)`` or ``(n, nv)`` [m/s^2, rad/s^2].
        cable_model: A name of ``CABLE_MODELS`` (``"straight"``, ``"elastic"``,
            ``"catenary"``; built from the spec's cable parameters), a
            :class:`CableModelKind` or a
            :class:`~cablekit.kinematics.cables.CableModel` instance.
        tension_bounds: ``(t_min, t_max)`` [N], scalars or ``(m,)``; ``None``
            uses the spec's bounds. Both bound the tension at both ends.
        start: A previous result (or its ``parameters``, ``(m,)`` or
            ``(n, m)`` [N]) to start the nonlinear solves from; samples
            whose start is not usable start from the straight-line solution.
        tol: Relative equilibrium tolerance of the nonlinear solves [-].
        max_iterations: Newton / sequential-QP iterations per sample.

    Returns:
        An :class:`InverseDynamicsResult` (leading axis n = 1 for one pose).

    Raises:
        ConfigurationError: q, v or a of the wrong shape or with NaN/inf; a
            model that needs single-span cables on a routed robot.
        CableModelError: An unknown cable model name (lists the valid ones).
        TensionBoundsError: Bounds with t_min > t_max or NaN.
    """
    if not (type(tol) is float and 0.0 < tol < math.inf):  # a valid float passes as it is
        tol = validate.tolerance("tol", tol)
    if not (type(max_iterations) is int and 0 <= max_iterations <= 10_000_000):  # its maximum
        max_iterations = validate.iterations("max_iterations", max_iterations, minimum=0)
    model = _resolve_model(robot, cable_model)
    previous = start if isinstance(start, InverseDynamicsResult) else None
    square = robot.is_platform and robot.num_cables == robot.nv
    loop = square and (start is None or previous is not None)
    lane = _loop_inputs(robot, q, v, a) if loop else None
    if lane is not None:
        # one pose as a control loop passes it: q is validated once, by the geometry
        pose = robot.platform_pose(q)
        lo, hi = _bounds(robot, tension_bounds)
        one = _one_pose(robot, model, *lane, lo, hi, previous, tol, max_iterations, pose)
        if one is not None:
            return one
    qs, vs, acc = _check_inputs(robot, q, v, a)
    lo, hi = _bounds(robot, tension_bounds)
    n, m = len(qs), robot.num_cables
    if lane is None and loop and n == 1 and np.ndim(q) == 1:
        pose = robot.platform_pose(qs[0])
        one = _one_pose(
            robot, model, qs[0], vs[0], acc[0], lo, hi, previous, tol, max_iterations, pose
        )
        if one is not None:
            return one
    p_start = _start_parameters(start, n, m)
    return _chunked(robot, model, qs, vs, acc, lo, hi, p_start, tol, max_iterations)


def _chunked(
    robot: CableRobot,
    model: CableModel,
    qs: FloatArray,
    vs: FloatArray,
    acc: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    p_start: FloatArray | None,
    tol: float,
    max_iterations: int,
) -> InverseDynamicsResult:
    """:func:`_solve` in chunks of :data:`~cablekit.control.dynamics.limits.CHUNK` samples."""
    n, chunk = len(qs), limits.CHUNK
    if n <= chunk:
        return _solve(robot, model, qs, vs, acc, lo, hi, p_start, tol, max_iterations)
    # in chunks: the memory of a large grid stays that of one chunk (every
    # sample is solved on its own, so the answers do not depend on the split)
    parts = [
        _solve(
            robot,
            model,
            qs[i : i + chunk],
            vs[i : i + chunk],
            acc[i : i + chunk],
            lo,
            hi,
            None if p_start is None else p_start[i : i + chunk],
            tol,
            max_iterations,
        )  # fmt: skip
        for i in range(0, n, chunk)
    ]
    arrays = {
        f: np.concatenate([getattr(part, f) for part in parts])
        for f in InverseDynamicsResult._fields
        if f not in ("reason", "model")
    }
    reason = Reasons(r for part in parts for r in part.reason)
    return parts[0]._replace(reason=reason, **arrays)


def _solve(
    robot: CableRobot,
    model: CableModel,
    qs: FloatArray,
    vs: FloatArray,
    acc: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    p_start: FloatArray | None,
    tol: float,
    max_iterations: int,
) -> InverseDynamicsResult:
    """:func:`inverse_dynamics` of one batch of validated samples."""
    tau = _rnea(robot, qs, vs, acc)
    cables = cable_forces(robot, qs)
    scale = np.linalg.norm(tau, axis=1)
    scale = np.where(scale > 0, scale, 1.0)
    unit = _STRAIGHT.state(cables.anchor, cables.attach, 1.0)
    Wg = cables.matrix(unit)
    t_lin, ok_lin, why_lin = _linear_solve(robot, Wg, tau, scale, lo, hi, unit.valid)
    t_first = _first_order(model, cables, Wg, tau, t_lin)
    out = _solve_model(
        robot, model, cables, tau, scale, t_lin, t_first, ok_lin, why_lin, unit, p_start, lo, hi,
        tol, max_iterations,
    )  # fmt: skip
    return out._replace(straight_tensions=t_lin, first_order_parameters=t_first)


def _solve_model(
    robot: CableRobot,
    model: CableModel,
    cables: CableForces,
    tau: FloatArray,
    scale: FloatArray,
    t_lin: FloatArray,
    t_first: FloatArray,
    ok_lin: BoolArray,
    why_lin: Failures,
    unit: CableState,
    p_start: FloatArray | None,
    lo: FloatArray,
    hi: FloatArray,
    tol: float,
    max_iterations: int,
) -> InverseDynamicsResult:
    """The cable model's solution from the straight-line one (``t_lin``)."""
    n, m = len(tau), robot.num_cables
    if model.linear:
        per_span = model if cables.span_cable is None else model.for_spans(cables.span_cable)
        state = per_span.scaled(unit, cables.span_parameters(t_lin))
        out = _finish(
            robot, model, cables, tau, scale, t_lin, ok_lin, why_lin, np.zeros(n, int), state
        )
        if state.anchor_tension is state.tension:
            return out
        # a model whose anchor-end tension differs: the bounds hold there too
        return _with_bounds(robot, out, lo, hi)
    if m == robot.nv:
        return _newton(
            robot, model, cables, tau, scale, t_lin, t_first, p_start, lo, hi, tol, max_iterations
        )
    return _sequential_qp(
        robot, model, cables, tau, scale, t_lin, p_start, lo, hi, tol, max_iterations
    )
