"""Cable geometry (straight, catenary), inverse kinematics and trajectories."""
