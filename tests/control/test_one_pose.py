"""One pose per call, as a control loop calls inverse dynamics: the same answers as a batch.

The one-pose path validates q once (by the geometry), solves on plain arrays
and evaluates a cable model at fixed end points (``CableModel.at``); these
tests hold it to the batched path and to the errors of the thorough checks.
"""

import math

import numpy as np
import pytest
from inline_robots import hanging_urdf

import cablekit
from cablekit.control import inverse_dynamics
from cablekit.errors import ArgumentError, ConfigurationError, TensionBoundsError
from cablekit.kinematics.cables import CableEnds, CablesAt, Catenary, Elastic, Straight
from cablekit.reproduce.cdpr import seed_trajectory

FIELDS = ("tensions", "anchor_tensions", "horizontal", "lengths", "unstretched", "parameters")


@pytest.fixture(scope="module")
def circle():
    _, q, v, a = seed_trajectory()
    return q, v, a


@pytest.mark.parametrize("model", ["straight", "catenary"])
def test_one_pose_calls_agree_with_the_batch(cdpr, circle, model):
    q, v, a = circle
    batch = inverse_dynamics(cdpr, q, v, a, model)
    assert batch.feasible.all()
    for k in range(0, len(q), 17):
        one = inverse_dynamics(cdpr, q[k], v[k], a[k], model)
        assert one.feasible[0] and one.reason == [""]
        assert one.residual[0] <= 1e-9 and one.model == model
        for field in FIELDS + ("straight_tensions", "first_order_parameters"):
            np.testing.assert_allclose(
                getattr(one, field)[0], getattr(batch, field)[k], rtol=1e-12, err_msg=field
            )
        np.testing.assert_allclose(one.platform_wrench[0], batch.platform_wrench[k], atol=1e-9)
        np.testing.assert_array_equal(one.wrench[0], batch.wrench[k])


def test_warm_started_chain_agrees_with_the_batch(cdpr, circle):
    q, v, a = circle
    batch = inverse_dynamics(cdpr, q, v, a, "catenary")
    prev = inverse_dynamics(cdpr, q[0], v[0], a[0], "catenary")
    for k in range(1, 60):
        prev = inverse_dynamics(cdpr, q[k], v[k], a[k], "catenary", start=prev)
        assert prev.feasible[0] and prev.residual[0] <= 1e-10
        assert prev.iterations[0] <= 2
        np.testing.assert_allclose(prev.tensions[0], batch.tensions[k], rtol=1e-9)


@pytest.mark.parametrize("tol", [1e-6, 1e-10, 1e-13])
def test_one_pose_newton_agrees_with_the_batch_at_any_tolerance(cdpr, circle, tol):
    """The one-pose Newton skips the derivatives where it expects to converge; the
    iterates, and so the iterations, are the batch's."""
    q, v, a = circle
    batch = inverse_dynamics(cdpr, q[::31], v[::31], a[::31], "catenary", tol=tol)
    for k in range(len(batch.tensions)):
        one = inverse_dynamics(cdpr, q[31 * k], v[31 * k], a[31 * k], "catenary", tol=tol)
        assert one.feasible[0] and one.residual[0] <= tol
        assert one.iterations[0] == batch.iterations[k]
        np.testing.assert_allclose(one.parameters[0], batch.parameters[k], rtol=1e-12)
    # an unreachable tolerance fails as the batch does, in as many iterations
    q0, z = cdpr.neutral(), np.zeros(6)
    alone = inverse_dynamics(cdpr, q0, z, z, "catenary", tol=1e-18, max_iterations=5)
    batch = inverse_dynamics(cdpr, q0[None], z[None], z[None], "catenary", tol=1e-18,
                             max_iterations=5)  # fmt: skip
    assert not alone.feasible[0] and alone.reason == batch.reason
    assert "no equilibrium found after 5 Newton iterations" in alone.reason[0]


def test_one_pose_checks_raise_what_the_batch_checks_raise(cdpr):
    q, z = cdpr.neutral(), np.zeros(6)
    bad = q.copy()
    bad[2] = np.nan
    # a bad q is reported before bad bounds, with the message of the batch's check
    with pytest.raises(ConfigurationError, match=r"non-finite value \(nan\) at index 2 \('z'\)"):
        inverse_dynamics(cdpr, bad, z, z, "catenary", tension_bounds=(10.0, 5.0))
    with pytest.raises(ConfigurationError, match=r"non-finite value \(nan\) at index 2"):
        inverse_dynamics(cdpr, list(bad), z, z, "catenary")
    with pytest.raises(ConfigurationError, match=r"v has a non-finite value \(inf\)"):
        inverse_dynamics(cdpr, q, np.full(6, np.inf), z)
    with pytest.raises(ConfigurationError, match=r"a must have shape \(6,\)"):
        inverse_dynamics(cdpr, q, z, np.zeros(5))
    with pytest.raises(TensionBoundsError, match=r"t_min = 10.0 N > t_max = 5.0 N"):
        inverse_dynamics(cdpr, q, z, z, "catenary", tension_bounds=(10.0, 5.0))
    # the default tol and max_iterations skip their checks; other values do not
    with pytest.raises(ArgumentError, match="tol"):
        inverse_dynamics(cdpr, q, z, z, "catenary", tol=0.0)
    with pytest.raises(ArgumentError, match="max_iterations"):
        inverse_dynamics(cdpr, q, z, z, "catenary", max_iterations=-1)
    with pytest.raises(ArgumentError, match="max_iterations"):
        inverse_dynamics(cdpr, q, z, z, "catenary", max_iterations=True)


