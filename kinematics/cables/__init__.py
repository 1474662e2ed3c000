"""Cable models: how a cable between an anchor A and an attachment B pulls on both.

A :class:`CableModel` maps one scalar parameter per cable span to the forces
at both ends, their derivatives with respect to that parameter, the end
tensions and the lengths; inverse dynamics solves for the parameters. For
every model the parameter is the *chord tension* p [N]: the tension itself
for a straight or elastic cable, and ``p = H chord / span`` for a catenary
(so it stays finite as the span goes to 0 and equals the tension of the
weightless limit).

Models are registered by name in :data:`CABLE_MODELS`;
``inverse_dynamics(robot, ..., cable_model="name")`` builds the model with
``CABLE_MODELS[name].from_cables(robot.cables)``. To add a model: subclass
:class:`CableModel`, set ``name``, implement ``from_cables`` and ``state``,
and add the class to :data:`CABLE_MODELS` (or :func:`register`). A model
whose state has per-pose work may also override ``at`` (a
:class:`CablesAt`: the model at fixed end points, what one-pose solvers call).
Solvers dispatch on what a model declares: ``linear = True`` with
:meth:`~CableModel.scaled` (forces proportional to the parameter: one linear
solve), optionally with closed forms of its tensions
(:meth:`~CableModel.scaled_tensions`, what a one-pose solve reads), and
``holds = True`` with :meth:`~CableModel.held` (a force law for held cables,
what forward kinematics and simulation need).

``state`` never raises for a per-sample numerical problem (a non-converged
solve, a degenerate span): those entries get ``valid = False`` and NaN
values, so one bad sample never fails a batch. Invalid *parameters of the
model* (a negative unit weight, EA <= 0) raise at construction.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import TYPE_CHECKING, ClassVar, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cablekit.arrays import BoolArray, FloatArray
from cablekit.errors import CableModelError

if TYPE_CHECKING:
    from cablekit.robots.spec import Cable


class CableState(NamedTuple):
    """Forces and lengths of cables for given parameters (leading axes ``(..., m)``).

    Attributes:
        force: Force of each cable on its attachment B, ``(..., m, 3)`` [N].
        dforce: d force / d parameter, ``(..., m, 3)`` [N / parameter unit].
        anchor_force: Force of each cable on its anchor A, ``(..., m, 3)`` [N].
        danchor_force: d anchor_force / d parameter, ``(..., m, 3)``.
        tension: Tension at B [N].
        anchor_tension: Tension at A (the winch end) [N].
        horizontal: Horizontal component of the tension at B [N].
        length: Arc length (stretched) [m].
        unstretched: Unstretched length [m] (equals ``length`` when inextensible).
        dtension: d tension / d parameter [-].
        danchor_tension: d anchor_tension / d parameter [-].
        valid: ``(..., m)`` True where the model is defined and its solve
            converged; False entries hold NaN.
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
    valid: BoolArray


class CableEnds(NamedTuple):
    """What a :class:`CableState` says of the cable ends, without the derivatives.

    Attributes:
        force: Force of each cable on its attachment B, ``(..., m, 3)`` [N].
        anchor_force: Force of each cable on its anchor A, ``(..., m, 3)`` [N].
        tension: Tension at B [N].
        anchor_tension: Tension at A (the winch end) [N].
        horizontal: Horizontal component of the tension at B [N].
        length: Arc length (stretched) [m].
        unstretched: Unstretched length [m].
        valid: ``(..., m)`` True where the model is defined (see :class:`CableState`).
    """

    force: FloatArray
    anchor_force: FloatArray
    tension: FloatArray
    anchor_tension: FloatArray
    horizontal: FloatArray
    length: FloatArray
    unstretched: FloatArray
    valid: BoolArray


class HeldState(NamedTuple):
    """Cables of given unstretched lengths between given end points (leading axes ``(..., m)``).

    What a held winch gives: the cable's force follows from where its ends
    are. Forward kinematics and simulation read this.

    Attributes:
        force: Force of each cable on its attachment B, ``(..., m, 3)`` [N].
        anchor_force: Force of each cable on its anchor A, ``(..., m, 3)`` [N].
        tension: Tension at B [N] (0 where slack).
        anchor_tension: Tension at A [N].
        stiffness: d force / d B with A fixed, ``(..., m, 3, 3)`` [N/m]
            (minus the cable's translational stiffness at B).
        length: Stretched arc length [m].
        slack: True where the cable is slack: shorter than its unstretched
            length (a straight elastic cable); it carries no force.
        valid: False where the state is undefined (coinciding ends, NaN,
            an inextensible catenary shorter than its chord, no convergence);
            those entries hold NaN.
    """

    force: FloatArray
    anchor_force: FloatArray
    tension: FloatArray
    anchor_tension: FloatArray
    stiffness: FloatArray
    length: FloatArray
    slack: BoolArray
    valid: BoolArray


