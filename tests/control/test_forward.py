"""Forward kinematics / statics: the pose from unstretched cable lengths.

Checked by round trips through inverse dynamics, against independent solves
(scipy on the equilibrium written here with numpy, MoorPy's elastic
catenary equations), and against the potential energy's Hessian by finite
differences.
"""

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numerics import central_difference_atol
from scipy.optimize import fsolve, least_squares

import cablekit
from cablekit.control import ForwardStatus, forward_kinematics, inverse_dynamics
from cablekit.errors import ArgumentError, ConfigurationError
from cablekit.kinematics.cables import Catenary
from cablekit.reproduce.cdpr import seed_trajectory


def _rotation(yaw, pitch, roll):
    """Rz(yaw) Ry(pitch) Rx(roll): the Euler chain of the seed platforms."""
    cy, sy, cp, sp, cr, sr = (
        np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch), np.cos(roll), np.sin(roll)
    )  # fmt: skip
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return rz @ ry @ rx


def _body(robot):
    """Anchors, attachment offsets and COM in the platform frame, mass, gravity."""
    geo = robot.platform_geometry(np.zeros(6), jacobian=False)  # identity orientation
    inertia = robot.model.inertias[robot.platform_joint()]
    return geo.anchor, geo.lever[0], np.array(inertia.lever), inertia.mass, robot.gravity


def _inertial_wrench(robot, q, v, a):
    """The extra wrench that makes J^T (w_cables + wrench) = g balance J^T w_cables = rnea."""
    jt = robot.platform_geometry(q).jacobian.transpose(0, 2, 1)
    rhs = robot.generalized_gravity(q) - robot.rnea(q, v, a)
    return np.linalg.solve(jt, rhs[..., None])[..., 0]


# -- 1. round trip ------------------------------------------------------------------


@pytest.mark.parametrize("model", ["straight", "catenary"])
def test_inverse_dynamics_round_trip_on_the_seed_circle(cdpr, model):
    _, q, v, a = seed_trajectory()
    assert len(q) == 629
    ident = inverse_dynamics(cdpr, q, v, a, model, tol=1e-13)
    assert ident.feasible.all()
    fk = forward_kinematics(
        cdpr, ident.unstretched, cable_model=model, wrench=_inertial_wrench(cdpr, q, v, a)
    )
    assert fk.converged.all() and fk.reason == [""] * 629
    assert np.abs(fk.q[:, :3] - q[:, :3]).max() <= 1e-9
    assert np.abs(fk.q[:, 3:] - q[:, 3:]).max() <= 1e-9
    np.testing.assert_allclose(fk.tensions, ident.tensions, rtol=1e-8)
    np.testing.assert_allclose(fk.anchor_tensions, ident.anchor_tensions, rtol=1e-8)
    assert fk.residual.max() <= 1e-10
    if model == "catenary":
        assert fk.asymmetry.max() <= 1e-10


def test_the_weight_wrench_is_pinocchios_generalized_gravity(cogiro):
    from cablekit.control.forward.platform import Platform

    problem = Platform(cogiro)
    q = cogiro.neutral()[None] + np.array([[0.3, -0.2, 0.1, 0.4, -0.3, 0.2]])
    geo = cogiro.platform_geometry(q)
    wg, _ = problem.gravity(q, geo.origin)
    np.testing.assert_allclose(
        geo.jacobian[0].T @ wg[0], -cogiro.generalized_gravity(q[0]), atol=1e-10
    )


# -- 2. elastic straight cables on cogiro8 -------------------------------------------


