"""The platform of a forward-kinematics problem: its mass, its weight's wrench, its size.

Everything here follows from the robot alone (no cable model): the mass and
centre of mass of the platform body, the weight's wrench about the platform
origin with its twist derivative, the robot's size (the scale of the
multi-start and of "distinct" equilibria) and the configuration space.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from cablekit.arrays import FloatArray
from cablekit.kinematics.batch_linalg import row_norm
from cablekit.kinematics.configuration_space import ConfigurationSpace
from cablekit.robots.robot import CableRobot

__all__ = ["Platform"]


class Platform:
    """The moving body of a platform robot, as the forward solvers need it.

    Args:
        robot: A platform robot whose mass is all on the platform body.
    """

    def __init__(self, robot: CableRobot) -> None:
        self.robot = robot
        rmodel = robot.model
        self.joint = robot.platform_joint()
        self.mass = float(sum(rmodel.inertias[j].mass for j in range(rmodel.njoints)))
        self.com_local = np.array(rmodel.inertias[self.joint].lever)
        self.weight = self.mass * np.array(rmodel.gravity.linear)  # (3,) [N]
        self.space = ConfigurationSpace(rmodel)
        #: Newton in the platform twist (exact everywhere) for a 6-DOF platform
        self.twist = robot.nv == 6
        neutral = robot.platform_geometry(robot.neutral(), jacobian=False)
        self.size = float(np.ptp(neutral.anchor, axis=0).max()) or 1.0
        #: weights c with R com = sum_i c_i lever_i (exact when the COM is a
        #: combination of the attachment offsets), else None
        self.com_weights: FloatArray | None = None
        data = robot.scratch_data()
        pin.forwardKinematics(rmodel, data, robot.neutral())
        arm = data.oMi[self.joint].rotation @ self.com_local
        levers = neutral.lever[0].T  # (3, m)
        c = np.linalg.lstsq(levers, arm, rcond=None)[0]
        if np.abs(levers @ c - arm).max() <= 1e-12 * (self.size + row_norm(arm)):
            self.com_weights = c

    def gravity(self, qs: FloatArray, origin: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Weight wrench ``(n, 6)`` about the origin and its twist derivative ``(n, 6, 6)``."""
        return self.weight_at(self.com_arm(qs))

    def weight_wrench(self, lever: FloatArray, qs: FloatArray) -> tuple[FloatArray, FloatArray]:
        """:meth:`gravity` from the attachments' lever arms (the COM a combination of them)."""
        return self.weight_at(self.com_arm(qs, lever))

    def com_arm(self, qs: FloatArray, lever: FloatArray | None = None) -> FloatArray:
        """The COM from the platform origin ``(n, 3)`` [m] at ``qs``.

        From the attachments' lever arms ``lever`` ``(n, m, 3)`` where given
        and the COM is a combination of them, else by forward kinematics.
        """
        if lever is not None and self.com_weights is not None:  # R c = sum_i c_i R offset_i
            return np.asarray(np.einsum("m,nmk->nk", self.com_weights, lever))
        model, data, joint = self.robot.model, self.robot.scratch_data(), self.joint
        arm = np.empty((len(qs), 3))
        for k, q in enumerate(qs):
            pin.forwardKinematics(model, data, q)
            arm[k] = data.oMi[joint].rotation @ self.com_local
        return arm

    def weight_at(self, arm: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The weight's wrench ``(n, 6)`` with the COM at ``arm`` ``(n, 3)`` [m] from the origin.

        Also its twist derivative ``(n, 6, 6)``.
        """
        f = self.weight
        w = np.empty((len(arm), 6))
        w[:, :3] = f
        w[:, 3:] = np.cross(arm, f)
        # d((c - o) x f)/d theta = [f]x [c - o]x = (c - o) f^T - (f . (c - o)) I
        d = np.zeros((len(arm), 6, 6))
        d[:, 3:, 3:] = arm[:, :, None] * f[None, None, :]
        d[:, 3:, 3:] -= (arm @ f)[:, None, None] * np.eye(3)
        return w, d

    def placements(self, qs: FloatArray) -> FloatArray:
        """Platform origin and its axes scaled by the robot's size, ``(n, 4, 3)`` [m]."""
        model, data, joint = self.robot.model, self.robot.scratch_data(), self.joint
        out = np.empty((len(qs), 4, 3))
        for k, q in enumerate(qs):
            pin.forwardKinematics(model, data, q)
            placement = data.oMi[joint]
            out[k, 0] = placement.translation
            out[k, 1:] = placement.translation + self.size * placement.rotation.T
        return out

    def column_scale(self, lever: FloatArray) -> FloatArray:
        """Per-coordinate scale ``(nv,)``: 1 for translations, 1 / lever arm for rotations."""
        rmodel = self.robot.model
        arm = float(np.sqrt(np.einsum("...k,...k->...", lever, lever)).max(initial=0.0)) or 1.0
        out = np.ones(self.robot.nv)
        for j in range(1, rmodel.njoints):
            joint = rmodel.joints[j]
            if "R" in joint.shortname() and "P" not in joint.shortname():
                out[joint.idx_v : joint.idx_v + joint.nv] = 1.0 / arm
        return out
