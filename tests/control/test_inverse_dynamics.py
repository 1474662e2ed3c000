import math
import re
import warnings

import numpy as np
import pytest
import qpsolvers
from scipy.optimize import linprog

from cablekit.control import CableModelKind, inverse_dynamics
from cablekit.errors import CableModelError, ConfigurationError, TensionBoundsError
from cablekit.kinematics import inelastic_catenary


def seed_circle(step=0.1):
    """The circle of Yan & Shang 2015 with analytic v and a."""
    t = np.arange(0.0, 20 * np.pi + 1e-9, step)
    n = len(t)
    q, v, a = np.zeros((n, 6)), np.zeros((n, 6)), np.zeros((n, 6))
    q[:, 0], q[:, 1], q[:, 2], q[:, 5] = (
        20 + 3 * np.sin(0.1 * t),
        20 + 3 * np.cos(0.1 * t),
        150,
        -np.pi,
    )
    v[:, 0], v[:, 1] = 0.3 * np.cos(0.1 * t), -0.3 * np.sin(0.1 * t)
    a[:, 0], a[:, 1] = -0.03 * np.sin(0.1 * t), -0.03 * np.cos(0.1 * t)
    return q, v, a


def cogiro_circle(n=101):
    t = np.linspace(0.0, 10.0, n)
    om = 2 * np.pi / 10.0
    q, v, a = np.zeros((n, 6)), np.zeros((n, 6)), np.zeros((n, 6))
    q[:, 0], q[:, 1], q[:, 2] = 2 * np.cos(om * t), 2 * np.sin(om * t), 2.0
    v[:, 0], v[:, 1] = -2 * om * np.sin(om * t), 2 * om * np.cos(om * t)
    a[:, 0], a[:, 1] = -2 * om**2 * np.cos(om * t), -2 * om**2 * np.sin(om * t)
    return q, v, a


def _ends(robot, q):
    """Anchor and attachment points and attachment Jacobians through the public API."""
    A = np.stack([robot.frame_position(q, c.route[0]) for c in robot.cables], axis=1)
    B = np.stack([robot.frame_position(q, c.route[-1]) for c in robot.cables], axis=1)
    JB = np.stack([robot.frame_jacobian(q, c.route[-1])[:, :3] for c in robot.cables], axis=1)
    return A, B, JB


def test_analytic_derivatives_of_the_seed_trajectory():
    q, v, a = seed_circle(step=1e-3)
    dt = 1e-3
    np.testing.assert_allclose(np.gradient(q[:, :2], dt, axis=0)[1:-1], v[1:-1, :2], atol=1e-6)
    np.testing.assert_allclose(np.gradient(v[:, :2], dt, axis=0)[1:-1], a[1:-1, :2], atol=1e-6)


def test_cdpr6_straight_satisfies_the_platform_equations(cdpr):
    q, v, a = seed_circle()
    sol = inverse_dynamics(cdpr, q, v, a, "straight")
    assert sol.tensions.shape == (len(q), 6) and sol.feasible.all()
    assert (sol.tensions > 0).all()
    # independent check: tau = sum J_Bi^T t_i u_i with u toward the anchor, tau from rnea
    A, B, JB = _ends(cdpr, q)
    u = (A - B) / np.linalg.norm(A - B, axis=-1, keepdims=True)
    tau = cdpr.rnea(q, v, a)
    cables = np.einsum("nmkv,nmk->nv", JB, sol.tensions[..., None] * u)
    rel = np.linalg.norm(cables - tau, axis=1) / np.linalg.norm(tau, axis=1)
    assert rel.max() <= 1e-9
    # the same through the cable length Jacobian: tau = -J_l^T t
    Jl = cdpr.cable_jacobian(q)
    np.testing.assert_allclose(
        -np.einsum("nmv,nm->nv", Jl, sol.tensions), tau, rtol=1e-9, atol=1e-6
    )
    # the paper's description: cables 2, 4, 6 above 10 kN, 1, 3, 5 a few kN
    assert (sol.tensions[:, [1, 3, 5]] > 1e4).all()
    assert (sol.tensions[:, [0, 2, 4]] < 6e3).all()
    np.testing.assert_allclose(sol.lengths, np.linalg.norm(A - B, axis=-1), rtol=1e-14)


