"""Forward dynamics and simulation of a cable robot on held (commanded) cables.

The cables are quasi-static: at every instant each cable's force follows
from its current end points and its commanded unstretched length (what a
held winch keeps), through the cable model's force law
(:meth:`CableModel.held <cablekit.kinematics.cables.CableModel.held>`). The
rigid bodies follow Pinocchio's dynamics,
``M(q) a + C(q, v) v + g(q) = tau_cables + tau_damping + tau_external``.

Two robot kinds, one force law each:

- platform robots (every cable one span from a fixed anchor to one moving
  body: cdpr6, cogiro8): any held-cable model (``"elastic"``, ``"catenary"``
  or an instance); ``tau_cables = J^T w`` with ``w`` the cables' wrench on the
  platform and J its Jacobian (:func:`~cablekit.control.cable_forces.held_wrench`);
- routed robots (cables through many frames: arm8): each cable is one
  elastic run (winch run ``l_drive`` plus path ``l_i(q)``),
  ``t_i = Elastic.run_tension(l_i(q), L0_i)``, ``tau_cables = -J_l^T t``
  (the model of :mod:`cablekit.control.statics`).

A cable shorter than its unstretched length is slack: it carries no force
and is flagged in :attr:`Simulation.slack`, never NaN.

The fixed-step integrator is the linearly implicit theta method on the
cable spring: with ``K = -d tau/dq`` (cables and gravity) and ``D = -d
tau/dv`` (the cable dashpots) at the start of the step,

    (M + theta h D + theta^2 h^2 K) dv = h (tau - C v - g) - theta h^2 K v,
    v+ = v + dv,   q+ = q (+) h (v + theta dv).

With ``theta = 1/2`` (the default) it is the trapezoidal rule linearised
once per step: A-stable (no step limit from the cable stiffness, whatever
omega_max), no numerical damping of a linear oscillator (it conserves its
energy exactly) and second order in the cable and gravity forces (Coriolis
forces and ``external`` are explicit, first order in their derivatives).
``theta = 1`` is the linearly implicit Euler method: L-stable, damps
unresolved stiff modes, first order. Its fixed points are exactly the
static equilibria.
"""

from __future__ import annotations

from collections.abc import Callable
from enum import Enum
from typing import NamedTuple, NoReturn

import numpy as np
import pinocchio as pin
import scipy.integrate
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import lapack

from cablekit import validate
from cablekit.arrays import BoolArray, FloatArray
from cablekit.control.cable_forces import cross_matrices, platform_wrench_derivative
from cablekit.errors import ArgumentError, CablekitError, ConfigurationError, SimulationError
from cablekit.kinematics.cables import CABLE_MODELS, CableModel, Elastic, cable_model
from cablekit.robots.robot import CableRobot, point_hessians

__all__ = ["IVP_METHODS", "Integrator", "Simulation", "Stepper", "simulate"]

External = Callable[[float, FloatArray, FloatArray], ArrayLike]

#: scipy's adaptive solvers that ``method="solve_ivp"`` can use (``ivp_method``).
IVP_METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")
#: Implicit solvers among them: they get the analytic Jacobian of the dynamics.
_IMPLICIT = ("Radau", "BDF", "LSODA")
#: An output interval is split into ceil(interval / dt - this) steps [-].
_STEP_SLACK = 1e-9


class Integrator(str, Enum):
    """How :func:`simulate` integrates.

    Attributes:
        FIXED: The linearly implicit theta method with a fixed step (the
            module docstring).
        SOLVE_IVP: scipy's adaptive solvers (``ivp_method``), for reference.
    """

    FIXED = "fixed"
    SOLVE_IVP = "solve_ivp"


