"""Compiled Stewart kernels (:mod:`loopdyn.dynamics.kernels`): the platform's
Newton-Euler equation and the reduced model (Eqs. 12.11, 12.27a), per block and one
state at a time (the simulator, control loops)."""

from __future__ import annotations

import numpy as np

from .kernels_base import (
    G_AXIS,
    G_COM,
    G_END_P,
    G_END_R,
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
    _mm_into,
    _mmt_into,
    _mtm_into,
    _mtv_into,
    _mv_into,
    _scratch,
    inv6,
    jit,
)
from .kernels_legs import _condition_bound, _sample_kinematics, leg_screws, newton_legs

# --- the platform -----------------------------------------------------------------------


@_inner
def _world_inertia(R, inertia, out):
    """out = R I_c Rᵀ, the platform's inertia at C_M in world axes."""
    RI = np.empty((3, 3))
    _mm_into(R, inertia, RI)
    _mmt_into(RI, R, out)



@_inner
def _platform_wrench(J_inv, tau, R, inertia, mass, gravity, tw, tw_dot, w_ext, out):
    """out = [I_c ω̇ + ω × I_c ω; m (c̈ − g)] − w^W + Σ J_J⁻ᵀ τ_J (Eqs. 12.11, 12.18)."""
    Ic = np.empty((3, 3))
    _world_inertia(R, inertia, Ic)
    w = tw[:3]
    Iw = np.empty(3)
    Id = np.empty(3)
    _mv_into(Ic, w, Iw)
    _mv_into(Ic, tw_dot[:3], Id)
    out[0] = Id[0] + w[1] * Iw[2] - w[2] * Iw[1]
    out[1] = Id[1] + w[2] * Iw[0] - w[0] * Iw[2]
    out[2] = Id[2] + w[0] * Iw[1] - w[1] * Iw[0]
    for a in range(3):
        out[3 + a] = mass * (tw_dot[3 + a] - gravity[a])
    for a in range(6):
        s = out[a] - w_ext[a]
        for j in range(6):
            for b in range(6):
                s += J_inv[j, b, a] * tau[6 * j + b]
        out[a] = s



@jit
def batch_efforts(J_inv, T, tau, R, inertia, mass, gravity, tw, tw_dot, w_ext, phi):
    """φ = Tᵀ w for n samples (w of :func:`_platform_wrench`); w_ext (n, 6)."""
    w = np.empty(6)
    for i in range(tau.shape[0]):
        _platform_wrench(J_inv[i], tau[i], R[i], inertia, mass, gravity, tw[i], tw_dot[i],
                         w_ext[i], w)
        _mtv_into(T[i], w, phi[i])



@_inner
def _forward_solve(J_inv, T, blocks, R, inertia, mass, phi_minus_bias, tdot):
    """ṫ_M = T M⁻¹ (φ − c), M = Tᵀ M_M T + Σ L_Jᵀ I_J L_J (Eq. 12.27a), L_J = J_J⁻¹ T,
    I_J = blocks[J] (6, 6, 6) the diagonal blocks of the legs' CRBA matrix. Returns
    False if M is singular."""
    Ic = np.empty((3, 3))
    _world_inertia(R, inertia, Ic)
    MM = np.zeros((6, 6))
    for a in range(3):
        for b in range(3):
            MM[a, b] = Ic[a, b]
        MM[3 + a, 3 + a] = mass
    TMM = np.empty((6, 6))
    M = np.empty((6, 6))
    _mtm_into(T, MM, TMM)
    _mm_into(TMM, T, M)
    L = np.empty((6, 6))
    IL = np.empty((6, 6))
    LIL = np.empty((6, 6))
    for j in range(6):
        _mm_into(J_inv[j], T, L)
        _mm_into(blocks[j], L, IL)
        _mtm_into(L, IL, LIL)
        for a in range(6):
            for b in range(6):
                M[a, b] += LIL[a, b]
    Ms = np.empty((6, 6))
    for a in range(6):
        for b in range(6):
            Ms[a, b] = 0.5 * (M[a, b] + M[b, a])
    Mi = np.empty((6, 6))
    if not inv6(Ms, Mi, np.empty((6, 12))):
        return False
    x = np.empty(6)
    _mv_into(Mi, phi_minus_bias, x)
    _mv_into(T, x, tdot)
    return True



