"""Inverse dynamics on the one cable core: every route, every model, per-sample verdicts.

Each of the five findings of the core issue is a regression test here.
"""

import dataclasses
import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from inline_robots import hanging_urdf
from scipy.optimize import linprog

import cablekit
from cablekit.control import inverse_dynamics
from cablekit.control.stiffness import balancing_tensions
from cablekit.errors import CableModelError
from cablekit.kinematics.cables import CABLE_MODELS, Elastic, Straight, register

#: make fuzz (HYPOTHESIS_PROFILE=fuzz) runs 20 times the property examples.
FUZZ = 20 if os.environ.get("HYPOTHESIS_PROFILE") == "fuzz" else 1
#: yaw at which the cdpr6 wrench matrix is singular (the rest of q at the spec's rest pose).
SINGULAR_YAW = 0.7025247687024996


def with_cables(robot, **changes):
    cables = [dataclasses.replace(c, **changes) for c in robot.cables]
    return cablekit.CableRobot.from_urdf(
        robot.urdf_path, cables, name=robot.name, gravity=robot.gravity,
        neutral=robot.neutral(),
    )  # fmt: skip


def hanging_robot(span, mass=6.0, height=10.0, unit_weight=3.7, ea="inf", bounds=(0.0, 1e5)):
    """A mass on a vertical prismatic joint, hung from one cable whose anchor is offset by span."""
    urdf = hanging_urdf(span, mass, height)
    cable = cablekit.Cable(
        "c1", ("anchor_link", "slider"), unit_weight=unit_weight, ea=float(ea),
        tension_min=bounds[0], tension_max=bounds[1],
    )  # fmt: skip
    return cablekit.load_robot(urdf, [cable], gravity=9.81)


# -- finding 1: every route through one geometry path ---------------------------------


def test_arm8_straight_inverse_dynamics_is_the_gravity_balance(arm):
    rng = np.random.default_rng(2)
    for q in [arm.neutral(), *rng.uniform(-0.5, 0.5, (3, 8))]:
        zero = np.zeros(8)
        sol = inverse_dynamics(arm, q, zero, zero, "straight", tension_bounds=(20.0, 800.0))
        ref = balancing_tensions(arm, q, t_min=20.0)
        assert sol.feasible[0] and ref.feasible[0]
        np.testing.assert_allclose(sol.tensions, ref.tensions, rtol=1e-9, atol=1e-9)
        np.testing.assert_array_equal(sol.tensions, sol.anchor_tensions)
        # -J_l^T t = g: the cables hold the arm up
        jl = arm.cable_jacobian(q)
        np.testing.assert_allclose(-jl.T @ sol.tensions[0], arm.generalized_gravity(q), atol=1e-9)
        np.testing.assert_allclose(sol.lengths[0], arm.cable_lengths(q), rtol=1e-15)
    assert np.isnan(sol.platform_wrench).all()


def test_catenary_on_routed_cables_names_the_cable(arm):
    with pytest.raises(cablekit.ConfigurationError, match="m2_c0.*4 frames"):
        inverse_dynamics(arm, arm.neutral(), np.zeros(8), np.zeros(8), "catenary")


# -- the wrench matrix and the platform wrench ----------------------------------------


def test_wrench_matrix_times_tensions_is_the_platform_wrench(cdpr, cogiro):
    rng = np.random.default_rng(3)
    for robot, z in ((cdpr, 150.0), (cogiro, 2.0)):
        q = np.tile(robot.neutral(), (5, 1))
        q[:, :2] += rng.uniform(-1, 1, (5, 2))
        q[:, 2] = z
        v, a = rng.normal(0, 0.1, (5, 6)), rng.normal(0, 0.1, (5, 6))
        for model in ("straight", "catenary"):
            sol = inverse_dynamics(robot, q, v, a, model)
            assert sol.feasible.all(), sol.reason
            if model == "straight":
                W = robot.wrench_matrix(q)
                wrench = np.einsum("nkm,nm->nk", W, sol.tensions)
                np.testing.assert_allclose(sol.platform_wrench, wrench, rtol=1e-12, atol=1e-9)
            # J_platform^T wrench = tau: the wrench does the dynamics
            jac = robot.frame_jacobian(q, "platform")
            gen = np.einsum("nkv,nk->nv", jac, sol.platform_wrench)
            np.testing.assert_allclose(
                gen, sol.wrench, rtol=0, atol=1e-9 * np.abs(sol.wrench).max()
            )