class Simulation(NamedTuple):
    """A simulated motion at the output times (leading axis n).

    Attributes:
        t: ``(n,)`` output times [s] (fewer than asked when the run ended early).
        q: ``(n, nq)`` configurations [m, rad].
        v: ``(n, nv)`` velocities [m/s, rad/s].
        tensions: ``(n, m)`` cable tension at the attachment [N], dashpot
            included; 0 where slack.
        anchor_tensions: ``(n, m)`` tension at the anchor (winch) end [N].
        slack: ``(n, m)`` True where a cable is slack (no force).
        energy: ``(n,)`` kinetic + gravitational energy of the bodies + the
            cables' strain energy (the integral of T dl) [J]; NaN for models
            without a strain energy here (catenaries). Constant when
            ``damping`` is 0, the commanded lengths constant and no
            ``external`` force acts.
        completed: True when the run reached the last time asked for.
        reason: ``""``, or why the run ended early (the cable and the values).
        steps: Integration steps taken.
    """

    t: FloatArray
    q: FloatArray
    v: FloatArray
    tensions: FloatArray
    anchor_tensions: FloatArray
    slack: BoolArray
    energy: FloatArray
    completed: bool
    reason: str
    steps: int


class _Stop(Exception):
    """An invalid cable or motion state mid-run: the run ends with this reason."""


class _Forces(NamedTuple):
    """Generalized cable forces at one state and their derivatives."""

    tau: FloatArray  # (nv,) [N, N m]
    stiffness: FloatArray  # (nv, nv) -d tau / dq (cables only)
    damping: FloatArray  # (nv, nv) -d tau / dv


class _Outputs(NamedTuple):
    tensions: FloatArray
    anchor_tensions: FloatArray
    slack: BoolArray
    strain_energy: FloatArray


def _strain_energy(model: Elastic, run: FloatArray, rest: FloatArray) -> FloatArray:
    """Integral of T dl from L0 to the run length ``run`` ``(..., m)`` [J] (0 where slack).

    T = EA0 ln(r/L0) (c = 0) or (EA0/c)((r/L0)^c - 1) with r the run length.
    """
    c, ea = model.ea_per_tension, model.ea
    safe_c = np.where(c > 0, c, 1.0)
    ratio = run / rest
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        linear = ea * (run * np.log(ratio) - run + rest)
        power = (ea / safe_c) * ((run * ratio**safe_c - rest) / (safe_c + 1.0) - (run - rest))
        energy = np.where(c > 0, power, linear)
    return np.asarray(np.where(ratio > 1.0, energy, 0.0), dtype=np.float64)


def _dashpot(c: FloatArray, rate: FloatArray, tension: FloatArray) -> FloatArray:
    """Dashpot tension c dl/dt of taut cables, never pulling a cable below zero [N]."""
    taut = tension > 0.0
    return np.where(taut, np.maximum(c * rate, -tension), 0.0)


