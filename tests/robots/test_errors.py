"""Every foundation error is raised with a message that names the value and what is valid."""

import math
import re
from pathlib import Path

import numpy as np
import pytest

import cablekit
from cablekit import (
    CablekitError,
    ConfigurationError,
    FrameNotFoundError,
    GimbalLockError,
    SpecError,
    UnknownRobotError,
    URDFError,
)
from cablekit.robots import Cable, bundled_urdf_path

SPEC = """name = "bad"
urdf = "{urdf}"

[[cables]]
name = "c1"
route = ["anchor_1", "attach_1"]

[[cables]]
name = "c2"
route = ["anchor_2", "atach_2"]
"""


def test_all_errors_share_the_root() -> None:
    for cls in (ConfigurationError, FrameNotFoundError, GimbalLockError, SpecError, URDFError):
        assert issubclass(cls, CablekitError)
    assert issubclass(UnknownRobotError, CablekitError)


def test_unknown_robot_lists_known_names() -> None:
    with pytest.raises(UnknownRobotError) as info:
        cablekit.load_robot("cdpr7")
    assert str(info.value) == (
        "unknown robot 'cdpr7': known robots are cdpr6, cogiro8, arm8, "
        "or give the path of a robot spec (.toml) or URDF (.urdf) file"
    )
    assert info.value.known == ["cdpr6", "cogiro8", "arm8"]


def test_spec_frame_not_in_urdf_lists_close_matches(tmp_path: Path) -> None:
    spec = tmp_path / "bad.toml"
    spec.write_text(SPEC.format(urdf=bundled_urdf_path("cdpr6")))
    with pytest.raises(FrameNotFoundError) as info:
        cablekit.load_robot(spec)
    err = info.value
    assert err.frame == "atach_2"
    assert err.matches[0] == "attach_2"
    # The spec's file and the line of the cable's [[cables]] table come first.
    assert str(err).startswith(
        f"{spec}:8: bad: cable 'c2': frame 'atach_2' is not in the model; close matches:"
    )
    assert "attach_2" in str(err)


def test_unknown_frame_lookup() -> None:
    robot = cablekit.load_robot("arm8")
    with pytest.raises(
        FrameNotFoundError, match=r"frame 'toll' is not in the model; close matches: tool"
    ):
        robot.frame_placement(np.zeros(8), "toll")


def test_malformed_urdf_reports_file_and_line(tmp_path: Path) -> None:
    path = tmp_path / "broken.urdf"
    path.write_text('<robot name="r">\n  <link name="a">\n  <link name="b"/>\n</robot>\n')
    with pytest.raises(URDFError) as info:
        cablekit.load_robot(path)
    assert info.value.path == path and info.value.line == 4
    assert str(info.value).startswith(f"{path}:4: not well-formed XML: mismatched tag")


@pytest.mark.parametrize(
    ("body", "line", "message"),
    [
        (
            '<link name="a"/>\n<joint name="j" type="revolute">\n<parent link="a"/>\n'
            '<child link="b"/>\n<limit lower="0" upper="1" effort="1" velocity="1"/>\n</joint>',
            5,
            "joint 'j': child link 'b' is not defined; links: a",
        ),
        (
            '<link name="a"/>\n<link name="b"/>\n<joint name="j" type="revolute">\n'
            '<parent link="a"/>\n<child link="b"/>\n</joint>',
            4,
            "joint 'j' is revolute but has no <limit lower= upper= effort= velocity=>",
        ),
        (
            '<link name="a"/>\n<link name="b"/>\n<joint name="j" type="hinge">\n'
            '<parent link="a"/>\n<child link="b"/>\n</joint>',
            4,
            "joint 'j' has type 'hinge'; valid types: revolute, continuous, prismatic, fixed, "
            "floating, planar",
        ),
        (
            '<link name="a"/>\n<link name="b"/>\n<joint name="j" type="fixed">\n'
            '<parent link="a"/>\n<child link="b"/>\n<origin xyz="0 1"/>\n</joint>',
            7,
            "<origin xyz='0 1'>: expected 3 finite numbers",
        ),
    ],
    ids=["missing-link", "no-limit", "bad-type", "bad-origin"],
)
def test_invalid_urdf_structure(body: str, line: int, message: str) -> None:
    text = f'<robot name="r">\n{body}\n</robot>\n'
    with pytest.raises(URDFError) as info:
        cablekit.load_robot(text)
    assert info.value.line == line
    assert info.value.message == message


def test_missing_urdf_file(tmp_path: Path) -> None:
    spec = tmp_path / "s.toml"
    spec.write_text('name = "s"\nurdf = "nowhere.urdf"\n[[cables]]\nroute = ["a", "b"]\n')
    with pytest.raises(SpecError, match=r"s.toml:2: urdf file 'nowhere.urdf' not found"):
        cablekit.load_robot(spec)


