"""The fixed-rate loop runner of a :class:`~cablekit.hardware.Rig`: timing, watchdog, e-stop.

:class:`LoopRunner` calls a controller ``(t, measurements) -> currents`` at
``rate_hz`` (500 Hz default, up to 1 kHz). Each cycle: wait for the cycle's
start (sleep until ``spin`` before it, then spin on ``time.perf_counter``),
step the emulated drives, read every drive and sensor, check the limits,
call the controller, send the currents, log the sample.

Watchdog: any :class:`~cablekit.HardwareError` in a cycle -- feedback older
than three periods, a sensor sample older than its line's budget allows or
its failed read (timeout, CRC), a CAN error frame or bus-off, an unknown or
malformed frame, a NaN command, a tension or travel limit, a send that
fails (``CanOperationError``, ``ENOBUFS``, a bus shut down) -- sends zero
current to every drive it can reach in the same cycle (each bus and command
frame tried on its own: a dead bus never keeps the others from their zero),
latches the fault (:attr:`RunResult.fault`, with the cables it names), logs
it through :mod:`logging` (logger ``cablekit.hardware``) with the buses
whose zero could not be sent (:attr:`RunResult.zero_failures`), flushes the
telemetry and returns the result. Any other exception zeroes the drives,
flushes the telemetry and is re-raised.

Stall: a :class:`~cablekit.hardware.watchdog.Deadline` thread zeroes every
drive when the next cycle's commands are more than ``stall_bound`` past due
(the previous commands plus one period) -- a controller that sleeps, a read
that blocks -- and the run ends ``FAULT`` with a reason naming the stall.
The default bound (:func:`default_stall_bound`) is the age beyond which the
rig already refuses the data a command is computed from: the larger of the
feedback age limit (three periods) and the sensors' age limit (their line's
RS485 budget times ``sensor_age_margin``; 48.1 ms for arm8's lines). The
watchdog sends under the lock the loop sends with (python-can does not make
one bus object safe for concurrent sends; ``can.ThreadSafeBus`` exists for
that), so once it has zeroed, no command of the stalled cycle can follow.
A simulated rig (lockstep) has no watchdog: its time is not the wall clock.

Stop: :meth:`LoopRunner.stop` from any thread ends the run at the next
cycle's start (status ``STOPPED``), every drive zeroed as at any end.

Observers: ``sinks`` are handed every cycle's sample after the currents
are sent (:class:`SampleSink`; e.g. the monitor page's ring buffer,
:class:`~cablekit.hardware.monitor.SampleRing`). :attr:`LoopRunner.cycles`
and :attr:`LoopRunner.overruns` count the current run live.

E-stop: :meth:`LoopRunner.estop` from any thread sends the zeros itself
(under the lock the loop sends with, so no later command can follow them);
SIGINT and SIGTERM (when run from the main thread) request it and the
loop, woken from its sleep, sends them. The latency is measured from the
request to the last zero-current frame sent on every bus.

Lockstep: on a rig whose robot is simulated (:attr:`Rig.simulated`, a
:class:`~cablekit.hardware.twin.TwinRig`) cycle ``k`` starts at the simulated
time ``k / rate_hz`` without waiting for the wall clock: the simulation runs
as fast as it can (faster or slower than real time, never skipping a
period), the controller sees simulated time, and ``periods`` are the wall
times the cycles took (so ``1 / (rate_hz * period_p50)`` is the real-time
factor). Nothing else changes: the same controller, checks and watchdog.

While running, BLAS is pinned to one thread (threadpoolctl) and the
interpreter's thread switch interval is shortened to a twentieth of the
period (the sensor threads give up the GIL in time); both are restored.
"""

from __future__ import annotations

import enum
import gc
import logging
import math
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from typing import NamedTuple, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cablekit.control.measurements import Measurements
from cablekit.errors import HardwareError
from cablekit.hardware.rig import Rig
from cablekit.hardware.telemetry import Telemetry
from cablekit.hardware.watchdog import Deadline

__all__ = [
    "Controller",
    "HoldPosition",
    "HoldTension",
    "LoopRunner",
    "RunResult",
    "RunStatus",
    "SampleSink",
    "default_stall_bound",
]

