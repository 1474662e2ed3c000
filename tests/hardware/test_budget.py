"""Bus and line budgets against an independent computation: real frames, bit by bit."""

import itertools
import warnings

import pytest

from cablekit import CablekitWarning, HardwareError
from cablekit.hardware import budget, c610


def _crc15(bits: list[int]) -> list[int]:
    """CAN CRC-15 (polynomial 0x4599) of ``bits``, most significant bit first."""
    crc = 0
    for bit in bits:
        feedback = bit ^ ((crc >> 14) & 1)
        crc = (crc << 1) & 0x7FFF
        if feedback:
            crc ^= 0x4599
    return [(crc >> (14 - k)) & 1 for k in range(15)]


def _stuffed(bits: list[int]) -> int:
    """Stuff bits a CAN controller inserts into ``bits`` (after five equal bits, the stuff bit counts)."""
    count, run, last = 0, 0, None
    for bit in bits:
        run = run + 1 if bit == last else 1
        last = bit
        if run == 5:
            count += 1
            last, run = 1 - bit, 1
    return count


def _frame_bits(can_id: int, data: bytes) -> list[int]:
    """SOF through CRC of a standard data frame (the part bit stuffing covers)."""
    bits = [0] + [(can_id >> (10 - k)) & 1 for k in range(11)] + [0, 0, 0]  # SOF, id, RTR, IDE, r0
    bits += [(len(data) >> (3 - k)) & 1 for k in range(4)]
    bits += [(byte >> (7 - k)) & 1 for byte in data for k in range(8)]
    return bits + _crc15(bits)


def _step(state: tuple[int | None, int, int], bit: int) -> tuple[int | None, int, int]:
    last, run, count = state
    run = run + 1 if bit == last else 1
    if run == 5:
        return 1 - bit, 1, count + 1
    return bit, run, count


def _max_stuff(prefix: list[int], free: int) -> tuple[int, list[int]]:
    """Most stuff bits over ``prefix`` + any ``free`` bits, and those bits (DP over runs)."""
    state: tuple[int | None, int, int] = (None, 0, 0)
    for bit in prefix:
        state = _step(state, bit)
    best = {state[:2]: (state[2], [])}
    for _ in range(free):
        nxt: dict[tuple[int | None, int], tuple[int, list[int]]] = {}
        for (last, run), (count, path) in best.items():
            for bit in (0, 1):
                new = _step((last, run, count), bit)
                if new[:2] not in nxt or nxt[new[:2]][0] < new[2]:
                    nxt[new[:2]] = (new[2], path + [bit])
        best = nxt
    return max(best.values())


def _worst_data(can_id: int) -> bytes:
    """Data bytes of a real frame that maximise the stuff bits before its CRC."""
    path = _max_stuff(_frame_bits(can_id, bytes(8))[:19], 64)[1]
    return bytes(int("".join(map(str, path[8 * k : 8 * k + 8])), 2) for k in range(8))


def test_closed_form_bound_is_the_exhaustive_maximum() -> None:
    for n in range(1, 17):
        worst = max(_stuffed(list(bits)) for bits in itertools.product((0, 1), repeat=n))
        assert worst == (n - 1) // 4 == _max_stuff([], n)[0], n
    assert _max_stuff([], 98)[0] == 24  # SOF..CRC of an 8-byte frame, any bits


def test_frame_lengths() -> None:
    # nominal: the fields of a classic standard-id data frame plus ACK, EOF, intermission (2 + 7 + 3) and CRC delimiter
    for n in range(9):
        assert budget.can_frame_bits(n) == len(_frame_bits(0x201, bytes(n))) + 1 + 2 + 7 + 3
    assert budget.can_frame_bits(8) == 111 and budget.can_frame_bits(8, worst_case=True) == 135
    for can_id in (0x200, 0x1FF, *range(0x201, 0x209)):
        bits = _frame_bits(can_id, _worst_data(can_id))
        real = len(bits) + 13 + _stuffed(bits)
        # the fixed id and the CRC keep real frames a little below the bound (129..131 bits)
        assert 125 <= real <= 135, (hex(can_id), real)


