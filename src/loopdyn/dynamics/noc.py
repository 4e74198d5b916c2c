"""The natural orthogonal complement: body inertias reduced to the independent rates.

Sect. 12.3 of the seed: with the twists of all bodies written as t_i = T_i θ̇_a
(T_i the twist-shaping matrices, the natural orthogonal complement of the
constraints), the equations of motion in the independent rates θ̇_a are

    I θ̈_a + C θ̇_a = τ + δ + γ + Jᵀ w^W                                    (12.8a)
    I = Σ T_iᵀ M_i T_i,   C = Σ T_iᵀ (M_i Ṫ_i + W_i M_i T_i)               (12.8b)

the same sums that give Eqs. 12.27a-b (parallel robots), 12.52 (differential drive)
and 12.70 (omnidirectional robot). Bodies come in two kinds, freely mixed:

- :class:`RigidBodies`: rigid bodies with their mass matrices M_i at the mass
  center, spatial (6×6, twist [ω; ċ]) or planar (3×3, twist [ω; ċ] with ω scalar
  and ċ in the plane; a planar body has no gyroscopic term, W_i = O);
- :class:`GeneralizedBodies`: subsystems already modelled in their own generalized
  coordinates x_J (a serial leg: its I_J and C_J), mapped by ẋ_J = L_J θ̇_a; they add
  L_Jᵀ I_J L_J and L_Jᵀ (I_J L̇_J + C_J L_J), as the legs of Eq. 12.27.

Viscous joint dissipation maps the same way: with actuated rates damped by C_a and
unactuated ones θ̇_u = Θ θ̇_a by C_u, the dissipation function is ½ θ̇_aᵀ D θ̇_a with
D = C_a + Θᵀ C_u Θ (Sect. 12.5.1, D = C₁₂ + Θᵀ C₃₄ Θ).

This module knows no legs or wheels: a robot builds its bodies at each state (a
:class:`TwistMap`) and the functions below reduce them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..spatial import Array, skew


def _stack(a: Array | None, name: str, ndim: int = 3) -> Array | None:
    if a is None:
        return None
    a = np.asarray(a, dtype=float)
    if a.ndim == ndim - 1:
        a = a[None]
    if a.ndim != ndim:
        raise ValueError(f"{name}: expected a stack of matrices, got shape {a.shape}")
    return a


@dataclass(frozen=True)
class RigidBodies:
    """r rigid bodies of one kind (all spatial or all planar), stacked.

    Attributes:
        M: (r, k, k) mass matrices at the mass centers, k = 6 (spatial, diag(I_C, m 1₃))
            or 3 (planar, diag(I_zz, m 1₂)), world axes.
        T: (r, k, n) twist-shaping matrices: t_i = T_i θ̇_a, t_i = [ω_i; ċ_i].
        T_dot: (r, k, n) their time derivatives Ṫ_i along the motion (needed for C).
        W: (r, k, k) angular-velocity matrices W_i = diag(Ω_i, O) (spatial bodies);
            ``None`` means W_i = O (planar bodies, or no gyroscopic term).
    """

    M: Array
    T: Array
    T_dot: Array | None = None
    W: Array | None = None

    def __post_init__(self) -> None:
        for name in ("M", "T", "T_dot", "W"):
            object.__setattr__(self, name, _stack(getattr(self, name), name))
        r, k, _ = self.T.shape
        if self.M.shape != (r, k, k):
            raise ValueError(f"M has shape {self.M.shape}, expected {(r, k, k)} for T {self.T.shape}")
        if self.T_dot is not None and self.T_dot.shape != self.T.shape:
            raise ValueError(f"T_dot has shape {self.T_dot.shape}, expected {self.T.shape}")
        if self.W is not None and self.W.shape != self.M.shape:
            raise ValueError(f"W has shape {self.W.shape}, expected {self.M.shape}")

    @property
    def rates(self) -> int:
        return int(self.T.shape[2])


@dataclass(frozen=True)
class GeneralizedBodies:
    """Subsystems in their own generalized coordinates x_J, mapped by ẋ_J = L_J θ̇_a.

    Attributes:
        I: (r, m, m) their inertia matrices I_J(x_J).
        L: (r, m, n) the maps L_J.
        C: (r, m, m) their Coriolis matrices C_J(x_J, ẋ_J) (needed for C).
        L_dot: (r, m, n) L̇_J along the motion (needed for C).
    """

    I: Array
    L: Array
    C: Array | None = None
    L_dot: Array | None = None

    def __post_init__(self) -> None:
        for name in ("I", "L", "C", "L_dot"):
            object.__setattr__(self, name, _stack(getattr(self, name), name))
        r, m, _ = self.L.shape
        if self.I.shape != (r, m, m):
            raise ValueError(f"I has shape {self.I.shape}, expected {(r, m, m)} for L {self.L.shape}")
        if self.C is not None and self.C.shape != self.I.shape:
            raise ValueError(f"C has shape {self.C.shape}, expected {self.I.shape}")
        if self.L_dot is not None and self.L_dot.shape != self.L.shape:
            raise ValueError(f"L_dot has shape {self.L_dot.shape}, expected {self.L.shape}")

    @property
    def rates(self) -> int:
        return int(self.L.shape[2])


Bodies = RigidBodies | GeneralizedBodies


@runtime_checkable
class TwistMap(Protocol):
    """What a robot gives the core: its bodies at a state (twists from the independent
    rates, their rate terms, mass matrices)."""

    def bodies(self, state: Any) -> tuple[Bodies, ...]: ...


def _rates(groups: tuple[Bodies, ...]) -> int:
    if not groups:
        raise ValueError("no bodies given")
    n = {g.rates for g in groups}
    if len(n) != 1:
        raise ValueError(f"bodies map different numbers of independent rates: {sorted(n)}")
    return n.pop()


def generalized_inertia(*groups: Bodies) -> Array:
    """I = Σ T_iᵀ M_i T_i + Σ L_Jᵀ I_J L_J (Eqs. 12.8b, 12.27a, 12.52, 12.70), n × n."""
    n = _rates(groups)
    I = np.zeros((n, n))
    for g in groups:
        if isinstance(g, RigidBodies):
            for M, T in zip(g.M, g.T):
                I += T.T @ M @ T
        else:
            for I_J, L in zip(g.I, g.L):
                I += L.T @ I_J @ L
    return I


def coriolis_matrix(*groups: Bodies) -> Array:
    """C = Σ T_iᵀ (M_i Ṫ_i + W_i M_i T_i) + Σ L_Jᵀ (I_J L̇_J + C_J L_J) (Eqs. 12.8b, 12.27b).

    İ − 2C is skew-symmetric (Exercise 12.2) when the M_i are in world axes
    (Ṁ_i = W_i M_i − M_i W_i) and the C_J of the subsystems have that property.

    Raises:
        ValueError: A group lacks its rate terms (T_dot, or C and L_dot).
    """
    n = _rates(groups)
    C = np.zeros((n, n))
    for g in groups:
        if isinstance(g, RigidBodies):
            if g.T_dot is None:
                raise ValueError("RigidBodies without T_dot: the Coriolis matrix needs it")
            if g.W is None:
                for M, T, Td in zip(g.M, g.T, g.T_dot):
                    C += T.T @ (M @ Td)
            else:
                for M, T, Td, W in zip(g.M, g.T, g.T_dot, g.W):
                    C += T.T @ (M @ Td + W @ M @ T)
        else:
            if g.C is None or g.L_dot is None:
                raise ValueError("GeneralizedBodies without C and L_dot: the Coriolis "
                                 "matrix needs them")
            for I_J, L, C_J, Ld in zip(g.I, g.L, g.C, g.L_dot):
                C += L.T @ (I_J @ Ld + C_J @ L)
    return C


def exercise_coriolis_matrix(I_dot: Array, *groups: RigidBodies) -> Array:
    """C = ½[İ + TᵀMṪ − ṪᵀMT + Tᵀ(WM + MW)T], the form of Exercise 12.1, given İ.

    İ − 2C = ṪᵀMT − TᵀMṪ − Tᵀ(WM + MW)T is skew-symmetric by construction
    (Exercise 12.2); with İ the true rate of I it equals :func:`coriolis_matrix` (world-axes
    M_i have Ṁ_i = W_iM_i − M_iW_i).
    """
    C = 0.5 * np.array(I_dot, dtype=float)
    for g in groups:
        if g.T_dot is None:
            raise ValueError("RigidBodies without T_dot: the Coriolis matrix needs it")
        W = g.W if g.W is not None else np.zeros_like(g.M)
        for M, T, Td, Wi in zip(g.M, g.T, g.T_dot, W):
            C += 0.5 * (T.T @ M @ Td - Td.T @ M @ T + T.T @ (Wi @ M + M @ Wi) @ T)
    return C


def body_twists(rates: Array, group: RigidBodies) -> Array:
    """The twists t_i = T_i θ̇_a of a group, (r, k)."""
    return np.einsum("rkn,n->rk", group.T, np.asarray(rates, dtype=float))


def kinetic_energy(rates: Array, *groups: Bodies) -> float:
    """T = ½ Σ t_iᵀ M_i t_i + ½ Σ ẋ_Jᵀ I_J ẋ_J, body by body (Eq. 12.51)."""
    rates = np.asarray(rates, dtype=float)
    total = 0.0
    for g in groups:
        if isinstance(g, RigidBodies):
            t = body_twists(rates, g)
            total += 0.5 * float(np.einsum("rk,rkl,rl->", t, g.M, t))
        else:
            x = np.einsum("rmn,n->rm", g.L, rates)
            total += 0.5 * float(np.einsum("rm,rml,rl->", x, g.I, x))
    return total


def angular_velocity_matrix(omega: Array) -> Array:
    """W = diag(Ω, O), Ω the cross-product matrix of ω (spatial body, 6×6)."""
    W = np.zeros((6, 6))
    W[:3, :3] = skew(np.asarray(omega, dtype=float))
    return W


def spatial_mass_matrix(inertia: Array, mass: float) -> Array:
    """M = diag(I_C, m 1₃) (6×6, inertia about the mass center, world axes)."""
    M = np.zeros((6, 6))
    M[:3, :3] = inertia
    M[3:, 3:] = mass * np.eye(3)
    return M


def planar_mass_matrix(inertia_zz: float, mass: float) -> Array:
    """M' = diag(I_zz, m 1₂) (3×3, a body in planar motion; Sect. 12.5.1)."""
    return np.diag([float(inertia_zz), float(mass), float(mass)])