def test_static_platform_wrench_is_the_weight(cdpr):
    q = cdpr.neutral()
    sol = inverse_dynamics(cdpr, q, np.zeros(6), np.zeros(6), "straight")
    np.testing.assert_allclose(sol.platform_wrench[0], [0, 0, 1200 * 9.8, 0, 0, 0], atol=1e-8)


def test_results_unchanged_against_an_independent_solve(cdpr):
    # straight cdpr6: W_gen t = tau solved with numpy from the public geometry
    q = np.tile(cdpr.neutral(), (4, 1))
    q[:, 0] += np.arange(4)
    zero = np.zeros((4, 6))
    sol = inverse_dynamics(cdpr, q, zero, zero, "straight")
    for k in range(4):
        W = -cdpr.cable_jacobian(q[k]).T
        t = np.linalg.solve(W, cdpr.rnea(q[k], zero[k], zero[k]))
        np.testing.assert_allclose(sol.tensions[k], t, rtol=1e-12)


# -- finding 2 and 3: per sample, never per batch ------------------------------------------


def singular_batch(cdpr):
    q = np.tile(cdpr.neutral(), (5, 1))
    q[:, 0] += np.arange(5) * 0.5
    q[2:4, 0] = cdpr.neutral()[0]
    q[2, 3] = SINGULAR_YAW - 1e-7  # cond(W) ~ 2e8
    q[3, 3] = SINGULAR_YAW - 1e-5  # cond(W) ~ 2e6
    return q


@pytest.mark.parametrize("model", ["straight", "catenary"])
def test_a_singular_pose_fails_alone(cdpr, model):
    q = singular_batch(cdpr)
    v = np.zeros_like(q)
    assert np.linalg.cond(cdpr.wrench_matrix(q[3])) > 1e6
    sol = inverse_dynamics(cdpr, q, v, v, model)
    assert not sol.feasible[2] and sol.reason[2]
    assert np.isnan(sol.residual[2]) or sol.residual[2] < 1e-6
    for k in (0, 1, 4):
        assert sol.feasible[k], sol.reason[k]
    for k in range(5):
        alone = inverse_dynamics(cdpr, q[k : k + 1], v[k : k + 1], v[k : k + 1], model)
        for field in ("tensions", "anchor_tensions", "horizontal", "lengths", "residual"):
            np.testing.assert_array_equal(getattr(sol, field)[k], getattr(alone, field)[0])
        assert sol.feasible[k] == alone.feasible[0] and sol.reason[k] == alone.reason[0]


def test_non_converged_samples_have_nan_residual(cdpr):
    q = singular_batch(cdpr)
    v = np.zeros_like(q)
    sol = inverse_dynamics(cdpr, q, v, v, "catenary", max_iterations=1)
    failed = ~sol.feasible
    assert failed.any()
    for k in np.flatnonzero(failed):
        assert np.isnan(sol.residual[k]) or sol.residual[k] < 1.0, sol.residual[k]
        assert np.isnan(sol.tensions[k]).all() or "tension" in sol.reason[k]


def test_single_pose_call_agrees_with_a_batch_of_one(cdpr):
    q = cdpr.neutral()
    z = np.zeros(6)
    for model in ("straight", "catenary"):
        one = inverse_dynamics(cdpr, q, z, z, model)
        batch = inverse_dynamics(cdpr, q[None], z[None], z[None], model)
        np.testing.assert_allclose(one.tensions, batch.tensions, rtol=1e-12)


