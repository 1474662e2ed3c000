"""The two integrators over the output times: the fixed-step theta method and solve_ivp."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.integrate
from numpy.typing import NDArray

from cablekit.arrays import FloatArray
from cablekit.control.simulation.cables import Stop
from cablekit.control.simulation.dynamics import Dynamics
from cablekit.control.simulation.result import SimulationStatus

#: Implicit solvers among scipy's: they get the analytic Jacobian of the dynamics.
_IMPLICIT = ("Radau", "BDF", "LSODA")


class Run(NamedTuple):
    """The states reached at the output times and how the run ended."""

    q: FloatArray  # (reached, nq) [m, rad]
    v: FloatArray  # (reached, nv) [m/s, rad/s]
    reached: int  # output samples reached
    steps: int  # integration steps taken
    reason: str  # "" or why the run ended early
    status: SimulationStatus


def run_fixed(
    dyn: Dynamics,
    times: FloatArray,
    counts: NDArray[np.int_],
    theta: float,
    q: FloatArray,
    v: FloatArray,
) -> Run:
    """``counts[j]`` theta steps over each output interval j from (q, v) at ``times[0]``."""
    n = len(times)
    qs, vs = np.empty((n, len(q))), np.empty((n, len(v)))
    qs[0], vs[0] = q, v
    steps = 0
    for j in range(n - 1):
        h = float(times[j + 1] - times[j]) / int(counts[j])
        for i in range(int(counts[j])):
            time = float(times[j]) + i * h
            try:
                q, v = dyn.step(j, time, h, theta, q, v)
            except Stop as exc:
                end = j if i == 0 else j + 1  # sample j is the state that failed when i == 0
                return Run(qs[:end], vs[:end], end, steps, f"t = {time:.9g} s: {exc}", exc.status)
            steps += 1
            if not (np.isfinite(q).all() and np.isfinite(v).all()):
                reason = f"t = {time + h:.9g} s: the motion diverged (non-finite q or v)"
                return Run(
                    qs[: j + 1], vs[: j + 1], j + 1, steps, reason, SimulationStatus.DIVERGED
                )
        qs[j + 1], vs[j + 1] = q, v
    return Run(qs, vs, n, steps, "", SimulationStatus.OK)


def run_ivp(
    dyn: Dynamics,
    times: FloatArray,
    ivp_method: str,
    rtol: float,
    atol: float,
    q: FloatArray,
    v: FloatArray,
) -> Run:
    """Scipy's ``ivp_method`` from (q, v) at ``times[0]``, sampled by its dense output."""
    nv = len(v)

    def rhs(time: float, y: FloatArray) -> FloatArray:
        a = dyn.acceleration(time, y[:nv], y[nv:])
        return np.concatenate([y[nv:], a])

    solver_class = getattr(scipy.integrate, ivp_method)
    extra = {"jac": dyn.jacobian} if ivp_method in _IMPLICIT else {}
    n = len(times)
    ys = np.empty((n, 2 * nv))
    ys[0] = np.concatenate([q, v])
    reached, steps, reason, status = 1, 0, "", SimulationStatus.OK
    try:
        solver = solver_class(
            rhs, float(times[0]), ys[0], float(times[-1]), rtol=rtol, atol=atol, **extra
        )
        while reached < n:
            message = solver.step()
            steps += 1
            if solver.status == "failed":
                reason = f"t = {solver.t:.9g} s: {ivp_method} failed: {message}"
                status = SimulationStatus.SOLVER_FAILED
                break
            k = int(np.searchsorted(times, solver.t, side="right"))
            if k > reached:
                ys[reached:k] = solver.dense_output()(times[reached:k]).T
                reached = k
            if not np.isfinite(solver.y).all():
                reason = f"t = {solver.t:.9g} s: the motion diverged (non-finite q or v)"
                status = SimulationStatus.DIVERGED
                break
    except Stop as exc:
        reason, status = f"{exc}", exc.status
    return Run(ys[:reached, :nv].copy(), ys[:reached, nv:].copy(), reached, steps, reason, status)
