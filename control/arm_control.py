"""The arm's controller stack: cable references, per-motor loops, impedance and stiffening.

The variable-stiffness arm's design manual (the arm arm8 models; its
sections 4-5, Fig. 13) drives each of the 12 cables with a
position-based impedance controller around a position loop, the cable
speeds planned as convolution S-curves. :class:`ArmController` is that
stack as one :class:`~cablekit.hardware.Controller` (``(t, measurements)
-> currents``), so :class:`~cablekit.hardware.LoopRunner` runs it on the
real rig or on the twin unchanged. Per cable ``i`` and cycle (period ``T``):

1. **reference** (:class:`CableReference`, from :func:`cable_reference`):
   nut travel ``x_d``, its speed ``v_d`` and the tension set-point
   ``f_ref`` at time ``t``. A planned move ``q(t)``
   (:func:`~cablekit.kinematics.plan_arm_move`: one convolution S-curve
   times the joint path, so every cable's speed is an S-curve scaled by
   ``dl_i/ds``) becomes travel through the elastic cable model: the run
   that carries ``f_ref`` at ``q(t)`` is ``L0_i(t)``, and the nut travel
   is ``x_d = L0_i(home) - L0_i(t)`` (pulling in is positive), so the
   position loop alone already gives the planned tensions;
2. **impedance** (manual eqs. 24-30, :class:`~cablekit.control.Admittance`):
   the tension error ``dF = f_ref - f`` becomes a travel correction ``e``
   and ``x_c = x_d + e``. Two kinds, per cable:

   - *tracking* (the tension experiment): ``e = dF / (k (s^2/wn^2 + 2 zeta
     s/wn))``, integrating (K = 0), so the tension follows ``f_ref``;
   - *stiffening* with loop gain ``rho`` in [0, 1): ``e = -rho dF / (k
     (s^2/wn^2 + 2 zeta s/wn + 1))``: a cable the load stretches is pulled
     in. A cable of stiffness ``k`` then holds like one of ``k / (1 -
     rho)`` (statically ``f = k (x - l)`` with ``x = x_d + rho (f - f_ref)
     / k``). It is positive feedback: stable while ``rho < 1``; the
     default 0.5 leaves a gain margin of 2 (6 dB), and ``wn`` keeps the
     filter well below the arm's cable modes;

3. **speed correction** (manual eq. 33, ``v_D = v_d - v_c``, with our sign of
   ``e``): ``v_D = v_d + de/dt``;
4. **position loop**: ``v_cmd = v_D + kx (x_c - x)``;
5. **speed loop** (PI): ``i = kv (v_cmd - v) + ki integral(v_cmd - v)``,
   clipped to the current limit (the integral holds while clipped).

The default gains are :class:`~cablekit.hardware.PositionGains`' PD loop
(``kp = kv kx``, ``kd = kv``: poles near 120 rad/s, damping 0.8 on the
M2006 with 1 mm lead) plus a speed integral at ``kv / 10 s``. They are
tuned on the twin's assumed motor model: tune them on the real drive.

:func:`stiffening` is the stiffness model's choice of pretension and loop
gain at a configuration (:func:`~cablekit.control.stiffness.stiffness`
with ``k_i / (1 - rho)``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from cablekit.arrays import FloatArray
from cablekit.control.admittance import Admittance
from cablekit.control.measurements import Measurements
from cablekit.control.stiffness import balancing_tensions, elastic_cables, stiffness
from cablekit.errors import CommandRangeError, StiffnessError

if TYPE_CHECKING:
    from cablekit.robots import CableRobot

__all__ = [
    "ArmController",
    "CableReference",
    "LoopGains",
    "Stiffening",
    "cable_reference",
    "hold_reference",
    "stiffening",
]


#: Pretension levels (lowest tension bound [N]) :func:`stiffening` tries.
PRETENSIONS = (5.0, 10.0, 20.0, 40.0, 80.0)


class CableReference(NamedTuple):
    """What every cable should do, sampled every ``dt`` from ``t = 0``.

    Attributes:
        t: Sample times ``(n,)`` [s] (uniform).
        travel: Nut travel from home ``(n, m)`` [m] (pulling in is positive).
        speed: Its rate ``(n, m)`` [m/s].
        tension: Tension set-points ``(n, m)`` [N].
        q: The joint reference ``(n, nq)`` [rad] (what the travel realises unloaded).
    """

    t: FloatArray
    travel: FloatArray
    speed: FloatArray
    tension: FloatArray
    q: FloatArray

    @property
    def dt(self) -> float:
        """Sample period [s] (0 for a single sample)."""
        return float(self.t[1] - self.t[0]) if len(self.t) > 1 else 0.0

    @property
    def duration(self) -> float:
        """Time of the last sample [s]; the reference holds it afterwards."""
        return float(self.t[-1])

    def at(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Travel, speed and tension at ``t`` [s]: linear between samples, held past the end."""
        n = len(self.t)
        if n == 1 or t >= self.t[-1]:
            return self.travel[-1], np.zeros_like(self.speed[-1]), self.tension[-1]
        if t <= self.t[0]:
            return self.travel[0], self.speed[0], self.tension[0]
        u = (t - self.t[0]) / self.dt
        k = min(int(u), n - 2)
        w = u - k
        return (
            (1 - w) * self.travel[k] + w * self.travel[k + 1],
            (1 - w) * self.speed[k] + w * self.speed[k + 1],
            (1 - w) * self.tension[k] + w * self.tension[k + 1],
        )

    def with_tension(self, cable: int, tension: ArrayLike) -> CableReference:
        """A copy whose cable ``cable`` (index) has the set-points ``tension`` ``(n,)`` [N]."""
        f = self.tension.copy()
        f[:, cable] = np.broadcast_to(np.asarray(tension, dtype=float), (len(self.t),))
        return self._replace(tension=f)


