"""The pose of a platform whose straight cables have given lengths (no statics).

Levenberg-Marquardt on the length residuals ``|A_i - B_i(q)| - L0_i`` with
the analytic Jacobian ``dl/dq = -W^T J`` (W the unit wrench matrix, J the
platform Jacobian), every sample on its own. Forward kinematics of
inextensible straight cables (``cablekit.control.forward_kinematics``)
starts here and adds the tensions that balance the load.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from cablekit.arrays import FloatArray
from cablekit.kinematics.batch_linalg import row_norm, solve_each
from cablekit.kinematics.configuration_space import ConfigurationSpace
from cablekit.robots.robot import CableRobot

__all__ = ["Chords", "StraightPose", "chords", "straight_pose"]


class Chords(NamedTuple):
    """Straight cables at a batch of poses (n samples, m cables).

    Attributes:
        length: ``(n, m)`` chord lengths ``|A_i - B_i|`` [m].
        jacobian: ``(n, m, nv)`` their derivative dl/dq ``= -W^T J``.
        wrench_matrix: ``(n, 6, m)`` unit wrench matrix W (force rows first).
    """

    length: FloatArray
    jacobian: FloatArray
    wrench_matrix: FloatArray


class StraightPose(NamedTuple):
    """What :func:`straight_pose` found per sample.

    Attributes:
        q: ``(n, nq)`` the closest poses found [m, rad].
        error: ``(n, m)`` chord minus ``L0`` there [m].
        jacobian: ``(n, m, nv)`` dl/dq there.
        wrench_matrix: ``(n, 6, m)`` unit wrench matrix W there.
        iterations: ``(n,)`` Levenberg-Marquardt iterations.
    """

    q: FloatArray
    error: FloatArray
    jacobian: FloatArray
    wrench_matrix: FloatArray
    iterations: NDArray[np.int_]


def chords(robot: CableRobot, qs: FloatArray) -> Chords:
    """The chords of a platform robot's cables at poses ``qs`` ``(n, nq)``."""
    geo = robot.platform_geometry(qs)
    assert geo.jacobian is not None
    d = geo.anchor - geo.attach
    chord = np.sqrt(np.einsum("nmk,nmk->nm", d, d))
    with np.errstate(all="ignore"):
        u = d / chord[..., None]
    W = np.concatenate([u, np.cross(geo.lever, u)], axis=2).transpose(0, 2, 1)
    return Chords(chord, -W.transpose(0, 2, 1) @ geo.jacobian, W)


def straight_pose(
    robot: CableRobot,
    space: ConfigurationSpace,
    L0: FloatArray,
    qs: FloatArray,
    tol: float,
    iterations: int,
) -> StraightPose:
    """Levenberg-Marquardt on chord(q) = L0 ``(n, m)`` [m] from ``qs``, every sample on its own.

    A sample stops when its largest length error is at most ``tol`` times
    its longest cable, after ``iterations`` iterations, or when the damping
    exceeds 1e12; where converged (and ``tol < 1e-6``) one Gauss-Newton step
    more takes the lengths from the tolerance to rounding.
    """
    n, nv = len(qs), robot.nv
    q = qs.copy()
    chord, Jl, W = chords(robot, q)
    e = chord - L0
    err = row_norm(e)
    mu = np.zeros(n)
    count = np.zeros(n, dtype=int)
    scale = L0.max(axis=1)
    active = np.isfinite(err)
    for _ in range(iterations * 4):
        active &= (np.abs(e).max(axis=1) > tol * scale) & (count < iterations)
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        Jk, ek = Jl[idx], e[idx]
        N = Jk.transpose(0, 2, 1) @ Jk
        diag = np.einsum("nii->ni", N)
        N = N + (mu[idx, None] * np.maximum(diag, 1e-12))[:, :, None] * np.eye(nv)
        step = solve_each(N, -np.einsum("nmv,nm->nv", Jk, ek))
        trial = space.integrate(q[idx], step)
        c_t, J_t, W_t = chords(robot, trial)
        e_t = c_t - L0[idx]
        err_t = row_norm(e_t)
        better = err_t < err[idx]
        good = idx[better]
        q[good], e[good], Jl[good], W[good], err[good] = (
            trial[better], e_t[better], J_t[better], W_t[better], err_t[better]
        )  # fmt: skip
        count[idx] += 1
        mu[good] = np.where(mu[good] > 0, mu[good] / 4.0, 0.0)
        worse = idx[~better]
        mu[worse] = np.where(mu[worse] > 0, mu[worse] * 8.0, 1e-6)
        active[worse] &= mu[worse] < 1e12
    if tol < 1e-6:
        _polish(robot, space, L0, scale * tol, StraightPose(q, e, Jl, W, count), err)
    return StraightPose(q, e, Jl, W, count)


def _polish(
    robot: CableRobot,
    space: ConfigurationSpace,
    L0: FloatArray,
    bound: FloatArray,
    pose: StraightPose,
    err: FloatArray,
) -> None:
    """One Gauss-Newton step more where converged (in place, where it does not worsen)."""
    q, e, Jl, W, _ = pose
    idx = np.flatnonzero(np.isfinite(err) & (np.abs(e).max(axis=1) <= bound))
    if not idx.size:
        return
    Jk = Jl[idx]
    step = solve_each(Jk.transpose(0, 2, 1) @ Jk, -np.einsum("nmv,nm->nv", Jk, e[idx]))
    trial = space.integrate(q[idx], step)
    c_t, J_t, W_t = chords(robot, trial)
    e_t = c_t - L0[idx]
    better = row_norm(e_t) <= err[idx]
    good = idx[better]
    q[good], e[good], Jl[good], W[good] = (trial[better], e_t[better], J_t[better], W_t[better])