class _PlatformCables:
    """Held cables of any model on a platform: tau = J^T (cable wrench + dashpots)."""

    def __init__(self, robot: CableRobot, model: CableModel, damping: FloatArray) -> None:
        self.robot, self.model, self.c = robot, model, damping
        # the last cable forces: an iterative model (the catenary) starts its solve there
        self._start: FloatArray | None = None
        # d(J^T)/dq w in closed form needs a chain of 1-DOF joints (point_hessians)
        self.chain = all(j.nq == j.nv == 1 for j in list(robot.model.joints)[1:])
        self.below = np.tril(np.ones((robot.nv, robot.nv)), -1)

    def forces(self, q: FloatArray, v: FloatArray, rest: FloatArray) -> _Forces:
        """Cable forces at one state; raises _Stop for an invalid cable state."""
        try:
            anchor, attach, lever, jt = self.robot.platform_pose(q)
        except CablekitError as exc:
            raise _Stop(str(exc)) from None
        s = self.model.held(anchor, attach, rest, self._start)
        if not s.valid.all():
            raise _Stop(self._invalid(anchor, attach, rest, s.valid))
        force = self._start = s.force
        wrench, dw = platform_wrench_derivative(lever, force, s.stiffness)
        stiffness = -jt @ dw @ jt.T
        if self.chain:
            stiffness -= self._turning(jt.T, wrench)
        if not self.c.any():
            return _Forces(jt @ wrench, stiffness, np.zeros_like(stiffness))
        d = anchor - attach
        u = d / np.sqrt(np.einsum("mk,mk->m", d, d))[:, None]
        lx = cross_matrices(lever)
        w = np.concatenate([u, (lx @ u[:, :, None])[:, :, 0]], axis=1)  # (m, 6) unit wrenches
        wj = w @ jt.T  # (m, nv): dl/dt = -wj v
        f_d = _dashpot(self.c, -(wj @ v), s.tension)
        c_eff = np.where(s.tension > 0.0, self.c, 0.0)
        return _Forces(jt @ wrench + wj.T @ f_d, stiffness, (wj.T * c_eff) @ wj)

    def _turning(self, jac: FloatArray, wrench: FloatArray) -> FloatArray:
        """d(J^T)/dq at a fixed wrench: ``[j, k] = d(J[:, j] . w)/dq_k``.

        Linear rows: ``d v_j/dq_k`` of :func:`~cablekit.robots.robot.point_hessians`;
        angular rows: ``d w_j/dq_k = w_k x w_j`` for an ancestor joint k < j.
        """
        jv, jw = jac[:3], jac[3:]
        out = np.einsum("k,kjl->jl", wrench[:3], point_hessians(jv, jw))
        moment_x = cross_matrices(wrench[3:])
        return np.asarray(out + (jw.T @ (moment_x @ jw)) * self.below)

    def _invalid(
        self, anchor: FloatArray, attach: FloatArray, rest: FloatArray, valid: BoolArray
    ) -> str:
        i = int(np.argmin(valid))
        chord = float(np.linalg.norm(anchor[i] - attach[i]))
        return (
            f"cable {self.robot.cable_names[i]!r} has no valid {self.model.name} state "
            f"(unstretched length {float(rest[i]):.9g} m, chord {chord:.9g} m): an "
            "inextensible cable pulled taut, a vertical catenary or no convergence"
        )

    def outputs(self, qs: FloatArray, vs: FloatArray, rest: FloatArray) -> _Outputs:
        """Tensions, slack flags and strain energy of a batch of states."""
        geo = self.robot.platform_geometry(qs)
        assert geo.jacobian is not None
        anchor = np.broadcast_to(geo.anchor, geo.attach.shape)
        s = self.model.held(anchor, geo.attach, rest)
        tension, anchor_tension = s.tension, s.anchor_tension
        if self.c.any():
            d = anchor - geo.attach
            u = d / np.linalg.norm(d, axis=-1, keepdims=True)
            twist = np.einsum("nij,nj->ni", geo.jacobian, vs)
            omega = twist[:, None, 3:]
            rate = -np.einsum("nmk,nmk->nm", u, twist[:, None, :3] + np.cross(omega, geo.lever))
            f_d = _dashpot(self.c, rate, tension)
            tension, anchor_tension = tension + f_d, anchor_tension + f_d
        if isinstance(self.model, Elastic):
            run = np.linalg.norm(anchor - geo.attach, axis=-1) + self.model.l_drive
            energy = _strain_energy(self.model, run, rest).sum(axis=1)
        else:
            energy = np.full(len(qs), np.nan)
        return _Outputs(tension, anchor_tension, s.slack, energy)