def _home_runs(robot: CableRobot, q_home: ArrayLike, home_tensions: ArrayLike) -> FloatArray:
    model = elastic_cables(robot)
    return np.asarray(model.unstretched_run(robot.cable_lengths(q_home), home_tensions))


def cable_reference(
    robot: CableRobot,
    t: ArrayLike,
    q: ArrayLike,
    *,
    q_home: ArrayLike,
    home_tensions: ArrayLike,
    tensions: ArrayLike | None = None,
    t_min: float = 5.0,
    stride: int = 10,
) -> CableReference:
    """The cable references of a joint trajectory ``q(t)`` (see the module docstring, step 1).

    Args:
        robot: The arm.
        t: Sample times ``(n,)`` [s], uniform.
        q: Joint trajectory ``(n, nq)`` [rad] (e.g. ``plan_arm_move(...).joints.p``).
        q_home: Where the drives were homed ``(nq,)`` [rad].
        home_tensions: The tensions at home ``(m,)`` [N].
        tensions: Set-points ``(n, m)`` [N]; default the gravity-balancing
            ones along ``q`` with every cable >= ``t_min`` (solved every
            ``stride`` samples, linear in between).
        t_min: Lowest set-point [N] of the default.
        stride: Samples between two balancing solves.

    Raises:
        StiffnessError: Shapes that do not match, times that are not uniform, or
            a pose no tensions >= ``t_min`` balance.
    """
    times = np.asarray(t, dtype=float).reshape(-1)
    qs = np.atleast_2d(np.asarray(q, dtype=float))
    n, m = len(times), robot.num_cables
    if qs.shape != (n, robot.nq) or n == 0:
        raise StiffnessError(f"q must be ({n}, {robot.nq}) to match t, got {qs.shape}")
    steps = np.diff(times)
    if not np.isfinite(times).all() or (
        n > 1 and (steps.min() <= 0 or np.ptp(steps) > 1e-9 * steps.mean())
    ):
        raise StiffnessError("t must be finite, increasing and uniform [s] (one sample period)")
    if tensions is None:
        picks = np.unique(np.r_[np.arange(0, n, max(1, int(stride))), n - 1])
        bal = balancing_tensions(robot, qs[picks], t_min=t_min)
        if not bal.feasible.all():
            k = int(np.flatnonzero(~bal.feasible)[0])
            raise StiffnessError(
                f"no tensions >= {t_min} N balance gravity at sample {picks[k]}: {bal.reason[k]}"
            )
        f = np.column_stack([np.interp(np.arange(n), picks, bal.tensions[:, i]) for i in range(m)])
    else:
        f = np.broadcast_to(np.asarray(tensions, dtype=float), (n, m)).copy()
        if not (np.isfinite(f).all() and (f >= 0).all()):
            raise StiffnessError("tension set-points must be finite and >= 0 [N]")
    model = elastic_cables(robot)
    runs = np.asarray(model.unstretched_run(robot.cable_lengths(qs), f))
    travel = _home_runs(robot, q_home, home_tensions) - runs
    speed = np.gradient(travel, times, axis=0, edge_order=2) if n > 2 else np.zeros_like(travel)
    return CableReference(times, travel, speed, f, qs.copy())


