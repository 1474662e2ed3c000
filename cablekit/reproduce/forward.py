"""Study ``forward``: the pose from cable lengths, and the robots driven by them.

1. cdpr6 on the circle of Yan & Shang 2015 (629 poses, 0.1 s apart): inverse dynamics
   (straight and catenary cables) gives each cable's unstretched length;
   forward kinematics from those lengths, with the motion's inertial
   wrench, gives the pose and the tensions back (``forward_roundtrip.csv``:
   ``t, model, pose_error_m, angle_error_rad, tension_error``; model 0 =
   straight, 1 = catenary).
2. Open loop: the winches pay out the elastic-catenary solution's
   unstretched lengths along the circle and the platform is simulated
   (Pinocchio ``aba``, quasi-static elastic catenaries, 1 ms steps):
   ``forward_sim_cdpr6.csv`` (``t``, reference and simulated x, y, z, roll,
   position error, tensions), ``forward_sim_cdpr6.html`` (meshcat,
   sagging cables coloured by tension). cdpr6's spec has inextensible
   cables; the simulation needs an axial stiffness: :data:`CDPR6_EA`, the EA
   of a steel rope of the spec's unit weight (w = 3.7 N/m is an area of
   w / (rho g) = 4.8e-5 m^2 at rho = 7850 kg/m^3; E = 210 GPa: ASSUMED).
   The circle's poses are *unstable* equilibria of their cable lengths (the
   tangent stiffness has a negative eigenvalue: the summary prints it), so
   the open-loop platform leaves the circle; the summary gives how fast.
3. cogiro8 on its circle, elastic straight cables (spec EA = 1e5 N): the
   same round trip and open-loop run (``forward_sim_cogiro8.csv``).
4. arm8: the motors hold the cables at q_ref = 0.1 rad on every joint and
   a 100 g mass hangs on the tool; the simulated arm settles to the
   ``weight_test`` statics (``forward_arm8.csv``: ``t, tip_z, sag``).

The numbers of the summary are in ``forward_summary.json``.
With plots, a PNG beside each CSV.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from cablekit.arrays import FloatArray
from cablekit.control import forward_kinematics, inverse_dynamics, simulate
from cablekit.control.cable_forces import held_wrench
from cablekit.control.statics import cable_springs, weight_test
from cablekit.io import new_figure, save_figure, write_table, write_text
from cablekit.kinematics.cables import CableModel, Catenary, Elastic
from cablekit.reproduce.cdpr import cogiro_trajectory, seed_trajectory
from cablekit.robots import CableRobot, load_robot

DESCRIPTION = "forward kinematics round trip and open-loop simulation (cdpr6, cogiro8, arm8)"


#: Steel's density [kg/m^3] and Young's modulus [Pa] (ASSUMED for cdpr6's ropes).
STEEL_DENSITY, STEEL_E = 7850.0, 210e9
#: Simulation step [s].
DT = 1e-3
#: Seconds of cdpr6's open-loop run (it leaves the circle within a second).
CDPR6_SECONDS = 4.0
#: Cable dashpots of the open-loop runs, as a time constant c / k [s].
DASHPOT_TIME = 0.02
#: Tip mass of the arm test [kg], its joint offset from 0 [rad] and duration [s].
ARM_MASS, ARM_OFFSET, ARM_SECONDS = 0.1, 0.1, 2.0


def steel_ea(robot: CableRobot) -> float:
    """EA [N] of a steel rope of the robot's cable unit weight: E w / (rho g)."""
    return STEEL_E * robot.cables[0].unit_weight / (STEEL_DENSITY * robot.gravity)


def _inertial_wrench(robot: CableRobot, q: FloatArray, v: FloatArray, a: FloatArray) -> FloatArray:
    """The platform wrench w with J^T (w_cables + w) = g(q) where cables balance rnea(q, v, a)."""
    geo = robot.platform_geometry(q)
    assert geo.jacobian is not None
    jt = geo.jacobian.transpose(0, 2, 1)
    rhs = robot.generalized_gravity(q) - robot.rnea(q, v, a)
    return np.asarray(np.linalg.solve(jt, rhs[..., None])[..., 0])