class _RoutedCables:
    """Elastic runs through many frames: t = run_tension(l(q), L0), tau = -J_l^T t."""

    has_energy = True

    def __init__(self, robot: CableRobot, model: Elastic, damping: FloatArray) -> None:
        self.robot, self.model, self.c = robot, model, damping

    def forces(self, q: FloatArray, v: FloatArray, rest: FloatArray) -> _Forces:
        """Cable forces at one state; raises _Stop for an invalid state.

        The stiffness is the cables' axial part ``J_l^T diag(k) J_l``; the
        geometric part ``sum t_i d^2 l_i / dq^2`` (t / EA relative to it)
        is left explicit.
        """
        try:
            lengths = self.robot.cable_lengths(q)
            jl = self.robot.cable_jacobian(q)
        except CablekitError as exc:
            raise _Stop(str(exc)) from None
        t = self.model.run_tension(lengths, rest)
        taut = t > 0.0
        t = np.where(taut, t, 0.0)
        k = np.where(taut, self.model.axial_stiffness(lengths, t), 0.0)
        stiffness = (jl.T * k) @ jl
        if self.c.any():
            t = t + _dashpot(self.c, jl @ v, t)
            c_eff = np.where(taut, self.c, 0.0)
            return _Forces(-(jl.T @ t), stiffness, (jl.T * c_eff) @ jl)
        return _Forces(-(jl.T @ t), stiffness, np.zeros_like(stiffness))

    def outputs(self, qs: FloatArray, vs: FloatArray, rest: FloatArray) -> _Outputs:
        """Tensions, slack flags and strain energy of a batch of states."""
        lengths = self.robot.cable_lengths(qs)
        t = self.model.run_tension(lengths, rest)
        slack = ~(t > 0.0)
        t = np.where(slack, 0.0, t)
        if self.c.any():
            rate = np.einsum("nmv,nv->nm", self.robot.cable_jacobian(qs), vs)
            t = t + _dashpot(self.c, rate, t)
        energy = _strain_energy(self.model, lengths + self.model.l_drive, rest).sum(axis=1)
        return _Outputs(t, t, slack, energy)


class _Commands:
    """Unstretched lengths at any time: linear between the output times."""

    def __init__(self, t: FloatArray, rest: FloatArray) -> None:
        self.t, self.rest = t, rest
        self.constant = rest.ndim == 1

    def at(self, j: int, time: float) -> FloatArray:
        """Lengths at ``time`` in output interval j (t[j] <= time <= t[j + 1])."""
        if self.constant:
            return self.rest
        t0, t1 = self.t[j], self.t[j + 1]
        s = (time - t0) / (t1 - t0)
        return self.rest[j] + s * (self.rest[j + 1] - self.rest[j])

    def anywhere(self, time: float) -> FloatArray:
        """Lengths at any ``time`` (held at the ends outside t)."""
        if self.constant:
            return self.rest
        j = int(np.clip(np.searchsorted(self.t, time, side="right") - 1, 0, len(self.t) - 2))
        return self.at(j, float(np.clip(time, self.t[0], self.t[-1])))

    def samples(self, n: int) -> FloatArray:
        """The lengths at the first n output times ``(n, m)``."""
        if self.constant:
            return np.broadcast_to(self.rest, (n, len(self.rest)))
        return self.rest[:n]


