"""Inverse dynamics along a whole platform trajectory."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .dynamics.parallel import PlatformState, inverse_dynamics
from .errors import SingularConfigurationError, TrajectoryError
from .io.csvfiles import Trajectory
from .io.derivatives import with_derivatives
from .kinematics.ik import solve_legs
from .kinematics.jacobians import DEFAULT_MAX_CONDITION  # noqa: E402  (re-exported)
from .model.robot import ParallelRobot
from .spatial import Array, Pose


@dataclass(frozen=True)
class InverseResult:
    """Efforts along a trajectory: ``efforts`` (n, 6) in leg order [N or N·m].

    ``q, qd`` are the actuated joint values and rates (n, 6); ``theta`` all leg joint
    values (n, 6, 6) (empty when not kept); ``condition`` the scaled 2-norm condition
    number of T per sample, κ (the measure of every model: loopdyn.mechanism.conditioning).
    """

    t: Array
    efforts: Array
    q: Array
    qd: Array
    theta: Array
    condition: Array


def inverse_trajectory(robot: ParallelRobot, traj: Trajectory, *,
                       wrench: Array | None = None, method: str = "recursive",
                       max_condition: float | None = DEFAULT_MAX_CONDITION,
                       progress: Callable[[int, int], None] | None = None,
                       keep_theta: bool = True, condition: bool = True) -> InverseResult:
    """Actuator efforts for every sample of ``traj``.

    ``method="recursive"`` (default) is the batched recursive path of
    :mod:`loopdyn.dynamics.batched`; ``"textbook"`` evaluates Eqs. 12.27-12.31 sample by
    sample (the reference). The assembly branch is followed from home (q_home) to the
    first sample, then from sample to sample. Derivatives missing from ``traj`` come
    from :func:`loopdyn.io.derivatives.with_derivatives`.

    ``max_condition`` is checked on every sample in any case (by cheap bounds, and the
    exact number where a bound exceeds it); ``condition=False`` leaves
    ``InverseResult.condition`` NaN on the recursive path and saves its SVDs.

    Raises:
        WorkspaceError, JointLimitError, SingularConfigurationError: naming the sample.
    """
    from .kinematics.crossing import orientation, singular_crossing
    from .kinematics.jacobians import condition_at

    traj = with_derivatives(traj)
    if method == "recursive":
        from .dynamics.batched import inverse_chunks

        try:
            phi, q, qd, theta, cond = inverse_chunks(robot, traj, wrench=wrench,
                                                     max_condition=max_condition,
                                                     progress=progress, keep_theta=keep_theta,
                                                     condition=condition)
        except TrajectoryError as err:
            raise err.at_source(traj.source) from None
        return InverseResult(traj.t.copy(), phi, q, qd, theta, cond)
    n = len(traj)
    efforts = np.empty((n, 6))
    q = np.empty((n, 6))
    qd = np.empty((n, 6))
    theta_all = np.empty((n, 6, 6))
    cond = np.empty(n)
    prev_pose, prev_theta = robot.home, robot.theta_home
    prev_sign = orientation(robot, prev_theta)
    for i in range(n):
        t_s = float(traj.t[i])
        try:
            pose = Pose.from_xyz_rpy(traj.xyz[i], traj.rpy[i])
            theta = solve_legs(robot, pose, previous=prev_pose, guess=prev_theta, t=t_s)
            state = PlatformState(pose, traj.omega[i], traj.v[i], traj.domega[i], traj.a[i])
            phi, motion, jac = inverse_dynamics(robot, state, theta, wrench=wrench,
                                                method=method, t_s=t_s,
                                                max_condition=max_condition)
        except TrajectoryError as err:
            raise err.at(i, traj.source) from None
        sign = float(np.sign(np.linalg.det(jac.T_inv)))
        if max_condition is not None and sign != prev_sign:  # singular between samples
            t0 = float(traj.t[i - 1]) if i else t_s
            t_cross = singular_crossing(robot, t0, prev_pose, prev_theta, t_s, pose, prev_sign)
            where = f"between sample {i} and sample {i + 1}" if i else "on the way to sample 1"
            raise SingularConfigurationError(
                t_cross, f"{where} (t={t0:.6g} to {t_s:.6g} s) the motion passes through a "
                "singular configuration (det T changes sign): no efforts can carry it there",
                source=traj.source)
        prev_sign = sign
        efforts[i], q[i], qd[i], theta_all[i] = phi, motion.q, motion.qd, theta
        cond[i] = condition_at(robot, jac, pose)
        prev_pose, prev_theta = pose, theta
        if progress is not None:
            progress(i + 1, n)
    return InverseResult(traj.t.copy(), efforts, q, qd, theta_all, cond)
