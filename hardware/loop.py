"""The tension-hold loop of one cable: position-based impedance control.

The control is the one of the variable-stiffness cable-driven arm's design
manual (the arm arm8 models), whose equations the steps below cite.

Per sample (period ``dt`` of the admittance), :meth:`TensionLoop.update`:

1. reads the motor feedback (travel ``x`` and speed ``v`` of the lead-screw
   nut) and the tension sensor (``f_meas``);
2. runs the admittance on the force error ``dF = f_ref - f_meas``
   (:class:`~cablekit.control.Admittance`, manual eqs. 24-29) -> correction ``e``;
3. corrects the position target, ``x_target = x_ref + e`` (manual eq. 30,
   ``X_c = X_d - e``, written with ``dF = f_meas - f_ref`` there);
4. drives the nut there with a PD position loop,
   ``i = kp (x_target - x) + kd (v_target - v)``, ``v_target`` the target's
   rate (the manual's eq. 33 velocity compensation), clipped to +-10 A; while
   the current saturates the target is held within ``max_current / kp`` of
   the nut and the admittance's output is clamped with it (anti-windup);
5. sends the current and logs the sample.

In the ruckig style it takes an input struct (:class:`TensionInput`) and
returns an output struct (:class:`TensionOutput`) with a status
(:class:`LoopStatus`). It fails safe: on any error (sensor timeout or bad
reading, motor timeout, a target outside ``travel_limits``, a tension above
``tension_limit``, a NaN command) it commands zero current, logs the sample,
flushes the log and latches :attr:`LoopStatus.FAULT` (later updates keep the
current at zero until :meth:`TensionLoop.reset`). Cablekit errors become the
FAULT status (the error is in ``output.error`` and :attr:`TensionLoop.fault`);
any other exception (a bug, ``KeyboardInterrupt``) is re-raised after the
zero current. Used as a context manager the loop also zeroes the current and
closes the log on exit (:meth:`TensionLoop.close` is idempotent).

One writer per drive: a group is driven by one loop at a time (a second
loop on the same group is refused until the first is closed), because the
loop sends the whole group's currents, zero for the ESCs it does not drive.
The loop talks to any :class:`~cablekit.hardware.MotorGroup`; the time it
takes to fail is bounded by the group's and the sensor's reads, so give it
a group whose ``timeout`` is below the period and a sensor that does not
block (:class:`~cablekit.hardware.SensorPoller`).

Convention: positive travel pulls the cable in (raises its tension).
"""

from __future__ import annotations

import enum
import math
import weakref
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

from cablekit.control.admittance import Admittance
from cablekit.errors import CablekitError, CommandRangeError, HardwareError, SensorError
from cablekit.hardware.c610 import MAX_CURRENT
from cablekit.hardware.closing import Closing
from cablekit.hardware.log import CsvLog
from cablekit.hardware.motors import MotorGroup
from cablekit.hardware.sensors import TensionSensor

__all__ = [
    "LOG_COLUMNS",
    "LoopStatus",
    "PositionGains",
    "TensionInput",
    "TensionLoop",
    "TensionOutput",
]

#: Columns of the loop's CSV log (SI units; ``status`` is the status' value).
LOG_COLUMNS = (
    "t",
    "f_ref",
    "f_meas",
    "force_error",
    "correction",
    "x_target",
    "travel",
    "velocity",
    "current",
    "status",
)


#: The loop that drives each group (one writer per group, released on close).
_DRIVEN: weakref.WeakKeyDictionary[MotorGroup, TensionLoop] = weakref.WeakKeyDictionary()


def _number(value: object) -> float:
    """``value`` as a float, NaN if it is not a number."""
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return math.nan


class LoopStatus(enum.Enum):
    """State of the loop after an update."""

    #: The sample ran; call :meth:`TensionLoop.update` again.
    WORKING = "working"
    #: A fault: zero current was sent; latched until :meth:`TensionLoop.reset`.
    FAULT = "fault"


