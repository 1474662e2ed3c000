"""The ``cablekit`` command line; subcommands live in :mod:`cablekit.commands`."""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from cablekit.commands import COMMANDS
from cablekit.errors import CablekitError

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand of :data:`COMMANDS`."""
    parser = argparse.ArgumentParser(
        prog="cablekit",
        description="Model, analyse and drive cable-driven robots on Pinocchio.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``cablekit`` console script; errors exit with code 2."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.run(args))
    except CablekitError as exc:
        print(f"cablekit: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