# -- finding 4: heavy cables on a redundant robot -------------------------------------------

#: The starts of the redundant catenary solve's reasons: proven infeasible (a separating
#: plane), a cable that cannot meet its bounds alone, or not proven (no bound blamed).
_INFEASIBLE = (
    "no tensions within the bounds balance the wrench: the best point found leaves ",
    "cable '",
    "no equilibrium within the tension bounds found in ",
)


@pytest.mark.parametrize("ea", [math.inf, 2e5])
def test_cogiro8_catenary_never_raises_mid_batch(cogiro, ea):
    robot = with_cables(cogiro, unit_weight=50.0, ea=ea)
    rng = np.random.default_rng(6)
    q = np.zeros((40, 6))
    q[:, 0] = rng.uniform(-6, 6, 40)
    q[:, 1] = rng.uniform(-4.5, 4.5, 40)
    q[:, 2] = rng.uniform(0.5, 4.5, 40)
    v = np.zeros_like(q)
    sol = inverse_dynamics(robot, q, v, v, "catenary")
    assert sol.feasible.any() and not sol.feasible.all()
    lo, hi = robot.tension_bounds
    for k in range(len(q)):
        if sol.feasible[k]:
            assert (sol.tensions[k] >= lo - 1e-6).all() and (
                sol.anchor_tensions[k] <= hi + 1e-6
            ).all()
            assert sol.residual[k] <= 1e-9
        else:
            assert sol.reason[k].startswith(_INFEASIBLE), sol.reason[k]
            assert "5.17e+07" not in sol.reason[k]
    for k in range(0, 40, 7):
        alone = inverse_dynamics(robot, q[k : k + 1], v[:1], v[:1], "catenary")
        assert alone.feasible[0] == sol.feasible[k]
        np.testing.assert_array_equal(alone.tensions[0], sol.tensions[k])


# -- finding 5: bounds on the tension at both ends; vertical cables --------------------------


def test_near_vertical_cable_tension_is_the_weight_it_holds():
    mass, w, height = 6.0, 3.7, 10.0
    results = []
    for span in (1e-1, 1e-2, 1e-4, 1e-6, 1e-9, 0.0):
        robot = hanging_robot(span, mass=mass, unit_weight=w, height=height)
        sol = inverse_dynamics(robot, [0.0], [0.0], [0.0], "catenary")
        assert sol.feasible[0], sol.reason
        results.append((span, sol.tensions[0, 0], sol.anchor_tensions[0, 0], sol.lengths[0, 0]))
    span, t_b, t_a, length = results[-1]
    # span 0: a hanging straight cable holds the mass, the anchor also carries the cable
    assert t_b == pytest.approx(mass * 9.81, rel=1e-9)
    assert t_a == pytest.approx(mass * 9.81 + w * height, rel=1e-9)
    assert length == pytest.approx(height, rel=1e-12)
    for (s1, b1, a1, _), (s0, b0, a0, _) in zip(results[:-1], results[1:]):
        # the difference shrinks with the span (continuous down to 0)
        assert abs(b1 - b0) <= 10 * max(s1, 1e-9) * mass * 9.81
    straight = inverse_dynamics(hanging_robot(1e-2, mass=mass), [0.0], [0.0], [0.0], "straight")
    assert results[1][1] == pytest.approx(straight.tensions[0, 0], rel=1e-3)


def test_bounds_apply_to_the_tension_at_both_ends():
    mass, w, height = 6.0, 3.7, 10.0
    t_b, t_a = mass * 9.81, mass * 9.81 + w * height
    robot = hanging_robot(
        0.01, mass=mass, unit_weight=w, height=height, bounds=(0.0, 0.5 * (t_a + t_b))
    )
    sol = inverse_dynamics(robot, [0.0], [0.0], [0.0], "catenary")
    assert not sol.feasible[0]
    assert "anchor tension" in sol.reason[0] and "above its maximum" in sol.reason[0]
    robot = hanging_robot(
        0.01, mass=mass, unit_weight=w, height=height, bounds=(0.5 * (t_a + t_b), 1e5)
    )
    sol = inverse_dynamics(robot, [0.0], [0.0], [0.0], "catenary")
    assert not sol.feasible[0]
    assert "attachment tension" in sol.reason[0] and "below its minimum" in sol.reason[0]


