"""Inverse dynamics of cable robots: cable tensions that produce a motion.

The generalized forces come from Pinocchio, tau = M(q) a + C(q, v) v + g(q)
(``rnea``); the cables must supply tau = sum_s J_Bs^T F_s + J_As^T F_As over
every cable span s, with F_s the force of the span on its far end B_s, F_As
the force on its winch-side end A_s and J the points' Jacobians
(world-aligned). The geometry comes from the robot's one geometry path
(:meth:`~cablekit.robots.CableRobot.platform_geometry` for platform robots,
:meth:`~cablekit.robots.CableRobot.span_geometry` for any route). Each cable
model has one parameter per cable p_i (the chord tension: the tension of a
straight or elastic cable, ``H chord / span`` of a catenary), so the
equilibrium is r(p) = sum_i J^T F_i(p_i) - tau = 0:

- straight and elastic cables: r is linear in p; one solve for a square
  robot (m = nv), a bounded minimum-norm QP
  (:class:`~cablekit.control.tension_distribution.TensionDistributor`) for a
  redundant one;
- catenary: Newton on r(p) with the analytic Jacobian, started from the
  straight-line solution (or ``start``), converged when ||r|| <= tol ||tau||;
  for redundant robots a globalised SQP minimising the attachment-end
  tensions (:mod:`cablekit.control.redundant_sqp`: the bounds as an exact
  box of chord tensions on the taut branch, a feasibility phase, a feasible
  SQP with a line search, convergence on the KKT conditions, and a reason
  that blames a bound only when a separating plane proves the pose
  infeasible).

Bounds apply to the tension magnitude at both ends of every cable,
``t_min <= T_B, T_A <= t_max``, for every model. Every sample is solved on
its own: one that cannot be solved (singular, slack, not converged,
infeasible) gets ``feasible = False`` and a reason, and the other samples
are bit-identical to solving them alone.
"""

from __future__ import annotations

import enum
import math
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray
from scipy.linalg.lapack import dgesv

from cablekit import validate
from cablekit.arrays import BoolArray, FloatArray
from cablekit.control.cable_forces import (
    CableForces,
    PlatformCables,
    cable_forces,
    cable_sums,
    cross_matrices,
    end_values,
)
from cablekit.control.redundant_sqp import solve_redundant
from cablekit.control.tension_distribution import TensionDistributor
from cablekit.errors import ConfigurationError
from cablekit.kinematics.cables import (
    CABLE_MODELS,
    CableModel,
    CableState,
    Straight,
    cable_model,
)
from cablekit.robots.robot import CableRobot

__all__ = ["CableModelKind", "InverseDynamicsResult", "inverse_dynamics"]


#: Default relative equilibrium tolerance of the nonlinear solves [-].
CATENARY_TOL = 1e-10
#: Relative residual a linear (straight-cable) solve must meet [-].
LINEAR_TOL = 1e-9
#: Bound tolerance relative to max(1, |bound|) [-].
BOUND_TOL = 1e-9
#: Samples solved together; larger batches go in chunks of this size (memory).
CHUNK = 4096
#: Newton / sequential-QP iterations per sample unless told otherwise.
MAX_ITERATIONS = 50


#: The straight-line model every solve starts from.
_STRAIGHT = Straight()
#: The force rows of the per-cable wrench map, broadcast over the cables.
_EYE = np.eye(3)[:, None, :]


class CableModelKind(str, enum.Enum):
    """The cable models ``inverse_dynamics`` knows by name (see ``CABLE_MODELS``)."""

    STRAIGHT = "straight"
    ELASTIC = "elastic"
    CATENARY = "catenary"


