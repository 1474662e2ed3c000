"""Study ``arm``: the arm design manual's variable-stiffness planning and stiffness tests on arm8.

Writes into ``out``:

- ``arm_stiffness_map.csv`` (columns ``N, cx, cy, cz, q1..q8, ee_err,
  elbow_dist, k_z, trace_Kt, t1..t12``): for each of the 24 control points,
  the IK solution (placo), its tool error
  ``ee_err = max(position error [m], orientation error [rad])``, the elbow
  distance, ``k_z``, ``trace_Kt`` and the tensions used (seed mode, 20 N);
- ``arm_cable_space.csv``: the 12 cable displacements and speeds and the
  motor angles and speeds (1 mm lead, 36:1) for the move q = 0 -> the best
  configuration (seed Fig. 8-9, eqs. 31-32);
- ``arm_weight_test.csv``: the hanging-weight test (seed section 8 (2));
- ``arm_stiffness_max.csv``: the direct null-space maximisation;
- plots (unless ``plots`` is False): stiffness against N, the control-point
  stiffness map on the control circle's plane, the 24 configurations coloured
  by stiffness, the weight test, and the cable-space move.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cablekit.control.statics import WeightTest, weight_test
from cablekit.control.stiffness import balancing_tensions
from cablekit.control.stiffness_planning import (
    PLANNING_TARGET,
    StiffnessMap,
    StiffnessMaximum,
    maximize_stiffness,
    stiffness_map,
)
from cablekit.io import new_figure, save_figure, write_rows, write_table
from cablekit.kinematics.cable_space import ArmMove, plan_arm_move
from cablekit.robots import CableRobot, load_robot

DESCRIPTION = (
    "arm design manual: arm8 IK (placo), stiffness map over 24 control points, weight test"
)

#: What the seed reports (section 8 (1)-(2)).
SEED_MAX, SEED_MAX_N = 7795.0, 20  # [N/m], [-]
SEED_MIN, SEED_MIN_N = 3441.0, 9
SEED_RATIO = 2.265
SEED_KZ_ANALYTIC, SEED_KZ_MEASURED = 563.9, 526.3  # [N/m]
SEED_SAG_BEFORE, SEED_SAG_AFTER = 1.56e-3, 0.46e-3  # [m], 100 g
#: The seed's hanging mass [kg] and a small one for the linear check.
MASS, SMALL_MASS = 0.1, 0.01
#: Pretension of the "stiffened" horizontal arm [N].
HIGH_PRETENSION = 100.0
#: Gradient steps of the null-space maximisation (keeps the study under 2 s).
MAX_STEPS = 30
#: Sample period of the cable-space move [s].
MOVE_DT = 5e-3


def _write_map(path: Path, smap: StiffnessMap) -> None:
    header = ["N", "cx", "cy", "cz", *[f"q{i}" for i in range(1, 9)]]
    header += ["ee_err", "elbow_dist", "k_z", "trace_Kt", *[f"t{i}" for i in range(1, 13)]]
    rows = []
    for n, (p, ik, s) in enumerate(zip(smap.points, smap.ik, smap.stiffness), start=1):
        ee = max(ik.position_error, ik.orientation_error)
        rows.append(
            [n, *p.tolist(), *ik.q.tolist(), ee, ik.elbow_distance, s.k_z, s.trace_Kt]
            + s.tensions.tolist()
        )
    write_rows(path, header, rows)


def _write_move(path: Path, move: ArmMove) -> None:
    c = move.cables
    m = c.displacement.shape[1]
    header = ["t", *[f"dl{i}" for i in range(1, m + 1)], *[f"vl{i}" for i in range(1, m + 1)]]
    header += [f"motor_angle{i}" for i in range(1, m + 1)]
    header += [f"motor_rpm{i}" for i in range(1, m + 1)]
    data = np.column_stack([c.t, c.displacement, c.velocity, c.motor_angle, c.motor_rpm])
    write_table(path, header, data)


def max_pretension(robot: CableRobot, q: np.ndarray, upper: float = 20.0) -> float:
    """Largest minimum tension [N] (<= ``upper``) at which tensions balance gravity at q."""
    lo, hi = float(robot.tension_bounds[0].max()), float(upper)
    if balancing_tensions(robot, q, t_min=hi).feasible[0]:
        return hi
    for _ in range(10):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if balancing_tensions(robot, q, t_min=mid).feasible[0] else (lo, mid)
    return lo


def _weight_tests(
    robot: CableRobot, q_best: np.ndarray, q_max: np.ndarray
) -> list[tuple[str, float, WeightTest]]:
    zero = np.zeros(robot.nq)
    # Bent this far, no tensions >= 20 N (and <= 800 N) balance gravity: use the
    # largest minimum tension that does.
    t_best, t_max = max_pretension(robot, q_best), max_pretension(robot, q_max)
    cases = [
        ("horizontal", zero, SMALL_MASS, 20.0),
        ("horizontal", zero, MASS, 20.0),
        ("horizontal", zero, MASS, HIGH_PRETENSION),
        ("best map sample", q_best, SMALL_MASS, t_best),
        ("best map sample", q_best, MASS, t_best),
        ("null-space maximum", q_max, SMALL_MASS, t_max),
        ("null-space maximum", q_max, MASS, t_max),
    ]
    return [
        (name, t_min, weight_test(robot, q, mass, t_min=t_min)) for name, q, mass, t_min in cases
    ]


def _write_weight(path: Path, tests: list[tuple[str, float, WeightTest]]) -> None:
    rows = [
        [
            name,
            w.mass,
            t_min,
            w.sag,
            w.k_measured,
            w.k_z,
            w.k_measured / w.k_z - 1.0,
            w.converged,
            " ".join(w.slack),
        ]
        for name, t_min, w in tests
    ]
    header = ["case", "mass", "t_min", "sag", "k_measured", "k_z", "rel_diff", "converged"]
    header.append("slack")
    write_rows(path, header, rows)


def _write_max(path: Path, smap: StiffnessMap, mx: StiffnessMaximum) -> None:
    best = smap.stiffness[smap.best]
    rows = [
        ["best sample", *smap.ik[smap.best].q.tolist(), best.k_z, best.trace_Kt],
        ["null-space maximum", *mx.q.tolist(), mx.stiffness.k_z, mx.stiffness.trace_Kt],
    ]
    write_rows(path, ["case", *[f"q{i}" for i in range(1, 9)], "k_z", "trace_Kt"], rows)


def _backbone(robot: CableRobot, q: np.ndarray) -> np.ndarray:
    """Joint centres c_1..c_4 and the tool [m]: ``(5, 3)``."""
    frames = ["m1_yaw", "m2_pitch", "m3_yaw", "m4_pitch", "tool"]
    return np.array([robot.frame_position(q, f) for f in frames])


def _plots(
    out: Path,
    robot: CableRobot,
    smap: StiffnessMap,
    mx: StiffnessMaximum,
    tests: list[tuple[str, float, WeightTest]],
    move: ArmMove,
) -> list[str]:
    """The study's five figures into ``out``; returns their file names."""
    trace = np.array([s.trace_Kt for s in smap.stiffness])
    return [
        _plot_stiffness_vs_n(out, smap, mx, trace),
        _plot_stiffness_contour(out, smap, trace),
        _plot_configurations(out, robot, smap, mx, trace),
        _plot_weight_test(out, tests),
        _plot_cable_space(out, robot, move),
    ]


