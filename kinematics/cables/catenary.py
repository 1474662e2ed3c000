"""Heavy cables: the inelastic catenary and the elastic (Irvine) catenary.

Every function works in the vertical plane of one cable, with the lower end
B (the platform attachment) at the origin, x horizontal toward the upper end
A (the anchor, the winch end) and z up: the span ``l >= 0`` is the horizontal
distance from B to A and the rise ``h`` the height of A above B (any sign);
``c = sqrt(l^2 + h^2)`` is the chord. ``w`` is the cable's weight per unit
length [N/m], ``H`` the horizontal component of the tension (constant along
the cable) [N], ``V_B`` the vertical force the cable exerts on B (upward
positive) and ``V_A`` the vertical force the anchor exerts on the cable [N];
the cable weighs ``V_A - V_B``.

The parameter of :class:`Catenary` is the *chord tension* ``p = H c / l``
[N]. With ``lambda = w l / (2 H) = w c / (2 p)`` it stays finite as the
span goes to 0, where the catenary tends to a straight cable hanging
vertically (H = 0). The inelastic catenary in a form regular at H = 0, with
``K = w h / (2 sinh(lambda))`` (= H a in the classical form) and
``S = sqrt(H^2 + K^2)``:

    V_B = K cosh(lambda) - S sinh(lambda),  V_A = K cosh(lambda) + S sinh(lambda)
    T_B = S cosh(lambda) - K sinh(lambda),  T_A = S cosh(lambda) + K sinh(lambda)
    L = (2 / w) S sinh(lambda),  T_A - T_B = w h,  L^2 = h^2 + (sinh(lambda)/lambda)^2 l^2

The end whose two terms nearly cancel is computed from the products
``V_A V_B = K^2 - H^2 sinh^2(lambda)`` and ``T_A T_B = K^2 + H^2 cosh^2(lambda)``,
and a cable whose anchor is below its attachment (h < 0) is solved as its
mirror image (rise -h, ends swapped). ``lambda > 300`` is a slack cable
(exponentially long): such entries are not valid.

Elastic (Irvine) catenary of unstretched length L0 and axial stiffness EA,
with V = V_A, V_B = V - w L0, T = sqrt(H^2 + V^2):

    X = H L0/EA + (H/w) [asinh(V/H) - asinh(V_B/H)]
    Z = (L0/EA)(V - w L0/2) + (T_A - T_B)/w

For a given chord tension, H = p l / c and X / H = c / p: the X equation
divided by H stays regular as H -> 0, with ``asinh(V/H) - asinh(V_B/H) =
log((V + T_A) / (V_B + T_B))`` and ``T_A - T_B = w L0 (V + V_B) / (T_A + T_B)``.
:func:`catenary_from_chord_tension` solves (V_B, L0) by Newton on that
system (unknowns ``log(V_B + T_B)`` and L0, so every iterate is a cable) with
the exact Jacobian; entries that do not converge are reported, not raised.
:func:`elastic_catenary_from_h` is the same solve for a given H, and
:func:`elastic_catenary` solves (H, V_A) from (l, h, L0) by Newton on the
exact flexibility Jacobian. Every function is vectorised over broadcastable
arrays (cables x samples) and returns analytic derivatives.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, NamedTuple, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cablekit.arrays import BoolArray, FloatArray
from cablekit.errors import CatenaryError
from cablekit.kinematics.cables import (
    CableEnds,
    CableModel,
    CablesAt,
    CableState,
    HeldState,
)

if TYPE_CHECKING:
    from cablekit.robots.spec import Cable

__all__ = [
    "Catenary",
    "CatenaryDerivatives",
    "CatenaryProfile",
    "catenary_from_chord_tension",
    "catenary_shape",
    "elastic_catenary",
    "elastic_catenary_from_h",
    "inelastic_catenary",
    "plane_geometry",
]

_Num = TypeVar("_Num", float, FloatArray)
_T = TypeVar("_T")

#: lambda = w c / (2 p) above which a cable is slack (exponentially long) [-].
SLACK_LAMBDA = 300.0
#: lambda below which p is taken as infinite (no finite catenary) [-].
_LAMBDA_FLOOR = 1e-150
#: Relative tolerance of the Newton solve of :func:`elastic_catenary` [-].
NEWTON_TOL = 1e-14
#: Iteration cap of the elastic Newton solves.
NEWTON_ITERATIONS = 60
#: Last step of the chord-tension solve: |d log(V_B + T_B)| and |d L0| / L0 [-]
#: (Newton's error after a step is about the step squared).
CHORD_STEP_TOL = 1e-8
#: Residual accepted after the chord-tension solve, relative to c/p and c [-].
CHORD_RESIDUAL_TOL = 1e-10
#: Bound on one Newton step of log(V_B + T_B) [-] (the solve's safeguard).
_MAX_LOG_STEP = 4.0


class CatenaryProfile(NamedTuple):
    """End forces and lengths of catenaries (arrays of one broadcast shape).

    Attributes:
        horizontal: Horizontal tension H [N].
        v_attach: Vertical force of the cable on the lower end B, up positive [N].
        v_anchor: Vertical force of the anchor on the cable at A, up positive [N].
        tension_attach: Tension at B, sqrt(H^2 + V_B^2) [N].
        tension_anchor: Tension at A, sqrt(H^2 + V_A^2) [N].
        length: Arc length (stretched, for an elastic cable) [m].
        unstretched: Unstretched length L0 (equals ``length`` when inelastic) [m].
    """

    horizontal: FloatArray
    v_attach: FloatArray
    v_anchor: FloatArray
    tension_attach: FloatArray
    tension_anchor: FloatArray
    length: FloatArray
    unstretched: FloatArray


class CatenaryDerivatives(NamedTuple):
    """Derivatives with respect to a parameter triple, stacked on a last axis of 3.

    The triple is (H, l, h) for the functions given H and (p, l, h) for
    :func:`catenary_from_chord_tension`; units below are for (H or p, l, h).

    Attributes:
        v_attach: d V_B / d(., l, h) [-, N/m, N/m].
        v_anchor: d V_A / d(., l, h) [-, N/m, N/m].
        length: d L / d(., l, h) [m/N, -, -] (stretched arc length).
        unstretched: d L0 / d(., l, h) [m/N, -, -].
        tension_attach: d T_B / d(., l, h) [-, N/m, N/m].
        tension_anchor: d T_A / d(., l, h) [-, N/m, N/m].
        horizontal: d H / d(., l, h) [-, N/m, N/m].
    """

    v_attach: FloatArray
    v_anchor: FloatArray
    length: FloatArray
    unstretched: FloatArray
    tension_attach: FloatArray
    tension_anchor: FloatArray
    horizontal: FloatArray


def _fail(
    message: str, index: tuple[int, ...], names: Sequence[str] | None, **values: object
) -> CatenaryError:
    cable = None
    if names is not None and index:
        cable = names[index[-1] % len(names)]
    at = f" at index {index}" if index else ""
    shown = ", ".join(f"{k} = {v!r}" for k, v in values.items())
    return CatenaryError(f"{message}{at} ({shown})", cable=cable, values=values)


def _check(names: Sequence[str] | None, **arrays: FloatArray) -> None:
    """Raise CatenaryError for NaN/inf anywhere in ``arrays`` (broadcast together)."""
    b = np.broadcast_arrays(*arrays.values())
    for key, arr in zip(arrays, b):
        bad = np.isnan(arr) | (np.isinf(arr) & (key != "ea"))
        if bad.any():
            idx = tuple(int(i) for i in np.argwhere(bad)[0])
            vals = {k: float(a[idx]) for k, a in zip(arrays, b)}
            raise _fail(f"{key} is not a finite number", idx, names, **vals)


def _positive(
    what: str,
    arr: FloatArray,
    names: Sequence[str] | None,
    others: dict[str, FloatArray],
    strict: bool = True,
) -> None:
    bad = ~(arr > 0) if strict else ~(arr >= 0)
    if bad.any():
        b = np.broadcast_arrays(arr, *others.values())
        idx = tuple(int(i) for i in np.argwhere(np.broadcast_to(bad, b[0].shape))[0])
        vals = {what: float(b[0][idx])}
        vals.update({k: float(a[idx]) for k, a in zip(others, b[1:])})
        raise _fail(f"{what} must be {'>' if strict else '>='} 0", idx, names, **vals)


def _inverse_ea(ea: FloatArray) -> FloatArray:
    return np.where(np.isinf(ea), 0.0, 1.0 / np.where(np.isinf(ea), 1.0, ea))


class _Inelastic(NamedTuple):
    """Inelastic catenary of rise |h| (the mirror image when h < 0): regular-form terms."""

    lam: FloatArray
    sh: FloatArray
    ch: FloatArray
    horizontal: FloatArray
    k: FloatArray
    s: FloatArray
    v_far: FloatArray
    t_far: FloatArray
    v_near: FloatArray
    t_near: FloatArray
    length: FloatArray


def _inelastic(
    span: FloatArray, arise: FloatArray, chord: FloatArray, w: FloatArray, p: FloatArray
) -> _Inelastic:
    """Inelastic catenary from the chord tension, rise ``arise = |h|`` (far = A, near = B)."""
    lam = 0.5 * w * chord / p
    sh = np.sinh(lam)
    ch = np.sqrt(1.0 + sh * sh)
    H = p * span / chord
    K = 0.5 * w * arise / sh
    S = np.hypot(H, K)
    hs, hc = H * sh, H * ch
    v_far = K * ch + S * sh
    t_far = S * ch + K * sh
    v_near = (K - hs) * (K + hs) / v_far
    t_near = (K * K + hc * hc) / t_far
    return _Inelastic(lam, sh, ch, H, K, S, v_far, t_far, v_near, t_near, 2.0 * S * sh / w)


def _inelastic_tangent(
    c: _Inelastic, w: FloatArray, dlam: FloatArray, dH: FloatArray, dK: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Tangents (d V_far, d T_far, d V_near, d T_near, d L) for input tangents of lambda, H, K."""
    dS = (c.horizontal * dH + c.k * dK) / c.s
    dv_far = dK * c.ch + dS * c.sh + c.t_far * dlam
    dt_far = dS * c.ch + dK * c.sh + c.v_far * dlam
    hs, hc = c.horizontal * c.sh, c.horizontal * c.ch
    dprod_v = 2.0 * (c.k * dK - hs * (c.sh * dH + hc * dlam))
    dprod_t = 2.0 * (c.k * dK + hc * (c.ch * dH + hs * dlam))
    dv_near = (dprod_v - c.v_near * dv_far) / c.v_far
    dt_near = (dprod_t - c.t_near * dt_far) / c.t_far
    dlength = (2.0 / w) * (dS * c.sh + c.s * c.ch * dlam)
    return dv_far, dt_far, dv_near, dt_near, dlength


