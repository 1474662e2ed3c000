"""Straight cables: weightless and inextensible, or elastic with a tension-dependent EA.

The force is ``t u`` along the chord (``u`` from the attachment B toward the
anchor A) in both models; they differ in the unstretched length and the
axial stiffness.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cablekit.arrays import FloatArray
from cablekit.errors import ConfigurationError
from cablekit.kinematics.cables import CableModel, CableState, HeldState

if TYPE_CHECKING:
    from cablekit.robots.spec import Cable

__all__ = ["Elastic", "Straight"]


class Straight(CableModel):
    """A straight cable from B to A; its parameter is the tension t [N].

    The force on the attachment B is ``t u`` with ``u = (A - B)/|A - B|``
    (toward the anchor) and the force on the anchor is ``-t u``; the tension
    is the same at both ends. A cable whose ends coincide has no direction:
    its entries are ``valid = False`` (NaN).
    """

    name = "straight"
    linear = True
    rigid = True

    @classmethod
    def from_cables(cls, cables: Sequence[Cable]) -> Straight:
        """A straight model needs no cable parameters."""
        return cls()

    def state(self, anchor: ArrayLike, attach: ArrayLike, parameter: ArrayLike) -> CableState:
        """Forces and lengths for tensions ``parameter`` ``(..., m)`` [N]."""
        d = np.asarray(anchor, dtype=float) - np.asarray(attach, dtype=float)
        length = np.sqrt(np.einsum("...k,...k->...", d, d))
        if (length > 0).all():
            u = d / length[..., None]
        else:
            with np.errstate(invalid="ignore", divide="ignore"):
                u = np.where((length > 0)[..., None], d / length[..., None], np.nan)
        ones = np.ones(length.shape)
        unit = CableState(
            force=u,
            dforce=u,
            anchor_force=-u,
            danchor_force=-u,
            tension=ones,
            anchor_tension=ones,
            horizontal=np.hypot(u[..., 0], u[..., 1]),
            length=length,
            unstretched=length,
            dtension=ones,
            danchor_tension=ones,
            valid=np.isfinite(u[..., 0]) & np.isfinite(length),
        )
        return self.scaled(unit, parameter)

    def scaled(self, unit: CableState, tension: ArrayLike) -> CableState:
        """The state at ``tension`` [N] from the state at unit tension (same geometry).

        Straight forces are linear in the tension: ``F = t u``; ``unit`` must
        be a state of this model at tension 1.
        """
        t = np.asarray(tension, dtype=float)
        if t.shape != unit.length.shape:
            t = np.broadcast_to(t, unit.length.shape)
        force = t[..., None] * unit.dforce
        return CableState(
            force=force,
            dforce=unit.dforce,
            anchor_force=-force,
            danchor_force=unit.danchor_force,
            tension=t,
            anchor_tension=t,
            horizontal=t * unit.horizontal,
            length=unit.length,
            unstretched=self.unstretched(unit.length, t),
            dtension=unit.dtension,
            danchor_tension=unit.danchor_tension,
            valid=unit.valid & np.isfinite(t),
        )

    def scaled_tensions(
        self, direction: FloatArray, length: FloatArray, tension: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """:meth:`scaled`'s tensions in closed form: t at both ends, horizontal t |u_xy|.

        The unstretched length is :meth:`unstretched` (which a subclass may
        override); see :meth:`CableModel.scaled_tensions`.
        """
        horizontal = tension * np.hypot(direction[..., 0], direction[..., 1])
        return tension, tension, horizontal, self.unstretched(length, tension)

    def unstretched(self, length: FloatArray, tension: FloatArray) -> FloatArray:
        """Unstretched length of cables of path length ``length`` [m] at ``tension`` [N]."""
        return length

    def axial_stiffness(self, length: ArrayLike, tension: ArrayLike) -> FloatArray:
        """dT/dL [N/m] at path length ``length`` [m]: infinite for an inextensible cable."""
        return np.full(np.broadcast(np.asarray(length), np.asarray(tension)).shape, np.inf)


class Elastic(Straight):
    """A straight elastic cable whose axial stiffness grows with tension.

    The tangent axial stiffness is ``EA(T) = EA0 + c T`` [N] (``ea`` and
    ``ea_per_tension`` of the spec), with the strain measured on the current
    length: ``dT = EA(T) dL / L``. So the cable's spring rate is
    ``k = dT/dL = EA(T) / L`` (with c = 0 exactly the ``EA / L`` of the arm's
    stiffness model), and integrating from the unstretched length L0 gives

        L0 = L (EA0 / (EA0 + c T))^(1/c)      (c > 0),
        L0 = L exp(-T / EA0)                  (c = 0),

    which agrees with ``T = EA (L - L0) / L0`` to first order in the strain.
    ``L`` is the whole elastic run: the path length plus each cable's
    ``l_drive`` (winch to first route frame).

    Args:
        ea: EA0 of every cable ``(m,)`` [N], finite and > 0.
        ea_per_tension: c of every cable ``(m,)`` [-], >= 0.
        l_drive: Winch run of every cable ``(m,)`` [m] (added to the path length).
        names: Cable names (for errors).

    Raises:
        ConfigurationError: An inextensible cable (EA = inf), EA <= 0 or c < 0.
    """

    name = "elastic"
    holds = True
    rigid = False

    def __init__(
        self,
        ea: ArrayLike,
        ea_per_tension: ArrayLike = 0.0,
        l_drive: ArrayLike = 0.0,
        names: Sequence[str] | None = None,
    ) -> None:
        e = np.atleast_1d(np.asarray(ea, dtype=float))
        self.names = list(names) if names is not None else [f"c{i + 1}" for i in range(e.size)]
        m = len(self.names)
        self.ea = np.broadcast_to(e, (m,)).copy()
        self.ea_per_tension = np.broadcast_to(np.asarray(ea_per_tension, dtype=float), (m,)).copy()
        self.l_drive = np.broadcast_to(np.asarray(l_drive, dtype=float), (m,)).copy()
        checks = (
            ("ea", self.ea, "finite and > 0 [N] (the elastic model needs a finite EA)"),
            ("ea_per_tension", self.ea_per_tension, "finite and >= 0 [-]"),
            ("l_drive", self.l_drive, "finite and >= 0 [m]"),
        )
        for key, values, valid in checks:
            ok = np.isfinite(values) & ((values > 0) if key == "ea" else (values >= 0))
            if not ok.all():
                i = int(np.argmin(ok))
                raise ConfigurationError(
                    f"cable {self.names[i]!r}: {key} = {float(values[i])!r} is not valid; "
                    f"valid: {valid}"
                )

    @classmethod
    def from_cables(cls, cables: Sequence[Cable]) -> Elastic:
        """From the spec's ``ea``, ``ea_per_tension`` and ``l_drive`` of each cable."""
        return cls(
            [c.ea for c in cables],
            [c.ea_per_tension for c in cables],
            [c.l_drive for c in cables],
            [c.name for c in cables],
        )

    def for_spans(self, span_cable: NDArray[np.int_]) -> Elastic:
        """This model with its per-cable parameters repeated for every span."""
        idx = np.asarray(span_cable, dtype=int)
        names = [self.names[i] for i in idx]
        return Elastic(self.ea[idx], self.ea_per_tension[idx], self.l_drive[idx], names)

    def held(
        self,
        anchor: ArrayLike,
        attach: ArrayLike,
        unstretched: ArrayLike,
        start: ArrayLike | None = None,
    ) -> HeldState:
        """Held runs of unstretched length L0 ``(..., m)`` [m] (l_drive + path) between A and B.

        (A closed form: ``start`` is not needed.)

        ``T = run_tension(|A - B|, L0)``; a run shorter than L0 is slack (no
        force, ``slack`` True). The stiffness at B is
        ``-(k u u^T + (T / l)(I - u u^T))`` with ``k = EA(T) / (l_drive + l)``.
        Coinciding ends, L0 <= 0 or NaN give ``valid = False``.
        """
        d = np.subtract(anchor, attach, dtype=float)
        shape = d.shape[:-1]
        L0 = np.broadcast_to(np.asarray(unstretched, dtype=float), shape)
        with np.errstate(all="ignore"):
            length = np.sqrt(np.einsum("...k,...k->...", d, d))
            valid = np.isfinite(length) & (length > 0) & np.isfinite(L0) & (L0 > 0)
            u = d / length[..., None]
            t = self.run_tension(length, np.where(valid, L0, 1.0))
            slack = valid & ~(t > 0)
            t = np.where(valid, np.where(slack, 0.0, t), np.nan)
            k = np.where(slack, 0.0, self.axial_stiffness(length, t))
            uu = u[..., :, None] * u[..., None, :]
            stiffness = -(
                k[..., None, None] * uu + (t / length)[..., None, None] * (np.eye(3) - uu)
            )
        force = t[..., None] * u
        return HeldState(
            force=force,
            anchor_force=-force,
            tension=t,
            anchor_tension=t,
            stiffness=np.where(valid[..., None, None], stiffness, np.nan),
            length=np.where(valid, length, np.nan),
            slack=np.asarray(slack),
            valid=np.asarray(valid),
        )

    def stiffness_ea(self, tension: ArrayLike) -> FloatArray:
        """EA(T) = EA0 + c T [N] for tensions ``(..., m)`` [N]."""
        return self.ea + self.ea_per_tension * np.asarray(tension, dtype=float)

    def strain(self, tension: ArrayLike) -> FloatArray:
        """Logarithmic strain ln(L/L0) [-] of the run at ``tension`` ``(..., m)`` [N]."""
        t = np.asarray(tension, dtype=float)
        c, ea = self.ea_per_tension, self.ea
        safe_c = np.where(c > 0, c, 1.0)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.asarray(
                np.where(c > 0, np.log1p(safe_c * t / ea) / safe_c, t / ea), dtype=np.float64
            )

    def unstretched(self, length: FloatArray, tension: FloatArray) -> FloatArray:
        """Unstretched length of the path part [m] of cables of path length ``length`` [m].

        The whole run (l_drive included) carries one tension, so every part
        of it has the same strain: L0 = L exp(-strain(T)).
        """
        return np.asarray(np.asarray(length, dtype=float) * np.exp(-self.strain(tension)))

    def axial_stiffness(self, length: ArrayLike, tension: ArrayLike) -> FloatArray:
        """K = dT/dL = EA(T) / (l_drive + L) [N/m] at path length ``length`` [m]."""
        return np.asarray(
            self.stiffness_ea(tension) / (np.asarray(length, dtype=float) + self.l_drive),
            dtype=np.float64,
        )

    def dstiffness_dtension(self, length: ArrayLike) -> FloatArray:
        """D k / d T at fixed path length = c / (l_drive + L) [1/m]."""
        return np.asarray(
            self.ea_per_tension / (np.asarray(length, dtype=float) + self.l_drive),
            dtype=np.float64,
        )

    def unstretched_run(self, length: ArrayLike, tension: ArrayLike) -> FloatArray:
        """Unstretched length of the whole run (l_drive + path) [m] at ``tension`` [N].

        What a held winch keeps constant while the path length changes.
        """
        run = np.asarray(length, dtype=float) + self.l_drive
        return np.asarray(run * np.exp(-self.strain(tension)), dtype=np.float64)

    def run_tension(self, length: ArrayLike, unstretched_run: ArrayLike) -> FloatArray:
        """Tension [N] of cables of path length ``length`` [m] on a held run of L0 [m].

        The inverse of :meth:`unstretched_run`: strain ln((l_drive + L) / L0),
        T = EA0 strain (c = 0) or (EA0/c)(exp(c strain) - 1). Negative where
        the cable would be in compression (the caller decides what slack means).
        """
        run = np.asarray(length, dtype=float) + self.l_drive
        log_ratio = np.log(run / np.asarray(unstretched_run, dtype=float))
        c, ea = self.ea_per_tension, self.ea
        safe_c = np.where(c > 0, c, 1.0)
        return np.asarray(
            np.where(c > 0, ea / safe_c * np.expm1(safe_c * log_ratio), ea * log_ratio),
            dtype=np.float64,
        )
