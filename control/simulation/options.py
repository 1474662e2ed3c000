"""How :func:`~cablekit.control.simulation.simulate` integrates: the solver's options.

The problem (robot, times, commanded lengths, initial state, cable model,
dashpots, external force) is what is simulated; :class:`SimulationOptions`
is how: the integrator, its step and its tolerances.
"""

from __future__ import annotations

import dataclasses
from enum import Enum

from cablekit import validate
from cablekit.errors import ArgumentError

#: scipy's adaptive solvers that ``method="solve_ivp"`` can use (``ivp_method``).
IVP_METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")


class Integrator(str, Enum):
    """How :func:`~cablekit.control.simulation.simulate` integrates.

    Attributes:
        FIXED: The linearly implicit theta method with a fixed step (the
            package docstring).
        SOLVE_IVP: scipy's adaptive solvers (``ivp_method``), for reference.
    """

    FIXED = "fixed"
    SOLVE_IVP = "solve_ivp"


def integrator(method: str | Integrator, name: str = "method") -> Integrator:
    """``method`` as an :class:`Integrator`.

    Raises:
        ArgumentError: Not one of the integrators (the valid ones listed).
    """
    try:
        return Integrator(method)
    except ValueError:
        valid = ", ".join(repr(m.value) for m in Integrator)
        raise ArgumentError(name, method, valid) from None


def implicitness(theta: float) -> float:
    """Theta of the fixed-step method, checked to be in [0.5, 1].

    Raises:
        ArgumentError: Not a finite number in [0.5, 1].
    """
    value = validate.finite("implicitness", theta)
    if not 0.5 <= value <= 1.0:
        raise ArgumentError("implicitness", theta, "a number in [0.5, 1]")
    return value


def ivp_method(method: str) -> str:
    """``method`` checked to be one of :data:`IVP_METHODS`.

    Raises:
        ArgumentError: Another name (the valid ones listed).
    """
    if method not in IVP_METHODS:
        raise ArgumentError("ivp_method", method, ", ".join(map(repr, IVP_METHODS)))
    return method


@dataclasses.dataclass(frozen=True)
class SimulationOptions:
    """The integrator of :func:`~cablekit.control.simulation.simulate` and its settings.

    ``simulate(robot, t, unstretched, q0, options=SimulationOptions(...))``
    is ``simulate(robot, t, unstretched, q0, method=..., dt=..., ...)`` with
    the same defaults; every field is checked at construction.

    Attributes:
        integrator: ``"fixed"`` (the linearly implicit theta method) or
            ``"solve_ivp"`` (scipy's adaptive ``ivp_method``; vector-space
            configurations, nq = nv); ``simulate``'s ``method``.
        dt: Largest fixed step [s]; each output interval is split into equal
            steps no longer than dt (one step when dt is longer), > 0 and
            finite. None: the first output interval, t[1] - t[0].
        implicitness: theta of the fixed-step method in [0.5, 1]: 0.5
            trapezoidal (energy-conserving, second order), 1 implicit Euler.
        ivp_method: One of :data:`IVP_METHODS`, for ``"solve_ivp"``.
        rtol: Relative tolerance of ``"solve_ivp"`` [-].
        atol: Absolute tolerance of ``"solve_ivp"`` [m, rad, m/s, rad/s].

    Raises:
        ArgumentError: A field out of its range (the field and the range named).
    """

    integrator: Integrator = Integrator.FIXED
    dt: float | None = None
    implicitness: float = 0.5
    ivp_method: str = "RK45"
    rtol: float = 1e-9
    atol: float = 1e-12

    def __post_init__(self) -> None:
        object.__setattr__(self, "integrator", integrator(self.integrator, "integrator"))
        if self.dt is not None:
            validate.positive("dt", self.dt, "s")
        implicitness(self.implicitness)
        ivp_method(self.ivp_method)
        validate.tolerance("rtol", self.rtol)
        validate.tolerance("atol", self.atol)

    @classmethod
    def _unchecked(
        cls,
        method: str | Integrator,
        dt: float | None,
        implicitness: float,
        ivp_method: str,
        rtol: float,
        atol: float,
    ) -> SimulationOptions:
        """The options of ``simulate``'s keywords as given, checked later by ``simulate``.

        ``simulate`` checks only what its integrator uses, in the order it
        always has (a ``"solve_ivp"`` run ignores ``implicitness``).
        """
        self = object.__new__(cls)
        for name, value in (
            ("integrator", method),
            ("dt", dt),
            ("implicitness", implicitness),
            ("ivp_method", ivp_method),
            ("rtol", rtol),
            ("atol", atol),
        ):
            object.__setattr__(self, name, value)
        return self


#: The defaults of ``simulate``'s option keywords, for the check that they are not
#: mixed with ``options``.
KEYWORD_DEFAULTS = {
    "method": Integrator.FIXED,
    "dt": None,
    "implicitness": 0.5,
    "ivp_method": "RK45",
    "rtol": 1e-9,
    "atol": 1e-12,
}
