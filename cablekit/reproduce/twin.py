"""Study ``twin``: the arm design manual's experiments, closed loop, on the simulated arm.

The whole controller stack (:class:`~cablekit.control.arm_control.ArmController`:
S-curve cable references, per-motor position and speed loops, impedance on
the tensions, stiffening) runs through the rig's interfaces
(:class:`~cablekit.hardware.LoopRunner` on the :class:`~cablekit.hardware.twin.TwinRig`
of :class:`~cablekit.hardware.twin.Twin`: emulated C610s on two virtual CAN
buses, tension sensors over loopback Modbus) at :data:`RATE`, in lockstep
with the simulated arm. Experiments (seed section 8, Figs. 15-19):

1. **speed**: the upward bending move (:data:`BEND` on the four pitch joints,
   ``plan_arm_move`` at the seed's 4 mm/s), no load; per cable the speed
   error while the path accelerates and while it cruises;
2. **tension**: cable :data:`TENSION_CABLE` under tension tracking (the
   other 11 hold their positions): hold 4 N with two pushes on the tool,
   then steps 4 -> 10 -> 4 N by 1 N;
3. **static**: the straight arm holds, 100 g is hung on the tool, normal
   (plain position hold at the gravity-balancing pretension) and stiffened
   (:func:`~cablekit.control.arm_control.stiffening`: pretension and
   stiffening loop gain); the normal sag is checked against ``weight_test``;
4. **dynamic**: the bending move with 100 g, normal and stiffened, against
   the unloaded run's tip;
5. **fault**: the stiffened dynamic run with one drive silenced mid-move.

What is ASSUMED is in :data:`cablekit.hardware.twin.PARAMETERS`; the loop
gains are :class:`~cablekit.control.arm_control.LoopGains`.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from cablekit.arrays import FloatArray
from cablekit.control.arm_control import (
    ArmController,
    CableReference,
    cable_reference,
    hold_reference,
    stiffening,
)
from cablekit.control.statics import weight_test
from cablekit.hardware import LoopRunner, RunResult
from cablekit.hardware.twin import Twin
from cablekit.io import new_figure, save_figure, write_rows, write_table, write_text
from cablekit.kinematics import plan_arm_move
from cablekit.robots import load_robot

DESCRIPTION = (
    "arm design manual: the closed-loop twin (speeds, tension, static and dynamic stiffness)"
)


RATE = 500.0  #: [Hz] loop rate
DT = 1.0 / RATE
TIP_MASS = 0.1  #: [kg] the seed's 100 g
BEND = -0.15  #: [rad] on the four pitch joints: the tool rises ~150 mm
PITCH = ("m1_pitch", "m2_pitch", "m3_pitch", "m4_pitch")
SETTLE = 1.5  #: [s] hold before the move (the load settles)
AFTER = 0.5  #: [s] hold after it
STATIC_SETTLE = 4.0  #: [s] after hanging the load
LOOP_GAIN = 0.5  #: stiffening loop gain rho (gain margin 2)
WN = 10.0  #: [rad/s] stiffening filter: below the arm's ~40 rad/s sag mode
TENSION_CABLE = "m1_c2"  #: the cable of the tension experiment (5 N at home)
#: Tension tracking impedance: integrating, scaled by each cable's own k (module docstring of
#: cablekit.control.arm_control); wn, zeta chosen on the twin (fastest without ringing).
TRACK_WN, TRACK_ZETA = 80.0, 0.7
HOLD = 4.0  #: [N]
HOLD_SECONDS = 2.0
PUSHES = ((0.8, 0.9, 0.2), (1.4, 1.5, -0.2))  #: (start, end [s], force on the tool, z [N])
STEP_LEVELS = (4, 5, 6, 7, 8, 9, 10, 9, 8, 7, 6, 5, 4)  #: [N]
STEP_PERIOD = 0.4  #: [s]
FAULT_CABLE = "m2_c0"
FAULT_AT = SETTLE + 1.7  #: [s] into the stiffened dynamic run
SAG_SECONDS = 1.0  #: [s] the twin is watched after the fault

#: The seed's numbers (section 8, Figs. 15-19).
SEED = {
    "speed_accel": 0.03e-3,  # [m/s] error band accelerating
    "speed_cruise": 0.01e-3,  # [m/s] cruising
    "tension_band": 0.15,  # [N]
    "recovery": 0.25,  # [s]
    "step_settle": 0.1,  # [s]
    "static_normal": 1.56e-3,  # [m]
    "static_stiffened": 0.46e-3,
    "dynamic_normal": 13.75e-3,
    "dynamic_stiffened": 1.96e-3,
}


class Record(NamedTuple):
    """One closed-loop run: every cycle's samples and how it ended."""

    t: FloatArray  # (n,) [s]
    travel: FloatArray  # (n, m) [m]
    speed: FloatArray  # (n, m) [m/s]
    tension: FloatArray  # (n, m) measured [N]
    true_tension: FloatArray  # (n, m) [N]
    current: FloatArray  # (n, m) sent [A]
    tip: FloatArray  # (n, 3) [m]
    q: FloatArray  # (n, nq) [rad]
    result: RunResult
    wall: float  # [s]


