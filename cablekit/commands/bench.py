"""``cablekit bench``: run the benchmarks of a source checkout (``make bench``).

Each ``benchmarks/bench_<name>.py`` measures cablekit against a competent
baseline in the same run and prints a table of medians and ratios (it always
exits 0: benchmarks report, they do not fail). This command runs them in
turn (all, or the names given), with ``--quick`` where a script offers it,
and exits 1 if a script could not run. The installed package does not ship
the benchmarks: the command finds them beside the package's sources.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

from cablekit.errors import CablekitError, close_matches

__all__ = ["benchmarks", "register"]


def benchmarks() -> dict[str, Path]:
    """The benchmark scripts of the source checkout, by name (``bench_<name>.py``).

    Raises:
        CablekitError: No checkout (an installed package has no benchmarks).
    """
    import cablekit.robots

    folder = Path(cablekit.robots.__file__).resolve().parent.parent / "benchmarks"
    found = {p.stem.removeprefix("bench_"): p for p in sorted(folder.glob("bench_*.py"))}
    if not found:
        raise CablekitError(
            f"no benchmarks at {folder}: cablekit bench runs benchmarks/bench_*.py of a source "
            "checkout (the installed package does not ship them)"
        )
    return found


def _run(args: argparse.Namespace) -> int:
    found = benchmarks()
    if args.list:
        print("\n".join(found))
        return 0
    unknown = [n for n in args.names if n not in found]
    if unknown:
        hint = close_matches(unknown[0], found)
        near = f" (did you mean {hint[0]!r}?)" if hint else ""
        raise CablekitError(f"unknown benchmark {unknown[0]!r}{near}; valid: {', '.join(found)}")
    failed = []
    for name in args.names or list(found):
        script = found[name]
        argv = [sys.executable, str(script)]
        if args.quick and "--quick" in script.read_text(encoding="utf-8"):
            argv.append("--quick")
        print(f"== bench {name}", flush=True)
        start = time.perf_counter()
        done = subprocess.run(argv, cwd=script.parent)
        print(f"   ({time.perf_counter() - start:.1f} s)\n", flush=True)
        if done.returncode:
            failed.append(name)
    if failed:
        print(f"cablekit: error: benchmarks that did not run: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``bench`` to the command line."""
    parser = subparsers.add_parser(
        "bench",
        help="run the benchmarks of a source checkout (tables of medians against baselines)",
        description=__doc__.splitlines()[0],
    )
    parser.add_argument(
        "names", nargs="*", metavar="NAME", help="benchmarks to run (default: all; see --list)"
    )
    parser.add_argument(
        "--quick", action="store_true", help="fewer repeats where a script offers it"
    )
    parser.add_argument("--list", action="store_true", help="list the benchmarks and exit")
    parser.set_defaults(run=_run)
