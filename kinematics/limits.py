"""Velocity, acceleration and jerk limits of a move: the one value every planner takes.

:class:`TrajectoryLimits` bundles the five bounds of a jerk-limited
rest-to-rest move (as ruckig's ``InputParameter`` bundles its limits), checked
once at construction. Every planner accepts it as ``limits=``:
:func:`~cablekit.kinematics.s_curve`, :func:`~cablekit.kinematics.plan_s_curve`,
:func:`~cablekit.kinematics.polynomial_s_curve`, the streams' ``SCurveInput``
and :func:`~cablekit.kinematics.plan_arm_move`::

    limits = TrajectoryLimits(v_max=4e-3, a_max=1e-2, j_max=1e-1)  # [m/s, m/s^2, m/s^3]
    move = s_curve(0.01, limits=limits)

The planners' keyword arguments ``v_max, a_max, j_max, a_max_dec, j_max_dec``
keep working; :func:`resolve_limits` turns either spelling into one value and
refuses a call that gives both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from cablekit.arrays import FloatArray
from cablekit.errors import TrajectoryError

__all__ = ["LIMIT_NAMES", "Limit", "TrajectoryLimits", "resolve_limits"]

#: One limit: a number (every axis) or one number per axis.
Limit = float | tuple[float, ...]
#: The fields of :class:`TrajectoryLimits`, in order, with their units.
LIMIT_NAMES = ("v_max", "a_max", "j_max", "a_max_dec", "j_max_dec")
_UNITS = ("u/s", "u/s^2", "u/s^3", "u/s^2", "u/s^3")


def _limit(name: str, value: object, unit: str, context: str) -> Limit:
    """``value`` as a float or a tuple of floats, each finite and > 0."""
    if type(value) is float and 0.0 < value < math.inf:
        return value  # the common case, without numpy or the message
    valid = f"a finite number > 0 [{unit}]"
    if isinstance(value, bool):
        raise TrajectoryError(name, value, valid, context)
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TrajectoryError(name, value, f"{valid} or a 1-D array of them", context) from None
    if arr.ndim > 1:
        raise TrajectoryError(
            name, f"array of shape {arr.shape}", "a number or a 1-D array (one per axis)", context
        )
    bad = ~(np.isfinite(arr) & (arr > 0))
    if bad.any():
        shown = arr[bad].flat[0] if arr.ndim else float(arr)
        raise TrajectoryError(name, float(shown), valid, context)
    return float(arr) if arr.ndim == 0 else tuple(float(x) for x in arr)


@dataclass(frozen=True)
class TrajectoryLimits:
    """The limits of a jerk-limited rest-to-rest move, common or per axis.

    Units follow the distance unit ``u`` of the move (m for cables, rad for
    joints). Each limit is a number (every axis) or a 1-D sequence with one
    number per axis (the cables of a robot); :meth:`per_axis` broadcasts them
    to a planner's axes. Values are stored as a float or a tuple of floats, so
    the object is immutable, hashable and compares by value.

    Attributes:
        v_max: Velocity limit [u/s], finite and > 0.
        a_max: Acceleration limit [u/s^2], finite and > 0.
        j_max: Jerk limit while accelerating [u/s^3], finite and > 0.
        a_max_dec: Deceleration limit [u/s^2], finite and > 0; ``None`` (the
            default) -> ``a_max``.
        j_max_dec: Jerk limit while decelerating [u/s^3], finite and > 0;
            ``None`` (the default) -> ``j_max``.

    Raises:
        TrajectoryError: A limit that is not a finite number > 0 (or an array of
            them) or an array that is not 1-D; the message names the field, its
            value and the valid range.
    """

    v_max: Limit
    a_max: Limit
    j_max: Limit
    a_max_dec: Limit | None = None
    j_max_dec: Limit | None = None

    def __post_init__(self) -> None:
        for name, unit in zip(LIMIT_NAMES, _UNITS):
            value = getattr(self, name)
            if value is None:  # a_max_dec, j_max_dec: the accelerating half's limit
                value = getattr(self, name[: -len("_dec")])
            object.__setattr__(self, name, _limit(name, value, unit, "TrajectoryLimits"))

    def values(self) -> tuple[Limit, Limit, Limit, Limit, Limit]:
        """``(v_max, a_max, j_max, a_max_dec, j_max_dec)`` [u/s, u/s^2, u/s^3, u/s^2, u/s^3]."""
        return (self.v_max, self.a_max, self.j_max, self.a_max_dec, self.j_max_dec)  # type: ignore[return-value]

    def per_axis(self, axes: int | None, context: str = "") -> dict[str, FloatArray]:
        """Each limit as an array for ``axes`` axes: 0-d (common) or ``(axes,)``.

        Args:
            axes: Number of axes, or ``None`` for a single (scalar) axis.
            context: The planner, named in the error message.

        Raises:
            TrajectoryError: A per-axis limit whose length is not ``axes``.
        """
        out = {}
        for name, value in zip(LIMIT_NAMES, self.values()):
            arr = np.asarray(value, dtype=float)
            if arr.ndim and (axes is None or arr.shape != (axes,)):
                want = "a number" if axes is None else f"a number or an array of shape ({axes},)"
                raise TrajectoryError(name, f"array of shape {arr.shape}", want, context)
            out[name] = arr
        return out

    def scalars(self, context: str = "", unit: str = "u") -> tuple[float, ...]:
        """The five limits as floats, for a planner whose limits are common to all axes.

        Raises:
            TrajectoryError: A per-axis limit.
        """
        out = []
        for name, value, dim in zip(LIMIT_NAMES, self.values(), _UNITS):
            if not isinstance(value, float):
                raise TrajectoryError(
                    name,
                    f"array of shape ({len(value)},)",
                    f"a number [{unit}{dim[1:]}], common to every axis",
                    context,
                )
            out.append(value)
        return tuple(out)

    def scaled(self, factor: float) -> TrajectoryLimits:
        """Every limit times ``factor`` [-] (> 0): the limits of a re-timed move."""
        scale = np.asarray(factor, dtype=float)
        return TrajectoryLimits(
            *(
                factor * x if isinstance(x, float) else tuple(scale * np.asarray(x))
                for x in self.values()
            )
        )


def resolve_limits(
    limits: TrajectoryLimits | None,
    keywords: dict[str, ArrayLike | None],
    context: str,
    unit: str = "u",
) -> TrajectoryLimits:
    """One :class:`TrajectoryLimits` from a planner's ``limits=`` or its keyword limits.

    Args:
        limits: The value the caller passed as ``limits=``, or ``None``.
        keywords: The planner's keyword limits by name (``None`` when not given).
        context: The planner, named in the error message.
        unit: The distance unit in the message (``"m"`` for cables).

    Raises:
        TrajectoryError: Both spellings, neither, a ``limits`` that is not a
            :class:`TrajectoryLimits`, or a bad value (the message names the
            keyword and its valid range).
    """
    given = [name for name, value in keywords.items() if value is not None]
    if limits is not None:
        if not isinstance(limits, TrajectoryLimits):
            raise TrajectoryError("limits", limits, "a TrajectoryLimits or None", context)
        if given:
            raise TrajectoryError(
                "limits",
                limits,
                f"either limits=TrajectoryLimits(...) or the keywords {', '.join(given)}, not both",
                context,
            )
        return limits
    for name in LIMIT_NAMES[:3]:
        if keywords.get(name) is None:
            raise TrajectoryError(
                name, None, "a finite number > 0, or limits=TrajectoryLimits(...)", context
            )
    try:
        return TrajectoryLimits(**keywords)  # type: ignore[arg-type]
    except TrajectoryError as exc:  # the same message, in the planner's name and unit
        raise TrajectoryError(exc.name, exc.value, exc.valid.replace("[u", f"[{unit}"), context)
