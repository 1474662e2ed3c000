"""Inverse dynamics of cable robots: cable tensions that produce a motion.

The generalized forces come from Pinocchio, tau = M(q) a + C(q, v) v + g(q)
(``rnea``); the cables must supply tau = sum_i J_Bi^T F_i + J_Ai^T F_Ai with
F_i the force of cable i on its attachment B_i, F_Ai the force on its anchor
A_i and J the frames' point Jacobians (LOCAL_WORLD_ALIGNED, linear rows).
Each cable model has one parameter per cable p_i (a tension for a straight
cable, the horizontal tension H for a catenary), so the equilibrium is
r(p) = sum_i J^T F_i(p_i) - tau = 0, with dr/dp_i = J_Bi^T dF_i/dp_i + ...:

- straight: r is linear; one solve for a square robot (m = nv), a bounded
  minimum-norm QP (:class:`~cablekit.control.tension_distribution.TensionDistributor`)
  for a redundant one;
- catenary: Newton on r(H) with the analytic Jacobian, started from the
  straight-line solution; sequential QPs for redundant robots, minimising
  the attachment-end tensions with H >= t_min and the anchor-end tension
  <= t_max (DESIGN.md section 7). Converged when ||r|| <= tol ||tau||.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from cablekit.control.tension_distribution import TensionDistributor
from cablekit.errors import CableModelError, ConfigurationError
from cablekit.kinematics.cables import CableModel, Catenary, Straight
from cablekit.robots.robot import CableRobot

__all__ = ["CableModelKind", "InverseDynamicsResult", "inverse_dynamics"]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Default relative equilibrium tolerance of the catenary solve [-].
CATENARY_TOL = 1e-10


class CableModelKind(str, enum.Enum):
    """The cable models ``inverse_dynamics`` knows by name."""

    STRAIGHT = "straight"
    CATENARY = "catenary"


class InverseDynamicsResult(NamedTuple):
    """Cable tensions along a trajectory (leading axis n = samples, m = cables).

    Attributes:
        tensions: ``(n, m)`` tension at the platform attachment [N].
        anchor_tensions: ``(n, m)`` tension at the anchor (winch) end [N].
        horizontal: ``(n, m)`` horizontal component H of the tension [N].
        lengths: ``(n, m)`` cable arc lengths (stretched) [m].
        unstretched: ``(n, m)`` unstretched lengths L0 [m] (= lengths if inextensible).
        feasible: ``(n,)`` True where the tensions are within the bounds and
            balance the dynamics to the tolerance.
        reason: Per sample, ``""`` when feasible, else why (the cable, its value
            and the violated bound, or the solver's failure).
        residual: ``(n,)`` ||sum J^T F - tau|| / ||tau|| [-].
        iterations: ``(n,)`` Newton / sequential-QP iterations (0 for straight).
        wrench: ``(n, nv)`` generalized forces tau = M a + C v + g [N, N m].
        model: Name of the cable model used.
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


def _cable_model(robot: CableRobot, cable_model: str | CableModelKind | CableModel) -> CableModel:
    if isinstance(cable_model, CableModel):
        return cable_model
    valid = [k.value for k in CableModelKind]
    name = cable_model.value if isinstance(cable_model, CableModelKind) else cable_model
    if name == CableModelKind.STRAIGHT.value:
        return Straight()
    if name == CableModelKind.CATENARY.value:
        return Catenary(
            [c.unit_weight for c in robot.cables],
            [c.ea for c in robot.cables],
            names=robot.cable_names,
        )
    raise CableModelError(str(name), valid)


def _bounds(
    robot: CableRobot, tension_bounds: tuple[ArrayLike, ArrayLike] | None
) -> tuple[FloatArray, FloatArray]:
    if tension_bounds is None:
        return robot.tension_bounds
    m = robot.num_cables
    lo = np.broadcast_to(np.asarray(tension_bounds[0], dtype=float), (m,)).copy()
    hi = np.broadcast_to(np.asarray(tension_bounds[1], dtype=float), (m,)).copy()
    return lo, hi


class _Geometry(NamedTuple):
    anchor: FloatArray  # (n, m, 3)
    attach: FloatArray  # (n, m, 3)
    j_anchor: FloatArray  # (n, m, 3, nv)
    j_attach: FloatArray  # (n, m, 3, nv)


def _geometry(robot: CableRobot, qs: FloatArray) -> _Geometry:
    """End points and their point Jacobians (LOCAL_WORLD_ALIGNED) of each cable's span."""
    for c in robot.cables:
        if len(c.route) != 2:
            raise ConfigurationError(
                f"{robot.name}: cable {c.name!r} runs through {len(c.route)} frames; the "
                "catenary and per-span models need one free span (2 route frames, anchor and "
                "attachment)"
            )
    ids_a = [robot.frame_id(c.route[0]) for c in robot.cables]
    ids_b = [robot.frame_id(c.route[-1]) for c in robot.cables]
    n, m, nv = len(qs), robot.num_cables, robot.nv
    A, B = np.empty((n, m, 3)), np.empty((n, m, 3))
    JA, JB = np.empty((n, m, 3, nv)), np.empty((n, m, 3, nv))
    model, data = robot.model, robot.data
    for k, q in enumerate(qs):
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        for i, (fa, fb) in enumerate(zip(ids_a, ids_b)):
            A[k, i] = data.oMf[fa].translation
            B[k, i] = data.oMf[fb].translation
            JA[k, i] = pin.getFrameJacobian(model, data, fa, pin.LOCAL_WORLD_ALIGNED)[:3]
            JB[k, i] = pin.getFrameJacobian(model, data, fb, pin.LOCAL_WORLD_ALIGNED)[:3]
    return _Geometry(A, B, JA, JB)


def _generalized(geo: _Geometry, force: FloatArray, anchor_force: FloatArray) -> FloatArray:
    """sum_i J_Bi^T F_i + J_Ai^T F_Ai for per-cable forces ``(n, m, 3)``: ``(n, nv)``."""
    return np.einsum("nmkv,nmk->nv", geo.j_attach, force) + np.einsum(
        "nmkv,nmk->nv", geo.j_anchor, anchor_force
    )


def _wrench_matrix(geo: _Geometry, dforce: FloatArray, danchor: FloatArray) -> FloatArray:
    """d(generalized cable forces)/d parameters: ``(n, nv, m)``."""
    return np.einsum("nmkv,nmk->nvm", geo.j_attach, dforce) + np.einsum(
        "nmkv,nmk->nvm", geo.j_anchor, danchor
    )


def inverse_dynamics(
    robot: CableRobot,
    q: ArrayLike,
    v: ArrayLike,
    a: ArrayLike,
    cable_model: str | CableModelKind | CableModel = "straight",
    tension_bounds: tuple[ArrayLike, ArrayLike] | None = None,
    *,
    tol: float = CATENARY_TOL,
    max_iterations: int = 50,
) -> InverseDynamicsResult:
    """Cable tensions that make the robot follow (q, v, a).

    Args:
        robot: The cable robot.
        q: Configurations ``(nq,)`` or ``(n, nq)`` [m, rad].
        v: Velocities ``(nv,)`` or ``(n, nv)`` [m/s, rad/s].
        a: Accelerations ``(nv,)`` or ``(n, nv)`` [m/s^2, rad/s^2].
        cable_model: ``"straight"``, ``"catenary"`` (from the spec's unit
            weight and EA), a :class:`CableModelKind` or a
            :class:`~cablekit.kinematics.cables.CableModel` instance.
        tension_bounds: ``(t_min, t_max)`` [N], scalars or ``(m,)``; ``None``
            uses the spec's bounds. For the catenary, t_min bounds H and
            t_max the anchor-end tension.
        tol: Relative equilibrium tolerance of the catenary solve [-].
        max_iterations: Newton / sequential-QP iterations per sample.

    Returns:
        An :class:`InverseDynamicsResult` (leading axis n = 1 for one pose).

    Raises:
        ConfigurationError: q, v or a of the wrong shape or with NaN/inf.
        CableModelError: An unknown cable model name (lists the valid ones).
        TensionBoundsError: Bounds with t_min > t_max.
        CatenaryError: A catenary with impossible input (e.g. a vertical cable).
    """
    model = _cable_model(robot, cable_model)
    qs, _ = robot.check_configuration(q)
    vs, _ = robot.check_velocity(v)
    acc, _ = robot.check_velocity(a, "a")
    if not (len(qs) == len(vs) == len(acc)):
        raise ConfigurationError(
            f"{robot.name}: q, v and a must have the same number of samples; got "
            f"{len(qs)}, {len(vs)} and {len(acc)}"
        )
    lo, hi = _bounds(robot, tension_bounds)
    distributor = TensionDistributor(robot.num_cables, lo, hi, cable_names=robot.cable_names)
    tau = robot.rnea(qs, vs, acc)
    geo = _geometry(robot, qs)
    scale = np.linalg.norm(tau, axis=1)
    scale = np.where(scale > 0, scale, 1.0)

    # straight-line solution: linear in the tensions
    straight = Straight()
    st = straight.state(geo.anchor, geo.attach, np.ones(qs.shape[0:1] + (robot.num_cables,)))
    W = _wrench_matrix(geo, st.dforce, st.danchor_force)
    sol = distributor.solve(W, tau)
    if isinstance(model, Straight):
        final = straight.state(geo.anchor, geo.attach, sol.tensions)
        res = _generalized(geo, final.force, final.anchor_force) - tau
        return InverseDynamicsResult(
            tensions=final.tension,
            anchor_tensions=final.anchor_tension,
            horizontal=final.horizontal,
            lengths=final.length,
            unstretched=final.unstretched,
            feasible=sol.feasible,
            reason=list(sol.reason),
            residual=np.linalg.norm(res, axis=1) / scale,
            iterations=np.zeros(len(qs), dtype=int),
            wrench=tau,
            model=model.name,
        )
    square = robot.num_cables == robot.nv
    if square:
        return _newton(robot, model, geo, tau, sol.tensions, lo, hi, tol, max_iterations)
    return _sequential_qp(
        robot, model, geo, tau, sol.tensions, distributor, lo, hi, tol, max_iterations
    )


def _start(model: CableModel, geo: _Geometry, tensions: FloatArray) -> FloatArray:
    """Model parameters from straight-line tensions (positive, so the catenary exists)."""
    p = model.parameter_from_tension(geo.anchor, geo.attach, tensions)
    floor = 1e-3 * np.maximum(np.abs(p).mean(axis=1, keepdims=True), 1.0)
    return np.maximum(p, floor)


def _limits(
    model: CableModel, geo: _Geometry, p: FloatArray, scale: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Per-sample parameter floor ``(n, m)`` (a catenary exists above it) and cap ``(n,)``."""
    floor = model.minimum_parameter(geo.anchor, geo.attach)
    cap = 1e4 * (scale + np.abs(p).max(axis=1))
    return floor, cap


def _damped(
    p: FloatArray, step: FloatArray, floor: FloatArray, cap: FloatArray
) -> tuple[FloatArray, BoolArray]:
    """Damped step ``p + alpha step`` (alpha <= 1) that keeps p above the floor.

    A step that would cross the floor is shortened so the parameter moves at
    most 90 % of the way down to the floor. A sample stops (flag True) when a
    parameter falls below twice the floor (the cable goes slack: for a
    catenary w l / 2H > 150) or passes ``cap``.
    """
    room = p - floor
    ratio = np.where(step < 0, 0.9 * room / np.where(step < 0, -step, 1.0), np.inf)
    alpha = np.minimum(1.0, ratio.min(axis=1))
    new = p + alpha[:, None] * step
    slack = (new < 2.0 * floor).any(axis=1)
    diverged = ~(np.abs(new).max(axis=1) <= cap)
    return new, slack | diverged


def _divergence(
    names: Sequence[str], p: FloatArray, floor: FloatArray, t_straight: FloatArray
) -> str:
    """Name the cable that made a solve fail (negative straight-line tension, else slack)."""
    k = int(np.argmin(t_straight))
    if t_straight[k] < 0:
        return (
            f"cable {names[k]!r} goes slack (the straight-line model needs {t_straight[k]:.6g} N "
            "there, and the catenary solve found no equilibrium with every cable taut): "
            "outside the wrench-feasible workspace"
        )
    i = int(np.argmin(p / np.maximum(floor, 1e-300)))
    if p[i] < 2.0 * floor[i]:
        return (
            f"cable {names[i]!r} goes slack (its parameter is driven down to {p[i]:.6g} N): no "
            "equilibrium with every cable taut (outside the wrench-feasible workspace)"
        )
    j = int(np.argmax(p))
    return (
        f"cable {names[j]!r} needs an unbounded tension ({p[j]:.6g} N and growing): no "
        "equilibrium with every cable taut (outside the wrench-feasible workspace)"
    )


def _bound_reason(
    names: Sequence[str],
    horizontal: FloatArray,
    anchor: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
) -> str:
    """Reason for the worst bound violation of one sample ("" if none)."""
    tol_lo = 1e-9 * np.maximum(1.0, np.abs(lo))
    tol_hi = 1e-9 * np.maximum(1.0, np.abs(np.nan_to_num(hi, posinf=0.0)))
    below = lo - tol_lo - horizontal
    above = anchor - hi - tol_hi
    if below.max() <= 0 and above.max() <= 0:
        return ""
    if below.max() >= above.max():
        i = int(np.argmax(below))
        return (
            f"cable {names[i]!r}: horizontal tension {horizontal[i]:.6g} N, below its minimum "
            f"{lo[i]:.6g} N (outside the wrench-feasible workspace)"
        )
    i = int(np.argmax(above))
    return (
        f"cable {names[i]!r}: anchor tension {anchor[i]:.6g} N, above its maximum "
        f"{hi[i]:.6g} N (outside the wrench-feasible workspace)"
    )


def _result(
    robot: CableRobot,
    model: CableModel,
    geo: _Geometry,
    tau: FloatArray,
    p: FloatArray,
    converged: BoolArray,
    reasons: list[str],
    iterations: NDArray[np.int_],
    lo: FloatArray,
    hi: FloatArray,
) -> InverseDynamicsResult:
    state = model.state(geo.anchor, geo.attach, p)
    res = _generalized(geo, state.force, state.anchor_force) - tau
    scale = np.linalg.norm(tau, axis=1)
    residual = np.linalg.norm(res, axis=1) / np.where(scale > 0, scale, 1.0)
    feasible = converged.copy()
    # a failed solve has no meaningful tensions: NaN, never a plausible-looking number
    failed = ~converged[:, None]
    state = state._replace(
        **{
            f: np.where(failed, np.nan, getattr(state, f))
            for f in ("tension", "anchor_tension", "horizontal", "length", "unstretched")
        }
    )
    for k in range(len(p)):
        if not feasible[k]:
            continue
        why = _bound_reason(robot.cable_names, state.horizontal[k], state.anchor_tension[k], lo, hi)
        if why:
            feasible[k] = False
            reasons[k] = why
    return InverseDynamicsResult(
        tensions=state.tension,
        anchor_tensions=state.anchor_tension,
        horizontal=state.horizontal,
        lengths=state.length,
        unstretched=state.unstretched,
        feasible=feasible,
        reason=reasons,
        residual=residual,
        iterations=iterations,
        wrench=tau,
        model=model.name,
    )


def _take_step(
    robot: CableRobot,
    p: FloatArray,
    idx: NDArray[np.int_],
    start: FloatArray,
    step: FloatArray,
    floor: FloatArray,
    cap: FloatArray,
    t_straight: FloatArray,
    reasons: list[str],
    active: BoolArray,
) -> None:
    """Damped step from ``start`` for samples ``idx`` into ``p``, in place.

    A sample whose step cannot keep its unknowns within (floor, cap) stops:
    it leaves ``active`` with the reason :func:`_divergence` gives (slack or divergence).
    """
    p[idx], stop = _damped(start, step, floor[idx], cap[idx])
    for k in idx[stop].tolist():
        reasons[k] = _divergence(robot.cable_names, p[k], floor[k], t_straight[k])
    active[idx[stop]] = False


def _newton(
    robot: CableRobot,
    model: CableModel,
    geo: _Geometry,
    tau: FloatArray,
    t_straight: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    tol: float,
    max_iterations: int,
) -> InverseDynamicsResult:
    """Square robot: Newton on r(p) = 0, all samples at once (damped to keep p > 0)."""
    n = len(tau)
    p = _start(model, geo, t_straight)
    scale = np.maximum(np.linalg.norm(tau, axis=1), 1e-300)
    floor, cap = _limits(model, geo, p, scale)
    active = np.ones(n, dtype=bool)
    converged = np.zeros(n, dtype=bool)
    iterations = np.zeros(n, dtype=int)
    reasons = [""] * n
    for _ in range(max_iterations + 1):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        sub = _Geometry(*(x[idx] for x in geo))
        state = model.state(sub.anchor, sub.attach, p[idx])
        r = _generalized(sub, state.force, state.anchor_force) - tau[idx]
        done = np.linalg.norm(r, axis=1) <= tol * scale[idx]
        converged[idx[done]] = True
        active[idx[done]] = False
        go = ~done & (iterations[idx] < max_iterations)
        active[idx[~done & ~go]] = False
        if not go.any():
            break
        idx, r = idx[go], r[go]
        J = _wrench_matrix(
            _Geometry(*(x[idx] for x in geo)),
            state.dforce[go],
            state.danchor_force[go],
        )
        cond = np.linalg.cond(J)
        singular = ~(cond < 1e14)
        for k in idx[singular]:
            reasons[int(k)] = "the cable wrench matrix is singular at this pose; " + _divergence(
                robot.cable_names, p[k], floor[k], t_straight[k]
            )
        active[idx[singular]] = False
        idx, r, J = idx[~singular], r[~singular], J[~singular]
        step = -np.linalg.solve(J, r[..., None])[..., 0]
        _take_step(robot, p, idx, p[idx], step, floor, cap, t_straight, reasons, active)
        iterations[idx] += 1
    for k in np.flatnonzero(~converged):
        if not reasons[k]:
            reasons[k] = (
                f"no equilibrium found after {iterations[k]} Newton iterations; "
                + _divergence(robot.cable_names, p[k], floor[k], t_straight[k])
            )
    return _result(robot, model, geo, tau, p, converged, reasons, iterations, lo, hi)


def _sequential_qp(
    robot: CableRobot,
    model: CableModel,
    geo: _Geometry,
    tau: FloatArray,
    t_straight: FloatArray,
    distributor: TensionDistributor,
    lo: FloatArray,
    hi: FloatArray,
    tol: float,
    max_iterations: int,
) -> InverseDynamicsResult:
    """Redundant robot: sequential QPs in y = linearised attachment tensions.

    At iterate p the QP is min ||y||^2 s.t. W (y - T_B)/g = -r, with
    y = T_B + g dp, g = dT_B/dp, and the bounds p + dp >= t_min,
    T_A + g_A dp <= t_max mapped to bounds on y.
    """
    n = len(tau)
    p = _start(model, geo, np.maximum(t_straight, lo))
    scale = np.maximum(np.linalg.norm(tau, axis=1), 1e-300)
    floor, cap = _limits(model, geo, p, scale)
    active = np.ones(n, dtype=bool)
    converged = np.zeros(n, dtype=bool)
    iterations = np.zeros(n, dtype=int)
    reasons = [""] * n
    last_step = np.full(n, np.inf)
    for _ in range(max_iterations + 1):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        sub = _Geometry(*(x[idx] for x in geo))
        state = model.state(sub.anchor, sub.attach, p[idx])
        r = _generalized(sub, state.force, state.anchor_force) - tau[idx]
        small = last_step[idx] <= 1e-12 * np.linalg.norm(p[idx], axis=1)
        done = (np.linalg.norm(r, axis=1) <= tol * scale[idx]) & small
        converged[idx[done]] = True
        active[idx[done]] = False
        go = ~done & (iterations[idx] < max_iterations)
        active[idx[~done & ~go]] = False
        if not go.any():
            break
        idx, r = idx[go], r[go]
        J = _wrench_matrix(
            _Geometry(*(x[idx] for x in geo)), state.dforce[go], state.danchor_force[go]
        )
        T, g = state.tension[go], state.dtension[go]
        TA, gA = state.anchor_tension[go], state.danchor_tension[go]
        pk = p[idx]
        Wy = J / g[:, None, :]
        wy = -r + np.einsum("nkm,nm->nk", Wy, T)
        y_lo = T + g * (lo - pk)
        y_hi = T + g * (hi - TA) / gA
        y_hi = np.maximum(y_hi, y_lo)
        sol = distributor.solve(Wy, wy, bounds=(y_lo, y_hi))
        bad = ~sol.feasible
        for j in np.flatnonzero(bad):
            reasons[int(idx[j])] = (
                f"sequential QP {iterations[idx[j]] + 1} (in linearised attachment tensions, "
                f"bounds from H >= t_min and anchor tension <= t_max): {sol.reason[j]}"
            )
        active[idx[bad]] = False
        ok = ~bad
        step = (sol.tensions[ok] - T[ok]) / g[ok]
        pk, io = pk[ok], idx[ok]
        _take_step(robot, p, io, pk, step, floor, cap, t_straight, reasons, active)
        last_step[io] = np.linalg.norm(p[io] - pk, axis=1)
        iterations[io] += 1
    for k in np.flatnonzero(~converged):
        if not reasons[k]:
            reasons[k] = (
                f"sequential QPs did not converge in {iterations[k]} iterations "
                f"(last step {last_step[k]:.3g} N)"
            )
    return _result(robot, model, geo, tau, p, converged, reasons, iterations, lo, hi)
