"""RigConfig: the rig's configuration as one value, and the three ways to build a rig from it."""

import dataclasses
import inspect

import numpy as np
import pytest

from cablekit import HardwareError
from cablekit.control.measurements import Measurements
from cablekit.hardware import Measurements as HardwareMeasurements
from cablekit.hardware import Rig, RigConfig, budget
from cablekit.hardware.rig import Measurements as RigMeasurements
from cablekit.hardware.rig_devices import open_devices
from cablekit.robots import load_robot


def test_the_measurements_type_is_the_controllers_re_exported_by_hardware() -> None:
    assert RigMeasurements is Measurements
    assert HardwareMeasurements is Measurements


def test_from_spec_holds_what_the_spec_and_the_options_say() -> None:
    robot = load_robot("arm8")
    config = RigConfig.from_spec(robot, rate_hz=250, travel_limits=(-0.01, 0.02))
    assert config.name == "arm8"
    assert config.rate_hz == 250.0
    assert config.travel_limits == (-0.01, 0.02)
    assert config.channels == ("can0", "can1")
    assert config.serial is None
    assert config.tension_max == tuple(c.tension_max for c in robot.cables)
    assert set(config.bus_loads) == {"can0", "can1"}
    load = budget.can_bus_load([1, 2, 3, 4, 5, 6], command_rate=250, bitrate=1e6, bus="can0")
    assert config.bus_loads["can0"] == load
    lengths = robot.cable_lengths(robot.neutral())
    k = float(robot.cables[0].ea) / (float(robot.cables[0].l_drive) + float(lengths[0]))
    assert config.plant_stiffness[robot.cable_names[0]] == k
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.rate_hz = 100.0  # type: ignore[misc]


def test_real_drives_have_no_plants_and_need_real_sensors() -> None:
    with pytest.raises(HardwareError, match="emulated sensors need emulated drives"):
        RigConfig.from_spec("arm8", can_interface="socketcan")
    config = RigConfig.from_spec(
        "arm8", can_interface="socketcan", serial=["/dev/ttyUSB0", "/dev/ttyUSB1"]
    )
    assert config.plant_stiffness == {}
    assert config.serial == ("/dev/ttyUSB0", "/dev/ttyUSB1")


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"rate_hz": 2000.0}, "rate_hz"),
        ({"max_current": 11.0}, "max_current"),
        ({"travel_limits": (0.01, 0.02)}, "travel_limits"),
        ({"channels": ["can0"]}, "one channel per spec bus"),
        ({"serial": ["/dev/ttyUSB0"]}, "one port per RS485 line"),
    ],
)
def test_bad_options_are_refused_before_anything_is_opened(options, message) -> None:
    with pytest.raises(HardwareError, match=message):
        RigConfig.from_spec("arm8", **options)


def test_from_config_and_the_explicit_constructor_build_the_rig_from_spec_does() -> None:
    options = {"sensor_process": False, "realtime": False}
    config = RigConfig.from_spec("arm8", **options)
    with Rig.from_spec("arm8", **options) as by_spec, Rig.from_config(config) as by_config:
        assert by_config.config is config
        assert by_spec.config == config
        for rig in (by_spec, by_config):
            assert rig.rate_hz == 500.0 and rig.max_current == 10.0
            np.testing.assert_array_equal(rig.tension_max, np.array(config.tension_max))
            assert list(rig.plants) == list(config.plant_stiffness)
    devices = open_devices(config)
    with Rig(
        config.name,
        config.hardware,
        devices.groups,
        devices.sensors,
        devices.pollers,
        rate_hz=config.rate_hz,
        tension_max=list(config.tension_max),
        travel_limits=config.travel_limits,
        max_current=config.max_current,
        bus_loads=config.bus_loads,
        line_budgets=config.line_budgets,
        plants=devices.plants,
        servers=devices.servers,
        host=devices.host,
    ) as by_hand:
        assert by_hand.cables == list(config.hardware.cables)
        assert by_hand.config.rate_hz == config.rate_hz
        assert by_hand.bus_loads == dict(config.bus_loads)
        for poller in by_hand.pollers:
            poller.wait_ready(5.0)
        by_hand.tick(1e-3)
        assert by_hand.read().travel.shape == (12,)


def test_rig_from_spec_takes_exactly_the_config_options():
    """``Rig.from_spec`` spells out ``RigConfig.from_spec``'s options: same names, kinds, defaults."""
    rig = inspect.signature(Rig.from_spec).parameters
    config = inspect.signature(RigConfig.from_spec).parameters
    assert [(p.name, p.kind, p.default) for p in rig.values()] == [
        (p.name, p.kind, p.default) for p in config.values()
    ]
