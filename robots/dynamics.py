"""Rigid-body dynamics of a robot at a batch of configurations: Pinocchio, one sample at a time.

Each function takes checked ``(n, nq)`` configurations (and ``(n, nv)``
velocities, accelerations) and the Pinocchio data it fills (the robot's
scratch), and returns a new array with the sample axis first;
:class:`~cablekit.robots.CableRobot` checks the input and calls them.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from cablekit.arrays import FloatArray

__all__ = [
    "coriolis_matrix",
    "generalized_gravity",
    "mass_matrix",
    "nonlinear_effects",
    "rnea",
]


def mass_matrix(model: pin.Model, data: pin.Data, qs: FloatArray) -> FloatArray:
    """Joint-space mass matrices M(q) ``(n, nv, nv)`` [kg, kg m, kg m^2], both triangles."""
    nv = int(model.nv)
    out = np.empty((len(qs), nv, nv))
    for k, qi in enumerate(qs):
        upper = np.triu(pin.crba(model, data, qi))
        out[k] = upper + np.triu(upper, 1).T
    return out


def coriolis_matrix(model: pin.Model, data: pin.Data, qs: FloatArray, vs: FloatArray) -> FloatArray:
    """Coriolis matrices C(q, v) ``(n, nv, nv)``, with C v the Coriolis and centrifugal forces."""
    nv = int(model.nv)
    out = np.empty((len(qs), nv, nv))
    for k, (qi, vi) in enumerate(zip(qs, vs)):
        out[k] = pin.computeCoriolisMatrix(model, data, qi, vi)
    return out


def generalized_gravity(model: pin.Model, data: pin.Data, qs: FloatArray) -> FloatArray:
    """Generalized gravity g(q) ``(n, nv)`` [N, N m]."""
    out = np.empty((len(qs), int(model.nv)))
    for k, qi in enumerate(qs):
        out[k] = pin.computeGeneralizedGravity(model, data, qi)
    return out


def nonlinear_effects(
    model: pin.Model, data: pin.Data, qs: FloatArray, vs: FloatArray
) -> FloatArray:
    """C(q, v) v + g(q) ``(n, nv)`` [N, N m]."""
    out = np.empty((len(qs), int(model.nv)))
    for k, (qi, vi) in enumerate(zip(qs, vs)):
        out[k] = pin.nonLinearEffects(model, data, qi, vi)
    return out


def rnea(
    model: pin.Model, data: pin.Data, qs: FloatArray, vs: FloatArray, accs: FloatArray
) -> FloatArray:
    """Inverse dynamics tau = M a + C v + g ``(n, nv)`` [N, N m]."""
    out = np.empty((len(qs), int(model.nv)))
    for k, (qi, vi, ai) in enumerate(zip(qs, vs, accs)):
        out[k] = pin.rnea(model, data, qi, vi, ai)
    return out
