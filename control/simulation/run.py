"""The simulation of a cable robot on held cables over a grid of output times."""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from cablekit import validate
from cablekit.arrays import FloatArray
from cablekit.control.simulation import options as checks
from cablekit.control.simulation.cables import PlatformForces, RoutedForces, Stop, held_cables
from cablekit.control.simulation.dynamics import Commands, Dynamics, External
from cablekit.control.simulation.inputs import (
    check_damping,
    check_times,
    check_unstretched,
    external_force,
    initial_state,
)
from cablekit.control.simulation.integrators import Run, run_fixed, run_ivp
from cablekit.control.simulation.options import KEYWORD_DEFAULTS, Integrator, SimulationOptions
from cablekit.control.simulation.result import Simulation, SimulationStatus, TrajectoryReason
from cablekit.errors import ConfigurationError
from cablekit.kinematics.cables import CableModel
from cablekit.robots.robot import CableRobot

#: An output interval is split into ceil(interval / dt - this) steps [-].
_STEP_SLACK = 1e-9


def simulate(
    robot: CableRobot,
    t: ArrayLike,
    unstretched: ArrayLike,
    q0: ArrayLike,
    v0: ArrayLike | None = None,
    cable_model: str | CableModel = "elastic",
    damping: ArrayLike = 0.0,
    external: ArrayLike | External | None = None,
    method: str | Integrator = Integrator.FIXED,
    *,
    dt: float | None = None,
    implicitness: float = 0.5,
    ivp_method: str = "RK45",
    rtol: float = 1e-9,
    atol: float = 1e-12,
    options: SimulationOptions | None = None,
) -> Simulation:
    """Simulate ``robot`` on held cables of commanded unstretched lengths.

    Args:
        robot: Any cable robot: a platform (any held-cable model) or routed
            cables (elastic runs).
        t: Output times ``(n,)`` [s], strictly increasing; the run starts at t[0].
        unstretched: Commanded unstretched cable lengths [m]: ``(m,)``
            constant, or ``(n, m)`` one per output time, linear in between.
            What :meth:`CableModel.held <cablekit.kinematics.cables.CableModel.held>`
            reads: for an elastic cable the whole run (``l_drive`` plus
            path), as :func:`~cablekit.control.statics.cable_springs` gives.
        q0: Initial configuration ``(nq,)`` [m, rad].
        v0: Initial velocity ``(nv,)`` [m/s, rad/s]; default 0.
        cable_model: ``"elastic"``, ``"catenary"`` (platforms only; built
            from the spec's cables) or a held-cable model instance (e.g.
            ``Elastic(ea)``, ``Catenary(w, ea)``).
        damping: Cable dashpots [N s/m], a scalar or ``(m,)``: a dashpot in
            parallel with each cable adds ``c_i dl_i/dt`` to its tension,
            ``dl_i/dt`` the rate of its (chord or path) length, while the
            cable is taut and never below zero tension. Motions that stretch
            no cable are not damped.
        external: Generalized force on the robot [N, N m]: None, ``(nv,)``
            constant, or a callable ``(t, q, v) -> (nv,)`` (e.g. ``J^T F`` of a
            tool load; treated explicitly).
        method: ``"fixed"`` (the linearly implicit theta method, see the
            package) or ``"solve_ivp"`` (scipy's adaptive ``ivp_method``;
            vector-space configurations, nq = nv).
        dt: Largest fixed step [s]; each output interval is split into equal
            steps no longer than dt (one step when dt is longer), > 0 and finite.
            Default t[1] - t[0].
        implicitness: theta of the fixed-step method in [0.5, 1]: 0.5
            trapezoidal (energy-conserving, second order), 1 implicit Euler.
        ivp_method: One of :data:`IVP_METHODS`, for ``"solve_ivp"``.
        rtol: Relative tolerance of ``"solve_ivp"`` [-].
        atol: Absolute tolerance of ``"solve_ivp"`` [m, rad, m/s, rad/s].
        options: ``method``, ``dt``, ``implicitness``, ``ivp_method``,
            ``rtol`` and ``atol`` as one :class:`SimulationOptions` (its
            ``integrator`` is ``method``); give either it or those keywords.

    Returns:
        A :class:`Simulation`. An invalid cable state mid-run (an
        inextensible catenary pulled taut, a gimbal lock, a diverging motion)
        ends the run: ``completed`` False, ``status`` and ``reason`` say why
        and the arrays hold the samples reached.

    Raises:
        ArgumentError: t not strictly increasing finite times; unstretched
            lengths, damping, dt, implicitness, tolerances or ``method`` /
            ``ivp_method`` out of range.
        ConfigurationError: q0, v0 or ``external`` of the wrong shape or not
            finite; a non-elastic model on a routed robot; an inextensible
            elastic cable (EA = inf); an invalid cable state at q0; ``options``
            together with one of the keywords it replaces.
        CableModelError: An unknown model, or one without a held-cable force law.
        WorkTooLargeError: More fixed steps than :data:`cablekit.validate.MAX_WORK_SAMPLES`.
    """
    keywords = {"method": method, "dt": dt, "implicitness": implicitness}
    keywords.update(ivp_method=ivp_method, rtol=rtol, atol=atol)
    opts = _options(robot, options, keywords)
    times = check_times(t)
    rest = check_unstretched(robot, unstretched, len(times))
    q, v = initial_state(robot, q0, v0)
    cables = held_cables(robot, cable_model, check_damping(robot, damping))
    ext = external_force(robot, external)
    kind = checks.integrator(opts.integrator)
    commands = Commands(times, rest)
    data = robot.scratch_data()
    dyn = Dynamics(robot, cables, commands, ext, data)
    try:
        cables.forces(q, v, commands.anywhere(float(times[0])))
    except Stop as exc:
        raise ConfigurationError(f"{robot.name}: at q0 and the first lengths: {exc}") from None
    dyn.external_force(float(times[0]), q, v)  # checks a callable's output once
    if kind is Integrator.FIXED:
        run = _fixed(robot, dyn, times, opts, q, v)
    else:
        run = _adaptive(robot, dyn, times, opts, q, v)
    return _result(robot, data, cables, commands, times, run)


