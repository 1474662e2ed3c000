"""A simulated cable on a lead screw, for the C610 emulator: the plant of the tension loop.

The cable is a spring between the lead-screw nut and its anchor, of axial
stiffness ``k = EA / (l_drive + l)`` (``ea`` and ``l_drive`` of the robot's
spec: ``l_drive`` is the cable's run from the screw to the base disc, ``l``
its routed length in the arm).
With ``travel`` the nut's travel from home (pulling in is positive) and
``slack`` the travel at which the cable becomes taut,

    tension = max(0, k (travel - slack) + disturbance)   [N]

(a cable does not push). ``disturbance`` [N] is the force an external push
on the arm adds to this cable; the study sets it sample by sample.

The motor's load is left out: through the 1 mm-lead screw a 10 N tension
needs 1.6 mN m at the output shaft, 9 mA at the M2006 P36's 0.18 N m/A, so
for the arm's 4..10 N tension experiments the emulator's current -> speed model stands as it
is (near the 800 N bound the load would take 0.7 A and should be modelled).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from cablekit.errors import HardwareError
from cablekit.hardware.c610 import COUNTS_PER_TURN, GEAR_RATIO, LEAD
from cablekit.hardware.closing import Closing
from cablekit.hardware.emulator import C610Emulator, EmulatedGroup
from cablekit.hardware.sensors import DEFAULT_VALID_RANGE, check_reading

__all__ = ["CablePlant", "CableRig", "SimulatedTensionSensor", "arm8_cable_stiffness"]


def arm8_cable_stiffness(cable: str = "m1_c0", q: ArrayLike | None = None) -> float:
    """Axial stiffness ``EA / (l_drive + l(q))`` [N/m] of an arm8 cable (q = 0 by default)."""
    from cablekit.robots import load_robot

    robot = load_robot("arm8")
    if cable not in robot.cable_names:
        raise HardwareError(f"arm8 has no cable {cable!r}; valid: {', '.join(robot.cable_names)}")
    index = robot.cable_names.index(cable)
    spec = robot.cables[index]
    config = robot.neutral() if q is None else np.asarray(q, dtype=float)
    length = float(robot.cable_lengths(config)[index])
    return float(spec.ea) / (float(spec.l_drive) + length)


class CablePlant:
    """One cable pulled by the lead screw of an emulated motor.

    Args:
        emulator: The emulator whose motor turns the screw.
        esc_id: That motor's ESC id.
        stiffness: Cable stiffness k [N/m] (> 0).
        slack: Travel at which the cable becomes taut [m] (negative: taut at home).
        gear_ratio: Rotor turns per output turn.
        lead: Travel per output turn [m].
    """

    def __init__(
        self,
        emulator: C610Emulator,
        esc_id: int,
        stiffness: float,
        slack: float = 0.0,
        gear_ratio: float = GEAR_RATIO,
        lead: float = LEAD,
    ) -> None:
        if esc_id not in emulator.motors:
            raise HardwareError(
                f"ESC {esc_id} is not emulated; valid: {', '.join(map(str, emulator.motors))}"
            )
        if not (math.isfinite(stiffness) and stiffness > 0):
            raise HardwareError(f"cable stiffness = {stiffness!r} N/m; valid: finite and > 0")
        self.emulator = emulator
        self.esc_id = esc_id
        self.stiffness = float(stiffness)
        self.slack = float(slack)
        self.metres_per_count = lead / (gear_ratio * COUNTS_PER_TURN)
        self.disturbance = 0.0  #: [N]

    @property
    def travel(self) -> float:
        """Nut travel from the emulator's zero [m] (exact, not quantised)."""
        return self.emulator.motors[self.esc_id].counts * self.metres_per_count

    @property
    def tension(self) -> float:
        """Cable tension [N]."""
        return max(0.0, self.stiffness * (self.travel - self.slack) + self.disturbance)


class SimulatedTensionSensor:
    """A tension sensor reading a :class:`CablePlant`: noise, resolution, range check.

    Args:
        plant: The simulated cable.
        name: The sensor's name in messages.
        noise: Standard deviation of white Gaussian noise [N] (seeded, reproducible).
        resolution: Reading step [N] (the register scale); 0 for none.
        valid_range: Readings accepted [N].
        seed: Seed of the noise generator.
    """

    def __init__(
        self,
        plant: CablePlant,
        name: str = "simulated",
        noise: float = 0.0,
        resolution: float = 0.0,
        valid_range: tuple[float, float] = DEFAULT_VALID_RANGE,
        seed: int = 0,
    ) -> None:
        self.plant = plant
        self.name = name
        self.noise = float(noise)
        self.resolution = float(resolution)
        self.valid_range = valid_range
        self._rng = np.random.default_rng(seed)
        self.last: float | None = None

    def read(self) -> float:
        """One reading [N]."""
        value = self.plant.tension
        if self.noise > 0:
            value += self.noise * float(self._rng.standard_normal())
        if self.resolution > 0:
            value = round(value / self.resolution) * self.resolution
        self.last = check_reading(repr(self.name), value, self.valid_range)
        return self.last


class CableRig(Closing):
    """A simulated cable on one emulated motor, over a fresh python-can virtual bus.

    Holds ``motors``, an :class:`~cablekit.hardware.EmulatedGroup` of the one
    ESC (with the two ends of the bus, ``host`` for the controller and
    ``drives`` for the emulator, and the
    :class:`~cablekit.hardware.C610Emulator`), the
    :class:`CablePlant` and its :class:`SimulatedTensionSensor`. Call
    :meth:`tick` once per control sample, before the controller reads.

    Args:
        stiffness: Cable stiffness [N/m].
        slack: Travel at which the cable becomes taut [m].
        esc_id: The emulated ESC's id.
        noise: Sensor noise [N] (standard deviation).
        resolution: Sensor resolution [N].
        seed: Seed of the sensor noise.
        name: The sensor's name.
    """

    def __init__(
        self,
        stiffness: float,
        slack: float = 0.0,
        esc_id: int = 1,
        noise: float = 0.0,
        resolution: float = 0.0,
        seed: int = 0,
        name: str = "simulated",
    ) -> None:
        self.motors = EmulatedGroup([esc_id])
        self.host = self.motors.host
        self.drives = self.motors.drives
        self.emulator: C610Emulator = self.motors.emulator
        self.plant = CablePlant(self.emulator, esc_id, stiffness, slack)
        self.sensor = SimulatedTensionSensor(self.plant, name, noise, resolution, seed=seed)

    def tick(self, dt: float = 1e-3) -> None:
        """Advance the emulated motor by ``dt`` [s] (it answers with feedback)."""
        self.motors.tick(dt)

    def close(self) -> None:
        """Zero the current and shut both ends of the bus down (idempotent)."""
        self.motors.close()
