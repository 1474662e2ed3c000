"""The reasons of the samples the solve cannot balance: an empty box, a proof, or neither."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from cablekit.arrays import FloatArray
from cablekit.control.redundant_sqp.intervals import Intervals

_ENDS = ("attachment", "anchor")


def empty_reason(
    box: Intervals, k: int, lo: FloatArray, hi: FloatArray, names: Sequence[str]
) -> str:
    """Sample ``k``'s box is empty for a cable: no tension keeps both of its ends in bounds."""
    i = int(np.argmax(box.lower[k] - box.upper[k]))
    tb, ta = box.least[k, i]
    return (
        f"cable {names[i]!r}: no tension keeps both ends within {lo[i]:.6g} ... {hi[i]:.6g} N "
        f"at this pose (its least tensions are {tb:.6g} N at the attachment and {ta:.6g} N at "
        "the anchor; a slacker cable pulls harder under its own weight)"
    )


def proven_reason(
    box: Intervals,
    k: int,
    p: FloatArray,
    weight: FloatArray,
    residual: float,
    lo: FloatArray,
    hi: FloatArray,
    names: Sequence[str],
) -> str:
    """Sample ``k`` is proven infeasible: the binding bound of the cable with most ``weight``."""
    head = (
        "no tensions within the bounds balance the wrench: the best point found leaves "
        f"{residual:.3g} of it unbalanced and a separating plane proves that none do better"
    )
    if not (weight > 0).any():
        if (weight < 0).any():
            i = int(np.argmin(weight))
            return (
                f"{head}; cable {names[i]!r} would need an unbounded tension (outside the "
                "wrench-feasible workspace)"
            )
        return head + " (outside the wrench-feasible workspace)"
    i = int(np.argmax(weight))
    at_high = abs(box.upper[k, i] - p[i]) < abs(p[i] - box.lower[k, i])
    if at_high:
        end = _ENDS[int(box.upper_kind[k, i]) - 1]
        bound = f"its maximum {hi[i]:.6g} N at the {end} end"
    elif box.lower_kind[k, i] == 0:
        tb, ta = box.least[k, i]
        bound = (
            f"its least tension at this pose ({tb:.6g} N at the attachment, {ta:.6g} N at the "
            "anchor: a slacker cable pulls harder under its own weight)"
        )
    else:
        end = _ENDS[int(box.lower_kind[k, i]) - 1]
        bound = f"its minimum {lo[i]:.6g} N at the {end} end"
    more = int((weight > 0).sum()) - 1
    tail = f"; {more} more cable{'s' if more > 1 else ''} also bind" if more else ""
    return (
        f"{head}; the binding bound: cable {names[i]!r} at {bound}{tail} (outside the "
        "wrench-feasible workspace)"
    )


def unproven_reason(iterations: int, residual: float) -> str:
    """Neither a balanced point nor a proof: no bound is to blame."""
    return (
        f"no equilibrium within the tension bounds found in {iterations} iterations "
        f"(the best point found leaves {residual:.3g} of the wrench "
        "unbalanced); not proven infeasible, so no bound is to blame"
    )
