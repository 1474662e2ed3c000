"""Input checks of the catenary functions: errors that name the cable and its values."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from cablekit.arrays import FloatArray
from cablekit.errors import CatenaryError
from cablekit.kinematics.cables.catenary.profile import SLACK_LAMBDA


def _fail(
    message: str, index: tuple[int, ...], names: Sequence[str] | None, **values: object
) -> CatenaryError:
    cable = None
    if names is not None and index:
        cable = names[index[-1] % len(names)]
    at = f" at index {index}" if index else ""
    shown = ", ".join(f"{k} = {v!r}" for k, v in values.items())
    return CatenaryError(f"{message}{at} ({shown})", cable=cable, values=values)


def _check(names: Sequence[str] | None, **arrays: FloatArray) -> None:
    """Raise CatenaryError for NaN/inf anywhere in ``arrays`` (broadcast together)."""
    b = np.broadcast_arrays(*arrays.values())
    for key, arr in zip(arrays, b):
        bad = np.isnan(arr) | (np.isinf(arr) & (key != "ea"))
        if bad.any():
            idx = tuple(int(i) for i in np.argwhere(bad)[0])
            vals = {k: float(a[idx]) for k, a in zip(arrays, b)}
            raise _fail(f"{key} is not a finite number", idx, names, **vals)


def _positive(
    what: str,
    arr: FloatArray,
    names: Sequence[str] | None,
    others: dict[str, FloatArray],
    strict: bool = True,
) -> None:
    bad = ~(arr > 0) if strict else ~(arr >= 0)
    if bad.any():
        b = np.broadcast_arrays(arr, *others.values())
        idx = tuple(int(i) for i in np.argwhere(np.broadcast_to(bad, b[0].shape))[0])
        vals = {what: float(b[0][idx])}
        vals.update({k: float(a[idx]) for k, a in zip(others, b[1:])})
        raise _fail(f"{what} must be {'>' if strict else '>='} 0", idx, names, **vals)


def _inverse_ea(ea: FloatArray) -> FloatArray:
    return np.where(np.isinf(ea), 0.0, 1.0 / np.where(np.isinf(ea), 1.0, ea))


def _check_h(
    l: FloatArray,  # noqa: E741
    h: FloatArray,
    w: FloatArray,
    E: FloatArray,
    H: FloatArray,
    names: Sequence[str] | None,
) -> None:
    _check(names, span=l, rise=h, unit_weight=w, ea=E, H=H)
    _positive("span", l, names, {"rise": h, "H": H})
    _positive("unit_weight", w, names, {"span": l, "H": H})
    _positive("H", H, names, {"span": l, "rise": h})
    _positive("ea", E, names, {"span": l, "H": H})
    lam = w * l / (2.0 * H)
    if (lam >= SLACK_LAMBDA).any():
        idx = tuple(int(i) for i in np.argwhere(np.broadcast_to(lam >= SLACK_LAMBDA, lam.shape))[0])
        b = np.broadcast_arrays(l, H, w)
        raise _fail(
            f"H is too small for the span (w l / 2H >= {SLACK_LAMBDA:g}: the cable would be "
            "exponentially long)",
            idx,
            names,
            span=float(b[0][idx]),
            H=float(b[1][idx]),
            unit_weight=float(b[2][idx]),
        )
