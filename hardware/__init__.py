"""Motor and sensor drivers, emulators, the control loop and logging."""

from cablekit.hardware import c610
from cablekit.hardware.emulator import C610Emulator
from cablekit.hardware.log import CsvLog
from cablekit.hardware.loop import (
    LoopStatus,
    PositionGains,
    TensionInput,
    TensionLoop,
    TensionOutput,
)
from cablekit.hardware.motors import C610Group
from cablekit.hardware.plant import CablePlant, CableRig, SimulatedTensionSensor
from cablekit.hardware.sensors import (
    DataType,
    ModbusTensionSensor,
    RegisterKind,
    RegisterMap,
    TensionSensor,
    WordOrder,
)

__all__ = [
    "C610Emulator",
    "C610Group",
    "CablePlant",
    "CableRig",
    "CsvLog",
    "DataType",
    "LoopStatus",
    "ModbusTensionSensor",
    "PositionGains",
    "RegisterKind",
    "RegisterMap",
    "SimulatedTensionSensor",
    "TensionInput",
    "TensionLoop",
    "TensionOutput",
    "TensionSensor",
    "WordOrder",
    "c610",
]
