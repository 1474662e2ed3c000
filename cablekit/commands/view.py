"""``cablekit view``: a robot's meshcat scene as one self-contained HTML file."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from cablekit.commands import load_robot_arg
from cablekit.errors import UnknownRobotError, ViewerError

__all__ = ["ROBOTS", "register"]

#: Short names accepted by ``cablekit view`` and the bundled robots they mean.
ROBOTS = {"cdpr": "cdpr6", "cogiro": "cogiro8", "arm": "arm8"}


def _robot_name(name: str) -> str:
    if name in ROBOTS:
        return ROBOTS[name]
    if name in ROBOTS.values() or Path(name).is_file():
        return name
    raise UnknownRobotError(name, [*ROBOTS, *ROBOTS.values()])


def _run(args: argparse.Namespace) -> int:
    import numpy as np

    from cablekit.viz.scenes import arm_scene, platform_scene, read_trajectory_csv

    robot = load_robot_arg(_robot_name(args.robot))
    out = Path(args.html)
    if out.is_dir():
        raise ViewerError("--html names a folder; give a file path such as scene.html", out)
    if not out.parent.is_dir():
        raise ViewerError(f"the folder {out.parent} does not exist; create it first", out)
    q = None
    if args.q is not None:
        q = np.asarray(args.q, dtype=float)
        if q.shape != (robot.nq,):
            raise ViewerError(
                f"--q has {q.size} values; {robot.name} needs nq = {robot.nq} "
                f"({', '.join(robot.joint_names)})"
            )
        lower, upper = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
        outside = [
            f"{name} = {value:g} (limits {lo:g}..{hi:g})"
            for name, value, lo, hi in zip(robot.joint_names, q, lower, upper)
            if not lo <= value <= hi
        ]
        if outside:
            raise ViewerError(f"--q outside the joint limits or not finite: {', '.join(outside)}")
    trajectory = None if args.trajectory is None else read_trajectory_csv(args.trajectory, robot)
    if robot.name == "arm8":
        viewer = arm_scene(q, trajectory, robot=robot, serve=args.serve)
    else:
        viewer = platform_scene(robot, q, trajectory, serve=args.serve)
    with viewer:
        path = viewer.save_html(out)
        print(f"wrote {path.resolve()} ({path.stat().st_size / 1e6:.1f} MB)", flush=True)
        if args.serve:
            try:  # Ctrl-C may come as soon as the line is out
                print(f"live scene at {viewer.url} (Ctrl-C to stop)", flush=True)
                while True:
                    time.sleep(0.2)
            except KeyboardInterrupt:
                print("stopped the meshcat server", flush=True)
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``view`` to the command line."""
    parser = subparsers.add_parser(
        "view",
        help="write a robot's meshcat scene (cables coloured by tension) as one HTML file",
        description="Draw cdpr6, cogiro8 or arm8 at a configuration or along a trajectory "
        "file, with cables coloured by tension (viridis), and write a self-contained "
        "HTML file that opens in any browser.",
    )
    parser.add_argument("robot", metavar="ROBOT", help="cdpr, cogiro or arm")
    parser.add_argument(
        "--q", nargs="+", type=float, metavar="Q", help="configuration (nq numbers; default rest)"
    )
    parser.add_argument(
        "--trajectory",
        metavar="CSV",
        help="animate a trajectory file: t,x,y,z,roll,pitch,yaw (platforms) or "
        "q1..q8 [t, t1..t12] (arm)",
    )
    parser.add_argument("--html", required=True, metavar="FILE", help="output HTML file")
    parser.add_argument(
        "--serve", action="store_true", help="also keep a live meshcat server until Ctrl-C"
    )
    parser.set_defaults(run=_run)
