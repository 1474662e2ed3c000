"""Simulation on held cables: an elastic pendulum's period and energy, settling to the statics.

The tiny one-cable robot is built inline: a mass on a vertical prismatic
joint hanging from one elastic cable, so its period and energy have closed
forms. cdpr6 runs on steel cables (its spec is inextensible), arm8 on the
held runs of the weight test.
"""

import math

import numpy as np
import pinocchio as pin
import pytest
from inline_robots import hanging_urdf
from numerics import EPS, ULPS, central_difference_atol, solved_scale, truncation_rtol

import cablekit
from cablekit.control import inverse_dynamics, simulate, weight_test
from cablekit.control.cable_forces import held_wrench
from cablekit.control.simulation.cables import PlatformForces
from cablekit.control.statics import cable_springs
from cablekit.errors import ArgumentError, CableModelError, ConfigurationError, WorkTooLargeError
from cablekit.kinematics.cables import Catenary, Elastic

G = 9.81  # [m/s^2]
#: cdpr6's cables as steel: 3.7 N/m is 4.8e-5 m^2 of steel (7850 kg/m^3); E = 210 GPa.
STEEL_EA = 1.0e7  # [N]


def hanging_robot(mass=10.0, height=3.0, ea=1e5, span=0.0):
    """A mass [kg] on a vertical prismatic joint z, one cable to an anchor at (span, 0, height)."""
    urdf = hanging_urdf(span, mass, height)
    cable = cablekit.Cable("c1", ("anchor_link", "slider"), unit_weight=0.0, ea=ea)
    return cablekit.load_robot(urdf, [cable], gravity=G)


def _crossings(t, x):
    """Times of the upward zero crossings of x(t), linear between samples."""
    k = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    return t[k] - x[k] * (t[k + 1] - t[k]) / (x[k + 1] - x[k])


# -- 1. the elastic pendulum ----------------------------------------------------------


def test_mass_on_an_elastic_cable_has_its_period_and_conserves_energy():
    """T = EA ln(l / L0): static l* = L0 exp(m g / EA), dT/dl = EA / l*, period 2 pi sqrt(m l*/EA)."""
    mass, height, ea, rest = 10.0, 3.0, 1e5, 2.0
    robot = hanging_robot(mass, height, ea)
    l_static = rest * np.exp(mass * G / ea)
    z_static = height - l_static
    period = 2 * np.pi * np.sqrt(mass * l_static / ea)
    amplitude = 1e-4 * l_static  # small: the law's curvature shifts the period by ~1e-8
    t = np.arange(0.0, 100 * period + 1e-12, period / 400)
    sim = simulate(robot, t, [rest], [z_static + amplitude], cable_model=Elastic(ea))
    assert sim.completed and sim.reason == "" and sim.steps == len(t) - 1
    assert not sim.slack.any()
    crossings = _crossings(t, sim.q[:, 0] - z_static)
    assert len(crossings) == 100
    measured = (crossings[-1] - crossings[0]) / (len(crossings) - 1)
    assert measured / period - 1 == pytest.approx(0, abs=1e-4)
    # energy: kinetic + gravity + the integral of T dl from L0 to l
    z, v = sim.q[:, 0], sim.v[:, 0]
    length = height - z
    energy = (
        0.5 * mass * v**2 + mass * G * z + ea * (length * np.log(length / rest) - length + rest)
    )
    oscillation = 0.5 * (ea / l_static) * amplitude**2  # [J], what the motion carries
    # the cable's term is EA times a difference of lengths of 2 m: each evaluation rounds
    # to 64 ulps (tests/numerics.py) of EA l, 2.8e-9 J, more than the drift allowed
    rounding = 2 * ULPS * EPS * ea * length.max()
    assert np.abs(energy - energy[0]).max() <= 1e-6 * oscillation + rounding
    np.testing.assert_allclose(sim.energy, energy, rtol=0, atol=1e-9 * oscillation)
    np.testing.assert_allclose(sim.tensions[:, 0], ea * np.log(length / rest), rtol=1e-12)


