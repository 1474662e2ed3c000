"""Tension sensors over Modbus RTU against a real pymodbus server on loopback.

The server is pymodbus' own ``ModbusTcpServer`` with the RTU framer (RTU
frames with CRC over a TCP socket on 127.0.0.1, a free port picked by the
OS), run in a thread the fixture starts and stops. The serial path
(``ModbusSerialClient`` on a tty) is tested on a pty pair the test makes,
against an RTU device written out here (its own CRC).
"""

import asyncio
import math
import os
import select
import struct
import threading
import time
import tty
from collections.abc import Iterator

import pytest
from pymodbus import FramerType
from pymodbus.server import ModbusTcpServer
from pymodbus.simulator import DataType as SimType
from pymodbus.simulator import SimData, SimDevice

from cablekit import HardwareTimeout, SensorError
from cablekit.control import Admittance
from cablekit.hardware import EmulatedGroup, LoopStatus, SensorPoller, TensionInput, TensionLoop
from cablekit.hardware.sensors import (
    DataType,
    ModbusTensionSensor,
    RegisterKind,
    RegisterMap,
    WordOrder,
    check_reading,
)

SIZE = 32  # registers the server holds, in each table


class LoopbackServer:
    """A pymodbus RTU server on 127.0.0.1 whose registers the test sets."""

    def __init__(self, unit_id: int = 1) -> None:
        self.holding = [0] * SIZE
        self.input = [0] * SIZE
        self.delay = 0.0  # [s] before answering
        self.corrupt_crc = False
        self.reply_function: int | None = None  # rewrite the replies' function code
        self.loop = asyncio.new_event_loop()
        self._ready = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(unit_id,), name="modbus-test")
        self._thread.start()
        if not self._ready.wait(5.0):
            raise RuntimeError("modbus test server did not start")
        self.port = self.server.transport.sockets[0].getsockname()[1]

    async def _action(self, function, start, address, count, registers, values) -> None:
        registers[:SIZE] = self.holding if function == 3 else self.input
        if self.delay:
            await asyncio.sleep(self.delay)

    def _trace(self, sending: bool, data: bytes) -> bytes:
        if sending and self.reply_function is not None:
            body = bytes([data[0], self.reply_function]) + data[2:-2]
            data = body + struct.pack("<H", _crc16(body))
        if sending and self.corrupt_crc:
            return data[:-1] + bytes([data[-1] ^ 0xFF])
        return data

    async def _shutdown(self) -> None:
        await self.server.shutdown()
        pending = [t for t in asyncio.all_tasks() if t is not asyncio.current_task()]
        for task in pending:  # requests still waiting on ``delay``
            task.cancel()
        await asyncio.gather(*pending, return_exceptions=True)

    def _run(self, unit_id: int) -> None:
        asyncio.set_event_loop(self.loop)

        async def start() -> None:
            device = SimDevice(
                id=unit_id,
                simdata=[SimData(0, count=SIZE, values=0, datatype=SimType.REGISTERS)],
                action=self._action,
            )
            self.server = ModbusTcpServer(
                device, framer=FramerType.RTU, address=("127.0.0.1", 0), trace_packet=self._trace
            )
            await self.server.serve_forever(background=True)
            self._ready.set()

        self.loop.run_until_complete(start())
        self.loop.run_forever()

    def stop(self) -> None:
        asyncio.run_coroutine_threadsafe(self._shutdown(), self.loop).result(5.0)
        self.loop.call_soon_threadsafe(self.loop.stop)
        self._thread.join(5.0)
        self.loop.close()


@pytest.fixture
def server() -> Iterator[LoopbackServer]:
    srv = LoopbackServer()
    yield srv
    srv.stop()
    assert not srv._thread.is_alive()


@pytest.fixture
def sensor(server: LoopbackServer) -> Iterator[ModbusTensionSensor]:
    with ModbusTensionSensor.tcp("127.0.0.1", server.port, name="m1_c0", timeout=0.1) as s:
        yield s


def test_default_map_reads_int32_big_endian_centinewtons(server, sensor) -> None:
    server.holding[0:2] = [0x0000, 0x0190]  # 400 counts * 0.01 N = 4 N
    assert sensor.read() == pytest.approx(4.0)
    server.holding[0:2] = list(struct.unpack(">2H", struct.pack(">i", -123)))
    assert sensor.read() == pytest.approx(-1.23)
    assert sensor.last == pytest.approx(-1.23)