class _Irvine(NamedTuple):
    """Irvine's equations in chord-tension form at (log(V_B + T_B), L0), rise |h|."""

    v_attach: FloatArray
    v_anchor: FloatArray
    t_attach: FloatArray
    t_anchor: FloatArray
    m: FloatArray
    d_over_w: FloatArray
    f1: FloatArray
    f2: FloatArray
    b11: FloatArray
    b12: FloatArray
    b21: FloatArray
    b22: FloatArray
    g0: FloatArray


def _irvine_chord(
    nu: FloatArray,
    L0: FloatArray,
    H2: FloatArray,
    w: FloatArray,
    inv_ea: FloatArray,
    c_over_p: FloatArray,
    arise: FloatArray,
) -> _Irvine:
    """Residuals F1 = X/H - c/p, F2 = Z - |h| and their Jacobian d(F1, F2)/d(V_B, L0).

    ``nu = log(V_B + T_B)``, so ``V_B = (e^nu - H^2 e^-nu)/2``; ``m = (V_A +
    V_B)/(T_A + T_B)`` and ``g0 = (V_A/T_A - V_B/T_B) / (w H^2)``, both regular
    at H = 0.
    """
    nb = np.exp(nu)
    r = H2 / nb
    vb = 0.5 * (nb - r)
    tb = 0.5 * (nb + r)
    wl = w * L0
    va = vb + wl
    ta = np.sqrt(H2 + va * va)
    vsum = va + vb
    m = vsum / (ta + tb)
    onem = 1.0 + m
    d_over_w = np.log1p(wl * onem / nb) / w
    f1 = L0 * inv_ea + d_over_w - c_over_p
    f2 = L0 * (0.5 * vsum * inv_ea + m) - arise
    b11 = -L0 * m / (ta * tb)
    b12 = inv_ea + 1.0 / ta
    na = nb + wl * onem
    g0 = L0 * onem * (na + nb) / (2.0 * na * ta * nb * tb)
    b21 = L0 * inv_ea + H2 * g0
    return _Irvine(vb, va, tb, ta, m, d_over_w, f1, f2, b11, b12, b21, va * b12, g0)


def _elastic(
    start: _Inelastic,
    arise: FloatArray,
    chord: FloatArray,
    w: FloatArray,
    inv_ea: FloatArray,
    p: FloatArray,
) -> tuple[_Irvine, FloatArray, BoolArray]:
    """Solve the chord-tension Irvine equations per entry from the inelastic catenary.

    Returns:
        The equations at the solution, L0 [m], and a mask of the entries that
        converged (residual within CHORD_RESIDUAL_TOL); the others hold junk.
    """
    H = start.horizontal
    H2 = H * H
    c_over_p = chord / p
    nu = np.log(start.k + start.s) - start.lam
    L0 = start.length / (1.0 + 0.5 * (start.t_far + start.t_near) * inv_ea)
    active: BoolArray | None = None
    for _ in range(NEWTON_ITERATIONS):
        e = _irvine_chord(nu, L0, H2, w, inv_ea, c_over_p, arise)
        det = e.b11 * e.b22 - e.b12 * e.b21
        dv = (e.b12 * e.f2 - e.b22 * e.f1) / det
        dL = (e.b21 * e.f1 - e.b11 * e.f2) / det
        dnu = np.clip(dv / e.t_attach, -_MAX_LOG_STEP, _MAX_LOG_STEP)
        if active is not None:
            dnu = np.where(active, dnu, 0.0)
            dL = np.where(active, dL, 0.0)
        nu = nu + dnu
        L0 = np.maximum(L0 + dL, 0.5 * L0)
        active = (np.abs(dnu) > CHORD_STEP_TOL) | (np.abs(dL) > CHORD_STEP_TOL * L0)
        if not active.any():
            break
    e = _irvine_chord(nu, L0, H2, w, inv_ea, c_over_p, arise)
    ok = (np.abs(e.f1) <= CHORD_RESIDUAL_TOL * c_over_p) & (
        np.abs(e.f2) <= CHORD_RESIDUAL_TOL * chord
    )
    return e, L0, ok


