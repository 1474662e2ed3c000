"""The named result of a simulation and its outcome (status and reason)."""

from __future__ import annotations

import enum
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from cablekit.arrays import BoolArray, FloatArray


class SimulationStatus(enum.IntEnum):
    """How a run of :func:`~cablekit.control.simulation.simulate` ended (``Simulation.status``).

    A slack cable does not end a run (it carries no force and is flagged in
    ``Simulation.slack``); bad input raises before the run starts.
    """

    OK = 0  #: the run reached the last time asked for
    INVALID_CABLE_STATE = 1  #: a cable has no valid state (an inextensible cable pulled taut, ...)
    INVALID_MOTION = 2  #: the robot's geometry failed at a state reached (e.g. a gimbal lock)
    SINGULAR_STEP = 3  #: the step matrix M + theta h D + (theta h)^2 K is singular
    DIVERGED = 4  #: the motion diverged (non-finite q or v): unstable
    SOLVER_FAILED = 5  #: scipy's adaptive solver (``"solve_ivp"``) failed


class TrajectoryReason(str):
    """The reason of one trajectory: a ``str`` that is also read as ``reason(k)``.

    A :class:`Simulation` is one trajectory, a batch of one: ``reason(0)``
    (``""`` when it completed) beside ``status[0]``, the shape every batch
    result of cablekit reports its outcome in; a result of many
    trajectories carries a :class:`~cablekit.outcomes.Reasons` instead.
    """

    __slots__ = ()

    def __call__(self, k: int) -> str:
        """The reason of trajectory ``k`` (0, the only one).

        Raises:
            IndexError: ``k`` other than 0 (or -1).
        """
        if k not in (0, -1):
            raise IndexError(f"trajectory {k} out of range: a Simulation holds one (k = 0)")
        return str(self)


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
        reason: ``""``, or why the run ended early (the cable and the
            values); a :class:`TrajectoryReason`, also read as ``reason(0)``.
        steps: Integration steps taken.
        status: ``(1,)`` ``int8``: the :class:`SimulationStatus` of the one
            trajectory (0, ``OK``, where ``reason`` is ``""``). One trajectory is a batch of one:
            ``status[0]`` and ``reason(0)``.
    """

    t: FloatArray
    q: FloatArray
    v: FloatArray
    tensions: FloatArray
    anchor_tensions: FloatArray
    slack: BoolArray
    energy: FloatArray
    completed: bool
    reason: TrajectoryReason
    steps: int
    status: NDArray[np.int8]