class InverseDynamicsResult(NamedTuple):
    """Cable tensions along a trajectory (leading axis n = samples, m = cables).

    Attributes:
        tensions: ``(n, m)`` tension at the platform attachment [N].
        anchor_tensions: ``(n, m)`` tension at the anchor (winch) end [N].
        horizontal: ``(n, m)`` horizontal component H of the tension [N].
        lengths: ``(n, m)`` cable arc lengths (stretched) [m].
        unstretched: ``(n, m)`` unstretched lengths L0 [m] (= lengths if inextensible).
        feasible: ``(n,)`` True where the tensions are within the bounds at
            both ends and balance the dynamics to the tolerance.
        reason: Per sample, ``""`` when feasible, else why (the cable, its value
            and the violated bound, or why no solution exists).
        residual: ``(n,)`` ||sum J^T F - tau|| / ||tau|| [-]; NaN where no
            solution exists (singular pose, no convergence).
        iterations: ``(n,)`` Newton / sequential-QP iterations (0 for linear models).
        wrench: ``(n, nv)`` generalized forces tau = M a + C v + g [N, N m].
        model: Name of the cable model used.
        parameters: ``(n, m)`` the model parameters (chord tensions) [N]: pass
            the result as ``start=`` to warm-start the next call, or to a
            model's ``shape``.
        platform_wrench: ``(n, 6)`` wrench of the cables on the platform,
            world frame, force [N] then moment about the platform origin [N m]
            (``robot.wrench_matrix(q) @ tensions`` for straight cables); NaN
            for robots that are not platforms.
        straight_tensions: ``(n, m)`` the straight-line model's tensions at
            the same motion [N] (NaN where no straight tensions balance the
            dynamics).
        first_order_parameters: ``(n, m)`` the first-order sag solution
            [N]: chord tensions of straight cables that each also carry half
            their own weight at the attachment
            (:meth:`~cablekit.kinematics.cables.CableModel.weight_share`),
            where the nonlinear solves of a square robot start (on the cdpr6
            circle typically 1e-3 from the catenary's ``parameters``, where
            the straight line is 0.2 off). ``straight_tensions`` for
            weightless models; NaN for redundant robots (m > nv) with a
            nonlinear model, whose solves start from the straight-line
            distribution.
    """

    tensions: FloatArray
    anchor_tensions: FloatArray
    horizontal: FloatArray
    lengths: FloatArray
    unstretched: FloatArray
    feasible: BoolArray
    reason: list[str]
    residual: FloatArray
    iterations: NDArray[np.int_]
    wrench: FloatArray
    model: str
    parameters: FloatArray
    platform_wrench: FloatArray
    straight_tensions: FloatArray
    first_order_parameters: FloatArray


def _resolve_model(robot: CableRobot, name: str | CableModelKind | CableModel) -> CableModel:
    if isinstance(name, CableModel):
        _check_spans(robot, type(name))
        return name
    key = name if type(name) is str else str(getattr(name, "value", name))
    # built (and its spans checked) on first use, then kept with the robot
    return robot.derived(("cable_model", key), lambda: _build_model(robot, key))


def _build_model(robot: CableRobot, key: str) -> CableModel:
    cls = CABLE_MODELS.get(key)
    if cls is not None:
        _check_spans(robot, cls)
    return cable_model(key, robot.cables)


def _check_spans(robot: CableRobot, cls: type[CableModel]) -> None:
    """Raise for a model that needs single-span cables on a robot with routed ones."""
    if not cls.multi_span and not robot.single_span:
        lengths = {c.name: len(c.route) for c in robot.cables if len(c.route) != 2}
        first = next(iter(lengths))
        raise ConfigurationError(
            f"{robot.name}: the {cls.name!r} cable model needs one free span per cable (2 "
            f"route frames, anchor and attachment); cable {first!r} runs through "
            f"{lengths[first]} frames (valid models for routed cables: "
            f"{', '.join(sorted(k for k, c in CABLE_MODELS.items() if c.multi_span))})"
        )


def _check_inputs(
    robot: CableRobot, q: ArrayLike, v: ArrayLike, a: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray]:
    qs, _ = robot.check_configuration(q)
    n = len(qs)
    nv = robot.nv
    if (
        n == 1
        and type(v) is np.ndarray
        and type(a) is np.ndarray
        and v.shape == a.shape == (nv,)
        and v.dtype == a.dtype == np.float64
        and math.isfinite(v @ v + a @ a)  # (overflow to inf takes the thorough path)
    ):
        return qs, v.reshape(1, nv), a.reshape(1, nv)  # one pose, as a control loop passes it
    out = []
    for x, what in ((v, "v"), (a, "a")):
        if np.ndim(x) == 0:  # a scalar (0 at rest) for every joint and sample
            x = np.full(robot.nv, x, dtype=float) if isinstance(x, (int, float)) else x
        arr, _ = robot.check_velocity(x, what)
        if len(arr) == 1 and n != 1:
            arr = np.broadcast_to(arr, (n, robot.nv))
        if len(arr) != n:
            raise ConfigurationError(
                f"{robot.name}: q, v and a must have the same number of samples (or v, a one); "
                f"q has {n} and {what} {len(arr)}"
            )
        out.append(arr)
    return qs, out[0], out[1]


