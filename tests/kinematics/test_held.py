"""Held cables (given unstretched lengths): forces, stiffness and the platform wrench derivative.

Checked against central finite differences of the forces themselves, the
weight balance of a hanging catenary, Hooke's law, and a slack cable.
"""

import numpy as np
import pytest
from numerics import central_difference_atol, solved_scale, truncation_rtol

import cablekit
from cablekit.control.cable_forces import held_wrench
from cablekit.errors import CableModelError
from cablekit.kinematics.cables import Catenary, Elastic, Straight

ANCHORS = np.array([[10.0, 5.0, 30.0], [-10.0, 3.0, 25.0], [0.0, -8.0, 28.0], [0.5, 0.2, -6.0]])


def _attach():
    return np.random.default_rng(0).normal(size=(4, 3))


def _length_terms(model, force, L0):
    """The largest term of a held cable's length equations [m]: L0, and H / w of a catenary."""
    if not isinstance(model, Catenary):
        return float(L0.max())
    horizontal = np.hypot(force[..., 0], force[..., 1])
    return max(float(L0.max()), float((horizontal / np.min(model.unit_weight)).max()))


def _fd_stiffness(model, A, B, L0, h=1e-6):
    K = np.zeros(B.shape + (3,))
    for j in range(3):
        bp, bm = B.copy(), B.copy()
        bp[:, j] += h
        bm[:, j] -= h
        K[..., j] = (model.held(A, bp, L0).force - model.held(A, bm, L0).force) / (2 * h)
    return K


@pytest.mark.parametrize(
    "model, stretch",
    [(Catenary(3.7, 2e7), 1.001), (Catenary(3.7, np.inf), 1.002), (Elastic(2e6, 5.0), 0.999)],
)
def test_stiffness_is_the_derivative_of_the_force(model, stretch):
    A, B = ANCHORS, _attach()
    L0 = np.linalg.norm(A - B, axis=1) * stretch
    s = model.held(A, B, L0)
    assert s.valid.all() and not s.slack.any()
    K = _fd_stiffness(model, A, B, L0)
    # Rounding (tests/numerics.py): a held force is solved from length equations whose
    # largest term is max(L0, H / w), so it is off by the stiffness times their rounding.
    # Truncation: the force bends over |L0 - chord| / 20 (the 1.001 catenary's: / 8).
    terms = _length_terms(model, s.force, L0)
    atol = central_difference_atol(solved_scale(np.abs(s.stiffness).max(), terms), 1e-6)
    rtol = truncation_rtol(1e-6, np.abs(stretch - 1.0) * L0.min() / 20)
    assert np.abs(K - s.stiffness).max() <= atol + rtol * np.abs(s.stiffness).max()


