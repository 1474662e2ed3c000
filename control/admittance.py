"""Admittance of the position-based impedance controller (seed 002 eqs. 24-30).

The outer loop of the seed's impedance controller turns the cable-force
error ``dF`` [N] into a position correction ``e`` [m] through the admittance

    E(s) = dF(s) / (M s^2 + D s + K),

discretised with the bilinear (Tustin) transform s = (2/T)(z - 1)/(z + 1)
(the seed's eq. 25 prints ``(2z - 1)/(Tz + 1)``; its eqs. 26-28 are those of
the correct transform):

    e(n) = [T^2 (dF(n) + 2 dF(n-1) + dF(n-2)) - w2 e(n-1) - w3 e(n-2)] / w1,
    w1 = 4M + 2DT + KT^2,  w2 = 2KT^2 - 8M,  w3 = KT^2 + 4M - 2DT.

Tustin keeps the static gain: a constant error ``dF`` settles at
``e = dF / K`` exactly (for K > 0). With K = 0 the admittance integrates the
force error, so a position loop behind it holds the force without offset.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from cablekit.arrays import FloatArray
from cablekit.errors import AdmittanceError

__all__ = ["Admittance"]

Value = float | FloatArray


def _check(name: str, value: float, positive: bool) -> float:
    number = float(value)
    if not math.isfinite(number) or (number <= 0 if positive else number < 0):
        raise AdmittanceError(name, value, "finite and > 0" if positive else "finite and >= 0")
    return number


def _check_finite(name: str, value: FloatArray) -> None:
    """Refuse a non-finite entry, naming its index and value."""
    if value.ndim == 0:
        if not math.isfinite(float(value)):
            raise AdmittanceError(
                f"{name} [N]" if name != "displacement" else f"{name} [m]",
                float(value),
                "a finite number (state unchanged)",
            )
        return
    bad = ~np.isfinite(value)
    if bad.any():
        index = tuple(int(i) for i in np.argwhere(bad)[0])
        where = ", ".join(map(str, index))
        raise AdmittanceError(
            f"{name}[{where}]", float(value[index]), "finite numbers (state unchanged)"
        )


class Admittance:
    """Discrete admittance ``dF -> e`` of seed 002 eqs. 24-29.

    Args:
        mass: Virtual mass M [kg] (> 0).
        damping: Virtual damping D [N s/m] (>= 0).
        stiffness: Virtual stiffness K [N/m] (>= 0; 0 integrates the force error).
        dt: Sample period T [s] (> 0).

    Raises:
        AdmittanceError: A parameter that is NaN, infinite or out of its range.

    Example:
        >>> adm = Admittance(mass=1.0, damping=20.0, stiffness=100.0, dt=1e-3)
        >>> *_, e = (adm.step(1.0) for _ in range(5000))  # the last e [m]: -> 1 N / 100 N/m
        >>> round(e, 6)
        0.01
    """

    def __init__(self, mass: float, damping: float, stiffness: float, dt: float) -> None:
        self.mass = _check("mass M [kg]", mass, positive=True)
        self.damping = _check("damping D [N s/m]", damping, positive=False)
        self.stiffness = _check("stiffness K [N/m]", stiffness, positive=False)
        self.dt = _check("dt T [s]", dt, positive=True)
        m, d, k, t = self.mass, self.damping, self.stiffness, self.dt
        self.w1 = 4.0 * m + 2.0 * d * t + k * t * t
        self.w2 = 2.0 * k * t * t - 8.0 * m
        self.w3 = k * t * t + 4.0 * m - 2.0 * d * t
        if not (
            all(math.isfinite(w) for w in (self.w1, self.w2, self.w3)) and 0.0 < t * t < math.inf
        ):
            raise AdmittanceError(
                "(mass, damping, stiffness, dt)",
                (m, d, k, t),
                "values whose Tustin coefficients 4M + 2DT + KT^2 and T^2 are finite and "
                "> 0 (no overflow or underflow)",
            )
        self._t2 = t * t
        self.reset()

    @property
    def coefficients(self) -> tuple[FloatArray, FloatArray]:
        """Transfer function ``H(z) = (b0 + b1 z^-1 + b2 z^-2)/(a0 + ...)`` as ``(b, a)``."""
        b = self._t2 * np.array([1.0, 2.0, 1.0])
        return b, np.array([self.w1, self.w2, self.w3])

    @property
    def static_gain(self) -> float:
        """Steady-state displacement per unit force error [m/N] (``inf`` when K = 0)."""
        return math.inf if self.stiffness == 0.0 else 1.0 / self.stiffness

    def reset(self) -> None:
        """Forget the past inputs and outputs (start from rest)."""
        self._f1: Value = 0.0
        self._f2: Value = 0.0
        self._e1: Value = 0.0
        self._e2: Value = 0.0
        self._shape: tuple[int, ...] | None = None

    def _check_shape(self, shape: tuple[int, ...]) -> None:
        if self._shape is None:
            self._shape = shape
        elif shape != self._shape:
            raise AdmittanceError(
                "force_error shape", shape, f"{self._shape} (the shape since the last reset())"
            )

    def step(self, force_error: float | ArrayLike) -> Value:
        """Advance one sample: force error dF(n) [N] -> displacement e(n) [m].

        ``force_error`` is a number or an array (one channel per element, e.g.
        one per cable); its shape must stay the same until :meth:`reset`.

        A non-finite force error (a NaN from a failed sensor read, an
        infinity) is refused: :class:`AdmittanceError` names the channel and
        its value, and the filter's state is left untouched, so the next valid
        :meth:`step` continues from the last valid sample (a NaN would
        otherwise stay in the state until :meth:`reset`).

        Raises:
            AdmittanceError: A non-finite force error, one whose displacement
                would overflow, or a shape that changed.
        """
        if isinstance(force_error, float | int) and not isinstance(force_error, bool):
            f: Value = float(force_error)
            if not math.isfinite(f):
                raise AdmittanceError("force_error [N]", f, "a finite number (state unchanged)")
            self._check_shape(())
        else:
            f = np.array(force_error, dtype=float)
            _check_finite("force_error", f)
            self._check_shape(f.shape)
            if f.ndim == 0:
                f = float(f)
        with np.errstate(over="ignore", invalid="ignore"):
            drive = self._t2 * (f + 2.0 * self._f1 + self._f2)
            e = (drive - self.w2 * self._e1 - self.w3 * self._e2) / self.w1
        if not np.isfinite(e).all():
            raise AdmittanceError(
                "force_error [N]",
                f,
                "a force error whose displacement stays finite for these M, D, K, dt "
                "(this one overflows; state unchanged)",
            )
        self._f2, self._f1 = self._f1, f
        self._e2, self._e1 = self._e1, e
        return e

    def set_output(self, displacement: float | ArrayLike) -> None:
        """Replace the latest output e(n) [m] by ``displacement`` (anti-windup).

        A loop that cannot follow the correction (its actuator saturates)
        clamps it and writes the clamped value back here, so the admittance
        does not integrate the force error it could not act on.
        """
        value = np.array(displacement, dtype=float)
        _check_finite("displacement", value)
        if isinstance(self._e1, float):
            self._e1 = float(value)
        else:
            if value.shape != self._e1.shape:
                raise AdmittanceError("displacement shape", value.shape, f"{self._e1.shape}")
            self._e1 = value

    def filter(self, force_errors: ArrayLike) -> FloatArray:
        """Run a batch of samples: ``(n, ...)`` force errors [N] -> ``(n, ...)`` displacements [m].

        The leading axis is time; trailing axes are independent channels. The
        filter continues from the current state and leaves it where
        :meth:`step` called ``n`` times would.

        Raises:
            AdmittanceError: A non-finite force error (the state is unchanged).
        """
        f = np.asarray(force_errors, dtype=float)
        if f.ndim == 0:
            raise AdmittanceError("force_errors shape", f.shape, "(n, ...) with a time axis first")
        _check_finite("force_errors", f)
        self._check_shape(f.shape[1:])
        if f.shape[0] == 0:
            return f.copy()
        # scipy.signal takes ~1 s to import; only the batched filter needs it.
        import scipy.signal

        b, a = self.coefficients
        # Normalised so that a[0] = 1: scipy < 1.17's lfiltic ignores a[0].
        b, a = b / a[0], a / a[0]
        shape = f.shape[1:]
        past_e = np.stack([np.broadcast_to(self._e1, shape), np.broadcast_to(self._e2, shape)])
        past_f = np.stack([np.broadcast_to(self._f1, shape), np.broadcast_to(self._f2, shape)])
        zi = np.empty((2, *shape))
        for index in np.ndindex(shape):
            at: tuple[Any, ...] = (slice(None), *index)
            zi[at] = scipy.signal.lfiltic(b, a, past_e[at], past_f[at])
        e, _ = scipy.signal.lfilter(b, a, f, axis=0, zi=zi)
        f_all = np.concatenate([past_f[::-1], f])  # dF(n-2), dF(n-1), dF(0), ...
        e_all = np.concatenate([past_e[::-1], e])
        self._f2, self._f1 = self._as_state(f_all[-2]), self._as_state(f_all[-1])
        self._e2, self._e1 = self._as_state(e_all[-2]), self._as_state(e_all[-1])
        return np.asarray(e, dtype=float)

    @staticmethod
    def _as_state(value: FloatArray) -> Value:
        return float(value) if value.ndim == 0 else value.copy()
