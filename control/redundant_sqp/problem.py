"""The nonlinear program of a batch and the model evaluated at a subset of its samples.

Per sample, with p the chord tensions (one per cable), T_i(p_i) the
attachment-end tension and c_i(p_i) the generalized force of cable i:
``min 1/2 sum_i T_i(p_i)^2  s.t.  r(p) = sum_i c_i(p_i) - tau = 0,  a <= p <= b``.
:class:`Problem` holds what both phases of the solve share; ``take`` gives
the same problem at some of its samples.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from cablekit.arrays import BoolArray, FloatArray, IntArray
from cablekit.control.cable_forces import CableForces, PlatformCables
from cablekit.control.redundant_sqp.qp import BoxQPs
from cablekit.kinematics.cables import CableModel, CableState


class Problem(NamedTuple):
    """The minimum-tension balance of a batch (leading axis ``n``).

    Attributes:
        model: The cable model.
        cables: The batch's cable geometry.
        tau: ``(n, nv)`` generalized forces to balance [N, N m].
        goal: ``(n,)`` the largest |r| of a balanced point [N, N m].
        a: ``(n, m)`` lower ends of the chord-tension box [N].
        b: ``(n, m)`` upper ends [N] (inf allowed).
        qp: The box-constrained QPs of both phases.
        max_iterations: Iterations of each phase.
    """

    model: CableModel
    cables: CableForces
    tau: FloatArray
    goal: FloatArray
    a: FloatArray
    b: FloatArray
    qp: BoxQPs
    max_iterations: int

    def take(self, idx: IntArray) -> Problem:
        """The same problem at the samples ``idx``."""
        return self._replace(
            cables=self.cables.take(idx),
            tau=self.tau[idx],
            goal=self.goal[idx],
            a=self.a[idx],
            b=self.b[idx],
        )


class Evaluation(NamedTuple):
    """The model at parameters p of some samples."""

    state: CableState
    r: FloatArray  # (k, nv) residual [N, N m]
    err: FloatArray  # (k,) |r|
    valid: BoolArray  # (k,)

    def take(self, rows: IntArray) -> Evaluation:
        """The evaluation of the rows ``rows``."""
        return Evaluation(
            CableState._make(x[rows] for x in self.state),
            self.r[rows],
            self.err[rows],
            self.valid[rows],
        )


def evaluate(model: CableModel, sub: CableForces, tau: FloatArray, p: FloatArray) -> Evaluation:
    """The cable states, residual r(p) and its norm at ``p`` ``(k, m)`` [N]."""
    state = model.state(sub.anchor, sub.attach, p)
    r = sub.generalized(state) - tau
    err = np.sqrt(np.einsum("nk,nk->n", r, r))
    valid = state.valid.all(axis=1) & np.isfinite(err)
    return Evaluation(state, r, err, np.asarray(valid))


def per_cable(sub: CableForces, state: CableState) -> FloatArray:
    """Generalized force of every cable alone, ``(k, nv, m)``."""
    if isinstance(sub, PlatformCables):
        return np.asarray(sub.jt @ sub.cartesian(state.force))
    return np.asarray(
        np.einsum("nsvk,nsk->nvs", sub.jt_attach, state.force)
        + np.einsum("nsvk,nsk->nvs", sub.jt_anchor, state.anchor_force)
    )
