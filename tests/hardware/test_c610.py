"""C610 protocol: codec against hand-packed frames, unwrapping, a driver on a virtual bus."""

import itertools
import math
import struct
from collections.abc import Iterator

import can
import numpy as np
import pytest

from cablekit import CommandRangeError, FrameDecodeError, HardwareTimeout
from cablekit.hardware import C610Emulator, C610Group, c610

_channels = itertools.count()


@pytest.fixture
def buses() -> Iterator[tuple[can.BusABC, can.BusABC]]:
    """A host bus and a drives bus on one fresh virtual channel."""
    channel = f"cablekit-test-{next(_channels)}"
    host = can.Bus(interface="virtual", channel=channel)
    drives = can.Bus(interface="virtual", channel=channel)
    yield host, drives
    host.shutdown()
    drives.shutdown()


def test_encode_currents_known_frame() -> None:
    # 1 A = 1000 counts, big-endian int16: 0x03E8, -1 A = 0xFC18, 10 A = 0x2710.
    assert c610.encode_currents([1, -1, 10, -10]) == bytes.fromhex("03e8 fc18 2710 d8f0")
    assert c610.encode_currents([0.0012, 0, 0, 0])[:2] == b"\x00\x01"


def test_encode_decode_round_trip() -> None:
    rng = np.random.default_rng(0)
    for currents in rng.uniform(-10, 10, size=(200, 4)):
        data = c610.encode_currents(currents)
        decoded = np.array(struct.unpack(">4h", data)) / 1000
        np.testing.assert_allclose(decoded, currents, atol=0.5e-3)


@pytest.mark.parametrize(
    ("currents", "message"),
    [
        ([10.5, 0, 0, 0], r"current\[0\] \[A\] = 10.5 is out of range; valid: finite, -10..10 A"),
        ([0, 0, math.nan, 0], r"current\[2\] \[A\] = nan is out of range"),
        ([1, 2, 3], r"number of currents = 3 is out of range; valid: exactly 4"),
    ],
)
def test_encode_rejects_out_of_range(currents: list[float], message: str) -> None:
    with pytest.raises(CommandRangeError, match=message):
        c610.encode_currents(currents)


def test_ids() -> None:
    assert [c610.command_id(i) for i in range(1, 9)] == [0x200] * 4 + [0x1FF] * 4
    assert [c610.feedback_id(i) for i in (1, 8)] == [0x201, 0x208]
    with pytest.raises(
        CommandRangeError, match=r"ESC id = 9 is out of range; valid: an integer 1..8"
    ):
        c610.feedback_id(9)


def test_decode_feedback() -> None:
    data = struct.pack(">Hhh", 8191, -1234, -2500) + b"\x00\x00"
    assert c610.decode_feedback(data) == c610.Feedback(angle=8191, rpm=-1234, current=-2.5)


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (b"\x00" * 7, r"frame 0x201: feedback has 7 bytes; valid: 8 \(data 00 00 00 00 00 00 00\)"),
        (
            struct.pack(">Hhhxx", 9000, 0, 0),
            r"frame 0x201: rotor angle 9000 counts; valid: 0..8191",
        ),
    ],
)
def test_decode_rejects_corrupt_frames(data: bytes, message: str) -> None:
    with pytest.raises(FrameDecodeError, match=message):
        c610.decode_feedback(data, 0x201)


def test_multi_turn_unwrapping_and_homing() -> None:
    encoder = c610.MultiTurnEncoder()
    rotor_turns = np.linspace(0, 100.3, 40_000)  # forward 100 turns, under half a turn per sample
    rotor_turns = np.concatenate([rotor_turns, rotor_turns[::-1][:20_000]])
    for turns in rotor_turns:
        encoder.update(int(turns * 8192) % 8192)
    final = int(rotor_turns[-1] * 8192) / 8192
    assert encoder.rotor_turns == pytest.approx(final, abs=1 / 8192)
    assert encoder.travel == pytest.approx(final / 36 * 1e-3, abs=1e-9)
    assert encoder.output_angle == pytest.approx(2 * math.pi * final / 36, abs=1e-6)
    encoder.home()
    assert encoder.travel == 0.0
    encoder.update((int(rotor_turns[-1] * 8192) + 4000) % 8192)
    assert encoder.rotor_turns == pytest.approx(4000 / 8192)


def test_group_drives_emulated_escs_and_fails_safe(buses: tuple[can.BusABC, can.BusABC]) -> None:
    host, drives = buses
    emulator = C610Emulator(drives, [1, 2, 5, 6])
    with pytest.raises(RuntimeError, match="boom"):
        # max_age: the wall time between two steps of this loop on a loaded machine
        with C610Group(host, [1, 2, 5, 6], max_age=0.1) as group:
            emulator.step()
            group.read_feedback()
            group.home()  # the first reading is only known within one rotor turn
            start = [emulator.motors[i].counts for i in (1, 2, 5, 6)]
            group.send_currents([1.0, -2.0, 0.5, 0.0])
            for _ in range(200):  # 200 ms: ten time constants
                emulator.step()
                feedback = group.read_feedback()
            assert [feedback[i].current for i in (1, 2, 5, 6)] == [1.0, -2.0, 0.5, 0.0]
            assert feedback[1].rpm == pytest.approx(1000, abs=1)
            assert feedback[2].rpm == pytest.approx(-2000, abs=1)
            travel = group.travel()
            moved = np.array([emulator.motors[i].counts for i in (1, 2, 5, 6)]) - start
            # Encoder counts are whole: 1 count = 1/8192 rotor turn = 3.4 nm of cable.
            np.testing.assert_allclose(travel, moved / 8192 / 36 * 1e-3, atol=2 * 1e-3 / 8192 / 36)
            assert travel[1] < -1e-4  # ESC 2 ran backwards about 2000 rpm for ~0.2 s
            raise RuntimeError("boom")
    emulator.step()  # the zero command sent on exit reaches the drives
    assert all(motor.current == 0.0 for motor in emulator.motors.values())


def test_group_timeout_names_missing_escs(buses: tuple[can.BusABC, can.BusABC]) -> None:
    host, drives = buses
    emulator = C610Emulator(drives, [1])  # ESC 2 is absent
    group = C610Group(host, [1, 2], timeout=0.02)
    emulator.step()
    with pytest.raises(
        HardwareTimeout,
        match=r"no answer from ESC 2 on bus .*cablekit-test-\d+ \(no feedback yet\) within 20 ms",
    ):
        group.read_feedback()


def test_group_rejects_bad_commands(buses: tuple[can.BusABC, can.BusABC]) -> None:
    host, drives = buses
    group = C610Group(host, [3, 4])
    with pytest.raises(
        CommandRangeError, match=r"number of currents = 1 is out of range; valid: 2"
    ):
        group.send_currents([1.0])
    with pytest.raises(CommandRangeError, match=r"current of ESC 4 \[A\] = -11.0 is out of range"):
        group.send_currents([1.0, -11.0])
    assert drives.recv(timeout=0.0) is None  # nothing was sent
    with pytest.raises(CommandRangeError, match=r"esc_ids = \[1, 1\]"):
        C610Group(host, [1, 1])
