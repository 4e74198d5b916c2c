"""Compiled Stewart kernels (:mod:`loopdyn.dynamics.kernels`): the legs' kinematics
(screws, Jacobians at C_M, rates and accelerations: Eqs. 12.13, 12.17, 12.21, 12.23)
and their Newton inverse kinematics."""

from __future__ import annotations

import numpy as np

from .kernels_base import (
    G_AXIS,
    G_SCALE_ACT,
    G_SCALE_LEGS,
    G_SCALE_TASK,
    G_TIPP,
    G_TIPR,
    G_XP,
    G_XR,
    N_ROBOT,
    _a1,
    _a2,
    _a3,
    _a4,
    _inner,
    _log3,
    _mv_into,
    _rot_axis,
    _scratch,
    inv6,
    jit,
)

# --- leg kinematics ---------------------------------------------------------------------


@jit
def leg_screws(XR, Xp, axis, prism, theta, S, tipR, tipp, tip_R_out, tip_p_out):
    """Forward kinematics of the six legs at joint values ``theta`` (6, 6).

    XR, Xp (6, 6, 3, 3), (6, 6, 3): joint placements in the parent joint frame (the
    first one in the world); axis (6, 6, 3) unit axes in the joint frames; prism (6, 6)
    True for prismatic joints. Writes the world joint screws S (6 legs, 6 joints, 6)
    and, with tipR, tipp (6, 3, 3), (6, 3) the tip frames in the last joint frames,
    their world poses into tip_R_out, tip_p_out.
    """
    Rj = np.empty((3, 3))
    Rq = np.empty((3, 3))
    Rw = np.empty((3, 3))
    pw = np.empty(3)
    for leg in range(6):
        # world pose (Rw, pw) of the current joint's parent frame
        for a in range(3):
            pw[a] = 0.0
            for b in range(3):
                Rw[a, b] = 1.0 if a == b else 0.0
        for k in range(6):
            # joint frame before its motion: (Rw, pw) · X_k
            x0, x1, x2 = Xp[leg, k, 0], Xp[leg, k, 1], Xp[leg, k, 2]
            o0 = pw[0] + Rw[0, 0] * x0 + Rw[0, 1] * x1 + Rw[0, 2] * x2
            o1 = pw[1] + Rw[1, 0] * x0 + Rw[1, 1] * x1 + Rw[1, 2] * x2
            o2 = pw[2] + Rw[2, 0] * x0 + Rw[2, 1] * x1 + Rw[2, 2] * x2
            for a in range(3):
                for b in range(3):
                    Rj[a, b] = Rw[a, 0] * XR[leg, k, 0, b] + Rw[a, 1] * XR[leg, k, 1, b] + \
                        Rw[a, 2] * XR[leg, k, 2, b]
            # world axis
            e0, e1, e2 = axis[leg, k, 0], axis[leg, k, 1], axis[leg, k, 2]
            u0 = Rj[0, 0] * e0 + Rj[0, 1] * e1 + Rj[0, 2] * e2
            u1 = Rj[1, 0] * e0 + Rj[1, 1] * e1 + Rj[1, 2] * e2
            u2 = Rj[2, 0] * e0 + Rj[2, 1] * e1 + Rj[2, 2] * e2
            q = theta[leg, k]
            if prism[leg, k]:
                S[leg, k, 0] = 0.0
                S[leg, k, 1] = 0.0
                S[leg, k, 2] = 0.0
                S[leg, k, 3] = u0
                S[leg, k, 4] = u1
                S[leg, k, 5] = u2
                pw[0] = o0 + u0 * q
                pw[1] = o1 + u1 * q
                pw[2] = o2 + u2 * q
                for a in range(3):
                    for b in range(3):
                        Rw[a, b] = Rj[a, b]
            else:
                S[leg, k, 0] = u0
                S[leg, k, 1] = u1
                S[leg, k, 2] = u2
                S[leg, k, 3] = o1 * u2 - o2 * u1  # o × ω
                S[leg, k, 4] = o2 * u0 - o0 * u2
                S[leg, k, 5] = o0 * u1 - o1 * u0
                _rot_axis(axis[leg, k], q, Rq)
                for a in range(3):
                    for b in range(3):
                        Rw[a, b] = Rj[a, 0] * Rq[0, b] + Rj[a, 1] * Rq[1, b] + Rj[a, 2] * Rq[2, b]
                pw[0], pw[1], pw[2] = o0, o1, o2
        for a in range(3):
            s = pw[a]
            for b in range(3):
                s += Rw[a, b] * tipp[leg, b]
            tip_p_out[leg, a] = s
            for b in range(3):
                tip_R_out[leg, a, b] = Rw[a, 0] * tipR[leg, 0, b] + Rw[a, 1] * tipR[leg, 1, b] + \
                    Rw[a, 2] * tipR[leg, 2, b]



