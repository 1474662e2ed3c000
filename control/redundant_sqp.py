"""Redundant robots with nonlinear cables: a globalised SQP on the chord tensions.

Per sample, with p the chord tensions (one per cable, the cable model's
parameter), T_i(p_i) the attachment-end tension and c_i(p_i) the generalized
force of cable i, the problem is

    min  f(p) = 1/2 sum_i T_i(p_i)^2
    s.t. r(p) = sum_i c_i(p_i) - tau = 0,    a_i <= p_i <= b_i.

**The box.** A heavy cable's end tensions are not monotone in p: below a
turning point ``p_turn`` (where dT/dp = 0) the cable sags so far that its own
weight raises the tension again, and paying cable out *raises* the tension
(a tension controller there pulls the wrong way). The solve keeps every
cable on the taut branch p >= p_turn, where both end tensions rise with p;
the bounds ``t_min <= T_B, T_A <= t_max`` are then exactly the interval
``[a_i, b_i]`` of p (:func:`taut_intervals`: bracketed 1-D root solves of the
cable model, no linearisation). An empty interval proves the pose
infeasible for that cable alone.

**Phase 1** finds a point of the box with r(p) = 0: bounded Levenberg-
Marquardt, each step the QP ``min |r + J dp|^2 + mu |dp|^2`` over the box
with a backtracking line search on |r|. If it stalls at r* != 0 the
separable structure gives a proof: with v = r*, psi(p) = v . r(p) =
sum_i v . c_i(p_i) - v . tau is a sum of 1-D functions, and when each
v . c_i attains its minimum over [a_i, b_i] at p*_i (checked on
:data:`CERTIFICATE_POINTS` points per cable, with the sampling error bounded
from the second differences), psi > 0 on the whole box, so no p balances
the wrench: only then does the reason blame a bound (the cable whose bound
carries the largest multiplier v . J_i). A stall without that proof is
restarted from the better grid points, and reported as not proven if it
stalls again.

**Phase 2** is a feasible SQP from phase 1's point: the QP ``min 1/2 dp^T
H dp + grad f . dp`` s.t. ``J dp = -r`` and the box, with H the exact
Lagrangian Hessian (diagonal: every cable's force depends on its own p
only; its derivatives along p by one forward difference, clipped below to
keep the QP convex), then a backtracking line search on f in which every
trial point is first restored to r = 0 by phase 1's steps (a second-order
correction: the full step is kept near the solution, so convergence stays
quadratic). Converged when the KKT conditions hold: primal feasibility
``|r| <= tol |tau|`` and the box (by construction), stationarity and the
multiplier signs of the bounds to :data:`KKT_TOL` relative to ``|grad f|``
(complementarity holds by construction: a bound's multiplier is nonzero
only at that bound). A feasible point that runs out of iterations before
the KKT test passes is still a solution of the balance within the bounds
and is returned as feasible.

Every operation is per sample (row-wise numpy, per-sample LAPACK and QP
solves), so a sample's result does not depend on the rest of its batch.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np
from scipy.optimize import linprog, lsq_linear

from cablekit.arrays import BoolArray, FloatArray, IntArray
from cablekit.control.cable_forces import CableForces, PlatformCables
from cablekit.control.tension_distribution import TensionDistributor
from cablekit.kinematics.cables import CableModel, CableState

__all__ = ["KKT_TOL", "Intervals", "Outcome", "solve_redundant", "taut_intervals"]


#: Stationarity tolerance relative to the largest |d f / d p_i| [-]. A step
#: that cuts a stationarity error s lowers f by ~ s^2 / (2 h): with f known to
#: ~1e-14 relative (and the equilibrium held to tol = 1e-10 along the line
#: search), errors below ~sqrt(1e-13) ~ 3e-7 of |grad f| are beyond what the
#: line search can resolve, so the test asks for 1e-6.
KKT_TOL = 1e-6
#: Relative width at which a bracketed 1-D root solve stops [-].
ROOT_TOL = 1e-13
#: Iterations of a bracketed 1-D root solve (Illinois; ~10 are typical).
ROOT_ITERATIONS = 100
#: Levenberg-Marquardt damping relative to the mean squared Jacobian entry
#: [-]: each step cuts the residual by ~ this over sigma_min^2 / |J|^2.
LM_DAMPING = 1e-10
#: Relative decrease of |r|^2 in a step below which phase 1 hands over to the certificate.
SLOW_PHASE1 = 1e-2
#: Halvings of a step in either line search.
MAX_HALVINGS = 12
#: Restoration steps of a phase-2 trial point.
RESTORATIONS = 4
#: Sample points per cable of the infeasibility certificate.
CERTIFICATE_POINTS = 48
#: Sub-boxes the infeasibility proof may test (a heavy cable's curved force range).
BRANCH_BOXES = 24
#: Restarts of phase 1 from a failed certificate's better points.
RESTARTS = 3
#: Lower clip of the Hessian diagonal relative to max_i g_i^2 [-].
HESSIAN_FLOOR = 1e-3
#: Lambda = w c / 2p of the slackest cable the turning-point search looks at [-].
_SLACK_START = 120.0
#: Lambda of the tautest end of that bracket [-] (widened if no turn is found).
_TAUT_START = 0.1


class Intervals(NamedTuple):
    """The chord-tension box of every cable (leading axes ``(n, m)``).

    Attributes:
        lower: a_i [N]: the taut branch's start or where a tension reaches t_min.
        upper: b_i [N]: where a tension reaches t_max (inf without one).
        turn: p_turn [N], the taut branch's start (least tension).
        lower_kind: What sets ``lower``: 0 the turning point, 1 t_min at the
            attachment end, 2 t_min at the anchor end.
        upper_kind: What sets ``upper``: 1 t_max at the attachment end, 2 at
            the anchor end, 0 no upper bound.
        least: ``(n, m, 2)`` the end tensions at ``turn`` (attachment, anchor) [N].
    """

    lower: FloatArray
    upper: FloatArray
    turn: FloatArray
    lower_kind: IntArray
    upper_kind: IntArray
    least: FloatArray


class Outcome(NamedTuple):
    """What :func:`solve_redundant` found.

    Attributes:
        parameters: ``(n, m)`` chord tensions [N]; NaN where none were found.
        solved: ``(n,)`` True where the parameters balance the wrench within the box.
        reasons: Why, for the samples that are not solved.
        iterations: ``(n,)`` phase-1 plus phase-2 iterations.
        converged: ``(n,)`` True where the KKT test passed.
    """

    parameters: FloatArray
    solved: BoolArray
    reasons: dict[int, str]
    iterations: IntArray
    converged: BoolArray


# -- 1-D root solves on the cable model ---------------------------------------------


def _illinois(
    fun: Callable[[FloatArray, IntArray], FloatArray],
    left: FloatArray,
    right: FloatArray,
    f_left: FloatArray,
    f_right: FloatArray,
    f_tol: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Bracket ``[x, y]`` of a sign change of ``fun`` (f(x) < 0 <= f(y)), entry by entry.

    Illinois regula falsi with bisection where the secant is unusable; NaN
    values of ``fun`` count as negative. Entries stop when the bracket is
    narrower than :data:`ROOT_TOL` relative. ``fun(x, rows)`` evaluates the
    rows ``rows`` of the batch (those with an open entry) at ``x`` (their values).
    With ``f_tol``, an entry whose |f(x)| <= f_tol also stops, with x = y.
    """
    a, b, fa, fb = left.copy(), right.copy(), f_left.copy(), f_right.copy()
    side = np.zeros(a.shape, dtype=np.int8)
    for _ in range(ROOT_ITERATIONS):
        open_ = (b - a) > ROOT_TOL * np.maximum(np.abs(a), np.abs(b))
        if not open_.any():
            break
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            x = (a * fb - b * fa) / (fb - fa)
        mid = 0.5 * (a + b)
        x = np.where((x > a) & (x < b), x, mid)
        rows = np.flatnonzero(open_.any(axis=1))
        fx = np.zeros(a.shape)
        fx[rows] = fun(x[rows], rows)
        fx = np.where(np.isnan(fx), -np.inf, fx)
        if f_tol is not None:
            hit = open_ & (np.abs(fx) <= f_tol)
            a, b = np.where(hit, x, a), np.where(hit, x, b)
            open_ &= ~hit
        up = open_ & (fx >= 0)
        down = open_ & (fx < 0)
        # Illinois: halve the stale end's value when the same end moves twice
        fa = np.where(up & (side == 1) & np.isfinite(fa), 0.5 * fa, fa)
        fb = np.where(down & (side == -1), 0.5 * fb, fb)
        b, fb = np.where(up, x, b), np.where(up, fx, fb)
        a, fa = np.where(down, x, a), np.where(down, fx, fa)
        side = np.where(up, 1, np.where(down, -1, side)).astype(np.int8)
    return a, b