def hold_reference(
    robot: CableRobot,
    q: ArrayLike,
    tensions: ArrayLike,
    *,
    q_home: ArrayLike,
    home_tensions: ArrayLike,
) -> CableReference:
    """Hold configuration ``q`` with ``tensions`` [N] (a one-sample reference)."""
    qs = np.asarray(q, dtype=float).reshape(1, -1)
    return cable_reference(
        robot,
        [0.0],
        qs,
        q_home=q_home,
        home_tensions=home_tensions,
        tensions=np.asarray(tensions, dtype=float).reshape(1, -1),
    )


class LoopGains(NamedTuple):
    """Gains of the per-motor loops (module docstring, steps 4-5).

    Attributes:
        kx: Position gain [1/s] (travel error -> speed command).
        kv: Speed gain [A s/m].
        ki: Speed integral gain [A/m].
        max_current: Command limit [A].
    """

    kx: float = 6.2e5 / 6.1e3
    kv: float = 6.1e3
    ki: float = 6.1e3 * 10.0
    max_current: float = 10.0


class ArmController:
    """The design manual's controller for every cable (see the module docstring).

    Args:
        reference: The cable references.
        cable_stiffness: Axial stiffness of each cable ``(m,)`` [N/m] (scales
            the impedance: ``k_i`` of the reference tensions).
        dt: Loop period [s].
        gains: The per-motor loops' gains.
        tracking: Cables (indices) whose tension follows ``reference.tension``.
        stiffening: Loop gain ``rho`` in [0, 1) of the other cables' stiffening
            impedance (0: plain position control).
        wn: Impedance filter frequency [rad/s].
        zeta: Its damping ratio [-].

    Raises:
        CommandRangeError: A gain or parameter out of its range.
    """

    def __init__(
        self,
        reference: CableReference,
        cable_stiffness: ArrayLike,
        dt: float,
        *,
        gains: LoopGains | None = None,
        tracking: Sequence[int] = (),
        stiffening: float = 0.0,
        wn: float = 40.0,
        zeta: float = 1.0,
    ) -> None:
        m = reference.travel.shape[1]
        k = np.broadcast_to(np.asarray(cable_stiffness, dtype=float), (m,)).copy()
        if not (np.isfinite(k).all() and (k > 0).all()):
            raise CommandRangeError("cable_stiffness [N/m]", k.tolist(), "finite and > 0")
        if not (math.isfinite(dt) and dt > 0):
            raise CommandRangeError("dt [s]", dt, "finite and > 0")
        if not (math.isfinite(stiffening) and 0.0 <= stiffening < 1.0):
            raise CommandRangeError("stiffening loop gain rho", stiffening, "0 <= rho < 1")
        for name, value in (("wn [rad/s]", wn), ("zeta", zeta)):
            if not (math.isfinite(value) and value > 0):
                raise CommandRangeError(name, value, "finite and > 0")
        self.gains = gains or LoopGains()
        for name, value in zip(self.gains._fields, self.gains):
            if not (math.isfinite(value) and value >= 0):
                raise CommandRangeError(f"gain {name}", value, "finite and >= 0")
        self.reference = reference
        self.dt = float(dt)
        self.cable_stiffness = k
        track = np.zeros(m, dtype=bool)
        for i in tracking:
            if not 0 <= int(i) < m:
                raise CommandRangeError("tracking cable index", i, f"0..{m - 1}")
            track[int(i)] = True
        self.tracking = track
        self.stiffening = float(stiffening)
        #: per-cable input scale of the two impedance filters [m/N]
        self._track_scale = np.where(track, 1.0 / k, 0.0)
        self._stiff_scale = np.where(track, 0.0, self.stiffening / k)
        mass, damping = 1.0 / wn**2, 2.0 * zeta / wn
        self._track = Admittance(mass, damping, 0.0, dt)
        self._stiff = Admittance(mass, damping, 1.0, dt)
        self.reset()

    def reset(self) -> None:
        """Start again from rest (filters, integrators, the previous correction)."""
        m = len(self.cable_stiffness)
        self._track.reset()
        self._stiff.reset()
        self._integral = np.zeros(m)
        self.correction = np.zeros(m)  #: the last impedance correction e [m]

    def __call__(self, t: float, measurements: Measurements) -> FloatArray:
        """Currents [A] for the rig's measurements at ``t`` [s]."""
        x_d, v_d, f_ref = self.reference.at(t)
        force_error = f_ref - measurements.tension
        e = np.asarray(self._track.step(force_error * self._track_scale)) - np.asarray(
            self._stiff.step(force_error * self._stiff_scale)
        )
        v_c = (e - self.correction) / self.dt
        self.correction = e
        g = self.gains
        v_cmd = v_d + v_c + g.kx * (x_d + e - measurements.travel)
        error = v_cmd - measurements.speed
        integral = self._integral + error * self.dt
        current = g.kv * error + g.ki * integral
        free = np.abs(current) < g.max_current
        self._integral = np.where(free, integral, self._integral)
        return np.asarray(np.clip(current, -g.max_current, g.max_current))