def test_catenary_ends_carry_the_cable_weight_and_match_the_profile():
    model = Catenary(3.7, 2e7)
    A, B = ANCHORS, _attach()
    L0 = np.linalg.norm(A - B, axis=1) * 1.001
    s = model.held(A, B, L0)
    # the two end forces balance the cable's weight w L0 (one of the anchors is below B)
    np.testing.assert_allclose((s.force + s.anchor_force)[:, 2], -3.7 * L0, rtol=1e-12)
    np.testing.assert_allclose((s.force + s.anchor_force)[:, :2], 0, atol=1e-9)
    # and they are the ones of the model's own profile at the same chord tension
    d = A - B
    span, chord = np.hypot(d[:, 0], d[:, 1]), np.linalg.norm(d, axis=1)
    p = np.hypot(s.force[:, 0], s.force[:, 1]) * chord / span
    st = model.state(A, B, p)
    np.testing.assert_allclose(st.force, s.force, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(st.unstretched, L0, rtol=1e-9)


def test_elastic_is_hooke_and_a_short_cable_is_slack():
    model = Elastic(1e5)
    A = np.array([[0.0, 0.0, 2.0], [0.0, 0.0, 2.0]])
    B = np.zeros((2, 3))
    s = model.held(A, B, [1.99, 2.01])
    np.testing.assert_allclose(s.tension[0], 1e5 * np.log(2.0 / 1.99), rtol=1e-12)
    np.testing.assert_allclose(s.force[0], [0, 0, s.tension[0]], rtol=1e-12)
    assert list(s.slack) == [False, True] and s.tension[1] == 0 and (s.force[1] == 0).all()
    bad = model.held(A, np.array([[0.0, 0.0, 2.0], [0.0, 0.0, 0.0]]), [1.0, np.nan])
    assert not bad.valid.any() and np.isnan(bad.tension).all()


def test_inextensible_catenary_shorter_than_its_chord_is_invalid_not_an_error():
    model = Catenary(3.7)
    A, B = ANCHORS[:2], _attach()[:2]
    chord = np.linalg.norm(A - B, axis=1)
    s = model.held(A, B, [chord[0] * 0.99, chord[1] * 1.01])
    assert list(s.valid) == [False, True] and np.isnan(s.force[0]).all()


def test_straight_inextensible_has_no_held_force_law():
    with pytest.raises(CableModelError, match="elastic"):
        Straight().held(ANCHORS, _attach(), np.ones(4))


@pytest.mark.parametrize("name, model, stretch", [
    ("cdpr6", Catenary(3.7, 1e8), 1.0005),
    ("cogiro8", Elastic(1e5), 0.999),
])  # fmt: skip
def test_platform_wrench_derivative_matches_finite_differences(name, model, stretch):
    robot = cablekit.load_robot(name)
    q = robot.neutral() + np.array([0.3, -0.2, 0.1, 0.05, -0.04, 0.1])
    geo = robot.platform_geometry(q[None])
    L0 = np.linalg.norm(geo.anchor - geo.attach[0], axis=1) * stretch
    hw = held_wrench(robot, model, q[None], L0)
    # q + eps J^-1 e_k moves the platform by the twist eps e_k (to second order, which
    # central differences cancel)
    jinv = np.linalg.inv(geo.jacobian[0])
    D, eps = np.zeros((6, 6)), 1e-5
    for k in range(6):
        dq = eps * jinv[:, k]
        up = held_wrench(robot, model, (q + dq)[None], L0).wrench[0]
        down = held_wrench(robot, model, (q - dq)[None], L0).wrench[0]
        D[:, k] = (up - down) / (2 * eps)
    # Rounding: the m held forces (see above) times (1 + lever) in the wrench; truncation:
    # the forces bend over |L0 - chord| / 20.
    K = np.abs(hw.state.stiffness[0]).max()
    scale = len(L0) * (1.0 + np.abs(geo.lever[0]).max())
    scale *= solved_scale(K, _length_terms(model, hw.state.force[0], L0))
    atol = central_difference_atol(scale, eps)
    rtol = truncation_rtol(eps, np.abs(stretch - 1.0) * L0.min() / 20)
    assert np.abs(D - hw.dwrench[0]).max() <= atol + rtol * np.abs(D).max()
    # the wrench itself: force sum and moments about the origin, np.cross (independent)
    F = hw.state.force[0]
    np.testing.assert_allclose(hw.wrench[0, :3], F.sum(0), rtol=1e-12)
    np.testing.assert_allclose(hw.wrench[0, 3:], np.cross(geo.lever[0], F).sum(0), rtol=1e-12)


def test_models_declare_what_they_can_do():
    """Solvers dispatch on ``holds`` and ``linear``, never on the model's class."""
    from cablekit.kinematics.cables import CABLE_MODELS, Catenary, Elastic, Straight

    assert Elastic.holds and Catenary.holds and not Straight.holds
    assert Straight.linear and Elastic.linear and not Catenary.linear
    with pytest.raises(CableModelError, match=r"'straight' is not a cable model with a force law"):
        Straight().held(np.ones((1, 3)), np.zeros((1, 3)), [1.0])
    with pytest.raises(
        CableModelError, match=r"'catenary' is not a linear cable model.*'straight'"
    ):
        Catenary([3.7]).scaled(Straight().state(np.ones((1, 3)), np.zeros((1, 3)), 1.0), 1.0)
    assert sorted(k for k, c in CABLE_MODELS.items() if c.holds) == ["catenary", "elastic"]


def test_only_the_straight_model_is_rigid():
    """``rigid`` (the length fixes the pose) is declared, and a new force law must declare it again."""
    from cablekit.kinematics.cables import Catenary, Elastic, Straight

    assert Straight.rigid and not Elastic.rigid and not Catenary.rigid

    class Lossy(Straight):
        name = "lossy-test"

        def scaled(self, unit, tension):
            state = super().scaled(unit, tension)
            return state._replace(anchor_tension=1.02 * state.tension)

    class StillRigid(Lossy):
        rigid = True

    assert not Lossy.rigid and StillRigid.rigid
