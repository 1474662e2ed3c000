"""The simulated arm (hardware.twin): statics, drive speed, the rig's loop, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from cablekit.control.statics import solve_equilibrium
from cablekit.errors import CommandRangeError, HardwareError
from cablekit.hardware import HoldTension, LoopRunner, RunStatus
from cablekit.hardware.twin import PARAMETERS, Twin, TwinRig


def test_every_parameter_has_a_source() -> None:
    for name, p in PARAMETERS.items():
        assert p.source and p.unit, name


def test_zero_current_settles_at_the_statics_of_the_held_runs() -> None:
    """100 g at the tip, drives at zero current (friction holds them): the statics' sag."""
    twin = Twin("arm8", damping=200.0, tip_mass=0.1)
    for _ in range(3000):
        twin.step()
    assert np.abs(twin.theta).max() == 0.0  # Coulomb friction holds every rotor
    load = [0.0, 0.0, -0.1 * twin.robot.gravity, 0.0, 0.0, 0.0]
    eq = solve_equilibrium(twin.robot, twin.springs, twin.q_home, load)
    assert eq.converged
    sag = twin.tool_position - twin.robot.frame_position(twin.q_home, "tool")
    assert sag[2] < -1e-3  # it did move
    np.testing.assert_allclose(twin.tool_position, eq.tool_position, atol=1e-6)


def test_constant_current_winds_at_the_motor_models_speed() -> None:
    twin = Twin("arm8")
    twin.set_current("m1_c0", 1.0)
    for _ in range(300):  # 15 rotor time constants
        twin.step()
    predicted = twin.steady_speed("m1_c0", 1.0)
    kt, b = PARAMETERS["torque_constant"].value, PARAMETERS["viscous_friction"].value
    assert predicted < kt / b  # the cable load and friction slow it
    assert twin.omega[0] == pytest.approx(predicted, rel=0.01)
    assert twin.tension("m1_c0") > 15.0  # winding in raised the tension
    assert np.abs(twin.omega[1:]).max() == 0.0


def test_the_rig_runs_a_hold_tension_loop_on_the_twin() -> None:
    twin = Twin("arm8")
    rig = twin.rig()
    assert isinstance(rig, TwinRig)
    with rig:
        result = LoopRunner(rig, HoldTension(5.0), 500.0, handle_signals=False).run(1.0)
    assert result.status is RunStatus.DONE, result.fault
    assert result.cycles == 500
    assert twin.time == pytest.approx(1.0)
    assert np.isfinite(twin.tensions).all()
    assert (twin.currents == 0.0).all()  # zeroed at the end


def test_a_tension_only_hold_lets_the_arm_fall() -> None:
    """12 cables held at 5 N do not balance gravity: with no position loop the arm drops.

    (What the controller stack of control.arm_control is for: tests/hardware/test_twin_control.py.)
    """
    twin = Twin("arm8")
    p0 = twin.tool_position.copy()
    with twin.rig() as rig:
        result = LoopRunner(rig, HoldTension(5.0), 500.0, handle_signals=False).run(1.0)
    assert result.status is RunStatus.DONE, result.fault
    assert twin.tool_position[2] - p0[2] < -0.01  # more than 10 mm down
    assert np.isfinite(twin.tensions).all()


def test_bad_input_raises_cablekit_errors() -> None:
    twin = Twin("arm8")
    with pytest.raises(CommandRangeError, match="m1_c0"):
        twin.set_current("m1_c0", float("nan"))
    with pytest.raises(HardwareError, match="no cable 'nope'; valid: m1_c0, m1_c1"):
        twin.set_current("nope", 1.0)
    with pytest.raises(HardwareError, match="tip mass"):
        twin.set_tip_mass(-1.0)
    with pytest.raises(HardwareError, match="dt"):
        twin.step(0.0)
    with twin.rig() as rig:
        with pytest.raises(CommandRangeError, match="m2_c0"):
            rig.send([0.0] * 3 + [float("nan")] + [0.0] * 8)
