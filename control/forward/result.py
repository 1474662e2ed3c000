"""What forward kinematics returns: :class:`ForwardResult`, its status codes and row operations."""

from __future__ import annotations

import enum
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from cablekit.arrays import BoolArray, FloatArray
from cablekit.outcomes import Reasons

__all__ = ["Failure", "ForwardResult", "ForwardStatus"]


class ForwardStatus(enum.IntEnum):
    """Per-sample outcome of forward kinematics (``ForwardResult.status``)."""

    CONVERGED = 0  #: a stable equilibrium found to the tolerance, every cable taut
    #: converged, but the tangent stiffness is not positive definite (an
    #: answer, not a failure: ``converged`` is True and the reason is "")
    UNSTABLE = 1
    #: no equilibrium (straight cables: no pose of these lengths) to the
    #: tolerance: the steps stalled or the iterations ran out
    NOT_CONVERGED = 2
    #: a cable would be slack (or would push) at the equilibrium found
    SLACK = 3
    #: a cable's state is undefined at the start (an inextensible catenary
    #: not longer than its chord, ends above one another)
    INVALID_STATE = 4
    #: the cables' wrench matrix is singular: no tensions balance the load
    SINGULAR = 5
    #: an unstretched length is NaN or not > 0: the sample is not solved
    INVALID_LENGTH = 6


class Failure(NamedTuple):
    """Why one sample did not converge: its status code and the sentence naming the cable."""

    status: ForwardStatus
    text: str


class ForwardResult(NamedTuple):
    """Equilibrium poses and cable tensions (leading axis n = samples, m = cables).

    Attributes:
        q: ``(n, nq)`` equilibrium configurations [m, rad] (the last iterate
            where not converged).
        tensions: ``(n, m)`` tension at the platform attachment [N] (NaN
            where not converged).
        anchor_tensions: ``(n, m)`` tension at the anchor (winch) end [N].
        residual: ``(n,)`` relative residual [-]: held cables
            ``||J^T (w_cables + wrench + w_gravity)|| / (M |g| + ||wrench|| +
            sum of the tensions)`` (catenaries: that norm at the solved chord
            tensions plus the norm of the wrench change that holds the
            lengths exactly, to first order); straight inextensible cables
            ``max_i |l_i - L0_i| / max_i L0_i``.
        converged: ``(n,)`` True where an equilibrium with every cable taut
            was found to the tolerance.
        stable: ``(n,)`` True where converged and the tangent stiffness is
            positive definite (straight inextensible cables: converged).
        reason: Per sample ``""`` when converged, else why (the cable and
            its value); ``reason(k)`` is ``reason[k]``.
        iterations: ``(n,)`` Newton / Levenberg-Marquardt iterations.
        stiffness: ``(n, nv)`` eigenvalues of the symmetrized tangent
            stiffness ``K = -d(generalized residual)/dq``, ascending
            [N/m, N m/rad, mixed]; ``inf`` for straight inextensible cables.
        asymmetry: ``(n,)`` ``||K - K^T|| / ||K||`` before symmetrizing [-]
            (rounding at an equilibrium; 0 for straight cables).
        lengths: ``(n, m)`` stretched cable lengths (arc lengths) [m].
        model: Name of the cable model used.
        status: ``(n,)`` ``int8`` :class:`ForwardStatus` codes (0: converged
            and stable).
    """

    q: FloatArray
    tensions: FloatArray
    anchor_tensions: FloatArray
    residual: FloatArray
    converged: BoolArray
    stable: BoolArray
    reason: Reasons
    iterations: NDArray[np.int_]
    stiffness: FloatArray
    asymmetry: FloatArray
    lengths: FloatArray
    model: str
    status: NDArray[np.int8]


def outcomes(
    converged: BoolArray, stable: BoolArray, failures: dict[int, Failure]
) -> tuple[Reasons, NDArray[np.int8]]:
    """The ``reason`` and ``status`` of every sample from what the solve recorded.

    A converged sample has reason ``""`` and status CONVERGED or UNSTABLE;
    the others the recorded failure (NOT_CONVERGED if none was recorded).
    """
    n = len(converged)
    status = np.where(stable, ForwardStatus.CONVERGED, ForwardStatus.UNSTABLE).astype(np.int8)
    texts = [""] * n
    for k in np.flatnonzero(~converged):
        failure = failures.get(int(k), Failure(ForwardStatus.NOT_CONVERGED, ""))
        status[k], texts[int(k)] = failure
    return Reasons(texts), status


def take(out: ForwardResult, idx: NDArray[np.int_]) -> ForwardResult:
    """The rows ``idx`` of a result."""
    values: list[Any] = list(out)
    return ForwardResult._make(
        x if f == "model" else Reasons(x[i] for i in idx) if f == "reason" else x[idx]
        for f, x in zip(ForwardResult._fields, values)
    )


def assign(
    out: ForwardResult, dst: NDArray[np.int_], other: ForwardResult, src: NDArray[np.int_]
) -> ForwardResult:
    """``out`` with its rows ``dst`` replaced by the rows ``src`` of ``other``."""
    values: list[Any] = []
    for f, x, y in zip(ForwardResult._fields, list[Any](out), list[Any](other)):
        if f == "model":
            values.append(x)
        elif f == "reason":
            row = Reasons(x)
            for i, j in zip(dst, src):
                row[int(i)] = y[int(j)]
            values.append(row)
        else:
            arr = np.array(x)
            arr[dst] = y[src]
            values.append(arr)
    return ForwardResult._make(values)


def concat(a: ForwardResult, b: ForwardResult) -> ForwardResult:
    """Two results one after the other (the model of the first)."""
    first: list[Any] = list(a)
    second: list[Any] = list(b)
    return ForwardResult._make(
        x if f == "model" else Reasons(x + y) if f == "reason" else np.concatenate([x, y])
        for f, x, y in zip(ForwardResult._fields, first, second)
    )