def _roundtrip(
    robot: CableRobot,
    t: FloatArray,
    q: FloatArray,
    v: FloatArray,
    a: FloatArray,
    models: list[tuple[str, str | CableModel]],
    numbers: dict[str, Any],
) -> tuple[list[str], FloatArray]:
    """ID -> unstretched -> FK for each (label, model); lines and the CSV rows."""
    lines, rows = [], []
    extra = _inertial_wrench(robot, q, v, a)
    for k, (label, model) in enumerate(models):
        sol = inverse_dynamics(robot, q, v, a, model, tol=1e-13)
        fk = forward_kinematics(robot, sol.unstretched, q0=q[0], cable_model=model, wrench=extra)
        dp = np.linalg.norm(fk.q[:, :3] - q[:, :3], axis=1)
        dr = np.abs(fk.q[:, 3:] - q[:, 3:]).max(axis=1)
        dt = np.abs(fk.tensions / sol.tensions - 1.0).max(axis=1)
        rows.append(np.column_stack([t, np.full(len(t), float(k)), dp, dr, dt]))
        unstable = int((~fk.stable & fk.converged).sum()) if label != "straight" else 0
        numbers[f"{robot.name}_roundtrip_{label}"] = {
            "converged": int(fk.converged.sum()),
            "samples": len(t),
            "max_pose_error_m": float(np.nanmax(dp)),
            "max_angle_error_rad": float(np.nanmax(dr)),
            "max_tension_error": float(np.nanmax(dt)),
            "unstable_equilibria": unstable,
        }
        lines.append(
            f"  {label:9s} FK converged {int(fk.converged.sum())}/{len(t)}: pose error "
            f"{np.nanmax(dp):.1e} m, {np.nanmax(dr):.1e} rad, tensions {np.nanmax(dt):.1e} "
            f"relative" + (f"; {unstable} of the poses are unstable equilibria" if unstable else "")
        )
    return lines, np.vstack(rows)


def _open_loop(
    robot: CableRobot,
    t: FloatArray,
    q: FloatArray,
    v: FloatArray,
    a: FloatArray,
    model: CableModel,
    stiffness: float,
    seconds: float = np.inf,
) -> tuple[Any, Any, FloatArray]:
    """Simulate the platform on the ID's unstretched lengths along (q, v, a)."""
    sol = inverse_dynamics(robot, q, v, a, model, tol=1e-13)
    steps = np.arange(0.0, min(t[-1], seconds) + 0.5 * DT, DT)
    rest = np.column_stack([np.interp(steps, t, L) for L in sol.unstretched.T])
    sim = simulate(
        robot, steps, rest, q[0], v[0], cable_model=model, damping=DASHPOT_TIME * stiffness
    )
    return sol, sim, rest


def _growth_rate(robot: CableRobot, model: CableModel, q: FloatArray, L0: FloatArray) -> float:
    """Fastest growth rate [1/s] of the linearised motion about q (0 if stable).

    sigma^2 = -lambda_min(M^-1 K), K = -d(J^T w_cables - g)/dq by central
    differences of the held cables' generalized force (an independent check
    of the simulated divergence).
    """
    h = 1e-6

    def force(x: FloatArray) -> FloatArray:
        hw = held_wrench(robot, model, x[None], L0[None])
        assert hw.geometry.jacobian is not None
        return np.asarray(hw.geometry.jacobian[0].T @ hw.wrench[0] - robot.generalized_gravity(x))

    K = -np.column_stack([(force(q + h * e) - force(q - h * e)) / (2 * h) for e in np.eye(len(q))])
    lam = np.linalg.eigvals(np.linalg.solve(robot.mass_matrix(q), K)).real
    return float(np.sqrt(max(0.0, -lam.min())))


def _fitted_rate(t: FloatArray, err: FloatArray) -> float:
    """Slope of log(error) where the error grows from 1e-5 to 1e-2 m [1/s] (NaN if it does not)."""
    window = (err > 1e-5) & (err < 1e-2)
    if window.sum() < 10:
        return float("nan")
    return float(np.polyfit(t[window], np.log(err[window]), 1)[0])


