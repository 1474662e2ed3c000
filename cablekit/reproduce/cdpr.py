"""Study ``cdpr``: the large-span CDPR of Yan & Shang 2015 with straight and catenary cables.

Runs the paper's circle at z = 150 m (:func:`seed_trajectory`) on cdpr6 with both cable
models and writes ``cdpr_circle.csv`` (columns ``t, x, y, z, roll, pitch, yaw``, then per cable
the tensions and lengths: ``T1..T6, L1..L6`` straight; ``Tc1..Tc6``, ``TcA1..TcA6``,
``H1..H6``, ``Lc1..Lc6`` catenary: platform end, anchor end, horizontal, arc),
``cdpr_summary.json`` and the plots that correspond to the paper's figures.
It also runs the redundant case, cogiro8 (8 cables, 100...5000 N) on a
horizontal circle of radius 2 m at z = 2 m with period 10 s and identity
orientation, with both cable models, into ``cogiro_circle.csv``. CoGiRo's
cables are taken as ~4 mm Dyneema-class synthetic rope: unit weight
0.1 N/m and EA = 1e5 N (robots/params.py), so the catenary effect there is
small; that contrast with cdpr6 (3.7 N/m over ~250 m spans) is the point.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from cablekit.arrays import FloatArray
from cablekit.control.inverse_dynamics import InverseDynamicsResult, inverse_dynamics
from cablekit.io import new_figure, save_figure, write_table, write_text
from cablekit.kinematics.cables import Catenary
from cablekit.robots import load_robot

DESCRIPTION = "Yan & Shang 2015: cdpr6 inverse dynamics, straight vs catenary cables (+ cogiro8)"


#: Time step of the seed trajectory [s].
SEED_STEP = 0.1
#: Time step of the cogiro8 circle [s].
COGIRO_STEP = 0.01

PAPER_CLAIMS = {
    "tensions": "cables 2, 4, 6 above 10 000 N; cables 1, 3, 5 below 5 000 N (Fig. 13-15)",
    "catenary_effect": "the catenary model changes the end tensions a lot compared with the "
    "straight-line model (Fig. 12 vs Fig. 14)",
    "lengths": "the lengths of cables 1, 3, 5 change clearly between the models, those of "
    "2, 4, 6 hardly (Fig. 11 vs Fig. 15), because 2, 4, 6 carry more tension",
}


def seed_trajectory(step: float = SEED_STEP) -> tuple[FloatArray, ...]:
    """The circle of Yan & Shang 2015: t, q, v, a with q = [x, y, z, yaw, pitch, roll].

    x = 20 + 3 sin(0.1 t), y = 20 + 3 cos(0.1 t), z = 150 m, roll = -pi,
    pitch = yaw = 0, t in [0, 20 pi] s; v and a are the exact derivatives.
    """
    t: FloatArray = np.arange(0.0, 20.0 * np.pi + 1e-9, step, dtype=float)
    n = len(t)
    q, v, a = np.zeros((n, 6)), np.zeros((n, 6)), np.zeros((n, 6))
    q[:, 0] = 20.0 + 3.0 * np.sin(0.1 * t)
    q[:, 1] = 20.0 + 3.0 * np.cos(0.1 * t)
    q[:, 2] = 150.0
    q[:, 5] = -np.pi
    v[:, 0] = 0.3 * np.cos(0.1 * t)
    v[:, 1] = -0.3 * np.sin(0.1 * t)
    a[:, 0] = -0.03 * np.sin(0.1 * t)
    a[:, 1] = -0.03 * np.cos(0.1 * t)
    return t, q, v, a


def cogiro_trajectory(step: float = COGIRO_STEP) -> tuple[FloatArray, ...]:
    """cogiro8's circle: radius 2 m at z = 2 m, period 10 s, identity orientation."""
    t: FloatArray = np.arange(0.0, 10.0 + 1e-9, step, dtype=float)
    om = 2.0 * np.pi / 10.0
    n = len(t)
    q, v, a = np.zeros((n, 6)), np.zeros((n, 6)), np.zeros((n, 6))
    q[:, 0], q[:, 1], q[:, 2] = 2.0 * np.cos(om * t), 2.0 * np.sin(om * t), 2.0
    v[:, 0], v[:, 1] = -2.0 * om * np.sin(om * t), 2.0 * om * np.cos(om * t)
    a[:, 0], a[:, 1] = -2.0 * om**2 * np.cos(om * t), -2.0 * om**2 * np.sin(om * t)
    return t, q, v, a