logger = logging.getLogger("cablekit.hardware")

MAX_RATE = 1000.0  #: [Hz] highest loop rate
SPIN = 5e-4  #: [s] the last part of each wait is spent spinning on perf_counter (wake-up latency)
FEEDBACK_PERIODS = 3  #: the rig refuses drive feedback older than this many periods [-]


def default_stall_bound(rig: Rig, rate_hz: float) -> float:
    """How late a cycle's commands may be before the watchdog zeroes every drive [s].

    The larger of the feedback age limit (:data:`FEEDBACK_PERIODS` periods at
    ``rate_hz``) and the oldest sensor sample the rig accepts (each line's RS485
    budget times ``sensor_age_margin``): a command later than that acts on data
    the rig itself would refuse. arm8 at 500 Hz: max(6 ms, 48.1 ms) = 48.1 ms.
    """
    ages = [float(sensor.max_age) for sensor in rig.sensors.values()]
    return max([FEEDBACK_PERIODS / rate_hz, *ages])


class Controller(Protocol):
    """What the runner calls each cycle: time [s] and the rig's measurements -> currents [A]."""

    def __call__(self, t: float, measurements: Measurements) -> ArrayLike:
        """One current per cable [A], in the rig's cable order."""
        ...


class SampleSink(Protocol):
    """What the runner hands each cycle's sample to (cheap: it runs inside the cycle)."""

    def write(
        self, cycle: int, t: float, measurements: Measurements, sent: NDArray[np.float64]
    ) -> None:
        """The cycle, its start since the run's start [s], its measurements, the currents [A]."""
        ...


class HoldPosition:
    """PD hold of every nut at ``target`` travel: ``i = kp (target - x) - kd v``.

    Args:
        target: Travel to hold [m] (scalar or one per cable); 0 holds home.
        kp: Position gain [A/m].
        kd: Velocity gain [A s/m].
    """

    def __init__(self, target: ArrayLike = 0.0, kp: float = 6.2e5, kd: float = 6.1e3) -> None:
        self.target = np.asarray(target, dtype=float)
        self.kp, self.kd = float(kp), float(kd)

    def __call__(self, t: float, measurements: Measurements) -> NDArray[np.float64]:
        """Currents [A]."""
        return self.kp * (self.target - measurements.travel) - self.kd * measurements.speed


class HoldTension:
    """Proportional hold of every cable at ``f_ref``: ``i = gain (f_ref - f) - kd v``.

    Args:
        f_ref: Tension to hold [N] (scalar or one per cable).
        gain: Current per newton of error [A/N].
        kd: Velocity damping [A s/m].
    """

    def __init__(self, f_ref: ArrayLike = 5.0, gain: float = 0.2, kd: float = 0.0) -> None:
        self.f_ref = np.asarray(f_ref, dtype=float)
        self.gain, self.kd = float(gain), float(kd)

    def __call__(self, t: float, measurements: Measurements) -> NDArray[np.float64]:
        """Currents [A]."""
        return self.gain * (self.f_ref - measurements.tension) - self.kd * measurements.speed


class RunStatus(enum.Enum):
    """How a run ended."""

    DONE = "done"  #: the duration ran out
    FAULT = "fault"  #: the watchdog latched a fault; every drive was zeroed
    ESTOP = "estop"  #: an e-stop (API, SIGINT, SIGTERM); every drive was zeroed
    STOPPED = "stopped"  #: :meth:`LoopRunner.stop`; every drive was zeroed


class RunResult(NamedTuple):
    """Statistics of one :meth:`LoopRunner.run`.

    Attributes:
        status: How it ended.
        cycles: Cycles run [-].
        rate_hz: The nominal rate [Hz].
        periods: Every measured period (start to start) [s].
        period_p50: Median period [s].
        period_p99: 99th percentile of the period [s].
        period_max: Longest period [s].
        jitter_p99: 99th percentile of ``|period - 1 / rate_hz|`` [s].
        overruns: Cycles that started a period or more late [-].
        missed_feedback: Drive samples without a new feedback frame [-].
        fault: The latched fault's message, or ``None``.
        fault_cables: The cables the fault names.
        estop_latency: From the e-stop request to the last zero-current frame
            on every bus [s] (``None`` without an e-stop).
        zero_latency: From the fault's detection to the last zero-current
            frame on every bus [s] (``None`` without a fault).
        zero_failures: The zero-current sends that failed at the end of the
            run, each naming its bus (empty: every drive was zeroed).
    """

    status: RunStatus
    cycles: int
    rate_hz: float
    periods: NDArray[np.float64]
    period_p50: float
    period_p99: float
    period_max: float
    jitter_p99: float
    overruns: int
    missed_feedback: int
    fault: str | None
    fault_cables: tuple[str, ...]
    estop_latency: float | None
    zero_latency: float | None
    zero_failures: tuple[str, ...] = ()


