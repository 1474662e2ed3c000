"""Plan the seed's cable move with the convolution S-curve, stream it, and map an arm move.

1. One cable: 10 mm at 4 mm/s, 10 mm/s^2, 100 mm/s^3, 1 kHz (seed 002 section 4).
2. The same move streamed sample by sample, as a 1 kHz control loop would.
3. arm8: a joint-space move mapped to its 12 cables and M2006 motors (seed Fig. 12).
"""

import numpy as np

import cablekit
from cablekit.kinematics import (
    SCurveInput,
    SCurveStream,
    StreamStatus,
    plan_arm_move,
    plan_s_curve,
    s_curve,
)


def main() -> None:
    limits = dict(v_max=4e-3, a_max=1e-2, j_max=1e-1, dt=1e-3)  # [m/s, m/s^2, m/s^3, s]
    tr = s_curve(0.01, **limits)
    plan = plan_s_curve(0.01, **limits)
    print(
        f"1. 10 mm move: {tr.t.size} samples, {tr.duration:g} s (optimum "
        f"{plan.optimal_duration:g} s); filters K={plan.decel_start}, "
        f"(m2, m3)={plan.acc_lengths}; peaks v={np.abs(tr.v).max() * 1e3:g} mm/s, "
        f"a={np.abs(tr.a).max() * 1e3:g} mm/s^2, j={np.abs(tr.j).max() * 1e3:g} mm/s^3; "
        f"ends at {tr.p[-1] * 1e3:g} mm"
    )

    stream = SCurveStream(SCurveInput(distance=0.01, start=0.05, **limits))
    samples = 0
    while True:
        out = stream.update()
        samples += 1
        if out.status is StreamStatus.FINISHED:
            break
    print(f"2. streamed: {samples} updates, final position {out.position * 1e3:g} mm at rest")

    robot = cablekit.load_robot("arm8")
    q1 = np.deg2rad([10.0, -5.0, 8.0, 3.0, -6.0, 4.0, 5.0, -7.0])
    move = plan_arm_move(robot, robot.neutral(), q1, v_max=4e-3, a_max=1e-2, j_max=1e-1)
    print(
        f"3. arm8 move: {move.joints.duration:g} s; limiting cable {move.limiting_cable}; "
        f"largest cable travel {np.abs(move.cables.displacement[-1]).max() * 1e3:.3g} mm; "
        f"peak motor speed {move.motors.peak_rpm.max():.0f} of {move.motors.rpm_limit:g} rpm "
        f"({'within' if move.motors.within_limits else 'over'} the M2006's rating)"
    )


if __name__ == "__main__":
    main()
