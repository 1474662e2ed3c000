"""Heavy cables: the inelastic catenary and the elastic (Irvine) catenary.

Every function works in the vertical plane of one cable, with the lower end
B (the platform attachment) at the origin, x horizontal toward the upper end
A (the anchor, the winch end) and z up: the span ``l > 0`` is the horizontal
distance from B to A and the rise ``h`` the height of A above B (any sign).
``w`` is the cable's weight per unit length [N/m], ``H`` the horizontal
component of the tension (constant along the cable) [N], ``V_B`` the vertical
force the cable exerts on B (upward positive) and ``V_A`` the vertical force
the anchor exerts on the cable [N]; the cable weighs ``V_A - V_B``.

Inelastic catenary through B and A for a given H (DESIGN.md section 6), with
lambda = w l / (2 H) and mu = asinh(w h / (2 H sinh(lambda))):

    z(x) = (H/w) [cosh(w x / H + mu - lambda) - cosh(mu - lambda)]
    V_B = H sinh(mu - lambda),  V_A = H sinh(mu + lambda)
    T_B = H cosh(mu - lambda),  T_A = H cosh(mu + lambda),  T_A - T_B = w h
    L = (2 H / w) cosh(mu) sinh(lambda),  L^2 = h^2 + (sinh(lambda)/lambda)^2 l^2

Elastic (Irvine) catenary of unstretched length L0 and axial stiffness EA,
with V = V_A and V_B = V - w L0:

    X = H L0/EA + (H/w) [asinh(V/H) - asinh(V_B/H)]
    Z = (L0/EA)(V - w L0/2) + (H/w) [sqrt(1 + (V/H)^2) - sqrt(1 + (V_B/H)^2)]

:func:`elastic_catenary` solves (H, V) from (l, h, L0) by Newton on the exact
flexibility Jacobian; :func:`elastic_catenary_from_h` solves (V, L0) for a
given H (what inverse dynamics needs). Every function is vectorised over
broadcastable arrays (cables x samples) and returns analytic derivatives.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cablekit.errors import CatenaryError
from cablekit.kinematics.cables import CableModel, CableState

__all__ = [
    "Catenary",
    "CatenaryDerivatives",
    "CatenaryProfile",
    "catenary_shape",
    "elastic_catenary",
    "elastic_catenary_from_h",
    "inelastic_catenary",
    "plane_geometry",
]

FloatArray = NDArray[np.float64]

#: Relative tolerance of the elastic Newton solves [-].
NEWTON_TOL = 1e-14
#: Iterations of the elastic Newton solves.
NEWTON_ITERATIONS = 60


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
    """Derivatives with respect to (H, span, rise), stacked on a last axis of 3.

    Attributes:
        v_attach: d V_B / d(H, l, h) [-, N/m, N/m].
        v_anchor: d V_A / d(H, l, h) [-, N/m, N/m].
        length: d L / d(H, l, h) [m/N, -, -] (stretched arc length).
        unstretched: d L0 / d(H, l, h) [m/N, -, -].
    """

    v_attach: FloatArray
    v_anchor: FloatArray
    length: FloatArray
    unstretched: FloatArray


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
    what: str, arr: FloatArray, names: Sequence[str] | None, others: dict[str, FloatArray]
) -> None:
    bad = ~(arr > 0)
    if bad.any():
        b = np.broadcast_arrays(arr, *others.values())
        idx = tuple(int(i) for i in np.argwhere(np.broadcast_to(bad, b[0].shape))[0])
        vals = {what: float(b[0][idx])}
        vals.update({k: float(a[idx]) for k, a in zip(others, b[1:])})
        raise _fail(f"{what} must be > 0", idx, names, **vals)


def inelastic_catenary(
    span: ArrayLike,
    rise: ArrayLike,
    unit_weight: ArrayLike,
    horizontal: ArrayLike,
    names: Sequence[str] | None = None,
) -> tuple[CatenaryProfile, CatenaryDerivatives]:
    """Inelastic catenary from B to A for given horizontal tensions.

    Args:
        span: Horizontal distance l from B to A [m], > 0.
        rise: Height h of A above B [m].
        unit_weight: Weight per unit length w [N/m], > 0.
        horizontal: Horizontal tension H [N], > 0.
        names: Cable names along the last axis, used in error messages.

    Returns:
        The profile and its derivatives with respect to (H, l, h).

    Raises:
        CatenaryError: NaN, span <= 0, w <= 0 or H <= 0 (naming the cable and values).
    """
    l, h, w, H = (np.asarray(x, dtype=float) for x in (span, rise, unit_weight, horizontal))  # noqa: E741
    _check(names, span=l, rise=h, unit_weight=w, H=H)
    _positive("span", l, names, {"rise": h, "H": H})
    _positive("unit_weight", w, names, {"span": l, "H": H})
    _positive("H", H, names, {"span": l, "rise": h})
    lam = w * l / (2.0 * H)
    if (lam > 350.0).any():
        idx = tuple(int(i) for i in np.argwhere(np.broadcast_to(lam > 350.0, lam.shape))[0])
        b = np.broadcast_arrays(l, H, w)
        raise _fail(
            "H is too small for the span (w l / 2H > 350: the cable would be exponentially long)",
            idx,
            names,
            span=float(b[0][idx]),
            H=float(b[1][idx]),
            unit_weight=float(b[2][idx]),
        )
    sl, cl = np.sinh(lam), np.cosh(lam)
    a = w * h / (2.0 * H * sl)
    mu = np.arcsinh(a)
    sm, cm = np.sinh(mu), np.cosh(mu)
    vb, va = H * np.sinh(mu - lam), H * np.sinh(mu + lam)
    tb, ta = H * np.cosh(mu - lam), H * np.cosh(mu + lam)
    length = 2.0 * H / w * cm * sl
    # derivatives of lambda and mu with respect to (H, l, h)
    coth = cl / sl
    dlam = np.stack(np.broadcast_arrays(-lam / H, w / (2.0 * H), 0.0 * lam), axis=-1)
    da = np.stack(
        np.broadcast_arrays(
            a / H * (lam * coth - 1.0), -a * coth * w / (2.0 * H), w / (2.0 * H * sl)
        ),
        axis=-1,
    )
    dmu = da / cm[..., None]
    dH = np.stack(np.broadcast_arrays(1.0, 0.0 * lam, 0.0 * lam), axis=-1)
    e = (Ellipsis, None)
    dvb = dH * np.sinh(mu - lam)[e] + H[e] * np.cosh(mu - lam)[e] * (dmu - dlam)
    dva = dH * np.sinh(mu + lam)[e] + H[e] * np.cosh(mu + lam)[e] * (dmu + dlam)
    dlen = (2.0 / w)[e] * (
        dH * (cm * sl)[e] + H[e] * (sm * sl)[e] * dmu + H[e] * (cm * cl)[e] * dlam
    )
    Hb = np.broadcast_to(H, vb.shape)
    profile = CatenaryProfile(Hb.copy(), vb, va, tb, ta, length, length.copy())
    return profile, CatenaryDerivatives(dvb, dva, dlen, dlen.copy())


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
) -> tuple[FloatArray, FloatArray]:
    """Stretched arc length and its gradient with respect to (H, V, L0)."""
    vb = V - w * L0
    ta, tb = np.hypot(H, V), np.hypot(H, vb)
    ash = np.arcsinh(V / H) - np.arcsinh(vb / H)
    integral = V * ta - vb * tb + H * H * ash  # 2 w * int T ds0
    length = L0 + inv_ea * integral / (2.0 * w)
    # d(integral): d/dV [V T + H^2 asinh(V/H)] = 2 T ; d/dH = 2 H asinh(V/H)
    g = np.empty(length.shape + (3,))
    g[..., 0] = inv_ea * (2.0 * H * ash) / (2.0 * w)
    g[..., 1] = inv_ea * (2.0 * ta - 2.0 * tb) / (2.0 * w)
    g[..., 2] = 1.0 + inv_ea * (2.0 * tb * w) / (2.0 * w)
    return length, g


def _inverse_ea(ea: FloatArray) -> FloatArray:
    return np.where(np.isinf(ea), 0.0, 1.0 / np.where(np.isinf(ea), 1.0, ea))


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
    l, h, w, E, H = (  # noqa: E741
        np.asarray(x, dtype=float) for x in (span, rise, unit_weight, ea, horizontal)
    )
    _check(names, span=l, rise=h, unit_weight=w, ea=E, H=H)
    _positive("ea", E, names, {"span": l, "H": H})
    prof, der = inelastic_catenary(l, h, w, H, names)
    if np.isinf(E).all():
        return prof, der
    l, h, w, E, H = np.broadcast_arrays(l, h, w, E, H)  # noqa: E741
    inv_ea = _inverse_ea(E)
    V = prof.v_anchor.copy()
    L0 = prof.length / (1.0 + 0.5 * (prof.tension_anchor + prof.tension_attach) * inv_ea)
    for _ in range(NEWTON_ITERATIONS):
        X, Z, J = _irvine(H, V, L0, w, inv_ea)
        rx, rz = X - l, Z - h
        a, b, c, d = J[..., 0, 1], J[..., 0, 2], J[..., 1, 1], J[..., 1, 2]
        det = a * d - b * c
        dV = -(d * rx - b * rz) / det
        dL = -(-c * rx + a * rz) / det
        V, L0 = V + dV, L0 + dL
        if (np.abs(dV) <= NEWTON_TOL * np.maximum(np.abs(V), H)).all() and (
            np.abs(dL) <= NEWTON_TOL * L0
        ).all():
            break
    else:
        bad = ~(np.abs(dL) <= 1e-10 * L0)
        if bad.any():
            idx = tuple(int(i) for i in np.argwhere(bad)[0])
            raise _fail(
                "the elastic catenary for this H did not converge",
                idx,
                names,
                span=float(l[idx]),
                rise=float(h[idx]),
                H=float(H[idx]),
            )
    X, Z, J = _irvine(H, V, L0, w, inv_ea)
    vb = V - w * L0
    length, g = _stretched(H, V, L0, w, inv_ea)
    # implicit derivatives of (V, L0) with respect to (H, l, h): G = (X - l, Z - h) = 0
    Jy = J[..., :, 1:]  # d G / d(V, L0)
    rhs = np.zeros(J.shape[:-2] + (2, 3))
    rhs[..., :, 0] = -J[..., :, 0]
    rhs[..., 0, 1] = 1.0
    rhs[..., 1, 2] = 1.0
    dy = np.asarray(np.linalg.solve(Jy, rhs), dtype=np.float64)  # (..., 2, 3): d V, d L0
    dV, dL0 = dy[..., 0, :], dy[..., 1, :]
    dH = np.zeros_like(dV)
    dH[..., 0] = 1.0
    dvb = dV - w[..., None] * dL0
    dlen = g[..., 0:1] * dH + g[..., 1:2] * dV + g[..., 2:3] * dL0
    profile = CatenaryProfile(H.copy(), vb, V, np.hypot(H, vb), np.hypot(H, V), length, L0)
    return profile, CatenaryDerivatives(dvb, dV, dlen, dL0)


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
    inv_ea = _inverse_ea(E)
    taut = L0 <= chord * (1.0 + 1e-9)
    if (taut & np.isinf(E)).any():
        idx = tuple(int(i) for i in np.argwhere(taut & np.isinf(E))[0])
        raise _fail(
            "an inextensible cable's length L0 must exceed the chord sqrt(l^2 + h^2)",
            idx,
            names,
            L0=float(L0[idx]),
            chord=float(chord[idx]),
            span=float(l[idx]),
            rise=float(h[idx]),
        )
    # start: inelastic catenary of length max(L0, 1.0001 chord) (1-D Newton in log H)
    target = np.where(taut, chord * (1.0 + 1e-4), L0)
    ratio = np.sqrt(np.maximum(target**2 - h**2, 0.0)) / l  # = sinh(lam)/lam
    lam = np.sqrt(6.0 * np.maximum(ratio - 1.0, 1e-12))  # small-lambda guess
    lam = np.where(ratio > 3.0, np.arcsinh(ratio * np.maximum(lam, 1.0)), lam)
    for _ in range(100):
        f = np.sinh(lam) / lam - ratio
        df = (lam * np.cosh(lam) - np.sinh(lam)) / lam**2
        step = f / df
        lam = np.where(lam - step > 0, lam - step, 0.5 * lam)
        if (np.abs(step) <= 1e-15 * lam).all():
            break
    H = w * l / (2.0 * lam)
    prof, _ = inelastic_catenary(l, h, w, H)
    V = prof.v_anchor
    # a taut elastic cable: straight-string tension as the start
    E_finite = np.where(np.isinf(E), 0.0, E)
    t_taut = E_finite * np.maximum(chord - L0, 0.0) / np.where(taut, L0, 1.0) + w * L0
    H = np.where(taut, t_taut * l / chord, H)
    V = np.where(taut, t_taut * h / chord + 0.5 * w * L0, V)
    for _ in range(NEWTON_ITERATIONS):
        X, Z, J = _irvine(H, V, L0, w, inv_ea)
        rx, rz = X - l, Z - h
        a, b, c, d = J[..., 0, 0], J[..., 0, 1], J[..., 1, 0], J[..., 1, 1]
        det = a * d - b * c
        dH = -(d * rx - b * rz) / det
        dV = -(-c * rx + a * rz) / det
        scale = np.where(H + dH <= 0.0, 0.5 * H / np.maximum(np.abs(dH), 1e-300), 1.0)
        scale = np.minimum(scale, 1.0)
        H, V = H + scale * dH, V + scale * dV
        small = (np.abs(dH) <= NEWTON_TOL * H) & (
            np.abs(dV) <= NEWTON_TOL * np.maximum(np.abs(V), H)
        )
        if (small | (np.hypot(rx, rz) <= NEWTON_TOL * chord)).all():
            break
    else:
        X, Z, _ = _irvine(H, V, L0, w, inv_ea)
        bad = ~(np.hypot(X - l, Z - h) <= 1e-9 * chord)
        if bad.any():
            idx = tuple(int(i) for i in np.argwhere(bad)[0])
            raise _fail(
                "the elastic catenary did not converge",
                idx,
                names,
                span=float(l[idx]),
                rise=float(h[idx]),
                L0=float(L0[idx]),
            )
    X, Z, J = _irvine(H, V, L0, w, inv_ea)
    vb = V - w * L0
    length, _ = _stretched(H, V, L0, w, inv_ea)
    profile = CatenaryProfile(H, vb, V, np.hypot(H, vb), np.hypot(H, V), length, L0)
    return profile, J[..., :, :2]


def plane_geometry(
    anchor: ArrayLike, attach: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Span, rise and horizontal unit vector from B toward A of world points ``(..., 3)``.

    Returns:
        ``span (...)`` [m], ``rise (...)`` [m], ``e (..., 3)`` (z component 0).
    """
    d = np.asarray(anchor, dtype=float) - np.asarray(attach, dtype=float)
    span = np.hypot(d[..., 0], d[..., 1])
    e = np.zeros_like(d)
    safe = np.where(span > 0, span, 1.0)
    e[..., 0] = d[..., 0] / safe
    e[..., 1] = d[..., 1] / safe
    return span, d[..., 2], e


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
    parametric solution; with ``ea = inf`` it is the arc length):
    x(s0) = H s0/EA + (H/w)[asinh((V_B + w s0)/H) - asinh(V_B/H)],
    z(s0) = (V_B s0 + w s0^2/2)/EA + (H/w)[sqrt(1 + ((V_B + w s0)/H)^2) - sqrt(1 + (V_B/H)^2)].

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
    s0 = profile.unstretched[..., None] * np.linspace(1.0, 0.0, num)
    x = H * s0 * inv_ea + H / w * (np.arcsinh((vb + w * s0) / H) - np.arcsinh(vb / H))
    z = (vb * s0 + 0.5 * w * s0**2) * inv_ea + H / w * (
        np.sqrt(1.0 + ((vb + w * s0) / H) ** 2) - np.sqrt(1.0 + (vb / H) ** 2)
    )
    return B[..., None, :] + x[..., None] * e[..., None, :] + z[..., None] * np.array([0, 0, 1.0])