@pytest.mark.parametrize(
    ("register_map", "words", "force"),
    [
        (RegisterMap(address=4, data_type=DataType.INT16, scale=0.1), [0xFFF6], -1.0),
        (
            RegisterMap(address=6, data_type="float32", word_order="little", scale=1.0),
            list(struct.unpack(">2H", struct.pack(">f", 12.5)))[::-1],
            12.5,
        ),
        (
            RegisterMap(address=10, word_order=WordOrder.LITTLE, scale=0.001, offset=-2.0),
            [0x86A0, 0x0001],  # 100000 counts, low word first
            98.0,
        ),
        (RegisterMap(address=2, kind=RegisterKind.INPUT, scale=0.5), [0, 7], 3.5),
    ],
)
def test_configurable_maps(server, register_map, words, force) -> None:
    table = server.input if register_map.kind is RegisterKind.INPUT else server.holding
    table[register_map.address : register_map.address + len(words)] = words
    assert register_map.encode(force) == words
    with ModbusTensionSensor.tcp("127.0.0.1", server.port, register_map, timeout=0.1) as sensor:
        assert sensor.read() == pytest.approx(force)


def test_out_of_range_reading_names_sensor_and_range(server, sensor) -> None:
    server.holding[0:2] = RegisterMap().encode(1200.0)
    with pytest.raises(
        SensorError,
        match=r"sensor 'm1_c0' \(unit 1\): reading 1200 N is out of range; valid: -50..1000 N",
    ):
        sensor.read()


def test_nan_float_is_corrupt(server) -> None:
    regs = RegisterMap(data_type=DataType.FLOAT32, scale=1.0)
    server.holding[0:2] = [0x7FC0, 0x0000]  # quiet NaN
    with ModbusTensionSensor.tcp("127.0.0.1", server.port, regs, name="s2", timeout=0.1) as sensor:
        with pytest.raises(SensorError, match=r"sensor 's2' \(unit 1\): reading nan is corrupt"):
            sensor.read()


def test_exception_reply_for_a_wrong_address(server) -> None:
    regs = RegisterMap(address=SIZE)  # beyond the server's registers
    with ModbusTensionSensor.tcp("127.0.0.1", server.port, regs, timeout=0.1) as sensor:
        with pytest.raises(
            SensorError, match=r"exception reply \(code 2\) reading holding registers 32..33"
        ):
            sensor.read()


def test_no_answer_is_a_timeout_naming_the_sensor(server, sensor) -> None:
    server.delay = 0.3
    with pytest.raises(
        HardwareTimeout, match=r"no answer from tension sensor 'm1_c0' \(unit 1\) within 100 ms"
    ):
        sensor.read()


def test_bad_crc_is_dropped_and_times_out(server, sensor) -> None:
    server.holding[0:2] = [0, 400]
    server.corrupt_crc = True
    with pytest.raises(HardwareTimeout, match="m1_c0"):
        sensor.read()
    server.corrupt_crc = False
    assert sensor.read() == pytest.approx(4.0)


def test_closed_port_is_a_timeout() -> None:
    srv = LoopbackServer()
    port = srv.port
    srv.stop()
    with ModbusTensionSensor.tcp("127.0.0.1", port, name="gone", timeout=0.05) as sensor:
        with pytest.raises(HardwareTimeout, match="'gone'"):
            sensor.read()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(count=1), r"count 1 registers does not fit INT32; valid: 2 \(or None\)"),
        (dict(data_type="int64"), r"data_type 'int64'; valid: int16, int32, float32"),
        (dict(unit_id=0), r"unit id 0; valid: 1..247"),
        (dict(scale=0.0), r"scale 0.0 N/count; valid: finite, nonzero"),
        (dict(address=65535), r"address 65535 is out of range; valid: 0..65534"),
    ],
)
def test_register_map_validation(kwargs, message) -> None:
    with pytest.raises(SensorError, match=message):
        RegisterMap(**kwargs)


def test_check_reading() -> None:
    assert check_reading("x", 3.0, (0.0, 5.0)) == 3.0
    with pytest.raises(SensorError, match=r"sensor x: reading -1 N is out of range; valid: 0..5 N"):
        check_reading("x", -1.0, (0.0, 5.0))
    with pytest.raises(SensorError, match="corrupt"):
        check_reading("x", math.inf, (0.0, 5.0))


