"""Massless legs: the efforts are the platform's Newton-Euler wrench through leg statics.

With every leg link massless, Eq. 12.14 reduces to τ_J = J_Jᵀ w_J^C (plus the joint
damping), and the platform's Newton-Euler equation (Eq. 12.11) fixes the sum of the
constraint wrenches:

    Σ_J w_J^C = w_L ≡ M_M ṫ_M + W_M M_M t_M − w^W − w^G.

The reference efforts below come from hand geometry of each architecture, written
from the parametric file (tomllib) and the meaning of its keys, not from loopdyn's
Jacobians:

- UPS, RUS: each massless rod is a two-force member (a universal or spherical joint at
  each end, no passive damping), so leg J pushes the platform with f_J u_J along its
  line; Σ f_J [(p_J − c_M) × u_J; u_J] = w_L is a 6×6 linear system for the rod
  forces. UPS: the actuator force is f_J itself; RUS: the crank carries the rod's
  reaction −f_J u_J at its tip, so the servo torque is s_J · ((C_J − a_J) × f_J u_J).
- SRU: the seed's closed form of Example 12.4.1: ζ_J q̇_J = y_Jᵀ t_M (Eqs. 12.34a-b),
  T = Y⁻¹ Z, and by virtual power (Σ (φ_J − d_J q̇_J) q̇_J = w_Lᵀ t_M for all q̇)
  φ − D q̇ = Tᵀ w_L; the joint centres and axes are read from the leg's Pinocchio
  placements after forward kinematics.

The actuators also overcome their damping: φ_J = (statics) + d_J q̇_J, q̇_J by hand.
"""

from __future__ import annotations

import tomllib

import numpy as np
import pytest
from helpers import anchor_points, random_state, seed_T, toml_dumps

import loopdyn
from loopdyn.description.parametric import load_parametric
from loopdyn.description.shipped import shipped_text

SHIPPED = ("flight-simulator", "seed-sru", "servo-rus")
BODIES = {"UPS": ("cross", "cylinder", "rod", "ball"), "RUS": ("crank", "cross", "rod", "ball"),
          "SRU": ("ball", "thigh", "shank", "cross")}
REL_TOL = 1e-9


# --------------------------------------------------------------------------- helpers
class Massless:
    """A shipped robot with every leg body of zero mass (and zero inertia)."""

    def __init__(self, name: str) -> None:
        data = tomllib.loads(shipped_text(name))
        self.arch = data["architecture"].upper()
        for body in BODIES[self.arch]:
            data["leg"][body] = {"mass": 0.0}  # inertia defaults to mass × 1e-4 × 1 = 0
        data["name"] = f"{name}-massless"
        self.data = data
        self.robot = loopdyn.load(load_parametric(f"{name}-massless.toml",
                                                  text=toml_dumps(data)))
        pt = data["platform"]
        self.mass = float(pt["mass"])
        self.com = np.array(pt.get("com", [0.0, 0.0, 0.0]), dtype=float)
        self.inertia = np.array(pt["inertia"], dtype=float)
        self.gravity = np.array(data.get("gravity", [0.0, 0.0, -9.81]), dtype=float)
        self.base = anchor_points(data["base"])  # world
        self.plat = anchor_points(pt)  # platform frame
        self.d_act = float(data["leg"].get("actuator_damping", 0.0))
        assert float(data["leg"].get("passive_damping", 0.0)) == 0.0
        self.name = name

    # platform Newton-Euler (Eq. 12.11) -------------------------------------------------
    def kinematics(self, s: loopdyn.PlatformState):
        """(c, ω, ċ, ω̇, c̈) of the platform mass center."""
        r = s.pose.R @ self.com
        w, dw = np.asarray(s.omega), np.asarray(s.domega)
        c = s.pose.p + r
        c_dot = s.v + np.cross(w, r)
        c_ddot = s.a + np.cross(dw, r) + np.cross(w, np.cross(w, r))
        return c, w, c_dot, dw, c_ddot

    def leg_wrench_needed(self, s: loopdyn.PlatformState, wrench) -> np.ndarray:
        """w_L = M_M ṫ + W_M M_M t − w^W − w^G = [I ω̇ + ω × I ω − n; m c̈ − f − m g]."""
        c, w, _, dw, c_ddot = self.kinematics(s)
        I_C = s.pose.R @ self.inertia @ s.pose.R.T
        n_ext, f_ext = np.zeros(3), np.zeros(3)
        if wrench is not None:
            f_ext = np.asarray(wrench[:3])
            x = s.pose.apply(self.com)  # (f, m) act at the platform's mass center
            n_ext = np.asarray(wrench[3:]) + np.cross(x - c, f_ext)
        ang = I_C @ dw + np.cross(w, I_C @ w) - n_ext
        lin = self.mass * c_ddot - f_ext - self.mass * self.gravity
        return np.concatenate([ang, lin])

    def anchor_velocity(self, s: loopdyn.PlatformState, i: int) -> tuple[np.ndarray, np.ndarray]:
        c, w, c_dot, _, _ = self.kinematics(s)
        P = s.pose.apply(self.plat[i])
        return P, c_dot + np.cross(w, P - c)

    # architectures -------------------------------------------------------------------
    def ups_efforts(self, s, wrench, theta) -> np.ndarray:
        c = self.kinematics(s)[0]
        G = np.empty((6, 6))
        qd = np.empty(6)
        for i in range(6):
            P, P_dot = self.anchor_velocity(s, i)
            d = P - self.base[i]
            u = d / np.linalg.norm(d)
            G[:, i] = np.concatenate([np.cross(P - c, u), u])
            qd[i] = u @ P_dot  # rate of the joint-centre distance
            # the prismatic joint value is that distance
            assert abs(theta[i][2] - np.linalg.norm(d)) < 1e-10 * np.linalg.norm(d)
        f = np.linalg.solve(G, self.leg_wrench_needed(s, wrench))
        return f + self.d_act * qd

    def rus_efforts(self, s, wrench, theta) -> np.ndarray:
        leg = self.data["leg"]
        h, ell = float(leg["crank_length"]), float(leg["rod_length"])
        betas = np.radians(leg["crank_directions_deg"])
        c = self.kinematics(s)[0]
        G = np.empty((6, 6))
        lever = np.empty(6)
        qd = np.empty(6)
        z = np.array([0.0, 0.0, 1.0])
        for i in range(6):
            a = self.base[i]
            x0 = np.array([np.cos(betas[i]), np.sin(betas[i]), 0.0])
            shaft = np.cross(x0, z)  # rotation about it takes x0 towards +z: lifts the tip
            P, P_dot = self.anchor_velocity(s, i)
            # crank tip C(θ) = a + h (cos θ x0 + sin θ z) with |P − C| = ℓ:
            # p cos θ + q sin θ = r
            dv = a - P
            p_, q_, r_ = 2 * h * (dv @ x0), 2 * h * (dv @ z), ell**2 - dv @ dv - h * h
            amp = np.hypot(p_, q_)
            th0, dth = np.arctan2(q_, p_), np.arccos(r_ / amp)
            cands = [np.angle(np.exp(1j * (th0 + sg * dth))) for sg in (1, -1)]
            th = min(cands, key=lambda v: abs(v - theta[i][0]))  # the branch loopdyn follows
            assert abs(th - theta[i][0]) < 1e-9, f"crank {i + 1}: {th} vs {theta[i][0]}"
            C = a + h * (np.cos(th) * x0 + np.sin(th) * z)
            u = (P - C) / ell
            G[:, i] = np.concatenate([np.cross(P - c, u), u])
            # the rod pushes the crank tip with −f u: the servo torque τ about the shaft
            # balances its moment, τ + shaft · ((C − a) × (−f u)) − d θ̇ = 0
            lever[i] = shaft @ np.cross(C - a, u)
            # (P − C)·(Ṗ − Ċ) = 0 with Ċ = θ̇ shaft × (C − a)
            qd[i] = ((P - C) @ P_dot) / ((P - C) @ np.cross(shaft, C - a))
        f = np.linalg.solve(G, self.leg_wrench_needed(s, wrench))
        return lever * f + self.d_act * qd

    def sru_efforts(self, s, wrench, theta) -> np.ndarray:
        T, Y, Z, _ = seed_T(self.robot, theta, self.kinematics(s)[0])
        _, w, c_dot, _, _ = self.kinematics(s)
        t = np.concatenate([w, c_dot])
        qd = (Y @ t) / np.diag(Z)  # ζ_J q̇_J = y_Jᵀ t_M
        return T.T @ self.leg_wrench_needed(s, wrench) + self.d_act * qd

    def efforts(self, s, wrench, theta) -> np.ndarray:
        return {"UPS": self.ups_efforts, "RUS": self.rus_efforts,
                "SRU": self.sru_efforts}[self.arch](s, wrench, theta)