@jit
def batch_forward(J_inv, T, blocks, R, inertia, mass, phi_minus_bias, tdot):
    """:func:`_forward_solve` for n states, I_J stacked in blocks (n, 6, 6, 6). Returns the
    index of the first state with a singular M, or -1."""
    for i in range(T.shape[0]):
        if not _forward_solve(J_inv[i], T[i], blocks[i], R[i], inertia, mass,
                              phi_minus_bias[i], tdot[i]):
            return i
    return -1



# --- one state at a time (simulator, control loops) ---------------------------------------


# the one-state buffer S of state_kinematics, state_follow and state_follow_y: its rows of
# P after the robot's (inputs, then outputs; state_follow_y writes R and p, and takes the
# twist from y)
STATE_SLOTS = ("R", "p", "theta_last", "R_last", "c_last", "J_inv_last", "tw", "tw_dot",
               "y", "c", "theta", "J", "J_inv", "T", "theta_d", "theta_dd")
(S_R, S_P, S_THETA_LAST, S_R_LAST, S_C_LAST, S_J_INV_LAST, S_TW, S_TW_DOT, S_Y, S_C,
 S_THETA, S_J, S_J_INV, S_T, S_THETA_D, S_THETA_DD) = range(N_ROBOT, N_ROBOT + 16)


@jit
def state_kinematics(G, prism, ks, S, P):
    """:func:`_sample_kinematics` for one state (its leg joints ``theta``, C_M at ``c``,
    the twist and its rate of the state's buffer S, :data:`STATE_SLOTS`), its work
    arrays allocated here."""
    return _sample_kinematics(_a4(G, P, G_XR), _a3(G, P, G_XP), _a3(G, P, G_AXIS), prism,
                              _a3(G, P, G_TIPR), _a2(G, P, G_TIPP), ks, _a2(S, P, S_THETA),
                              _a1(S, P, S_C), _a1(S, P, S_TW), _a1(S, P, S_TW_DOT),
                              _a3(S, P, S_J), _a3(S, P, S_J_INV), _a2(S, P, S_T),
                              _a2(S, P, S_THETA_D), _a2(S, P, S_THETA_DD), _scratch())



@jit
def state_efforts(J_inv, T, tau, R, inertia, mass, gravity, tw, tw_dot, w_ext):
    """φ = Tᵀ w for one state (w of :func:`_platform_wrench`)."""
    w = np.empty(6)
    _platform_wrench(J_inv, tau, R, inertia, mass, gravity, tw, tw_dot, w_ext, w)
    phi = np.empty(6)
    _mtv_into(T, w, phi)
    return phi



@_inner
def _minus_bias(J_inv, T, tau_bias, R, inertia, mass, gravity, tw, w_ext, phi, out):
    """out = φ − c, c = Tᵀ w at ṫ_M = 0 from the RNEA efforts ``tau_bias`` of the legs at
    zero platform acceleration (w of :func:`_platform_wrench`)."""
    zero = np.zeros(6)
    w = np.empty(6)
    _platform_wrench(J_inv, tau_bias, R, inertia, mass, gravity, tw, zero, w_ext, w)
    for a in range(6):
        s = phi[a]
        for b in range(6):
            s -= T[b, a] * w[b]
        out[a] = s



@jit
def state_forward(J_inv, T, tau_bias, blocks, R, inertia, mass, gravity, tw, w_ext, phi,
                  tdot):
    """ṫ_M under efforts φ for one state into tdot: :func:`_forward_solve` for
    :func:`_minus_bias`; I_J the diagonal blocks (6, 6, 6) of the legs' CRBA matrix.
    Returns False if M is singular."""
    rhs = np.empty(6)
    _minus_bias(J_inv, T, tau_bias, R, inertia, mass, gravity, tw, w_ext, phi, rhs)
    return _forward_solve(J_inv, T, blocks, R, inertia, mass, rhs, tdot)



@jit
def batch_closure(XR, Xp, axis, prism, tipR, tipp, theta, target_R, target_p):
    """Largest loop-closure residual over n states: for each leg the norm of (rotation
    vector of target_R tip_Rᵀ, target_p − tip_p) [rad, m], legs' tips from theta
    (n, 6, 6), targets (n, 6, 3, 3), (n, 6, 3)."""
    sc = _scratch()
    dR = np.empty((3, 3))
    rv = np.empty(3)
    worst = 0.0
    for i in range(theta.shape[0]):
        leg_screws(XR, Xp, axis, prism, theta[i], sc.S, tipR, tipp, sc.tR, sc.tp)
        for j in range(6):
            for a in range(3):
                for b in range(3):
                    dR[a, b] = target_R[i, j, a, 0] * sc.tR[j, b, 0] + \
                        target_R[i, j, a, 1] * sc.tR[j, b, 1] + \
                        target_R[i, j, a, 2] * sc.tR[j, b, 2]
            _log3(dR, rv)
            e = rv[0] ** 2 + rv[1] ** 2 + rv[2] ** 2
            for a in range(3):
                e += (target_p[i, j, a] - sc.tp[j, a]) ** 2
            if not np.sqrt(e) <= worst:  # NaN propagates
                worst = np.sqrt(e)
    return worst if np.isfinite(worst) else np.inf



