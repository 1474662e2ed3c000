"""Keep one CPU core busy with a pure-Python loop (the load of a latency benchmark).

Prints ``ready`` once it spins, then runs until it is killed, its parent
exits or ``--seconds`` pass (so a crashed benchmark never leaves it behind).

Run: ``python benchmarks/burner.py [--cpu 1] [--seconds 300]``.
"""

import argparse
import os
import sys
import time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cpu", type=int, default=None, help="pin to this CPU (Linux)")
    parser.add_argument("--seconds", type=float, default=300.0, help="stop after this [s]")
    args = parser.parse_args()
    if args.cpu is not None and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {args.cpu})
    parent = os.getppid()
    deadline = time.monotonic() + args.seconds
    print("ready", flush=True)
    sys.stdout.close()
    x = 0
    while time.monotonic() < deadline and os.getppid() == parent:
        for _ in range(200_000):
            x += 1


if __name__ == "__main__":
    main()
