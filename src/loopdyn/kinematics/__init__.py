"""Leg inverse kinematics, Jacobians, the twist-shaping matrix T and forward kinematics."""