# The simulator and the control loops follow the legs from state to state; each compiled
# level re-optimises all the code below it, so this is one function, not two.
@_inner
def _follow(XR, Xp, axis, prism, tipR, tipp, ks, R, p, com, end_R, end_p, theta_last,
            R_last, c_last, J_inv_last, tol, max_iter, max_jump, tw, tw_dot, theta, J,
            J_inv, T, theta_d, theta_dd):
    """Leg joints theta (6, 6) at the platform pose (R, p), following the branch from the
    last solution: first-order prediction θ + J_J⁻¹ [log(R R_lastᵀ); c − c_last] (no
    prediction when ``J_inv_last`` holds NaN), then :func:`newton_legs`; then
    :func:`_sample_kinematics` at the twist ``tw`` and twist rate ``tw_dot``. Returns
    the Newton iterations; -1 if Newton fails, -2 if a joint moved by more than
    ``max_jump`` from the last solution (the caller then falls back to a careful solve;
    nothing else computed), -3 if the configuration is singular."""
    target_R = np.empty((6, 3, 3))
    target_p = np.empty((6, 3))
    for j in range(6):
        _mm_into(R, end_R[j], target_R[j])
        _mv_into(R, end_p[j], target_p[j])
        for a in range(3):
            target_p[j, a] = p[a] + target_p[j, a]
    guess = np.empty((6, 6))
    for j in range(6):
        for a in range(6):
            guess[j, a] = theta_last[j, a]
    c = np.empty(3)
    _mv_into(R, com, c)
    for a in range(3):
        c[a] = p[a] + c[a]  # C_M
    if np.isfinite(J_inv_last[0, 0, 0]):
        dR = np.empty((3, 3))
        _mmt_into(R, R_last, dR)
        dxi = np.empty(6)
        _log3(dR, dxi[:3])
        for a in range(3):
            dxi[3 + a] = c[a] - c_last[a]
        for j in range(6):
            for a in range(6):
                s = 0.0
                for b in range(6):
                    s += J_inv_last[j, a, b] * dxi[b]
                guess[j, a] += s
    it = newton_legs(XR, Xp, axis, prism, tipR, tipp, target_R, target_p, guess, tol,
                     max_iter, theta)
    if it < 0:
        return -1
    for j in range(6):
        for a in range(6):
            if not abs(theta[j, a] - theta_last[j, a]) <= max_jump:
                return -2
    if _sample_kinematics(XR, Xp, axis, prism, tipR, tipp, ks, theta, c, tw, tw_dot, J,
                          J_inv, T, theta_d, theta_dd, _scratch()):
        return -3
    return it



@jit
def state_follow(G, prism, ks, S, P, tol, max_iter, max_jump):
    """:func:`_follow` (for control loops), its arrays unpacked from the robot's buffer G
    and the state's S (:data:`STATE_SLOTS`)."""
    return _follow(_a4(G, P, G_XR), _a3(G, P, G_XP), _a3(G, P, G_AXIS), prism,
                   _a3(G, P, G_TIPR), _a2(G, P, G_TIPP), ks, _a2(S, P, S_R), _a1(S, P, S_P),
                   _a1(G, P, G_COM), _a3(G, P, G_END_R), _a2(G, P, G_END_P),
                   _a2(S, P, S_THETA_LAST), _a2(S, P, S_R_LAST), _a1(S, P, S_C_LAST),
                   _a3(S, P, S_J_INV_LAST), tol, max_iter, max_jump, _a1(S, P, S_TW),
                   _a1(S, P, S_TW_DOT), _a2(S, P, S_THETA), _a3(S, P, S_J),
                   _a3(S, P, S_J_INV), _a2(S, P, S_T), _a2(S, P, S_THETA_D),
                   _a2(S, P, S_THETA_DD))



