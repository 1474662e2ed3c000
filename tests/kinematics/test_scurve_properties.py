"""Property tests of the S-curve planners on hostile numbers.

Every generated argument set either raises a :class:`cablekit.CablekitError`
whose message names an argument, or gives a move that is finite, rest to
rest, ends exactly on the distance and keeps every sample within its limits.
``HYPOTHESIS_PROFILE=fuzz`` runs 20x the examples (``make fuzz``).
"""

import os

import numpy as np
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from cablekit.errors import CablekitError
from cablekit.kinematics.polynomial import plan_polynomial
from cablekit.kinematics.scurve import plan_s_curve, trajectory_from_plan
from cablekit.kinematics.streaming import SCurveInput, SCurveStream

settings.register_profile(
    "ci", max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile(
    "fuzz", max_examples=3000, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
PROFILE = settings.get_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

#: Relative slack of the limit checks (the planner meets them to a few ulps) [-].
REL = 1e-9
#: Moves longer than this are planned but not sampled (test time) [samples].
MAX_SAMPLED = 20_000
NAMES = ("distance", "v_max", "a_max", "j_max", "a_max_dec", "j_max_dec", "dt", "samples")

HOSTILE = [np.nan, np.inf, -np.inf, 0.0, -0.0, -1.0, 5e-324, 1e-300, 1e-30, 1e30, 1e300, 1.7e308]
numbers = st.one_of(
    st.sampled_from(HOSTILE),
    st.floats(1e-4, 1e4),
    st.floats(allow_nan=True, allow_infinity=True),
)
limits = st.one_of(st.floats(1e-3, 1e3), numbers)


def _named(exc: CablekitError) -> bool:
    return any(name in str(exc) for name in NAMES)


def _check(traj, distance, v, a, j, a_dec, j_dec):
    for x in (traj.p, traj.v, traj.a, traj.j):
        assert np.isfinite(x).all()
    assert traj.p[-1] == distance and traj.p[0] == 0.0
    assert traj.v[0] == traj.v[-1] == 0.0 and traj.a[-1] == 0.0
    d = abs(distance)
    assert np.abs(traj.v).max() <= v * (1 + REL) + 1e-300 * d
    assert np.abs(traj.a).max() <= max(a, a_dec) * (1 + REL)
    assert np.abs(traj.j).max() <= max(j, j_dec) * (1 + REL)


@PROFILE
@given(
    distance=st.one_of(numbers, st.floats(-10.0, 10.0)),
    v=limits,
    a=limits,
    j=limits,
    dt=st.one_of(st.sampled_from([1e-3, 1e-2, 1e-4]), numbers),
    asym=st.one_of(st.none(), st.tuples(limits, limits)),
)
def test_s_curve_is_an_error_naming_an_argument_or_a_valid_move(distance, v, a, j, dt, asym):
    a_dec, j_dec = (a, j) if asym is None else asym
    try:
        plan = plan_s_curve(distance, v, a, j, dt, a_dec, j_dec)
    except CablekitError as exc:
        assert _named(exc), str(exc)
        return
    assert 1 <= plan.num_samples <= 100_000_000
    if plan.num_samples <= MAX_SAMPLED:
        _check(trajectory_from_plan(plan, distance), distance, v, a, j, a_dec, j_dec)


@PROFILE
@given(
    distance=st.one_of(numbers, st.floats(-10.0, 10.0)),
    v=limits,
    a=limits,
    j=limits,
    dt=st.one_of(st.sampled_from([1e-3, 1e-2]), numbers),
)
@example(distance=5e-324, v=1.0, a=5e-324, j=1.0, dt=0.001)  # found: inf - inf
def test_stream_and_polynomial_plans_error_or_plan(distance, v, a, j, dt):
    for make in (
        lambda: SCurveStream(SCurveInput(distance, v, a, j, dt)).plan.num_samples,
        lambda: plan_polynomial(distance, v, a, j, dt).num_samples,
    ):
        try:
            n = make()
        except CablekitError as exc:
            assert _named(exc), str(exc)
        else:
            assert 1 <= n <= 100_000_010
