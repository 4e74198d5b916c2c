"""Structural invariants of the reduced model M q̈ + N q̇ = τ^W + Λ φ (Eq. 12.30).

(a) M(q) (Eq. 12.27a) is symmetric positive definite and ½ q̇ᵀ M q̇ is the kinetic energy
    of the platform and of every leg link;
(b) Ṁ − 2N is skew-symmetric (so q̇ᵀ(Ṁ − 2N)q̇ = 0), Ṁ by differences in time;
(c) Λ (Eq. 12.28d, corrected) is the identity;
(d) the textbook (Eq. 12.31) and recursive (Eq. 12.19 with RNEA) paths agree;
(e) power balance: actuator power + external power − damping loss = d(K + V)/dt;
(f) statics: with no gravity, at rest, φ = −Tᵀ w^W (zero without a wrench); under
    gravity, at rest, φ is the gradient of the potential energy in q;
(g) J_J⁻¹ (Eq. 12.13) and T⁻¹ (Eq. 12.20) against finite displacements of the platform.

Time derivatives along the shipped sample trajectories are taken by the five-point
central stencil on the analytic trajectory (samples.channel), h = 1e-4 s:
    f'(t) ≈ [8 (f(t+h) − f(t−h)) − (f(t+2h) − f(t−2h))] / (12 h),
truncation error h⁴ f⁽⁵⁾/30: the channels are sinusoids of at most 0.7 Hz, so
f⁽⁵⁾ ~ (2π·0.7)⁵ f ~ 1e3 f and the error is ~1e-14 relative; round-off is ~ε |f| / h
~ 1e-12 |f|. Measured on the shipped robots: the plain two-point difference at this h
misses the power balance by up to 1.6e-8 and q̇ᵀ(Ṁ − 2N)q̇ by up to 2e-6 (both scale as
h²), the five-point stencil by 4e-11 and 7e-10 (cancellation in q̇ᵀṀq̇ for servo-rus);
the tolerances (1e-8 relative) sit between the two.
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pinocchio as pin
import pytest

import loopdyn
from loopdyn import samples
from loopdyn.io.csvfiles import Trajectory
from loopdyn.spatial import euler_rate_matrix, euler_rate_matrix_dot

SHIPPED = ("flight-simulator", "seed-sru", "servo-rus")
TIMES = (0.55, 1.7, 2.9)  # [s] inside the ramp, and after it
H = 1e-4  # [s] time step of the differences


# --------------------------------------------------------------------------- helpers
def trajectory_state(name: str, home: loopdyn.Pose, t: float) -> loopdyn.PlatformState:
    """The shipped sample trajectory of ``name`` at any time ``t`` (analytic channels)."""
    spec = samples.AMPLITUDES[name]
    tt = np.array([float(t)])
    vals = {c: samples.channel(tt, *spec.get(c, (0.0, 1.0, 0.0))) for c in
            ("x", "y", "z", "roll", "pitch", "yaw")}

    def col(chs, i):
        return np.array([vals[c][i][0] for c in chs])

    lin, ang = ("x", "y", "z"), ("roll", "pitch", "yaw")
    rpy = home.rpy + col(ang, 0)
    rd, rdd = col(ang, 1), col(ang, 2)
    E = euler_rate_matrix(rpy)
    pose = loopdyn.Pose.from_xyz_rpy(home.p + col(lin, 0), rpy)
    return loopdyn.PlatformState(pose, E @ rd, col(lin, 1),
                                 E @ rdd + euler_rate_matrix_dot(rpy, rd) @ rd, col(lin, 2))


def d_dt(f, t: float, h: float = H):
    """Five-point central difference of f (scalar or array valued) at t."""
    return (8 * (f(t + h) - f(t - h)) - (f(t + 2 * h) - f(t - 2 * h))) / (12 * h)


class Follower:
    """Leg joint values along a trajectory, continued from a reference sample."""

    def __init__(self, robot: loopdyn.ParallelRobot, name: str, t0: float) -> None:
        self.robot, self.name = robot, name
        self.state0 = trajectory_state(name, robot.home, t0)
        self.theta0 = loopdyn.solve_legs(robot, self.state0.pose)

    def at(self, t: float) -> tuple[loopdyn.PlatformState, np.ndarray]:
        s = trajectory_state(self.name, self.robot.home, t)
        theta = loopdyn.solve_legs(self.robot, s.pose, previous=self.state0.pose,
                                   guess=self.theta0)
        return s, theta


def platform_energy(robot: loopdyn.ParallelRobot, s: loopdyn.PlatformState
                    ) -> tuple[float, float]:
    """(K, V) of the platform: ½ ωᵀ I_C ω + ½ m |ċ|², −m gᵀ c (c the mass center)."""
    r = s.pose.R @ robot.com
    c_dot = s.v + np.cross(s.omega, r)
    I_C = s.pose.R @ robot.inertia @ s.pose.R.T
    K = 0.5 * s.omega @ I_C @ s.omega + 0.5 * robot.mass * c_dot @ c_dot
    V = -robot.mass * robot.gravity @ robot.com_world(s.pose)
    return float(K), float(V)


def total_energy(robot: loopdyn.ParallelRobot, s: loopdyn.PlatformState, theta: np.ndarray,
                 theta_d: np.ndarray) -> tuple[float, float]:
    K, V = platform_energy(robot, s)
    for leg, q, qd in zip(robot.legs, theta, theta_d):
        k, v = leg.energy(q, qd)
        K, V = K + k, V + v
    return K, V


def random_pose(robot, rng, size=0.03, angle=0.05) -> loopdyn.Pose:
    p = robot.home.p + rng.normal(size=3) * size * robot.length
    return loopdyn.Pose(p, pin.exp3(rng.normal(size=3) * angle) @ robot.home.R)


def random_state(robot, rng) -> loopdyn.PlatformState:
    L = robot.length
    return loopdyn.PlatformState(random_pose(robot, rng), rng.normal(size=3) * 0.5,
                                 rng.normal(size=3) * 0.3 * L, rng.normal(size=3) * 2.0,
                                 rng.normal(size=3) * L)


def random_wrench(robot, rng) -> np.ndarray:
    w = robot.mass * 9.81 * 0.3
    return np.concatenate([rng.normal(size=3) * w, rng.normal(size=3) * w * robot.length])


def displaced(robot: loopdyn.ParallelRobot, pose: loopdyn.Pose, xi: np.ndarray
              ) -> loopdyn.Pose:
    """Pose after the small twist ξ = [δφ; δc]: rotation about C_M, translation of C_M."""
    R = pin.exp3(xi[:3]) @ pose.R
    c = robot.com_world(pose) + xi[3:]
    return loopdyn.Pose(c - R @ robot.com, R)


# --------------------------------------------------------------------------- (a)
def test_trajectory_helper_is_the_sample_trajectory(robots):
    """The analytic helper reproduces samples.sample_trajectory on its grid."""
    for name, robot in robots.items():
        traj = samples.sample_trajectory(name, robot.home)
        for i in (0, 37, 180, 333):
            s = trajectory_state(name, robot.home, traj.t[i])
            np.testing.assert_allclose(s.pose.p, traj.xyz[i], atol=1e-14)
            np.testing.assert_allclose(s.pose.R, loopdyn.Pose.from_xyz_rpy(
                traj.xyz[i], traj.rpy[i]).R, atol=1e-14)
            for got, want in ((s.omega, traj.omega), (s.v, traj.v), (s.domega, traj.domega),
                              (s.a, traj.a)):
                np.testing.assert_allclose(got, want[i], atol=1e-12)


def test_mass_matrix_spd_and_kinetic_energy_along_trajectory(robots):
    """M = Tᵀ M_M T + Σ L_Jᵀ I_J L_J (Eq. 12.27a) is SPD along each sample trajectory, and
    ½ q̇ᵀ M q̇ equals the kinetic energy of the platform plus all leg links (Pinocchio's
    computeKineticEnergy per leg), which is what makes it positive definite."""
    worst_sym, worst_ke, min_eig = 0.0, 0.0, np.inf
    for name, robot in robots.items():
        full = samples.sample_trajectory(name, robot.home)
        sub = slice(0, None, 20)  # every 0.2 s: the branch is still followed sample to sample
        traj = Trajectory(full.t[sub], full.xyz[sub], full.rpy[sub], full.omega[sub],
                          full.v[sub], full.domega[sub], full.a[sub], source=full.source)
        res = loopdyn.inverse_trajectory(robot, traj)
        for i in range(len(traj)):
            pose = loopdyn.Pose.from_xyz_rpy(traj.xyz[i], traj.rpy[i])
            s = loopdyn.PlatformState(pose, traj.omega[i], traj.v[i], traj.domega[i],
                                      traj.a[i])
            sd = loopdyn.sample_dynamics(robot, s, res.theta[i])
            M = sd.M
            np.testing.assert_allclose(sd.motion.qd, res.qd[i], rtol=1e-12, atol=1e-15)
            sym = np.abs(M - M.T).max() / np.abs(M).max()
            ev = np.linalg.eigvalsh(0.5 * (M + M.T))
            assert sym < 1e-14 and ev.min() > 0.0, f"{name} t={traj.t[i]}: eigenvalues {ev}"
            min_eig = min(min_eig, ev.min() / ev.max())
            worst_sym = max(worst_sym, sym)
            if i == 0:
                continue  # at rest
            K, _ = total_energy(robot, s, res.theta[i], sd.motion.theta_d)
            ke = 0.5 * res.qd[i] @ M @ res.qd[i]
            assert ke == pytest.approx(K, rel=1e-11), f"{name} t={traj.t[i]}"
            worst_ke = max(worst_ke, abs(ke - K) / K)
    print(f"asymmetry {worst_sym:.1e}, min eig ratio {min_eig:.2e}, KE rel err {worst_ke:.1e}")


# --------------------------------------------------------------------------- (b)
@pytest.mark.parametrize("name", SHIPPED)
def test_mdot_minus_2n_is_skew(robots, name):
    """q̇ᵀ(Ṁ − 2N)q̇ = 0 (the power identity behind Eq. 12.30), with Ṁ = dM/dt along the
    trajectory. With N of Eq. 12.27b the whole matrix is skew: its symmetric part is
    Ṫᵀ M_M T − Tᵀ M_M Ṫ − Tᵀ(W_M M_M + M_M W_M)T + Σ (L̇ᵀ I L − Lᵀ I L̇ + Lᵀ(İ − 2C)L),
    every term skew (Ṁ_M = W_M M_M − M_M W_M, İ_J − 2 C_J skew in Pinocchio)."""
    robot = robots[name]
    for t in TIMES:
        fol = Follower(robot, name, t)
        sd = loopdyn.sample_dynamics(robot, fol.state0, fol.theta0)
        qd = sd.motion.qd
        M_dot = d_dt(lambda tt: loopdyn.sample_dynamics(robot, *fol.at(tt)).M, t)
        A = M_dot - 2 * sd.N
        quad = qd @ A @ qd
        scale = abs(qd @ M_dot @ qd)
        assert scale > 1e-6 * np.linalg.norm(M_dot) * (qd @ qd)  # not a degenerate sample
        assert abs(quad) < 1e-8 * scale, f"t={t}: q̇ᵀ(Ṁ−2N)q̇ = {quad:.3e} vs {scale:.3e}"
        sym = np.linalg.norm(A + A.T) / np.linalg.norm(M_dot)
        assert sym < 1e-8, f"t={t}: symmetric part of Ṁ − 2N is {sym:.2e} of |Ṁ|"


# --------------------------------------------------------------------------- (c)
def test_leg_rates_by_finite_differences_and_the_actuation_matrix(robots):
    """L_J (Eq. 12.25) against central differences of the legs' inverse kinematics:
    moving the platform along a random twist, every leg's joint rates θ̇_J are L_J q̇,
    q̇ the actuated joints' rates from the same differences (to 1e-6); Λ (Eq. 12.28d
    corrected) is then the identity (θ̇_Jk = q̇_J, Eq. 12.29c), as sample_dynamics
    computes it."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(3)
    h = 1e-6
    for name, robot in robots.items():
        for _ in range(3):
            state = random_state(robot, rng)
            theta = loopdyn.solve_legs(robot, state.pose)
            jac = loopdyn.jacobians(robot, theta)
            w, v = rng.normal(size=3) * 0.3, rng.normal(size=3) * 0.05
            moved = []
            for sign in (1.0, -1.0):
                R = Rotation.from_rotvec(sign * h * w).as_matrix() @ state.pose.R
                pose = loopdyn.Pose(state.pose.p + sign * h * v, R)
                moved.append(loopdyn.solve_legs(robot, pose, previous=state.pose,
                                                guess=theta))
            rates = (moved[0] - moved[1]) / (2 * h)  # (6 legs, 6 joints)
            qd = np.array([rates[j, leg.k] for j, leg in enumerate(robot.legs)])
            for j in range(6):
                np.testing.assert_allclose(jac.L[j] @ qd, rates[j], rtol=1e-6,
                                           atol=1e-6 * np.abs(rates).max(), err_msg=name)
            sd = loopdyn.sample_dynamics(robot, state, theta)
            assert np.abs(sd.Lambda - np.eye(6)).max() < 1e-11, name