class _Recorder:
    def __init__(self, twin: Twin, hook: Callable[[int, float], None] | None) -> None:
        self.twin, self.hook = twin, hook
        self.rows: list[tuple[Any, ...]] = []

    def write(self, cycle: int, t: float, measurements: Any, sent: FloatArray) -> None:
        twin = self.twin
        self.rows.append(
            (t, measurements.travel, measurements.speed, measurements.tension,
             twin.tensions.copy(), sent, twin.tool_position, twin.q.copy())
        )  # fmt: skip
        if self.hook is not None:
            self.hook(cycle, t)


def run_loop(
    twin: Twin,
    controller: ArmController,
    duration: float,
    hook: Callable[[int, float], None] | None = None,
) -> Record:
    """Run ``controller`` on ``twin``'s rig for ``duration`` [s], recording every cycle.

    ``hook(cycle, t)`` runs after each cycle's currents are sent (load changes,
    pushes, fault injection).
    """
    recorder = _Recorder(twin, hook)
    with twin.rig(RATE) as rig:
        runner = LoopRunner(rig, controller, RATE, sinks=[recorder], handle_signals=False)
        start = time.perf_counter()
        result = runner.run(duration)
        wall = time.perf_counter() - start
    cols = list(zip(*recorder.rows)) if recorder.rows else [()] * 8
    t, travel, speed, tension, true_tension, current, tip, q = (
        np.array(c, dtype=float) for c in cols
    )
    return Record(t, travel, speed, tension, true_tension, current, tip, q, result, wall)


def _timed(numbers: dict[str, Any], rec: Record) -> Record:
    """Note the run's simulated and wall time (for the real-time factor)."""
    numbers.setdefault("runs_sim_wall_s", []).append((len(rec.t) * DT, rec.wall))
    return rec


def _move_reference(twin: Twin, t_min: float = 5.0) -> tuple[CableReference, NDArray[np.bool_]]:
    """The hold - bend - hold reference and the path's acceleration flag per sample."""
    robot = twin.robot
    q0 = twin.q_home
    q1 = q0.copy()
    for name in PITCH:
        q1[robot.joint_names.index(name)] = BEND
    move = plan_arm_move(robot, q0, q1, dt=DT)
    before, after = int(round(SETTLE / DT)), int(round(AFTER / DT))
    qs = np.vstack([np.repeat(q0[None], before, 0), move.joints.p, np.repeat(q1[None], after, 0)])
    t = np.arange(len(qs)) * DT
    accel = np.r_[np.zeros(before), np.abs(move.joints.a).max(axis=1) > 1e-12, np.zeros(after)]
    ref = cable_reference(robot, t, qs, q_home=q0, home_tensions=twin.home_tensions, t_min=t_min)
    return ref, accel.astype(bool)


