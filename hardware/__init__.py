"""Motor and sensor drivers, emulators, the control loop and logging."""

from cablekit.control.measurements import Measurements
from cablekit.hardware import budget, c610
from cablekit.hardware.emulator import C610Emulator, EmulatedGroup
from cablekit.hardware.log import CsvLog
from cablekit.hardware.loop import (
    LoopStatus,
    PositionGains,
    TensionInput,
    TensionLoop,
    TensionOutput,
)
from cablekit.hardware.motors import C610Group, MotorGroup
from cablekit.hardware.plant import CablePlant, CableRig, SimulatedTensionSensor
from cablekit.hardware.polling import PolledSensor, SensorPoller
from cablekit.hardware.rig import Drive, Rig, SensorSlot
from cablekit.hardware.rig_config import RigConfig
from cablekit.hardware.runner import (
    Controller,
    HoldPosition,
    HoldTension,
    LoopRunner,
    RunResult,
    RunStatus,
    default_stall_bound,
)
from cablekit.hardware.sensors import (
    DataType,
    ModbusTensionSensor,
    RegisterKind,
    RegisterMap,
    TensionSensor,
    WordOrder,
)
from cablekit.hardware.telemetry import Telemetry, replay
from cablekit.hardware.twin import Twin, TwinRig
from cablekit.hardware.watchdog import Deadline

__all__ = [
    "C610Emulator",
    "Controller",
    "Deadline",
    "Drive",
    "HoldPosition",
    "HoldTension",
    "LoopRunner",
    "Measurements",
    "Rig",
    "RigConfig",
    "RunResult",
    "RunStatus",
    "SensorSlot",
    "Telemetry",
    "Twin",
    "TwinRig",
    "replay",
    "C610Group",
    "CablePlant",
    "CableRig",
    "CsvLog",
    "DataType",
    "EmulatedGroup",
    "LoopStatus",
    "ModbusTensionSensor",
    "MotorGroup",
    "PolledSensor",
    "PositionGains",
    "RegisterKind",
    "RegisterMap",
    "SensorPoller",
    "SimulatedTensionSensor",
    "TensionInput",
    "TensionLoop",
    "TensionOutput",
    "TensionSensor",
    "WordOrder",
    "budget",
    "c610",
    "default_stall_bound",
]