def _columns(m: int) -> list[str]:
    cols = ["t", "x", "y", "z", "roll", "pitch", "yaw"]
    for prefix in ("T", "L", "Tc", "TcA", "H", "Lc"):
        cols += [f"{prefix}{i + 1}" for i in range(m)]
    return cols


def _write_csv(
    path: Path,
    t: FloatArray,
    q: FloatArray,
    st: InverseDynamicsResult,
    cat: InverseDynamicsResult,
) -> None:
    m = st.tensions.shape[1]
    pose = np.column_stack([t, q[:, 0], q[:, 1], q[:, 2], q[:, 5], q[:, 4], q[:, 3]])
    table = np.column_stack(
        [
            pose,
            st.tensions,
            st.lengths,
            cat.tensions,
            cat.anchor_tensions,
            cat.horizontal,
            cat.lengths,
        ]
    )
    write_table(path, _columns(m), table)


def _per_cable(values: FloatArray) -> list[float]:
    return [round(float(x), 6) for x in values]


def _model_summary(sol: InverseDynamicsResult) -> dict[str, Any]:
    return {
        "feasible_samples": int(sol.feasible.sum()),
        "samples": len(sol.feasible),
        "max_relative_residual": float(np.nanmax(sol.residual)),
        "tension_min_N": _per_cable(np.nanmin(sol.tensions, axis=0)),
        "tension_max_N": _per_cable(np.nanmax(sol.tensions, axis=0)),
        "anchor_tension_max_N": _per_cable(np.nanmax(sol.anchor_tensions, axis=0)),
        "length_change_m": _per_cable(np.ptp(sol.lengths, axis=0)),
        "max_iterations": int(sol.iterations.max()),
    }


def _summarise(
    st: InverseDynamicsResult, cat: InverseDynamicsResult
) -> tuple[dict[str, Any], list[str]]:
    rel_change = np.nanmax(np.abs(cat.tensions - st.tensions), axis=0) / np.nanmax(
        st.tensions, axis=0
    )
    sag = np.nanmax(cat.lengths - st.lengths, axis=0)
    range_change = np.ptp(cat.lengths, axis=0) - np.ptp(st.lengths, axis=0)
    odd, even = [0, 2, 4], [1, 3, 5]
    found = {
        "tensions": (
            f"straight: cables 2, 4, 6 in {st.tensions[:, even].min():.0f}..."
            f"{st.tensions[:, even].max():.0f} N, cables 1, 3, 5 in "
            f"{st.tensions[:, odd].min():.0f}...{st.tensions[:, odd].max():.0f} N; catenary: "
            f"2, 4, 6 in {cat.tensions[:, even].min():.0f}...{cat.tensions[:, even].max():.0f} N, "
            f"1, 3, 5 in {cat.tensions[:, odd].min():.0f}...{cat.tensions[:, odd].max():.0f} N"
            + (
                ""
                if np.nanmax(cat.tensions[:, odd]) < 5e3
                else f" (cable {odd[int(np.argmax(np.nanmax(cat.tensions[:, odd], axis=0)))] + 1} "
                "exceeds the paper's 5 000 N)"
            )
        ),
        "catenary_effect": (
            "largest tension change catenary vs straight, relative to the straight maximum: "
            + ", ".join(f"c{i + 1} {100 * x:.1f} %" for i, x in enumerate(rel_change))
        ),
        "lengths": (
            "largest arc length - chord (catenary vs straight length): "
            + ", ".join(f"c{i + 1} {x:.3f} m" for i, x in enumerate(sag))
            + f"; cables 1, 3, 5 on average {sag[odd].mean() / sag[even].mean():.0f}x "
            "cables 2, 4, 6; change of the length's range over the circle "
            + ", ".join(f"c{i + 1} {x:+.3f} m" for i, x in enumerate(range_change))
        ),
    }
    data = {
        "robot": "cdpr6",
        "straight": _model_summary(st),
        "catenary": _model_summary(cat),
        "catenary_vs_straight_relative_tension_change": _per_cable(rel_change),
        "catenary_sag_length_m": _per_cable(sag),
        "length_range_change_m": _per_cable(range_change),
        "paper_reports": PAPER_CLAIMS,
        "cablekit_finds": found,
    }
    lines = [
        f"cdpr6, seed circle: {len(st.feasible)} poses, straight feasible "
        f"{int(st.feasible.sum())}, catenary feasible {int(cat.feasible.sum())}; "
        f"residual straight {np.nanmax(st.residual):.1e}, catenary {np.nanmax(cat.residual):.1e} "
        f"(relative, <= {cat.iterations.max()} Newton iterations)",
        "cable   T min..max [N] straight   Tc min..max [N] catenary   TcA max [N]   dL [m]   "
        "dLc [m]   Lc-L [m]",
    ]
    for i in range(st.tensions.shape[1]):
        lines.append(
            f"c{i + 1:<5} {st.tensions[:, i].min():9.0f} {st.tensions[:, i].max():9.0f}"
            f"       {cat.tensions[:, i].min():9.0f} {cat.tensions[:, i].max():9.0f}"
            f"       {cat.anchor_tensions[:, i].max():9.0f}   {np.ptp(st.lengths[:, i]):6.3f}"
            f"   {np.ptp(cat.lengths[:, i]):6.3f}   {sag[i]:6.3f}"
        )
    for key in PAPER_CLAIMS:
        lines.append(f"paper:    {PAPER_CLAIMS[key]}")
        lines.append(f"cablekit: {found[key]}")
    return data, lines


