"""What a valid configuration of a robot is: shape, finiteness, range, unit blocks, gimbal lock.

A :class:`ConfigurationSpace` is built once per robot from its Pinocchio
model; :meth:`CableRobot.check_configuration
<cablekit.robots.CableRobot.check_configuration>` and every geometric method
validate their input with it. q is refused, never repaired: a quaternion that
is not of unit norm is an error, so that every result is of the configuration
the caller gave.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from cablekit.arrays import FloatArray
from cablekit.errors import ConfigurationError, FrameNotFoundError, GimbalLockError

__all__ = [
    "GIMBAL_TOLERANCE",
    "MAX_CONFIGURATION",
    "UNIT_TOLERANCE",
    "ConfigurationSpace",
    "UnitBlock",
]

#: Largest |q| entry [m or rad] a configuration may have: the URDF and spec coordinate bound.
#: Beyond it lengths overflow (q = 1e200 gave NaN) and an angle keeps under 1e-7 rad of resolution.
MAX_CONFIGURATION = 1e9
#: |cos(pitch)| below this is reported as gimbal lock [-].
GIMBAL_TOLERANCE = 1e-9
#: Largest accepted | |quaternion| - 1 | (or of a unit complex number (cos, sin)) in q [-].
UNIT_TOLERANCE = 1e-9

#: Joints whose q holds a unit-norm block: short name -> (offset in the joint's q, size, what).
_UNIT_BLOCKS = {
    "JointModelFreeFlyer": (3, 4, "quaternion (x, y, z, w)"),
    "JointModelSpherical": (0, 4, "quaternion (x, y, z, w)"),
    "JointModelPlanar": (2, 2, "unit complex number (cos, sin)"),
    "JointModelRUBX": (0, 2, "unit complex number (cos, sin)"),
    "JointModelRUBY": (0, 2, "unit complex number (cos, sin)"),
    "JointModelRUBZ": (0, 2, "unit complex number (cos, sin)"),
    "JointModelRevoluteUnboundedUnaligned": (0, 2, "unit complex number (cos, sin)"),
}


class UnitBlock(NamedTuple):
    """A part of q that must have unit norm (a quaternion, a (cos, sin) pair).

    Attributes:
        joint: The joint's name.
        start: Index of the block's first entry in q.
        stop: One past its last entry.
        what: What the block is (``"quaternion (x, y, z, w)"``, ...).
    """

    joint: str
    start: int
    stop: int
    what: str


def unit_blocks(model: pin.Model) -> tuple[UnitBlock, ...]:
    """The unit-norm blocks of the joints of ``model``, in q order."""
    blocks = []
    for name, joint in zip(list(model.names)[1:], list(model.joints)[1:]):
        block = _UNIT_BLOCKS.get(joint.shortname())
        if block is not None:
            offset, size, what = block
            start = int(joint.idx_q) + offset
            blocks.append(UnitBlock(name, start, start + size, what))
    return tuple(blocks)


def configuration_names(model: pin.Model) -> list[str]:
    """The name of each entry of q: its joint's, indexed for a multi-entry joint."""
    labels = []
    for name, joint in zip(list(model.names)[1:], list(model.joints)[1:]):
        labels += [name] if joint.nq == 1 else [f"{name}[{i}]" for i in range(joint.nq)]
    return labels


def multi_dof_joints(model: pin.Model) -> list[str]:
    """The joints that are not 1-DOF (nq = nv = 1), described for a message."""
    return [
        f"{name!r} ({joint.shortname()}, nq = {joint.nq}, nv = {joint.nv})"
        for name, joint in zip(list(model.names)[1:], list(model.joints)[1:])
        if not joint.nq == joint.nv == 1
    ]


def euler_pitch(
    model: pin.Model, owner: str, euler_joints: Sequence[str]
) -> tuple[int, str] | None:
    """Index in q and name of the pitch joint of ``euler_joints`` (yaw, pitch, roll), if any.

    Raises:
        ConfigurationError: Not 3 names, or the pitch joint has nq != 1.
        FrameNotFoundError: The pitch joint is not in the model.
    """
    if not euler_joints:
        return None
    if len(euler_joints) != 3:
        raise ConfigurationError(
            f"{owner}: euler_joints must name 3 joints (yaw, pitch, roll), got {list(euler_joints)}"
        )
    pitch = euler_joints[1]
    if not model.existJointName(pitch):
        names = list(model.names)[1:]
        raise FrameNotFoundError(pitch, names, context=f"{owner}: euler joint")
    joint = model.joints[model.getJointId(pitch)]
    if joint.nq != 1:
        raise ConfigurationError(f"{owner}: euler joint {pitch!r} must have nq = 1")
    return int(joint.idx_q), pitch