def _crc16(data: bytes) -> int:
    """Modbus RTU CRC (poly 0xA001, init 0xFFFF), written out independently of pymodbus."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = (crc >> 1) ^ 0xA001 if crc & 1 else crc >> 1
    return crc


class PtyDevice:
    """An RTU device on the master side of a pty the test makes; the sensor opens the slave."""

    def __init__(self, registers: dict[int, int]) -> None:
        self.registers = registers
        self.requests: list[bytes] = []
        self.corrupt_crc = False
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        self.port = os.ttyname(self.slave)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, name="pty-rtu-device")
        self._thread.start()

    def _serve(self) -> None:
        buffer = b""
        while not self._stop.is_set():
            if not select.select([self.master], [], [], 0.01)[0]:
                continue
            buffer += os.read(self.master, 256)
            while len(buffer) >= 8:  # read-registers requests are 8 bytes
                request, buffer = buffer[:8], buffer[8:]
                self.requests.append(request)
                unit, function, address, count = struct.unpack(">BBHH", request[:6])
                data = b"".join(
                    struct.pack(">H", self.registers.get(address + i, 0)) for i in range(count)
                )
                body = struct.pack(">BBB", unit, function, 2 * count) + data
                crc = _crc16(body) ^ (0xFFFF if self.corrupt_crc else 0)
                os.write(self.master, body + struct.pack("<H", crc))

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(5.0)
        os.close(self.master)
        os.close(self.slave)


@pytest.fixture
def pty_device() -> Iterator[PtyDevice]:
    device = PtyDevice({10: 0xFFFF, 11: 0xFE0C})  # int32 -500 at registers 10-11
    yield device
    device.stop()
    assert not device._thread.is_alive()


def test_serial_rtu_over_a_pty(pty_device: PtyDevice) -> None:
    regs = RegisterMap(address=10, kind=RegisterKind.INPUT, unit_id=7, scale=0.02)
    with ModbusTensionSensor.serial(pty_device.port, regs, baudrate=115200, timeout=0.2) as sensor:
        assert sensor.read() == pytest.approx(-10.0)
    request = pty_device.requests[0]
    assert request[:6] == bytes.fromhex("07 04 000a 0002")  # unit 7, input registers 10..11
    assert struct.unpack("<H", request[6:])[0] == _crc16(request[:6])


def test_serial_reply_with_a_bad_crc_times_out(pty_device: PtyDevice) -> None:
    pty_device.corrupt_crc = True
    regs = RegisterMap(address=10)
    with ModbusTensionSensor.serial(pty_device.port, regs, timeout=0.1, name="m2_c1") as sensor:
        with pytest.raises(
            HardwareTimeout, match=r"tension sensor 'm2_c1' \(unit 1\) within 100 ms"
        ):
            sensor.read()


# -- issue 12: replies checked, late replies dropped, frozen and silent sensors --------------


def test_a_reply_with_the_wrong_function_code_is_refused() -> None:
    server = LoopbackServer()
    server.holding[0:2] = [0, 400]
    server.reply_function = 4
    try:
        with ModbusTensionSensor.tcp("127.0.0.1", server.port, name="m1_c0") as sensor:
            with pytest.raises(
                SensorError,
                match=r"'m1_c0' \(unit 1\): reply with function code 4 to a function-code 3 "
                r"request \(holding registers 0..1\); valid: function code 3",
            ):
                sensor.read()
    finally:
        server.stop()


def test_a_late_reply_is_not_the_answer_to_the_next_request() -> None:
    server = LoopbackServer()
    server.holding[0:2] = [0, 400]  # 4 N
    try:
        with ModbusTensionSensor.tcp(
            "127.0.0.1", server.port, name="m1_c0", timeout=0.05
        ) as sensor:
            server.delay = 0.08
            with pytest.raises(HardwareTimeout, match="'m1_c0'"):
                sensor.read()
            time.sleep(0.06)  # the late 4 N reply has arrived
            server.delay = 0.0
            server.holding[0:2] = [0, 900]  # 9 N
            assert sensor.read() == pytest.approx(9.0)
    finally:
        server.stop()


def test_a_frozen_sensor_is_refused() -> None:
    server = LoopbackServer()
    server.holding[0:2] = [0, 500]
    try:
        with ModbusTensionSensor.tcp(
            "127.0.0.1", server.port, name="m1_c0", frozen_after=300
        ) as sensor:
            for _ in range(299):
                assert sensor.read() == pytest.approx(5.0)
            with pytest.raises(
                SensorError,
                match=r"'m1_c0' \(unit 1\): frozen: the same reading \(5 N, registers \[0, 500\]\) "
                r"300 times in a row; valid: fewer than 300",
            ):
                sensor.read()
            server.holding[0:2] = [0, 501]
            assert sensor.read() == pytest.approx(5.01)
    finally:
        server.stop()


def test_a_silent_sensor_faults_within_one_period() -> None:
    server = LoopbackServer()
    server.holding[0:2] = [0, 400]
    sensor = ModbusTensionSensor.tcp("127.0.0.1", server.port, name="m1_c0", timeout=0.05)
    try:
        with EmulatedGroup([1]) as motors, SensorPoller([sensor], max_age=0.02) as poller:
            poller.wait_ready(2.0)
            loop = TensionLoop(motors, poller["m1_c0"], Admittance(20.0, 2000.0, 0.0, 1e-3))
            motors.tick()
            assert loop.update(TensionInput(4.0)).status is LoopStatus.WORKING
            server.delay = 0.3  # the sensor goes silent
            deadline = time.monotonic() + 5.0
            worst = 0.0
            while time.monotonic() < deadline:
                motors.tick()
                start = time.perf_counter()
                out = loop.update(TensionInput(4.0))
                worst = max(worst, time.perf_counter() - start)
                if out.status is LoopStatus.FAULT:
                    break
                time.sleep(1e-3)
            assert out.status is LoopStatus.FAULT and out.current == 0.0
            assert "tension sensor 'm1_c0'" in out.error and "valid: <= 20 ms" in out.error
            assert worst < 0.02  # no update waited for the sensor (before: 51 ms)
            server.delay = 0.0
    finally:
        sensor.close()
        server.stop()
