"""Benchmarks of the CDPR solvers (issue 3), each against a baseline run in this process.

1. Catenary inverse dynamics of cdpr6 over the seed circle (629 poses):
   ``inverse_dynamics(..., "catenary")`` (batched Newton, analytic Jacobian)
   against the baselines of ``bench_core.py``, per pose, on the same
   physics (the model's ``state``, Pinocchio's geometry and rnea, the
   straight-line start): the headline one, ``scipy.optimize.root`` (hybr)
   with the exact Jacobian, and the paper's, SLSQP on f^T f (f = equilibrium
   residual / ||tau||, variables the chord tensions), bounds 0...1e5 N,
   finite-difference gradients (scipy's default). Accuracy of each is printed.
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

sys.path.insert(0, str(Path(__file__).resolve().parent))

import qpsolvers  # noqa: E402
from bench_core import per_pose, poses, root_hybr, slsqp  # noqa: E402

import cablekit  # noqa: E402
from cablekit.control import TensionDistributor, inverse_dynamics  # noqa: E402
from cablekit.kinematics.cables import Catenary  # noqa: E402
from cablekit.reproduce.cdpr import cogiro_trajectory, seed_trajectory  # noqa: E402


def median_time(fn: Callable[[], object], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def bench_catenary(quick: bool) -> None:
    robot = cablekit.load_robot("cdpr6")
    model = Catenary.from_cables(robot.cables)
    t, q, v, a = seed_trajectory()
    n = len(t)
    ours = median_time(lambda: inverse_dynamics(robot, q, v, a, "catenary"), 3 if quick else 7)
    sol = inverse_dynamics(robot, q, v, a, "catenary")
    ours_pose = median_time(
        lambda: [inverse_dynamics(robot, q[k], v[k], a[k], "catenary") for k in range(0, n, 21)],
        3,
    ) / len(range(0, n, 21))
    # the baselines' geometry, rnea and straight-line start: vectorised, cost per pose added
    setup = median_time(lambda: poses(robot, q, v, a), 3) / n
    all_poses = poses(robot, q, v, a)
    items = [(all_poses[k], sol.tensions[k]) for k in range(0, n, 63 if quick else 21)]
    root_b = per_pose(lambda pose: root_hybr(model, pose), model, items, setup)
    fd_b = per_pose(lambda pose: slsqp(model, pose, False), model, items[::3], setup)
    print("== cdpr6 catenary inverse dynamics, seed circle ==")
    print(
        f"cablekit batched Newton : {1e6 * ours / n:9.1f} us/pose ({n} poses in {ours:.3f} s), "
        f"max relative residual {sol.residual.max():.1e}"
    )
    print(f"cablekit one pose a call: {1e6 * ours_pose:9.1f} us/pose")
    for label, b in (("root hybr, exact J     ", root_b), ("SLSQP FD grad (paper)  ", fd_b)):
        print(
            f"{label} : {1e6 * b.time:9.1f} us/pose (median of {b.poses} poses, "
            f"{b.evals:.0f} evaluations), relative residual max {b.residual:.1e}; tensions "
            f"differ from ours by up to {b.diff:.1e}"
        )
    print(
        f"ratio root-hybr / cablekit: batched {root_b.time / (ours / n):.0f}x, "
        f"one pose a call {root_b.time / ours_pose:.1f}x "
        f"(SLSQP-FD / cablekit batched {fd_b.time / (ours / n):.0f}x)"
    )


def _cogiro_problem():
    """Generalized wrench matrices -J_l^T ``(n, nv, m)`` and tau of cogiro8's circle."""
    robot = cablekit.load_robot("cogiro8")
    t, q, v, a = cogiro_trajectory()
    return -robot.cable_jacobian(q).transpose(0, 2, 1), robot.rnea(q, v, a)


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