def _plot_stiffness_vs_n(
    out: Path, smap: StiffnessMap, mx: StiffnessMaximum, trace: np.ndarray
) -> str:
    """The trace of K_t and k_z per control point, with the null-space maximum."""
    n = np.arange(1, len(smap.points) + 1)
    kz = np.array([s.k_z for s in smap.stiffness])
    fig = new_figure(figsize=(7, 4))
    ax = fig.subplots()
    ax.plot(n, trace, "o-", label="trace K_t (cablekit)")
    ax.axhline(mx.stiffness.trace_Kt, ls="--", color="C0", label="null-space maximum")
    ax.plot([SEED_MAX_N, SEED_MIN_N], [SEED_MAX, SEED_MIN], "r*", ms=10, label="seed: max / min")
    ax.set_xlabel("control point N")
    ax.set_ylabel("trace K_t [N/m]")
    ax2 = ax.twinx()
    ax2.plot(n, kz, "s-", color="C1", label="k_z")
    ax2.set_ylabel("k_z [N/m]")
    ax.set_title(f"arm8 stiffness per control point (best N = {smap.best + 1})")
    fig.legend(loc="lower center", ncol=4, fontsize=8)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    save_figure(fig, out / "arm_stiffness_vs_N.png", dpi=110)
    return "arm_stiffness_vs_N.png"