def _controller(twin: Twin, ref: CableReference, rho: float = 0.0, **kw: Any) -> ArmController:
    return ArmController(ref, twin.springs.stiffness, DT, stiffening=rho, wn=WN, **kw)


# -- 1. speeds ------------------------------------------------------------------------


def _speed(out: Path, plots: bool, numbers: dict[str, Any]) -> tuple[list[str], Record]:
    twin = Twin("arm8")
    ref, accel = _move_reference(twin)
    rec = _timed(numbers, run_loop(twin, _controller(twin, ref), ref.duration))
    n = len(rec.t)
    v_ref = ref.speed[:n]
    err = rec.speed - v_ref
    moving = np.abs(v_ref).max(axis=1) > 1e-6
    acc, cruise = accel[:n] & moving, ~accel[:n] & moving
    bands_acc = np.abs(err[acc]).max(axis=0)
    bands_cruise = np.abs(err[cruise]).max(axis=0)
    cables = twin.cables
    cols = ["t"] + [f"v_ref_{c}" for c in cables] + [f"v_meas_{c}" for c in cables]
    write_table(out / "twin_speed.csv", cols, np.column_stack([rec.t, v_ref, rec.speed]))
    numbers["speed"] = {
        "band_accelerating_m_s": dict(zip(cables, bands_acc.tolist())),
        "band_cruising_m_s": dict(zip(cables, bands_cruise.tolist())),
        "peak_speed_m_s": float(np.abs(v_ref).max()),
        "peak_current_A": float(np.abs(rec.current).max()),
    }
    if plots:
        fig = new_figure(figsize=(11, 4))
        ax, ax2 = fig.subplots(1, 2)
        ax.plot(rec.t, rec.speed * 1e3, lw=0.8)
        ax.set(xlabel="t [s]", ylabel="cable speed [mm/s]", title="twin: the 12 cable speeds")
        ax2.plot(rec.t, err * 1e3, lw=0.6)
        for band, style in ((SEED["speed_accel"], "--"), (SEED["speed_cruise"], ":")):
            for sign in (1, -1):
                ax2.axhline(sign * band * 1e3, color="k", ls=style, lw=0.8)
        ax2.set(xlabel="t [s]", ylabel="speed error [mm/s]",
                title="error (seed bands: -- accelerating, : cruising)")  # fmt: skip
        fig.tight_layout()
        save_figure(fig, out / "twin_speed.png", dpi=90)
    worst = int(np.argmax(bands_acc))
    lines = [
        f"speed: 12 cables on their S-curves (peak {np.abs(v_ref).max() * 1e3:.2f} mm/s, "
        f"peak current {np.abs(rec.current).max():.2f} A); error band accelerating "
        f"{bands_acc.min() * 1e3:.4f}..{bands_acc.max() * 1e3:.4f} mm/s (worst {cables[worst]}), "
        f"cruising {bands_cruise.min() * 1e3:.4f}..{bands_cruise.max() * 1e3:.4f} mm/s "
        f"(seed +-0.03 / +-0.01)"
    ]
    return lines, rec


# -- 2. tension -----------------------------------------------------------------------


def _push(t: float) -> float:
    return sum(f for start, end, f in PUSHES if start <= t < end)


def _tension_levels(t: FloatArray) -> FloatArray:
    steps = np.clip(((t - HOLD_SECONDS) / STEP_PERIOD + 1e-9).astype(int), 0, len(STEP_LEVELS) - 1)
    return np.where(t < HOLD_SECONDS, HOLD, np.asarray(STEP_LEVELS, dtype=float)[steps])


