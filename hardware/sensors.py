"""Cable-tension sensors read over Modbus RTU (RS485).

The variable-stiffness arm's prototype (the arm arm8 models) reads SBT630B
tension sensors over RS485. Their
register map is not public, so :class:`RegisterMap` makes it configurable:
where the reading is (holding or input registers, address, unit id), how it
is encoded (int16, int32 or float32, word order) and how counts become
newtons (``force = scale * counts + offset``).

The defaults are an ASSUMPTION modelled on common RS485 load-cell
transmitters, not on an SBT630B datasheet: unit id 1, the reading in holding
registers 0-1 as a big-endian signed int32 of 0.01 N per count, no offset;
serial 9600 baud, 8 data bits, no parity, 1 stop bit. Check them against the
sensor's manual before trusting a reading.

:class:`ModbusTensionSensor` talks to the sensor through pymodbus' RTU framer,
over a serial port (:meth:`ModbusTensionSensor.serial`, needs pyserial) or
an RTU-over-TCP link (:meth:`ModbusTensionSensor.tcp`: serial servers,
gateways, tests on loopback). Every failure is a cablekit error naming the
sensor: no answer -> :class:`~cablekit.HardwareTimeout` (a frame that fails
its CRC is dropped by the framer and shows up as no answer); an exception
reply, a short reply, a NaN or a reading outside ``valid_range`` ->
:class:`~cablekit.SensorError` with the valid range. A reply whose function
code is not the request's is refused (a SensorError). RTU has no
transaction id, so a reply that comes after its timeout would be taken for
the answer to the next request: after a timeout the sensor closes its
connection (dropping whatever is in flight) and reconnects on the next read.
A reading whose registers stay identical for ``frozen_after`` reads in a row
is refused as a frozen sensor (a live load cell's last count moves with its
noise; an ASSUMPTION to check on the real sensor, or pass ``None``).

For a control loop, do not read a sensor from the loop: a silent sensor
blocks for its whole timeout. Poll it from
:class:`~cablekit.hardware.SensorPoller` and read the newest sample.

Logging: pymodbus logs every timeout as an error with the last 20 frames
appended (``>>>>> send: ...`` lines), and its debug lines follow the root
logger's level. :func:`route_library_logging` (called by every sensor and
loopback server) sends its records through cablekit's logger
``cablekit.hardware.pymodbus`` from WARNING up, frame dumps cut off unless
that logger is at DEBUG; cablekit's own fault names the sensor.

Timing: a read of two registers is 8 request + 9 reply bytes; at 9600 baud
that is 18 ms of line time (1.5 ms at 115 200 baud), which bounds the rate
of a loop that waits for every reading.
"""

from __future__ import annotations

import enum
import importlib.util
import logging
import math
import struct
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

from cablekit.errors import HardwareError, HardwareTimeout, SensorError
from cablekit.hardware.closing import Closing

if TYPE_CHECKING:
    from pymodbus.client import ModbusSerialClient, ModbusTcpClient

__all__ = [
    "DEFAULT_VALID_RANGE",
    "DataType",
    "ModbusTensionSensor",
    "RegisterKind",
    "RegisterMap",
    "TensionSensor",
    "WordOrder",
    "route_library_logging",
    "check_reading",
]

#: Default valid readings [N]: a 100 kg sensor with some margin below zero (an assumption).
DEFAULT_VALID_RANGE = (-50.0, 1000.0)


class DataType(enum.Enum):
    """Encoding of the reading: ``(struct format, registers)``."""

    INT16 = ("h", 1)
    INT32 = ("i", 2)
    FLOAT32 = ("f", 2)

    @property
    def registers(self) -> int:
        """Number of 16-bit registers the value occupies."""
        return self.value[1]


class WordOrder(enum.Enum):
    """Order of the 16-bit registers of a 32-bit value (bytes within a register are big-endian)."""

    BIG = "big"  #: most significant register first (the Modbus convention)
    LITTLE = "little"  #: least significant register first ("word swapped")


class RegisterKind(enum.Enum):
    """Which register table holds the reading: the Modbus function code that reads it."""

    HOLDING = 3
    INPUT = 4


