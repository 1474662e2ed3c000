"""Catenaries of given unstretched lengths: Irvine's equations solved for (H, V_A)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from cablekit.arrays import BoolArray, FloatArray
from cablekit.kinematics.cables.catenary.checks import _check, _fail, _inverse_ea, _positive
from cablekit.kinematics.cables.catenary.profile import (
    NEWTON_ITERATIONS,
    NEWTON_TOL,
    CatenaryProfile,
)
from cablekit.kinematics.cables.catenary.scaled import inelastic_catenary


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
