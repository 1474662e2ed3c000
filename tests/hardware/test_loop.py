"""Tension loop on the emulated C610 + simulated cable: tracking, analytic steady states, fail-safe, log."""

import csv
import math
import signal
import subprocess
import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path

import pytest

from cablekit import CablekitError, HardwareError, HardwareTimeout, SensorError
from cablekit.control import Admittance
from cablekit.hardware import (
    CableRig,
    CsvLog,
    LoopStatus,
    PositionGains,
    TensionInput,
    TensionLoop,
)
from cablekit.hardware.loop import LOG_COLUMNS
from cablekit.hardware.plant import arm8_cable_stiffness

K_CABLE = 2.8e4 / (0.5 + 0.040)  # arm8 m1_c0 at q = 0 [N/m]
DT = 1e-3


def _admittance(stiffness: float = 0.0) -> Admittance:
    mass = K_CABLE / 40.0**2
    return Admittance(mass, 2.0 * math.sqrt(K_CABLE * mass), stiffness, DT)


@pytest.fixture
def rig() -> Iterator[CableRig]:
    with CableRig(K_CABLE, slack=-4.0 / K_CABLE) as r:  # 4 N at home
        yield r


def _run(rig: CableRig, loop: TensionLoop, n: int, f_ref: float = 4.0) -> list:
    outs = []
    for _ in range(n):
        rig.tick(DT)
        outs.append(loop.update(TensionInput(f_ref)))
    return outs


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open() as fh:
        return list(csv.DictReader(fh))


def test_cable_stiffness_from_the_arm8_spec() -> None:
    assert arm8_cable_stiffness("m1_c0") == pytest.approx(K_CABLE, rel=1e-9)
    assert arm8_cable_stiffness("m4_c2") == pytest.approx(2.8e4 / (0.5 + 0.352), rel=1e-9)
    with pytest.raises(HardwareError, match="arm8 has no cable 'm9_c0'; valid: m1_c0, m1_c1"):
        arm8_cable_stiffness("m9_c0")


def test_plant_is_a_one_sided_spring(rig: CableRig) -> None:
    plant = rig.plant
    motor = rig.emulator.motors[1]
    motor.counts = 36 * 8192 * 0.25  # a quarter output turn: 0.25 mm of travel
    assert plant.travel == pytest.approx(0.25e-3)
    assert plant.tension == pytest.approx(K_CABLE * (0.25e-3 + 4.0 / K_CABLE))
    plant.disturbance = 1.5
    assert plant.tension == pytest.approx(K_CABLE * 0.25e-3 + 5.5)
    motor.counts = -36 * 8192 * 1.0  # 1 mm out: slack
    assert plant.tension == 0.0


def test_hold_with_k0_has_no_steady_state_error(rig: CableRig) -> None:
    loop = TensionLoop(rig.motors, rig.sensor, _admittance(0.0))
    rig.plant.disturbance = 2.0
    outs = _run(rig, loop, 1500, f_ref=4.0)
    assert all(o.status is LoopStatus.WORKING for o in outs)
    assert rig.plant.tension == pytest.approx(4.0, abs=1e-4)
    # the loop moved the nut out by the push over the cable stiffness
    assert outs[-1].travel == pytest.approx(-2.0 / K_CABLE, rel=1e-3)


def test_steady_state_with_k_matches_the_compliance_formula(rig: CableRig) -> None:
    # f = k (x_ref + e - slack) + d and e = (f_ref - f)/K  =>  f = (k f_ref + K F0)/(k + K),
    # F0 = k (x_ref - slack) + d the tension the position alone would give.
    stiffness = K_CABLE / 4.0
    loop = TensionLoop(rig.motors, rig.sensor, _admittance(stiffness))
    rig.plant.disturbance = 0.5
    f_ref, f0 = 6.0, 4.0 + 0.5
    outs = _run(rig, loop, 3000, f_ref=f_ref)
    expected = (K_CABLE * f_ref + stiffness * f0) / (K_CABLE + stiffness)
    assert rig.plant.tension == pytest.approx(expected, abs=1e-4)
    assert outs[-1].correction == pytest.approx((f_ref - expected) / stiffness, rel=1e-3)


