"""The inelastic catenary of a given H over the whole float range: plain, scaled or series."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from cablekit.arrays import BoolArray, FloatArray
from cablekit.kinematics.cables.catenary.checks import _check_h
from cablekit.kinematics.cables.catenary.chord_tension import _from_h
from cablekit.kinematics.cables.catenary.profile import (
    SLACK_LAMBDA,
    CatenaryDerivatives,
    CatenaryProfile,
)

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