def _member(kind: type[enum.Enum], name: str, value: object) -> enum.Enum:
    """The member of ``kind`` called ``value`` (case-insensitive), else a SensorError."""
    names = [m.name.lower() for m in kind]
    key = str(value).lower()
    if key not in names:
        raise SensorError("register map", f"{name} {value!r}", value, ", ".join(names))
    return kind[key.upper()]


@dataclass(frozen=True)
class RegisterMap:
    """Where a sensor keeps its reading and how to turn it into newtons.

    The defaults are an assumption (see the module docstring), not the
    SBT630B's documented map.

    Attributes:
        address: First register of the reading (0-based protocol address).
        data_type: Encoding of the reading.
        word_order: Register order of 32-bit encodings.
        scale: Force per count [N] (for float32, per unit of the float).
        offset: Force added after scaling [N].
        unit_id: Modbus unit (slave) id, 1..247.
        kind: Holding or input registers.
        count: Registers to read; ``None`` -> the data type's size. A count
            given must equal that size.
    """

    address: int = 0
    data_type: DataType = DataType.INT32
    word_order: WordOrder = WordOrder.BIG
    scale: float = 0.01
    offset: float = 0.0
    unit_id: int = 1
    kind: RegisterKind = RegisterKind.HOLDING
    count: int | None = field(default=None)

    def __post_init__(self) -> None:
        for name, kind in (
            ("data_type", DataType),
            ("word_order", WordOrder),
            ("kind", RegisterKind),
        ):
            value = getattr(self, name)
            if not isinstance(value, kind):
                object.__setattr__(self, name, _member(kind, name, value))
        if isinstance(self.address, bool) or not isinstance(self.address, int):
            raise SensorError(
                "register map", "address must be an integer", self.address, "0..65535"
            )
        if not 0 <= self.address <= 65535 - self.data_type.registers + 1:
            raise SensorError(
                "register map",
                f"address {self.address} is out of range",
                self.address,
                f"0..{65536 - self.data_type.registers}",
            )
        if not isinstance(self.unit_id, int) or not 1 <= self.unit_id <= 247:
            raise SensorError("register map", f"unit id {self.unit_id!r}", self.unit_id, "1..247")
        if not (math.isfinite(self.scale) and self.scale != 0.0):
            raise SensorError(
                "register map", f"scale {self.scale!r} N/count", self.scale, "finite, nonzero"
            )
        if not math.isfinite(self.offset):
            raise SensorError("register map", f"offset {self.offset!r} N", self.offset, "finite")
        size = self.data_type.registers
        if self.count is None:
            object.__setattr__(self, "count", size)
        elif self.count != size:
            raise SensorError(
                "register map",
                f"count {self.count!r} registers does not fit {self.data_type.name}",
                self.count,
                f"{size} (or None)",
            )

    @property
    def size(self) -> int:
        """Registers read per sample."""
        return self.data_type.registers

    def _words(self, registers: list[int]) -> bytes:
        ordered = registers if self.word_order is WordOrder.BIG else registers[::-1]
        return struct.pack(f">{len(ordered)}H", *ordered)

    def raw(self, registers: list[int]) -> float:
        """The value encoded in ``registers`` [counts], before scaling."""
        fmt = self.data_type.value[0]
        return float(struct.unpack(f">{fmt}", self._words(registers))[0])

    def decode(self, registers: list[int]) -> float:
        """Force [N] held in ``registers`` (``size`` values 0..65535)."""
        return self.scale * self.raw(registers) + self.offset

    def encode(self, force: float) -> list[int]:
        """Registers a sensor would hold for ``force`` [N] (rounded to whole counts for ints)."""
        counts = (force - self.offset) / self.scale
        fmt = self.data_type.value[0]
        value: float | int = counts if self.data_type is DataType.FLOAT32 else int(round(counts))
        words = list(struct.unpack(f">{self.size}H", struct.pack(f">{fmt}", value)))
        return words if self.word_order is WordOrder.BIG else words[::-1]


class TensionSensor(Protocol):
    """What the control loop needs from a tension sensor."""

    name: str

    def read(self) -> float:
        """Current tension [N]; raises a :class:`~cablekit.HardwareError` on failure."""
        ...