# --------------------------------------------------------------------------- tests
@pytest.fixture(scope="module")
def massless() -> dict[str, Massless]:
    return {name: Massless(name) for name in SHIPPED}


def test_legs_are_massless(massless):
    for m in massless.values():
        for leg in m.robot.legs:
            assert all(leg.model.inertias[i].mass == 0.0 for i in range(leg.model.njoints))
            assert np.abs(leg.inertia_matrix(leg.description.q_home)).max() == 0.0
        assert m.robot.mass == m.mass  # nothing added to the platform


@pytest.mark.parametrize("name", SHIPPED)
@pytest.mark.parametrize("method", ["textbook", "recursive"])
def test_efforts_are_leg_statics_of_platform_wrench(massless, name, method):
    """φ (Eq. 12.31) = hand statics of w_L (Eq. 12.11), + damping, with and without w^W."""
    m = massless[name]
    robot = m.robot
    rng = np.random.default_rng(101 + SHIPPED.index(name))
    worst = 0.0
    for k in range(4):
        state = random_state(robot, rng)
        wrench = None
        if k % 2:
            g = m.mass * 9.81 * 0.3
            wrench = np.concatenate([rng.normal(size=3) * g, rng.normal(size=3) * g * robot.length])
        theta = loopdyn.solve_legs(robot, state.pose)
        phi, _, _ = loopdyn.inverse_dynamics(robot, state, theta, wrench=wrench, method=method)
        want = m.efforts(state, wrench, theta)
        err = np.linalg.norm(phi - want) / np.linalg.norm(want)
        worst = max(worst, err)
        assert err < REL_TOL, f"{name}: efforts {phi} vs statics {want} (rel {err:.1e})"
    print(f"{name} {method}: worst {worst:.1e}")


@pytest.mark.parametrize("name", SHIPPED)
def test_static_hold_is_weight_statics(massless, name):
    """At rest, φ carries the platform weight alone: Σ statics of −w^G, no damping term."""
    m = massless[name]
    rng = np.random.default_rng(211)
    for _ in range(2):
        state = random_state(m.robot, rng)
        state = loopdyn.PlatformState.at_rest(state.pose)
        theta = loopdyn.solve_legs(m.robot, state.pose)
        phi, _, _ = loopdyn.inverse_dynamics(m.robot, state, theta)
        want = m.efforts(state, None, theta)
        np.testing.assert_allclose(phi, want, rtol=0, atol=REL_TOL * np.abs(want).max())