@pytest.mark.parametrize(
    ("text", "line", "pattern"),
    [
        ('name = "s"\nurdf = = 3\n[[cables]]\n', 2, r"invalid TOML: .*line 2"),
        ('name = "s"\nurdf = [\n', 2, r"invalid TOML: .*end of document"),
        (
            'name = "s"\nurdf = "{urdf}"\nmass = 3\n',
            3,
            r"unknown key 'mass'; valid keys: name, urdf",
        ),
        ('name = "s"\nurdf = "{urdf}"\n', None, r"missing required key 'cables'"),
        (
            'name = "s"\nurdf = "{urdf}"\n[[cables]]\nname = "c1"\nroute = ["anchor_1", "attach_1"]\n'
            "tension_min = 10\ntension_max = 5\n",
            3,
            r"cable 'c1': tension_min = 10.0 N > tension_max = 5.0 N; valid: tension_min <= tension_max",
        ),
        (
            'name = "s"\nurdf = "{urdf}"\n[[cables]]\nname = "c1"\nroute = ["anchor_1"]\n',
            3,
            r"cable 'c1': route must list at least 2 frame names",
        ),
        (
            'name = "s"\nurdf = "{urdf}"\n[[cables]]\nroute = ["anchor_1", "attach_1"]\n'
            '[[cables]]\nroute = ["anchor_2", "attach_2"]\nunit_weigth = 2\n',
            7,
            r"cables\[1\]: unknown key 'unit_weigth'; valid: name, route, unit_weight",
        ),
        (
            'name = "s"\nurdf = "{urdf}"\n[[cables]]\nroute = ["anchor_1", "attach_1"]\nea = -1\n',
            3,
            r"cable 'cable1': ea = -1.0 is invalid; valid: \[N\] > 0 \(or inf\)",
        ),
    ],
    ids=[
        "toml-syntax",
        "toml-eof",
        "unknown-key",
        "missing-key",
        "bounds",
        "short-route",
        "typo",
        "ea",
    ],
)
def test_malformed_spec_reports_file_and_line(
    tmp_path: Path, text: str, line: int | None, pattern: str
) -> None:
    spec = tmp_path / "s.toml"
    spec.write_text(text.replace("{urdf}", str(bundled_urdf_path("cdpr6"))))
    with pytest.raises(SpecError) as info:
        cablekit.load_robot(spec)
    assert info.value.path == spec
    assert info.value.line == line
    assert re.search(pattern, info.value.message), info.value.message
    prefix = f"{spec}:{line}: " if line else f"{spec}: "
    assert str(info.value).startswith(prefix)


def test_cable_values_checked_in_code() -> None:
    with pytest.raises(
        SpecError, match=r"cable 'c': unit_weight = nan is invalid; valid: \[N/m\] >= 0"
    ):
        Cable("c", ("a", "b"), unit_weight=math.nan)


@pytest.mark.parametrize(
    ("q", "message"),
    [
        (np.zeros(5), r"cdpr6: q must have shape \(6,\) or \(n, 6\); got \(5,\)"),
        (np.zeros((2, 3, 6)), r"cdpr6: q must have shape \(6,\) or \(n, 6\); got \(2, 3, 6\)"),
        (
            [0, 0, 150, np.nan, 0, 0],
            r"cdpr6: q has a non-finite value \(nan\) at index 3 \('yaw'\); every entry must be finite",
        ),
        (
            [[0, 0, 150, 0, 0, 0], [0, 0, np.inf, 0, 0, 0]],
            r"q has a non-finite value \(inf\) at sample 1, index 2 \('z'\)",
        ),
        ("abc", r"cdpr6: q must be an array of numbers, got str"),
    ],
    ids=["short", "3d", "nan", "inf-batched", "text"],
)
def test_bad_configuration(q: object, message: str) -> None:
    robot = cablekit.load_robot("cdpr6")
    with pytest.raises(ConfigurationError, match=message):
        robot.cable_lengths(q)  # type: ignore[arg-type]


@pytest.mark.parametrize("pitch", [np.pi / 2, -np.pi / 2])
def test_gimbal_lock(pitch: float) -> None:
    robot = cablekit.load_robot("cdpr6")
    q = np.array([[0, 0, 150, 0, 0, 0], [1, 2, 150, 0.3, pitch, -np.pi]])
    with pytest.raises(GimbalLockError) as info:
        robot.cable_jacobian(q)
    err = info.value
    assert (err.joint, err.value, err.sample) == ("pitch", pitch, 1)
    assert str(err) == (
        f"gimbal lock (sample 1): joint 'pitch' = {pitch!r} rad is at ±pi/2, where the yaw-pitch-roll "
        "chain loses a degree of freedom; valid: |pitch| < pi/2"
    )
    # Just off the singularity is fine and finite.
    q[1, 4] = pitch * (1 - 1e-6)
    assert np.isfinite(robot.cable_jacobian(q)).all()


def test_velocity_shape_mismatch() -> None:
    robot = cablekit.load_robot("cdpr6")
    with pytest.raises(ConfigurationError, match=r"v has shape \(2, 6\); it must match q"):
        robot.rnea(robot.neutral(), np.zeros((2, 6)), np.zeros(6))