def check_reading(sensor: str, value: float, valid_range: tuple[float, float]) -> float:
    """Return ``value`` [N], or raise :class:`SensorError` if NaN or outside ``valid_range``."""
    lo, hi = valid_range
    valid = f"{lo:g}..{hi:g} N"
    if not math.isfinite(value):
        raise SensorError(sensor, f"reading {value!r} is corrupt", value, valid)
    if not lo <= value <= hi:
        raise SensorError(sensor, f"reading {value:.6g} N is out of range", value, valid)
    return value


LIBRARY_LOGGERS = ("pymodbus",)  #: the libraries whose logging goes through cablekit's logger
LIBRARY_LEVEL = logging.WARNING  #: the lowest level of their records that is passed on


class _ThroughCablekit(logging.Handler):
    """Hands a library's records to cablekit's logger ``cablekit.hardware.<library>``."""

    def __init__(self, library: str) -> None:
        super().__init__()
        self.target = logging.getLogger(f"cablekit.hardware.{library}")

    def emit(self, record: logging.LogRecord) -> None:
        target = self.target
        if not target.isEnabledFor(record.levelno):
            return
        message = record.getMessage()
        if not target.isEnabledFor(logging.DEBUG):
            message = message.split("\n>>>>> ", 1)[0]  # pymodbus' dump of the last frames
        fields = {**record.__dict__, "name": target.name, "msg": message, "args": ()}
        target.handle(logging.makeLogRecord(fields))


def route_library_logging() -> None:
    """Send the logging of :data:`LIBRARY_LOGGERS` through cablekit's logger, WARNING and up.

    Their own level becomes :data:`LIBRARY_LEVEL` and they stop propagating to
    the root logger (whose handlers, at DEBUG, would print every frame sent);
    their records reach the handlers of ``cablekit`` (the command line's
    stderr) as ``cablekit.hardware.<library>``. Idempotent.
    """
    for library in LIBRARY_LOGGERS:
        source = logging.getLogger(library)
        source.setLevel(LIBRARY_LEVEL)
        source.propagate = False
        if not any(isinstance(h, _ThroughCablekit) for h in source.handlers):
            source.addHandler(_ThroughCablekit(library))


