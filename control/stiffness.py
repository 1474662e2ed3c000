"""Joint and Cartesian stiffness of a cable-driven serial arm (seed 002 eq. 43, corrected).

Static model. At configuration q with cable tensions t (each cable pulls to
shorten its path, so its generalized force is ``-J_l^T t``), gravity (the
generalized force ``-g(q)``, with g Pinocchio's generalized gravity) and an
external wrench F on the tool (generalized force ``J_p^T F``), the arm is in
equilibrium when the residual

    r(q) = J_l(q)^T t(q) + g(q) - J_p(q)^T F

vanishes. With the motors held, each cable is a spring, ``dt_i/dl_i = k_i``
with ``k_i = EA / (l_drive + l_i(q))``. The joint stiffness is the Jacobian of
that residual (minus the derivative of the generalized force)::

    K_theta = dr/dq = d(J_l^T t)/dq |_t + J_l^T K_c J_l + dg/dq - d(J_p^T F)/dq |_F

Every term is exact: ``dg/dq`` from Pinocchio's
``computeGeneralizedGravityDerivatives``; the cable and wrench terms from the
kinematic Hessian of points of a chain of one-degree-of-freedom joints. For a
point p with world-aligned linear and angular Jacobian columns ``v_j``,
``w_j``, ``d v_j / d q_k = w_min(j,k) x v_max(j,k)`` (the classic Hessian of a
kinematic tree, where the lower index is the ancestor); for a cable segment
from a to b with ``u = (p_b - p_a)/l``,
``d^2 l/dq^2 = dJ^T (I - u u^T) dJ / l + sum_k u_k d^2(p_b - p_a)_k/dq^2``.

The compliance of the tool is ``C = J_p K_theta^-1 J_p^T`` (always defined);
``k_z = 1 / C[2, 2]`` is what a hanging weight measures. Where the arm cannot
move (the straight arm cannot translate along its axis or roll), C has zero
rows: those are reported as ``rigid_directions`` with infinite stiffness, and
``translational`` is None with ``trace_Kt = inf``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from cablekit.control.tension_distribution import TensionDistributor, TensionResult
from cablekit.errors import StiffnessError
from cablekit.kinematics.ik import check_joint_limits
from cablekit.robots import CableRobot

__all__ = [
    "SEED_TENSION",
    "Stiffness",
    "balancing_tensions",
    "cable_axial_stiffness",
    "joint_stiffness",
    "point_hessians",
    "seed_tensions",
    "static_residual",
    "stiffness",
]

FloatArray = NDArray[np.float64]

#: Uniform cable tension of the seed's stiffness study [N].
SEED_TENSION = 20.0
#: Singular values of C below this fraction of the largest count as rigid [-].
RIGID_RCOND = 1e-9
#: Condition number of C[:3, :3] above which K_t is not reported [-].
MAX_TRANSLATIONAL_CONDITION = 1e9


class Stiffness(NamedTuple):
    """Stiffness of the arm at one configuration.

    Attributes:
        joint: Joint stiffness K_theta ``(nv, nv)`` [N m/rad].
        compliance: Tool compliance C = J_p K_theta^-1 J_p^T ``(6, 6)``, linear
            rows first, world-aligned axes at the tool origin [m/N, rad/(N m)].
        k_z: Vertical stiffness 1/C[2, 2] [N/m] (inf where the tool cannot move
            vertically).
        translational: K_t = inv(C[:3, :3]) ``(3, 3)`` [N/m], or None where the
            tool cannot translate in some direction.
        trace_Kt: tr K_t [N/m]; inf where ``translational`` is None.
        rigid_directions: ``(r, 6)`` unit twist directions in which the tool
            cannot move (infinite stiffness); ``(0, 6)`` when there are none.
        tensions: The cable tensions used ``(m,)`` [N].
    """

    joint: FloatArray
    compliance: FloatArray
    k_z: float
    translational: FloatArray | None
    trace_Kt: float
    rigid_directions: FloatArray
    tensions: FloatArray


class _Geometry(NamedTuple):
    """Cable and tool geometry with first and second derivatives at one q."""

    lengths: FloatArray  # (m,) [m]
    jacobian: FloatArray  # (m, nv) [m/rad]
    cable_hessian: FloatArray  # (m, nv, nv): d^2 l_i / dq^2 [m/rad^2]
    tool_jacobian: FloatArray  # (6, nv)
    tool_hessian: FloatArray  # (3, nv, nv): d^2 p_tool / dq^2
    tool_angular_derivative: FloatArray  # (3, nv, nv): d w_j / d q_k


def point_hessians(jv: FloatArray, jw: FloatArray) -> FloatArray:
    """Second derivatives of points of a chain of 1-DOF joints.

    Args:
        jv: Linear point Jacobians ``(F, 3, nv)``, world-aligned [m/rad].
        jw: Angular Jacobians of the bodies carrying the points ``(F, 3, nv)``.

    Returns:
        ``(F, 3, nv, nv)`` with ``[f, :, j, k] = d^2 p_f / dq_j dq_k``.
    """
    nv = jv.shape[-1]
    idx = np.arange(nv)
    lo, hi = np.minimum.outer(idx, idx), np.maximum.outer(idx, idx)
    return np.asarray(np.cross(jw[:, :, lo], jv[:, :, hi], axis=1), dtype=np.float64)


def _geometry(robot: CableRobot, q: FloatArray) -> _Geometry:
    routes = robot.route_segments
    model, data = robot.model, robot.data
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    lwa = pin.LOCAL_WORLD_ALIGNED
    ids = [*routes.frames.tolist(), robot.frame_id("tool")]
    jac = np.array([pin.getFrameJacobian(model, data, f, lwa) for f in ids])
    pos = np.array([data.oMf[f].translation for f in ids])
    jv, jw = jac[:, :3], jac[:, 3:]
    hess = point_hessians(jv, jw)
    a, b = routes.seg_a, routes.seg_b
    delta = pos[b] - pos[a]
    seg_len = np.linalg.norm(delta, axis=1)
    if (seg_len < 1e-12).any():
        s = int(np.argmin(seg_len))
        cable = robot.cables[int(routes.seg_cable[s])].name
        raise StiffnessError(
            f"cable {cable!r} has a segment of length {seg_len[s]:.3g} m; its direction "
            "is undefined (valid: > 1e-12 m)"
        )
    u = delta / seg_len[:, None]
    djv = jv[b] - jv[a]
    seg_rows = np.einsum("sk,skv->sv", u, djv)
    proj = djv - u[:, :, None] * seg_rows[:, None, :]  # (I - u u^T) dJ
    seg_hess = np.einsum("skv,skw->svw", djv, proj) / seg_len[:, None, None]
    seg_hess += np.einsum("sk,skvw->svw", u, hess[b] - hess[a])
    nv = robot.nv
    idx = np.arange(nv)
    wt = jw[-1]
    ang = np.cross(wt[:, idx[None, :]], wt[:, idx[:, None]], axis=0)  # [:, j, k] = w_k x w_j
    ang = np.where((idx[None, :] < idx[:, None])[None], ang, 0.0)
    return _Geometry(
        lengths=routes.incidence @ seg_len,
        jacobian=routes.incidence @ seg_rows,
        cable_hessian=np.einsum("ms,svw->mvw", routes.incidence, seg_hess),
        tool_jacobian=jac[-1],
        tool_hessian=hess[-1],
        tool_angular_derivative=ang,
    )


def _check_q(robot: CableRobot, q: ArrayLike) -> tuple[FloatArray, bool]:
    qs, batched = robot.check_configuration(q)
    check_joint_limits(robot, qs)
    return qs, batched


def _check_tensions(robot: CableRobot, tensions: ArrayLike, n: int) -> FloatArray:
    m = robot.num_cables
    try:
        t = np.asarray(tensions, dtype=float)
    except (TypeError, ValueError):
        raise StiffnessError(
            f"tensions must be numbers [N], got {type(tensions).__name__}"
        ) from None
    if t.ndim == 0:
        t = np.full(m, float(t))
    if t.shape not in ((m,), (n, m)):
        raise StiffnessError(
            f"tensions have shape {t.shape}; valid: a scalar, ({m},) or ({n}, {m}) for the "
            f"{m} cables of {robot.name!r}"
        )
    t = np.broadcast_to(t, (n, m))
    bad = ~np.isfinite(t) | (t < 0)
    if bad.any():
        k, i = (int(v) for v in np.argwhere(bad)[0])
        raise StiffnessError(
            f"cable {robot.cable_names[i]!r} has tension {float(t[k, i])!r} N; valid: finite and "
            ">= 0 (a cable can only pull)"
        )
    return np.array(t)


def _check_wrench(wrench: ArrayLike | None) -> FloatArray:
    if wrench is None:
        return np.zeros(6)
    f = np.asarray(wrench, dtype=float)
    if f.shape != (6,) or not np.isfinite(f).all():
        raise StiffnessError(
            f"wrench must be 6 finite numbers (force [N], moment [N m]) at the tool, got "
            f"shape {f.shape}"
        )
    return f


def _axial(robot: CableRobot, lengths: FloatArray) -> FloatArray:
    """k_i = EA / (l_drive + l_i) [N/m] for cable path lengths ``lengths`` [m]."""
    ea = np.array([c.ea for c in robot.cables])
    if not np.isfinite(ea).all():
        i = int(np.argmin(np.isfinite(ea)))
        raise StiffnessError(
            f"cable {robot.cable_names[i]!r} is inextensible (EA = inf); the stiffness "
            "model needs a finite EA [N] in the robot spec"
        )
    return ea / (np.array([c.l_drive for c in robot.cables]) + lengths)


def cable_axial_stiffness(robot: CableRobot, q: ArrayLike) -> FloatArray:
    """Axial stiffness of every cable k_i = EA / (l_drive + l_i(q)) [N/m]: ``(m,)``."""
    qs, _ = robot.check_configuration(q)
    return _axial(robot, robot.cable_lengths(qs[0]))


def seed_tensions(robot: CableRobot, value: float = SEED_TENSION) -> FloatArray:
    """The seed's uniform tensions (``value`` [N] in every cable): ``(m,)``."""
    return np.full(robot.num_cables, float(value))


