"""The tension-distribution problem: its objective, bounds, tolerances and checks.

``min sum_i d_i t_i^2  s.t.  W t = w,  t_min <= t <= t_max`` per sample. This
module holds what every stage shares: the :class:`Objective` (the weights d),
the tolerances that decide a sample's verdict, the bounds widened by those
tolerances, and the checks that turn user input into contiguous ``(n, k, m)``
and ``(n, k)`` stacks (or name what is wrong).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from cablekit.arrays import FloatArray
from cablekit.errors import TensionBoundsError

#: Relative equilibrium tolerance of a feasible sample, ||W t - w|| / ||w|| [-].
RESIDUAL_TOL = 1e-9
#: Bound tolerance relative to max(1, |bound|) [-].
BOUND_TOL = 1e-9
#: Condition number above which an active-set system counts as singular [-].
MAX_CONDITION = 1e12
#: Samples whose largest |W| entry is outside [below, above] are rescaled by a
#: power of two before solving (W W^T must neither overflow nor underflow) [-].
_EQUILIBRATE_ABOVE = 2.0**64
_EQUILIBRATE_BELOW = 2.0**-64


class Objective(NamedTuple):
    """The weights of ``sum_i d_i t_i^2``, ``(m,)`` each.

    Attributes:
        weights: d [1/N^2], finite and > 0.
        inverse: 1 / d [N^2].
        unit: True when every weight is exactly 1 (the stages skip a product).
    """

    weights: FloatArray
    inverse: FloatArray
    unit: bool


def as_bounds(value: ArrayLike, m: int, what: str) -> FloatArray:
    """``value`` as an ``(m,)`` array of one entry per cable (a scalar broadcasts).

    Raises:
        TensionBoundsError: A shape that does not broadcast to ``(m,)``, or NaN.
    """
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(m, arr)
    elif arr.shape == (m,):
        arr = arr.copy()
    else:
        try:
            arr = np.broadcast_to(arr, (m,)).copy()
        except ValueError:
            raise TensionBoundsError(
                f"{what} has shape {arr.shape}; valid: a scalar or ({m},)"
            ) from None
    if np.isnan(arr).any():
        raise TensionBoundsError(f"{what} contains NaN: {arr.tolist()}; bounds must be numbers")
    return arr


def cable_bounds(
    t_min: ArrayLike, t_max: ArrayLike, names: Sequence[str]
) -> tuple[FloatArray, FloatArray]:
    """The constructor's bounds ``(m,)`` each [N], checked.

    Raises:
        TensionBoundsError: A shape that does not fit, NaN, t_min = inf,
            t_max = -inf or t_min > t_max (the cable and its values named).
    """
    m = len(names)
    lo = as_bounds(t_min, m, "t_min")
    hi = as_bounds(t_max, m, "t_max")
    for name, arr, bad_value, valid in (
        ("t_min", lo, np.inf, "a finite number or -inf (no lower bound)"),
        ("t_max", hi, -np.inf, "a finite number or inf (no upper bound)"),
    ):
        if (arr == bad_value).any():
            i = int(np.argmax(arr == bad_value))
            raise TensionBoundsError(
                f"cable {names[i]!r}: {name} = {arr[i]} N is not valid; valid: {valid} [N]"
            )
    bad = lo > hi
    if bad.any():
        i = int(np.argmax(bad))
        raise TensionBoundsError(
            f"cable {names[i]!r}: t_min = {lo[i]} N > t_max = {hi[i]} N; valid: t_min <= t_max"
        )
    return lo, hi


def objective(weights: ArrayLike | None, names: Sequence[str]) -> Objective:
    """The :class:`Objective` of ``weights`` (None: all ones), checked.

    Raises:
        TensionBoundsError: A shape that does not fit, or a weight <= 0 or not finite.
    """
    m = len(names)
    if weights is None:
        d = np.ones(m)
        unit = True
    else:
        d = as_bounds(weights, m, "weights")
        if (d <= 0).any() or not np.isfinite(d).all():
            i = int(np.argmax((d <= 0) | ~np.isfinite(d)))
            raise TensionBoundsError(
                f"cable {names[i]!r}: weight {d[i]} is not valid; weights must be finite and > 0"
            )
        unit = bool((d == 1.0).all())
    return Objective(d, 1.0 / d, unit)


def row_norms(x: FloatArray) -> FloatArray:
    """Euclidean norm of each row of ``(n, k)`` ``x``, without overflow or underflow.

    The plain norm where it is representable (the same bits as
    ``np.linalg.norm``), else ``max|x| * ||x / max|x|||``.
    """
    with np.errstate(over="ignore"):  # an overflow is redone below
        out = np.linalg.norm(x, axis=1)
    redo = ~np.isfinite(out) | ((out == 0.0) & (x != 0.0).any(axis=1))
    if redo.any():
        big = np.abs(x[redo]).max(axis=1)
        safe = np.where((big > 0) & np.isfinite(big), big, 1.0)
        out[redo] = safe * np.linalg.norm(x[redo] / safe[:, None], axis=1)
    return out


def equilibrate(Ws: FloatArray, ws: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Scale each sample's ``W`` and ``w`` by one power of two when ``W`` is far from 1.

    ``W t = w`` and the relative residual are invariant to the scaling, and a
    power of two scales exactly, so a sample with entries near the ends of the
    float range (1e300, 1e-300: ``W W^T`` would overflow or underflow) is solved
    like its scaled copy; other samples are not touched.
    """
    if not Ws.size:
        return Ws, ws
    big = np.abs(Ws).max(axis=(1, 2))
    far = (big > _EQUILIBRATE_ABOVE) | ((big < _EQUILIBRATE_BELOW) & (big > 0))
    if not far.any():
        return Ws, ws
    Ws, ws = Ws.copy(), ws.copy()
    factor = np.ldexp(1.0, -np.frexp(big[far])[1])
    Ws[far] *= factor[:, None, None]
    with np.errstate(over="ignore"):
        ws[far] *= factor[:, None]
    return Ws, ws


