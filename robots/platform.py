"""Platform robots described by a table: one rigid body hung from cables with fixed anchors.

A :class:`PlatformBody` holds what the URDF of such a robot needs (anchors,
attachments, mass, centre of mass, inertia, the orientation convention and
the translation limits); :func:`cablekit.robots.generate.platform_urdf`
writes the URDF from it. Robot specs describe one in a ``[platform]`` table
(see :mod:`cablekit.robots.spec`).

Orientation conventions (:class:`Orientation`), the joint chain the URDF gets:

``"zyx"`` (cablekit's convention)
    ``x, y, z`` prismatic along world x, y, z, then ``yaw`` (about z),
    ``pitch`` (about y), ``roll`` (about x):
    q = [x, y, z, yaw, pitch, roll], R = Rz(yaw) Ry(pitch) Rx(roll).
``"xyz"`` (CASPR's ``SPATIAL_EULER_XYZ``)
    ``x, y, z`` prismatic, then ``rx`` (about x), ``ry`` (about y), ``rz``
    (about z): q = [x, y, z, rx, ry, rz], R = Rx(rx) Ry(ry) Rz(rz) -- the
    same q as CASPR's [x, y, z, alpha, beta, gamma].
``"none"`` (CASPR's ``T_XYZ``)
    ``x, y, z`` prismatic only: the platform translates and never rotates.

The middle rotation (``pitch``, ``ry``) is limited to +-pi/2 and a
configuration at +-pi/2 raises :class:`~cablekit.errors.GimbalLockError`.

Frames: cable i (1-based, spec order) runs from ``anchor_i`` (on the ground)
to ``attach_i`` (on the ``platform`` link).
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cablekit.errors import SpecError

__all__ = [
    "Orientation",
    "PlatformBody",
    "as_float",
    "check_inertia",
    "check_vec3",
    "default_translation_limit",
    "euler_xyz_to_zyx",
    "euler_zyx_to_xyz",
    "shown",
]

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]

#: Largest accepted |coordinate| of an anchor or attachment [m] (as the URDF check).
MAX_COORDINATE = 1e9


class Orientation(str, enum.Enum):
    """The rotation joints of a table-described platform (module docstring)."""

    ZYX = "zyx"
    XYZ = "xyz"
    NONE = "none"

    @property
    def rotation_joints(self) -> tuple[tuple[str, str], ...]:
        """(joint name, axis) of each revolute joint after x, y, z, in q order."""
        return _ROTATIONS[self]

    @property
    def euler_joints(self) -> tuple[str, ...]:
        """The joint triple whose middle joint must stay off +-pi/2 (empty for ``NONE``)."""
        return tuple(name for name, _ in _ROTATIONS[self])


_ROTATIONS = {
    Orientation.ZYX: (("yaw", "z"), ("pitch", "y"), ("roll", "x")),
    Orientation.XYZ: (("rx", "x"), ("ry", "y"), ("rz", "z")),
    Orientation.NONE: (),
}


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def as_float(value: object) -> float | None:
    """``value`` as a float, an integer beyond the float range as +-inf; ``None`` if not a number.

    TOML integers are unbounded (``mass = 1`` and 400 zeros): ``float()`` of
    one raises ``OverflowError``, so every range check of a spec number goes
    through here and sees an infinite value instead (bools are not numbers).
    """
    if not _is_number(value):
        return None
    try:
        return float(value)  # type: ignore[arg-type]
    except OverflowError:
        return math.inf if value > 0 else -math.inf  # type: ignore[operator]


def shown(value: object, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters for a message (a 400-digit integer)."""
    text = repr(value)
    return text if len(text) <= limit else f"{text[: limit - 3]}..."


def check_vec3(value: object, what: str, limit: float = MAX_COORDINATE) -> Vec3:
    """``value`` as 3 finite floats with ``|c| <= limit``.

    Raises:
        SpecError: Not a list of 3 finite numbers in range; names ``what``.
    """
    numbers = (
        [as_float(c) for c in value]
        if isinstance(value, Sequence) and not isinstance(value, (str, bytes))
        else []
    )
    if len(numbers) != 3 or not all(c is not None and abs(c) <= limit for c in numbers):
        raise SpecError(
            f"{what} = {shown(value)} is invalid; valid: [x, y, z], 3 finite numbers [m] with "
            f"|x|, |y|, |z| <= {limit:g}"
        )
    x, y, z = (float(c) for c in numbers)  # type: ignore[arg-type]
    return (x, y, z)