@_inner
def _jacobians_at(S, c, J):
    """Leg Jacobians J (6, 6, 6) at the point c from the world screws S: column k of
    leg j is [ω; v_O + ω × c]."""
    for j in range(6):
        for k in range(6):
            w0, w1, w2 = S[j, k, 0], S[j, k, 1], S[j, k, 2]
            J[j, 0, k] = w0
            J[j, 1, k] = w1
            J[j, 2, k] = w2
            J[j, 3, k] = S[j, k, 3] + w1 * c[2] - w2 * c[1]
            J[j, 4, k] = S[j, k, 4] + w2 * c[0] - w0 * c[2]
            J[j, 5, k] = S[j, k, 5] + w0 * c[1] - w1 * c[0]



@_inner
def _sample_kinematics(XR, Xp, axis, prism, tipR, tipp, ks, theta, c, tw, tw_dot,
                       J, J_inv, T, theta_d, theta_dd, sc):
    """One sample: J_J at C_M (c), J_J⁻¹, T = (rows k_J of J_J⁻¹)⁻¹, θ̇_J = J_J⁻¹ t_M
    (Eq. 12.17) and θ̈_J = J_J⁻¹ (ṫ_M − J̇_J θ̇_J) (Eq. 12.23).

    The drift J̇_J θ̇_J is the classical acceleration of C_M at zero joint accelerations:
    with V the spatial velocity of a joint's parent body, the screw s_k moves as
    ṡ_k = V ×̂ s_k, so the end body's spatial acceleration is A = Σ (V ×̂ s_k) θ̇_k, and
    [ω̇; c̈] = [A_ω; A_v + A_ω × c + ω × ċ]. Returns 0, or 1 if a leg Jacobian or T⁻¹ is
    singular. ``sc`` is a :class:`Scratch`.
    """
    S, W, T_inv, rhs, V, A = sc.S, sc.W, sc.T_inv, sc.v6a, sc.v6b, sc.v6c
    leg_screws(XR, Xp, axis, prism, theta, S, tipR, tipp, sc.tR, sc.tp)
    _jacobians_at(S, c, J)
    for j in range(6):
        if not inv6(J[j], J_inv[j], W):
            return 1
    for j in range(6):
        for b in range(6):
            T_inv[j, b] = J_inv[j, ks[j], b]
    if not inv6(T_inv, T, W):
        return 1
    w0, w1, w2 = tw[0], tw[1], tw[2]
    cd0, cd1, cd2 = tw[3], tw[4], tw[5]
    for j in range(6):
        _mv_into(J_inv[j], tw, theta_d[j])
        # drift of leg j
        for a in range(6):
            V[a] = 0.0
            A[a] = 0.0
        for k in range(6):
            qd = theta_d[j, k]
            s0, s1, s2, s3, s4, s5 = S[j, k, 0], S[j, k, 1], S[j, k, 2], S[j, k, 3], \
                S[j, k, 4], S[j, k, 5]
            # V ×̂ s = [Vw × sw; Vw × sv + Vv × sw]
            A[0] += qd * (V[1] * s2 - V[2] * s1)
            A[1] += qd * (V[2] * s0 - V[0] * s2)
            A[2] += qd * (V[0] * s1 - V[1] * s0)
            A[3] += qd * (V[1] * s5 - V[2] * s4 + V[4] * s2 - V[5] * s1)
            A[4] += qd * (V[2] * s3 - V[0] * s5 + V[5] * s0 - V[3] * s2)
            A[5] += qd * (V[0] * s4 - V[1] * s3 + V[3] * s1 - V[4] * s0)
            V[0] += qd * s0
            V[1] += qd * s1
            V[2] += qd * s2
            V[3] += qd * s3
            V[4] += qd * s4
            V[5] += qd * s5
        rhs[0] = tw_dot[0] - A[0]
        rhs[1] = tw_dot[1] - A[1]
        rhs[2] = tw_dot[2] - A[2]
        rhs[3] = tw_dot[3] - (A[3] + A[1] * c[2] - A[2] * c[1] + w1 * cd2 - w2 * cd1)
        rhs[4] = tw_dot[4] - (A[4] + A[2] * c[0] - A[0] * c[2] + w2 * cd0 - w0 * cd2)
        rhs[5] = tw_dot[5] - (A[5] + A[0] * c[1] - A[1] * c[0] + w0 * cd1 - w1 * cd0)
        _mv_into(J_inv[j], rhs, theta_dd[j])
    return 0



