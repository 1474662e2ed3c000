"""The :class:`CableRobot`: a Pinocchio model plus the cables routed through its frames.

The robot holds what it reads once at construction and never changes: the
model and the cables, the route index (:mod:`cablekit.robots.routes`), the
configuration checks (:mod:`cablekit.robots.configuration`) and, for a
platform robot, its constant frames (:mod:`cablekit.robots.platform_geometry`).
Its methods check their input and call the functions of those modules, of
:mod:`cablekit.robots.spans`, :mod:`cablekit.robots.frames` and
:mod:`cablekit.robots.dynamics`, with a Pinocchio data that belongs to the
call (:meth:`CableRobot.scratch_data`). The one cache is
:meth:`CableRobot.derived`.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Hashable, Sequence
from pathlib import Path
from typing import Any, TypeVar, cast

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from cablekit import validate
from cablekit.arrays import FloatArray
from cablekit.errors import ConfigurationError, FrameNotFoundError
from cablekit.robots import dynamics, frames, spans
from cablekit.robots import platform_geometry as plat
from cablekit.robots.configuration import (
    GIMBAL_TOLERANCE,
    MAX_CONFIGURATION,
    UNIT_TOLERANCE,
    ConfigurationSpace,
    UnitBlock,
)
from cablekit.robots.platform_geometry import PlatformGeometry
from cablekit.robots.routes import MIN_SEGMENT, RouteIndex, RouteSegments
from cablekit.robots.scratch import ThreadScratch
from cablekit.robots.spans import SpanGeometry, point_hessians
from cablekit.robots.spec import Cable, HardwareSpec, RobotKind, check_cables, invalid_gravity
from cablekit.robots.urdf import build_model

__all__ = [
    "GIMBAL_TOLERANCE",
    "MAX_CONFIGURATION",
    "MIN_SEGMENT",
    "UNIT_TOLERANCE",
    "CableRobot",
    "PlatformGeometry",
    "RouteSegments",
    "SpanGeometry",
    "UnitBlock",
    "point_hessians",
]

_T = TypeVar("_T")


class CableRobot:
    """A rigid-body model (Pinocchio) with cables routed through its frames.

    Every geometric method takes one configuration ``q`` ``(nq,)`` or a batch
    ``(n, nq)`` and returns results with the same leading axis; a cable's
    length is the sum of the straight distances between its route frames.
    On a floating base (``nq = nv + 1``) velocities, Jacobian columns and
    generalized forces are ``(nv,)`` in Pinocchio's tangent space (``J[:, k]``
    is the derivative along ``pinocchio.integrate(model, q, t * e_k)``).

    A robot never changes once built: setting an attribute raises
    ``AttributeError`` (:meth:`derived` relies on it), and no call leaves
    state that changes a later result (:meth:`scratch_data`).

    Attributes:
        model: The robot's own copy of the Pinocchio model (world z up); read-only.
        name: Robot name.
        cables: The cables in spec order, a tuple of frozen :class:`Cable`.
        urdf_path: The URDF file, or ``None`` for a model built from text.
        hardware: The spec's ``[hardware]`` table (drives and sensors), or ``None``.
        kind: A :class:`RobotKind` (a ``str`` enum: ``robot.kind == "platform"``).
        nq: Size of a configuration vector; nv: of a velocity vector.
        num_cables: Number of cables m.
        gravity: Magnitude of gravity along world -z [m/s^2].
        frame_names: Names of every frame of the model, in frame-id order.
        unit_blocks: The parts of q that must have unit norm (a quaternion,
            a (cos, sin) pair); :meth:`check_configuration` checks them.
        floating_base: The model's first joint is a free-flyer on the world.
        single_span: Every cable is one free span (anchor to attachment).
        is_platform: Every cable one span from a fixed anchor to one moving body.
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
        """Wrap a copy of ``model`` and check that every cable's route frames exist.

        Args:
            model: Pinocchio model (the robot's copy gets gravity ``-gravity`` along z).
            cables: Cables routed through frames of ``model``.
            name: Robot name (defaults to the model's name).
            gravity: Magnitude of gravity along world -z [m/s^2].
            neutral: Rest configuration (defaults to Pinocchio's neutral).
            euler_joints: (yaw, pitch, roll) joint names; configurations with
                the pitch at +-pi/2 raise :class:`GimbalLockError`.
            urdf_path: Where the model came from.
            hardware: The rig's drives and sensors (the spec's ``[hardware]``).
            kind: ``"platform"`` or ``"serial"``; ``None``: ``"platform"``
                when :attr:`is_platform`, else ``"serial"``.

        Raises:
            FrameNotFoundError: A route names a frame the model lacks.
            SpecError: Duplicate cable names.
            ConfigurationError: ``neutral``, ``euler_joints`` or ``kind`` do not fit.
        """
        problem = invalid_gravity(gravity)
        if problem:
            raise ConfigurationError(f"{name or model.name}: {problem}")
        if model.nq == 0:
            raise ConfigurationError(
                f"{name or model.name}: the model has no moving joint (nq = 0); a cable robot "
                "needs at least one"
            )
        self.model = model = model.copy()
        model.gravity.linear = np.array([0.0, 0.0, -float(gravity)])
        self.gravity = float(-model.gravity.linear[2])
        self._scratch = ThreadScratch(model)
        self.name = name or model.name
        self.urdf_path, self.hardware = urdf_path, hardware
        self.cables = check_cables(cables)
        self.num_cables = len(self.cables)
        self.frame_names = [f.name for f in model.frames]
        route_ids = [
            np.array([self.frame_id(f, context=f"{self.name}: cable {c.name!r}") for f in c.route])
            for c in self.cables
        ]
        self._routes = RouteIndex(model, route_ids, self.name, self.cable_names)
        self._space = space = ConfigurationSpace(self.name, model, neutral, euler_joints)
        self.nq, self.nv, self.unit_blocks = space.nq, space.nv, space.unit_blocks
        self.floating_base, self.single_span = space.floating_base, self._routes.single_span
        self._platform = plat.find_platform(model, self._routes)
        self.is_platform = self._platform is not None
        self._derived: dict[Hashable, object] = {}
        self.kind = plat.robot_kind(kind, self.is_platform, self.name)
        self._frozen = True

    def __setattr__(self, name: str, value: object) -> None:
        """Refuse to change an attribute once the robot is built."""
        if self.__dict__.get("_frozen"):
            raise AttributeError(
                f"CableRobot.{name} is read-only: a robot does not change after construction "
                "(build a new one)"
            )
        super().__setattr__(name, value)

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

    # -- what the robot is ---------------------------------------------------
    @property
    def route_segments(self) -> RouteSegments:
        """The segment index of the cable routes (what the geometry sums over)."""
        return self._routes.segments()

    @property
    def cable_names(self) -> list[str]:
        """Cable names in spec order."""
        return [c.name for c in self.cables]

    @property
    def joint_names(self) -> list[str]:
        """Names of the joints, in q order (the universe excluded)."""
        return list(self.model.names)[1:]

    @property
    def configuration_names(self) -> list[str]:
        """The name of each entry of q: its joint's, indexed for a multi-entry joint.

        ``["root_joint[0]", ..., "root_joint[6]", "panda_joint1", ...]`` on a
        floating base; equal to :attr:`joint_names` when every joint has nq = 1.
        """
        return list(self._space.names)

    @property
    def tension_bounds(self) -> tuple[FloatArray, FloatArray]:
        """Lower and upper tension bounds of every cable, each ``(m,)`` [N] (read-only)."""
        return self.derived("tension_bounds", lambda: tension_bounds(self.cables))

    def platform_joint(self) -> int:
        """The joint that carries every cable's attachment (the platform body).

        Raises:
            ConfigurationError: The cables end on different bodies, or there are none.
        """
        return plat.end_joint(self.model, self._routes, self.name)

    def neutral(self) -> FloatArray:
        """Rest configuration, shape ``(nq,)`` (a new array)."""
        return self._space.rest.copy()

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

    # -- the one cache and the per-call scratch ------------------------------
    def derived(self, key: Hashable, build: Callable[[], _T]) -> _T:
        """A value derived from this robot alone, built by ``build()`` on first use of ``key``.

        The robot's one cache, of values computed from its construction
        inputs only: the tension bounds (``"tension_bounds"``), the cable
        models of its cables (``("cable_model", name)``), a tool frame's IK
        solver (``("arm_ik", frame, elbow_frame)``) and rest rotation
        (``("ik_rest_rotation", frame)``). The key names the value and every
        input of ``build`` besides the robot. It is never invalidated: no
        attribute can be set (``model`` is the robot's own copy, ``cables``
        frozen), what is read from them is built once in ``__init__``, and
        changing ``model`` in place is not supported. The values are shared:
        treat them as read-only.
        """
        try:
            return cast(_T, self._derived[key])
        except KeyError:
            value = self._derived[key] = build()
            return value

    def scratch_data(self) -> pin.Data:
        """Pinocchio ``Data`` for the work of one call, one per thread.

        Each routine that takes it fills what it reads before reading it, so
        nothing one call leaves in it changes a later result; read it only in
        the call that filled it. To keep Pinocchio results, create your own
        data with ``robot.model.createData()``.
        """
        return self._scratch.data()

    @property
    def data(self) -> pin.Data:
        """Deprecated: the per-thread scratch data (:meth:`scratch_data`)."""
        warnings.warn(
            "CableRobot.data is deprecated: use robot.model.createData() for your own "
            "Pinocchio data",
            DeprecationWarning,
            stacklevel=2,
        )
        return self.scratch_data()

    # -- input checking (:mod:`cablekit.robots.configuration`) -----------------
    def check_configuration(self, q: ArrayLike) -> tuple[FloatArray, bool]:
        """Validate ``q``: returns it as ``(n, nq)`` and whether it was batched.

        A unit block (:attr:`unit_blocks`) of another norm is refused, not
        normalized: every result is of the configuration the caller gave.

        Raises:
            ConfigurationError: Wrong shape, NaN or infinity, an entry beyond
                :data:`MAX_CONFIGURATION`, or a unit block whose norm is not 1.
            GimbalLockError: The Euler pitch joint at +-pi/2.
        """
        return self._space.check(q)

    def check_velocity(self, v: ArrayLike, what: str = "v") -> tuple[FloatArray, bool]:
        """Validate a velocity-sized vector (``v``, ``a``, ``tau``): ``(n, nv)``."""
        return self._space.vectors(v, self.nv, what)

    def check_tension_bounds(
        self, bounds: tuple[ArrayLike, ArrayLike] | None = None, *, finite_max: bool = False
    ) -> tuple[FloatArray, FloatArray]:
        """``(t_min, t_max)`` as two ``(m,)`` arrays [N]; ``None``: :attr:`tension_bounds`.

        Each bound is a number or one per cable (:func:`cablekit.validate.cable_bounds`).

        Raises:
            TensionBoundsError: Not valid bounds (the message names the cable).
        """
        if bounds is None:
            return self.tension_bounds
        return validate.cable_bounds(bounds, self.cable_names, self.name, finite_max=finite_max)

    def _each(self, compute: Callable[..., Any], q: ArrayLike, *args: object) -> Any:
        """``compute(model, scratch, qs, *args)`` at checked q; one q: its sample, unbatched."""
        qs, batched = self.check_configuration(q)
        out = compute(self.model, self.scratch_data(), qs, *args)
        return out if batched else out[0]

    def _each_qv(self, compute: Callable[..., FloatArray], q: ArrayLike, v: ArrayLike) -> Any:
        """``compute(model, scratch, qs, vs)`` at checked q and v of one batch."""
        qs, vs, batched = self._space.check_with_velocity(q, v)
        out = compute(self.model, self.scratch_data(), qs, vs)
        return out if batched else out[0]

    # -- kinematics (:mod:`cablekit.robots.frames`, :mod:`cablekit.robots.spans`) ----
    def frame_placement(self, q: ArrayLike, frame: str) -> pin.SE3 | list[pin.SE3]:
        """Placement ``oMf`` of ``frame`` in the world (a list for a batch)."""
        return self._each(frames.frame_placement, q, self.frame_id(frame))

    def frame_position(self, q: ArrayLike, frame: str) -> FloatArray:
        """World position of ``frame`` [m]: ``(3,)`` or ``(n, 3)``."""
        return self._each(frames.frame_position, q, self.frame_id(frame))

    def frame_jacobian(
        self, q: ArrayLike, frame: str, reference: pin.ReferenceFrame = pin.LOCAL_WORLD_ALIGNED
    ) -> FloatArray:
        """Frame Jacobian ``(6, nv)`` (or ``(n, 6, nv)``), linear rows first."""
        return self._each(frames.frame_jacobian, q, self.frame_id(frame), reference)

    def span_geometry(
        self, q: ArrayLike, *, jacobians: bool = True, hessians: bool = False
    ) -> SpanGeometry:
        """End points, point Jacobians and (on request) point Hessians of every cable span.

        The one geometry path (:func:`cablekit.robots.spans.span_geometry`):
        lengths, cable Jacobians, wrench matrices, inverse dynamics and
        stiffness all start here. ``hessians`` implies ``jacobians``.

        Raises:
            ConfigurationError: q does not check; Hessians of multi-DOF joints.
        """
        qs, _ = self.check_configuration(q)
        if hessians:
            self._space.require_one_dof()
        data, jac = self.scratch_data(), jacobians or hessians
        return spans.span_geometry(self.model, data, qs, self._routes, jac, hessians)

    def route_points(self, q: ArrayLike) -> list[FloatArray]:
        """World positions [m] of each cable's route frames, ``(k_i, 3)`` or ``(n, k_i, 3)``."""
        qs, batched = self.check_configuration(q)
        points = spans.route_points(self.model, self.scratch_data(), qs, self._routes)
        return points if batched else [p[0] for p in points]

    def cable_lengths(self, q: ArrayLike) -> FloatArray:
        """Straight-line path length of every cable [m]: ``(m,)`` or ``(n, m)``."""
        return self._each(spans.cable_lengths, q, self._routes)

    def cable_jacobian(self, q: ArrayLike) -> FloatArray:
        """Cable length Jacobian ``J`` with ``dl/dt = J v``: ``(m, nv)`` or ``(n, m, nv)``."""
        return self._each(spans.cable_jacobian, q, self._routes)

    # -- a platform robot (:mod:`cablekit.robots.platform_geometry`) ----------
    def platform_geometry(self, q: ArrayLike, *, jacobian: bool = True) -> PlatformGeometry:
        """Anchors, attachments, lever arms and the platform Jacobian at ``q``.

        Raises:
            ConfigurationError: Not a platform robot, or q does not check.
        """
        qs, _ = self.check_configuration(q)
        platform = plat.required(self._platform, self.name)
        return plat.platform_geometry(self.model, self.scratch_data(), qs, platform, jacobian)

    def platform_pose(self, q: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Anchors, attachments, lever arms ``(m, 3)`` [m] and J^T ``(nv, 6)`` at one q.

        The control loop's :meth:`platform_geometry` (:func:`~.platform_geometry.platform_pose`).

        Raises:
            ConfigurationError: Not a platform robot, or q not one finite configuration.
        """
        qs, batched = self.check_configuration(q)
        if batched:
            raise ConfigurationError(
                f"{self.name}: platform_pose takes one configuration ({self.nq},); use "
                "platform_geometry for a batch"
            )
        return plat.platform_pose(
            self.model, self.scratch_data(), qs[0], plat.required(self._platform, self.name)
        )

    def wrench_matrix(self, q: ArrayLike) -> FloatArray:
        """Structure (wrench) matrix of a platform robot: ``(6, m)`` or ``(n, 6, m)``.

        Column i: cable i's unit vector toward its anchor over its moment about
        the platform origin (:func:`cablekit.robots.platform_geometry.wrench_matrix`).

        Raises:
            ConfigurationError: Not a platform robot, or a cable of zero length.
        """
        qs, batched = self.check_configuration(q)
        platform = plat.required(self._platform, self.name)
        W = plat.wrench_matrix(self.model, self.scratch_data(), qs, platform, self._routes)
        return W if batched else W[0]

    # -- dynamics (:mod:`cablekit.robots.dynamics`) ----------------------------
    def mass_matrix(self, q: ArrayLike) -> FloatArray:
        """Joint-space mass matrix M(q) [kg, kg m, kg m^2]: ``(nv, nv)`` or ``(n, nv, nv)``."""
        return self._each(dynamics.mass_matrix, q)

    def coriolis_matrix(self, q: ArrayLike, v: ArrayLike) -> FloatArray:
        """Coriolis matrix C(q, v) with C v the Coriolis and centrifugal forces."""
        return self._each_qv(dynamics.coriolis_matrix, q, v)

    def generalized_gravity(self, q: ArrayLike) -> FloatArray:
        """Generalized gravity g(q) [N, N m]: ``(nv,)`` or ``(n, nv)``."""
        return self._each(dynamics.generalized_gravity, q)

    def nonlinear_effects(self, q: ArrayLike, v: ArrayLike) -> FloatArray:
        """C(q, v) v + g(q): ``(nv,)`` or ``(n, nv)``."""
        return self._each_qv(dynamics.nonlinear_effects, q, v)

    def rnea(self, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> FloatArray:
        """Inverse dynamics tau = M a + C v + g: ``(nv,)`` or ``(n, nv)``."""
        qs, vs, batched = self._space.check_with_velocity(q, v)
        acc = self._space.same_batch(a, q, qs, batched, "a")
        out = dynamics.rnea(self.model, self.scratch_data(), qs, vs, acc)
        return out if batched else out[0]


def tension_bounds(cables: Sequence[Cable]) -> tuple[FloatArray, FloatArray]:
    """The tension bounds ``(t_min, t_max)`` of ``cables``, two read-only ``(m,)`` arrays [N]."""
    lo = np.array([c.tension_min for c in cables])
    hi = np.array([c.tension_max for c in cables])
    lo.flags.writeable = hi.flags.writeable = False
    return lo, hi
