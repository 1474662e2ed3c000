"""What a scene needs to know about the cables: their tensions and their drawn shapes."""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from cablekit.arrays import FloatArray
from cablekit.control.tension_distribution import TensionDistributor
from cablekit.errors import CablekitError, ViewerError
from cablekit.robots import CableRobot

__all__ = ["CableDrawing", "check_cable_points", "heavy_cables", "static_tensions"]


def static_tensions(robot: CableRobot, qs: ArrayLike) -> FloatArray:
    """Tensions that hold ``robot`` still against gravity at each of ``qs`` [N].

    Solves -J(q)^T t = g(q) (J the cable length Jacobian, g Pinocchio's
    generalized gravity) for the minimum-norm t within the spec's bounds;
    where no such t exists the unbounded minimum-norm tensions are returned
    (the colour scale marks negative ones).

    Returns:
        ``(n, m)`` tensions for ``qs`` of shape ``(n, nq)``.
    """
    q2, _ = robot.check_configuration(qs)
    if robot.num_cables == 0:
        return np.zeros((len(q2), 0))
    lo, hi = robot.tension_bounds
    solver = TensionDistributor(robot.num_cables, lo, hi, cable_names=robot.cable_names)
    jac = robot.cable_jacobian(q2)
    gravity = robot.generalized_gravity(q2)
    return np.asarray(solver.solve(-np.transpose(jac, (0, 2, 1)), gravity).tensions)


def check_cable_points(
    robot: CableRobot, cable_points: Sequence[ArrayLike], frames: int
) -> list[FloatArray]:
    """Validate per-cable polylines: returns each as ``(frames, k, 3)``.

    Raises:
        ViewerError: Wrong number of cables, shapes, or non-finite points.
    """
    if len(cable_points) != robot.num_cables:
        raise ViewerError(
            f"{robot.name}: cable_points has {len(cable_points)} polylines; the robot has "
            f"{robot.num_cables} cables ({', '.join(robot.cable_names)})"
        )
    out = []
    for name, pts in zip(robot.cable_names, cable_points):
        arr = np.asarray(pts, dtype=float)
        if arr.ndim == 2:
            arr = arr[None]
        if arr.ndim != 3 or arr.shape[0] != frames or arr.shape[2] != 3 or arr.shape[1] < 2:
            raise ViewerError(
                f"{robot.name}: cable {name!r} points have shape {np.shape(pts)}; valid: "
                f"(k, 3) or ({frames}, k, 3) with k >= 2"
            )
        if not np.isfinite(arr).all():
            raise ViewerError(f"{robot.name}: cable {name!r} points contain NaN or infinity")
        out.append(arr)
    return out


class CableDrawing(NamedTuple):
    """Cable tensions and shapes to draw over n samples.

    Attributes:
        tensions: ``(n, m)`` tension at each cable's attachment (platform) end [N].
        points: Per cable ``(n, k, 3)`` polylines [m], winch end first.
        model: ``"catenary"`` or ``"straight"`` (what produced them).
    """

    tensions: FloatArray
    points: list[FloatArray]
    model: str


def heavy_cables(
    robot: CableRobot,
    qs: ArrayLike,
    v: ArrayLike | None = None,
    a: ArrayLike | None = None,
    *,
    num: int = 16,
) -> CableDrawing:
    """Sagging cables of a platform robot along (q, v, a): catenary inverse dynamics.

    The tensions and horizontal components come from
    ``cablekit.control.inverse_dynamics(..., cable_model="catenary")`` and the
    shapes from the catenary model (``num`` points per cable). Robots with
    weightless cables, or poses the catenary solve cannot handle, fall back
    to straight cables with the straight-line inverse-dynamics tensions.

    Args:
        robot: A robot whose cables are single spans (anchor -> attachment).
        qs: ``(n, nq)`` configurations.
        v: ``(n, nv)`` velocities (default 0).
        a: ``(n, nv)`` accelerations (default 0).
        num: Points per drawn catenary, >= 2.
    """
    q2, _ = robot.check_configuration(qs)
    zeros = np.zeros((len(q2), robot.nv))
    v2 = zeros if v is None else v
    a2 = zeros if a is None else a
    routes = [np.asarray(r) for r in robot.route_points(q2)]
    single_span = all(r.shape[1] == 2 for r in routes)
    weights = np.array([c.unit_weight for c in robot.cables])
    if single_span and robot.num_cables and (weights > 0).all():
        try:
            from cablekit.control.inverse_dynamics import inverse_dynamics
            from cablekit.kinematics.cables import Catenary

            sol = inverse_dynamics(robot, q2, v2, a2, cable_model="catenary")
            if sol.feasible.all():
                model = Catenary.from_cables(robot.cables)
                anchor = np.stack([r[:, 0] for r in routes], axis=1)
                attach = np.stack([r[:, -1] for r in routes], axis=1)
                shape = model.shape(anchor, attach, sol.parameters, num)  # (n, m, num, 3)
                points = [shape[:, i] for i in range(robot.num_cables)]
                return CableDrawing(np.asarray(sol.tensions), points, "catenary")
        except (CablekitError, ImportError):
            pass
    try:
        from cablekit.control.inverse_dynamics import inverse_dynamics
    except ImportError:  # pragma: no cover - the dynamics module not installed
        return CableDrawing(static_tensions(robot, q2), routes, "straight")
    sol = inverse_dynamics(robot, q2, v2, a2, cable_model="straight")
    return CableDrawing(np.asarray(sol.tensions), routes, "straight")