def test_elastic_fk_on_cogiro8_equals_an_independent_least_squares(cogiro):
    anchors, offsets, com, mass, g = _body(cogiro)
    ea = np.array([c.ea for c in cogiro.cables])
    assert (ea == 1e5).all()
    q_ref = np.array([[0.5, -0.3, 2.2, 0.1, -0.05, 0.08], [-1.0, 0.8, 1.5, -0.2, 0.1, 0.0]])
    L0 = cogiro.cable_lengths(q_ref) * 0.998

    def residual(x, l0):
        R = _rotation(*x[3:])
        lever = offsets @ R.T
        d = anchors - (x[:3] + lever)
        length = np.linalg.norm(d, axis=1)
        t = ea * np.log(length / l0)  # cablekit's elastic law: logarithmic strain
        F = (t / length)[:, None] * d
        weight = np.array([0.0, 0.0, -mass * g])
        force = F.sum(0) + weight
        moment = np.cross(lever, F).sum(0) + np.cross(R @ com, weight)
        return np.r_[force, moment]

    fk = forward_kinematics(cogiro, L0, q0=q_ref[0], cable_model="elastic", warm_start=False)
    assert fk.converged.all(), fk.reason
    for k in range(2):
        ref = least_squares(residual, q_ref[k], args=(L0[k],), xtol=1e-15, ftol=1e-15, gtol=1e-15)
        assert np.abs(residual(ref.x, L0[k])).max() <= 1e-8
        assert np.abs(fk.q[k] - ref.x).max() <= 1e-8
    assert fk.stable.all() and (fk.stiffness > 0).all()


# -- 3. elastic catenary: MoorPy's equations ------------------------------------------


def _moorpy_catenary(span, rise, L0, w, EA):
    """Horizontal and vertical fairlead (upper end) force of an elastic catenary.

    MoorPy's ``catenary`` (Irvine's elastic equations with both ends off the
    seabed), solved here with fsolve: the profile from the lower end B.
    """

    def eqs(x):
        H, V = x  # V: vertical force at the upper end A
        Vb = V - w * L0
        X = H * L0 / EA + H / w * (np.arcsinh(V / H) - np.arcsinh(Vb / H))
        Z = L0 / EA * (V - w * L0 / 2) + H / w * (
            np.sqrt(1 + (V / H) ** 2) - np.sqrt(1 + (Vb / H) ** 2)
        )
        return [X - span, Z - rise]

    chord = np.hypot(span, rise)
    sag = np.sqrt(3 * chord * max(L0 - chord, 1e-6 * L0) / 8)  # a parabola's midspan sag
    H0 = w * span * chord / (8 * sag)
    V0 = w * L0 / 2 + H0 * rise / span
    sol, info, ok, msg = fsolve(eqs, [H0, V0], xtol=1e-14, full_output=True)
    if ok not in (1, 3):  # fsolve stalled far from the root: a bounded solve from its point
        sol = least_squares(eqs, [max(sol[0], H0 / 10), sol[1]], bounds=([1e-9, -np.inf], np.inf),
                            xtol=1e-15, ftol=1e-15, gtol=1e-15, x_scale="jac").x  # fmt: skip
        sol, *_ = fsolve(eqs, sol, xtol=1e-14, full_output=True)
    assert np.abs(eqs(sol)).max() <= 1e-9 * chord, msg
    return sol


def test_elastic_catenary_fk_matches_moorpys_end_forces(cdpr):
    w, EA = 3.7, 2e8
    _, q, v, a = seed_trajectory()
    q = q[::157]
    model = Catenary(w, EA, names=cdpr.cable_names)
    ident = inverse_dynamics(cdpr, q, 0.0, 0.0, model, tol=1e-13)
    fk = forward_kinematics(cdpr, ident.unstretched, cable_model=model)
    assert fk.converged.all(), fk.reason
    anchors, offsets, com, mass, g = _body(cdpr)
    for k in range(len(q)):
        R = _rotation(*fk.q[k, 3:])
        lever = offsets @ R.T
        d = anchors - (fk.q[k, :3] + lever)
        span = np.hypot(d[:, 0], d[:, 1])
        F = np.zeros((6, 3))
        for i in range(6):
            H, V = _moorpy_catenary(span[i], d[i, 2], ident.unstretched[k, i], w, EA)
            Vb = V - w * ident.unstretched[k, i]
            np.testing.assert_allclose(fk.tensions[k, i], np.hypot(H, Vb), rtol=1e-8)
            np.testing.assert_allclose(fk.anchor_tensions[k, i], np.hypot(H, V), rtol=1e-8)
            F[i, :2], F[i, 2] = H * d[i, :2] / span[i], Vb
        # MoorPy's forces hold the platform at the FK pose
        weight = np.array([0.0, 0.0, -mass * g])
        scale = mass * g
        assert np.abs(F.sum(0) + weight).max() <= 1e-8 * scale
        moment = np.cross(lever, F).sum(0) + np.cross(R @ com, weight)
        assert np.abs(moment).max() <= 1e-8 * scale
    np.testing.assert_allclose(fk.q, q, atol=1e-6)  # the ID poses, to the ID's accuracy


