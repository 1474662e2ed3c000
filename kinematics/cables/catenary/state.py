"""A :class:`~cablekit.kinematics.cables.CableState` from a catenary's end forces."""

from __future__ import annotations

import numpy as np

from cablekit.arrays import BoolArray, FloatArray
from cablekit.kinematics.cables import CableState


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
