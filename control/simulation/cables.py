"""The held cables' forces on the bodies: one force law per robot kind.

- platform robots (every cable one span from a fixed anchor to one moving
  body): any held-cable model; ``tau_cables = J^T w`` with ``w`` the cables'
  wrench on the platform and J its Jacobian (:class:`PlatformForces`);
- routed robots (cables through many frames): each cable is one elastic
  run, ``t_i = Elastic.run_tension(l_i(q), L0_i)``, ``tau_cables = -J_l^T t``
  (:class:`RoutedForces`).

Each gives the generalized force at one state with its derivatives (for the
integrator's step matrix) and the tensions, slack flags and strain energy of
a batch of states (the result's outputs). A state where the cables or the
geometry have no valid value raises :class:`Stop`, which ends the run.
"""

from __future__ import annotations

from typing import NamedTuple, NoReturn

import numpy as np

from cablekit.arrays import BoolArray, FloatArray
from cablekit.control.cable_forces import cross_matrices, platform_wrench_derivative
from cablekit.control.simulation.result import SimulationStatus
from cablekit.errors import CablekitError, ConfigurationError
from cablekit.kinematics.cables import CABLE_MODELS, CableModel, Elastic, cable_model
from cablekit.robots.robot import CableRobot, point_hessians


class Stop(Exception):
    """An invalid cable or motion state mid-run: the run ends with this reason.

    Args:
        reason: Why (the cable and the values).
        status: The :class:`SimulationStatus` it ends the run with.
    """

    def __init__(self, reason: str, status: SimulationStatus) -> None:
        super().__init__(reason)
        self.status = status


class Forces(NamedTuple):
    """Generalized cable forces at one state and their derivatives."""

    tau: FloatArray  # (nv,) [N, N m]
    stiffness: FloatArray  # (nv, nv) -d tau / dq (cables only)
    damping: FloatArray  # (nv, nv) -d tau / dv


class Outputs(NamedTuple):
    """Per output sample: tensions [N] at both ends, slack flags, strain energy [J]."""

    tensions: FloatArray
    anchor_tensions: FloatArray
    slack: BoolArray
    strain_energy: FloatArray

    def head(self, n: int) -> Outputs:
        """The first ``n`` samples."""
        return Outputs(
            self.tensions[:n], self.anchor_tensions[:n], self.slack[:n], self.strain_energy[:n]
        )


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


class PlatformForces:
    """Held cables of any model on a platform: tau = J^T (cable wrench + dashpots)."""

    def __init__(self, robot: CableRobot, model: CableModel, damping: FloatArray) -> None:
        self.robot, self.model, self.c = robot, model, damping
        # the last cable forces: an iterative model (the catenary) starts its solve there
        self._start: FloatArray | None = None
        # d(J^T)/dq w in closed form needs a chain of 1-DOF joints (point_hessians)
        self.chain = all(j.nq == j.nv == 1 for j in list(robot.model.joints)[1:])
        self.below = np.tril(np.ones((robot.nv, robot.nv)), -1)

    def forces(self, q: FloatArray, v: FloatArray, rest: FloatArray) -> Forces:
        """Cable forces at one state; raises Stop for an invalid cable state."""
        try:
            anchor, attach, lever, jt = self.robot.platform_pose(q)
        except CablekitError as exc:
            raise Stop(str(exc), SimulationStatus.INVALID_MOTION) from None
        s = self.model.held(anchor, attach, rest, self._start)
        if not s.valid.all():
            raise Stop(
                self._invalid(anchor, attach, rest, s.valid), SimulationStatus.INVALID_CABLE_STATE
            )
        force = self._start = s.force
        wrench, dw = platform_wrench_derivative(lever, force, s.stiffness)
        stiffness = -jt @ dw @ jt.T
        if self.chain:
            stiffness -= self._turning(jt.T, wrench)
        if not self.c.any():
            return Forces(jt @ wrench, stiffness, np.zeros_like(stiffness))
        d = anchor - attach
        u = d / np.sqrt(np.einsum("mk,mk->m", d, d))[:, None]
        lx = cross_matrices(lever)
        w = np.concatenate([u, (lx @ u[:, :, None])[:, :, 0]], axis=1)  # (m, 6) unit wrenches
        wj = w @ jt.T  # (m, nv): dl/dt = -wj v
        f_d = _dashpot(self.c, -(wj @ v), s.tension)
        c_eff = np.where(s.tension > 0.0, self.c, 0.0)
        return Forces(jt @ wrench + wj.T @ f_d, stiffness, (wj.T * c_eff) @ wj)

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

    def outputs(self, qs: FloatArray, vs: FloatArray, rest: FloatArray) -> Outputs:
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
        return Outputs(tension, anchor_tension, s.slack, energy)


