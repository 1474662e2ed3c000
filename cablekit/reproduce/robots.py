"""Study ``robots``: a summary of every bundled robot, written to ``robots.txt``.

:func:`robot_summary` is also what ``cablekit info`` prints.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

from cablekit.errors import CablekitError
from cablekit.io import write_text
from cablekit.robots import BUNDLED_ROBOTS, load_robot

if TYPE_CHECKING:
    from cablekit.robots import CableRobot

__all__ = ["DESCRIPTION", "robot_summary", "run"]

DESCRIPTION = "summaries of the bundled robots"


def robot_summary(robot: CableRobot) -> str:
    """A few lines describing ``robot`` at its neutral configuration.

    Raises:
        CablekitError: A robot with nothing to summarise (no moving joint) or
            whose model quantities are not finite (masses, cable lengths, a
            singular mass matrix: a joint that moves no mass).
    """
    import numpy as np

    if robot.nq == 0:
        raise CablekitError(
            f"{robot.name} ({robot.urdf_path}) has no moving joint (nq = 0, fixed joints "
            "only); a cable robot needs at least one revolute, prismatic or continuous joint"
        )
    q = robot.neutral()
    masses = {robot.model.names[i]: inertia.mass for i, inertia in enumerate(robot.model.inertias)}
    bad = {name: m for name, m in masses.items() if not (math.isfinite(m) and m >= 0)}
    if bad:
        raise CablekitError(
            f"{robot.name}: masses {bad} [kg] of the bodies moved by these joints; "
            "valid: finite, >= 0"
        )
    mass = sum(masses.values())
    lines = [
        f"{robot.name}: {robot.urdf_path}",
        f"  joints (nq={robot.nq}, nv={robot.nv}): {', '.join(robot.joint_names)}",
        f"  mass {mass:.4g} kg, gravity {robot.gravity:g} m/s^2, {len(robot.frame_names)} frames",
    ]
    if robot.num_cables:
        lo, hi = robot.tension_bounds
        lengths = robot.cable_lengths(q)
        if not np.all(np.isfinite(lengths)):
            raise CablekitError(
                f"{robot.name}: cable lengths at neutral {lengths} [m] are not finite"
            )
        rank = np.linalg.matrix_rank(robot.cable_jacobian(q))
        lines.append(
            f"  {robot.num_cables} cables, tensions {lo.min():g}..{hi.max():g} N, "
            f"length Jacobian rank {rank} at neutral"
        )
        named = ", ".join(f"{n}={v:.4g}" for n, v in zip(robot.cable_names, lengths))
        lines.append(f"  lengths at neutral [m]: {named}")
    mass_matrix = robot.mass_matrix(q)
    condition = float(np.linalg.cond(mass_matrix))
    if not np.all(np.isfinite(mass_matrix)) or not math.isfinite(condition):
        raise CablekitError(
            f"{robot.name}: the mass matrix at neutral is singular or not finite (condition "
            f"number {condition:g}): a joint moves no mass (total {mass:g} kg); check the "
            f"<inertial> elements of {robot.urdf_path} (a mass of nan or inf is dropped)"
        )
    lines.append(f"  mass-matrix condition number at neutral: {condition:.3g}")
    return "\n".join(lines)


def run(out: Path, plots: bool = True) -> str:
    """Write ``out/robots.txt`` and return its text."""
    text = "\n".join(robot_summary(load_robot(name)) for name in BUNDLED_ROBOTS)
    write_text(out / "robots.txt", text + "\n")
    return text
