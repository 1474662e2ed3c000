"""Joint and Cartesian stiffness of a cable-driven serial arm (seed 002 eq. 43, corrected).

Static model. At configuration q with cable tensions t (each cable pulls to
shorten its path, so its generalized force is ``-J_l^T t``), gravity (the
generalized force ``-g(q)``, with g Pinocchio's generalized gravity) and an
external wrench F on the tool (generalized force ``J_p^T F``), the arm is in
equilibrium when the residual

    r(q) = J_l(q)^T t(q) + g(q) - J_p(q)^T F

vanishes. With the motors held, each cable is an elastic run (the
:class:`~cablekit.kinematics.cables.Elastic` model: axial stiffness
``EA(T) = EA0 + c T``, strain on the current length), so
``dt_i/dl_i = k_i(T_i) = EA(T_i) / (l_drive + l_i(q))``; with c = 0 this is
``EA / (l_drive + l_i(q))``. The joint stiffness is the Jacobian of that
residual (minus the derivative of the generalized force)::

    K_theta = dr/dq = d(J_l^T t)/dq |_t + J_l^T K_c J_l + dg/dq - d(J_p^T F)/dq |_F

Every term is exact: ``dg/dq`` from Pinocchio's
``computeGeneralizedGravityDerivatives``; the cable and wrench terms from the
point Hessians of :meth:`~cablekit.robots.CableRobot.span_geometry` (chains
of one-degree-of-freedom joints). For a cable span from a to b with
``u = (p_b - p_a)/l`` and ``dJ = J_b - J_a``,
``d^2 l/dq^2 = dJ^T (I - u u^T) dJ / l + sum_k u_k d^2(p_b - p_a)_k/dq^2``,
summed over the spans of each cable.

The compliance of the tool is ``C = J_p K_theta^-1 J_p^T`` (always defined);
``k_z = 1 / C[2, 2]`` is what a hanging weight measures. Where the arm cannot
move (the straight arm cannot translate along its axis or roll), C has zero
rows: those are reported as ``rigid_directions`` with infinite stiffness, and
``translational`` is None with ``trace_Kt = inf``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike
from scipy.linalg import lapack

from cablekit.arrays import FloatArray
from cablekit.control.tension_distribution import TensionDistributor, TensionResult
from cablekit.errors import StiffnessError
from cablekit.kinematics.cables import Elastic
from cablekit.kinematics.ik import check_joint_limits
from cablekit.robots import CableRobot
from cablekit.robots.robot import MIN_SEGMENT, point_hessians

__all__ = [
    "SEED_TENSION",
    "Stiffness",
    "balancing_tensions",
    "cable_axial_stiffness",
    "elastic_cables",
    "joint_stiffness",
    "point_hessians",
    "seed_tensions",
    "static_residual",
    "stiffness",
]


#: Uniform cable tension of the seed's stiffness study [N].
SEED_TENSION = 20.0
#: Singular values of C below this fraction of the largest count as rigid [-].
RIGID_RCOND = 1e-9
#: Condition number of C[:3, :3] above which K_t is not reported [-].
MAX_TRANSLATIONAL_CONDITION = 1e9
#: 1-norm condition number of K_theta above which it counts as singular [-].
MAX_JOINT_CONDITION = 1e14


class Stiffness(NamedTuple):
    """Stiffness of the arm at one configuration.

    Attributes:
        joint: Joint stiffness K_theta ``(nv, nv)`` [N m/rad].
        compliance: Tool compliance C = J_p K_theta^-1 J_p^T ``(6, 6)``, linear
            rows first, world-aligned axes at the tool origin [m/N, rad/(N m)].
        k_z: Vertical stiffness 1 / C[2, 2], in N/m (inf where the tool cannot move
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


class _ArmGeometry(NamedTuple):
    """Cable and tool geometry of a batch of n configurations."""

    lengths: FloatArray  # (n, m) [m]
    jacobian: FloatArray  # (n, m, nv) [m/rad]
    cable_hessian: FloatArray | None  # (n, m, nv, nv): d^2 l_i / dq^2 [m/rad^2]
    tool_jacobian: FloatArray  # (n, 6, nv), LOCAL_WORLD_ALIGNED, linear rows first


def _arm_geometry(robot: CableRobot, qs: FloatArray, hessians: bool) -> _ArmGeometry:
    """Cable lengths, length Jacobians, (on request) length Hessians and tool Jacobians.

    Per span from a to b (:meth:`~cablekit.robots.CableRobot.span_geometry`):
    ``l = |b - a|``, ``u = (b - a)/l``, ``dJ = J_b - J_a``, ``dl/dq = u^T dJ``,
    ``d^2 l/dq^2 = dJ^T (I - u u^T) dJ / l + sum_k u_k (H_b - H_a)_k``; the
    incidence matrix sums spans into cables.
    """
    fid = robot.frame_id("tool")
    if len(qs) == 0:
        m, nv = robot.num_cables, robot.nv
        return _ArmGeometry(
            lengths=np.zeros((0, m)),
            jacobian=np.zeros((0, m, nv)),
            cable_hessian=np.zeros((0, m, nv, nv)) if hessians else None,
            tool_jacobian=np.zeros((0, 6, nv)),
        )
    span = robot.span_geometry(qs, hessians=hessians)
    assert span.j_anchor is not None and span.j_attach is not None
    incidence = robot.route_segments.incidence
    n, n_seg, _, nv = span.j_anchor.shape
    delta = (span.attach - span.anchor).reshape(-1, 3)
    seg_len = np.sqrt(np.einsum("ik,ik->i", delta, delta))
    i = int(seg_len.argmin())
    if seg_len[i] < MIN_SEGMENT:
        cable = robot.cable_names[int(span.cable[i % n_seg])]
        raise StiffnessError(
            f"cable {cable!r} has a segment of length {seg_len[i]:.3g} m; its direction "
            f"is undefined (valid: > {MIN_SEGMENT} m)"
        )
    u = delta / seg_len[:, None]
    dj = (span.j_attach - span.j_anchor).reshape(-1, 3, nv)
    seg_rows = np.matmul(u[:, None, :], dj)[:, 0, :]
    cable_hessian = None
    if hessians:
        assert span.h_anchor is not None and span.h_attach is not None
        proj = dj - u[:, :, None] * seg_rows[:, None, :]
        seg_hess = (np.matmul(dj.swapaxes(1, 2), proj) / seg_len[:, None, None]).reshape(
            -1, nv * nv
        )
        u_row = u[:, None, :]
        seg_hess += np.matmul(u_row, span.h_attach.reshape(-1, 3, nv * nv))[:, 0, :]
        seg_hess -= np.matmul(u_row, span.h_anchor.reshape(-1, 3, nv * nv))[:, 0, :]
        cable_hessian = np.matmul(incidence, seg_hess.reshape(n, n_seg, nv * nv)).reshape(
            n, -1, nv, nv
        )
    model, data = robot.model, robot.scratch_data()
    lwa = pin.LOCAL_WORLD_ALIGNED
    tool = np.empty((n, 6, nv))
    for k in range(n):
        pin.computeJointJacobians(model, data, qs[k])
        pin.updateFramePlacement(model, data, fid)
        tool[k] = pin.getFrameJacobian(model, data, fid, lwa)
    return _ArmGeometry(
        lengths=seg_len.reshape(n, n_seg) @ incidence.T,
        jacobian=np.matmul(incidence, seg_rows.reshape(n, n_seg, nv)),
        cable_hessian=cable_hessian,
        tool_jacobian=tool,
    )


def _check_q(robot: CableRobot, q: ArrayLike) -> tuple[FloatArray, bool]:
    return check_joint_limits(robot, q), np.ndim(q) == 2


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
    t = np.array(np.broadcast_to(t, (n, m)) if t.ndim == 1 and n > 1 else t.reshape(-1, m))
    ok = (t >= 0.0) & (t < np.inf)  # False for NaN too
    if not ok.all():
        k, i = (int(v) for v in np.argwhere(~ok)[0])
        raise StiffnessError(
            f"cable {robot.cable_names[i]!r} has tension {float(t[k, i])!r} N; valid: finite and "
            ">= 0 (a cable can only pull)"
        )
    return t


def _check_cable_stiffness(robot: CableRobot, value: ArrayLike) -> FloatArray:
    """``(m,)`` finite axial stiffnesses >= 0 [N/m] (a scalar: every cable)."""
    m = robot.num_cables
    try:
        kc = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise StiffnessError(
            f"cable_stiffness must be numbers [N/m], got {type(value).__name__}"
        ) from None
    if kc.ndim == 0:
        kc = np.full(m, float(kc))
    if kc.shape != (m,):
        raise StiffnessError(
            f"cable_stiffness must be a scalar or {m} values >= 0 [N/m], got shape {kc.shape}"
        )
    ok = (kc >= 0.0) & (kc < np.inf)  # False for NaN too
    if not ok.all():
        i = int(np.argmax(~ok))
        raise StiffnessError(
            f"cable_stiffness of cable {robot.cable_names[i]!r} = {float(kc[i])!r} N/m is not "
            "valid; valid: finite and >= 0 [N/m]"
        )
    return kc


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


def elastic_cables(robot: CableRobot) -> Elastic:
    """The held cables of ``robot`` as :class:`~cablekit.kinematics.cables.Elastic` runs.

    Built once per robot (:meth:`CableRobot.derived
    <cablekit.robots.CableRobot.derived>`, the same instance as inverse
    dynamics' ``"elastic"`` model) from the spec's ``ea``, ``ea_per_tension``
    and ``l_drive`` of each cable; shared, so treat it as read-only.

    Raises:
        StiffnessError: A cable is inextensible (EA = inf): the stiffness
            model needs a finite EA.
    """
    return robot.derived(("cable_model", Elastic.name), lambda: _build_elastic(robot))


def _build_elastic(robot: CableRobot) -> Elastic:
    for c in robot.cables:
        if not math.isfinite(c.ea):
            raise StiffnessError(
                f"cable {c.name!r} is inextensible (EA = inf); the stiffness model needs a "
                "finite EA [N] in the robot spec"
            )
    return Elastic.from_cables(robot.cables)


def cable_axial_stiffness(robot: CableRobot, q: ArrayLike, tensions: ArrayLike) -> FloatArray:
    """Axial stiffness k_i = EA(T_i) / (l_drive + l_i(q)) of every cable [N/m].

    ``EA(T) = EA0 + c T`` (:meth:`Elastic.axial_stiffness
    <cablekit.kinematics.cables.Elastic.axial_stiffness>`); with c = 0 the
    tensions do not matter.

    Args:
        robot: The arm.
        q: Configuration ``(nq,)`` or ``(n, nq)`` [rad].
        tensions: Cable tensions [N]: a scalar, ``(m,)`` or ``(n, m)``.

    Returns:
        ``(m,)``, or ``(n, m)`` for a batch [N/m].
    """
    qs, batched = robot.check_configuration(q)
    t = _check_tensions(robot, tensions, len(qs))
    k = elastic_cables(robot).axial_stiffness(robot.cable_lengths(qs), t)
    return k if batched else k[0]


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
    geo = _arm_geometry(robot, qs, hessians=False)
    W = geo.jacobian.transpose(0, 2, 1)
    # generalized_gravity of an empty batch has shape (0,), not (0, nv)
    g = robot.generalized_gravity(qs) if len(qs) else np.zeros((0, robot.nv))
    w = geo.tool_jacobian.transpose(0, 2, 1) @ f - g
    return dist.solve(W, w)


def static_residual(
    robot: CableRobot, q: ArrayLike, tensions: ArrayLike, wrench: ArrayLike | None = None
) -> FloatArray:
    """Equilibrium residual r = J_l^T t + g(q) - J_p^T F ``(nv,)`` [N m]; zero at rest."""
    qs, _ = robot.check_configuration(q)
    t = _check_tensions(robot, tensions, 1)[0]
    f = _check_wrench(wrench)
    geo = _arm_geometry(robot, qs[:1], hessians=False)
    g = robot.generalized_gravity(qs[0])
    return np.asarray(geo.jacobian[0].T @ t + g - geo.tool_jacobian[0].T @ f)


def _external_term(jp: FloatArray, f: FloatArray) -> FloatArray:
    """d(J_p^T F)/dq at fixed F: ``[j, k] = d(J_p[:, j] . F)/dq_k``.

    Linear rows: ``d v_j/dq_k`` from :func:`point_hessians`; angular rows:
    ``d w_j/dq_k = w_k x w_j`` for an ancestor joint k < j, else 0.
    """
    nv = jp.shape[1]
    out = np.zeros((nv, nv))
    if f[:3].any():
        out += np.einsum("k,kjl->jl", f[:3], point_hessians(jp[:3], jp[3:]))
    if f[3:].any():
        idx = np.arange(nv)
        wt = jp[3:]
        ang = np.cross(wt[:, idx[None, :]], wt[:, idx[:, None]], axis=0)  # [:, j, k] = w_k x w_j
        ang = np.where((idx[None, :] < idx[:, None])[None], ang, 0.0)
        out += np.einsum("k,kjl->jl", f[3:], ang)
    return out


def _joint_stiffness(
    robot: CableRobot,
    q: FloatArray,
    jacobian: FloatArray,
    cable_hessian: FloatArray,
    tool_jacobian: FloatArray,
    tensions: FloatArray,
    cable_stiffness: FloatArray,
    wrench: FloatArray,
) -> FloatArray:
    """Eq. 43 at one q from its geometry (``cable_hessian`` ``(m, nv, nv)``)."""
    nv = robot.nv
    k_theta = (tensions @ cable_hessian.reshape(len(tensions), nv * nv)).reshape(nv, nv)
    k_theta += (jacobian.T * cable_stiffness) @ jacobian
    k_theta += pin.computeGeneralizedGravityDerivatives(robot.model, robot.scratch_data(), q)
    if wrench.any():
        k_theta -= _external_term(tool_jacobian, wrench)
    return np.asarray(k_theta)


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
        cable_stiffness: Axial stiffness of each cable ``(m,)`` or a scalar
            [N/m], finite and >= 0; default k_i(T_i) = EA(T_i) / (l_drive +
            l_i(q)) (:func:`cable_axial_stiffness`).

    Returns:
        A :class:`Stiffness`, or a list of them for a batch of configurations
        (empty for an empty batch ``(0, nq)``).

    Raises:
        ConfigurationError: q of the wrong shape, non-finite or outside the limits.
        FrameNotFoundError: The robot has no ``tool`` frame.
        StiffnessError: Tensions of the wrong shape, negative or NaN; a wrench
            that is not 6 finite numbers; a cable stiffness that is not finite
            and >= 0 (the message names the cable); an inextensible cable;
            K_theta singular.
    """
    qs, batched = _check_q(robot, q)
    ts = _check_tensions(robot, tensions, len(qs))
    f = _check_wrench(wrench)
    kc_fixed = None if cable_stiffness is None else _check_cable_stiffness(robot, cable_stiffness)
    if len(qs) == 0:
        return []
    geo = _arm_geometry(robot, qs, hessians=True)
    assert geo.cable_hessian is not None
    if kc_fixed is None:
        kc = elastic_cables(robot).axial_stiffness(geo.lengths, ts)
    else:
        kc = np.broadcast_to(kc_fixed, ts.shape)
    out = []
    for k in range(len(qs)):
        jp = geo.tool_jacobian[k]
        k_theta = _joint_stiffness(
            robot, qs[k], geo.jacobian[k], geo.cable_hessian[k], jp, ts[k], kc[k], f
        )
        out.append(_cartesian(k_theta, jp, ts[k]))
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

    Args:
        robot: The arm.
        q: Configuration ``(nq,)`` [rad].
        tensions: Cable tensions ``(m,)`` [N].
        wrench: Tool wrench ``(6,)`` [N, N m].
        cable_stiffness: k_i ``(m,)`` [N/m]; default :func:`cable_axial_stiffness`
            at ``q`` and ``tensions``.
    """
    geo = _arm_geometry(robot, np.asarray(q, dtype=float)[None], hessians=True)
    assert geo.cable_hessian is not None
    if cable_stiffness is None:
        kc = elastic_cables(robot).axial_stiffness(geo.lengths[0], tensions)
    else:
        kc = np.asarray(cable_stiffness, dtype=float)
    jp = geo.tool_jacobian[0]
    k_theta = _joint_stiffness(
        robot, q, geo.jacobian[0], geo.cable_hessian[0], jp, tensions, kc, wrench
    )
    return k_theta, jp


def _cartesian(k_theta: FloatArray, jp: FloatArray, tensions: FloatArray) -> Stiffness:
    # LAPACK directly: on 8x8 and smaller matrices numpy.linalg's per-call
    # overhead is most of the cost.
    lu, _, k_inv_jpt, info = lapack.dgesv(k_theta, jp.T)
    rcond = lapack.dgecon(lu, lapack.dlange("1", k_theta))[0] if info == 0 else 0.0
    if not rcond * MAX_JOINT_CONDITION > 1.0:
        cond = 1.0 / rcond if rcond > 0 else np.inf
        raise StiffnessError(
            f"the joint stiffness is singular (1-norm condition number {cond:.3g}); "
            f"the arm has a mechanism at these tensions (valid: < {MAX_JOINT_CONDITION:.0e})"
        )
    comp = jp @ k_inv_jpt
    # Singular values of the symmetric part are the magnitudes of its eigenvalues.
    eigval, eigvec, _ = lapack.dsyevd(0.5 * (comp + comp.T))
    s = np.abs(eigval)
    tiny = RIGID_RCOND * s.max()
    rigid = eigvec[:, s <= tiny].T.copy()
    czz = comp[2, 2]
    k_z = 1.0 / czz if czz > tiny else np.inf
    u3, s3, vt3, _ = lapack.dgesdd(comp[:3, :3])
    translational: FloatArray | None = None
    trace = np.inf
    if s3[0] < MAX_TRANSLATIONAL_CONDITION * s3[2]:
        translational = (vt3.T / s3) @ u3.T
        trace = float(translational.trace())
    return Stiffness(
        joint=k_theta,
        compliance=comp,
        k_z=float(k_z),
        translational=translational,
        trace_Kt=trace,
        rigid_directions=rigid,
        tensions=tensions.copy(),
    )