# --------------------------------------------------------------------------- (d)
def test_textbook_and_recursive_agree(robots):
    """Eq. 12.31 (with M, N formed) and the RNEA path through Eq. 12.19."""
    rng = np.random.default_rng(5)
    worst = 0.0
    for name, robot in robots.items():
        for k in range(4):
            state = random_state(robot, rng)
            wrench = random_wrench(robot, rng) if k % 2 else None
            theta = loopdyn.solve_legs(robot, state.pose)
            a, _, _ = loopdyn.inverse_dynamics(robot, state, theta, wrench=wrench,
                                               method="textbook")
            b, _, _ = loopdyn.inverse_dynamics(robot, state, theta, wrench=wrench,
                                               method="recursive")
            err = np.linalg.norm(a - b) / np.linalg.norm(a)
            worst = max(worst, err)
            assert err < 1e-10, f"{name}: {err:.2e}"
    print(f"worst textbook/recursive disagreement {worst:.1e}")


# --------------------------------------------------------------------------- (e)
PASSIVE_DAMPING = {"flight-simulator": 20.0, "seed-sru": 0.2, "servo-rus": 0.001}  # N·m·s/rad


@pytest.fixture(scope="module")
def passive_damped() -> dict[str, loopdyn.ParallelRobot]:
    """The shipped robots with damping on every passive joint as well."""
    import tomllib

    from loopdyn.description.parametric import load_parametric
    from loopdyn.description.shipped import shipped_text

    out = {}
    for name in SHIPPED:
        text = shipped_text(name)
        assert tomllib.loads(text)["leg"].get("passive_damping", 0.0) == 0.0
        text = re.sub(r"(?m)^passive_damping\s*=.*$", "", text)
        text = text.replace("\n[leg]", f"\n[leg]\npassive_damping = {PASSIVE_DAMPING[name]!r}", 1)
        out[name] = loopdyn.load(load_parametric(f"{name}-damped.toml", text=text))
        assert all((leg.damping > 0).all() for leg in out[name].legs)
    return out


