"""Workspace conditions: every verdict against an LP, every margin against vertex enumeration.

The LP (scipy ``linprog``, HiGHS) and the convex hull of the zonotope's 2^m
vertices (scipy ``ConvexHull``, Qhull) are written here, independent of the
facet computation in :mod:`cablekit.control.workspace`. The suite checks
1000 random poses per robot (each LP ~1 ms); ``benchmarks/bench_workspace.py``
checks 10 000.
"""

import itertools

import numpy as np
import pytest
from scipy.optimize import linprog
from scipy.spatial import ConvexHull

import cablekit
from cablekit.control import inverse_dynamics, workspace
from cablekit.control.workspace import Status, WrenchSet

#: Random poses per robot whose verdicts are checked with one LP per required wrench.
LP_POSES = 1000
#: cogiro8 poses whose margin is checked by a 6-D convex hull (60 ms each; the benchmark: 200).
HULL_POSES = 60
#: Pose boxes (x, y, z [m]; roll, pitch, yaw deviations [rad]) where the verdicts are mixed.
REGIONS = {
    "cogiro8": ((-7.0, -5.0, 0.5), (7.0, 5.0, 5.0), 0.2),
    "cdpr6": ((-150.0, -150.0, 50.0), (150.0, 150.0, 200.0), 0.1),
}


def random_poses(robot, n, seed):
    lo, hi, tilt = REGIONS[robot.name]
    rng = np.random.default_rng(seed)
    q = np.tile(robot.neutral(), (n, 1))
    q[:, :3] = rng.uniform(lo, hi, (n, 3))
    q[:, 3:] += rng.uniform(-tilt, tilt, (n, 3))
    return q


def planar_robot(unit_weight=0.0):
    """A 3-DOF planar platform in the vertical x-z plane (x, z, theta about y), four cables.

    Anchors at the corners of a 4 m square frame; gravity (-z) in the plane.
    """
    anchors = [(-2, -2), (2, -2), (2, 2), (-2, 2)]
    attach = [(-0.3, -0.2), (0.3, -0.2), (0.3, 0.2), (-0.3, 0.2)]
    links = "".join(f'<link name="a{i}"/><link name="b{i}"/>' for i in range(4))
    joints = "".join(
        f'<joint name="fa{i}" type="fixed"><parent link="world"/><child link="a{i}"/>'
        f'<origin xyz="{x} 0 {y}"/></joint>'
        f'<joint name="fb{i}" type="fixed"><parent link="plate"/><child link="b{i}"/>'
        f'<origin xyz="{u} 0 {v}"/></joint>'
        for i, ((x, y), (u, v)) in enumerate(zip(anchors, attach))
    )
    inertia = '<inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/>'
    urdf = f"""<robot name="planar4">
      <link name="world"/><link name="sx"/><link name="sz"/>
      <link name="plate"><inertial><mass value="2.0"/><origin xyz="0 0 0"/>{inertia}
      </inertial></link>{links}
      <joint name="x" type="prismatic"><parent link="world"/><child link="sx"/>
        <axis xyz="1 0 0"/><limit lower="-2" upper="2" effort="1e9" velocity="10"/></joint>
      <joint name="z" type="prismatic"><parent link="sx"/><child link="sz"/>
        <axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="1e9" velocity="10"/></joint>
      <joint name="theta" type="revolute"><parent link="sz"/><child link="plate"/>
        <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1e9" velocity="10"/></joint>
      {joints}
    </robot>"""
    cables = [
        cablekit.Cable(
            f"c{i}",
            (f"a{i}", f"b{i}"),
            unit_weight=unit_weight,
            ea=float("inf"),
            tension_min=5.0,
            tension_max=100.0,
        )  # fmt: skip
        for i in range(4)
    ]
    return cablekit.load_robot(urdf, cables, gravity=9.81)


