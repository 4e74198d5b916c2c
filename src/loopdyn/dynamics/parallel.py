"""M(q), N(q, q̇), τ^W, Λ and the actuator efforts φ of a parallel robot.

The textbook path follows Eqs. 12.27-12.31 literally, forming the 6×6 matrices:

    M = Tᵀ M_M T + Σ L_Jᵀ I_J L_J                                    (12.27a)
    N = Tᵀ (M_M Ṫ + W_M M_M T) + Σ L_Jᵀ (I_J L̇_J + C_J L_J)          (12.27b)
    τ^W = Tᵀ w^W                                                      (12.27c)
    Λ = [L_Iᵀ e_Ik … L_VIᵀ e_VIk]   (Eq. 12.28d as corrected in the errata)
    φ = Λ⁻¹ [M q̈ + N q̇ − τ^W − Tᵀ w^G + Σ L_Jᵀ (g_J + D_J θ̇_J)]      (12.31)

with w^G the platform weight at C_M, g_J the legs' gravity torques and D_J their
joint damping (both moved to the left-hand side, as the leg terms of Eq. 12.14).

The recursive path runs Pinocchio's RNEA on each leg and maps the leg efforts
through the platform's Newton-Euler equation (12.11) with Eq. 12.18:

    φ = Tᵀ [M_M ṫ + W_M M_M t − w^W − w^G + Σ J_J⁻ᵀ τ_J^RNEA]

which needs no mass matrix. Both are kept; they agree to round-off (tested).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..errors import SingularConfigurationError
from ..kinematics.jacobians import Jacobians, jacobians
from ..model.robot import ParallelRobot
from ..spatial import Array, Mat6, Pose, Vec3, Vec6, motion_at_origin, motion_at_point, skew
from . import noc

METHODS = ("textbook", "recursive")


@dataclass(frozen=True)
class PlatformState:
    """Platform motion in the contract's terms (world axes, SI).

    ``v``/``a`` are the velocity/acceleration of the platform-frame origin (dp/dt,
    d²p/dt²); ``omega``/``domega`` the angular velocity/acceleration.
    """

    pose: Pose
    omega: Vec3
    v: Vec3
    domega: Vec3
    a: Vec3

    @classmethod
    def at_rest(cls, pose: Pose) -> PlatformState:
        z = np.zeros(3)
        return cls(pose, z, z, z, z)


def platform_twist(robot: ParallelRobot, s: PlatformState) -> tuple[Vec6, Vec6]:
    """(t_M, ṫ_M) = ([ω; ċ_M], [ω̇; c̈_M]) at the mass center C_M (Eq. 12.10)."""
    w, dw = np.asarray(s.omega, float), np.asarray(s.domega, float)
    c_dot, c_ddot = motion_at_point(s.pose.R @ robot.com, w, s.v, dw, s.a)
    return np.concatenate([w, c_dot]), np.concatenate([dw, c_ddot])


def platform_state_from_twist(robot: ParallelRobot, pose: Pose, t: Vec6, tdot: Vec6
                              ) -> PlatformState:
    """Inverse of :func:`platform_twist`."""
    w, dw = t[:3], tdot[:3]
    v, a = motion_at_origin(pose.R @ robot.com, w, t[3:], dw, tdot[3:])
    return PlatformState(pose, w.copy(), v, dw.copy(), a)


def platform_mass_matrix(robot: ParallelRobot, pose: Pose) -> Mat6:
    """M_M = diag(I_C, m 1) at C_M, world axes."""
    M = np.zeros((6, 6))
    M[:3, :3] = robot.inertia_world(pose)
    M[3:, 3:] = robot.mass * np.eye(3)
    return M


def angular_velocity_matrix(omega: Vec3) -> Mat6:
    """W_M = diag(Ω, O), Ω the cross-product matrix of ω."""
    W = np.zeros((6, 6))
    W[:3, :3] = skew(omega)
    return W


def gravity_wrench(robot: ParallelRobot) -> Vec6:
    """w^G = [0; m g], the platform weight at C_M."""
    return np.concatenate([np.zeros(3), robot.mass * robot.gravity])


@dataclass(frozen=True)
class LegMotion:
    """Leg joint values, rates and accelerations (6 legs × 6 joints), and q, q̇, q̈."""

    theta: Array
    theta_d: Array
    theta_dd: Array
    q: Array
    qd: Array
    qdd: Array


def leg_motion(robot: ParallelRobot, theta: Array, jac: Jacobians, t: Vec6, tdot: Vec6
               ) -> LegMotion:
    """θ̇_J = J_J⁻¹ t_M (= L_J q̇, Eq. 12.17) and θ̈_J = J_J⁻¹ (ṫ_M − J̇_J θ̇_J) (= Eq. 12.23)."""
    theta_d = np.einsum("jab,b->ja", jac.J_inv, t)
    drift = np.array([leg.drift(theta[j], theta_d[j]) for j, leg in enumerate(robot.legs)])
    theta_dd = np.einsum("jab,jb->ja", jac.J_inv, tdot[None, :] - drift)
    ks = np.array([leg.k for leg in robot.legs])
    idx = np.arange(6)
    return LegMotion(theta, theta_d, theta_dd, theta[idx, ks], theta_d[idx, ks],
                     theta_dd[idx, ks])


def jacobian_rates(robot: ParallelRobot, jac: Jacobians, motion: LegMotion
                   ) -> tuple[Mat6, Array]:
    """(Ṫ, L̇_J) along the motion: Ṫ = −T (d/dt T⁻¹) T, L̇_J = J_J⁻¹ (Ṫ − J̇_J L_J)."""
    J_dot = np.array([leg.jacobian_dot(motion.theta[j], motion.theta_d[j])
                      for j, leg in enumerate(robot.legs)])
    dJinv = -jac.J_inv @ J_dot @ jac.J_inv
    ks = [leg.k for leg in robot.legs]
    dT_inv = np.array([dJinv[j, k, :] for j, k in enumerate(ks)])
    T_dot = -jac.T @ dT_inv @ jac.T
    L_dot = jac.J_inv @ (T_dot[None, :, :] - J_dot @ jac.L)
    return T_dot, L_dot


def mass_matrix(robot: ParallelRobot, pose: Pose, theta: Array, jac: Jacobians) -> Mat6:
    """M(q) of Eq. 12.27a (symmetric positive definite), by the shared core (noc.py):
    the platform as a rigid body (M_M, T) and each leg in its joint space (I_J, L_J)."""
    platform = noc.RigidBodies(platform_mass_matrix(robot, pose), jac.T)
    legs = noc.GeneralizedBodies(np.array([leg.inertia_matrix(theta[j])
                                           for j, leg in enumerate(robot.legs)]), jac.L)
    M = noc.generalized_inertia(platform, legs)
    return 0.5 * (M + M.T)


def coupling_matrix(robot: ParallelRobot, pose: Pose, omega: Vec3, jac: Jacobians,
                    motion: LegMotion) -> Mat6:
    """N(q, q̇) of Eq. 12.27b, by the shared core (noc.py): the platform (M_M, T, Ṫ, W_M)
    and each leg in its joint space (I_J, C_J, L_J, L̇_J)."""
    T_dot, L_dot = jacobian_rates(robot, jac, motion)
    platform = noc.RigidBodies(platform_mass_matrix(robot, pose), jac.T, T_dot,
                               angular_velocity_matrix(omega))
    legs = noc.GeneralizedBodies(
        np.array([leg.inertia_matrix(motion.theta[j]) for j, leg in enumerate(robot.legs)]),
        jac.L,
        np.array([leg.coriolis_matrix(motion.theta[j], motion.theta_d[j])
                  for j, leg in enumerate(robot.legs)]),
        L_dot)
    return noc.coriolis_matrix(platform, legs)


def actuation_matrix(robot: ParallelRobot, jac: Jacobians) -> Mat6:
    """Λ = [L_Jᵀ e_Jk]_J (Eq. 12.28d corrected); the identity when q are the actuated joints."""
    return np.column_stack([jac.L[j][leg.k, :] for j, leg in enumerate(robot.legs)])


@dataclass(frozen=True)
class SampleDynamics:
    """Everything computed at one sample (the textbook path)."""

    jac: Jacobians
    motion: LegMotion
    M: Mat6
    N: Mat6
    Lambda: Mat6
    tau_W: Vec6
    phi: Vec6


class InverseSample(NamedTuple):
    """One sample's inverse dynamics (unpacks as ``phi, motion, jac``)."""

    phi: Vec6
    motion: LegMotion
    jac: Jacobians


