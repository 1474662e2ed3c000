"""Cable models: how a cable between an anchor A and an attachment B pulls on both.

A :class:`CableModel` maps one scalar parameter per cable (the tension for
a straight cable, the horizontal tension H for a catenary) to the forces at
both ends, their derivatives with respect to that parameter, the end
tensions and the lengths; inverse dynamics solves for the parameters.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


class CableState(NamedTuple):
    """Forces and lengths of cables for given parameters (leading axes ``(..., m)``).

    Attributes:
        force: Force of each cable on its attachment B, ``(..., m, 3)`` [N].
        dforce: d force / d parameter, ``(..., m, 3)`` [N / parameter unit].
        anchor_force: Force of each cable on its anchor A, ``(..., m, 3)`` [N].
        danchor_force: d anchor_force / d parameter, ``(..., m, 3)``.
        tension: Tension at B [N].
        anchor_tension: Tension at A (the winch end) [N].
        horizontal: Horizontal component of the tension [N].
        length: Arc length (stretched) [m].
        unstretched: Unstretched length [m] (equals ``length`` when inextensible).
        dtension: d tension / d parameter [-].
        danchor_tension: d anchor_tension / d parameter [-].
    """

    force: FloatArray
    dforce: FloatArray
    anchor_force: FloatArray
    danchor_force: FloatArray
    tension: FloatArray
    anchor_tension: FloatArray
    horizontal: FloatArray
    length: FloatArray
    unstretched: FloatArray
    dtension: FloatArray
    danchor_tension: FloatArray


class CableModel(ABC):
    """One cable model for all cables of a robot (one free span each)."""

    #: Name used by ``inverse_dynamics(..., cable_model=name)``.
    name: ClassVar[str]

    @abstractmethod
    def state(self, anchor: ArrayLike, attach: ArrayLike, parameter: ArrayLike) -> CableState:
        """Cable state for world points A, B ``(..., m, 3)`` [m] and parameters ``(..., m)``."""

    @abstractmethod
    def parameter_from_tension(
        self, anchor: ArrayLike, attach: ArrayLike, tension: ArrayLike
    ) -> FloatArray:
        """The parameter of a straight cable of tension ``tension`` [N] (a starting guess)."""

    def minimum_parameter(self, anchor: ArrayLike, attach: ArrayLike) -> FloatArray:
        """Smallest parameter for which the model is defined, ``(..., m)`` (default 0)."""
        a = np.asarray(anchor, dtype=float)
        return np.zeros(a.shape[:-1])


from cablekit.kinematics.cables.catenary import (  # noqa: E402  (they subclass CableModel)
    Catenary,
    CatenaryDerivatives,
    CatenaryProfile,
    catenary_shape,
    elastic_catenary,
    elastic_catenary_from_h,
    inelastic_catenary,
    plane_geometry,
)
from cablekit.kinematics.cables.straight import Straight  # noqa: E402

#: Cable model classes by name.
CABLE_MODELS: dict[str, type[CableModel]] = {"straight": Straight, "catenary": Catenary}

__all__ = [
    "CABLE_MODELS",
    "CableModel",
    "CableState",
    "Catenary",
    "CatenaryDerivatives",
    "CatenaryProfile",
    "Straight",
    "catenary_shape",
    "elastic_catenary",
    "elastic_catenary_from_h",
    "inelastic_catenary",
    "plane_geometry",
]
