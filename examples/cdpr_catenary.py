"""Heavy cables change the inverse dynamics of a large CDPR: straight vs catenary.

Run: python examples/cdpr_catenary.py
"""

import numpy as np

import cablekit
from cablekit.control import TensionDistributor, inverse_dynamics
from cablekit.kinematics import Catenary

robot = cablekit.load_robot("cdpr6")
q = np.array([20.0, 23.0, 150.0, 0.0, 0.0, -np.pi])  # [m, rad]: x, y, z, yaw, pitch, roll
v = np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0])  # [m/s, rad/s]
a = np.array([0.0, -0.03, 0.0, 0.0, 0.0, 0.0])  # [m/s^2, rad/s^2]

straight = inverse_dynamics(robot, q, v, a, "straight")
catenary = inverse_dynamics(robot, q, v, a, "catenary")  # 3.7 N/m cables from the spec
print("cable  straight [N]  catenary at platform / anchor [N]  arc - chord [m]")
for i, name in enumerate(robot.cable_names):
    print(
        f"{name:5} {straight.tensions[0, i]:12.0f}  {catenary.tensions[0, i]:12.0f} /"
        f" {catenary.anchor_tensions[0, i]:7.0f}"
        f"  {catenary.lengths[0, i] - straight.lengths[0, i]:15.3f}"
    )
print(f"catenary equilibrium residual {catenary.residual[0]:.1e} (relative)")

# The hanging shape of each cable, anchor first, e.g. for plots or meshcat.
model = Catenary.from_cables(robot.cables)
ends = robot.route_points(q)
A = np.array([p[0] for p in ends])
B = np.array([p[-1] for p in ends])
points = model.shape(A, B, catenary.parameters[0], num=100)  # (6, 100, 3) [m]
lowest = points[0, :, 2].min() - min(A[0, 2], B[0, 2])
print(f"cable c1 dips {-lowest:.2f} m below its lower end")

# A pose outside the wrench-feasible workspace is flagged, naming the cable.
far = inverse_dynamics(robot, [200.0, 0.0, 150.0, 0.0, 0.0, -np.pi], np.zeros(6), np.zeros(6))
print(f"x = 200 m: feasible {bool(far.feasible[0])}: {far.reason[0]}")

# Redundant robot: one persistent distributor for a control loop (one pose a call).
cogiro = cablekit.load_robot("cogiro8")
lo, hi = cogiro.tension_bounds
td = TensionDistributor(cogiro.num_cables, lo, hi, cable_names=cogiro.cable_names)
W = -cogiro.cable_jacobian(cogiro.neutral()).T  # generalized force of unit tensions, (6, 8)
tau = cogiro.rnea(cogiro.neutral(), np.zeros(6), np.zeros(6))
sol = td.solve(W, tau)
print(f"cogiro8 at rest: tensions {np.round(sol.tensions[0], 1)} N, residual {sol.residual[0]:.1e}")