@pytest.mark.parametrize("variant", ["shipped", "passive-damped"])
@pytest.mark.parametrize("name", SHIPPED)
def test_power_balance_along_trajectory(robots, passive_damped, name, variant):
    """Σ φ_J q̇_J + (f·ẋ + m·ω) − Σ_J Σ_i d_Ji θ̇_Ji² = d/dt (K + V) of platform and legs."""
    robot = robots[name] if variant == "shipped" else passive_damped[name]
    rng = np.random.default_rng(17)
    wrench = random_wrench(robot, rng)  # constant (f, m) at the declared mass center
    f, m = wrench[:3], wrench[3:]
    for t in TIMES:
        fol = Follower(robot, name, t)

        def energy(tt):
            s, theta = fol.at(tt)
            _, motion, _ = loopdyn.inverse_dynamics(robot, s, theta)
            return sum(total_energy(robot, s, theta, motion.theta_d))

        s, theta = fol.state0, fol.theta0
        phi, motion, _ = loopdyn.inverse_dynamics(robot, s, theta, wrench=wrench)
        P_act = phi @ motion.qd
        x_dot = s.v + np.cross(s.omega, s.pose.R @ robot.declared_com)
        P_ext = f @ x_dot + m @ s.omega
        P_damp = sum(leg.damping @ td**2 for leg, td in zip(robot.legs, motion.theta_d))
        dE = d_dt(energy, t)
        scale = np.abs(phi * motion.qd).sum() + abs(P_ext) + P_damp
        err = abs(P_act + P_ext - P_damp - dE) / scale
        assert err < 1e-8, (f"t={t}: actuators {P_act:.6e} + external {P_ext:.6e} − damping "
                            f"{P_damp:.6e} vs dE/dt {dE:.6e} (rel {err:.1e})")
        assert P_damp > 1e-6 * scale  # the damping term is exercised


