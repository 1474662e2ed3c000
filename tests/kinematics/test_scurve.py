"""Convolution S-curve: limits, exact ends, time optimality against an independent
closed-form double-S, recursion vs direct convolution, streaming vs batch, multi-axis.

Tolerances. The planner's samples obey ``a[k] = (v[k] - v[k-1]) / dt`` and
``j[k] = (a[k] - a[k-1]) / dt`` (backward differences of the sampled
velocity), and the limits are checked on exactly those samples: sampling
costs nothing here beyond floating-point rounding, so v, a and j must stay
within ``limit * (1 + 1e-9)``. Durations are compared with the continuous
optimum: ``T* <= duration <= T* + 5 dt``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numerics import EPS, ULPS

from cablekit import CablekitError, TrajectoryError
from cablekit.kinematics import SCurvePlan, Trajectory, plan_s_curve, s_curve
from cablekit.kinematics.polynomial import PolynomialStream, polynomial_s_curve
from cablekit.kinematics.scurve import moving_average, unit_profile
from cablekit.kinematics.streaming import SCurveInput, SCurveStream, StreamStatus

REL = 1e-9  # rounding allowance on limits [-]


# --- an independent time-optimal double-S (Biagiotti & Melchiorri 2008, sec. 3.4) ----


def bm_duration(h: float, v: float, a: float, j: float) -> float:
    """Rest-to-rest time-optimal duration with symmetric limits, closed form."""
    if h == 0:
        return 0.0
    # Case 1: v_max reached.
    if v * j >= a * a:
        tj = a / j
        ta = tj + v / a
    else:
        tj = math.sqrt(v / j)
        ta = 2 * tj
    tv = h / v - ta
    if tv > 0:
        return 2 * ta + tv
    # Case 2: no cruise; first assume a_max reached (eq. 3.26a with v0 = v1 = 0).
    tj = a / j
    delta = a**4 / j**2 + 4 * a * h
    ta = (a * a / j + math.sqrt(delta)) / (2 * a)
    if ta < 2 * tj:  # a_max not reached: pure jerk phases, h = 2 j tj^3
        tj = (h / (2 * j)) ** (1 / 3)
        ta = 2 * tj
    return 2 * ta


def ramp(vp: float, a: float, j: float) -> tuple[float, float]:
    """(duration, distance) of a jerk-limited ramp from rest to vp (B&M eq. 3.19-3.20)."""
    if vp * j >= a * a:
        t = a / j + vp / a
    else:
        t = 2 * math.sqrt(vp / j)
    return t, vp * t / 2


def asym_duration(h: float, v: float, a1: float, j1: float, a2: float, j2: float) -> float:
    """Time-optimal duration with different acceleration/deceleration limits (bisection)."""
    if h == 0:
        return 0.0

    def fits(vp: float) -> bool:
        return ramp(vp, a1, j1)[1] + ramp(vp, a2, j2)[1] <= h

    lo, hi = 0.0, v
    if not fits(v):
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if fits(mid) else (lo, mid)
        vp = lo
    else:
        vp = v
    (ta, da), (td, dd) = ramp(vp, a1, j1), ramp(vp, a2, j2)
    return ta + td + (h - da - dd) / vp


def test_reference_durations_by_hand_and_against_each_other() -> None:
    # Cruise: T = h/v + v/a + a/j.
    assert bm_duration(10, 5, 10, 30) == pytest.approx(10 / 5 + 5 / 10 + 10 / 30)
    # No cruise, a reached: T = 2 (a/2j + sqrt(a^2/4j^2 + h/a)).
    assert bm_duration(10, 10, 10, 30) == pytest.approx(2 * (1 / 6 + math.sqrt(1 / 36 + 1)))
    # Only jerk phases: h = 2 j Tj^3, T = 4 Tj.
    assert bm_duration(10, 100, 100, 30) == pytest.approx(4 * (10 / 60) ** (1 / 3))
    # v j < a^2 with a cruise: T = h/v + 2 sqrt(v/j).
    assert bm_duration(10, 1, 100, 30) == pytest.approx(10 + 2 * math.sqrt(1 / 30))
    rng = np.random.default_rng(1)
    for _ in range(500):
        h, v, a = 10 ** rng.uniform(-4, 1, 3)
        j = a * a / v * 10 ** rng.uniform(-2, 2)
        assert asym_duration(h, v, a, j, a, j) == pytest.approx(bm_duration(h, v, a, j), rel=1e-9)


# --- helpers ---------------------------------------------------------------------------


def check_trajectory(tr: Trajectory, d, v, a, j, dt, a_dec=None, j_dec=None) -> None:
    a_dec = a if a_dec is None else a_dec
    j_dec = j if j_dec is None else j_dec
    sign = 1.0 if d >= 0 else -1.0
    n = tr.t.size
    np.testing.assert_array_equal(tr.t, np.arange(n) * dt)
    assert tr.duration == (n - 1) * dt
    # Ends: at rest, exactly on target.
    assert tr.p[0] == 0.0 and tr.v[0] == 0.0 and tr.a[0] == 0.0
    assert tr.p[-1] == d
    assert tr.v[-1] == 0.0 and tr.a[-1] == 0.0
    # Limits; the accelerating half runs until the acceleration first turns negative.
    assert np.all(np.abs(tr.v) <= v * (1 + REL))
    assert np.all(tr.v * sign >= 0), "monotone move"
    decel = np.flatnonzero(tr.a * sign < 0)
    split = decel[0] if decel.size else n
    assert np.all(np.abs(tr.a[:split]) <= a * (1 + REL))
    assert np.all(np.abs(tr.a[split:]) <= a_dec * (1 + REL))
    assert np.all(np.abs(tr.j[:split]) <= j * (1 + REL))
    assert np.all(np.abs(tr.j[split:]) <= j_dec * (1 + REL))
    # a and j are the backward differences of v, p its trapezoidal integral: a sequential
    # sum of n increments of one sign, so rounded to n ulps of |d| (each a few more).
    np.testing.assert_allclose(np.diff(tr.v) / dt, tr.a[1:], rtol=0, atol=1e-9 * max(a, a_dec))
    np.testing.assert_allclose(np.diff(tr.a) / dt, tr.j[1:], rtol=0, atol=1e-9 * max(j, j_dec))
    np.testing.assert_allclose(
        np.diff(tr.p), (tr.v[1:] + tr.v[:-1]) * dt / 2, rtol=0, atol=(n + ULPS) * EPS * abs(d)
    )


def random_case(rng: np.random.Generator) -> tuple[float, ...]:
    """Random limits over many decades, half with v j < a^2, and dt from 1 to 1500 samples."""
    v = 10 ** rng.uniform(-3, 1)
    a = 10 ** rng.uniform(-3, 1)
    # j around a^2 / v: the acceleration limit is reachable or not with equal odds.
    j = a * a / v * 10 ** rng.uniform(-2, 2)
    d = 10 ** rng.uniform(-6, 1) * rng.choice([-1.0, 1.0])
    t_opt = bm_duration(abs(d), v, a, j)
    samples = 10 ** rng.uniform(0.05, math.log10(1500))  # tiny moves: a few samples
    return d, v, a, j, t_opt / samples, t_opt


# --- randomised acceptance -------------------------------------------------------------


def test_random_symmetric_moves_meet_limits_and_optimum() -> None:
    rng = np.random.default_rng(2)
    worst = 0.0
    kinds = {"a_unreachable": 0, "no_cruise": 0, "few_samples": 0}
    for _ in range(3000):
        d, v, a, j, dt, t_opt = random_case(rng)
        tr = s_curve(d, v, a, j, dt)
        check_trajectory(tr, d, v, a, j, dt)
        excess = (tr.duration - t_opt) / dt
        assert -1e-6 <= excess <= 5, (d, v, a, j, dt, excess)
        worst = max(worst, excess)
        kinds["a_unreachable"] += v * j < a * a
        kinds["no_cruise"] += abs(d) / v < bm_duration(abs(d), v, a, j) - abs(d) / v
        kinds["few_samples"] += tr.t.size < 12
    assert worst <= 4.0 + 1e-6  # the rounding bound: every box rounded up, one sample each
    assert min(kinds.values()) > 100, kinds  # the degenerate regimes are exercised


def test_random_asymmetric_moves_meet_limits_and_optimum() -> None:
    rng = np.random.default_rng(3)
    for _ in range(2000):
        d, v, a, j, _, _ = random_case(rng)
        a2 = a * 10 ** rng.uniform(-1, 1)
        j2 = j * 10 ** rng.uniform(-1, 1)
        t_opt = asym_duration(abs(d), v, a, j, a2, j2)
        dt = t_opt / 10 ** rng.uniform(0.05, 3)
        tr = s_curve(d, v, a, j, dt, a_max_dec=a2, j_max_dec=j2)
        check_trajectory(tr, d, v, a, j, dt, a2, j2)
        excess = (tr.duration - t_opt) / dt
        assert -1e-6 <= excess <= 5, (d, v, a, j, a2, j2, dt, excess)


def test_long_medium_short_moves_follow_the_filter_lengths() -> None:
    # Long: T1 = d/v, T2 = v/a, T3 = a/j exactly (10 mm at 4 mm/s, 10 mm/s^2, 100 mm/s^3).
    plan = plan_s_curve(0.01, 4e-3, 1e-2, 1e-1, dt=1e-3)
    assert (plan.decel_start, plan.acc_lengths, plan.dec_lengths) == (2500, (400, 100), (400, 100))
    tr = s_curve(0.01, 4e-3, 1e-2, 1e-1)
    assert tr.duration == pytest.approx(2.5 + 0.4 + 0.1)
    assert np.abs(tr.v).max() == pytest.approx(4e-3, rel=1e-12)
    assert np.abs(tr.a).max() == pytest.approx(1e-2, rel=1e-12)
    assert np.abs(tr.j).max() == pytest.approx(1e-1, rel=1e-12)
    # Medium: no cruise, T1 = T2 + T3 and the acceleration limit is still reached.
    tr = s_curve(0.001, 4e-3, 1e-2, 1e-1)
    assert np.abs(tr.a).max() == pytest.approx(1e-2, rel=1e-2)
    assert np.abs(tr.v).max() < 4e-3
    # Short: T1 = T2 = 2 T3 ... with v j < a^2 only jerk phases remain.
    tr = s_curve(1e-6, 4e-3, 1e-2, 1e-1)
    assert tr.duration == pytest.approx(4 * (1e-6 / 2 / 1e-1) ** (1 / 3), abs=5e-3)


def test_zero_distance_is_a_single_sample_at_rest() -> None:
    tr = s_curve(0.0, 1.0, 1.0, 1.0)
    assert tr.t.tolist() == [0.0] and tr.p.tolist() == [0.0] and tr.duration == 0.0
    tr = s_curve([0.0, 0.0], 1.0, 1.0, 1.0)
    assert tr.p.shape == (1, 2)


def test_negative_distance_mirrors_positive() -> None:
    pos = s_curve(0.3, 0.5, 2.0, 7.0, 1e-3, 1.0, 3.0)
    neg = s_curve(-0.3, 0.5, 2.0, 7.0, 1e-3, 1.0, 3.0)
    np.testing.assert_array_equal(neg.p, -pos.p)
    np.testing.assert_array_equal(neg.j, -pos.j)


# --- recursion vs direct convolution ---------------------------------------------------


def test_moving_average_recursion_equals_convolution() -> None:
    rng = np.random.default_rng(5)
    for m in (1, 2, 7, 100, 999):
        x = rng.normal(size=3000)
        direct = np.convolve(x, np.ones(m) / m)[: x.size]
        np.testing.assert_allclose(moving_average(x, m), direct, rtol=0, atol=1e-12)


def test_profile_equals_direct_convolution_of_rectangle_and_boxes() -> None:
    rng = np.random.default_rng(6)
    for _ in range(200):
        d, v, a, j, dt, _ = random_case(rng)
        a2, j2 = (
            (a, j) if rng.random() < 0.5 else (a * rng.uniform(0.2, 5), j * rng.uniform(0.2, 5))
        )
        plan = plan_s_curve(d, v, a, j, dt, a2, j2)
        _, vel, _, _ = unit_profile(plan)
        (m2a, m3a), (m2d, m3d), k = plan.acc_lengths, plan.dec_lengths, plan.decel_start
        n = plan.num_samples - 1
        box = [np.ones(m) / m for m in (m2a, m3a, m2d, m3d)]
        if (m2a, m3a) == (m2d, m3d):
            # The construction: rectangle of height V and K samples, two boxes.
            rect = np.full(k, plan.peak_velocity)
            direct = np.convolve(np.convolve(rect, box[0]), box[1])
        else:
            # Eqs. 18-21: rise of profile I joined at the cruise to the fall of II.
            rise = np.convolve(np.convolve(np.ones(n), box[0]), box[1])[:n]
            fall = np.convolve(np.convolve(np.ones(n - k), box[2]), box[3])[: n - k]
            direct = plan.peak_velocity * (rise - np.concatenate([np.zeros(k), fall]))
        expected = np.zeros(n + 1)  # v(0) = 0, then the filter output, then rest
        expected[1 : 1 + min(n, direct.size)] = direct[:n]
        direct = expected
        np.testing.assert_allclose(vel, direct, rtol=0, atol=1e-12 * plan.peak_velocity)


# --- streaming -------------------------------------------------------------------------


def stream_all(stream) -> list:
    outs = []
    while True:
        outs.append(stream.update())
        if outs[-1].status is StreamStatus.FINISHED:
            return outs


@pytest.mark.parametrize("axes", [None, 12])
def test_streaming_equals_batch_bit_for_bit(axes: int | None) -> None:
    rng = np.random.default_rng(7)
    for _ in range(60):
        d, v, a, j, dt, t_opt = random_case(rng)
        dt = max(dt, t_opt / 400)  # keep the pure-Python loop short
        if axes:
            d = rng.uniform(-1, 1, axes) * abs(d)
        a2, j2 = a * rng.uniform(0.3, 3), j * rng.uniform(0.3, 3)
        tr = s_curve(d, v, a, j, dt, a2, j2)
        stream = SCurveStream(SCurveInput(d, v, a, j, dt, a2, j2))
        outs = stream_all(stream)
        assert [o.sample for o in outs] == list(range(tr.t.size))
        assert all(o.status is StreamStatus.WORKING for o in outs[:-1])
        for field, ref in zip(("time", "position", "velocity", "acceleration", "jerk"), tr[:5]):
            np.testing.assert_array_equal(np.array([getattr(o, field) for o in outs]), ref)
        again = stream.update()  # finished: the final state, at rest
        assert again.status is StreamStatus.FINISHED and np.all(again.jerk == 0)
        np.testing.assert_array_equal(again.position, tr.p[-1])
        stream.reset()
        np.testing.assert_array_equal(stream_all(stream)[3].velocity, tr.v[3])


def test_streaming_start_offset_and_zero_move() -> None:
    outs = stream_all(SCurveStream(SCurveInput(0.2, 1.0, 2.0, 8.0, start=1.5)))
    assert outs[0].position == 1.5 and outs[-1].position == pytest.approx(1.7, abs=1e-15)
    outs = stream_all(SCurveStream(SCurveInput(0.0, 1.0, 2.0, 8.0)))
    assert len(outs) == 1 and outs[0].status is StreamStatus.FINISHED


# --- multi-axis ------------------------------------------------------------------------


def test_multi_axis_all_axes_end_on_the_same_sample() -> None:
    rng = np.random.default_rng(8)
    for _ in range(100):
        d = rng.uniform(-0.02, 0.02, 12)
        d[rng.integers(12)] = 0.0
        v = rng.uniform(2e-3, 8e-3, 12)
        a = rng.uniform(5e-3, 5e-2, 12)
        j = rng.uniform(2e-2, 5e-1, 12)
        tr = s_curve(d, v, a, j, dt=1e-3)
        assert tr.p.shape == (tr.t.size, 12)
        np.testing.assert_array_equal(tr.p[-1], d)
        moving = np.flatnonzero(d)
        last = [np.flatnonzero(tr.v[:, i])[-1] for i in moving]
        first = [np.flatnonzero(tr.v[:, i])[0] for i in moving]
        assert len(set(last)) == 1 and len(set(first)) == 1
        for i in moving:
            check_trajectory(
                Trajectory(tr.t, tr.p[:, i], tr.v[:, i], tr.a[:, i], tr.j[:, i], tr.duration),
                d[i],
                v[i],
                a[i],
                j[i],
                1e-3,
            )
        # No axis could finish later on its own: the synchronised move is as slow as the
        # slowest axis and, with phase synchronisation, at most as slow as its limits force.
        alone = max(s_curve(d[i], v[i], a[i], j[i]).duration for i in moving)
        assert tr.duration >= alone - 1e-12


def test_multi_axis_with_common_limits_is_as_fast_as_the_longest_axis() -> None:
    d = np.linspace(-0.01, 0.012, 12)
    tr = s_curve(d, 4e-3, 1e-2, 1e-1)
    longest = s_curve(0.012, 4e-3, 1e-2, 1e-1)
    assert tr.duration == longest.duration
    np.testing.assert_array_equal(tr.v[:, -1], longest.v)


# --- polynomial baseline ---------------------------------------------------------------


def test_polynomial_baseline_meets_limits_and_the_optimum() -> None:
    rng = np.random.default_rng(9)
    for _ in range(300):
        d, v, a, j, dt, _ = random_case(rng)
        a2, j2 = a * rng.uniform(0.3, 3), j * rng.uniform(0.3, 3)
        t_opt = asym_duration(abs(d), v, a, j, a2, j2)
        dt = t_opt / 10 ** rng.uniform(0.05, 3)
        tr = polynomial_s_curve(d, v, a, j, dt, a2, j2)
        assert tr.p[-1] == d and tr.v[-1] == 0 and tr.a[-1] == 0
        assert 0 <= tr.duration - t_opt < dt * (1 + 1e-9)
        assert np.abs(tr.v).max() <= v * (1 + REL)
        assert np.abs(tr.a).max() <= max(a, a2) * (1 + REL)
        assert np.abs(tr.j).max() <= max(j, j2) * (1 + REL)
    # Same move as the convolution planner, up to the half-sample lag of the FIR form.
    conv, poly = s_curve(0.01, 4e-3, 1e-2, 1e-1), polynomial_s_curve(0.01, 4e-3, 1e-2, 1e-1)
    assert conv.duration == poly.duration
    np.testing.assert_allclose(conv.p, poly.p, rtol=0, atol=4e-3 * 1e-3)
    outs = stream_all(PolynomialStream(SCurveInput(0.01, 4e-3, 1e-2, 1e-1)))
    np.testing.assert_allclose([o.position for o in outs], poly.p, rtol=0, atol=1e-15)


# --- bad input -------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"v_max": 0.0}, ["v_max = 0.0", "finite number > 0"]),
        ({"a_max": -1.0}, ["a_max = -1.0", "> 0"]),
        ({"j_max": float("nan")}, ["j_max = nan", "finite number > 0"]),
        ({"a_max_dec": float("inf")}, ["a_max_dec = inf"]),
        ({"j_max_dec": 0}, ["j_max_dec = 0.0"]),
        ({"distance": float("nan")}, ["distance = nan", "finite number"]),
        ({"dt": 0.0}, ["dt = 0.0", "> 0"]),
        ({"dt": 5.0}, ["dt = 5.0", "<= 3", "shorter than one sample"]),
        ({"distance": [[1.0]]}, ["distance", "shape (1, 1)", "1-D"]),
        ({"distance": [1.0, 2.0], "v_max": [1.0, 2.0, 3.0]}, ["v_max", "shape (3,)", "(2,)"]),
    ],
)
def test_bad_input_raises_a_clear_error(kwargs: dict, words: list[str]) -> None:
    args = {"distance": 1.0, "v_max": 1.0, "a_max": 1.0, "j_max": 1.0, "dt": 1e-3} | kwargs
    with pytest.raises(TrajectoryError) as info:
        s_curve(**args)
    for word in words:
        assert word in str(info.value)
    assert isinstance(info.value, CablekitError) and isinstance(info.value, ValueError)
    with pytest.raises(TrajectoryError):
        polynomial_s_curve(**args)


def test_plan_reports_its_lengths() -> None:
    plan = plan_s_curve(0.3, 0.5, 2.0, 7.0, 1e-3, 1.0, 3.0)
    assert isinstance(plan, SCurvePlan)
    # Peaks of the unit shape, times the distance.
    assert plan.peak_velocity * 0.3 <= 0.5 * (1 + REL)
    assert plan.peak_acceleration * 0.3 <= 2.0 * (1 + REL)
    assert plan.peak_deceleration * 0.3 <= 1.0 * (1 + REL)
    assert plan.peak_jerk * 0.3 <= 7.0 * (1 + REL)
    assert plan.peak_jerk_dec * 0.3 <= 3.0 * (1 + REL)
    tr = s_curve(0.3, 0.5, 2.0, 7.0, 1e-3, 1.0, 3.0)
    assert np.abs(tr.j).max() == pytest.approx(0.3 * max(plan.peak_jerk, plan.peak_jerk_dec))
    assert plan.duration == (plan.num_samples - 1) * 1e-3
    assert plan.duration >= plan.optimal_duration
