"""Load the arm, bend it, and read cable lengths, the length Jacobian and the tool pose.

Run: python examples/cable_geometry.py
"""

import numpy as np

import cablekit

arm = cablekit.load_robot("arm8")
q = np.deg2rad([10, -5, 20, 0, -15, 10, 5, -20])  # [rad], URDF joint order

tool = arm.frame_placement(q, "tool")
print(f"tool position [m]: {np.round(tool.translation, 4)}")

lengths = arm.cable_lengths(q)  # [m]
rest = arm.cable_lengths(arm.neutral())
for name, length, change in zip(arm.cable_names, lengths, lengths - rest):
    print(f"{name}: {length * 1e3:7.3f} mm ({change * 1e3:+.3f} mm from rest)")

# dl/dt = J v: a joint velocity maps to cable speeds; check one against the
# lengths one millisecond later.
jac = arm.cable_jacobian(q)  # (12, 8) [m/rad]
v = np.full(arm.nv, 0.1)  # [rad/s]
dt = 1e-3  # [s]
predicted = jac @ v * dt
measured = arm.cable_lengths(q + v * dt) - lengths
print(f"max |predicted - measured| over 1 ms: {np.abs(predicted - measured).max():.2e} m")

# A whole trajectory in one call: the leading axis is the sample.
trajectory = np.linspace(arm.neutral(), q, 50)
print(f"lengths along a 50-sample move: {arm.cable_lengths(trajectory).shape}")

cdpr = cablekit.load_robot("cdpr6")
pose = np.array([20.0, 20.0, 150.0, 0.0, 0.0, -np.pi])  # [m, m, m, rad, rad, rad]
print(
    f"cdpr6 cable lengths at the seed circle's start [m]: {np.round(cdpr.cable_lengths(pose), 3)}"
)
