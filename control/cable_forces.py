"""Cable forces to generalized forces: the adapters every cable solver shares.

A cable model gives the force of every cable span at both of its ends
(:class:`~cablekit.kinematics.cables.CableState`); the solvers need the
generalized forces they produce and their derivatives with respect to the
model parameters. Two forms, built from the robot's one geometry path:

- :class:`PlatformCables` for platform robots (anchors fixed, attachments on
  one body): ``tau = J^T [sum F_i; sum lever_i x F_i]`` with J the platform
  Jacobian, no per-cable point Jacobians;
- :class:`RoutedCables` for any route (an arm's cables through many frames):
  ``tau = sum_s J_Bs^T F_s + J_As^T F_As`` over the spans.

:func:`cable_forces` picks the form. Both are batched (leading axis n) and
``take`` a subset of samples.

:func:`held_wrench` is the other direction, for forward kinematics and
simulation: the wrench of *held* cables (given unstretched lengths) on a
platform at given poses, and its derivative with respect to the platform's
twist.
"""

from __future__ import annotations

from typing import NamedTuple, TypeAlias

import numpy as np
from numpy.typing import NDArray

from cablekit.arrays import FloatArray
from cablekit.kinematics.cables import CableModel, CableState, HeldState
from cablekit.robots.robot import CableRobot, PlatformGeometry

__all__ = [
    "CableForces",
    "HeldWrench",
    "PlatformCables",
    "RoutedCables",
    "cable_forces",
    "cable_sums",
    "cross_matrices",
    "end_values",
    "held_wrench",
    "incidence",
    "platform_wrench_derivative",
]


class RoutedCables:
    """Cable geometry of a batch of a routed robot, as the solvers need it.

    ``jt_attach`` ``(n, S, nv, 3)`` maps a span's force at its far end to
    generalized forces (the transposed point Jacobian), ``jt_anchor`` the
    force at its winch-side end. ``span_cable`` maps spans to cables (None
    when every cable is one span).
    """

    def __init__(
        self,
        anchor: FloatArray,
        attach: FloatArray,
        jt_attach: FloatArray,
        jt_anchor: FloatArray,
        span_cable: NDArray[np.int_] | None,
        num_cables: int,
    ) -> None:
        self.anchor, self.attach = anchor, attach
        self.jt_attach, self.jt_anchor = jt_attach, jt_anchor
        self.span_cable = span_cable
        self.num_cables = num_cables

    @classmethod
    def of(cls, robot: CableRobot, qs: FloatArray) -> RoutedCables:
        """The geometry of configurations ``qs`` ``(n, nq)`` [m, rad]."""
        span = robot.span_geometry(qs)
        assert span.j_attach is not None and span.j_anchor is not None
        return RoutedCables(
            span.anchor,
            span.attach,
            span.j_attach.transpose(0, 1, 3, 2),
            span.j_anchor.transpose(0, 1, 3, 2),
            None if robot.single_span else span.cable,
            robot.num_cables,
        )

    def take(self, idx: NDArray[np.int_]) -> RoutedCables:
        """The samples ``idx``."""
        return RoutedCables(
            self.anchor[idx],
            self.attach[idx],
            self.jt_attach[idx],
            self.jt_anchor[idx],
            self.span_cable,
            self.num_cables,
        )

    def span_parameters(self, p: FloatArray) -> FloatArray:
        """Per-cable parameters ``(n, m)`` spread to the spans ``(n, S)``."""
        return p if self.span_cable is None else p[:, self.span_cable]

    def generalized(self, state: CableState) -> FloatArray:
        """sum_s J_Bs^T F_s + J_As^T F_As: ``(n, nv)``."""
        return np.asarray(
            np.einsum("nsvk,nsk->nv", self.jt_attach, state.force)
            + np.einsum("nsvk,nsk->nv", self.jt_anchor, state.anchor_force)
        )

    def matrix(self, state: CableState) -> FloatArray:
        """d(generalized cable forces)/d(parameters): ``(n, nv, m)``."""
        out = np.einsum("nsvk,nsk->nvs", self.jt_attach, state.dforce) + np.einsum(
            "nsvk,nsk->nvs", self.jt_anchor, state.danchor_force
        )
        if self.span_cable is not None:
            out = out @ incidence(self.span_cable, self.num_cables).T
        return np.asarray(out)

    def platform_wrench(self, state: CableState) -> FloatArray:
        """NaN ``(n, 6)``: a routed robot has no platform."""
        return np.full((len(self.attach), 6), np.nan)


