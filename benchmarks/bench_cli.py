"""Start-up of the command line (issue: lazy subcommands): ``cablekit --help`` wall time.

1. ``cablekit --help`` through the installed console script, a fresh
   process per run, output discarded. Acceptance: median under 0.2 s.
2. Baselines measured in the same run, on the same machine and load:
   ``python -c "pass"`` (the interpreter's own start-up, the floor no
   command line can beat) and ``python -c "import pinocchio"`` (what every
   ``--help`` paid while ``import cablekit`` imported Pinocchio eagerly).

Run: ``python benchmarks/bench_cli.py [--quick]``.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

TARGET = 0.2  #: [s] acceptance: median wall time of ``cablekit --help``


def wall_time(command: Sequence[str], repeat: int) -> float:
    """Median wall time of running ``command`` to completion, ``repeat`` runs [s]."""
    subprocess.run(command, stdout=subprocess.DEVNULL, check=True)  # warm the file cache
    runs = []
    for _ in range(repeat):
        start = time.perf_counter()
        subprocess.run(command, stdout=subprocess.DEVNULL, check=True)
        runs.append(time.perf_counter() - start)
    return statistics.median(runs)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions")
    args = parser.parse_args()
    rep = 5 if args.quick else 15

    script = Path(sys.executable).with_name("cablekit")
    if not script.is_file():
        print(f"no console script at {script}; install the package (pip install -e .)")
        return 2
    cases = [
        ("python -c pass (interpreter start-up)", [sys.executable, "-c", "pass"]),
        ("python -c 'import pinocchio'", [sys.executable, "-c", "import pinocchio"]),
        ("cablekit --help", [str(script), "--help"]),
    ]
    times = {label: wall_time(command, rep) for label, command in cases}
    floor = times[cases[0][0]]
    cli = times[cases[-1][0]]

    print(f"median wall time of {rep} runs, fresh process each")
    print(f"  {'command':40s} {'median [ms]':>12s} {'/ start-up':>11s}")
    for label, seconds in times.items():
        print(f"  {label:40s} {seconds * 1e3:12.1f} {seconds / floor:11.2f}")
    verdict = "PASS" if cli <= TARGET else "FAIL"
    print(
        f"cablekit --help: {cli * 1e3:.1f} ms [{verdict} <= {TARGET * 1e3:.0f} ms], "
        f"{(cli - floor) * 1e3:.1f} ms above the interpreter's start-up, "
        f"ratio import pinocchio / --help {times[cases[1][0]] / cli:.2f}"
    )
    return 0 if verdict == "PASS" else 1


if __name__ == "__main__":
    raise SystemExit(main())
