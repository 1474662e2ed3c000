"""Benchmark of the cable core: inverse dynamics against competent baselines, one table.

Workloads (the targets of docs/benchmarks.md, 2 cores, medians after a warm-up):

1. cdpr6 catenary inverse dynamics over the seed circle (629 poses), batched,
   against three per-pose scipy baselines on the same physics (the model's
   ``state``, Pinocchio's geometry and rnea, the straight-line start):
   ``root(method="hybr")`` with the exact Jacobian (the best one), SLSQP on
   ||r||^2 / ||tau||^2 with the exact gradient, and SLSQP with
   finite-difference gradients (the method of Yan & Shang 2015). Their geometry,
   rnea and straight-line start are computed batched (vectorised) and their
   cost is added per pose; each cable's map J^T [I; [lever]x] is folded
   into one ``(nv, 3 m)`` matrix per pose, so an evaluation is one
   ``state`` and two small products (``np.cross`` per evaluation made
   root-hybr ~1.5x slower: 0.82 instead of 0.54 ms/pose).
2. cdpr6 straight inverse dynamics over the circle, batched, against a
   vectorised numpy solve (``cable_jacobian``, ``rnea``, ``np.linalg.solve``).
3. One pose per call along the circle: straight (baseline: the same numpy
   solve for one pose), catenary (baseline: root-hybr with its geometry for
   one pose) and catenary with ``start=`` the previous result (baseline:
   root-hybr started from the previous pose's solution).
4. cogiro8 on a 1e5-pose grid (x in [-6, 6], y in [-4.5, 4.5], z in
   [0.5, 4.5] m, zero orientation, v = a = 0), straight cables, bounds
   100...5000 N, run in a subprocess so its peak memory is its own (RSS and
   tracemalloc), against ``qpsolvers.solve_qp`` per pose (every installed
   backend) on a subset of the grid.
5. Latency: 10 000 one-pose straight calls, each timed, BLAS pinned to one
   thread, with and without a pure-Python CPU burner (``burner.py``) on the
   other core: median, p99, p99.9, max (no target).

Each baseline's accuracy is printed beside its time: the largest relative
difference of its tensions from ours and its relative residual
||sum J^T F - tau|| / ||tau||. The script always exits 0 (benchmarks
report, they do not fail CI); the last line counts the targets met.

Run: ``python benchmarks/bench_core.py [--quick]``.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import resource
import statistics
import subprocess
import sys
import time
import tracemalloc
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import qpsolvers  # noqa: E402
import timing  # noqa: E402
from scipy.optimize import minimize, root  # noqa: E402
from timing import median_time  # noqa: E402

import cablekit  # noqa: E402
from cablekit.control import inverse_dynamics  # noqa: E402
from cablekit.kinematics.cables import Catenary  # noqa: E402
from cablekit.reproduce.cdpr import seed_trajectory  # noqa: E402

#: Our own solutions must balance the dynamics to this relative residual [-].
OURS_TOL = 1e-9
#: cogiro8 grid: points along x, y, z (50 * 40 * 50 = 1e5 poses).
GRID_SHAPE = (50, 40, 50)
#: cogiro8 tension bounds of the grid workload [N].
GRID_BOUNDS = (100.0, 5000.0)
#: SLSQP's box on the chord tensions [N] (the paper's).
SLSQP_BOUNDS = (0.0, 1e5)


# ---------------------------------------------------------------------------
# The per-pose baselines (same physics as ours: the model's ``state``)


class Pose(NamedTuple):
    """One pose of a platform robot, as a per-pose solver needs it.

    Attributes:
        anchor: ``(m, 3)`` anchors [m].
        attach: ``(m, 3)`` attachment points [m].
        gen: ``(m, nv, 3)`` per cable, J^T [I; [lever_i]x]: the generalized
            force of a force at its attachment [-, m].
        flat: ``(nv, 3 m)`` the same, side by side (``flat @ F.ravel()``).
        tau: ``(nv,)`` generalized forces from rnea [N, N m].
        straight: ``(m,)`` straight-line tensions [N] (the start).
    """

    anchor: np.ndarray
    attach: np.ndarray
    gen: np.ndarray
    flat: np.ndarray
    tau: np.ndarray
    straight: np.ndarray


def poses(robot: Any, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> list[Pose]:
    """Geometry, rnea and the straight-line solution of a batch, vectorised."""
    geo = robot.platform_geometry(q)
    tau = robot.rnea(q, v, a)
    n, m, _ = geo.attach.shape
    x, y, z = np.moveaxis(geo.lever, -1, 0)
    skew = np.zeros((n, m, 3, 3))
    skew[..., 0, 1], skew[..., 0, 2], skew[..., 1, 2] = -z, y, -x
    skew[..., 1, 0], skew[..., 2, 0], skew[..., 2, 1] = z, -y, x
    jt = geo.jacobian.transpose(0, 2, 1)[:, None]  # (n, 1, nv, 6)
    gen = jt[..., :3] + jt[..., 3:] @ skew  # (n, m, nv, 3)
    u = geo.anchor - geo.attach
    u /= np.linalg.norm(u, axis=-1, keepdims=True)
    w = (gen @ u[..., None])[..., 0].transpose(0, 2, 1)  # (n, nv, m)
    straight = np.linalg.solve(w, tau[..., None])[..., 0]
    flat = gen.transpose(0, 2, 1, 3).reshape(n, -1, 3 * m)
    return [Pose(geo.anchor, geo.attach[k], gen[k], flat[k], tau[k], straight[k]) for k in range(n)]


def residual_jacobian(model: Any, pose: Pose, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """r(p) = J^T [sum F_i; sum lever_i x F_i] - tau and dr/dp ``(nv, m)``."""
    s = model.state(pose.anchor, pose.attach, p)
    return pose.flat @ s.force.ravel() - pose.tau, (pose.gen @ s.dforce[..., None])[..., 0].T


def root_hybr(model: Any, pose: Pose, start: np.ndarray | None = None) -> tuple[np.ndarray, int]:
    """Per-pose ``scipy.optimize.root`` (hybr), exact Jacobian: chord tensions [N], evaluations."""
    p0 = pose.straight if start is None else start
    sol = root(
        lambda p: residual_jacobian(model, pose, p),
        p0,
        jac=True,
        method="hybr",
        options={"xtol": 1e-13},
    )
    return np.asarray(sol.x), int(sol.nfev)


def slsqp(model: Any, pose: Pose, exact: bool) -> tuple[np.ndarray, int]:
    """SLSQP on f = ||r||^2 / ||tau||^2, bounds 0...1e5 N: chord tensions [N], evaluations.

    With the exact gradient 2 (dr/dp)^T r / ||tau||^2 the variables are
    scaled by the straight-line tensions (x = p / t_straight, so BFGS starts
    from a well-scaled identity: 19 iterations instead of 119); with
    finite-difference gradients (scipy's default, the seed paper's method)
    they are the chord tensions themselves, as in the paper (scaled, its
    forward differences stall at a residual of ~1e-6).
    """
    scale2 = float(pose.tau @ pose.tau)
    floor = 2.0 * model.minimum_parameter(pose.anchor, pose.attach)  # keep the state defined
    unit = np.abs(pose.straight) if exact else np.ones_like(pose.straight)

    def objective(x: np.ndarray) -> Any:
        r, jac = residual_jacobian(model, pose, np.maximum(x * unit, floor))
        f = float(r @ r) / scale2
        return (f, 2.0 * (jac * unit).T @ r / scale2) if exact else f

    sol = minimize(
        objective,
        pose.straight / unit,
        jac=exact,
        method="SLSQP",
        bounds=[(SLSQP_BOUNDS[0] / u, SLSQP_BOUNDS[1] / u) for u in unit],
        options={"ftol": 1e-22, "maxiter": 500},
    )
    return np.maximum(np.asarray(sol.x) * unit, floor), int(sol.nfev)


def accuracy(model: Any, pose: Pose, p: np.ndarray, ours: np.ndarray) -> tuple[float, float]:
    """Largest relative tension difference from ``ours`` and the relative residual."""
    s = model.state(pose.anchor, pose.attach, p)
    r, _ = residual_jacobian(model, pose, p)
    diff = float(np.max(np.abs(s.tension - ours) / np.abs(ours)))
    return diff, float(np.linalg.norm(r) / np.linalg.norm(pose.tau))


class Measured(NamedTuple):
    """A baseline's per-pose median time [s] and evaluations, worst accuracy over its poses."""

    time: float
    diff: float
    residual: float
    poses: int
    evals: float


