"""The 12-motor emulated rig at 500 Hz and 1 kHz for 10 s: period jitter, missed feedback, e-stop.

Run: ``python benchmarks/bench_rig.py [--duration S] [--repeats N]``. Each
run holds 5 N on the 12 cables of arm8 (2 virtual buses x 6 emulated C610s,
12 sensors over loopback Modbus) and ends with an e-stop from another
thread; the table gives the median over the repeats. Acceptance at 500 Hz:
p99 jitter <= 0.5 ms, no missed feedback, e-stop <= one period. At 1 kHz
the arm's buses are over budget (94.5 % -> 108 % worst case); the run skips
that check (virtual buses have no bit budget) to time the loop alone.
Timing depends on the machine's load: report it (``os.getloadavg``).
"""

from __future__ import annotations

import argparse
import logging
import os
import statistics
import threading

from cablekit.hardware import HoldTension, LoopRunner, Rig


def run(rate: float, duration: float) -> dict[str, float]:
    """One run's figures."""
    with Rig.from_spec("arm8", rate_hz=rate, check_budget=rate <= 500) as rig:
        for poller in rig.pollers:
            poller.wait_ready(5.0)
        runner = LoopRunner(rig, HoldTension(5.0), rate)
        timer = threading.Timer(duration, runner.estop)
        timer.start()
        result = runner.run(duration + 1.0)
        timer.cancel()
    return {
        "cycles": result.cycles,
        "p50 ms": result.period_p50 * 1e3,
        "jitter p99 ms": result.jitter_p99 * 1e3,
        "max ms": result.period_max * 1e3,
        "overruns": result.overruns,
        "missed": result.missed_feedback,
        "e-stop ms": (result.estop_latency or float("nan")) * 1e3,
        "fault": 0.0 if result.fault is None else 1.0,
    }


def main() -> int:
    """Print the table; exit 0."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--repeats", type=int, default=1)
    args = parser.parse_args()
    logging.disable(logging.WARNING)
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    keys = ["cycles", "p50 ms", "jitter p99 ms", "max ms", "overruns", "missed", "e-stop ms"]
    print(f"{'rate Hz':>8} " + " ".join(f"{k:>13}" for k in keys) + "  faults")
    for rate in (500.0, 1000.0):
        runs = [run(rate, args.duration) for _ in range(args.repeats)]
        medians = {k: statistics.median(r[k] for r in runs) for k in keys}
        faults = int(sum(r["fault"] for r in runs))
        print(f"{rate:>8g} " + " ".join(f"{medians[k]:>13.3f}" for k in keys) + f"  {faults}")
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