@_inner
def _condition_bound(J_inv, T, d, legs, task, act):
    """‖T̂‖_F ‖T̂_a⁻¹‖_F, an upper bound of κ (and at most 6 times it; the measure and
    its terms: :func:`loopdyn.kinematics.jacobians.condition`) from J_J⁻¹ (6, 6, 6) and T
    (6, 6) at C_M, d (3,) C_M from the platform's origin; legs (6, 6), task (6,), act (6,)
    its scalings."""
    s1 = 6.0  # the platform's free joint: orthonormal rows
    for j in range(6):
        for k in range(6):
            r0, r1, r2 = J_inv[j, k, 0], J_inv[j, k, 1], J_inv[j, k, 2]
            v0, v1, v2 = J_inv[j, k, 3], J_inv[j, k, 4], J_inv[j, k, 5]
            a0 = r0 + d[1] * v2 - d[2] * v1
            a1 = r1 + d[2] * v0 - d[0] * v2
            a2 = r2 + d[0] * v1 - d[1] * v0
            row = (task[0] * task[0] * v0 * v0 + task[1] * task[1] * v1 * v1
                   + task[2] * task[2] * v2 * v2 + task[3] * task[3] * a0 * a0
                   + task[4] * task[4] * a1 * a1 + task[5] * task[5] * a2 * a2)
            s1 += legs[j, k] * legs[j, k] * row
    s2 = 0.0
    for k in range(6):
        w0, w1, w2 = T[0, k], T[1, k], T[2, k]
        u0 = T[3, k] - (w1 * d[2] - w2 * d[1])
        u1 = T[4, k] - (w2 * d[0] - w0 * d[2])
        u2 = T[5, k] - (w0 * d[1] - w1 * d[0])
        col = (u0 * u0 / (task[0] * task[0]) + u1 * u1 / (task[1] * task[1])
               + u2 * u2 / (task[2] * task[2]) + w0 * w0 / (task[3] * task[3])
               + w1 * w1 / (task[4] * task[4]) + w2 * w2 / (task[5] * task[5]))
        s2 += col / (act[k] * act[k])
    return np.sqrt(s1 * s2)



# batch_kinematics' run buffer X: its rows of P after the robot's
KINEMATICS_SLOTS = ("theta", "c", "offset", "tw", "tw_dot", "J_inv", "T", "theta_d",
                    "theta_dd", "bound")
(K_THETA, K_C, K_OFFSET, K_TW, K_TW_DOT, K_J_INV, K_T, K_THETA_D, K_THETA_DD,
 K_BOUND) = range(N_ROBOT, N_ROBOT + 10)


@jit
def batch_kinematics(G, prism, ks, X, P, start, stop):
    """:func:`_batch_kinematics` of samples [start, stop), its arrays unpacked from the
    robot's buffer G and the run's X (:data:`KINEMATICS_SLOTS`)."""
    return _batch_kinematics(
        _a4(G, P, G_XR), _a3(G, P, G_XP), _a3(G, P, G_AXIS), prism, _a3(G, P, G_TIPR),
        _a2(G, P, G_TIPP), ks, _a3(X, P, K_THETA), _a2(X, P, K_C), _a2(X, P, K_OFFSET),
        _a2(X, P, K_TW), _a2(X, P, K_TW_DOT), _a4(X, P, K_J_INV), _a3(X, P, K_T),
        _a3(X, P, K_THETA_D), _a3(X, P, K_THETA_DD), _a2(G, P, G_SCALE_LEGS),
        _a1(G, P, G_SCALE_TASK), _a1(G, P, G_SCALE_ACT), _a1(X, P, K_BOUND), start, stop)


