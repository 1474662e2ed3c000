"""Streaming form of the convolution S-curve, for control loops (ruckig-style).

An :class:`SCurveInput` describes the move; :class:`SCurveStream` plans it
once (constant work) and each :meth:`SCurveStream.update` produces the next
sample as an :class:`SCurveOutput` carrying a :class:`StreamStatus`. One
update is O(1): the two moving-average filters of each half run as the
recursive moving average ``y(k) = (x(k) - x(k - m)) / m + y(k - 1)`` on
integer running sums (a few additions, one division per output),
with no buffer, because the filters' input is a known step. The samples are
bit-for-bit those of :func:`cablekit.kinematics.s_curve`::

    stream = SCurveStream(SCurveInput(distance=0.01, v_max=4e-3, a_max=1e-2, j_max=0.1))
    while True:
        out = stream.update()
        send(out.position)
        if out.status is StreamStatus.FINISHED:
            break
"""

from __future__ import annotations

import enum
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from cablekit.kinematics.limits import TrajectoryLimits
from cablekit.kinematics.scurve import SCurvePlan, plan_s_curve

__all__ = ["SCurveInput", "SCurveOutput", "SCurveStream", "StreamStatus"]


class StreamStatus(enum.Enum):
    """State of a streamed move after an update."""

    #: The move continues; call :meth:`SCurveStream.update` again.
    WORKING = "working"
    #: This sample is the final one (at rest on the target); later updates repeat it.
    FINISHED = "finished"


class SCurveInput(NamedTuple):
    """A rest-to-rest move to stream (the arguments of :func:`s_curve` plus a start).

    The limits are ``limits`` or the fields ``v_max`` ... ``j_max_dec``, not
    both (:class:`SCurveStream` refuses both with a
    :class:`~cablekit.TrajectoryError`).

    Attributes:
        distance: Signed distance [u], a number or one per axis.
        v_max: Velocity limit [u/s]; ``None`` when ``limits`` is given.
        a_max: Acceleration limit [u/s^2]; ``None`` when ``limits`` is given.
        j_max: Jerk limit [u/s^3]; ``None`` when ``limits`` is given.
        dt: Sample period [s].
        a_max_dec: Deceleration limit [u/s^2]; ``None`` -> ``a_max``.
        j_max_dec: Jerk limit while decelerating [u/s^3]; ``None`` -> ``j_max``.
        start: Position at the start [u] (number or one per axis).
        limits: The five limits as one value, instead of ``v_max`` ... ``j_max_dec``.
    """

    distance: ArrayLike
    v_max: ArrayLike | None = None
    a_max: ArrayLike | None = None
    j_max: ArrayLike | None = None
    dt: float = 1e-3
    a_max_dec: ArrayLike | None = None
    j_max_dec: ArrayLike | None = None
    start: ArrayLike = 0.0
    limits: TrajectoryLimits | None = None


class SCurveOutput(NamedTuple):
    """One streamed sample (numbers for one axis, ``(m,)`` arrays for ``m`` axes).

    Attributes:
        status: :attr:`StreamStatus.FINISHED` on the final sample.
        sample: Sample index ``k`` [-].
        time: ``k dt`` [s].
        position: ``start`` + displacement [u].
        velocity: [u/s].
        acceleration: [u/s^2].
        jerk: [u/s^3].
    """

    status: StreamStatus
    sample: int
    time: float
    position: float | np.ndarray
    velocity: float | np.ndarray
    acceleration: float | np.ndarray
    jerk: float | np.ndarray


