"""S-curve planning (issue 5): convolution (FIR) planner vs the 7-segment polynomial baseline.

1. Planning 12 cables for the seed-scale move (up to 10 mm at 4 mm/s,
   10 mm/s^2, 100 mm/s^3) at 1 kHz: ``s_curve`` with 12 distances (batch),
   against ``polynomial_s_curve`` (the seed's eq. 10, same interface).
   Acceptance: under 5 ms.
2. Per-sample cost of the streaming forms, one axis and 12 axes:
   ``SCurveStream.update`` (integer running sums, seed eq. 17) against
   ``PolynomialStream.update`` (find the phase, evaluate a cubic), both
   pure Python, one call per control-loop tick.
3. The whole arm pipeline for reference: ``plan_arm_move`` on arm8
   (joint line -> 12 cable lengths through Pinocchio -> re-timing).

Run: ``python benchmarks/bench_scurve.py [--quick]``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from timing import median_time  # noqa: E402

import cablekit  # noqa: E402
from cablekit.kinematics import (  # noqa: E402
    PolynomialStream,
    SCurveInput,
    SCurveStream,
    plan_arm_move,
    polynomial_s_curve,
    s_curve,
)

V, A, J, DT = 4e-3, 1e-2, 1e-1, 1e-3  # seed-scale cable limits [m/s, m/s^2, m/s^3], 1 kHz
CABLES = np.linspace(-10e-3, 10e-3, 12)  # 12 cable displacements [m], longest 10 mm


def stream_cost(make, repeat: int) -> tuple[float, int]:  # type: ignore[no-untyped-def]
    """Median seconds per ``update()`` over a whole move, and the number of samples."""
    stream = make()
    n = stream.plan.num_samples

    def run() -> None:
        stream.reset()
        for _ in range(n):
            stream.update()

    return median_time(run, repeat=repeat) / n, n


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions")
    args = parser.parse_args()
    rep = 5 if args.quick else 25

    print(
        f"seed-scale move: 12 cables, max 10 mm, v={V * 1e3:g} mm/s, a={A * 1e3:g} mm/s^2, "
        f"j={J * 1e3:g} mm/s^3, dt={DT * 1e3:g} ms"
    )
    tr = s_curve(CABLES, V, A, J, DT)
    print(f"  {tr.t.size} samples x 12 cables, duration {tr.duration:g} s")
    conv = median_time(lambda: s_curve(CABLES, V, A, J, DT), repeat=rep * 4)
    poly = median_time(lambda: polynomial_s_curve(CABLES, V, A, J, DT), repeat=rep * 4)
    verdict = "PASS" if conv < 5e-3 else "FAIL"
    print(
        f"1. plan 12 cables (batch): convolution {conv * 1e3:.3f} ms [{verdict} < 5 ms], "
        f"polynomial baseline {poly * 1e3:.3f} ms, ratio poly/conv {poly / conv:.2f}"
    )
    print(
        f"   per sample x cable: convolution {conv / tr.p.size * 1e9:.1f} ns, "
        f"polynomial {poly / tr.p.size * 1e9:.1f} ns"
    )

    print("2. streaming, per update() (pure Python, one control-loop tick):")
    for label, dist in (("1 axis", 10e-3), ("12 axes", CABLES)):
        c, n = stream_cost(lambda d=dist: SCurveStream(SCurveInput(d, V, A, J, DT)), rep)
        p, _ = stream_cost(lambda d=dist: PolynomialStream(SCurveInput(d, V, A, J, DT)), rep)
        print(
            f"   {label:8s}: convolution {c * 1e6:.2f} us, polynomial {p * 1e6:.2f} us, "
            f"ratio poly/conv {p / c:.2f} ({n} samples)"
        )
    planning = median_time(lambda: SCurveStream(SCurveInput(CABLES, V, A, J, DT)), repeat=rep * 4)
    print(f"   planning a stream (constant work): {planning * 1e6:.1f} us")

    robot = cablekit.load_robot("arm8")
    q1 = np.deg2rad([10.0, -5.0, 8.0, 3.0, -6.0, 4.0, 5.0, -7.0])
    arm = median_time(lambda: plan_arm_move(robot, np.zeros(8), q1), repeat=max(3, rep // 3))
    move = plan_arm_move(robot, np.zeros(8), q1)
    print(
        f"3. plan_arm_move arm8 (joints -> 12 cables via Pinocchio, re-timing): "
        f"{arm * 1e3:.1f} ms for {move.joints.t.size} samples; limiting cable "
        f"{move.limiting_cable}, peak {move.motors.peak_rpm.max():.0f} rpm of "
        f"{move.motors.rpm_limit:g}"
    )
    return 0 if verdict == "PASS" else 1


if __name__ == "__main__":
    raise SystemExit(main())
