"""One pose of a square platform robot, as a control loop calls inverse dynamics.

The same mathematics as the batched solve with a fraction of its overhead
(results agree to rounding, ~1e-13 relative): the scalar checks run on
Python floats, a linear model's tensions come from its closed forms
(``model.scaled_tensions``) and a nonlinear model is evaluated at fixed end
points (``model.at``); for a handful of cables numpy's per-call overhead is
most of the cost. Every function here returns None, handing the pose to the
batched solve, whenever anything is out of the ordinary (a bound violated, a
singular pose, an invalid cable state, a linear model without closed forms,
no convergence), so that the reasons come from one place.
"""

from __future__ import annotations

import math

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
    tau = pin.rnea(robot.model, robot.scratch_data(), q, v, a)
    norm = math.sqrt(float(tau.dot(tau))) or 1.0
    if model.linear:  # forces t u: the linear solve is the answer
        return _linear(model, pose, tau, norm, lo, hi)
    return _nonlinear(model, pose, tau, norm, lo, hi, start, tol, max_iterations)


def _linear(
    model: CableModel,
    pose: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
    tau: FloatArray,
    norm: float,
    lo: FloatArray,
    hi: FloatArray,
) -> InverseDynamicsResult | None:
    """A linear model's tensions: one solve of the wrench balance."""
    A, B, lever, jt = pose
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
    ends = (tension, anchor_tension, horizontal, length, unstretched)
    return _result(model, tau, norm, ends, err, 0, t, Wc.dot(t), t, t)


def _nonlinear(
    model: CableModel,
    pose: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
    tau: FloatArray,
    norm: float,
    lo: FloatArray,
    hi: FloatArray,
    start: InverseDynamicsResult | None,
    tol: float,
    max_iterations: int,
) -> InverseDynamicsResult | None:
    """A nonlinear model's parameters: Newton from the first-order sag solution (or ``start``)."""
    A, B, lever, jt = pose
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
    G3 = G.reshape(-1, m, 3)  # per cable
    Wg = np.einsum("vmk,mk->vm", G3, d) / length  # unit forces along d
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
    found = _newton(cables, G, G3, tau, norm, p, floors, cap, tol, max_iterations)
    if found is None:
        return None
    e, err, iterations, p = found
    if not _within(e.tension, e.anchor_tension, lo, hi):
        return None
    ends = (e.tension, e.anchor_tension, e.horizontal, e.length, e.unstretched)
    return _result(model, tau, norm, ends, err, iterations, p, S6.dot(e.force.ravel()), t, t_first)


def _within(
    tension: FloatArray, anchor_tension: FloatArray, lo: FloatArray, hi: FloatArray
) -> bool:
    """True when both ends' tensions are within the bounds (no tolerance: the fast verdict)."""
    bounds = zip(tension.tolist(), lo.tolist(), hi.tolist())
    if anchor_tension is tension:  # one tension along the cable
        return all(low <= x <= high for x, low, high in bounds)
    return all(
        low <= x <= high and low <= y <= high
        for (x, low, high), y in zip(bounds, anchor_tension.tolist())
    )


def _result(
    model: CableModel,
    tau: FloatArray,
    norm: float,
    ends: tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray],
    err: float,
    iterations: int,
    parameters: FloatArray,
    platform_wrench: FloatArray,
    straight: FloatArray,
    first_order: FloatArray,
) -> InverseDynamicsResult:
    """The one-pose result; ``ends``: the tensions at B and A, horizontal, length, unstretched."""
    tension, anchor_tension, horizontal, length, unstretched = ends
    return InverseDynamicsResult(
        tensions=tension[None],
        anchor_tensions=anchor_tension[None],
        horizontal=horizontal[None],
        lengths=length[None],
        unstretched=unstretched[None],
        feasible=np.array([True]),
        reason=Reasons([""]),
        residual=np.array([err / norm]),
        iterations=np.array([iterations]),
        wrench=tau[None],
        model=model.name,
        parameters=np.array(parameters, dtype=float)[None],
        platform_wrench=platform_wrench[None],
        straight_tensions=straight[None],
        first_order_parameters=first_order[None],
        status=np.zeros(1, dtype=np.int8),
    )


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
    G3: FloatArray,
    tau: FloatArray,
    norm: float,
    p: FloatArray,
    floors: list[float],
    cap: float,
    tol: float,
    max_iterations: int,
) -> tuple[CableEnds | CableState, float, int, FloatArray] | None:
    """Damped Newton on G F(p) = tau: the last ends, error, iterations and parameters.

    ``G3`` is G ``(nv, 3 m)`` as ``(nv, m, 3)``.
    """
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