def _stacked(x: FloatArray, k: int) -> FloatArray:
    return np.concatenate([x] * k, axis=1)


def taut_intervals(
    model: CableModel, anchor: FloatArray, attach: FloatArray, lo: FloatArray, hi: FloatArray
) -> Intervals:
    """The box ``[a_i, b_i]`` of chord tensions on the taut branch within the bounds.

    Args:
        model: The (heavy) cable model.
        anchor: A ``(n, m, 3)`` [m].
        attach: B ``(n, m, 3)`` [m].
        lo: t_min ``(m,)`` [N].
        hi: t_max ``(m,)`` [N] (inf allowed).

    Returns:
        The :class:`Intervals`; ``lower > upper`` where no chord tension keeps
        both ends within the bounds.
    """
    n, m = anchor.shape[:2]
    floor = model.minimum_parameter(anchor, attach)  # w c / 600
    A2, B2 = _stacked(anchor, 2), _stacked(attach, 2)
    model2 = model.for_spans(np.tile(np.arange(m), 2))  # every cable twice

    def slope(u: FloatArray, rows: IntArray | None = None) -> FloatArray:  # d T / d log p
        st = model2.state(
            A2 if rows is None else A2[rows], B2 if rows is None else B2[rows], np.exp(u)
        )
        g = np.concatenate([st.dtension[:, :m], st.danchor_tension[:, m:]], axis=1)
        return np.asarray(g * np.exp(u))

    # the turning point of each end's tension, in u = log p
    left = np.log(_stacked(floor * (300.0 / _SLACK_START), 2))
    right = np.log(_stacked(floor * (300.0 / _TAUT_START), 2))
    g_left, g_right = slope(left), slope(right)
    for _ in range(8):  # widen toward taut until the tension rises (a long vertical run)
        short = ~(g_right > 0)
        if not short.any():
            break
        right = np.where(short, right + np.log(100.0), right)
        g_right = np.where(short, slope(right), g_right)
    g_left = np.where(np.isnan(g_left), -np.inf, g_left)
    rising = g_left >= 0  # no turn in the bracket: the tension rises from its slack end
    _, u_turn = _illinois(slope, left, right, np.where(rising, -1.0, g_left), g_right)
    u_turn = np.where(rising, left, u_turn)
    turn = np.maximum(np.exp(u_turn[:, :m]), np.exp(u_turn[:, m:]))

    A4, B4 = _stacked(anchor, 4), _stacked(attach, 4)
    model4 = model.for_spans(np.tile(np.arange(m), 4))
    target = np.concatenate(
        [np.broadcast_to(x, (n, m)) for x in (lo, lo, hi, hi)], axis=1
    )  # attachment lo, anchor lo, attachment hi, anchor hi
    end_b = np.zeros(4 * m, dtype=bool)
    end_b[:m] = end_b[2 * m : 3 * m] = True

    def excess(p: FloatArray, rows: IntArray | None = None) -> FloatArray:  # T - target
        if rows is None:
            st, goal = model4.state(A4, B4, p), target
        else:
            st, goal = model4.state(A4[rows], B4[rows], p), target[rows]
        return np.asarray(np.where(end_b, st.tension, st.anchor_tension) - goal)

    start = _stacked(turn, 4)
    f_start = excess(start)
    least = np.stack([f_start[:, :m] + lo, f_start[:, m : 2 * m] + lo], axis=-1)
    finite = np.isfinite(target)
    need = finite & (f_start < 0)
    right4 = 2.0 * np.maximum(start, np.where(finite, target, 0.0)) + 1.0
    f_right4 = excess(right4)
    for _ in range(60):
        short = need & ~(f_right4 >= 0)
        if not short.any():
            break
        right4 = np.where(short, 4.0 * right4, right4)
        f_right4 = np.where(short, excess(right4), f_right4)
    # a tension within 1e-12 of its bound is the root (the results' bound tolerance is 1e-9)
    below, above = _illinois(
        excess, start, right4, np.where(need, f_start, -1.0), np.where(need, f_right4, 1.0),
        1e-12 * np.maximum(np.abs(np.where(finite, target, 1.0)), 1.0),
    )  # fmt: skip
    root_lo = np.where(need, above, start)  # first p with T >= target (from the turn)
    root_hi = np.where(need, below, start)  # last p with T < target
    a_b, a_a = root_lo[:, :m], root_lo[:, m : 2 * m]
    lower = np.maximum(turn, np.maximum(a_b, a_a))
    lower_kind = np.where(lower == turn, 0, np.where(a_b >= a_a, 1, 2))
    hi_b, hi_a = root_hi[:, 2 * m : 3 * m], root_hi[:, 3 * m :]
    over_b, over_a = f_start[:, 2 * m : 3 * m] > 0, f_start[:, 3 * m :] > 0
    hi_b = np.where(np.isfinite(hi), np.where(over_b, -np.inf, hi_b), np.inf)
    hi_a = np.where(np.isfinite(hi), np.where(over_a, -np.inf, hi_a), np.inf)
    upper = np.minimum(hi_b, hi_a)
    upper_kind = np.where(np.isinf(upper) & (upper > 0), 0, np.where(hi_b <= hi_a, 1, 2))
    return Intervals(lower, upper, turn, lower_kind, upper_kind, least)


