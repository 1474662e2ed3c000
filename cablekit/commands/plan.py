"""``cablekit plan``: S-curve moves to CSV files (and plots).

``plan scurve`` writes one rest-to-rest move (columns ``t,p,v,a,j``; SI units
of the distance: m, m/s, ...). ``plan arm`` plans a joint-space move of a
cable robot (default arm8) timed by its cables' limits and writes the joint,
cable and motor profiles (the seed's Figs. 8, 9 and 12).
"""

from __future__ import annotations

import argparse
import io
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from cablekit.commands import load_robot_arg
from cablekit.errors import CablekitError, TrajectoryError

if TYPE_CHECKING:
    import numpy as np
    from matplotlib.figure import Figure

    from cablekit.kinematics.cable_space import ArmMove
    from cablekit.kinematics.scurve import Trajectory

__all__ = ["arm_columns", "plot_formats", "register", "write_csv"]

METHODS = ("convolution", "polynomial")

#: ``ARM8_ACTUATION.max_output_rpm`` [rpm] of :mod:`cablekit.kinematics.cable_space`
#: for the help text, which must not import the kinematics (and Pinocchio); a
#: test checks the two agree.
_ARM8_MAX_OUTPUT_RPM = 416.0


def _write_file(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` (parent folders created); every write, flush and close checked."""
    out = Path(path)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        with out.open("wb") as handle:
            handle.write(data)
    except OSError as exc:
        raise CablekitError(f"cannot write {out}: {exc.strerror or exc}") from None
    return out


def write_csv(path: str | Path, columns: dict[str, np.ndarray]) -> Path:
    """Write equal-length columns to ``path`` (created with its parent folders).

    Raises:
        CablekitError: The file cannot be written completely (disk full, ...).
    """
    import numpy as np

    from cablekit.io import format_rows

    data = np.column_stack([np.asarray(c, dtype=float) for c in columns.values()])
    text = ",".join(columns) + "\n" + format_rows(data)
    return _write_file(path, text.encode("ascii"))


def plot_formats() -> list[str]:
    """File extensions (without the dot) that ``--plot`` can write: matplotlib's formats."""
    from matplotlib.backend_bases import FigureCanvasBase

    return sorted(FigureCanvasBase.get_supported_filetypes())


def _check_plot_path(path: str | None) -> None:
    """Refuse a ``--plot`` path whose extension matplotlib cannot write, before any work."""
    if path is None:
        return
    suffix = Path(path).suffix.lower()
    formats = plot_formats()
    if suffix.lstrip(".") not in formats or not Path(path).stem:
        raise CablekitError(
            f"--plot {path!r}: unknown image format {suffix or '(no extension)'!r}; "
            f"valid extensions: {', '.join('.' + f for f in formats)}"
        )


def _limits_line(tr: Trajectory, v: float, a: float, j: float) -> str:
    import numpy as np

    peaks = [float(np.abs(x).max()) for x in (tr.v, tr.a, tr.j)]
    return (
        f"  peaks: |v| {peaks[0]:.6g} (limit {v:g}), |a| {peaks[1]:.6g} (limit {a:g}), "
        f"|j| {peaks[2]:.6g} (limit {j:g})"
    )


def _run_scurve(args: argparse.Namespace) -> int:
    from cablekit import validate
    from cablekit.kinematics.polynomial import polynomial_s_curve
    from cablekit.kinematics.scurve import plan_s_curve, s_curve

    _check_plot_path(args.plot)
    # argparse hands a list to a float option given "--" as its value
    for name in ("distance", "vmax", "amax", "jmax", "dt", "amax_dec", "jmax_dec"):
        value = getattr(args, name)
        if value is not None:
            setattr(args, name, validate.finite(f"--{name.replace('_', '-')}", value))
    limits = (args.distance, args.vmax, args.amax, args.jmax, args.dt, args.amax_dec, args.jmax_dec)
    planner = s_curve if args.method == "convolution" else polynomial_s_curve
    tr = planner(*limits)
    write_csv(args.csv, {"t": tr.t, "p": tr.p, "v": tr.v, "a": tr.a, "j": tr.j})
    lines = [
        f"{args.method} S-curve: distance {args.distance:g}, {tr.t.size} samples at dt "
        f"{args.dt:g} s, duration {tr.duration:.6g} s",
        _limits_line(tr, args.vmax, args.amax, args.jmax),
    ]
    if args.method == "convolution":
        plan = plan_s_curve(*limits)
        lines.append(
            f"  filters [samples]: K={plan.decel_start}, accel (m2, m3)={plan.acc_lengths}, "
            f"decel (m2, m3)={plan.dec_lengths}; continuous optimum "
            f"{plan.optimal_duration:.6g} s"
        )
    lines.append(f"  wrote {args.csv}")
    if args.plot:
        _plot_scurve(tr, args.plot, args.method)
        lines.append(f"  wrote {args.plot}")
    print("\n".join(lines))
    return 0


def _plot_scurve(tr: Trajectory, path: str, method: str) -> None:
    from cablekit.io import new_figure

    fig = new_figure(figsize=(7, 8))
    axes = fig.subplots(4, 1, sharex=True)
    for ax, y, label in zip(axes, tr[1:5], ("p", "v", "a", "j")):
        ax.plot(tr.t, y)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0].set_title(f"{method} S-curve")
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    _save(fig, path)


def _save(fig: Figure, path: str) -> None:
    image = io.BytesIO()
    fig.savefig(image, format=Path(path).suffix.lstrip(".").lower(), dpi=110)
    _write_file(path, image.getvalue())


def _configuration(text: str | None, nq: int, name: str, degrees: bool) -> np.ndarray:
    import numpy as np

    if text is None:
        return np.zeros(nq)
    try:
        values = [float(x) for x in text.replace(" ", "").split(",") if x]
    except ValueError:
        raise TrajectoryError(
            name, text, f"{nq} comma-separated numbers ({'deg' if degrees else 'rad'})"
        ) from None
    if len(values) != nq:
        raise TrajectoryError(
            name,
            text,
            f"{nq} comma-separated numbers ({'deg' if degrees else 'rad'}), got {len(values)}",
        )
    q = np.array(values)
    return np.deg2rad(q) if degrees else q


def arm_columns(
    move: ArmMove, joint_names: Sequence[str], cable_names: Sequence[str]
) -> dict[str, np.ndarray]:
    """CSV columns of an arm move.

    ``t``, the joints [rad], then per cable ``l_`` (length) and ``dl_``
    (displacement) [m], ``v_`` [m/s], ``theta_`` (output-shaft angle) [rad]
    and ``rpm_`` (output-shaft speed).
    """
    cols: dict[str, np.ndarray] = {"t": move.joints.t}
    for i, name in enumerate(joint_names):
        cols[name] = move.joints.p[:, i]
    c = move.cables
    for prefix, data in (
        ("l", c.lengths),
        ("dl", c.displacement),
        ("v", c.velocity),
        ("theta", c.motor_angle),
        ("rpm", c.motor_rpm),
    ):
        for i, name in enumerate(cable_names):
            cols[f"{prefix}_{name}"] = data[:, i]
    return cols


def _run_arm(args: argparse.Namespace) -> int:
    import numpy as np

    from cablekit.kinematics.cable_space import ARM8_ACTUATION, plan_arm_move

    _check_plot_path(args.plot)
    robot = load_robot_arg(args.robot)
    if not robot.num_cables:
        raise TrajectoryError("robot", args.robot, "a robot with cables (e.g. arm8)")
    q0 = _configuration(args.from_, robot.nq, "--from", args.degrees)
    q1 = _configuration(args.to, robot.nq, "--to", args.degrees)
    move = plan_arm_move(
        robot, q0, q1, args.vmax, args.amax, args.jmax, args.dt, args.amax_dec, args.jmax_dec
    )
    write_csv(args.csv, arm_columns(move, robot.joint_names, robot.cable_names))
    m = move.motors
    peak_v, peak_a, peak_j = move.cable_peaks
    lines = [
        f"{robot.name}: {robot.nq} joints -> {robot.num_cables} cables, {move.joints.t.size} "
        f"samples at dt {args.dt:g} s, duration {move.joints.duration:.6g} s",
        f"  cable peaks: |v| {peak_v * 1e3:.4g} mm/s (limit {args.vmax * 1e3:g}), "
        f"|a| {peak_a * 1e3:.4g} mm/s^2 (limit {args.amax * 1e3:g}), "
        f"|j| {peak_j * 1e3:.4g} mm/s^3 (limit {args.jmax * 1e3:g})",
        f"  limiting cable: {move.limiting_cable}; largest displacement "
        f"{np.abs(move.cables.displacement[-1]).max() * 1e3:.4g} mm",
        f"  motors (lead {ARM8_ACTUATION.lead * 1e3:g} mm, {ARM8_ACTUATION.gear_ratio:g}:1): "
        f"peak {m.peak_rpm.max():.4g} rpm at the output on {m.limiting_cable}, limit "
        f"{m.rpm_limit:g} rpm -> " + ("within limits" if m.within_limits else "EXCEEDS the limit"),
        f"  wrote {args.csv}",
    ]
    if args.plot:
        _plot_arm(move, robot.cable_names, args.plot)
        lines.append(f"  wrote {args.plot}")
    print("\n".join(lines))
    return 0 if m.within_limits else 1


def _plot_arm(move: ArmMove, names: Sequence[str], path: str) -> None:
    from cablekit.io import new_figure

    c = move.cables
    fig = new_figure(figsize=(8, 9))
    axes = fig.subplots(3, 1, sharex=True)
    for i, name in enumerate(names):
        axes[0].plot(c.t, c.displacement[:, i] * 1e3, label=name)
        axes[1].plot(c.t, c.velocity[:, i] * 1e3)
        axes[2].plot(c.t, c.motor_rpm[:, i])
    axes[2].axhline(move.motors.rpm_limit, color="k", ls="--", lw=0.8)
    axes[2].axhline(-move.motors.rpm_limit, color="k", ls="--", lw=0.8)
    for ax, label in zip(axes, ("displacement [mm]", "velocity [mm/s]", "output speed [rpm]")):
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0].legend(ncol=6, fontsize=7)
    axes[0].set_title(f"cable profiles (limiting cable {move.limiting_cable})")
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    _save(fig, path)


def _limit_options(
    parser: argparse.ArgumentParser, v: float | None, a: float | None, j: float | None
) -> None:
    def opt(flag: str, default: float | None, text: str) -> None:
        if default is None:
            parser.add_argument(flag, type=float, required=True, help=text)
        else:
            parser.add_argument(
                flag, type=float, default=default, help=f"{text} (default {default:g})"
            )

    opt("--vmax", v, "velocity limit [u/s]")
    opt("--amax", a, "acceleration limit [u/s^2]")
    opt("--jmax", j, "jerk limit [u/s^3]")
    parser.add_argument("--amax-dec", type=float, default=None, help="deceleration limit")
    parser.add_argument("--jmax-dec", type=float, default=None, help="jerk limit when decelerating")
    parser.add_argument("--dt", type=float, default=1e-3, help="sample period [s] (default 1e-3)")
    parser.add_argument("--csv", required=True, help="output CSV file")
    parser.add_argument(
        "--plot", default=None, help="also write a plot (.png, .pdf, .svg, ...: by extension)"
    )


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``plan`` to the command line."""
    parser = subparsers.add_parser(
        "plan",
        help="plan jerk-limited S-curve moves (one axis, or an arm's joints -> cables)",
        description="Convolution (FIR) S-curve planning, as in section (4) of the arm "
        "design manual.",
    )
    sub = parser.add_subparsers(dest="what", required=True, metavar="WHAT")
    sc = sub.add_parser(
        "scurve",
        help="one rest-to-rest move -> CSV t,p,v,a,j",
        description="Time-optimal jerk-limited rest-to-rest move; CSV columns t,p,v,a,j.",
    )
    sc.add_argument("--distance", type=float, required=True, help="signed distance [u]")
    _limit_options(sc, None, None, None)
    sc.add_argument("--method", choices=METHODS, default="convolution", help="planner")
    sc.set_defaults(run=_run_scurve)
    arm = sub.add_parser(
        "arm",
        help="joint-space move of a cable robot -> cable lengths, speeds, motor angles/rpm",
        description="Plan q0 -> q1 along a joint-space line timed by the cable limits "
        "(m, m/s, ...); write t, the joints [rad] and per cable l_, dl_ [m], v_ [m/s], "
        "theta_ [rad] and rpm_ (lead-screw shaft). Exit code 1 if a motor's rated speed "
        f"({_ARM8_MAX_OUTPUT_RPM:g} rpm at the output) is exceeded.",
    )
    arm.add_argument("--robot", default="arm8", help="robot name or spec path (default arm8)")
    arm.add_argument("--from", dest="from_", default=None, help="q0, comma-separated (default 0)")
    arm.add_argument("--to", required=True, help="q1, comma-separated")
    arm.add_argument("--degrees", action="store_true", help="--from/--to are in degrees")
    _limit_options(arm, 4e-3, 1e-2, 1e-1)
    arm.set_defaults(run=_run_arm)
