"""Motor and sensor drivers, emulators, the control loop and logging."""

from cablekit.hardware import c610
from cablekit.hardware.emulator import C610Emulator
from cablekit.hardware.motors import C610Group

__all__ = ["C610Emulator", "C610Group", "c610"]