def _elastic_tangent(
    e: _Irvine,
    L0: FloatArray,
    H: FloatArray,
    w: FloatArray,
    inv_ea: FloatArray,
    dH: FloatArray,
    dcp: FloatArray,
    dz: FloatArray | float,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Implicit tangents (d V_A, d T_A, d V_B, d T_B, d L, d L0) for tangents of H, c/p, |h|."""
    g1 = -H * e.g0 * dH - dcp
    g2 = H * e.b11 * dH - dz
    det = e.b11 * e.b22 - e.b12 * e.b21
    dvb = (e.b12 * g2 - e.b22 * g1) / det
    dL0 = (e.b21 * g1 - e.b11 * g2) / det
    dva = dvb + w * dL0
    dtb = (H * dH + e.v_attach * dvb) / e.t_attach
    dta = (H * dH + e.v_anchor * dva) / e.t_anchor
    dlength = inv_ea * (H * e.d_over_w * dH + L0 * e.m * dvb + e.t_anchor * dL0) + dL0
    return dva, dta, dvb, dtb, dlength, dL0


def _stretched_length(e: _Irvine, L0: FloatArray, H2: FloatArray, inv_ea: FloatArray) -> FloatArray:
    """L = L0 + (1/EA) int T ds0 = L0 + (L0 T_A + V_B L0 m + H^2 D/w) / (2 EA) [m]."""
    return L0 + 0.5 * inv_ea * (L0 * (e.t_anchor + e.v_attach * e.m) + H2 * e.d_over_w)


def _valid_lambda(w: FloatArray, chord: FloatArray, p: FloatArray) -> BoolArray:
    lam = 0.5 * w * chord / p
    return np.asarray((lam > _LAMBDA_FLOOR) & (lam < SLACK_LAMBDA))


def _inelastic_entries(
    span: FloatArray, rise: FloatArray, w: FloatArray, p: FloatArray
) -> tuple[FloatArray, BoolArray, FloatArray, FloatArray, _Inelastic]:
    """Chord, validity, p (NaN where invalid), |rise| and the inelastic catenary.

    The first step of every catenary evaluation; call under ``np.errstate``
    (invalid entries divide by zero on purpose and come out NaN).
    """
    chord = np.hypot(span, rise)
    valid = _valid_lambda(w, chord, p)
    if not valid.all():
        p = np.where(valid, p, np.nan)
    arise = np.abs(rise)
    return chord, valid, p, arise, _inelastic(span, arise, chord, w, p)


def _from_chord_tension(
    span: FloatArray,
    rise: FloatArray,
    w: FloatArray,
    inv_ea: FloatArray | None,
    p: FloatArray,
) -> tuple[CatenaryProfile, CatenaryDerivatives, BoolArray]:
    """The core of :func:`catenary_from_chord_tension` (``inv_ea = None``: inelastic)."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        chord, valid, p, arise, c = _inelastic_entries(span, rise, w, p)
        H = c.horizontal
        x = (Ellipsis, None)
        zero = np.zeros(H.shape)
        sign = np.where(rise < 0, -1.0, 1.0)
        dH = np.stack([span / chord, p * rise**2 / chord**3, -p * span * rise / chord**3], axis=-1)
        if inv_ea is None:
            dlam = c.lam[x] * np.stack([-1.0 / p, span / chord**2, rise / chord**2], axis=-1)
            dK = (
                np.stack([zero, zero, sign * 0.5 * w / c.sh], axis=-1)
                - (c.k * c.ch / c.sh)[x] * dlam
            )
            cx = _Inelastic(*(a[x] for a in c))
            dva, dta, dvb, dtb, dlength = _inelastic_tangent(cx, np.asarray(w)[x], dlam, dH, dK)
            va, ta, vb, tb, length = c.v_far, c.t_far, c.v_near, c.t_near, c.length
            unstretched, dL0 = length, dlength
        else:
            e, unstretched, ok = _elastic(c, arise, chord, w, inv_ea, p)
            valid = valid & ok
            dcp = np.stack([-chord / p**2, span / (chord * p), rise / (chord * p)], axis=-1)
            dz = np.stack([zero, zero, sign], axis=-1)
            dva, dta, dvb, dtb, dlength, dL0 = _elastic_tangent(
                _Irvine(*(a[x] for a in e)),
                unstretched[x],
                H[x],
                np.asarray(w)[x],
                np.asarray(inv_ea)[x],
                dH,
                dcp,
                dz,
            )
            va, ta, vb, tb = e.v_anchor, e.t_anchor, e.v_attach, e.t_attach
            length = _stretched_length(e, unstretched, H * H, inv_ea)
        neg = rise < 0
        if neg.any():
            va, vb = np.where(neg, -vb, va), np.where(neg, -va, vb)
            ta, tb = np.where(neg, tb, ta), np.where(neg, ta, tb)
            nx = neg[x]
            dva, dvb = np.where(nx, -dvb, dva), np.where(nx, -dva, dvb)
            dta, dtb = np.where(nx, dtb, dta), np.where(nx, dta, dtb)
        if not valid.all():
            nan, vx = np.nan, valid[x]
            H, va, vb, ta, tb = (np.where(valid, a, nan) for a in (H, va, vb, ta, tb))
            length, unstretched = np.where(valid, length, nan), np.where(valid, unstretched, nan)
            dva, dvb, dta, dtb, dlength, dL0, dH = (
                np.where(vx, a, nan) for a in (dva, dvb, dta, dtb, dlength, dL0, dH)
            )
    profile = CatenaryProfile(H, vb, va, tb, ta, length, np.array(unstretched))
    derivatives = CatenaryDerivatives(dvb, dva, dlength, np.array(dL0), dtb, dta, dH)
    return profile, derivatives, valid


def catenary_from_chord_tension(
    span: ArrayLike,
    rise: ArrayLike,
    unit_weight: ArrayLike,
    ea: ArrayLike,
    p: ArrayLike,
    names: Sequence[str] | None = None,
) -> tuple[CatenaryProfile, CatenaryDerivatives, BoolArray]:
    """Catenary through B and A for a given chord tension ``p = H c / l``.

    Regular for every span >= 0: at span 0 the cable hangs vertically (H = 0,
    ``T_A - T_B = w L0`` toward the upper end) and the result is the limit of
    span -> 0. ``ea = inf`` (every entry) gives the inelastic catenary in
    closed form; otherwise (V_B, L0) come from Newton on Irvine's equations,
    started from the inelastic catenary (an ``inf`` entry is solved with 1/EA = 0).

    Args:
        span: Horizontal distance l from B to A [m], >= 0.
        rise: Height h of A above B [m].
        unit_weight: Weight per unit length w [N/m], > 0.
        ea: Axial stiffness EA [N], > 0 (``inf``: inextensible).
        p: Chord tension [N]; entries <= 0, NaN or so small that the cable is
            slack (``w c / (2 p) >= 300``) are not valid.
        names: Cable names along the last axis, used in error messages.

    Returns:
        The profile, its derivatives with respect to (p, l, h), and ``valid``:
        False where p is not valid, A coincides with B or the elastic solve
        did not converge (those entries hold NaN).

    Raises:
        CatenaryError: NaN or inf in span, rise or w; span < 0, w <= 0, EA <= 0
            (naming the cable and the values).
    """
    l, h, w, E, P = (np.asarray(x, dtype=float) for x in (span, rise, unit_weight, ea, p))  # noqa: E741
    _check(names, span=l, rise=h, unit_weight=w, ea=E)
    _positive("span", l, names, {"rise": h}, strict=False)
    _positive("unit_weight", w, names, {"span": l})
    _positive("ea", E, names, {"span": l})
    shape = np.broadcast(l, h, w, E, P).shape
    l, h, P = (np.broadcast_to(a, shape) for a in (l, h, P))  # noqa: E741
    inv_ea = None if np.isinf(E).all() else _inverse_ea(E)
    return _from_chord_tension(l, h, w, inv_ea, P)


def _check_h(
    l: FloatArray,  # noqa: E741
    h: FloatArray,
    w: FloatArray,
    E: FloatArray,
    H: FloatArray,
    names: Sequence[str] | None,
) -> None:
    _check(names, span=l, rise=h, unit_weight=w, ea=E, H=H)
    _positive("span", l, names, {"rise": h, "H": H})
    _positive("unit_weight", w, names, {"span": l, "H": H})
    _positive("H", H, names, {"span": l, "rise": h})
    _positive("ea", E, names, {"span": l, "H": H})
    lam = w * l / (2.0 * H)
    if (lam >= SLACK_LAMBDA).any():
        idx = tuple(int(i) for i in np.argwhere(np.broadcast_to(lam >= SLACK_LAMBDA, lam.shape))[0])
        b = np.broadcast_arrays(l, H, w)
        raise _fail(
            f"H is too small for the span (w l / 2H >= {SLACK_LAMBDA:g}: the cable would be "
            "exponentially long)",
            idx,
            names,
            span=float(b[0][idx]),
            H=float(b[1][idx]),
            unit_weight=float(b[2][idx]),
        )


def _from_h(
    span: ArrayLike,
    rise: ArrayLike,
    unit_weight: ArrayLike,
    ea: ArrayLike,
    horizontal: ArrayLike,
    names: Sequence[str] | None,
) -> tuple[CatenaryProfile, CatenaryDerivatives, BoolArray]:
    """Catenary for a given H: the chord-tension solve with derivatives turned to (H, l, h)."""
    l, h, w, E, H = (  # noqa: E741
        np.asarray(x, dtype=float) for x in (span, rise, unit_weight, ea, horizontal)
    )
    _check_h(l, h, w, E, H, names)
    shape = np.broadcast(l, h, w, E, H).shape
    l, h, H = (np.broadcast_to(a, shape) for a in (l, h, H))  # noqa: E741
    chord = np.hypot(l, h)
    inv_ea = None if np.isinf(E).all() else _inverse_ea(E)
    prof, der, valid = _from_chord_tension(l, h, w, inv_ea, H * chord / l)
    # p = H c / l: dp/dH = c/l, dp/dl = -H h^2 / (c l^2), dp/dh = H h / (c l)
    jac = np.zeros(shape + (3, 3))
    jac[..., 0, 0] = chord / l
    jac[..., 1, 0] = -H * h * h / (chord * l * l)
    jac[..., 1, 1] = 1.0
    jac[..., 2, 0] = H * h / (chord * l)
    jac[..., 2, 2] = 1.0
    converted = CatenaryDerivatives(*(np.einsum("...ij,...j->...i", jac, d) for d in der))
    return prof._replace(horizontal=H.copy()), converted, valid


#: Below this lambda = w l / (2H) the inelastic catenary is its first-order series: the
#: terms dropped are lambda^2 / 3 < 4e-19 of the result, under half an ulp.
LAMBDA_SERIES = 1e-9


def inelastic_catenary(
    span: ArrayLike,
    rise: ArrayLike,
    unit_weight: ArrayLike,
    horizontal: ArrayLike,
    names: Sequence[str] | None = None,
) -> tuple[CatenaryProfile, CatenaryDerivatives]:
    """Inelastic catenary from B to A for given horizontal tensions.

    Every finite input inside the contract gives a finite result: the forces
    scale with H and the lengths with the chord, so the catenary is solved
    for H = 1 on a unit chord (w -> w c / H) and scaled back (H = 1e300 does
    not overflow); below ``lambda = w l / 2H = 1e-9`` (w = 1e-300) it is its
    series ``V = H h / l -+ w c / 2``, ``L = c`` (relative error lambda^2 / 3).

    Args:
        span: Horizontal distance l from B to A [m], > 0.
        rise: Height h of A above B [m].
        unit_weight: Weight per unit length w [N/m], > 0.
        horizontal: Horizontal tension H [N], > 0.
        names: Cable names along the last axis, used in error messages.

    Returns:
        The profile and its derivatives with respect to (H, l, h).

    Raises:
        CatenaryError: NaN, span <= 0, w <= 0, H <= 0 or ``w l / 2H >= 300``
            (naming the cable and values).
    """
    l, h, w, H = (np.asarray(x, dtype=float) for x in (span, rise, unit_weight, horizontal))  # noqa: E741
    _check_h(l, h, w, np.asarray(math.inf), H, names)
    with np.errstate(over="ignore", under="ignore", divide="ignore"):  # log(0) = -inf: plain
        chord = np.hypot(l, h)
        lam = (w / H) * (0.5 * l)
        p = H * (chord / l)  # the chord tension; its square must not overflow nor underflow
        # the end forces grow as p cosh(lambda): their squares must not overflow either
        growth = np.log(p) + np.minimum(lam, SLACK_LAMBDA)
        series = lam < LAMBDA_SERIES
        plain = (p > _UNSCALED[0]) & (p < _UNSCALED[1]) & (growth < _LOG_LARGEST_FORCE)
        scaled = ~series & ~plain
    if not (series.any() or scaled.any()):
        prof, der, _ = _from_h(l, h, w, math.inf, H, names)
        return prof, der
    l, h, w, H, chord, lam = np.broadcast_arrays(l, h, w, H, chord, lam)  # noqa: E741
    plain = ~series & ~scaled
    one = np.ones(l.shape)
    # every entry through each path, those of the other paths as a harmless l = w = H = 1
    pl, ph, pw, pH = (np.where(plain, a, b) for a, b in ((l, 1.0), (h, 0.0), (w, 1.0), (H, 1.0)))
    prof, der, _ = _from_h(pl, ph, pw, math.inf, pH, None)
    columns = [
        [prof.v_attach, prof.v_anchor, prof.tension_attach, prof.tension_anchor, prof.length],
        [der.v_attach, der.v_anchor, der.tension_attach, der.tension_anchor, der.length],
    ]
    if scaled.any():
        # entries of the other paths may overflow here: their values are not taken
        with np.errstate(over="ignore", under="ignore", invalid="ignore", divide="ignore"):
            # forces are H times those at H = 1 (their H-derivative unchanged), lengths chord times:
            # the catenary of span l / c and rise h / c under w c / H
            unit_l, unit_h = (np.where(scaled, a / chord, b) for a, b in ((l, 1.0), (h, 0.0)))
            w_unit = np.where(scaled, w * (chord / H), 1.0)
            sp, sd, _ = _from_h(unit_l, unit_h, w_unit, math.inf, one, None)
            to_force = np.stack([one, H / chord, H / chord], axis=-1)
            to_length = np.stack([chord / H, one, one], axis=-1)
            values = [
                a * H for a in (sp.v_attach, sp.v_anchor, sp.tension_attach, sp.tension_anchor)
            ]
            slopes = [
                d * to_force
                for d in (sd.v_attach, sd.v_anchor, sd.tension_attach, sd.tension_anchor)
            ]
            columns = _merge(
                scaled, columns, [[*values, sp.length * chord], [*slopes, sd.length * to_length]]
            )
    if series.any():
        columns = _merge(series, columns, _inelastic_series(l, h, w, H, chord, lam))
    (vb, va, tb, ta, length), (dvb, dva, dtb, dta, d_length) = columns
    d_h = np.zeros(l.shape + (3,))
    d_h[..., 0] = 1.0
    profile = CatenaryProfile(H.copy(), vb, va, tb, ta, length, length.copy())
    return profile, CatenaryDerivatives(dvb, dva, d_length, d_length.copy(), dtb, dta, d_h)


#: Chord tensions [N] the plain inelastic evaluation takes: its products are of order p^2.
_UNSCALED = (1e-100, 1e100)
#: log of the largest end force [N] the plain evaluation takes (the tension's
#: square, ~p^2 cosh(lambda)^2, stays below the float range).
_LOG_LARGEST_FORCE = math.log(1e150)


def _merge(
    mask: BoolArray, old: list[list[FloatArray]], new: list[list[FloatArray]]
) -> list[list[FloatArray]]:
    """``new`` where ``mask``, else ``old``: (values, derivatives) lists; derivatives (..., 3)."""
    return [
        [np.where(mask, b, a) for a, b in zip(old[0], new[0])],
        [np.where(mask[..., None], b, a) for a, b in zip(old[1], new[1])],
    ]


def _inelastic_series(
    l: FloatArray,  # noqa: E741
    h: FloatArray,
    w: FloatArray,
    H: FloatArray,
    chord: FloatArray,
    lam: FloatArray,
) -> list[list[FloatArray]]:
    """The catenary to first order in lambda: [V_B, V_A, T_B, T_A, L] and their (H, l, h) slopes."""
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        slope = h / l
        half_weight = 0.5 * w * chord  # [N]
        base = H * slope
        vb, va = base - half_weight, base + half_weight
        tb, ta = np.hypot(H, vb), np.hypot(H, va)
        d_base = np.stack([slope, -H * slope / l, H / l], axis=-1)
        d_half = np.stack([np.zeros(l.shape), 0.5 * w * l / chord, 0.5 * w * h / chord], axis=-1)
        dvb, dva = d_base - d_half, d_base + d_half
        unit_h = np.stack([np.ones(l.shape), np.zeros(l.shape), np.zeros(l.shape)], axis=-1)
        dtb = (H / tb)[..., None] * unit_h + (vb / tb)[..., None] * dvb
        dta = (H / ta)[..., None] * unit_h + (va / ta)[..., None] * dva
        # L = c + l^2 lambda^2 / (6 c): dL/dH = -l^2 lambda^2 / (3 c H)
        d_length = np.stack([-(l / chord) * l * lam * (lam / (3.0 * H)), l / chord, h / chord], -1)
    return [[vb, va, tb, ta, chord.copy()], [dvb, dva, dtb, dta, d_length]]


def elastic_catenary_from_h(
    span: ArrayLike,
    rise: ArrayLike,
    unit_weight: ArrayLike,
    ea: ArrayLike,
    horizontal: ArrayLike,
    names: Sequence[str] | None = None,
) -> tuple[CatenaryProfile, CatenaryDerivatives]:
    """Elastic catenary through B and A with a given horizontal tension.

    Solves Irvine's equations for (V_A, L0) by Newton from the inelastic
    solution; derivatives by the implicit function theorem. ``ea = inf``
    gives the inelastic catenary exactly.

    Args:
        span: Horizontal distance l [m], > 0.
        rise: Height h of A above B [m].
        unit_weight: w [N/m], > 0.
        ea: Axial stiffness EA [N], > 0 (``inf``: inextensible).
        horizontal: H [N], > 0.
        names: Cable names along the last axis (for errors).

    Returns:
        The profile and its derivatives with respect to (H, l, h).

    Raises:
        CatenaryError: Bad input, or the Newton solve did not converge.
    """
    prof, der, valid = _from_h(span, rise, unit_weight, ea, horizontal, names)
    if not valid.all():
        idx = tuple(int(i) for i in np.argwhere(~valid)[0])
        b = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (span, rise, horizontal)))
        raise _fail(
            "the elastic catenary for this H did not converge",
            idx,
            names,
            span=float(b[0][idx]),
            rise=float(b[1][idx]),
            H=float(b[2][idx]),
        )
    return prof, der