def per_pose(
    solve: Callable[[Pose], tuple[np.ndarray, int]],
    model: Any,
    items: list[tuple[Pose, np.ndarray]],
    setup: float,
) -> Measured:
    """Time ``solve`` on each (pose, our tensions) once; add ``setup`` [s/pose]."""
    solve(items[0][0])  # warm-up
    times, diffs, res, evals = [], [], [], []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for pose, ours in items:
            t0 = time.perf_counter()
            p, nfev = solve(pose)
            times.append(time.perf_counter() - t0)
            d, r = accuracy(model, pose, p, ours)
            diffs.append(d)
            res.append(r)
            evals.append(nfev)
    return Measured(
        statistics.median(times) + setup, max(diffs), max(res), len(items), statistics.median(evals)
    )


def call_times(calls: Callable[[], list[float]], repeat: int) -> float:
    """Median of the individual call times [s] collected over ``repeat`` passes."""
    calls()  # warm-up
    times: list[float] = []
    for _ in range(repeat):
        times += calls()
    return statistics.median(times)


# ---------------------------------------------------------------------------
# The table


class Row(NamedTuple):
    """One line of the table; ``ok`` None for lines without a target."""

    workload: str = ""
    ours: str = ""
    resid: str = ""
    target: str = ""
    baseline: str = ""
    time: str = ""
    diff: str = ""
    base_resid: str = ""
    ratio: str = ""
    ok: bool | None = None