def _tension(out: Path, plots: bool, numbers: dict[str, Any]) -> list[str]:
    twin = Twin("arm8")
    robot = twin.robot
    k = twin.index(TENSION_CABLE)
    duration = HOLD_SECONDS + STEP_PERIOD * len(STEP_LEVELS)
    t = np.arange(int(round(duration / DT)) + 1, dtype=float) * DT
    home = twin.home_tensions
    base = hold_reference(robot, twin.q_home, home, q_home=twin.q_home, home_tensions=home)
    f = np.repeat(base.tension, len(t), 0)
    f[:, k] = _tension_levels(t)
    ref = CableReference(
        t, np.repeat(base.travel, len(t), 0), np.zeros_like(f), f, np.repeat(base.q, len(t), 0)
    )
    controller = ArmController(
        ref, twin.springs.stiffness, DT, tracking=[k], wn=TRACK_WN, zeta=TRACK_ZETA
    )

    def hook(cycle: int, now: float) -> None:
        twin.push = np.array([0.0, 0.0, _push(now + DT)])

    rec = _timed(numbers, run_loop(twin, controller, duration, hook))
    f_ref = _tension_levels(rec.t)
    err = rec.tension[:, k] - f_ref
    true_err = rec.true_tension[:, k] - f_ref
    push = np.array([_push(x) for x in rec.t])
    write_table(
        out / "twin_tension.csv",
        ["t", "f_ref", "f_meas", "f_true", "push_z"],
        np.column_stack([rec.t, f_ref, rec.tension[:, k], rec.true_tension[:, k], push]),
    )
    band = SEED["tension_band"]
    # hold: after the initial 5 -> 4 N transient, away from the pushes
    quiet = (rec.t > 0.5) & (rec.t < HOLD_SECONDS)
    for start, end, _ in PUSHES:
        quiet &= ~((rec.t >= start) & (rec.t < end + 0.4))
    hold_band = float(np.abs(err[quiet]).max())
    recovery = []
    for start, end, _ in PUSHES:
        after = (rec.t >= end) & (rec.t < end + 0.45)
        bad = np.flatnonzero(np.abs(err[after]) > band)
        recovery.append(float((bad[-1] + 1) * DT) if bad.size else 0.0)
    settle, step_band = [], 0.0
    per_level = int(round(STEP_PERIOD / DT))
    for j in range(1, len(STEP_LEVELS)):
        i0 = int(round(HOLD_SECONDS / DT)) + j * per_level
        window = err[i0 : i0 + per_level]
        bad = np.flatnonzero(np.abs(window) > band)
        settle.append(float((bad[-1] + 1) * DT) if bad.size else 0.0)
        steady = window[int(round(0.2 / DT)) :]
        if steady.size:
            step_band = max(step_band, float(np.abs(steady).max()))
    numbers["tension"] = {
        "cable": TENSION_CABLE,
        "hold_band_N": hold_band,
        "hold_band_true_N": float(np.abs(true_err[quiet]).max()),
        "recovery_s": recovery,
        "step_settle_s": settle,
        "step_band_N": step_band,
    }
    if plots:
        fig = new_figure(figsize=(11, 4))
        ax, ax2 = fig.subplots(1, 2)
        ax.plot(rec.t, rec.tension[:, k], lw=0.7, label="measured")
        ax.plot(rec.t, f_ref, "k--", lw=0.8, label="reference")
        ax.set(xlabel="t [s]", ylabel="tension [N]", title=f"twin: {TENSION_CABLE} hold and steps")
        ax.legend()
        ax2.plot(rec.t, err, lw=0.6)
        for sign in (1, -1):
            ax2.axhline(sign * band, color="k", ls=":", lw=0.8)
        ax2.set(xlabel="t [s]", ylabel="error [N]", title="error (seed band +-0.15 N)")
        fig.tight_layout()
        save_figure(fig, out / "twin_tension.png", dpi=90)
    return [
        f"tension: {TENSION_CABLE} tracks while 11 cables hold; hold at {HOLD:g} N within "
        f"+-{hold_band:.3f} N (seed +-0.15); back within 0.15 N {max(recovery):.3f} s after "
        f"a {abs(PUSHES[0][2]):g} N push (seed 0.25 s); steps: within 0.15 N after "
        f"{max(settle):.3f} s (seed 0.1 s), then +-{step_band:.3f} N"
    ]


