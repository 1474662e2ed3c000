"""The arm's controller stack (control.arm_control) closed around the twin, through the rig."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from cablekit.control.arm_control import (
    ArmController,
    CableReference,
    cable_reference,
    hold_reference,
    stiffening,
)
from cablekit.control.statics import weight_test
from cablekit.control.stiffness import balancing_tensions, elastic_cables, stiffness
from cablekit.errors import CommandRangeError, HardwareError, StiffnessError
from cablekit.hardware import LoopRunner, Rig, RunStatus
from cablekit.hardware.twin import Twin
from cablekit.kinematics import plan_arm_move
from cablekit.robots import load_robot

RATE = 500.0
DT = 1.0 / RATE


@pytest.fixture(scope="module")
def arm8():  # type: ignore[no-untyped-def]
    return load_robot("arm8")


def test_reference_interpolates_and_holds_past_the_end() -> None:
    t = np.arange(4) * 0.5
    travel = np.arange(8.0).reshape(4, 2)
    ref = CableReference(t, travel, travel * 2, travel * 3, np.zeros((4, 1)))
    x, v, f = ref.at(0.75)
    np.testing.assert_allclose(x, [3.0, 4.0])  # halfway between samples 1 and 2
    np.testing.assert_allclose(v, [6.0, 8.0])
    np.testing.assert_allclose(f, [9.0, 12.0])
    x, v, _ = ref.at(10.0)
    np.testing.assert_array_equal(x, travel[-1])
    np.testing.assert_array_equal(v, 0.0)  # held: no speed after the end
    np.testing.assert_array_equal(ref.at(-1.0)[0], travel[0])
    assert ref.dt == 0.5 and ref.duration == 1.5


def test_reference_travel_realises_the_planned_tensions(arm8) -> None:  # type: ignore[no-untyped-def]
    """Independent check: the runs L0(home) - x_d carry f_ref at q(t) (the elastic law)."""
    q0 = arm8.neutral()
    q1 = q0.copy()
    q1[[1, 2, 5, 6]] = -0.1
    move = plan_arm_move(arm8, q0, q1, dt=0.01)
    home = balancing_tensions(arm8, q0, t_min=5.0).tensions[0]
    ref = cable_reference(arm8, move.joints.t, move.joints.p, q_home=q0, home_tensions=home)
    np.testing.assert_allclose(ref.travel[0], 0.0, atol=1e-15)  # home is zero travel
    model = elastic_cables(arm8)
    home_runs = model.unstretched_run(arm8.cable_lengths(q0), home)
    lengths = arm8.cable_lengths(move.joints.p)
    carried = model.run_tension(lengths, home_runs - ref.travel)
    np.testing.assert_allclose(carried, ref.tension, rtol=1e-9, atol=1e-9)
    assert (ref.tension >= 5.0 - 1e-6).all()
    # the speed is the travel's rate: against a central difference
    fd = (ref.travel[2:] - ref.travel[:-2]) / (2 * 0.01)
    np.testing.assert_allclose(ref.speed[1:-1], fd, atol=1e-9)
    # bending up shortens the top cables: some travel in, some out
    assert ref.travel[-1].max() > 1e-4 and ref.travel[-1].min() < -1e-4
    with pytest.raises(StiffnessError, match="uniform"):
        t_bad = move.joints.t.copy()
        t_bad[3] += 1e-3
        cable_reference(arm8, t_bad, move.joints.p, q_home=q0, home_tensions=home)


def test_stiffening_is_the_stiffness_model_with_k_over_one_minus_rho(arm8) -> None:  # type: ignore[no-untyped-def]
    q = arm8.neutral()
    plan = stiffening(arm8, q, loop_gain=0.5, pretensions=(5.0, 20.0))
    t = balancing_tensions(arm8, q, t_min=plan.t_min).tensions[0]
    k = elastic_cables(arm8).axial_stiffness(arm8.cable_lengths(q), t)
    expected = stiffness(arm8, q, t, cable_stiffness=k / 0.5)
    assert not isinstance(expected, list)
    assert plan.k_z == pytest.approx(expected.k_z, rel=1e-12)
    assert plan.k_z > 1.8 * plan.k_z_normal  # doubling every k nearly doubles k_z
    assert [c[0] for c in plan.candidates] == [5.0, 20.0]
    with pytest.raises(StiffnessError, match="loop_gain"):
        stiffening(arm8, q, loop_gain=1.0)


def test_controller_refuses_bad_parameters() -> None:
    ref = CableReference(np.zeros(1), np.zeros((1, 3)), np.zeros((1, 3)), np.ones((1, 3)),
                         np.zeros((1, 2)))  # fmt: skip
    with pytest.raises(CommandRangeError, match="rho"):
        ArmController(ref, 1e4, DT, stiffening=1.0)
    with pytest.raises(CommandRangeError, match="dt"):
        ArmController(ref, 1e4, 0.0)
    with pytest.raises(CommandRangeError, match="cable_stiffness"):
        ArmController(ref, [1e4, -1.0, 1e4], DT)
    with pytest.raises(CommandRangeError, match="tracking cable index"):
        ArmController(ref, 1e4, DT, tracking=[3])
    with pytest.raises(CommandRangeError, match="wn"):
        ArmController(ref, 1e4, DT, wn=math.nan)


def _static_sag(rho: float) -> tuple[np.ndarray, Twin]:
    twin = Twin("arm8")
    home = twin.home_tensions
    ref = hold_reference(twin.robot, twin.q_home, home, q_home=twin.q_home, home_tensions=home)
    controller = ArmController(ref, twin.springs.stiffness, DT, stiffening=rho, wn=10.0)
    times: list[float] = []

    class Hang:
        def write(self, cycle, t, measurements, sent):  # type: ignore[no-untyped-def]
            times.append(t)
            if cycle == 100:
                twin.set_tip_mass(0.1)

    p0 = twin.tool_position.copy()
    with twin.rig(RATE) as rig:
        assert isinstance(rig, Rig)  # the same Rig type as on socketcan
        result = LoopRunner(rig, controller, RATE, sinks=[Hang()], handle_signals=False).run(4.2)
    assert result.status is RunStatus.DONE, result.fault
    # lockstep: the controller saw simulated time, one period per cycle
    np.testing.assert_allclose(np.diff(times), DT, rtol=1e-9)
    assert twin.time == pytest.approx(4.2)
    return twin.tool_position - p0, twin


def test_static_stiffness_normal_is_weight_test_and_stiffened_is_smaller() -> None:
    normal, twin = _static_sag(0.0)
    wt = weight_test(twin.robot, twin.q_home, 0.1, tensions=twin.home_tensions)
    assert np.abs(normal - wt.displacement).max() < 1e-6  # the twin and the statics agree
    stiff, _ = _static_sag(0.5)
    assert np.linalg.norm(stiff) < 0.6 * np.linalg.norm(normal)
    plan = stiffening(twin.robot, twin.q_home, loop_gain=0.5, pretensions=(5.0,))
    # the stiffened sag is the model's m g / k_z (k_z of k / (1 - rho)) within 2 %
    assert -stiff[2] == pytest.approx(0.1 * twin.robot.gravity / plan.k_z, rel=0.02)


def test_a_silent_drive_mid_move_zeroes_every_drive_and_the_twin_carries_on() -> None:
    twin = Twin("arm8", tip_mass=0.1)
    q1 = twin.q_home.copy()
    q1[[1, 2, 5, 6]] = -0.1
    move = plan_arm_move(twin.robot, twin.q_home, q1, dt=DT)
    ref = cable_reference(
        twin.robot,
        move.joints.t,
        move.joints.p,
        q_home=twin.q_home,
        home_tensions=twin.home_tensions,
    )
    controller = ArmController(ref, twin.springs.stiffness, DT)

    class Fault:
        def write(self, cycle, t, measurements, sent):  # type: ignore[no-untyped-def]
            if cycle == 300:
                twin.silence("m3_c1")

    with twin.rig(RATE) as rig:
        result = LoopRunner(rig, controller, RATE, sinks=[Fault()], handle_signals=False).run(
            ref.duration
        )
    assert result.status is RunStatus.FAULT
    assert result.fault_cables == ("m3_c1",) and "ESC" in (result.fault or "")
    assert 300 < result.cycles <= 305  # within a few periods of the silence
    assert (twin.currents == 0.0).all()
    for _ in range(500):  # the unpowered arm settles; no crash, no NaN
        twin.step()
    assert np.isfinite(twin.q).all() and np.abs(twin.v).max() < 0.05
    with pytest.raises(HardwareError, match="no rig attached"):
        twin.silence("m3_c1")


def test_reproduce_twin_writes_every_experiment(tmp_path: Path) -> None:
    from cablekit.reproduce import run_study

    summary = run_study("twin", tmp_path, plots=True)
    for name in ("speed", "tension", "static", "dynamic", "fault", "summary"):
        assert (tmp_path / f"twin_{name}.csv").exists(), name
    for name in ("speed", "tension", "static", "dynamic"):
        assert (tmp_path / f"twin_{name}.png").stat().st_size > 10_000
    assert (tmp_path / "twin_dynamic.html").stat().st_size > 10_000
    with open(tmp_path / "twin_speed.csv", newline="") as fh:
        header = next(csv.reader(fh))
    assert len(header) == 1 + 2 * 12 and header[1] == "v_ref_m1_c0"
    numbers = json.loads((tmp_path / "twin_summary.json").read_text())
    assert numbers["static"]["twin_vs_weight_test_m"] < 1e-6
    assert numbers["static"]["stiffened_m"] < numbers["static"]["normal_m"]
    dyn = numbers["dynamic"]
    assert dyn["stiffened"]["final_error_m"] < dyn["normal"]["final_error_m"]
    assert max(numbers["speed"]["band_accelerating_m_s"].values()) < 0.1e-3
    assert numbers["tension"]["hold_band_N"] < 0.3
    assert numbers["fault"]["status"] == "fault" and numbers["fault"]["all_currents_zero"]
    assert numbers["fault"]["finite"]
    assert "seed" in summary and "why they differ" in summary
