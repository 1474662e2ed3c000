"""Benchmark of the workspace conditions and of ``cablekit workspace`` on Dask, one table.

Workloads (issue 14 targets, 2 cores, medians after a warm-up):

1. Verdicts on 10 000 random poses of cogiro8 and of cdpr6 (gravity plus a
   small wrench box / two wrenches; poses as in ``tests/control/test_workspace.py``)
   against the competent per-pose baseline: scipy ``linprog`` (HiGHS), one
   feasibility LP per required wrench. Accuracy: the number of verdicts that differ.
2. The capacity margin of 200 cogiro8 poses against vertex enumeration of
   the zonotope (scipy ``ConvexHull`` of its 2^8 vertices in 6-D, per pose).
   Accuracy: the largest difference relative to t_max.
3. Scale: ``cablekit workspace cogiro8`` straight, a 1 010 763-pose position
   grid (step 0.086 m: the 10^6 poses of the target), embedded LocalCluster with
   1 and with 2 workers, each in a subprocess, alternating 1, 2, 1 (``--quick``)
   or 1, 2, 1, 2, 1, 2, 1 (``--pairs N``: N 2-worker runs):
   wall time, speed-up (each 2-worker run against the mean of the 1-worker
   runs around it, median), peak RSS of any process of the run (exact, from
   ``wait4``) and of the workers (their kernel high-water marks, read once a second).
   ``--big`` adds the 9.96e6-pose grid (step 0.04 m) with 2 workers and then 1
   (its speed-up, one pair).
4. The fixed cost of a run: the same command on an 825-pose grid (step 1 m,
   one chunk) right after each grid run of workload 3, with its workers (so
   both see the machine at the same speed). It is what does not grow with the
   grid: the start of the command and of the cluster, the workers' imports,
   the close, the summary, the plots, the exit. Subtracted from the grid runs
   it gives the speed-up of the rest, and the speed-up the grid runs would
   have if the rest scaled perfectly.

The script always exits 0 (benchmarks report, they do not fail CI); the
last line counts the targets met.

Run: ``python benchmarks/bench_workspace.py [--quick] [--big] [--pairs N]``.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import psutil

import cablekit
from cablekit.control import workspace
from cablekit.control.workspace import WrenchSet

HERE = Path(__file__).resolve().parent
#: Grid step of the scale runs: 1 010 763 poses, the target's 10^6 (0.087 m: 962 780) [m].
GRID_STEP = 0.086
#: Grid step of the ``--big`` runs: 9.96e6 poses [m].
BIG_STEP = 0.04
#: Grid step of the fixed-cost run: 825 poses of the same box, one chunk [m].
FIXED_STEP = 1.0
CABLEKIT = Path(sys.executable).parent / "cablekit"
#: Seconds between two reads of the run's processes' peak RSS. The kernel keeps each
#: peak (VmHWM), so a slow read loses none of it; reading every 0.1 s with psutil
#: took 2 % of a core, which only the 2-worker runs pay (they have no idle core).
SAMPLE_PERIOD = 1.0
REGIONS = {
    "cogiro8": ((-7.0, -5.0, 0.5), (7.0, 5.0, 5.0), 0.2),
    "cdpr6": ((-150.0, -150.0, 50.0), (150.0, 150.0, 200.0), 0.1),
}
REQUIRED = {
    "cogiro8": WrenchSet.box([-20, -20, 0, 0, 0, 0], [20, 20, 0, 0, 0, 0]),
    "cdpr6": WrenchSet.points([[0, 0, 0, 0, 0, 0], [500, 0, -300, 0, 0, 0]]),
}


def random_poses(robot: cablekit.CableRobot, n: int, seed: int) -> np.ndarray:
    lo, hi, tilt = REGIONS[robot.name]
    rng = np.random.default_rng(seed)
    q = np.tile(robot.neutral(), (n, 1))
    q[:, :3] = rng.uniform(lo, hi, (n, 3))
    q[:, 3:] += rng.uniform(-tilt, tilt, (n, 3))
    return q


def cable_wrenches(robot: cablekit.CableRobot, q: np.ndarray, vertices: np.ndarray):
    J = robot.platform_geometry(q).jacobian
    g = robot.generalized_gravity(q)
    wg = np.linalg.solve(J.transpose(0, 2, 1), g[..., None])[..., 0]
    return robot.wrench_matrix(q), wg[:, :, None] - vertices.T[None]


def lp_verdicts(W, need, lo, hi) -> np.ndarray:
    from scipy.optimize import linprog

    out = np.empty(len(W), dtype=bool)
    bounds = list(zip(lo, hi))
    for k in range(len(W)):
        ok = True
        for c in need[k].T:
            if linprog(np.zeros(W.shape[2]), A_eq=W[k], b_eq=c, bounds=bounds).status != 0:
                ok = False
                break
        out[k] = ok
    return out


def bench_verdicts(n: int) -> list[tuple[str, float, float, str, bool]]:
    rows = []
    for name in ("cogiro8", "cdpr6"):
        robot = cablekit.load_robot(name)
        q = random_poses(robot, n, seed=21)
        required = REQUIRED[name]
        workspace.evaluate(robot, q[:100], required=required)
        t0 = time.perf_counter()
        res = workspace.evaluate(robot, q, required=required)
        ours = (time.perf_counter() - t0) / n
        W, need = cable_wrenches(robot, q, required.vertices)
        lo, hi = robot.tension_bounds
        t0 = time.perf_counter()
        ref = lp_verdicts(W, need, lo, hi)
        base = (time.perf_counter() - t0) / n
        differ = int((ref != res.feasible).sum())
        acc = f"{differ} of {n} verdicts differ ({100 * ref.mean():.0f} % feasible)"
        rows.append((f"{name} verdicts, {n} poses", ours, base, acc, differ == 0))
    return rows


def bench_margin(n: int) -> tuple[str, float, float, str, bool]:
    from scipy.spatial import ConvexHull

    robot = cablekit.load_robot("cogiro8")
    q = random_poses(robot, n, seed=22)
    required = WrenchSet.box([-30, 0, -30, 0, 0, 0], [30, 0, 30, 0, 0, 0])
    t0 = time.perf_counter()
    res = workspace.evaluate(robot, q, required=required)
    ours = (time.perf_counter() - t0) / n
    W, need = cable_wrenches(robot, q, required.vertices)
    lo, hi = robot.tension_bounds
    corners = np.array(list(itertools.product(*zip(lo, hi))))
    ref = np.empty(n)
    t0 = time.perf_counter()
    for k in range(n):
        eq = ConvexHull(corners @ W[k].T).equations
        ref[k] = np.min(-eq[:, -1] - (eq[:, :-1] @ need[k]).max(axis=1))
    base = (time.perf_counter() - t0) / n
    err = float(np.max(np.abs(res.margin - ref)) / hi.max())
    acc = f"max |margin - hull| / t_max = {err:.1e}"
    return (f"cogiro8 margin, {n} poses", ours, base, acc, err <= 1e-6)


def _peak_rss(pid: int) -> int:
    """The high-water mark of a process's resident memory so far (VmHWM) [bytes], 0 if gone."""
    try:
        with open(f"/proc/{pid}/status") as status:
            for line in status:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 0