def _cdpr6(out: Path, plots: bool, numbers: dict[str, Any]) -> list[str]:
    robot = load_robot("cdpr6")
    t, q, v, a = seed_trajectory()
    lines = [f"cdpr6, seed circle ({len(t)} poses): ID -> unstretched lengths -> FK"]
    more, table = _roundtrip(
        robot, t, q, v, a, [("straight", "straight"), ("catenary", "catenary")], numbers
    )
    lines += more
    write_table(
        out / "forward_roundtrip.csv",
        ["t", "model", "pose_error_m", "angle_error_rad", "tension_error"],
        table,
    )
    ea = steel_ea(robot)
    model = Catenary([c.unit_weight for c in robot.cables], ea, robot.cable_names)
    geo0 = robot.platform_geometry(q[:1])
    chord = np.linalg.norm(geo0.anchor - geo0.attach[0], axis=1)
    sol, sim, rest = _open_loop(
        robot, t, q, v, a, model, ea / float(chord.mean()), seconds=CDPR6_SECONDS
    )
    steps = sim.t
    ref = np.column_stack([np.interp(steps, t, q[:, k]) for k in range(6)])
    n = len(sim.t)
    err = np.linalg.norm(sim.q[:, :3] - ref[:n, :3], axis=1)
    predicted = _growth_rate(robot, model, q[0], sol.unstretched[0])
    fitted = _fitted_rate(sim.t, err)
    grow = np.flatnonzero(err > 0.01)
    numbers["cdpr6_open_loop"] = {
        "ea_N": ea,
        "seconds": float(steps[-1]),
        "max_position_error_m": float(err.max()),
        "growth_rate_predicted_per_s": predicted,
        "growth_rate_simulated_per_s": fitted,
    }
    lines.append(
        f"  open loop, elastic catenaries (EA = {ea:.3g} N, steel of w = "
        f"{robot.cables[0].unit_weight} N/m, ASSUMED), {steps[-1]:.0f} s at {DT * 1e3:.0f} ms: "
        + ("completed; " if sim.completed else f"stopped at t = {sim.t[-1]:.1f} s ({sim.reason}); ")
        + f"position error {err.max():.3g} m at most"
        + (f", above 1 cm from t = {sim.t[grow[0]]:.2f} s" if grow.size else "")
    )
    lines.append(
        "  the circle's poses are unstable equilibria of their lengths: the linearised "
        f"motion grows at {predicted:.2f} /s (eigenvalues of M^-1 K), the simulated error "
        f"at {fitted:.2f} /s; open loop, the platform leaves the circle"
    )
    header = ["t"] + [f"{k}_ref" for k in ("x", "y", "z", "roll")]
    header += [f"{k}_sim" for k in ("x", "y", "z", "roll")] + ["position_error_m"]
    header += [f"T{i + 1}" for i in range(robot.num_cables)]
    rows = np.column_stack(
        [sim.t, ref[:n, [0, 1, 2, 5]], sim.q[:, [0, 1, 2, 5]], err, sim.tensions]
    )
    write_table(out / "forward_sim_cdpr6.csv", header, rows[::10])
    if plots:
        _plot_sim(out / "forward_sim_cdpr6.png", "cdpr6 open loop", sim.t, err, sim.tensions)
        _animation(out / "forward_sim_cdpr6.html", robot, model, sim, rest[: len(sim.t)])
    return lines


def _cogiro8(out: Path, plots: bool, numbers: dict[str, Any]) -> list[str]:
    robot = load_robot("cogiro8")
    t, q, v, a = cogiro_trajectory()
    model = Elastic.from_cables(robot.cables)
    lines = [
        f"cogiro8, circle ({len(t)} poses), elastic straight cables (EA = {model.ea[0]:.3g} N)"
    ]
    more, _ = _roundtrip(robot, t, q, v, a, [("elastic", model)], numbers)
    lines += more
    L = robot.cable_lengths(q[:1])[0]
    sol, sim, _ = _open_loop(robot, t, q, v, a, model, float(model.ea[0] / L.mean()))
    steps = sim.t
    ref = np.column_stack([np.interp(steps, t, q[:, k]) for k in range(6)])
    n = len(sim.t)
    err = np.linalg.norm(sim.q[:, :3] - ref[:n, :3], axis=1)
    numbers["cogiro8_open_loop"] = {
        "seconds": float(steps[-1]),
        "max_position_error_m": float(err.max()),
        "rms_position_error_m": float(np.sqrt(np.mean(err**2))),
        "slack_samples": int(sim.slack.any(axis=1).sum()),
    }
    lines.append(
        f"  open loop, {steps[-1]:.0f} s at {DT * 1e3:.0f} ms: "
        + ("completed" if sim.completed else f"stopped ({sim.reason})")
        + f"; position error max {err.max() * 1e3:.2f} mm, rms "
        f"{np.sqrt(np.mean(err**2)) * 1e3:.2f} mm; slack samples {int(sim.slack.any(axis=1).sum())}"
    )
    header = ["t", "position_error_m"] + [f"T{i + 1}" for i in range(robot.num_cables)]
    write_table(
        out / "forward_sim_cogiro8.csv", header, np.column_stack([sim.t, err, sim.tensions])[::10]
    )
    if plots:
        _plot_sim(out / "forward_sim_cogiro8.png", "cogiro8 open loop", sim.t, err, sim.tensions)
    return lines