# -- the problem at a subset of samples ---------------------------------------------


class _Eval(NamedTuple):
    """The model at parameters p of some samples."""

    state: CableState
    r: FloatArray  # (k, nv) residual [N, N m]
    err: FloatArray  # (k,) |r|
    valid: BoolArray  # (k,)


def _evaluate(model: CableModel, sub: CableForces, tau: FloatArray, p: FloatArray) -> _Eval:
    state = model.state(sub.anchor, sub.attach, p)
    r = sub.generalized(state) - tau
    err = np.sqrt(np.einsum("nk,nk->n", r, r))
    valid = state.valid.all(axis=1) & np.isfinite(err)
    return _Eval(state, r, err, np.asarray(valid))


def _per_cable(sub: CableForces, state: CableState) -> FloatArray:
    """Generalized force of every cable alone, ``(k, nv, m)``."""
    if isinstance(sub, PlatformCables):
        return np.asarray(sub.jt @ sub.cartesian(state.force))
    return np.asarray(
        np.einsum("nsvk,nsk->nvs", sub.jt_attach, state.force)
        + np.einsum("nsvk,nsk->nvs", sub.jt_anchor, state.anchor_force)
    )


class _QP:
    """The box-constrained QPs of both phases, solved by one tension distributor each."""

    def __init__(self, m: int, nv: int) -> None:
        self.m, self.nv = m, nv
        self.sqp = TensionDistributor(m, -np.inf, np.inf)

    def least_squares(
        self, J: FloatArray, r: FloatArray, low: FloatArray, high: FloatArray
    ) -> tuple[FloatArray, FloatArray, BoolArray]:
        """A Gauss-Newton step within low <= d <= high: (d, r + J d, solved).

        The least-norm d with J d = -r where the box allows one (the QP of
        unit weights), else min |r + J d|^2 + mu |d|^2 over the box.
        """
        k, nv, m = J.shape
        exact = self.sqp.solve(J, -r, bounds=(low, high))
        d = np.clip(exact.tensions, low, high)
        ok = np.asarray(exact.feasible & np.isfinite(d).all(axis=1))
        for j in np.flatnonzero(~ok).tolist():
            d[j], ok[j] = _bounded_least_squares(J[j], r[j], low[j], high[j])
        return d, r + np.einsum("nvm,nm->nv", J, d), ok

    def newton(
        self,
        J: FloatArray,
        r: FloatArray,
        grad: FloatArray,
        h: FloatArray,
        low: FloatArray,
        high: FloatArray,
    ) -> tuple[FloatArray, BoolArray]:
        """Solve min 1/2 sum h_i d_i^2 + grad . d s.t. J d = -r, low <= d <= high: (d, solved)."""
        root = np.sqrt(h)
        shift = grad / h  # z = sqrt(h) (d + shift)
        W = J / root[:, None, :]
        w = -r + np.einsum("nvm,nm->nv", J, shift)
        sol = self.sqp.solve(W, w, bounds=(root * (low + shift), root * (high + shift)))
        d = np.clip(sol.tensions / root - shift, low, high)
        return d, np.asarray(sol.feasible & np.isfinite(d).all(axis=1))


