"""A cable of a robot: its route of frames and its physical parameters.

A cable is an ordered list of frames (winch end first) plus the numbers of
its cable model; the bodies know nothing of it. :class:`Cable` checks its
values at construction, :func:`check_cables` a robot's list of them.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from cablekit.errors import SpecError
from cablekit.robots.platform import as_float
from cablekit.robots.platform import shown as short_repr

__all__ = ["CABLE_KEYS", "Cable", "check_cables"]

#: The numbers of a cable a spec may give (per cable or in ``[cable_defaults]``).
CABLE_KEYS = ("unit_weight", "ea", "ea_per_tension", "tension_min", "tension_max", "l_drive")


@dataclass(frozen=True)
class Cable:
    """One cable: an ordered route of frames and its physical parameters.

    Attributes:
        name: Cable name, unique within a robot.
        route: Frame names the cable passes through, winch (anchor) end first
            and platform/attachment end last; at least two.
        unit_weight: Weight per unit length [N/m].
        ea: Axial stiffness E*A [N]; ``math.inf`` for an inextensible cable.
        tension_min: Lower tension bound [N].
        tension_max: Upper tension bound [N].
        l_drive: Length of cable from the winch to the first route frame [m].
        ea_per_tension: c of the tension-dependent axial stiffness
            EA(T) = ea + c T [-] (synthetic ropes stiffen under load); default 0.
    """

    name: str
    route: tuple[str, ...]
    unit_weight: float = 0.0
    ea: float = math.inf
    tension_min: float = 0.0
    tension_max: float = math.inf
    l_drive: float = 0.0
    ea_per_tension: float = 0.0

    def __post_init__(self) -> None:
        """Check the values; raise :class:`SpecError` naming the bad one."""
        if not isinstance(self.name, str) or not self.name:
            raise SpecError(f"cable name must be a non-empty string, got {short_repr(self.name)}")
        route: object = self.route
        if isinstance(route, (str, bytes)):
            raise SpecError(
                f"cable {self.name!r}: route must be a list of frame names, "
                f"got the string {short_repr(route)}"
            )
        if not isinstance(route, Iterable):
            raise SpecError(
                f"cable {self.name!r}: route must be a list of frame names, got {short_repr(route)}"
            )
        object.__setattr__(self, "route", tuple(route))
        if len(self.route) < 2 or not all(isinstance(f, str) and f for f in self.route):
            raise SpecError(
                f"cable {self.name!r}: route must list at least 2 frame names, got {self.route!r}"
            )
        checks = [
            ("unit_weight", self.unit_weight, "[N/m] >= 0", lambda v: v >= 0 and math.isfinite(v)),
            ("ea", self.ea, "[N] > 0 (or inf)", lambda v: v > 0),
            ("tension_min", self.tension_min, "[N] >= 0, finite", lambda v: 0 <= v < math.inf),
            ("tension_max", self.tension_max, "[N] > 0", lambda v: v > 0),
            ("l_drive", self.l_drive, "[m] >= 0, finite", lambda v: 0 <= v < math.inf),
            ("ea_per_tension", self.ea_per_tension, "[-] >= 0, finite", lambda v: 0 <= v < 1e6),
        ]
        for key, value, valid, ok in checks:
            number = as_float(value)
            if number is None or math.isnan(number) or not ok(number):
                raise SpecError(
                    f"cable {self.name!r}: {key} = {short_repr(value)} is invalid; valid: {valid}"
                )
        if self.tension_min > self.tension_max:
            raise SpecError(
                f"cable {self.name!r}: tension_min = {self.tension_min} N > "
                f"tension_max = {self.tension_max} N; valid: tension_min <= tension_max"
            )


def check_cables(cables: object) -> tuple[Cable, ...]:
    """Check that ``cables`` is a sequence of :class:`Cable` with unique names.

    Raises:
        SpecError: Not a sequence, an entry that is not a ``Cable``, or two
            cables with one name.
    """
    if isinstance(cables, (str, bytes, Mapping)) or not isinstance(cables, Iterable):
        raise SpecError(
            f"cables must be a sequence of Cable, got {type(cables).__name__} {short_repr(cables)}"
        )
    result = tuple(cables)
    seen: set[str] = set()
    for index, cable in enumerate(result):
        if not isinstance(cable, Cable):
            raise SpecError(
                f"cables[{index}] must be a Cable, got {type(cable).__name__} {short_repr(cable)}"
            )
        if cable.name in seen:
            raise SpecError(f"duplicate cable name {cable.name!r}")
        seen.add(cable.name)
    return result