def _arm8(out: Path, plots: bool, numbers: dict[str, Any]) -> list[str]:
    robot = load_robot("arm8")
    q_ref = robot.neutral() + ARM_OFFSET
    wt = weight_test(robot, q_ref, ARM_MASS)
    springs = cable_springs(robot, q_ref, wt.tensions)
    load = np.array([0.0, 0.0, -ARM_MASS * robot.gravity, 0.0, 0.0, 0.0])

    def tip_load(time: float, qq: FloatArray, vv: FloatArray) -> FloatArray:
        return np.asarray(robot.frame_jacobian(qq, "tool").T @ load)

    steps = np.arange(0.0, ARM_SECONDS + 0.5 * DT, DT)
    sim = simulate(
        robot, steps, springs.rest_length, q_ref, cable_model=springs.model,
        damping=DASHPOT_TIME * springs.stiffness, external=tip_load,
    )  # fmt: skip
    z0 = robot.frame_position(q_ref, "tool")[2]
    tip = np.array([robot.frame_position(qq, "tool")[2] for qq in sim.q])
    sag = z0 - tip
    write_table(
        out / "forward_arm8.csv", ["t", "tip_z_m", "sag_m"], np.column_stack([sim.t, tip, sag])
    )
    if plots:
        fig = new_figure(figsize=(6, 3.5))
        ax = fig.subplots()
        ax.plot(sim.t, sag * 1e3, label="simulated")
        ax.axhline(wt.sag * 1e3, color="k", ls=":", label="weight_test statics")
        ax.set(
            xlabel="t [s]", ylabel="tip sag [mm]", title=f"arm8, {ARM_MASS * 1e3:.0f} g on the tool"
        )
        ax.legend()
        fig.tight_layout()
        save_figure(fig, out / "forward_arm8.png", dpi=90)
    numbers["arm8_tip_load"] = {
        "mass_kg": ARM_MASS,
        "sag_simulated_m": float(sag[-1]),
        "sag_weight_test_m": float(wt.sag),
    }
    return [
        f"arm8, {ARM_MASS * 1e3:.0f} g on the tool at q = {ARM_OFFSET} rad, motors held: "
        f"simulated sag after {ARM_SECONDS:.0f} s {sag[-1] * 1e3:.4f} mm, weight_test "
        f"{wt.sag * 1e3:.4f} mm (difference {abs(sag[-1] - wt.sag):.1e} m)"
    ]


def _plot_sim(path: Path, title: str, t: FloatArray, err: FloatArray, tensions: FloatArray) -> None:
    fig = new_figure(figsize=(10, 4))
    ax, ax2 = fig.subplots(1, 2)
    ax.semilogy(t, np.maximum(err, 1e-12))
    ax.set(xlabel="t [s]", ylabel="position error [m]", title=f"{title}: tracking error")
    ax2.plot(t, tensions, lw=0.8)
    ax2.set(xlabel="t [s]", ylabel="tension at the platform [N]", title=f"{title}: tensions")
    fig.tight_layout()
    save_figure(fig, path, dpi=90)


def _animation(
    path: Path, robot: CableRobot, model: Catenary, sim: Any, rest: FloatArray, frames: int = 200
) -> None:
    """A meshcat animation of the simulated platform, sagging cables coloured by tension."""
    from cablekit.viz.meshcat_scene import MeshcatViewer

    idx = np.linspace(0, len(sim.t) - 1, frames).astype(int)
    qs = sim.q[idx]
    held = held_wrench(robot, model, qs, rest[idx])
    geo = held.geometry
    anchor = np.broadcast_to(geo.anchor, geo.attach.shape)
    d = anchor - geo.attach
    force = held.state.force
    p = np.hypot(force[..., 0], force[..., 1]) * np.linalg.norm(d, axis=-1)
    p /= np.hypot(d[..., 0], d[..., 1])  # the chord tension the shape is drawn from
    shape = model.shape(anchor, geo.attach, p, num=24)  # (n, m, 24, 3)
    with MeshcatViewer(title="cdpr6: open-loop simulation on elastic catenaries (x4)") as viewer:
        viewer.animate(
            robot, sim.t[idx], qs, tensions=held.state.tension,
            cable_points=[shape[:, i] for i in range(robot.num_cables)], speed=4.0,
        )  # fmt: skip
        viewer.save_html(path)


def run(out: Path, plots: bool = True) -> str:
    """Run the study into ``out``; return its summary."""
    out = Path(out)
    numbers: dict[str, Any] = {}
    lines = _cdpr6(out, plots, numbers) + _cogiro8(out, plots, numbers) + _arm8(out, plots, numbers)
    write_text(out / "forward_summary.json", json.dumps(numbers, indent=2) + "\n")
    return "\n".join(lines + ["files: forward_*.csv, forward_summary.json"])
