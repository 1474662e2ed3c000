"""The joint (pose, chord tension) residual of catenary-held poses, with its derivatives.

With d = A - B (c = |d|, u = d / c, l the span, h the rise, e the
horizontal unit vector from B to A), the force of a catenary on B is
``F = (p u_xy, V_B)``, so ``dF/dB = -(p / c) (E_xy - u_xy u^T) - z g^T``
with ``E_xy = diag(1, 1, 0)`` and ``g = dV_B/dl (e, 0) + dV_B/dh z``;
``dF/dp = (u_xy, dV_B/dp)``; ``a = dU/dB = -(dU/dl (e, 0) + dU/dh z)``.
The twist t moves B by ``Q^T t`` with ``Q = [I; [lever]x]``, and a force F
at B is the wrench ``Q F``, so every rank-one piece ``x y^T`` of the held
stiffness ``dF/dB - dF/dp a^T / (dU/dp)`` is ``(Q x)(Q y)^T`` in the
tangent, plus ``[F]x [lever]x = lever F^T - (F . lever) I`` in the moment
rows (the lever turning).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from cablekit.arrays import BoolArray, FloatArray
from cablekit.control.forward.platform import Platform
from cablekit.errors import ConfigurationError
from cablekit.kinematics.batch_linalg import row_norm
from cablekit.kinematics.cables import Catenary, plane_geometry
from cablekit.kinematics.cables.catenary import catenary_from_chord_tension
from cablekit.robots.robot import CableRobot, PlatformGeometry

__all__ = ["Chord", "chord_evaluate"]


class Chord(NamedTuple):
    """The joint (pose, chord tension) residual of a batch of catenary-held poses."""

    Rw: FloatArray  # (n, 6) wrench residual at the chord tensions [N, N m]
    gap: FloatArray  # (n, m) U(p) - L0 [m]
    S: FloatArray  # (n, 6, 6) d Rw / d twist with the lengths held (p eliminated)
    B: FloatArray  # (n, 6, m) d Rw / d p [-, m]
    C: FloatArray  # (n, m, 6) d U / d twist [-, m]
    D: FloatArray  # (n, m) d U / d p [m/N]
    J: FloatArray  # (n, 6, nv) platform Jacobian
    valid: BoolArray
    residual: FloatArray  # (n,) relative residual (inf where invalid)
    tensions: FloatArray
    anchor_tensions: FloatArray
    lengths: FloatArray
    chords: FloatArray  # (n, m) [m]
    state_valid: BoolArray  # (n, m) the catenary is defined
    attach: FloatArray  # (n, m, 3) attachment points [m]

    @classmethod
    def empty(cls, n: int, m: int, nv: int) -> Chord:
        """``n`` samples not evaluated (NaN, not valid)."""
        nan = np.nan
        return cls(
            np.full((n, 6), nan),
            np.full((n, m), nan),
            np.full((n, 6, 6), nan),
            np.full((n, 6, m), nan),
            np.full((n, m, 6), nan),
            np.full((n, m), nan),
            np.full((n, 6, nv), nan),
            np.zeros(n, dtype=bool),
            np.full(n, np.inf),
            np.full((n, m), nan),
            np.full((n, m), nan),
            np.full((n, m), nan),
            np.full((n, m), nan),
            np.zeros((n, m), dtype=bool),
            np.full((n, m, 3), nan),
        )

    def put(self, idx: NDArray[np.int_], other: Chord, /) -> None:
        """``other`` into rows ``idx`` (in place)."""
        for mine, theirs in zip(self, other):
            mine[idx] = theirs

    def take(self, rows: NDArray[np.int_] | BoolArray, /) -> Chord:
        """The rows ``rows``."""
        return Chord._make(x[rows] for x in self)


def chord_evaluate(
    platform: Platform,
    model: Catenary,
    qs: FloatArray,
    p: FloatArray,
    L0: FloatArray,
    w_ext: FloatArray,
) -> Chord:
    """The joint residual at poses ``qs`` and chord tensions ``p`` ``(n, m)`` [N], derivatives too.

    ``L0`` ``(n, m)`` [m]: the unstretched lengths; ``w_ext`` ``(n, 6)``
    [N, N m]: the extra wrench.
    """
    geo, J, d, finite = _chord_geometry(platform.robot, qs)
    lever = geo.lever
    span, rise, e = plane_geometry(geo.anchor, geo.anchor - d)
    with np.errstate(all="ignore"):
        prof, der, valid = catenary_from_chord_tension(span, rise, model.unit_weight,
                                                       model.ea, p)  # fmt: skip
        # per-cable components (n, m), cable axis last: numpy's fast path
        dx, dy, dz = d[..., 0], d[..., 1], d[..., 2]
        lx, ly, lz = lever[..., 0], lever[..., 1], lever[..., 2]
        ex, ey = e[..., 0], e[..., 1]
        chord = np.sqrt(dx * dx + dy * dy + dz * dz)
        u_all = d.transpose(0, 2, 1) / chord[:, None]  # (n, 3, m)
        u = (u_all[:, 0], u_all[:, 1], u_all[:, 2])
        k = p / chord
        D, U_l, U_h = (der.unstretched[..., j] for j in range(3))
        V_p = der.v_attach[..., 0]
        force = np.stack([k * dx, k * dy, prof.v_attach], axis=2)  # (n, m, 3) F on B
        fp = (u[0], u[1], V_p)  # dF/dp
        a = (-ex * U_l, -ey * U_l, -U_h)  # dU/dB
        S = _held_stiffness(u_all, a, -1.0 / D, k, der.v_attach, e, lever)
        Rw = _lever_turn(platform, qs, lever, force, S) + w_ext
        Bt = _wrenches(fp, lx, ly, lz)  # (n, 6, m): d wrench / d p
        C = _wrenches(a, lx, ly, lz).transpose(0, 2, 1)  # (n, m, 6): d U / d twist
        gap = prof.unstretched - L0
        residual = _relative_residual(platform, J, Rw, Bt, gap / D, w_ext, prof.tension_attach)
        ok = (
            finite
            & valid.all(axis=1)
            & np.isfinite(residual)
            & np.isfinite(S).all(axis=(1, 2))
            & (D < 0).all(axis=1)
        )
    return Chord(
        Rw=Rw,
        gap=gap,
        S=S,
        B=Bt,
        C=C,
        D=D,
        J=J,
        valid=np.asarray(ok),
        residual=np.where(ok, residual, np.inf),
        tensions=prof.tension_attach,
        anchor_tensions=prof.tension_anchor,
        lengths=prof.length,
        chords=chord,
        state_valid=np.asarray(valid),
        attach=geo.attach,
    )


def _chord_geometry(
    robot: CableRobot, qs: FloatArray
) -> tuple[PlatformGeometry, FloatArray, FloatArray, BoolArray]:
    """The geometry, platform Jacobian, chords ``d = A - B`` and which poses are finite.

    ``d`` is a placeholder (1) where the geometry is not finite.
    """
    geo, finite = safe_geometry(robot, qs)
    J = geo.jacobian
    assert J is not None
    d = geo.anchor - geo.attach
    finite &= np.isfinite(d).all(axis=(1, 2)) & np.isfinite(J).all(axis=(1, 2))
    if not finite.all():
        d = np.where(finite[:, None, None], d, 1.0)
    return geo, J, d, finite


def _held_stiffness(
    u_all: FloatArray,
    a: tuple[FloatArray, FloatArray, FloatArray],
    cf: FloatArray,
    k: FloatArray,
    v_attach: FloatArray,
    e: FloatArray,
    lever: FloatArray,
) -> FloatArray:
    """The held cables' tangent ``S = sum_i Q_i M_i Q_i^T`` ``(n, 6, 6)`` (no lever turning).

    ``M = dF/dB - dF/dp a^T / (dU/dp)`` per cable, row r column j, with
    ``cf = -1 / (dU/dp)``, ``k = p / c`` and ``v_attach`` the derivatives of
    V_B along (p, l, h); one ``(6, 3m) @ (3m, 6)`` product of QM (column
    blocks j of m cables) and Q.
    """
    n, _, m = u_all.shape
    u = (u_all[:, 0], u_all[:, 1], u_all[:, 2])
    lx, ly, lz = lever[..., 0], lever[..., 1], lever[..., 2]
    e_xy = e[..., :2].transpose(0, 2, 1)  # (n, 2, m)
    V_p, V_l, V_h = (v_attach[..., j] for j in range(3))
    A = np.stack(a, axis=1)  # (n, 3, m): a_j
    QM = np.empty((n, 6, 3, m))
    QM[:, 0] = (cf * u[0])[:, None] * A + (k * u[0])[:, None] * u_all
    QM[:, 1] = (cf * u[1])[:, None] * A + (k * u[1])[:, None] * u_all
    QM[:, 0, 0] -= k
    QM[:, 1, 1] -= k
    QM[:, 2] = (cf * V_p)[:, None] * A
    QM[:, 2, :2] -= e_xy * V_l[:, None]
    QM[:, 2, 2] -= V_h
    QM[:, 3] = ly[:, None] * QM[:, 2] - lz[:, None] * QM[:, 1]
    QM[:, 4] = lz[:, None] * QM[:, 0] - lx[:, None] * QM[:, 2]
    QM[:, 5] = lx[:, None] * QM[:, 1] - ly[:, None] * QM[:, 0]
    Q = np.zeros((n, 6, 3, m))
    Q[:, 0, 0] = Q[:, 1, 1] = Q[:, 2, 2] = 1.0
    Q[:, 4, 0], Q[:, 5, 0] = lz, -ly
    Q[:, 3, 1], Q[:, 5, 1] = -lz, lx
    Q[:, 3, 2], Q[:, 4, 2] = ly, -lx
    return np.asarray(QM.reshape(n, 6, 3 * m) @ Q.reshape(n, 6, 3 * m).transpose(0, 2, 1))


def _lever_turn(
    platform: Platform, qs: FloatArray, lever: FloatArray, force: FloatArray, S: FloatArray
) -> FloatArray:
    """The wrench ``(n, 6)`` of the cable forces and the weight; their lever turning into ``S``.

    ``[F]x [lever]x = lever F^T - (F . lever) I`` in the moment rows, of the
    cable forces and of the weight f at the COM (arm c); ``S`` is updated in
    place. The wrench is ``(F + f, lever x F + arm x f)``, from the same
    products.
    """
    f, arm = platform.weight, platform.com_arm(qs, lever)
    turn = lever.transpose(0, 2, 1) @ force + arm[:, :, None] * f
    S[:, 3:, 3:] += turn - np.trace(turn, axis1=1, axis2=2)[:, None, None] * np.eye(3)
    Rw = np.empty((len(qs), 6))
    Rw[:, :3] = np.einsum("nmk->nk", force) + f
    Rw[:, 3] = turn[:, 1, 2] - turn[:, 2, 1]
    Rw[:, 4] = turn[:, 2, 0] - turn[:, 0, 2]
    Rw[:, 5] = turn[:, 0, 1] - turn[:, 1, 0]
    return Rw


def _relative_residual(
    platform: Platform,
    J: FloatArray,
    Rw: FloatArray,
    Bt: FloatArray,
    hold: FloatArray,
    w_ext: FloatArray,
    tension: FloatArray,
) -> FloatArray:
    """``(||J^T Rw|| + ||J^T B hold||) / scale`` ``(n,)``: the residual and the length gaps' wrench.

    ``hold`` ``(n, m)`` = gap / (dU/dp), the chord-tension change that holds
    the lengths (to first order); the scale is the weight, the extra wrench
    and the attachment tensions.
    """
    jt = J.transpose(0, 2, 1)
    correction = np.einsum("nkm,nm->nk", Bt, hold)  # the wrench that holds the lengths
    scale = row_norm(platform.weight) + row_norm(w_ext) + np.abs(tension).sum(axis=1)
    return np.asarray(
        (
            row_norm(np.einsum("nvk,nk->nv", jt, Rw))
            + row_norm(np.einsum("nvk,nk->nv", jt, correction))
        )
        / scale
    )


def _wrenches(
    x: tuple[FloatArray, FloatArray, FloatArray], lx: FloatArray, ly: FloatArray, lz: FloatArray
) -> FloatArray:
    """The wrenches ``(x, lever x x)`` ``(n, 6, m)`` of forces given by components ``(n, m)``."""
    x0, x1, x2 = x
    return np.stack([x0, x1, x2, ly * x2 - lz * x1, lz * x0 - lx * x2, lx * x1 - ly * x0], axis=1)


def safe_geometry(robot: CableRobot, qs: FloatArray) -> tuple[PlatformGeometry, BoolArray]:
    """:meth:`CableRobot.platform_geometry` and which poses it accepts.

    A pose it rejects (an Euler singularity) is replaced by the neutral
    configuration, to be marked invalid by the caller.
    """
    try:
        return robot.platform_geometry(qs), np.ones(len(qs), dtype=bool)
    except ConfigurationError:
        pass
    good = np.ones(len(qs), dtype=bool)
    for k, q in enumerate(qs):
        try:
            robot.check_configuration(q)
        except ConfigurationError:
            good[k] = False
    safe = np.where(good[:, None], qs, robot.neutral())
    return robot.platform_geometry(safe), good