def test_fixed_step_agrees_with_scipy_solvers():
    mass, height, ea, rest = 10.0, 3.0, 1e5, 2.0
    robot = hanging_robot(mass, height, ea)
    l_static = rest * np.exp(mass * G / ea)
    period = 2 * np.pi * np.sqrt(mass * l_static / ea)
    amplitude = 1e-3
    t = np.linspace(0.0, period, 401)
    q0 = [height - l_static + amplitude]
    fixed = simulate(robot, t, [rest], q0, cable_model=Elastic(ea))
    for method in ("DOP853", "Radau"):
        ref = simulate(
            robot, t, [rest], q0, cable_model=Elastic(ea), method="solve_ivp", ivp_method=method,
            rtol=1e-11, atol=1e-13,
        )  # fmt: skip
        assert ref.completed, ref.reason
        # trapezoidal phase error after one period: 2 pi (omega h)^2 / 12 = 1.3e-4 rad
        assert np.abs(fixed.q - ref.q).max() <= 3e-4 * amplitude
    # a second-order method: halving the step quarters the error
    finer = simulate(robot, t, [rest], q0, cable_model=Elastic(ea), dt=(t[1] - t[0]) / 2)
    e1, e2 = np.abs(fixed.q - ref.q).max(), np.abs(finer.q - ref.q).max()
    assert 3.5 < e1 / e2 < 4.5


def test_platform_step_stiffness_is_the_derivative_of_the_cable_forces(cdpr):
    """-d tau / dq of the step: held_wrench's J^T (-dw) J plus the turn of J, = central differences."""
    model = Catenary(3.7, STEEL_EA)
    q0 = cdpr.neutral()
    rest = inverse_dynamics(cdpr, q0, np.zeros(6), np.zeros(6), model).unstretched[0] * 1.0001
    cables = PlatformForces(cdpr, model, np.zeros(6))
    q = q0 + np.array([0.3, -0.2, 0.1, 0.02, -0.03, 0.01])
    f = cables.forces(q, np.zeros(6), rest)
    hw = held_wrench(cdpr, model, q[None], rest)
    jac = hw.geometry.jacobian[0]
    np.testing.assert_allclose(f.tau, jac.T @ hw.wrench[0], rtol=1e-12, atol=1e-9)
    # Rounding (tests/numerics.py): each held force is solved from length equations whose
    # largest term is max(L0, H / w), so it is off by K times their rounding, and tau sums
    # m of them times (1 + lever). Truncation: the force bends over the stretch L0 1e-4.
    F, K = hw.state.force[0], hw.state.stiffness[0]
    span_terms = max(rest.max(), (np.hypot(F[:, 0], F[:, 1]) / 3.7).max())
    lever = 1.0 + np.abs(hw.geometry.lever[0]).max()
    tau_scale = len(F) * lever * solved_scale(np.abs(K).max(), span_terms)
    h = 1e-5
    fd = np.array(
        [
            -(
                cables.forces(q + h * e, np.zeros(6), rest).tau
                - cables.forces(q - h * e, np.zeros(6), rest).tau
            )
            / (2 * h)
            for e in np.eye(6)
        ]
    ).T
    atol = central_difference_atol(tau_scale, h)
    rtol = truncation_rtol(h, 1e-4 * rest.min())
    assert np.abs(fd - f.stiffness).max() <= atol + rtol * np.abs(f.stiffness).max()
    # far from equilibrium the cables' moment is large and the turn of J matters
    turn = f.stiffness - jac.T @ -hw.dwrench[0] @ jac
    assert np.abs(turn).max() > 1e-2 * np.abs(f.stiffness).max()


# -- 2. cdpr6 settles to a static equilibrium -------------------------------------------


def _residual(robot, model, q, rest):
    hw = held_wrench(robot, model, q[None], rest)
    return hw.geometry.jacobian[0].T @ hw.wrench[0] - robot.generalized_gravity(q)


def _tangent_stiffness(robot, model, q, rest, h=1e-6):
    cols = [
        -(_residual(robot, model, q + h * e, rest) - _residual(robot, model, q - h * e, rest))
        / (2 * h)
        for e in np.eye(robot.nv)
    ]
    return np.array(cols).T


