"""Arm: placo IK vs the seed's gradient projection, exact vs FD stiffness, the whole map.

Baselines run in the same process:

- IK: :func:`solve_ik_gradient_projection` (seed eq. 54) from the same start
  (q = 0), with the same tolerances (tool 1e-9 m / 1e-9 rad, step 1e-10 rad),
  over the 24 control points, for a sweep of null-space gains k_p (the seed
  gives none); "best" is the fastest gain that converges on all 24 points.
- Stiffness at one q: central differences of the static residual
  r(q) = J_l^T t(q) + g(q) - J_p^T F (16 residual evaluations, each one
  ``computeJointJacobians`` and a Pinocchio frame Jacobian per route frame,
  vectorised span sums, the held cables' Elastic law t(q) =
  run_tension(l(q), L0)) against the exact eq. 43. The baseline's model,
  data and cable law are built outside the timed call (warm), ours inside.
- Map: the 24 IK solves plus 24 stiffness evaluations.
"""

import statistics
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

import cablekit
from cablekit.control import balancing_tensions, stiffness, stiffness_map
from cablekit.control.stiffness import joint_stiffness
from cablekit.control.stiffness_planning import PLANNING_TARGET, control_points
from cablekit.kinematics import solve_ik, solve_ik_gradient_projection
from cablekit.kinematics.cables import Elastic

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


class FrameByFrameResidual:
    """The static residual as a user writes it: frame Jacobians one by one, spans vectorised."""

    def __init__(self, robot, wrench):
        self.model, self.data = robot.model, robot.model.createData()
        routes = robot.route_segments
        self.frames = [int(f) for f in routes.frames]
        self.a, self.b, self.incidence = routes.seg_a, routes.seg_b, routes.incidence
        self.tool = robot.frame_id("tool")
        self.cables = Elastic.from_cables(robot.cables)
        self.wrench = wrench

    def terms(self, q):
        """Cable lengths l [m], J_l [m/rad], J_p and g(q) [N m] at ``q``."""
        model, data, lwa = self.model, self.data, pin.LOCAL_WORLD_ALIGNED
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        jac = np.array([pin.getFrameJacobian(model, data, f, lwa)[:3] for f in self.frames])
        pos = np.array([data.oMf[f].translation for f in self.frames])
        delta = pos[self.b] - pos[self.a]
        seg_len = np.linalg.norm(delta, axis=1)
        rows = np.einsum("sk,skv->sv", delta / seg_len[:, None], jac[self.b] - jac[self.a])
        jp = pin.getFrameJacobian(model, data, self.tool, lwa)
        g = pin.computeGeneralizedGravity(model, data, q)
        return self.incidence @ seg_len, self.incidence @ rows, jp, g

    def residual(self, q, rest):
        """r(q) [N m] with held runs of unstretched length ``rest`` [m]."""
        lengths, jl, jp, g = self.terms(q)
        return jl.T @ self.cables.run_tension(lengths, rest) + g - jp.T @ self.wrench

    def stiffness(self, q, t_ref, h=1e-5):
        """K_theta by central differences [N m/rad], the motors held at (q, t_ref)."""
        rest = self.cables.unstretched_run(self.terms(q)[0], t_ref)
        cols = []
        for j in range(len(q)):
            e = np.zeros(len(q))
            e[j] = h
            cols.append((self.residual(q + e, rest) - self.residual(q - e, rest)) / (2 * h))
        return np.column_stack(cols)


def stiffness_at_one_q(robot):
    """Section "stiffness at one q": ours vs the frame-by-frame FD baseline."""
    rng = np.random.default_rng(0)
    while True:  # a random q within +-0.5 rad where gravity can be balanced (>= 20 N)
        q = rng.uniform(-0.5, 0.5, robot.nq)
        bal = balancing_tensions(robot, q)
        if bal.feasible[0]:
            break
    t = bal.tensions[0]
    zero = np.zeros(6)
    baseline = FrameByFrameResidual(robot, zero)
    t_ours = median_time(lambda: stiffness(robot, q, t), number=200)
    t_kernel = median_time(lambda: joint_stiffness(robot, q, t, zero), number=200)
    t_fd = median_time(lambda: baseline.stiffness(q, t), number=20)
    ours = stiffness(robot, q, t).joint
    fd = baseline.stiffness(q, t)
    err = np.abs(fd - ours).max() / np.abs(ours).max()
    print(
        f"stiffness at one q (balancing tensions): ours stiffness() {t_ours * 1e6:.0f} us "
        f"(K_theta + compliance, k_z, K_t), joint_stiffness kernel {t_kernel * 1e6:.0f} us; "
        f"baseline central FD of r(q), frame by frame (K_theta only) {t_fd * 1e6:.0f} us, "
        f"max |FD - ours| / max |ours| = {err:.1e}; ratio {t_fd / t_ours:.1f}x"
    )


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

    stiffness_at_one_q(robot)

    t_map = median_time(lambda: stiffness_map(robot), repeat=5)
    print(f"whole map (24 IK + 24 stiffness): median {t_map * 1e3:.1f} ms")


if __name__ == "__main__":
    main()