@_inner
def _batch_kinematics(XR, Xp, axis, prism, tipR, tipp, ks, theta, c, offset, tw, tw_dot,
                      J_inv, T, theta_d, theta_dd, legs, task, act, bound, start, stop):
    """:func:`_sample_kinematics` for samples [start, stop) (leading axis), with the
    Frobenius bound of κ (:func:`_condition_bound`; offset (n, 3): C_M from the
    platform's origin). J_J itself is not kept (:func:`batch_jacobians` gives it).
    Returns the index of the first singular sample, or -1."""
    sc = _scratch()
    J = np.empty((6, 6, 6))
    for i in range(start, stop):
        if _sample_kinematics(XR, Xp, axis, prism, tipR, tipp, ks, theta[i], c[i], tw[i],
                              tw_dot[i], J, J_inv[i], T[i], theta_d[i], theta_dd[i], sc):
            return i
        bound[i] = _condition_bound(J_inv[i], T[i], offset[i], legs, task, act)
    return -1



@jit
def batch_jacobians(XR, Xp, axis, prism, tipR, tipp, theta, c, J):
    """Leg Jacobians J (n, 6, 6, 6) at C_M (c (n, 3)) for leg joints theta (n, 6, 6)."""
    sc = _scratch()
    for i in range(theta.shape[0]):
        leg_screws(XR, Xp, axis, prism, theta[i], sc.S, tipR, tipp, sc.tR, sc.tp)
        _jacobians_at(sc.S, c[i], J[i])



# --- leg inverse kinematics -------------------------------------------------------------


@jit
def newton_legs(XR, Xp, axis, prism, tipR, tipp, target_R, target_p, guess, tol, max_iter,
                out):
    """Leg joints closing every loop: Newton's method on all legs at once from
    ``guess`` (6, 6), the residual of leg j the world rotation vector of
    target_R[j] tip_Rᵀ and the tip position error, the Jacobian the legs' screws at
    the tip. Once the largest residual is below ``tol`` one more step is taken (the
    solution is then at round-off). Returns the number of iterations, or -1 if it did
    not converge or met a singular Jacobian."""
    S = np.empty((6, 6, 6))
    tR = np.empty((6, 3, 3))
    tp = np.empty((6, 3))
    Jt = np.empty((6, 6))
    Ji = np.empty((6, 6))
    Wk = np.empty((6, 12))
    dR = np.empty((3, 3))
    e = np.empty(6)
    rv = np.empty(3)
    for j in range(6):
        for k in range(6):
            out[j, k] = guess[j, k]
    for it in range(max_iter):
        leg_screws(XR, Xp, axis, prism, out, S, tipR, tipp, tR, tp)
        worst = 0.0
        for j in range(6):
            for a in range(3):
                for b in range(3):
                    dR[a, b] = target_R[j, a, 0] * tR[j, b, 0] + target_R[j, a, 1] * \
                        tR[j, b, 1] + target_R[j, a, 2] * tR[j, b, 2]
            _log3(dR, rv)
            e[0], e[1], e[2] = rv[0], rv[1], rv[2]
            for a in range(3):
                e[3 + a] = target_p[j, a] - tp[j, a]
            for a in range(6):
                if not abs(e[a]) <= worst:  # NaN propagates
                    worst = abs(e[a])
            # Jacobian of [rotation; tip position] of leg j: its screws taken at the tip
            for k in range(6):
                w0, w1, w2 = S[j, k, 0], S[j, k, 1], S[j, k, 2]
                Jt[0, k] = w0
                Jt[1, k] = w1
                Jt[2, k] = w2
                Jt[3, k] = S[j, k, 3] + w1 * tp[j, 2] - w2 * tp[j, 1]
                Jt[4, k] = S[j, k, 4] + w2 * tp[j, 0] - w0 * tp[j, 2]
                Jt[5, k] = S[j, k, 5] + w0 * tp[j, 1] - w1 * tp[j, 0]
            if not inv6(Jt, Ji, Wk):
                return -1
            for a in range(6):
                s = 0.0
                for b in range(6):
                    s += Ji[a, b] * e[b]
                out[j, a] += s
        if not np.isfinite(worst):
            return -1
        if worst < tol:
            return it + 1
    return -1