def mapped_dissipation(C_a: Array, Theta: Array | None = None,
                       C_u: Array | None = None) -> Array:
    """D = C_a + Θᵀ C_u Θ: dashpots on the actuated rates (C_a) and on the unactuated
    rates θ̇_u = Θ θ̇_a (C_u), as one n × n matrix on θ̇_a (Sect. 12.5.1)."""
    D = np.array(C_a, dtype=float, copy=True)
    if D.ndim == 1:
        D = np.diag(D)
    if Theta is not None:
        Theta = np.asarray(Theta, dtype=float)
        Cu = np.asarray(C_u, dtype=float)
        if Cu.ndim == 1:
            Cu = np.diag(Cu)
        D += Theta.T @ Cu @ Theta
    return D


@dataclass(frozen=True)
class ReducedModel:
    """I, C and D at one state: I θ̈_a + C θ̇_a = τ − D θ̇_a (+ other generalized forces)."""

    I: Array
    C: Array
    D: Array

    def torques(self, rates: Array, accelerations: Array) -> Array:
        """τ = I θ̈_a + C θ̇_a + D θ̇_a: what the actuators supply (inverse dynamics)."""
        return self.I @ accelerations + (self.C + self.D) @ rates

    def accelerations(self, rates: Array, torques: Array) -> Array:
        """θ̈_a = I⁻¹ (τ − C θ̇_a − D θ̇_a) (forward dynamics)."""
        return np.linalg.solve(self.I, torques - (self.C + self.D) @ rates)


def reduce(bodies: tuple[Bodies, ...] | list[Bodies], D: Array | None = None) -> ReducedModel:
    """I and C of these bodies (Eq. 12.8b), with the mapped dissipation D (default zero)."""
    groups = tuple(bodies)
    I = generalized_inertia(*groups)
    C = coriolis_matrix(*groups)
    return ReducedModel(I, C, np.zeros_like(I) if D is None else np.asarray(D, dtype=float))