@pytest.mark.parametrize("model", ["straight", "catenary"])
def test_every_form_of_one_pose_gives_the_same_bits(cdpr, model):
    q = cdpr.neutral() + np.array([0.3, -0.2, 0.1, 0.05, -0.04, 0.02])
    ref = inverse_dynamics(cdpr, q, np.zeros(6), np.zeros(6), model)
    for v in (0, 0.0, -0.0, [0.0] * 6, np.zeros(6, dtype=np.float32)):
        other = inverse_dynamics(cdpr, list(q), v, v, model)
        for field in FIELDS + ("residual",):
            np.testing.assert_array_equal(getattr(other, field), getattr(ref, field))
        assert other.reason == ref.reason


def _catenary_ends(n=None, rise=1.0):
    rng = np.random.default_rng(11)
    shape = (6, 3) if n is None else (n, 6, 3)
    attach = rng.uniform(-1.0, 1.0, shape)
    anchor = attach + rng.uniform(-4.0, 4.0, shape)
    anchor[..., 2] = attach[..., 2] + rise * rng.uniform(0.5, 3.0, shape[:-1])
    return anchor, attach


@pytest.mark.parametrize(
    "model",
    [
        Catenary(np.linspace(2.0, 5.0, 6)),  # the float path of one pose
        Catenary(3.7, ea=2e5),  # elastic: the general path
        Straight(),
        Elastic(2e5, 3.0, 0.5),
    ],
    ids=["catenary", "elastic-catenary", "straight", "elastic"],
)
@pytest.mark.parametrize("n", [None, 4])
def test_a_model_at_fixed_ends_is_the_model(model, n):
    anchor, attach = _catenary_ends(n)
    at = model.at(anchor, attach)
    assert isinstance(at, CablesAt)
    floor = model.minimum_parameter(anchor, attach)
    np.testing.assert_array_equal(at.minimum_parameter(), floor)
    np.testing.assert_array_equal(at.weight_share(), model.weight_share(anchor, attach))
    shape = anchor.shape[:-1]
    for p in (
        np.full(shape, 300.0),
        np.linspace(50.0, 900.0, math.prod(shape)).reshape(shape),
        np.where(np.arange(6) == 2, 0.5 * floor, 200.0),  # one slack cable
        np.where(np.arange(6) == 4, np.nan, 200.0),
        250.0,  # broadcast
    ):
        got, want = at.state(p), model.state(anchor, attach, p)
        for field, x, y in zip(want._fields, got, want):
            np.testing.assert_array_equal(x, y, err_msg=field)
        for field, x in zip(CableEnds._fields, at.ends(p)):
            np.testing.assert_array_equal(x, getattr(want, field), err_msg=field)


def test_catenary_at_ends_below_their_anchor_takes_the_general_path():
    model = Catenary(3.7)
    anchor, attach = _catenary_ends(rise=-1.0)  # every anchor below its attachment
    p = np.full(6, 400.0)
    at = model.at(anchor, attach)
    for field, x, y in zip(at.state(p)._fields, at.state(p), model.state(anchor, attach, p)):
        np.testing.assert_array_equal(x, y, err_msg=field)


def test_one_pose_of_a_robot_with_one_joint():
    """A 1-DOF platform: pinocchio returns its 6 x 1 Jacobian as a vector."""
    urdf = hanging_urdf(span=0.1, mass=6, height=10)
    cable = cablekit.Cable("c1", ("anchor_link", "slider"), unit_weight=3.7)
    robot = cablekit.load_robot(urdf, [cable], gravity=9.81)
    z = np.zeros(1)
    for model in ("straight", "catenary"):
        one = inverse_dynamics(robot, z, z, z, model)
        batch = inverse_dynamics(robot, z[None], z[None], z[None], model)
        assert one.feasible[0]
        np.testing.assert_allclose(one.tensions, batch.tensions, rtol=1e-12)