def required_cable_wrenches(robot, q, wrenches):
    """The wrenches the cables must produce, in the robot's wrench space, written here."""
    geo = robot.platform_geometry(q)
    J = geo.jacobian  # (n, 6, nv)
    g = robot.generalized_gravity(q)
    W = robot.wrench_matrix(q)
    if robot.nv == 6:
        wg = np.linalg.solve(J.transpose(0, 2, 1), g[..., None])[..., 0]
        need = wg[:, :, None] - wrenches.T[None]
        return W, need
    A = J.transpose(0, 2, 1) @ W
    need = g[:, :, None] - J.transpose(0, 2, 1) @ wrenches.T[None]
    return A, need


def lp_feasible(A, need, lo, hi):
    """True if every column of ``need`` is A t for some lo <= t <= hi (one LP each)."""
    for c in need.T:
        lp = linprog(np.zeros(A.shape[1]), A_eq=A, b_eq=c, bounds=list(zip(lo, hi)))
        if lp.status != 0:
            return False
    return True


def lp_closure(W):
    """True if W t = 0 for some t >= 1 (positive spanning) and W has full row rank."""
    if np.linalg.matrix_rank(W) < W.shape[0]:
        return False
    lp = linprog(np.zeros(W.shape[1]), A_eq=W, b_eq=np.zeros(W.shape[0]), bounds=(1.0, None))
    return lp.status == 0


def hull_margin(A, need, lo, hi):
    """Margin by vertex enumeration: the convex hull of the 2^m vertices A t, t in {lo, hi}^m."""
    corners = np.array(list(itertools.product(*zip(lo, hi))))
    hull = ConvexHull(corners @ A.T)
    normals, offsets = hull.equations[:, :-1], hull.equations[:, -1]  # n . x + offset <= 0
    return float(np.min(-offsets - (normals @ need).max(axis=1)))


# -- verdicts against an LP per pose -----------------------------------------------------


@pytest.mark.parametrize("name", ["cogiro8", "cdpr6"])
def test_every_feasible_verdict_equals_an_lp_per_pose(name):
    robot = cablekit.load_robot(name)
    q = random_poses(robot, LP_POSES, seed=1)
    required = WrenchSet.box([-20, -20, 0, 0, 0, 0], [20, 20, 0, 0, 0, 0])
    if name == "cdpr6":
        required = WrenchSet.points([[0, 0, 0, 0, 0, 0], [500, 0, -300, 0, 0, 0]])
    res = workspace.evaluate(robot, q, required=required)
    W, need = required_cable_wrenches(robot, q, required.vertices)
    lo, hi = robot.tension_bounds
    reference = np.array([lp_feasible(W[k], need[k], lo, hi) for k in range(len(q))])
    assert 0.1 < reference.mean() < 0.9  # both verdicts well represented
    np.testing.assert_array_equal(res.feasible, reference)
    assert (res.margin[res.feasible] >= 0).all() and (res.margin[~res.feasible] < 0).all()
    assert (res.limiting_cable >= 0).all()


