"""The idle modes' own motion between two samples (the passive part of Sect. 12.2's
state-variable model, Eq. 12.32, with the coordinates prescribed).

Between samples t₀ and t₁ the coordinates' rates follow the cubic Hermite interpolant
of their rates and accelerations at both ends (so the accelerations integrate exactly
to the change of rates), and the tree moves as the motion and the idle modes' own
dynamics make it: q̇ = v, v̇ = the closure-consistent acceleration with ü(t) and
(N_iᵀ M N_i) ζ̇ = -N_iᵀ τ₀ on the idle modes (:func:`loopdyn.mechanism.motion.
motion`). The state (a chart δ about q₀ and v) is integrated, error-controlled, by
scipy's Radau IIA method (implicit, order 5, stiff-capable: a rod spinning against its
joints' damping with a time constant far below the sample interval is stable), its
Jacobian the stiff linear part (the idle modes' damping and springs through their
inertia), where that part's rates times the interval exceed 1; elsewhere (a free spin)
by the explicit Runge-Kutta 4(5) pair, whose steps cost less. At t₁ the caller closes the loops on the sample's coordinates from the
result (a correction at the tolerance's level) and takes its idle rates.

The tolerance: ``rtol`` relative and ``rtol`` × 1e-3 absolute (rad, m, rad/s, m/s) on
every component of the state; the tests show the efforts converge as it tightens.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from scipy.integrate import solve_ivp

from ..spatial import Array
from .kinematics import Scratch, coordinate_drift, coordinate_map, shaping
from .model import Mechanism
from .motion import MASSLESS, idle_inertia, motion

RTOL = 1e-7  # the default relative tolerance of the integration between samples


def has_inertia(mech: Mechanism, s: Scratch, q: Array) -> bool:
    """Whether some idle mode at q has inertia (moves by its own dynamics)."""
    Ni = shaping(mech, s, q).idle
    return bool(Ni.shape[1]) and bool(idle_inertia(mech, s, q, Ni, MASSLESS)[1].size)


def is_stiff(mech: Mechanism, s: Scratch, q: Array) -> bool:
    """Whether the idle modes at q feel damping or springs (the motions an explicit step
    on the samples cannot follow when their time constant is short)."""
    Ni = shaping(mech, s, q).idle
    if not Ni.shape[1]:
        return False
    weight = np.abs(mech.damping) + np.abs(_stiffness(mech))
    felt = np.abs(Ni.T @ (weight[:, None] * Ni)).max()
    return bool(felt > 1e-9 * weight.max(initial=0.0)) and bool(felt > 0.0)


def is_coupled(mech: Mechanism, s: Scratch, q: Array, tol: float = 1e-9) -> bool:
    """Whether the idle modes at q couple inertially to the motions the coordinates
    drive: ‖Tᵀ M N_i‖ beyond ``tol`` × ‖Tᵀ M T‖ (the spin of an axisymmetric rod between
    two balls does not: its error leaves the efforts alone; a passive elbow does)."""
    shp = shaping(mech, s, q)
    Ni, T = shp.idle, shp.T
    if not Ni.shape[1] or not T.shape[1]:
        return False
    M, _, _ = idle_inertia(mech, s, q, Ni, MASSLESS)
    return bool(np.linalg.norm(T.T @ M @ Ni, 2) > tol * np.linalg.norm(T.T @ M @ T, 2))


def _stiffness(mech: Mechanism) -> Array:
    """(nv,) the joints' spring stiffness at their velocity slots (0 elsewhere)."""
    k = np.zeros(mech.nv)
    iv, _, k_s, _ = mech.springs
    if len(iv):
        k[list(iv)] = k_s
    return k


def _rates_at(h: float, ud0: Array, udd0: Array, ud1: Array, udd1: Array):
    """ü(τ) on [0, h]: the derivative of the cubic Hermite of the rates."""
    def udd(tau: float) -> Array:
        x = min(max(tau / h, 0.0), 1.0)
        return ((6 * x * x - 6 * x) * (ud0 - ud1) / h + (3 * x * x - 4 * x + 1) * udd0
                + (3 * x * x - 2 * x) * udd1)
    return udd