# -- 3. static stiffness --------------------------------------------------------------


def _static_run(rho: float, tensions: FloatArray | None) -> tuple[FloatArray, Twin, Record]:
    twin = Twin("arm8", tensions=tensions)
    home = twin.home_tensions
    ref = hold_reference(twin.robot, twin.q_home, home, q_home=twin.q_home, home_tensions=home)
    before = twin.tool_position.copy()

    def hook(cycle: int, now: float) -> None:
        if cycle == int(round(0.5 / DT)):
            before[:] = twin.tool_position
            twin.set_tip_mass(TIP_MASS)

    rec = run_loop(twin, _controller(twin, ref, rho), 0.5 + STATIC_SETTLE, hook)
    return twin.tool_position - before, twin, rec


def _static(out: Path, plots: bool, numbers: dict[str, Any]) -> list[str]:
    robot = load_robot("arm8")
    q = robot.neutral()
    plan = stiffening(robot, q, loop_gain=LOOP_GAIN)
    normal, twin, rec_n = _static_run(0.0, None)
    stiff, _, rec_s = _static_run(plan.loop_gain, plan.tensions)
    _timed(numbers, rec_n), _timed(numbers, rec_s)
    wt = weight_test(robot, q, TIP_MASS, tensions=twin.home_tensions)
    agree = float(np.abs(normal - wt.displacement).max())
    g = robot.gravity
    rows: list[list[object]] = []
    for mode, d in (("normal", normal), ("stiffened", stiff)):
        rows.append([0.0, mode, 0.0, 0.0, 0.0, 0.0])
        rows.append([TIP_MASS, mode, *map(float, d), float(np.linalg.norm(d))])
    write_rows(
        out / "twin_static.csv", ["load_kg", "mode", "dx_m", "dy_m", "dz_m", "displacement_m"], rows
    )
    numbers["static"] = {
        "normal_m": float(np.linalg.norm(normal)),
        "stiffened_m": float(np.linalg.norm(stiff)),
        "ratio": float(np.linalg.norm(normal) / np.linalg.norm(stiff)),
        "weight_test_m": float(np.linalg.norm(wt.displacement)),
        "twin_vs_weight_test_m": agree,
        "pretension_N": plan.t_min,
        "loop_gain": plan.loop_gain,
        "k_z_model_normal_N_m": plan.k_z_normal,
        "k_z_model_stiffened_N_m": plan.k_z,
        "k_z_candidates": plan.candidates,
        "peak_tension_stiffened_N": float(rec_s.true_tension[-1].max()),
        "peak_tension_normal_N": float(rec_n.true_tension[-1].max()),
    }
    if plots:
        fig = new_figure(figsize=(6, 3.5))
        ax = fig.subplots()
        for rec, label in ((rec_n, "normal"), (rec_s, "stiffened")):
            ax.plot(rec.t, (rec.tip[:, 2] - rec.tip[0, 2]) * 1e3, label=label)
        ax.axhline(wt.displacement[2] * 1e3, color="k", ls=":", label="weight_test statics")
        ax.set(xlabel="t [s]", ylabel="tip z [mm]", title="twin: 100 g hung at t = 0.5 s")
        ax.legend()
        fig.tight_layout()
        save_figure(fig, out / "twin_static.png", dpi=90)
    return [
        f"static: 100 g on the straight arm: normal {np.linalg.norm(normal) * 1e3:.3f} mm "
        f"(weight_test {np.linalg.norm(wt.displacement) * 1e3:.3f} mm, differ {agree:.1e} m), "
        f"stiffened {np.linalg.norm(stiff) * 1e3:.3f} mm (ratio "
        f"{np.linalg.norm(normal) / np.linalg.norm(stiff):.2f}; model k_z {plan.k_z_normal:.0f}"
        f" -> {plan.k_z:.0f} N/m, mg/k_z = {TIP_MASS * g / plan.k_z_normal * 1e3:.3f} -> "
        f"{TIP_MASS * g / plan.k_z * 1e3:.3f} mm); seed 1.56 -> 0.46 mm",
        "stiffening, as the stiffness model chose it at q = 0: pretension "
        f"{plan.t_min:g} N of "
        + ", ".join(f"{p:g} N: {kz:.0f} N/m" for p, kz in plan.candidates)
        + f" (k_z with rho = {plan.loop_gain:g}: more pretension compresses the straight arm and "
        f"lowers k_z), loop gain rho = {plan.loop_gain:g} (k_z grows with rho; 0.5 keeps a gain "
        f"margin of 2). The load takes the same tension either way (statics: peak "
        f"{rec_n.true_tension[-1].max():.2f} N normal, {rec_s.true_tension[-1].max():.2f} N "
        "stiffened); stiffening winds the loaded cables in as they stretch, so the arm gives "
        "half as much",
    ]