def balancing_tensions(
    robot: CableRobot,
    q: ArrayLike,
    t_min: float = SEED_TENSION,
    t_max: float | None = None,
    wrench: ArrayLike | None = None,
) -> TensionResult:
    """Minimum-norm tensions that hold the arm still at ``q`` against gravity.

    Solves min ||t||^2 s.t. J_l^T t = J_p^T F - g(q), t_min <= t <= t_max with
    :class:`~cablekit.control.tension_distribution.TensionDistributor` (OSQP).

    Args:
        robot: The arm.
        q: Configuration ``(nq,)`` or ``(n, nq)`` [rad].
        t_min: Lower bound of every cable [N].
        t_max: Upper bound [N]; default the spec's bounds.
        wrench: External wrench at the tool ``(6,)`` [N, N m]; default 0.

    Returns:
        The distributor's result, with a leading sample axis.
    """
    qs, _ = _check_q(robot, q)
    f = _check_wrench(wrench)
    hi = robot.tension_bounds[1] if t_max is None else t_max
    dist = TensionDistributor(robot.num_cables, t_min, hi, cable_names=robot.cable_names)
    W = np.empty((len(qs), robot.nv, robot.num_cables))
    w = np.empty((len(qs), robot.nv))
    for k, qk in enumerate(qs):
        geo = _geometry(robot, qk)
        W[k] = geo.jacobian.T
        w[k] = geo.tool_jacobian.T @ f - robot.generalized_gravity(qk)
    return dist.solve(W, w)