@pytest.mark.parametrize("name", ["cogiro8", "cdpr6"])
def test_every_closure_verdict_equals_an_lp_per_pose(name):
    robot = cablekit.load_robot(name)
    q = random_poses(robot, LP_POSES // 2, seed=2)
    q[: len(q) // 4, 2] += 3.0 if name == "cogiro8" else 60.0  # some poses above the anchors
    res = workspace.evaluate(robot, q, condition="closure")
    W = robot.wrench_matrix(q)
    reference = np.array([lp_closure(w) for w in W])
    np.testing.assert_array_equal(res.feasible, reference)
    assert not reference.all()


def test_closure_of_the_planar_robot_inside_its_frame():
    robot = planar_robot()
    q = np.random.default_rng(3).uniform([-1.5, -1.5, -0.5], [1.5, 1.5, 0.5], (200, 3))
    res = workspace.evaluate(robot, q, condition="closure")
    A, _ = required_cable_wrenches(robot, q, np.zeros((1, 6)))
    reference = np.array([lp_closure(a) for a in A])
    np.testing.assert_array_equal(res.feasible, reference)
    assert 0.1 < reference.mean() < 0.9


# -- margins against vertex enumeration of the zonotope -----------------------------------


def test_planar_margin_equals_vertex_enumeration():
    robot = planar_robot()
    q = np.random.default_rng(4).uniform([-1.5, -1.5, -0.6], [1.5, 1.5, 0.6], (300, 3))
    required = WrenchSet.box([-15, 0, -10, 0, -1, 0], [15, 0, 10, 0, 1, 0])  # fx, fz, my
    res = workspace.evaluate(robot, q, required=required)
    A, need = required_cable_wrenches(robot, q, required.vertices)
    lo, hi = robot.tension_bounds
    reference = np.array([hull_margin(A[k], need[k], lo, hi) for k in range(len(q))])
    scale = hi.max()
    np.testing.assert_allclose(res.margin, reference, rtol=1e-6, atol=1e-6 * scale)
    assert (reference > 0).any() and (reference < 0).any()
    np.testing.assert_array_equal(res.feasible, reference >= 0)


def test_cogiro8_margin_equals_vertex_enumeration():
    robot = cablekit.load_robot("cogiro8")
    q = random_poses(robot, HULL_POSES, seed=5)
    required = WrenchSet.box([-30, 0, -30, 0, 0, 0], [30, 0, 30, 0, 0, 0])
    res = workspace.evaluate(robot, q, required=required)
    W, need = required_cable_wrenches(robot, q, required.vertices)
    lo, hi = robot.tension_bounds
    reference = np.array([hull_margin(W[k], need[k], lo, hi) for k in range(len(q))])
    np.testing.assert_allclose(res.margin, reference, rtol=1e-6, atol=1e-6 * hi.max())
    assert (reference > 0).any() and (reference < 0).any()


# -- per-sample independence and bad samples -----------------------------------------------


def test_a_bad_sample_never_fails_a_batch_and_answers_do_not_depend_on_the_batch():
    robot = cablekit.load_robot("cogiro8")
    q = random_poses(robot, 50, seed=6)
    whole = workspace.evaluate(robot, q)
    q_bad = q.copy()
    q_bad[7, 1] = np.nan
    q_bad[9, 4] = np.pi / 2  # gimbal lock of the Euler pitch
    bad = workspace.evaluate(robot, q_bad)
    assert bad.status[7] == Status.INVALID_POSE and bad.status[9] == Status.INVALID_POSE
    assert not bad.feasible[7] and np.isnan(bad.margin[7]) and bad.limiting_cable[7] == -1
    assert "NaN" in bad.reason(7)
    keep = np.setdiff1d(np.arange(50), [7, 9])
    np.testing.assert_array_equal(bad.margin[keep], whole.margin[keep])
    for k in (0, 13, 49):
        one = workspace.evaluate(robot, q[k])
        assert one.margin[0] == whole.margin[k] and one.feasible[0] == whole.feasible[k]
    outside = np.flatnonzero(whole.status == Status.OUTSIDE)
    assert "capacity margin" in whole.reason(int(outside[0]))


def test_blocks_do_not_change_answers(monkeypatch):
    robot = cablekit.load_robot("cogiro8")
    q = random_poses(robot, 300, seed=7)
    whole = workspace.evaluate(robot, q)
    monkeypatch.setattr(workspace, "BLOCK", 7)
    np.testing.assert_array_equal(workspace.evaluate(robot, q).margin, whole.margin)


def test_bad_arguments_say_what_is_valid(arm):
    robot = planar_robot()
    with pytest.raises(cablekit.ConfigurationError, match="shape"):
        workspace.evaluate(robot, np.zeros((3, 4)))
    with pytest.raises(cablekit.ConfigurationError, match="platform"):
        workspace.evaluate(arm, arm.neutral())
    with pytest.raises(cablekit.ConfigurationError, match="lower <= upper"):
        WrenchSet.box([1, 0, 0, 0, 0, 0], 0)
    with pytest.raises(cablekit.ConfigurationError, match=r"\(k, 6\)"):
        WrenchSet.points([1, 2, 3])
    with pytest.raises(ValueError, match="'hover'"):
        workspace.evaluate(robot, np.zeros(3), condition="hover")
    with pytest.raises(cablekit.ConfigurationError, match="valid: straight, catenary"):
        workspace.evaluate(robot, np.zeros(3), cable_model="elastic")
    with pytest.raises(cablekit.TensionBoundsError, match="valid: 0 <= t_min <= t_max"):
        workspace.evaluate(robot, np.zeros(3), tension_bounds=(10.0, 1.0))


# -- the inertial wrench of a motion box -----------------------------------------------------


def test_acceleration_box_is_the_mass_matrix_at_its_vertices():
    robot = planar_robot()
    q = np.random.default_rng(8).uniform([-1, -1, -0.3], [1, 1, 0.3], (40, 3))
    a_lo, a_hi = np.array([-2.0, -1.0, -3.0]), np.array([2.0, 1.0, 3.0])
    res = workspace.evaluate(robot, q, acceleration=(a_lo, a_hi))
    A, need = required_cable_wrenches(robot, q, np.zeros((1, 6)))  # gravity alone
    lo, hi = robot.tension_bounds
    M = robot.mass_matrix(q)
    corners = np.array(list(itertools.product(*zip(a_lo, a_hi))))
    reference = [hull_margin(A[k], need[k] + M[k] @ corners.T, lo, hi) for k in range(len(q))]
    np.testing.assert_allclose(res.margin, reference, rtol=1e-6, atol=1e-4)
    assert (res.margin < workspace.evaluate(robot, q).margin).all()


# -- catenary cables: the linearisation at the inverse-dynamics solution ------------------


def test_catenary_is_exact_at_the_inverse_dynamics_solution():
    # square robot: the gravity solution is unique, so the verdict is the ID's
    robot = cablekit.load_robot("cdpr6")
    q = random_poses(robot, 150, seed=9)
    res = workspace.evaluate(robot, q, cable_model="catenary")
    zero = np.zeros((len(q), 6))
    sol = inverse_dynamics(robot, q, zero, zero, "catenary")
    np.testing.assert_array_equal(res.feasible, sol.feasible)
    assert 0 < res.feasible.sum() < len(q)
    assert (res.margin[res.feasible] >= 0).all()
    # where the inverse dynamics finds no tensions the pose is outside, with that status
    assert (res.status[~np.isfinite(sol.parameters).all(axis=1)] == Status.NO_TENSIONS).all()


def test_catenary_of_light_cables_is_the_straight_workspace():
    q = np.random.default_rng(10).uniform([-1.5, -1.5, -0.5], [1.5, 1.5, 0.5], (60, 3))
    required = WrenchSet.box([-15, 0, -10, 0, -1, 0], [15, 0, 10, 0, 1, 0])
    straight = workspace.evaluate(planar_robot(), q, required=required)
    light = workspace.evaluate(planar_robot(1e-4), q, required=required, cable_model="catenary")
    np.testing.assert_array_equal(light.feasible, straight.feasible)
    ok = light.status != Status.NO_TENSIONS  # gravity alone feasible: a margin is computed
    assert ok.sum() > 10 and (light.margin[ok] < 0).any()
    np.testing.assert_allclose(light.margin[ok], straight.margin[ok], rtol=1e-4, atol=1e-3)


def test_catenary_linearisation_predicts_the_inverse_dynamics_under_a_small_load():
    # a small extra load (the required wrench M a of a 0.3 m/s^2 upward acceleration, 360 N)
    # from the rest solution: the first-order set predicts the nonlinear solve's verdict
    # (warm-started at the rest solution: cold, its Newton misses some heavy-sag solutions)
    robot = cablekit.load_robot("cdpr6")
    q = random_poses(robot, 100, seed=11)
    a = np.array([0.0, 0.0, 0.3, 0.0, 0.0, 0.0])
    res = workspace.evaluate(robot, q, cable_model="catenary", acceleration=(a, a))
    rest = inverse_dynamics(robot, q, np.zeros(6), np.zeros(6), "catenary")
    sol = inverse_dynamics(robot, q, np.zeros(6), a, "catenary", start=rest)
    computed = np.isfinite(res.margin)
    assert computed.sum() > 10 and (res.margin[computed] < 400).any()
    np.testing.assert_array_equal(res.feasible[computed], sol.feasible[computed])
    np.testing.assert_array_equal(res.feasible[~computed], False)
