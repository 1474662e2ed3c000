"""Inverse dynamics, tension distribution, stiffness, admittance and simulation."""
