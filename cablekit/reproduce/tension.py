"""Study ``tension``: the arm design manual's cable-tension experiments on the emulated hardware.

The seed (section 8, "拉力控制实验", Fig. 17) pulls one cable with its motor
under position-based impedance control and reports:

- tension hold at 4 N: error within +-0.15 N (3.75 %); after a push in each
  direction on the joint the tension is back at 4 N within 0.25 s;
- tension steps 4 -> 10 -> 4 N by 1 N: error within +-0.15 N, 0.1 s from the
  step to the steady state.

cablekit runs :class:`~cablekit.hardware.loop.TensionLoop` (admittance + PD
position loop + C610 current) at 1 kHz against the C610 emulator on a
python-can virtual bus, with the arm8 cable ``m1_c0`` at q = 0 as the plant
(k = EA/(l_drive + l) = 2.8e4 / (0.5 + 0.04) = 51 852 N/m) and a simulated
sensor. What is ASSUMED (the seed gives none of it): sensor noise 0.03 N rms
and 0.01 N resolution; pushes of +-2 N lasting 0.5 s; steps every 0.5 s; the
admittance M = k/wn^2, D = 2 sqrt(k M) (critically damped at wn = 40 rad/s
with the cable) and K = 0, which makes the outer loop integrate the force
error (no steady-state offset).

Writes ``tension_hold.csv`` (``t,f_ref,f_meas,disturbance``),
``tension_steps.csv`` (``t,f_ref,f_meas``) and, with plots, a PNG beside each.
The rows reach the disk while the loop runs (``<name>.csv.part``, flushed
every :data:`FLUSH_EVERY` samples) and the file takes its name when the
experiment ends, so a killed run keeps the finished experiments and the
rows so far of the current one.
``f_meas`` is the sensor reading the loop used; the summary also gives the
error of the true (noise-free) tension of the simulated cable.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import IO, Any, NamedTuple

import numpy as np

from cablekit.control.admittance import Admittance
from cablekit.errors import CablekitError
from cablekit.hardware.loop import LoopStatus, TensionInput, TensionLoop
from cablekit.hardware.plant import CableRig, arm8_cable_stiffness
from cablekit.io import atomic_write, format_rows, new_figure, save_figure

DESCRIPTION = (
    "arm design manual: tension hold and steps, admittance loop on the emulated C610 (1 kHz)"
)

#: What the seed reports (section 8 (4), Fig. 17).
SEED_HOLD = 4.0  # [N]
SEED_BAND = 0.15  # [N], error band of hold and steps
SEED_RECOVERY = 0.25  # [s] back to the reference after a push
SEED_SETTLE = 0.1  # [s] from a step to the steady state

DT = 1e-3  #: [s] loop period
CABLE = "m1_c0"  #: the arm8 cable used as the plant
NOISE, RESOLUTION = 0.03, 0.01  #: [N] assumed sensor noise (rms) and resolution
WN, ZETA = 40.0, 1.0  #: [rad/s], [-] outer-loop design with the cable stiffness
SLACK = 0.1e-3  #: [m] initial slack of the hold experiment (the loop takes it up)
PUSH = 2.0  #: [N] size of each push
PUSHES = ((2.0, 2.5, +PUSH), (3.5, 4.0, -PUSH))  #: (start [s], end [s], force [N])
HOLD_DURATION = 5.0  #: [s]
STEP_LEVELS = (4, 5, 6, 7, 8, 9, 10, 9, 8, 7, 6, 5, 4)  #: [N]
STEP_PERIOD = 0.5  #: [s] per level
FLUSH_EVERY = 500  #: samples per block written (and flushed) to the CSV file


#: A sink of samples: called with a (6, k) block of :class:`Run` columns (t, f_ref, f_meas,
#: f_true, disturbance, current) as the loop produces them.
Sink = Callable[[np.ndarray], None]


class Run(NamedTuple):
    """One experiment's samples (columns of equal length)."""

    t: np.ndarray
    f_ref: np.ndarray
    f_meas: np.ndarray
    f_true: np.ndarray
    disturbance: np.ndarray
    current: np.ndarray
    seconds: float


def admittance(stiffness: float, dt: float = DT) -> Admittance:
    """The study's admittance for a cable of ``stiffness`` [N/m] (see the module docstring)."""
    mass = stiffness / WN**2
    return Admittance(
        mass=mass, damping=2.0 * ZETA * math.sqrt(stiffness * mass), stiffness=0.0, dt=dt
    )


def _disturbance(t: float) -> float:
    return sum(force for start, end, force in PUSHES if start <= t < end)


def _step_reference(t: float) -> float:
    level = int((t + DT / 2) / STEP_PERIOD)
    return float(STEP_LEVELS[min(level, len(STEP_LEVELS) - 1)])


