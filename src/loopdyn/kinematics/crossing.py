"""Singular configurations crossed between two samples of a Stewart platform's motion.

The sign of det T changes only where T or a leg Jacobian is singular, so two samples of
opposite signs have a singular configuration between them, however coarse the
sampling; bisection along the straight path between them (the path the assembly branch
is followed along) finds it.
"""

from __future__ import annotations

import numpy as np

from ..errors import LoopdynError
from ..model.robot import ParallelRobot
from ..spatial import Array, Pose
from .ik import interpolate, solve_legs
from .jacobians import leg_jacobians


def orientation(robot: ParallelRobot, theta: Array) -> float:
    """The sign of det T at leg joints ``theta`` (+1 or -1; 0 when singular). It changes
    only where T or a leg Jacobian is singular (det T passes through 0, or through
    infinity where a row of T⁻¹ = rows of J_J⁻¹ does): two samples of opposite signs
    have a singular configuration between them, however fine or coarse the sampling."""
    J_inv = np.linalg.inv(leg_jacobians(robot, theta))
    T_inv = np.array([J_inv[j, leg.k, :] for j, leg in enumerate(robot.legs)])
    return float(np.sign(np.linalg.det(T_inv)))


def singular_crossing(robot: ParallelRobot, t0: float, pose0: Pose, theta0: Array,
                      t1: float, pose1: Pose, sign0: float, iterations: int = 40) -> float:
    """The time, between two samples whose :func:`orientation` differ (``sign0`` at the
    first), where the straight path between their poses (the path the assembly branch
    is followed along) passes through a singular configuration: found by bisection on
    the sign, to ``(t1 - t0) / 2**iterations``."""
    lo, hi = 0.0, 1.0
    pose_lo, theta_lo = pose0, theta0
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        pose = interpolate(pose0, pose1, mid)
        try:
            theta = solve_legs(robot, pose, previous=pose_lo, guess=theta_lo, check=False)
            sign = orientation(robot, theta)
        except (np.linalg.LinAlgError, LoopdynError):
            sign = 0.0  # unreachable or exactly singular: the crossing is here or before
        if sign == sign0:
            lo, pose_lo, theta_lo = mid, pose, theta
        else:
            hi = mid
    return t0 + 0.5 * (lo + hi) * (t1 - t0)
