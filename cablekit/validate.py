"""Validation of numeric arguments: tolerances, iteration counts, limits, work estimates.

The ground of the package: it knows numbers and names, never a robot (a
robot's own checks, such as ``CableRobot.check_tension_bounds``, call these).

Every check returns the value as a plain Python number and raises a
:class:`~cablekit.errors.CablekitError` whose message names the argument, its
value and the valid range. ``error`` picks the error class; it is called as
``error(name, value, valid)`` (the signature of
:class:`~cablekit.errors.ArgumentError`, :class:`~cablekit.errors.TrajectoryError`
and :class:`~cablekit.errors.AdmittanceError`).
"""

from __future__ import annotations

import math
import operator
import warnings
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, Protocol

from cablekit.errors import ArgumentError, CablekitError, TensionBoundsError, WorkTooLargeError

if TYPE_CHECKING:
    from cablekit.arrays import FloatArray

__all__ = [
    "MAX_WORK_BYTES",
    "MAX_WORK_SAMPLES",
    "cable_bounds",
    "check_work",
    "tension_bounds",
    "finite",
    "iterations",
    "nonnegative",
    "positive",
    "tolerance",
]

ErrorFactory = Callable[[str, object, str], CablekitError]

#: Largest number of samples a planner allocates [-].
MAX_WORK_SAMPLES = 10_000_000
#: Largest memory a planner allocates [bytes] (1 GB).
MAX_WORK_BYTES = 1_000_000_000


def _number(name: str, value: object, valid: str, error: ErrorFactory) -> float:
    if isinstance(value, bool):
        raise error(name, value, valid)
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise error(name, value, valid) from None


def _unit(unit: str) -> str:
    return f" [{unit}]" if unit else ""


def _checked(
    name: str,
    value: object,
    unit: str,
    error: ErrorFactory,
    bound: str,
    ok: Callable[[float], bool],
) -> float:
    """``value`` as a float, finite and satisfying ``ok``; ``bound`` says how in words."""
    if type(value) is float and math.isfinite(value) and ok(value):
        return value  # the common case, without building the message
    valid = f"a finite number{bound}{_unit(unit)}"
    x = _number(name, value, valid, error)
    if not (math.isfinite(x) and ok(x)):
        raise error(name, value, valid)
    return x


def finite(name: str, value: object, unit: str = "", error: ErrorFactory = ArgumentError) -> float:
    """``value`` as a float, which must be a finite number."""
    return _checked(name, value, unit, error, "", lambda x: True)


def positive(
    name: str, value: object, unit: str = "", error: ErrorFactory = ArgumentError
) -> float:
    """``value`` as a float, which must be finite and > 0."""
    return _checked(name, value, unit, error, " > 0", lambda x: x > 0.0)


def nonnegative(
    name: str, value: object, unit: str = "", error: ErrorFactory = ArgumentError
) -> float:
    """``value`` as a float, which must be finite and >= 0."""
    return _checked(name, value, unit, error, " >= 0", lambda x: x >= 0.0)


def tolerance(
    name: str, value: object, unit: str = "", error: ErrorFactory = ArgumentError
) -> float:
    """A convergence tolerance: finite and > 0."""
    return positive(name, value, unit, error)


def iterations(
    name: str,
    value: object,
    minimum: int = 1,
    maximum: int = 10_000_000,
    error: ErrorFactory = ArgumentError,
) -> int:
    """An iteration count: an integer with ``minimum <= value <= maximum``."""
    valid = f"an integer in [{minimum}, {maximum}]"
    if isinstance(value, bool):
        raise error(name, value, valid)
    try:
        count = operator.index(value)  # type: ignore[arg-type]
    except TypeError:
        x = _number(name, value, valid, error)
        if not (math.isfinite(x) and x == int(x)):
            raise error(name, value, valid) from None
        count = int(x)
    if not minimum <= count <= maximum:
        raise error(name, value, valid)
    return count


