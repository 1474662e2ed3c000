"""Straight inextensible cables: the pose from the lengths, then the tensions that hold it.

The lengths fix the pose (m >= nv): Levenberg-Marquardt on the chords
(:func:`cablekit.kinematics.straight_pose.straight_pose`); then the
tensions that balance gravity and the extra wrench at that pose (one solve
for m = nv, the bounded minimum-norm distribution for m > nv). The model
has no stiffness of its own: the eigenvalues are reported as ``inf`` and
``stable`` means converged with every cable in tension.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from cablekit.arrays import BoolArray, FloatArray
from cablekit.control.forward.problem import Task
from cablekit.control.forward.result import Failure, ForwardResult, ForwardStatus, outcomes
from cablekit.control.forward.solver import Branch, Solver
from cablekit.control.tension_distribution import TensionDistributor
from cablekit.kinematics.batch_linalg import row_norm, solve_each
from cablekit.kinematics.straight_pose import straight_pose

__all__ = ["StraightSolver"]


class StraightSolver(Solver):
    """Inextensible straight cables (at least nv of them)."""

    def solve(
        self, task: Task, qs: FloatArray, p0: FloatArray | None = None, *, points: bool = True
    ) -> tuple[ForwardResult, Branch]:
        """The closest pose to the lengths and its tensions, from ``qs`` (``p0`` unused)."""
        task = task.fresh()
        L0, ok, reasons = task.L0, task.ok, task.reasons
        robot = self.robot
        n, m, nv = len(L0), robot.num_cables, robot.nv
        pose = straight_pose(robot, self.platform.space, L0, qs, task.tol, task.max_iterations)
        q, e, iterations = pose.q, pose.error, pose.iterations
        residual = np.abs(e).max(axis=1) / L0.max(axis=1)
        met = ok & (residual <= task.tol)
        for k in np.flatnonzero(ok & ~met):
            i = int(np.nanargmax(np.abs(e[k]))) if np.isfinite(e[k]).any() else 0
            reasons[int(k)] = Failure(
                ForwardStatus.NOT_CONVERGED,
                f"cable {robot.cable_names[i]!r}: its length misses the unstretched length "
                f"{L0[k, i]:.9g} m by {e[k, i]:.3g} m at the closest pose found after "
                f"{iterations[k]} iterations: no pose has these lengths",
            )
        tensions = np.full((n, m), np.nan)
        idx = np.flatnonzero(met)
        if idx.size:
            t, feasible = self.tensions(q[idx], pose.wrench_matrix[idx], task, idx)
            tensions[idx] = t
            met[idx] = feasible
        tensions[~met] = np.nan
        reason, status = outcomes(met, met, reasons)
        out = ForwardResult(
            q=q,
            tensions=tensions,
            anchor_tensions=tensions.copy(),
            residual=np.where(ok, residual, np.nan),
            converged=met,
            stable=met.copy(),
            reason=reason,
            iterations=iterations,
            stiffness=np.where(met[:, None], np.inf, np.nan) * np.ones((n, nv)),
            asymmetry=np.zeros(n),
            lengths=np.where(ok[:, None], e + L0, np.nan),
            model="straight",
            status=status,
        )
        return out, self.branch(out.q, points)

    def tensions(
        self, q: FloatArray, W: FloatArray, task: Task, idx: NDArray[np.int_]
    ) -> tuple[FloatArray, BoolArray]:
        """Tensions ``(k, m)`` [N] that hold the samples ``idx`` at ``q``, and which are taut.

        ``W`` ``(k, 6, m)``: the unit wrench matrices there. A failure is
        recorded in ``task.reasons`` (a singular wrench matrix, a cable
        that would push, no bounded distribution).
        """
        robot, reasons = self.robot, task.reasons
        m, nv = robot.num_cables, robot.nv
        geo = robot.platform_geometry(q)
        assert geo.jacobian is not None
        wg, _ = self.platform.gravity(q, geo.origin)
        jt = geo.jacobian.transpose(0, 2, 1)
        G = jt @ W
        tau = -np.einsum("nvk,nk->nv", jt, wg + task.w_ext[idx])
        if m != nv:
            lo, hi = robot.tension_bounds
            qp = TensionDistributor(m, lo, hi, cable_names=robot.cable_names).solve(G, tau)
            t, feasible = qp.tensions, qp.feasible & (qp.tensions > 0).all(axis=1)
            for j in np.flatnonzero(~feasible):
                reasons[int(idx[j])] = Failure(
                    ForwardStatus.SLACK, qp.reason[j] or "a cable would be slack"
                )
            return t, feasible
        t = solve_each(G, tau)
        bad = ~(row_norm(np.einsum("nvm,nm->nv", G, t) - tau) <= 1e-9 * row_norm(tau))
        for j in np.flatnonzero(bad):
            reasons[int(idx[j])] = Failure(
                ForwardStatus.SINGULAR,
                "the cable wrench matrix is singular at this pose: no tensions balance "
                f"the load ({robot.name})",
            )
        feasible = ~bad & (t > 0).all(axis=1)
        for j in np.flatnonzero(~bad & ~feasible):
            i = int(np.argmin(t[j]))
            reasons[int(idx[j])] = Failure(
                ForwardStatus.SLACK,
                f"cable {robot.cable_names[i]!r} would need a tension of {t[j, i]:.6g} "
                "N (it would push): no equilibrium with every cable taut at this pose",
            )
        return t, feasible