def _plots(
    out: Path,
    t: FloatArray,
    q: FloatArray,
    st: InverseDynamicsResult,
    cat: InverseDynamicsResult,
    shape: FloatArray,
    chords: FloatArray,
) -> list[str]:
    written = []
    labels = [f"cable {i + 1}" for i in range(st.tensions.shape[1])]

    def save(fig: Any, name: str) -> None:
        fig.tight_layout()
        save_figure(fig, out / name, dpi=90)
        written.append(name)

    fig = new_figure(figsize=(10, 4))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    ax.plot(q[:, 0], q[:, 1], q[:, 2])
    ax.set(xlabel="x [m]", ylabel="y [m]", zlabel="z [m]", title="platform trajectory (Fig. 7)")
    ax2 = fig.add_subplot(1, 2, 2)
    ax2.plot(t, q[:, 0], label="x")
    ax2.plot(t, q[:, 1], label="y")
    ax2.set(xlabel="t [s]", ylabel="[m]", title="x and y (Fig. 8)")
    ax2.legend()
    save(fig, "cdpr_trajectory.png")

    fig = new_figure(figsize=(10, 4))
    ax, ax2 = fig.subplots(1, 2)
    for k, name in enumerate("xy"):
        ax.plot(t, st.wrench[:, k], label=f"F{name}")
    ax.set(xlabel="t [s]", ylabel="[N]", title="cable force on the platform, x and y (Fig. 9)")
    ax.legend()
    ax2.plot(t, st.wrench[:, 2], label="Fz")
    ax2.set(xlabel="t [s]", ylabel="[N]", title="cable force on the platform, z (Fig. 10)")
    save(fig, "cdpr_platform_forces.png")

    for sol, tag, title in (
        (st, "straight", "straight-line model (Fig. 11-12)"),
        (cat, "catenary", "catenary model (Fig. 14-15)"),
    ):
        fig = new_figure(figsize=(10, 4))
        ax, ax2 = fig.subplots(1, 2)
        ax.plot(t, sol.tensions)
        ax.set(xlabel="t [s]", ylabel="tension at the platform [N]", title=f"tensions, {title}")
        ax.legend(labels, fontsize=7)
        ax2.plot(t, sol.lengths - sol.lengths[0])
        ax2.set(xlabel="t [s]", ylabel="length - length(0) [m]", title=f"lengths, {title}")
        save(fig, f"cdpr_{tag}.png")

    fig = new_figure(figsize=(10, 4))
    ax, ax2 = fig.subplots(1, 2)
    ax.plot(t, cat.tensions - st.tensions)
    ax.set(xlabel="t [s]", ylabel="Tc - T [N]", title="tension: catenary - straight")
    ax.legend(labels, fontsize=7)
    ax2.plot(t, cat.lengths - st.lengths)
    ax2.set(xlabel="t [s]", ylabel="Lc - L [m]", title="length: catenary arc - chord")
    save(fig, "cdpr_difference.png")

    fig = new_figure(figsize=(10, 4))
    ax, ax2 = fig.subplots(1, 2)
    for i in range(shape.shape[0]):
        horiz = np.linalg.norm(shape[i, :, :2] - shape[i, -1, :2], axis=1)
        sag = shape[i, :, 2] - np.interp(horiz, [0, horiz[0]], [shape[i, -1, 2], shape[i, 0, 2]])
        ax.plot(horiz, shape[i, :, 2], label=labels[i])
        ax2.plot(horiz, sag, label=labels[i])
    ax.plot(chords[:, :, 0].T, chords[:, :, 1].T, "k:", lw=0.8)
    ax.set(
        xlabel="horizontal distance from the platform [m]",
        ylabel="z [m]",
        title="cable shapes at t = 0 (dotted: chords)",
    )
    ax.legend(fontsize=7)
    ax2.set(
        xlabel="horizontal distance from the platform [m]",
        ylabel="sag below chord [m]",
        title="catenary sag at t = 0",
    )
    save(fig, "cdpr_shapes.png")
    return written


