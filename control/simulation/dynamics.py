"""The equations of motion on held cables and one step of the theta method.

``M(q) a + C(q, v) v + g(q) = tau_cables + tau_damping + tau_external``, with
the commanded unstretched lengths of the cables as a function of time
(:class:`Commands`: linear between the output times; :class:`Held`: set by a
co-simulation before every step). :meth:`Dynamics.step` is the linearly
implicit theta method of the package docstring.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike
from scipy.linalg import lapack

from cablekit.arrays import FloatArray
from cablekit.control.simulation.cables import PlatformForces, RoutedForces, Stop
from cablekit.control.simulation.result import SimulationStatus
from cablekit.robots.robot import CableRobot

External = Callable[[float, FloatArray, FloatArray], ArrayLike]


class Commands:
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


class Dynamics:
    """tau, the explicit acceleration and the step matrices of one robot and its inputs.

    Args:
        robot: The robot.
        cables: Its cables' force law.
        commands: The commanded unstretched lengths over time.
        external: None, a constant ``(nv,)`` generalized force [N, N m] or a
            callable ``(t, q, v) -> (nv,)``.
        data: Pinocchio data the dynamics fill before every read (the
            caller's: a call's scratch data, or a stepper's own).
    """

    def __init__(
        self,
        robot: CableRobot,
        cables: PlatformForces | RoutedForces,
        commands: Commands | Held,
        external: FloatArray | External | None,
        data: pin.Data,
    ) -> None:
        self.robot, self.cables, self.commands = robot, cables, commands
        self.model, self.data = robot.model, data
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
        except Stop as exc:
            raise Stop(f"t = {time:.9g} s: {exc}", exc.status) from None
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
            raise Stop(
                f"the step matrix M + theta h D + (theta h)^2 K is singular at t = {time}",
                SimulationStatus.SINGULAR_STEP,
            )
        dq = h * (v + theta * dv)
        return np.asarray(pin.integrate(model, q, dq)), v + dv


class Held:
    """Commanded unstretched lengths that a co-simulation sets before every step."""

    def __init__(self, rest: FloatArray) -> None:
        self.rest = rest

    def at(self, j: int, time: float) -> FloatArray:
        """The lengths set last [m]."""
        return self.rest

    def anywhere(self, time: float) -> FloatArray:
        """The lengths set last [m]."""
        return self.rest