class ModbusTensionSensor(Closing):
    """One tension sensor on a Modbus RTU line.

    Args:
        client: A pymodbus synchronous client using the RTU framer (see
            :meth:`serial` and :meth:`tcp`); connected on first use.
        register_map: Where and how the reading is stored.
        name: The sensor's name in messages (e.g. the cable it measures).
        valid_range: Readings accepted [N], ``(min, max)``.
        timeout: The client's answer timeout [s], quoted in timeout errors.
        frozen_after: Identical readings in a row that make the sensor frozen
            [-] (``None``: never).
    """

    def __init__(
        self,
        client: ModbusSerialClient | ModbusTcpClient,
        register_map: RegisterMap | None = None,
        *,
        name: str = "tension",
        valid_range: tuple[float, float] = DEFAULT_VALID_RANGE,
        timeout: float = 0.05,
        frozen_after: int | None = 250,
    ) -> None:
        route_library_logging()
        lo, hi = (float(v) for v in valid_range)
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise SensorError(name, f"valid range {valid_range!r}", valid_range, "finite min < max")
        self.client = client
        self.register_map = register_map or RegisterMap()
        self.name = name
        self.valid_range = (lo, hi)
        self.timeout = timeout
        self.frozen_after = frozen_after
        self.last: float | None = None
        self._previous: list[int] | None = None
        self._repeats = 0

    @property
    def label(self) -> str:
        """The sensor's name and unit id, as messages quote it."""
        return f"{self.name!r} (unit {self.register_map.unit_id})"

    @classmethod
    def serial(
        cls,
        port: str,
        register_map: RegisterMap | None = None,
        *,
        baudrate: int = 9600,
        parity: str = "N",
        stopbits: int = 1,
        bytesize: int = 8,
        timeout: float = 0.05,
        name: str = "tension",
        valid_range: tuple[float, float] = DEFAULT_VALID_RANGE,
        frozen_after: int | None = 250,
    ) -> ModbusTensionSensor:
        """A sensor on the RS485 adapter at ``port`` (e.g. ``/dev/ttyUSB0``); needs pyserial."""
        if importlib.util.find_spec("serial") is None:
            raise HardwareError(
                "ModbusTensionSensor.serial needs pyserial: pip install 'pymodbus[serial]'"
            )
        from pymodbus import FramerType
        from pymodbus.client import ModbusSerialClient

        client = ModbusSerialClient(
            port,
            framer=FramerType.RTU,
            baudrate=baudrate,
            bytesize=bytesize,
            parity=parity,
            stopbits=stopbits,
            timeout=timeout,
            retries=0,
        )
        return cls(
            client,
            register_map,
            name=name,
            valid_range=valid_range,
            timeout=timeout,
            frozen_after=frozen_after,
        )

    @classmethod
    def tcp(
        cls,
        host: str,
        port: int,
        register_map: RegisterMap | None = None,
        *,
        timeout: float = 0.05,
        name: str = "tension",
        valid_range: tuple[float, float] = DEFAULT_VALID_RANGE,
        frozen_after: int | None = 250,
    ) -> ModbusTensionSensor:
        """A sensor behind an RTU-over-TCP link (serial server, gateway, loopback test)."""
        from pymodbus import FramerType
        from pymodbus.client import ModbusTcpClient

        client = ModbusTcpClient(host, port=port, framer=FramerType.RTU, timeout=timeout, retries=0)
        return cls(
            client,
            register_map,
            name=name,
            valid_range=valid_range,
            timeout=timeout,
            frozen_after=frozen_after,
        )

    def _timeout(self) -> HardwareTimeout:
        # A reply may still be on its way: drop the connection so that it
        # cannot be taken for the answer to the next request.
        self.client.close()
        return HardwareTimeout("tension sensor", [self.label], self.timeout)

    def read_registers(self) -> list[int]:
        """The raw registers of one reading.

        Raises:
            HardwareTimeout: No (valid) answer within ``timeout``.
            SensorError: An exception reply or a reply of the wrong size.
        """
        from pymodbus.exceptions import ModbusException

        regs = self.register_map
        if not self.client.connected and not self.client.connect():
            raise self._timeout()
        read = (
            self.client.read_holding_registers
            if regs.kind is RegisterKind.HOLDING
            else self.client.read_input_registers
        )
        try:
            reply = read(regs.address, count=regs.size, device_id=regs.unit_id)
        except (ModbusException, OSError):
            raise self._timeout() from None
        where = f"{regs.kind.name.lower()} registers {regs.address}..{regs.address + regs.size - 1}"
        if reply.isError():
            code = getattr(reply, "exception_code", None)
            raise SensorError(
                self.label,
                f"exception reply (code {code}) reading {where}",
                code,
                "a register map that matches the sensor",
            )
        if reply.function_code != regs.kind.value:
            self.client.close()  # out of step with the sensor: start afresh
            raise SensorError(
                self.label,
                f"reply with function code {reply.function_code} to a function-code "
                f"{regs.kind.value} request ({where})",
                reply.function_code,
                f"function code {regs.kind.value}",
            )
        registers = list(reply.registers)
        if len(registers) != regs.size:
            raise SensorError(
                self.label,
                f"corrupt reply: {len(registers)} registers for {where}",
                registers,
                f"{regs.size} registers",
            )
        return registers

    def read(self) -> float:
        """One tension reading [N], checked against ``valid_range`` and for a frozen sensor."""
        registers = self.read_registers()
        self._repeats = self._repeats + 1 if registers == self._previous else 1
        self._previous = registers
        value = self.register_map.decode(registers)
        if self.frozen_after is not None and self._repeats >= self.frozen_after:
            raise SensorError(
                self.label,
                f"frozen: the same reading ({value:.6g} N, registers {registers}) "
                f"{self._repeats} times in a row",
                value,
                f"fewer than {self.frozen_after} identical readings in a row",
            )
        self.last = check_reading(self.label, value, self.valid_range)
        return self.last

    def close(self) -> None:
        """Close the client's connection."""
        self.client.close()