def simulate(
    reference: Callable[[float], float],
    disturbance: Callable[[float], float],
    duration: float,
    slack: float,
    seed: int,
    sink: Sink | None = None,
) -> Run:
    """Run the loop on a fresh rig; ``reference``/``disturbance`` map t [s] -> N.

    ``sink`` (optional) receives the samples in blocks of :data:`FLUSH_EVERY`
    while the loop runs (see :func:`csv_sink`).
    """
    k = arm8_cable_stiffness(CABLE)
    n = int(round(duration / DT))
    cols = np.zeros((6, n))
    written = 0  # samples given to the sink
    with CableRig(k, slack, noise=NOISE, resolution=RESOLUTION, seed=seed, name=CABLE) as rig:
        start = time.perf_counter()
        with TensionLoop(rig.motors, rig.sensor, admittance(k)) as loop:
            for i in range(n):
                t = i * DT
                rig.plant.disturbance = disturbance(t)
                rig.tick(DT)
                out = loop.update(TensionInput(reference(t)))
                if out.status is LoopStatus.FAULT:
                    raise CablekitError(f"tension loop fault at t = {t:.3f} s: {out.error}")
                cols[:, i] = (
                    t,
                    out.f_ref,
                    out.f_meas,
                    rig.plant.tension,
                    rig.plant.disturbance,
                    out.current,
                )
                if sink is not None and (i + 1 - written == FLUSH_EVERY or i == n - 1):
                    sink(cols[:, written : i + 1])
                    written = i + 1
        seconds = time.perf_counter() - start
    return Run(cols[0], cols[1], cols[2], cols[3], cols[4], cols[5], seconds)


def _settle_time(t: np.ndarray, error: np.ndarray, t0: float, t1: float, band: float) -> float:
    """Time after ``t0`` from which |error| stays within ``band`` until ``t1`` [s] (nan: never)."""
    window = (t >= t0) & (t < t1)
    outside = np.nonzero(np.abs(error[window]) > band)[0]
    if outside.size == 0:
        return 0.0
    if outside[-1] == window.sum() - 1:
        return math.nan
    return float(t[window][outside[-1] + 1] - t0)


def csv_sink(handle: IO[Any], columns: Sequence[str]) -> Sink:
    """A :data:`Sink` writing ``columns`` (names of :class:`Run` fields) to ``handle``, flushed.

    The header is written at once; each block is written and flushed as it comes.
    """
    index = [Run._fields.index(c) for c in columns]
    handle.write(",".join(columns) + "\n")
    handle.flush()

    def sink(block: np.ndarray) -> None:
        handle.write(format_rows(block[index].T))
        handle.flush()

    return sink


def _experiment(
    path: Path,
    columns: Sequence[str],
    reference: Callable[[float], float],
    disturbance: Callable[[float], float],
    duration: float,
    slack: float,
    seed: int,
) -> Run:
    """:func:`simulate` with its samples streamed into ``path`` (which appears at the end)."""
    with atomic_write(path) as handle:
        return simulate(
            reference, disturbance, duration, slack, seed, sink=csv_sink(handle, columns)
        )


def _plot(out: Path, hold: Run, steps: Run) -> list[str]:
    files = []
    for name, run, title in (
        ("tension_hold", hold, "Tension hold at 4 N with a push each way (seed Fig. 17a, d)"),
        ("tension_steps", steps, "Tension steps 4 -> 10 -> 4 N (seed Fig. 17b, c, e, f)"),
    ):
        fig = new_figure(figsize=(8, 5.5))
        top, bottom = fig.subplots(2, 1, sharex=True)
        top.plot(run.t, run.f_meas, lw=0.6, label="f_meas (sensor)")
        top.plot(run.t, run.f_ref, "k--", lw=1.0, label="f_ref")
        if name == "tension_hold":
            top.plot(
                run.t, SEED_HOLD + run.disturbance, ":", color="tab:red", lw=1.0, label="4 N + push"
            )
        top.set_ylabel("tension [N]")
        top.legend(loc="upper right", fontsize=8)
        top.set_title(title, fontsize=10)
        bottom.plot(run.t, run.f_meas - run.f_ref, lw=0.5, label="sensor error")
        bottom.plot(run.t, run.f_true - run.f_ref, lw=1.0, label="true error")
        for band in (-SEED_BAND, SEED_BAND):
            bottom.axhline(band, color="k", lw=0.6, ls=":")
        bottom.set_ylim(-4 * SEED_BAND, 4 * SEED_BAND)
        bottom.set_xlabel("t [s]")
        bottom.set_ylabel("error [N] (+-0.15 N: seed band)")
        bottom.legend(loc="upper right", fontsize=8)
        fig.tight_layout()
        save_figure(fig, out / f"{name}.png", dpi=110)
        files.append(f"{name}.png")
    return files


