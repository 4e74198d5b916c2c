"""Leg Jacobians J_J (Eq. 12.13), the twist-shaping matrix T (Eq. 12.20), L_J (Eq. 12.25).

Twists are the seed's: ``t_M = [ω; ċ_M]``, world axes, ċ_M the velocity of the
platform mass center C_M.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..defaults import DEFAULT_MAX_CONDITION
from ..errors import ModelError
from ..model.robot import ParallelRobot
from ..spatial import Array, Mat6, Pose


@dataclass(frozen=True)
class Jacobians:
    """Velocity maps of the robot at one configuration.

    Attributes:
        J: (6, 6, 6) leg Jacobians J_J, leg-major.
        J_inv: (6, 6, 6) their inverses.
        T: (6, 6) twist-shaping matrix, t_M = T q̇ (Eq. 12.20).
        T_inv: (6, 6); row J is e_kᵀ J_J⁻¹.
        L: (6, 6, 6) L_J = J_J⁻¹ T (Eq. 12.25), θ̇_J = L_J q̇ (Eq. 12.17).
    """

    J: Array
    J_inv: Array
    T: Mat6
    T_inv: Mat6
    L: Array


def check_home(robot: ParallelRobot) -> None:
    """Refuse a robot whose home pose is singular or near-singular.

    Raises:
        ModelError: κ at home beyond the default limit.
    """
    try:
        kappa = condition_at(robot, jacobians(robot, robot.theta_home), robot.home)
    except np.linalg.LinAlgError:
        kappa = np.inf
    if not kappa < DEFAULT_MAX_CONDITION:
        raise ModelError(f"{robot.description.source}: the home pose is singular (the scaled "
                         f"condition number of T {kappa:.3g}, limit "
                         f"{DEFAULT_MAX_CONDITION:g})")


def leg_jacobians(robot: ParallelRobot, theta: Array) -> Array:
    """(6, 6, 6) stack of J_J at leg joint values ``theta`` (6 legs × 6 joints)."""
    return np.array([leg.jacobian(q) for leg, q in zip(robot.legs, theta)])


def jacobians(robot: ParallelRobot, theta: Array) -> Jacobians:
    """J_J, J_J⁻¹, T, T⁻¹ and L_J at leg joint values ``theta``.

    Raises:
        numpy.linalg.LinAlgError: A leg Jacobian or T⁻¹ is exactly singular (callers
            turn this, and ill conditioning, into SingularConfigurationError).
    """
    J = leg_jacobians(robot, theta)
    J_inv = np.linalg.inv(J)
    ks = [leg.k for leg in robot.legs]
    T_inv = np.array([J_inv[j, k, :] for j, k in enumerate(ks)])
    T = np.linalg.inv(T_inv)
    L = J_inv @ T
    return Jacobians(J, J_inv, T, T_inv, L)


def condition_scales(robot: ParallelRobot) -> tuple[Array, Array, Array]:
    """The scalings of κ (:mod:`loopdyn.mechanism.conditioning`) for the robot's
    mechanism, L its characteristic length (``robot.length``): (legs (6, 6), the rows of
    the legs' joints, 1/L where prismatic; task (6,), the columns of the platform's
    coordinates (x y z, then the rotation), L for the linear ones; act (6,), the
    actuated joints' rows)."""
    L = robot.length
    legs = np.array([np.where(leg.prismatic, 1.0 / L, 1.0) for leg in robot.legs])
    return legs, np.array([L] * 3 + [1.0] * 3), np.where(robot.actuated_prismatic, 1.0 / L, 1.0)


def mechanism_T(robot: ParallelRobot, J_inv: Array, R: Array, offset: Array) -> Array:
    """T (n, 42, 6) of the robot's mechanism (``robot.mech``: the platform on a free
    joint, then the legs' joints; the platform's pose the coordinates, its rates (v, ω)
    of the frame's origin, world axes; Sect. 12.2) from the Stewart engine's maps: J_J⁻¹
    (n, 6, 6, 6) at C_M, the platform's rotations R (n, 3, 3) and ``offset`` (n, 3), C_M
    from the platform's origin (R c, world axes). The free joint's rates are (Rᵀ v,
    Rᵀ ω); the legs' θ̇ = J_J⁻¹ [ω; v + ω × d] (Eq. 12.17)."""
    J_inv = np.asarray(J_inv, dtype=float)
    n = len(J_inv)
    Rt = np.asarray(R, dtype=float).transpose(0, 2, 1)
    d = np.asarray(offset, dtype=float)[:, None, :]
    out = np.zeros((n, 42, 6))
    out[:, 0:3, 0:3] = Rt
    out[:, 3:6, 3:6] = Rt
    rows = J_inv.reshape(n, 36, 6)
    w, v = rows[..., :3], rows[..., 3:]
    legs = out[:, 6:, :]
    legs[..., :3] = v
    legs[..., 3] = w[..., 0] + d[..., 1] * v[..., 2] - d[..., 2] * v[..., 1]
    legs[..., 4] = w[..., 1] + d[..., 2] * v[..., 0] - d[..., 0] * v[..., 2]
    legs[..., 5] = w[..., 2] + d[..., 0] * v[..., 1] - d[..., 1] * v[..., 0]
    return out


def condition(robot: ParallelRobot, J_inv: Array, R: Array, offset: Array, kernel=None
              ) -> Array:
    """κ (n,), the scaled condition number of T of every model
    (:mod:`loopdyn.mechanism.conditioning`), of the robot's mechanism at the Stewart
    engine's samples (:func:`mechanism_T`); ``kernel``: the compiled form
    (:meth:`loopdyn.mechanism.conditioning.Conditioning.kappa`)."""
    measure = getattr(robot, "_measure", None)
    if measure is None:  # its mechanism's scalings, without building it
        from ..mechanism.conditioning import Conditioning

        legs, task, _ = condition_scales(robot)
        L = robot.length
        rows = np.concatenate([[1.0 / L] * 3 + [1.0] * 3, legs.ravel()])
        act = 6 + 6 * np.arange(6) + np.array([leg.k for leg in robot.legs])
        measure = robot._measure = Conditioning.measure(rows, task, act)
    return measure.kappa(mechanism_T(robot, J_inv, R, offset), kernel)


def condition_at(robot: ParallelRobot, jac: Jacobians, pose: Pose) -> float:
    """κ (:func:`condition`) at one configuration: its maps and the platform's pose."""
    R = np.asarray(pose.R, dtype=float)
    return float(condition(robot, jac.J_inv[None], R[None], (R @ robot.com)[None])[0])