def run_grid(step: float, workers: int, out: Path) -> dict[str, float]:
    """One ``cablekit workspace`` run in a subprocess; wall time and peak RSS.

    ``peak_mb`` is exact: ``wait4`` reports the largest RSS of the command and
    of every process it reaped. ``worker_mb`` is the largest of the command's
    descendants, each read as its kernel high-water mark (VmHWM) every
    :data:`SAMPLE_PERIOD` (a worker peaks in its first task).
    """
    shutil.rmtree(out, ignore_errors=True)
    cmd = [str(CABLEKIT), "workspace", "cogiro8", "--box", "-7", "7", "-5", "5", "0.5", "5",
           "--step", str(step), "--workers", str(workers), "--out", str(out)]  # fmt: skip
    peaks: dict[int, int] = {}
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    stop = threading.Event()

    def sample() -> None:
        root = psutil.Process(proc.pid)
        while not stop.wait(SAMPLE_PERIOD):
            try:
                family = root.children(recursive=True)
            except psutil.NoSuchProcess:
                return
            for p in family:
                peaks[p.pid] = max(peaks.get(p.pid, 0), _peak_rss(p.pid))

    thread = threading.Thread(target=sample, daemon=True)
    thread.start()
    assert proc.stdout is not None
    proc.stdout.read()
    _, status, usage = os.wait4(proc.pid, 0)  # its rusage: the largest RSS in the tree
    proc.returncode = os.waitstatus_to_exitcode(status)
    wall = time.perf_counter() - t0
    stop.set()
    thread.join()
    summary = json.loads((out / "workspace_summary.json").read_text())
    return {
        "wall": wall,
        "compute": summary["seconds"],
        "poses": summary["poses"],
        "peak_mb": usage.ru_maxrss * 1024 / 1e6,  # ru_maxrss is in KiB
        "worker_mb": max(peaks.values(), default=0) / 1e6,
        "fraction": summary["fraction_feasible"],
    }


def around(values: list[float]) -> list[tuple[float, float]]:
    """Each 2-worker run (odd index) with the mean of the 1-worker runs just before and after it."""
    return [(0.5 * (values[k - 1] + values[k + 1]), values[k]) for k in range(1, len(values), 2)]