def test_cdpr6_with_damping_settles_to_a_stable_static_equilibrium(cdpr):
    model = Elastic([STEEL_EA] * 6, names=cdpr.cable_names)
    q_id = cdpr.neutral()
    rest = inverse_dynamics(cdpr, q_id, np.zeros(6), np.zeros(6), model).unstretched[0]
    mg = 1200.0 * cdpr.gravity
    # the inverse-dynamics pose is an equilibrium of these lengths, but an unstable one
    assert np.abs(_residual(cdpr, model, q_id, rest)).max() <= 1e-9 * mg
    assert np.linalg.eigvals(_tangent_stiffness(cdpr, model, q_id, rest)).real.min() < 0
    k = STEEL_EA / np.linalg.norm(
        cdpr.platform_geometry(q_id).anchor - cdpr.platform_geometry(q_id).attach[0], axis=1
    )
    t = np.arange(0.0, 40.0 + 1e-9, 0.01)
    q0 = q_id + np.array([0.05, -0.03, 0.02, 0.01, -0.01, 0.02])
    sim = simulate(cdpr, t, rest, q0, cable_model=model, damping=0.3 * k)  # 0.3 s dashpots
    assert sim.completed, sim.reason
    q_end = sim.q[-1]
    assert np.abs(sim.v[-1]).max() <= 1e-9
    assert np.abs(_residual(cdpr, model, q_end, rest)).max() <= 1e-6 * mg
    assert np.linalg.eigvals(_tangent_stiffness(cdpr, model, q_end, rest)).real.min() > 0
    assert np.abs(q_end - q_id).max() > 1e-2  # it left the unstable pose
    # Newton from the end pose stays there: it is the equilibrium, not a slow drift
    q = q_end.copy()
    for _ in range(5):
        q += np.linalg.solve(
            _tangent_stiffness(cdpr, model, q, rest), _residual(cdpr, model, q, rest)
        )
    assert np.abs(q - q_end).max() <= 1e-8
    from cablekit.control import forward_kinematics

    fk = forward_kinematics(cdpr, rest, q0=q_end, cable_model=model)
    assert bool(np.all(fk.converged))
    np.testing.assert_allclose(np.reshape(fk.q, -1), q_end, atol=1e-8)


# -- 3. arm8 settles to the weight-test sag -------------------------------------------


def test_arm8_under_a_tip_load_settles_to_the_weight_test_sag(arm):
    q_ref = arm.neutral() + 0.1
    mass = 0.1
    wt = weight_test(arm, q_ref, mass)
    assert wt.converged and not wt.slack
    springs = cable_springs(arm, q_ref, wt.tensions)
    load = np.array([0.0, 0.0, -mass * arm.gravity, 0.0, 0.0, 0.0])

    def tip_load(t, q, v):
        return arm.frame_jacobian(q, "tool").T @ load

    t = np.arange(0.0, 2.0 + 1e-9, 1e-3)
    sim = simulate(
        arm, t, springs.rest_length, q_ref, cable_model=springs.model,
        damping=0.02 * springs.stiffness, external=tip_load,
    )  # fmt: skip
    assert sim.completed, sim.reason
    sag = -(arm.frame_position(sim.q[-1], "tool") - arm.frame_position(q_ref, "tool"))[2]
    assert wt.sag > 1e-3
    assert sag == pytest.approx(wt.sag, abs=1e-6)
    np.testing.assert_allclose(sim.q[-1], wt.q_loaded, atol=1e-8)
    assert np.abs(sim.v[-1]).max() <= 1e-9
    np.testing.assert_allclose(sim.tensions[0], wt.tensions, rtol=1e-9)


# -- 4. slack cables and bad input ------------------------------------------------------


def test_a_slack_cable_carries_no_force_and_the_mass_falls_freely():
    mass, height, ea, rest = 10.0, 3.0, 1e5, 2.0
    robot = hanging_robot(mass, height, ea)
    z_static = height - rest * np.exp(mass * G / ea)
    t = np.arange(0.0, 0.3, 1e-4)
    sim = simulate(robot, t, [rest], [z_static], v0=[0.5], cable_model=Elastic(ea))
    assert sim.completed
    for x in (sim.q, sim.v, sim.tensions, sim.anchor_tensions, sim.energy):
        assert np.isfinite(x).all()
    slack = sim.slack[:, 0]
    assert slack.any() and not slack.all()
    np.testing.assert_array_equal(sim.tensions[slack], 0.0)
    assert (sim.tensions[~slack] > 0).all()
    np.testing.assert_array_equal(slack, height - sim.q[:, 0] < rest)
    # in flight (slack at both ends of a step) the mass falls freely: dv = -g dt exactly
    both = slack[:-1] & slack[1:]
    inside = both[:-1] & both[1:]  # away from the transitions
    dv = np.diff(sim.v[:, 0])[:-1][inside]
    np.testing.assert_allclose(dv, -G * 1e-4, rtol=1e-9)
    # and energy is conserved through slack and taut phases (no dashpot)
    scale = 0.5 * mass * 0.5**2
    assert np.abs(sim.energy - sim.energy[0]).max() <= 1e-3 * scale