# -- 4. two equilibria, stable and unstable --------------------------------------------

_TWO_CABLES = """<robot name="hanger">
  <link name="ground"/>
  <link name="x_l"/><link name="y_l"/><link name="z_l"/><link name="yaw_l"/><link name="pitch_l"/>
  <link name="platform"><inertial><origin xyz="0 0 -0.3"/><mass value="10"/>
    <inertia ixx="0.5" iyy="0.5" izz="0.5" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="x" type="prismatic"><parent link="ground"/><child link="x_l"/>
    <axis xyz="1 0 0"/><limit lower="-10" upper="10" effort="1" velocity="1"/></joint>
  <joint name="y" type="prismatic"><parent link="x_l"/><child link="y_l"/>
    <axis xyz="0 1 0"/><limit lower="-10" upper="10" effort="1" velocity="1"/></joint>
  <joint name="z" type="prismatic"><parent link="y_l"/><child link="z_l"/>
    <axis xyz="0 0 1"/><limit lower="-10" upper="10" effort="1" velocity="1"/></joint>
  <joint name="yaw" type="revolute"><parent link="z_l"/><child link="yaw_l"/><limit lower="-10" upper="10" effort="1" velocity="1"/>
    <axis xyz="0 0 1"/></joint>
  <joint name="pitch" type="revolute"><parent link="yaw_l"/><child link="pitch_l"/><limit lower="-10" upper="10" effort="1" velocity="1"/>
    <axis xyz="0 1 0"/></joint>
  <joint name="roll" type="revolute"><parent link="pitch_l"/><child link="platform"/><limit lower="-10" upper="10" effort="1" velocity="1"/>
    <axis xyz="1 0 0"/></joint>
</robot>"""
_ANCHORS = np.array([[-2.0, 0.0, 3.0], [2.0, 0.0, 3.0]])
_OFFSETS = np.array([[-0.5, 0.0, 0.0], [0.5, 0.0, 0.0]])
_EA, _MASS, _G = 1e4, 10.0, 9.81


def _hanger():
    """A platform on two elastic cables, its COM 0.3 m off the attachment line.

    Hanging (COM below the line) is stable; turned over about that line (COM
    above it) is an equilibrium by symmetry, unstable in roll.
    """
    model = pin.buildModelFromXML(_TWO_CABLES)
    world, body = model.getFrameId("ground"), model.getFrameId("platform")
    cables = []
    for i in range(2):
        for name, parent, frame, xyz in (
            (f"anchor_{i}", 0, world, _ANCHORS[i]),
            (f"attach_{i}", model.frames[body].parentJoint, body, _OFFSETS[i]),
        ):
            model.addFrame(pin.Frame(name, parent, frame, pin.SE3(np.eye(3), xyz),
                                     pin.FrameType.OP_FRAME))  # fmt: skip
        cables.append(cablekit.Cable(f"c{i}", (f"anchor_{i}", f"attach_{i}"), ea=_EA))
    return cablekit.CableRobot(model, cables, gravity=_G, euler_joints=("yaw", "pitch", "roll"))


def _potential(q, L0):
    """Gravity plus the elastic energy of cables with T = EA ln(l / L0) (0 when slack)."""
    R = _rotation(*q[3:])
    length = np.linalg.norm(_ANCHORS - (q[:3] + _OFFSETS @ R.T), axis=1)
    energy = _EA * (length * np.log(length / L0) - length + L0)
    energy = np.where(length > L0, energy, 0.0)
    return _MASS * _G * (q[2] + (R @ np.array([0.0, 0.0, -0.3]))[2]) + energy.sum()