def _loop_vector(x: object, nv: int) -> FloatArray | None:
    """``x`` as an ``(nv,)`` float array if it is one (or the number 0: at rest), else None."""
    if type(x) is np.ndarray:
        return x if x.shape == (nv,) and x.dtype == np.float64 else None
    if type(x) in (int, float) and x == 0:
        return np.full(nv, x, dtype=float)  # as _check_inputs expands it (-0.0 included)
    return None


def _loop_inputs(
    robot: CableRobot, q: ArrayLike, v: ArrayLike, a: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray] | None:
    """q, v, a of one pose as a control loop passes them (finite float arrays), else None.

    q is only screened here (a float ``(nq,)`` array); ``platform_pose``
    validates it. None sends the call to :func:`_check_inputs`, whose errors
    are the ones raised.
    """
    if not (type(q) is np.ndarray and q.ndim == 1 and q.dtype == np.float64):
        return None
    nv = robot.nv
    vel, acc = _loop_vector(v, nv), _loop_vector(a, nv)
    if vel is None or acc is None or not math.isfinite(vel.dot(vel) + acc.dot(acc)):
        return None  # (overflow to inf takes the thorough path too)
    return q, vel, acc


def _bounds(
    robot: CableRobot, bounds: tuple[ArrayLike, ArrayLike] | None
) -> tuple[FloatArray, FloatArray]:
    """The tension bounds ``(m,)`` [N]: the spec's for None (no check needed), else validated."""
    return robot.tension_bounds if bounds is None else validate.tension_bounds(robot, bounds)


def _rnea(robot: CableRobot, qs: FloatArray, vs: FloatArray, acc: FloatArray) -> FloatArray:
    model, data = robot.model, robot.data
    out = np.empty((len(qs), robot.nv))
    for k in range(len(qs)):
        out[k] = pin.rnea(model, data, qs[k], vs[k], acc[k])
    return out


def _start_parameters(
    start: InverseDynamicsResult | ArrayLike | None, n: int, m: int
) -> FloatArray | None:
    if start is None:
        return None
    p = start.parameters if isinstance(start, InverseDynamicsResult) else start
    try:
        arr = np.broadcast_to(np.asarray(p, dtype=float), (n, m))
    except (TypeError, ValueError):
        raise ConfigurationError(
            f"start must be an InverseDynamicsResult or parameters of shape ({m},) or ({n}, {m}); "
            f"got shape {np.shape(p)}"
        ) from None
    return np.array(arr)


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
    tol = validate.tolerance("tol", tol)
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
    if n <= CHUNK:
        return _solve(robot, model, qs, vs, acc, lo, hi, p_start, tol, max_iterations)
    # in chunks: the memory of a large grid stays that of one chunk (every
    # sample is solved on its own, so the answers do not depend on the split)
    parts = [
        _solve(
            robot,
            model,
            qs[i : i + CHUNK],
            vs[i : i + CHUNK],
            acc[i : i + CHUNK],
            lo,
            hi,
            None if p_start is None else p_start[i : i + CHUNK],
            tol,
            max_iterations,
        )  # fmt: skip
        for i in range(0, n, CHUNK)
    ]
    arrays = {
        f: np.concatenate([getattr(part, f) for part in parts])
        for f in InverseDynamicsResult._fields
        if f not in ("reason", "model")
    }
    return parts[0]._replace(reason=[r for part in parts for r in part.reason], **arrays)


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


