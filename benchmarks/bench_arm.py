"""Arm: placo IK vs the seed's gradient projection, exact vs FD stiffness, the whole map.

Baselines run in the same process:

- IK: :func:`solve_ik_gradient_projection` (seed eq. 54) from the same start
  (q = 0), with the same tolerances (tool 1e-9 m / 1e-9 rad, step 1e-10 rad),
  over the 24 control points, for a sweep of null-space gains k_p (the seed
  gives none); "best" is the fastest gain that converges on all 24 points.
- Stiffness: central differences of the static residual (16 residual
  evaluations of the robot's public kinematics) against the exact model.
- Map: the 24 IK solves plus 24 stiffness evaluations.
"""

import statistics
import sys
import time
from pathlib import Path

import numpy as np

import cablekit
from cablekit.control import stiffness, stiffness_map
from cablekit.control.stiffness import cable_axial_stiffness
from cablekit.control.stiffness_planning import PLANNING_TARGET, control_points
from cablekit.kinematics import solve_ik, solve_ik_gradient_projection

sys.path.insert(0, str(Path(__file__).resolve().parent))
from timing import median_time  # noqa: E402

# A finer scan (k_p = 9, 10, ..., 15) put the fastest converging gain at 10; 15 and up
# do not converge on every point.
GAINS = (0.5, 2.0, 4.0, 8.0, 10.0, 12.0, 16.0)


def sweep(robot, solver, repeat=3, **kwargs):
    """Median wall time of solving all 24 points [s], total iterations, all converged."""
    points = control_points()
    times, results = [], []
    for _ in range(repeat):
        start = time.perf_counter()
        results = [solver(robot, PLANNING_TARGET, elbow=c, **kwargs) for c in points]
        times.append(time.perf_counter() - start)
    its = sum(r.iterations for r in results)
    ok = all(r.converged for r in results)
    err = max(max(r.position_error, r.orientation_error) for r in results)
    return statistics.median(times), its, ok, err


def residual(robot, q, t, wrench):
    jl = robot.cable_jacobian(q)
    jp = robot.frame_jacobian(q, "tool")
    return jl.T @ t + robot.generalized_gravity(q) - jp.T @ wrench


def fd_joint_stiffness(robot, q, t, wrench, h=1e-5):
    kc = cable_axial_stiffness(robot, q)
    l0 = robot.cable_lengths(q)
    cols = []
    for j in range(robot.nv):
        e = np.zeros(robot.nv)
        e[j] = h
        rp = residual(robot, q + e, t + kc * (robot.cable_lengths(q + e) - l0), wrench)
        rm = residual(robot, q - e, t + kc * (robot.cable_lengths(q - e) - l0), wrench)
        cols.append((rp - rm) / (2 * h))
    return np.column_stack(cols)


def main() -> None:
    robot = cablekit.load_robot("arm8")
    solve_ik(robot, PLANNING_TARGET)  # build placo's solver once

    t_placo, it_placo, ok_placo, err_placo = sweep(robot, solve_ik, repeat=5)
    print(
        f"IK placo, 24 points: median {t_placo * 1e3:.1f} ms "
        f"({t_placo / 24 * 1e3:.2f} ms/solve), {it_placo} iterations, "
        f"all converged: {ok_placo}, max tool error {err_placo:.1e}"
    )
    best = None
    for gain in GAINS:
        repeat = 3 if 4.0 <= gain <= 12.0 else 1  # the slow gains once
        t_gp, it_gp, ok_gp, err_gp = sweep(
            robot, solve_ik_gradient_projection, repeat=repeat, gain=gain
        )
        print(
            f"IK gradient projection k_p = {gain:>4}: {t_gp * 1e3:8.1f} ms, {it_gp:6d} "
            f"iterations, all converged: {ok_gp}, ratio {t_gp / t_placo:6.1f}x"
        )
        if ok_gp and (best is None or t_gp < best[1]):
            best = (gain, t_gp, it_gp)
    if best is not None:
        print(
            f"IK: placo vs the fastest converging baseline (k_p = {best[0]}): "
            f"{best[1] / t_placo:.1f}x faster, iterations {it_placo} vs {best[2]}"
        )

    rng = np.random.default_rng(0)
    q = rng.uniform(-0.5, 0.5, robot.nq)
    t = np.full(robot.num_cables, 20.0)
    wrench = np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0])
    t_exact = median_time(lambda: stiffness(robot, q, t, wrench), number=20)
    t_fd = median_time(lambda: fd_joint_stiffness(robot, q, t, wrench), number=3)
    err = np.abs(stiffness(robot, q, t, wrench).joint - fd_joint_stiffness(robot, q, t, wrench))
    print(
        f"stiffness: exact {t_exact * 1e3:.3f} ms, central FD (joint part only) "
        f"{t_fd * 1e3:.3f} ms, ratio {t_fd / t_exact:.1f}x, max |exact - FD| {err.max():.1e}"
    )

    t_map = median_time(lambda: stiffness_map(robot), repeat=5)
    print(f"whole map (24 IK + 24 stiffness): median {t_map * 1e3:.1f} ms")


if __name__ == "__main__":
    main()