# -- cable models as an extension point ---------------------------------------------------


def test_registry_is_what_inverse_dynamics_reads(cdpr):
    assert set(CABLE_MODELS) >= {"straight", "elastic", "catenary"}

    class DoubleStraight(Straight):
        """A test model: twice the straight-line tension in the reported tension."""

        name = "double_test"

        def scaled(self, unit, tension):
            state = super().scaled(unit, tension)
            return state._replace(tension=2 * state.tension)

    register(DoubleStraight)
    try:
        q, z = cdpr.neutral(), np.zeros(6)
        sol = inverse_dynamics(cdpr, q, z, z, "double_test")
        ref = inverse_dynamics(cdpr, q, z, z, "straight")
        np.testing.assert_allclose(sol.tensions, 2 * ref.tensions)
        assert sol.model == "double_test"
    finally:
        del CABLE_MODELS["double_test"]
    with pytest.raises(CableModelError, match="did you mean 'elastic'"):
        inverse_dynamics(cdpr, q, z, z, "elastc")


def test_elastic_model_with_c_zero_is_straight_plus_stretch(arm):
    q, z = arm.neutral(), np.zeros(8)
    st = inverse_dynamics(arm, q, z, z, "straight", tension_bounds=(20.0, 800.0))
    el = inverse_dynamics(arm, q, z, z, "elastic", tension_bounds=(20.0, 800.0))
    np.testing.assert_array_equal(st.tensions, el.tensions)
    ea = np.array([c.ea for c in arm.cables])
    np.testing.assert_allclose(el.unstretched, el.lengths * np.exp(-el.tensions / ea), rtol=1e-14)
    assert (el.unstretched < el.lengths).all()


def test_elastic_law_and_its_stiffness():
    model = Elastic([2.8e4, 2e5, 1e4], [0.0, 8.0, 30.0], [0.5, 0.0, 2.0], ["a", "b", "c"])
    length, tension = np.array([0.3, 10.0, 4.0]), np.array([20.0, 500.0, 900.0])
    run0 = model.unstretched_run(length, tension)
    np.testing.assert_allclose(model.run_tension(length, run0), tension, rtol=1e-12)
    h = 1e-7
    fd = (model.run_tension(length + h, run0) - model.run_tension(length - h, run0)) / (2 * h)
    np.testing.assert_allclose(fd, model.axial_stiffness(length, tension), rtol=1e-7)
    # EA(T) = EA0 + c T: the tangent modulus grows with tension
    ea_t = model.stiffness_ea(tension)
    np.testing.assert_allclose(ea_t, [2.8e4, 2e5 + 8 * 500, 1e4 + 30 * 900])
    np.testing.assert_allclose(
        model.axial_stiffness(length, tension), ea_t / (length + [0.5, 0, 2])
    )
    with pytest.raises(cablekit.ConfigurationError, match="'b'.*ea"):
        Elastic([1.0, math.inf], names=["a", "b"])


def test_warm_start_gives_the_same_answer(cdpr):
    t = np.linspace(0, 6, 7)
    q = np.tile(cdpr.neutral(), (7, 1))
    q[:, 0] += np.sin(t)
    z = np.zeros_like(q)
    cold = inverse_dynamics(cdpr, q, z, z, "catenary")
    prev = None
    for k in range(7):
        sol = inverse_dynamics(cdpr, q[k], z[k], z[k], "catenary", start=prev)
        np.testing.assert_allclose(sol.tensions[0], cold.tensions[k], rtol=1e-9)
        prev = sol
    with pytest.raises(cablekit.ConfigurationError, match="start"):
        inverse_dynamics(cdpr, q[0], z[0], z[0], "catenary", start=np.ones(5))


