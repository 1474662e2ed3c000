"""Inverse dynamics' inputs: the cable model, q, v, a, the bounds, the start and tau."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from cablekit.arrays import FloatArray
from cablekit.control.dynamics.result import CableModelKind, InverseDynamicsResult
from cablekit.errors import ConfigurationError
from cablekit.kinematics.cables import (
    CABLE_MODELS,
    CableModel,
    cable_model,
)
from cablekit.robots.robot import CableRobot


def _resolve_model(robot: CableRobot, name: str | CableModelKind | CableModel) -> CableModel:
    if isinstance(name, CableModel):
        _check_spans(robot, type(name))
        return name
    key = name if type(name) is str else str(getattr(name, "value", name))
    # built (and its spans checked) on first use, then kept with the robot
    return robot.derived(("cable_model", key), lambda: _build_model(robot, key))


def _build_model(robot: CableRobot, key: str) -> CableModel:
    cls = CABLE_MODELS.get(key)
    if cls is not None:
        _check_spans(robot, cls)
    return cable_model(key, robot.cables)


def _check_spans(robot: CableRobot, cls: type[CableModel]) -> None:
    """Raise for a model that needs single-span cables on a robot with routed ones."""
    if not cls.multi_span and not robot.single_span:
        lengths = {c.name: len(c.route) for c in robot.cables if len(c.route) != 2}
        first = next(iter(lengths))
        raise ConfigurationError(
            f"{robot.name}: the {cls.name!r} cable model needs one free span per cable (2 "
            f"route frames, anchor and attachment); cable {first!r} runs through "
            f"{lengths[first]} frames (valid models for routed cables: "
            f"{', '.join(sorted(k for k, c in CABLE_MODELS.items() if c.multi_span))})"
        )


def _check_inputs(
    robot: CableRobot, q: ArrayLike, v: ArrayLike, a: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray]:
    qs, _ = robot.check_configuration(q)
    n = len(qs)
    nv = robot.nv
    if (
        n == 1
        and type(v) is np.ndarray
        and type(a) is np.ndarray
        and v.shape == a.shape == (nv,)
        and v.dtype == a.dtype == np.float64
        and math.isfinite(v @ v + a @ a)  # (overflow to inf takes the thorough path)
    ):
        return qs, v.reshape(1, nv), a.reshape(1, nv)  # one pose, as a control loop passes it
    out = []
    for x, what in ((v, "v"), (a, "a")):
        if np.ndim(x) == 0:  # a scalar (0 at rest) for every joint and sample
            x = np.full(robot.nv, x, dtype=float) if isinstance(x, (int, float)) else x
        arr, _ = robot.check_velocity(x, what)
        if len(arr) == 1 and n != 1:
            arr = np.broadcast_to(arr, (n, robot.nv))
        if len(arr) != n:
            raise ConfigurationError(
                f"{robot.name}: q, v and a must have the same number of samples (or v, a one); "
                f"q has {n} and {what} {len(arr)}"
            )
        out.append(arr)
    return qs, out[0], out[1]


def _loop_vector(x: object, nv: int) -> FloatArray | None:
    """``x`` as an ``(nv,)`` float array if it is one (or the number 0: at rest), else None."""
    if type(x) is np.ndarray:
        return x if x.shape == (nv,) and x.dtype == np.float64 else None
    if type(x) in (int, float) and x == 0:
        return np.full(nv, x, dtype=float)  # as _check_inputs expands it (-0.0 included)
    return None


def _loop_inputs(
    robot: CableRobot, q: ArrayLike, v: ArrayLike, a: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray] | None:
    """q, v, a of one pose as a control loop passes them (finite float arrays), else None.

    q is only screened here (a float ``(nq,)`` array); ``platform_pose``
    validates it. None sends the call to :func:`_check_inputs`, whose errors
    are the ones raised.
    """
    if not (type(q) is np.ndarray and q.ndim == 1 and q.dtype == np.float64):
        return None
    nv = robot.nv
    vel, acc = _loop_vector(v, nv), _loop_vector(a, nv)
    if vel is None or acc is None or not math.isfinite(vel.dot(vel) + acc.dot(acc)):
        return None  # (overflow to inf takes the thorough path too)
    return q, vel, acc


def _bounds(
    robot: CableRobot, bounds: tuple[ArrayLike, ArrayLike] | None
) -> tuple[FloatArray, FloatArray]:
    """The tension bounds ``(m,)`` [N]: the spec's for None (no check needed), else validated."""
    return robot.tension_bounds if bounds is None else robot.check_tension_bounds(bounds)


def _rnea(robot: CableRobot, qs: FloatArray, vs: FloatArray, acc: FloatArray) -> FloatArray:
    model, data = robot.model, robot.scratch_data()
    out = np.empty((len(qs), robot.nv))
    for k in range(len(qs)):
        out[k] = pin.rnea(model, data, qs[k], vs[k], acc[k])
    return out


def _start_parameters(
    start: InverseDynamicsResult | ArrayLike | None, n: int, m: int
) -> FloatArray | None:
    if start is None:
        return None
    p = start.parameters if isinstance(start, InverseDynamicsResult) else start
    try:
        arr = np.broadcast_to(np.asarray(p, dtype=float), (n, m))
    except (TypeError, ValueError):
        raise ConfigurationError(
            f"start must be an InverseDynamicsResult or parameters of shape ({m},) or ({n}, {m}); "
            f"got shape {np.shape(p)}"
        ) from None
    return np.array(arr)
