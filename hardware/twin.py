"""The simulated arm behind the rig's interfaces: arm8 on 12 emulated lead-screw drives.

:class:`Twin` couples the arm's rigid-body dynamics (Pinocchio, the routed
elastic runs of :mod:`cablekit.control.simulation`) with one lead-screw
drive per cable, stepped together by :meth:`Twin.step`. :meth:`Twin.rig`
puts the standard :class:`~cablekit.hardware.Rig` interfaces on it: the
emulated C610s on the two virtual CAN buses carry the currents in and the
rotor feedback out, and the 12 tension sensors are read over the loopback
Modbus servers at the rate and age of the rig's RS485 budget, so
:class:`~cablekit.hardware.LoopRunner` runs on it unchanged.

Drive model, per cable (rotor angle ``theta`` [rad], speed ``omega`` [rad/s],
current ``i`` [A] clipped to the current limit)::

    J dω/dt = Kt i - b ω - τc sign(ω) - T r / η,     r = lead / (2 π gear)  [m/rad]

``r`` is the nut travel per rotor radian, ``T`` the cable tension [N]
(its load on the rotor through the screw and gearbox, one lumped
efficiency ``η``, the same for driving and back-driving: an assumption).
Coulomb friction sticks the rotor when the other torques are below ``τc``.

Sign: a positive current turns the rotor forward (counts up), the nut
travels in (the rig's travel, "pulling in is positive") and the cable's
unstretched run shortens::

    L0_i = L0_i(home) - r theta_i = L0_i(home) - lead * (rotor turns_i) / gear

so a positive current raises the tension. ``L0_i(home)`` is the run that
carries the home tensions at the home configuration
(:func:`~cablekit.control.statics.cable_springs`).

Arm: ``t_i = Elastic.run_tension(l_i(q), L0_i) + c dl_i/dt`` (a dashpot
``c`` per cable, never below zero tension), ``tau = -J_l^T t + J_tool^T F``
with ``F`` the tip load's weight plus any push; the linearly implicit Euler
step (theta = 1: its fixed points are exactly the statics of
:func:`~cablekit.control.statics.solve_equilibrium`). The tip load adds
weight only, not inertia. The drives are explicit in the tension (taken
at the start of each step): the cable's stiffness reflected on a rotor,
``k r^2``, is ~1e-6 N m/rad against J / dt^2 ~ 1 N m/rad.

Every assumed number is in :data:`PARAMETERS` with its source.
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from cablekit.arrays import FloatArray
from cablekit.control.simulation import Stepper
from cablekit.control.statics import cable_springs
from cablekit.control.stiffness import balancing_tensions, elastic_cables
from cablekit.errors import CommandRangeError, HardwareError, SimulationError
from cablekit.hardware.c610 import COUNTS_PER_TURN
from cablekit.hardware.emulator import C610Emulator, EmulatedGroup
from cablekit.hardware.plant import CablePlant, SimulatedTensionSensor
from cablekit.hardware.rig import DRIVE_PERIOD, Rig

if TYPE_CHECKING:
    from cablekit.robots import CableRobot

__all__ = ["PARAMETERS", "Parameter", "Twin", "TwinRig"]


class Parameter(NamedTuple):
    """One model parameter: its value, unit and where it comes from."""

    value: float
    unit: str
    source: str


#: Every parameter of the twin; "assumed" marks the ones no datasheet or spec gives.
PARAMETERS: dict[str, Parameter] = {
    "torque_constant": Parameter(
        0.18 / 36.0, "N m/A", "DJI M2006 P36: 0.18 N m/A at the 36:1 output, / 36 at the rotor"
    ),
    "current_limit": Parameter(10.0, "A", "C610 command range (hardware.c610.MAX_CURRENT)"),
    "rotor_inertia": Parameter(
        9.5e-7, "kg m^2", "assumed: J = b * 20 ms, the emulator's speed lag"
    ),
    "viscous_friction": Parameter(
        4.77e-5,
        "N m s/rad",
        "assumed: Kt / b = 1000 rpm/A, the emulator's steady speed per ampere",
    ),
    "coulomb_friction": Parameter(2.5e-4, "N m", "assumed: 0.05 A of rotor torque"),
    "screw_efficiency": Parameter(
        0.9, "-", "assumed: screw and gearbox lumped, driving = back-driving"
    ),
    "cable_damping": Parameter(20.0, "N s/m", "assumed: a dashpot in parallel with each run"),
    "pretension": Parameter(
        5.0,
        "N",
        "assumed: home tensions balance gravity at home, each >= this (experiments: 4..10 N)",
    ),
    "sensor_noise": Parameter(0.02, "N", "assumed (Rig.from_spec sensor_noise default)"),
    "sensor_resolution": Parameter(0.01, "N", "assumed (the rig's emulated sensors)"),
    "step": Parameter(DRIVE_PERIOD, "s", "C610 feedback period (hardware.rig.DRIVE_PERIOD)"),
}
#: [s] longest wall time a twin step waits for the sensor pollers (TwinRig.tick)
SENSOR_WAIT = 0.5
#: [s] the twin's Modbus reply timeout (wall time: the loopback server's answer time is the
#: host's, not the simulated sensor's; the simulation waits for it, see TwinRig.tick)
SENSOR_TIMEOUT = 0.25

# lead [m] and gear [-] are each cable's lead_mm and gear of the spec's [hardware] table.


def _value(name: str) -> float:
    return PARAMETERS[name].value


class Twin:
    """arm8's rigid-body dynamics on 12 simulated lead-screw drives (see the module).

    Args:
        robot: A routed robot with a ``[hardware]`` table (arm8), or its name.
        q0: Home configuration ``(nq,)`` [rad]; default the neutral one.
        tensions: Home tensions ``(m,)`` [N]; default the gravity-balancing
            ones >= :data:`PARAMETERS` ``pretension``.
        tip_mass: Mass hung at the ``tool`` frame [kg] (weight only).
        damping: Cable dashpots [N s/m], scalar or ``(m,)``; default
            :data:`PARAMETERS` ``cable_damping``.

    Raises:
        HardwareError: No ``[hardware]`` table, a platform robot, or bad arguments.
    """

    def __init__(
        self,
        robot: CableRobot | str = "arm8",
        q0: ArrayLike | None = None,
        *,
        tensions: ArrayLike | None = None,
        tip_mass: float = 0.0,
        damping: ArrayLike | None = None,
    ) -> None:
        from cablekit.robots import CableRobot, load_robot

        if not isinstance(robot, CableRobot):
            robot = load_robot(robot)
        if robot.hardware is None or robot.is_platform:
            raise HardwareError(
                f"Twin({robot.name!r}): valid: a routed robot with a [hardware] table (arm8)"
            )
        self.robot = robot
        self.cables = list(robot.cable_names)
        m = len(self.cables)
        hw = robot.hardware.cables
        self.lead = np.array([hw[c].lead_mm * 1e-3 for c in self.cables])  #: [m]
        self.gear = np.array([hw[c].gear for c in self.cables])  #: [-]
        self.ratio = self.lead / (2.0 * math.pi * self.gear)  #: nut travel per rotor rad [m/rad]
        self.q_home = robot.neutral() if q0 is None else np.asarray(q0, dtype=float).copy()
        if tensions is None:
            bal = balancing_tensions(robot, self.q_home, t_min=_value("pretension"))
            if not bal.feasible[0]:
                raise HardwareError(f"Twin: no home tensions balance gravity: {bal.reason[0]}")
            tensions = bal.tensions[0]
        self.home_tensions = np.asarray(tensions, dtype=float).copy()  #: at home [N]
        self.springs = cable_springs(robot, self.q_home, self.home_tensions)
        self.home_rest = self.springs.rest_length.copy()  #: L0(home) [m]
        c = _value("cable_damping") if damping is None else damping
        self.damping = np.broadcast_to(np.asarray(c, dtype=float), (m,)).copy()
        if not (np.isfinite(self.damping).all() and (self.damping >= 0).all()):
            raise HardwareError(f"Twin damping = {c!r} N s/m; valid: finite and >= 0")
        self._stepper = Stepper(robot, elastic_cables(robot), self.damping, self._external)
        self._rest = self.home_rest.copy()
        self._tool = robot.frame_id("tool")
        self.tip_mass = 0.0
        self.set_tip_mass(tip_mass)
        self.push = np.zeros(3)  #: external force on the tool [N], world frame
        self.time = 0.0  #: [s]
        self.q = self.q_home.copy()  #: [rad]
        self.v = np.zeros(robot.nv)  #: [rad/s]
        self.theta = np.zeros(m)  #: rotor angles from home [rad]
        self.omega = np.zeros(m)  #: rotor speeds [rad/s]
        self.currents = np.zeros(m)  #: commanded currents [A] (after the limit)
        self.tensions = self._tensions()  #: cable tensions [N] (dashpots included)
        self._emulators: list[tuple[C610Emulator, list[tuple[int, int]]]] = []

    # -- inputs ----------------------------------------------------------------------

    def index(self, cable: str) -> int:
        """The index of ``cable`` in every array.

        Raises:
            HardwareError: An unknown cable, listing the valid ones.
        """
        try:
            return self.cables.index(cable)
        except ValueError:
            raise HardwareError(
                f"{self.robot.name} has no cable {cable!r}; valid: {', '.join(self.cables)}"
            ) from None

    def set_current(self, cable: str, current: float) -> None:
        """Command one drive's current [A] directly (no CAN; clipped to the limit).

        Raises:
            HardwareError: An unknown cable.
            CommandRangeError: A current that is not finite.
        """
        k = self.index(cable)
        if not math.isfinite(current):
            raise CommandRangeError(f"current of cable {cable} [A]", current, "finite")
        limit = _value("current_limit")
        self.currents[k] = min(limit, max(-limit, float(current)))

    def silence(self, cable: str) -> None:
        """Fault injection: ``cable``'s drive stops answering (no more feedback frames).

        Raises:
            HardwareError: An unknown cable, or no rig attached (:meth:`rig`).
        """
        k = self.index(cable)
        for emulator, slots in self._emulators:
            for esc, index in slots:
                if index == k:
                    emulator.silent.add(esc)
                    return
        raise HardwareError(f"twin: no rig attached to silence {cable}'s drive (Twin.rig())")

    def set_tip_mass(self, mass: float) -> None:
        """Hang ``mass`` [kg] at the tool (weight only; 0 removes it)."""
        if not (math.isfinite(mass) and mass >= 0):
            raise HardwareError(f"tip mass = {mass!r} kg; valid: finite and >= 0")
        self.tip_mass = float(mass)

    def clock(self) -> float:
        """The simulated time [s] (the rig's sensor clock)."""
        return self.time

    def _external(self, time: float, q: FloatArray, v: FloatArray) -> FloatArray:
        force = self.push + np.array([0.0, 0.0, -self.tip_mass * self.robot.gravity])
        if not force.any():
            return np.zeros(self.robot.nv)
        jac = self.robot.frame_jacobian(q, "tool")
        return np.asarray(jac[:3].T @ force)

    # -- state -----------------------------------------------------------------------

    @property
    def rest_length(self) -> FloatArray:
        """Unstretched runs the drives hold, ``L0(home) - r theta`` [m]."""
        return np.asarray(self.home_rest - self.ratio * self.theta)

    @property
    def tool_position(self) -> FloatArray:
        """Tool origin [m]."""
        return self.robot.frame_position(self.q, "tool")

    def _tensions(self) -> FloatArray:
        return self._stepper.tensions(self.q, self.v, self._rest)

    def tension(self, cable: str) -> float:
        """Tension of ``cable`` now [N]."""
        return float(self.tensions[self.index(cable)])

    # -- the step --------------------------------------------------------------------

    def step(self, dt: float = DRIVE_PERIOD) -> None:
        """Advance the drives and the arm together by ``dt`` [s].

        With a rig attached the drives first apply the command frames waiting
        on the buses and afterwards answer with their feedback.

        Raises:
            HardwareError: ``dt`` not > 0, or the arm's state became invalid.
        """
        if not (math.isfinite(dt) and dt > 0):
            raise HardwareError(f"twin step dt = {dt!r} s; valid: finite and > 0")
        for emulator, slots in self._emulators:
            emulator.receive()
            for esc, k in slots:
                current = emulator.motors[esc].current
                self.set_current(self.cables[k], current)
        kt, b = _value("torque_constant"), _value("viscous_friction")
        j, tc = _value("rotor_inertia"), _value("coulomb_friction")
        load = self.tensions * self.ratio / _value("screw_efficiency")
        momentum = j * self.omega + dt * (kt * self.currents - load)
        stuck = np.abs(momentum) <= dt * tc
        self.omega = np.where(stuck, 0.0, (momentum - np.sign(momentum) * dt * tc) / (j + dt * b))
        self.theta = self.theta + dt * self.omega
        self._rest = self.rest_length
        try:
            self.q, self.v = self._stepper.step(self.time, self.q, self.v, self._rest, dt)
        except SimulationError as exc:
            raise HardwareError(f"twin: {exc}") from None
        if not (np.isfinite(self.q).all() and np.isfinite(self.v).all()):
            raise HardwareError(f"twin at t = {self.time:.6g} s: the arm's motion diverged")
        self.time += dt
        self.tensions = self._tensions()
        for emulator, slots in self._emulators:
            for esc, k in slots:
                motor = emulator.motors[esc]
                motor.counts = self.theta[k] * COUNTS_PER_TURN / (2.0 * math.pi)
                motor.rpm = self.omega[k] * 60.0 / (2.0 * math.pi)
            emulator.time = self.time
            emulator.publish()

    def steady_speed(self, cable: str, current: float) -> float:
        """The rotor speed [rad/s] a constant ``current`` [A] settles at under today's tension.

        ``(Kt i - T r / η -+ τc) / b``, 0 while friction holds the rotor.
        """
        k = self.index(cable)
        drive = _value("torque_constant") * current - (
            self.tensions[k] * self.ratio[k] / _value("screw_efficiency")
        )
        tc = _value("coulomb_friction")
        if abs(drive) <= tc:
            return 0.0
        return (drive - math.copysign(tc, drive)) / _value("viscous_friction")

    # -- the rig ---------------------------------------------------------------------

    def rig(
        self, rate_hz: float = 500.0, *, sensor_noise: float | None = None, seed: int = 0
    ) -> TwinRig:
        """A :class:`TwinRig` on this twin: the spec's buses, drives and sensor lines.

        Args:
            rate_hz: Highest loop rate [Hz] (the buses are checked for it).
            sensor_noise: Sensor noise [N]; default :data:`PARAMETERS` ``sensor_noise``.
            seed: Added to each sensor's noise seed.
        """
        noise = _value("sensor_noise") if sensor_noise is None else float(sensor_noise)
        rig = TwinRig.from_spec(
            self.robot,
            rate_hz=rate_hz,
            sensor_noise=noise,
            sensor_timeout=SENSOR_TIMEOUT,
            sensor_process=False,  # lockstep: the samples age in simulated time (tick)
        )
        if not isinstance(rig, TwinRig):  # from_spec builds cls
            rig.close()
            raise HardwareError("Rig.from_spec did not build a TwinRig")
        try:
            rig.attach(self, noise, seed)
            for poller in rig.pollers:
                poller.wait_ready(1.0)
        except BaseException:
            rig.close()
            raise
        return rig


class TwinCable(CablePlant):
    """One cable of a :class:`Twin` as the rig's plant.

    Its travel comes from the drive, its tension from the simulated arm.
    """

    def __init__(self, twin: Twin, index: int, emulator: C610Emulator, esc_id: int) -> None:
        super().__init__(
            emulator,
            esc_id,
            float(twin.springs.stiffness[index]),
            gear_ratio=float(twin.gear[index]),
            lead=float(twin.lead[index]),
        )
        self.twin, self.index = twin, index

    @property
    def tension(self) -> float:
        """The simulated tension [N] plus :attr:`disturbance`."""
        return max(0.0, float(self.twin.tensions[self.index]) + self.disturbance)


class TwinRig(Rig):
    """A :class:`~cablekit.hardware.Rig` whose arm is a :class:`Twin`: :meth:`tick` steps it.

    :class:`~cablekit.hardware.LoopRunner` runs it in lockstep (simulated time).
    """

    twin: Twin | None = None
    simulated = True

    def attach(self, twin: Twin, noise: float, seed: int = 0) -> None:
        """Route this rig's emulated drives and sensors to ``twin`` (done by :meth:`Twin.rig`)."""
        index = {c: k for k, c in enumerate(twin.cables)}
        twin._emulators = []
        for bus, group in self.groups.items():
            if not isinstance(group, EmulatedGroup):
                raise HardwareError(f"bus {bus}: a twin needs emulated drives")
            slots = [(d.esc, index[c]) for c, d in self.drives.items() if d.bus == bus]
            twin._emulators.append((group.emulator, slots))
            for esc, k in slots:
                motor = group.emulator.motors[esc]
                motor.counts = twin.theta[k] * COUNTS_PER_TURN / (2.0 * math.pi)
                self.plants[twin.cables[k]] = TwinCable(twin, k, group.emulator, esc)
        for line, server in self.servers.items():
            for cable, slot in self.sensor_slots.items():
                if slot.line != line:
                    continue
                sensor = SimulatedTensionSensor(
                    self.plants[cable],
                    cable,
                    noise=noise,
                    resolution=_value("sensor_resolution"),
                    seed=seed + slot.line * 256 + slot.unit,
                )
                server.readings[slot.unit] = sensor.read
        for polled in self.sensors.values():
            polled.clock = twin.clock  # sample ages in simulated time
        self.twin = twin

    def tick(self, dt: float) -> None:
        """Step the twin (drives and arm) by ``dt`` [s] in 1 ms steps.

        The sensors are read over the loopback Modbus lines by their pollers'
        threads in wall time while the twin runs in simulated time; so that a
        busy machine slows the simulation instead of aging the samples, the
        step first waits (at most :data:`SENSOR_WAIT` of wall time) until no
        sample is older than half its limit in simulated time. A sensor that
        stays silent still times out.
        """
        twin = self.twin
        if twin is None:
            super().tick(dt)
            return
        deadline = time.monotonic() + SENSOR_WAIT
        for polled in self.sensors.values():
            while polled.age() > 0.5 * polled.max_age and time.monotonic() < deadline:
                time.sleep(1e-4)
        steps = max(1, int(round(dt / DRIVE_PERIOD)))
        for _ in range(steps):
            twin.step(dt / steps)

    def close(self) -> None:
        """Zero every drive and close everything; the twin keeps its state (idempotent)."""
        twin = self.twin
        try:
            super().close()
        finally:
            if twin is not None:
                twin._emulators = []
                twin.currents[:] = 0.0