# --------------------------------------------------------------------------- (f)
@pytest.fixture(scope="module")
def weightless(robots) -> dict[str, loopdyn.ParallelRobot]:
    return {name: loopdyn.load(dataclasses.replace(r.description, gravity=np.zeros(3)))
            for name, r in robots.items()}


def test_statics_without_gravity(robots, weightless):
    """g = 0, at rest: φ = 0; with a wrench, virtual power φᵀq̇ + (w^W)ᵀ t = 0 gives
    φ = −Tᵀ w^W (Eqs. 12.27c, 12.31); at zero velocity φ = M q̈ is linear in ṫ_M."""
    rng = np.random.default_rng(19)
    for name, robot in weightless.items():
        heavy = robots[name]
        for _ in range(2):
            pose = random_pose(robot, rng)
            theta = loopdyn.solve_legs(robot, pose)
            rest = loopdyn.PlatformState.at_rest(pose)
            phi, _, jac = loopdyn.inverse_dynamics(robot, rest, theta)
            phi_g, _, _ = loopdyn.inverse_dynamics(heavy, rest, theta)
            assert np.linalg.norm(phi) < 1e-13 * np.linalg.norm(phi_g), name
            wrench = random_wrench(heavy, rng)
            phi_w, _, _ = loopdyn.inverse_dynamics(robot, rest, theta, wrench=wrench)
            f, m = wrench[:3], wrench[3:]
            off = pose.R @ robot.declared_com - pose.R @ robot.com
            wW = np.concatenate([m + np.cross(off, f), f])  # moment about C_M, force
            np.testing.assert_allclose(phi_w, -jac.T.T @ wW, rtol=1e-10,
                                       atol=1e-10 * np.linalg.norm(phi_w))
            # linear in the acceleration at zero velocity
            z = np.zeros(3)
            acc = [rng.normal(size=3) for _ in range(4)]
            s1 = loopdyn.PlatformState(pose, z, z, acc[0], acc[1] * robot.length)
            s2 = loopdyn.PlatformState(pose, z, z, acc[2], acc[3] * robot.length)
            s12 = loopdyn.PlatformState(pose, z, z, 2 * acc[0] - 3 * acc[2],
                                        (2 * acc[1] - 3 * acc[3]) * robot.length)
            p1, p2, p12 = (loopdyn.inverse_dynamics(robot, s, theta)[0] for s in (s1, s2, s12))
            np.testing.assert_allclose(p12, 2 * p1 - 3 * p2, rtol=1e-10,
                                       atol=1e-10 * np.linalg.norm(p12))


