"""Benchmark of the forward models: simulation of cdpr6 on the seed circle, one table.

Workload: cdpr6 with steel cables (its spec is inextensible; EA = 1e7 N is
3.7 N/m of steel, E = 210 GPa), elastic straight cables held at the
unstretched lengths that elastic inverse dynamics gives along the seed
circle (629 poses, 0.1 s apart, linear in between), cable dashpots of
0.05 s (c = 0.05 EA / l); output at 1 kHz for 60 s (5 s with ``--quick``).
The circle's poses are unstable equilibria of those cables (the platform
leaves them open loop), so the run starts at rest on the stable
equilibrium of the first lengths (~0.1 m, 0.09 rad away) and follows the
stable branch as the lengths change.

- ours: ``simulate(..., method="fixed")``, the linearly implicit
  trapezoidal rule at dt = 1 ms;
- baseline: ``scipy.integrate.solve_ivp(RK45)`` on the same dynamics, as a
  competent user writes it: ``held_wrench`` (vectorised numpy) for the
  cable wrench, the dashpots, Pinocchio's ``aba``, dense output at the same
  times, at rtol 1e-6 and 1e-8 (atol 1e-9);
- reference: ``solve_ivp(DOP853)`` at rtol = atol = 1e-11 on the baseline's
  right-hand side (independent of ours), run once.

Reported: wall time (median), the real-time factor (simulated s / wall s;
target > 1, goal >= 10) and each run's accuracy against the reference: the
largest position error [m] and angle error [rad] over the outputs. The
script always exits 0; the last line counts the targets met.

Run: ``python benchmarks/bench_forward.py [--quick]``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import pinocchio as pin  # noqa: E402
import timing  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402
from timing import median_time  # noqa: E402

import cablekit  # noqa: E402
import cablekit.kinematics  # noqa: E402, F401  (imported before cablekit.control)
from cablekit.control import inverse_dynamics, simulate  # noqa: E402
from cablekit.control.cable_forces import held_wrench  # noqa: E402
from cablekit.kinematics.cables import Elastic  # noqa: E402
from cablekit.reproduce.cdpr import seed_trajectory  # noqa: E402

#: Steel cables for cdpr6 [N]: 4.8e-5 m^2 (3.7 N/m at 7850 kg/m^3) times 210 GPa.
STEEL_EA = 1.0e7
#: Dashpot time constant c / k of every cable [s].
DASHPOT = 0.05
#: Output (and our step) rate [Hz].
RATE = 1000.0


class Row(NamedTuple):
    """One line of the table; ``ok`` None for lines without a target."""

    workload: str = ""
    time: str = ""
    rtf: str = ""
    err_p: str = ""
    err_a: str = ""
    target: str = ""
    ratio: str = ""
    ok: bool | None = None


HEADER = Row(
    "workload", "wall (median)", "real-time x", "pos err [m]", "ang err [rad]", "target", "ratio"
)


def print_table(rows: list[Row]) -> None:
    """Rows in aligned columns, the verdict last."""
    timing.print_table(HEADER, rows)


class Problem(NamedTuple):
    """The cdpr6 circle workload."""

    robot: cablekit.CableRobot
    model: Elastic
    t: np.ndarray  # (n,) output times [s]
    rest: np.ndarray  # (n, m) commanded unstretched lengths [m]
    damping: np.ndarray  # (m,) [N s/m]
    q0: np.ndarray
    v0: np.ndarray


def problem(duration: float) -> Problem:
    robot = cablekit.load_robot("cdpr6")
    model = Elastic([STEEL_EA] * robot.num_cables, names=robot.cable_names)
    ts, q, v, a = seed_trajectory()
    sol = inverse_dynamics(robot, q, v, a, model)
    t = np.arange(0.0, duration + 0.5 / RATE, 1.0 / RATE)
    rest = np.stack([np.interp(t, ts, sol.unstretched[:, i]) for i in range(6)], axis=1)
    k = STEEL_EA / sol.lengths[0]
    # The circle's own poses are unstable equilibria of these cables (a negative
    # eigenvalue of the tangent stiffness, ~ -23 s^-2 / M): open loop the platform
    # leaves them. Start at rest on the stable equilibrium of the first lengths,
    # found by a damped settle, so the accuracy is not that of a diverging motion.
    settle = simulate(
        robot, np.arange(0.0, 40.0, 0.01), rest[0], q[0] + 0.01, cable_model=model,
        damping=0.3 * k,
    )  # fmt: skip
    return Problem(robot, model, t, rest, DASHPOT * k, settle.q[-1], np.zeros(robot.nv))


def baseline_rhs(p: Problem):  # type: ignore[no-untyped-def]
    """f(t, y) = (v, aba(q, v, J^T (w_cables + w_dashpots))): public API, vectorised numpy."""
    robot, model, nv = p.robot, p.model, p.robot.nv
    data = robot.model.createData()
    columns = p.rest.T.copy()

    def rhs(time: float, y: np.ndarray) -> np.ndarray:
        q, v = y[:nv], y[nv:]
        rest = np.array([np.interp(time, p.t, col) for col in columns])
        hw = held_wrench(robot, model, q[None], rest)
        geo = hw.geometry
        jac = geo.jacobian[0]
        d = geo.anchor - geo.attach[0]
        u = d / np.linalg.norm(d, axis=1, keepdims=True)
        w = np.concatenate([u, np.cross(geo.lever[0], u)], axis=1)  # (m, 6)
        rate = -(w @ (jac @ v))  # dl/dt
        tension = hw.state.tension[0]
        f_d = np.where(tension > 0, np.maximum(p.damping * rate, -tension), 0.0)
        tau = jac.T @ (hw.wrench[0] + w.T @ f_d)
        return np.concatenate([v, pin.aba(robot.model, data, q, v, tau)])

    return rhs


def run_baseline(p: Problem, method: str, rtol: float, atol: float) -> tuple[np.ndarray, int]:
    y0 = np.concatenate([p.q0, p.v0])
    sol = solve_ivp(
        baseline_rhs(p), (p.t[0], p.t[-1]), y0, method=method, t_eval=p.t, rtol=rtol, atol=atol
    )
    return sol.y[: p.robot.nq].T, int(sol.nfev)


def run_ours(p: Problem) -> np.ndarray:
    sim = simulate(
        p.robot, p.t, p.rest, p.q0, p.v0, cable_model=p.model, damping=p.damping, method="fixed"
    )
    assert sim.completed, sim.reason
    return sim.q


def errors(q: np.ndarray, ref: np.ndarray) -> tuple[float, float]:
    """Largest position [m] and angle [rad] error over the outputs."""
    diff = np.abs(q - ref)
    return float(diff[:, :3].max()), float(diff[:, 3:].max())


def bench_simulation(quick: bool, notes: list[str]) -> list[Row]:
    duration = 5.0 if quick else 60.0
    repeat = 3 if quick else 3
    p = problem(duration)
    start = time.perf_counter()
    ref, ref_evals = run_baseline(p, "DOP853", 1e-11, 1e-11)
    notes.append(
        f"reference DOP853 rtol = atol = 1e-11: {time.perf_counter() - start:.1f} s, "
        f"{ref_evals} evaluations"
    )
    rows = []
    ours_q = run_ours(p)
    ours_t = median_time(lambda: run_ours(p), repeat=repeat)
    ep, ea = errors(ours_q, ref)
    rtf = duration / ours_t
    rows.append(
        Row(
            f"cdpr6 circle {duration:g} s, ours fixed dt = 1 ms",
            f"{ours_t:.2f} s",
            f"{rtf:.1f}",
            f"{ep:.1e}",
            f"{ea:.1e}",
            "> 1x (goal 10x)",
            ok=rtf > 1.0,
        )
    )
    for rtol in (1e-6, 1e-8):
        q, evals = run_baseline(p, "RK45", rtol, 1e-9)
        base_t = median_time(lambda r=rtol: run_baseline(p, "RK45", r, 1e-9), repeat=repeat)
        bp, ba = errors(q, ref)
        rows.append(
            Row(
                f"  baseline solve_ivp RK45 rtol {rtol:g} ({evals} evals)",
                f"{base_t:.2f} s",
                f"{duration / base_t:.1f}",
                f"{bp:.1e}",
                f"{ba:.1e}",
                "report",
                ratio=f"{base_t / ours_t:.2f}",
            )
        )
    notes.append(f"ratio = baseline wall / ours; goal real-time factor >= 10: {rtf >= 10}")
    return rows


def bench_fk_vs_id(quick: bool, notes: list[str]) -> list[Row]:
    """Forward kinematics along the circle vs catenary inverse dynamics, per pose.

    The unstretched lengths of the circle's inverse dynamics (straight and
    catenary cables, cdpr6's inextensible spec), forward kinematics back
    with the motion's inertial wrench, batched, warm-started along the
    trajectory (and cold). The baseline of the ratio is what the issue
    names: catenary inverse dynamics of the same poses in the same run
    (target FK <= 3x ID per pose). Accuracy: the largest position and
    angle errors against the circle's poses; also the mean iterations.
    """
    from cablekit.control import forward_kinematics

    robot = cablekit.load_robot("cdpr6")
    _, q, v, a = seed_trajectory()
    n = len(q)
    repeat = 3 if quick else 7
    geo = robot.platform_geometry(q)
    jt = geo.jacobian.transpose(0, 2, 1)
    rhs = robot.generalized_gravity(q) - robot.rnea(q, v, a)
    extra = np.linalg.solve(jt, rhs[..., None])[..., 0]
    t_id = median_time(lambda: inverse_dynamics(robot, q, v, a, "catenary"), repeat=repeat) / n
    rows = [
        Row(
            f"cdpr6 catenary inverse dynamics, {n} poses (the ratio's base)",
            f"{t_id * 1e6:.1f} us/pose",
            target="",
        )
    ]
    for model in ("straight", "catenary"):
        L0 = inverse_dynamics(robot, q, v, a, model, tol=1e-13).unstretched
        for warm in (True, False):

            def fk(m: str = model, w: bool = warm, lengths: np.ndarray = L0) -> object:
                return forward_kinematics(
                    robot, lengths, q0=q[0], cable_model=m, wrench=extra, warm_start=w
                )

            out = fk()
            t_fk = median_time(fk, repeat=repeat) / n
            err_p, err_a = errors(out.q, q)
            ok = bool(out.converged.all()) and t_fk <= 3.0 * t_id
            start = "warm start along the circle" if warm else "cold"
            rows.append(
                Row(
                    f"  FK {model}, {start}, {out.iterations.mean():.2f} it/pose",
                    f"{t_fk * 1e6:.1f} us/pose",
                    err_p=f"{err_p:.1e}",
                    err_a=f"{err_a:.1e}",
                    target="<= 3x ID" if warm else "report",
                    ratio=f"{t_fk / t_id:.1f}",
                    ok=ok if warm else None,
                )
            )
    notes.append(
        "FK ratio = FK per pose / catenary inverse dynamics per pose (same run); "
        "it/pose = Newton (straight: Levenberg-Marquardt) iterations per pose"
    )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="5 s of simulation instead of 60 s")
    args = parser.parse_args()
    start = time.perf_counter()
    notes: list[str] = []
    rows = bench_simulation(args.quick, notes)
    rows += bench_fk_vs_id(args.quick, notes)
    print(f"== forward models ({'quick' if args.quick else 'full'} run, {os.cpu_count()} CPUs)")
    print_table(rows)
    print("\n".join(f"  note: {line}" for line in notes))
    checks = [r.ok for r in rows if r.ok is not None]
    print(f"targets met: {sum(checks)}/{len(checks)} ({time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    try:
        main()
    except Exception as exc:  # benchmarks report, they do not fail CI
        print(f"bench_forward failed: {type(exc).__name__}: {exc}")
    raise SystemExit(0)
