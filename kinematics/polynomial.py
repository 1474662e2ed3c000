"""The 7-segment polynomial S-curve (eq. 10), the baseline of the convolution planner.

Jerk is piecewise constant over seven phases, ``+J, 0, -J`` (acceleration),
``0`` (cruise), ``-J_dec, 0, +J_dec`` (deceleration); velocity, acceleration
and position are the polynomials of eq. (10) of the arm's specification (see
:mod:`cablekit.kinematics.scurve`) and their integrals,
evaluated in continuous time at the sample instants. The phase durations
are the continuous time-optimal ones (the same as
:func:`cablekit.kinematics.s_curve` before its rounding to whole samples),
so the two planners differ only in how each sample is computed: this one
finds the phase and evaluates a cubic, the convolution one adds and
divides. :func:`polynomial_s_curve` has the interface of ``s_curve``;
:class:`PolynomialStream` that of :class:`SCurveStream`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from cablekit.arrays import FloatArray
from cablekit.errors import TrajectoryError
from cablekit.kinematics.limits import TrajectoryLimits
from cablekit.kinematics.scurve import Trajectory, optimal_move, sample_times
from cablekit.kinematics.streaming import SCurveInput, SCurveOutput, StreamStatus

__all__ = ["PolynomialPlan", "PolynomialStream", "plan_polynomial", "polynomial_s_curve"]


class PolynomialPlan(NamedTuple):
    """The seven phases of the normalised (unit-distance) polynomial profile.

    Attributes:
        dt: Sample period [s].
        starts: Start time of each phase and the end time, ``(8,)`` [s].
        jerk: Jerk of each phase [1/s^3], ``(7,)``.
        states: ``(s, v, a)`` of the shape at each phase start, ``(7, 3)``.
        duration: End time of the move [s].
        num_samples: Samples ``k dt`` up to the first one at or after the end [-].
    """

    dt: float
    starts: FloatArray
    jerk: FloatArray
    states: FloatArray
    duration: float
    num_samples: int


def plan_polynomial(
    distance: ArrayLike,
    v_max: ArrayLike | None = None,
    a_max: ArrayLike | None = None,
    j_max: ArrayLike | None = None,
    dt: float = 1e-3,
    a_max_dec: ArrayLike | None = None,
    j_max_dec: ArrayLike | None = None,
    *,
    limits: TrajectoryLimits | None = None,
) -> PolynomialPlan:
    """Phase times and boundary states of the time-optimal 7-segment profile.

    Raises:
        TrajectoryError: as :func:`cablekit.kinematics.plan_s_curve`.
    """
    move = optimal_move(distance, v_max, a_max, j_max, dt, a_max_dec, j_max_dec, limits=limits)
    starts = np.zeros(8)
    jerk = np.zeros(7)
    states = np.zeros((7, 3))
    if move.peak_velocity == 0.0:
        return PolynomialPlan(move.dt, starts, jerk, states, 0.0, 1)
    vp = move.peak_velocity
    t2a, t3a = move.acc_times
    t2d, t3d = move.dec_times
    with np.errstate(over="ignore"):
        ja = vp / (t2a * t3a)
        jd = vp / (t2d * t3d)
    if not (math.isfinite(ja) and math.isfinite(jd)):  # a jerk phase below the float range
        raise TrajectoryError(
            "distance",
            distance,
            "a move whose jerk phases the float range resolves: its limits over the "
            f"distance are {move.limits} (v_max, a_max, j_max, a_max_dec, j_max_dec per "
            "unit distance); raise the distance or lower v_max and j_max relative to a_max",
            "plan_polynomial",
        )
    cruise = max(0.0, 1.0 / vp - 0.5 * (t2a + t3a + t2d + t3d))
    lengths = [t3a, t2a - t3a, t3a, cruise, t3d, t2d - t3d, t3d]
    jerk[:] = [ja, 0.0, -ja, 0.0, -jd, 0.0, jd]
    s = v = a = 0.0
    for i, (length, j) in enumerate(zip(lengths, jerk)):
        states[i] = s, v, a
        starts[i + 1] = starts[i] + length
        # Horner form: no length**3, which overflows for phases of 1e100 s and more.
        s += length * (v + length * (a / 2 + length * j / 6))
        v += length * (a + length * j / 2)
        a += j * length
    duration = float(starts[7])
    num = math.ceil(duration / move.dt * (1.0 - 1e-12)) + 1
    return PolynomialPlan(move.dt, starts, jerk, states, duration, num)


def _evaluate(plan: PolynomialPlan, t: FloatArray) -> tuple[FloatArray, ...]:
    seg = np.clip(np.searchsorted(plan.starts, t, side="right") - 1, 0, 6)
    tau = np.minimum(t, plan.duration) - plan.starts[seg]
    s0, v0, a0 = plan.states[seg].T
    j = plan.jerk[seg]
    s = s0 + tau * (v0 + tau * (a0 / 2 + tau * j / 6))
    v = v0 + tau * (a0 + tau * j / 2)
    a = a0 + tau * j
    end = t >= plan.duration
    return (
        np.where(end, 1.0, s),
        np.where(end, 0.0, v),
        np.where(end, 0.0, a),
        np.where(end, 0.0, j),
    )


def polynomial_s_curve(
    distance: ArrayLike,
    v_max: ArrayLike | None = None,
    a_max: ArrayLike | None = None,
    j_max: ArrayLike | None = None,
    dt: float = 1e-3,
    a_max_dec: ArrayLike | None = None,
    j_max_dec: ArrayLike | None = None,
    *,
    limits: TrajectoryLimits | None = None,
) -> Trajectory:
    """7-segment polynomial rest-to-rest move, the interface of :func:`s_curve`.

    Args:
        distance: Signed distance [u] (a 1-D array: synchronised axes).
        v_max: Velocity limit [u/s].
        a_max: Acceleration limit [u/s^2].
        j_max: Jerk limit [u/s^3].
        dt: Sample period [s].
        a_max_dec: Deceleration limit [u/s^2]; ``None`` -> ``a_max``.
        j_max_dec: Jerk limit while decelerating [u/s^3]; ``None`` -> ``j_max``.
        limits: The five limits as one value, instead of the keywords.

    Returns:
        Samples at ``k dt`` of the continuous profile; the last sample is the
        first at or after the end (at rest, ``p == distance``).
    """
    plan = plan_polynomial(distance, v_max, a_max, j_max, dt, a_max_dec, j_max_dec, limits=limits)
    t = sample_times(plan.num_samples, plan.dt)
    s, v, a, j = _evaluate(plan, t)
    d = np.asarray(distance, dtype=float)
    duration = float(t[-1])
    if d.ndim == 0:
        x = float(d)
        return Trajectory(t, x * s, x * v, x * a, x * j, duration)
    return Trajectory(t, np.outer(s, d), np.outer(v, d), np.outer(a, d), np.outer(j, d), duration)


class PolynomialStream:
    """Sample-by-sample evaluation of the 7-segment profile (same interface as SCurveStream).

    Args:
        inp: The move.
    """

    def __init__(self, inp: SCurveInput) -> None:
        self.input = inp
        self.plan = plan_polynomial(
            inp.distance,
            inp.v_max,
            inp.a_max,
            inp.j_max,
            inp.dt,
            inp.a_max_dec,
            inp.j_max_dec,
            limits=inp.limits,
        )
        d = np.asarray(inp.distance, dtype=float)
        start = np.asarray(inp.start, dtype=float)
        if d.ndim == 0 and start.ndim == 0:
            self._distance: float | np.ndarray = float(d)
            self._start: float | np.ndarray = float(start)
        else:
            self._distance = np.array(d, dtype=float)
            self._start = np.broadcast_to(start, d.shape).astype(float)
        self._starts = [float(x) for x in self.plan.starts]
        self._jerk = [float(x) for x in self.plan.jerk]
        self._states = [tuple(float(x) for x in row) for row in self.plan.states]
        self._last = self.plan.num_samples - 1
        self.reset()

    def reset(self) -> None:
        """Restart the move from its first sample."""
        self._k = 0
        self._seg = 0

    @property
    def finished(self) -> bool:
        """The final sample has been produced."""
        return self._k > self._last

    def update(self) -> SCurveOutput:
        """Advance one sample and return it; once finished, the final state at rest."""
        k = min(self._k, self._last)
        self._k += 1
        t = k * self.plan.dt
        d = self._distance
        if k == self._last:
            return SCurveOutput(
                StreamStatus.FINISHED, k, t, self._start + d, d * 0.0, d * 0.0, d * 0.0
            )
        seg = self._seg
        starts = self._starts
        while seg < 6 and t >= starts[seg + 1]:
            seg += 1
        self._seg = seg
        tau = t - starts[seg]
        s0, v0, a0 = self._states[seg]
        j = self._jerk[seg]
        s = s0 + tau * (v0 + tau * (a0 / 2 + tau * j / 6))
        v = v0 + tau * (a0 + tau * j / 2)
        a = a0 + tau * j
        return SCurveOutput(StreamStatus.WORKING, k, t, self._start + d * s, d * v, d * a, d * j)