def test_first_order_parameters_carry_half_of_each_cable_weight(cdpr, cogiro):
    """W (t1 - t_straight) is the wrench of -w c / 2 at each attachment (np.cross, independent)."""
    from cablekit.reproduce.cdpr import seed_trajectory

    _, q, v, a = seed_trajectory()
    sol = inverse_dynamics(cdpr, q, v, a, "catenary")
    geo = cdpr.platform_geometry(q)
    w = np.array([c.unit_weight for c in cdpr.cables])
    share = 0.5 * w * np.linalg.norm(geo.anchor - geo.attach, axis=-1)  # (n, m)
    force = np.zeros(geo.attach.shape)
    force[..., 2] = -share
    weights = np.concatenate([force.sum(1), np.cross(geo.lever, force).sum(1)], axis=1)
    W = cdpr.wrench_matrix(q)
    lhs = np.einsum("nkm,nm->nk", W, sol.first_order_parameters - sol.straight_tensions)
    np.testing.assert_allclose(lhs, -weights, atol=1e-9 * np.abs(weights).max())
    # the better start: typically ~1e-3 from the catenary where the straight line is ~0.2 off
    off_first = np.abs(sol.first_order_parameters / sol.parameters - 1).max(axis=1)
    off_straight = np.abs(sol.straight_tensions / sol.parameters - 1).max(axis=1)
    assert np.median(off_first) < 0.01 * np.median(off_straight)
    assert off_first.max() < 0.1 * off_straight.max()
    one = inverse_dynamics(cdpr, q[3], v[3], a[3], "catenary")
    np.testing.assert_allclose(
        one.first_order_parameters[0], sol.first_order_parameters[3], rtol=1e-12
    )
    assert np.array_equal(
        inverse_dynamics(cdpr, q, v, a, "straight").first_order_parameters, sol.straight_tensions
    )
    redundant = inverse_dynamics(cogiro, cogiro.neutral(), 0, 0, "catenary")
    assert np.isnan(redundant.first_order_parameters).all()


def test_start_from_the_previous_pose_takes_one_newton_step(cdpr):
    """Shifted by the change of the first-order tensions, the previous solution is ~1e-5 off."""
    from cablekit.reproduce.cdpr import seed_trajectory

    _, q, v, a = seed_trajectory()  # 0.1 s between poses
    batch = inverse_dynamics(cdpr, q[:40], v[:40], a[:40], "catenary")
    prev = inverse_dynamics(cdpr, q[0], v[0], a[0], "catenary")
    for k in range(1, 40):
        prev = inverse_dynamics(cdpr, q[k], v[k], a[k], "catenary", start=prev)
        assert prev.feasible[0] and prev.iterations[0] == 1
        np.testing.assert_allclose(prev.tensions[0], batch.tensions[k], rtol=1e-12)


# -- property: verdicts per sample, equal to an LP ----------------------------------------


_ROBOTS = {}


def _robot(name):
    if name not in _ROBOTS:
        _ROBOTS[name] = cablekit.load_robot(name)
    return _ROBOTS[name]


def _lp_margin(W, w, lo, hi):
    """Largest s with W t = w, lo + s r <= t <= hi - s r (r = hi - lo): s >= 0 iff feasible."""
    k, m = W.shape
    r = hi - lo
    A_ub = np.vstack([np.hstack([-np.eye(m), r[:, None]]), np.hstack([np.eye(m), r[:, None]])])
    res = linprog(
        np.r_[np.zeros(m), -1.0], A_ub=A_ub, b_ub=np.concatenate([-lo, hi]),
        A_eq=np.hstack([W, np.zeros((k, 1))]), b_eq=w,
        bounds=[(None, None)] * m + [(None, 0.5)], method="highs",
    )  # fmt: skip
    return -res.fun if res.status == 0 else -np.inf


