"""Put the arm8 tool on a target with placo, pull the elbow aside, and compare stiffness.

Runs from any directory: ``python examples/arm_stiffness.py``.
"""

import numpy as np

import cablekit
from cablekit.control import balancing_tensions, stiffness, weight_test
from cablekit.kinematics import solve_ik

robot = cablekit.load_robot("arm8")
target = (0.390, -0.050, 0.050)  # tool position [m], rest orientation

for elbow in [(0.208, 0.0, 0.1), (0.208, 0.0, -0.1)]:  # control points [m]
    ik = solve_ik(robot, target, elbow=elbow)
    s = stiffness(robot, ik.q, 20.0)  # seed mode: 20 N in every cable
    print(
        f"elbow toward {elbow}: converged {ik.converged} in {ik.iterations} iterations, "
        f"tool error {ik.position_error:.1e} m, k_z = {s.k_z:.1f} N/m, "
        f"trace K_t = {s.trace_Kt:.0f} N/m, joints at a limit: {ik.active_limits}"
    )

# Consistent mode and the hanging-weight check on the horizontal arm.
q0 = np.zeros(robot.nq)
t = balancing_tensions(robot, q0, t_min=20.0).tensions[0]
test = weight_test(robot, q0, mass=0.01)
print(
    f"horizontal arm: k_z = {stiffness(robot, q0, t).k_z:.1f} N/m, a 10 g weight sags "
    f"{test.sag * 1e3:.3f} mm -> k = {test.k_measured:.1f} N/m"
)
