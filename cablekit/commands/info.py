"""``cablekit info``: summaries of robots."""

from __future__ import annotations

import argparse
import warnings
from typing import Any

from cablekit.commands import load_robot_arg

__all__ = ["register"]

#: :data:`cablekit.robots.BUNDLED_ROBOTS` for the help text, which must not
#: import Pinocchio (cablekit.robots does); a test checks the two agree.
_BUNDLED_ROBOTS = ("cdpr6", "cogiro8", "arm8")


def __getattr__(name: str) -> Any:
    """``robot_summary``, with a ``DeprecationWarning`` naming its new home."""
    if name != "robot_summary":
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    from cablekit.reproduce.robots import robot_summary

    warnings.warn(
        "cablekit.commands.info.robot_summary is deprecated; use "
        "cablekit.reproduce.robots.robot_summary",
        DeprecationWarning,
        stacklevel=2,
    )
    return robot_summary


def _run(args: argparse.Namespace) -> int:
    import pinocchio as pin

    from cablekit.reproduce.robots import robot_summary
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
