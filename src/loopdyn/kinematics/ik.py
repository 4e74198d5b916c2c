"""Inverse kinematics of every leg for a platform pose, and forward kinematics.

Each leg is solved by Newton's method on its Pinocchio model, starting from the
previous solution (continuation). A step that fails to converge, or that moves a
joint by more than ``CONTINUATION_STEP``, is split in halves (position linearly, rotation
along the geodesic), down to ``MAX_DEPTH`` levels. From ``home`` to a first pose the
straight path between the two poses is followed the same way.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..defaults import LIMIT_SLACK
from ..errors import JointLimitError, WorkspaceError
from ..model.robot import ParallelRobot
from ..spatial import Array, Pose

IK_TOL = 1e-12  # [m, rad] norm of the closure residual
CONTINUATION_STEP = 0.25  # [rad or m] largest joint change of one Newton continuation step
MAX_DEPTH = 10


def interpolate(a: Pose, b: Pose, s: float) -> Pose:
    """Pose at fraction ``s`` of the straight path a -> b (geodesic in rotation)."""
    w = pin.log3(a.R.T @ b.R)
    return Pose(a.p + s * (b.p - a.p), a.R @ pin.exp3(s * w))


def _leg_step(robot: ParallelRobot, j: int, a: Pose, b: Pose, q: Array, depth: int,
              t: float) -> Array:
    leg = robot.legs[j]
    target = robot.tip_target(leg, b)
    q_new, res, _ = leg.solve_ik(target, q, tol=IK_TOL)
    if res < IK_TOL * 10 and np.abs(q_new - q).max() <= CONTINUATION_STEP:
        return q_new
    if depth >= MAX_DEPTH:
        raise WorkspaceError(t, f"leg {j + 1} ({leg.name}) cannot reach the pose "
                             f"(closure residual {res:.2e})")
    mid = interpolate(a, b, 0.5)
    q_mid = _leg_step(robot, j, a, mid, q, depth + 1, t)
    return _leg_step(robot, j, mid, b, q_mid, depth + 1, t)


def check_limits(robot: ParallelRobot, theta: Array, t: float) -> None:
    """Raise :class:`JointLimitError` if any leg joint is past its URDF limit."""
    for j, leg in enumerate(robot.legs):
        bad = (theta[j] < leg.lower - LIMIT_SLACK) | (theta[j] > leg.upper + LIMIT_SLACK)
        if bad.any():
            i = int(np.argmax(bad))
            raise JointLimitError(
                t, f"leg {j + 1} joint {leg.joint_names[i]} = {theta[j, i]:.6g} is past its "
                f"limits [{leg.lower[i]:.6g}, {leg.upper[i]:.6g}]")


def solve_legs(robot: ParallelRobot, pose: Pose, *, previous: Pose | None = None,
               guess: Array | None = None, t: float = 0.0,
               check: bool = True) -> Array:
    """Joint values (6 legs × 6 joints) that close every loop at ``pose``.

    The branch is followed continuously from ``previous`` with joint values ``guess``
    (both default to home and q_home).

    Raises:
        WorkspaceError: A leg cannot reach the pose.
        JointLimitError: A joint is past its limit (when ``check``).
    """
    if previous is None or guess is None:
        previous, guess = robot.home, robot.theta_home
    theta = np.array([_leg_step(robot, j, previous, pose, np.array(guess[j]), 0, t)
                      for j in range(6)])
    if check:
        check_limits(robot, theta, t)
    return theta


def forward_kinematics(robot: ParallelRobot, q: Array, *, previous: Pose | None = None,
                       theta_prev: Array | None = None, q_prev: Array | None = None,
                       t: float = 0.0, tol: float = 1e-12,
                       steps: int = 8) -> tuple[Pose, Array]:
    """Platform pose (and leg joint values) for actuated joint values ``q``.

    Newton's method on the platform pose, T mapping actuator corrections to a twist,
    with continuation from ``previous`` (default home) along ``steps`` equal steps of q.

    Raises:
        WorkspaceError: No assembly found along the way.
    """
    from .jacobians import jacobians

    if previous is None or theta_prev is None:
        previous, theta_prev = robot.home, robot.theta_home
    ks = [leg.k for leg in robot.legs]
    q0 = theta_prev[np.arange(6), ks] if q_prev is None else np.asarray(q_prev)
    pose, theta = previous, theta_prev
    for s in range(1, steps + 1):
        q_target = q0 + (np.asarray(q, dtype=float) - q0) * s / steps
        for _ in range(40):
            err = q_target - theta[np.arange(6), ks]
            if np.abs(err).max() < tol:
                break
            jac = jacobians(robot, theta)
            xi = jac.T @ err
            step = max(1.0, np.linalg.norm(xi) / 0.2)
            xi = xi / step
            R = pin.exp3(xi[:3]) @ pose.R
            c = robot.com_world(pose) + xi[3:]
            new_pose = Pose(c - R @ robot.com, R)
            theta = solve_legs(robot, new_pose, previous=pose, guess=theta, t=t, check=False)
            pose = new_pose
        else:
            raise WorkspaceError(t, "forward kinematics did not converge for actuator values "
                                 f"{np.round(q_target, 6).tolist()}")
    return pose, theta
