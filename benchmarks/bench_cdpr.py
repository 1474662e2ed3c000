"""Benchmarks of the CDPR solvers (issue 3), each against a baseline run in this process.

1. Catenary inverse dynamics of cdpr6 over the seed circle (629 poses):
   ``inverse_dynamics(..., "catenary")`` (batched Newton, analytic Jacobian)
   against a paper-style baseline: per pose, scipy ``minimize`` with SLSQP
   on f^T f (f = equilibrium residual / ||tau||, variables the horizontal
   tensions H), bounds 0...1e5 N, started from the straight-line solution,
   finite-difference gradients (scipy's default), the same Pinocchio
   geometry and rnea as ours. Accuracy of both is printed.
2. cogiro8 tension distribution over its circle (1001 poses): our
   ``TensionDistributor.solve`` (batched, and one pose per call as a
   control loop would) against ``qpsolvers.solve_qp`` per pose with every
   installed backend; the fastest backend is the baseline. Two bound sets:
   the spec's 100...5000 N (no bound active) and 260...5000 N (bounds
   active on 12 % of the poses).

Run: ``python benchmarks/bench_cdpr.py [--quick]``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout

import qpsolvers  # noqa: E402
from scipy.optimize import minimize  # noqa: E402

import cablekit  # noqa: E402
from cablekit.control import TensionDistributor, inverse_dynamics  # noqa: E402
from cablekit.control.inverse_dynamics import _geometry  # noqa: E402
from cablekit.kinematics.cables import Catenary  # noqa: E402
from cablekit.reproduce.cdpr import cogiro_trajectory, seed_trajectory  # noqa: E402


def median_time(fn: Callable[[], object], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def slsqp_pose(robot, model, q, v, a):
    """The paper's method for one pose: SLSQP on f^T f from the straight-line start."""
    geo = _geometry(robot, q[None])
    tau = robot.rnea(q, v, a)
    scale = np.linalg.norm(tau)
    A, B = geo.anchor[0], geo.attach[0]
    JB, JA = geo.j_attach[0], geo.j_anchor[0]
    u = (A - B) / np.linalg.norm(A - B, axis=1, keepdims=True)
    W = np.einsum("mkv,mk->vm", JB, u)
    t0 = np.linalg.solve(W, tau)
    h0 = model.parameter_from_tension(A, B, np.maximum(t0, 1.0))

    def residual(h):
        s = model.state(A, B, np.maximum(h, 1e-3))
        return (
            np.einsum("mkv,mk->v", JB, s.force) + np.einsum("mkv,mk->v", JA, s.anchor_force) - tau
        ) / scale

    def objective(h):
        f = residual(h)
        return f @ f

    res = minimize(
        objective,
        h0,
        method="SLSQP",
        bounds=[(0.0, 1e5)] * len(h0),
        options={"ftol": 1e-22, "maxiter": 500},
    )
    return res.x, float(np.linalg.norm(residual(res.x)))


def bench_catenary(quick: bool) -> None:
    robot = cablekit.load_robot("cdpr6")
    model = Catenary([c.unit_weight for c in robot.cables], names=robot.cable_names)
    t, q, v, a = seed_trajectory()
    n = len(t)
    ours = median_time(lambda: inverse_dynamics(robot, q, v, a, "catenary"), 3 if quick else 7)
    sol = inverse_dynamics(robot, q, v, a, "catenary")
    ours_pose = median_time(
        lambda: [inverse_dynamics(robot, q[k], v[k], a[k], "catenary") for k in range(0, n, 21)],
        3,
    ) / len(range(0, n, 21))
    idx = range(0, n, 63 if quick else 21)
    base_times, base_res, base_err = [], [], []
    for k in idx:
        t0 = time.perf_counter()
        h, res = slsqp_pose(robot, model, q[k], v[k], a[k])
        base_times.append(time.perf_counter() - t0)
        base_res.append(res)
        base_err.append(np.max(np.abs(h - sol.horizontal[k]) / sol.horizontal[k]))
    base = statistics.median(base_times)
    print("== cdpr6 catenary inverse dynamics, seed circle ==")
    print(
        f"cablekit batched Newton : {1e6 * ours / n:9.1f} us/pose ({n} poses in {ours:.3f} s), "
        f"max relative residual {sol.residual.max():.1e}"
    )
    print(f"cablekit one pose a call: {1e6 * ours_pose:9.1f} us/pose")
    print(
        f"SLSQP baseline (paper)  : {1e6 * base:9.1f} us/pose (median of {len(base_times)} "
        f"poses), relative residual median {statistics.median(base_res):.1e} "
        f"max {max(base_res):.1e}; H differs from ours by up to {max(base_err):.1e}"
    )
    print(
        f"ratio baseline / cablekit: batched {base / (ours / n):.0f}x, "
        f"one pose a call {base / ours_pose:.0f}x"
    )