def test_cdpr6_catenary_equilibrium_and_difference(cdpr):
    q, v, a = seed_circle()
    st = inverse_dynamics(cdpr, q, v, a, "straight")
    sol = inverse_dynamics(cdpr, q, v, a, CableModelKind.CATENARY)
    assert sol.feasible.all() and sol.iterations.max() <= 6
    # independent check of the equilibrium from the catenary formulas
    A, B, JB = _ends(cdpr, q)
    d = A - B
    span, rise = np.hypot(d[..., 0], d[..., 1]), d[..., 2]
    prof, _ = inelastic_catenary(span, rise, 3.7, sol.horizontal)
    e = np.concatenate([d[..., :2] / span[..., None], np.zeros(span.shape + (1,))], axis=-1)
    F = sol.horizontal[..., None] * e + prof.v_attach[..., None] * [0, 0, 1.0]
    tau = cdpr.rnea(q, v, a)
    rel = np.linalg.norm(np.einsum("nmkv,nmk->nv", JB, F) - tau, axis=1) / np.linalg.norm(
        tau, axis=1
    )
    assert rel.max() <= 1e-10
    np.testing.assert_allclose(sol.tensions, np.linalg.norm(F, axis=-1), rtol=1e-12)
    np.testing.assert_allclose(sol.anchor_tensions - sol.tensions, 3.7 * rise, rtol=1e-6)
    # the catenary changes the tensions clearly (more than 5 % on every cable)
    change = np.abs(sol.tensions - st.tensions).max(axis=0) / st.tensions.max(axis=0)
    assert (change > 0.05).all()
    # arc length - chord: cables 1, 3, 5 sag much more than 2, 4, 6
    sag = (sol.lengths - st.lengths).max(axis=0)
    assert sag[[0, 2, 4]].min() > 4 * sag[[1, 3, 5]].max()
    assert sag[[0, 2, 4]].mean() > 20 * sag[[1, 3, 5]].mean()


def test_cogiro8_within_bounds_and_min_norm(cogiro):
    q, v, a = cogiro_circle(41)
    A, B, JB = _ends(cogiro, q)
    u = (A - B) / np.linalg.norm(A - B, axis=-1, keepdims=True)
    W = np.einsum("nmkv,nmk->nvm", JB, u)
    tau = cogiro.rnea(q, v, a)
    # spec bounds 100...5000 N: the minimum-norm tensions (252...483 N) are inside them
    sol = inverse_dynamics(cogiro, q, v, a, "straight")
    assert sol.feasible.all() and sol.residual.max() <= 1e-9
    assert (sol.tensions >= 100.0).all() and (sol.tensions <= 5000.0).all()
    # t_min = 270 N makes the bounds active on part of the circle and infeasible elsewhere
    lo, hi = 270.0, 5000.0
    sol = inverse_dynamics(cogiro, q, v, a, "straight", tension_bounds=(lo, hi))
    feasible_lp = [
        linprog(np.zeros(8), A_eq=W[k], b_eq=tau[k], bounds=[(lo, hi)] * 8).status == 0
        for k in range(len(q))
    ]
    assert sol.feasible.tolist() == feasible_lp and 0 < sol.feasible.sum() < len(q)
    f_ok = sol.tensions[sol.feasible]
    assert (f_ok >= lo - 1e-9).all() and (f_ok <= hi + 1e-9).all()
    assert sol.residual[sol.feasible].max() <= 1e-9
    active = sol.feasible & (sol.tensions <= lo + 1e-6).any(axis=1)
    assert active.sum() >= 4
    for k in np.flatnonzero(~sol.feasible):
        assert "below its minimum 270 N" in sol.reason[k]
    # the same optimum as an independent QP solver (qpsolvers + OSQP, very tight)
    for k in np.flatnonzero(active)[:8]:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ref = qpsolvers.solve_qp(
                2 * np.eye(8),
                np.zeros(8),
                A=W[k],
                b=tau[k],
                lb=np.full(8, lo),
                ub=np.full(8, hi),
                solver="osqp",
                eps_abs=1e-12,
                eps_rel=1e-12,
                max_iter=400000,
                polishing=True,
            )
        f, f_ref = sol.tensions[k] @ sol.tensions[k], ref @ ref
        assert abs(f - f_ref) <= 1e-8 * f_ref
        assert f <= f_ref * (1 + 1e-12)