def run(out: Path, plots: bool = True) -> str:
    """Run the study, write its files into ``out`` and return the summary."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    k = arm8_cable_stiffness(CABLE)
    hold = _experiment(
        out / "tension_hold.csv",
        ("t", "f_ref", "f_meas", "disturbance"),
        lambda t: SEED_HOLD,
        _disturbance,
        HOLD_DURATION,
        SLACK,
        1,
    )
    steps_duration = STEP_PERIOD * len(STEP_LEVELS)
    steps = _experiment(
        out / "tension_steps.csv",
        ("t", "f_ref", "f_meas"),
        _step_reference,
        lambda t: 0.0,
        steps_duration,
        -SEED_HOLD / k,
        2,
    )
    files = ["tension_hold.csv", "tension_steps.csv"]
    if plots:
        files += _plot(out, hold, steps)

    # Hold: quiet windows (after the pretension, outside and 0.5 s after each push).
    err_meas, err_true = hold.f_meas - hold.f_ref, hold.f_true - hold.f_ref
    quiet = (hold.t >= 1.0) & (hold.t < PUSHES[0][0])
    quiet |= (hold.t >= PUSHES[-1][1] + 0.5) & (hold.t < HOLD_DURATION)
    edges = [edge for start, end, _ in PUSHES for edge in (start, end)]
    recover = [_settle_time(hold.t, err_true, e, e + 0.5, SEED_BAND) for e in edges]
    pretension = _settle_time(hold.t, err_true, 0.0, PUSHES[0][0], SEED_BAND)
    # Steps: settling into the band after each step, errors in the last half of each level.
    s_err_meas, s_err_true = steps.f_meas - steps.f_ref, steps.f_true - steps.f_ref
    settle = [
        _settle_time(steps.t, s_err_true, j * STEP_PERIOD, (j + 1) * STEP_PERIOD, SEED_BAND)
        for j in range(1, len(STEP_LEVELS))
    ]
    level_end = (steps.t % STEP_PERIOD) >= STEP_PERIOD / 2
    samples = hold.t.size + steps.t.size
    seconds = hold.seconds + steps.seconds
    m = admittance(k)
    lines = [
        f"tension control study (the arm design manual, Fig. 17): cable {CABLE} of arm8, "
        f"k = {k:.0f} N/m; "
        f"admittance M = {m.mass:.1f} kg, D = {m.damping:.0f} N s/m, K = 0; 1 kHz",
        f"  hold 4 N: sensor error {err_meas[quiet].min():+.3f}..{err_meas[quiet].max():+.3f} N "
        f"(rms {err_meas[quiet].std():.3f}), true error {err_true[quiet].min():+.4f}.."
        f"{err_true[quiet].max():+.4f} N; slack {SLACK * 1e3:g} mm taken up, within "
        f"+-{SEED_BAND} N after {pretension:.3f} s",
        f"    pushes +-{PUSH:g} N: peak error {np.abs(err_true[hold.t >= 1.0]).max():.2f} N, "
        f"back within +-{SEED_BAND} N after {', '.join(f'{r:.3f}' for r in recover)} s "
        "(on, off, on, off)",
        f"    seed: error within +-{SEED_BAND} N ({100 * SEED_BAND / SEED_HOLD:.2f} %), back "
        f"within {SEED_RECOVERY} s after a push each way",
        f"  steps 4 -> 10 -> 4 N by 1 N: settle into +-{SEED_BAND} N in {min(settle):.3f}.."
        f"{max(settle):.3f} s; steady sensor error {s_err_meas[level_end].min():+.3f}.."
        f"{s_err_meas[level_end].max():+.3f} N, true {s_err_true[level_end].min():+.4f}.."
        f"{s_err_true[level_end].max():+.4f} N; peak current {np.abs(steps.current).max():.2f} A",
        f"    seed: error within +-{SEED_BAND} N, {SEED_SETTLE} s from a step to steady state",
        f"  assumed (not in the seed): sensor noise {NOISE} N rms, resolution {RESOLUTION} N; "
        f"pushes {PUSH:g} N for 0.5 s; M, D from wn = {WN:g} rad/s, zeta = {ZETA:g}",
        "  the sensor band is set by the assumed noise (+-5 sigma = +-0.15 N), not by the loop;",
        "  the emulator's motor is a current -> speed lag, not the prototype's drive",
        f"  {samples} samples in {seconds:.2f} s ({seconds / samples * 1e6:.0f} us per sample: "
        "emulator step, CAN feedback, sensor, admittance, PD, CAN command)",
        f"  files: {', '.join(files)}",
    ]
    return "\n".join(lines)