def _hessian(f, x, h=1e-4):
    n = len(x)
    H = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            ei, ej = np.eye(n)[i] * h, np.eye(n)[j] * h
            H[i, j] = (f(x + ei + ej) - f(x + ei - ej) - f(x - ei + ej) + f(x - ei - ej)) / (
                4 * h * h
            )
    return H


def test_multi_start_finds_the_stable_and_the_unstable_equilibrium():
    robot = _hanger()
    L0 = np.full(2, 3.2)
    fk = forward_kinematics(robot, L0, q0=np.zeros(6), cable_model="elastic", n_starts=40)
    assert fk.converged.all() and len(fk.q) >= 2
    # classified by the platform's rotation (Euler angles have several names for one pose:
    # yaw = pitch = pi is roll = pi)
    rotations = []
    data = robot.model.createData()
    for q in fk.q:
        pin.forwardKinematics(robot.model, data, q)
        rotations.append(data.oMi[robot.model.njoints - 1].rotation.copy())
    rotations = np.array(rotations)
    upright = np.abs(rotations - np.eye(3)).max(axis=(1, 2)) < 1e-6
    turned = np.abs(rotations - np.diag([1.0, -1.0, -1.0])).max(axis=(1, 2)) < 1e-6  # about x
    assert upright.any() and turned.any()
    for k in range(len(fk.q)):
        H = _hessian(lambda x: _potential(x, L0), fk.q[k])
        lowest = np.linalg.eigvalsh(0.5 * (H + H.T))[0]
        assert (lowest > 0) == fk.stable[k]
        np.testing.assert_allclose(fk.stiffness[k, 0], lowest, rtol=1e-3, atol=1e-3)
    assert fk.stable[upright].all() and not fk.stable[turned].any()
    assert list(fk.residual) == sorted(fk.residual)


# -- 5. bad input ----------------------------------------------------------------------


def test_bad_samples_never_fail_the_batch(cdpr):
    _, q, v, a = seed_trajectory()
    q = q[:4]
    L0 = inverse_dynamics(cdpr, q, 0.0, 0.0).unstretched
    bad = L0.copy()
    bad[1, 2] = np.nan
    bad[2, 4] *= 0.5  # no pose has this length
    fk = forward_kinematics(cdpr, bad, warm_start=False)
    assert list(fk.converged) == [True, False, False, True]
    assert "'c3'" in fk.reason[1] and "nan" in fk.reason[1]
    assert "'c5'" in fk.reason[2] and "no pose has these lengths" in fk.reason[2]
    assert np.isnan(fk.tensions[1:3]).all() and not np.isnan(fk.tensions[[0, 3]]).any()
    alone = forward_kinematics(cdpr, L0[[0, 3]], warm_start=False)
    np.testing.assert_allclose(fk.q[[0, 3]], alone.q, rtol=0, atol=1e-12)
    # an inextensible catenary shorter than its chord at every pose nearby
    cat = forward_kinematics(cdpr, bad[2:3], cable_model="catenary")
    assert not cat.converged[0] and "cable '" in cat.reason[0]


def test_no_convergence_is_reported_with_the_cable(cogiro):
    L0 = cogiro.cable_lengths(cogiro.neutral()) * 0.998
    fk = forward_kinematics(cogiro, L0, q0=cogiro.neutral() + 0.3, cable_model="elastic",
                            max_iterations=1)  # fmt: skip
    assert not fk.converged[0] and "cable '" in fk.reason[0] and "N" in fk.reason[0]
    assert np.isnan(fk.tensions).all()


