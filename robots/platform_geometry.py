"""Geometry of a platform robot: fixed anchors, attachments on one moving body, wrench matrix.

A platform robot has every cable one span from a world-fixed frame (its
anchor) to a frame on one moving body (its attachment); :func:`find_platform`
reads that structure from the routes once, and the functions below compute
with it. They take, as Pinocchio's algorithms do, the model, the data they
fill (the robot's scratch) and checked configurations, then the platform.
The platform's *description* in a spec (mass, inertia, attachment table) is
:mod:`cablekit.robots.platform`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from cablekit.arrays import FloatArray
from cablekit.errors import ConfigurationError
from cablekit.robots.routes import RouteIndex
from cablekit.robots.spec import RobotKind

__all__ = [
    "PlatformFrames",
    "PlatformGeometry",
    "end_joint",
    "find_platform",
    "platform_geometry",
    "platform_pose",
    "required",
    "robot_kind",
    "wrench_matrix",
]


class PlatformGeometry(NamedTuple):
    """Geometry of a platform robot: fixed anchors, attachments on one moving body.

    The generalized force of cable forces ``F_i`` at the attachments is
    ``jacobian^T [sum F_i; sum lever_i x F_i]``, so a platform needs no
    per-cable point Jacobians.

    Attributes:
        anchor: ``(m, 3)`` anchors in the world [m] (constant).
        attach: ``(n, m, 3)`` attachment points in the world [m].
        lever: ``(n, m, 3)`` attachment minus platform origin, world axes [m].
        origin: ``(n, 3)`` platform origin (its joint's placement) [m].
        jacobian: ``(n, 6, nv)`` platform Jacobian at its origin, world-aligned,
            linear rows first (None when not asked for).
    """

    anchor: FloatArray
    attach: FloatArray
    lever: FloatArray
    origin: FloatArray
    jacobian: FloatArray | None


class PlatformFrames(NamedTuple):
    """The constant part of a platform robot's geometry (read-only arrays).

    Attributes:
        joint: The joint that carries every attachment (the platform body).
        anchors: ``(m, 3)`` anchors in the world [m].
        offsets_t: ``(3, m)`` attachments in the platform joint's frame [m].
    """

    joint: int
    anchors: FloatArray
    offsets_t: FloatArray


def robot_kind(kind: RobotKind | str | None, is_platform: bool, owner: str) -> RobotKind:
    """The kind of a robot: ``kind`` checked, or its geometry's when ``None``.

    Raises:
        ConfigurationError: ``kind`` is unknown, or ``"platform"`` for a robot
            that is not one.
    """
    if kind is None:
        return RobotKind.PLATFORM if is_platform else RobotKind.SERIAL
    try:
        checked = RobotKind(kind)
    except ValueError:
        raise ConfigurationError(
            f"{owner}: kind = {kind!r} is invalid; valid: "
            + ", ".join(repr(k.value) for k in RobotKind)
        ) from None
    if checked is RobotKind.PLATFORM and not is_platform:
        raise ConfigurationError(
            f"{owner}: kind = 'platform' but the cables are not those of a platform "
            "(every cable one span from a world-fixed frame to a frame on one moving body); "
            "valid: 'serial'"
        )
    return checked


def required(platform: PlatformFrames | None, owner: str) -> PlatformFrames:
    """``platform``, which a platform method needs.

    Raises:
        ConfigurationError: ``None``: the robot is not a platform robot.
    """
    if platform is None:
        raise ConfigurationError(
            f"{owner}: not a platform robot (every cable one span from a fixed "
            "anchor to an attachment on one moving body); use span_geometry"
        )
    return platform


def end_joint(model: pin.Model, routes: RouteIndex, owner: str) -> int:
    """The joint that carries every cable's last route frame.

    Raises:
        ConfigurationError: The cables end on different bodies (a serial arm),
            or the robot has no cables.
    """
    ends = {int(model.frames[int(ids[-1])].parentJoint) for ids in routes.route_ids}
    if len(ends) != 1 or 0 in ends:
        names = sorted(model.names[j] for j in ends)
        raise ConfigurationError(
            f"{owner}: a wrench matrix needs every cable to end on one moving body "
            f"(a platform); the cables end on the bodies of joints {names}"
        )
    return ends.pop()


def find_platform(model: pin.Model, routes: RouteIndex) -> PlatformFrames | None:
    """The platform's frames, or ``None`` when the robot is not a platform robot.

    A platform robot has every cable one span from a fixed anchor to an
    attachment on one moving body.
    """
    if not routes.single_span or not routes.route_ids:
        return None
    starts = {int(model.frames[int(ids[0])].parentJoint) for ids in routes.route_ids}
    ends = {int(model.frames[int(ids[-1])].parentJoint) for ids in routes.route_ids}
    if not (starts == {0} and len(ends) == 1 and 0 not in ends):
        return None
    frames = model.frames
    anchors = np.array([frames[int(ids[0])].placement.translation for ids in routes.route_ids])
    offsets = np.array([frames[int(ids[-1])].placement.translation for ids in routes.route_ids])
    offsets_t = np.ascontiguousarray(offsets.T)
    anchors.flags.writeable = offsets_t.flags.writeable = False
    return PlatformFrames(ends.pop(), anchors, offsets_t)


def platform_geometry(
    model: pin.Model,
    data: pin.Data,
    qs: FloatArray,
    platform: PlatformFrames,
    jacobian: bool = True,
) -> PlatformGeometry:
    """Anchors, attachments, lever arms and (with ``jacobian``) the platform Jacobian at ``qs``."""
    joint, anchors, offsets_t = platform
    n, nv = len(qs), int(model.nv)
    placement = np.empty((n, 4, 4))
    jac = np.empty((n, 6, nv)) if jacobian else None
    if jac is not None:
        lwa = pin.LOCAL_WORLD_ALIGNED
        for k in range(n):
            pin.computeJointJacobians(model, data, qs[k])
            placement[k] = data.oMi[joint].homogeneous
            jac[k] = pin.getJointJacobian(model, data, joint, lwa).reshape(6, nv)
    else:
        for k in range(n):
            pin.forwardKinematics(model, data, qs[k])
            placement[k] = data.oMi[joint].homogeneous
    lever = np.matmul(placement[:, :3, :3], offsets_t).transpose(0, 2, 1)
    origin = placement[:, :3, 3]
    return PlatformGeometry(anchors, origin[:, None, :] + lever, lever, origin, jac)


def platform_pose(
    model: pin.Model, data: pin.Data, q: FloatArray, platform: PlatformFrames
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Anchors, attachments, lever arms ``(m, 3)`` [m] and J^T ``(nv, 6)`` at one ``(nq,)`` q.

    :func:`platform_geometry` of one configuration without the batch axis,
    with the platform Jacobian transposed: what a control loop needs every
    cycle, at a fraction of the batched call's overhead.
    """
    joint, anchors, offsets_t = platform
    pin.computeJointJacobians(model, data, q)
    placement = data.oMi[joint].homogeneous  # one copy of the joint's placement
    lever = (placement[:3, :3] @ offsets_t).T
    jac = pin.getJointJacobian(model, data, joint, pin.LOCAL_WORLD_ALIGNED)
    return anchors, lever + placement[:3, 3], lever, jac.reshape(6, int(model.nv)).T


def wrench_matrix(
    model: pin.Model,
    data: pin.Data,
    qs: FloatArray,
    platform: PlatformFrames,
    routes: RouteIndex,
) -> FloatArray:
    """Structure (wrench) matrices ``(n, 6, m)`` of a platform robot.

    Column i is the wrench on the platform of a unit tension in straight
    cable i, in the CASPR/WireX convention: world-frame force
    ``u_i = (A_i - B_i)/|A_i - B_i|`` (toward the anchor) on top, and its
    moment ``(B_i - p) x u_i`` about the platform origin p below [m].
    ``W @ t`` is the cable wrench on the platform [N, N m]; the cable
    Jacobian is ``-W^T E(q)`` with E the map from joint velocities to the
    platform's (v, omega).

    Raises:
        ConfigurationError: A cable of zero length (its direction is undefined).
    """
    geo = platform_geometry(model, data, qs, platform, jacobian=False)
    delta = geo.anchor - geo.attach
    length = np.sqrt(np.einsum("nmk,nmk->nm", delta, delta))
    routes.check_lengths(length)
    u = delta / length[..., None]
    return np.concatenate([u, np.cross(geo.lever, u)], axis=2).transpose(0, 2, 1)