class RoutedForces:
    """Elastic runs through many frames: t = run_tension(l(q), L0), tau = -J_l^T t."""

    has_energy = True

    def __init__(self, robot: CableRobot, model: Elastic, damping: FloatArray) -> None:
        self.robot, self.model, self.c = robot, model, damping

    def forces(self, q: FloatArray, v: FloatArray, rest: FloatArray) -> Forces:
        """Cable forces at one state; raises Stop for an invalid state.

        The stiffness is the cables' axial part ``J_l^T diag(k) J_l``; the
        geometric part ``sum t_i d^2 l_i / dq^2`` (t / EA relative to it)
        is left explicit.
        """
        try:
            lengths = self.robot.cable_lengths(q)
            jl = self.robot.cable_jacobian(q)
        except CablekitError as exc:
            raise Stop(str(exc), SimulationStatus.INVALID_MOTION) from None
        t = self.model.run_tension(lengths, rest)
        taut = t > 0.0
        t = np.where(taut, t, 0.0)
        k = np.where(taut, self.model.axial_stiffness(lengths, t), 0.0)
        stiffness = (jl.T * k) @ jl
        if self.c.any():
            t = t + _dashpot(self.c, jl @ v, t)
            c_eff = np.where(taut, self.c, 0.0)
            return Forces(-(jl.T @ t), stiffness, (jl.T * c_eff) @ jl)
        return Forces(-(jl.T @ t), stiffness, np.zeros_like(stiffness))

    def outputs(self, qs: FloatArray, vs: FloatArray, rest: FloatArray) -> Outputs:
        """Tensions, slack flags and strain energy of a batch of states."""
        lengths = self.robot.cable_lengths(qs)
        t = self.model.run_tension(lengths, rest)
        slack = ~(t > 0.0)
        t = np.where(slack, 0.0, t)
        if self.c.any():
            rate = np.einsum("nmv,nv->nm", self.robot.cable_jacobian(qs), vs)
            t = t + _dashpot(self.c, rate, t)
        energy = _strain_energy(self.model, lengths + self.model.l_drive, rest).sum(axis=1)
        return Outputs(t, t, slack, energy)


def held_cables(
    robot: CableRobot, name: str | CableModel, damping: FloatArray
) -> PlatformForces | RoutedForces:
    """The force law of ``robot``'s cables as the model ``name`` (a name or an instance).

    Raises:
        ConfigurationError: A non-elastic model on a routed robot.
        CableModelError: An unknown model, or one without a held-cable force law.
    """
    key = getattr(name, "value", name)
    if not robot.is_platform and isinstance(key, str) and key != Elastic.name:
        _routed_error(robot, key)  # before building it (a weightless catenary raises)
    model = cable_model(name, robot.cables)
    if robot.is_platform:
        if not model.holds:
            model.held(np.zeros((1, 3)), np.ones((1, 3)), np.ones(1))  # raises CableModelError
        return PlatformForces(robot, model, damping)
    if not isinstance(model, Elastic):
        _routed_error(robot, model.name)
    return RoutedForces(robot, model, damping)


def _routed_error(robot: CableRobot, name: str) -> NoReturn:
    if name not in CABLE_MODELS:
        cable_model(name, robot.cables)  # raises CableModelError with the valid names
    raise ConfigurationError(
        f"{robot.name}: cable model {name!r} needs a platform robot (every cable one free "
        "span from a fixed anchor to one moving body); a routed robot's cables are elastic "
        "runs: valid: 'elastic' or an Elastic instance"
    )
