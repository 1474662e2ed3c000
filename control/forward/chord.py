"""Catenaries on a 6-DOF platform: damped Newton on the pose and the chord tensions together.

Unknowns: the pose (a twist step) and each cable's chord tension p;
equations: the wrench balance at the forces the catenaries of tension p
exert, and per cable ``U(p, A, B(q)) = L0`` (U the model's unstretched
length). One catenary evaluation (closed form when inextensible) per
iterate, no solve per cable: the tensions are eliminated from the Newton
system by their (diagonal) length rows, leaving a 6 x 6 system whose matrix
is the tangent stiffness of the held cables
(:func:`~cablekit.control.forward.chord_residual.chord_evaluate`). The
tensions are updated in ``y = 1 / p^2``, in which the unstretched length of
a nearly taut cable is nearly linear.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from cablekit.arrays import FloatArray
from cablekit.control.forward.chord_residual import Chord, chord_evaluate
from cablekit.control.forward.held import largest_tension
from cablekit.control.forward.newton import Line, Trial, damped_newton
from cablekit.control.forward.platform import Platform
from cablekit.control.forward.problem import Task
from cablekit.control.forward.result import ForwardResult
from cablekit.control.forward.solver import Branch, Solver
from cablekit.control.forward.stability import held_result
from cablekit.kinematics.batch_linalg import row_norm, solve_each
from cablekit.kinematics.cables import Catenary

__all__ = ["ChordSolver"]


class ChordSolver(Solver):
    """Newton on the pose and chord tensions of a 6-DOF platform held by catenaries."""

    def __init__(self, platform: Platform, model: Catenary) -> None:
        super().__init__(platform)
        self.model = model

    def evaluate(self, qs: FloatArray, p: FloatArray, L0: FloatArray, w_ext: FloatArray) -> Chord:
        """:func:`~cablekit.control.forward.chord_residual.chord_evaluate` of this model."""
        return chord_evaluate(self.platform, self.model, qs, p, L0, w_ext)

    def solve(
        self, task: Task, qs: FloatArray, p0: FloatArray | None = None, *, points: bool = True
    ) -> tuple[ForwardResult, Branch]:
        """Every usable sample from ``qs`` and the chord tensions ``p0`` ``(n, m)`` [N].

        Rows of ``p0`` that are not all finite and > 0 (and every row by
        default) start from :meth:`chord_start`. Returns the result and the
        branch: the chord tensions (NaN where not converged) and the
        attachment points at the last iterates (``points`` is not needed).
        """
        task = task.fresh()
        L0 = task.L0
        q = qs.copy()
        p = self.start_tensions(task, q, p0)
        ev = self.first_evaluation(task, q, p)

        def system(idx: NDArray[np.int_]) -> tuple[FloatArray, FloatArray]:
            # the twist of the reduced system: dp holds the lengths, gap + C twist + D dp = 0
            hold = ev.gap[idx] / ev.D[idx]  # dp that holds the lengths at the current pose
            return ev.S[idx], np.einsum("nkm,nm->nk", ev.B[idx], hold) - ev.Rw[idx]

        def line(idx: NDArray[np.int_], twist: FloatArray) -> Line[Chord]:
            return self.line(ev, q, p, task, idx, twist)

        iterations, converged = damped_newton(
            ev,
            (q, p),
            task,
            system=system,
            line=line,
            why_invalid=lambda k: "at the start: " + self.chord_reason(ev, k, L0[k]),
            why_stalled=lambda k: self.chord_reason(ev, k, L0[k]),
        )
        K = ev.J.transpose(0, 2, 1) @ ev.S @ ev.J  # dR/dq with the lengths held
        nan = ~converged
        return (
            held_result(ev, K, q, task, converged, iterations, self.model.name),
            Branch(np.where(nan[:, None], np.nan, p), ev.attach),
        )

    def start_tensions(self, task: Task, q: FloatArray, p0: FloatArray | None) -> FloatArray:
        """The chord tensions ``(n, m)`` [N] the usable samples start from (NaN for the others)."""
        ok, n, m = task.ok, len(task.L0), self.robot.num_cables
        p = np.full((n, m), np.nan)
        idx = np.flatnonzero(ok)
        if idx.size:
            pk = np.full((idx.size, m), np.nan) if p0 is None else np.array(p0[idx])
            cold = ~(pk > 0).all(axis=1) | ~np.isfinite(pk).all(axis=1)
            if cold.any():
                pk[cold] = self.chord_start(q[idx[cold]], task.w_ext[idx[cold]])
            p[idx] = pk
        return p

    def first_evaluation(self, task: Task, q: FloatArray, p: FloatArray) -> Chord:
        """The residual at the starts of the usable samples (empty rows for the others)."""
        L0, w_ext, idx = task.L0, task.w_ext, np.flatnonzero(task.ok)
        n = len(L0)
        if idx.size == n:
            return self.evaluate(q, p, L0, w_ext)
        ev = Chord.empty(n, self.robot.num_cables, self.robot.nv)
        if idx.size:
            ev.put(idx, self.evaluate(q[idx], p[idx], L0[idx], w_ext[idx]))
        return ev

    def line(
        self,
        ev: Chord,
        q: FloatArray,
        p: FloatArray,
        task: Task,
        idx: NDArray[np.int_],
        twist: FloatArray,
    ) -> Line[Chord]:
        """The step of samples ``idx`` along ``twist`` ``(k, 6)``, its tensions holding the lengths.

        The merit: the wrench residual and the force the length gaps stand
        for (|dF/dp| / |dU/dp| per cable), scaled at the current iterate.
        """
        L0, w_ext = task.L0, task.w_ext
        D, gap, Rw = ev.D[idx], ev.gap[idx], ev.Rw[idx]
        dp = -(gap / D) - np.einsum("nmk,nk->nm", ev.C[idx], twist) / D
        dq = solve_each(ev.J[idx], twist)
        pk = p[idx]
        y = 1.0 / (pk * pk)
        dy = -2.0 * dp / (pk * pk * pk)
        weight = 1.0 / np.abs(D)

        def trial(rows: NDArray[np.int_], alpha: FloatArray) -> Trial[Chord]:
            sub = idx[rows]
            y_t = y[rows] + alpha[:, None] * dy[rows]
            with np.errstate(all="ignore"):
                p_t = np.where(y_t > 0, 1.0 / np.sqrt(y_t), np.nan)
            q_t = self.platform.space.integrate(q[sub], alpha[:, None] * dq[rows])
            tr = self.evaluate(q_t, p_t, L0[sub], w_ext[sub])
            return Trial((q_t, p_t), tr, np.hypot(row_norm(tr.Rw), row_norm(weight[rows] * tr.gap)))

        return Line(np.hypot(row_norm(Rw), row_norm(weight * gap)), trial)

    def chord_start(self, qs: FloatArray, w_ext: FloatArray) -> FloatArray:
        """Chord tensions ``(n, m)`` [N] to start from at poses ``qs``: the first-order sag.

        The minimum-norm tensions of straight cables that balance the weight
        and ``wrench`` at ``qs`` while each also carries half its own weight
        at the attachment (``CableModel.weight_share``, as inverse dynamics
        starts), at least 1 % of the load per cable (and above the
        catenary's slack limit).
        """
        model, platform = self.model, self.platform
        geo = self.robot.platform_geometry(qs, jacobian=False)
        d = geo.anchor - geo.attach
        chord = row_norm(d)
        u = d / chord[..., None]
        W = np.concatenate([u, np.cross(geo.lever, u)], axis=2)  # (n, m, 6)
        share = model.weight_share(geo.anchor, geo.attach)  # (n, m) [N] down at B
        lx, ly = geo.lever[..., 0], geo.lever[..., 1]
        hang = np.stack([0 * share, 0 * share, -share, -ly * share, lx * share, 0 * share], -1)
        load = -(platform.weight_wrench(geo.lever, qs)[0] + w_ext + hang.sum(axis=1))
        with np.errstate(all="ignore"):
            G = W.transpose(0, 2, 1) @ W
            t = np.einsum("nmk,nk->nm", W, solve_each(G, load))
            load_norm = row_norm(platform.weight) + row_norm(w_ext[:, :3])
            floor = 0.01 * load_norm[:, None] / d.shape[1]
            floor = np.maximum(floor, 2.0 * model.minimum_parameter(geo.anchor, geo.attach))
            return np.asarray(np.maximum(np.where(np.isfinite(t), t, 0.0), floor))

    def chord_reason(self, ev: Chord, k: int, L0: FloatArray) -> str:
        """Name the cable that keeps sample k from an equilibrium, with its values."""
        names = self.robot.cable_names
        chords = ev.chords[k]
        inextensible = ~np.isfinite(self.model.ea)
        short = inextensible & (L0 <= chords)
        if short.any():
            i = int(np.argmax(np.where(short, chords - L0, -np.inf)))
            return (
                f"cable {names[i]!r}: unstretched length {L0[i]:.9g} m is not longer than its "
                f"chord {chords[i]:.9g} m at the last iterate (an inextensible catenary must be)"
            )
        if not ev.state_valid[k].all():
            i = int(np.argmin(ev.state_valid[k]))
            return (
                f"cable {names[i]!r} has no defined catenary at the last iterate (unstretched "
                f"length {L0[i]:.9g} m, chord {chords[i]:.9g} m)"
            )
        return largest_tension(self.robot, ev.tensions[k])