def test_step_settles_fast_and_current_is_clipped(rig: CableRig) -> None:
    loop = TensionLoop(rig.motors, rig.sensor, _admittance())
    outs = _run(rig, loop, 300, f_ref=5.0)  # a 1 N step, as in the seed
    errors = [abs(o.f_meas - 5.0) for o in outs]
    settled = next(k for k in range(len(errors)) if max(errors[k:]) < 0.15)
    assert settled * DT < 0.1
    assert max(abs(o.current) for o in outs) < 10.0


def test_saturated_current_does_not_wind_up(rig: CableRig) -> None:
    loop = TensionLoop(rig.motors, rig.sensor, _admittance(), gains=PositionGains(max_current=1.0))
    outs = _run(rig, loop, 800, f_ref=10.0)  # a 6 N step at 1 A: 0.46 mm/s for 0.12 mm
    currents = [o.current for o in outs]
    assert max(abs(i) for i in currents) == 1.0
    assert sum(abs(i) == 1.0 for i in currents) > 50  # saturated for a while
    assert max(o.f_meas for o in outs) < 10.02  # no overshoot from wind-up
    errors = [abs(o.f_meas - 10.0) for o in outs]
    settled = next(k for k in range(len(errors)) if max(errors[k:]) < 0.15)
    assert 0.25 < settled * DT < 0.4
    assert errors[-1] < 1e-3


def test_sensor_timeout_faults_with_zero_current_latched(rig: CableRig, tmp_path: Path) -> None:
    class FlakySensor:
        name = "flaky"
        calls = 0

        def read(self) -> float:
            self.calls += 1
            if self.calls == 120:
                raise HardwareTimeout("tension sensor", ["'flaky' (unit 1)"], 0.05)
            return rig.sensor.read()

    log = tmp_path / "loop.csv"
    loop = TensionLoop(rig.motors, FlakySensor(), _admittance(), log=log, flush_every=50)
    outs = _run(rig, loop, 100, f_ref=6.0)  # moving: a nonzero current
    assert abs(outs[-1].current) > 0.01
    outs += _run(rig, loop, 30, f_ref=6.0)
    fault = outs[119]
    assert fault.status is LoopStatus.FAULT and fault.current == 0.0
    assert (
        "HardwareTimeout: no answer from tension sensor 'flaky' (unit 1) within 50 ms"
        in fault.error
    )
    assert math.isnan(fault.f_meas) and not math.isnan(fault.travel)
    assert all(o.status is LoopStatus.FAULT and o.current == 0.0 for o in outs[119:])
    assert isinstance(loop.fault, HardwareTimeout)
    rig.tick(DT)
    assert rig.emulator.motors[1].current == 0.0  # the drive got the zero
    rows = _rows(log)  # flushed at the fault, although 120 is not a multiple of 50
    assert len(rows) == 120 and list(rows[0]) == list(LOG_COLUMNS)
    assert rows[-1]["status"] == "fault" and float(rows[-1]["current"]) == 0.0
    assert [float(r["t"]) for r in rows] == pytest.approx([k * DT for k in range(120)])
    loop.log.flush()
    rows = _rows(log)  # the latched samples are logged too
    assert len(rows) == 130 and {r["status"] for r in rows[119:]} == {"fault"}
    loop.reset()
    assert _run(rig, loop, 1)[0].status is LoopStatus.WORKING
    loop.close()


