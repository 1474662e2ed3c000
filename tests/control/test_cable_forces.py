"""The two cable-force forms agree where both apply (a platform is also a routed robot)."""

import numpy as np

import cablekit
from cablekit.control.cable_forces import PlatformCables, RoutedCables, cable_forces
from cablekit.kinematics.cables import Catenary


def test_platform_and_routed_forms_give_the_same_generalized_forces():
    robot = cablekit.load_robot("cdpr6")
    rng = np.random.default_rng(12)
    q = np.tile(robot.neutral(), (7, 1))
    q[:, :3] += rng.normal(0, 10, (7, 3))
    q[:, 3:] += rng.normal(0, 0.2, (7, 3))
    plat, routed = PlatformCables.of(robot, q), RoutedCables.of(robot, q)
    assert isinstance(cable_forces(robot, q), PlatformCables)
    model = Catenary.from_cables(robot.cables)
    p = rng.uniform(5e3, 3e4, (7, 6))
    state = model.state(plat.anchor, plat.attach, p)
    scale = np.abs(plat.generalized(state)).max()
    np.testing.assert_allclose(
        routed.generalized(state), plat.generalized(state), atol=1e-11 * scale
    )
    np.testing.assert_allclose(routed.matrix(state), plat.matrix(state), atol=1e-11 * scale)
    # the platform wrench of straight unit tensions is the wrench matrix
    W = robot.wrench_matrix(q)
    unit = model.state(plat.anchor, plat.attach, p)._replace(
        force=(plat.anchor - plat.attach)
        / np.linalg.norm(plat.anchor - plat.attach, axis=-1, keepdims=True)
    )
    np.testing.assert_allclose(plat.platform_wrench(unit), W.sum(axis=2), atol=1e-12)
    assert np.isnan(routed.platform_wrench(state)).all()


def test_cross_matrices_are_the_cross_product():
    from cablekit.control.cable_forces import cross_matrices

    rng = np.random.default_rng(4)
    a, b = rng.normal(size=(2, 5, 7, 3))
    np.testing.assert_array_equal(cross_matrices(a)[..., 0, 0], 0.0)
    np.testing.assert_allclose(
        (cross_matrices(a) @ b[..., None])[..., 0], np.cross(a, b), rtol=1e-14, atol=1e-14
    )