@settings(max_examples=60 * FUZZ, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    name=st.sampled_from(["cdpr6", "cogiro8"]),
    seed=st.integers(0, 2**32 - 1),
    lo=st.floats(0.0, 400.0),
    width=st.sampled_from([300.0, 3000.0, 1e5]),
)
def test_property_verdicts_are_per_sample_and_match_an_lp(name, seed, lo, width):
    robot = _robot(name)
    rng = np.random.default_rng(seed)
    n = 6
    if name == "cdpr6":
        q = np.column_stack([rng.uniform(-120, 120, (n, 2)), rng.uniform(60, 200, n),
                             rng.uniform(-0.4, 0.4, (n, 2)), -np.pi + rng.uniform(-0.4, 0.4, n)])  # fmt: skip
        scale = 1e4
    else:
        q = np.column_stack([rng.uniform(-6, 6, n), rng.uniform(-4.5, 4.5, n),
                             rng.uniform(0.3, 4.8, n), rng.uniform(-0.3, 0.3, (n, 3))])  # fmt: skip
        scale = 1.0
    bounds = (lo * scale / 10, lo * scale / 10 + width * scale / 10)
    v = rng.normal(0, 0.05, (n, 6))
    a = rng.normal(0, 0.05, (n, 6))
    sol = inverse_dynamics(robot, q, v, a, "straight", tension_bounds=bounds)
    W = -np.transpose(robot.cable_jacobian(q), (0, 2, 1))
    tau = robot.rnea(q, v, a)
    m = robot.num_cables
    lo_v, hi_v = np.full(m, bounds[0]), np.full(m, bounds[1])
    for k in range(n):
        alone = inverse_dynamics(robot, q[k : k + 1], v[k : k + 1], a[k : k + 1], "straight",
                                 tension_bounds=bounds)  # fmt: skip
        assert alone.feasible[0] == sol.feasible[k] and alone.reason[0] == sol.reason[k]
        np.testing.assert_array_equal(alone.tensions[0], sol.tensions[k])
        margin = _lp_margin(W[k], tau[k], lo_v, hi_v)
        assume(abs(margin) > 1e-6)
        assert sol.feasible[k] == (margin > 0), (margin, sol.reason[k])
    cat = inverse_dynamics(robot, q, v, a, "catenary", tension_bounds=bounds)
    for k in range(0, n, 2):
        alone = inverse_dynamics(robot, q[k : k + 1], v[k : k + 1], a[k : k + 1], "catenary",
                                 tension_bounds=bounds)  # fmt: skip
        assert alone.feasible[0] == cat.feasible[k] and alone.reason[0] == cat.reason[k]
        np.testing.assert_array_equal(alone.tensions[0], cat.tensions[k])


def test_chunks_do_not_change_the_answers(cogiro, monkeypatch):
    import importlib

    module = importlib.import_module("cablekit.control.dynamics.limits")
    rng = np.random.default_rng(8)
    q = np.column_stack([rng.uniform(-6, 6, 30), rng.uniform(-4.5, 4.5, 30), rng.uniform(0.3, 4.8, 30),
                         np.zeros((30, 3))])  # fmt: skip
    whole = inverse_dynamics(cogiro, q, 0, 0, "catenary")
    monkeypatch.setattr(module, "CHUNK", 7)
    chunked = inverse_dynamics(cogiro, q, 0, 0, "catenary")
    for field in ("tensions", "anchor_tensions", "residual", "feasible", "parameters"):
        np.testing.assert_array_equal(getattr(whole, field), getattr(chunked, field))
    assert whole.reason == chunked.reason and whole.feasible.any() and not whole.feasible.all()


