"""The seed's closed forms of Example 12.4.1 (SRU legs, actuated fourth joint) for seed-sru.

Everything seed-side is built from the joint centres o_i and unit axes e_i of each leg,
read from the leg's Pinocchio placements (data.oMi) after forward kinematics, with the
seed's r_i = c_M − o_i directed from O_i to the operation point C_M:

    J_J = [e_1 … e_6; e_1 × r_1, e_2 × r_1, e_3 × r_1, e_4 × r_4, e_5 × r_5, e_6 × r_5]
    u_J = [e_5 × (r_5 − r_1)] × [e_6 × (r_5 − r_1)]
    ζ_J = u_J · e_J4 × (r_J4 − r_J1)                      (12.34a)
    y_J = [−r_J1 × u_J; u_J]                               (12.34b)
    Z q̇ = Y t_M,  T = Y⁻¹ Z,  L_J = J_J⁻¹ T (12.25)
    J_J = U_J K_J,  J_J⁻¹ = K_J⁻¹ U_J⁻¹ with the reciprocal-basis inverses of K_11, K_22.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from helpers import joint_frames, seed_T

import loopdyn
from loopdyn import samples
from loopdyn.spatial import skew

N_POSES = 5


def seed_leg_jacobian(o, e, c):
    """The leg Jacobian as written in Example 12.4.1 (r1 = r2 = r3, r6 = r5)."""
    r = c - o
    lever = [r[0], r[0], r[0], r[3], r[4], r[4]]
    return np.vstack([e.T, np.column_stack([np.cross(e[i], lever[i]) for i in range(6)])])


def seed_J_inverse(o, e, c):
    """J_J⁻¹ = K_J⁻¹ U_J⁻¹ of Example 12.4.1, reciprocal bases for K_11⁻¹ and K_22⁻¹."""
    e1, e2, e3, e4, e5, e6 = e
    s4, s5 = o[0] - o[3], o[0] - o[4]  # s_J4 = r_J4 − r_J1, s_J5 = r_J5 − r_J1
    d11 = np.cross(e1, e2) @ e3  # Δ_11 = det K_11
    K11_inv = np.vstack([np.cross(e2, e3), np.cross(e3, e1), np.cross(e1, e2)]) / d11
    a, b, cc = np.cross(e4, s4), np.cross(e5, s5), np.cross(e6, s5)  # columns of K_22
    d22 = np.cross(a, b) @ cc  # Δ_22 = det K_22
    K22_inv = np.vstack([np.cross(b, cc), np.cross(cc, a), np.cross(a, b)]) / d22
    K12 = np.column_stack([e4, e5, e6])
    CO = skew(c - o[0])  # cross-product matrix of c_M − o_J1
    top_right = -K11_inv @ K12 @ K22_inv
    return np.block([[K11_inv + top_right @ CO, top_right], [K22_inv @ CO, K22_inv]])


@pytest.fixture(scope="module")
def sru():
    return loopdyn.load("seed-sru")


def poses(robot, rng):
    """A few random poses near home, and two of the sample trajectory's extremes."""
    L = robot.length
    out = [robot.home]
    for _ in range(N_POSES):
        out.append(loopdyn.Pose(robot.home.p + rng.normal(size=3) * 0.05 * L,
                                pin.exp3(rng.normal(size=3) * 0.1) @ robot.home.R))
    traj = samples.sample_trajectory("seed-sru", robot.home)
    for i in (np.argmax(traj.xyz[:, 2]), np.argmax(np.abs(traj.rpy[:, 0]))):
        out.append(loopdyn.Pose.from_xyz_rpy(traj.xyz[i], traj.rpy[i]))
    return out


def leg_frames_at_poses(robot, rng):
    """For each of ``poses``, each leg: (j, loopdyn.jacobians, c_M, o, e)."""
    for pose in poses(robot, rng):
        theta = loopdyn.solve_legs(robot, pose)
        jac = loopdyn.jacobians(robot, theta)
        c = robot.com_world(pose)
        for j, leg in enumerate(robot.legs):
            o, e = joint_frames(leg, theta[j])
            yield j, jac, c, o, e


def test_leg_geometry_is_that_of_fig_12_2(sru):
    """Assumptions of the closed form: the first three axes meet (spherical, r1 = r2 = r3),
    the last two meet (universal, r5 = r6), e_1..e_3 and e_5 ⊥ e_6 orthogonal, and the
    actuated fourth axis is normal to the line from the spherical to the universal centre."""
    rng = np.random.default_rng(5)
    L = sru.length
    for pose in poses(sru, rng):
        theta = loopdyn.solve_legs(sru, pose)
        for j, leg in enumerate(sru.legs):
            assert leg.k == 3  # the fourth joint is actuated (Eq. 12.33)
            o, e = joint_frames(leg, theta[j])
            assert np.abs(o[1:3] - o[0]).max() < 1e-14 * L
            assert np.abs(o[5] - o[4]).max() < 1e-14 * L
            assert abs(e[4] @ e[5]) < 1e-14 and abs(np.cross(e[0], e[1]) @ e[2]) > 0.1
            line = o[4] - o[0]
            assert abs(e[3] @ line) < 1e-13 * np.linalg.norm(line)