def test_crash_mid_run_logs_every_sample_and_sends_zero(rig: CableRig, tmp_path: Path) -> None:
    class Bug(Exception):
        pass

    class BuggySensor:
        name = "buggy"
        calls = 0

        def read(self) -> float:
            self.calls += 1
            if self.calls == 257:
                raise Bug("sensor driver bug")
            return rig.sensor.read()

    log = tmp_path / "crash.csv"
    with pytest.raises(Bug):
        with TensionLoop(rig.motors, BuggySensor(), _admittance(), log=log) as loop:
            _run(rig, loop, 1000, f_ref=7.0)
    rows = _rows(log)
    assert len(rows) == 257  # 256 samples + the crash sample; blocks of 100 + the rest
    assert [r["status"] for r in rows[:256]] == ["working"] * 256
    assert rows[-1]["status"] == "fault" and float(rows[-1]["current"]) == 0.0
    assert float(rows[255]["f_meas"]) > 4.0
    rig.tick(DT)
    assert rig.emulator.motors[1].current == 0.0


def test_exception_in_the_caller_zeroes_and_flushes(rig: CableRig, tmp_path: Path) -> None:
    log = tmp_path / "caller.csv"
    with pytest.raises(ZeroDivisionError):
        with TensionLoop(rig.motors, rig.sensor, _admittance(), log=log, flush_every=1000) as loop:
            _run(rig, loop, 33, f_ref=6.0)  # still moving
            assert abs(rig.emulator.motors[1].current) > 0.01
            1 / 0
    assert len(_rows(log)) == 33
    rig.tick(DT)
    assert rig.emulator.motors[1].current == 0.0


@pytest.mark.parametrize(
    ("ending", "returncode"),
    [("os._exit(3)", 3), ("os.kill(os.getpid(), signal.SIGKILL)", -signal.SIGKILL)],
    ids=["exit-without-cleanup", "kill-9"],
)
def test_killed_process_keeps_every_finished_block(
    tmp_path: Path, ending: str, returncode: int
) -> None:
    log = tmp_path / "killed.csv"
    script = textwrap.dedent(
        f"""
        import os, signal
        from cablekit.hardware import CableRig, TensionInput, TensionLoop
        from cablekit.control import Admittance
        with CableRig({K_CABLE!r}, slack={-4.0 / K_CABLE!r}) as rig:
            loop = TensionLoop(rig.motors, rig.sensor, Admittance(32.4, 2593.0, 0.0, 1e-3),
                               log={str(log)!r}, flush_every=64)
            for k in range(300):
                rig.tick(1e-3)
                loop.update(TensionInput(5.0))
            {ending}  # no cleanup at all: the unfinished block is lost
        """
    )
    done = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, timeout=60)
    assert done.returncode == returncode
    rows = _rows(log)
    assert len(rows) == 256  # 4 full blocks of 64; the last 44 rows were in the buffer
    assert list(rows[0]) == list(LOG_COLUMNS)
    assert all(math.isfinite(float(r["travel"])) for r in rows)  # every kept row parses
    assert float(rows[-1]["t"]) == pytest.approx(0.255)


def test_target_out_of_travel_limits_faults(tmp_path: Path) -> None:
    # A broken cable (never taut): the admittance winds the target past the limit.
    with CableRig(K_CABLE, slack=1.0) as rig:
        loop = TensionLoop(rig.motors, rig.sensor, _admittance(), travel_limits=(-1e-3, 1e-3))
        outs = _run(rig, loop, 2000, f_ref=4.0)
        first = next(o for o in outs if o.status is LoopStatus.FAULT)
        assert "CommandRangeError: position target [m] = 0.00100" in first.error
        assert "is out of range; valid: -0.001..0.001 m" in first.error
        assert first.current == 0.0 and first.x_target > 1e-3
        rig.tick(DT)
        assert rig.emulator.motors[1].current == 0.0