def check_work(
    what: str,
    samples: float,
    channels: int = 1,
    bytes_per_value: int = 8,
    arrays: int = 1,
    max_samples: float = MAX_WORK_SAMPLES,
    max_bytes: float = MAX_WORK_BYTES,
    hint: str = "",
) -> None:
    """Refuse work of ``samples`` x ``channels`` values before allocating it.

    Args:
        what: The request, in words (``"plan_arm_move: the move"``).
        samples: Estimated samples (e.g. duration / dt) [-]; NaN counts as too many.
        channels: Values per sample (cables, axes; for the memory) [-].
        bytes_per_value: Bytes per value [bytes].
        arrays: Arrays of that size allocated [-].
        max_samples: Largest number of samples allowed [-].
        max_bytes: Largest memory allowed [bytes].
        hint: What to change, appended to the message.

    Raises:
        WorkTooLargeError: The estimate is above a limit (or not a number).
    """
    values = float(samples) * max(1, channels)
    memory = values * bytes_per_value * max(1, arrays)
    if float(samples) <= max_samples and memory <= max_bytes:
        return
    more = f"; {hint}" if hint else ""
    raise WorkTooLargeError(
        "samples",
        float(samples),
        f"at most {max_samples:.3g} samples and {max_bytes / 1e9:.3g} GB; the estimate is "
        f"{float(samples):.3g} samples of {channels} values, {memory / 1e9:.3g} GB{more}",
        samples=float(samples),
        memory=memory,
        context=what,
    )


def cable_bounds(
    bounds: tuple[Any, Any],
    cable_names: Sequence[str],
    owner: str = "",
    *,
    finite_max: bool = False,
) -> tuple[FloatArray, FloatArray]:
    """``(t_min, t_max)`` as two ``(m,)`` arrays [N], one entry per cable of ``cable_names``.

    Each bound is a number or one per cable; valid: 0 <= t_min <= t_max, t_min
    finite (and t_max finite with ``finite_max``).

    Args:
        bounds: ``(t_min, t_max)`` [N], each a number or ``m`` numbers.
        cable_names: The ``m`` cables, in order (for the messages).
        owner: Who the cables belong to (a robot's name), prefixed to the messages.
        finite_max: Also refuse an infinite t_max.

    Raises:
        TensionBoundsError: Not two numbers or two ``(m,)`` sequences, or a
            cable whose bounds are not valid (the message names it).
    """
    import numpy as np

    at = f"{owner}: " if owner else ""
    m = len(cable_names)
    try:
        lo = np.broadcast_to(np.asarray(bounds[0], dtype=float), (m,)).copy()
        hi = np.broadcast_to(np.asarray(bounds[1], dtype=float), (m,)).copy()
    except (TypeError, ValueError, IndexError):
        raise TensionBoundsError(
            f"{at}tension_bounds must be (t_min, t_max), each a number or {m} numbers "
            f"[N]; got {bounds!r}"
        ) from None
    bad = np.isnan(lo) | np.isnan(hi) | (lo > hi) | (lo < 0) | np.isinf(lo)
    if finite_max:
        bad |= np.isinf(hi)
    if bad.any():
        i = int(np.argmax(bad))
        valid = (
            "0 <= t_min <= t_max, both finite"
            if finite_max
            else "0 <= t_min <= t_max, t_min finite"
        )
        raise TensionBoundsError(
            f"{at}cable {cable_names[i]!r}: t_min = {lo[i]} N > t_max = "
            f"{hi[i]} N or not valid; valid: {valid}"
            if lo[i] > hi[i]
            else f"{at}cable {cable_names[i]!r}: bounds ({lo[i]}, {hi[i]}) N are "
            f"not valid; valid: {valid}"
        )
    return lo, hi


class _Bounded(Protocol):
    """What :func:`tension_bounds` reads of a robot."""

    def check_tension_bounds(
        self, bounds: tuple[Any, Any] | None = None, *, finite_max: bool = False
    ) -> tuple[FloatArray, FloatArray]: ...


def tension_bounds(
    robot: _Bounded, bounds: tuple[Any, Any] | None, *, finite_max: bool = False
) -> tuple[FloatArray, FloatArray]:
    """Deprecated: use ``robot.check_tension_bounds(bounds)`` (or :func:`cable_bounds`).

    ``(t_min, t_max)`` as two ``(m,)`` arrays [N]; ``None``: the robot's own bounds.
    """
    warnings.warn(
        "cablekit.validate.tension_bounds is deprecated: use "
        "robot.check_tension_bounds(bounds, finite_max=...) (CableRobot.check_tension_bounds) "
        "or cablekit.validate.cable_bounds",
        DeprecationWarning,
        stacklevel=2,
    )
    return robot.check_tension_bounds(bounds, finite_max=finite_max)