@dataclass(frozen=True)
class PositionGains:
    """Gains of the inner position loop (current command from the nut position).

    The defaults suit the emulator's motor (1000 rpm/A, 20 ms lag, 36:1, 1 mm
    lead: 0.46 mm/s per A): closed-loop poles near 120 rad/s, damping 0.8.
    Tune them on the real drive.

    Attributes:
        kp: Position gain [A/m].
        kd: Velocity gain [A s/m].
        max_current: Command limit [A] (the C610's range is 10 A).
    """

    kp: float = 6.2e5
    kd: float = 6.1e3
    max_current: float = MAX_CURRENT

    def __post_init__(self) -> None:
        for name in ("kp", "kd"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise CommandRangeError(f"gain {name}", value, "finite and >= 0")
        if not 0 < self.max_current <= MAX_CURRENT:
            valid = f"0 < i <= {MAX_CURRENT:g}"
            raise CommandRangeError("max_current [A]", self.max_current, valid)


class TensionInput(NamedTuple):
    """What the loop should do this sample.

    Attributes:
        f_ref: Desired tension [N].
        x_ref: Desired nut travel X_d [m] (e.g. an S-curve sample); 0 holds home.
        v_ref: Its rate [m/s].
    """

    f_ref: float
    x_ref: float = 0.0
    v_ref: float = 0.0


class TensionOutput(NamedTuple):
    """One sample of the loop (NaN where a fault left a value unknown).

    Attributes:
        status: :attr:`LoopStatus.FAULT` once a fault happened.
        sample: Sample index k [-].
        time: ``k dt`` [s].
        f_ref: Desired tension [N].
        f_meas: Measured tension [N].
        force_error: ``f_ref - f_meas`` [N].
        correction: Admittance output e [m].
        x_target: Position target ``x_ref + e`` [m].
        travel: Measured nut travel [m].
        velocity: Measured nut speed [m/s].
        current: Current sent [A] (0 after a fault).
        error: The fault's message, or ``None``.
    """

    status: LoopStatus
    sample: int
    time: float
    f_ref: float
    f_meas: float
    force_error: float
    correction: float
    x_target: float
    travel: float
    velocity: float
    current: float
    error: str | None = None


class TensionLoop(Closing):
    """Tension control of the cable on ESC ``esc_id`` of ``motors``.

    Args:
        motors: The drives (other drives of the group get zero current); one
            loop per group.
        sensor: The cable's tension sensor.
        admittance: The force-error admittance; its ``dt`` is the loop period.
        esc_id: The ESC that drives this cable (default: the group's first).
        gains: Inner position-loop gains.
        travel_limits: Allowed position targets ``(min, max)`` [m] from home.
        tension_limit: Highest tension allowed [N] (measured and desired).
        log: Where to log every sample (:data:`LOG_COLUMNS`): a :class:`CsvLog`,
            a path (a log is created, flushed every ``flush_every`` samples), or None.
        flush_every: Block size of a log created from a path [samples].
    """

    closed: bool  #: whether :meth:`close` has run

    def __init__(
        self,
        motors: MotorGroup,
        sensor: TensionSensor,
        admittance: Admittance,
        *,
        esc_id: int | None = None,
        gains: PositionGains | None = None,
        travel_limits: tuple[float, float] = (-0.02, 0.02),
        tension_limit: float = 800.0,
        log: CsvLog | str | Path | None = None,
        flush_every: int = 100,
    ) -> None:
        self.motors = motors
        self.sensor = sensor
        self.admittance = admittance
        self.esc_id = motors.esc_ids[0] if esc_id is None else esc_id
        if self.esc_id not in motors.esc_ids:
            raise CommandRangeError("esc_id", esc_id, f"one of the group's {list(motors.esc_ids)}")
        self._slot = motors.esc_ids.index(self.esc_id)
        self.gains = gains or PositionGains()
        lo, hi = travel_limits
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            valid = "finite (min, max), min < max"
            raise CommandRangeError("travel_limits [m]", travel_limits, valid)
        self.travel_limits = (float(lo), float(hi))
        if not (math.isfinite(tension_limit) and tension_limit > 0):
            raise CommandRangeError("tension_limit [N]", tension_limit, "finite and > 0")
        self.tension_limit = float(tension_limit)
        if isinstance(log, str | Path):
            log = CsvLog(log, LOG_COLUMNS, flush_every=flush_every)
        self.log = log
        self.dt = admittance.dt
        driver = _DRIVEN.get(motors)
        if driver is not None and not driver.closed:
            raise HardwareError(
                f"the group of ESC {list(motors.esc_ids)} is already driven by the TensionLoop of "
                f"ESC {driver.esc_id}; valid: one loop per group (close that loop first, or "
                "give this loop a group of its own on ESCs of another command frame)"
            )
        _DRIVEN[motors] = self
        self.closed = False
        self.reset()

    def reset(self) -> None:
        """Clear a fault and the admittance; the next update is sample 0."""
        self.admittance.reset()
        self.sample = 0
        self.status = LoopStatus.WORKING
        self.fault: BaseException | None = None
        self._last_target: float | None = None

    def _currents(self, current: float) -> list[float]:
        currents = [0.0] * len(self.motors.esc_ids)
        currents[self._slot] = current
        return currents

    def update(self, command: TensionInput) -> TensionOutput:
        """Run one sample; see the module docstring."""
        time = self.sample * self.dt
        values: dict[str, float] = {"f_ref": math.nan}
        if self.status is LoopStatus.FAULT:
            self._stop_quietly()
            out = self._faulted(time, _number(command.f_ref), str(self.fault))
            self.sample += 1
            self._log(out)
            return out
        try:
            values["f_ref"] = float(command.f_ref)
            out = self._step(command, time, values)
            self._log(out)
        except CablekitError as exc:
            return self._fail(exc, time, values)
        except BaseException as exc:
            self._fail(exc, time, values)
            raise
        self.sample += 1
        return out

    def _step(self, command: TensionInput, time: float, values: dict[str, float]) -> TensionOutput:
        f_ref = values["f_ref"]
        if not 0.0 <= f_ref <= self.tension_limit:
            raise CommandRangeError("f_ref [N]", command.f_ref, f"0..{self.tension_limit:g} N")
        feedback = self.motors.read_feedback()[self.esc_id]
        encoder = self.motors.encoders[self.esc_id]
        travel = encoder.travel
        velocity = feedback.rpm / 60.0 / encoder.gear_ratio * encoder.lead
        values.update(travel=travel, velocity=velocity)
        f_meas = float(self.sensor.read())
        values["f_meas"] = f_meas
        if not f_meas <= self.tension_limit:
            raise SensorError(
                repr(self.sensor.name),
                f"tension {f_meas:.6g} N is above the loop's limit",
                f_meas,
                f"<= {self.tension_limit:g} N",
            )
        force_error = f_ref - f_meas
        correction = float(self.admittance.step(force_error))
        x_ref = float(command.x_ref)
        x_target = x_ref + correction
        values.update(force_error=force_error, correction=correction, x_target=x_target)
        lo, hi = self.travel_limits
        if not lo <= x_target <= hi:
            raise CommandRangeError("position target [m]", x_target, f"{lo:g}..{hi:g} m")
        g = self.gains
        if g.kp > 0:  # anti-windup: no target farther than the saturated P term reaches
            reach = g.max_current / g.kp
            clamped = min(travel + reach, max(travel - reach, x_target))
            if clamped != x_target:
                x_target = clamped
                correction = x_target - x_ref
                self.admittance.set_output(correction)
        last = self._last_target
        v_target = float(command.v_ref) + (0.0 if last is None else (x_target - last) / self.dt)
        self._last_target = x_target
        current = g.kp * (x_target - travel) + g.kd * (v_target - velocity)
        if not math.isfinite(current):
            raise CommandRangeError("current [A]", current, "finite")
        current = min(g.max_current, max(-g.max_current, current))
        self.motors.send_currents(self._currents(current))
        return TensionOutput(
            LoopStatus.WORKING,
            self.sample,
            time,
            f_ref,
            f_meas,
            force_error,
            correction,
            x_target,
            travel,
            velocity,
            current,
        )

    def _faulted(self, time: float, f_ref: float, error: str, **known: float) -> TensionOutput:
        nan = math.nan
        fields = {k: known.get(k, nan) for k in TensionOutput._fields[4:11]}
        fields["current"] = 0.0
        return TensionOutput(LoopStatus.FAULT, self.sample, time, f_ref, **fields, error=error)

    def _fail(self, exc: BaseException, time: float, values: dict[str, float]) -> TensionOutput:
        self.status = LoopStatus.FAULT
        self.fault = exc
        self._stop_quietly()
        known = {k: v for k, v in values.items() if k != "f_ref"}
        out = self._faulted(time, values["f_ref"], f"{type(exc).__name__}: {exc}", **known)
        self.sample += 1
        self._log(out)
        if self.log is not None:
            self.log.flush()
        return out

    def _stop_quietly(self) -> None:
        """Send zero current; a failure to do so is kept as the fault's context."""
        try:
            self.motors.stop()
        except Exception as exc:  # the bus itself is gone: nothing more can be sent
            if self.fault is not None and self.fault.__context__ is None:
                self.fault.__context__ = exc

    def _log(self, out: TensionOutput) -> None:
        if self.log is not None:
            self.log.write([out.time, *out[3:11], out.status.value])

    def stop(self) -> None:
        """Command zero current (raises if the bus fails)."""
        self.motors.stop()

    def close(self) -> None:
        """Zero current, then flush and close the log, and release the group (idempotent).

        Raises:
            HardwareError: The zero could not be sent (first call only).
        """
        if self.closed:
            return
        self.closed = True
        try:
            self.stop()
        finally:
            if _DRIVEN.get(self.motors) is self:
                del _DRIVEN[self.motors]
            if self.log is not None:
                self.log.close()