def test_wrong_input_raises_cablekit_errors(cdpr):
    arm = cablekit.load_robot("arm8")
    with pytest.raises(ConfigurationError, match="arm8: forward_kinematics solves platform"):
        forward_kinematics(arm, np.ones(arm.num_cables), cable_model="elastic")
    with pytest.raises(ConfigurationError, match=r"shape \(6,\) or \(n, 6\)"):
        forward_kinematics(cdpr, np.ones(5))
    with pytest.raises(ConfigurationError, match="ea = inf"):
        forward_kinematics(cdpr, np.ones(6), cable_model="elastic")
    with pytest.raises(ConfigurationError, match="wrench has a non-finite"):
        forward_kinematics(cdpr, np.full(6, 200.0), wrench=[0, 0, np.nan, 0, 0, 0])
    with pytest.raises(ConfigurationError, match="non-finite"):
        forward_kinematics(cdpr, np.full(6, 200.0), q0=np.full(6, np.nan))
    with pytest.raises(ConfigurationError, match="n_starts = 3 solves one pose"):
        forward_kinematics(cdpr, np.full((2, 6), 200.0), n_starts=3)
    with pytest.raises(ArgumentError, match="tol"):
        forward_kinematics(cdpr, np.full(6, 200.0), tol=-1.0)
    with pytest.raises(cablekit.errors.CableModelError, match="did you mean 'catenary'"):
        forward_kinematics(cdpr, np.full(6, 200.0), cable_model="catenery")


@given(st.floats(-2.0, 2.0), st.floats(-2.0, 2.0), st.floats(-0.1, 0.1))
def test_straight_fk_inverts_the_cable_lengths(x, y, yaw):
    robot = cablekit.load_robot("cdpr6")
    q = robot.neutral() + np.array([x, y, 0.0, yaw, 0.0, 0.0])
    fk = forward_kinematics(robot, robot.cable_lengths(q))
    assert fk.converged[0]
    assert np.abs(fk.q[0] - q).max() <= 1e-9
    W = robot.wrench_matrix(q)
    np.testing.assert_allclose(W @ fk.tensions[0], [0, 0, 1200 * 9.8, 0, 0, 0], atol=1e-6)


# -- 6. the joint (pose, chord tension) Newton of catenaries: derivatives ------------


@pytest.mark.parametrize("ea", [np.inf, 2e8])
def test_chord_tension_derivatives_match_finite_differences(cdpr, ea):
    from cablekit.control.forward.solve import solver_for

    problem = solver_for(cdpr, Catenary(3.7, ea, names=cdpr.cable_names))
    rng = np.random.default_rng(3)
    _, q, _, _ = seed_trajectory()
    q = q[::200] + rng.uniform(-1.0, 1.0, (len(q[::200]), 6)) * [0.3, 0.3, 0.3, 0.01, 0.01, 0.01]
    ident = inverse_dynamics(cdpr, q, 0.0, 0.0, "catenary")
    assert ident.feasible.all()
    p = ident.parameters * rng.uniform(0.8, 1.2, (1, 6))
    L0 = cdpr.cable_lengths(q) * 1.001
    w_ext = rng.normal(0.0, 100.0, (len(q), 6))
    ev = problem.evaluate(q, p, L0, w_ext)
    assert ev.valid.all()
    # Rounding scales (tests/numerics.py): a wrench sums m cable forces, each a
    # tension times (1 + a lever bounded by the attachment coordinates); a
    # length gap is a difference of cable lengths. The relative tolerance
    # covers the truncation, (h / 1 m)^2 / 6 < 1e-12 of the derivative.
    m = ev.tensions.shape[1]
    wrench_scale = m * np.abs(ev.tensions).max() * (1.0 + np.abs(ev.attach).max())
    wrench_scale += np.abs(w_ext).max()
    length_scale = max(np.abs(ev.lengths).max(), np.abs(L0).max())
    # d wrench / d p and d U / d p, cable by cable (relative step)
    for i in range(6):
        h = 1e-6 * p[:, i]
        up, down = p.copy(), p.copy()
        up[:, i] += h
        down[:, i] -= h
        a = problem.evaluate(q, up, L0, w_ext)
        b = problem.evaluate(q, down, L0, w_ext)
        np.testing.assert_allclose(ev.B[:, :, i], (a.Rw - b.Rw) / (2 * h[:, None]), rtol=1e-6,
                                   atol=central_difference_atol(wrench_scale, h.min()))  # fmt: skip
        np.testing.assert_allclose(ev.D[:, i], (a.gap - b.gap)[:, i] / (2 * h), rtol=1e-6,
                                   atol=central_difference_atol(length_scale, h.min()))  # fmt: skip
    # d wrench / d q at fixed p = (S + B C / D) J, d U / d q = C J
    A = ev.S + ev.B @ (ev.C / ev.D[..., None])
    h = 1e-6
    for j in range(6):
        dq = np.zeros(6)
        dq[j] = h
        a = problem.evaluate(q + dq, p, L0, w_ext)
        b = problem.evaluate(q - dq, p, L0, w_ext)
        fd = (a.Rw - b.Rw) / (2 * h)
        exact = np.einsum("nkl,nl->nk", A, ev.J[:, :, j])
        np.testing.assert_allclose(exact, fd, rtol=1e-6,
                                   atol=central_difference_atol(wrench_scale, h))  # fmt: skip
        fd_gap = (a.gap - b.gap) / (2 * h)
        np.testing.assert_allclose(np.einsum("nml,nl->nm", ev.C, ev.J[:, :, j]), fd_gap,
                                   rtol=1e-6, atol=central_difference_atol(length_scale, h))  # fmt: skip