class _Dynamics:
    """tau, the explicit acceleration and the step matrices of one robot and its inputs."""

    def __init__(
        self,
        robot: CableRobot,
        cables: _PlatformCables | _RoutedCables,
        commands: _Commands,
        external: FloatArray | External | None,
    ) -> None:
        self.robot, self.cables, self.commands = robot, cables, commands
        self.model, self.data = robot.model, robot.data
        self.external = external
        self._lower = np.tril_indices(robot.nv, -1)
        self._zero = np.zeros(robot.nv)

    def external_force(self, time: float, q: FloatArray, v: FloatArray) -> FloatArray:
        """The external generalized force at (time, q, v) [N, N m]."""
        if self.external is None:
            return self._zero
        if not callable(self.external):
            return self.external
        value, _ = self.robot.check_velocity(
            self.external(time, q.copy(), v.copy()), "external(t, q, v)"
        )
        return value[0]

    def acceleration(self, time: float, q: FloatArray, v: FloatArray) -> FloatArray:
        """aba(q, v, tau_cables + tau_external) [m/s^2, rad/s^2]."""
        try:
            f = self.cables.forces(q, v, self.commands.anywhere(time))
        except _Stop as exc:
            raise _Stop(f"t = {time:.9g} s: {exc}") from None
        tau = f.tau + self.external_force(time, q, v)
        return np.asarray(pin.aba(self.model, self.data, q, v, tau))

    def jacobian(self, time: float, y: FloatArray) -> FloatArray:
        """d(v, a)/d(q, v) with M^-1 times the cable and gravity stiffness (no Coriolis)."""
        nv = self.robot.nv
        q, v = y[:nv], y[nv:]
        f = self.cables.forces(q, v, self.commands.anywhere(time))
        k = f.stiffness + pin.computeGeneralizedGravityDerivatives(self.model, self.data, q)
        m_inv = pin.computeMinverse(self.model, self.data, q)
        m_inv = np.triu(m_inv) + np.triu(m_inv, 1).T
        out = np.zeros((2 * nv, 2 * nv))
        out[:nv, nv:] = np.eye(nv)
        out[nv:, :nv] = -m_inv @ k
        out[nv:, nv:] = -m_inv @ f.damping
        return out

    def step(
        self, j: int, time: float, h: float, theta: float, q: FloatArray, v: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """One linearly implicit theta step of length h from (q, v) at ``time``."""
        model, data = self.model, self.data
        f = self.cables.forces(q, v, self.commands.at(j, time + theta * h))
        tau = f.tau + self.external_force(time, q, v)
        mass = pin.crba(model, data, q)
        mass[self._lower] = mass.T[self._lower]  # crba fills the upper triangle
        nle = pin.nonLinearEffects(model, data, q, v)
        k = f.stiffness + pin.computeGeneralizedGravityDerivatives(model, data, q)
        lhs = mass + (theta * h) * f.damping + (theta * h) ** 2 * k
        rhs = h * (tau - nle) - theta * h * h * (k @ v)
        _, _, dv, info = lapack.dgesv(lhs, rhs)
        if info != 0 or not np.isfinite(dv).all():
            raise _Stop(f"the step matrix M + theta h D + (theta h)^2 K is singular at t = {time}")
        dq = h * (v + theta * dv)
        return np.asarray(pin.integrate(model, q, dq)), v + dv


class _Held:
    """Commanded unstretched lengths that a co-simulation sets before every step."""

    def __init__(self, rest: FloatArray) -> None:
        self.rest = rest

    def at(self, j: int, time: float) -> FloatArray:
        return self.rest

    def anywhere(self, time: float) -> FloatArray:
        return self.rest


class Stepper:
    """One step at a time of :func:`simulate`'s fixed-step integrator, for a co-simulation.

    What :func:`simulate` runs over a time grid, for a caller that advances
    other models between the steps (a twin stepping its emulated drives, whose
    positions set the cables' unstretched lengths).

    Args:
        robot: The robot.
        cable_model: As in :func:`simulate`.
        damping: Cable dashpots [N s/m], a number or one per cable.
        external: None, a constant ``(nv,)`` generalized force or a callable
            ``(t, q, v) -> (nv,)``.

    Raises:
        As :func:`simulate` for its arguments.
    """

    def __init__(
        self,
        robot: CableRobot,
        cable_model: str | CableModel = "elastic",
        damping: ArrayLike = 0.0,
        external: FloatArray | External | None = None,
    ) -> None:
        self.robot = robot
        self._cables = _cables(robot, cable_model, _check_damping(robot, damping))
        self._held = _Held(np.zeros(robot.num_cables))
        self._dynamics = _Dynamics(robot, self._cables, self._held, external)  # type: ignore[arg-type]

    def step(
        self,
        time: float,
        q: FloatArray,
        v: FloatArray,
        unstretched: FloatArray,
        h: float,
        implicitness: float = 1.0,
    ) -> tuple[FloatArray, FloatArray]:
        """(q, v) after one step ``h`` [s] from ``(q, v)`` at ``time`` with these lengths [m].

        Raises:
            SimulationError: An invalid cable state or a singular step matrix
                (the cable and the values in the message).
        """
        self._held.rest = np.asarray(unstretched, dtype=float)
        try:
            return self._dynamics.step(0, time, h, implicitness, q, v)
        except _Stop as exc:
            raise SimulationError(f"{self.robot.name} at t = {time:.6g} s: {exc}") from None

    def tensions(self, q: FloatArray, v: FloatArray, unstretched: FloatArray) -> FloatArray:
        """Cable tensions at one state ``(m,)`` [N] (dashpots included, 0 where slack)."""
        out = self._cables.outputs(q[None], v[None], np.asarray(unstretched, dtype=float)[None])
        return np.asarray(out.tensions[0])


def _check_times(t: ArrayLike) -> FloatArray:
    try:
        times = np.asarray(t, dtype=float)
    except (TypeError, ValueError):
        raise ArgumentError("t", t, "an array of at least 2 increasing times [s]") from None
    if times.ndim != 1 or len(times) < 2:
        raise ArgumentError(
            "t", f"shape {times.shape}", "a 1-D array of at least 2 increasing times [s]"
        )
    bad = ~np.isfinite(times)
    if bad.any():
        i = int(np.argmax(bad))
        raise ArgumentError(f"t[{i}]", float(times[i]), "finite times [s]")
    steps = np.diff(times)
    if not (steps > 0).all():
        i = int(np.argmin(steps > 0))
        raise ArgumentError(
            f"t[{i + 1}]",
            float(times[i + 1]),
            f"strictly increasing times [s] (t[{i}] = {float(times[i])!r})",
        )
    return times


def _check_unstretched(robot: CableRobot, unstretched: ArrayLike, n: int) -> FloatArray:
    m = robot.num_cables
    valid = f"unstretched lengths [m], finite and > 0, of shape ({m},) or ({n}, {m})"
    try:
        rest = np.asarray(unstretched, dtype=float)
    except (TypeError, ValueError):
        raise ArgumentError("unstretched", unstretched, valid) from None
    if rest.shape not in ((m,), (n, m)):
        raise ArgumentError("unstretched", f"shape {rest.shape}", valid)
    bad = ~(np.isfinite(rest) & (rest > 0))
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        cable = robot.cable_names[idx[-1]]
        at = f"sample {idx[0]}, " if rest.ndim == 2 else ""
        raise ArgumentError(f"unstretched ({at}cable {cable!r})", float(rest[idx]), valid)
    return rest


def _check_damping(robot: CableRobot, damping: ArrayLike) -> FloatArray:
    m = robot.num_cables
    valid = f"cable dashpot coefficients [N s/m], finite and >= 0: a scalar or ({m},)"
    try:
        c = np.asarray(damping, dtype=float)
    except (TypeError, ValueError):
        raise ArgumentError("damping", damping, valid) from None
    if c.shape not in ((), (m,)):
        raise ArgumentError("damping", f"shape {c.shape}", valid)
    c = np.broadcast_to(c, (m,)).copy()
    bad = ~(np.isfinite(c) & (c >= 0))
    if bad.any():
        i = int(np.argmax(bad))
        raise ArgumentError(f"damping (cable {robot.cable_names[i]!r})", float(c[i]), valid)
    return c


def _cables(
    robot: CableRobot, name: str | CableModel, damping: FloatArray
) -> _PlatformCables | _RoutedCables:
    key = getattr(name, "value", name)
    if not robot.is_platform and isinstance(key, str) and key != Elastic.name:
        _routed_error(robot, key)  # before building it (a weightless catenary raises)
    model = cable_model(name, robot.cables)
    if robot.is_platform:
        if type(model).held is CableModel.held:
            model.held(np.zeros((1, 3)), np.ones((1, 3)), np.ones(1))  # raises CableModelError
        return _PlatformCables(robot, model, damping)
    if not isinstance(model, Elastic):
        _routed_error(robot, model.name)
    return _RoutedCables(robot, model, damping)


def _routed_error(robot: CableRobot, name: str) -> NoReturn:
    if name not in CABLE_MODELS:
        cable_model(name, robot.cables)  # raises CableModelError with the valid names
    raise ConfigurationError(
        f"{robot.name}: cable model {name!r} needs a platform robot (every cable one free "
        "span from a fixed anchor to one moving body); a routed robot's cables are elastic "
        "runs: valid: 'elastic' or an Elastic instance"
    )


def _method(method: str | Integrator) -> Integrator:
    try:
        return Integrator(method)
    except ValueError:
        valid = ", ".join(repr(m.value) for m in Integrator)
        raise ArgumentError("method", method, valid) from None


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
            module) or ``"solve_ivp"`` (scipy's adaptive ``ivp_method``;
            vector-space configurations, nq = nv).
        dt: Largest fixed step [s]; each output interval is split into equal
            steps no longer than dt (one step when dt is longer), > 0 and finite.
            Default t[1] - t[0].
        implicitness: theta of the fixed-step method in [0.5, 1]: 0.5
            trapezoidal (energy-conserving, second order), 1 implicit Euler.
        ivp_method: One of :data:`IVP_METHODS`, for ``"solve_ivp"``.
        rtol: Relative tolerance of ``"solve_ivp"`` [-].
        atol: Absolute tolerance of ``"solve_ivp"`` [m, rad, m/s, rad/s].

    Returns:
        A :class:`Simulation`. An invalid cable state mid-run (an
        inextensible catenary pulled taut, a gimbal lock, a diverging motion)
        ends the run: ``completed`` False, ``reason`` says why and the
        arrays hold the samples reached.

    Raises:
        ArgumentError: t not strictly increasing finite times; unstretched
            lengths, damping, dt, implicitness, tolerances or ``method`` /
            ``ivp_method`` out of range.
        ConfigurationError: q0, v0 or ``external`` of the wrong shape or not
            finite; a non-elastic model on a routed robot; an inextensible
            elastic cable (EA = inf); an invalid cable state at q0.
        CableModelError: An unknown model, or one without a held-cable force law.
        WorkTooLargeError: More fixed steps than :data:`cablekit.validate.MAX_WORK_SAMPLES`.
    """
    times = _check_times(t)
    n = len(times)
    rest = _check_unstretched(robot, unstretched, n)
    q, batched = robot.check_configuration(q0)
    if batched:
        raise ConfigurationError(f"{robot.name}: q0 must have shape ({robot.nq},), got (1, ...)")
    q = q[0].copy()
    v = np.zeros(robot.nv)
    if v0 is not None:
        v_arr, v_batched = robot.check_velocity(v0, "v0")
        if v_batched:
            raise ConfigurationError(f"{robot.name}: v0 must have shape ({robot.nv},)")
        v = v_arr[0].copy()
    c = _check_damping(robot, damping)
    cables = _cables(robot, cable_model, c)
    ext: FloatArray | External | None = None
    if callable(external):
        ext = external
    elif external is not None:
        e, e_batched = robot.check_velocity(external, "external")
        if e_batched:
            raise ConfigurationError(f"{robot.name}: external must have shape ({robot.nv},)")
        ext = e[0]
    kind = _method(method)
    commands = _Commands(times, rest)
    dyn = _Dynamics(robot, cables, commands, ext)
    try:
        cables.forces(q, v, commands.anywhere(float(times[0])))
    except _Stop as exc:
        raise ConfigurationError(f"{robot.name}: at q0 and the first lengths: {exc}") from None
    dyn.external_force(float(times[0]), q, v)  # checks a callable's output once
    if kind is Integrator.FIXED:
        h_max = float(times[1] - times[0]) if dt is None else validate.positive("dt", dt, "s")
        theta = validate.finite("implicitness", implicitness)
        if not 0.5 <= theta <= 1.0:
            raise ArgumentError("implicitness", implicitness, "a number in [0.5, 1]")
        with np.errstate(over="ignore"):  # a tiny dt: inf steps, refused just below
            # at least one step per output interval: a dt longer than it is one step
            steps_per = np.maximum(1.0, np.ceil(np.diff(times) / h_max - _STEP_SLACK))
        validate.check_work(
            "simulate: the fixed steps",
            float(steps_per.sum()),
            channels=robot.nq + robot.nv,
            hint="use a larger dt or a shorter t",
        )
        counts = steps_per.astype(int)
        qs, vs, reached, steps, reason = _run_fixed(dyn, times, counts, theta, q, v)
    else:
        rtol = validate.tolerance("rtol", rtol)
        atol = validate.tolerance("atol", atol)
        if ivp_method not in IVP_METHODS:
            raise ArgumentError("ivp_method", ivp_method, ", ".join(map(repr, IVP_METHODS)))
        if robot.nq != robot.nv:
            raise ConfigurationError(
                f"{robot.name}: method 'solve_ivp' integrates q as a vector (nq = nv); this "
                f"model has nq = {robot.nq}, nv = {robot.nv}: use method 'fixed'"
            )
        qs, vs, reached, steps, reason = _run_ivp(dyn, times, ivp_method, rtol, atol, q, v)
    out = cables.outputs(qs, vs, commands.samples(reached))
    invalid = ~np.isfinite(out.tensions).all(axis=1)
    if invalid.any():  # a dense-output sample between valid steps (solve_ivp)
        reached = int(np.argmax(invalid))
        reason = reason or f"t = {times[reached]:.9g} s: a cable has no valid state"
        qs, vs = qs[:reached], vs[:reached]
        out = _Outputs(
            out.tensions[:reached],
            out.anchor_tensions[:reached],
            out.slack[:reached],
            out.strain_energy[:reached],
        )
    energy = out.strain_energy + np.array(
        [
            pin.computeKineticEnergy(robot.model, robot.data, qi, vi)
            + pin.computePotentialEnergy(robot.model, robot.data, qi)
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
        completed=reached == n,
        reason=reason,
        steps=steps,
    )


def _run_fixed(
    dyn: _Dynamics,
    times: FloatArray,
    counts: NDArray[np.int_],
    theta: float,
    q: FloatArray,
    v: FloatArray,
) -> tuple[FloatArray, FloatArray, int, int, str]:
    n = len(times)
    qs, vs = np.empty((n, len(q))), np.empty((n, len(v)))
    qs[0], vs[0] = q, v
    steps = 0
    for j in range(n - 1):
        h = float(times[j + 1] - times[j]) / int(counts[j])
        for i in range(int(counts[j])):
            time = float(times[j]) + i * h
            try:
                q, v = dyn.step(j, time, h, theta, q, v)
            except _Stop as exc:
                end = j if i == 0 else j + 1  # sample j is the state that failed when i == 0
                return qs[:end], vs[:end], end, steps, f"t = {time:.9g} s: {exc}"
            steps += 1
            if not (np.isfinite(q).all() and np.isfinite(v).all()):
                reason = f"t = {time + h:.9g} s: the motion diverged (non-finite q or v)"
                return qs[: j + 1], vs[: j + 1], j + 1, steps, reason
        qs[j + 1], vs[j + 1] = q, v
    return qs, vs, n, steps, ""


def _run_ivp(
    dyn: _Dynamics,
    times: FloatArray,
    ivp_method: str,
    rtol: float,
    atol: float,
    q: FloatArray,
    v: FloatArray,
) -> tuple[FloatArray, FloatArray, int, int, str]:
    nv = len(v)

    def rhs(time: float, y: FloatArray) -> FloatArray:
        a = dyn.acceleration(time, y[:nv], y[nv:])
        return np.concatenate([y[nv:], a])

    solver_class = getattr(scipy.integrate, ivp_method)
    extra = {"jac": dyn.jacobian} if ivp_method in _IMPLICIT else {}
    n = len(times)
    ys = np.empty((n, 2 * nv))
    ys[0] = np.concatenate([q, v])
    reached, steps, reason = 1, 0, ""
    try:
        solver = solver_class(
            rhs, float(times[0]), ys[0], float(times[-1]), rtol=rtol, atol=atol, **extra
        )
        while reached < n:
            message = solver.step()
            steps += 1
            if solver.status == "failed":
                reason = f"t = {solver.t:.9g} s: {ivp_method} failed: {message}"
                break
            k = int(np.searchsorted(times, solver.t, side="right"))
            if k > reached:
                ys[reached:k] = solver.dense_output()(times[reached:k]).T
                reached = k
            if not np.isfinite(solver.y).all():
                reason = f"t = {solver.t:.9g} s: the motion diverged (non-finite q or v)"
                break
    except _Stop as exc:
        reason = f"{exc}"
    return ys[:reached, :nv].copy(), ys[:reached, nv:].copy(), reached, steps, reason