# -- 4. dynamic stiffness and 5. the fault --------------------------------------------


def _dynamic_run(
    rho: float, hook: Callable[[Twin, int, float], None] | None = None
) -> tuple[Twin, Record, CableReference]:
    twin = Twin("arm8", tip_mass=TIP_MASS)
    ref, _ = _move_reference(twin)
    rec = run_loop(
        twin, _controller(twin, ref, rho), ref.duration,
        None if hook is None else (lambda c, t: hook(twin, c, t)),
    )  # fmt: skip
    return twin, rec, ref


def _dynamic(out: Path, plots: bool, numbers: dict[str, Any], unloaded: Record) -> list[str]:
    runs = {"normal": _dynamic_run(0.0), "stiffened": _dynamic_run(LOOP_GAIN)}
    moving = unloaded.t >= SETTLE
    rows, stats = [], {}
    for code, (mode, (twin, rec, _)) in enumerate(runs.items()):
        _timed(numbers, rec)
        n = min(len(rec.t), len(unloaded.t))
        err = np.linalg.norm(rec.tip[:n] - unloaded.tip[:n], axis=1)
        stats[mode] = {
            "final_error_m": float(err[-1]),
            "max_error_moving_m": float(err[moving[:n]].max()),
            "peak_tension_N": float(rec.true_tension.max()),
        }
        rows.append(np.column_stack([rec.t[:n], np.full(n, code), unloaded.tip[:n], rec.tip[:n]]))
    write_table(
        out / "twin_dynamic.csv",
        ["t", "mode", "ref_x", "ref_y", "ref_z", "tip_x", "tip_y", "tip_z"],
        np.vstack(rows),
    )
    numbers["dynamic"] = {"mode_codes": {"normal": 0, "stiffened": 1}, **stats}
    if plots:
        fig = new_figure(figsize=(11, 4))
        ax, ax2 = fig.subplots(1, 2)
        ax.plot(unloaded.tip[:, 0] * 1e3, unloaded.tip[:, 2] * 1e3, "k--", label="no load")
        for mode, (_, rec, _) in runs.items():
            ax.plot(rec.tip[:, 0] * 1e3, rec.tip[:, 2] * 1e3, label=f"100 g, {mode}")
            n = min(len(rec.t), len(unloaded.t))
            ax2.plot(rec.t[:n], np.linalg.norm(rec.tip[:n] - unloaded.tip[:n], axis=1) * 1e3,
                     label=mode)  # fmt: skip
        ax.set(xlabel="tip x [mm]", ylabel="tip z [mm]", title="twin: upward bending move")
        ax.legend()
        ax2.set(xlabel="t [s]", ylabel="|tip - no-load tip| [mm]", title="tip error with 100 g")
        ax2.legend()
        fig.tight_layout()
        save_figure(fig, out / "twin_dynamic.png", dpi=90)
        twin, rec, _ = runs["normal"]
        _animation(out / "twin_dynamic.html", twin, rec)
    n_, s_ = stats["normal"], stats["stiffened"]
    return [
        f"dynamic: bending move with 100 g, tip error at the end normal "
        f"{n_['final_error_m'] * 1e3:.3f} mm, stiffened {s_['final_error_m'] * 1e3:.3f} mm "
        f"(largest while moving {n_['max_error_moving_m'] * 1e3:.3f} / "
        f"{s_['max_error_moving_m'] * 1e3:.3f} mm); seed 13.75 -> 1.96 mm"
    ]


