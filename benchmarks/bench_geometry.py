"""Cable geometry: analytic length Jacobian vs central finite differences, batched vs looped.

Baselines run in the same process: a hand-written central-difference
Jacobian (2 nq length evaluations) and a Python loop of single-pose calls.
"""

import sys
from pathlib import Path

import numpy as np

import cablekit

sys.path.insert(0, str(Path(__file__).resolve().parent))
from timing import median_time  # noqa: E402


def fd_jacobian(robot: cablekit.CableRobot, q: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    cols = []
    for i in range(robot.nv):
        dq = np.zeros(robot.nq)
        dq[i] = eps
        cols.append((robot.cable_lengths(q + dq) - robot.cable_lengths(q - dq)) / (2 * eps))
    return np.column_stack(cols)


def main() -> None:
    for name in ("arm8", "cdpr6"):
        robot = cablekit.load_robot(name)
        rng = np.random.default_rng(0)
        lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
        if name == "cdpr6":
            lo, hi = np.array([-50, -50, 100, -1, -1, -1]), np.array([50, 50, 200, 1, 1, 1])
        qs = rng.uniform(lo, hi, size=(500, robot.nq))
        q = qs[0]
        t_exact = median_time(lambda: robot.cable_jacobian(q), number=20)
        t_fd = median_time(lambda: fd_jacobian(robot, q), number=5)
        err = np.abs(robot.cable_jacobian(q) - fd_jacobian(robot, q)).max()
        t_batch = median_time(lambda: robot.cable_lengths(qs), repeat=7) / len(qs)
        t_loop = median_time(lambda: [robot.cable_lengths(x) for x in qs], repeat=7) / len(qs)
        t_jbatch = median_time(lambda: robot.cable_jacobian(qs), repeat=7) / len(qs)
        print(
            f"{name}: Jacobian exact {t_exact * 1e6:.1f} us vs finite differences "
            f"{t_fd * 1e6:.1f} us (ratio {t_fd / t_exact:.1f}x, max diff {err:.1e}); "
            f"lengths batched {t_batch * 1e6:.1f} us/pose vs looped {t_loop * 1e6:.1f} us/pose "
            f"(ratio {t_loop / t_batch:.2f}x); batched Jacobian {t_jbatch * 1e6:.1f} us/pose"
        )


if __name__ == "__main__":
    main()