def test_static_efforts_are_potential_gradient(robots):
    """Under gravity at rest, virtual power gives φᵀ δq = δV: along a small platform twist
    ξ, δq = T⁻¹ ξ, so φᵀ T⁻¹ ξ = dV/ds. V is −Σ m gᵀc of the platform and every leg link
    (Pinocchio's computePotentialEnergy), by central differences in s (h = 1e-5)."""
    rng = np.random.default_rng(29)
    h = 1e-5
    for name, robot in robots.items():
        L = robot.length
        pose = random_pose(robot, rng)
        theta = loopdyn.solve_legs(robot, pose)
        phi, _, jac = loopdyn.inverse_dynamics(robot, loopdyn.PlatformState.at_rest(pose),
                                               theta)

        def V(s, xi):
            p = displaced(robot, pose, s * xi)
            th = loopdyn.solve_legs(robot, p, previous=pose, guess=theta)
            z = np.zeros(3)
            return total_energy(robot, loopdyn.PlatformState(p, z, z, z, z), th,
                                np.zeros((6, 6)))[1]

        for i in range(6):
            xi = np.eye(6)[i] * np.array([1, 1, 1, L, L, L])
            dV = (8 * (V(h, xi) - V(-h, xi)) - (V(2 * h, xi) - V(-2 * h, xi))) / (12 * h)
            work = phi @ (jac.T_inv @ xi)
            scale = np.abs(phi).max() * np.abs(jac.T_inv @ xi).max()
            assert abs(work - dV) < 1e-7 * scale, f"{name} ξ{i}: {work:.8e} vs {dV:.8e}"