def _plot_stiffness_contour(out: Path, smap: StiffnessMap, trace: np.ndarray) -> str:
    """The trace of K_t over the ring of control points around the elbow."""
    radius = float(np.linalg.norm(smap.points[0, 1:] - 0.0))
    alpha = np.arctan2(smap.points[:, 1], smap.points[:, 2])
    order = np.argsort(alpha)
    a_grid = np.linspace(-np.pi, np.pi, 241)
    a_ext = np.concatenate([alpha[order] - 2 * np.pi, alpha[order], alpha[order] + 2 * np.pi])
    v_ext = np.tile(trace[order], 3)
    r_grid = np.linspace(0.6 * radius, 1.25 * radius, 20)
    A, R = np.meshgrid(a_grid, r_grid)
    V = np.interp(A, a_ext, v_ext)
    fig = new_figure(figsize=(5.5, 5))
    ax = fig.subplots()
    mesh = ax.pcolormesh(R * np.sin(A), R * np.cos(A), V, shading="auto", cmap="jet")
    ax.scatter(smap.points[:, 1], smap.points[:, 2], c="k", s=12)
    for k, p in enumerate(smap.points):
        ax.annotate(str(k + 1), (p[1], p[2]), fontsize=7, xytext=(3, 3), textcoords="offset points")
    ax.set_aspect("equal")
    ax.set_xlabel("y [m]")
    ax.set_ylabel("z [m]")
    ax.set_title("trace K_t over the control circle (elbow y-z plane)")
    fig.colorbar(mesh, label="trace K_t [N/m]")
    fig.tight_layout()
    save_figure(fig, out / "arm_stiffness_contour.png", dpi=110)
    return "arm_stiffness_contour.png"


def _plot_configurations(
    out: Path, robot: CableRobot, smap: StiffnessMap, mx: StiffnessMaximum, trace: np.ndarray
) -> str:
    """The 24 IK configurations in 3-D, coloured by trace K_t."""
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    fig = new_figure(figsize=(7, 5.5))
    ax3 = fig.add_subplot(projection="3d")
    cmap = colormaps["jet"]
    norm = Normalize(trace.min(), trace.max())
    for ik, value in zip(smap.ik, trace):
        pts = _backbone(robot, ik.q)
        ax3.plot(pts[:, 0], pts[:, 1], pts[:, 2], color=cmap(norm(value)), lw=1.5)
    pts = _backbone(robot, mx.q)
    ax3.plot(pts[:, 0], pts[:, 1], pts[:, 2], "k--", lw=2, label="null-space maximum")
    ax3.scatter(*PLANNING_TARGET, color="k", marker="*", s=80, label="tool target")
    ax3.set_xlabel("x [m]")
    ax3.set_ylabel("y [m]")
    ax3.set_zlabel("z [m]")
    ax3.set_title("24 configurations coloured by trace K_t")
    fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=ax3, label="trace K_t [N/m]")
    ax3.legend(loc="upper left")
    fig.tight_layout()
    save_figure(fig, out / "arm_configurations.png", dpi=110)
    return "arm_configurations.png"