@pytest.mark.parametrize(
    ("f_ref", "disturbance", "message"),
    [
        (900.0, 0.0, r"CommandRangeError: f_ref \[N\] = 900.0 is out of range; valid: 0..800 N"),
        (math.nan, 0.0, r"f_ref \[N\] = nan is out of range"),
        (4.0, 850.0, r"SensorError: sensor 'simulated': tension 854 N is above the loop's limit"),
    ],
)
def test_bad_reference_or_overload_faults(rig: CableRig, f_ref, disturbance, message) -> None:
    loop = TensionLoop(rig.motors, rig.sensor, _admittance())
    rig.plant.disturbance = disturbance
    out = _run(rig, loop, 1, f_ref=f_ref)[0]
    assert out.status is LoopStatus.FAULT
    assert out.error is not None
    import re

    assert re.search(message, out.error)


def test_non_number_reference_faults_safe(rig: CableRig) -> None:
    loop = TensionLoop(rig.motors, rig.sensor, _admittance())
    _run(rig, loop, 30, f_ref=6.0)
    rig.tick(DT)
    with pytest.raises(ValueError, match="could not convert string to float"):
        loop.update(TensionInput("six"))  # type: ignore[arg-type]
    assert loop.status is LoopStatus.FAULT
    rig.tick(DT)
    assert rig.emulator.motors[1].current == 0.0


def test_motor_timeout_faults(rig: CableRig) -> None:
    loop = TensionLoop(rig.motors, rig.sensor, _admittance())
    out = loop.update(TensionInput(4.0))  # no tick: no feedback frame
    assert out.status is LoopStatus.FAULT
    assert "HardwareTimeout: no answer from ESC 1 on bus " in out.error
    assert "(no feedback yet) within 1 ms" in out.error


def test_sensor_range_error_from_the_simulated_sensor(rig: CableRig) -> None:
    rig.plant.disturbance = 2000.0
    with pytest.raises(
        SensorError, match=r"sensor 'simulated': reading 2004 N is out of range; valid: -50..1000 N"
    ):
        rig.sensor.read()


def test_simulated_sensor_noise_is_seeded_and_quantised() -> None:
    readings = []
    for _ in range(2):
        with CableRig(K_CABLE, slack=-4.0 / K_CABLE, noise=0.05, resolution=0.01, seed=7) as rig:
            readings.append([rig.sensor.read() for _ in range(200)])
    assert readings[0] == readings[1]
    assert all(abs(r * 100 - round(r * 100)) < 1e-9 for r in readings[0])
    mean = sum(readings[0]) / 200
    assert mean == pytest.approx(4.0, abs=0.02)


def test_invalid_loop_settings(rig: CableRig) -> None:
    with pytest.raises(
        CablekitError, match=r"esc_id = 3 is out of range; valid: one of the group's \[1\]"
    ):
        TensionLoop(rig.motors, rig.sensor, _admittance(), esc_id=3)
    with pytest.raises(CablekitError, match=r"travel_limits \[m\] = \(0.1, -0.1\) is out of range"):
        TensionLoop(rig.motors, rig.sensor, _admittance(), travel_limits=(0.1, -0.1))
    with pytest.raises(
        CablekitError, match=r"max_current \[A\] = 12 is out of range; valid: 0 < i <= 10"
    ):
        PositionGains(max_current=12)
    with pytest.raises(CablekitError, match=r"gain kp = -1.0 is out of range"):
        PositionGains(kp=-1.0)


def test_csv_log_checks_rows(tmp_path: Path) -> None:
    with CsvLog(tmp_path / "a" / "b.csv", ("x", "y"), flush_every=2) as log:
        log.write([1, 2])
        with pytest.raises(HardwareError, match=r"log row has 1 values; valid: 2 \(x, y\)"):
            log.write([1])
    assert log.closed
    assert (tmp_path / "a" / "b.csv").read_text().splitlines() == ["x,y", "1,2"]
    with pytest.raises(HardwareError, match="flush_every = 0; valid: an integer >= 1"):
        CsvLog(tmp_path / "c.csv", ("x",), flush_every=0)