def _solve_model(
    robot: CableRobot,
    model: CableModel,
    cables: CableForces,
    tau: FloatArray,
    scale: FloatArray,
    t_lin: FloatArray,
    t_first: FloatArray,
    ok_lin: BoolArray,
    why_lin: dict[int, str],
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
        extra: dict[int, str] = {}
        inside = _bound_check(robot, out.tensions, out.anchor_tensions, lo, hi, out.feasible, extra)
        reason = [extra.get(k, why) for k, why in enumerate(out.reason)]
        return out._replace(feasible=out.feasible & inside, reason=reason)
    if m == robot.nv:
        return _newton(
            robot, model, cables, tau, scale, t_lin, t_first, p_start, lo, hi, tol, max_iterations
        )
    return _sequential_qp(
        robot, model, cables, tau, scale, t_lin, p_start, lo, hi, tol, max_iterations
    )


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
    """One pose of a square platform robot on plain arrays, as a control loop calls it.

    The same mathematics as the batched path with a fraction of its overhead
    (results agree to rounding, ~1e-13 relative); ``pose`` is
    ``robot.platform_pose(q)``. Returns None, handing the pose to the batched
    path, whenever anything is out of the ordinary (a bound violated, a
    singular pose, an invalid cable state, no convergence), so that the
    reasons come from one place. The scalar checks run on Python floats and
    the cable model is evaluated at fixed end points (``model.at``): for a
    handful of cables numpy's per-call overhead is most of the cost.
    """
    A, B, lever, jt = pose
    tau = pin.rnea(robot.model, robot.data, q, v, a)
    m = len(A)
    d = A - B
    length = np.sqrt(np.einsum("mk,mk->m", d, d))
    norm = math.sqrt(float(tau.dot(tau))) or 1.0
    los, his = lo.tolist(), hi.tolist()
    if model.linear:  # forces t u: the linear solve is the answer
        unit = _STRAIGHT.state(A, B, 1.0)
        u = unit.force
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
        state = model.scaled(unit, t)
        tension, anchor_tension = state.tension, state.anchor_tension
        if not all(
            low <= x <= high and low <= y <= high
            for x, y, low, high in zip(tension.tolist(), anchor_tension.tolist(), los, his)
        ):
            return None
        horizontal, lengths, unstretched = state.horizontal, state.length, state.unstretched
        p = t_first = t
        iterations = 0
        wrench = Wc.dot(t)
    else:
        # S6 maps the forces at the attachments, side by side (3 m,), to the
        # platform wrench [sum F_i; sum lever_i x F_i]; G to generalized forces
        S = np.empty((6, m, 3))
        S[:3] = _EYE
        S[3:] = cross_matrices(lever).transpose(1, 0, 2)  # [lever_i]x per cable
        S6 = S.reshape(6, 3 * m)
        G = jt.dot(S6)
        G3 = G.reshape(-1, m, 3)
        Wg = np.einsum("vmk,mk->vm", G3, d) / length  # straight cables: unit forces along d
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
        p = None
        if start is not None and start.parameters.shape == (1, m):
            # the previous solution shifted by the change of the first-order
            # tensions: what is left of the sag correction changes little
            guess = start.parameters[0] + (t_first - start.first_order_parameters[0])
            if all(x > f for x, f in zip(guess.tolist(), floors)):  # False for NaN
                p = guess
        if p is None:
            floor2 = np.array(floors)
            p = np.maximum(t_first, lo)
            p = np.maximum(p, np.maximum(1.25 * floor2, 1e-3 * max(float(np.abs(p).max()), 1.0)))
        cap = 1e4 * (norm + max(map(abs, t.tolist())))  # t is finite here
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
            force = ends.force
            r = G.dot(force.ravel()) - tau
            err = math.sqrt(float(r.dot(r)))
            if err <= tol * norm:
                break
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
        tension, anchor_tension = ends.tension, ends.anchor_tension
        if not all(
            low <= x <= high and low <= y <= high
            for x, y, low, high in zip(tension.tolist(), anchor_tension.tolist(), los, his)
        ):
            return None
        horizontal, lengths, unstretched = ends.horizontal, ends.length, ends.unstretched
        wrench = S6.dot(force.ravel())
    return InverseDynamicsResult(
        tensions=tension[None],
        anchor_tensions=anchor_tension[None],
        horizontal=horizontal[None],
        lengths=lengths[None],
        unstretched=unstretched[None],
        feasible=np.array([True]),
        reason=[""],
        residual=np.array([err / norm]),
        iterations=np.array([iterations]),
        wrench=tau[None],
        model=model.name,
        parameters=np.array(p, dtype=float)[None],
        platform_wrench=wrench[None],
        straight_tensions=t[None],
        first_order_parameters=t_first[None],
    )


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
) -> tuple[FloatArray, BoolArray, dict[int, str]]:
    """Straight-cable tensions: one solve (m = nv) or the bounded QP (m > nv).

    Returns the tensions ``(n, m)`` (NaN where no tensions balance tau),
    which samples are feasible, and the reasons of the others.
    """
    n, nv, m = Wg.shape
    reasons: dict[int, str] = {}
    good = valid.all(axis=1) if valid.ndim == 2 else np.ones(n, dtype=bool)
    for k in np.flatnonzero(~good):
        reasons[int(k)] = _degenerate_reason(robot, valid[k])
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
                reasons[int(k)] = _singular_reason(robot)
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
            reasons[int(idx[j])] = qp.reason[j]
            if not np.isfinite(qp.residual[j]) or qp.residual[j] > LINEAR_TOL:
                t[idx[j]] = np.nan
    return t, feasible, reasons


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
    reasons: dict[int, str],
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
            reasons[int(k)] = _bound_reason(robot, t_attach[k], t_anchor[k], lo, hi)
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