class PlatformCables:
    """Cable geometry of a batch of a platform robot.

    Generalized forces of attachment forces F_i are ``J^T [sum F_i;
    sum lever_i x F_i]`` with J the platform Jacobian ``(n, 6, nv)``; anchors
    are fixed, so their forces do no work.
    """

    span_cable = None

    def __init__(
        self, anchor: FloatArray, attach: FloatArray, lever: FloatArray, jt: FloatArray
    ) -> None:
        self.anchor, self.attach = anchor, attach
        self.lever = lever  # (n, m, 3): attachment minus platform origin
        self._lx, self._ly, self._lz = lever[..., 0], lever[..., 1], lever[..., 2]
        self.jt = jt  # (n, nv, 6)

    @classmethod
    def of(cls, robot: CableRobot, qs: FloatArray) -> PlatformCables:
        """The geometry of configurations ``qs`` ``(n, nq)`` [m, rad] of a platform robot."""
        geo = robot.platform_geometry(qs)
        assert geo.jacobian is not None
        anchor = np.broadcast_to(geo.anchor, geo.attach.shape)
        return cls(anchor, geo.attach, geo.lever, geo.jacobian.transpose(0, 2, 1))

    def take(self, idx: NDArray[np.int_]) -> PlatformCables:
        """The samples ``idx``."""
        return PlatformCables(self.anchor[idx], self.attach[idx], self.lever[idx], self.jt[idx])

    def span_parameters(self, p: FloatArray) -> FloatArray:
        """Every cable is one span."""
        return p

    def cartesian(self, force: FloatArray) -> FloatArray:
        """Per-cable wrenches ``(n, 6, m)`` of forces ``(n, m, 3)`` at the attachments."""
        fx, fy, fz = force[..., 0], force[..., 1], force[..., 2]
        lx, ly, lz = self._lx, self._ly, self._lz
        out = np.empty(force.shape[:1] + (6,) + force.shape[1:2])
        out[:, 0], out[:, 1], out[:, 2] = fx, fy, fz
        out[:, 3] = ly * fz - lz * fy
        out[:, 4] = lz * fx - lx * fz
        out[:, 5] = lx * fy - ly * fx
        return out

    def generalized(self, state: CableState) -> FloatArray:
        """J^T (sum of the cable wrenches): ``(n, nv)``."""
        return np.asarray((self.jt @ self.platform_wrench(state)[..., None])[..., 0])

    def lift(self, weight: FloatArray) -> FloatArray:
        """Generalized forces ``(n, nv)`` of downward forces ``weight`` ``(n, m)`` [N].

        The forces act at the attachments (a cable's weight hung there).
        """
        wrench = np.zeros((len(weight), 6))
        wrench[:, 2] = -weight.sum(axis=1)
        wrench[:, 3] = -np.einsum("nm,nm->n", self._ly, weight)
        wrench[:, 4] = np.einsum("nm,nm->n", self._lx, weight)
        return np.asarray((self.jt @ wrench[..., None])[..., 0])

    def matrix(self, state: CableState) -> FloatArray:
        """d(generalized cable forces)/d(parameters): ``(n, nv, m)``."""
        return np.asarray(self.jt @ self.cartesian(state.dforce))

    def platform_wrench(self, state: CableState) -> FloatArray:
        """Wrench of the cables on the platform ``(n, 6)``, about its origin."""
        return np.asarray(self.cartesian(state.force).sum(axis=2))


CableForces: TypeAlias = "RoutedCables | PlatformCables"


def cable_forces(robot: CableRobot, qs: FloatArray) -> CableForces:
    """The cable-force adapter of configurations ``qs`` ``(n, nq)``: platform form if it applies."""
    if robot.is_platform:
        return PlatformCables.of(robot, qs)
    return RoutedCables.of(robot, qs)


def end_values(cables: CableForces, values: FloatArray, first: bool) -> FloatArray:
    """Per-span values ``(n, S)`` at each cable's winch-side span (``first``) or far span."""
    if cables.span_cable is None:
        return values
    ends = np.r_[np.flatnonzero(np.diff(cables.span_cable)) + 1, len(cables.span_cable)]
    starts = np.r_[0, ends[:-1]]
    return values[:, starts if first else ends - 1]


def cable_sums(cables: CableForces, values: FloatArray) -> FloatArray:
    """Per-span values ``(n, S)`` summed per cable ``(n, m)`` (e.g. span lengths)."""
    if cables.span_cable is None:
        return values
    return np.asarray(values @ incidence(cables.span_cable, cables.num_cables).T)