class ForwardSample(NamedTuple):
    """One state's forward dynamics (unpacks as ``tdot, motion, jac, M``)."""

    tdot: Vec6
    motion: LegMotion | None
    jac: Jacobians
    M: Mat6


def _jacobians_checked(robot: ParallelRobot, theta: Array, pose, t_s: float,
                       max_condition: float | None) -> Jacobians:
    try:
        jac = jacobians(robot, theta)
    except np.linalg.LinAlgError:
        raise SingularConfigurationError(t_s, "singular configuration (T or a leg "
                                         "Jacobian is not invertible)") from None
    if max_condition is not None:
        from ..kinematics.jacobians import condition_at

        kappa = condition_at(robot, jac, pose)
        if not kappa < max_condition:
            raise SingularConfigurationError(
                t_s, f"near-singular: the scaled condition number of T {kappa:.3g} "
                f"exceeds {max_condition:.3g}")
    return jac


def inverse_dynamics(robot: ParallelRobot, state: PlatformState, theta: Array, *,
                     wrench: Array | None = None, method: str = "textbook",
                     t_s: float = 0.0, max_condition: float | None = None,
                     jac: Jacobians | None = None,
                     ) -> InverseSample:
    """Actuator efforts φ (leg order) for this platform motion (Eq. 12.31).

    Args:
        theta: Leg joint values at ``state.pose`` (from :func:`solve_legs`).
        wrench: External (f, m) [N, N·m] at the platform mass center, world axes.
        method: ``"textbook"`` (Eqs. 12.27-12.31) or ``"recursive"`` (RNEA per leg).
        t_s: Time of the sample, for error messages [s].
        max_condition: Refuse configurations whose scaled condition number exceeds it.
        jac: The Jacobians at ``theta``, if already computed (then not checked).
    Returns:
        (φ, leg motion, Jacobians).
    Raises:
        SingularConfigurationError: T or a leg Jacobian is (near-)singular.
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if jac is None:
        jac = _jacobians_checked(robot, theta, state.pose, t_s, max_condition)
    t, tdot = platform_twist(robot, state)
    motion = leg_motion(robot, theta, jac, t, tdot)
    wW = robot.wrench_at_com(state.pose.R, wrench)
    wG = gravity_wrench(robot)
    if method == "recursive":  # the fast engine's one-sample entry (compiled, RNEA)
        from .combined import combined_dynamics

        phi = combined_dynamics(robot).inverse(state.pose, t, tdot, theta, wW)[0]
        return InverseSample(phi, motion, jac)
    return InverseSample(_textbook(robot, state, jac, motion, wW, wG).phi, motion, jac)


def _textbook(robot: ParallelRobot, state: PlatformState, jac: Jacobians, motion: LegMotion,
              wW: Vec6, wG: Vec6) -> SampleDynamics:
    M = mass_matrix(robot, state.pose, motion.theta, jac)
    N = coupling_matrix(robot, state.pose, np.asarray(state.omega, float), jac, motion)
    Lam = actuation_matrix(robot, jac)
    tau_W = jac.T.T @ wW
    rhs = M @ motion.qdd + N @ motion.qd - tau_W - jac.T.T @ wG
    for j, leg in enumerate(robot.legs):
        passive = leg.gravity_torque(motion.theta[j]) + leg.damping * motion.theta_d[j]
        rhs += jac.L[j].T @ passive
    phi = np.linalg.solve(Lam, rhs)
    return SampleDynamics(jac, motion, M, N, Lam, tau_W, phi)


def sample_dynamics(robot: ParallelRobot, state: PlatformState, theta: Array, *,
                    wrench: Array | None = None) -> SampleDynamics:
    """M, N, Λ, τ^W and φ at one sample, by the textbook path."""
    jac = _jacobians_checked(robot, theta, None, 0.0, None)
    t, tdot = platform_twist(robot, state)
    motion = leg_motion(robot, theta, jac, t, tdot)
    return _textbook(robot, state, jac, motion, robot.wrench_at_com(state.pose.R, wrench),
                     gravity_wrench(robot))


def forward_dynamics(robot: ParallelRobot, pose: Pose, twist: Vec6, theta: Array, phi: Vec6, *,
                     wrench: Array | None = None, t_s: float = 0.0,
                     max_condition: float | None = None, with_motion: bool = True,
                     jac: Jacobians | None = None,
                     ) -> ForwardSample:
    """Platform acceleration ṫ_M = [ω̇; c̈_M] produced by efforts φ (Eq. 12.32).

    Inverse dynamics is affine in the platform acceleration: with q̈ = T⁻¹(ṫ_M − Ṫ q̇)
    (Eq. 12.21), Eq. 12.31 reads φ = M T⁻¹ ṫ_M + c, c being the efforts this state
    needs at ṫ_M = 0 (Coriolis, gravity, damping, wrench). Hence ṫ_M = T M⁻¹ (φ − c),
    with c from the recursive path (RNEA per leg) and M from Eq. 12.27a; this is
    Eq. 12.32b mapped by Eq. 12.21, with no Ṫ or N formed.

    Args:
        twist: t_M = [ω; ċ_M] at C_M, world axes.
        theta: Leg joint values at ``pose``.
    Returns:
        (ṫ_M, leg motion at that acceleration (``None`` unless ``with_motion``),
        Jacobians, M).
    """
    state0 = platform_state_from_twist(robot, pose, twist, np.zeros(6))
    c, _, jac = inverse_dynamics(robot, state0, theta, wrench=wrench, method="recursive",
                                 t_s=t_s, max_condition=max_condition, jac=jac)
    M = mass_matrix(robot, pose, theta, jac)
    qdd_free = np.linalg.solve(M, np.asarray(phi, dtype=float) - c)
    tdot = jac.T @ qdd_free
    motion = leg_motion(robot, theta, jac, twist, tdot) if with_motion else None
    return ForwardSample(tdot, motion, jac, M)