def _finish(
    robot: CableRobot,
    model: CableModel,
    cables: CableForces,
    tau: FloatArray,
    scale: FloatArray,
    p: FloatArray,
    feasible: BoolArray,
    reasons: dict[int, str],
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
    reason = [""] * len(p)
    for k, why in reasons.items():
        reason[k] = why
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
    )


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
    reasons: dict[int, str] = {}
    failed: BoolArray = np.asarray(~np.isfinite(p).all(axis=1))
    for k in np.flatnonzero(failed):
        reasons[int(k)] = _degenerate_reason(robot, np.isfinite(p[k]))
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
            reasons[int(k)] = _stall_reason(
                robot, p[k], floor[k], t_lin[k], "an invalid cable state"
            )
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
                reasons[int(k)] = _singular_reason(robot)
            active[idx[singular]] = False
            idx, step = idx[~singular], step[~singular]
        new, slack = _damped(p[idx], step, floor[idx], cap[idx])
        p[idx] = new
        iterations[idx] += 1
        if slack.any():
            for k in idx[slack]:
                reasons[int(k)] = _stall_reason(robot, p[k], floor[k], t_lin[k], "")
            active[idx[slack]] = False
    for k in np.flatnonzero(~converged):
        if int(k) not in reasons:
            reasons[int(k)] = (
                f"no equilibrium found after {iterations[k]} Newton iterations; "
                + _stall_reason(robot, p[k], floor[k], t_lin[k], "")
            )
    return _converged_result(
        robot, model, cables, tau, scale, p, converged, reasons, iterations, lo, hi, final.get()
    )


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


def _converged_result(
    robot: CableRobot,
    model: CableModel,
    cables: CableForces,
    tau: FloatArray,
    scale: FloatArray,
    p: FloatArray,
    converged: BoolArray,
    reasons: dict[int, str],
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
    extra: dict[int, str] = {}
    inside = _bound_check(robot, out.tensions, out.anchor_tensions, lo, hi, out.feasible, extra)
    reason = list(out.reason)
    for k, why in extra.items():
        reason[k] = why
    return out._replace(feasible=out.feasible & inside, reason=reason)


def _sequential_qp(
    robot: CableRobot,
    model: CableModel,
    cables: CableForces,
    tau: FloatArray,
    scale: FloatArray,
    t_lin: FloatArray,
    p_start: FloatArray | None,
    lo: FloatArray,
    hi: FloatArray,
    tol: float,
    max_iterations: int,
) -> InverseDynamicsResult:
    """Redundant robot: the globalised SQP of :mod:`cablekit.control.redundant_sqp`.

    Minimises the attachment-end tensions sum T_B^2 subject to the
    equilibrium and the bounds at both ends, started from the straight-line
    distribution (or ``p_start``); a sample is infeasible with a reason that
    blames a bound only when the infeasibility is proven.
    """
    p, _ = _initial(model, cables, t_lin, p_start, lo)
    out = solve_redundant(
        model, cables, tau, scale, p, lo, hi, robot.cable_names, tol, max_iterations
    )
    return _converged_result(
        robot, model, cables, tau, scale, out.parameters, out.solved, out.reasons,
        out.iterations, lo, hi,
    )  # fmt: skip
