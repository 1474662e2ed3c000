"""Catenaries of given chord tensions or horizontal tensions, with their derivatives."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from cablekit.arrays import BoolArray, FloatArray
from cablekit.kinematics.cables.catenary.checks import (
    _check,
    _check_h,
    _fail,
    _inverse_ea,
    _positive,
)
from cablekit.kinematics.cables.catenary.inelastic import (
    _Inelastic,
    _inelastic_entries,
    _inelastic_tangent,
)
from cablekit.kinematics.cables.catenary.irvine import (
    _elastic,
    _elastic_tangent,
    _Irvine,
    _stretched_length,
)
from cablekit.kinematics.cables.catenary.profile import CatenaryDerivatives, CatenaryProfile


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