def _independent_load(
    drives: int, command_rate: float, bitrate: float
) -> tuple[float, float, float]:
    """Nominal, worst-case (any stuffable bits) and worst real-frame loads, frame by frame."""
    ids = range(1, drives + 1)
    frames = [(c610.feedback_id(e), 1000.0) for e in ids]
    frames += [(f, command_rate) for f in sorted({c610.command_id(e) for e in ids})]
    nominal = worst = real = 0.0
    for can_id, rate in frames:
        stuffable = _frame_bits(can_id, bytes(8))
        length = len(stuffable) + 13  # + CRC delimiter, ACK, EOF, intermission
        nominal += rate * length
        worst += rate * (length + _max_stuff([], len(stuffable))[0])
        bits = _frame_bits(can_id, _worst_data(can_id))
        real += rate * (length + _stuffed(bits))
    return nominal / bitrate, worst / bitrate, real / bitrate


@pytest.mark.parametrize(
    ("drives", "rate"), [(1, 1000.0), (4, 500.0), (6, 500.0), (6, 1000.0), (8, 200.0)]
)
def test_bus_load_matches_real_frames(drives: int, rate: float) -> None:
    load = budget.can_bus_load(drives, command_rate=rate)
    nominal, worst, real = _independent_load(drives, rate, 1e6)
    assert load.nominal == pytest.approx(nominal, rel=0.02)
    assert load.worst_case == pytest.approx(worst, rel=0.02)
    assert load.worst_case >= real  # no real frame exceeds the budget's worst case


def test_design_numbers() -> None:
    one = budget.can_bus_load([1], command_rate=1000.0)
    assert one.frames_per_second == 2000  # feedback + the command frame
    six = budget.can_bus_load(6, command_rate=500.0)
    assert (six.nominal, six.worst_case) == (pytest.approx(0.777), pytest.approx(0.945))
    assert six.verdict == "ok"
    feedback_only = 6 * 1000 * 111 / 1e6, 6 * 1000 * 135 / 1e6
    assert feedback_only == (pytest.approx(0.666), pytest.approx(0.81))  # issue: 67 %, 81 %


def test_seven_drives_at_1_khz_are_refused_with_the_load() -> None:
    load = budget.can_bus_load(7, command_rate=1000.0, bus="can0")
    with pytest.raises(
        HardwareError,
        match=r"bus can0: 7 drives x 1000 Hz feedback \+ 2 command frame\(s\) x 1000 Hz = 9000 "
        r"frames/s at 1000 kbit/s: 99\.9% nominal, 121\.5% worst case; valid: worst case <= 100% "
        r"and nominal <= 90%",
    ):
        budget.check_bus_load(load)
    with pytest.raises(HardwareError, match=r"88\.8% nominal, 108\.0% worst case"):
        budget.check_bus_load(budget.can_bus_load(6, command_rate=1000.0))


def test_warning_above_80_percent_nominal() -> None:
    with pytest.warns(
        CablekitWarning, match=r"82\.1% nominal, 99\.9% worst case: above 80% nominal"
    ):
        budget.check_bus_load(budget.can_bus_load(7, command_rate=200.0))  # 7400 frames/s
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        budget.check_bus_load(budget.can_bus_load(6, command_rate=500.0))


def test_rs485_budget() -> None:
    # (8 + 9 + 2 x 3.5) characters x 11 bits at 115200 baud
    period = 24 * 11 / 115200
    assert budget.modbus_transaction_time(115200) == pytest.approx(period)
    for lines, per_line in ((1, 12), (2, 6), (3, 4)):
        rows = budget.rs485_budget(12, 115200, lines)
        assert [r.sensors for r in rows] == [per_line] * lines
        assert rows[0].sample_rate == pytest.approx(1 / (per_line * period))
        assert rows[0].max_age == pytest.approx((per_line + 1) * period)
    assert [r.sensors for r in budget.rs485_budget(12, 115200, 5)] == [3, 3, 2, 2, 2]
    with pytest.raises(
        HardwareError,
        match=r"12 sensors on one 115200-baud RS485 line give 36\.4 Hz each \(2\.292 ms per read\); "
        r"valid: >= 1000 Hz",
    ):
        budget.rs485_budget(12, 115200, required_rate=1000.0)
