"""Why a sample has no solution: the verdicts of the bound checks and the stalled solves."""

from __future__ import annotations

import math

import numpy as np

from cablekit.arrays import BoolArray, FloatArray
from cablekit.control.dynamics.limits import BOUND_TOL
from cablekit.control.dynamics.result import InverseDynamicsStatus
from cablekit.robots.robot import CableRobot

#: The samples that failed: their status and reason, by sample index.
Failures = dict[int, tuple[InverseDynamicsStatus, str]]


def _degenerate_reason(robot: CableRobot, valid: BoolArray) -> str:
    i = int(np.argmin(valid))
    name = robot.cable_names[i] if valid.size == robot.num_cables else f"span {i}"
    return f"cable {name!r} has coinciding ends at this pose; its direction is undefined"


def _singular_reason(robot: CableRobot) -> str:
    return (
        "the cable wrench matrix is singular at this pose: no tensions balance the wrench "
        f"({robot.name})"
    )


def _bound_check(
    robot: CableRobot,
    t_attach: FloatArray,
    t_anchor: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    candidates: BoolArray,
    reasons: Failures,
) -> BoolArray:
    """Which samples keep both ends within the bounds; reasons for those that don't."""
    lo_tol = lo - BOUND_TOL * np.maximum(1.0, np.abs(lo))
    hi_tol = hi + BOUND_TOL * np.maximum(1.0, np.abs(np.where(np.isfinite(hi), hi, 0.0)))
    inside = ((t_attach >= lo_tol) & (t_attach <= hi_tol)).all(axis=1)
    if t_anchor is not t_attach:
        inside &= ((t_anchor >= lo_tol) & (t_anchor <= hi_tol)).all(axis=1)
    outside = candidates & ~inside
    if outside.any():
        for k in np.flatnonzero(outside):
            why = _bound_reason(robot, t_attach[k], t_anchor[k], lo, hi)
            reasons[int(k)] = (InverseDynamicsStatus.TENSION_BOUND, why)
    return np.asarray(inside)


def _bound_reason(
    robot: CableRobot, t_attach: FloatArray, t_anchor: FloatArray, lo: FloatArray, hi: FloatArray
) -> str:
    names = robot.cable_names
    ends = (("attachment", t_attach), ("anchor", t_anchor))
    worst, text = -math.inf, ""
    for end, t in ends:
        for i in range(len(t)):
            if lo[i] - t[i] > worst:
                worst = lo[i] - t[i]
                text = (
                    f"cable {names[i]!r}: {end} tension {t[i]:.6g} N, below its minimum "
                    f"{lo[i]:.6g} N"
                )
            if t[i] - hi[i] > worst:
                worst = t[i] - hi[i]
                text = (
                    f"cable {names[i]!r}: {end} tension {t[i]:.6g} N, above its maximum "
                    f"{hi[i]:.6g} N"
                )
    return text + " (outside the wrench-feasible workspace)"


def _stall_reason(
    robot: CableRobot, p: FloatArray, floor: FloatArray, t_lin: FloatArray, what: str
) -> str:
    """Name the cable that made a solve fail (negative straight-line tension, else slack)."""
    names = robot.cable_names
    lead = f"{what}: " if what else ""
    finite = np.isfinite(t_lin)
    if finite.all() and t_lin.min() < 0:
        k = int(np.argmin(t_lin))
        return (
            f"{lead}cable {names[k]!r} goes slack (the straight-line model needs "
            f"{t_lin[k]:.6g} N there, and the catenary solve found no equilibrium with every "
            "cable taut): outside the wrench-feasible workspace"
        )
    with np.errstate(invalid="ignore", divide="ignore"):
        i = int(np.nanargmin(p / np.maximum(floor, 1e-300))) if np.isfinite(p).any() else 0
    if np.isfinite(p[i]) and p[i] < 2.0 * floor[i]:
        return (
            f"{lead}cable {names[i]!r} goes slack (its chord tension is driven down to "
            f"{p[i]:.6g} N): no equilibrium with every cable taut (outside the wrench-feasible "
            "workspace)"
        )
    j = int(np.nanargmax(np.abs(p))) if np.isfinite(p).any() else 0
    return (
        f"{lead}cable {names[j]!r} needs an unbounded tension ({p[j]:.6g} N and growing): no "
        "equilibrium with every cable taut (outside the wrench-feasible workspace)"
    )
