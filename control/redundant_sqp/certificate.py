"""The certificate of infeasibility: a separating plane proves no p in the box balances tau.

When phase 1 stalls at r* != 0, the separable structure gives a proof: with
a direction v, psi(p) = v . r(p) = sum_i v . c_i(p_i) - v . tau is a sum of
1-D functions, and when each v . c_i attains its minimum over [a_i, b_i]
at p*_i (checked on :data:`CERTIFICATE_POINTS` points per cable, with the
sampling error bounded from the second differences), psi > 0 on the whole
box, so no p balances the wrench: only then does the reason blame a bound
(the cable whose bound carries the largest multiplier v . J_i). v = r* is
tried first, then the best v of an LP over the samples; a long, curved
interval is split (:func:`_branch`) before the proof is given up.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.optimize import linprog

from cablekit.arrays import BoolArray, FloatArray
from cablekit.control.cable_forces import CableForces
from cablekit.control.redundant_sqp.problem import Problem, evaluate, per_cable
from cablekit.kinematics.cables import CableModel

#: Sample points per cable of the infeasibility certificate.
CERTIFICATE_POINTS = 48
#: Sub-boxes the infeasibility proof may test (a heavy cable's curved force range).
BRANCH_BOXES = 24


class Certificate(NamedTuple):
    """What the certificate found for the stalled samples (leading axis ``n``).

    Attributes:
        proven: ``(n,)`` True where no p in the box balances the wrench.
        better: ``(n, m)`` restart points [N] (the LP's weighted samples).
        v: ``(n, nv)`` the separating directions.
        blame: ``(n, m)`` per cable, the gain per room at its binding bound
            (> 0), or minus the weight of an unbounded interval's open end.
    """

    proven: BoolArray
    better: FloatArray
    v: FloatArray
    blame: FloatArray


def certify(problem: Problem, p: FloatArray, branch: bool) -> Certificate:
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

    Args:
        problem: The problem at the stalled samples.
        p: Where phase 1 stopped ``(n, m)`` [N].
        branch: Whether to split the boxes the whole box cannot prove.
    """
    model, cables, tau, a, b = problem.model, problem.cables, problem.tau, problem.a, problem.b
    k_n, m = p.shape
    grid, c, end_slope, gap, _ = _samples(model, cables, p, a, b)
    # the cheap try first: v = r(p*), the steepest direction of |r| where phase 1 stopped
    r = evaluate(model, cables, tau, p).r
    proven = np.zeros(k_n, dtype=bool)
    better = p.copy()
    vs = np.zeros(tau.shape)
    weight = np.zeros(p.shape)
    reach = np.zeros(p.shape)
    for n in range(k_n):
        if not np.isfinite(c[n]).all():
            continue
        one = _certify_one(problem, n, p[n], r[n], grid[n], c[n], end_slope[n], gap[n], branch)
        if one is not None:
            proven[n], vs[n], weight[n], reach[n], better[n] = one
    # a cable that binds only at the open end of its range would need unbounded tension
    blame = np.where((weight > 0).any(axis=1, keepdims=True), weight, -reach)
    return Certificate(proven, better, vs, blame)


def _certify_one(
    problem: Problem,
    n: int,
    p: FloatArray,
    r: FloatArray,
    grid: FloatArray,
    c: FloatArray,
    end_slope: FloatArray,
    gap: FloatArray,
    branch: bool,
) -> tuple[bool, FloatArray, FloatArray, FloatArray, FloatArray] | None:
    """Sample ``n``: (proven, v, blame weights, open-end weights, restart point); None: no LP."""
    tau, a, b = problem.tau[n], problem.a[n], problem.b[n]
    size = np.abs(r).max()
    if size > 0 and np.isfinite(size):
        v = r / size
        rising = np.isfinite(b) | (np.einsum("k,km->m", v, end_slope) >= 0)
        if rising.all() and _separates(v, c, tau, gap):
            blame = _blame(np.einsum("k,kmj->mj", v, c), grid, a, b)
            return True, v, blame, np.zeros(len(p)), p
    ok, v, mu = _separating_plane(c, tau, end_slope, np.isfinite(b))
    if not ok:
        return None
    reach, mu = mu[:, -1], mu[:, :-1]
    proven = _separates(v, c, tau, gap)
    if not proven and branch:
        proven = _branch(problem.model, problem.cables.take(np.array([n])), tau, p, a, b)
    blame = _blame(np.einsum("k,kmj->mj", v, c), grid, a, b)
    total = mu.sum(axis=1)
    mean = (mu * grid).sum(axis=1) / np.where(total > 0, total, 1.0)
    return proven, v, blame, reach, np.where(total > 0, np.clip(mean, a, b), p)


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
        forces.append(per_cable(cables, st))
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
