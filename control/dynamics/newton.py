"""Square robots with a nonlinear cable model: damped Newton on the equilibrium, per sample."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from cablekit.arrays import BoolArray, FloatArray
from cablekit.control.cable_forces import (
    CableForces,
)
from cablekit.control.dynamics.assemble import _converged_result
from cablekit.control.dynamics.linear import _newton_step
from cablekit.control.dynamics.reasons import (
    Failures,
    _degenerate_reason,
    _singular_reason,
    _stall_reason,
)
from cablekit.control.dynamics.result import InverseDynamicsResult, InverseDynamicsStatus
from cablekit.kinematics.cables import (
    CableModel,
    CableState,
)
from cablekit.robots.robot import CableRobot


def _initial(
    model: CableModel,
    cables: CableForces,
    t_lin: FloatArray,
    p_start: FloatArray | None,
    lo: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Start parameters ``(n, m)`` and the per-cable floor below which a cable is slack."""
    floor = model.minimum_parameter(cables.anchor, cables.attach)
    p = model.parameter_from_tension(cables.anchor, cables.attach, np.maximum(t_lin, lo))
    size = np.nanmax(np.abs(p), axis=1, initial=0.0, keepdims=True) if p.size else p
    p = np.maximum(p, np.maximum(2.5 * floor, 1e-3 * np.maximum(size, 1.0)))
    if p_start is not None:
        usable = np.asarray((np.isfinite(p_start) & (p_start > 2.0 * floor)).all(axis=1))
        p = np.where(usable[:, None], p_start, p)
    return p, floor


def _newton(
    robot: CableRobot,
    model: CableModel,
    cables: CableForces,
    tau: FloatArray,
    scale: FloatArray,
    t_lin: FloatArray,
    t_first: FloatArray,
    p_start: FloatArray | None,
    lo: FloatArray,
    hi: FloatArray,
    tol: float,
    max_iterations: int,
) -> InverseDynamicsResult:
    """Square robot: damped Newton on r(p) = 0 from the first-order tensions, sample by sample."""
    n = len(tau)
    p, floor = _initial(model, cables, t_first, p_start, lo)
    converged = np.zeros(n, dtype=bool)
    iterations = np.zeros(n, dtype=int)
    S = InverseDynamicsStatus
    reasons: Failures = {}
    failed: BoolArray = np.asarray(~np.isfinite(p).all(axis=1))
    for k in np.flatnonzero(failed):
        reasons[int(k)] = (S.DEGENERATE, _degenerate_reason(robot, np.isfinite(p[k])))
    active: BoolArray = np.asarray(~failed)
    cap = 1e4 * (scale + np.nan_to_num(np.abs(t_lin), nan=0.0).max(axis=1, initial=0.0))
    final = _States(n)
    for _ in range(max_iterations + 1):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        whole = idx.size == n
        sub = cables if whole else cables.take(idx)
        state = model.state(sub.anchor, sub.attach, sub.span_parameters(p if whole else p[idx]))
        r = sub.generalized(state) - (tau if whole else tau[idx])
        err = np.sqrt(np.einsum("nk,nk->n", r, r))
        valid = state.valid.all(axis=1)
        done = valid & (err <= tol * scale[idx])
        if done.any():
            converged[idx[done]] = True
            final.keep(idx, done, state, whole)
        bad = ~valid
        stop = bad | (~done & (iterations[idx] >= max_iterations))
        for k in idx[bad]:
            why = _stall_reason(robot, p[k], floor[k], t_lin[k], "an invalid cable state")
            reasons[int(k)] = (S.INVALID_STATE, why)
        go = ~(done | stop)
        if not go.all():
            active[idx[~go]] = False
            if not go.any():
                break
            sub = sub.take(np.flatnonzero(go))
            state = _take_state(state, go)
            idx, r = idx[go], r[go]
        J = sub.matrix(state)
        step, singular = _newton_step(J, r)
        if singular.any():
            for k in idx[singular]:
                reasons[int(k)] = (S.SINGULAR, _singular_reason(robot))
            active[idx[singular]] = False
            idx, step = idx[~singular], step[~singular]
        new, slack = _damped(p[idx], step, floor[idx], cap[idx])
        p[idx] = new
        iterations[idx] += 1
        if slack.any():
            for k in idx[slack]:
                reasons[int(k)] = (S.SLACK, _stall_reason(robot, p[k], floor[k], t_lin[k], ""))
            active[idx[slack]] = False
    for k in np.flatnonzero(~converged):
        if int(k) not in reasons:
            why = _stall_reason(robot, p[k], floor[k], t_lin[k], "")
            reasons[int(k)] = (
                S.NO_CONVERGENCE,
                f"no equilibrium found after {iterations[k]} Newton iterations; {why}",
            )
    return _converged_result(
        robot, model, cables, tau, scale, p, converged, reasons, iterations, lo, hi, final.get()
    )


class _States:
    """The cable states of converged samples, gathered as they converge."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.whole: CableState | None = None
        self.parts: list[tuple[NDArray[np.int_], CableState]] = []

    def keep(self, idx: NDArray[np.int_], done: BoolArray, state: CableState, whole: bool) -> None:
        if whole and done.all():
            self.whole = state
        else:
            self.parts.append((idx[done], _take_state(state, done)))

    def get(self) -> tuple[NDArray[np.int_], CableState] | CableState | None:
        """Every converged sample's state: one state of the whole batch, or pieces."""
        if self.whole is not None:
            return self.whole
        if not self.parts:
            return None
        rows = np.concatenate([i for i, _ in self.parts])
        fields = [np.concatenate(parts) for parts in zip(*(st for _, st in self.parts))]
        return rows, CableState(*fields)


def _take_state(state: CableState, mask: BoolArray) -> CableState:
    return CableState._make(x[mask] for x in state)


def _damped(
    p: FloatArray, step: FloatArray, floor: FloatArray, cap: FloatArray
) -> tuple[FloatArray, BoolArray]:
    """Damped step ``p + alpha step`` (alpha <= 1) that keeps p above the floor.

    A step that would cross the floor is shortened so the parameter moves at
    most 90 % of the way down to it. A sample stops (flag True) when a
    parameter falls below twice the floor (the cable goes slack) or passes ``cap``.
    """
    room = p - floor
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(step < 0, 0.9 * room / np.where(step < 0, -step, 1.0), np.inf)
    alpha = np.minimum(1.0, ratio.min(axis=1))
    new = p + alpha[:, None] * step
    slack = (new < 2.0 * floor).any(axis=1)
    diverged = ~(np.abs(new).max(axis=1) <= cap)
    return new, slack | diverged