def _cogiro_problem():
    robot = cablekit.load_robot("cogiro8")
    t, q, v, a = cogiro_trajectory()
    geo = _geometry(robot, q)
    u = geo.anchor - geo.attach
    u /= np.linalg.norm(u, axis=-1, keepdims=True)
    W = np.einsum("nmkv,nmk->nvm", geo.j_attach, u)
    return W, robot.rnea(q, v, a)


def bench_distribution(quick: bool) -> None:
    W, tau = _cogiro_problem()
    n = len(tau)
    step = 5 if quick else 1
    sub = range(0, n, step)
    print("== cogiro8 tension distribution (min ||t||^2, W t = w, bounds), circle ==")
    for lo in (100.0, 260.0):
        hi = 5000.0
        td = TensionDistributor(8, lo, hi)
        ours = median_time(lambda: td.solve(W, tau), 5) / n
        res = td.solve(W, tau)
        stats = dict(td.stats)
        single = median_time(lambda: [td.solve(W[k], tau[k]) for k in sub], 3) / len(sub)
        print(
            f"bounds {lo:.0f}...{hi:.0f} N: stages {stats}, all feasible {res.feasible.all()}, "
            f"max residual {res.residual.max():.1e}"
        )
        print(f"  cablekit batched          : {1e6 * ours:8.2f} us/pose")
        print(f"  cablekit one pose a call  : {1e6 * single:8.2f} us/pose")
        best = None
        P, c = 2.0 * np.eye(8), np.zeros(8)
        lb, ub = np.full(8, lo), np.full(8, hi)
        for solver in qpsolvers.available_solvers:
            kw = {"eps_abs": 1e-10, "eps_rel": 1e-10, "polishing": True} if solver == "osqp" else {}
            if solver == "proxqp":
                kw = {"eps_abs": 1e-10}
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")

                def run(solver=solver, kw=kw):
                    return [
                        qpsolvers.solve_qp(
                            P, c, A=W[k], b=tau[k], lb=lb, ub=ub, solver=solver, **kw
                        )
                        for k in sub
                    ]

                xs = run()
                dt = median_time(run, 3) / len(sub)
            ok = [x is not None for x in xs]
            xs_arr = np.array([x if x is not None else np.full(8, np.nan) for x in xs])
            f_ref = np.einsum("nm,nm->n", xs_arr, xs_arr)
            f_ours = np.einsum("nm,nm->n", res.tensions[list(sub)], res.tensions[list(sub)])
            rel_obj = np.nanmax(np.abs(f_ref - f_ours) / f_ours)
            resid = np.nanmax(
                np.linalg.norm(
                    np.einsum("nkm,nm->nk", W[list(sub)], xs_arr) - tau[list(sub)], axis=1
                )
                / np.linalg.norm(tau[list(sub)], axis=1)
            )
            print(
                f"  qpsolvers {solver:<9}       : {1e6 * dt:8.2f} us/pose, solved {sum(ok)}/"
                f"{len(ok)}, objective vs ours {rel_obj:.1e}, residual {resid:.1e}"
            )
            if all(ok) and (best is None or dt < best[1]):
                best = (solver, dt)
        if best is not None:
            print(
                f"  fastest backend {best[0]}: ratio {best[0]} / cablekit = batched "
                f"{best[1] / ours:.1f}x, one pose a call {best[1] / single:.1f}x"
            )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer poses and repeats")
    args = parser.parse_args()
    bench_catenary(args.quick)
    print()
    bench_distribution(args.quick)


if __name__ == "__main__":
    main()
