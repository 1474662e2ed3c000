"""The cable routes of a robot, indexed once: frames, segments and their world positions.

A cable is an ordered list of route frames, winch end first; its straight
segments run between consecutive frames. :class:`RouteIndex` numbers every
route frame once and groups the frames by the joint that carries them, so
that the positions and point Jacobians of all of them cost one joint
placement and one joint Jacobian per moving joint and sample
(:meth:`RouteIndex.frames`): the shape every geometry path of the package has.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from cablekit.arrays import FloatArray, IntArray
from cablekit.errors import ConfigurationError

__all__ = ["MIN_SEGMENT", "RouteIndex", "RouteSegments"]

#: A route segment shorter than this has no direction [m].
MIN_SEGMENT = 1e-12


class RouteSegments(NamedTuple):
    """The straight segments of every cable route, indexed once per robot.

    Attributes:
        frames: ``(F,)`` frame ids of every route frame (each once).
        seg_a: ``(S,)`` index into ``frames`` of each segment's winch-side end.
        seg_b: ``(S,)`` index into ``frames`` of its other end.
        seg_cable: ``(S,)`` the cable each segment belongs to.
        incidence: ``(m, S)`` ones where a segment belongs to a cable, so that
            ``incidence @ per_segment`` sums segments into cables.
    """

    frames: IntArray
    seg_a: IntArray
    seg_b: IntArray
    seg_cable: IntArray
    incidence: FloatArray


class RouteIndex:
    """Every route frame once, the segments between them, and the frames' carrying joints.

    Built by the robot at construction and never changed (its arrays are
    read-only).

    Attributes:
        route_ids: One ``(k_i,)`` array of frame ids per cable, winch end first.
        used_frames: ``(F,)`` frame ids of every route frame, sorted.
        route_slots: One ``(k_i,)`` array per cable of indices into ``used_frames``.
        seg_a: ``(S,)`` index into ``used_frames`` of each segment's winch-side end.
        seg_b: ``(S,)`` index of its other end.
        seg_cable: ``(S,)`` the cable of each segment.
        incidence: ``(m, S)`` segment-to-cable sums.
        moving_joints: The joints that carry route frames, ascending.
        moving_frames: ``(F_m,)`` indices into ``used_frames`` of the frames on them.
        moving_group: ``(F_m,)`` index into ``moving_joints`` of each one's joint.
        moving_offset: ``(F_m, 3)`` each one's position in its joint's frame [m].
        fixed_frames: ``(F_f,)`` indices of the frames fixed in the world.
        fixed_position: ``(F_f, 3)`` their world positions [m].
    """

    def __init__(
        self,
        model: pin.Model,
        route_ids: Sequence[IntArray],
        owner: str,
        cable_names: Sequence[str],
    ) -> None:
        """Index the routes ``route_ids`` (frame ids of ``model``) of the cables ``cable_names``."""
        self.owner, self.cable_names = owner, list(cable_names)
        self.route_ids = list(route_ids)
        used = sorted({int(i) for ids in self.route_ids for i in ids})
        self.used_frames = np.array(used, dtype=int)
        self.used_names = [model.frames[f].name for f in used]
        parents = [int(model.frames[f].parentJoint) for f in used]
        offsets = np.array([model.frames[f].placement.translation for f in used]).reshape(-1, 3)
        self.moving_joints = sorted({j for j in parents if j > 0})
        group = {j: g for g, j in enumerate(self.moving_joints)}
        self.moving_frames = np.array([k for k, j in enumerate(parents) if j > 0], dtype=int)
        self.fixed_frames = np.array([k for k, j in enumerate(parents) if j == 0], dtype=int)
        self.moving_group = np.array([group[j] for j in parents if j > 0], dtype=int)
        self.moving_offset = offsets[self.moving_frames].reshape(-1, 3)
        # frames of the universe: their placement is already in the world frame
        self.fixed_position = offsets[self.fixed_frames].reshape(-1, 3)
        slot = {fid: k for k, fid in enumerate(used)}
        self.route_slots = [
            np.array([slot[int(f)] for f in ids], dtype=int) for ids in self.route_ids
        ]
        empty = np.zeros(0, dtype=int)
        self.seg_a = np.concatenate([r[:-1] for r in self.route_slots] or [empty])
        self.seg_b = np.concatenate([r[1:] for r in self.route_slots] or [empty])
        self.seg_cable = np.concatenate(
            [np.full(len(r) - 1, c, dtype=int) for c, r in enumerate(self.route_slots)] or [empty]
        )
        incidence = np.zeros((len(self.route_ids), len(self.seg_a)))
        incidence[self.seg_cable, np.arange(len(self.seg_a))] = 1.0
        self.incidence = incidence
        for array in (*self.route_ids, *self.route_slots, *vars(self).values()):
            if isinstance(array, np.ndarray):
                array.flags.writeable = False

    def segments(self) -> RouteSegments:
        """The public view of the index (:attr:`CableRobot.route_segments`)."""
        return RouteSegments(
            self.used_frames, self.seg_a, self.seg_b, self.seg_cable, self.incidence
        )

    @property
    def single_span(self) -> bool:
        """True when every cable is one free span (anchor to attachment)."""
        return len(self.seg_a) == len(self.route_ids)

    def frames(
        self,
        model: pin.Model,
        data: pin.Data,
        qs: FloatArray,
        jacobians: bool,
        angular: bool = False,
    ) -> tuple[FloatArray, FloatArray | None, FloatArray | None, FloatArray]:
        """Positions ``(n, F, 3)``, point Jacobians ``(n, F, 3, nv)`` of the route frames.

        Frames are grouped by their parent joint: one joint placement and one
        joint Jacobian per moving joint, then p = o + R r and
        J_p = J_v - [p - o]x J_w for all its frames at once (what
        ``getFrameJacobian`` does frame by frame); frames fixed in the world
        are constants. With ``angular`` also the bodies' angular Jacobians
        ``(n, F, 3, nv)``; last the origins of the moving joints ``(n, G, 3)``
        (in the order of ``moving_joints``).

        Args:
            model: The robot's model.
            data: Pinocchio data of ``model``, filled here (scratch).
            qs: Checked configurations ``(n, nq)`` [m, rad].
            jacobians: Also the point Jacobians (else None).
            angular: Also the angular Jacobians (with ``jacobians``).
        """
        n, joints, nv = len(qs), self.moving_joints, int(model.nv)
        placement = np.empty((n, len(joints), 4, 4))
        if jacobians:
            jac_joint = np.empty((n, len(joints), 6, nv))
            lwa = pin.LOCAL_WORLD_ALIGNED
            for k in range(n):
                pin.computeJointJacobians(model, data, qs[k])
                oMi = data.oMi
                for g, joint in enumerate(joints):
                    placement[k, g] = oMi[joint].homogeneous
                    jac_joint[k, g] = pin.getJointJacobian(model, data, joint, lwa).reshape(6, nv)
        else:
            for k in range(n):
                pin.forwardKinematics(model, data, qs[k])
                oMi = data.oMi
                for g, joint in enumerate(joints):
                    placement[k, g] = oMi[joint].homogeneous
        group, moving = self.moving_group, self.moving_frames
        origin = placement[:, :, :3, 3]
        lever = np.einsum("nfij,fj->nfi", placement[:, group, :3, :3], self.moving_offset)
        pos = np.empty((n, len(self.used_frames), 3))
        pos[:, self.fixed_frames] = self.fixed_position
        pos[:, moving] = origin[:, group] + lever
        if not jacobians:
            return pos, None, None, origin
        jac_g = jac_joint[:, group]
        lx, ly, lz = (lever[:, :, i, None] for i in range(3))
        wx, wy, wz = (jac_g[:, :, 3 + i] for i in range(3))
        jac = np.zeros((n, len(self.used_frames), 3, nv))
        jac[:, moving, 0] = jac_g[:, :, 0] - (ly * wz - lz * wy)
        jac[:, moving, 1] = jac_g[:, :, 1] - (lz * wx - lx * wz)
        jac[:, moving, 2] = jac_g[:, :, 2] - (lx * wy - ly * wx)
        ang = None
        if angular:
            ang = np.zeros((n, len(self.used_frames), 3, nv))
            ang[:, moving] = jac_g[:, :, 3:]
        return pos, jac, ang, origin

    def segment_vectors(self, pos: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Segment vectors b - a ``(n, S, 3)`` and lengths ``(n, S)`` [m]; no zero length."""
        delta = pos[:, self.seg_b] - pos[:, self.seg_a]
        length = np.linalg.norm(delta, axis=-1)
        self.check_lengths(length)
        return delta, length

    def check_lengths(self, length: FloatArray) -> None:
        """Raise for a span ``(n, S)`` shorter than :data:`MIN_SEGMENT` [m].

        Raises:
            ConfigurationError: A span's direction is undefined (the message
                names the cable, the frames and the sample).
        """
        short = length < MIN_SEGMENT
        if short.any():
            k, s = (int(i) for i in np.argwhere(short)[0])
            cable = self.cable_names[int(self.seg_cable[s])]
            a = self.used_names[int(self.seg_a[s])]
            b = self.used_names[int(self.seg_b[s])]
            raise ConfigurationError(
                f"{self.owner}: cable {cable!r} segment {a!r} -> {b!r} has length "
                f"{length[k, s]:.3g} m at sample {k}; its direction is undefined "
                f"(valid: > {MIN_SEGMENT} m)"
            )
