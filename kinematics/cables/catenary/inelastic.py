"""The inelastic catenary from its chord tension, in the form regular at H = 0."""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple, TypeVar

import numpy as np

from cablekit.arrays import BoolArray, FloatArray
from cablekit.kinematics.cables.catenary.profile import _LAMBDA_FLOOR, SLACK_LAMBDA

_Num = TypeVar("_Num", float, FloatArray)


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
