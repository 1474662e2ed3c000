"""Where a catenary runs: its plane and the points along it."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from cablekit.arrays import FloatArray
from cablekit.errors import CatenaryError
from cablekit.kinematics.cables.catenary.checks import _inverse_ea
from cablekit.kinematics.cables.catenary.profile import CatenaryProfile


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
