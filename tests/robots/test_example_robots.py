"""example-robot-data: every robot the installed package ships, found from its files."""

import warnings

import pytest

import cablekit
from cablekit import CablekitWarning, UnknownRobotError, URDFError
from cablekit.robots import (
    EXAMPLE_ROBOT_ALIASES,
    UnknownExampleRobotError,
    example_robot_data_dir,
    example_robot_urdf,
    example_robots,
)

#: URDFs of example-robot-data 6.0 with defects our URDF checks refuse, and why.
REFUSED = {
    "so100": "joint 'gripper' has the name of link 'gripper'",
    "z1": "joint 'gripperStator' has the name of link 'gripperStator'",
    "romeo": "joint 'LHand' moves no mass",
}


def test_the_listing_comes_from_the_installed_files() -> None:
    robots = example_robots()
    root = example_robot_data_dir()
    assert len(robots) > 5
    assert {"ur5", "panda", "talos", "so100", "z1", "romeo", "go2", "solo12"} <= set(robots)
    assert list(robots) == sorted(robots)
    for name, path in robots.items():
        assert path.is_file() and path.suffix == ".urdf", name
        assert path.is_relative_to(root), name
    shipped = {p for p in root.glob("*/*/*.urdf") if p.parent.name in ("urdf", "robots")}
    # every file under a name, but 6.0's ur3.urdf (an empty <robot>): "ur3" is ur3_robot.urdf
    hidden = shipped - set(robots.values())
    assert {p.name for p in hidden} <= {"ur3.urdf"}
    for path in hidden:
        assert example_robot_urdf(f"ur/{path.stem}") == path


def test_aliases_and_stems_name_the_same_files() -> None:
    robots = example_robots()
    for alias, stem in EXAMPLE_ROBOT_ALIASES.items():
        assert robots[alias] == robots[stem] and robots[alias].stem == stem
    assert example_robot_urdf("ur5").name == "ur5_robot.urdf"
    assert example_robot_urdf("talos").name == "talos_reduced.urdf"
    assert example_robot_urdf("ur/ur5_robot") == example_robot_urdf("ur5")


def test_a_stem_two_packages_ship_is_qualified_by_the_package() -> None:
    robots = example_robots()
    assert "anymal" not in robots
    b, c = robots["anymal_b_simple/anymal"], robots["anymal_c_simple/anymal"]
    assert b != c and b.stem == c.stem == "anymal"
    with pytest.raises(UnknownExampleRobotError) as info:
        example_robot_urdf("anymal")
    assert info.value.matches[:2] == ["anymal_b_simple/anymal", "anymal_c_simple/anymal"]


def test_an_unknown_name_suggests_the_close_match() -> None:
    with pytest.raises(UnknownRobotError) as info:
        example_robot_urdf("pandda")
    assert info.value.matches[0] == "panda"
    assert str(info.value) == (
        "unknown example-robot-data robot 'pandda'; close matches: panda "
        "(cablekit.robots.example_robots() lists them all)"
    )
    with pytest.raises(UnknownExampleRobotError, match=r"known robots \(\d+\) include TwoDofs"):
        example_robot_urdf("qqqqqqqqqqqqqq")


@pytest.mark.parametrize("name", ["ur5", "panda", "talos", "solo12", "go2", "xarm7"])
def test_shipped_robots_load(name: str) -> None:
    robot = cablekit.load_robot(example_robot_urdf(name))
    assert robot.mass_matrix(robot.neutral()).shape == (robot.nv, robot.nv)


@pytest.mark.parametrize(("name", "reason"), sorted(REFUSED.items()))
def test_defective_urdfs_are_listed_and_refused_with_the_reason(name: str, reason: str) -> None:
    path = example_robots()[name]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CablekitWarning)
        with pytest.raises(URDFError, match=reason) as info:
            cablekit.load_robot(path)
    assert info.value.path == path and info.value.line is not None
