"""``cablekit robot urdf SPEC``: the URDF a robot spec describes (generated from a table)."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["register"]


def _run_urdf(args: argparse.Namespace) -> int:
    from cablekit.robots.loader import (
        BUNDLED_ROBOTS,
        bundled_spec_path,
        bundled_urdf_path,
        robot_from_spec,
        spec_urdf,
    )
    from cablekit.robots.spec import load_spec

    source = Path(args.spec)
    if not source.is_file() and args.spec in BUNDLED_ROBOTS:
        source = bundled_spec_path(args.spec)
    spec = load_spec(source, bundled_urdf_path("arm8").parent)
    text = spec_urdf(spec)
    robot_from_spec(spec)  # the URDF must build the robot the spec describes
    if args.out is None:
        print(text, end="")
        return 0
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text, encoding="utf-8")
    print(f"wrote {out} ({spec.name}: {len(spec.cables)} cables)")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``robot urdf`` to the command line."""
    parser = subparsers.add_parser(
        "robot",
        help="robot spec tools (robot urdf SPEC: write the URDF a spec describes)",
        description="Tools for robot specs.",
    )
    sub = parser.add_subparsers(dest="robot_command", required=True, metavar="ACTION")
    urdf = sub.add_parser(
        "urdf",
        help="write the URDF of a spec (generated from a [platform] table)",
        description="Write the URDF a robot spec describes: generated from its [platform] "
        "table, or its urdf file's text. Without --out it goes to stdout.",
    )
    urdf.add_argument("spec", metavar="SPEC", help="robot spec (.toml) or a bundled robot name")
    urdf.add_argument("--out", metavar="FILE", default=None, help="write here instead of stdout")
    urdf.set_defaults(run=_run_urdf)