def _options(
    robot: CableRobot, options: SimulationOptions | None, keywords: dict[str, Any]
) -> SimulationOptions:
    """``options``, or the keywords as options; both at once is a ConfigurationError."""
    if options is None:
        return SimulationOptions._unchecked(**keywords)
    if not isinstance(options, SimulationOptions):
        raise ConfigurationError(
            f"{robot.name}: options must be a SimulationOptions, got {type(options).__name__}"
        )
    given = [name for name, value in keywords.items() if value != KEYWORD_DEFAULTS[name]]
    if given:
        raise ConfigurationError(
            f"{robot.name}: simulate got options and the keyword(s) {', '.join(given)} it "
            "replaces; valid: either options=SimulationOptions(...) or the keywords"
        )
    return options


def _fixed(
    robot: CableRobot,
    dyn: Dynamics,
    times: FloatArray,
    opts: SimulationOptions,
    q: FloatArray,
    v: FloatArray,
) -> Run:
    """The fixed-step run, its step count checked against the work limit."""
    dt = opts.dt
    h_max = float(times[1] - times[0]) if dt is None else validate.positive("dt", dt, "s")
    theta = checks.implicitness(opts.implicitness)
    with np.errstate(over="ignore"):  # a tiny dt: inf steps, refused just below
        # at least one step per output interval: a dt longer than it is one step
        steps_per = np.maximum(1.0, np.ceil(np.diff(times) / h_max - _STEP_SLACK))
    validate.check_work(
        "simulate: the fixed steps",
        float(steps_per.sum()),
        channels=robot.nq + robot.nv,
        hint="use a larger dt or a shorter t",
    )
    return run_fixed(dyn, times, steps_per.astype(int), theta, q, v)


def _adaptive(
    robot: CableRobot,
    dyn: Dynamics,
    times: FloatArray,
    opts: SimulationOptions,
    q: FloatArray,
    v: FloatArray,
) -> Run:
    """The solve_ivp run (vector-space configurations only)."""
    rtol = validate.tolerance("rtol", opts.rtol)
    atol = validate.tolerance("atol", opts.atol)
    method = checks.ivp_method(opts.ivp_method)
    if robot.nq != robot.nv:
        raise ConfigurationError(
            f"{robot.name}: method 'solve_ivp' integrates q as a vector (nq = nv); this "
            f"model has nq = {robot.nq}, nv = {robot.nv}: use method 'fixed'"
        )
    return run_ivp(dyn, times, method, rtol, atol, q, v)


def _result(
    robot: CableRobot,
    data: pin.Data,
    cables: PlatformForces | RoutedForces,
    commands: Commands,
    times: FloatArray,
    run: Run,
) -> Simulation:
    """The :class:`Simulation` of a run: its outputs up to the first invalid sample."""
    qs, vs, reached, reason, status = run.q, run.v, run.reached, run.reason, run.status
    out = cables.outputs(qs, vs, commands.samples(reached))
    invalid = ~np.isfinite(out.tensions).all(axis=1)
    if invalid.any():  # a dense-output sample between valid steps (solve_ivp)
        reached = int(np.argmax(invalid))
        if not reason:
            reason = f"t = {times[reached]:.9g} s: a cable has no valid state"
            status = SimulationStatus.INVALID_CABLE_STATE
        qs, vs = qs[:reached], vs[:reached]
        out = out.head(reached)
    energy = out.strain_energy + np.array(
        [
            pin.computeKineticEnergy(robot.model, data, qi, vi)
            + pin.computePotentialEnergy(robot.model, data, qi)
            for qi, vi in zip(qs, vs)
        ]
    )
    return Simulation(
        t=times[:reached],
        q=qs,
        v=vs,
        tensions=out.tensions,
        anchor_tensions=out.anchor_tensions,
        slack=out.slack,
        energy=energy,
        completed=reached == len(times),
        reason=TrajectoryReason(reason),
        steps=run.steps,
        status=np.array([status], dtype=np.int8),
    )