def tolerant(lo: FloatArray, hi: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Bounds widened by the bound tolerance (relative to max(1, |bound|)); inf stays inf.

    A finite bound stays finite: one within the tolerance of the float range
    is widened to the range's end, not overflowed to infinity.
    """
    big = float(np.finfo(float).max)
    with np.errstate(over="ignore"):
        wide_lo = lo - BOUND_TOL * np.maximum(1.0, np.abs(lo))
        wide_hi = hi + BOUND_TOL * np.maximum(1.0, np.abs(hi))
    return (
        np.where(np.isfinite(lo), np.maximum(wide_lo, -big), lo),
        np.where(np.isfinite(hi), np.minimum(wide_hi, big), hi),
    )


def per_matrix(
    fn: Callable[..., FloatArray],
    stack: FloatArray,
    rhs: FloatArray | None,
    shape: tuple[int, ...],
) -> FloatArray:
    """``fn(stack[, rhs])`` over a stack of matrices; one LAPACK rejects gets NaN.

    numpy's stacked linear algebra calls LAPACK once per matrix, so the
    one-at-a-time retry gives the same bits as the stacked call.
    """
    args = (stack,) if rhs is None else (stack, rhs[..., None])
    try:
        return fn(*args)
    except np.linalg.LinAlgError:
        out = np.full((len(stack), *shape), np.nan)
        for i in range(len(stack)):
            with contextlib.suppress(np.linalg.LinAlgError):
                out[i] = fn(*(a[i : i + 1] for a in args))[0]
        return out


# -- the input of one solve ---------------------------------------------------------


def wrenches(W: ArrayLike, w: ArrayLike, m: int) -> tuple[FloatArray, FloatArray]:
    """``W`` ``(n, k, m)`` and ``w`` ``(n, k)`` as contiguous float stacks.

    Raises:
        TensionBoundsError: Shapes that do not fit, or ``W`` without rows.
    """
    Wa = np.ascontiguousarray(W, dtype=float)
    wa = np.ascontiguousarray(w, dtype=float)
    if Wa.ndim == 2:
        Wa = Wa[None]
    if wa.ndim == 1:
        wa = wa[None]
    if Wa.ndim != 3 or Wa.shape[2] != m or wa.ndim != 2 or wa.shape != Wa.shape[:2]:
        raise TensionBoundsError(
            f"W must be (k, {m}) or (n, k, {m}) and w (k,) or (n, k) to match; got W "
            f"{np.shape(W)} and w {np.shape(w)}"
        )
    if Wa.shape[1] == 0:
        raise TensionBoundsError(
            f"W {np.shape(W)} has no wrench rows (k = 0); valid: k >= 1 rows of the wrench "
            "balance W t = w (an empty batch is n = 0: W (0, k, m))"
        )
    return Wa, wa


def sample_bounds(
    bounds: tuple[ArrayLike, ArrayLike] | None,
    t_min: FloatArray,
    t_max: FloatArray,
    n: int,
) -> tuple[FloatArray, FloatArray]:
    """Per-sample bounds ``(n, m)`` [N]: ``bounds``, or the constructor's ``t_min, t_max``.

    Raises:
        TensionBoundsError: ``bounds`` that do not broadcast to ``(n, m)``.
    """
    m = len(t_min)
    if bounds is None:
        return np.broadcast_to(t_min, (n, m)), np.broadcast_to(t_max, (n, m))
    try:
        lo = np.broadcast_to(np.asarray(bounds[0], dtype=float), (n, m))
        hi = np.broadcast_to(np.asarray(bounds[1], dtype=float), (n, m))
    except ValueError:
        raise TensionBoundsError(
            f"bounds must broadcast to ({n}, {m}); got shapes {np.shape(bounds[0])} and "
            f"{np.shape(bounds[1])}"
        ) from None
    return lo, hi


def starts(start: ArrayLike | None, n: int, m: int) -> FloatArray | None:
    """The warm starts ``(n, m)`` [N] (None without).

    Raises:
        TensionBoundsError: A shape other than ``(m,)`` or ``(n, m)``.
    """
    if start is None:
        return None
    arr = np.asarray(start, dtype=float)
    if arr.shape not in ((m,), (n, m)):
        raise TensionBoundsError(
            f"start must be ({m},) or ({n}, {m}) previous tensions [N]; got shape {arr.shape}"
        )
    return np.ascontiguousarray(np.broadcast_to(arr, (n, m)))