def coordinate_rates(mech: Mechanism, s: Scratch, q: Array, v: Array, vdot: Array
                     ) -> tuple[Array, Array]:
    """(u̇, ü) the coordinates' rates and accelerations of the tree's state (q, v, v̇):
    U v and U v̇ + U̇ v."""
    U = coordinate_map(mech, s, q)
    return U @ v, U @ vdot + coordinate_drift(mech, s, q, v)


def advance(mech: Mechanism, s: Scratch, q0: Array, v0: Array, vdot0: Array, h: float,
            ud1: Array, udd1: Array, *, rtol: float = RTOL,
            wrench: tuple[int, Array] | None = None) -> tuple[Array, Array]:
    """The tree's (q, v) a time ``h`` after the state (q₀, v₀, v̇₀) of the previous
    sample, the coordinates reaching rates ``ud1`` and accelerations ``udd1`` and the
    idle modes moving by their own dynamics (module docstring); ``wrench`` a constant
    external wrench (:func:`loopdyn.mechanism.motion.external_forces`).

    Raises:
        LoopdynError: The coordinates do not determine the motion on the way.
        TrajectoryError: never; a failed integration raises ``RuntimeError``.
    """
    model = mech.model
    nv = model.nv
    q0 = np.asarray(q0, dtype=float)
    ud0, udd0 = coordinate_rates(mech, s, q0, v0, vdot0)
    uddot = _rates_at(h, ud0, udd0, np.asarray(ud1, dtype=float),
                      np.asarray(udd1, dtype=float))
    ARG1 = pin.ArgumentPosition.ARG1

    def rhs(tau: float, y: Array) -> Array:
        delta, v = y[:nv], y[nv:]
        q = pin.integrate(model, q0, delta)
        shp = shaping(mech, s, q)
        v = shp.N @ (shp.N.T @ v)  # on the admissible motions (ker K)
        vdot, _ = motion(mech, s, q, v, uddot(tau), shp, wrench=wrench)
        D = pin.dIntegrate(model, q0, delta, ARG1)
        return np.concatenate([np.linalg.solve(D, v), vdot])

    # the Jacobian's stiff part: the idle modes' damping and springs through their inertia
    Ni = shaping(mech, s, q0).idle
    _, lam, E = idle_inertia(mech, s, q0, Ni, MASSLESS)
    A = (Ni @ E) @ ((E.T @ Ni.T) / lam[:, None]) if lam.size else np.zeros((nv, nv))
    k = _stiffness(mech)
    J = np.zeros((2 * nv, 2 * nv))
    J[:nv, nv:] = np.eye(nv)
    J[nv:, :nv] = -A * k[None, :]
    J[nv:, nv:] = -A * mech.damping[None, :]
    y0 = np.concatenate([np.zeros(nv), np.asarray(v0, dtype=float)])
    # stiff over this interval (the damping's and springs' rates times h beyond 1):
    # Radau with that Jacobian; else an explicit Runge-Kutta pair (cheaper steps), tried
    # first over the whole interval (its error estimate then shortens it if need be)
    if h * np.abs(J[nv:]).sum(axis=1).max(initial=0.0) > 1.0:
        sol = solve_ivp(rhs, (0.0, h), y0, method="Radau", rtol=rtol, atol=rtol * 1e-3,
                        jac=lambda tau, y: J)
    else:
        sol = solve_ivp(rhs, (0.0, h), y0, method="RK45", rtol=rtol, atol=rtol * 1e-3,
                        first_step=h)
    if not sol.success:
        raise RuntimeError(f"the idle modes' integration failed: {sol.message}")
    y = sol.y[:, -1]
    return pin.integrate(model, q0, y[:nv]), y[nv:]
