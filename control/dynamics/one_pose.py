"""One pose of a square platform robot, as a control loop calls inverse dynamics.

The same mathematics as the batched solve with a fraction of its overhead
(results agree to rounding, ~1e-13 relative): the scalar checks run on
Python floats and the cable model is evaluated at fixed end points
(``model.at``); for a handful of cables numpy's per-call overhead is most of
the cost. Every function here returns None, handing the pose to the batched
solve, whenever anything is out of the ordinary (a bound violated, a
singular pose, an invalid cable state, no convergence), so that the reasons
come from one place.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from cablekit.arrays import FloatArray
from cablekit.control.cable_forces import cross_matrices
from cablekit.control.dynamics.limits import LINEAR_TOL
from cablekit.control.dynamics.linear import _solve_small
from cablekit.control.dynamics.newton import _damped
from cablekit.control.dynamics.result import InverseDynamicsResult
from cablekit.kinematics.cables import CableEnds, CableModel, CablesAt, CableState
from cablekit.outcomes import Reasons
from cablekit.robots.robot import CableRobot

#: The force rows of the per-cable wrench map, broadcast over the cables.
_EYE = np.eye(3)[:, None, :]


class _Pose(NamedTuple):
    """One pose's data: the anchors, attachments, lever arms and Jacobian, and tau."""

    anchor: FloatArray
    attach: FloatArray
    lever: FloatArray
    jt: FloatArray
    tau: FloatArray
    norm: float


class _Solved(NamedTuple):
    """What a one-pose solve found (the fields the result needs besides the pose)."""

    tension: FloatArray
    anchor_tension: FloatArray
    horizontal: FloatArray
    length: FloatArray
    unstretched: FloatArray
    err: float
    iterations: int
    parameters: FloatArray
    platform_wrench: FloatArray
    straight: FloatArray
    first_order: FloatArray


def _one_pose(
    robot: CableRobot,
    model: CableModel,
    q: FloatArray,
    v: FloatArray,
    a: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    start: InverseDynamicsResult | None,
    tol: float,
    max_iterations: int,
    pose: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
) -> InverseDynamicsResult | None:
    """Inverse dynamics of one pose (``pose`` is ``robot.platform_pose(q)``), or None."""
    A, B, lever, jt = pose
    tau = pin.rnea(robot.model, robot.scratch_data(), q, v, a)
    norm = math.sqrt(float(tau.dot(tau))) or 1.0
    one = _Pose(A, B, lever, jt, tau, norm)
    if model.linear:  # forces t u: the linear solve is the answer
        solved = _linear(model, one, lo, hi)
    else:
        solved = _nonlinear(model, one, lo, hi, start, tol, max_iterations)
    if solved is None:
        return None
    return InverseDynamicsResult(
        tensions=solved.tension[None],
        anchor_tensions=solved.anchor_tension[None],
        horizontal=solved.horizontal[None],
        lengths=solved.length[None],
        unstretched=solved.unstretched[None],
        feasible=np.array([True]),
        reason=Reasons([""]),
        residual=np.array([solved.err / norm]),
        iterations=np.array([solved.iterations]),
        wrench=tau[None],
        model=model.name,
        parameters=np.array(solved.parameters, dtype=float)[None],
        platform_wrench=solved.platform_wrench[None],
        straight_tensions=solved.straight[None],
        first_order_parameters=solved.first_order[None],
        status=np.zeros(1, dtype=np.int8),
    )


def _within(
    tension: FloatArray, anchor_tension: FloatArray, lo: FloatArray, hi: FloatArray
) -> bool:
    """True when both ends' tensions are within the bounds (no tolerance: the fast verdict)."""
    los, his = lo.tolist(), hi.tolist()
    if not all(low <= x <= high for x, low, high in zip(tension.tolist(), los, his)):
        return False
    return anchor_tension is tension or all(  # (the same array: one tension along the cable)
        low <= y <= high for y, low, high in zip(anchor_tension.tolist(), los, his)
    )


def _linear(model: CableModel, pose: _Pose, lo: FloatArray, hi: FloatArray) -> _Solved | None:
    """A linear model's tensions: one solve of the wrench balance."""
    A, B, lever, jt, tau, norm = pose
    m = len(A)
    d = A - B
    length = np.sqrt(np.einsum("mk,mk->m", d, d))
    u = d / length[:, None]
    skew = cross_matrices(lever)  # [lever_i]x
    Wc = np.empty((6, m))  # the wrench matrix
    Wc[:3] = u.T
    np.einsum("mij,mj->im", skew, u, out=Wc[3:])
    Wg = jt.dot(Wc)
    t, info = _solve_small(Wg, tau)
    if info:
        return None
    r = Wg.dot(t) - tau
    err = math.sqrt(float(r.dot(r)))
    if not err <= LINEAR_TOL * norm:
        return None
    tensions = model.scaled_tensions(u, length, t)
    if tensions is None:
        return None  # a linear model without closed forms: the batched solve knows it
    tension, anchor_tension, horizontal, unstretched = tensions
    if not _within(tension, anchor_tension, lo, hi):
        return None
    return _Solved(
        tension, anchor_tension, horizontal, length, unstretched, err, 0, t, Wc.dot(t), t, t
    )