class _Cascade:
    """Boxes of lengths m2 then m3 applied to a unit step, one sample per call.

    Integer running sums (the recursive moving average without its divisions):
    ``c1(i) = c1(i-1) + d1(i)`` with ``d1(i) = u(i) - u(i-m2)``, its copy
    delayed by ``m3``, and ``c2(i) = c2(i-1) + c1(i) - c1(i-m3)``.
    """

    __slots__ = ("c1", "c1_lag", "c2", "end", "i", "m2", "m3")

    def __init__(self, m2: int, m3: int, delay: int) -> None:
        self.m2 = m2
        self.m3 = m3
        self.end = m2 + m3  # from here on the sums are constant
        self.i = -delay  # local index of the next sample
        self.c1 = 0
        self.c1_lag = 0
        self.c2 = 0

    def step(self) -> tuple[int, int, int]:
        """``(c2, c2 - c2_prev, second difference)`` at the next sample."""
        i = self.i
        self.i = i + 1
        if i < 0:
            return 0, 0, 0
        if i >= self.end:  # settled: c1 = c1_lag = m2, c2 = m2 m3
            return self.c2, 0, 0
        d1 = 1 if i < self.m2 else 0
        lag = i - self.m3
        d1_lag = 1 if 0 <= lag < self.m2 else 0
        self.c1 += d1
        self.c1_lag += d1_lag
        d2 = self.c1 - self.c1_lag
        self.c2 += d2
        return self.c2, d2, d1 - d1_lag


class SCurveStream:
    """Sample-by-sample generator of the convolution S-curve.

    Args:
        inp: The move. Planning happens here; bad input raises
            :class:`~cablekit.TrajectoryError`.
    """

    def __init__(self, inp: SCurveInput) -> None:
        self.input = inp
        self.plan: SCurvePlan = plan_s_curve(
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
        p = self.plan
        self._pa = p.acc_lengths[0] * p.acc_lengths[1]
        self._pd = p.dec_lengths[0] * p.dec_lengths[1]
        self._cv = p.peak_velocity
        self._ca = p.peak_velocity / p.dt
        self._cj = p.peak_velocity / p.dt / p.dt
        self._half_dt = 0.5 * p.dt
        self._last = p.num_samples - 1
        self._rise_end = p.acc_lengths[0] + p.acc_lengths[1]  # last sample the rise moves
        self._fall_start = p.decel_start  # last sample before the fall moves
        self._final: SCurveOutput  # the final sample at rest, set when it is produced
        self.reset()

    def reset(self) -> None:
        """Restart the move from its first sample."""
        p = self.plan
        self._k = 0
        self._rise = _Cascade(*p.acc_lengths, delay=0)  # stepped from sample 1 on
        self._fall = _Cascade(*p.dec_lengths, delay=0)  # stepped from sample K + 1 on
        self._s = 0.0
        self._v = 0.0

    @property
    def finished(self) -> bool:
        """The final sample has been produced."""
        return self._k > self._last

    def update(self) -> SCurveOutput:
        """Advance one sample and return it; once finished, the final state at rest."""
        k = self._k
        if k > self._last:
            return self._final
        self._k = k + 1
        if k == 0:
            s = v = a = j = 0.0
        else:
            # Only one half moves at a time (K >= m2a + m3a): step the active cascade,
            # the other is at rest (0) or settled (c2 = m2 m3, differences 0).
            pa, pd = self._pa, self._pd
            if k <= self._rise_end:
                ra, rd, rdd = self._rise.step()
                fa = fd = fdd = 0
            elif k <= self._fall_start:
                ra, rd, rdd = pa, 0, 0
                fa = fd = fdd = 0
            else:
                ra, rd, rdd = pa, 0, 0
                fa, fd, fdd = self._fall.step()
            v = self._cv * (ra / pa - fa / pd)
            a = self._ca * (rd / pa - fd / pd)
            j = self._cj * (rdd / pa - fdd / pd)
            s = 1.0 if k >= self._last - 1 else self._s + (v + self._v) * self._half_dt
        self._s, self._v = s, v
        d = self._distance
        t = k * self.plan.dt
        if k < self._last:
            return SCurveOutput(
                StreamStatus.WORKING, k, t, self._start + d * s, d * v, d * a, d * j
            )
        out = SCurveOutput(StreamStatus.FINISHED, k, t, self._start + d * s, d * v, d * a, d * j)
        self._final = out._replace(jerk=d * 0.0)
        return out
