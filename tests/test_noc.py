"""The shared natural-orthogonal-complement core (dynamics/noc.py, seed Sect. 12.3).

Checked against results derived independently of it: the planar double pendulum's
textbook inertia and Coriolis terms, a spinning gimbal's İ − 2C skew-symmetry
(Exercise 12.2) with İ by finite differences, planar and spatial forms of one body,
a subsystem in its own coordinates (as a parallel robot's leg) against its bodies,
and the parallel robots' M and N, which now go through the core.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import random_state

import loopdyn
from loopdyn.dynamics import noc
from loopdyn.dynamics import parallel as par

# ------------------------------------------------------------------ a double pendulum
L1, L2, M1, M2, J1, J2 = 0.7, 0.5, 2.0, 1.3, 0.08, 0.03  # [m], [kg], [kg m²] about the mass centers


def _perp(a: float) -> np.ndarray:
    return np.array([-np.sin(a), np.cos(a)])


def pendulum_bodies(q: np.ndarray, qd: np.ndarray) -> noc.RigidBodies:
    """Two links in planar motion (3×3 bodies, twist [ω; ċ]), mass centers mid-link."""
    q1, q12 = q[0], q[0] + q[1]
    w1, w12 = qd[0], qd[0] + qd[1]
    T = np.zeros((2, 3, 2))
    T[0, 0] = [1.0, 0.0]
    T[0, 1:, 0] = 0.5 * L1 * _perp(q1)
    T[1, 0] = [1.0, 1.0]
    T[1, 1:, 0] = L1 * _perp(q1) + 0.5 * L2 * _perp(q12)
    T[1, 1:, 1] = 0.5 * L2 * _perp(q12)
    # d/dt perp(a) = −ȧ (cos a, sin a)
    c1, c12 = np.array([np.cos(q1), np.sin(q1)]), np.array([np.cos(q12), np.sin(q12)])
    Td = np.zeros_like(T)
    Td[0, 1:, 0] = -0.5 * L1 * w1 * c1
    Td[1, 1:, 0] = -L1 * w1 * c1 - 0.5 * L2 * w12 * c12
    Td[1, 1:, 1] = -0.5 * L2 * w12 * c12
    M = np.array([noc.planar_mass_matrix(J1, M1), noc.planar_mass_matrix(J2, M2)])
    return noc.RigidBodies(M, T, Td)


def pendulum_textbook(q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """M(q) and the Coriolis-centrifugal vector (Spong, Hutchinson & Vidyasagar, Sect. 6.4)."""
    lc1, lc2 = 0.5 * L1, 0.5 * L2
    c2, h = np.cos(q[1]), M2 * L1 * lc2 * np.sin(q[1])
    m11 = M1 * lc1 ** 2 + M2 * (L1 ** 2 + lc2 ** 2 + 2 * L1 * lc2 * c2) + J1 + J2
    m12 = M2 * (lc2 ** 2 + L1 * lc2 * c2) + J2
    m22 = M2 * lc2 ** 2 + J2
    Mq = np.array([[m11, m12], [m12, m22]])
    cq = np.array([-h * qd[1] ** 2 - 2 * h * qd[0] * qd[1], h * qd[0] ** 2])
    return Mq, cq


def test_double_pendulum_against_textbook(rng: np.random.Generator) -> None:
    for _ in range(20):
        q, qd = rng.uniform(-np.pi, np.pi, 2), rng.normal(0, 2, 2)
        bodies = pendulum_bodies(q, qd)
        Mq, cq = pendulum_textbook(q, qd)
        np.testing.assert_allclose(noc.generalized_inertia(bodies), Mq, rtol=0, atol=1e-14)
        np.testing.assert_allclose(noc.coriolis_matrix(bodies) @ qd, cq, rtol=0, atol=1e-13)
        assert noc.kinetic_energy(qd, bodies) == pytest.approx(0.5 * qd @ Mq @ qd, rel=1e-14)


def test_planar_body_as_spatial_body(rng: np.random.Generator) -> None:
    """A body in planar motion, 6×6 with W or 3×3 without: the same I and C θ̇
    (its gyroscopic term vanishes, the seed's Exercise 7.10)."""
    q, qd = rng.uniform(-1, 1, 2), rng.normal(0, 1, 2)
    planar = pendulum_bodies(q, qd)
    r = planar.M.shape[0]
    M6, T6, Td6, W6 = (np.zeros((r, 6, 6)), np.zeros((r, 6, 2)), np.zeros((r, 6, 2)),
                       np.zeros((r, 6, 6)))
    inertia = np.diag([0.5, 0.7, 1.0])  # x, y: any; z: the planar moment
    for b in range(r):
        M6[b] = noc.spatial_mass_matrix(inertia * planar.M[b, 0, 0], planar.M[b, 1, 1])
        for src, dst in ((planar.T, T6), (planar.T_dot, Td6)):
            dst[b, 2] = src[b, 0]          # ω along z
            dst[b, 3:5] = src[b, 1:]       # ċ in the plane
        W6[b] = noc.angular_velocity_matrix(T6[b, :3] @ qd)
    spatial = noc.RigidBodies(M6, T6, Td6, W6)
    np.testing.assert_allclose(noc.generalized_inertia(spatial), noc.generalized_inertia(planar),
                               atol=1e-15)
    np.testing.assert_allclose(noc.coriolis_matrix(spatial), noc.coriolis_matrix(planar),
                               atol=1e-15)


def test_subsystem_in_its_own_coordinates(rng: np.random.Generator) -> None:
    """The pendulum as one 'generalized body' (I_J, C_J, mapped by x = L u) equals its
    two rigid bodies with T_i L, Ṫ_i L + T_i L̇, as the legs of Eq. 12.27."""
    q, u = rng.uniform(-1, 1, 2), rng.normal(0, 1, 2)
    A = np.array([[1.0, 0.4], [-0.3, 0.8]])
    L, L_dot = A, np.zeros((2, 2))                       # q̇ = A u
    qd = A @ u
    rigid = pendulum_bodies(q, qd)
    I_J = noc.generalized_inertia(rigid)
    C_J = noc.coriolis_matrix(rigid)
    sub = noc.GeneralizedBodies(I_J, L, C_J, L_dot)
    mapped = noc.RigidBodies(rigid.M, rigid.T @ L, rigid.T_dot @ L)
    np.testing.assert_allclose(noc.generalized_inertia(sub), noc.generalized_inertia(mapped),
                               atol=1e-14)
    np.testing.assert_allclose(noc.coriolis_matrix(sub), noc.coriolis_matrix(mapped), atol=1e-14)
    assert noc.kinetic_energy(u, sub) == pytest.approx(noc.kinetic_energy(u, mapped), rel=1e-13)
    # and mixed: one subsystem plus one more rigid body sum their contributions
    both = noc.generalized_inertia(sub, mapped)
    np.testing.assert_allclose(both, 2 * noc.generalized_inertia(mapped), atol=1e-14)


# ------------------------------------------------------------ a gimbal (spatial body)
INERTIA_B = np.array([[0.9, 0.1, 0.0], [0.1, 0.5, 0.05], [0.0, 0.05, 0.3]])  # [kg m²] body axes
OFFSET_B = np.array([0.1, -0.05, 0.2])  # [m] mass center from the gimbal center, body axes
MASS_B = 3.0


def _rz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def _rx(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def gimbal(q: np.ndarray, qd: np.ndarray) -> noc.RigidBodies:
    """One rigid body turned by R = Rz(q₁) Rx(q₂) about a fixed point, world axes."""
    R = _rz(q[0]) @ _rx(q[1])
    z, x1 = np.array([0.0, 0.0, 1.0]), _rz(q[0]) @ np.array([1.0, 0.0, 0.0])
    c = R @ OFFSET_B
    omega = qd[0] * z + qd[1] * x1
    c_dot = np.cross(omega, c)
    x1_dot = qd[0] * np.cross(z, x1)
    T = np.zeros((6, 2))
    T[:3, 0], T[:3, 1] = z, x1
    T[3:, 0], T[3:, 1] = np.cross(z, c), np.cross(x1, c)
    Td = np.zeros((6, 2))
    Td[:3, 1] = x1_dot
    Td[3:, 0] = np.cross(z, c_dot)
    Td[3:, 1] = np.cross(x1_dot, c) + np.cross(x1, c_dot)
    M = noc.spatial_mass_matrix(R @ INERTIA_B @ R.T, MASS_B)
    return noc.RigidBodies(M, T, Td, noc.angular_velocity_matrix(omega))


def test_exercise_12_2_skew_symmetry_on_a_gimbal(rng: np.random.Generator) -> None:
    """İ − 2C is skew-symmetric (Exercise 12.2), İ by central differences along q̇."""
    h = 1e-6
    for _ in range(10):
        q, qd = rng.uniform(-1.5, 1.5, 2), rng.normal(0, 2, 2)
        C = noc.coriolis_matrix(gimbal(q, qd))
        I_dot = (noc.generalized_inertia(gimbal(q + h * qd, qd))
                 - noc.generalized_inertia(gimbal(q - h * qd, qd))) / (2 * h)
        S = I_dot - 2 * C
        assert np.abs(S + S.T).max() < 1e-8 * max(1.0, np.abs(C).max())
        # the power form: θ̇ᵀ C θ̇ = ½ θ̇ᵀ İ θ̇
        assert qd @ C @ qd == pytest.approx(0.5 * qd @ I_dot @ qd, abs=1e-8)
        # the exercise's own C = ½[İ + TᵀMṪ − ṪᵀMT + Tᵀ(WM + MW)T] is this C
        C_ex = noc.exercise_coriolis_matrix(I_dot, gimbal(q, qd))
        S_ex = I_dot - 2 * C_ex
        assert np.abs(S_ex + S_ex.T).max() < 1e-14
        np.testing.assert_allclose(C_ex, C, atol=1e-8 * max(1.0, np.abs(C).max()))


def test_gimbal_twist_rates_by_finite_differences(rng: np.random.Generator) -> None:
    """The gimbal's Ṫ (used above) is the time derivative of its T."""
    h = 1e-6
    q, qd = rng.uniform(-1, 1, 2), rng.normal(0, 1, 2)
    fd = (gimbal(q + h * qd, qd).T - gimbal(q - h * qd, qd).T) / (2 * h)
    np.testing.assert_allclose(gimbal(q, qd).T_dot, fd, atol=1e-8)


def test_mapped_dissipation_is_the_dissipation_function(rng: np.random.Generator) -> None:
    """½ θ̇_aᵀ D θ̇_a = ½ Σ c_j θ̇_j² over actuated and unactuated joints (Sect. 12.5.1)."""
    Theta = rng.normal(size=(2, 2))
    ca, cu = np.array([0.3, 0.2]), np.array([0.05, 0.01])
    D = noc.mapped_dissipation(ca, Theta, cu)
    rates = rng.normal(size=2)
    unact = Theta @ rates
    assert 0.5 * rates @ D @ rates == pytest.approx(
        0.5 * (ca @ rates ** 2 + cu @ unact ** 2), rel=1e-14)
    np.testing.assert_array_equal(noc.mapped_dissipation(np.diag(ca)), np.diag(ca))


def test_reduced_model_torques_and_accelerations_are_the_textbooks(
        rng: np.random.Generator) -> None:
    """The reduced model's inverse and forward dynamics against the double pendulum's
    textbook M(q) and c(q, q̇) (Spong et al.) with the dampers D: τ = M q̈ + c + D q̇ and
    q̈ = M⁻¹ (τ − c − D q̇), at random states (not the one inverted into the other)."""
    D = np.diag([0.1, 0.2])
    for _ in range(5):
        q, qd, qdd, tau = (rng.normal(size=2) for _ in range(4))
        model = noc.reduce([pendulum_bodies(q, qd)], D)
        Mq, cq = pendulum_textbook(q, qd)
        np.testing.assert_allclose(model.torques(qd, qdd), Mq @ qdd + cq + D @ qd,
                                   rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(model.accelerations(qd, tau),
                                   np.linalg.solve(Mq, tau - cq - D @ qd), rtol=1e-10,
                                   atol=1e-12)


def test_shapes_are_checked() -> None:
    with pytest.raises(ValueError, match="M has shape"):
        noc.RigidBodies(np.zeros((2, 6, 6)), np.zeros((1, 6, 2)))
    with pytest.raises(ValueError, match="T_dot"):
        noc.coriolis_matrix(noc.RigidBodies(np.eye(3), np.ones((3, 2))))
    with pytest.raises(ValueError, match="different numbers"):
        noc.generalized_inertia(noc.RigidBodies(np.eye(3), np.ones((3, 2))),
                                noc.RigidBodies(np.eye(3), np.ones((3, 3))))


# ------------------------------------------------------------ the parallel robots
def test_parallel_M_and_N_go_through_the_core(rng: np.random.Generator) -> None:
    """mass_matrix and coupling_matrix (Eqs. 12.27a-b, now by noc.py) equal the sums
    written out leg by leg here, to the last bit."""
    robot = loopdyn.load("seed-sru")
    for _ in range(3):
        s = random_state(robot, rng)
        theta = loopdyn.solve_legs(robot, s.pose)
        jac = loopdyn.jacobians(robot, theta)
        t, td = par.platform_twist(robot, s)
        motion = par.leg_motion(robot, theta, jac, t, td)
        MM = par.platform_mass_matrix(robot, s.pose)
        T_dot, L_dot = par.jacobian_rates(robot, jac, motion)
        M = jac.T.T @ MM @ jac.T
        N = jac.T.T @ (MM @ T_dot + par.angular_velocity_matrix(s.omega) @ MM @ jac.T)
        for j, leg in enumerate(robot.legs):
            I_J = leg.inertia_matrix(theta[j])
            C_J = leg.coriolis_matrix(theta[j], motion.theta_d[j])
            M += jac.L[j].T @ I_J @ jac.L[j]
            N += jac.L[j].T @ (I_J @ L_dot[j] + C_J @ jac.L[j])
        np.testing.assert_array_equal(par.mass_matrix(robot, s.pose, theta, jac),
                                      0.5 * (M + M.T))
        np.testing.assert_array_equal(par.coupling_matrix(robot, s.pose, s.omega, jac, motion), N)