def incidence(span_cable: NDArray[np.int_], num_cables: int) -> FloatArray:
    """``(m, S)`` ones where span s belongs to cable i: ``values @ incidence.T`` sums spans."""
    out = np.zeros((num_cables, len(span_cable)))
    out[span_cable, np.arange(len(span_cable))] = 1.0
    return out


class HeldWrench(NamedTuple):
    """Held cables on a platform at poses q (leading axis n).

    Attributes:
        wrench: ``(n, 6)`` wrench of the cables on the platform, world frame,
            force [N] then moment about the platform origin [N m].
        dwrench: ``(n, 6, 6)`` d wrench / d twist, the twist ``(dp, dtheta)``
            of the platform at its origin, world-aligned [N/m, N, N m/m, N m]:
            minus the cables' stiffness of the platform. Generalized forces
            are ``J^T wrench`` with J ``geometry.jacobian`` (d twist = J dq).
        state: The cables (:class:`~cablekit.kinematics.cables.HeldState`,
            ``(n, m)``).
        geometry: The platform geometry of the poses (with its Jacobian).
    """

    wrench: FloatArray
    dwrench: FloatArray
    state: HeldState
    geometry: PlatformGeometry


#: ``x @ _SKEW``, reshaped ``(..., 3, 3)``, is the cross-product matrix [x]x.
_SKEW = np.zeros((3, 9))
_SKEW[2, 1], _SKEW[1, 2], _SKEW[2, 3], _SKEW[0, 5], _SKEW[1, 6], _SKEW[0, 7] = (
    -1.0, 1.0, 1.0, -1.0, -1.0, 1.0
)  # fmt: skip


def cross_matrices(x: FloatArray) -> FloatArray:
    """[x]x ``(..., 3, 3)`` of vectors ``(..., 3)``: ``cross_matrices(a) @ b == a x b``."""
    x = np.asarray(x, dtype=float)
    return np.asarray((x @ _SKEW).reshape(x.shape[:-1] + (3, 3)))


def platform_wrench_derivative(
    lever: FloatArray, force: FloatArray, stiffness: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Wrench of forces at the attachments and its derivative with respect to the twist.

    ``lever``, ``force`` ``(..., m, 3)`` [m, N] and the forces' stiffness
    d force / d B ``(..., m, 3, 3)`` [N/m]. With ``L = [lever]x`` the
    attachment moves by ``dp - L dtheta`` and the lever turns by
    ``-L dtheta``, so::

        wrench = sum_i [F; L F],
        d wrench / d twist = sum_i [[K, -K L], [L K, -L K L + [F]x L]]

    Returns ``(..., 6)`` and ``(..., 6, 6)``; one pose or a batch.
    """
    L = cross_matrices(lever)
    KL = stiffness @ L
    wrench = np.concatenate(
        [force.sum(axis=-2), (L @ force[..., None])[..., 0].sum(axis=-2)], axis=-1
    )
    d = np.empty(force.shape[:-2] + (6, 6))
    d[..., :3, :3] = stiffness.sum(axis=-3)
    d[..., :3, 3:] = -KL.sum(axis=-3)
    d[..., 3:, :3] = (L @ stiffness).sum(axis=-3)
    d[..., 3:, 3:] = (cross_matrices(force) @ L - L @ KL).sum(axis=-3)
    return wrench, d


def held_wrench(
    robot: CableRobot,
    model: CableModel,
    qs: FloatArray,
    unstretched: FloatArray,
    start: FloatArray | None = None,
) -> HeldWrench:
    """The wrench of held cables on a platform at ``qs`` ``(n, nq)``, and its twist derivative.

    ``unstretched`` ``(n, m)`` or ``(m,)`` [m] are the cables' unstretched
    lengths (what :meth:`CableModel.held` reads); the wrench and its
    derivative are :func:`platform_wrench_derivative` of the held forces.
    ``start``: the forces on the attachments ``(n, m, 3)`` of nearby poses
    (see :meth:`CableModel.held`).
    Entries of invalid cables are NaN (the state says which).

    Raises:
        ConfigurationError: Not a platform robot.
        CableModelError: A model without a held-cable force law.
    """
    geo = robot.platform_geometry(qs)
    state = model.held(geo.anchor, geo.attach, unstretched, start)
    wrench, d = platform_wrench_derivative(geo.lever, state.force, state.stiffness)
    return HeldWrench(wrench, d, state, geo)
