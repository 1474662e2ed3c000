"""Held cables (a force law for given unstretched lengths): damped Newton on the pose.

The residual is the generalized force ``R = J^T (w_cables + wrench +
w_gravity)`` of :func:`~cablekit.control.cable_forces.held_wrench`, with the
exact tangent ``J^T (d wrench / d twist) J``; on a 6-DOF platform Newton
steps in the platform twist. Each sample starts from the *first-order
pose*: the straight-line pose moved by the cables' estimated stretch and
sag (:meth:`HeldSolver.first_order`).
"""

from __future__ import annotations

from typing import ClassVar, NamedTuple

import numpy as np
from numpy.typing import NDArray

from cablekit.arrays import BoolArray, FloatArray
from cablekit.control.cable_forces import held_wrench
from cablekit.control.forward.newton import Line, Trial, damped_newton
from cablekit.control.forward.platform import Platform
from cablekit.control.forward.problem import Task
from cablekit.control.forward.result import Failure, ForwardResult, ForwardStatus
from cablekit.control.forward.solver import Branch, Solver
from cablekit.control.forward.stability import held_result
from cablekit.kinematics.batch_linalg import row_norm, solve_each
from cablekit.kinematics.cables import CableModel
from cablekit.kinematics.straight_pose import chords
from cablekit.robots.robot import CableRobot

__all__ = ["START_ITERATIONS", "START_TOL", "Evaluation", "HeldSolver", "largest_tension"]

#: Gauss-Newton iterations of the straight-line start of a held-cable solve.
START_ITERATIONS = 20
#: Relative length residual at which the straight-line start stops [-].
START_TOL = 1e-9


class Evaluation(NamedTuple):
    """The held-cable residual of a batch at its current poses."""

    R: FloatArray  # (n, nv) generalized residual [N, N m]
    K: FloatArray  # (n, nv, nv) dR/dq
    norm: FloatArray  # (n,) ||R|| (inf where invalid)
    residual: FloatArray  # (n,) relative residual
    valid: BoolArray
    tensions: FloatArray
    anchor_tensions: FloatArray
    lengths: FloatArray
    slack: BoolArray
    state_valid: BoolArray
    Rw: FloatArray  # (n, 6) wrench residual [N, N m]
    Dw: FloatArray  # (n, 6, 6) its twist derivative
    J: FloatArray  # (n, 6, nv) platform Jacobian
    force: FloatArray  # (n, m, 3) cable forces on the attachments (the next start)

    @classmethod
    def empty(cls, n: int, m: int, nv: int) -> Evaluation:
        """``n`` samples not evaluated (NaN, not valid)."""
        nan = np.nan
        return cls(
            np.full((n, nv), nan),
            np.full((n, nv, nv), nan),
            np.full(n, np.inf),
            np.full(n, np.inf),
            np.zeros(n, dtype=bool),
            np.full((n, m), nan),
            np.full((n, m), nan),
            np.full((n, m), nan),
            np.zeros((n, m), dtype=bool),
            np.zeros((n, m), dtype=bool),
            np.full((n, 6), nan),
            np.full((n, 6, 6), nan),
            np.full((n, 6, nv), nan),
            np.full((n, m, 3), nan),
        )

    def put(self, idx: NDArray[np.int_], other: Evaluation, /) -> None:
        """``other`` into rows ``idx`` (in place)."""
        for mine, theirs in zip(self, other):
            mine[idx] = theirs

    def take(self, mask: BoolArray, /) -> Evaluation:
        """The rows ``mask``."""
        return Evaluation._make(x[mask] for x in self)


