"""The :class:`Catenary` cable model and its cables between fixed end points."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cablekit.arrays import BoolArray, FloatArray
from cablekit.errors import CatenaryError
from cablekit.kinematics.cables import CableEnds, CableModel, CablesAt, CableState, HeldState
from cablekit.kinematics.cables.catenary.checks import _inverse_ea
from cablekit.kinematics.cables.catenary.chord_tension import _from_chord_tension
from cablekit.kinematics.cables.catenary.floats import (
    SMALL,
    _float_cables,
    _float_ends,
    _float_state,
    _FloatCable,
)
from cablekit.kinematics.cables.catenary.inelastic import (
    _inelastic_entries,
    _inelastic_kernel,
    _inelastic_tangent,
)
from cablekit.kinematics.cables.catenary.irvine import _elastic, _elastic_tangent, _stretched_length
from cablekit.kinematics.cables.catenary.profile import SLACK_LAMBDA, CatenaryProfile
from cablekit.kinematics.cables.catenary.shape import catenary_shape, plane_geometry
from cablekit.kinematics.cables.catenary.state import _assemble, _kernel_state
from cablekit.kinematics.cables.catenary.unstretched import _irvine, _solve_unstretched, _stretched

if TYPE_CHECKING:
    from cablekit.robots.spec import Cable

_T = TypeVar("_T")


class Catenary(CableModel):
    """Heavy-cable model: each cable hangs as a (possibly elastic) catenary.

    The model parameter of a cable is its chord tension ``p = H c / l`` [N]
    (H the horizontal tension, c the chord, l the span): finite for a
    vertical cable, and the tension itself in the weightless limit. The
    force on the attachment B is ``H e + V_B z`` (e: horizontal unit vector
    from B toward the anchor; ``H e = p (A - B)_xy / c``, so e is never
    needed) and the force on the anchor is ``-H e - V_A z``.

    Args:
        unit_weight: Weight per unit length of each cable, ``(m,)`` [N/m], > 0.
        ea: Axial stiffness of each cable, ``(m,)`` [N] (``inf``: inextensible).
        names: Cable names (for error messages).
    """

    name = "catenary"
    multi_span = False
    holds = True

    def __init__(
        self,
        unit_weight: ArrayLike,
        ea: ArrayLike = math.inf,
        names: Sequence[str] | None = None,
    ) -> None:
        w = np.atleast_1d(np.asarray(unit_weight, dtype=float))
        self.names = list(names) if names is not None else [f"c{i + 1}" for i in range(w.size)]
        self.unit_weight = np.broadcast_to(w, (len(self.names),)).copy()
        self.ea = np.broadcast_to(np.asarray(ea, dtype=float), self.unit_weight.shape).copy()
        ok = (self.unit_weight > 0) & np.isfinite(self.unit_weight) & (self.ea > 0)
        for i in np.flatnonzero(~ok):
            wi, ei = self.unit_weight[i], self.ea[i]
            if not wi > 0 or not np.isfinite(wi):
                raise CatenaryError(
                    f"unit weight {wi} N/m is not valid; a catenary needs a finite weight > 0 "
                    "(use the 'straight' model for weightless cables)",
                    cable=self.names[i],
                    values={"unit_weight": float(wi)},
                )
            if not ei > 0:
                raise CatenaryError(
                    f"EA = {ei} N is not valid; valid: EA > 0 or inf",
                    cable=self.names[i],
                    values={"ea": float(ei)},
                )
        self._inv_ea = _inverse_ea(self.ea)
        self._elastic = bool(np.isfinite(self.ea).any())
        self._floor_factor = (0.5 / SLACK_LAMBDA) * self.unit_weight
        self._half_weight = 0.5 * self.unit_weight

    @classmethod
    def from_cables(cls, cables: Sequence[Cable]) -> Catenary:
        """From the spec's ``unit_weight``, ``ea`` and ``name`` of each cable."""
        return cls(
            [c.unit_weight for c in cables], [c.ea for c in cables], [c.name for c in cables]
        )

    def for_spans(self, span_cable: NDArray[np.int_]) -> Catenary:
        """The model with cable ``span_cable[k]``'s unit weight, EA and name for span k."""
        idx = np.asarray(span_cable, dtype=int)
        return Catenary(self.unit_weight[idx], self.ea[idx], [self.names[i] for i in idx])

    @property
    def elastic(self) -> bool:
        """True when any cable has a finite EA."""
        return self._elastic

    def state(self, anchor: ArrayLike, attach: ArrayLike, parameter: ArrayLike) -> CableState:
        """Forces and lengths for chord tensions ``parameter`` ``(..., m)`` [N].

        Never raises for per-entry values: NaN points, p <= 0 or too small
        (slack), coinciding ends or a non-converged elastic solve give
        ``valid = False`` and NaN. Derivatives are with respect to p.
        """
        d = np.subtract(anchor, attach, dtype=float)
        pa = np.asarray(parameter, dtype=float)
        if self._elastic or pa.shape != d.shape[:-1]:
            return self._general_state(d, pa, self.unit_weight)
        # entry by entry: the few-operation path where it applies, so that an
        # entry's bits never depend on the other entries of its batch
        w = self.unit_weight
        if d.ndim == 2 and pa.size <= SMALL:
            one = self._inelastic_floats(d, pa, w)  # one pose, unbatched
            if one is not None:
                return one
        if w.shape != pa.shape:
            w = np.broadcast_to(w, pa.shape)
        fast = self._fast_entries(d, pa, w)
        if fast.all():
            return self._inelastic_state(d, pa, w)
        if not fast.any():
            return self._general_state(d, pa, w)
        one = self._inelastic_state(d[fast], pa[fast], w[fast])
        other = self._general_state(d[~fast], pa[~fast], w[~fast])
        merged = []
        for a, b in zip(one, other):
            out = np.empty(pa.shape + a.shape[1:], dtype=a.dtype)
            out[fast], out[~fast] = a, b
            merged.append(out)
        return CableState._make(merged)

    def _general_state(self, d: FloatArray, p: FloatArray, w: FloatArray) -> CableState:
        """:meth:`state` for any entries (``w`` broadcast with ``p``)."""
        parameter = p
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            dxy = d[..., :2]
            span = np.hypot(d[..., 0], d[..., 1])
            rise = d[..., 2]
            p = np.asarray(parameter, dtype=float) + np.zeros_like(span)
            chord, valid, p, arise, c = _inelastic_entries(span, rise, w, p)
            H = c.horizontal
            inv_p = 1.0 / p
            dH = H * inv_p
            if self.elastic:
                e, unstretched, ok = _elastic(c, arise, chord, w, self._inv_ea, p)
                valid &= ok
                dva, dta, dvb, dtb, _, _ = _elastic_tangent(
                    e, unstretched, H, w, self._inv_ea, dH, -chord * inv_p * inv_p, 0.0
                )
                va, ta, vb, tb = e.v_anchor, e.t_anchor, e.v_attach, e.t_attach
                length = _stretched_length(e, unstretched, H * H, self._inv_ea)
            else:
                dlam = -c.lam * inv_p
                dK = -c.k * c.ch / c.sh * dlam
                dva, dta, dvb, dtb, _ = _inelastic_tangent(c, w, dlam, dH, dK)
                va, ta, vb, tb, length = c.v_far, c.t_far, c.v_near, c.t_near, c.length
                unstretched = length.copy()
            neg = rise < 0
            if neg.any():
                va, vb, dva, dvb = (
                    np.where(neg, -vb, va),
                    np.where(neg, -va, vb),
                    np.where(neg, -dvb, dva),
                    np.where(neg, -dva, dvb),
                )
                ta, tb, dta, dtb = (
                    np.where(neg, tb, ta),
                    np.where(neg, ta, tb),
                    np.where(neg, dtb, dta),
                    np.where(neg, dta, dtb),
                )
            u = dxy / chord[..., None]
            if not valid.all():
                nan = np.nan
                H, va, vb, ta, tb, dva, dvb, dta, dtb = (
                    np.where(valid, a, nan) for a in (H, va, vb, ta, tb, dva, dvb, dta, dtb)
                )
                length, unstretched = (
                    np.where(valid, length, nan),
                    np.where(valid, unstretched, nan),
                )
                u = np.where(valid[..., None], u, nan)
        return _assemble(
            d.shape, p, u[..., 0], u[..., 1], H, va, ta, vb, tb, length, unstretched,
            dva, dta, dvb, dtb, valid,
        )  # fmt: skip

    @staticmethod
    def _fast_entries(d: FloatArray, p: FloatArray, w: FloatArray) -> BoolArray:
        """Entries that are proper inelastic catenaries (0 < lambda < 300, anchor above)."""
        # lambda = w c / 2p < SLACK_LAMBDA and p finite (then lambda > 0), without dividing
        chord = np.sqrt(np.einsum("...k,...k->...", d, d))
        return np.asarray((p > (0.5 / SLACK_LAMBDA) * w * chord) & (p < np.inf) & (d[..., 2] > 0))

    def _inelastic_state(self, d: FloatArray, p: FloatArray, w: FloatArray) -> CableState:
        """:meth:`state` of entries that are all :meth:`_fast_entries`, with few operations.

        The formulas are :func:`_inelastic_kernel`'s, on numpy arrays.
        """
        columns = _inelastic_kernel(d[..., 0], d[..., 1], d[..., 2], p, w, np.sqrt, np.sinh)
        return _kernel_state(d.shape, p, columns)

    def _inelastic_floats(self, d: FloatArray, p: FloatArray, w: FloatArray) -> CableState | None:
        """:meth:`state` of one unbatched pose's few cables on Python floats (:func:`_float_state`).

        None when some cable is not a proper inelastic catenary (the general
        path then runs).
        """
        cables = _float_cables(d, w)
        return None if cables is None else _float_state(cables, p.tolist())

    def at(self, anchor: ArrayLike, attach: ArrayLike) -> CablesAt:
        """The catenaries between end points A, B ``(..., m, 3)`` [m]; see :meth:`CableModel.at`.

        The chords, and for one unbatched pose of a few inelastic cables the
        float kernel's geometry, are computed once for every ``state``.
        """
        return _CatenaryAt(self, anchor, attach)

    def minimum_parameter(self, anchor: ArrayLike, attach: ArrayLike) -> FloatArray:
        """Chord tension below which the catenary is slack (w c / 2p >= 300): w c / 600 [N]."""
        d = np.subtract(anchor, attach, dtype=float)
        return np.asarray(self._floor_factor * np.sqrt(np.einsum("...k,...k->...", d, d)))

    def held(
        self,
        anchor: ArrayLike,
        attach: ArrayLike,
        unstretched: ArrayLike,
        start: ArrayLike | None = None,
    ) -> HeldState:
        """Catenaries of unstretched lengths L0 ``(..., m)`` [m] (elastic if EA is finite).

        Irvine's equations solved for (H, V_A) per cable; the stiffness at B
        is the inverse of the flexibility d(X, Z)/d(H, V_A) in the cable's
        plane plus the turn of that plane (H / span across it). An
        inextensible cable not longer than its chord, a vertical cable
        (span 0) or no convergence give ``valid = False``. A catenary is never
        slack (``slack`` is all False). With ``start`` (forces on B of a
        nearby state) Newton starts there: a few iterations instead of a
        cold start's dozens.
        """
        d = np.subtract(anchor, attach, dtype=float)
        shape = d.shape[:-1]
        L0 = np.broadcast_to(np.asarray(unstretched, dtype=float), shape)
        w = np.broadcast_to(self.unit_weight, shape)
        inv_ea = np.broadcast_to(self._inv_ea, shape)
        span = np.hypot(d[..., 0], d[..., 1])
        rise = d[..., 2]
        guess = None
        if start is not None:  # H = |F_xy| and V_A = V_B + w L0 of the nearby state
            f0 = np.broadcast_to(np.asarray(start, dtype=float), shape + (3,))
            guess = (np.hypot(f0[..., 0], f0[..., 1]), f0[..., 2] + w * L0)
        H, V, ok = _solve_unstretched(span, rise, w, inv_ea, L0, guess)
        with np.errstate(all="ignore"):
            X, Z, J = _irvine(H, V, L0, w, inv_ea)
            a, b, c, e_ = J[..., 0, 0], J[..., 0, 1], J[..., 1, 0], J[..., 1, 1]
            det = a * e_ - b * c
            k00, k01, k10, k11 = e_ / det, -b / det, -c / det, a / det  # d(H, V)/d(X, Z)
            e = d[..., :2] / span[..., None]
            vb = V - w * L0
            force = np.concatenate([H[..., None] * e, vb[..., None]], axis=-1)
            anchor_force = -np.concatenate([H[..., None] * e, V[..., None]], axis=-1)
            # d force / d d (d = A - B); the stiffness at B is its negative
            dfd = np.zeros(shape + (3, 3))
            turn = (H / span)[..., None, None] * (np.eye(2) - e[..., :, None] * e[..., None, :])
            dfd[..., :2, :2] = k00[..., None, None] * e[..., :, None] * e[..., None, :] + turn
            dfd[..., :2, 2] = k01[..., None] * e
            dfd[..., 2, :2] = k10[..., None] * e
            dfd[..., 2, 2] = k11
            length = _stretched(H, V, L0, w, inv_ea)
        valid = ok & np.isfinite(det) & (det != 0)
        nan = np.nan
        return HeldState(
            force=np.where(valid[..., None], force, nan),
            anchor_force=np.where(valid[..., None], anchor_force, nan),
            tension=np.where(valid, np.hypot(H, vb), nan),
            anchor_tension=np.where(valid, np.hypot(H, V), nan),
            stiffness=np.where(valid[..., None, None], -dfd, nan),
            length=np.where(valid, length, nan),
            slack=np.zeros(shape, dtype=bool),
            valid=np.asarray(valid),
        )

    def weight_share(self, anchor: ArrayLike, attach: ArrayLike) -> FloatArray:
        """Half of each cable's weight, w c / 2 [N] for chord c (``CableModel.weight_share``)."""
        d = np.subtract(anchor, attach, dtype=float)
        return np.asarray(self._half_weight * np.sqrt(np.einsum("...k,...k->...", d, d)))

    def profile(
        self, anchor: ArrayLike, attach: ArrayLike, parameter: ArrayLike
    ) -> tuple[CatenaryProfile, BoolArray]:
        """Profiles of the cables at chord tensions ``parameter`` ``(..., m)`` [N], and ``valid``.

        Invalid entries (see :meth:`state`) are NaN; never raises for them.
        """
        span, rise, _ = plane_geometry(anchor, attach)
        p = np.asarray(parameter, dtype=float) + np.zeros_like(span)
        inv_ea = self._inv_ea if self.elastic else None
        prof, _, valid = _from_chord_tension(span, rise, self.unit_weight, inv_ea, p)
        return prof, valid

    def shape(
        self, anchor: ArrayLike, attach: ArrayLike, parameter: ArrayLike, num: int = 50
    ) -> FloatArray:
        """Points ``(..., m, num, 3)`` along each cable at chord tensions ``parameter`` [N].

        Anchor first; a vertical cable (span 0) is a vertical line of points;
        invalid entries (see :meth:`state`) are NaN.
        """
        prof, _ = self.profile(anchor, attach, parameter)
        return catenary_shape(anchor, attach, self.unit_weight, prof, self.ea, num)