HEADER = Row(
    "workload",
    "ours (median)",
    "resid",
    "target",
    "baseline",
    "time",
    "max dT/T",
    "resid",
    "ratio",
)


def _us(seconds: float) -> str:
    if not np.isfinite(seconds):
        return "n/a"
    us = 1e6 * seconds
    return f"{us:.1f} us" if us < 1e4 else f"{us / 1e3:.1f} ms"


def _e(x: float) -> str:
    return f"{x:.1e}" if np.isfinite(x) else "n/a"


def print_table(rows: list[Row]) -> None:
    """Rows in aligned columns, the verdict last."""
    timing.print_table(HEADER, rows)


# ---------------------------------------------------------------------------
# Workloads 1-3: cdpr6 on the seed circle


def _each(calls: range, fn: Callable[[int], object]) -> list[float]:
    """Time ``fn(k)`` for each k [s]."""
    out = []
    for k in calls:
        t0 = time.perf_counter()
        fn(k)
        out.append(time.perf_counter() - t0)
    return out


def bench_cdpr6(quick: bool, notes: list[str]) -> list[Row]:
    robot = cablekit.load_robot("cdpr6")
    model = Catenary.from_cables(robot.cables)
    _, q, v, a = seed_trajectory()
    n = len(q)
    repeat = 5 if quick else 21
    rows: list[Row] = []

    # the baselines' geometry, rnea and straight-line start: vectorised, cost per pose added
    setup_batch = median_time(lambda: poses(robot, q, v, a), repeat=repeat) / n
    all_poses = poses(robot, q, v, a)
    sub = list(range(0, n, n // (10 if quick else 80)))
    sub_fd = sub[:: len(sub) // (4 if quick else 12)]

    # 1. catenary, batched
    cat = inverse_dynamics(robot, q, v, a, "catenary")
    t_cat = median_time(lambda: inverse_dynamics(robot, q, v, a, "catenary"), repeat=repeat) / n
    cat_res = float(np.nanmax(cat.residual))
    cat_ok = bool(cat.feasible.all() and cat_res <= OURS_TOL)
    items = [(all_poses[k], cat.tensions[k]) for k in sub]
    root_b = per_pose(lambda pose: root_hybr(model, pose), model, items, setup_batch)
    slsqp_b = per_pose(lambda pose: slsqp(model, pose, True), model, items, setup_batch)
    items_fd = [(all_poses[k], cat.tensions[k]) for k in sub_fd]
    fd_b = per_pose(lambda pose: slsqp(model, pose, False), model, items_fd, setup_batch)
    rows.append(
        Row(
            f"cdpr6 catenary ID, {n} poses, batched",
            f"{_us(t_cat)}/pose",
            _e(cat_res),
            "<= 12 us/pose",
            ok=cat_ok and t_cat <= 12e-6,
        )
    )
    for label, b, target, need in (
        ("root hybr, exact J", root_b, ">= 60x root-hybr", 60.0),
        ("SLSQP, exact grad", slsqp_b, "", None),
        ("SLSQP, FD grad (paper)", fd_b, ">= 400x SLSQP-FD", 400.0),
    ):
        ratio = b.time / t_cat
        rows.append(
            Row(
                target=target,
                baseline=f"{label} ({b.poses} poses, {b.evals:.0f} ev)",
                time=f"{_us(b.time)}/pose",
                diff=_e(b.diff),
                base_resid=_e(b.residual),
                ratio=f"{ratio:.0f}x",
                ok=None if need is None else cat_ok and ratio >= need,
            )
        )
    # what every batched inverse dynamics pays before any cable model: Pinocchio's
    # platform geometry and rnea, one call per pose (they have no batched form)
    floor = (
        median_time(lambda: (robot.platform_geometry(q), robot.rnea(q, v, a)), repeat=repeat) / n
    )
    rows.append(
        Row(
            "floor: Pinocchio geometry + rnea",
            f"{_us(floor)}/pose",
            baseline="root hybr / floor: the largest ratio",
            ratio=f"{root_b.time / floor:.0f}x",
        )
    )
    notes.append(
        f"the floor is {_us(floor)}/pose of Pinocchio calls (platform geometry, rnea) that "
        f"batched catenary ID makes before any cable math; with a free catenary solve the "
        f"ratio to root-hybr would be {root_b.time / floor:.0f}x, so >= 60x needs the six "
        f"catenaries' Newton solve in {_us(max(root_b.time / 60 - floor, 0.0))}/pose"
    )
    notes.append(
        f"per-pose baselines include the vectorised geometry + rnea + straight start, "
        f"{_us(setup_batch)}/pose; 'ev' = median residual evaluations per pose"
    )

    # 2. straight, batched
    def numpy_straight(qq: np.ndarray, vv: np.ndarray, aa: np.ndarray) -> tuple[np.ndarray, ...]:
        w = -robot.cable_jacobian(qq).swapaxes(-1, -2)
        tau = robot.rnea(qq, vv, aa)
        return np.linalg.solve(w, tau[..., None])[..., 0], w, tau

    st = inverse_dynamics(robot, q, v, a, "straight")
    t_st = median_time(lambda: inverse_dynamics(robot, q, v, a, "straight"), repeat=repeat) / n
    t_np = median_time(lambda: numpy_straight(q, v, a), repeat=repeat) / n
    t_lin, w, tau = numpy_straight(q, v, a)
    np_diff = float(np.max(np.abs(t_lin - st.tensions) / np.abs(st.tensions)))
    np_res = float(
        np.max(
            np.linalg.norm(np.einsum("nvm,nm->nv", w, t_lin) - tau, axis=1)
            / np.linalg.norm(tau, axis=1)
        )
    )
    st_res = float(np.nanmax(st.residual))
    st_ok = bool(st.feasible.all() and st_res <= OURS_TOL)
    rows.append(
        Row(
            f"cdpr6 straight ID, {n} poses, batched",
            f"{_us(t_st)}/pose",
            _e(st_res),
            "<= 8 us/pose",
            "numpy: cable_jacobian, rnea, solve",
            f"{_us(t_np)}/pose",
            _e(np_diff),
            _e(np_res),
            f"{t_np / t_st:.1f}x",
            st_ok and t_st <= 8e-6,
        )
    )

    # 3. one pose per call along the circle (median of the individual calls)
    passes = 1 if quick else 3
    idx = range(0, n, 3 if quick else 1)
    t1 = call_times(
        lambda: _each(idx, lambda k: inverse_dynamics(robot, q[k], v[k], a[k], "straight")),
        passes,
    )
    t1_np = call_times(lambda: _each(idx, lambda k: numpy_straight(q[k], v[k], a[k])), passes)
    rows.append(
        Row(
            "cdpr6 one pose a call, straight",
            _us(t1),
            _e(st_res),
            "<= 40 us",
            "numpy solve, one pose",
            _us(t1_np),
            _e(np_diff),
            _e(np_res),
            f"{t1_np / t1:.1f}x",
            st_ok and t1 <= 40e-6,
        )
    )
    t1_cat = call_times(
        lambda: _each(idx, lambda k: inverse_dynamics(robot, q[k], v[k], a[k], "catenary")),
        passes,
    )
    chain = [inverse_dynamics(robot, q[0], v[0], a[0], "catenary")]

    def follow(k: int) -> None:
        chain.append(inverse_dynamics(robot, q[k], v[k], a[k], "catenary", start=chain[-1]))

    def along() -> list[float]:
        del chain[1:]
        return _each(range(1, n), follow)

    t1_chain = call_times(along, passes)
    chain_res = max(float(s.residual[0]) for s in chain)
    chain_ok = all(bool(s.feasible[0]) for s in chain) and chain_res <= OURS_TOL
    chain_diff = max(
        float(np.max(np.abs(s.tensions[0] - cat.tensions[k]) / cat.tensions[k]))
        for k, s in enumerate(chain)
    )
    # one pose a call, a baseline pays the geometry of one pose
    setup_one = call_times(
        lambda: _each(
            range(0, n, 7), lambda k: poses(robot, q[k : k + 1], v[k : k + 1], a[k : k + 1])
        ),
        passes,
    )
    root_one = root_b.time - setup_batch + setup_one
    rows.append(
        Row(
            "cdpr6 one pose a call, catenary",
            _us(t1_cat),
            _e(cat_res),
            "<= 150 us",
            "root hybr, geometry of one pose",
            _us(root_one),
            _e(root_b.diff),
            _e(root_b.residual),
            f"{root_one / t1_cat:.1f}x",
            cat_ok and t1_cat <= 150e-6,
        )
    )
    warm = [k for k in sub if k > 0]
    starts = {id(all_poses[k]): cat.parameters[k - 1] for k in warm}
    root_warm = per_pose(
        lambda pose: root_hybr(model, pose, starts[id(pose)]),
        model,
        [(all_poses[k], cat.tensions[k]) for k in warm],
        setup_one,
    )
    rows.append(
        Row(
            "  ... start= previous result",
            _us(t1_chain),
            _e(chain_res),
            "<= 110 us",
            f"root hybr from previous pose ({root_warm.evals:.0f} ev)",
            _us(root_warm.time),
            _e(root_warm.diff),
            _e(root_warm.residual),
            f"{root_warm.time / t1_chain:.1f}x",
            chain_ok and t1_chain <= 110e-6,
        )
    )
    # the same chain as a 1 kHz control loop sees it: the circle sampled every 1 ms
    _, qk, vk, ak = seed_trajectory(step=1e-3)
    qk, vk, ak = qk[:n], vk[:n], ak[:n]
    loop = [inverse_dynamics(robot, qk[0], vk[0], ak[0], "catenary")]

    def follow_1khz(k: int) -> None:
        loop.append(inverse_dynamics(robot, qk[k], vk[k], ak[k], "catenary", start=loop[-1]))

    def along_1khz() -> list[float]:
        del loop[1:]
        return _each(range(1, n), follow_1khz)

    t1_loop = call_times(along_1khz, passes)
    loop_ref = inverse_dynamics(robot, qk, vk, ak, "catenary")
    loop_res = max(float(s.residual[0]) for s in loop)
    loop_ok = all(bool(s.feasible[0]) for s in loop) and loop_res <= OURS_TOL
    loop_diff = max(
        float(np.max(np.abs(s.tensions[0] - loop_ref.tensions[k]) / loop_ref.tensions[k]))
        for k, s in enumerate(loop)
    )
    iterations = np.bincount([int(s.iterations[0]) for s in loop[1:]])
    rows.append(
        Row(
            "  ... start=, circle sampled at 1 kHz",
            _us(t1_loop),
            _e(loop_res),
            "<= 110 us",
            "",
            "",
            "",
            "",
            "",
            loop_ok and t1_loop <= 110e-6,
        )
    )
    notes.append(
        f"one-pose calls: geometry + rnea of one pose costs a baseline {_us(setup_one)}; the "
        f"start= chain's tensions differ from the batched solve by up to {_e(chain_diff)} "
        f"(10 Hz circle), {_e(loop_diff)} (1 kHz; Newton iterations per call "
        f"{dict(enumerate(iterations.tolist()))})"
    )
    return rows


# ---------------------------------------------------------------------------
# Workload 4: cogiro8 1e5-pose grid (memory measured in a subprocess)


def grid() -> np.ndarray:
    """The cogiro8 grid: ``(1e5, 6)`` poses, zero orientation [m]."""
    axes = [
        np.linspace(lo, hi, k)
        for (lo, hi), k in zip(((-6.0, 6.0), (-4.5, 4.5), (0.5, 4.5)), GRID_SHAPE, strict=True)
    ]
    xyz = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    q = np.zeros((len(xyz), 6))
    q[:, :3] = xyz
    return q


def _rss_now() -> int:
    """Current resident set size [bytes] (Linux), else the high-water mark."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except OSError:
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def grid_worker(repeat: int) -> None:
    """Run the grid workload in this (fresh) process; print its numbers as JSON.

    Peak memory of the first full call: the RSS high-water mark after it
    minus the RSS just before it (an upper bound, exact when the call sets a
    new high-water mark), and tracemalloc's peak on a second call (numpy's
    allocations, not Pinocchio's).
    """
    robot = cablekit.load_robot("cogiro8")
    q = grid()
    inverse_dynamics(robot, q[:2000], 0.0, 0.0, "straight", GRID_BOUNDS)  # warm-up
    gc.collect()
    before = _rss_now()
    t0 = time.perf_counter()
    sol = inverse_dynamics(robot, q, 0.0, 0.0, "straight", GRID_BOUNDS)
    times = [time.perf_counter() - t0]
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    feasible = int(sol.feasible.sum())
    resid = float(np.nanmax(np.where(sol.feasible, sol.residual, np.nan), initial=0.0))
    result = sum(x.nbytes for x in sol if isinstance(x, np.ndarray))
    del sol
    gc.collect()
    tracemalloc.start()
    inverse_dynamics(robot, q, 0.0, 0.0, "straight", GRID_BOUNDS)
    traced = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    for _ in range(repeat):
        t0 = time.perf_counter()
        inverse_dynamics(robot, q, 0.0, 0.0, "straight", GRID_BOUNDS)
        times.append(time.perf_counter() - t0)
    out = {
        "poses": len(q),
        "time": statistics.median(times),
        "rss_delta": peak - before,
        "traced": traced,
        "result": result,
        "feasible": feasible,
        "residual": resid,
    }
    print(json.dumps(out))


def bench_grid(quick: bool, notes: list[str]) -> list[Row]:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--grid-worker", "1" if quick else "4"]
    run = subprocess.run(cmd, capture_output=True, text=True, cwd=HERE.parent)
    name = f"cogiro8 {np.prod(GRID_SHAPE):.0e}-pose grid, straight, 100..5000 N"
    if run.returncode:
        tail = (run.stderr.strip().splitlines() or ["(no output)"])[-1]
        notes.append(f"grid worker failed (exit {run.returncode}): {tail}")
        return [
            Row(name, "failed", target="<= 30 us/pose", ok=False),
            Row(target="<= 200 MB peak", ok=False),
        ]
    res = json.loads(run.stdout.strip().splitlines()[-1])
    n, t_ours = res["poses"], res["time"] / res["poses"]
    mem = max(res["rss_delta"], res["traced"]) / 1e6
    notes.append(
        f"grid: {res['feasible']}/{n} poses feasible; peak memory judged on max(RSS delta, "
        f"tracemalloc peak); the result itself holds {res['result'] / 1e6:.0f} MB"
    )

    # baseline: qpsolvers per pose on a random subset; vectorised geometry and rnea
    robot = cablekit.load_robot("cogiro8")
    q = grid()
    pick = np.random.default_rng(0).choice(n, 100 if quick else 400, replace=False)
    sub = q[np.sort(pick)]
    ours = inverse_dynamics(robot, sub, 0.0, 0.0, "straight", GRID_BOUNDS)
    zero = np.zeros((len(sub), robot.nv))

    def setup() -> tuple[np.ndarray, np.ndarray]:
        return -robot.cable_jacobian(sub).transpose(0, 2, 1), robot.rnea(sub, zero, zero)

    t_setup = median_time(setup, repeat=5) / len(sub)
    w, tau = setup()
    m = robot.num_cables
    P, c = 2.0 * np.eye(m), np.zeros(m)
    lb, ub = np.full(m, GRID_BOUNDS[0]), np.full(m, GRID_BOUNDS[1])
    rows = [
        Row(
            name,
            f"{_us(t_ours)}/pose",
            _e(res["residual"]),
            "<= 30 us/pose",
            ok=res["residual"] <= OURS_TOL and t_ours <= 30e-6,
        ),
        Row(
            "",
            f"RSS +{res['rss_delta'] / 1e6:.0f} MB, tracemalloc {res['traced'] / 1e6:.0f} MB",
            target="<= 200 MB peak",
            ok=mem <= 200.0,
        ),
    ]
    for solver in qpsolvers.available_solvers:
        kw: dict[str, Any] = {}
        if solver == "osqp":
            kw = {"eps_abs": 1e-10, "eps_rel": 1e-10, "polishing": True}
        elif solver == "proxqp":
            kw = {"eps_abs": 1e-10}
        times, xs = [], []
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            qpsolvers.solve_qp(P, c, A=w[0], b=tau[0], lb=lb, ub=ub, solver=solver, **kw)
            for k in range(len(sub)):
                t0 = time.perf_counter()
                x = qpsolvers.solve_qp(P, c, A=w[k], b=tau[k], lb=lb, ub=ub, solver=solver, **kw)
                times.append(time.perf_counter() - t0)
                xs.append(np.full(m, np.nan) if x is None else x)
        x = np.array(xs)
        both = ours.feasible & np.isfinite(x).all(axis=1)
        diff = np.max(np.abs(x[both] - ours.tensions[both]) / ours.tensions[both], initial=0.0)
        resid = np.linalg.norm(np.einsum("nvm,nm->nv", w[both], x[both]) - tau[both], axis=1)
        resid = np.max(resid / np.linalg.norm(tau[both], axis=1), initial=0.0)
        t_base = statistics.median(times) + t_setup
        solved = int(np.isfinite(x).all(axis=1).sum())
        rows.append(
            Row(
                baseline=f"qpsolvers {solver} ({solved}/{len(sub)} solved, ours "
                f"{int(ours.feasible.sum())})",
                time=f"{_us(t_base)}/pose",
                diff=_e(float(diff)),
                base_resid=_e(float(resid)),
                ratio=f"{t_base / t_ours:.1f}x",
            )
        )
    return rows


# ---------------------------------------------------------------------------
# Workload 5: latency of one-pose calls with a CPU burner on the other core


def bench_latency(quick: bool, notes: list[str]) -> list[Row]:
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # reported, not fatal
        threadpool_limits = None
    robot = cablekit.load_robot("cdpr6")
    _, q, v, a = seed_trajectory()
    calls = 2000 if quick else 10_000
    n = len(q)
    cpus = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    pinned = len(cpus) >= 2

    def loop() -> np.ndarray:
        out = np.empty(calls)
        for i in range(calls):
            k = i % n
            t0 = time.perf_counter_ns()
            inverse_dynamics(robot, q[k], v[k], a[k], "straight")
            out[i] = time.perf_counter_ns() - t0
        return out * 1e-9

    def measured() -> np.ndarray:
        if pinned:
            os.sched_setaffinity(0, {cpus[0]})
        try:
            if threadpool_limits is None:
                return loop()
            with threadpool_limits(1):
                return loop()
        finally:
            if pinned:
                os.sched_setaffinity(0, cpus)

    for k in range(200):  # warm-up
        inverse_dynamics(robot, q[k], v[k], a[k], "straight")
    quiet = measured()
    cmd = [sys.executable, str(HERE / "burner.py"), "--seconds", "300"]
    if pinned:
        cmd += ["--cpu", str(cpus[1])]
    burner = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)
    try:
        assert burner.stdout is not None
        burner.stdout.readline()  # "ready": it spins
        loaded = measured()
    finally:
        burner.terminate()
        try:
            burner.wait(5)
        except subprocess.TimeoutExpired:
            burner.kill()
            burner.wait()
    rows = []
    for label, x in (("quiet", quiet), ("CPU burner", loaded)):
        med, p99, p999 = 1e6 * np.percentile(x, [50, 99, 99.9])
        rows.append(
            Row(
                f"{calls} one-pose straight calls, {label}",
                f"p50 {med:.1f}, p99 {p99:.1f}, p99.9 {p999:.1f}, max {1e6 * x.max():.0f} us",
                target="report",
                ratio=f"p99/p50 {p99 / med:.1f}",
            )
        )
    notes.append(
        "latency: "
        + ("BLAS threads 1 (threadpoolctl)" if threadpool_limits else "threadpoolctl missing")
        + (f", calls pinned to CPU {cpus[0]}, burner to CPU {cpus[1]}" if pinned else "")
    )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer poses and repeats (< 60 s)")
    parser.add_argument("--grid-worker", type=int, metavar="REPEAT", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.grid_worker is not None:
        grid_worker(args.grid_worker)
        return
    start = time.perf_counter()
    notes: list[str] = []
    rows = bench_cdpr6(args.quick, notes)
    rows += bench_grid(args.quick, notes)
    rows += bench_latency(args.quick, notes)
    print(f"== cable core ({'quick' if args.quick else 'full'} run, {os.cpu_count()} CPUs)")
    print_table(rows)
    print("\n".join(f"  note: {line}" for line in notes))
    checks = [r.ok for r in rows if r.ok is not None]
    print(f"targets met: {sum(checks)}/{len(checks)} ({time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main()