class HeldSolver(Solver):
    """Newton on the pose of a platform held by cables with a force law."""

    raw_starts: ClassVar[bool] = True

    def __init__(self, platform: Platform, model: CableModel) -> None:
        super().__init__(platform)
        self.model = model

    def solve(
        self, task: Task, qs: FloatArray, p0: FloatArray | None = None, *, points: bool = True
    ) -> tuple[ForwardResult, Branch]:
        """Every usable sample from the first-order pose of ``qs`` (``p0`` unused)."""
        out = self.newton(task.fresh(), qs, first_order=True)
        return out, self.branch(out.q, points)

    def solve_raw(self, task: Task, qs: FloatArray) -> ForwardResult:
        """Every usable sample from ``qs`` itself."""
        return self.newton(task.fresh(), qs, first_order=False)

    def newton(self, task: Task, qs: FloatArray, first_order: bool) -> ForwardResult:
        """Damped Newton on the poses from ``qs`` (or their first-order poses)."""
        L0, ok, w_ext, reasons = task.L0, task.ok, task.w_ext, task.reasons
        robot, twist = self.robot, self.platform.twist
        n, m, nv = len(L0), robot.num_cables, robot.nv
        q = qs.copy()
        if first_order and ok.any():
            idx = np.flatnonzero(ok)
            q[idx] = self.first_order(L0[idx], q[idx], w_ext[idx])
        ev = Evaluation.empty(n, m, nv)
        idx = np.flatnonzero(ok)
        if idx.size:
            ev.put(idx, self.evaluate(q[idx], L0[idx], w_ext[idx]))

        def system(idx: NDArray[np.int_]) -> tuple[FloatArray, FloatArray]:
            if twist:  # Newton in the twist: d wrench / d twist, exact everywhere
                return ev.Dw[idx], -ev.Rw[idx]
            return ev.K[idx], -ev.R[idx]

        def line(idx: NDArray[np.int_], x: FloatArray) -> Line[Evaluation]:
            # a twist step is dq = J^-1 dtwist (exact to first order)
            step = solve_each(ev.J[idx], x) if twist else x

            def trial(rows: NDArray[np.int_], alpha: FloatArray) -> Trial[Evaluation]:
                sub = idx[rows]
                q_t = self.platform.space.integrate(q[sub], alpha[:, None] * step[rows])
                tr = self.evaluate(q_t, L0[sub], w_ext[sub], ev.force[sub])
                return Trial((q_t,), tr, tr.norm)

            return Line(ev.norm[idx], trial)

        iterations, converged = damped_newton(
            ev,
            (q,),
            task,
            system=system,
            line=line,
            why_invalid=lambda k: "at the start pose: " + self.invalid_reason(q[k], L0[k]),
            why_stalled=lambda k: self.stall_reason(ev, k),
        )
        slack = converged & ev.slack.any(axis=1)
        for k in np.flatnonzero(slack):
            i = int(np.argmax(ev.slack[k]))
            reasons[int(k)] = Failure(
                ForwardStatus.SLACK,
                f"cable {robot.cable_names[i]!r} is slack at the equilibrium found (chord "
                f"{ev.lengths[k, i]:.9g} m, unstretched length {L0[k, i]:.9g} m)",
            )
        converged &= ~slack
        return held_result(ev, ev.K, q, task, converged, iterations, self.model.name)

    def first_order(self, L0: FloatArray, qs: FloatArray, w_ext: FloatArray) -> FloatArray:
        """A start ``(n, nq)`` where every cable is shorter than its unstretched length allows.

        At the start pose: the straight-line statics tensions (least squares,
        clipped to >= 1 % of the load per cable) and the model's unstretched
        length U of each cable at its chord under that tension, so
        ``U - chord`` estimates its stretch and sag (capped to 5 % of L0).
        Cables whose chord is longer than ``L0 - (U - chord) / 2`` are then
        pulled to that chord by minimum-norm Gauss-Newton steps of those
        cables only (rotations weighted by the platform's lever arms), at
        most :data:`START_ITERATIONS` times.
        """
        target, weight = self.first_order_target(L0, qs, w_ext)
        q = qs.copy()
        active = np.ones(len(q), dtype=bool)
        for _ in range(START_ITERATIONS):
            idx = np.flatnonzero(active)
            if idx.size == 0:
                break
            chord, Jl, _ = chords(self.robot, q[idx])
            e = chord - target[idx]
            over = e > 0
            go = over.any(axis=1)
            active[idx[~go]] = False
            if not go.any():
                break
            Jo = np.where(over[..., None], Jl, 0.0)[go] * weight
            step = -weight * np.einsum(
                "nvm,nm->nv", np.linalg.pinv(Jo, rcond=1e-10), np.where(over, e, 0.0)[go]
            )
            q[idx[go]] = self.platform.space.integrate(
                q[idx[go]], np.where(np.isfinite(step), step, 0.0)
            )
        return q

    def first_order_target(
        self, L0: FloatArray, qs: FloatArray, w_ext: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """The chords ``(n, m)`` [m] :meth:`first_order` pulls to, and its column scale."""
        model, platform = self.model, self.platform
        load = row_norm(platform.weight) + row_norm(w_ext[:, :3])
        floor = 0.01 * load[:, None] / L0.shape[1]
        chord, _, W = chords(self.robot, qs)
        geo = self.robot.platform_geometry(qs)
        assert geo.jacobian is not None
        wg, _ = platform.gravity(qs, geo.origin)
        jt = geo.jacobian.transpose(0, 2, 1)
        tau = -np.einsum("nvk,nk->nv", jt, wg + w_ext)
        with np.errstate(all="ignore"):
            t = np.einsum("nmv,nv->nm", np.linalg.pinv(jt @ W), tau)
            t = np.maximum(np.where(np.isfinite(t), t, 0.0), floor)
            A = np.broadcast_to(geo.anchor, geo.attach.shape)
            U = model.state(A, geo.attach, model.parameter_from_tension(A, geo.attach, t))
            excess = np.where(np.isfinite(U.unstretched), U.unstretched - chord, 0.0)
        target = L0 - 0.5 * np.clip(excess, -0.05 * L0, 0.05 * L0)
        return target, platform.column_scale(geo.lever)

    def evaluate(
        self,
        qs: FloatArray,
        L0: FloatArray,
        w_ext: FloatArray,
        start: FloatArray | None = None,
    ) -> Evaluation:
        """Generalized residual, its q-derivative and the cable state at ``qs``.

        ``start``: the cable forces of nearby poses (the current iterate), from
        which an iterative cable model starts its own solve.
        """
        platform = self.platform
        with np.errstate(all="ignore"):
            hw = held_wrench(self.robot, self.model, qs, L0, start)
            geo = hw.geometry
            assert geo.jacobian is not None
            wg, dg = platform.gravity(qs, geo.origin)
            J = geo.jacobian
            jt = J.transpose(0, 2, 1)
            R = np.einsum("nvk,nk->nv", jt, hw.wrench + w_ext + wg)
            Dw = hw.dwrench + dg
            K = jt @ Dw @ J
            st = hw.state
            scale = row_norm(platform.weight) + row_norm(w_ext) + np.abs(st.tension).sum(axis=1)
            wres = hw.wrench + w_ext + wg
            norm = row_norm(wres) if platform.twist else row_norm(R)
            valid = st.valid.all(axis=1) & np.isfinite(norm) & np.isfinite(K).all(axis=(1, 2))
            return Evaluation(
                R=R,
                K=K,
                norm=np.where(valid, norm, np.inf),
                residual=np.where(valid, row_norm(R) / scale, np.inf),
                valid=np.asarray(valid),
                tensions=st.tension,
                anchor_tensions=st.anchor_tension,
                lengths=st.length,
                slack=st.slack,
                state_valid=st.valid,
                Rw=wres,
                Dw=Dw,
                J=J,
                force=st.force,
            )

    def invalid_reason(self, q: FloatArray, L0: FloatArray) -> str:
        """Name the cable whose state is undefined at pose q, with its values."""
        geo = self.robot.platform_geometry(q[None], jacobian=False)
        chord = np.linalg.norm(geo.anchor - geo.attach[0], axis=1)
        st = self.model.held(geo.anchor, geo.attach[0], L0)
        bad = ~st.valid
        i = int(np.argmax(bad)) if bad.any() else int(np.argmin(L0 - chord))
        return (
            f"cable {self.robot.cable_names[i]!r} has no defined state (unstretched length "
            f"{L0[i]:.9g} m, chord {chord[i]:.9g} m; an inextensible catenary must be longer "
            "than its chord, and a catenary's ends must not be above one another)"
        )

    def stall_reason(self, ev: Evaluation, k: int) -> str:
        """Name the slack cable, else the most loaded one, at sample k's last iterate."""
        names = self.robot.cable_names
        if ev.slack[k].any():
            i = int(np.argmax(ev.slack[k]))
            return f"cable {names[i]!r} is slack (no tension) at the last iterate"
        return largest_tension(self.robot, ev.tensions[k])


def largest_tension(robot: CableRobot, t: FloatArray) -> str:
    """Name the cable of the largest tension ``t`` ``(m,)`` [N] at the last iterate."""
    if np.isfinite(t).any():
        i = int(np.nanargmax(t))
        return (
            f"cable {robot.cable_names[i]!r} carries the largest tension, {t[i]:.6g} N, "
            "at the last iterate"
        )
    return "the cable states are undefined at the last iterate"
