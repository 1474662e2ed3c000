"""Convolution (FIR) S-curve planner: jerk-limited moves by cascaded moving averages.

The construction and its equation numbers (11)-(21) are those of section (4) of
the specification of the variable-stiffness hyper-redundant cable-driven arm
("变刚度超冗余绳驱智能柔性机械臂说明书"), the arm8 robot's source.

A rest-to-rest move of distance ``D`` is a rectangular velocity pulse of
height ``V`` and length ``T1 = D / V`` passed through two moving-average
filters (unit-area boxes, eq. 11) of lengths ``T2 = V / A`` and
``T3 = A / J``. The first box turns the rectangle into a trapezoid (constant
acceleration ``V / T2``), the second rounds its corners (jerk
``V / (T2 T3)``). With ``T2 >= T3`` and ``T1 >= T2 + T3`` the peaks are
exactly ``V``, ``V / T2`` and ``V / (T2 T3)`` and the duration is
``T1 + T2 + T3``: this is the time-optimal double-S profile of Biagiotti &
Melchiorri. When ``v_max j_max < a_max^2`` the acceleration cannot reach
``a_max`` and ``T2 = T3 = sqrt(V / J)``; when the cruise vanishes
(``T1 < T2 + T3``) the peak velocity is lowered to the largest ``V`` with
``T1 = T2 + T3``.

Each filter is computed recursively as in eq. (17),
``y_n(k) = (y_{n-1}(k) - y_{n-1}(k - m_n)) / m_n + y_n(k - 1)``: one
subtraction, one division and one addition per sample. The planner runs the
recursion on the filters' running sums (``m_n y_n``, integers for a step
input) and divides once at the output, so the profile carries no
accumulated rounding: its peaks equal the limits to a few ulps. Different
acceleration and deceleration limits (eqs. 18-21) join the rising half
of one profile to the falling half of another at the cruise; by linearity
that is ``v(k) = V (S_acc(k) - S_dec(k - K))``, the difference of two
filtered unit steps, with ``K`` the sample at which the deceleration starts.

Discrete time: every filter length is a whole number of samples ``m``,
rounded down or up from the continuous optimum (the shortest combination
wins), and ``V`` is then chosen as large as the rounded lengths allow
without exceeding any limit, so the end position stays exact and the
duration is at most 4 samples (all lengths rounded up) longer than the
continuous optimum, which it can never beat. Sampled quantities obey

* ``a[k] = (v[k] - v[k-1]) / dt`` and ``j[k] = (a[k] - a[k-1]) / dt``
  (computed from the exact integer differences, so equal to the backward
  differences of ``v`` up to rounding): the limits hold for these samples,
  not only approximately;
* ``p[k] = p[k-1] + (v[k] + v[k-1]) dt / 2`` (exact integral of the
  piecewise-linear velocity), with ``p[-1] == distance`` exactly.

Several axes (the 12 cables of a robot) are planned as one normalised shape
``s(t)`` from 0 to 1, scaled per axis (phase synchronisation): they start
and finish on the same samples and each stays within its own limits. The
shape's limits are the tightest ``v_i / |D_i|``, ``a_i / |D_i|``,
``j_i / |D_i|``; with common limits this is the longest axis's own optimum.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cablekit.arrays import FloatArray
from cablekit.errors import TrajectoryError, WorkTooLargeError
from cablekit.kinematics.limits import TrajectoryLimits, resolve_limits

__all__ = [
    "MAX_BYTES",
    "MAX_SAMPLES",
    "OptimalMove",
    "SCurvePlan",
    "Trajectory",
    "moving_average",
    "optimal_duration",
    "optimal_move",
    "optimal_peak_velocity",
    "plan_s_curve",
    "s_curve",
    "sample_times",
    "step_counts",
    "trajectory_from_plan",
    "unit_profile",
]


#: Largest number of samples a planned move may have (memory guard) [-].
MAX_SAMPLES = 100_000_000
#: Largest memory of a planned move's arrays (memory guard) [bytes].
MAX_BYTES = 1_000_000_000
#: Relative slack when rounding a continuous filter length up to samples [-]
#: (a length of 3.0000000001 samples is 3 samples; the peak velocity is
#: then recomputed from the rounded lengths, so no limit is broken).
_ROUND_SLACK = 1e-9
#: Largest shape limit [1/s^k]: a distance so small that limit / distance
#: overflows moves in less than one sample whatever the limit.
_HUGE = float(np.finfo(float).max)
#: Smallest shape limit [1/s^k]: a limit / distance that underflows gives a move
#: too long to plan, refused by the sample count.
_TINY = 5e-324


class Trajectory(NamedTuple):
    """A sampled rest-to-rest trajectory.

    ``p``, ``v``, ``a``, ``j`` have shape ``(n,)`` for one axis or ``(n, m)``
    for ``m`` synchronised axes. Units follow the distance unit ``u``
    (m for cables, rad for joints).

    Attributes:
        t: Sample times, ``k dt`` [s], shape ``(n,)``.
        p: Position relative to the start [u].
        v: Velocity [u/s].
        a: Acceleration [u/s^2].
        j: Jerk [u/s^3].
        duration: Time of the last sample, ``(n - 1) dt`` [s].
    """

    t: FloatArray
    p: FloatArray
    v: FloatArray
    a: FloatArray
    j: FloatArray
    duration: float


class SCurvePlan(NamedTuple):
    """Discrete filter lengths of a normalised (unit-distance) S-curve.

    The velocity of the unit shape is ``v(k) = peak_velocity (S_acc(k - 1) -
    S_dec(k - 1 - decel_start))``, with ``S_acc`` the unit step filtered by
    moving averages of lengths ``acc_lengths`` and ``S_dec`` likewise. For a
    symmetric move ``decel_start`` is ``m1 = T1 / dt`` and the lengths are
    ``(m2, m3) = (T2 / dt, T3 / dt)``.

    Attributes:
        dt: Sample period [s].
        decel_start: ``K``, samples from the start of the acceleration to the
            start of the deceleration (``m1``, the length of the velocity rectangle) [-].
        acc_lengths: ``(m2, m3)`` of the acceleration half [samples].
        dec_lengths: ``(m2, m3)`` of the deceleration half [samples].
        peak_velocity: Cruise velocity of the unit shape [1/s].
        num_samples: Samples of the move including both ends, ``n`` [-].
        optimal_duration: Continuous-time optimum for the same limits [s].
    """

    dt: float
    decel_start: int
    acc_lengths: tuple[int, int]
    dec_lengths: tuple[int, int]
    peak_velocity: float
    num_samples: int
    optimal_duration: float

    @property
    def duration(self) -> float:
        """Duration of the sampled move, ``(n - 1) dt`` [s]."""
        return (self.num_samples - 1) * self.dt

    @property
    def peak_acceleration(self) -> float:
        """Peak acceleration of the unit shape [1/s^2]."""
        return self.peak_velocity / (self.acc_lengths[0] * self.dt)

    @property
    def peak_deceleration(self) -> float:
        """Peak deceleration magnitude of the unit shape [1/s^2]."""
        return self.peak_velocity / (self.dec_lengths[0] * self.dt)

    @property
    def peak_jerk(self) -> float:
        """Peak jerk magnitude of the unit shape while accelerating [1/s^3]."""
        m2, m3 = self.acc_lengths
        return self.peak_velocity / (m2 * m3 * self.dt**2)

    @property
    def peak_jerk_dec(self) -> float:
        """Peak jerk magnitude of the unit shape while decelerating [1/s^3]."""
        m2, m3 = self.dec_lengths
        return self.peak_velocity / (m2 * m3 * self.dt**2)


def moving_average(x: ArrayLike, m: int) -> FloatArray:
    """Causal moving average of length ``m`` computed recursively (eq. 17).

    ``y(k) = (x(k) - x(k - m)) / m + y(k - 1)`` with ``x(k < 0) = 0``: equal
    to ``np.convolve(x, np.ones(m) / m)[: len(x)]``. The recursion is a
    running sum (``np.cumsum`` adds sequentially, as a control loop would).

    Args:
        x: Input samples, shape ``(n,)``.
        m: Filter length [samples], ``>= 1``.

    Returns:
        The filtered samples, shape ``(n,)``.
    """
    if m < 1:
        raise TrajectoryError("m", m, "a filter length of at least 1 sample")
    xs = np.asarray(x, dtype=float)
    diff = xs.copy()
    diff[m:] -= xs[:-m]
    return np.cumsum(diff / m)


def step_counts(m2: int, m3: int, n: int) -> tuple[NDArray[np.int64], ...]:
    """Integer form of the unit step through boxes of lengths ``m2`` then ``m3``.

    Eq. (17) with its divisions moved to the output: the running sums
    ``c1(k) = c1(k-1) + u(k) - u(k-m2)`` and ``c2(k) = c2(k-1) + c1(k) -
    c1(k-m3)`` are integers, so they are exact, and the filtered step is
    ``S(k) = c2(k) / (m2 m3)``.

    Returns:
        ``(c2, dc2, ddc2)``, shape ``(n,)`` each: ``m2 m3`` times ``S(k)``,
        its first difference ``S(k) - S(k-1)`` and its second difference.
    """
    k = np.arange(n)
    d1 = (k < m2).astype(np.int64)  # u(k) - u(k - m2)
    c1 = np.cumsum(d1)
    d2 = c1.copy()
    d2[m3:] -= c1[:-m3]
    dd2 = d1.copy()
    dd2[m3:] -= d1[:-m3]
    return np.cumsum(d2), d2, dd2


# --- continuous-time optimum ------------------------------------------------


def _reaches_a(vp: float, a: float, j: float) -> bool:
    """Whether a ramp to ``vp`` reaches ``a`` (``vp j >= a^2``, written without overflow)."""
    return vp / a >= a / j


def _ramp_time(vp: float, a: float, j: float) -> float:
    """Duration of a jerk-limited rest-to-``vp`` ramp [s]."""
    return vp / a + a / j if _reaches_a(vp, a, j) else 2.0 * math.sqrt(vp / j)


def _ramp_time_slope(vp: float, a: float, j: float) -> float:
    return 1.0 / a if _reaches_a(vp, a, j) else 1.0 / (math.sqrt(vp) * math.sqrt(j))


def optimal_peak_velocity(v: float, a1: float, j1: float, a2: float, j2: float) -> float:
    """Peak velocity of the time-optimal unit-distance move [1/s].

    The accelerating and decelerating ramps to ``vp`` cover
    ``f(vp) = vp (T_acc(vp) + T_dec(vp)) / 2``; the duration
    ``1 / vp + (T_acc + T_dec) / 2`` decreases with ``vp``, so the optimum
    is ``v`` when ``f(v) <= 1`` and otherwise the root of ``f(vp) = 1``
    (``f`` is increasing and convex: Newton from above converges
    monotonically). With symmetric limits the root has the closed forms
    ``vp = (sqrt(a^4 / j^2 + 4 a) - a^2 / j) / 2`` when ``vp j >= a^2``
    (the acceleration limit is still reached) and ``vp = (j / 4)^(1/3)``
    otherwise (jerk phases only), the unit-distance cases of Biagiotti &
    Melchiorri's double-S.

    Args:
        v: Velocity limit [1/s].
        a1: Acceleration limit [1/s^2].
        j1: Jerk limit while accelerating [1/s^3].
        a2: Deceleration limit [1/s^2].
        j2: Jerk limit while decelerating [1/s^3].
    """

    def reach(vp: float) -> float:
        return 0.5 * vp * (_ramp_time(vp, a1, j1) + _ramp_time(vp, a2, j2))

    if reach(v) <= 1.0:
        return v
    # Newton from above; a step that leaves the bracket (lo, hi) -- rounding with
    # limits near the ends of the float range -- is replaced by a geometric
    # bisection, so vp stays > 0 and finite.
    # Start at an upper bound of the root within a constant factor of it:
    # T_ramp(vp) >= 2 sqrt(vp / j) (AM-GM) and T_ramp(vp) >= vp / a.
    bound = min(
        v,
        (1.0 / (1.0 / math.sqrt(j1) + 1.0 / math.sqrt(j2))) ** (2.0 / 3.0),
        math.sqrt(2.0 / (1.0 / a1 + 1.0 / a2)),
    )
    vp = v
    if 0.0 < bound < v:
        if reach(bound) <= 1.0:  # the bound is the root to rounding (jerk-only ramps)
            return bound
        vp = bound
    lo, hi = 0.0, vp
    for _ in range(400):
        f = reach(vp) - 1.0
        if f > 0.0:
            hi = vp
        else:
            lo = vp
        slope = 0.5 * (_ramp_time(vp, a1, j1) + _ramp_time(vp, a2, j2)) + 0.5 * vp * (
            _ramp_time_slope(vp, a1, j1) + _ramp_time_slope(vp, a2, j2)
        )
        step = f / slope
        nxt = vp - step
        if not lo < nxt < hi:
            nxt = math.sqrt(lo * hi) if lo > 0.0 else 0.5 * hi
            if not lo < nxt < hi:
                break
        elif abs(step) <= 1e-15 * vp:
            return nxt if reach(nxt) <= 1.0 + 1e-12 else vp
        vp = nxt
    return lo if lo > 0.0 else vp


def _filter_times(vp: float, a: float, j: float) -> tuple[float, float]:
    """Continuous box lengths ``(T2, T3)`` of a ramp to ``vp`` [s]."""
    if _reaches_a(vp, a, j):
        return vp / a, a / j
    t = math.sqrt(vp / j)
    return t, t


def optimal_duration(v: float, a1: float, j1: float, a2: float, j2: float) -> float:
    """Duration of the time-optimal continuous unit-distance move [s].

    The limits are those of the normalised shape (see :func:`optimal_peak_velocity`);
    used to estimate a move's samples (``duration / dt``) before planning it.
    """
    try:
        vp = optimal_peak_velocity(v, a1, j1, a2, j2)
        t2a, t3a = _filter_times(vp, a1, j1)
        t2d, t3d = _filter_times(vp, a2, j2)
        return 1.0 / vp + 0.5 * (t2a + t3a + t2d + t3d)
    except (ZeroDivisionError, OverflowError, ValueError):  # limits near 0 or overflow
        return math.inf


# --- input checking ---------------------------------------------------------


def _positive(name: str, value: ArrayLike, unit: str, context: str) -> FloatArray:
    arr = np.asarray(value, dtype=float)
    bad = ~(np.isfinite(arr) & (arr > 0))
    if bad.any():
        shown = arr[bad].flat[0] if arr.ndim else float(arr)
        raise TrajectoryError(name, float(shown), f"a finite number > 0 [{unit}]", context)
    return arr


def _distances(distance: ArrayLike, context: str) -> FloatArray:
    d = np.asarray(distance, dtype=float)
    if d.ndim > 1:
        raise TrajectoryError(
            "distance", f"array of shape {d.shape}", "a number or a 1-D array (one per axis)"
        )
    if not np.isfinite(d).all():
        shown = d[~np.isfinite(d)].flat[0] if d.ndim else float(d)
        raise TrajectoryError("distance", float(shown), "a finite number [u]", context)
    return d


# --- planning ---------------------------------------------------------------


class OptimalMove(NamedTuple):
    """Continuous-time optimum of the normalised (unit-distance) move.

    Attributes:
        dt: Sample period [s] (checked).
        limits: ``(v, a, j, a_dec, j_dec)`` of the shape, the tightest axis's
            limit over its distance [1/s, 1/s^2, 1/s^3, 1/s^2, 1/s^3].
        peak_velocity: Optimal cruise velocity of the shape [1/s]; 0 when
            every distance is zero.
        acc_times: Box lengths ``(T2, T3)`` of the acceleration [s].
        dec_times: Box lengths ``(T2, T3)`` of the deceleration [s].
        duration: ``1 / V + (T2a + T3a + T2d + T3d) / 2`` [s].
    """

    dt: float
    limits: tuple[float, float, float, float, float]
    peak_velocity: float
    acc_times: tuple[float, float]
    dec_times: tuple[float, float]
    duration: float


def optimal_move(
    distance: ArrayLike,
    v_max: ArrayLike | None = None,
    a_max: ArrayLike | None = None,
    j_max: ArrayLike | None = None,
    dt: float = 1e-3,
    a_max_dec: ArrayLike | None = None,
    j_max_dec: ArrayLike | None = None,
    *,
    limits: TrajectoryLimits | None = None,
) -> OptimalMove:
    """Check the arguments of :func:`s_curve` and solve the continuous-time optimum.

    The limits are ``limits`` or the keywords ``v_max`` ... ``j_max_dec``
    (see :func:`s_curve`), not both.

    Raises:
        TrajectoryError: see :func:`plan_s_curve`.
    """
    ctx = "s_curve"
    d = _distances(distance, ctx)
    m = None if d.ndim == 0 else d.shape[0]
    dt_arr = _positive("dt", dt, "s", ctx)
    if dt_arr.ndim:
        raise TrajectoryError("dt", f"array of shape {dt_arr.shape}", "a number [s]", ctx)
    dt = float(dt_arr)
    keywords = {"v_max": v_max, "a_max": a_max, "j_max": j_max}
    keywords |= {"a_max_dec": a_max_dec, "j_max_dec": j_max_dec}
    per_axis = resolve_limits(limits, keywords, ctx).per_axis(m, ctx)
    size = np.abs(np.atleast_1d(d))
    with np.errstate(over="ignore"):
        return _optimal_move(ctx, dt, per_axis, size)


def _optimal_move(
    ctx: str, dt: float, limits: dict[str, FloatArray], size: FloatArray
) -> OptimalMove:
    moving = size > 0
    if not moving.any():
        return OptimalMove(dt, (0.0,) * 5, 0.0, (0.0, 0.0), (0.0, 0.0), 0.0)
    # Limits of the normalised shape s(t) in [0, 1]: the tightest axis rules.
    shape = {
        name: min(
            max(float(np.min(np.broadcast_to(lim, size.shape)[moving] / size[moving])), _TINY),
            _HUGE,
        )
        for name, lim in limits.items()
    }
    v, a1, j1 = shape["v_max"], shape["a_max"], shape["j_max"]
    a2, j2 = shape["a_max_dec"], shape["j_max_dec"]

    with np.errstate(all="ignore"):
        try:
            vp = optimal_peak_velocity(v, a1, j1, a2, j2)
        except (ZeroDivisionError, OverflowError, ValueError):  # limits near 0
            vp = math.nan
        if not 0.0 < vp < math.inf:  # limits at the ends of the float range
            vp, optimal = math.nan, math.inf
            t2a = t3a = t2d = t3d = math.inf
        else:
            t2a, t3a = _filter_times(vp, a1, j1)
            t2d, t3d = _filter_times(vp, a2, j2)
            optimal = 1.0 / vp + 0.5 * (t2a + t3a + t2d + t3d)
    if optimal < dt:
        raise TrajectoryError(
            "dt",
            dt,
            f"<= {optimal:.6g} s, the time-optimal duration of this move "
            f"(distance {float(size.max()):.6g}); the move is shorter than one sample",
            ctx,
        )
    samples = optimal / dt
    axes = int(size.size)
    # t, p, v, a, j per axis, and the unit profile's 4 float and 6 integer arrays [bytes]
    memory = (samples + 5) * (11 + 4 * axes) * 8.0
    if not (samples <= MAX_SAMPLES and memory <= MAX_BYTES):
        raise WorkTooLargeError(
            "dt",
            dt,
            f">= {optimal / MAX_SAMPLES:.6g} s: the move lasts {optimal:.6g} s, "
            f"{samples:.3g} samples ({memory / 1e9:.3g} GB for {axes} axis(es)) and at most "
            f"{MAX_SAMPLES} samples and {MAX_BYTES / 1e9:g} GB are planned",
            samples=samples,
            memory=memory,
            context=ctx,
        )
    return OptimalMove(dt, (v, a1, j1, a2, j2), vp, (t2a, t3a), (t2d, t3d), optimal)


def plan_s_curve(
    distance: ArrayLike,
    v_max: ArrayLike | None = None,
    a_max: ArrayLike | None = None,
    j_max: ArrayLike | None = None,
    dt: float = 1e-3,
    a_max_dec: ArrayLike | None = None,
    j_max_dec: ArrayLike | None = None,
    *,
    limits: TrajectoryLimits | None = None,
) -> SCurvePlan:
    """Filter lengths of the time-optimal sampled S-curve (see :func:`s_curve`).

    Returns:
        The plan of the normalised shape that every axis follows, scaled by
        its distance. A move whose distances are all zero has one sample.

    Raises:
        TrajectoryError: non-finite distance, a limit or ``dt`` that is not
            a finite number > 0, a shape mismatch, ``dt`` longer than the
            time-optimal move, or both ``limits`` and keyword limits.
    """
    move = optimal_move(distance, v_max, a_max, j_max, dt, a_max_dec, j_max_dec, limits=limits)
    dt = move.dt
    if move.peak_velocity == 0.0:
        return SCurvePlan(dt, 0, (1, 1), (1, 1), 0.0, 1, 0.0)
    t2a, t3a = move.acc_times
    t2d, t3d = move.dec_times
    # Any whole-sample lengths are feasible once V is taken from them (below);
    # try each continuous length rounded down and up and keep the shortest move.
    best: SCurvePlan | None = None
    for acc in _box_candidates(t2a, t3a, dt):
        for dec in _box_candidates(t2d, t3d, dt):
            plan = _discrete_plan(acc, dec, move)
            if best is None or (plan.num_samples, _plan_jerk(plan)) < (
                best.num_samples,
                _plan_jerk(best),
            ):
                best = plan
    assert best is not None
    return best


def _box_candidates(t2: float, t3: float, dt: float) -> set[tuple[int, int]]:
    """Whole-sample box lengths ``(m2, m3)``, ``m2 >= m3 >= 1``, around ``(T2, T3)``."""
    out = set()
    for m3 in {math.floor(t3 / dt), math.ceil(t3 / dt * (1.0 - _ROUND_SLACK))}:
        m3 = max(1, m3)
        for m2 in {math.floor(t2 / dt), math.ceil(t2 / dt * (1.0 - _ROUND_SLACK))}:
            out.add((max(m3, m2), m3))
    return out


def _plan_jerk(plan: SCurvePlan) -> float:
    return max(plan.peak_jerk, plan.peak_jerk_dec)


def _discrete_plan(acc: tuple[int, int], dec: tuple[int, int], move: OptimalMove) -> SCurvePlan:
    """The fastest sampled move with boxes ``acc`` and ``dec`` within ``move.limits``."""
    dt = move.dt
    v, a1, j1, a2, j2 = move.limits
    (m2a, m3a), (m2d, m3d) = acc, dec
    # Largest cruise velocity the boxes allow: peaks are V, V/(m2 dt) and
    # V/(m2 m3 dt^2) on each side.
    v_lim = min(
        v,
        a1 * m2a * dt,
        j1 * m2a * m3a * dt * dt,
        a2 * m2d * dt,
        j2 * m2d * m3d * dt * dt,
    )
    # Area of v(k)/V is K + (m2d + m3d - m2a - m3a)/2 samples; it must reach
    # 1/(V dt) with V <= v_lim, and K >= m2a + m3a keeps the two halves'
    # jerk pulses apart (else the jerk would double).
    skew = (m2d + m3d) - (m2a + m3a)
    k = max(m2a + m3a, math.ceil(1.0 / (dt * v_lim) - 0.5 * skew))
    peak = 2.0 / (dt * (2 * k + skew))
    num = k + m2d + m3d + 1
    return SCurvePlan(dt, k, acc, dec, peak, num, move.duration)


def unit_profile(plan: SCurvePlan) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Position, velocity, acceleration and jerk of the normalised shape.

    ``v(k) = V (S_acc(k-1) - S_dec(k-1-K))`` from the exact integer step
    responses of :func:`step_counts`; ``a`` and ``j`` come from their exact
    first and second differences (so they equal the backward differences of
    ``v`` to rounding), ``s`` is the trapezoidal integral of ``v``. The same
    arithmetic as :class:`cablekit.kinematics.SCurveStream`, sample for sample.

    Returns:
        ``(s, v, a, j)``, each of shape ``(plan.num_samples,)``, in [1],
        [1/s], [1/s^2], [1/s^3].
    """
    n = plan.num_samples
    dt = plan.dt
    pos, vel, acc, jerk = (np.zeros(n) for _ in range(4))
    if n == 1:
        return pos, vel, acc, jerk
    k = plan.decel_start
    pa = plan.acc_lengths[0] * plan.acc_lengths[1]
    pd = plan.dec_lengths[0] * plan.dec_lengths[1]
    rise = step_counts(*plan.acc_lengths, n - 1)
    fall = [np.zeros(n - 1, dtype=np.int64) for _ in range(3)]
    for out, counts in zip(fall, step_counts(*plan.dec_lengths, n - 1 - k)):
        out[k:] = counts
    cv, ca, cj = _output_gains(plan)
    vel[1:] = cv * (rise[0] / pa - fall[0] / pd)
    acc[1:] = ca * (rise[1] / pa - fall[1] / pd)
    jerk[1:] = cj * (rise[2] / pa - fall[2] / pd)
    pos[1:] = np.cumsum((vel[1:] + vel[:-1]) * (0.5 * dt))
    pos[n - 2 :] = 1.0
    return pos, vel, acc, jerk


