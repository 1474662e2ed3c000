"""Straight cable spans: end points, point Jacobians and Hessians, lengths, length Jacobians.

The one geometry path of cablekit: a span is the straight run between two
consecutive route frames of a cable (:class:`~cablekit.robots.routes.RouteIndex`);
lengths, cable Jacobians, wrench matrices, inverse dynamics and stiffness all
start from :func:`span_geometry`. Every function here takes, as Pinocchio's
algorithms do, the model, the data it fills (the robot's scratch) and checked
configurations ``(n, nq)``, then the robot's route index;
:class:`~cablekit.robots.CableRobot` checks q and calls them.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from cablekit.arrays import FloatArray, IntArray
from cablekit.robots.routes import RouteIndex

__all__ = [
    "SpanGeometry",
    "cable_jacobian",
    "cable_lengths",
    "point_hessians",
    "route_points",
    "span_geometry",
]


class SpanGeometry(NamedTuple):
    """End points of every straight cable span and their derivatives at a batch of q.

    A span is the straight run between two consecutive route frames of a
    cable; a platform cable is one span (anchor to attachment), an arm cable
    one span per gap between holes. Spans are ordered cable by cable, winch
    end first (as :attr:`CableRobot.route_segments`).

    Attributes:
        anchor: ``(n, S, 3)`` winch-side end of each span, world frame [m].
        attach: ``(n, S, 3)`` the other end [m].
        j_anchor: ``(n, S, 3, nv)`` point Jacobian of ``anchor``
            (world-aligned, d anchor/dt = j_anchor v) [m/rad or -], or None.
        j_attach: ``(n, S, 3, nv)`` point Jacobian of ``attach``, or None.
        h_anchor: ``(n, S, 3, nv, nv)`` point Hessian d^2 anchor / dq_j dq_k
            [m/rad^2], or None (only on request; chains of 1-DOF joints).
        h_attach: ``(n, S, 3, nv, nv)`` point Hessian of ``attach``, or None.
        cable: ``(S,)`` index of the cable each span belongs to.
    """

    anchor: FloatArray
    attach: FloatArray
    j_anchor: FloatArray | None
    j_attach: FloatArray | None
    h_anchor: FloatArray | None
    h_attach: FloatArray | None
    cable: IntArray


def point_hessians(jv: FloatArray, jw: FloatArray) -> FloatArray:
    """Second derivatives of points carried by a chain of 1-DOF joints.

    For a point with world-aligned linear and angular Jacobian columns
    ``v_j``, ``w_j``: ``d v_j / d q_k = w_min(j,k) x v_max(j,k)`` (the
    classic Hessian of a kinematic tree; Pinocchio numbers a joint after its
    ancestors, so the lower index is the ancestor).

    Args:
        jv: Linear point Jacobians ``(..., 3, nv)`` [m/rad].
        jw: Angular Jacobians of the bodies carrying the points ``(..., 3, nv)`` [-].

    Returns:
        ``(..., 3, nv, nv)`` with ``[..., :, j, k] = d^2 p / dq_j dq_k`` [m/rad^2].
    """
    nv = jv.shape[-1]
    idx = np.arange(nv)
    lo, hi = np.minimum.outer(idx, idx), np.maximum.outer(idx, idx)
    a, b = jw[..., lo], jv[..., hi]  # (..., 3, nv, nv)
    out = np.empty(a.shape)
    out[..., 0, :, :] = a[..., 1, :, :] * b[..., 2, :, :] - a[..., 2, :, :] * b[..., 1, :, :]
    out[..., 1, :, :] = a[..., 2, :, :] * b[..., 0, :, :] - a[..., 0, :, :] * b[..., 2, :, :]
    out[..., 2, :, :] = a[..., 0, :, :] * b[..., 1, :, :] - a[..., 1, :, :] * b[..., 0, :, :]
    return out


def span_geometry(
    model: pin.Model,
    data: pin.Data,
    qs: FloatArray,
    routes: RouteIndex,
    jacobians: bool = True,
    hessians: bool = False,
) -> SpanGeometry:
    """End points, point Jacobians and (on request) point Hessians of every cable span.

    Args:
        model: The robot's model.
        data: Pinocchio data of ``model``, filled here.
        qs: Checked configurations ``(n, nq)`` [m, rad].
        routes: The robot's route index.
        jacobians: Also compute the point Jacobians.
        hessians: Also compute the point Hessians (needs ``jacobians``; exact
            for chains of 1-DOF joints, which is what the arms are: the caller
            checks that the model is one).

    Returns:
        A :class:`SpanGeometry` with a leading sample axis.
    """
    pos, jac, ang, _ = routes.frames(model, data, qs, jacobians, angular=hessians)
    a, b = routes.seg_a, routes.seg_b
    hess_a = hess_b = None
    if hessians:
        assert jac is not None and ang is not None
        hess = point_hessians(jac, ang)
        hess_a, hess_b = hess[:, a], hess[:, b]
    return SpanGeometry(
        anchor=pos[:, a],
        attach=pos[:, b],
        j_anchor=None if jac is None else jac[:, a],
        j_attach=None if jac is None else jac[:, b],
        h_anchor=hess_a,
        h_attach=hess_b,
        cable=routes.seg_cable,
    )


def route_points(
    model: pin.Model, data: pin.Data, qs: FloatArray, routes: RouteIndex
) -> list[FloatArray]:
    """World positions of each cable's route frames, one ``(n, k_i, 3)`` per cable [m]."""
    pos, _, _, _ = routes.frames(model, data, qs, jacobians=False)
    return [pos[:, r] for r in routes.route_slots]


def cable_lengths(
    model: pin.Model, data: pin.Data, qs: FloatArray, routes: RouteIndex
) -> FloatArray:
    """Straight-line path length of every cable ``(n, m)`` [m]."""
    pos, _, _, _ = routes.frames(model, data, qs, jacobians=False)
    _, seg_len = routes.segment_vectors(pos)
    return seg_len @ routes.incidence.T


def cable_jacobian(
    model: pin.Model, data: pin.Data, qs: FloatArray, routes: RouteIndex
) -> FloatArray:
    """Cable length Jacobian ``(n, m, nv)`` with ``dl/dt = J v``.

    For each segment from frame a to frame b with unit vector u = (b - a)/|b - a|,
    the rate of its length is ``u . (v_b - v_a)``; a cable sums its segments.
    """
    pos, jac, _, _ = routes.frames(model, data, qs, jacobians=True)
    assert jac is not None
    delta, seg_len = routes.segment_vectors(pos)
    unit = delta / seg_len[..., None]
    djac = jac[:, routes.seg_b] - jac[:, routes.seg_a]
    seg_rows = np.einsum("nsk,nskv->nsv", unit, djac)
    return np.einsum("ms,nsv->nmv", routes.incidence, seg_rows)