def _bounded_least_squares(
    J: FloatArray, r: FloatArray, low: FloatArray, high: FloatArray
) -> tuple[FloatArray, bool]:
    """Solve min |r + J d|^2 + mu |d|^2 s.t. low <= d <= high for one sample (scipy's BVLS)."""
    nv, m = J.shape
    mu = LM_DAMPING * float(np.einsum("vm,vm->", J, J)) / (nv * m)
    A = np.vstack([J, np.sqrt(mu if mu > 0 else 1.0) * np.eye(m)])
    rhs = np.concatenate([-r, np.zeros(m)])
    try:
        sol = lsq_linear(A, rhs, bounds=(low, high), method="bvls", tol=1e-14)
    except (ValueError, np.linalg.LinAlgError):
        return np.zeros(m), False
    d = np.clip(sol.x, low, high)
    return d, bool(np.isfinite(d).all())


def _kkt(
    J: FloatArray, grad: FloatArray, p: FloatArray, a: FloatArray, b: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """KKT error of the NLP at p relative to max |grad| and the multipliers lambda ``(k, nv)``.

    lambda solves the stationarity of the cables off their bounds in the
    least-squares sense (grad_F + J_F^T lambda = 0); a cable at a bound then
    needs a multiplier grad_i + J_i . lambda of the right sign (>= 0 at its
    lower bound, <= 0 at its upper one).
    """
    slack = 1e-10 * np.maximum(np.abs(p), 1.0)
    at_low, at_high = p - a <= slack, b - p <= slack
    free = ~(at_low | at_high)
    Jf = J * free[:, None, :]
    M = np.einsum("nkm,njm->nkj", Jf, Jf)
    ridge = np.maximum(1e-14 * np.trace(M, axis1=1, axis2=2), 1e-300)
    M = M + ridge[:, None, None] * np.eye(M.shape[1])
    lam = -np.linalg.solve(M, np.einsum("nkm,nm->nk", Jf, grad)[..., None])[..., 0]
    s = grad + np.einsum("nkm,nk->nm", J, lam)
    err = np.where(free, np.abs(s), np.where(at_low, np.maximum(-s, 0.0), np.maximum(s, 0.0)))
    size = np.maximum(np.abs(grad).max(axis=1), 1e-300)
    return err.max(axis=1) / size, lam


def _hessian(
    model: CableModel,
    sub: CableForces,
    ev: _Eval,
    J: FloatArray,
    p: FloatArray,
    lam: FloatArray,
) -> FloatArray:
    """Diagonal of the Lagrangian Hessian, g^2 + T g' + lambda . J_i', clipped to stay convex."""
    T, g = ev.state.tension, ev.state.dtension
    step = 1e-6 * np.maximum(np.abs(p), 1.0)
    ahead = model.state(sub.anchor, sub.attach, p + step)
    dJ = (sub.matrix(ahead) - J) / step[:, None, :]
    dg = (ahead.dtension - g) / step
    h = g * g + T * dg + np.einsum("nk,nkm->nm", lam, dJ)
    size = np.maximum((g * g).max(axis=1, keepdims=True), 1e-300)
    h = np.where(np.isfinite(h), h, size)
    return np.asarray(np.clip(h, HESSIAN_FLOOR * size, 1e6 * size))


# -- phase 1: a balanced point in the box --------------------------------------------


class _Phase1(NamedTuple):
    p: FloatArray
    found: BoolArray
    stalled: BoolArray  # a stationary point of |r| with r != 0
    iterations: IntArray


def _feasible_point(
    model: CableModel,
    cables: CableForces,
    tau: FloatArray,
    goal: FloatArray,
    p: FloatArray,
    a: FloatArray,
    b: FloatArray,
    qp: _QP,
    max_iterations: int,
) -> _Phase1:
    """Bounded Levenberg-Marquardt on |r(p)| from p (clipped into the box) to |r| <= goal."""
    n = len(p)
    p = np.clip(p, a, b)
    found = np.zeros(n, dtype=bool)
    stalled = np.zeros(n, dtype=bool)
    iterations = np.zeros(n, dtype=int)
    open_ = np.ones(n, dtype=bool)
    for it in range(max_iterations + 1):
        idx = np.flatnonzero(open_)
        if idx.size == 0:
            break
        sub = cables.take(idx)
        ev = _evaluate(model, sub, tau[idx], p[idx])
        done = ev.valid & (ev.err <= goal[idx])
        found[idx[done]] = True
        stalled[idx[~ev.valid]] = True
        go = ev.valid & ~done
        if it == max_iterations:
            break
        open_[idx[~go]] = False
        idx, sub = idx[go], sub.take(np.flatnonzero(go))
        if idx.size == 0:
            break
        r, err = ev.r[go], ev.err[go]
        J = sub.matrix(CableState._make(x[go] for x in ev.state))
        d, e, ok = qp.least_squares(J, r, a[idx] - p[idx], b[idx] - p[idx])
        pred = err * err - np.einsum("nk,nk->n", e, e)
        moving = ok & (pred > 1e-14 * err * err)
        stalled[idx[~moving]] = True
        open_[idx[~moving]] = False
        idx, d, pred, err, sub = (
            idx[moving], d[moving], pred[moving], err[moving], sub.take(np.flatnonzero(moving))
        )  # fmt: skip
        accepted, err_new = _backtrack_residual(
            model, sub, tau[idx], p[idx], d, a[idx], b[idx], err, pred
        )
        iterations[idx] += 1
        ok_new = np.isfinite(accepted).all(axis=1)
        p[idx[ok_new]] = accepted[ok_new]
        # slow progress (Gauss-Newton on a residual that cannot vanish converges
        # linearly): the certificate decides, its LP needs no stationary point
        slow = ~ok_new | (err_new > goal[idx]) & (err_new**2 > (1.0 - SLOW_PHASE1) * err**2)
        stalled[idx[slow]] = True
        open_[idx[slow]] = False
    return _Phase1(p, found, stalled & ~found, iterations)


def _backtrack_residual(
    model: CableModel,
    sub: CableForces,
    tau: FloatArray,
    p: FloatArray,
    d: FloatArray,
    a: FloatArray,
    b: FloatArray,
    err: FloatArray,
    pred: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """The point p + alpha d with |r|^2 down by 1e-4 alpha of the predicted decrease.

    Returns the point (NaN rows where no step is accepted) and its |r|.
    """
    out = np.full(p.shape, np.nan)
    out_err = np.full(len(p), np.nan)
    alpha = np.ones(len(p))
    pending = np.arange(len(p))
    for _ in range(MAX_HALVINGS + 1):
        if pending.size == 0:
            break
        trial = np.clip(p[pending] + alpha[pending, None] * d[pending], a[pending], b[pending])
        ev = _evaluate(model, sub.take(pending), tau[pending], trial)
        target = err[pending] ** 2 - 1e-4 * alpha[pending] * pred[pending]
        good = ev.valid & (ev.err**2 <= target)
        out[pending[good]], out_err[pending[good]] = trial[good], ev.err[good]
        pending = pending[~good]
        alpha[pending] *= 0.5
    return out, out_err


# -- the certificate of infeasibility -----------------------------------------------


def _certify(
    model: CableModel,
    cables: CableForces,
    tau: FloatArray,
    p: FloatArray,
    a: FloatArray,
    b: FloatArray,
    branch: bool,
) -> tuple[BoolArray, FloatArray, FloatArray, FloatArray]:
    """Which stalled samples are proven infeasible; restart points; v; and the blame weights.

    Every cable's generalized force c_i(p_i) is sampled at
    :data:`CERTIFICATE_POINTS` chord tensions over its interval (and at
    p*_i); the LP max_v sum_i min_k v . c_i(p_ik) - v . tau, |v|_inf <= 1,
    finds the best separating direction. When its optimum exceeds the
    sampling error (second differences / 8 per cable, the gap between a
    smooth curve and its samples) no p in the box balances tau: proven. The
    LP's multipliers give each cable a convex weighting of its samples,
    whose mean is the restart point when the proof fails. The blame weight
    of a cable is how much the LP gains per unit of room at the bound where
    its minimum sits (0 where it sits inside). With ``branch``, a sample
    the whole box cannot prove is split (:func:`_branch`).
    """
    k_n, m = p.shape
    grid, c, end_slope, gap, _ = _samples(model, cables, p, a, b)
    # the cheap try first: v = r(p*), the steepest direction of |r| where phase 1 stopped
    r = _evaluate(model, cables, tau, p).r
    proven = np.zeros(k_n, dtype=bool)
    better = p.copy()
    vs = np.zeros(tau.shape)
    weight = np.zeros(p.shape)
    reach = np.zeros(p.shape)
    for n in range(k_n):
        if not np.isfinite(c[n]).all():
            continue
        size = np.abs(r[n]).max()
        if size > 0 and np.isfinite(size):
            v = r[n] / size
            rising = np.isfinite(b[n]) | (np.einsum("k,km->m", v, end_slope[n]) >= 0)
            if rising.all() and _separates(v, c[n], tau[n], gap[n]):
                proven[n], vs[n] = True, v
                weight[n] = _blame(np.einsum("k,kmj->mj", v, c[n]), grid[n], a[n], b[n])
                continue
        ok, v, mu = _separating_plane(c[n], tau[n], end_slope[n], np.isfinite(b[n]))
        if not ok:
            continue
        reach[n], mu = mu[:, -1], mu[:, :-1]
        proven[n] = _separates(v, c[n], tau[n], gap[n])
        if not proven[n] and branch:
            proven[n] = _branch(model, cables.take(np.array([n])), tau[n], p[n], a[n], b[n])
        vs[n] = v
        weight[n] = _blame(np.einsum("k,kmj->mj", v, c[n]), grid[n], a[n], b[n])
        total = mu.sum(axis=1)
        mean = (mu * grid[n]).sum(axis=1) / np.where(total > 0, total, 1.0)
        better[n] = np.where(total > 0, np.clip(mean, a[n], b[n]), p[n])
    # a cable that binds only at the open end of its range would need unbounded tension
    return proven, better, vs, np.where((weight > 0).any(axis=1, keepdims=True), weight, -reach)


def _separates(v: FloatArray, c: FloatArray, tau: FloatArray, gap: FloatArray) -> bool:
    """Whether v . r > 0 on the whole box: sum_i min_k v . c_i(p_ik) - v . tau beats the gaps."""
    phi = np.einsum("k,kmj->mj", v, c)
    value = phi.min(axis=1).sum() - v @ tau
    rounding = 1e-12 * (np.abs(phi).max(axis=1).sum() + abs(v @ tau))
    return bool(value > gap.sum() + rounding)


def _blame(phi: FloatArray, grid: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    """Per cable, the gain per relative room at the bound where its v . c_i is least (else 0)."""
    lowest = np.take_along_axis(grid, phi.argmin(axis=1)[:, None], axis=1)[:, 0]
    at_low = lowest <= a * (1.0 + 1e-9)
    at_high = np.isfinite(b) & (lowest >= b * (1.0 - 1e-9))
    with np.errstate(invalid="ignore", divide="ignore"):
        rise_low = (phi[:, 2] - phi[:, 0]) / (grid[:, 2] - grid[:, 0]) * grid[:, 0]
        rise_high = (phi[:, -3] - phi[:, -1]) / (grid[:, -1] - grid[:, -3]) * grid[:, -1]
    out = np.where(at_low, np.maximum(rise_low, 0), np.where(at_high, np.maximum(rise_high, 0), 0))
    return np.asarray(np.where(np.isfinite(out), out, 0.0))


def _samples(
    model: CableModel, cables: CableForces, p: FloatArray, a: FloatArray, b: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Every cable's generalized force sampled over its interval, and the sampling error.

    Returns the sample points ``(k, m, K + 1)`` [N] (p included), the forces
    ``(k, nv, m, K + 1)``, d c_i / d p_i at the last sample ``(k, nv, m)``,
    the sampling error bound per cable ``(k, m)`` (linear interpolation errs
    by <= h^2 / 8 max |c''|, in the 1-norm over the rows since |v|_inf <= 1;
    c'' from the second divided differences around each gap) and each
    cable's bend over its whole interval, ``max |c''| (b - a)^2 / 8``
    (what splitting that interval gains).
    """
    K = CERTIFICATE_POINTS
    top = np.where(np.isfinite(b), b, 10.0 * np.maximum(np.maximum(a, p), 1.0))
    # dense at the lower end, where a heavy cable's force turns fastest (its least tension)
    ratio = np.linspace(0.0, 1.0, K) ** 3
    grid = a[..., None] + (top - a)[..., None] * ratio  # (k, m, K)
    grid[..., -1] = top
    grid = np.sort(np.concatenate([grid, np.clip(p, a, top)[..., None]], axis=-1), axis=-1)
    forces = []
    for j in range(K + 1):
        st = model.state(cables.anchor, cables.attach, grid[..., j])
        forces.append(_per_cable(cables, st))
    end_slope = cables.matrix(st)
    c = np.stack(forces, axis=-1)
    x = grid[:, None]
    dx, dx2 = np.diff(x, axis=-1), x[..., 2:] - x[..., :-2]  # p may repeat a sample: 0
    with np.errstate(invalid="ignore", divide="ignore"):
        slope_c = np.where(dx > 0, np.diff(c, axis=-1) / dx, 0.0)
        curv = np.where(dx2 > 0, 2.0 * np.abs(np.diff(slope_c, axis=-1)) / dx2, 0.0)
    curv = curv.sum(axis=1)  # (k, m, K - 1)
    bend = np.maximum(np.pad(curv, ((0, 0), (0, 0), (1, 0)), mode="edge"),
                      np.pad(curv, ((0, 0), (0, 0), (0, 1)), mode="edge"))  # fmt: skip
    gap = (np.diff(grid, axis=-1) ** 2 / 8.0 * bend).max(axis=-1)
    # beyond the last sample of an unbounded interval c_i = p u_i + d_i + e_i / p + ...: the
    # LP keeps v . c_i rising there, and the 1/p tail bends it by <= |c''(top)| top^2 / 2
    gap = gap + np.where(np.isfinite(b), 0.0, curv[..., -1] * top**2 / 2.0)
    whole = bend.max(axis=-1) * (top - a) ** 2 / 8.0
    return grid, c, end_slope, gap, whole


def _branch(
    model: CableModel,
    one: CableForces,
    tau: FloatArray,
    p: FloatArray,
    a: FloatArray,
    b: FloatArray,
) -> bool:
    """Prove one sample infeasible by splitting its box until every part has a separating plane.

    A long, strongly curved interval (a heavy cable) makes the convex hull of
    its forces much larger than the curve; halves of it are tighter. At most
    :data:`BRANCH_BOXES` LPs; False if some part is still open then.
    """
    boxes = [(a.copy(), b.copy())]
    for _ in range(BRANCH_BOXES):
        if not boxes:
            return True
        lo, hi = boxes.pop()
        pin = np.clip(p, lo, hi)
        grid, c, end_slope, gap, whole = _samples(model, one, pin[None], lo[None], hi[None])
        if not np.isfinite(c).all():
            return False
        ok, v, _ = _separating_plane(c[0], tau, end_slope[0], np.isfinite(hi))
        if ok and _separates(v, c[0], tau, gap[0]):
            continue
        i = int(np.argmax(whole[0]))
        top = hi[i] if np.isfinite(hi[i]) else grid[0, i, -1]
        mid = 0.5 * (lo[i] + top)
        left_hi, right_lo = hi.copy(), lo.copy()
        left_hi[i], right_lo[i] = mid, mid
        boxes += [(lo, left_hi), (right_lo, hi)]
    return not boxes


def _separating_plane(
    c: FloatArray, tau: FloatArray, end_slope: FloatArray, bounded: BoolArray
) -> tuple[bool, FloatArray, FloatArray]:
    """The LP of :func:`_certify` for one sample: (solved, v, multipliers ``(m, K + 1)``).

    The multipliers: of every sample (a convex weighting per cable), then of
    the open end of an unbounded interval (> 0: that cable would need an
    unbounded tension).
    """
    nv, m, K = c.shape
    # x = [v (nv), s (m)]: min v . tau - sum s  s.t.  s_i - v . c_i(p_ik) <= 0
    rows = np.zeros((m * K, nv + m))
    rows[:, :nv] = -c.transpose(1, 2, 0).reshape(m * K, nv)
    rows[np.arange(m * K), nv + np.repeat(np.arange(m), K)] = 1.0
    # an unbounded interval: v . c_i must not fall beyond the last sample
    open_end = np.flatnonzero(~bounded)
    extra = np.zeros((open_end.size, nv + m))
    extra[:, :nv] = -end_slope[:, open_end].T
    A = np.vstack([rows, extra])
    cost = np.concatenate([tau, -np.ones(m)])
    bounds = [(-1.0, 1.0)] * nv + [(None, None)] * m
    try:
        res = linprog(cost, A_ub=A, b_ub=np.zeros(len(A)), bounds=bounds, method="highs")
    except ValueError:
        return False, np.zeros(nv), np.zeros((m, K))
    if res.status != 0:
        return False, np.zeros(nv), np.zeros((m, K))
    marginals = np.abs(np.asarray(res.ineqlin.marginals))
    mu = marginals[: m * K].reshape(m, K)
    reach = np.zeros(m)
    reach[open_end] = marginals[m * K :]
    return True, np.asarray(res.x[:nv]), np.concatenate([mu, reach[:, None]], axis=1)


# -- phase 2: the optimum -------------------------------------------------------------


def _optimise(
    model: CableModel,
    cables: CableForces,
    tau: FloatArray,
    goal: FloatArray,
    p: FloatArray,
    a: FloatArray,
    b: FloatArray,
    qp: _QP,
    max_iterations: int,
) -> tuple[FloatArray, BoolArray, IntArray]:
    """Feasible SQP from balanced points p: (p, KKT converged, iterations)."""
    n = len(p)
    converged = np.zeros(n, dtype=bool)
    iterations = np.zeros(n, dtype=int)
    open_ = np.ones(n, dtype=bool)
    for it in range(max_iterations + 1):
        idx = np.flatnonzero(open_)
        if idx.size == 0:
            break
        sub = cables.take(idx)
        ev = _evaluate(model, sub, tau[idx], p[idx])
        J = sub.matrix(ev.state)
        T, g = ev.state.tension, ev.state.dtension
        grad = T * g
        kkt, lam = _kkt(J, grad, p[idx], a[idx], b[idx])
        done = ev.valid & (kkt <= KKT_TOL) & (ev.err <= goal[idx])
        converged[idx[done]] = True
        go = ev.valid & ~done
        if it == max_iterations:
            break
        open_[idx[~go]] = False
        if not go.any():
            break
        sel = np.flatnonzero(go)
        idx, sub = idx[go], sub.take(sel)
        ev = _Eval(
            CableState._make(x[sel] for x in ev.state), ev.r[sel], ev.err[sel], ev.valid[sel]
        )
        J, grad, lam, pk = J[sel], grad[sel], lam[sel], p[idx]
        h = _hessian(model, sub, ev, J, pk, lam)
        d, ok = qp.newton(J, ev.r, grad, h, a[idx] - pk, b[idx] - pk)
        d = np.where(ok[:, None], d, 0.0)
        f = 0.5 * np.einsum("nm,nm->n", T[sel], T[sel])
        slope = np.einsum("nm,nm->n", grad, d)
        new = _backtrack_objective(
            model, sub, tau[idx], goal[idx], pk, d, a[idx], b[idx], f, slope, qp
        )
        iterations[idx] += 1
        moved = np.isfinite(new).all(axis=1)
        p[idx[moved]] = new[moved]
        open_[idx[~moved]] = False  # no better balanced point: p stays a solution
    return p, converged, iterations


def _backtrack_objective(
    model: CableModel,
    sub: CableForces,
    tau: FloatArray,
    goal: FloatArray,
    p: FloatArray,
    d: FloatArray,
    a: FloatArray,
    b: FloatArray,
    f: FloatArray,
    slope: FloatArray,
    qp: _QP,
) -> FloatArray:
    """Balanced p + alpha d (restored to r = 0) with f down by Armijo's rule (NaN rows: none)."""
    out = np.full(p.shape, np.nan)
    alpha = np.ones(len(p))
    pending = np.arange(len(p))
    descent = np.minimum(slope, 0.0)
    for _ in range(MAX_HALVINGS + 1):
        if pending.size == 0:
            break
        trial = np.clip(p[pending] + alpha[pending, None] * d[pending], a[pending], b[pending])
        part = sub.take(pending)
        ev = _evaluate(model, part, tau[pending], trial)
        for _ in range(RESTORATIONS):
            fix = ev.valid & (ev.err > goal[pending])
            if not fix.any():
                break
            rows = np.flatnonzero(fix)
            J = part.take(rows).matrix(CableState._make(x[rows] for x in ev.state))
            dd, _, _ = qp.least_squares(J, ev.r[rows], a[pending][rows] - trial[rows],
                                        b[pending][rows] - trial[rows])  # fmt: skip
            trial[rows] = np.clip(trial[rows] + dd, a[pending][rows], b[pending][rows])
            ev = _evaluate(model, part, tau[pending], trial)
        T = ev.state.tension
        f_new = 0.5 * np.einsum("nm,nm->n", T, T)
        allowance = 1e-4 * alpha[pending] * descent[pending] + 1e-14 * f[pending]
        good = ev.valid & (ev.err <= goal[pending]) & (f_new <= f[pending] + allowance)
        good &= (trial != p[pending]).any(axis=1)
        out[pending[good]] = trial[good]
        pending = pending[~good]
        alpha[pending] *= 0.5
    return out


# -- the solve ------------------------------------------------------------------------


def solve_redundant(
    model: CableModel,
    cables: CableForces,
    tau: FloatArray,
    scale: FloatArray,
    start: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    names: Sequence[str],
    tol: float,
    max_iterations: int,
) -> Outcome:
    """The minimum-tension balance of every sample (module docstring).

    Args:
        model: The cable model.
        cables: The batch's cable geometry.
        tau: Generalized forces ``(n, nv)`` [N, N m].
        scale: ``(n,)`` |tau| (1 where 0) [N].
        start: Start parameters ``(n, m)`` [N] (NaN rows: start at the box's lower end).
        lo: t_min ``(m,)`` [N].
        hi: t_max ``(m,)`` [N].
        names: Cable names (for the reasons).
        tol: Relative equilibrium tolerance [-].
        max_iterations: Iterations of each phase.

    Returns:
        The :class:`Outcome`.
    """
    n, m = start.shape
    nv = tau.shape[1]
    box = taut_intervals(model, cables.anchor, cables.attach, lo, hi)
    a, b = box.lower, box.upper
    reasons: dict[int, str] = {}
    empty = ~(a <= b).all(axis=1)
    for k in np.flatnonzero(empty):
        reasons[int(k)] = _empty_reason(box, int(k), lo, hi, names)
    p = np.where(np.isfinite(start), start, a)
    goal = tol * scale
    solved = np.zeros(n, dtype=bool)
    iterations = np.zeros(n, dtype=int)
    qp = _QP(m, nv)
    todo = np.flatnonzero(~empty)
    for attempt in range(RESTARTS + 1):
        if todo.size == 0:
            break
        sub = cables.take(todo)
        one = _feasible_point(
            model, sub, tau[todo], goal[todo], p[todo], a[todo], b[todo], qp, max_iterations
        )
        p[todo] = one.p
        iterations[todo] += one.iterations
        solved[todo[one.found]] = True
        rest = ~one.found
        if not rest.any():
            break
        idx = todo[rest]
        residual = _evaluate(model, cables.take(idx), tau[idx], p[idx]).err / scale[idx]
        proven, better, v, blame = _certify(
            model, cables.take(idx), tau[idx], p[idx], a[idx], b[idx], attempt == RESTARTS
        )
        for j in np.flatnonzero(proven):
            reasons[int(idx[j])] = _proven_reason(
                box, int(idx[j]), p[idx[j]], blame[j], residual[j], lo, hi, names
            )
        retry = ~proven & (attempt < RESTARTS)
        for j in np.flatnonzero(~proven & ~retry):
            k = int(idx[j])
            reasons[k] = (
                f"no equilibrium within the tension bounds found in {iterations[k]} iterations "
                f"(the best point found leaves {residual[j]:.3g} of the wrench "
                "unbalanced); not proven infeasible, so no bound is to blame"
            )
        p[idx[retry]] = better[retry]
        todo = idx[retry]
    done = np.flatnonzero(solved)
    converged = np.zeros(n, dtype=bool)
    if done.size:
        p_opt, conv, it2 = _optimise(
            model, cables.take(done), tau[done], goal[done], p[done], a[done], b[done], qp,
            max_iterations,
        )  # fmt: skip
        p[done], converged[done] = p_opt, conv
        iterations[done] += it2
    p = np.where(solved[:, None], p, np.nan)
    return Outcome(p, solved, reasons, iterations, converged)


_ENDS = ("attachment", "anchor")


def _empty_reason(
    box: Intervals, k: int, lo: FloatArray, hi: FloatArray, names: Sequence[str]
) -> str:
    i = int(np.argmax(box.lower[k] - box.upper[k]))
    tb, ta = box.least[k, i]
    return (
        f"cable {names[i]!r}: no tension keeps both ends within {lo[i]:.6g} ... {hi[i]:.6g} N "
        f"at this pose (its least tensions are {tb:.6g} N at the attachment and {ta:.6g} N at "
        "the anchor; a slacker cable pulls harder under its own weight)"
    )


def _proven_reason(
    box: Intervals,
    k: int,
    p: FloatArray,
    weight: FloatArray,
    residual: float,
    lo: FloatArray,
    hi: FloatArray,
    names: Sequence[str],
) -> str:
    head = (
        "no tensions within the bounds balance the wrench: the best point found leaves "
        f"{residual:.3g} of it unbalanced and a separating plane proves that none do better"
    )
    if not (weight > 0).any():
        if (weight < 0).any():
            i = int(np.argmin(weight))
            return (
                f"{head}; cable {names[i]!r} would need an unbounded tension (outside the "
                "wrench-feasible workspace)"
            )
        return head + " (outside the wrench-feasible workspace)"
    i = int(np.argmax(weight))
    at_high = abs(box.upper[k, i] - p[i]) < abs(p[i] - box.lower[k, i])
    if at_high:
        end = _ENDS[int(box.upper_kind[k, i]) - 1]
        bound = f"its maximum {hi[i]:.6g} N at the {end} end"
    elif box.lower_kind[k, i] == 0:
        tb, ta = box.least[k, i]
        bound = (
            f"its least tension at this pose ({tb:.6g} N at the attachment, {ta:.6g} N at the "
            "anchor: a slacker cable pulls harder under its own weight)"
        )
    else:
        end = _ENDS[int(box.lower_kind[k, i]) - 1]
        bound = f"its minimum {lo[i]:.6g} N at the {end} end"
    more = int((weight > 0).sum()) - 1
    tail = f"; {more} more cable{'s' if more > 1 else ''} also bind" if more else ""
    return (
        f"{head}; the binding bound: cable {names[i]!r} at {bound}{tail} (outside the "
        "wrench-feasible workspace)"
    )