def _plot_weight_test(out: Path, tests: list[tuple[str, float, WeightTest]]) -> str:
    """Tool sag under the test mass and the vertical stiffness, measured and analytic."""
    fig = new_figure(figsize=(10, 4))
    axes = fig.subplots(1, 2)
    big = [(f"{name}, {t_min:.3g} N min", w) for name, t_min, w in tests if w.mass == MASS]
    labels = [name if w.converged and not w.slack else name + " (slack)" for name, w in big]
    axes[0].barh(labels, [w.sag * 1e3 for _, w in big])
    axes[0].axvline(SEED_SAG_BEFORE * 1e3, color="r", ls="--", label="seed: before (1.56 mm)")
    axes[0].axvline(SEED_SAG_AFTER * 1e3, color="g", ls="--", label="seed: after (0.46 mm)")
    axes[0].set_xlabel("tool sag under 100 g [mm]")
    axes[0].legend(fontsize=8)
    axes[1].bar(
        ["k measured", "k_z analytic"],
        [big[0][1].k_measured, big[0][1].k_z],
        color=["C0", "C1"],
    )
    axes[1].axhline(SEED_KZ_MEASURED, color="C0", ls=":", label="seed measured 526.3")
    axes[1].axhline(SEED_KZ_ANALYTIC, color="C1", ls=":", label="seed analytic 563.9")
    axes[1].set_ylabel("vertical stiffness, horizontal arm [N/m]")
    axes[1].legend(fontsize=8)
    fig.suptitle("virtual weight test")
    fig.tight_layout()
    save_figure(fig, out / "arm_weight_test.png", dpi=110)
    return "arm_weight_test.png"


def _plot_cable_space(out: Path, robot: CableRobot, move: ArmMove) -> str:
    """Cable displacements and speeds of the move to the best configuration."""
    c = move.cables
    fig = new_figure(figsize=(8, 6))
    axes = fig.subplots(2, 1, sharex=True)
    for i, name in enumerate(robot.cable_names):
        axes[0].plot(c.t, c.displacement[:, i] * 1e3, label=name)
        axes[1].plot(c.t, c.velocity[:, i] * 1e3)
    axes[0].set_ylabel("cable displacement [mm]")
    axes[1].set_ylabel("cable speed [mm/s]")
    axes[1].set_xlabel("t [s]")
    axes[0].legend(ncol=4, fontsize=7)
    axes[0].set_title("move q = 0 -> best configuration: cable space (seed Fig. 8-9)")
    fig.tight_layout()
    save_figure(fig, out / "arm_cable_space.png", dpi=110)
    return "arm_cable_space.png"


