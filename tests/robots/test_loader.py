"""Any URDF loads through the same loader: an inline two-link arm, example-robot-data's UR5."""

from pathlib import Path

import numpy as np
import pytest

import cablekit
from cablekit.robots import Cable, example_robot_data_dir, example_robot_urdf, load_spec

TWO_LINK = """<?xml version="1.0"?>
<robot name="two_link">
  <link name="base"/>
  <link name="anchor"/>
  <joint name="anchor_fixed" type="fixed">
    <parent link="base"/><child link="anchor"/><origin xyz="0 0.5 0"/>
  </joint>
  <link name="link1">
    <inertial><origin xyz="0.5 0 0"/><mass value="1"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.0833" iyz="0" izz="0.0833"/></inertial>
  </link>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="link1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="10"/>
  </joint>
  <link name="link2">
    <inertial><origin xyz="0.5 0 0"/><mass value="1"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.0833" iyz="0" izz="0.0833"/></inertial>
  </link>
  <joint name="j2" type="revolute">
    <parent link="link1"/><child link="link2"/><origin xyz="1 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="10"/>
  </joint>
  <link name="mid"/>
  <joint name="mid_fixed" type="fixed">
    <parent link="link1"/><child link="mid"/><origin xyz="1 0 0"/>
  </joint>
  <link name="tip"/>
  <joint name="tip_fixed" type="fixed">
    <parent link="link2"/><child link="tip"/><origin xyz="1 0 0"/>
  </joint>
</robot>
"""


def tip(q: np.ndarray) -> np.ndarray:
    return np.array([np.cos(q[0]) + np.cos(q[0] + q[1]), np.sin(q[0]) + np.sin(q[0] + q[1]), 0.0])


def test_inline_urdf_with_two_segment_cable() -> None:
    cable = Cable("c", ("anchor", "mid", "tip"), tension_min=1.0, tension_max=50.0)
    robot = cablekit.load_robot(TWO_LINK, [cable], gravity=9.81)
    assert robot.nq == 2 and robot.cable_names == ["c"]
    anchor = np.array([0.0, 0.5, 0.0])
    rng = np.random.default_rng(1)
    qs = rng.uniform(-2, 2, size=(10, 2))
    lengths = robot.cable_lengths(qs)
    jac = robot.cable_jacobian(qs)
    for q, length, j in zip(qs, lengths, jac):
        mid = np.array([np.cos(q[0]), np.sin(q[0]), 0.0])
        # |tip - mid| = 1 always: the second segment runs along link 2.
        assert length[0] == pytest.approx(np.linalg.norm(mid - anchor) + 1.0, abs=1e-14)
        u = (mid - anchor) / np.linalg.norm(mid - anchor)
        dmid = np.array([-np.sin(q[0]), np.cos(q[0]), 0.0])
        np.testing.assert_allclose(j[0], [u @ dmid, 0.0], atol=1e-14)
    np.testing.assert_allclose(robot.frame_position(qs, "tip"), [tip(q) for q in qs], atol=1e-14)


def test_inline_urdf_without_cables_has_empty_cable_arrays() -> None:
    robot = cablekit.load_robot(TWO_LINK)
    assert robot.num_cables == 0
    assert robot.cable_lengths(np.zeros(2)).shape == (0,)
    assert robot.cable_jacobian(np.zeros((3, 2))).shape == (3, 0, 2)
    # Two thin rods (m = 1 kg, L = 1 m) stretched out along x: about joint 1,
    # M[0, 0] = I_zz + m (L/2)^2 + I_zz + m (3L/2)^2.
    assert robot.mass_matrix(np.zeros(2))[0, 0] == pytest.approx(0.0833 + 0.25 + 0.0833 + 2.25)


def test_example_robot_data_ur5() -> None:
    root = example_robot_data_dir()
    assert root.is_dir() and (root / "ur_description").is_dir()
    path = example_robot_urdf("ur5")
    assert path.is_file() and path.is_relative_to(root)
    cable = Cable("tether", ("base_link", "tool0"))
    robot = cablekit.load_robot(path, [cable])
    assert robot.name == path.stem and robot.nq == 6
    q = np.random.default_rng(2).uniform(-2, 2, size=6)
    expected = np.linalg.norm(
        robot.frame_position(q, "tool0") - robot.frame_position(q, "base_link")
    )
    assert robot.cable_lengths(q)[0] == pytest.approx(expected, rel=1e-14)
    assert example_robot_urdf("panda").is_file()


def test_spec_file_with_relative_urdf(tmp_path: Path) -> None:
    (tmp_path / "two.urdf").write_text(TWO_LINK)
    spec = tmp_path / "two.toml"
    spec.write_text(
        'name = "two"\nurdf = "two.urdf"\ngravity = 3.7\nneutral = [0.1, 0.2]\n'
        "[cable_defaults]\ntension_max = 40.0\n"
        '[[cables]]\nname = "c"\nroute = ["anchor", "tip"]\nunit_weight = 0.5\n'
    )
    robot = cablekit.load_robot(spec)
    assert robot.name == "two" and robot.gravity == 3.7
    np.testing.assert_array_equal(robot.neutral(), [0.1, 0.2])
    (c,) = robot.cables
    assert (c.unit_weight, c.tension_min, c.tension_max, c.ea) == (0.5, 0.0, 40.0, np.inf)
    assert load_spec(spec).urdf == tmp_path / "two.urdf"


def test_bundled_specs_carry_design_parameters() -> None:
    cdpr = cablekit.load_robot("cdpr6")
    assert {(c.unit_weight, c.ea, c.tension_min, c.tension_max) for c in cdpr.cables} == {
        (3.7, np.inf, 0.0, 1e5)
    }
    arm = cablekit.load_robot("arm8")
    assert {(c.ea, c.l_drive, c.tension_min, c.tension_max) for c in arm.cables} == {
        (2.8e4, 0.5, 1.0, 800.0)
    }
    assert arm.cable_route("m2_c1") == ("j1_prox_h05", "j1_dist_h05", "j2_prox_h05", "j2_dist_h05")