@pytest.mark.parametrize("ea", [np.inf, 2e8])
def test_the_reduced_tangent_is_the_held_cables_stiffness(cdpr, ea):
    """At the chord tensions that hold the lengths, S is held_wrench's twist derivative."""
    from cablekit.control.cable_forces import held_wrench
    from cablekit.control.forward.solve import solver_for

    model = Catenary(3.7, ea, names=cdpr.cable_names)
    problem = solver_for(cdpr, model)
    _, q, _, _ = seed_trajectory()
    q = q[::150]
    L0 = inverse_dynamics(cdpr, q, 0.0, 0.0, model).unstretched * 1.0001
    hw = held_wrench(cdpr, model, q, L0)
    assert hw.state.valid.all()
    d = hw.geometry.anchor - hw.geometry.attach
    span = np.hypot(d[..., 0], d[..., 1])
    p = np.hypot(hw.state.force[..., 0], hw.state.force[..., 1]) * np.linalg.norm(d, axis=2) / span
    ev = problem.evaluate(q, p, L0, np.zeros((len(q), 6)))
    assert np.abs(ev.gap).max() <= 1e-9
    _, dg = problem.platform.gravity(q, hw.geometry.origin)
    held = hw.dwrench + dg
    np.testing.assert_allclose(ev.S, held, rtol=0, atol=1e-6 * np.abs(held).max())
    wg, _ = problem.platform.gravity(q, hw.geometry.origin)
    np.testing.assert_allclose(ev.Rw, hw.wrench + wg, rtol=0, atol=1e-7 * np.abs(hw.wrench).max())