class CablesAt:
    """A cable model's cables between fixed end points (see :meth:`CableModel.at`).

    For a solver that evaluates many parameters at one pose (a Newton loop
    in a control loop's call): ``state(p)`` equals
    ``model.state(anchor, attach, p)``, ``ends(p)`` its fields without the
    derivatives (for the last iterate, where no step follows), and
    ``weight_share()`` and ``minimum_parameter()`` the model's at these end
    points. Models may subclass it to do their per-pose work once; this base
    calls the model. The end points are read as they are at each call of
    this base, at construction by a subclass: do not change them in place.

    Args:
        model: The cable model.
        anchor: A ``(..., m, 3)`` [m].
        attach: B ``(..., m, 3)`` [m].
    """

    def __init__(self, model: CableModel, anchor: ArrayLike, attach: ArrayLike) -> None:
        self.model = model
        self.anchor, self.attach = anchor, attach

    def state(self, parameter: ArrayLike) -> CableState:
        """``model.state(anchor, attach, parameter)``: forces and lengths at parameters [N]."""
        return self.model.state(self.anchor, self.attach, parameter)

    def ends(self, parameter: ArrayLike) -> CableEnds:
        """``state(parameter)`` without its derivatives."""
        s = self.state(parameter)
        return CableEnds(
            s.force, s.anchor_force, s.tension, s.anchor_tension, s.horizontal, s.length,
            s.unstretched, s.valid,
        )  # fmt: skip

    def weight_share(self) -> FloatArray:
        """``model.weight_share(anchor, attach)`` ``(..., m)`` [N]."""
        return self.model.weight_share(self.anchor, self.attach)

    def minimum_parameter(self) -> FloatArray:
        """``model.minimum_parameter(anchor, attach)`` ``(..., m)`` [N]."""
        return self.model.minimum_parameter(self.anchor, self.attach)


