"""What a cable controller reads each cycle: one sample of every cable's drive and sensor.

A controller (``(t, measurements) -> currents``, such as
:class:`~cablekit.control.arm_control.ArmController`) is written against
:class:`Measurements`; the hardware layer fills it, from the real drives and
sensors, the emulated ones or the simulated arm
(:meth:`cablekit.hardware.Rig.read`).
"""

from __future__ import annotations

from typing import NamedTuple

from cablekit.arrays import FloatArray

__all__ = ["Measurements"]


class Measurements(NamedTuple):
    """One sample of every cable, in spec cable order.

    Attributes:
        travel: Lead-screw nut travel since homing [m] (pulling in is positive).
        speed: Its rate [m/s].
        current: Torque current the drives report [A].
        tension: Newest tension sample [N].
        tension_age: Age of that sample [s].
        missed: Drives without a new feedback frame since the previous read [-].
    """

    travel: FloatArray
    speed: FloatArray
    current: FloatArray
    tension: FloatArray
    tension_age: FloatArray
    missed: int
