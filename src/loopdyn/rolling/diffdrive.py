"""Differential-drive robot with a caster wheel (seed Sect. 12.5.1, Fig. 12.6).

Five bodies (Sect. 12.5.1): the driven wheels 1 and 2 and the caster wheel 3
(spatial, 6×6), the caster bracket 4 and the platform 5 (planar, 3×3). Independent
rates θ̇_a = [θ̇₁, θ̇₂]; unactuated θ_u = [θ₃, ψ] (Eq. 12.35).

Conventions (docs/ROLLING.md): platform frame {i, j, k} with j forward, k up
and i = j × k to the right, along the wheel axle; σ is the angle from the world x axis
to j, counterclockwise. O is the midpoint of the axle; wheel 1 is at O + (l/2) i (the
right wheel), wheel 2 at O − (l/2) i, both of radius r with angular velocities
−θ̇ᵢ i + ω k (θ̇ᵢ > 0 rolls forward). The mass center is C = O − a j, the swivel axis
P = O − (a + b) j, the caster hub O₃ = P + d f₃ with the bracket frame

    e₃ = −sin ψ i + cos ψ j  (caster axle),   f₃ = −cos ψ i − sin ψ j,

ψ the caster angle from the platform, counterclockwise about k; ψ = π/2 puts the hub
straight behind P, where forward motion keeps it. The caster wheel turns at
θ̇₃ e₃ + ω₄ k with ω₄ = ω + ψ̇.

Kinematics (the seed cites Sect. 10.5.1, not included; derived here from rolling
without slipping). The axle midpoint moves along j only:

    ω = ρδ (θ̇₁ − θ̇₂),   ċ_O = (r/2)(θ̇₁ + θ̇₂) j,   ċ = ċ_O + a ω i          (12.41)

The pivot moves at ṗ = r[(θ̇₁ + θ̇₂)/2 j + α(θ̇₁ − θ̇₂) i]; the hub, at ṗ − d ω₄ e₃,
must move at −r θ̇₃ f₃, so θ̇₃ = −ṗ·f₃/r and ω₄ = ṗ·e₃/d, i.e. [θ̇₃; ψ̇] = Θ(ψ) θ̇_a with

    Θ = [ α cos ψ + ½ sin ψ             −α cos ψ + ½ sin ψ         ]
        [ ρ(½ cos ψ − α sin ψ − δ)      ρ(½ cos ψ + α sin ψ + δ)   ]

whose time derivative is the seed's Eq. 12.53 (tested).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..dynamics import noc
from ..spatial import Array
from .description import DiffDriveRobot

K3 = np.array([0.0, 0.0, 1.0])
_PLUS = np.array([1.0, 1.0])
_MINUS = np.array([1.0, -1.0])


def _v3(v: Array) -> Array:
    return np.array([v[0], v[1], 0.0])


def platform_axes(sigma: float) -> tuple[Array, Array]:
    """(i, j) in world coordinates (2-D): i to the right along the axle, j forward."""
    s, c = np.sin(sigma), np.cos(sigma)
    return np.array([s, -c]), np.array([c, s])


def caster_axes(sigma: float, psi: float) -> tuple[Array, Array]:
    """(e₃, f₃) in world coordinates (2-D): the caster axle and the swivel-to-hub direction."""
    i, j = platform_axes(sigma)
    s, c = np.sin(psi), np.cos(psi)
    return -s * i + c * j, -c * i - s * j


def Theta(robot: DiffDriveRobot, psi: float) -> Array:
    """Θ(ψ): [θ̇₃; ψ̇] = Θ θ̇_a (derived above; the seed's θ_ij of Sect. 10.5.1)."""
    al, de, rho = robot.alpha, robot.delta, robot.rho
    s, c = np.sin(psi), np.cos(psi)
    return np.array([[al * c + 0.5 * s, -al * c + 0.5 * s],
                     [rho * (0.5 * c - al * s - de), rho * (0.5 * c + al * s + de)]])


def Theta_prime(robot: DiffDriveRobot, psi: float) -> Array:
    """dΘ/dψ, so that Θ̇ = ψ̇ dΘ/dψ (Eq. 12.53)."""
    al, rho = robot.alpha, robot.rho
    s, c = np.sin(psi), np.cos(psi)
    return np.array([[-al * s + 0.5 * c, al * s + 0.5 * c],
                     [rho * (-al * c - 0.5 * s), rho * (al * c - 0.5 * s)]])


def platform_twist(robot: DiffDriveRobot, sigma: float, rates: Array) -> tuple[float, Array]:
    """(ω, ċ): the platform's angular velocity and the velocity of C (Eq. 12.41)."""
    rates = np.asarray(rates, dtype=float)
    i, j = platform_axes(sigma)
    omega = robot.r / robot.l * (rates[0] - rates[1])
    speed = 0.5 * robot.r * (rates[0] + rates[1])
    return float(omega), speed * j + robot.a * omega * i


def side_slip(robot: DiffDriveRobot, sigma: float, omega: float, cdot: Array) -> float:
    """ċ·i − a ω: the sideways velocity of the axle midpoint, zero on a feasible path."""
    i, _ = platform_axes(sigma)
    return float(np.dot(cdot, i) - robot.a * omega)


def wheel_motion(robot: DiffDriveRobot, sigma: float, omega: float, cdot: Array,
                 domega: float, cddot: Array) -> tuple[Array, Array]:
    """Wheel rates θ̇_a and accelerations θ̈_a for a platform motion (the inverse of
    Eq. 12.41, ignoring any sideways velocity: check :func:`side_slip` first)."""
    i, j = platform_axes(sigma)
    speed = float(np.dot(cdot, j))
    # d/dt (ċ·j) = c̈·j + ċ·dj/dt, dj/dt = −ω i
    dspeed = float(np.dot(cddot, j)) - omega * float(np.dot(cdot, i))
    half = 0.5 * robot.l
    rates = np.array([speed + half * omega, speed - half * omega]) / robot.r
    acc = np.array([dspeed + half * domega, dspeed - half * domega]) / robot.r
    return rates, acc


def dissipation(robot: DiffDriveRobot, psi: float) -> Array:
    """D(ψ) = C₁₂ + Θᵀ C₃₄ Θ (Sect. 12.5.1): axle dashpots c₁, c₂, caster c₃, swivel c₄."""
    return noc.mapped_dissipation([robot.c1, robot.c2], Theta(robot, psi),
                                  [robot.c3, robot.c4])


def bodies(robot: DiffDriveRobot, sigma: float, psi: float, rates: Array
           ) -> tuple[noc.RigidBodies, noc.RigidBodies]:
    """The five bodies at (σ, ψ, θ̇_a), world axes: (wheels 1, 2 and caster, spatial;
    bracket and platform, planar), each with M, T, Ṫ (and W), Eqs. 12.37-12.50."""
    rates = np.asarray(rates, dtype=float)
    r, l, d = robot.r, robot.l, robot.d
    rd = r / l  # ρδ
    i2, j2 = platform_axes(sigma)
    e2, f2 = caster_axes(sigma, psi)
    i, j, e3, f3 = _v3(i2), _v3(j2), _v3(e2), _v3(f2)
    Th = Theta(robot, psi)
    psi_dot = float(Th[1] @ rates)
    Th_dot = Theta_prime(robot, psi) * psi_dot  # Eq. 12.53
    bar = Th[1] + rd * _MINUS  # [θ̄₂₁, θ̄₂₂] (Eq. 12.45b)
    omega = rd * float(_MINUS @ rates)
    omega4 = float(bar @ rates)  # ω + ψ̇ (Eq. 12.47a)

    T = np.zeros((3, 6, 2))
    Td = np.zeros((3, 6, 2))
    # driven wheels (12.37, 12.38): ω₁ = −θ̇₁ i + ω k, ċ₁ = r θ̇₁ j; di/dt = ω j, dj/dt = −ω i
    for w in (0, 1):
        T[w, :3] = rd * np.outer(K3, _MINUS)
        T[w, :3, w] -= i
        T[w, 3:, w] = r * j
        Td[w, :3, w] = -omega * j
        Td[w, 3:, w] = -r * omega * i
    # caster wheel (12.39, 12.45, 12.46): ω₃ = θ̇₃ e₃ + ω₄ k, ċ₃ = −r θ̇₃ f₃;
    # de₃/dt = ω₄ f₃, df₃/dt = −ω₄ e₃
    T[2, :3] = np.outer(e3, Th[0]) + np.outer(K3, bar)
    T[2, 3:] = -r * np.outer(f3, Th[0])
    Td[2, :3] = omega4 * np.outer(f3, Th[0]) + np.outer(e3, Th_dot[0]) + np.outer(K3, Th_dot[1])
    Td[2, 3:] = r * omega4 * np.outer(e3, Th[0]) - r * np.outer(f3, Th_dot[0])

    M = np.zeros((3, 6, 6))
    Jw = robot.H * np.eye(3) + (robot.I - robot.H) * np.outer(i, i)  # diag(I, H, H) in {i, j, k}
    Jc = 0.25 * robot.m_c * r ** 2 * (np.eye(3) + np.outer(e3, e3))  # diag(2, 1, 1) in {e₃, f₃, k}
    M[0] = M[1] = noc.spatial_mass_matrix(Jw, robot.m_w)
    M[2] = noc.spatial_mass_matrix(Jc, robot.m_c)
    W = np.array([noc.angular_velocity_matrix(T[b, :3] @ rates) for b in range(3)])
    spatial = noc.RigidBodies(M, T, Td, W)

    P = np.zeros((2, 3, 2))
    Pd = np.zeros((2, 3, 2))
    # bracket (12.47-12.50): ω₄ = θ̄ᵀ θ̇_a, ċ₄ = −r θ̇₃ f₃ + (d/2) ω₄ e₃
    P[0, 0] = bar
    P[0, 1:] = 0.5 * d * np.outer(e2, bar) - r * np.outer(f2, Th[0])
    Pd[0, 0] = Th_dot[1]
    Pd[0, 1:] = (0.5 * d * (omega4 * np.outer(f2, bar) + np.outer(e2, Th_dot[1]))
                 + r * omega4 * np.outer(e2, Th[0]) - r * np.outer(f2, Th_dot[0]))
    # platform (12.41): ω = ρδ(θ̇₁ − θ̇₂), ċ = r[(λ i + j/2) θ̇₁ + (−λ i + j/2) θ̇₂]
    lam = robot.lam
    P[1, 0] = rd * _MINUS
    P[1, 1:] = 0.5 * r * np.outer(j2, _PLUS) + r * lam * np.outer(i2, _MINUS)
    Pd[1, 1:] = -0.5 * r * omega * np.outer(i2, _PLUS) + r * lam * omega * np.outer(j2, _MINUS)
    Mp = np.array([noc.planar_mass_matrix(robot.I_b, robot.m_b),
                   noc.planar_mass_matrix(robot.I_p, robot.m_p)])
    planar = noc.RigidBodies(Mp, P, Pd)
    return spatial, planar


@dataclass(frozen=True)
class DiffDriveTwistMap:
    """The robot's :class:`loopdyn.dynamics.noc.TwistMap`: state = (σ, ψ, θ̇_a)."""

    robot: DiffDriveRobot

    def bodies(self, state: tuple[float, float, Array]) -> tuple[noc.Bodies, ...]:
        return bodies(self.robot, *state)


def model(robot: DiffDriveRobot, sigma: float, psi: float, rates: Array) -> noc.ReducedModel:
    """I(ψ), C(ψ, θ̇_a) and D(ψ) by the shared core from the five bodies:
    I θ̈_a + C θ̇_a = τ − D θ̇_a (Sect. 12.5.1)."""
    return noc.reduce(bodies(robot, sigma, psi, rates), dissipation(robot, psi))


def kinetic_energy(robot: DiffDriveRobot, sigma: float, psi: float, rates: Array) -> float:
    """½ Σ tᵢᵀ Mᵢ tᵢ over the five bodies (Eq. 12.51)."""
    return noc.kinetic_energy(rates, *bodies(robot, sigma, psi, rates))


# --------------------------------------------------------------- the seed's closed forms
def closed_form_inertia(robot: DiffDriveRobot, psi: float) -> Array:
    """I = I_w + I_c + I_b + I_p as printed in Sect. 12.5.1."""
    r, d, rho, lam = robot.r, robot.d, robot.rho, robot.lam
    rd2 = (robot.r / robot.l) ** 2
    Th = Theta(robot, psi)
    t1 = Th[0]                                  # [θ₁₁, θ₁₂]
    bar = Th[1] + (robot.r / robot.l) * _MINUS  # [θ̄₂₁, θ̄₂₂]
    diag = robot.I + 2 * rd2 * robot.H + robot.m_w * r ** 2
    Iw = np.array([[diag, -2 * rd2 * robot.H], [-2 * rd2 * robot.H, diag]])
    Ic = 0.25 * robot.m_c * r ** 2 * (6 * np.outer(t1, t1) + np.outer(bar, bar))
    Ib = robot.I_b * np.outer(bar, bar) + 0.25 * robot.m_b * d ** 2 * (
        np.outer(bar, bar) + 4 * rho ** 2 * np.outer(t1, t1))
    Ip = robot.I_p * rd2 * np.array([[1.0, -1.0], [-1.0, 1.0]]) + robot.m_p * r ** 2 * np.array(
        [[0.25 + lam ** 2, 0.25 - lam ** 2], [0.25 - lam ** 2, 0.25 + lam ** 2]])
    return Iw + Ic + Ib + Ip


def closed_form_coriolis_forces(robot: DiffDriveRobot, psi: float, rates: Array, *,
                                platform_term: bool = True) -> Array:
    """C(θ, θ̇_a) θ̇_a from the summary of Sect. 12.5.1, with two corrections (docs/SEED-ERRATA.md):

    - the bracket's I_b term carries θ̄₂₁, θ̄₂₂ (θ₄ of Eq. 12.47b), and the caster's
      first line reads θ̄₂₁(θ̇₂₁θ̇₁ + θ̇₂₂θ̇₂) (printed θ̇₁₂θ̇₁), as the seed's own
      T₃ᵀM₃Ṫ₃ and θ₄θ̇₄ᵀ give;
    - the platform adds m_p λ r² ω [−θ̇₂; θ̇₁] (its T₅ᵀM₅Ṫ₅, zero only for a = 0),
      which the seed drops: a constant inertia contribution does not make Ṫ₅ vanish.
      ``platform_term=False`` gives the seed's sum without it.
    """
    rates = np.asarray(rates, dtype=float)
    r, d, rho, lam = robot.r, robot.d, robot.rho, robot.lam
    Th = Theta(robot, psi)
    t1 = Th[0]
    bar = Th[1] + (robot.r / robot.l) * _MINUS
    psi_dot = float(Th[1] @ rates)
    Thd = Theta_prime(robot, psi) * psi_dot    # [[θ̇₁₁, θ̇₁₂], [θ̇₂₁, θ̇₂₂]] (12.53)
    omega4 = float(bar @ rates)
    c11 = 0.5 * Thd[1, 0] + rho * t1[0] * omega4
    c12 = 0.5 * bar[0] * omega4 - rho * Thd[0, 0]
    c21 = 0.5 * Thd[1, 1] + rho * t1[1] * omega4
    c22 = 0.5 * bar[1] * omega4 - rho * Thd[0, 1]
    s1 = float(Thd[0] @ rates)   # θ̇₁₁θ̇₁ + θ̇₁₂θ̇₂
    s2 = float(Thd[1] @ rates)   # θ̇₂₁θ̇₁ + θ̇₂₂θ̇₂
    out = 0.25 * robot.m_c * r ** 2 * (6 * t1 * s1 + bar * s2)
    out += robot.I_b * s2 * bar
    out += 0.5 * robot.m_b * d ** 2 * (c11 * rates[0] + c21 * rates[1]) * bar
    out -= robot.m_b * d ** 2 * rho * (c12 * rates[0] + c22 * rates[1]) * t1
    if platform_term:
        omega = robot.r / robot.l * (rates[0] - rates[1])
        out += robot.m_p * lam * r ** 2 * omega * np.array([-rates[1], rates[0]])
    return out
