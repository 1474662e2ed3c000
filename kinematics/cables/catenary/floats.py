"""One pose's few inelastic cables on Python floats."""

from __future__ import annotations

import math

import numpy as np

from cablekit.arrays import FloatArray
from cablekit.kinematics.cables import CableEnds, CableState
from cablekit.kinematics.cables.catenary.inelastic import _inelastic_at, _inelastic_geometry
from cablekit.kinematics.cables.catenary.profile import SLACK_LAMBDA

#: Up to this many cables a state is computed with Python floats (faster than numpy there).
SMALL = 16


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
