"""Placements, positions and Jacobians of one frame of a robot at a batch of configurations.

Each function takes, as Pinocchio's algorithms do, the model, the data it
fills (the robot's scratch) and checked ``(n, nq)`` configurations, then the
frame id;
:class:`~cablekit.robots.CableRobot` resolves the frame name, checks q and
calls them.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from cablekit.arrays import FloatArray

__all__ = ["frame_jacobian", "frame_placement", "frame_position"]


def frame_placement(model: pin.Model, data: pin.Data, qs: FloatArray, frame: int) -> list[pin.SE3]:
    """Placement ``oMf`` of frame ``frame`` in the world, one copy per sample."""
    out = []
    for qi in qs:
        pin.framesForwardKinematics(model, data, qi)
        out.append(pin.SE3(data.oMf[frame]))
    return out


def frame_position(model: pin.Model, data: pin.Data, qs: FloatArray, frame: int) -> FloatArray:
    """World position of frame ``frame`` ``(n, 3)`` [m]."""
    out = np.empty((len(qs), 3))
    for k, qi in enumerate(qs):
        pin.framesForwardKinematics(model, data, qi)
        out[k] = data.oMf[frame].translation
    return out


def frame_jacobian(
    model: pin.Model,
    data: pin.Data,
    qs: FloatArray,
    frame: int,
    reference: pin.ReferenceFrame,
) -> FloatArray:
    """Frame Jacobian ``(n, 6, nv)`` in ``reference``, linear rows first."""
    out = np.empty((len(qs), 6, int(model.nv)))
    for k, qi in enumerate(qs):
        pin.computeJointJacobians(model, data, qi)
        pin.updateFramePlacements(model, data)
        out[k] = pin.getFrameJacobian(model, data, frame, reference)
    return out
