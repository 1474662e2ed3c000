"""One step at a time of the fixed-step integrator, for a co-simulation."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from cablekit.arrays import FloatArray
from cablekit.control.simulation.cables import Stop, held_cables
from cablekit.control.simulation.dynamics import Dynamics, External, Held
from cablekit.control.simulation.inputs import check_damping
from cablekit.errors import SimulationError
from cablekit.kinematics.cables import CableModel
from cablekit.robots.robot import CableRobot


class Stepper:
    """One step at a time of ``simulate``'s fixed-step integrator, for a co-simulation.

    What :func:`~cablekit.control.simulation.simulate` runs over a time grid,
    for a caller that advances other models between the steps (a twin
    stepping its emulated drives, whose positions set the cables'
    unstretched lengths). The stepper owns its Pinocchio data (made from
    ``robot.model``): a step leaves nothing in the robot's scratch data.

    Args:
        robot: The robot.
        cable_model: As in :func:`~cablekit.control.simulation.simulate`.
        damping: Cable dashpots [N s/m], a number or one per cable.
        external: None, a constant ``(nv,)`` generalized force or a callable
            ``(t, q, v) -> (nv,)``.

    Raises:
        As :func:`~cablekit.control.simulation.simulate` for its arguments.
    """

    def __init__(
        self,
        robot: CableRobot,
        cable_model: str | CableModel = "elastic",
        damping: ArrayLike = 0.0,
        external: FloatArray | External | None = None,
    ) -> None:
        self.robot = robot
        self._cables = held_cables(robot, cable_model, check_damping(robot, damping))
        self._held = Held(np.zeros(robot.num_cables))
        data = robot.model.createData()
        self._dynamics = Dynamics(robot, self._cables, self._held, external, data)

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
        except Stop as exc:
            raise SimulationError(f"{self.robot.name} at t = {time:.6g} s: {exc}") from None

    def tensions(self, q: FloatArray, v: FloatArray, unstretched: FloatArray) -> FloatArray:
        """Cable tensions at one state ``(m,)`` [N] (dashpots included, 0 where slack)."""
        out = self._cables.outputs(q[None], v[None], np.asarray(unstretched, dtype=float)[None])
        return np.asarray(out.tensions[0])
