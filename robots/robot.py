"""The :class:`CableRobot`: a Pinocchio model plus the cables routed through its frames."""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Hashable, Sequence
from pathlib import Path
from typing import NamedTuple, TypeVar, cast

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from cablekit import validate
from cablekit.arrays import FloatArray
from cablekit.errors import ConfigurationError, FrameNotFoundError, GimbalLockError
from cablekit.robots.spec import Cable, HardwareSpec, RobotKind, check_cables, invalid_gravity
from cablekit.robots.urdf import build_model

#: Largest |q| entry [m or rad] a configuration may have: the URDF and spec coordinate bound.
#: Beyond it lengths overflow (q = 1e200 gave NaN) and an angle keeps under 1e-7 rad of resolution.
MAX_CONFIGURATION = 1e9

__all__ = [
    "CableRobot",
    "PlatformGeometry",
    "RouteSegments",
    "SpanGeometry",
    "UnitBlock",
    "point_hessians",
]

_T = TypeVar("_T")

#: |cos(pitch)| below this is reported as gimbal lock [-].
GIMBAL_TOLERANCE = 1e-9
#: A route segment shorter than this has no direction [m].
MIN_SEGMENT = 1e-12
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

    frames: NDArray[np.int_]
    seg_a: NDArray[np.int_]
    seg_b: NDArray[np.int_]
    seg_cable: NDArray[np.int_]
    incidence: FloatArray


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
    cable: NDArray[np.int_]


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