def test_leg_jacobian_is_the_seeds(sru):
    """loopdyn's J_J (Eq. 12.13, at C_M, angular first) equals the seed's explicit J_J.

    loopdyn takes C_M from the leg's own end frame, the seed side from the platform pose;
    the two differ by the loop-closure residual of the IK (≤ 1e-12), hence 1e-11."""
    rng = np.random.default_rng(6)
    for j, jac, c, o, e in leg_frames_at_poses(sru, rng):
        J = seed_leg_jacobian(o, e, c)
        np.testing.assert_allclose(jac.J[j], J, rtol=0, atol=1e-11 * np.abs(J).max())


def test_T_is_Y_inverse_Z(sru):
    """T from loopdyn.jacobians (rows e_kᵀ J_J⁻¹ inverted) equals the seed's T = Y⁻¹ Z."""
    rng = np.random.default_rng(7)
    worst = 0.0
    row_scale = np.array([sru.length] * 3 + [1.0] * 3)[:, None]  # all rows in m/s per rad/s
    for pose in poses(sru, rng):
        theta = loopdyn.solve_legs(sru, pose)
        jac = loopdyn.jacobians(sru, theta)
        T, Y, Z, U = seed_T(sru, theta, sru.com_world(pose))
        err = np.abs(row_scale * (jac.T - T)).max() / np.abs(row_scale * T).max()
        worst = max(worst, err)
        assert err < 1e-10, f"T differs from Y⁻¹Z by {err:.2e}"
        # L_J = J_J⁻¹ Y⁻¹ Z (the seed's last formula)
        for j in range(6):
            Lj = np.linalg.solve(jac.J[j], T)
            np.testing.assert_allclose(jac.L[j], Lj, rtol=0, atol=1e-10 * np.abs(Lj).max())
        # u_J lies along the leg line from the spherical to the universal centre,
        # so y_J is that line's Plücker array (a force along the leg through O_J1)
        for j, leg in enumerate(sru.legs):
            o, _ = joint_frames(leg, theta[j])
            line = (o[4] - o[0]) / np.linalg.norm(o[4] - o[0])
            assert np.linalg.norm(np.cross(U[j] / np.linalg.norm(U[j]), line)) < 1e-12
        # Z q̇ = Y t_M for any twist, with q̇ = T⁻¹ t from loopdyn
        t = np.concatenate([rng.normal(size=3), rng.normal(size=3) * sru.length])
        qd = jac.T_inv @ t
        np.testing.assert_allclose(Z @ qd, Y @ t, rtol=0, atol=1e-11 * np.abs(Y @ t).max())
    print(f"worst |T − Y⁻¹Z| (scaled) {worst:.1e}")


def test_closed_form_leg_jacobian_inverse(sru):
    """The seed's block inverse J_J⁻¹ = K_J⁻¹ U_J⁻¹ equals inv(J_J) of loopdyn."""
    rng = np.random.default_rng(8)
    L = sru.length
    col_scale = np.array([1.0] * 3 + [L] * 3)[None, :]  # twist columns in rad/s
    worst = 0.0
    for j, jac, c, o, e in leg_frames_at_poses(sru, rng):
        Jinv = seed_J_inverse(o, e, c)
        ref = np.linalg.inv(jac.J[j])
        err = np.abs((Jinv - ref) * col_scale).max() / np.abs(ref * col_scale).max()
        worst = max(worst, err)
        assert err < 1e-10, f"leg {j + 1}: closed-form J⁻¹ off by {err:.2e}"
        np.testing.assert_allclose(jac.J_inv[j] * col_scale, ref * col_scale, rtol=0,
                                   atol=1e-12 * np.abs(ref * col_scale).max())
        # U_J K_J = J_J with U_J = [1 O; O_J1 − C_M 1] (twist transfer O_J1 → C_M)
        K_inv = Jinv @ np.block([[np.eye(3), np.zeros((3, 3))],
                                 [-skew(c - o[0]), np.eye(3)]])
        K = np.linalg.inv(K_inv)
        assert np.abs(K[3:, :3]).max() < 1e-10 * np.abs(K).max()  # K_21 = O
        Uj = np.block([[np.eye(3), np.zeros((3, 3))], [skew(o[0]) - skew(c), np.eye(3)]])
        np.testing.assert_allclose(Uj @ K, jac.J[j], rtol=0,
                                   atol=1e-10 * np.abs(jac.J[j]).max())
    print(f"worst closed-form J⁻¹ error (scaled) {worst:.1e}")
