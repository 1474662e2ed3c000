"""Cable interference (control.interference) against brute-force references."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize
from scipy.spatial import Delaunay

from cablekit.control.interference import interference
from cablekit.errors import ConfigurationError
from cablekit.robots import load_robot


def _poses(robot, n: int, seed: int) -> np.ndarray:  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(seed)
    q = np.tile(robot.neutral(), (n, 1))
    q[:, :3] = rng.uniform((-6.0, -4.0, 0.5), (6.0, 4.0, 5.0), (n, 3))
    q[:, 3:] += rng.uniform(-0.6, 0.6, (n, 3))
    return q


def _exact_distance(a1, b1, a2, b2) -> float:  # type: ignore[no-untyped-def]
    """min over s, t in [0, 1] of |a1 + s (b1 - a1) - a2 - t (b2 - a2)|: a convex problem."""

    def f(x: np.ndarray) -> float:
        d = a1 + x[0] * (b1 - a1) - a2 - x[1] * (b2 - a2)
        return float(d @ d)

    best = minimize(f, [0.5, 0.5], bounds=[(0, 1), (0, 1)], method="L-BFGS-B", tol=1e-16)
    return float(np.sqrt(max(best.fun, 0.0)))  # convex in (s, t): one start finds the minimum


def test_cable_distances_and_platform_crossings_match_brute_force() -> None:
    robot = load_robot("cogiro8")
    qs = _poses(robot, 15, 3)
    res = interference(robot, qs)
    geo = robot.platform_geometry(qs, jacobian=False)
    crossings = 0
    for k in range(len(qs)):
        A, B = geo.anchor, geo.attach[k]
        pairs = [(a, b) for a in range(8) for b in range(a + 1, 8)]
        brute = min(_exact_distance(A[a], B[a], A[b], B[b]) for a, b in pairs)
        assert res.cable_distance[k] == pytest.approx(brute, abs=1e-7)
        hull = Delaunay(B)
        t = np.linspace(1e-4, 1.0, 2000)[:, None]
        for c in range(8):
            inside = (hull.find_simplex(B[c] + t * (A[c] - B[c])) >= 0).any()
            assert res.through_platform[k, c] == inside, (k, c)
            crossings += int(inside)
    assert crossings > 0  # the sample has cables through the platform (a real check)
    assert (res.clear == ~res.through_platform.any(axis=1)).all()  # clearance 0


def test_clearance_and_bad_input() -> None:
    robot = load_robot("cogiro8")
    q = robot.neutral()
    res = interference(robot, q, clearance=10.0)  # 10 m: every pose too close
    assert not res.clear[0] and res.cable_distance[0] < 10.0
    with pytest.raises(ConfigurationError, match="clearance"):
        interference(robot, q, clearance=-1.0)
    with pytest.raises(ConfigurationError, match="platform robot"):
        interference(load_robot("arm8"), load_robot("arm8").neutral())