class Catenary(CableModel):
    """Heavy-cable model: each cable hangs as a (possibly elastic) catenary.

    The model parameter of a cable is its horizontal tension H [N]. The force
    on the attachment B is ``H e + V_B z`` (e: horizontal unit vector from B
    toward the anchor); the force on the anchor is ``-H e - V_A z``.

    Args:
        unit_weight: Weight per unit length of each cable, ``(m,)`` [N/m], > 0.
        ea: Axial stiffness of each cable, ``(m,)`` [N] (``inf``: inextensible).
        names: Cable names (for error messages).
    """

    name = "catenary"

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
        for i, (wi, ei) in enumerate(zip(self.unit_weight, self.ea)):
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

    @property
    def elastic(self) -> bool:
        """True when any cable has a finite EA."""
        return bool(np.isfinite(self.ea).any())

    def state(self, anchor: ArrayLike, attach: ArrayLike, parameter: ArrayLike) -> CableState:
        """Forces and lengths for horizontal tensions ``parameter`` ``(..., m)`` [N]."""
        span, rise, e = plane_geometry(anchor, attach)
        H = np.asarray(parameter, dtype=float)
        if self.elastic:
            prof, der = elastic_catenary_from_h(
                span, rise, self.unit_weight, self.ea, H, self.names
            )
        else:
            prof, der = inelastic_catenary(span, rise, self.unit_weight, H, self.names)
        z = np.array([0.0, 0.0, 1.0])
        force = prof.horizontal[..., None] * e + prof.v_attach[..., None] * z
        dforce = e + der.v_attach[..., 0, None] * z
        anchor_force = -prof.horizontal[..., None] * e - prof.v_anchor[..., None] * z
        danchor = -e - der.v_anchor[..., 0, None] * z
        return CableState(
            force=force,
            dforce=dforce,
            anchor_force=anchor_force,
            danchor_force=danchor,
            tension=prof.tension_attach,
            anchor_tension=prof.tension_anchor,
            horizontal=prof.horizontal,
            length=prof.length,
            unstretched=prof.unstretched,
            dtension=(prof.horizontal + prof.v_attach * der.v_attach[..., 0]) / prof.tension_attach,
            danchor_tension=(prof.horizontal + prof.v_anchor * der.v_anchor[..., 0])
            / prof.tension_anchor,
        )

    def parameter_from_tension(
        self, anchor: ArrayLike, attach: ArrayLike, tension: ArrayLike
    ) -> FloatArray:
        """Horizontal tension of a straight cable of tension ``tension``: a start for H."""
        span, rise, _ = plane_geometry(anchor, attach)
        return np.asarray(tension, dtype=float) * span / np.hypot(span, rise)

    def minimum_parameter(self, anchor: ArrayLike, attach: ArrayLike) -> FloatArray:
        """H below which the catenary is exponentially long (w l / 2H > 300) [N]."""
        span, _, _ = plane_geometry(anchor, attach)
        return self.unit_weight * span / 600.0

    def shape(
        self, anchor: ArrayLike, attach: ArrayLike, parameter: ArrayLike, num: int = 50
    ) -> FloatArray:
        """Points ``(..., m, num, 3)`` along each cable, anchor first."""
        span, rise, _ = plane_geometry(anchor, attach)
        H = np.asarray(parameter, dtype=float)
        if self.elastic:
            prof, _ = elastic_catenary_from_h(span, rise, self.unit_weight, self.ea, H, self.names)
        else:
            prof, _ = inelastic_catenary(span, rise, self.unit_weight, H, self.names)
        return catenary_shape(anchor, attach, self.unit_weight, prof, self.ea, num)