class LoopRunner:
    """Run ``controller`` on ``rig`` at ``rate_hz``.

    Args:
        rig: An open rig.
        controller: ``(t [s], measurements) -> currents [A]`` (see :class:`Controller`).
        rate_hz: Loop rate [Hz], 0 < rate <= 1000, at most ``rig.rate_hz``
            (the rate its buses were checked for).
        telemetry: Where decoded samples (and the raw CAN traffic) go, or ``None``.
        sinks: Also handed every cycle's sample (:class:`SampleSink`).
        home: Home every drive at the first cycle.
        handle_signals: Turn SIGINT/SIGTERM into an e-stop while running (main thread only).
        disable_gc: Keep Python's cyclic garbage collector off while running
            (its full collections take milliseconds; reference counting still
            frees almost everything); it is re-enabled after the run.
        stall_bound: How late a cycle's commands may be before the watchdog
            zeroes every drive and faults the run [s] (default
            :func:`default_stall_bound`; ignored on a simulated rig).

    Raises:
        HardwareError: A rate or ``stall_bound`` out of range.
    """

    def __init__(
        self,
        rig: Rig,
        controller: Controller | Callable[[float, Measurements], ArrayLike],
        rate_hz: float = 500.0,
        *,
        telemetry: Telemetry | None = None,
        sinks: Sequence[SampleSink] = (),
        home: bool = True,
        handle_signals: bool = True,
        disable_gc: bool = True,
        stall_bound: float | None = None,
    ) -> None:
        if not (math.isfinite(rate_hz) and 0 < rate_hz <= MAX_RATE):
            raise HardwareError(
                f"loop rate_hz = {rate_hz!r}; valid: 0 < rate_hz <= {MAX_RATE:g} Hz"
            )
        if rate_hz > rig.rate_hz * (1 + 1e-9):
            raise HardwareError(
                f"loop rate_hz = {rate_hz:g} Hz but the rig's buses were checked for "
                f"{rig.rate_hz:g} Hz; valid: <= {rig.rate_hz:g} Hz (Rig.from_spec(rate_hz=...))"
            )
        if stall_bound is None:
            stall_bound = default_stall_bound(rig, rate_hz)
        if not (math.isfinite(stall_bound) and stall_bound > 0):
            raise HardwareError(f"stall_bound = {stall_bound!r} s; valid: finite and > 0")
        self.stall_bound = float(stall_bound)
        self.rig = rig
        self.controller = controller
        self.rate_hz = float(rate_hz)
        self.period = 1.0 / self.rate_hz
        self.telemetry = telemetry
        self.sinks = tuple(sinks)
        self.home = home
        self.handle_signals = handle_signals
        self.disable_gc = disable_gc
        self._lock = threading.RLock()
        self._wake = threading.Event()
        self._estop_at: float | None = None
        self._estop_reason = ""
        self._zeroed_at: float | None = None
        self._loop_thread: threading.Thread | None = None
        self._stop_requested = False
        self._stall: HardwareError | None = None
        self._stall_latency: float | None = None
        self.cycles = 0  #: cycles of the current (or last) run so far [-]
        self.overruns = 0  #: its overruns so far [-]

    def stop(self) -> None:
        """End the run at the next cycle's start, every drive zeroed (any thread; idempotent)."""
        self._stop_requested = True
        self._wake.set()

    def estop(self, reason: str = "API") -> None:
        """Zero every drive now and end the run (safe from any thread; idempotent)."""
        if self._estop_at is None:
            self._estop_at = time.perf_counter()
            self._estop_reason = reason
        self._wake.set()
        if threading.current_thread() is self._loop_thread:
            return  # the loop sends the zeros when the controller returns
        with self._lock:
            self._zero()

    def _zero(self) -> list[str]:
        """Zero every drive the rig can reach (call under the lock); the failed sends.

        Never raises an ``Exception``: a bus that cannot be zeroed is logged and
        returned, and the others are zeroed all the same. Records the time of the
        first zero after an e-stop request.
        """
        try:
            failures = [str(exc) for exc in self.rig.zero()]
        except Exception as exc:  # a bug below the rig: still report, never mask the fault
            failures = [f"{type(exc).__name__}: {exc}"]
        if self._estop_at is not None and self._zeroed_at is None:
            self._zeroed_at = time.perf_counter()
        for failure in failures:
            logger.error("zero current could not be sent: %s", failure)
        return failures

    def _on_stall(self, due: float) -> None:
        """The watchdog's thread: the commands due at ``due`` did not come; zero and latch."""
        detected = time.perf_counter()
        with self._lock:  # the loop sends under it: no command of the stalled cycle follows
            failures = self._zero()
            self._stall_latency = time.perf_counter() - detected
            zeroed = (
                f"the watchdog could not zero: {'; '.join(failures)}"
                if failures
                else "the watchdog zeroed every drive"
            )
            self._stall = HardwareError(
                f"loop stalled: the cycle's commands were {(detected - due) * 1e3:.1f} ms past "
                f"due (period {self.period * 1e3:g} ms); valid: <= "
                f"{self.stall_bound * 1e3:.4g} ms late (stall_bound); {zeroed}"
            )
        self._wake.set()

    def _on_signal(self, signum: int, frame: object) -> None:
        if self._estop_at is None:
            self._estop_at = time.perf_counter()
            self._estop_reason = signal.Signals(signum).name
        self._wake.set()

    def run(self, duration: float) -> RunResult:
        """Run for ``duration`` [s] (or until a fault or an e-stop); every drive ends at zero.

        Raises:
            HardwareError: ``duration`` not finite and > 0.
        """
        if not (math.isfinite(duration) and duration > 0):
            raise HardwareError(f"run duration = {duration!r} s; valid: finite and > 0")
        from threadpoolctl import threadpool_limits  # type: ignore[import-untyped]

        main = threading.current_thread() is threading.main_thread()
        previous: dict[signal.Signals, object] = {}
        if self.handle_signals and main:
            for sig in (signal.Signals.SIGINT, signal.Signals.SIGTERM):
                previous[sig] = signal.signal(sig, self._on_signal)
        interval = sys.getswitchinterval()
        sys.setswitchinterval(min(interval, self.period / 20))
        gc.freeze()  # the long-lived objects out of the collector's way: short collections
        gc_enabled = gc.isenabled()
        if self.disable_gc:
            gc.disable()
        self._loop_thread = threading.current_thread()
        try:
            # the loop's thread at SCHED_FIFO for the run where granted (Rig.scheduling)
            with threadpool_limits(limits=1, user_api="blas"), self.rig.scheduling():
                return self._run(int(math.ceil(duration * self.rate_hz)))
        finally:
            if gc_enabled:
                gc.enable()
            gc.unfreeze()
            sys.setswitchinterval(interval)
            for sig, handler in previous.items():
                signal.signal(sig, handler)  # type: ignore[arg-type]
            self._loop_thread = None

    def _wait(self, deadline: float) -> None:
        remaining = deadline - time.perf_counter()
        if remaining > SPIN:
            self._wake.wait(remaining - SPIN)
        while time.perf_counter() < deadline and not self._wake.is_set():
            pass

    def _run(self, cycles: int) -> RunResult:
        self.cycles = self.overruns = 0
        self._stall = self._stall_latency = None
        watchdog = None
        if not self.rig.simulated:
            watchdog = Deadline(self.period, self.stall_bound, self._on_stall)
        starts = np.empty(cycles)
        try:
            if watchdog is not None:
                watchdog.start()
            status, fault, zero_latency, missed = self._cycles(starts, watchdog)
        except BaseException:
            self._end(watchdog)
            raise
        failures = self._end(watchdog)
        if fault is None and self._stall is not None:  # it fired as the last cycle ended
            status, fault, zero_latency = RunStatus.FAULT, self._stall, self._stall_latency
        if status is RunStatus.ESTOP:
            logger.warning("e-stop (%s): zero current on every drive", self._estop_reason)
        cables: tuple[str, ...] = ()
        if fault is not None:
            cables = tuple(getattr(fault, "cables", ()))
            if failures:
                logger.error(
                    "fault: %s; zero current sent on every bus but: %s", fault, "; ".join(failures)
                )
            else:
                logger.error("fault, zero current on every drive: %s", fault)
        if self.telemetry is not None:
            self.telemetry.flush()
        done = self.cycles
        periods = np.diff(starts[:done]) if done > 1 else np.zeros(0)
        latency = None
        if self._estop_at is not None and self._zeroed_at is not None:
            latency = self._zeroed_at - self._estop_at
        stats = (
            (float(np.median(periods)), float(np.percentile(periods, 99)), float(periods.max()))
            if periods.size
            else (math.nan, math.nan, math.nan)
        )
        jitter = (
            float(np.percentile(np.abs(periods - self.period), 99)) if periods.size else math.nan
        )
        return RunResult(
            status,
            done,
            self.rate_hz,
            periods,
            *stats,
            jitter,
            self.overruns,
            missed,
            None if fault is None else str(fault),
            cables,
            latency,
            zero_latency,
            tuple(failures),
        )

    def _end(self, watchdog: Deadline | None) -> list[str]:
        """Disarm the watchdog and zero every drive; the zero sends that failed."""
        if watchdog is not None:
            watchdog.stop()
        with self._lock:
            return self._zero()

    def _flush_quietly(self) -> None:
        """Flush the telemetry on the way out of an exception (its own failure is logged)."""
        if self.telemetry is None:
            return
        try:
            self.telemetry.flush()
        except Exception as exc:
            logger.error("telemetry could not be flushed: %s", exc)

    def _cycles(
        self, starts: NDArray[np.float64], watchdog: Deadline | None
    ) -> tuple[RunStatus, HardwareError | None, float | None, int]:
        """Run the cycles; how they ended, the fault, its zero latency, the missed feedback."""
        rig, period = self.rig, self.period
        missed = overruns = 0
        start = time.perf_counter()
        deadline = start
        lockstep = rig.simulated
        try:
            for k in range(len(starts)):
                if not lockstep:
                    self._wait(deadline)
                now = time.perf_counter()
                if self._stall is not None:
                    return RunStatus.FAULT, self._stall, self._stall_latency, missed
                if self._estop_at is not None:
                    return RunStatus.ESTOP, None, None, missed
                if self._stop_requested:
                    return RunStatus.STOPPED, None, None, missed
                starts[k] = now
                self.cycles = k + 1
                t = k * period if lockstep else now - start
                if not lockstep and now - deadline >= period:
                    overruns += 1
                    self.overruns = overruns
                    deadline = now
                deadline += period
                try:
                    rig.tick(period)
                    measurements = rig.read()
                    if k == 0 and self.home:
                        rig.home()
                        measurements = measurements._replace(
                            travel=np.zeros_like(measurements.travel)
                        )
                    missed += measurements.missed if k else 0
                    rig.check(measurements)
                    currents = self.controller(t, measurements)
                    with self._lock:
                        if self._stall is not None:
                            return RunStatus.FAULT, self._stall, self._stall_latency, missed
                        if self._estop_at is not None:
                            return RunStatus.ESTOP, None, None, missed
                        sent = rig.send(currents)
                        if watchdog is not None:
                            watchdog.kick()
                except HardwareError as exc:
                    detected = time.perf_counter()
                    with self._lock:
                        self._zero()
                    return RunStatus.FAULT, exc, time.perf_counter() - detected, missed
                if self.telemetry is not None:
                    self.telemetry.write(k, t, measurements, sent)
                for sink in self.sinks:
                    sink.write(k, t, measurements, sent)
        except BaseException:
            self._flush_quietly()
            raise
        return RunStatus.DONE, None, None, missed