class CableModel(ABC):
    """One cable model for all cables of a robot (one free span each)."""

    #: Name used by ``inverse_dynamics(..., cable_model=name)``.
    name: ClassVar[str]
    #: False for models whose cables must be one free span (a catenary hangs
    #: between two points; a straight cable may wrap through many frames).
    multi_span: ClassVar[bool] = True
    #: True when the forces are the parameter times directions that do not
    #: depend on it (straight and elastic cables): one linear solve suffices,
    #: and the model implements :meth:`scaled`.
    linear: ClassVar[bool] = False
    #: True when the model has a force law for held cables (it implements
    #: :meth:`held`: elastic cables, catenaries).
    holds: ClassVar[bool] = False
    #: True when a held cable's length is a constraint that fixes the pose by
    #: geometry alone (weightless and inextensible: the straight model), so
    #: forward kinematics solves lengths, not statics. A subclass that
    #: overrides :meth:`scaled` (a different force law) must declare it again.
    rigid: ClassVar[bool] = False

    @classmethod
    @abstractmethod
    def from_cables(cls, cables: Sequence[Cable]) -> CableModel:
        """Build the model from the spec's cable parameters (unit weight, EA, ...)."""

    @abstractmethod
    def state(self, anchor: ArrayLike, attach: ArrayLike, parameter: ArrayLike) -> CableState:
        """Cable state for world points A, B ``(..., m, 3)`` [m] and parameters ``(..., m)`` [N]."""

    def at(self, anchor: ArrayLike, attach: ArrayLike) -> CablesAt:
        """The cables between end points A, B ``(..., m, 3)`` [m], for many parameters there.

        ``at(A, B).state(p)`` equals ``state(A, B, p)``; a model whose state
        has per-pose work (chords, planes) overrides this to do it once.
        """
        return CablesAt(self, anchor, attach)

    def for_spans(self, span_cable: NDArray[np.int_]) -> CableModel:
        """The model applied span by span: per-cable parameters repeated per span.

        ``span_cable`` ``(S,)`` gives the cable of every span (a routed cable
        has several). Models without per-cable parameters return themselves.
        """
        return self

    def parameter_from_tension(
        self, anchor: ArrayLike, attach: ArrayLike, tension: ArrayLike
    ) -> FloatArray:
        """The parameter of a cable whose weightless tension is ``tension`` [N] (a start)."""
        return np.array(tension, dtype=float)

    def minimum_parameter(self, anchor: ArrayLike, attach: ArrayLike) -> FloatArray:
        """Smallest parameter for which the model is defined, ``(..., m)`` [N] (default 0)."""
        a = np.asarray(anchor, dtype=float)
        return np.zeros(a.shape[:-1])

    def held(
        self,
        anchor: ArrayLike,
        attach: ArrayLike,
        unstretched: ArrayLike,
        start: ArrayLike | None = None,
    ) -> HeldState:
        """Cables of unstretched lengths ``unstretched`` ``(..., m)`` [m] between A and B.

        Models whose force follows from the end points and the unstretched
        length (elastic cables, catenaries) implement this; never raises for
        per-entry problems (``valid = False``). ``start``: the forces on B
        ``(..., m, 3)`` [N] of a nearby state (an outer solve's previous
        iterate), for models that solve for their state iteratively.

        Raises:
            CableModelError: The model has no force law for held cables (an
                inextensible straight cable: its length is a constraint).
        """
        raise CableModelError(
            self.name,
            [k for k, c in CABLE_MODELS.items() if c.holds],
            what="cable model with a force law for held cables (unstretched lengths)",
        )

    def scaled(self, unit: CableState, parameter: ArrayLike) -> CableState:
        """The state at ``parameter`` ``(..., m)`` from the state at parameter 1 (same ends).

        What a :attr:`linear` model implements: its forces are the parameter
        times the unit state's. ``unit`` must be a state of this model at
        parameter 1.

        Raises:
            CableModelError: The model is not linear.
        """
        raise CableModelError(
            self.name,
            [k for k, c in CABLE_MODELS.items() if c.linear],
            what="linear cable model (forces proportional to the parameter)",
        )

    def scaled_tensions(
        self, direction: FloatArray, length: FloatArray, parameter: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray] | None:
        """The tensions :meth:`scaled` gives, in closed form, or None (the default: none).

        What a one-pose solver calls for a :attr:`linear` model: the tensions
        without the forces, on plain arrays. A model without closed forms
        returns None and is solved with :meth:`scaled`. A class that
        overrides :meth:`scaled` alone gets this default back: the closed
        forms it would inherit are those of another ``scaled``.

        Args:
            direction: Unit vectors from B toward A ``(..., m, 3)``.
            length: Chord lengths ``(..., m)`` [m], all > 0.
            parameter: Parameters ``(..., m)``.

        Returns:
            The tension at B, at A and its horizontal component [N], and the
            unstretched length [m], each ``(..., m)``; or None.
        """
        return None

    def __init_subclass__(cls, **kwargs: object) -> None:
        """A class overriding :meth:`scaled` alone: the base `scaled_tensions` and `rigid`."""
        super().__init_subclass__(**kwargs)
        if "scaled" in vars(cls) and "scaled_tensions" not in vars(cls):
            setattr(cls, "scaled_tensions", CableModel.scaled_tensions)  # noqa: B010
        if "scaled" in vars(cls) and "rigid" not in vars(cls):
            cls.rigid = False

    def weight_share(self, anchor: ArrayLike, attach: ArrayLike) -> FloatArray:
        """Weight each cable hangs on its attachment to first order in the sag, ``(..., m)`` [N].

        Half the cable's weight, w c / 2 for chord c, whatever the cable's
        slope (zero for weightless models, the default). Straight cables that
        carry it (a downward force at each attachment) are the first-order
        sag solution the nonlinear solves start from.
        """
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
from cablekit.kinematics.cables.straight import Elastic, Straight  # noqa: E402

#: Cable model classes by name: what ``inverse_dynamics(..., cable_model=name)`` reads.
CABLE_MODELS: dict[str, type[CableModel]] = {
    Straight.name: Straight,
    Elastic.name: Elastic,
    Catenary.name: Catenary,
}


def register(model: type[CableModel]) -> type[CableModel]:
    """Add a cable model class to :data:`CABLE_MODELS` under its ``name`` (a decorator)."""
    if not (isinstance(model, type) and issubclass(model, CableModel)):
        raise TypeError(f"register needs a CableModel subclass, got {model!r}")
    CABLE_MODELS[model.name] = model
    return model


def cable_model(name: str | CableModel, cables: Sequence[Cable]) -> CableModel:
    """The model called ``name`` built from ``cables`` (a model instance passes through).

    Raises:
        CableModelError: No model of that name (the message lists the valid ones).
    """
    if isinstance(name, CableModel):
        return name
    key = getattr(name, "value", name)
    cls = CABLE_MODELS.get(key) if isinstance(key, str) else None
    if cls is None:
        raise CableModelError(str(key), sorted(CABLE_MODELS))
    return cls.from_cables(cables)


__all__ = [
    "CABLE_MODELS",
    "CableEnds",
    "CableModel",
    "CablesAt",
    "CableState",
    "HeldState",
    "Catenary",
    "Elastic",
    "CatenaryDerivatives",
    "CatenaryProfile",
    "Straight",
    "catenary_shape",
    "elastic_catenary",
    "elastic_catenary_from_h",
    "inelastic_catenary",
    "cable_model",
    "plane_geometry",
    "register",
]