def check_inertia(value: object, what: str = "platform.inertia") -> Mat3:
    """An inertia [kg m^2] as a symmetric positive definite 3x3 tuple.

    Accepts a 3x3 nested list (symmetric) or 6 values in the order
    ``[ixx, iyy, izz, ixy, ixz, iyz]`` (CASPR's order).

    Raises:
        SpecError: Wrong shape, not finite, not symmetric or not positive definite.
    """
    flat = value if isinstance(value, Sequence) and not isinstance(value, (str, bytes)) else None
    matrix: list[list[float]] | None = None
    if flat is not None and len(flat) == 6 and all(_is_number(v) for v in flat):
        ixx, iyy, izz, ixy, ixz, iyz = (float(as_float(v)) for v in flat)  # type: ignore[arg-type]
        matrix = [[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]
    elif (
        flat is not None
        and len(flat) == 3
        and all(
            isinstance(row, Sequence)
            and not isinstance(row, (str, bytes))
            and len(row) == 3
            and all(_is_number(v) for v in row)
            for row in flat
        )
    ):
        matrix = [[float(as_float(v)) for v in row] for row in flat]  # type: ignore[arg-type]
    if matrix is None or not all(math.isfinite(v) for row in matrix for v in row):
        raise SpecError(
            f"{what} = {shown(value)} is invalid; valid: a 3x3 symmetric matrix [kg m^2] or 6 "
            "finite numbers [ixx, iyy, izz, ixy, ixz, iyz]"
        )
    array = np.array(matrix)
    if not np.allclose(array, array.T, rtol=1e-12, atol=0.0):
        raise SpecError(f"{what} = {matrix} is not symmetric; valid: I[i][j] == I[j][i]")
    moments = np.linalg.eigvalsh(array)
    if not moments[0] > 1e-12 * max(float(moments[-1]), 0.0):
        raise SpecError(
            f"{what} = {matrix} [kg m^2] is not positive definite (principal moments "
            f"{', '.join(f'{m:g}' for m in moments)}); valid: every principal moment > 0"
        )
    rows = [(r[0], r[1], r[2]) for r in matrix]
    return (rows[0], rows[1], rows[2])


def default_translation_limit(anchors: Sequence[Vec3]) -> tuple[Vec3, Vec3]:
    """The box spanned by the anchors and the world origin [m]: the default x, y, z limits."""
    points = np.vstack([np.asarray(anchors, dtype=float).reshape(-1, 3), np.zeros((1, 3))])
    lo, hi = points.min(axis=0), points.max(axis=0)
    return (
        (float(lo[0]), float(lo[1]), float(lo[2])),
        (float(hi[0]), float(hi[1]), float(hi[2])),
    )


@dataclass(frozen=True)
class PlatformBody:
    """What the URDF of a platform robot needs; validated at construction.

    Attributes:
        name: Robot name (the URDF's ``<robot name>``).
        anchors: ``(m,)`` world positions of the cable anchors (winch ends) [m].
        attachments: ``(m,)`` platform-frame positions of the attachments [m].
        mass: Platform mass [kg], > 0.
        com: Centre of mass in the platform frame [m].
        inertia: Rotational inertia about the centre of mass [kg m^2],
            symmetric positive definite.
        translation_limit: ``(lower, upper)`` bounds on x, y, z [m].
        orientation: The rotation joints (:class:`Orientation`).
    """

    name: str
    anchors: tuple[Vec3, ...]
    attachments: tuple[Vec3, ...]
    mass: float
    com: Vec3
    inertia: Mat3
    translation_limit: tuple[Vec3, Vec3]
    orientation: Orientation = Orientation.ZYX

    def __post_init__(self) -> None:
        """Check every field; raise :class:`SpecError` naming the bad one and the valid range."""
        if not isinstance(self.name, str) or not self.name:
            raise SpecError(f"platform name must be a non-empty string, got {self.name!r}")
        try:
            object.__setattr__(self, "orientation", Orientation(self.orientation))
        except ValueError:
            raise SpecError(
                f"platform.orientation = {self.orientation!r} is invalid; valid: "
                + ", ".join(repr(o.value) for o in Orientation)
            ) from None
        anchors = tuple(
            check_vec3(a, f"anchor of cable {i}") for i, a in enumerate(self.anchors, 1)
        )
        attachments = tuple(
            check_vec3(b, f"attachment of cable {i}") for i, b in enumerate(self.attachments, 1)
        )
        if not anchors or len(anchors) != len(attachments):
            raise SpecError(
                f"platform: {len(anchors)} anchors and {len(attachments)} attachments; valid: "
                "one anchor and one attachment per cable, at least one cable"
            )
        object.__setattr__(self, "anchors", anchors)
        object.__setattr__(self, "attachments", attachments)
        mass = as_float(self.mass)
        if mass is None or not (0 < mass < math.inf):
            raise SpecError(
                f"platform.mass = {shown(self.mass)} is invalid; valid: [kg] > 0, finite"
            )
        object.__setattr__(self, "mass", mass)
        object.__setattr__(self, "com", check_vec3(self.com, "platform.com"))
        object.__setattr__(self, "inertia", check_inertia(self.inertia))
        limit = self.translation_limit
        if not isinstance(limit, Sequence) or len(limit) != 2:
            raise SpecError(
                f"platform.translation_limit = {shown(limit)} is invalid; valid: "
                "[[x0, y0, z0], [x1, y1, z1]] [m]"
            )
        lo = check_vec3(limit[0], "platform.translation_limit[0]")
        hi = check_vec3(limit[1], "platform.translation_limit[1]")
        if not all(a < b for a, b in zip(lo, hi)):
            raise SpecError(
                f"platform.translation_limit = [{list(lo)}, {list(hi)}] is invalid; valid: "
                "lower < upper on each axis [m]"
            )
        object.__setattr__(self, "translation_limit", (lo, hi))

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The URDF's moving joints in q order."""
        return ("x", "y", "z", *self.orientation.euler_joints)


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def euler_xyz_to_zyx(angles: Sequence[float]) -> tuple[float, float, float]:
    """Convert CASPR's (alpha, beta, gamma) of R = Rx Ry Rz to cablekit's (yaw, pitch, roll) [rad].

    Returns the angles with Rz(yaw) Ry(pitch) Rx(roll) = Rx(alpha) Ry(beta)
    Rz(gamma), pitch in [-pi/2, pi/2].

    Raises:
        SpecError: The rotation is at the zyx gimbal lock (|pitch| = pi/2).
    """
    a, b, g = (float(x) for x in angles)
    r = _rx(a) @ _ry(b) @ _rz(g)
    if abs(r[2, 0]) >= 1.0 - 1e-12:
        raise SpecError(
            f"rotation Rx({a}) Ry({b}) Rz({g}) has pitch = +-pi/2 in the zyx convention "
            "(gimbal lock); valid: |R[2, 0]| < 1 (keep the xyz orientation)"
        )
    return (
        math.atan2(r[1, 0], r[0, 0]),
        -math.asin(max(-1.0, min(1.0, r[2, 0]))),
        math.atan2(r[2, 1], r[2, 2]),
    )


def euler_zyx_to_xyz(angles: Sequence[float]) -> tuple[float, float, float]:
    """Cablekit's (yaw, pitch, roll) as CASPR's (alpha, beta, gamma) [rad] (the inverse).

    Raises:
        SpecError: The rotation is at the xyz gimbal lock (|beta| = pi/2).
    """
    y, p, r_ = (float(x) for x in angles)
    r = _rz(y) @ _ry(p) @ _rx(r_)
    if abs(r[0, 2]) >= 1.0 - 1e-12:
        raise SpecError(
            f"rotation Rz({y}) Ry({p}) Rx({r_}) has beta = +-pi/2 in the xyz convention "
            "(gimbal lock); valid: |R[0, 2]| < 1"
        )
    return (
        math.atan2(-r[1, 2], r[2, 2]),
        math.asin(max(-1.0, min(1.0, r[0, 2]))),
        math.atan2(-r[0, 1], r[0, 0]),
    )