def _animation(path: Path, twin: Twin, rec: Record, frames: int = 150) -> None:
    from cablekit.viz.meshcat_scene import MeshcatViewer

    idx = np.linspace(0, len(rec.t) - 1, frames).astype(int)
    with MeshcatViewer(title="arm8 twin: bending move with 100 g (normal mode)") as viewer:
        viewer.animate(twin.robot, rec.t[idx], rec.q[idx], tensions=rec.true_tension[idx])
        viewer.save_html(path)


def _fault(out: Path, plots: bool, numbers: dict[str, Any]) -> list[str]:
    def hook(twin: Twin, cycle: int, now: float) -> None:
        if cycle == int(round(FAULT_AT / DT)):
            twin.silence(FAULT_CABLE)

    twin, rec, _ = _dynamic_run(LOOP_GAIN, hook)
    _timed(numbers, rec)
    result = rec.result
    zero = bool((twin.currents == 0.0).all())
    t_fault = twin.time
    p_fault = twin.tool_position.copy()
    theta_fault = twin.theta.copy()
    after_t, after_z = [], []
    for _ in range(int(round(SAG_SECONDS / 1e-3))):
        twin.step()  # no rig any more: the drives hold zero current
        after_t.append(twin.time)
        after_z.append(float(twin.tool_position[2]))
    moved = twin.tool_position - p_fault
    coast = float(np.abs((twin.theta - theta_fault) * twin.ratio).max())
    tip_speed = float(np.linalg.norm(twin.robot.frame_jacobian(twin.q, "tool")[:3] @ twin.v))
    write_table(
        out / "twin_fault.csv",
        ["t", "tip_z", "after_fault"],
        np.vstack([
            np.column_stack([rec.t, rec.tip[:, 2], np.zeros(len(rec.t))]),
            np.column_stack([after_t, after_z, np.ones(len(after_t))]),
        ]),
    )  # fmt: skip
    numbers["fault"] = {
        "status": result.status.value,
        "fault": result.fault,
        "cables": list(result.fault_cables),
        "zero_latency_s": result.zero_latency,
        "all_currents_zero": zero,
        "fault_time_s": t_fault,
        "tip_moved_after_fault_m": moved.tolist(),
        "coast_travel_m": coast,
        "tip_speed_at_end_m_s": tip_speed,
        "finite": bool(np.isfinite(after_z).all()),
    }
    if plots:
        fig = new_figure(figsize=(6, 3.5))
        ax = fig.subplots()
        ax.plot(rec.t, rec.tip[:, 2] * 1e3, label="closed loop")
        ax.plot(after_t, np.array(after_z) * 1e3, label="after the fault (0 A)")
        ax.axvline(FAULT_AT, color="k", ls=":", lw=0.8, label=f"{FAULT_CABLE}'s drive silenced")
        ax.set(xlabel="t [s]", ylabel="tip z [mm]", title="twin: drive fault mid-move (100 g)")
        ax.legend()
        fig.tight_layout()
        save_figure(fig, out / "twin_fault.png", dpi=90)
    latency = math.nan if result.zero_latency is None else result.zero_latency * 1e3
    return [
        f"fault: {FAULT_CABLE}'s drive silenced at t = {FAULT_AT:g} s: {result.status.value} "
        f"after {result.cycles} cycles ({result.fault}); zero current on all 12 drives "
        f"{'yes' if zero else 'NO'} ({latency:.3f} ms after detection). Unpowered, the rotors "
        f"coast {coast * 1e3:.3f} mm of cable and friction then holds the screws (at zero current "
        f"the cable load is below the Coulomb torque): the loaded arm swings on the held runs, "
        f"the tip {moved[2] * 1e3:+.3f} mm in z, {tip_speed * 1e3:.2g} mm/s after {SAG_SECONDS:g} s"
    ]