def static_residual(
    robot: CableRobot, q: ArrayLike, tensions: ArrayLike, wrench: ArrayLike | None = None
) -> FloatArray:
    """Equilibrium residual r = J_l^T t + g(q) - J_p^T F ``(nv,)`` [N m]; zero at rest."""
    qs, _ = robot.check_configuration(q)
    t = _check_tensions(robot, tensions, 1)[0]
    f = _check_wrench(wrench)
    geo = _geometry(robot, qs[0])
    g = robot.generalized_gravity(qs[0])
    return geo.jacobian.T @ t + g - geo.tool_jacobian.T @ f


def _external_term(geo: _Geometry, f: FloatArray) -> FloatArray:
    """d(J_p^T F)/dq at fixed F: ``[j, k] = d(J_p[:, j] . F)/dq_k``."""
    return np.einsum("k,kjl->jl", f[:3], geo.tool_hessian) + np.einsum(
        "k,kjl->jl", f[3:], geo.tool_angular_derivative
    )


def stiffness(
    robot: CableRobot,
    q: ArrayLike,
    tensions: ArrayLike,
    wrench: ArrayLike | None = None,
    *,
    cable_stiffness: ArrayLike | None = None,
) -> Stiffness | list[Stiffness]:
    """Joint and tool stiffness of the arm (seed 002 eq. 43 with every term).

    Args:
        robot: A serial arm with cables (1-DOF joints, a ``tool`` frame).
        q: Configuration ``(nq,)`` [rad] within the joint limits, or ``(n, nq)``.
        tensions: Cable tensions [N]: a scalar (every cable), ``(m,)`` or ``(n, m)``.
        wrench: External wrench at the tool ``(6,)`` (force [N], moment [N m],
            world-aligned); default 0.
        cable_stiffness: Axial stiffness of each cable ``(m,)`` [N/m]; default
            EA / (l_drive + l_i(q)).

    Returns:
        A :class:`Stiffness`, or a list of them for a batch of configurations.

    Raises:
        ConfigurationError: q of the wrong shape, non-finite or outside the limits.
        StiffnessError: Tensions of the wrong shape, negative or NaN; a wrench
            that is not 6 finite numbers; K_theta singular.
    """
    qs, batched = _check_q(robot, q)
    ts = _check_tensions(robot, tensions, len(qs))
    f = _check_wrench(wrench)
    kc_fixed = None
    if cable_stiffness is not None:
        kc_fixed = np.asarray(cable_stiffness, dtype=float)
        if kc_fixed.shape != (robot.num_cables,) or (kc_fixed < 0).any():
            raise StiffnessError(
                f"cable_stiffness must be {robot.num_cables} values >= 0 [N/m], got shape "
                f"{kc_fixed.shape}"
            )
    out = []
    for qk, tk in zip(qs, ts):
        k_theta, jp = joint_stiffness(robot, qk, tk, f, kc_fixed)
        out.append(_cartesian(k_theta, jp, tk))
    return out if batched else out[0]


