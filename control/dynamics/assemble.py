"""The :class:`InverseDynamicsResult` of solved parameters: states, sums and verdicts."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from cablekit.arrays import BoolArray, FloatArray
from cablekit.control.cable_forces import (
    CableForces,
    cable_sums,
    end_values,
)
from cablekit.control.dynamics.reasons import Failures, _bound_check
from cablekit.control.dynamics.result import InverseDynamicsResult
from cablekit.kinematics.cables import (
    CableModel,
    CableState,
)
from cablekit.outcomes import Reasons
from cablekit.robots.robot import CableRobot


def _finish(
    robot: CableRobot,
    model: CableModel,
    cables: CableForces,
    tau: FloatArray,
    scale: FloatArray,
    p: FloatArray,
    feasible: BoolArray,
    reasons: Failures,
    iterations: NDArray[np.int_],
    state: CableState | None = None,
) -> InverseDynamicsResult:
    """The result of parameters ``p`` (NaN rows: no solution); ``state`` if known."""
    solved = np.isfinite(p).all(axis=1)
    if state is None:
        per_span = model if cables.span_cable is None else model.for_spans(cables.span_cable)
        state = per_span.state(cables.anchor, cables.attach, cables.span_parameters(p))
    residual = np.full(len(p), np.nan)
    if solved.any():
        res = cables.generalized(state) - tau
        residual = np.where(solved, np.linalg.norm(res, axis=1) / scale, np.nan)
    tension, anchor_tension = (
        end_values(cables, state.tension, first=False),
        end_values(cables, state.anchor_tension, first=True),
    )
    reason = Reasons([""] * len(p))
    status = np.zeros(len(p), dtype=np.int8)
    for k, (code, why) in reasons.items():
        status[k], reason[k] = code, why
    return InverseDynamicsResult(
        tensions=tension,
        anchor_tensions=anchor_tension,
        horizontal=end_values(cables, state.horizontal, first=False),
        lengths=cable_sums(cables, state.length),
        unstretched=cable_sums(cables, state.unstretched),
        feasible=feasible & solved,
        reason=reason,
        residual=residual,
        iterations=iterations,
        wrench=tau,
        model=model.name,
        parameters=p,
        platform_wrench=cables.platform_wrench(state),
        straight_tensions=np.full(p.shape, np.nan),
        first_order_parameters=np.full(p.shape, np.nan),
        status=status,
    )


def _with_bounds(
    robot: CableRobot, out: InverseDynamicsResult, lo: FloatArray, hi: FloatArray
) -> InverseDynamicsResult:
    """``out`` with the bounds checked at both ends of every cable (the anchor end too)."""
    extra: Failures = {}
    inside = _bound_check(robot, out.tensions, out.anchor_tensions, lo, hi, out.feasible, extra)
    reason, status = Reasons(out.reason), out.status.copy()
    for k, (code, why) in extra.items():
        status[k], reason[k] = code, why
    return out._replace(feasible=out.feasible & inside, reason=reason, status=status)


def _converged_result(
    robot: CableRobot,
    model: CableModel,
    cables: CableForces,
    tau: FloatArray,
    scale: FloatArray,
    p: FloatArray,
    converged: BoolArray,
    reasons: Failures,
    iterations: NDArray[np.int_],
    lo: FloatArray,
    hi: FloatArray,
    known: tuple[NDArray[np.int_], CableState] | CableState | None = None,
) -> InverseDynamicsResult:
    """Result of a nonlinear solve: NaN where it failed, bounds checked at both ends.

    ``known`` holds the states of the converged samples when the solver kept
    them (the whole batch, or (rows, states)); they are then not recomputed.
    """
    p = np.where(converged[:, None], p, np.nan)
    state = None
    if isinstance(known, CableState) and converged.all():
        state = known
    elif isinstance(known, tuple) and not isinstance(known, CableState):
        rows, part = known
        nan_state = model.state(
            cables.anchor[:1], cables.attach[:1], np.full((1, p.shape[1]), np.nan)
        )
        full = []
        for f, x in zip(CableState._fields, part):
            template = getattr(nan_state, f)
            arr = np.empty((len(p),) + template.shape[1:], dtype=template.dtype)
            arr[:] = template[0]
            arr[rows] = x
            full.append(arr)
        state = CableState(*full)
    out = _finish(robot, model, cables, tau, scale, p, converged.copy(), reasons, iterations, state)
    return _with_bounds(robot, out, lo, hi)