def _irvine(
    H: FloatArray, V: FloatArray, L0: FloatArray, w: FloatArray, inv_ea: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """X, Z and the Jacobian d(X, Z)/d(H, V, L0) ``(..., 2, 3)`` of Irvine's equations."""
    vb = V - w * L0
    ra, rb = V / H, vb / H
    sa, sb = np.sqrt(1.0 + ra * ra), np.sqrt(1.0 + rb * rb)
    X = H * L0 * inv_ea + H / w * (np.arcsinh(ra) - np.arcsinh(rb))
    Z = L0 * inv_ea * (V - 0.5 * w * L0) + H / w * (sa - sb)
    J = np.empty(np.broadcast(X, Z).shape + (2, 3))
    J[..., 0, 0] = L0 * inv_ea + (np.arcsinh(ra) - np.arcsinh(rb) - ra / sa + rb / sb) / w
    J[..., 0, 1] = (1.0 / sa - 1.0 / sb) / w
    J[..., 0, 2] = H * inv_ea + 1.0 / sb
    J[..., 1, 0] = (1.0 / sa - 1.0 / sb) / w
    J[..., 1, 1] = L0 * inv_ea + (ra / sa - rb / sb) / w
    J[..., 1, 2] = vb * inv_ea + rb / sb
    return X, Z, J


def _stretched(
    H: FloatArray, V: FloatArray, L0: FloatArray, w: FloatArray, inv_ea: FloatArray
) -> FloatArray:
    """Stretched arc length L0 + (1/EA) int T ds0 [m]."""
    vb = V - w * L0
    ta, tb = np.hypot(H, V), np.hypot(H, vb)
    ash = np.arcsinh(V / H) - np.arcsinh(vb / H)
    return np.asarray(L0 + inv_ea * (V * ta - vb * tb + H * H * ash) / (2.0 * w))


def elastic_catenary(
    span: ArrayLike,
    rise: ArrayLike,
    unit_weight: ArrayLike,
    ea: ArrayLike,
    unstretched: ArrayLike,
    names: Sequence[str] | None = None,
) -> tuple[CatenaryProfile, FloatArray]:
    """Elastic (Irvine) catenary of given unstretched length: solve (H, V_A).

    Newton on the exact flexibility Jacobian d(X, Z)/d(H, V), started from
    the inelastic catenary of length L0 (or a taut string when L0 is shorter
    than the chord). ``ea = inf`` gives the inelastic catenary of length L0.

    Args:
        span: Horizontal distance l [m], > 0.
        rise: Height h of A above B [m].
        unit_weight: w [N/m], > 0.
        ea: EA [N], > 0 (``inf``: inextensible).
        unstretched: Unstretched length L0 [m]; longer than the chord when ea = inf.
        names: Cable names along the last axis (for errors).

    Returns:
        The profile and the flexibility matrix d(X, Z)/d(H, V) ``(..., 2, 2)`` [m/N]
        at the solution (its inverse is the cable's stiffness in the plane).

    Raises:
        CatenaryError: Bad input (also L0 <= chord for an inextensible cable)
            or no convergence.
    """
    l, h, w, E, L0 = np.broadcast_arrays(  # noqa: E741
        *(np.asarray(x, dtype=float) for x in (span, rise, unit_weight, ea, unstretched))
    )
    _check(names, span=l, rise=h, unit_weight=w, ea=E, L0=L0)
    _positive("span", l, names, {"rise": h, "L0": L0})
    _positive("unit_weight", w, names, {"span": l, "L0": L0})
    _positive("ea", E, names, {"span": l, "L0": L0})
    _positive("L0", L0, names, {"span": l, "rise": h})
    chord = np.hypot(l, h)
    bad_length = (L0 <= chord * (1.0 + 1e-9)) & np.isinf(E)
    if bad_length.any():
        idx = tuple(int(i) for i in np.argwhere(bad_length)[0])
        raise _fail(
            "an inextensible cable's length L0 must exceed the chord sqrt(l^2 + h^2)",
            idx,
            names,
            L0=float(L0[idx]),
            chord=float(chord[idx]),
            span=float(l[idx]),
            rise=float(h[idx]),
        )
    H, V, ok = _solve_unstretched(l, h, w, _inverse_ea(E), L0)
    if not ok.all():
        idx = tuple(int(i) for i in np.argwhere(~ok)[0])
        raise _fail(
            "the elastic catenary did not converge",
            idx,
            names,
            span=float(l[idx]),
            rise=float(h[idx]),
            L0=float(L0[idx]),
        )
    inv_ea = _inverse_ea(E)
    X, Z, J = _irvine(H, V, L0, w, inv_ea)
    vb = V - w * L0
    length = _stretched(H, V, L0, w, inv_ea)
    profile = CatenaryProfile(H, vb, V, np.hypot(H, vb), np.hypot(H, V), length, L0)
    return profile, J[..., :, :2]


def _solve_unstretched(
    l: FloatArray,  # noqa: E741
    h: FloatArray,
    w: FloatArray,
    inv_ea: FloatArray,
    L0: FloatArray,
    start: tuple[FloatArray, FloatArray] | None = None,
) -> tuple[FloatArray, FloatArray, BoolArray]:
    """(H, V_A) of elastic catenaries of unstretched length L0, and which converged.

    Newton on Irvine's equations, entry by entry (an entry stops when its own
    step is at rounding, so its bits do not depend on the other entries),
    from ``start`` = (H, V_A) where given and usable (finite, H > 0: a nearby
    solution, e.g. the previous iterate of an outer solve), else from the
    inelastic catenary of length max(L0, 1.0001 chord). Never raises: an
    inextensible cable not longer than its chord, a span <= 0, NaN or no
    convergence give ``ok = False`` (H, V may be anything there).
    """
    out_shape = np.broadcast(l, h, w, inv_ea, L0).shape
    l, h, w, inv_ea, L0 = (np.ravel(x) for x in np.broadcast_arrays(l, h, w, inv_ea, L0))  # noqa: E741
    shape = l.shape
    chord = np.hypot(l, h)
    taut = L0 <= chord * (1.0 + 1e-9)
    usable = (l > 0) & (L0 > 0) & np.isfinite(chord) & np.isfinite(L0) & ~(taut & (inv_ea == 0))
    H = np.full(shape, np.nan)
    V = np.full(shape, np.nan)
    cold = usable.copy()
    if start is not None:
        H0, V0 = (np.ravel(np.broadcast_to(x, out_shape)) for x in start)
        warm = usable & np.isfinite(H0) & np.isfinite(V0) & (H0 > 0)
        H[warm], V[warm] = H0[warm], V0[warm]
        cold &= ~warm
    with np.errstate(all="ignore"):
        c = np.flatnonzero(cold)
        if c.size:
            H[c], V[c] = _cold_start(l[c], h[c], w[c], inv_ea[c], L0[c], chord[c], taut[c])
        active = usable.copy()
        for _ in range(NEWTON_ITERATIONS):
            a_ = np.flatnonzero(active)
            if a_.size == 0:
                break
            Ha, Va, la, ha = H[a_], V[a_], l[a_], h[a_]
            X, Z, J = _irvine(Ha, Va, L0[a_], w[a_], inv_ea[a_])
            rx, rz = X - la, Z - ha
            a, b, c2, d = J[:, 0, 0], J[:, 0, 1], J[:, 1, 0], J[:, 1, 1]
            det = a * d - b * c2
            dH = -(d * rx - b * rz) / det
            dV = -(-c2 * rx + a * rz) / det
            scale = np.where(Ha + dH <= 0.0, 0.5 * Ha / np.maximum(np.abs(dH), 1e-300), 1.0)
            scale = np.minimum(scale, 1.0)
            H[a_], V[a_] = Ha + scale * dH, Va + scale * dV
            small = (np.abs(dH) <= NEWTON_TOL * Ha) & (
                np.abs(dV) <= NEWTON_TOL * np.maximum(np.abs(Va), Ha)
            )
            done = small | (np.hypot(rx, rz) <= NEWTON_TOL * chord[a_]) | ~np.isfinite(dH + dV)
            active[a_[done]] = False
        X, Z, _ = _irvine(H, V, L0, w, inv_ea)
        ok = usable & (H > 0) & (np.hypot(X - l, Z - h) <= 1e-9 * chord)
    return H.reshape(out_shape), V.reshape(out_shape), np.asarray(ok).reshape(out_shape)


def _cold_start(
    l: FloatArray,  # noqa: E741
    h: FloatArray,
    w: FloatArray,
    inv_ea: FloatArray,
    L0: FloatArray,
    chord: FloatArray,
    taut: BoolArray,
) -> tuple[FloatArray, FloatArray]:
    """(H, V_A) to start Newton from: the inelastic catenary of length max(L0, 1.0001 chord).

    A 1-D Newton in lambda (sinh(lambda)/lambda = sqrt(L^2 - h^2) / l), entry
    by entry; a taut elastic cable starts from the straight string's tension.
    """
    target = np.where(taut, chord * (1.0 + 1e-4), L0)
    ratio = np.sqrt(np.maximum(target**2 - h**2, 0.0)) / l  # = sinh(lam)/lam
    lam = np.sqrt(6.0 * np.maximum(ratio - 1.0, 1e-12))  # small-lambda guess
    lam = np.where(ratio > 3.0, np.arcsinh(ratio * np.maximum(lam, 1.0)), lam)
    active = np.ones(lam.shape, dtype=bool)
    for _ in range(100):
        a = np.flatnonzero(active)
        if a.size == 0:
            break
        la = lam[a]
        f = np.sinh(la) / la - ratio[a]
        df = (la * np.cosh(la) - np.sinh(la)) / la**2
        step = f / df
        lam[a] = np.where(la - step > 0, la - step, 0.5 * la)
        active[a[~(np.abs(step) > 1e-15 * la)]] = False
    H = w * l / (2.0 * lam)
    prof, _ = inelastic_catenary(l, h, w, H)
    V = prof.v_anchor
    E_finite = np.where(inv_ea > 0, 1.0 / np.where(inv_ea > 0, inv_ea, 1.0), 0.0)
    t_taut = E_finite * np.maximum(chord - L0, 0.0) / np.where(taut, L0, 1.0) + w * L0
    return np.where(taut, t_taut * l / chord, H), np.where(
        taut, t_taut * h / chord + 0.5 * w * L0, V
    )


def plane_geometry(
    anchor: ArrayLike, attach: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Span, rise and horizontal unit vector from B toward A of world points ``(..., 3)``.

    Returns:
        ``span (...)`` [m], ``rise (...)`` [m], ``e (..., 3)`` (z component 0;
        the zero vector where the span is 0).
    """
    d = np.asarray(anchor, dtype=float) - np.asarray(attach, dtype=float)
    span = np.hypot(d[..., 0], d[..., 1])
    e = np.zeros_like(d)
    safe = np.where(span > 0, span, 1.0)
    e[..., 0] = d[..., 0] / safe
    e[..., 1] = d[..., 1] / safe
    return span, d[..., 2], e


def _asinh_difference(
    H: FloatArray, v1: FloatArray, v2: FloatArray, t1: FloatArray, t2: FloatArray
) -> FloatArray:
    """asinh(v2/H) - asinh(v1/H) for v2 >= v1 (t = sqrt(H^2 + v^2)), also at H = 0.

    It is ``log1p((v2 - v1)(1 + |m|) / N)`` with ``m = (v1 + v2)/(t1 + t2)`` and
    N = v1 + t1 (m >= 0) or t2 - v2 (m < 0), N taken as H^2 / (t - v) where
    its two terms would cancel: no cancellation anywhere.
    """
    m = (v1 + v2) / (t1 + t2)
    up = m >= 0.0
    v = np.where(up, v1, -v2)
    t = np.where(up, t1, t2)
    n = np.where(v >= 0.0, v + t, H * H / (t - v))
    return np.asarray(np.log1p((v2 - v1) * (1.0 + np.abs(m)) / n))


def catenary_shape(
    anchor: ArrayLike,
    attach: ArrayLike,
    unit_weight: ArrayLike,
    profile: CatenaryProfile,
    ea: ArrayLike = math.inf,
    num: int = 50,
) -> FloatArray:
    """World points along catenaries, from the anchor A to the attachment B.

    Parametrised by the unstretched arc coordinate s0 from B (Irvine's
    parametric solution; with ``ea = inf`` it is the arc length), with
    V(s0) = V_B + w s0 and T = sqrt(H^2 + V^2):
    x(s0) = H s0/EA + (H/w)[asinh(V(s0)/H) - asinh(V_B/H)],
    z(s0) = (V_B s0 + w s0^2/2)/EA + (T(s0) - T_B)/w,
    both evaluated in a form regular at H = 0 (a vertical cable: x = 0).

    Args:
        anchor: A, ``(..., 3)`` [m].
        attach: B, ``(..., 3)`` [m].
        unit_weight: w [N/m], broadcast with the profile.
        profile: The catenaries' profile (H, V_B, L0).
        ea: EA [N] (``inf``: inextensible).
        num: Points per cable, >= 2.

    Returns:
        ``(..., num, 3)`` points; the first is A and the last B (to rounding).
    """
    if num < 2:
        raise CatenaryError(f"num must be >= 2 points, got {num}")
    B = np.asarray(attach, dtype=float)
    _, _, e = plane_geometry(anchor, B)
    w = np.asarray(unit_weight, dtype=float)[..., None]
    inv_ea = _inverse_ea(np.asarray(ea, dtype=float))[..., None]
    H = profile.horizontal[..., None]
    vb = profile.v_attach[..., None]
    tb = profile.tension_attach[..., None]
    s0 = profile.unstretched[..., None] * np.linspace(1.0, 0.0, num)
    v = vb + w * s0
    t = np.sqrt(H * H + v * v)
    with np.errstate(divide="ignore", invalid="ignore"):
        ash = _asinh_difference(H, vb, v, tb, t)
        x = np.where(H > 0.0, H * (s0 * inv_ea + ash / w), 0.0)
    z = (vb * s0 + 0.5 * w * s0**2) * inv_ea + s0 * (vb + v) / (tb + t)
    return B[..., None, :] + x[..., None] * e[..., None, :] + z[..., None] * np.array([0, 0, 1.0])


#: Up to this many cables a state is computed with Python floats (faster than numpy there).
SMALL = 16


def _inelastic_kernel(
    dx: _Num,
    dy: _Num,
    rise: _Num,
    p: _Num,
    w: _Num,
    sqrt: Callable[[_Num], _Num],
    sinh: Callable[[_Num], _Num],
) -> tuple[_Num, ...]:
    """Inelastic catenary of chord tension p, anchor above the attachment (rise > 0).

    The formulas of :func:`_inelastic` and :func:`_inelastic_tangent` along p
    (dlam = -lam/p, dH = H/p, dK = -K coth(lam) dlam), written once for
    numpy arrays (``np.sqrt``, ``np.sinh``) and for floats (``math``): the
    geometry (:func:`_inelastic_geometry`), then what depends on p
    (:func:`_inelastic_at`).

    Returns:
        (u_x, u_y, H, V_A, T_A, V_B, T_B, L, dV_A, dT_A, dV_B, dT_B), u the
        chord's horizontal direction over the chord length [-], forces [N],
        L [m], derivatives along p [-].
    """
    return _inelastic_at(_inelastic_geometry(dx, dy, rise, w, sqrt), p, w, sqrt, sinh)


def _inelastic_geometry(
    dx: _Num, dy: _Num, rise: _Num, w: _Num, sqrt: Callable[[_Num], _Num]
) -> tuple[_Num, ...]:
    """The part of :func:`_inelastic_kernel` that does not depend on p.

    Returns:
        (u_x, u_y, span, chord, w chord / 2, w rise / 2) [-, -, m, m, N, N].
    """
    span2 = dx * dx + dy * dy
    chord = sqrt(span2 + rise * rise)
    return dx / chord, dy / chord, sqrt(span2), chord, 0.5 * w * chord, 0.5 * w * rise


def _inelastic_at(
    geometry: tuple[_Num, ...],
    p: _Num,
    w: _Num,
    sqrt: Callable[[_Num], _Num],
    sinh: Callable[[_Num], _Num],
    derivatives: bool = True,
) -> tuple[_Num, ...]:
    """:func:`_inelastic_kernel` from its :func:`_inelastic_geometry`.

    Without ``derivatives`` only its first eight values, (u_x, ..., L).
    """
    ux, uy, span, chord, half_wc, half_wh = geometry
    lam = half_wc / p
    sh = sinh(lam)
    ch = sqrt(1.0 + sh * sh)
    inv_p = 1.0 / p
    H = p * span / chord
    K = half_wh / sh
    S = sqrt(H * H + K * K)
    hs, hc = H * sh, H * ch
    va = K * ch + S * sh
    ta = S * ch + K * sh
    vb = (K - hs) * (K + hs) / va
    tb = (K * K + hc * hc) / ta
    if not derivatives:
        return ux, uy, H, va, ta, vb, tb, 2.0 * S * sh / w
    dlam = -lam * inv_p
    dH = H * inv_p
    dK = -K * ch / sh * dlam
    dS = (H * dH + K * dK) / S
    dva = dK * ch + dS * sh + ta * dlam
    dta = dS * ch + dK * sh + va * dlam
    dvb = (2.0 * (K * dK - hs * (sh * dH + hc * dlam)) - vb * dva) / va
    dtb = (2.0 * (K * dK + hc * (ch * dH + hs * dlam)) - tb * dta) / ta
    return ux, uy, H, va, ta, vb, tb, 2.0 * S * sh / w, dva, dta, dvb, dtb


#: One cable of a float-path pose: its kernel geometry, unit weight and slack floor.
_FloatCable = tuple[tuple[float, ...], float, float]


def _float_cables(d: FloatArray, w: FloatArray) -> list[_FloatCable] | None:
    """The float path's per-cable data of one pose ``d = A - B`` ``(m, 3)``; None if rise <= 0.

    The floor is the chord tension below which the cable is slack
    (lambda = w c / 2p >= :data:`SLACK_LAMBDA`) [N].
    """
    ws = w.tolist()
    if len(ws) != len(d):
        ws = np.broadcast_to(w, (len(d),)).tolist()
    slack = 0.5 / SLACK_LAMBDA
    sqrt, hypot = math.sqrt, math.hypot
    cables = []
    for (dx, dy, rise), wi in zip(d.tolist(), ws):
        if not rise > 0:
            return None
        cables.append(
            (_inelastic_geometry(dx, dy, rise, wi, sqrt), wi, slack * wi * hypot(dx, dy, rise))
        )
    return cables


def _float_state(cables: list[_FloatCable], p: list[float]) -> CableState | None:
    """The state of one pose's few cables at chord tensions ``p`` [N], on Python floats.

    numpy's per-call overhead dominates for a handful of cables (a control
    loop's call); the kernel is the same (:func:`_inelastic_at`). None when
    some cable is not a proper inelastic catenary at its p (the general path
    then runs).
    """
    sqrt, sinh, inf = math.sqrt, math.sinh, math.inf
    rows: list[float] = []
    for (geometry, wi, floor), pi in zip(cables, p):
        if not inf > pi > floor:
            return None
        ux, uy, H, va, ta, vb, tb, length, dva, dta, dvb, dtb = _inelastic_at(
            geometry, pi, wi, sqrt, sinh
        )
        fx, fy = pi * ux, pi * uy
        # the CableState's columns, in the order of the views taken below
        rows += (fx, fy, vb, ux, uy, dvb, -fx, -fy, -va, -ux, -uy, -dva,
                 tb, ta, H, length, dtb, dta)  # fmt: skip
    m = len(cables)
    table = np.fromiter(rows, float, 18 * m).reshape(m, 18)
    # the views unpack in C: force, dforce, anchor_force, danchor_force, then
    # tension, anchor_tension, horizontal, length (= unstretched), dtension,
    # danchor_tension
    force, dforce, anchor_force, danchor = table[:, :12].reshape(m, 4, 3).transpose(1, 0, 2)
    tb, ta, horizontal, length, dtb, dta = table.T[12:]
    valid = np.empty(m, dtype=bool)
    valid.fill(True)
    return CableState(
        force, dforce, anchor_force, danchor, tb, ta, horizontal, length, length, dtb, dta, valid
    )


def _float_ends(cables: list[_FloatCable], p: list[float]) -> CableEnds | None:
    """:func:`_float_state` without the derivatives (None where it is None)."""
    sqrt, sinh, inf = math.sqrt, math.sinh, math.inf
    rows: list[float] = []
    for (geometry, wi, floor), pi in zip(cables, p):
        if not inf > pi > floor:
            return None
        ux, uy, H, va, ta, vb, tb, length = _inelastic_at(geometry, pi, wi, sqrt, sinh, False)
        fx, fy = pi * ux, pi * uy
        rows += (fx, fy, vb, -fx, -fy, -va, tb, ta, H, length)
    m = len(cables)
    table = np.fromiter(rows, float, 10 * m).reshape(m, 10)
    force, anchor_force = table[:, :6].reshape(m, 2, 3).transpose(1, 0, 2)
    tb, ta, horizontal, length = table.T[6:]
    valid = np.empty(m, dtype=bool)
    valid.fill(True)
    return CableEnds(force, anchor_force, tb, ta, horizontal, length, length, valid)


def _kernel_state(
    shape: tuple[int, ...], p: FloatArray, columns: tuple[FloatArray, ...]
) -> CableState:
    """The :class:`CableState` of :func:`_inelastic_kernel`'s columns, ``shape`` = (..., m, 3)."""
    ux, uy, H, va, ta, vb, tb, length, dva, dta, dvb, dtb = columns
    valid = np.ones(p.shape, dtype=bool)
    return _assemble(shape, p, ux, uy, H, va, ta, vb, tb, length, length, dva, dta, dvb, dtb, valid)


def _assemble(
    shape: tuple[int, ...],
    p: FloatArray,
    ux: FloatArray,
    uy: FloatArray,
    H: FloatArray,
    va: FloatArray,
    ta: FloatArray,
    vb: FloatArray,
    tb: FloatArray,
    length: FloatArray,
    unstretched: FloatArray,
    dva: FloatArray,
    dta: FloatArray,
    dvb: FloatArray,
    dtb: FloatArray,
    valid: BoolArray,
) -> CableState:
    """A :class:`CableState` from the end forces.

    On B ``(p u_x, p u_y, V_B)``, on A the opposite horizontal part and
    ``-V_A``; u is the chord's horizontal direction over its length.
    """
    force = np.empty(shape)
    dforce = np.empty(shape)
    dforce[..., 0], dforce[..., 1], dforce[..., 2] = ux, uy, dvb
    force[..., 0], force[..., 1], force[..., 2] = p * ux, p * uy, vb
    anchor_force = -force
    anchor_force[..., 2] = -va
    danchor = -dforce
    danchor[..., 2] = -dva
    return CableState(
        force=force,
        dforce=dforce,
        anchor_force=anchor_force,
        danchor_force=danchor,
        tension=tb,
        anchor_tension=ta,
        horizontal=H,
        length=length,
        unstretched=unstretched,
        dtension=dtb,
        danchor_tension=dta,
        valid=valid,
    )


class Catenary(CableModel):
    """Heavy-cable model: each cable hangs as a (possibly elastic) catenary.

    The model parameter of a cable is its chord tension ``p = H c / l`` [N]
    (H the horizontal tension, c the chord, l the span): finite for a
    vertical cable, and the tension itself in the weightless limit. The
    force on the attachment B is ``H e + V_B z`` (e: horizontal unit vector
    from B toward the anchor; ``H e = p (A - B)_xy / c``, so e is never
    needed) and the force on the anchor is ``-H e - V_A z``.

    Args:
        unit_weight: Weight per unit length of each cable, ``(m,)`` [N/m], > 0.
        ea: Axial stiffness of each cable, ``(m,)`` [N] (``inf``: inextensible).
        names: Cable names (for error messages).
    """

    name = "catenary"
    multi_span = False

    def __init__(
        self,
        unit_weight: ArrayLike,
        ea: ArrayLike = math.inf,
        names: Sequence[str] | None = None,
    ) -> None:
        w = np.atleast_1d(np.asarray(unit_weight, dtype=float))
        self.names = list(names) if names is not None else [f"c{i + 1}" for i in range(w.size)]
        self.unit_weight = np.broadcast_to(w, (len(self.names),)).copy()
        self.ea = np.broadcast_to(np.asarray(ea, dtype=float), self.unit_weight.shape).copy()
        ok = (self.unit_weight > 0) & np.isfinite(self.unit_weight) & (self.ea > 0)
        for i in np.flatnonzero(~ok):
            wi, ei = self.unit_weight[i], self.ea[i]
            if not wi > 0 or not np.isfinite(wi):
                raise CatenaryError(
                    f"unit weight {wi} N/m is not valid; a catenary needs a finite weight > 0 "
                    "(use the 'straight' model for weightless cables)",
                    cable=self.names[i],
                    values={"unit_weight": float(wi)},
                )
            if not ei > 0:
                raise CatenaryError(
                    f"EA = {ei} N is not valid; valid: EA > 0 or inf",
                    cable=self.names[i],
                    values={"ea": float(ei)},
                )
        self._inv_ea = _inverse_ea(self.ea)
        self._elastic = bool(np.isfinite(self.ea).any())
        self._floor_factor = (0.5 / SLACK_LAMBDA) * self.unit_weight
        self._half_weight = 0.5 * self.unit_weight

    @classmethod
    def from_cables(cls, cables: Sequence[Cable]) -> Catenary:
        """From the spec's ``unit_weight``, ``ea`` and ``name`` of each cable."""
        return cls(
            [c.unit_weight for c in cables], [c.ea for c in cables], [c.name for c in cables]
        )

    def for_spans(self, span_cable: NDArray[np.int_]) -> Catenary:
        """The model with cable ``span_cable[k]``'s unit weight, EA and name for span k."""
        idx = np.asarray(span_cable, dtype=int)
        return Catenary(self.unit_weight[idx], self.ea[idx], [self.names[i] for i in idx])

    @property
    def elastic(self) -> bool:
        """True when any cable has a finite EA."""
        return self._elastic

    def state(self, anchor: ArrayLike, attach: ArrayLike, parameter: ArrayLike) -> CableState:
        """Forces and lengths for chord tensions ``parameter`` ``(..., m)`` [N].

        Never raises for per-entry values: NaN points, p <= 0 or too small
        (slack), coinciding ends or a non-converged elastic solve give
        ``valid = False`` and NaN. Derivatives are with respect to p.
        """
        d = np.subtract(anchor, attach, dtype=float)
        pa = np.asarray(parameter, dtype=float)
        if self._elastic or pa.shape != d.shape[:-1]:
            return self._general_state(d, pa, self.unit_weight)
        # entry by entry: the few-operation path where it applies, so that an
        # entry's bits never depend on the other entries of its batch
        w = self.unit_weight
        if d.ndim == 2 and pa.size <= SMALL:
            one = self._inelastic_floats(d, pa, w)  # one pose, unbatched
            if one is not None:
                return one
        if w.shape != pa.shape:
            w = np.broadcast_to(w, pa.shape)
        fast = self._fast_entries(d, pa, w)
        if fast.all():
            return self._inelastic_state(d, pa, w)
        if not fast.any():
            return self._general_state(d, pa, w)
        one = self._inelastic_state(d[fast], pa[fast], w[fast])
        other = self._general_state(d[~fast], pa[~fast], w[~fast])
        merged = []
        for a, b in zip(one, other):
            out = np.empty(pa.shape + a.shape[1:], dtype=a.dtype)
            out[fast], out[~fast] = a, b
            merged.append(out)
        return CableState._make(merged)

    def _general_state(self, d: FloatArray, p: FloatArray, w: FloatArray) -> CableState:
        """:meth:`state` for any entries (``w`` broadcast with ``p``)."""
        parameter = p
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            dxy = d[..., :2]
            span = np.hypot(d[..., 0], d[..., 1])
            rise = d[..., 2]
            p = np.asarray(parameter, dtype=float) + np.zeros_like(span)
            chord, valid, p, arise, c = _inelastic_entries(span, rise, w, p)
            H = c.horizontal
            inv_p = 1.0 / p
            dH = H * inv_p
            if self.elastic:
                e, unstretched, ok = _elastic(c, arise, chord, w, self._inv_ea, p)
                valid &= ok
                dva, dta, dvb, dtb, _, _ = _elastic_tangent(
                    e, unstretched, H, w, self._inv_ea, dH, -chord * inv_p * inv_p, 0.0
                )
                va, ta, vb, tb = e.v_anchor, e.t_anchor, e.v_attach, e.t_attach
                length = _stretched_length(e, unstretched, H * H, self._inv_ea)
            else:
                dlam = -c.lam * inv_p
                dK = -c.k * c.ch / c.sh * dlam
                dva, dta, dvb, dtb, _ = _inelastic_tangent(c, w, dlam, dH, dK)
                va, ta, vb, tb, length = c.v_far, c.t_far, c.v_near, c.t_near, c.length
                unstretched = length.copy()
            neg = rise < 0
            if neg.any():
                va, vb, dva, dvb = (
                    np.where(neg, -vb, va),
                    np.where(neg, -va, vb),
                    np.where(neg, -dvb, dva),
                    np.where(neg, -dva, dvb),
                )
                ta, tb, dta, dtb = (
                    np.where(neg, tb, ta),
                    np.where(neg, ta, tb),
                    np.where(neg, dtb, dta),
                    np.where(neg, dta, dtb),
                )
            u = dxy / chord[..., None]
            if not valid.all():
                nan = np.nan
                H, va, vb, ta, tb, dva, dvb, dta, dtb = (
                    np.where(valid, a, nan) for a in (H, va, vb, ta, tb, dva, dvb, dta, dtb)
                )
                length, unstretched = (
                    np.where(valid, length, nan),
                    np.where(valid, unstretched, nan),
                )
                u = np.where(valid[..., None], u, nan)
        return _assemble(
            d.shape, p, u[..., 0], u[..., 1], H, va, ta, vb, tb, length, unstretched,
            dva, dta, dvb, dtb, valid,
        )  # fmt: skip

    @staticmethod
    def _fast_entries(d: FloatArray, p: FloatArray, w: FloatArray) -> BoolArray:
        """Entries that are proper inelastic catenaries (0 < lambda < 300, anchor above)."""
        # lambda = w c / 2p < SLACK_LAMBDA and p finite (then lambda > 0), without dividing
        chord = np.sqrt(np.einsum("...k,...k->...", d, d))
        return np.asarray((p > (0.5 / SLACK_LAMBDA) * w * chord) & (p < np.inf) & (d[..., 2] > 0))

    def _inelastic_state(self, d: FloatArray, p: FloatArray, w: FloatArray) -> CableState:
        """:meth:`state` of entries that are all :meth:`_fast_entries`, with few operations.

        The formulas are :func:`_inelastic_kernel`'s, on numpy arrays.
        """
        columns = _inelastic_kernel(d[..., 0], d[..., 1], d[..., 2], p, w, np.sqrt, np.sinh)
        return _kernel_state(d.shape, p, columns)

    def _inelastic_floats(self, d: FloatArray, p: FloatArray, w: FloatArray) -> CableState | None:
        """:meth:`state` of one unbatched pose's few cables on Python floats (:func:`_float_state`).

        None when some cable is not a proper inelastic catenary (the general
        path then runs).
        """
        cables = _float_cables(d, w)
        return None if cables is None else _float_state(cables, p.tolist())

    def at(self, anchor: ArrayLike, attach: ArrayLike) -> CablesAt:
        """The catenaries between end points A, B ``(..., m, 3)`` [m]; see :meth:`CableModel.at`.

        The chords, and for one unbatched pose of a few inelastic cables the
        float kernel's geometry, are computed once for every ``state``.
        """
        return _CatenaryAt(self, anchor, attach)

    def minimum_parameter(self, anchor: ArrayLike, attach: ArrayLike) -> FloatArray:
        """Chord tension below which the catenary is slack (w c / 2p >= 300): w c / 600 [N]."""
        d = np.subtract(anchor, attach, dtype=float)
        return np.asarray(self._floor_factor * np.sqrt(np.einsum("...k,...k->...", d, d)))

    def held(
        self,
        anchor: ArrayLike,
        attach: ArrayLike,
        unstretched: ArrayLike,
        start: ArrayLike | None = None,
    ) -> HeldState:
        """Catenaries of unstretched lengths L0 ``(..., m)`` [m] (elastic if EA is finite).

        Irvine's equations solved for (H, V_A) per cable; the stiffness at B
        is the inverse of the flexibility d(X, Z)/d(H, V_A) in the cable's
        plane plus the turn of that plane (H / span across it). An
        inextensible cable not longer than its chord, a vertical cable
        (span 0) or no convergence give ``valid = False``. A catenary is never
        slack (``slack`` is all False). With ``start`` (forces on B of a
        nearby state) Newton starts there: a few iterations instead of a
        cold start's dozens.
        """
        d = np.subtract(anchor, attach, dtype=float)
        shape = d.shape[:-1]
        L0 = np.broadcast_to(np.asarray(unstretched, dtype=float), shape)
        w = np.broadcast_to(self.unit_weight, shape)
        inv_ea = np.broadcast_to(self._inv_ea, shape)
        span = np.hypot(d[..., 0], d[..., 1])
        rise = d[..., 2]
        guess = None
        if start is not None:  # H = |F_xy| and V_A = V_B + w L0 of the nearby state
            f0 = np.broadcast_to(np.asarray(start, dtype=float), shape + (3,))
            guess = (np.hypot(f0[..., 0], f0[..., 1]), f0[..., 2] + w * L0)
        H, V, ok = _solve_unstretched(span, rise, w, inv_ea, L0, guess)
        with np.errstate(all="ignore"):
            X, Z, J = _irvine(H, V, L0, w, inv_ea)
            a, b, c, e_ = J[..., 0, 0], J[..., 0, 1], J[..., 1, 0], J[..., 1, 1]
            det = a * e_ - b * c
            k00, k01, k10, k11 = e_ / det, -b / det, -c / det, a / det  # d(H, V)/d(X, Z)
            e = d[..., :2] / span[..., None]
            vb = V - w * L0
            force = np.concatenate([H[..., None] * e, vb[..., None]], axis=-1)
            anchor_force = -np.concatenate([H[..., None] * e, V[..., None]], axis=-1)
            # d force / d d (d = A - B); the stiffness at B is its negative
            dfd = np.zeros(shape + (3, 3))
            turn = (H / span)[..., None, None] * (np.eye(2) - e[..., :, None] * e[..., None, :])
            dfd[..., :2, :2] = k00[..., None, None] * e[..., :, None] * e[..., None, :] + turn
            dfd[..., :2, 2] = k01[..., None] * e
            dfd[..., 2, :2] = k10[..., None] * e
            dfd[..., 2, 2] = k11
            length = _stretched(H, V, L0, w, inv_ea)
        valid = ok & np.isfinite(det) & (det != 0)
        nan = np.nan
        return HeldState(
            force=np.where(valid[..., None], force, nan),
            anchor_force=np.where(valid[..., None], anchor_force, nan),
            tension=np.where(valid, np.hypot(H, vb), nan),
            anchor_tension=np.where(valid, np.hypot(H, V), nan),
            stiffness=np.where(valid[..., None, None], -dfd, nan),
            length=np.where(valid, length, nan),
            slack=np.zeros(shape, dtype=bool),
            valid=np.asarray(valid),
        )

    def weight_share(self, anchor: ArrayLike, attach: ArrayLike) -> FloatArray:
        """Half of each cable's weight, w c / 2 [N] for chord c (``CableModel.weight_share``)."""
        d = np.subtract(anchor, attach, dtype=float)
        return np.asarray(self._half_weight * np.sqrt(np.einsum("...k,...k->...", d, d)))

    def profile(
        self, anchor: ArrayLike, attach: ArrayLike, parameter: ArrayLike
    ) -> tuple[CatenaryProfile, BoolArray]:
        """Profiles of the cables at chord tensions ``parameter`` ``(..., m)`` [N], and ``valid``.

        Invalid entries (see :meth:`state`) are NaN; never raises for them.
        """
        span, rise, _ = plane_geometry(anchor, attach)
        p = np.asarray(parameter, dtype=float) + np.zeros_like(span)
        inv_ea = self._inv_ea if self.elastic else None
        prof, _, valid = _from_chord_tension(span, rise, self.unit_weight, inv_ea, p)
        return prof, valid

    def shape(
        self, anchor: ArrayLike, attach: ArrayLike, parameter: ArrayLike, num: int = 50
    ) -> FloatArray:
        """Points ``(..., m, num, 3)`` along each cable at chord tensions ``parameter`` [N].

        Anchor first; a vertical cable (span 0) is a vertical line of points;
        invalid entries (see :meth:`state`) are NaN.
        """
        prof, _ = self.profile(anchor, attach, parameter)
        return catenary_shape(anchor, attach, self.unit_weight, prof, self.ea, num)


class _CatenaryAt(CablesAt):
    """:class:`Catenary` cables between fixed end points (:meth:`Catenary.at`)."""

    def __init__(self, model: Catenary, anchor: ArrayLike, attach: ArrayLike) -> None:
        super().__init__(model, anchor, attach)
        self._catenary = model
        d = np.subtract(anchor, attach, dtype=float)
        self._chord = np.sqrt(np.einsum("...k,...k->...", d, d))
        self._shape = d.shape[:-1]
        # the float path of Catenary.state, where it applies, with its geometry done
        small = not model.elastic and d.ndim == 2 and len(d) <= SMALL
        self._floats = _float_cables(d, model.unit_weight) if small else None

    def _float_path(
        self, kernel: Callable[[list[_FloatCable], list[float]], _T | None], parameter: ArrayLike
    ) -> _T | None:
        """``kernel(floats, p)`` where the float path applies, else None (the array path)."""
        if self._floats is None:
            return None
        p = np.asarray(parameter, dtype=float)
        return kernel(self._floats, p.tolist()) if p.shape == self._shape else None

    def state(self, parameter: ArrayLike) -> CableState:
        """``model.state(anchor, attach, parameter)``."""
        one = self._float_path(_float_state, parameter)
        return one if one is not None else self._catenary.state(self.anchor, self.attach, parameter)

    def ends(self, parameter: ArrayLike) -> CableEnds:
        """``state(parameter)`` without its derivatives."""
        one = self._float_path(_float_ends, parameter)
        return one if one is not None else super().ends(parameter)

    def weight_share(self) -> FloatArray:
        """``model.weight_share(anchor, attach)`` [N]."""
        return np.asarray(self._catenary._half_weight * self._chord)

    def minimum_parameter(self) -> FloatArray:
        """``model.minimum_parameter(anchor, attach)`` [N]."""
        return np.asarray(self._catenary._floor_factor * self._chord)
