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

:func:`simulate` takes the problem (robot, times, commanded lengths, initial
state, cable model, dashpots, external force) and, as keywords or one
:class:`SimulationOptions`, how to integrate it. The result reports how the
run ended the way every batch result does: ``status`` (a
:class:`SimulationStatus` per trajectory; one trajectory here, so shape
``(1,)``) and ``reason(k)``.

One concept per module: :mod:`~.options` (integrators and their settings),
:mod:`~.cables` (the cable forces per robot kind), :mod:`~.dynamics` (the
equations of motion and the theta step), :mod:`~.integrators` (the runs
over the output times), :mod:`~.inputs` (argument checks), :mod:`~.result`
(:class:`Simulation`, :class:`SimulationStatus`), :mod:`~.run`
(:func:`simulate`) and :mod:`~.stepper` (:class:`Stepper`).
"""

from cablekit.control.simulation.options import IVP_METHODS, Integrator, SimulationOptions
from cablekit.control.simulation.result import Simulation, SimulationStatus, TrajectoryReason
from cablekit.control.simulation.run import simulate
from cablekit.control.simulation.stepper import Stepper

__all__ = [
    "IVP_METHODS",
    "Integrator",
    "Simulation",
    "SimulationOptions",
    "SimulationStatus",
    "Stepper",
    "TrajectoryReason",
    "simulate",
]
