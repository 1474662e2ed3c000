"""The tension colour scale of every scene.

Scale: a cable's tension t [N] maps linearly onto matplotlib's *viridis*
colour map between ``low`` and ``high``: dark purple at ``low`` (slack side),
teal in the middle, yellow at ``high``; tensions outside the range are
clipped to its ends. A negative tension (a cable that would have to push: an
infeasible pose) is drawn in :data:`INFEASIBLE_COLOR`, red. By default
``low = 0`` N and ``high`` is the largest tension drawn, rounded up to 1, 2,
2.5 or 5 times a power of ten, so the legend reads in round numbers.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cablekit.arrays import FloatArray

__all__ = ["INFEASIBLE_COLOR", "TensionColorScale", "nice_ceiling"]


#: Nine evenly spaced samples of matplotlib's viridis map (RGB in 0..1).
_VIRIDIS = np.array(
    [
        (0.2670, 0.0049, 0.3294),
        (0.2788, 0.1755, 0.4834),
        (0.2297, 0.3224, 0.5457),
        (0.1727, 0.4488, 0.5579),
        (0.1276, 0.5669, 0.5506),
        (0.1579, 0.6838, 0.5017),
        (0.3692, 0.7889, 0.3829),
        (0.6785, 0.8637, 0.1895),
        (0.9932, 0.9062, 0.1439),
    ]
)

#: Colour of a cable with a negative (infeasible) tension, RGB in 0..1.
INFEASIBLE_COLOR = (0.85, 0.1, 0.1)


def nice_ceiling(value: float) -> float:
    """Smallest of 1, 2, 2.5, 5 times a power of ten that is >= ``value`` (> 0)."""
    if not math.isfinite(value) or value <= 0:
        return 1.0
    exponent = math.floor(math.log10(value))
    for step in (1.0, 2.0, 2.5, 5.0, 10.0):
        candidate = step * 10.0**exponent
        if candidate >= value * (1 - 1e-12):
            return candidate
    return 10.0 ** (exponent + 1)


class TensionColorScale(NamedTuple):
    """Linear viridis scale from ``low`` to ``high`` [N].

    Attributes:
        low: Tension drawn dark purple [N].
        high: Tension drawn yellow [N].
    """

    low: float
    high: float

    @classmethod
    def for_tensions(cls, tensions: ArrayLike, low: float = 0.0) -> TensionColorScale:
        """A scale from ``low`` to the round ceiling of the largest finite tension."""
        t = np.asarray(tensions, dtype=float)
        finite = t[np.isfinite(t)]
        top = float(finite.max()) if finite.size else 1.0
        high = nice_ceiling(max(top, low + 1e-9) - low) + low
        return cls(float(low), float(high))

    def rgb(self, tensions: ArrayLike) -> FloatArray:
        """Colours ``(..., 3)`` (RGB in 0..1) of ``tensions`` [N]."""
        t = np.asarray(tensions, dtype=float)
        span = self.high - self.low if self.high > self.low else 1.0
        s = np.clip((t - self.low) / span, 0.0, 1.0)
        s = np.where(np.isfinite(s), s, 0.0)
        x = s * (len(_VIRIDIS) - 1)
        i = np.minimum(np.floor(x).astype(int), len(_VIRIDIS) - 2)
        frac = (x - i)[..., None]
        out = _VIRIDIS[i] * (1 - frac) + _VIRIDIS[i + 1] * frac
        return np.where((t < 0)[..., None], np.array(INFEASIBLE_COLOR), out)

    def hex(self, tensions: ArrayLike) -> NDArray[np.int64]:
        """Colours of ``tensions`` as 0xRRGGBB integers (meshcat material colours)."""
        rgb = np.round(self.rgb(tensions) * 255).astype(np.int64)
        return (rgb[..., 0] << 16) | (rgb[..., 1] << 8) | rgb[..., 2]

    def css_gradient(self) -> str:
        """A CSS ``linear-gradient`` (left = low, right = high) for legends."""
        stops = ", ".join(
            f"rgb({int(r * 255)}, {int(g * 255)}, {int(b * 255)}) {100 * k / 8:.1f}%"
            for k, (r, g, b) in enumerate(_VIRIDIS)
        )
        return f"linear-gradient(to right, {stops})"