def fixed_cost(walls: list[tuple[float, float]], tiny: list[float]) -> None:
    """Workload 4: what a one-chunk grid costs, and the speed-up of the rest of the grid runs.

    ``walls`` are the grid runs as :func:`around` pairs them; ``tiny[k]`` is the
    one-chunk run made right after grid run ``k`` with its workers (1, 2, 1, ...),
    so both see the machine at the same speed.
    """
    fixed = {1: statistics.median(tiny[0::2]), 2: statistics.median(tiny[1::2])}
    ratios, ceilings = [], []
    for (one, two), (one_fixed, two_fixed) in zip(walls, around(tiny)):
        ratios.append((one - one_fixed) / (two - two_fixed))
        ceilings.append(one / (two_fixed + (one - one_fixed) / 2))
    print(f"fixed cost of a run (a one-chunk grid after each run): 1 worker {fixed[1]:.2f} s, "
          f"2 workers {fixed[2]:.2f} s (medians)")  # fmt: skip
    print(f"the rest of the runs: speed-up {statistics.median(ratios):.2f}x, median of "
          f"{', '.join(f'{x:.2f}' for x in ratios)}; were it 2.00x, the speed-up of the "
          f"runs would be {statistics.median(ceilings):.2f}x")  # fmt: skip


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="1000 LP poses, 50 hull poses")
    parser.add_argument("--big", action="store_true", help="also the 1e7-pose grid")
    parser.add_argument(
        "--pairs", type=int, metavar="N",
        help="2-worker runs, each between two 1-worker runs (default 3; 1 with --quick)",
    )  # fmt: skip
    args = parser.parse_args()
    rows = bench_verdicts(1000 if args.quick else 10_000)
    rows.append(bench_margin(50 if args.quick else 200))
    print(f"{'workload':34} {'ours':>12} {'baseline':>12} {'ratio':>8}  accuracy")
    met = total = 0
    for label, ours, base, acc, ok in rows:
        print(f"{label:34} {ours * 1e6:9.1f} us {base * 1e6:9.1f} us {base / ours:7.0f}x  {acc}")
        met, total = met + ok, total + 1
    tmp = Path(tempfile.mkdtemp(prefix="bench_workspace_"))
    try:
        # 1 and 2 workers alternate (1, 2, 1, ...): this machine's speed drifts by
        # 10-30 % over minutes, so each 2-worker run is compared with the mean of
        # the 1-worker runs just before and after it, and the median ratio is quoted
        pairs = args.pairs or (1 if args.quick else 3)
        order = [1, 2] * pairs + [1]
        runs: list[tuple[float, int, dict[str, float]]] = []
        tiny: list[float] = []  # the one-chunk run after each 1e6-pose run (workload 4)
        print(f"\n{'grid run (cogiro8 straight)':34} {'poses':>9} {'wall':>8} {'compute':>8} "
              f"{'poses/s':>9} {'peak':>8} {'worker':>8}")  # fmt: skip
        grids = [(GRID_STEP, w) for w in order] + [(BIG_STEP, w) for w in (2, 1) if args.big]
        for k, (step, workers) in enumerate(grids):
            r = run_grid(step, workers, tmp / f"run{k}")
            runs.append((step, workers, r))
            if step == GRID_STEP:
                tiny.append(run_grid(FIXED_STEP, workers, tmp / f"fixed{k}")["wall"])
            print(f"{f'step {step} m, {workers} worker(s)':34} {r['poses']:9.3g} "
                  f"{r['wall']:7.1f}s {r['compute']:7.1f}s {r['poses'] / r['compute']:9.3g} "
                  f"{r['peak_mb']:6.0f}MB {r['worker_mb']:6.0f}MB")  # fmt: skip
        grid_runs = [r for _, _, r in runs[: len(order)]]
        walls = around([r["wall"] for r in grid_runs])
        ratios = [one / two for one, two in walls]
        compute_ratios = [one / two for one, two in around([r["compute"] for r in grid_runs])]
        speedup = statistics.median(ratios)
        print(f"speed-up 1 -> 2 workers (wall): {speedup:.2f}x, median of "
              f"{', '.join(f'{x:.2f}' for x in ratios)} (target >= 1.7); in the run "
              f"(cluster, tasks, store): {statistics.median(compute_ratios):.2f}x")  # fmt: skip
        two_wall = statistics.median(two for _, two in walls)
        print(f"1e6 poses, 2 workers: {two_wall:.1f} s wall, median (target <= 25 s)")
        if args.big:
            big = {w: r["wall"] for step, w, r in runs if step == BIG_STEP}
            print(f"9.96e6 poses: {big[1]:.1f} s / {big[2]:.1f} s, speed-up {big[1] / big[2]:.2f}x "
                  "(one pair)")  # fmt: skip
        fixed_cost(walls, tiny)
        peak = max(r["peak_mb"] for _, _, r in runs)
        print(f"peak RSS of any process: {peak:.0f} MB (target <= 1000 MB)")
        met += (speedup >= 1.7) + (two_wall <= 25) + (peak <= 1000)
        total += 3
        print("note: the machine is shared; compare the per-pose column of the table with "
              "the grid rate to see contention")  # fmt: skip
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"targets met: {met}/{total}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
