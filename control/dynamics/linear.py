"""The straight-line (linear) solves every inverse dynamics starts from."""

from __future__ import annotations

import numpy as np
from scipy.linalg.lapack import dgesv

from cablekit.arrays import BoolArray, FloatArray
from cablekit.control.cable_forces import (
    CableForces,
    PlatformCables,
)
from cablekit.control.dynamics.limits import LINEAR_TOL
from cablekit.control.dynamics.reasons import (
    Failures,
    _bound_check,
    _degenerate_reason,
    _singular_reason,
)
from cablekit.control.dynamics.result import InverseDynamicsStatus
from cablekit.control.tension_distribution import TensionDistributor
from cablekit.kinematics.cables import (
    CableModel,
    Straight,
)
from cablekit.robots.robot import CableRobot

#: The straight-line model every solve starts from.
_STRAIGHT = Straight()


def _solve_small(M: FloatArray, b: FloatArray) -> tuple[FloatArray, int]:
    """Solve M x = b for one small square system (LAPACK gesv); info != 0 if singular."""
    _, _, x, info = dgesv(M, b)
    return x, int(info)


def _linear_solve(
    robot: CableRobot,
    Wg: FloatArray,
    tau: FloatArray,
    scale: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    valid: BoolArray,
) -> tuple[FloatArray, BoolArray, Failures]:
    """Straight-cable tensions: one solve (m = nv) or the bounded QP (m > nv).

    Returns the tensions ``(n, m)`` (NaN where no tensions balance tau),
    which samples are feasible, and the reasons of the others.
    """
    n, nv, m = Wg.shape
    reasons: Failures = {}
    good = valid.all(axis=1) if valid.ndim == 2 else np.ones(n, dtype=bool)
    for k in np.flatnonzero(~good):
        reasons[int(k)] = (InverseDynamicsStatus.DEGENERATE, _degenerate_reason(robot, valid[k]))
    if m == nv:
        t = np.full((n, m), np.nan)
        idx = np.flatnonzero(good)
        if idx.size:
            sol, singular_rows = _newton_step(Wg[idx], -tau[idx])  # one LU solve per sample
            t[idx] = np.where(singular_rows[:, None], np.nan, sol)
            res = np.linalg.norm(np.einsum("nvm,nm->nv", Wg[idx], t[idx]) - tau[idx], axis=1)
            singular = idx[~(res <= LINEAR_TOL * scale[idx])]
            t[singular] = np.nan
            for k in singular:
                reasons[int(k)] = (InverseDynamicsStatus.SINGULAR, _singular_reason(robot))
        feasible = good & np.isfinite(t).all(axis=1)
        feasible &= _bound_check(robot, t, t, lo, hi, feasible, reasons)
        return t, feasible, reasons
    t = np.full((n, m), np.nan)
    feasible = np.zeros(n, dtype=bool)
    idx = np.flatnonzero(good)
    if idx.size:
        dist = TensionDistributor(m, lo, hi, cable_names=robot.cable_names)
        qp = dist.solve(Wg[idx], tau[idx])
        t[idx] = qp.tensions
        feasible[idx] = qp.feasible
        for j in np.flatnonzero(~qp.feasible):
            status = InverseDynamicsStatus.TENSION_BOUND
            if not np.isfinite(qp.residual[j]) or qp.residual[j] > LINEAR_TOL:
                t[idx[j]] = np.nan  # no tensions balance the wrench
                status = InverseDynamicsStatus.SINGULAR
            reasons[int(idx[j])] = (status, qp.reason[j])
    return t, feasible, reasons


def _first_order(
    model: CableModel, cables: CableForces, Wg: FloatArray, tau: FloatArray, t_lin: FloatArray
) -> FloatArray:
    """The first-order sag tensions ``(n, m)`` of a square platform robot (NaN if redundant)."""
    n, nv, m = Wg.shape
    if model.linear:
        return t_lin
    if m != nv or not isinstance(cables, PlatformCables):
        return np.full((n, m), np.nan)
    share = model.weight_share(cables.anchor, cables.attach)
    sol, singular = _newton_step(Wg, cables.lift(share) - tau)
    return np.where(np.isfinite(t_lin) & ~singular[:, None], sol, np.nan)


def _newton_step(J: FloatArray, r: FloatArray) -> tuple[FloatArray, BoolArray]:
    """-J^-1 r per sample ``(n, k)`` and which samples are singular (no step)."""
    n = len(r)
    singular = np.zeros(n, dtype=bool)
    try:
        step = -np.linalg.solve(J, r[..., None])[..., 0]
    except np.linalg.LinAlgError:
        # one exactly singular matrix fails the whole stack: solve the others
        step = np.zeros_like(r)
        singular = np.linalg.slogdet(J)[0] == 0 if n > 1 else np.ones(1, dtype=bool)
        regular = ~singular
        if regular.any():
            step[regular] = -np.linalg.solve(J[regular], r[regular][..., None])[..., 0]
    singular |= ~np.isfinite(step).all(axis=1)
    return np.asarray(step, dtype=np.float64), singular