def test_an_inextensible_catenary_pulled_taut_ends_the_run_with_a_reason():
    robot = hanging_robot(mass=10.0, height=3.0, span=1.0)
    chord = np.hypot(1.0, 3.0)
    t = np.arange(0.0, 0.1, 1e-3)
    sim = simulate(robot, t, [chord + 0.003], [0.0], v0=[-5.0], cable_model=Catenary(1.0))
    assert not sim.completed
    assert "cable 'c1'" in sim.reason and "catenary" in sim.reason and "t = " in sim.reason
    assert 1 <= len(sim.t) < len(t) and len(sim.q) == len(sim.t) == len(sim.tensions)
    assert np.isfinite(sim.q).all() and np.isfinite(sim.tensions).all()
    ivp = simulate(
        robot, t, [chord + 0.003], [0.0], v0=[-5.0], cable_model=Catenary(1.0), method="solve_ivp"
    )
    assert not ivp.completed and "cable 'c1'" in ivp.reason


def test_commanded_lengths_are_followed_between_the_output_times():
    """Paying out slowly with a strong dashpot, the mass stays at the static length."""
    mass, height, ea = 10.0, 3.0, 1e5
    robot = hanging_robot(mass, height, ea)
    t = np.linspace(0.0, 2.0, 5)
    rest = np.linspace(2.0, 2.01, 5)[:, None]
    stretch = np.exp(mass * G / ea)
    sim = simulate(
        robot, t, rest, [height - 2.0 * stretch], cable_model=Elastic(ea), damping=1e4, dt=1e-3
    )
    assert sim.steps == 2000
    # steady payout at 5 mm/s: the dashpot carries c dl/dt, the spring the rest of m g
    rate = 0.01 / 2.0
    lag = np.exp((mass * G - 1e4 * rate) / ea)
    np.testing.assert_allclose(sim.q[3:, 0], height - rest[3:, 0] * lag, rtol=0, atol=1e-5)
    assert np.abs(sim.q[3:, 0] - (height - rest[3:, 0] * stretch)).min() > 5e-4  # it lags


@pytest.mark.parametrize(
    "change, error, match",
    [
        ({"t": [0.0, 0.2, 0.2]}, ArgumentError, r"t\[2\] = 0.2.*strictly increasing"),
        ({"t": [0.0, np.nan]}, ArgumentError, r"t\[1\] = nan.*finite"),
        ({"t": [0.0]}, ArgumentError, "at least 2"),
        (
            {"unstretched": [2.0, 2.0]},
            ArgumentError,
            r"unstretched.*shape \(2,\).*\(1,\) or \(3, 1\)",
        ),
        ({"unstretched": [-1.0]}, ArgumentError, r"cable 'c1'.*> 0"),
        ({"unstretched": [[2.0], [np.nan], [2.0]]}, ArgumentError, r"sample 1, cable 'c1'"),
        ({"q0": [0.0, 1.0]}, ConfigurationError, r"q must have shape \(1,\)"),
        ({"v0": [np.nan]}, ConfigurationError, "v0 has a non-finite value"),
        ({"cable_model": "elastc"}, CableModelError, "did you mean 'elastic'"),
        ({"cable_model": "straight"}, CableModelError, "force law for held cables"),
        ({"damping": -1.0}, ArgumentError, r"damping \(cable 'c1'\).*>= 0"),
        ({"damping": [1.0, 2.0]}, ArgumentError, r"damping.*shape"),
        ({"external": [1.0, 2.0]}, ConfigurationError, "external must have shape"),
        ({"external": lambda t, q, v: [np.nan]}, ConfigurationError, r"external\(t, q, v\)"),
        ({"method": "rk4"}, ArgumentError, "'fixed', 'solve_ivp'"),
        ({"method": "solve_ivp", "ivp_method": "Euler"}, ArgumentError, "'RK45'"),
        ({"implicitness": 0.3}, ArgumentError, r"implicitness.*\[0.5, 1\]"),
        ({"dt": 0.0}, ArgumentError, "dt = 0.0"),
        ({"dt": 1e-12}, WorkTooLargeError, "larger dt"),
    ],
)
def test_bad_input_names_the_value_and_the_valid_range(change, error, match):
    args = {
        "t": [0.0, 0.1, 0.2],
        "unstretched": [2.0],
        "q0": [1.0],
        "cable_model": Elastic(1e5),
        **change,
    }
    with pytest.raises(error, match=match):
        simulate(hanging_robot(), **args)