def _summary_table(numbers: dict[str, Any]) -> list[list[str]]:
    sp, te, st, dy = numbers["speed"], numbers["tension"], numbers["static"], numbers["dynamic"]
    acc = max(sp["band_accelerating_m_s"].values()) * 1e3
    cru = max(sp["band_cruising_m_s"].values()) * 1e3
    return [
        ["experiment", "seed", "cablekit twin", "why they differ"],
        ["speed error accelerating [mm/s]", "+-0.03", f"+-{acc:.4f}",
         "the twin's drive is the assumed M2006 model; no screw or disc friction ripple"],
        ["speed error cruising [mm/s]", "+-0.01", f"+-{cru:.4f}",
         "cable speeds are S-curves scaled by dl/ds, so 'cruise' still varies slowly"],
        ["tension hold band [N]", "+-0.15", f"+-{te['hold_band_N']:.3f}",
         "assumed sensor noise 0.02 N, resolution 0.01 N"],
        ["recovery after push [s]", "0.25", f"{max(te['recovery_s']):.3f}",
         f"push assumed: {abs(PUSHES[0][2]):g} N for 0.1 s on the tool, each way"],
        ["step to steady [s]", "0.1", f"{max(te['step_settle_s']):.3f}",
         f"integrating admittance wn = {TRACK_WN:g} rad/s; the arm rings at ~12 Hz after"],
        ["static sag, normal [mm]", "1.56", f"{st['normal_m'] * 1e3:.3f}",
         "arm8's EA and pretension are the spec's; the real arm's discs and joints add"],
        ["static sag, stiffened [mm]", "0.46", f"{st['stiffened_m'] * 1e3:.3f}",
         f"stiffening = loop gain {st['loop_gain']:g} (k -> k/(1-rho)); pretension "
         f"{st['pretension_N']:g} N (the model: more lowers k_z at the straight arm)"],
        ["dynamic error, normal [mm]", "13.75", f"{dy['normal']['final_error_m'] * 1e3:.3f}",
         "the seed's 'normal' includes an unknown compliant impedance and camera error"],
        ["dynamic error, stiffened [mm]", "1.96", f"{dy['stiffened']['final_error_m'] * 1e3:.3f}",
         "same stiffening; the seed raised tensions, here more pretension would lower k_z"],
    ]  # fmt: skip


def run(out: Path, plots: bool = True) -> str:
    """Run the study into ``out``; return its summary."""
    out = Path(out)
    start = time.perf_counter()
    numbers: dict[str, Any] = {}
    lines, unloaded = _speed(out, plots, numbers)
    lines += _tension(out, plots, numbers)
    lines += _static(out, plots, numbers)
    lines += _dynamic(out, plots, numbers, unloaded)
    lines += _fault(out, plots, numbers)
    table = _summary_table(numbers)
    write_rows(out / "twin_summary.csv", table[0], table[1:])
    width = [max(len(r[i]) for r in table) for i in range(3)]
    lines.append("")
    lines += ["  ".join(c.ljust(w) for c, w in zip(r[:3], width)) + "  " + r[3] for r in table]
    seconds = time.perf_counter() - start
    numbers["seconds"] = seconds
    sim, wall = np.sum(numbers["runs_sim_wall_s"], axis=0)
    numbers["real_time_factor"] = float(sim / wall)
    write_text(out / "twin_summary.json", json.dumps(numbers, indent=2, default=str) + "\n")
    lines.append(
        f"twin study in {seconds:.1f} s: {sim:.1f} s simulated in {wall:.1f} s of loop "
        f"({sim / wall:.2f}x real time, lockstep at {RATE:g} Hz)"
    )
    lines.append("files: twin_*.csv, twin_*.png, twin_dynamic.html, twin_summary.json")
    return "\n".join(lines)