def _nonlinear(
    model: CableModel,
    pose: _Pose,
    lo: FloatArray,
    hi: FloatArray,
    start: InverseDynamicsResult | None,
    tol: float,
    max_iterations: int,
) -> _Solved | None:
    """A nonlinear model's parameters: Newton from the first-order sag solution (or ``start``)."""
    A, B, lever, jt, tau, norm = pose
    m = len(A)
    d = A - B
    length = np.sqrt(np.einsum("mk,mk->m", d, d))
    # S6 maps the forces at the attachments, side by side (3 m,), to the
    # platform wrench [sum F_i; sum lever_i x F_i]; G to generalized forces
    S = np.empty((6, m, 3))
    S[:3] = _EYE
    S[3:] = cross_matrices(lever).transpose(1, 0, 2)  # [lever_i]x per cable
    S6 = S.reshape(6, 3 * m)
    G = jt.dot(S6)
    Wg = np.einsum("vmk,mk->vm", G.reshape(-1, m, 3), d) / length  # unit forces along d
    t, info = _solve_small(Wg, tau)
    if info:
        return None
    r = Wg.dot(t) - tau
    if not math.sqrt(float(r.dot(r))) <= LINEAR_TOL * norm:
        return None
    # the first-order sag solution: straight cables carrying half their weight
    cables = model.at(A, B)  # the model's per-pose work, once
    t_first, info = _solve_small(Wg, tau + G[:, 2::3] @ cables.weight_share())
    if info:
        return None
    floors = [2.0 * f for f in cables.minimum_parameter().tolist()]  # slack below these
    p = _start(start, t_first, lo, floors)
    cap = 1e4 * (norm + max(map(abs, t.tolist())))  # t is finite here
    found = _newton(cables, G, tau, norm, p, floors, cap, tol, max_iterations)
    if found is None:
        return None
    ends, err, iterations, p = found
    if not _within(ends.tension, ends.anchor_tension, lo, hi):
        return None
    wrench = S6.dot(ends.force.ravel())
    return _Solved(
        ends.tension, ends.anchor_tension, ends.horizontal, ends.length, ends.unstretched, err,
        iterations, p, wrench, t, t_first,
    )  # fmt: skip


def _start(
    start: InverseDynamicsResult | None, t_first: FloatArray, lo: FloatArray, floors: list[float]
) -> FloatArray:
    """Newton's start: ``start`` moved to this pose where usable, else the first-order tensions."""
    m = len(t_first)
    if start is not None and start.parameters.shape == (1, m):
        # the previous solution shifted by the change of the first-order
        # tensions: what is left of the sag correction changes little
        guess = start.parameters[0] + (t_first - start.first_order_parameters[0])
        if all(x > f for x, f in zip(guess.tolist(), floors)):  # False for NaN
            return guess
    floor2 = np.array(floors)
    p = np.maximum(t_first, lo)
    return np.maximum(p, np.maximum(1.25 * floor2, 1e-3 * max(float(np.abs(p).max()), 1.0)))


def _newton(
    cables: CablesAt,
    G: FloatArray,
    tau: FloatArray,
    norm: float,
    p: FloatArray,
    floors: list[float],
    cap: float,
    tol: float,
    max_iterations: int,
) -> tuple[CableEnds | CableState, float, int, FloatArray] | None:
    """Damped Newton on G F(p) = tau: the last ends, error, iterations and parameters."""
    G3 = G.reshape(-1, len(p), 3)
    # Newton's error after a step of relative size s is ~ s^2: after a step
    # with s^2 <= tol the iterate is expected to converge, and its
    # derivatives are computed only if it does not (the last state needs
    # none); after one miss the solve computes them every time
    last, trust = False, True
    for iterations in range(max_iterations + 1):
        full = None if last else cables.state(p)
        ends = cables.ends(p) if full is None else full
        if False in ends.valid.tolist():
            return None
        r = G.dot(ends.force.ravel()) - tau
        err = math.sqrt(float(r.dot(r)))
        if err <= tol * norm:
            return ends, err, iterations, p
        if iterations == max_iterations:
            return None
        if full is None:
            full, trust = cables.state(p), False  # not converged after all
        step, info = _solve_small(np.einsum("vmk,mk->vm", G3, full.dforce), r)
        if info:
            return None
        new = p - step
        values = new.tolist()
        if all(x > f for x, f in zip(values, floors)):
            size = max(map(abs, values))
            last = trust and max(map(abs, step.tolist())) ** 2 <= tol * size * size
        else:
            half = 0.5 * np.array(floors)
            damped, stop = _damped(p[None], -step[None], half[None], np.array([cap]))
            if stop[0]:
                return None
            new, last = damped[0], False
            values = new.tolist()
        if not all(abs(x) <= cap for x in values):  # False for NaN
            return None
        p = new
    return None
