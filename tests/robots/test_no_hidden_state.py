"""No hidden state: a robot's calls, in any order, give what they give on a fresh robot.

The robot's one cache (:meth:`CableRobot.derived`) and its per-thread scratch
data are shared by every call; neither may let one call change another's
result. Each call below runs on a robot that has already served a random
sequence of other calls, and must equal, bit for bit, the same call on a
robot that has served none.
"""

import copy
import pickle
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cablekit
from cablekit import CablekitError
from cablekit.control import inverse_dynamics, stiffness, workspace

#: Configurations of each robot the calls draw from.
POSES = 3


def _poses(robot: cablekit.CableRobot, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    lo, hi = np.where(np.isfinite(lo), lo, -1.0), np.where(np.isfinite(hi), hi, 1.0)
    span = np.minimum(hi - lo, 2.0)
    return robot.neutral() + 0.05 * (rng.random((POSES, robot.nq)) - 0.5) * span


def _platform_calls(r, q, v):
    return {
        "lengths": lambda: r.cable_lengths(q),
        "jacobian": lambda: r.cable_jacobian(q),
        "spans": lambda: r.span_geometry(q),
        "platform": lambda: r.platform_geometry(q),
        "pose": lambda: r.platform_pose(q),
        "wrench": lambda: r.wrench_matrix(q),
        "mass": lambda: r.mass_matrix(q),
        "rnea": lambda: r.rnea(q, v, -v),
        "frame": lambda: r.frame_placement(q, r.frame_names[-1]).homogeneous,
        "straight": lambda: inverse_dynamics(r, q, v, 0 * v, "straight"),
        "catenary": lambda: inverse_dynamics(r, q, v, 0 * v, "catenary"),
        "elastic": lambda: inverse_dynamics(r, q, v, 0 * v, "elastic"),  # EA = inf: refused
        "workspace": lambda: workspace.evaluate(r, q, cable_model="catenary"),
        "bounded": lambda: inverse_dynamics(r, q, v, 0 * v, "straight", (1.0, 1e5)),
        "bounds": lambda: r.tension_bounds,
    }


def _arm_calls(r, q, v):
    return {
        "lengths": lambda: r.cable_lengths(q),
        "jacobian": lambda: r.cable_jacobian(q),
        "hessians": lambda: r.span_geometry(q, hessians=True),
        "routes": lambda: r.route_points(q),
        "gravity": lambda: r.generalized_gravity(q),
        "coriolis": lambda: r.coriolis_matrix(q, v),
        "tool": lambda: r.frame_jacobian(q, "tool"),
        "stiffness": lambda: stiffness(r, q, 20.0),
        "loaded": lambda: stiffness(r, q, 35.0, np.arange(6.0)),
    }


ROBOTS = {"cdpr6": _platform_calls, "arm8": _arm_calls}


def _flat(value):
    """Every array of a result, in order (NamedTuples, lists and tuples walked)."""
    if isinstance(value, np.ndarray):
        return [value]
    if isinstance(value, (list, tuple)):
        return [a for v in value for a in _flat(v)]
    if hasattr(value, "_asdict"):
        return _flat(list(value._asdict().values()))
    if hasattr(value, "__dict__"):
        return _flat([v for k, v in sorted(vars(value).items()) if not k.startswith("_")])
    return [np.asarray(value)]


def _run(call):
    """The call's result, or its error's type and message."""
    try:
        return call()
    except CablekitError as exc:
        return np.asarray(f"{type(exc).__name__}: {exc}")


def _equal(a, b) -> bool:
    fa, fb = _flat(a), _flat(b)
    return len(fa) == len(fb) and all(
        x.shape == y.shape and np.array_equal(x, y, equal_nan=x.dtype.kind == "f")
        for x, y in zip(fa, fb)
    )


@pytest.fixture(scope="module")
def fresh():
    """Each call of the menu, on a robot that served no other call."""
    expected = {}
    for name, calls in ROBOTS.items():
        poses = _poses(cablekit.load_robot(name), seed=26)
        for k, q in enumerate(poses):
            v = np.linspace(-0.1, 0.1, len(q))[: cablekit.load_robot(name).nv]
            for call in calls(cablekit.load_robot(name), q, v):
                robot = cablekit.load_robot(name)
                expected[name, call, k] = _run(calls(robot, q, v)[call])
    return expected


@pytest.fixture(scope="module")
def used():
    """One robot of each kind, shared by every example (and so by every order of calls)."""
    return {name: cablekit.load_robot(name) for name in ROBOTS}


@settings(max_examples=25, deadline=None)
@given(data=st.data())
def test_calls_in_any_order_equal_calls_on_a_fresh_robot(fresh, used, data):
    name = data.draw(st.sampled_from(sorted(ROBOTS)), label="robot")
    robot = used[name]
    names = sorted(ROBOTS[name](robot, None, None))
    order = data.draw(
        st.lists(
            st.tuples(st.sampled_from(names), st.integers(0, POSES - 1)), min_size=2, max_size=8
        ),
        label="calls",
    )
    poses = _poses(robot, seed=26)
    for call, k in order:
        q = poses[k]
        v = np.linspace(-0.1, 0.1, len(q))[: robot.nv]
        got = _run(ROBOTS[name](robot, q, v)[call])
        assert _equal(got, fresh[name, call, k]), (name, call, k, order)


def test_the_attributes_are_read_only(cdpr):
    for attribute, value in (("cables", ()), ("model", None), ("name", "x"), ("nq", 3)):
        with pytest.raises(AttributeError, match=rf"CableRobot.{attribute} is read-only"):
            setattr(cdpr, attribute, value)
    lo, _ = cdpr.tension_bounds
    with pytest.raises(ValueError, match="read-only"):
        lo[0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        cdpr.route_segments.incidence[0, 0] = 2.0
    with pytest.raises(ValueError, match="read-only"):
        cdpr.platform_geometry(cdpr.neutral()).anchor[0, 0] = 2.0
    q = cdpr.neutral()
    q[0] += 1.0  # the caller's copy
    assert cdpr.neutral()[0] == q[0] - 1.0


def test_a_robot_keeps_its_own_model(cdpr):
    model = cdpr.model.copy()
    light = cablekit.CableRobot(model, cdpr.cables, gravity=1.0)
    heavy = cablekit.CableRobot(model, cdpr.cables, gravity=20.0)
    assert (light.gravity, heavy.gravity) == (1.0, 20.0)
    assert light.model.gravity.linear[2] == -1.0 and model.gravity.linear[2] == -cdpr.gravity
    q = cdpr.neutral()
    assert not np.array_equal(light.generalized_gravity(q), heavy.generalized_gravity(q))


def test_a_copied_or_unpickled_robot_computes_the_same(cdpr):
    q = _poses(cdpr, seed=1)
    for twin in (copy.deepcopy(cdpr), pickle.loads(pickle.dumps(cdpr))):
        assert twin.scratch_data() is not cdpr.scratch_data()
        np.testing.assert_array_equal(twin.wrench_matrix(q), cdpr.wrench_matrix(q))
        np.testing.assert_array_equal(twin.cable_jacobian(q), cdpr.cable_jacobian(q))


def test_data_is_a_deprecated_alias_of_the_scratch(cdpr):
    with pytest.warns(DeprecationWarning, match=r"CableRobot.data is deprecated: use robot\.model"):
        data = cdpr.data
    assert data is cdpr.scratch_data()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        cdpr.scratch_data()