def test_robot_and_model_mismatches_are_errors(cdpr, arm):
    with pytest.raises(ConfigurationError, match="'catenary' needs a platform robot"):
        simulate(arm, [0.0, 0.1], np.ones(12), arm.neutral(), cable_model="catenary")
    with pytest.raises(ConfigurationError, match="ea = inf"):  # cdpr6's spec is inextensible
        simulate(cdpr, [0.0, 0.1], np.full(6, 150.0), cdpr.neutral(), cable_model="elastic")
    with pytest.raises(ConfigurationError, match="cable 'c1' has no valid catenary state"):
        robot = hanging_robot(span=1.0)
        simulate(robot, [0.0, 0.1], [1.0], [0.0], cable_model=Catenary(1.0))


def test_energy_of_the_bodies_is_pinocchios():
    robot = hanging_robot()
    sim = simulate(robot, [0.0, 0.01], [2.0], [0.9], v0=[0.1], cable_model=Elastic(1e5))
    q, v = sim.q[1], sim.v[1]
    data = robot.model.createData()
    bodies = pin.computeKineticEnergy(robot.model, data, q, v) + pin.computePotentialEnergy(
        robot.model, data, q
    )
    length = 3.0 - q[0]
    strain = 1e5 * (length * np.log(length / 2.0) - length + 2.0)
    assert sim.energy[1] == pytest.approx(bodies + strain, rel=1e-12)


def test_a_stepper_takes_simulates_steps(arm):
    """Stepper.step, one step at a time, is simulate's fixed-step run (implicitness 1)."""
    from cablekit.control import Stepper
    from cablekit.control.statics import cable_springs

    q_ref = arm.neutral() + 0.1
    springs = cable_springs(arm, q_ref, np.full(arm.num_cables, 20.0))
    t = np.arange(0.0, 0.02 + 1e-12, 1e-3)
    sim = simulate(
        arm, t, springs.rest_length, q_ref, cable_model=springs.model, damping=1.0,
        implicitness=1.0,
    )  # fmt: skip
    stepper = Stepper(arm, springs.model, damping=1.0)
    q, v = q_ref.copy(), np.zeros(arm.nv)
    for k in range(1, len(t)):
        q, v = stepper.step(t[k - 1], q, v, springs.rest_length, t[k] - t[k - 1])
        np.testing.assert_allclose(q, sim.q[k], rtol=0, atol=1e-12)
    np.testing.assert_allclose(
        stepper.tensions(q, v, springs.rest_length), sim.tensions[-1], rtol=1e-12
    )


def test_a_dt_longer_than_the_output_interval_is_one_step_per_interval():
    args = {"t": [0.0, 0.1, 0.2], "unstretched": [2.0], "q0": [1.0], "cable_model": Elastic(1e5)}
    robot = hanging_robot()
    default = simulate(robot, **args)  # dt = t[1] - t[0]: one step per interval
    for dt in (0.1, 1.0, 1e300):
        sim = simulate(robot, **args, dt=dt)
        assert sim.completed and sim.steps == 2
        np.testing.assert_array_equal(sim.q, default.q)
    with pytest.raises(WorkTooLargeError) as info:
        simulate(robot, **args, dt=1e-300)
    assert str(info.value) == (
        "simulate: the fixed steps: samples = 2e+299 is not valid; valid: at most 1e+07 samples "
        "and 1 GB; the estimate is 2e+299 samples of 2 values, 3.2e+291 GB; use a larger dt or "
        "a shorter t"
    )
    with pytest.raises(ArgumentError, match=r"^dt = inf is not valid; valid: a finite number > 0"):
        simulate(robot, **args, dt=math.inf)