def test_catenary_warm_start_equals_each_sample_alone(cdpr):
    """The trajectory solve (interpolated starts) and each sample on its own agree."""
    _, q, v, a = seed_trajectory()
    q, v, a = q[:40], v[:40], a[:40]
    ident = inverse_dynamics(cdpr, q, v, a, "catenary", tol=1e-13)
    w = _inertial_wrench(cdpr, q, v, a)
    warm = forward_kinematics(cdpr, ident.unstretched, cable_model="catenary", wrench=w)
    cold = forward_kinematics(cdpr, ident.unstretched, cable_model="catenary", wrench=w,
                              warm_start=False)  # fmt: skip
    assert warm.converged.all() and cold.converged.all()
    assert np.median(warm.iterations) <= 2 < np.median(cold.iterations)
    np.testing.assert_allclose(warm.q, cold.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(warm.tensions, cold.tensions, rtol=1e-8)
    np.testing.assert_allclose(warm.stiffness, cold.stiffness, rtol=1e-6)
    assert (warm.stable == cold.stable).all()


# -- 7. status: one code per reason class ---------------------------------------------


def _names(fk):
    return [ForwardStatus(int(s)).name for s in fk.status]


def _consistent(fk):
    """Status 0/1 exactly where converged (1: unstable), a reason exactly where not."""
    assert fk.status.dtype == np.int8 and fk.status.shape == fk.converged.shape
    ok = np.isin(fk.status, [ForwardStatus.CONVERGED, ForwardStatus.UNSTABLE])
    assert (ok == fk.converged).all()
    assert ((fk.status == ForwardStatus.CONVERGED) == (fk.converged & fk.stable)).all()
    assert [fk.reason(k) == "" for k in range(len(fk.q))] == list(fk.converged)
    assert [fk.reason(k) for k in range(len(fk.q))] == list(fk.reason)


def test_status_names_the_reason_class_of_each_bad_sample(cdpr):
    _, q, v, a = seed_trajectory()
    L0 = inverse_dynamics(cdpr, q[:4], 0.0, 0.0).unstretched
    bad = L0.copy()
    bad[1, 2] = np.nan
    bad[2, 4] *= 0.5  # no pose has this length
    fk = forward_kinematics(cdpr, bad, warm_start=False)
    _consistent(fk)
    assert _names(fk) == ["CONVERGED", "INVALID_LENGTH", "NOT_CONVERGED", "CONVERGED"]
    assert "is not valid" in fk.reason(1) and "no pose has these lengths" in fk.reason(2)
    cat = forward_kinematics(cdpr, bad[1:3], cable_model="catenary")
    _consistent(cat)
    assert _names(cat) == ["INVALID_LENGTH", "NOT_CONVERGED"]


def test_status_of_a_solve_that_runs_out_of_iterations(cogiro):
    L0 = cogiro.cable_lengths(cogiro.neutral()) * 0.998
    fk = forward_kinematics(cogiro, L0, q0=cogiro.neutral() + 0.3, cable_model="elastic",
                            max_iterations=1)  # fmt: skip
    _consistent(fk)
    assert _names(fk) == ["NOT_CONVERGED"] and "after 1 Newton iterations" in fk.reason(0)


def test_status_tells_the_stable_equilibrium_from_the_unstable_one():
    fk = forward_kinematics(_hanger(), np.full(2, 3.2), q0=np.zeros(6), cable_model="elastic",
                            n_starts=40)  # fmt: skip
    _consistent(fk)
    assert {"CONVERGED", "UNSTABLE"} == set(_names(fk))


def test_a_cable_slack_at_the_equilibrium_has_status_slack():
    fk = forward_kinematics(_hanger(), np.array([3.2, 6.0]), q0=np.zeros(6), cable_model="elastic")
    _consistent(fk)
    assert _names(fk) == ["SLACK"] and "'c1' is slack at the equilibrium" in fk.reason(0)


def test_straight_cables_that_would_push_have_status_slack(cdpr):
    rng = np.random.default_rng(0)
    q = cdpr.neutral() + rng.uniform(-1, 1, (40, 6)) * [3, 3, 2, 0.6, 0.6, 0.6]
    fk = forward_kinematics(cdpr, cdpr.cable_lengths(q), q0=q, warm_start=False)
    _consistent(fk)
    slack = fk.status == ForwardStatus.SLACK
    assert slack.any() and (fk.converged | slack).all()
    assert all("(it would push)" in fk.reason(k) for k in np.flatnonzero(slack))


def test_the_seed_poses_are_unstable_catenary_equilibria(cdpr):
    lengths = inverse_dynamics(cdpr, cdpr.neutral(), 0, 0, "catenary").unstretched
    fk = forward_kinematics(cdpr, lengths, cable_model="catenary")
    _consistent(fk)
    assert _names(fk) == ["UNSTABLE"] and fk.converged[0] and fk.reason(0) == ""


def test_a_new_force_law_on_straight_cables_is_not_solved_as_rigid_geometry():
    """A Straight subclass with its own ``scaled`` is not ``rigid``: no silent straight answer."""
    from cablekit.errors import CableModelError
    from cablekit.kinematics.cables import Straight

    class Lossy(Straight):
        name = "lossy-fk"

        def scaled(self, unit, tension):
            state = super().scaled(unit, tension)
            return state._replace(anchor_tension=1.02 * state.tension)

    robot = cablekit.load_robot("cogiro8")
    lengths = robot.cable_lengths(robot.neutral())
    with pytest.raises(CableModelError, match="'lossy-fk' is not a cable model with a force law"):
        forward_kinematics(robot, lengths, cable_model=Lossy())
