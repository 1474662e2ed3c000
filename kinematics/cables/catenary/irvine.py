"""The elastic (Irvine) catenary of a given chord tension: Newton on (log(V_B + T_B), L0)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from cablekit.arrays import BoolArray, FloatArray
from cablekit.kinematics.cables.catenary.inelastic import _Inelastic
from cablekit.kinematics.cables.catenary.profile import (
    _MAX_LOG_STEP,
    CHORD_RESIDUAL_TOL,
    CHORD_STEP_TOL,
    NEWTON_ITERATIONS,
)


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
