"""Analytic first derivatives of the actuator efforts (Eq. 12.31 in the form of Sect.
12.2) with respect to the independent coordinates u, their rates u̇ and accelerations ü,
per sample, for any mechanism.

The inverse dynamics of one sample is a chain of maps, each differentiated exactly:

- positions: the closures r(q) = 0 and the coordinates c(q) = u; by the implicit
  function theorem a change δu moves the tree along δq = T δu (T = [K; U]⁺ [0; 1], the
  least-norm map: the idle modes keep their values);
- velocities: A v = [0; u̇] with A = [K; U] (K the closure rows, recombined onto an
  orthonormal basis of their range so that redundant rows count once), v = A⁺ [0; u̇]
  plus the idle modes' rates; δv = -A⁺ (∂(A v)/∂q) δq + P (∂Aᵀ/∂q δq) (AAᵀ)⁻¹ [0; u̇],
  P the projector on the idle modes (the derivative of a pseudo-inverse);
- accelerations: the closures' and coordinates' accelerations Γ(q, v, v̇) = A v̇ +
  Ȧ v = [0; ü]; held idle modes, v̇ = A⁺ (...) least-norm; passive ones, the KKT system
  [M -Aᵀ; A 0] [v̇; μ] = [-h; [0; ü] - Ȧ v] (no generalized force on them: τ = Aᵀ μ);
- forces: τ = RNEA(q, v, v̇) + armature v̇ + damping v + springs - external wrench,
  differentiated by Pinocchio's ``computeRNEADerivatives``;
- efforts: Tᵀ S φ = Tᵀ τ (weighted least norm for redundant actuation), with the
  derivative of T.

Every derivative of a closure or coordinate row is a frame velocity or acceleration
derivative (:mod:`loopdyn.mechanism.closure_derivatives`). Terms of the form
∂(Aᵀ y)/∂q are needed only through their projections on a few directions w, where they
are yᵀ ∂(A w)/∂q.

Derivatives are along the tree's tangent space (Pinocchio's ``integrate``); a task's
orientation coordinates are its roll, pitch and yaw (as the trajectory files give
them), its rates ω and ω̇ (world axes), so ∂φ/∂u for those columns is with respect to
the angles, ∂φ/∂u̇ and ∂φ/∂ü with respect to ω and ω̇. The idle modes' state (their
coordinates and rates) is held: along a trajectory it is the integrated one at each
sample (:mod:`loopdyn.mechanism.idle`), an input of the sample, not differentiated
through the samples before it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..defaults import DEFAULT_MAX_CONDITION
from ..errors import LoopdynError
from ..spatial import Array, euler_rate_matrix, skew
from .closure_derivatives import LOCAL, Rows
from .kinematics import Scratch, shaping
from .model import Mechanism
from .motion import MASSLESS


@dataclass(frozen=True)
class EffortDerivatives:
    """Per sample (n samples, n_a actuators, n_u coordinates): the efforts ``phi``
    (n, n_a) and their derivatives ``du``, ``dud``, ``dudd`` (n, n_a, n_u) with respect
    to the coordinates, their rates and their accelerations (a task's rpy angles, and ω,
    ω̇ in world axes)."""

    t: Array
    phi: Array
    du: Array
    dud: Array
    dudd: Array


def _forces(mech: Mechanism, s: Scratch, q: Array, v: Array, vdot: Array,
            wrench: tuple[int, Array] | None, directions: Array
            ) -> tuple[Array, Array, Array, Array]:
    """(τ, ∂τ/∂q, ∂τ/∂v, M) at (q, v, v̇): RNEA, armature, damping, springs, less the
    external wrench. The wrench's ∂/∂q is given only along ``directions``' transposes
    (columns w: wᵀ ∂τ_wrench/∂q): its rows in the returned ∂τ/∂q are exact once
    projected on them (the only use)."""
    model, data = mech.model, s.data
    dq, dv, M = pin.computeRNEADerivatives(model, data, q, v, vdot)
    dq, dv = np.array(dq), np.array(dv)
    M = np.triu(M) + np.triu(M, 1).T + np.diag(mech.armature)
    tau = np.array(data.tau) + mech.armature * vdot + mech.damping * v + mech.spring_force(q)
    dv = dv + np.diag(mech.damping)
    iv, iq, k, _ = mech.springs
    if len(iv):
        dq[iv, iv] += k
    if wrench is not None:
        from .motion import external_forces

        tau = tau - external_forces(mech, s, q, wrench)
        dq = dq - _wrench_derivative(mech, s, q, wrench, directions)
    return tau, dq, dv, M


def _wrench_derivative(mech: Mechanism, s: Scratch, q: Array, wrench: tuple[int, Array],
                       directions: Array) -> Array:
    """∂(J_cᵀ w)/∂q projected on ``directions`` (nv, k) and lifted back by their
    pseudo-inverse: for each direction d, dᵀ ∂(J_cᵀ w)/∂q = ∂(wᵀ J_c d)/∂q, the wrench
    times the derivative of the mass centre's twist along d (the wrench at a point
    fixed on the body, constant in world axes)."""
    model, data = mech.model, s.data
    frame, w = wrench
    j = model.frames[int(frame)].parentJoint
    w = np.asarray(w, dtype=float)
    lever = model.inertias[j].lever
    rows = []
    for d in directions.T:
        pin.computeForwardKinematicsDerivatives(model, data, q, d, np.zeros(model.nv))
        nu = data.v[j]  # the joint's twist, local axes at its origin
        dv_q, JL = pin.getJointVelocityDerivatives(model, data, j, LOCAL)
        Rj = data.oMi[j].rotation
        Jw = Rj @ JL[3:]
        vc = Rj @ (nu.linear + np.cross(nu.angular, lever))  # the mass centre's velocity
        vc_q = Rj @ (dv_q[:3] - skew(lever) @ dv_q[3:]) - skew(vc) @ Jw
        w_q = Rj @ dv_q[3:] - skew(Rj @ nu.angular) @ Jw
        rows.append(w[:3] @ vc_q + w[3:] @ w_q)
    R = np.vstack(rows)
    return np.linalg.pinv(directions.T) @ R


def sample_derivatives(mech: Mechanism, s: Scratch, q: Array, v: Array, udot: Array,
                       uddot: Array, *, weights: Array | None = None,
                       wrench: tuple[int, Array] | None = None, idle: str = "passive"
                       ) -> tuple[Array, Array, Array, Array]:
    """(φ, ∂φ/∂u, ∂φ/∂u̇, ∂φ/∂ü) at an assembled configuration q with the tree's
    velocity v (admissible: T u̇ plus the idle modes' rates) and the coordinates'
    accelerations ü (the module's conventions).

    Raises:
        LoopdynError: A singular configuration, redundant coordinates, or actuators
            that do not drive every motion.
    """
    from .dynamics import inverse_sample

    q = np.asarray(q, dtype=float)
    udot = np.asarray(udot, dtype=float)
    uddot = np.asarray(uddot, dtype=float)
    shp = shaping(mech, s, q)
    if shp.rank_UN < shp.UN.shape[0]:
        raise LoopdynError("the coordinates do not fix the motion here (a singular "
                           "configuration, or redundant coordinates): no derivatives")
    res = inverse_sample(mech, s, q, udot, uddot, weights=weights, idle_rates=v,
                         wrench=wrench, shp=shp, idle=idle)
    v, vdot, phi = res.v, res.vdot, res.phi
    rows = Rows(mech, s, q)
    A, Ap, T, Ni, G = rows.A, rows.Ap, rows.T, rows.idle, rows.G
    n_k = rows.n_k
    n_u = T.shape[1]
    E_u = np.zeros((A.shape[0], n_u))
    E_u[n_k:] = np.eye(n_u)
    # positions: δq = T Ψ δu, Ψ the rpy angles' map to ω for a task's orientation
    Psi = np.eye(n_u)
    if mech.task is not None:
        rot = [k for k, i in enumerate(mech.task_rows) if i >= 3]
        if rot:
            pin.framesForwardKinematics(mech.model, s.data, q)
            from ..spatial import rpy_from_rotation

            rpy = rpy_from_rotation(s.data.oMf[mech.task_id].rotation)
            Psi[np.ix_(rot, rot)] = euler_rate_matrix(rpy)
    # velocities: v = A⁺ [0; u̇] + the idle rates
    v_q = rows.pinv_derivative(v, A @ v, rows.T_d, udot)
    # accelerations
    _, Gq, Gv = rows.accelerations(v, vdot)
    tau, tq, tv, M = _forces(mech, s, q, v, vdot, wrench,
                             np.hstack([T, Ni]) if Ni.shape[1] else T)
    # Ā δv̇ = [0; δü] - Γq δq - Γv δv: the part through A⁺, over the inputs (q, v, ü)
    base_q, base_v, base_u = -Ap @ Gq, -Ap @ Gv, T
    if Ni.shape[1] and idle == "passive":
        H = Ni.T @ M @ Ni
        lam, E = np.linalg.eigh(H)
        keep = lam > MASSLESS * max(float(np.diag(M).max()), 1e-300)
        Ek, lam_k, Em = E[:, keep], lam[keep], E[:, ~keep]
        mu = G @ (A @ tau)
        NM = Ni.T @ M
        # ζ (massive idle accelerations): H ζ = -Niᵀ(M δv̇_A + τq δq + τv δv) + Z(μ) δq
        sol = Ek / lam_k  # (d_i, k) → ζ = Ni Ek diag(1/λ) Ekᵀ (...)
        Pk = Ni @ sol @ Ek.T  # nv × d_i
        zq = -Pk @ (NM @ base_q + Ni.T @ tq - rows.z(mu))
        zv = -Pk @ (NM @ base_v + Ni.T @ tv)
        zu = -Pk @ (NM @ base_u)
        vdot_q, vdot_v, vdot_u = base_q + zq, base_v + zv, base_u + zu
        if Em.shape[1]:  # massless idle modes: held, least norm as A turns
            vdot_q = vdot_q + Ni @ Em @ Em.T @ rows.z(G @ (A @ vdot))
    else:
        vdot_q, vdot_v, vdot_u = base_q, base_v, base_u
        if Ni.shape[1]:
            vdot_q = vdot_q + Ni @ rows.z(G @ (A @ vdot))
    # total derivatives along δq (tangent) and the rate inputs
    dvdot_q = vdot_q + vdot_v @ v_q
    dtau_q = tq + tv @ v_q + M @ dvdot_q
    dtau_ud = tv @ T + M @ (vdot_v @ T)
    dtau_udd = M @ vdot_u
    # efforts: Tᵀ S φ = Tᵀ τ, with T's own derivative
    S = mech.S
    B = T.T @ S
    rho = tau - S @ phi
    sigma = G @ (A @ rho)
    dT_rho = -np.einsum("r,jrn->jn", sigma, rows.T_d)
    if Ni.shape[1]:
        P_rho = Ni @ (Ni.T @ rho)
        if np.abs(P_rho).max() > 1e-14 * np.abs(rho).max(initial=1e-300):
            dT_rho = dT_rho + (G @ rows.velocity_derivative(P_rho))[n_k:]
    rhs_q = T.T @ dtau_q + dT_rho
    if B.shape[0] == B.shape[1]:
        Binv = np.linalg.inv(B)
        dphi_q = Binv @ rhs_q
    else:
        w = np.ones(S.shape[1]) if weights is None else np.asarray(weights, dtype=float)
        Wi = 1.0 / w
        C = (B * Wi) @ B.T
        Binv = (Wi[:, None] * B.T) @ np.linalg.inv(C)  # φ = Binv Tᵀ τ
        lam_b = np.linalg.solve(C, T.T @ tau)
        x = T @ lam_b
        dT_lam = rows.pinv_derivative(x, E_u @ lam_b)  # ∂(T λ)/∂q at fixed λ
        # φ = W⁻¹ Bᵀ λ, C λ = Tᵀ τ (C = B W⁻¹ Bᵀ): dφ = W⁻¹ dBᵀ λ + Binv (Tᵀ dτ +
        # (dT)ᵀ ρ - B W⁻¹ dBᵀ λ), as dν - dB φ = Tᵀ dτ + (dT)ᵀ ρ; dBᵀ λ = Sᵀ ∂(T λ)/∂q
        dBt_lam = S.T @ dT_lam
        dphi_q = Wi[:, None] * dBt_lam + Binv @ (rhs_q - (B * Wi) @ dBt_lam)
    dphi_u = dphi_q @ T @ Psi
    dphi_ud = Binv @ (T.T @ dtau_ud)
    dphi_udd = Binv @ (T.T @ dtau_udd)
    return phi, dphi_u, dphi_ud, dphi_udd


def derivatives_trajectory(mech: Mechanism, t: Array, u: Array, udot: Array, uddot: Array,
                           *, q_start: Array, weights: Array | None = None,
                           wrench: tuple[int, Array] | None = None,
                           source: object | None = None, idle: str = "passive",
                           max_condition: float | None = DEFAULT_MAX_CONDITION
                           ) -> EffortDerivatives:
    """The efforts' derivatives along a trajectory: the inverse dynamics ``loopdyn
    inverse`` runs (:func:`loopdyn.mechanism.fast.inverse_trajectory_fast`: the branch
    followed from ``q_start``, the conditioning rule, the idle modes integrated) gives
    each sample's state, and :func:`sample_derivatives` its efforts and derivatives.

    Raises:
        InputError, WorkspaceError, BranchLostError, JointLimitError,
        SingularConfigurationError: As the inverse dynamics, naming the sample; the
            last also where the coordinates are redundant (no derivatives).
    """
    from ..errors import SingularConfigurationError
    from .fast import inverse_trajectory_fast
    from .trajectory import checked_samples

    t, u, udot, uddot, weights = checked_samples(mech, t, u, udot, uddot, weights, source)
    res = inverse_trajectory_fast(mech, t, u, udot, uddot, q_start=q_start,
                                  weights=weights, wrench=wrench, source=source, idle=idle,
                                  max_condition=max_condition)
    s = Scratch.of(mech)
    n, n_a, n_u = len(t), mech.S.shape[1], u.shape[1]
    phi = np.empty((n, n_a))
    du, dud, dudd = (np.empty((n, n_a, n_u)) for _ in range(3))
    for i in range(n):
        try:
            phi[i], du[i], dud[i], dudd[i] = sample_derivatives(
                mech, s, res.q[i], res.v[i], udot[i], uddot[i], weights=weights,
                wrench=wrench, idle=idle)
        except (LoopdynError, np.linalg.LinAlgError) as err:
            raise SingularConfigurationError(float(t[i]), str(err), index=i,
                                             source=source) from None
    return EffortDerivatives(np.asarray(t, dtype=float), phi, du, dud, dudd)
