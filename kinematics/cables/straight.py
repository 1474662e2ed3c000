"""Straight (weightless, inextensible) cables: the force is t u along the chord."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cablekit.errors import ConfigurationError
from cablekit.kinematics.cables import CableModel, CableState

__all__ = ["Straight"]

FloatArray = NDArray[np.float64]


class Straight(CableModel):
    """A straight cable from B to A; its parameter is the tension t [N].

    The force on the attachment B is ``t u`` with ``u = (A - B)/|A - B|``
    (toward the anchor) and the force on the anchor is ``-t u``; the tension
    is the same at both ends.
    """

    name = "straight"

    def state(self, anchor: ArrayLike, attach: ArrayLike, parameter: ArrayLike) -> CableState:
        """Forces and lengths for tensions ``parameter`` ``(..., m)`` [N]."""
        d = np.asarray(anchor, dtype=float) - np.asarray(attach, dtype=float)
        length = np.linalg.norm(d, axis=-1)
        if (length <= 0).any():
            idx = tuple(int(i) for i in np.argwhere(length <= 0)[0])
            raise ConfigurationError(
                f"cable {idx[-1]} has zero length at index {idx}: A and B coincide; "
                "valid: |A - B| > 0"
            )
        u = d / length[..., None]
        t = np.broadcast_to(np.asarray(parameter, dtype=float), length.shape)
        ones = np.ones_like(length)
        return CableState(
            force=t[..., None] * u,
            dforce=u,
            anchor_force=-t[..., None] * u,
            danchor_force=-u,
            tension=t.copy(),
            anchor_tension=t.copy(),
            horizontal=t * np.hypot(u[..., 0], u[..., 1]),
            length=length,
            unstretched=length.copy(),
            dtension=ones,
            danchor_tension=ones.copy(),
        )

    def parameter_from_tension(
        self, anchor: ArrayLike, attach: ArrayLike, tension: ArrayLike
    ) -> FloatArray:
        """The tension itself."""
        return np.asarray(tension, dtype=float).copy()