def _output_gains(plan: SCurvePlan) -> tuple[float, float, float]:
    """Factors from step-count fractions to velocity, acceleration and jerk."""
    return plan.peak_velocity, plan.peak_velocity / plan.dt, plan.peak_velocity / plan.dt / plan.dt


def sample_times(n: int, dt: float) -> FloatArray:
    """``k dt`` for ``k = 0 .. n-1`` [s]."""
    return np.asarray(np.arange(n) * dt, dtype=np.float64)


def trajectory_from_plan(plan: SCurvePlan, distance: ArrayLike) -> Trajectory:
    """Sample ``plan`` for ``distance`` (a number, or one per axis) as a :class:`Trajectory`."""
    d = np.asarray(distance, dtype=float)
    s, v, a, j = unit_profile(plan)
    t = sample_times(plan.num_samples, plan.dt)
    if d.ndim == 0:
        scale = float(d)
        return Trajectory(t, scale * s, scale * v, scale * a, scale * j, plan.duration)
    return Trajectory(
        t, np.outer(s, d), np.outer(v, d), np.outer(a, d), np.outer(j, d), plan.duration
    )


def s_curve(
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
    """Time-optimal jerk-limited rest-to-rest move by cascaded moving averages.

    Args:
        distance: Signed distance [u]; a 1-D array plans synchronised axes
            (the cables of a robot) that start and end on the same samples.
        v_max: Velocity limit [u/s] (> 0; a number or one per axis); required
            unless ``limits`` is given.
        a_max: Acceleration limit [u/s^2] (> 0); required unless ``limits``.
        j_max: Jerk limit [u/s^3] (> 0); required unless ``limits``.
        dt: Sample period [s] (> 0, at most the move's duration).
        a_max_dec: Deceleration limit [u/s^2]; ``None`` -> ``a_max``.
        j_max_dec: Jerk limit while decelerating [u/s^3]; ``None`` -> ``j_max``.
        limits: The five limits as one value, instead of the keywords
            ``v_max`` ... ``j_max_dec`` (giving both is an error).

    Returns:
        The sampled move; ``p[-1] == distance`` exactly and ``v``, ``a``
        are exactly zero at both ends. ``|v| <= v_max``, ``|a| <= a_max``
        (``a_max_dec`` while decelerating) and ``|j| <= j_max`` hold for the
        samples, with ``a`` and ``j`` the backward differences of ``v``.

    Raises:
        TrajectoryError: see :func:`plan_s_curve`.
    """
    plan = plan_s_curve(distance, v_max, a_max, j_max, dt, a_max_dec, j_max_dec, limits=limits)
    return trajectory_from_plan(plan, distance)