# -- 5. options and the outcome ---------------------------------------------------------


def test_options_are_the_keywords_as_one_value():
    import dataclasses

    from cablekit.control.simulation import Integrator, SimulationOptions

    robot = hanging_robot()
    args = {"t": [0.0, 0.1, 0.2], "unstretched": [2.0], "q0": [0.9], "cable_model": Elastic(1e5)}
    assert SimulationOptions() == SimulationOptions(
        Integrator.FIXED, None, 0.5, "RK45", 1e-9, 1e-12
    )
    for keywords in (
        {"dt": 0.01, "implicitness": 0.7},
        {"method": "solve_ivp", "ivp_method": "Radau", "rtol": 1e-8, "atol": 1e-11},
    ):
        fields = {("integrator" if k == "method" else k): v for k, v in keywords.items()}
        old = simulate(robot, **args, **keywords)
        new = simulate(robot, **args, options=SimulationOptions(**fields))
        for a, b in zip(old, new):
            np.testing.assert_array_equal(a, b)
    options = SimulationOptions(integrator="solve_ivp")
    assert options.integrator is Integrator.SOLVE_IVP
    with pytest.raises(dataclasses.FrozenInstanceError):
        options.dt = 0.1  # type: ignore[misc]


@pytest.mark.parametrize(
    "fields, match",
    [
        ({"integrator": "rk4"}, r"^integrator = 'rk4' is not valid; valid: 'fixed', 'solve_ivp'"),
        ({"dt": 0.0}, "dt = 0.0"),
        ({"implicitness": 0.3}, r"implicitness.*\[0.5, 1\]"),
        ({"ivp_method": "Euler"}, "'RK45'"),
        ({"rtol": -1.0}, "rtol"),
        ({"atol": float("nan")}, "atol"),
    ],
)
def test_options_are_checked_at_construction(fields, match):
    from cablekit.control.simulation import SimulationOptions

    with pytest.raises(ArgumentError, match=match):
        SimulationOptions(**fields)


def test_options_and_the_keywords_they_replace_do_not_mix():
    from cablekit.control.simulation import SimulationOptions

    args = {"t": [0.0, 0.1], "unstretched": [2.0], "q0": [0.9], "cable_model": Elastic(1e5)}
    with pytest.raises(ConfigurationError, match=r"options and the keyword\(s\) dt, rtol it"):
        simulate(hanging_robot(), **args, dt=0.01, rtol=1e-6, options=SimulationOptions())
    with pytest.raises(ConfigurationError, match="options must be a SimulationOptions, got dict"):
        simulate(hanging_robot(), **args, options={"dt": 0.01})
    # a keyword at its default is no conflict
    simulate(hanging_robot(), **args, dt=None, options=SimulationOptions(dt=0.05))


def test_status_and_reason_report_the_one_trajectory():
    from cablekit.control.simulation import SimulationStatus

    robot = hanging_robot(mass=10.0, height=3.0, span=1.0)
    chord = np.hypot(1.0, 3.0)
    t = np.arange(0.0, 0.1, 1e-3)
    args = {"unstretched": [chord + 0.003], "q0": [0.0], "v0": [-5.0], "cable_model": Catenary(1.0)}
    for method in ("fixed", "solve_ivp"):
        sim = simulate(robot, t, **args, method=method)
        assert sim.status.dtype == np.int8 and sim.status.shape == (1,)
        assert sim.status[0] == SimulationStatus.INVALID_CABLE_STATE
        assert sim.reason(0) == sim.reason != "" and sim.reason(-1) == sim.reason
        with pytest.raises(IndexError):
            sim.reason(1)
    ok = simulate(hanging_robot(), [0.0, 0.01], [2.0], [0.9], cable_model=Elastic(1e5))
    assert ok.completed and ok.status.tolist() == [SimulationStatus.OK] and ok.reason(0) == ""