class Stiffening(NamedTuple):
    """What the stiffness model says stiffens the arm at one configuration.

    Attributes:
        t_min: The chosen pretension (lowest tension bound) [N].
        tensions: The balancing tensions at that pretension ``(m,)`` [N].
        loop_gain: The stiffening impedance's loop gain rho [-].
        k_z: Vertical stiffness 1 / C[2, 2] stiffened [N/m].
        k_z_normal: The same at the lowest pretension, rho = 0 [N/m].
        candidates: ``(t_min, k_z)`` of every pretension tried with rho [N, N/m].
    """

    t_min: float
    tensions: FloatArray
    loop_gain: float
    k_z: float
    k_z_normal: float
    candidates: tuple[tuple[float, float], ...]


def stiffening(
    robot: CableRobot,
    q: ArrayLike,
    *,
    loop_gain: float = 0.5,
    pretensions: Sequence[float] = PRETENSIONS,
) -> Stiffening:
    """The pretension (of ``pretensions``) and loop gain that maximise k_z at ``q``.

    k_z = 1 / C[2, 2] of :func:`~cablekit.control.stiffness.stiffness` with the
    balancing tensions of each pretension and cable stiffness ``k_i / (1 -
    rho)``; k_z grows with rho, so the loop gain is the largest the stability
    margin allows (``loop_gain``); a pretension whose joint stiffness is not
    positive definite (the cables' compression buckles the arm) is refused.

    Raises:
        StiffnessError: No pretension balances gravity with a positive-definite stiffness.
    """
    if not (math.isfinite(loop_gain) and 0.0 <= loop_gain < 1.0):
        raise StiffnessError(f"loop_gain = {loop_gain!r}; valid: 0 <= rho < 1")
    model = elastic_cables(robot)
    lengths = robot.cable_lengths(q)
    best: tuple[float, float, FloatArray] | None = None
    normal = math.nan
    tried: list[tuple[float, float]] = []
    for level in sorted(float(p) for p in pretensions):
        bal = balancing_tensions(robot, q, t_min=level)
        if not bal.feasible[0]:
            continue
        t = bal.tensions[0]
        k = np.asarray(model.axial_stiffness(lengths, t))
        for rho in (0.0, loop_gain):
            s = stiffness(robot, q, t, cable_stiffness=k / (1.0 - rho))
            assert not isinstance(s, list)
            stable = bool(np.linalg.eigvalsh(0.5 * (s.joint + s.joint.T)).min() > 0)
            kz = s.k_z if stable else -math.inf
            if rho == 0.0 and math.isnan(normal):
                normal = kz
            if rho == loop_gain:
                tried.append((level, kz))
                if stable and (best is None or kz > best[1]):
                    best = (level, kz, t)
    if best is None:
        raise StiffnessError(
            f"no pretension of {list(pretensions)} N balances gravity with a stable arm"
        )
    return Stiffening(best[0], best[2], float(loop_gain), best[1], normal, tuple(tried))