def run(out: Path, plots: bool = True) -> str:
    """Run the study, write its files into ``out`` and return the summary."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    robot = load_robot("arm8")
    smap = stiffness_map(robot)
    best = smap.best
    q_best = smap.ik[best].q
    mx = maximize_stiffness(robot, PLANNING_TARGET, q_best, max_iterations=MAX_STEPS)
    move = plan_arm_move(robot, np.zeros(robot.nq), q_best, dt=MOVE_DT)
    tests = _weight_tests(robot, q_best, mx.q)

    _write_map(out / "arm_stiffness_map.csv", smap)
    _write_move(out / "arm_cable_space.csv", move)
    _write_weight(out / "arm_weight_test.csv", tests)
    _write_max(out / "arm_stiffness_max.csv", smap, mx)
    files = ["arm_stiffness_map.csv", "arm_cable_space.csv", "arm_weight_test.csv"]
    files.append("arm_stiffness_max.csv")
    if plots:
        files += _plots(out, robot, smap, mx, tests, move)

    trace = smap.objective
    worst = int(np.argmin(trace))
    ee = max(max(r.position_error, r.orientation_error) for r in smap.ik)
    q_max = max(float(np.abs(r.q).max()) for r in smap.ik)
    limit = float(robot.model.upperPositionLimit.max())
    small, horiz, stiff_t = tests[0][2], tests[1][2], tests[2][2]

    def bent(k: int) -> str:
        name, t_min, lin = tests[k]
        heavy = tests[k + 1][2]
        state = (
            f"100 g sag {heavy.sag * 1e3:.2f} mm"
            if heavy.converged and not heavy.slack
            else f"100 g: {len(heavy.slack)} cable(s) slack"
            + ("" if heavy.converged else ", no equilibrium")
        )
        return (
            f"    {name} ({t_min:.3g} N min, the most that balances gravity): 10 g k = "
            f"{lin.k_measured:.1f} vs k_z = {lin.k_z:.1f} N/m; {state}"
        )

    lines = [
        "arm8 variable-stiffness study (the arm design manual)",
        f"  IK (placo): {sum(r.converged for r in smap.ik)}/24 converged, max tool error "
        f"{ee:.1e} m|rad, max |q| = {q_max:.5f} rad (limit {limit:.4f} rad = 35 deg), "
        f"map {smap.seconds * 1e3:.0f} ms",
        f"  trace K_t (seed mode, 20 N): max {trace[best]:.0f} N/m at N = {best + 1}, "
        f"min {trace[worst]:.0f} N/m at N = {worst + 1}, ratio {trace[best] / trace[worst]:.3f}",
        f"    seed reports:               max {SEED_MAX:.0f} N/m at N = {SEED_MAX_N}, "
        f"min {SEED_MIN:.0f} N/m at N = {SEED_MIN_N}, ratio {SEED_RATIO}",
        f"  null-space maximisation: trace K_t {mx.start_objective:.0f} -> {mx.objective:.0f} N/m "
        f"({mx.objective / mx.start_objective:.2f}x the best sample) in {mx.iterations} steps",
        f"  weight test, horizontal arm: 10 g k = {small.k_measured:.1f} N/m vs k_z = "
        f"{small.k_z:.1f} N/m ({100 * (small.k_measured / small.k_z - 1):+.3f} %); "
        f"100 g sag {horiz.sag * 1e3:.2f} mm (k = {horiz.k_measured:.1f} N/m)",
        f"    seed: K(3,3) analytic {SEED_KZ_ANALYTIC} vs measured {SEED_KZ_MEASURED} N/m; sag "
        f"{SEED_SAG_BEFORE * 1e3:.2f} mm before, {SEED_SAG_AFTER * 1e3:.2f} mm after stiffening",
        f"    horizontal, {HIGH_PRETENSION:g} N min: 100 g sag {stiff_t.sag * 1e3:.2f} mm "
        f"(k = {stiff_t.k_measured:.1f} N/m)",
        bent(3),
        bent(5),
        f"  cable space q = 0 -> best: {move.cables.t[-1]:.2f} s, limiting cable "
        f"{move.limiting_cable}, peak motor {np.abs(move.cables.motor_rpm).max():.0f} rpm",
        "  why the numbers differ from the seed: its hole coordinates (eqs. 3-8) are garbled",
        "  and its cable stiffness, routing and weight-test pose are not given; cablekit uses",
        "  the arm8 spec's routing, EA = 2.8e4 N, l_drive = 0.5 m and an EA independent of the",
        "  tension, so more pretension lowers the stiffness (the tension term of eq. 43 softens",
        "  a U-joint chain that the cables compress) instead of raising it as the prototype's",
        "  wire rope did; and 20 N in every cable (seed mode) does not balance gravity.",
        f"  files: {', '.join(files)}",
    ]
    return "\n".join(lines)
