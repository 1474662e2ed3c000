"""``cablekit info``: summaries of robots."""

from __future__ import annotations

import argparse
import math
from typing import TYPE_CHECKING

from cablekit.commands import load_robot_arg
from cablekit.errors import CablekitError

if TYPE_CHECKING:
    from cablekit.robots import CableRobot

__all__ = ["register", "robot_summary"]

#: :data:`cablekit.robots.BUNDLED_ROBOTS` for the help text, which must not
#: import Pinocchio (cablekit.robots does); a test checks the two agree.
_BUNDLED_ROBOTS = ("cdpr6", "cogiro8", "arm8")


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


def _run(args: argparse.Namespace) -> int:
    import pinocchio as pin

    from cablekit.robots import BUNDLED_ROBOTS

    for name in args.robots or BUNDLED_ROBOTS:
        print(robot_summary(load_robot_arg(name)))
    print(f"pinocchio {pin.__version__}; bundled robots: {', '.join(BUNDLED_ROBOTS)}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``info`` to the command line."""
    parser = subparsers.add_parser(
        "info",
        help="print a summary of robots (bundled names, spec or URDF files)",
        description="Load robots and print their joints, cables and neutral-pose geometry.",
    )
    parser.add_argument(
        "robots",
        nargs="*",
        metavar="ROBOT",
        help=f"robot name ({', '.join(_BUNDLED_ROBOTS)}) or spec/URDF path; default: all bundled",
    )
    parser.set_defaults(run=_run)
