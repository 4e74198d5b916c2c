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
from ..spatial import Array, Mat6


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
        ModelError: naming T or the leg whose Jacobian is ill conditioned.
    """
    try:
        cond_T, cond_legs = scaled_condition(robot, jacobians(robot, robot.theta_home), robot.length)
    except np.linalg.LinAlgError:
        cond_T, cond_legs = np.inf, np.zeros(6)
    worst = max(cond_T, float(cond_legs.max()))
    if not worst < DEFAULT_MAX_CONDITION:
        where = "T" if cond_T >= cond_legs.max() else \
            f"leg {int(np.argmax(cond_legs)) + 1}'s Jacobian"
        raise ModelError(f"{robot.description.source}: the home pose is singular (condition "
                         f"number of {where} {worst:.3g}, limit {DEFAULT_MAX_CONDITION:g})")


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


def scaled_condition(robot: ParallelRobot, jac: Jacobians, length: float) -> tuple[float, Array]:
    """Dimensionless 2-norm condition numbers of T and of each J_J.

    Angular rows are scaled by ``length`` and columns of prismatic joints / revolute
    actuators so that every entry is dimensionless.
    """
    s_rows = np.array([length] * 3 + [1.0] * 3)
    prism = robot.actuated_prismatic
    T_hat = (s_rows[:, None] * jac.T) * np.where(prism, 1.0, 1.0 / length)[None, :]
    cond_T = float(np.linalg.cond(T_hat))
    leg_cond = np.empty(6)
    r = np.array([1.0] * 3 + [1.0 / length] * 3)
    for j, leg in enumerate(robot.legs):
        c = np.where(leg.prismatic, length, 1.0)
        leg_cond[j] = np.linalg.cond((r[:, None] * jac.J[j]) * c[None, :])
    return cond_T, leg_cond


def scaled_condition_batch(robot: ParallelRobot, J: Array, T: Array, J_inv: Array
                           ) -> tuple[Array, Array]:
    """For stacks J (n, 6, 6, 6), T (n, 6, 6): the 2-norm condition numbers of T (n,) as in
    :func:`scaled_condition`, and for the legs (n, 6) the Frobenius-norm condition number
    ‖Ĵ‖_F ‖Ĵ⁻¹‖_F, an upper bound of the 2-norm one (and at most 6 times it) that needs
    no SVD."""
    length = robot.length
    s_rows = np.array([length] * 3 + [1.0] * 3)
    prism = robot.actuated_prismatic
    T_hat = (s_rows[None, :, None] * T) * np.where(prism, 1.0, 1.0 / length)[None, None, :]
    cond_T = np.linalg.cond(T_hat)
    r = np.array([1.0] * 3 + [1.0 / length] * 3)
    c = np.array([np.where(leg.prismatic, length, 1.0) for leg in robot.legs])  # (6, 6)
    J_hat = (r[None, None, :, None] * J) * c[None, :, None, :]
    J_hat_inv = (J_inv / c[None, :, :, None]) / r[None, None, None, :]
    fro = np.sqrt(np.einsum("njab,njab->nj", J_hat, J_hat)
                  * np.einsum("njab,njab->nj", J_hat_inv, J_hat_inv))
    return cond_T, fro


def scaled_condition_batch_exact(robot: ParallelRobot, J: Array) -> Array:
    """2-norm scaled condition numbers (n, 6) of stacked leg Jacobians (n, 6, 6, 6)."""
    length = robot.length
    r = np.array([1.0] * 3 + [1.0 / length] * 3)
    c = np.array([np.where(leg.prismatic, length, 1.0) for leg in robot.legs])
    return np.linalg.cond((r[None, None, :, None] * J) * c[None, :, None, :])


def _T_scales(robot: ParallelRobot) -> tuple[Array, Array]:
    length = robot.length
    rows = np.array([length] * 3 + [1.0] * 3)
    cols = np.where(robot.actuated_prismatic, 1.0, 1.0 / length)
    return rows, cols


def scaled_condition_T(robot: ParallelRobot, T: Array) -> Array:
    """2-norm scaled condition numbers (n,) of stacked T (n, 6, 6), as in
    :func:`scaled_condition`."""
    rows, cols = _T_scales(robot)
    return np.linalg.cond((rows[None, :, None] * T) * cols[None, None, :])


