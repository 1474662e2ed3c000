"""The checks of :func:`~cablekit.control.simulation.simulate`'s problem arguments."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from cablekit.arrays import FloatArray
from cablekit.control.simulation.dynamics import External
from cablekit.errors import ArgumentError, ConfigurationError
from cablekit.robots.robot import CableRobot


def check_times(t: ArrayLike) -> FloatArray:
    """The output times ``(n,)`` [s]: at least 2, finite and strictly increasing."""
    try:
        times = np.asarray(t, dtype=float)
    except (TypeError, ValueError):
        raise ArgumentError("t", t, "an array of at least 2 increasing times [s]") from None
    if times.ndim != 1 or len(times) < 2:
        raise ArgumentError(
            "t", f"shape {times.shape}", "a 1-D array of at least 2 increasing times [s]"
        )
    bad = ~np.isfinite(times)
    if bad.any():
        i = int(np.argmax(bad))
        raise ArgumentError(f"t[{i}]", float(times[i]), "finite times [s]")
    steps = np.diff(times)
    if not (steps > 0).all():
        i = int(np.argmin(steps > 0))
        raise ArgumentError(
            f"t[{i + 1}]",
            float(times[i + 1]),
            f"strictly increasing times [s] (t[{i}] = {float(times[i])!r})",
        )
    return times


def check_unstretched(robot: CableRobot, unstretched: ArrayLike, n: int) -> FloatArray:
    """Unstretched lengths ``(m,)`` or ``(n, m)`` [m], finite and > 0."""
    m = robot.num_cables
    valid = f"unstretched lengths [m], finite and > 0, of shape ({m},) or ({n}, {m})"
    try:
        rest = np.asarray(unstretched, dtype=float)
    except (TypeError, ValueError):
        raise ArgumentError("unstretched", unstretched, valid) from None
    if rest.shape not in ((m,), (n, m)):
        raise ArgumentError("unstretched", f"shape {rest.shape}", valid)
    bad = ~(np.isfinite(rest) & (rest > 0))
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        cable = robot.cable_names[idx[-1]]
        at = f"sample {idx[0]}, " if rest.ndim == 2 else ""
        raise ArgumentError(f"unstretched ({at}cable {cable!r})", float(rest[idx]), valid)
    return rest


def check_damping(robot: CableRobot, damping: ArrayLike) -> FloatArray:
    """Dashpot coefficients ``(m,)`` [N s/m], finite and >= 0."""
    m = robot.num_cables
    valid = f"cable dashpot coefficients [N s/m], finite and >= 0: a scalar or ({m},)"
    try:
        c = np.asarray(damping, dtype=float)
    except (TypeError, ValueError):
        raise ArgumentError("damping", damping, valid) from None
    if c.shape not in ((), (m,)):
        raise ArgumentError("damping", f"shape {c.shape}", valid)
    c = np.broadcast_to(c, (m,)).copy()
    bad = ~(np.isfinite(c) & (c >= 0))
    if bad.any():
        i = int(np.argmax(bad))
        raise ArgumentError(f"damping (cable {robot.cable_names[i]!r})", float(c[i]), valid)
    return c


def initial_state(
    robot: CableRobot, q0: ArrayLike, v0: ArrayLike | None
) -> tuple[FloatArray, FloatArray]:
    """``(q0, v0)`` as ``(nq,)`` and ``(nv,)`` arrays (v0 None: at rest).

    Raises:
        ConfigurationError: A batch, the wrong shape or a non-finite entry.
    """
    q, batched = robot.check_configuration(q0)
    if batched:
        raise ConfigurationError(f"{robot.name}: q0 must have shape ({robot.nq},), got (1, ...)")
    q = q[0].copy()
    v = np.zeros(robot.nv)
    if v0 is not None:
        v_arr, v_batched = robot.check_velocity(v0, "v0")
        if v_batched:
            raise ConfigurationError(f"{robot.name}: v0 must have shape ({robot.nv},)")
        v = v_arr[0].copy()
    return q, v


def external_force(
    robot: CableRobot, external: ArrayLike | External | None
) -> FloatArray | External | None:
    """``external`` as a callable, an ``(nv,)`` force [N, N m] or None.

    Raises:
        ConfigurationError: A constant of the wrong shape or not finite.
    """
    if callable(external):
        return external
    if external is None:
        return None
    e, e_batched = robot.check_velocity(external, "external")
    if e_batched:
        raise ConfigurationError(f"{robot.name}: external must have shape ({robot.nv},)")
    return np.asarray(e[0])