class CableRobot:
    """A rigid-body model (Pinocchio) with cables routed through its frames.

    Every geometric method accepts one configuration ``q`` of shape ``(nq,)``
    or a batch of shape ``(n, nq)`` and returns results with the same leading
    axis. Straight-line cable geometry: a cable's length is the sum of the
    distances between consecutive route frames.

    Attributes:
        model: The Pinocchio model (world z up, gravity set from the spec).
        data: A Pinocchio data for ``model``, used by the methods below.
        name: Robot name.
        cables: The cables in spec order.
        urdf_path: The URDF file, or ``None`` for a model built from text.
        hardware: The spec's ``[hardware]`` table (drives and sensors), or ``None``.
        kind: :attr:`RobotKind.PLATFORM` or :attr:`RobotKind.SERIAL` (a ``str``
            enum: ``robot.kind == "platform"`` works).
        unit_blocks: The parts of q that must have unit norm (the quaternion
            of a floating base or ball joint, the (cos, sin) of a continuous
            joint); :meth:`check_configuration` refuses q where one does not.

    A model whose q is not a vector space (a floating base, ``nq = nv + 1``)
    works with every method: configurations are ``(nq,)``, velocities,
    Jacobian columns and generalized forces ``(nv,)`` in Pinocchio's tangent
    space (a floating base's linear and angular velocity in its own frame),
    so ``J[:, k]`` is the derivative of the lengths along
    ``pinocchio.integrate(model, q, t * e_k)``. Point Hessians refuse it.
    """

    def __init__(
        self,
        model: pin.Model,
        cables: Sequence[Cable] = (),
        *,
        name: str | None = None,
        gravity: float = 9.81,
        neutral: Sequence[float] | None = None,
        euler_joints: Sequence[str] = (),
        urdf_path: Path | None = None,
        hardware: HardwareSpec | None = None,
        kind: RobotKind | str | None = None,
    ) -> None:
        """Wrap ``model`` and check that every cable's route frames exist.

        Args:
            model: Pinocchio model; its gravity is set to ``-gravity`` along z.
            cables: Cables routed through frames of ``model``.
            name: Robot name (defaults to the model's name).
            gravity: Magnitude of gravity along world -z [m/s^2].
            neutral: Rest configuration (defaults to Pinocchio's neutral).
            euler_joints: (yaw, pitch, roll) joint names; configurations with
                the pitch at +-pi/2 raise :class:`GimbalLockError`.
            urdf_path: Where the model came from.
            hardware: The rig's drives and sensors (the spec's ``[hardware]``).
            kind: ``"platform"`` or ``"serial"``; ``None`` derives it from the
                geometry: ``"platform"`` when every cable is one span from a
                world-fixed frame to a frame on one moving body
                (:attr:`is_platform`), else ``"serial"``.

        Raises:
            FrameNotFoundError: A route names a frame the model lacks.
            SpecError: Duplicate cable names.
            ConfigurationError: ``neutral`` or ``euler_joints`` do not fit the
                model, or ``kind`` is unknown or ``"platform"`` for a robot
                that is not one.
        """
        problem = invalid_gravity(gravity)
        if problem:
            raise ConfigurationError(f"{name or model.name}: {problem}")
        if model.nq == 0:
            raise ConfigurationError(
                f"{name or model.name}: the model has no moving joint (nq = 0); a cable robot "
                "needs at least one"
            )
        self.model = model
        self.model.gravity.linear = np.array([0.0, 0.0, -float(gravity)])
        self.data = model.createData()
        self._scratch = threading.local()
        self.name = name or model.name
        self.unit_blocks = self._find_unit_blocks()
        self.urdf_path = urdf_path
        self.cables = check_cables(cables)
        self.hardware = hardware
        self.frame_names = [f.name for f in model.frames]
        self._route_ids = [
            np.array([self.frame_id(f, context=f"{self.name}: cable {c.name!r}") for f in c.route])
            for c in self.cables
        ]
        self._build_segments()
        self._neutral = self._initial_neutral(neutral)
        self._pitch = self._euler_pitch(euler_joints)
        self._platform: int | None = None
        self._derived: dict[Hashable, object] = {}
        self._is_platform: bool | None = None
        self._platform_data: tuple[int, FloatArray, FloatArray] | None = None
        self.kind = self._check_kind(kind)

    def _check_kind(self, kind: RobotKind | str | None) -> RobotKind:
        if kind is None:
            return RobotKind.PLATFORM if self.is_platform else RobotKind.SERIAL
        try:
            checked = RobotKind(kind)
        except ValueError:
            raise ConfigurationError(
                f"{self.name}: kind = {kind!r} is invalid; valid: "
                + ", ".join(repr(k.value) for k in RobotKind)
            ) from None
        if checked is RobotKind.PLATFORM and not self.is_platform:
            raise ConfigurationError(
                f"{self.name}: kind = 'platform' but the cables are not those of a platform "
                "(every cable one span from a world-fixed frame to a frame on one moving body); "
                "valid: 'serial'"
            )
        return checked

    @classmethod
    def from_urdf(
        cls,
        urdf: str | Path,
        cables: Sequence[Cable] = (),
        *,
        name: str | None = None,
        gravity: float = 9.81,
        neutral: Sequence[float] | None = None,
        euler_joints: Sequence[str] = (),
        floating_base: bool = False,
    ) -> CableRobot:
        """Build a robot from a URDF file path or URDF XML text.

        ``floating_base=True`` attaches the URDF's root link to the world by
        a free-flyer joint ``"root_joint"`` (:func:`cablekit.robots.urdf.build_model`).
        """
        model, path = build_model(urdf, floating_base=floating_base)
        return cls(
            model,
            cables,
            name=name,
            gravity=gravity,
            neutral=neutral,
            euler_joints=euler_joints,
            urdf_path=path,
        )

    # -- structure ---------------------------------------------------------

    def _build_segments(self) -> None:
        """Index every route segment once, for vectorised geometry."""
        used = sorted({int(i) for ids in self._route_ids for i in ids})
        self._used_frames = np.array(used, dtype=int)
        parents = [int(self.model.frames[f].parentJoint) for f in used]
        offsets = np.array([self.model.frames[f].placement.translation for f in used]).reshape(
            -1, 3
        )
        self._moving_joints = sorted({j for j in parents if j > 0})
        group = {j: g for g, j in enumerate(self._moving_joints)}
        self._moving_frames = np.array([k for k, j in enumerate(parents) if j > 0], dtype=int)
        self._fixed_frames = np.array([k for k, j in enumerate(parents) if j == 0], dtype=int)
        self._moving_group = np.array([group[j] for j in parents if j > 0], dtype=int)
        self._moving_offset = offsets[self._moving_frames].reshape(-1, 3)
        # frames of the universe: their placement is already in the world frame
        self._fixed_position = offsets[self._fixed_frames].reshape(-1, 3)
        slot = {fid: k for k, fid in enumerate(used)}
        # Each cable's route as indices into the used frames, winch end first.
        self._route_slots = [
            np.array([slot[int(f)] for f in ids], dtype=int) for ids in self._route_ids
        ]
        empty = np.zeros(0, dtype=int)
        self._seg_a = np.concatenate([r[:-1] for r in self._route_slots] or [empty])
        self._seg_b = np.concatenate([r[1:] for r in self._route_slots] or [empty])
        self._seg_cable = np.concatenate(
            [np.full(len(r) - 1, c, dtype=int) for c, r in enumerate(self._route_slots)] or [empty]
        )
        incidence = np.zeros((len(self.cables), len(self._seg_a)))
        incidence[self._seg_cable, np.arange(len(self._seg_a))] = 1.0
        self._incidence = incidence

    def _find_unit_blocks(self) -> tuple[UnitBlock, ...]:
        blocks = []
        for name, joint in zip(list(self.model.names)[1:], list(self.model.joints)[1:]):
            block = _UNIT_BLOCKS.get(joint.shortname())
            if block is not None:
                offset, size, what = block
                start = int(joint.idx_q) + offset
                blocks.append(UnitBlock(name, start, start + size, what))
        return tuple(blocks)

    @property
    def floating_base(self) -> bool:
        """True when the model's first joint is a free-flyer on the world (a floating base)."""
        joints = self.model.joints
        return (
            len(joints) > 1
            and joints[1].shortname() == "JointModelFreeFlyer"
            and int(self.model.parents[1]) == 0
        )

    def _check_units(self, qs: FloatArray, batched: bool, what: str = "q") -> None:
        """Raise for a quaternion or (cos, sin) block of ``qs`` that is not of unit norm."""
        for block in self.unit_blocks:
            part = qs[:, block.start : block.stop]
            norm = np.sqrt(np.einsum("ni,ni->n", part, part))
            bad = np.abs(norm - 1.0) > UNIT_TOLERANCE
            if bad.any():
                k = int(np.argmax(bad))
                at = f" at sample {k}" if batched else ""
                raise ConfigurationError(
                    f"{self.name}: {what}[{block.start}:{block.stop}] = {part[k].tolist()}, the "
                    f"{block.what} of joint {block.joint!r}, has norm {norm[k]:.12g}{at}; "
                    f"valid: norm 1 within {UNIT_TOLERANCE:g} (pinocchio.normalize(model, q) "
                    "makes it so; move on the manifold with pinocchio.integrate)"
                )

    def _initial_neutral(self, neutral: Sequence[float] | None) -> FloatArray:
        if neutral is None:
            return np.asarray(pin.neutral(self.model), dtype=float)
        try:
            q = np.asarray(neutral, dtype=float)
        except (TypeError, ValueError):
            raise ConfigurationError(
                f"{self.name}: neutral must be {self.model.nq} numbers, got {neutral!r}"
            ) from None
        if q.shape != (self.model.nq,):
            raise ConfigurationError(
                f"{self.name}: neutral has {q.size} values; the model has nq = {self.model.nq}"
            )
        if not np.isfinite(q).all():
            raise ConfigurationError(
                f"{self.name}: neutral {q.tolist()} has a non-finite value; every entry must be "
                "finite"
            )
        self._check_units(q.reshape(1, -1), False, "neutral")
        return q

    def _euler_pitch(self, euler_joints: Sequence[str]) -> tuple[int, str] | None:
        """Index in q and name of the pitch joint of ``euler_joints``, if any."""
        if not euler_joints:
            return None
        if len(euler_joints) != 3:
            raise ConfigurationError(
                f"{self.name}: euler_joints must name 3 joints (yaw, pitch, roll), "
                f"got {list(euler_joints)}"
            )
        pitch = euler_joints[1]
        if not self.model.existJointName(pitch):
            names = list(self.model.names)[1:]
            raise FrameNotFoundError(pitch, names, context=f"{self.name}: euler joint")
        joint = self.model.joints[self.model.getJointId(pitch)]
        if joint.nq != 1:
            raise ConfigurationError(f"{self.name}: euler joint {pitch!r} must have nq = 1")
        return int(joint.idx_q), pitch

    @property
    def route_segments(self) -> RouteSegments:
        """The segment index of the cable routes (what the geometry sums over)."""
        return RouteSegments(
            self._used_frames, self._seg_a, self._seg_b, self._seg_cable, self._incidence
        )

    @property
    def nq(self) -> int:
        """Size of a configuration vector."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Size of a velocity vector."""
        return int(self.model.nv)

    @property
    def num_cables(self) -> int:
        """Number of cables m."""
        return len(self.cables)

    @property
    def cable_names(self) -> list[str]:
        """Cable names in spec order."""
        return [c.name for c in self.cables]

    @property
    def joint_names(self) -> list[str]:
        """Names of the joints, in q order (the universe excluded)."""
        return list(self.model.names)[1:]

    @property
    def gravity(self) -> float:
        """Magnitude of gravity along world -z [m/s^2]."""
        return float(-self.model.gravity.linear[2])

    @property
    def tension_bounds(self) -> tuple[FloatArray, FloatArray]:
        """Lower and upper tension bounds of every cable, each ``(m,)`` [N] (read-only)."""
        return self.derived("tension_bounds", self._tension_bounds)

    def _tension_bounds(self) -> tuple[FloatArray, FloatArray]:
        lo = np.array([c.tension_min for c in self.cables])
        hi = np.array([c.tension_max for c in self.cables])
        lo.flags.writeable = hi.flags.writeable = False
        return lo, hi

    def check_tension_bounds(
        self, bounds: tuple[ArrayLike, ArrayLike] | None = None, *, finite_max: bool = False
    ) -> tuple[FloatArray, FloatArray]:
        """``(t_min, t_max)`` as two ``(m,)`` arrays [N]; ``None``: :attr:`tension_bounds`.

        Each bound is a number or one per cable; valid: 0 <= t_min <= t_max,
        t_min finite (and t_max finite with ``finite_max``).

        Raises:
            TensionBoundsError: Not two numbers or two ``(m,)`` sequences, or a
                cable whose bounds are not valid (the message names it).
        """
        if bounds is None:
            return self.tension_bounds
        return validate.cable_bounds(bounds, self.cable_names, self.name, finite_max=finite_max)

    def derived(self, key: Hashable, build: Callable[[], _T]) -> _T:
        """A value derived from this robot's model and cables, built on first use.

        The model and cables do not change after construction, so what is
        computed from them alone (a cable model built from the spec, bound
        arrays) is kept with the robot instead of being rebuilt per call.
        """
        try:
            return cast(_T, self._derived[key])
        except KeyError:
            value = self._derived[key] = build()
            return value

    def __getstate__(self) -> dict[str, object]:
        """Pickle without the per-thread scratch (a Dask worker builds its own)."""
        state = dict(self.__dict__)
        del state["_scratch"]
        return state

    def __setstate__(self, state: dict[str, object]) -> None:
        self.__dict__.update(state)
        self._scratch = threading.local()

    def scratch_data(self) -> pin.Data:
        """Pinocchio ``Data`` for the work of one call, one per thread.

        Each routine that takes it fills what it reads (kinematics, Jacobians,
        dynamics) before reading it, so nothing one call leaves in it changes
        a later result; read it only inside the call that filled it. Users
        who want to keep Pinocchio results create their own with
        ``robot.model.createData()``.
        """
        data = getattr(self._scratch, "data", None)
        if data is None:
            data = self._scratch.data = self.model.createData()
        return data

    def neutral(self) -> FloatArray:
        """Rest configuration, shape ``(nq,)``."""
        return self._neutral.copy()

    def frame_id(self, frame: str, context: str = "") -> int:
        """Index of the frame called ``frame``.

        Raises:
            FrameNotFoundError: No such frame; the message lists close matches.
        """
        if not isinstance(frame, str) or not self.model.existFrame(frame):
            raise FrameNotFoundError(str(frame), self.frame_names, context=context or self.name)
        return int(self.model.getFrameId(frame))

    def cable_route(self, cable: str) -> tuple[str, ...]:
        """Frame names of the route of the cable called ``cable``."""
        for c in self.cables:
            if c.name == cable:
                return c.route
        raise FrameNotFoundError(cable, self.cable_names, context=f"{self.name}: cable")

    def __repr__(self) -> str:
        """Short description."""
        return (
            f"CableRobot({self.name!r}, nq={self.nq}, nv={self.nv}, "
            f"cables={self.num_cables}, frames={len(self.frame_names)})"
        )

    # -- input checking ----------------------------------------------------

    def _check(
        self, x: ArrayLike, size: int, what: str, limit: float = math.inf
    ) -> tuple[FloatArray, bool]:
        """Return ``x`` as ``(n, size)`` and whether it was batched; ``|x| <= limit``."""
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
                f"{self.name}: {what} must be an array of numbers, got {type(x).__name__}"
            ) from None
        batched = arr.ndim == 2
        if arr.ndim not in (1, 2) or arr.shape[-1] != size:
            raise ConfigurationError(
                f"{self.name}: {what} must have shape ({size},) or (n, {size}); got {arr.shape}"
            )
        arr2 = arr.reshape(-1, size)
        bad = ~np.isfinite(arr2)
        if bad.any():
            sample, index = (int(i) for i in np.argwhere(bad)[0])
            label = self.configuration_names[index] if size == self.nq else str(index)
            at = f"sample {sample}, " if batched else ""
            raise ConfigurationError(
                f"{self.name}: {what} has a non-finite value ({arr2[sample, index]}) at "
                f"{at}index {index} ({label!r}); every entry must be finite"
            )
        if not np.abs(arr2).max(initial=0.0) <= limit:
            sample, index = (int(i) for i in np.argwhere(np.abs(arr2) > limit)[0])
            label = self.configuration_names[index] if size == self.nq else str(index)
            at = f"sample {sample}, " if batched else ""
            raise ConfigurationError(
                f"{self.name}: {what} = {arr2[sample, index]:g} at {at}index {index} "
                f"({label!r}) is out of range; valid: |{what}| <= {limit:g} [m or rad] (the "
                "coordinate range of a robot's frames)"
            )
        return arr2, batched

    @property
    def configuration_names(self) -> list[str]:
        """The name of each entry of q ``(nq,)``: its joint's, indexed for a multi-entry joint.

        ``["root_joint[0]", ..., "root_joint[6]", "panda_joint1", ...]`` on a
        floating base; equal to :attr:`joint_names` when every joint has nq = 1.
        """
        labels = []
        for name, joint in zip(self.joint_names, list(self.model.joints)[1:]):
            labels += [name] if joint.nq == 1 else [f"{name}[{i}]" for i in range(joint.nq)]
        return labels

    def check_configuration(self, q: ArrayLike) -> tuple[FloatArray, bool]:
        """Validate ``q``: returns it as ``(n, nq)`` and whether it was batched.

        A quaternion or (cos, sin) block (:attr:`unit_blocks`) must have unit
        norm; it is refused, not normalized, so that every result is of the
        configuration the caller gave.

        Raises:
            ConfigurationError: Wrong shape, NaN or infinity, an entry beyond
                :data:`MAX_CONFIGURATION`, or a quaternion (cos, sin) block
                whose norm is not 1 (the message names the joint).
            GimbalLockError: The Euler pitch joint at +-pi/2.
        """
        qs, batched = self._check(q, self.nq, "q", MAX_CONFIGURATION)
        if self.unit_blocks:
            self._check_units(qs, batched)
        if self._pitch is not None:
            index, name = self._pitch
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

    def check_velocity(self, v: ArrayLike, what: str = "v") -> tuple[FloatArray, bool]:
        """Validate a velocity-sized vector (``v``, ``a``, ``tau``): ``(n, nv)``."""
        return self._check(v, self.nv, what)

    # -- kinematics --------------------------------------------------------

    def _fk(self, q: FloatArray) -> None:
        pin.framesForwardKinematics(self.model, self.data, q)

    def frame_placement(self, q: ArrayLike, frame: str) -> pin.SE3 | list[pin.SE3]:
        """Placement ``oMf`` of ``frame`` in the world (a list for a batch)."""
        fid = self.frame_id(frame)
        qs, batched = self.check_configuration(q)
        out = []
        for qi in qs:
            self._fk(qi)
            out.append(pin.SE3(self.data.oMf[fid]))
        return out if batched else out[0]

    def frame_position(self, q: ArrayLike, frame: str) -> FloatArray:
        """World position of ``frame`` [m]: ``(3,)`` or ``(n, 3)``."""
        fid = self.frame_id(frame)
        qs, batched = self.check_configuration(q)
        out = np.empty((len(qs), 3))
        for k, qi in enumerate(qs):
            self._fk(qi)
            out[k] = self.data.oMf[fid].translation
        return out if batched else out[0]

    def frame_jacobian(
        self,
        q: ArrayLike,
        frame: str,
        reference: pin.ReferenceFrame = pin.LOCAL_WORLD_ALIGNED,
    ) -> FloatArray:
        """Frame Jacobian ``(6, nv)`` (or ``(n, 6, nv)``), linear rows first."""
        fid = self.frame_id(frame)
        qs, batched = self.check_configuration(q)
        out = np.empty((len(qs), 6, self.nv))
        for k, qi in enumerate(qs):
            pin.computeJointJacobians(self.model, self.data, qi)
            pin.updateFramePlacements(self.model, self.data)
            out[k] = pin.getFrameJacobian(self.model, self.data, fid, reference)
        return out if batched else out[0]

    def _route_frames(
        self, qs: FloatArray, jacobians: bool, angular: bool = False
    ) -> tuple[FloatArray, FloatArray | None, FloatArray | None, FloatArray]:
        """Positions ``(n, F, 3)``, point Jacobians ``(n, F, 3, nv)`` of route frames.

        Frames are grouped by their parent joint: one joint placement and one
        joint Jacobian per moving joint, then p = o + R r and
        J_p = J_v - [p - o]x J_w for all its frames at once (what
        ``getFrameJacobian`` does frame by frame); frames fixed in the world
        are constants. With ``angular`` also the bodies' angular Jacobians
        ``(n, F, 3, nv)``; last the origins of the moving joints ``(n, G, 3)``
        (in the order of ``_moving_joints``).
        """
        n, joints, nv = len(qs), self._moving_joints, self.nv
        model, data = self.model, self.data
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
        group, moving = self._moving_group, self._moving_frames
        origin = placement[:, :, :3, 3]
        lever = np.einsum("nfij,fj->nfi", placement[:, group, :3, :3], self._moving_offset)
        pos = np.empty((n, len(self._used_frames), 3))
        pos[:, self._fixed_frames] = self._fixed_position
        pos[:, moving] = origin[:, group] + lever
        if not jacobians:
            return pos, None, None, origin
        jac_g = jac_joint[:, group]
        lx, ly, lz = (lever[:, :, i, None] for i in range(3))
        wx, wy, wz = (jac_g[:, :, 3 + i] for i in range(3))
        jac = np.zeros((n, len(self._used_frames), 3, nv))
        jac[:, moving, 0] = jac_g[:, :, 0] - (ly * wz - lz * wy)
        jac[:, moving, 1] = jac_g[:, :, 1] - (lz * wx - lx * wz)
        jac[:, moving, 2] = jac_g[:, :, 2] - (lx * wy - ly * wx)
        ang = None
        if angular:
            ang = np.zeros((n, len(self._used_frames), 3, nv))
            ang[:, moving] = jac_g[:, :, 3:]
        return pos, jac, ang, origin

    def span_geometry(
        self, q: ArrayLike, *, jacobians: bool = True, hessians: bool = False
    ) -> SpanGeometry:
        """End points, point Jacobians and (on request) point Hessians of every cable span.

        The one geometry path of cablekit: lengths, cable Jacobians, wrench
        matrices, inverse dynamics and stiffness all start here.

        Args:
            q: Configuration ``(nq,)`` or batch ``(n, nq)`` [m, rad].
            jacobians: Also compute the point Jacobians.
            hessians: Also compute the point Hessians (implies ``jacobians``;
                exact for chains of 1-DOF joints, which is what the arms are).

        Returns:
            A :class:`SpanGeometry` with a leading sample axis (n = 1 for one q).

        Raises:
            ConfigurationError: q of the wrong shape or not finite; Hessians
                asked of a model with multi-DOF joints.
        """
        qs, _ = self.check_configuration(q)
        return self._span_geometry(qs, jacobians or hessians, hessians)

    def _span_geometry(self, qs: FloatArray, jacobians: bool, hessians: bool) -> SpanGeometry:
        """:meth:`span_geometry` of validated ``(n, nq)`` configurations."""
        if hessians:
            multi = self.derived(
                "multi_dof_joints",
                lambda: [
                    f"{name!r} ({joint.shortname()}, nq = {joint.nq}, nv = {joint.nv})"
                    for name, joint in zip(self.joint_names, list(self.model.joints)[1:])
                    if not joint.nq == joint.nv == 1
                ],
            )
            if multi:
                raise ConfigurationError(
                    f"{self.name}: point Hessians need a chain of 1-DOF joints (nq = nv, "
                    f"revolute/prismatic); this model has multi-DOF joints: {', '.join(multi)}"
                )
        pos, jac, ang, _ = self._route_frames(qs, jacobians, angular=hessians)
        a, b = self._seg_a, self._seg_b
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
            cable=self._seg_cable,
        )

    @property
    def single_span(self) -> bool:
        """True when every cable is one free span (anchor to attachment)."""
        return len(self._seg_a) == len(self.cables)

    def platform_joint(self) -> int:
        """The joint that carries every cable's attachment (the platform body).

        Raises:
            ConfigurationError: The cables end on different bodies (a serial arm),
                or the robot has no cables.
        """
        if self._platform is None:
            ends = {int(self.model.frames[int(ids[-1])].parentJoint) for ids in self._route_ids}
            if len(ends) != 1 or 0 in ends:
                names = sorted(self.model.names[j] for j in ends)
                raise ConfigurationError(
                    f"{self.name}: a wrench matrix needs every cable to end on one moving body "
                    f"(a platform); the cables end on the bodies of joints {names}"
                )
            self._platform = ends.pop()
        return self._platform

    @property
    def is_platform(self) -> bool:
        """True for a platform robot: fixed anchors, attachments on one moving body."""
        if self._is_platform is None:
            self._is_platform = self._find_platform()
        return self._is_platform

    def _find_platform(self) -> bool:
        """Every cable one span from a fixed anchor to an attachment on one moving body."""
        if not self.single_span or not self.cables:
            return False
        starts = {int(self.model.frames[int(ids[0])].parentJoint) for ids in self._route_ids}
        ends = {int(self.model.frames[int(ids[-1])].parentJoint) for ids in self._route_ids}
        return starts == {0} and len(ends) == 1 and 0 not in ends

    def platform_geometry(self, q: ArrayLike, *, jacobian: bool = True) -> PlatformGeometry:
        """Anchors, attachments, lever arms and the platform Jacobian at ``q``.

        Raises:
            ConfigurationError: Not a platform robot (see :attr:`is_platform`),
                or q of the wrong shape or not finite.
        """
        qs, _ = self.check_configuration(q)
        return self._platform_geometry(qs, jacobian)

    def _platform_geometry(self, qs: FloatArray, jacobian: bool) -> PlatformGeometry:
        if self._platform_data is None:
            if not self.is_platform:
                raise ConfigurationError(
                    f"{self.name}: not a platform robot (every cable one span from a fixed "
                    "anchor to an attachment on one moving body); use span_geometry"
                )
            joint = self.platform_joint()
            frames = self.model.frames
            anchors = np.array(
                [frames[int(ids[0])].placement.translation for ids in self._route_ids]
            )
            offsets = np.array(
                [frames[int(ids[-1])].placement.translation for ids in self._route_ids]
            )
            self._platform_data = (joint, anchors, np.ascontiguousarray(offsets.T))
        joint, anchors, offsets_t = self._platform_data
        n, model, data, nv = len(qs), self.model, self.data, self.nv
        placement = np.empty((n, 4, 4))
        jac = np.empty((n, 6, self.nv)) if jacobian else None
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

    def platform_pose(self, q: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Anchors, attachments and lever arms ``(m, 3)`` [m] and J^T ``(nv, 6)`` at one q.

        :meth:`platform_geometry` of one configuration ``(nq,)`` without the
        batch axis, with the platform Jacobian transposed: what a control
        loop needs every cycle, at a fraction of the batched call's overhead.

        Raises:
            ConfigurationError: Not a platform robot, or q not one finite configuration.
        """
        qs, batched = self.check_configuration(q)
        if batched:
            raise ConfigurationError(
                f"{self.name}: platform_pose takes one configuration ({self.nq},); use "
                "platform_geometry for a batch"
            )
        if self._platform_data is None:
            self._platform_geometry(qs, jacobian=False)
        assert self._platform_data is not None
        joint, anchors, offsets_t = self._platform_data
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, q)
        placement = data.oMi[joint].homogeneous  # one copy of the joint's placement
        lever = (placement[:3, :3] @ offsets_t).T
        jac = pin.getJointJacobian(model, data, joint, pin.LOCAL_WORLD_ALIGNED)
        return anchors, lever + placement[:3, 3], lever, jac.reshape(6, self.nv).T

    def wrench_matrix(self, q: ArrayLike) -> FloatArray:
        """Structure (wrench) matrix of a platform robot: ``(6, m)`` or ``(n, 6, m)``.

        Column i is the wrench on the platform of a unit tension in straight
        cable i, in the CASPR/WireX convention: world-frame force
        ``u_i = (A_i - B_i)/|A_i - B_i|`` (toward the anchor) on top, and its
        moment ``(B_i - p) x u_i`` about the platform origin p below [m].
        ``W @ t`` is the cable wrench on the platform [N, N m]; the cable
        Jacobian is ``-W^T E(q)`` with E the map from joint velocities to the
        platform's (v, omega).

        Raises:
            ConfigurationError: Not a platform robot (see :meth:`platform_joint`),
                or a cable routed through more than two frames.
        """
        qs, batched = self.check_configuration(q)
        W = self._wrench_matrix(qs)
        return W if batched else W[0]

    def _wrench_matrix(self, qs: FloatArray) -> FloatArray:
        geo = self._platform_geometry(qs, jacobian=False)
        delta = geo.anchor - geo.attach
        length = np.sqrt(np.einsum("nmk,nmk->nm", delta, delta))
        self._check_lengths(length)
        u = delta / length[..., None]
        return np.concatenate([u, np.cross(geo.lever, u)], axis=2).transpose(0, 2, 1)

    def _segments(self, pos: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Segment vectors b - a ``(n, S, 3)`` and lengths ``(n, S)``; no zero length."""
        delta = pos[:, self._seg_b] - pos[:, self._seg_a]
        length = np.linalg.norm(delta, axis=-1)
        self._check_lengths(length)
        return delta, length

    def _check_lengths(self, length: FloatArray) -> None:
        """Raise for a span shorter than :data:`MIN_SEGMENT` (its direction is undefined)."""
        short = length < MIN_SEGMENT
        if short.any():
            k, s = (int(i) for i in np.argwhere(short)[0])
            cable = self.cables[int(self._seg_cable[s])]
            a = self.frame_names[int(self._used_frames[self._seg_a[s]])]
            b = self.frame_names[int(self._used_frames[self._seg_b[s]])]
            raise ConfigurationError(
                f"{self.name}: cable {cable.name!r} segment {a!r} -> {b!r} has length "
                f"{length[k, s]:.3g} m at sample {k}; its direction is undefined "
                f"(valid: > {MIN_SEGMENT} m)"
            )

    def route_points(self, q: ArrayLike) -> list[FloatArray]:
        """World positions of each cable's route frames [m].

        Returns:
            One array per cable, ``(k_i, 3)`` (or ``(n, k_i, 3)`` for a batch),
            winch end first.
        """
        qs, batched = self.check_configuration(q)
        pos, _, _, _ = self._route_frames(qs, jacobians=False)
        return [pos[:, r] if batched else pos[0, r] for r in self._route_slots]

    def cable_lengths(self, q: ArrayLike) -> FloatArray:
        """Straight-line path length of every cable [m]: ``(m,)`` or ``(n, m)``."""
        qs, batched = self.check_configuration(q)
        pos, _, _, _ = self._route_frames(qs, jacobians=False)
        _, seg_len = self._segments(pos)
        lengths = seg_len @ self._incidence.T
        return lengths if batched else lengths[0]

    def cable_jacobian(self, q: ArrayLike) -> FloatArray:
        """Cable length Jacobian ``J`` with ``dl/dt = J v``: ``(m, nv)`` or ``(n, m, nv)``.

        For each segment from frame a to frame b with unit vector u = (b - a)/|b - a|,
        the rate of its length is ``u . (v_b - v_a)``; a cable sums its segments.
        """
        qs, batched = self.check_configuration(q)
        pos, jac, _, _ = self._route_frames(qs, jacobians=True)
        assert jac is not None
        delta, seg_len = self._segments(pos)
        unit = delta / seg_len[..., None]
        djac = jac[:, self._seg_b] - jac[:, self._seg_a]
        seg_rows = np.einsum("nsk,nskv->nsv", unit, djac)
        out = np.einsum("ms,nsv->nmv", self._incidence, seg_rows)
        return out if batched else out[0]

    # -- dynamics ------------------------------------------------------------

    def mass_matrix(self, q: ArrayLike) -> FloatArray:
        """Joint-space mass matrix M(q) [kg, kg m, kg m^2]: ``(nv, nv)`` or ``(n, nv, nv)``."""
        qs, batched = self.check_configuration(q)
        out = np.empty((len(qs), self.nv, self.nv))
        for k, qi in enumerate(qs):
            upper = np.triu(pin.crba(self.model, self.data, qi))
            out[k] = upper + np.triu(upper, 1).T
        return out if batched else out[0]

    def coriolis_matrix(self, q: ArrayLike, v: ArrayLike) -> FloatArray:
        """Coriolis matrix C(q, v) with C v the Coriolis and centrifugal forces."""
        qs, vs, batched = self._qv(q, v)
        out = np.empty((len(qs), self.nv, self.nv))
        for k, (qi, vi) in enumerate(zip(qs, vs)):
            out[k] = pin.computeCoriolisMatrix(self.model, self.data, qi, vi)
        return out if batched else out[0]

    def generalized_gravity(self, q: ArrayLike) -> FloatArray:
        """Generalized gravity g(q) [N, N m]: ``(nv,)`` or ``(n, nv)``."""
        qs, batched = self.check_configuration(q)
        out = np.empty((len(qs), self.nv))
        for k, qi in enumerate(qs):
            out[k] = pin.computeGeneralizedGravity(self.model, self.data, qi)
        return out if batched else out[0]

    def nonlinear_effects(self, q: ArrayLike, v: ArrayLike) -> FloatArray:
        """C(q, v) v + g(q): ``(nv,)`` or ``(n, nv)``."""
        qs, vs, batched = self._qv(q, v)
        out = np.empty((len(qs), self.nv))
        for k, (qi, vi) in enumerate(zip(qs, vs)):
            out[k] = pin.nonLinearEffects(self.model, self.data, qi, vi)
        return out if batched else out[0]

    def rnea(self, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> FloatArray:
        """Inverse dynamics tau = M a + C v + g: ``(nv,)`` or ``(n, nv)``."""
        qs, vs, batched = self._qv(q, v)
        acc, a_batched = self.check_velocity(a, "a")
        if len(acc) != len(qs) or a_batched != batched:
            raise ConfigurationError(
                f"{self.name}: a has shape {np.shape(a)}; it must match q, shape {np.shape(q)[:-1]}"
                f" + ({self.nv},)"
            )
        out = np.empty((len(qs), self.nv))
        for k, (qi, vi, ai) in enumerate(zip(qs, vs, acc)):
            out[k] = pin.rnea(self.model, self.data, qi, vi, ai)
        return out if batched else out[0]

    def _qv(self, q: ArrayLike, v: ArrayLike) -> tuple[FloatArray, FloatArray, bool]:
        qs, batched = self.check_configuration(q)
        vs, v_batched = self.check_velocity(v)
        if len(vs) != len(qs) or v_batched != batched:
            raise ConfigurationError(
                f"{self.name}: v has shape {np.shape(v)}; it must match q, shape "
                f"{np.shape(q)[:-1]} + ({self.nv},)"
            )
        return qs, vs, batched
