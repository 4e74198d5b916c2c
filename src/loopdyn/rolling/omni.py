"""Three-wheeled robot with omnidirectional wheels in a Δ-array (seed Sect. 12.5.2).

Four bodies: the wheels 1-3 (spatial, 6×6; rollers massless) and the platform 4
(planar, 3×3). Independent rates θ̇_a = [θ̇₁, θ̇₂, θ̇₃] (Eq. 12.56).

Conventions (the contract): e_i = (cos(σ + 2π(i−1)/3), sin(σ + 2π(i−1)/3)) points from
the mass center C to wheel i's contact point C_i = C + r e_i and is the wheel's hub
axis; f_i = E e_i (E the +90° rotation). Wheel i's mass center lies at height a above
C_i and turns at θ̇_i e_i + ω k. Rolling (rollers at α = π/2) gives Eq. 12.57a with the
rows of K equal to [r, f_iᵀ] (errata):

    r ω + f_iᵀ ċ = −a θ̇_i                                          (12.58)
    ω = −λ Σ θ̇_i,   ċ = −(2a/3) Σ θ̇_i f_i,   λ = a/(3r)            (12.61, 12.62, 12.64)

The bodies are built from Eq. 12.57a itself (t′ = −a K⁻¹ θ̇_a); Eqs. 12.61-12.62 are
checked against it in the tests.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..dynamics import noc
from ..spatial import Array
from .description import OmniRobot

K3 = np.array([0.0, 0.0, 1.0])
CPM_ONES = np.array([[0.0, -1.0, 1.0], [1.0, 0.0, -1.0], [-1.0, 1.0, 0.0]])  # [1, 1, 1]×


def wheel_axes(sigma: float) -> tuple[Array, Array]:
    """(e, f): (3, 2) arrays of the unit vectors e_i (C toward C_i) and f_i = E e_i."""
    ang = sigma + 2.0 * np.pi * np.arange(3) / 3.0
    e = np.column_stack([np.cos(ang), np.sin(ang)])
    f = np.column_stack([-np.sin(ang), np.cos(ang)])
    return e, f


def twist_matrix(robot: OmniRobot, sigma: float) -> Array:
    """P = −a K⁻¹ (3×3): t′ = [ω; ċ] = P θ̇_a, from Eq. 12.57a (K rows [r, f_iᵀ])."""
    _, f = wheel_axes(sigma)
    K = np.column_stack([np.full(3, robot.r), f])
    return -robot.a * np.linalg.inv(K)


def platform_twist(robot: OmniRobot, sigma: float, rates: Array) -> tuple[float, Array]:
    """(ω, ċ) for wheel rates θ̇_a (Eq. 12.57a)."""
    t = twist_matrix(robot, sigma) @ np.asarray(rates, dtype=float)
    return float(t[0]), t[1:]


def wheel_motion(robot: OmniRobot, sigma: float, omega: float, cdot: Array,
                 domega: float, cddot: Array) -> tuple[Array, Array]:
    """Wheel rates (Eq. 12.58) and their derivatives (df_i/dt = −ω e_i) for a platform motion."""
    e, f = wheel_axes(sigma)
    rates = -(robot.r * omega + f @ cdot) / robot.a
    acc = -(robot.r * domega + f @ cddot - omega * (e @ cdot)) / robot.a
    return rates, acc


def dissipation(robot: OmniRobot) -> Array:
    """D = c 1 (Eq. 12.77: the hubs' linear dashpots; rollers frictionless)."""
    return noc.mapped_dissipation(np.full(3, robot.c))


def bodies(robot: OmniRobot, sigma: float, rates: Array
           ) -> tuple[noc.RigidBodies, noc.RigidBodies]:
    """The four bodies at (σ, θ̇_a), world axes: (wheels, spatial; platform, planar), with
    M, T, Ṫ (and W for the wheels), Eqs. 12.63, 12.68, 12.71, 12.72."""
    rates = np.asarray(rates, dtype=float)
    e2, f2 = wheel_axes(sigma)
    P = twist_matrix(robot, sigma)
    omega = float(P[0] @ rates)
    # d(K⁻¹)/dt = −K⁻¹ K̇ K⁻¹ with K̇ rows [0, −ω e_iᵀ], so Ṗ = a K⁻¹ K̇ K⁻¹ = P K̇ P / a
    K_dot = np.column_stack([np.zeros(3), -omega * e2])
    P_dot = P @ K_dot @ P / robot.a
    T = np.zeros((3, 6, 3))
    Td = np.zeros((3, 6, 3))
    M = np.zeros((3, 6, 6))
    W = np.zeros((3, 6, 6))
    for w in range(3):
        e = np.array([e2[w, 0], e2[w, 1], 0.0])
        f = np.array([f2[w, 0], f2[w, 1], 0.0])
        unit = np.eye(3)[w]
        # ω_i = θ̇_i e_i + ω k (12.65); ċ_i = ċ + r ω f_i (wheel center above C_i)
        T[w, :3] = np.outer(e, unit) + np.outer(K3, P[0])
        T[w, 3:5] = P[1:]
        T[w, 3:] += robot.r * np.outer(f, P[0])
        # de_i/dt = ω f_i, df_i/dt = −ω e_i
        Td[w, :3] = omega * np.outer(f, unit) + np.outer(K3, P_dot[0])
        Td[w, 3:5] = P_dot[1:]
        Td[w, 3:] += robot.r * (np.outer(f, P_dot[0]) - omega * np.outer(e, P[0]))
        Iw = robot.J * np.eye(3) + (robot.I - robot.J) * np.outer(e, e)  # diag(I, J, J) (12.71)
        M[w] = noc.spatial_mass_matrix(Iw, robot.m_w)
        W[w] = noc.angular_velocity_matrix(T[w, :3] @ rates)  # (12.72)
    wheels = noc.RigidBodies(M, T, Td, W)
    platform = noc.RigidBodies(noc.planar_mass_matrix(robot.H, robot.m_p), P, P_dot)
    return wheels, platform


@dataclass(frozen=True)
class OmniTwistMap:
    """The robot's :class:`loopdyn.dynamics.noc.TwistMap`: state = (σ, θ̇_a)."""

    robot: OmniRobot

    def bodies(self, state: tuple[float, Array]) -> tuple[noc.Bodies, ...]:
        return bodies(self.robot, *state)


def model(robot: OmniRobot, sigma: float, rates: Array) -> noc.ReducedModel:
    """I, C(ω) and D by the shared core from the four bodies (Eq. 12.78)."""
    return noc.reduce(bodies(robot, sigma, rates), dissipation(robot))


def kinetic_energy(robot: OmniRobot, sigma: float, rates: Array) -> float:
    """½ Σ tᵢᵀ Mᵢ tᵢ over the four bodies."""
    return noc.kinetic_energy(rates, *bodies(robot, sigma, rates))


# --------------------------------------------------------------- the seed's closed forms
def inertia_coefficients(robot: OmniRobot) -> tuple[float, float]:
    """(α, β) of I = [α β β; β α β; β β α] (Sect. 12.5.2, after Eq. 12.73)."""
    lam2, r2 = robot.lam ** 2, robot.r ** 2
    alpha = robot.I + lam2 * (robot.H + 3 * robot.J + 15 * robot.m_w * r2 + 4 * robot.m_p * r2)
    beta = lam2 * (robot.H + 3 * robot.J - 3 * robot.m_w * r2 - 2 * robot.m_p * r2)
    return alpha, beta


def closed_form_inertia(robot: OmniRobot) -> Array:
    """I = (α − β) 1 + β 1 1ᵀ, constant."""
    alpha, beta = inertia_coefficients(robot)
    return (alpha - beta) * np.eye(3) + beta * np.ones((3, 3))


def closed_form_coriolis(robot: OmniRobot, omega: float) -> Array:
    """C(ω) = 2√3 λ² (3 m_w + m_p) r² ω [1, 1, 1]× (Eq. 12.79)."""
    k = 2.0 * np.sqrt(3.0) * robot.lam ** 2 * (3 * robot.m_w + robot.m_p) * robot.r ** 2
    return k * omega * CPM_ONES


def spin_equation(robot: OmniRobot) -> tuple[float, float]:
    """(k, g) of Exercise 12.7: ω̇ + k ω = f(t) with f(t) = g (τ₁ + τ₂ + τ₃).

    Summing the three rows of Eq. 12.78: 1ᵀI = (α + 2β) 1ᵀ and 1ᵀ[1,1,1]× = 0, with
    Σθ̇_i = −ω/λ (12.61), give k = c/(α + 2β) [1/s] and g = −λ/(α + 2β).
    """
    alpha, beta = inertia_coefficients(robot)
    return robot.c / (alpha + 2 * beta), -robot.lam / (alpha + 2 * beta)