# --------------------------------------------------------------------------- (g)
def test_jacobians_by_finite_displacement(robots):
    """θ̇_J = J_J⁻¹ t_M (Eq. 12.13) and q̇ = T⁻¹ t_M (Eq. 12.20): move the platform by ±hξ
    (rotation about C_M, translation of C_M), re-solve the legs, difference."""
    rng = np.random.default_rng(37)
    h = 1e-5
    worst = 0.0
    for name, robot in robots.items():
        L = robot.length
        pose = random_pose(robot, rng)
        theta = loopdyn.solve_legs(robot, pose)
        jac = loopdyn.jacobians(robot, theta)
        for _ in range(3):
            xi = np.concatenate([rng.normal(size=3), rng.normal(size=3) * L])
            th_p = loopdyn.solve_legs(robot, displaced(robot, pose, h * xi), previous=pose,
                                      guess=theta)
            th_m = loopdyn.solve_legs(robot, displaced(robot, pose, -h * xi), previous=pose,
                                      guess=theta)
            d_theta = (th_p - th_m) / (2 * h)
            want = np.einsum("jab,b->ja", jac.J_inv, xi)
            s = np.array([np.where(leg.prismatic, 1 / L, 1.0) for leg in robot.legs])
            err = np.abs((d_theta - want) * s).max() / np.abs(want * s).max()
            worst = max(worst, err)
            assert err < 1e-7, f"{name}: J_J⁻¹ ξ off by {err:.2e}"
            ks = [leg.k for leg in robot.legs]
            dq = d_theta[np.arange(6), ks]
            np.testing.assert_allclose(dq, jac.T_inv @ xi, rtol=0,
                                       atol=1e-7 * np.abs(jac.T_inv @ xi).max())
            np.testing.assert_allclose(jac.T @ dq, xi, rtol=0, atol=1e-7 * np.abs(xi).max())
    print(f"worst J_J⁻¹ finite-difference error {worst:.1e}")


def test_leg_jacobian_columns_by_joint_displacement(robots):
    """Column i of J_J is the twist [ω; ċ_M] of the leg's end (taken at C_M) per unit
    rate of joint i (Eq. 12.13): displace joint i by ±h and difference the end pose. The
    leg's C_M frame sits at robot.com_world(pose) with the platform's orientation."""
    rng = np.random.default_rng(41)
    h = 1e-6
    for name, robot in robots.items():
        pose = random_pose(robot, rng)
        theta = loopdyn.solve_legs(robot, pose)
        jac = loopdyn.jacobians(robot, theta)
        for j, leg in enumerate(robot.legs):
            pin.framesForwardKinematics(leg.model, leg.data, theta[j])
            oMc = leg.data.oMf[leg.com_frame]
            np.testing.assert_allclose(oMc.translation, robot.com_world(pose),
                                       atol=1e-11 * robot.length)
            np.testing.assert_allclose(oMc.rotation, pose.R, atol=1e-11)
            J_fd = np.empty((6, 6))
            for i in range(6):
                ends = []
                for sgn in (1, -1):
                    q = theta[j].copy()
                    q[i] += sgn * h
                    pin.framesForwardKinematics(leg.model, leg.data, q)
                    ends.append(pin.SE3(leg.data.oMf[leg.com_frame]))
                dR = ends[0].rotation @ ends[1].rotation.T
                J_fd[:, i] = np.concatenate([pin.log3(dR), ends[0].translation
                                             - ends[1].translation]) / (2 * h)
            r = np.array([robot.length] * 3 + [1.0] * 3)[:, None]
            err = np.abs(r * (J_fd - jac.J[j])).max() / np.abs(r * jac.J[j]).max()
            assert err < 1e-8, f"{name} leg {j + 1}: J_J column error {err:.2e}"