class ConfigurationSpace:
    """The checks of a robot's q, v, a and tau, built once from its model.

    Attributes:
        owner: The robot's name (every message starts with it).
        nq: Size of a configuration [-].
        nv: Size of a velocity [-].
        names: The name of each entry of q ``(nq,)``.
        unit_blocks: The parts of q that must have unit norm.
        rest: The rest configuration ``(nq,)`` [m, rad] (read-only).
        pitch: Index in q and name of the Euler pitch joint, or ``None``.
        multi_dof: The joints that are not 1-DOF, described (empty for a
            chain of revolute and prismatic joints).
        floating_base: The first joint is a free-flyer on the world.
    """

    def __init__(
        self,
        owner: str,
        model: pin.Model,
        neutral: Sequence[float] | None = None,
        euler_joints: Sequence[str] = (),
    ) -> None:
        """Read the checks of ``model``; check ``neutral`` and ``euler_joints``.

        Raises:
            ConfigurationError: ``neutral`` is not nq finite numbers with unit
                blocks of norm 1, or ``euler_joints`` do not fit the model.
            FrameNotFoundError: The Euler pitch joint is not in the model.
        """
        self.owner = owner
        self.nq, self.nv = int(model.nq), int(model.nv)
        self.names = configuration_names(model)
        self.unit_blocks = unit_blocks(model)
        self.rest = self._rest(model, neutral)
        self.rest.flags.writeable = False
        self.pitch = euler_pitch(model, owner, euler_joints)
        self.multi_dof = multi_dof_joints(model)
        joints = model.joints
        self.floating_base = (
            len(joints) > 1
            and joints[1].shortname() == "JointModelFreeFlyer"
            and int(model.parents[1]) == 0
        )

    def vectors(
        self, x: ArrayLike, size: int, what: str, limit: float = math.inf
    ) -> tuple[FloatArray, bool]:
        """Return ``x`` as ``(n, size)`` and whether it was batched; ``|x| <= limit``.

        Raises:
            ConfigurationError: Not numbers, the wrong shape, not finite or
                beyond ``limit`` (the message names the entry).
        """
        if (
            type(x) is np.ndarray
            and x.dtype == np.float64
            and x.shape == (size,)
            and size
            and math.isfinite(low := x.min())
            and math.isfinite(high := x.max())
            and -limit <= low
            and high <= limit
        ):
            return x.reshape(1, size), False  # one finite sample, as a control loop passes it
        try:
            arr = np.asarray(x, dtype=float)
        except (TypeError, ValueError):
            raise ConfigurationError(
                f"{self.owner}: {what} must be an array of numbers, got {type(x).__name__}"
            ) from None
        batched = arr.ndim == 2
        if arr.ndim not in (1, 2) or arr.shape[-1] != size:
            raise ConfigurationError(
                f"{self.owner}: {what} must have shape ({size},) or (n, {size}); got {arr.shape}"
            )
        arr2 = arr.reshape(-1, size)
        bad = ~np.isfinite(arr2)
        if bad.any():
            sample, index = (int(i) for i in np.argwhere(bad)[0])
            raise ConfigurationError(
                f"{self.owner}: {what} has a non-finite value ({arr2[sample, index]}) at "
                f"{self._at(batched, sample, size, index)}; every entry must be finite"
            )
        if not np.abs(arr2).max(initial=0.0) <= limit:
            sample, index = (int(i) for i in np.argwhere(np.abs(arr2) > limit)[0])
            raise ConfigurationError(
                f"{self.owner}: {what} = {arr2[sample, index]:g} at "
                f"{self._at(batched, sample, size, index)} is out of range; valid: |{what}| <= "
                f"{limit:g} [m or rad] (the coordinate range of a robot's frames)"
            )
        return arr2, batched

    def _at(self, batched: bool, sample: int, size: int, index: int) -> str:
        """``"sample k, index i ('name')"`` of an entry, for a message."""
        label = self.names[index] if size == self.nq else str(index)
        at = f"sample {sample}, " if batched else ""
        return f"{at}index {index} ({label!r})"

    def check_units(self, qs: FloatArray, batched: bool, what: str = "q") -> None:
        """Raise for a quaternion or (cos, sin) block of ``qs`` that is not of unit norm."""
        for block in self.unit_blocks:
            part = qs[:, block.start : block.stop]
            norm = np.sqrt(np.einsum("ni,ni->n", part, part))
            bad = np.abs(norm - 1.0) > UNIT_TOLERANCE
            if bad.any():
                k = int(np.argmax(bad))
                at = f" at sample {k}" if batched else ""
                raise ConfigurationError(
                    f"{self.owner}: {what}[{block.start}:{block.stop}] = {part[k].tolist()}, the "
                    f"{block.what} of joint {block.joint!r}, has norm {norm[k]:.12g}{at}; "
                    f"valid: norm 1 within {UNIT_TOLERANCE:g} (pinocchio.normalize(model, q) "
                    "makes it so; move on the manifold with pinocchio.integrate)"
                )

    def _rest(self, model: pin.Model, neutral: Sequence[float] | None) -> FloatArray:
        """The rest configuration ``(nq,)``: ``neutral`` checked, or Pinocchio's."""
        if neutral is None:
            return np.asarray(pin.neutral(model), dtype=float)
        try:
            q = np.array(neutral, dtype=float)  # a copy: the caller keeps theirs
        except (TypeError, ValueError):
            raise ConfigurationError(
                f"{self.owner}: neutral must be {self.nq} numbers, got {neutral!r}"
            ) from None
        if q.shape != (self.nq,):
            raise ConfigurationError(
                f"{self.owner}: neutral has {q.size} values; the model has nq = {self.nq}"
            )
        if not np.isfinite(q).all():
            raise ConfigurationError(
                f"{self.owner}: neutral {q.tolist()} has a non-finite value; every entry must "
                "be finite"
            )
        self.check_units(q.reshape(1, -1), False, "neutral")
        return q

    def check(self, q: ArrayLike) -> tuple[FloatArray, bool]:
        """``q`` as ``(n, nq)`` and whether it was batched (:meth:`CableRobot.check_configuration`).

        Raises:
            ConfigurationError: Wrong shape, NaN or infinity, an entry beyond
                :data:`MAX_CONFIGURATION`, or a unit block whose norm is not 1.
            GimbalLockError: The Euler pitch joint at +-pi/2.
        """
        qs, batched = self.vectors(q, self.nq, "q", MAX_CONFIGURATION)
        if self.unit_blocks:
            self.check_units(qs, batched)
        if self.pitch is not None:
            index, name = self.pitch
            if len(qs) == 1:
                if abs(math.cos(qs[0, index])) < GIMBAL_TOLERANCE:
                    raise GimbalLockError(name, float(qs[0, index]), 0 if batched else None)
                return qs, batched
            pitch = qs[:, index]
            locked = np.abs(np.cos(pitch)) < GIMBAL_TOLERANCE
            if locked.any():
                k = int(np.argmax(locked))
                raise GimbalLockError(name, float(pitch[k]), k if batched else None)
        return qs, batched

    def check_with_velocity(
        self, q: ArrayLike, v: ArrayLike
    ) -> tuple[FloatArray, FloatArray, bool]:
        """``q`` ``(n, nq)``, ``v`` ``(n, nv)`` of the same batch, and whether it is one.

        Raises:
            ConfigurationError: Either does not check, or their batches differ.
        """
        qs, batched = self.check(q)
        return qs, self.same_batch(v, q, qs, batched, "v"), batched

    def same_batch(
        self, x: ArrayLike, q: ArrayLike, qs: FloatArray, batched: bool, what: str
    ) -> FloatArray:
        """A velocity-sized ``x`` (``v``, ``a``) as ``(n, nv)``, of the batch of checked ``q``.

        Raises:
            ConfigurationError: ``x`` does not check, or its batch is not that of ``q``.
        """
        xs, x_batched = self.vectors(x, self.nv, what)
        if len(xs) != len(qs) or x_batched != batched:
            raise ConfigurationError(
                f"{self.owner}: {what} has shape {np.shape(x)}; it must match q, shape "
                f"{np.shape(q)[:-1]} + ({self.nv},)"
            )
        return xs

    def require_one_dof(self) -> None:
        """Raise unless every joint is 1-DOF (what the point Hessians need).

        Raises:
            ConfigurationError: The model has a multi-DOF joint (the message lists them).
        """
        if self.multi_dof:
            raise ConfigurationError(
                f"{self.owner}: point Hessians need a chain of 1-DOF joints (nq = nv, "
                f"revolute/prismatic); this model has multi-DOF joints: "
                f"{', '.join(self.multi_dof)}"
            )