@jit
def state_follow_y(G, prism, ks, S, P, tol, max_iter, max_jump):
    """:func:`_follow_y`, its arrays unpacked as :func:`state_follow`'s."""
    return _follow_y(_a4(G, P, G_XR), _a3(G, P, G_XP), _a3(G, P, G_AXIS), prism,
                     _a3(G, P, G_TIPR), _a2(G, P, G_TIPP), ks, _a1(S, P, S_Y),
                     _a1(G, P, G_COM), _a3(G, P, G_END_R), _a2(G, P, G_END_P),
                     _a2(S, P, S_THETA_LAST), _a2(S, P, S_R_LAST), _a1(S, P, S_C_LAST),
                     _a3(S, P, S_J_INV_LAST), tol, max_iter, max_jump, _a2(S, P, S_R),
                     _a1(S, P, S_P), _a2(S, P, S_THETA), _a3(S, P, S_J), _a3(S, P, S_J_INV),
                     _a2(S, P, S_T), _a2(S, P, S_THETA_D), _a2(S, P, S_THETA_DD))


@_inner
def _follow_y(XR, Xp, axis, prism, tipR, tipp, ks, y, com, end_R, end_p, theta_last,
              R_last, c_last, J_inv_last, tol, max_iter, max_jump, R, p, theta, J, J_inv,
              T, theta_d, theta_dd):
    """:func:`_follow` from the simulator's state y = (c_M, quaternion (x, y, z, w),
    t_M): the platform pose is written to R, p first (whatever the outcome)."""
    x, yq, z, w = y[3], y[4], y[5], y[6]
    s = 1.0 / np.sqrt(x * x + yq * yq + z * z + w * w)
    x, yq, z, w = x * s, yq * s, z * s, w * s
    R[0, 0] = 1 - 2 * (yq * yq + z * z)
    R[0, 1] = 2 * (x * yq - z * w)
    R[0, 2] = 2 * (x * z + yq * w)
    R[1, 0] = 2 * (x * yq + z * w)
    R[1, 1] = 1 - 2 * (x * x + z * z)
    R[1, 2] = 2 * (yq * z - x * w)
    R[2, 0] = 2 * (x * z - yq * w)
    R[2, 1] = 2 * (yq * z + x * w)
    R[2, 2] = 1 - 2 * (x * x + yq * yq)
    r = np.empty(3)
    _mv_into(R, com, r)
    for a in range(3):
        p[a] = y[a] - r[a]
    return _follow(XR, Xp, axis, prism, tipR, tipp, ks, R, p, com, end_R, end_p,
                   theta_last, R_last, c_last, J_inv_last, tol, max_iter, max_jump,
                   y[7:13], np.zeros(6), theta, J, J_inv, T, theta_d, theta_dd)



@jit
def state_derivative(J_inv, T, tau_bias, blocks, R, inertia, mass, gravity, y, w_ext, phi,
                     dy):
    """dy/dt of the simulator's state y = (c_M, quaternion, t_M): ċ_M, the quaternion
    rate ½ [q_w ω + ω × q_v; −ω·q_v] (ω in world axes) and ṫ_M of :func:`state_forward`.
    Returns False if M is singular."""
    rhs = np.empty(6)
    _minus_bias(J_inv, T, tau_bias, R, inertia, mass, gravity, y[7:13], w_ext, phi, rhs)
    if not _forward_solve(J_inv, T, blocks, R, inertia, mass, rhs, dy[7:13]):
        return False
    w0, w1, w2 = y[7], y[8], y[9]
    qx, qy, qz, qw = y[3], y[4], y[5], y[6]
    dy[0], dy[1], dy[2] = y[10], y[11], y[12]
    dy[3] = 0.5 * (qw * w0 + w1 * qz - w2 * qy)
    dy[4] = 0.5 * (qw * w1 + w2 * qx - w0 * qz)
    dy[5] = 0.5 * (qw * w2 + w0 * qy - w1 * qx)
    dy[6] = -0.5 * (w0 * qx + w1 * qy + w2 * qz)
    return True



@jit
def state_bound(J_inv, T, d, legs, task, act):
    """The Frobenius bound of κ of :func:`batch_kinematics` for one state, with the sign
    of det T (negative where det T is; NaN where T is singular): the stream's rule."""
    T_inv = np.empty((6, 6))
    sign = inv6(T, T_inv, np.empty((6, 12)))
    if sign == 0:
        return np.nan
    bound = _condition_bound(J_inv, T, d, legs, task, act)
    return bound if sign > 0 else -bound