class _CatenaryAt(CablesAt):
    """:class:`Catenary` cables between fixed end points (:meth:`Catenary.at`)."""

    def __init__(self, model: Catenary, anchor: ArrayLike, attach: ArrayLike) -> None:
        super().__init__(model, anchor, attach)
        self._catenary = model
        d = np.subtract(anchor, attach, dtype=float)
        self._chord = np.sqrt(np.einsum("...k,...k->...", d, d))
        self._shape = d.shape[:-1]
        # the float path of Catenary.state, where it applies, with its geometry done
        small = not model.elastic and d.ndim == 2 and len(d) <= SMALL
        self._floats = _float_cables(d, model.unit_weight) if small else None

    def _float_path(
        self, kernel: Callable[[list[_FloatCable], list[float]], _T | None], parameter: ArrayLike
    ) -> _T | None:
        """``kernel(floats, p)`` where the float path applies, else None (the array path)."""
        if self._floats is None:
            return None
        p = np.asarray(parameter, dtype=float)
        return kernel(self._floats, p.tolist()) if p.shape == self._shape else None

    def state(self, parameter: ArrayLike) -> CableState:
        """``model.state(anchor, attach, parameter)``."""
        one = self._float_path(_float_state, parameter)
        return one if one is not None else self._catenary.state(self.anchor, self.attach, parameter)

    def ends(self, parameter: ArrayLike) -> CableEnds:
        """``state(parameter)`` without its derivatives."""
        one = self._float_path(_float_ends, parameter)
        return one if one is not None else super().ends(parameter)

    def weight_share(self) -> FloatArray:
        """``model.weight_share(anchor, attach)`` [N]."""
        return np.asarray(self._catenary._half_weight * self._chord)

    def minimum_parameter(self) -> FloatArray:
        """``model.minimum_parameter(anchor, attach)`` [N]."""
        return np.asarray(self._catenary._floor_factor * self._chord)