def _cogiro(out: Path, plots: bool) -> list[str]:
    robot = load_robot("cogiro8")
    t, q, v, a = cogiro_trajectory()
    st = inverse_dynamics(robot, q, v, a, "straight")
    cat = inverse_dynamics(robot, q, v, a, "catenary")
    _write_csv(out / "cogiro_circle.csv", t, q, st, cat)
    lo, hi = robot.tension_bounds
    lines = [
        f"cogiro8, circle r = 2 m at z = 2 m, 10 s: {len(t)} poses; bounds {lo[0]:.0f}..."
        f"{hi[0]:.0f} N; cables w = {robot.cables[0].unit_weight} N/m, EA = "
        f"{robot.cables[0].ea:.0e} N",
        f"  straight: feasible {int(st.feasible.sum())}/{len(t)}, T {st.tensions.min():.1f}..."
        f"{st.tensions.max():.1f} N, residual {st.residual.max():.1e}",
        f"  catenary: feasible {int(cat.feasible.sum())}/{len(t)}, T {np.nanmin(cat.tensions):.1f}"
        f"...{np.nanmax(cat.tensions):.1f} N, residual {np.nanmax(cat.residual):.1e}, "
        f"max |Tc - T| {np.nanmax(np.abs(cat.tensions - st.tensions)):.2f} N, stretch "
        f"L - L0 up to {np.nanmax(cat.lengths - cat.unstretched) * 1e3:.1f} mm",
    ]
    if plots:
        fig = new_figure(figsize=(10, 4))
        ax, ax2 = fig.subplots(1, 2)
        ax.plot(t, st.tensions)
        ax.axhline(lo[0], color="k", ls=":")
        ax.set(xlabel="t [s]", ylabel="[N]", title="cogiro8 tensions, straight (min-norm)")
        ax.legend([f"cable {i + 1}" for i in range(8)], fontsize=7, ncol=2)
        ax2.plot(t, cat.tensions - st.tensions)
        ax2.set(xlabel="t [s]", ylabel="Tc - T [N]", title="cogiro8: catenary - straight")
        fig.tight_layout()
        save_figure(fig, out / "cogiro_circle.png", dpi=90)
    return lines


def run(out: Path, plots: bool = True) -> str:
    """Run the study into ``out``; return the summary (paper vs cablekit)."""
    out = Path(out)
    robot = load_robot("cdpr6")
    t, q, v, a = seed_trajectory()
    st = inverse_dynamics(robot, q, v, a, "straight")
    cat = inverse_dynamics(robot, q, v, a, "catenary")
    _write_csv(out / "cdpr_circle.csv", t, q, st, cat)
    data, lines = _summarise(st, cat)
    cogiro_lines = _cogiro(out, plots)
    data["cogiro8"] = cogiro_lines
    write_text(out / "cdpr_summary.json", json.dumps(data, indent=2) + "\n")
    if plots:
        model = Catenary.from_cables(robot.cables)
        ends = robot.route_points(q[0])
        A = np.array([p[0] for p in ends])
        B = np.array([p[-1] for p in ends])
        shape = model.shape(A, B, cat.parameters[0], num=200)
        horiz = np.linalg.norm(A[:, :2] - B[:, :2], axis=1)
        chords = np.stack(
            [np.stack([np.zeros(6), horiz], 1), np.stack([B[:, 2], A[:, 2]], 1)], axis=2
        )
        names = _plots(out, t, q, st, cat, shape, chords)
        lines.append("plots: " + ", ".join(names + ["cogiro_circle.png"]))
    lines.append("files: cdpr_circle.csv, cdpr_summary.json, cogiro_circle.csv")
    return "\n".join(lines + cogiro_lines)