def joint_stiffness(
    robot: CableRobot,
    q: FloatArray,
    tensions: FloatArray,
    wrench: FloatArray,
    cable_stiffness: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """K_theta ``(nv, nv)`` [N m/rad] and J_p ``(6, nv)`` at one q, without input checks.

    The kernel of :func:`stiffness` (which validates its input); also the
    exact Newton Jacobian of the static equilibrium (q may then leave the
    joint limits transiently).
    """
    geo = _geometry(robot, q)
    kc = _axial(robot, geo.lengths) if cable_stiffness is None else cable_stiffness
    jl = geo.jacobian
    k_theta = (
        np.einsum("m,mvw->vw", tensions, geo.cable_hessian)
        + jl.T @ (kc[:, None] * jl)
        + pin.computeGeneralizedGravityDerivatives(robot.model, robot.data, q)
        - _external_term(geo, wrench)
    )
    return k_theta, geo.tool_jacobian


def _cartesian(k_theta: FloatArray, jp: FloatArray, tensions: FloatArray) -> Stiffness:
    cond = np.linalg.cond(k_theta)
    if not np.isfinite(cond) or cond > 1e14:
        raise StiffnessError(
            f"the joint stiffness is singular (condition number {cond:.3g}); the arm has "
            "a mechanism at these tensions (valid: cond < 1e14)"
        )
    comp = jp @ np.linalg.solve(k_theta, jp.T)
    sym = 0.5 * (comp + comp.T)
    u, s, _ = np.linalg.svd(sym)
    rigid = u[:, s <= RIGID_RCOND * s[0]].T.copy()
    czz = comp[2, 2]
    k_z = 1.0 / czz if czz > RIGID_RCOND * s[0] else np.inf
    ct = comp[:3, :3]
    translational: FloatArray | None = None
    trace = np.inf
    if np.linalg.cond(ct) < MAX_TRANSLATIONAL_CONDITION:
        translational = np.linalg.inv(ct)
        trace = float(np.trace(translational))
    return Stiffness(
        joint=k_theta,
        compliance=comp,
        k_z=float(k_z),
        translational=translational,
        trace_Kt=trace,
        rigid_directions=rigid,
        tensions=tensions.copy(),
    )