def test_cogiro8_catenary(cogiro):
    q, v, a = cogiro_circle(21)
    lo, hi = 260.0, 5000.0  # T >= 260 N is active on part of the circle
    st = inverse_dynamics(cogiro, q, v, a, "straight", tension_bounds=(lo, hi))
    sol = inverse_dynamics(cogiro, q, v, a, "catenary", tension_bounds=(lo, hi))
    assert sol.feasible.all()
    assert sol.residual.max() <= 1e-10
    # bounds hold for the tension at both ends (not for H)
    ends = np.stack([sol.tensions, sol.anchor_tensions])
    assert (ends >= lo - 1e-6).all() and (ends <= hi).all()
    assert (ends.min(axis=0) <= lo + 1e-6).any()
    assert (sol.unstretched < sol.lengths).all()  # elastic: stretched by the tension
    assert np.abs(sol.tensions - st.tensions).max() > 0.1  # light cables: a small change
    # infeasible where T >= 280 N cannot hold: flagged with a cable, tensions NaN
    bad = inverse_dynamics(cogiro, q, v, a, "catenary", tension_bounds=(280.0, hi))
    assert not bad.feasible.all()
    k = int(np.argmin(bad.feasible))
    # proven infeasible (a separating plane), so the reason may name the binding bound
    assert re.fullmatch(
        r"no tensions within the bounds balance the wrench: the best point found leaves \S+ of it "
        r"unbalanced and a separating plane proves that none do better; the binding bound: "
        r"cable 'c\d' at its minimum 280 N at the (attachment|anchor) end(; \d more cables? "
        r"also binds?)? \(outside the wrench-feasible workspace\)",
        bad.reason[k],
    ), bad.reason[k]
    assert np.isnan(bad.tensions[k]).all()


def test_pose_outside_the_wrench_feasible_workspace(cdpr):
    q = np.array([200.0, 0.0, 150.0, 0.0, 0.0, -np.pi])
    for model in ("straight", "catenary"):
        sol = inverse_dynamics(cdpr, q, np.zeros(6), np.zeros(6), model)
        assert not sol.feasible[0]
        assert "cable 'c6'" in sol.reason[0] and "-5572.14 N" in sol.reason[0]
        assert "wrench-feasible workspace" in sol.reason[0]
    assert math.isnan(sol.tensions[0, 0])  # the failed catenary returns no tension at all
    # a feasible and an infeasible pose in one batch
    qs = np.stack([seed_circle()[0][0], q])
    sol = inverse_dynamics(cdpr, qs, np.zeros((2, 6)), np.zeros((2, 6)), "catenary")
    assert sol.feasible.tolist() == [True, False] and sol.reason[0] == ""
    # an upper bound violated
    sol = inverse_dynamics(
        cdpr, seed_circle()[0][0], np.zeros(6), np.zeros(6), "catenary", tension_bounds=(0, 1.5e4)
    )
    assert not sol.feasible[0] and "anchor tension" in sol.reason[0]
    assert "above its maximum 15000 N" in sol.reason[0]


def test_bad_input(cdpr):
    q = seed_circle()[0][0]
    z = np.zeros(6)
    with pytest.raises(
        CableModelError,
        match=r"unknown cable model 'catenery' \(did you mean 'catenary'\?\); valid: 'catenary', 'elastic', 'straight'",
    ):
        inverse_dynamics(cdpr, q, z, z, "catenery")
    with pytest.raises(TensionBoundsError, match=r"cable 'c1': t_min = 10.0 N > t_max = 5.0 N"):
        inverse_dynamics(cdpr, q, z, z, "straight", tension_bounds=(10.0, 5.0))
    bad = q.copy()
    bad[2] = np.nan
    with pytest.raises(ConfigurationError, match=r"non-finite value \(nan\) at index 2 \('z'\)"):
        inverse_dynamics(cdpr, bad, z, z, "catenary")
    with pytest.raises(ConfigurationError, match="same number of samples"):
        inverse_dynamics(cdpr, np.stack([q, q]), np.zeros((3, 6)), z)
    # one v and a (or the scalar 0) serve every sample of a batch
    both = inverse_dynamics(cdpr, np.stack([q, q]), 0, z)
    np.testing.assert_array_equal(both.tensions[0], both.tensions[1])


def test_reproduction_csv_columns(tmp_path):
    from cablekit.reproduce import run_study

    summary = run_study("cdpr", tmp_path, plots=False)
    header = (tmp_path / "cdpr_circle.csv").read_text().splitlines()[0].split(",")
    expected = ["t", "x", "y", "z", "roll", "pitch", "yaw"]
    for prefix in ("T", "L", "Tc", "TcA", "H", "Lc"):
        expected += [f"{prefix}{i}" for i in range(1, 7)]
    assert header == expected
    data = np.loadtxt(tmp_path / "cdpr_circle.csv", delimiter=",", skiprows=1)
    assert data.shape == (629, len(expected))
    np.testing.assert_allclose(data[:, 4], -np.pi)
    assert "paper:" in summary and "cablekit:" in summary and "cogiro8" in summary