@pytest.mark.parametrize("ea", [math.inf, 2e5])
def test_cogiro8_catenary_with_default_bounds_never_raises(cogiro, ea):
    """Finding 4: default bounds (0 ... inf) let OSQPException and CatenaryError escape."""
    cables = [
        cablekit.Cable(c.name, c.route, unit_weight=c.unit_weight, ea=ea) for c in cogiro.cables
    ]
    robot = cablekit.CableRobot.from_urdf(cogiro.urdf_path, cables, gravity=cogiro.gravity)
    rng = np.random.default_rng(6)
    q = np.zeros((200, 6))
    q[:, 0] = rng.uniform(-7, 7, 200)
    q[:, 1] = rng.uniform(-5.5, 5.5, 200)
    q[:, 2] = rng.uniform(0.2, 5, 200)
    sol = inverse_dynamics(robot, q, 0, 0, "catenary")
    assert 100 < sol.feasible.sum() < 200
    for k in np.flatnonzero(~sol.feasible):
        assert sol.reason[k].startswith(_INFEASIBLE), sol.reason[k]
        assert np.isnan(sol.tensions[k]).all() or "tension" in sol.reason[k]
    ok = sol.feasible
    assert (sol.residual[ok] <= 1e-9).all() and (sol.tensions[ok] >= 0).all()


def test_results_unchanged_from_before_the_core(cdpr, cogiro):
    """cdpr6 and cogiro8 tensions equal the previous implementation's to 1e-12 relative.

    Where the previous implementation stopped Newton early (its cdpr6 catenary
    tensions are up to 3.1e-12 from a solve converged to 1e-15, since it
    started from the straight line), the bound is its own distance from the
    converged solve, and ours must be within 1e-13 of that solve.
    """
    import json
    import pathlib
    import sys

    sys.path.insert(0, str(pathlib.Path(__file__).parent))
    from test_inverse_dynamics import cogiro_circle, seed_circle

    ref = json.loads((pathlib.Path(__file__).parent / "reference_id.json").read_text())
    for tag, robot, (q, v, a) in (("cdpr", cdpr, seed_circle()), ("cog", cogiro, cogiro_circle())):
        for model in ("straight", "catenary"):
            sol = inverse_dynamics(robot, q, v, a, model)
            exact = inverse_dynamics(robot, q, v, a, model, tol=1e-15)
            for field in ("tensions", "anchor_tensions"):
                for k, expected in ref[f"{tag}_{model}_{field}"].items():
                    got, best = getattr(sol, field)[int(k)], getattr(exact, field)[int(k)]
                    np.testing.assert_allclose(got, best, rtol=1e-13, err_msg=f"{tag} {model} {k}")
                    old_error = float(np.max(np.abs(np.asarray(expected) / best - 1.0)))
                    np.testing.assert_allclose(
                        got, expected, rtol=max(1e-12, 1.01 * old_error + 1e-13),
                        err_msg=f"{tag} {model} {k}",
                    )  # fmt: skip


@pytest.mark.parametrize("name", ["cdpr6", "cogiro8", "arm8"])
def test_empty_batches_give_empty_results(name):
    robot = cablekit.load_robot(name)
    q = np.zeros((0, robot.nq))
    for model in ("straight", "catenary") if robot.is_platform else ("straight", "elastic"):
        sol = inverse_dynamics(robot, q, 0, 0, model)
        assert sol.tensions.shape == (0, robot.num_cables) and sol.feasible.shape == (0,)
        assert sol.reason == [] and sol.platform_wrench.shape == (0, 6)
    assert robot.generalized_gravity(q).shape == (0, robot.nv)
    assert robot.rnea(q, q[:, : robot.nv], q[:, : robot.nv]).shape == (0, robot.nv)
    assert robot.span_geometry(q).j_attach.shape[0] == 0


@pytest.mark.parametrize("kwargs", [{"tol": float("nan")}, {"tol": -1.0}, {"max_iterations": -1}])
def test_solver_arguments_are_validated(cdpr, kwargs):
    with pytest.raises(cablekit.CablekitError, match=next(iter(kwargs))):
        inverse_dynamics(cdpr, cdpr.neutral(), 0, 0, "catenary", **kwargs)
