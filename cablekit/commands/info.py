"""``cablekit info``: summaries of robots."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from cablekit.robots import CableRobot

__all__ = ["register", "robot_summary"]

#: :data:`cablekit.robots.BUNDLED_ROBOTS` for the help text, which must not
#: import Pinocchio (cablekit.robots does); a test checks the two agree.
_BUNDLED_ROBOTS = ("cdpr6", "cogiro8", "arm8")


def robot_summary(robot: CableRobot) -> str:
    """A few lines describing ``robot`` at its neutral configuration."""
    import numpy as np

    q = robot.neutral()
    mass = sum(inertia.mass for inertia in robot.model.inertias)
    lines = [
        f"{robot.name}: {robot.urdf_path}",
        f"  joints (nq={robot.nq}, nv={robot.nv}): {', '.join(robot.joint_names)}",
        f"  mass {mass:.4g} kg, gravity {robot.gravity:g} m/s^2, {len(robot.frame_names)} frames",
    ]
    if robot.num_cables:
        lo, hi = robot.tension_bounds
        lengths = robot.cable_lengths(q)
        rank = np.linalg.matrix_rank(robot.cable_jacobian(q))
        lines.append(
            f"  {robot.num_cables} cables, tensions {lo.min():g}..{hi.max():g} N, "
            f"length Jacobian rank {rank} at neutral"
        )
        named = ", ".join(f"{n}={v:.4g}" for n, v in zip(robot.cable_names, lengths))
        lines.append(f"  lengths at neutral [m]: {named}")
    mass_matrix = robot.mass_matrix(q)
    lines.append(f"  mass-matrix condition number at neutral: {np.linalg.cond(mass_matrix):.3g}")
    return "\n".join(lines)


def _run(args: argparse.Namespace) -> int:
    import pinocchio as pin

    from cablekit.robots import BUNDLED_ROBOTS, load_robot

    for name in args.robots or BUNDLED_ROBOTS:
        print(robot_summary(load_robot(name)))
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
