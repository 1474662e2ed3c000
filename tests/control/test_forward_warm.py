"""Forward kinematics along a trajectory: the warm starts between the solved samples.

Samples 0, s, 2s, ... (s = ``WARM_STRIDE``) are solved from their own
starts, the others from the Lagrange interpolation of those solutions. These
tests check that the interpolated starts are inside Newton's quadratic range
(at most one iteration), that they live on the configuration manifold (a quaternion
platform), that a sample that cannot be solved only narrows the
interpolation around it, and that every answer is the one of the sample
solved alone.
"""

import numpy as np
import pinocchio as pin
import pytest

import cablekit
from cablekit.control import forward_kinematics, inverse_dynamics
from cablekit.control.forward import WARM_STRIDE
from cablekit.reproduce.cdpr import seed_trajectory


def _inertial_wrench(robot, q, v, a):
    """The extra wrench that makes J^T (w_cables + wrench) = g balance J^T w_cables = rnea."""
    jt = robot.platform_geometry(q).jacobian.transpose(0, 2, 1)
    rhs = robot.generalized_gravity(q) - robot.rnea(q, v, a)
    return np.linalg.solve(jt, rhs[..., None])[..., 0]


def _between(n):
    """The samples that start from the interpolation (not 0, s, 2s, ..., n - 1)."""
    k = np.arange(n)
    return (k % WARM_STRIDE != 0) & (k != n - 1)


def _assert_same(warm, cold, rows):
    assert warm.converged[rows].all() and cold.converged[rows].all()
    np.testing.assert_allclose(warm.q[rows], cold.q[rows], rtol=0, atol=1e-9)
    np.testing.assert_allclose(warm.tensions[rows], cold.tensions[rows], rtol=1e-8)
    np.testing.assert_allclose(warm.stiffness[rows], cold.stiffness[rows], rtol=1e-6)


@pytest.mark.parametrize("model", ["straight", "catenary"])
def test_samples_between_the_solved_ones_take_one_newton_iteration(cdpr, model):
    _, q, v, a = seed_trajectory()
    ident = inverse_dynamics(cdpr, q, v, a, model, tol=1e-13)
    w = _inertial_wrench(cdpr, q, v, a)
    warm = forward_kinematics(cdpr, ident.unstretched, q0=q[0], cable_model=model, wrench=w)
    assert warm.converged.all()
    assert (warm.iterations[_between(len(q))] <= 1).all(), np.bincount(warm.iterations)
    if model == "catenary":
        cold = forward_kinematics(cdpr, ident.unstretched, q0=q[0], cable_model=model, wrench=w,
                                  warm_start=False)  # fmt: skip
        _assert_same(warm, cold, np.ones(len(q), dtype=bool))


def test_a_sample_that_cannot_be_solved_narrows_the_interpolation_around_it(cdpr):
    _, q, v, a = seed_trajectory()
    q, v, a = q[:120], v[:120], a[:120]
    ident = inverse_dynamics(cdpr, q, v, a, "catenary", tol=1e-13)
    L0 = ident.unstretched.copy()
    bad = 3 * WARM_STRIDE  # one of the samples solved from its own start
    L0[bad, 1] = np.nan
    w = _inertial_wrench(cdpr, q, v, a)
    warm = forward_kinematics(cdpr, L0, q0=q[0], cable_model="catenary", wrench=w)
    cold = forward_kinematics(cdpr, L0, q0=q[0], cable_model="catenary", wrench=w,
                              warm_start=False)  # fmt: skip
    assert not warm.converged[bad] and "'c2'" in warm.reason[bad] and "nan" in warm.reason[bad]
    good = np.arange(len(q)) != bad
    _assert_same(warm, cold, good)
    # far from the failed sample the full interpolation still holds
    far = _between(len(q)) & (np.abs(np.arange(len(q)) - bad) > 4 * WARM_STRIDE)
    assert far.any() and (warm.iterations[far] <= 1).all()


def _floating_twin(robot):
    """cdpr6's platform, cables and anchors on a free-flyer joint (a unit quaternion in q)."""
    geo = robot.platform_geometry(np.zeros(6), jacobian=False)
    inertia = robot.model.inertias[robot.platform_joint()]
    com = " ".join(str(x) for x in inertia.lever)
    urdf = f"""<robot name="floating_cdpr"><link name="body"><inertial>
      <origin xyz="{com}"/><mass value="{inertia.mass}"/>
      <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link></robot>"""
    model = pin.buildModelFromXML(urdf, pin.JointModelFreeFlyer())
    body = model.getFrameId("body")
    cables = []
    for i, cable in enumerate(robot.cables):
        for name, joint, frame, xyz in (
            (f"anchor_{i}", 0, 0, geo.anchor[i]),
            (f"attach_{i}", 1, body, geo.lever[0, i]),
        ):
            model.addFrame(pin.Frame(name, joint, frame, pin.SE3(np.eye(3), xyz),
                                     pin.FrameType.OP_FRAME))  # fmt: skip
        cables.append(cablekit.Cable(
            cable.name, (f"anchor_{i}", f"attach_{i}"), unit_weight=cable.unit_weight,
            ea=cable.ea, tension_min=cable.tension_min, tension_max=cable.tension_max,
        ))  # fmt: skip
    return cablekit.CableRobot(model, cables, gravity=robot.gravity)


def test_a_quaternion_platform_interpolates_on_the_manifold(cdpr):
    twin = _floating_twin(cdpr)
    assert (twin.nq, twin.nv) == (7, 6)
    _, q, _, _ = seed_trajectory()
    q = q[:100]
    qs = np.empty((len(q), 7))
    data = cdpr.model.createData()
    for k, qk in enumerate(q):
        pin.forwardKinematics(cdpr.model, data, qk)
        qs[k] = pin.SE3ToXYZQUAT(data.oMi[cdpr.platform_joint()])
    ident = inverse_dynamics(twin, qs, 0.0, 0.0, "catenary", tol=1e-13)
    assert ident.feasible.all()
    warm = forward_kinematics(twin, ident.unstretched, q0=qs[0], cable_model="catenary")
    cold = forward_kinematics(twin, ident.unstretched, q0=qs[0], cable_model="catenary",
                              warm_start=False)  # fmt: skip
    _assert_same(warm, cold, np.ones(len(q), dtype=bool))
    np.testing.assert_allclose(np.linalg.norm(warm.q[:, 3:], axis=1), 1.0, rtol=0, atol=1e-14)
    assert (warm.iterations[_between(len(q))] <= 1).all(), np.bincount(warm.iterations)
