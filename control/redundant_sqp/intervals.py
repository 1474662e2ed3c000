"""The box: every cable's chord tensions on its taut branch within the tension bounds.

A heavy cable's end tensions are not monotone in its chord tension p: below
a turning point ``p_turn`` (where dT/dp = 0) the cable sags so far that its
own weight raises the tension again. :func:`taut_intervals` finds each
cable's turning point and the interval ``[a_i, b_i]`` of p on the taut branch
where both end tensions are within ``[t_min, t_max]``, by bracketed 1-D
root solves of the cable model (no linearisation).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from cablekit.arrays import FloatArray, IntArray
from cablekit.kinematics.cables import CableModel

#: Relative width at which a bracketed 1-D root solve stops [-].
ROOT_TOL = 1e-13
#: Iterations of a bracketed 1-D root solve (Illinois; ~10 are typical).
ROOT_ITERATIONS = 100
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
    turn = _turning_points(model, anchor, attach)
    f_start, root_lo, root_hi = _bound_roots(model, anchor, attach, lo, hi, turn)
    least = np.stack([f_start[:, :m] + lo, f_start[:, m : 2 * m] + lo], axis=-1)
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


def _turning_points(model: CableModel, anchor: FloatArray, attach: FloatArray) -> FloatArray:
    """p_turn ``(n, m)`` [N]: where the later of the two end tensions stops falling."""
    m = anchor.shape[1]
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
    return np.maximum(np.exp(u_turn[:, :m]), np.exp(u_turn[:, m:]))


def _bound_roots(
    model: CableModel,
    anchor: FloatArray,
    attach: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    turn: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Where each end tension crosses each bound on the taut branch.

    Columns in four blocks of m: attachment t_min, anchor t_min, attachment
    t_max, anchor t_max. Returns T - bound at the turn, the first p with
    T >= bound and the last p with T < bound (the turn where T starts above).
    """
    n, m = anchor.shape[:2]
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
    return f_start, root_lo, root_hi
