"""Compiled (numba) kernels for the per-sample algebra of the reduced model.

What Pinocchio does for the legs (RNEA, CRBA) stays with Pinocchio. What is left per
sample is small fixed-size algebra: the legs' forward kinematics and joint screws, the
leg Jacobians J_J at C_M (Eq. 12.13) and their inverses, T (Eq. 12.21), the leg rates
and accelerations (Eqs. 12.17 and 12.23), the platform's Newton-Euler equation (Eq.
12.11), the reduced mass matrix (Eq. 12.27a) and, for the simulator, the all-legs Newton
step of the leg inverse kinematics. From Python each of these is some tens of small
NumPy calls per sample; compiled, one call does a sample (or all samples of a chunk).

Conventions: twists and wrenches angular first, world axes; a joint screw is the
Plücker vector [ω; v_O] of the joint's unit motion, v_O the velocity of the body point
at the world origin (Pinocchio's world-frame joint Jacobian, rows swapped). A leg
Jacobian column at C_M (at c) is [ω; v_O + ω × c].

The kernels are compiled on first use and cached next to this file (``cache=True``),
so a given install compiles them once. That compilation is most of a first run (numba's
typing and lowering more than LLVM; about 3 ms per statement), so the layout keeps it
small:

- a command compiles only the entry points it calls (``_COMMAND_KERNELS``), and a robot
  only the closed-form leg inverse kinematics of its own leg architecture;
- each kernel is compiled for one set of argument types: C-contiguous, writable float64
  arrays (the Python callers copy other inputs), int64 indices. Transposed products have
  their own helpers (``A.T`` is an F-ordered array, another specialisation), and no
  integer constant selects the branch of a helper (numba specialises on literals);
- helpers called only from compiled code (``_inner``, names with a leading underscore)
  get no Python or C wrappers;
- calls stay shallow: every compiled level optimises and generates again the machine
  code of all the levels below it;
- no array expressions, array-to-array assignments, ``min``/``max`` or ``.copy()``: each
  brings an overload to compile (the broadcast checks of an array assignment alone cost
  seconds). The explicit loops keep NumPy's order of operations, results are unchanged
  to the bit.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

# Entry points, called from Python. Division by zero gives inf or NaN (caught by the
# callers' checks), as in NumPy.
jit = njit(cache=True, nogil=True, error_model="numpy")
# Helpers called only from compiled code: without the Python and C wrappers numba
# otherwise generates for every function (unboxing code for each argument), a first run
# compiles about a sixth less. Called from Python, such a helper crashes the process.
_inner = njit(cache=True, nogil=True, error_model="numpy", no_cpython_wrapper=True,
              no_cfunc_wrapper=True)

Scratch = namedtuple("Scratch", "S W T_inv tR tp v6a v6b v6c")


@_inner
def _scratch():
    """Work arrays of :func:`_sample_kinematics`, allocated once per call site."""
    return Scratch(np.empty((6, 6, 6)), np.empty((6, 12)), np.empty((6, 6)),
                   np.empty((6, 3, 3)), np.empty((6, 3)), np.empty(6), np.empty(6),
                   np.empty(6))

# --- small dense algebra --------------------------------------------------------------


@jit
def inv6(A, out, W):
    """Inverse of the 6×6 ``A`` into ``out`` by Gauss-Jordan elimination with partial
    pivoting, W a (6, 12) scratch. Returns False (``out`` undefined) if a pivot is zero
    or not finite."""
    n = 6
    for i in range(n):
        for j in range(n):
            W[i, j] = A[i, j]
            W[i, 6 + j] = 1.0 if i == j else 0.0
    for col in range(n):
        piv = col
        best = abs(W[col, col])
        for r in range(col + 1, n):
            v = abs(W[r, col])
            if v > best:
                best, piv = v, r
        if not (best > 0.0) or not np.isfinite(best):
            return False
        if piv != col:
            for j in range(2 * n):
                tmp = W[col, j]
                W[col, j] = W[piv, j]
                W[piv, j] = tmp
        d = 1.0 / W[col, col]
        for j in range(2 * n):
            W[col, j] *= d
        for r in range(n):
            if r != col:
                f = W[r, col]
                if f != 0.0:
                    for j in range(2 * n):
                        W[r, j] -= f * W[col, j]
    for i in range(n):
        for j in range(n):
            out[i, j] = W[i, 6 + j]
            if not np.isfinite(out[i, j]):  # overflow: as good as singular
                return False
    return True


# Small products by loops (BLAS calls cost more than the work here), summed over k in
# increasing order whatever the transposition.

@_inner
def _mm_into(A, B, out):
    """out = A B."""
    for i in range(A.shape[0]):
        for j in range(B.shape[1]):
            s = 0.0
            for k in range(A.shape[1]):
                s += A[i, k] * B[k, j]
            out[i, j] = s


@_inner
def _mtm_into(A, B, out):
    """out = Aᵀ B."""
    for i in range(A.shape[1]):
        for j in range(B.shape[1]):
            s = 0.0
            for k in range(A.shape[0]):
                s += A[k, i] * B[k, j]
            out[i, j] = s


@_inner
def _mmt_into(A, B, out):
    """out = A Bᵀ."""
    for i in range(A.shape[0]):
        for j in range(B.shape[0]):
            s = 0.0
            for k in range(A.shape[1]):
                s += A[i, k] * B[j, k]
            out[i, j] = s


@_inner
def _mv_into(A, x, out):
    """out = A x."""
    for i in range(A.shape[0]):
        s = 0.0
        for k in range(A.shape[1]):
            s += A[i, k] * x[k]
        out[i] = s


@_inner
def _mtv_into(A, x, out):
    """out = Aᵀ x."""
    for i in range(A.shape[1]):
        s = 0.0
        for k in range(A.shape[0]):
            s += A[k, i] * x[k]
        out[i] = s


@_inner
def _rot_axis(axis, angle, out):
    """Rotation by ``angle`` about the unit ``axis`` (Rodrigues) into ``out``."""
    x, y, z = axis[0], axis[1], axis[2]
    c, s = np.cos(angle), np.sin(angle)
    C = 1.0 - c
    out[0, 0] = c + x * x * C
    out[0, 1] = x * y * C - z * s
    out[0, 2] = x * z * C + y * s
    out[1, 0] = y * x * C + z * s
    out[1, 1] = c + y * y * C
    out[1, 2] = y * z * C - x * s
    out[2, 0] = z * x * C - y * s
    out[2, 1] = z * y * C + x * s
    out[2, 2] = c + z * z * C


@jit
def _log3(R, out):
    """Rotation vector of the rotation matrix ``R`` (angle in [0, π]): the angle from
    atan2(sin, cos), accurate at every angle; the axis from the skew part, or within 1e-3
    of π (where the skew part vanishes) from the symmetric part, signed by the skew
    part. NaN in, NaN out."""
    wx = R[2, 1] - R[1, 2]
    wy = R[0, 2] - R[2, 0]
    wz = R[1, 0] - R[0, 1]
    s2 = np.sqrt(wx * wx + wy * wy + wz * wz)  # 2 sin a
    c2 = R[0, 0] + R[1, 1] + R[2, 2] - 1.0  # 2 cos a
    a = np.arctan2(s2, c2)
    if not np.isfinite(a):
        out[0], out[1], out[2] = np.nan, np.nan, np.nan
        return
    if a < 1e-6:  # a / (2 sin a) = 1/2 + a²/12 + ...
        k = 0.5 + a * a / 12.0
        out[0], out[1], out[2] = k * wx, k * wy, k * wz
        return
    if a < np.pi - 1e-3:
        k = a / s2
        out[0], out[1], out[2] = k * wx, k * wy, k * wz
        return
    # near π: (R + Rᵀ)/2 = cos a I + (1 − cos a) u uᵀ
    cos_a = 0.5 * c2
    d = 1.0 - cos_a
    i = 0
    if R[1, 1] > R[i, i]:
        i = 1
    if R[2, 2] > R[i, i]:
        i = 2
    u = np.empty(3)
    u2 = (R[i, i] - cos_a) / d
    u[i] = np.sqrt(u2 if u2 > 0.0 else 0.0)  # noqa: FURB136 (max(0, u2), NaN to 0)
    for j in range(3):
        if j != i:
            u[j] = 0.5 * (R[i, j] + R[j, i]) / (d * u[i])
    sgn = 1.0
    if u[0] * wx + u[1] * wy + u[2] * wz < 0.0:
        sgn = -1.0
    out[0], out[1], out[2] = sgn * a * u[0], sgn * a * u[1], sgn * a * u[2]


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
def _frobenius_condition(A, A_inv, rows, cols):
    """‖D_r A D_c‖_F ‖D_c⁻¹ A⁻¹ D_r⁻¹‖_F, an upper bound of the scaled 2-norm condition
    number (and at most 6 times it)."""
    s1 = 0.0
    s2 = 0.0
    for a in range(6):
        ra, ia = rows[a], 1.0 / rows[a]
        for b in range(6):
            x = ra * A[a, b] * cols[b]
            y = A_inv[b, a] * ia / cols[b]
            s1 += x * x
            s2 += y * y
    return np.sqrt(s1 * s2)


@jit
def batch_kinematics(XR, Xp, axis, prism, tipR, tipp, ks, theta, c, tw, tw_dot,
                     J_inv, T, theta_d, theta_dd, rows_T, cols_T, rows_J, cols_J,
                     bound_T, bound_J, start, stop):
    """:func:`_sample_kinematics` for samples [start, stop) (leading axis), with the
    Frobenius bounds of the scaled condition numbers of T (n,) and of the legs (n, 6): T
    scaled by rows_T, cols_T (6,), leg j by rows_J (6,), cols_J[j] (6,). J_J itself is
    not kept (:func:`batch_jacobians` gives it). Returns the index of the first singular
    sample, or -1."""
    sc = _scratch()
    T_inv = np.empty((6, 6))
    J = np.empty((6, 6, 6))
    for i in range(start, stop):
        if _sample_kinematics(XR, Xp, axis, prism, tipR, tipp, ks, theta[i], c[i], tw[i],
                              tw_dot[i], J, J_inv[i], T[i], theta_d[i], theta_dd[i], sc):
            return i
        for j in range(6):
            for b in range(6):
                T_inv[j, b] = J_inv[i, j, ks[j], b]
            bound_J[i, j] = _frobenius_condition(J[j], J_inv[i, j], rows_J, cols_J[j])
        bound_T[i] = _frobenius_condition(T[i], T_inv, rows_T, cols_T)
    return -1


@jit
def batch_jacobians(XR, Xp, axis, prism, tipR, tipp, theta, c, J):
    """Leg Jacobians J (n, 6, 6, 6) at C_M (c (n, 3)) for leg joints theta (n, 6, 6)."""
    sc = _scratch()
    for i in range(theta.shape[0]):
        leg_screws(XR, Xp, axis, prism, theta[i], sc.S, tipR, tipp, sc.tR, sc.tp)
        _jacobians_at(sc.S, c[i], J[i])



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



# --- closed-form leg inverse kinematics (see kinematics.closed_form) ----------------------

# one helper per axis: an axis passed as a constant would be compiled once per value
@_inner
def _rot_x(a, out):
    """Rotation by ``a`` about x."""
    c, s = np.cos(a), np.sin(a)
    for i in range(3):
        for j in range(3):
            out[i, j] = 0.0
    out[0, 0] = 1.0
    out[1, 1], out[1, 2], out[2, 1], out[2, 2] = c, -s, s, c


@_inner
def _rot_y(a, out):
    """Rotation by ``a`` about y."""
    c, s = np.cos(a), np.sin(a)
    for i in range(3):
        for j in range(3):
            out[i, j] = 0.0
    out[1, 1] = 1.0
    out[0, 0], out[0, 2], out[2, 0], out[2, 2] = c, s, -s, c


@_inner
def _rot_z(a, out):
    """Rotation by ``a`` about z."""
    c, s = np.cos(a), np.sin(a)
    for i in range(3):
        for j in range(3):
            out[i, j] = 0.0
    out[2, 2] = 1.0
    out[0, 0], out[0, 1], out[1, 0], out[1, 1] = c, -s, s, c


@_inner
def _near(angle, ref):
    """``angle`` shifted by a multiple of 2π to lie within π of ``ref``."""
    x = angle - ref
    return ref + np.arctan2(np.sin(x), np.cos(x))


@_inner
def _clip1(x):
    """``x`` clipped to [-1, 1] as min(1, max(-1, x)) does (NaN gives -1)."""
    y = x if x > -1.0 else -1.0  # noqa: FURB136
    return y if y < 1.0 else 1.0  # noqa: FURB136


@_inner
def _last_three(B, W, Wr, out):
    """(q4, q5, q6) with Bᵀ W = Rx(q4) Ry(q5) Rz(q6), |q5| < π/2, into out[3:6]; Wr a
    (3, 3) scratch."""
    _mtm_into(B, W, Wr)
    out[4] = np.arcsin(_clip1(Wr[0, 2]))
    out[3] = np.arctan2(-Wr[1, 2], Wr[2, 2])
    out[5] = np.arctan2(-Wr[0, 1], Wr[0, 0])


@_inner
def _leg_target(R, p, R0T, A, ER, Ep, R6, W, d):
    """The leg's last joint frame in its first joint's frame, rotation W and position d,
    for the platform pose (R, p): that frame is at (R ER, p + R Ep) in the world, the
    first joint at (R0, A). R6 (3, 3) a scratch."""
    _mm_into(R, ER, R6)
    _mm_into(R0T, R6, W)
    e = np.empty(3)
    _mv_into(R, Ep, e)
    for a in range(3):
        e[a] = p[a] + e[a] - A[a]
    for a in range(3):
        d[a] = R0T[a, 0] * e[0] + R0T[a, 1] * e[1] + R0T[a, 2] * e[2]


# The closed forms of one leg for the platform poses R (n, 3, 3), p (n, 3) of samples
# [start, stop): joint values into out (n, 6), ok (n,) False where the leg cannot reach.
# One kernel per architecture (a robot compiles only its own), all with the arguments of
# :func:`closed_form_leg` after the code.

@jit
def closed_form_ups(params, Ru, branch, q_home, R0T, A, ER, Ep, R, p, out, ok, start,
                    stop):
    """UPS leg: universal (x, y), prismatic, spherical (x, y, z)."""
    m = np.empty((6, 3, 3))
    R6, W, Ra, Rb, B, Wr = m[0], m[1], m[2], m[3], m[4], m[5]
    d = np.empty(3)
    for i in range(start, stop):
        _leg_target(R[i], p[i], R0T, A, ER, Ep, R6, W, d)
        q = out[i]
        q3 = np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        ok[i] = q3 > 0.0
        s = q3 if q3 > 0.0 else 1.0
        q[1] = np.arcsin(_clip1(d[0] / s))
        q[0] = np.arctan2(-d[1] / s, d[2] / s)
        q[2] = q3
        _rot_x(q[0], Ra)
        _rot_y(q[1], Rb)
        _mm_into(Ra, Rb, B)
        _last_three(B, W, Wr, q)


@jit
def closed_form_rus(params, Ru, branch, q_home, R0T, A, ER, Ep, R, p, out, ok, start,
                    stop):
    """RUS leg: revolute crank (z) of length h = params[0], rod of length l = params[1]
    from the crank's universal joint (rotated by ``Ru`` from the crank) to a spherical
    joint."""
    m = np.empty((8, 3, 3))
    R6, W, Ra, Rb, Rc, Rt, B, Wr = m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7]
    d = np.empty(3)
    h, rod = params[0], params[1]
    for i in range(start, stop):
        _leg_target(R[i], p[i], R0T, A, ER, Ep, R6, W, d)
        q = out[i]
        rho = np.hypot(d[0], d[1])
        cc = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2] + h * h - rod * rod) / (2.0 * h)
        ratio = cc / (rho if rho > 0.0 else 1.0)
        ok[i] = abs(ratio) <= 1.0
        q1 = np.arctan2(d[1], d[0]) + branch * np.arccos(_clip1(ratio))
        q1 = _near(q1, q_home[0])
        _rot_z(q1, Ra)
        _mm_into(Ra, Ru, Rc)
        e0, e1, e2 = d[0] - h * np.cos(q1), d[1] - h * np.sin(q1), d[2]
        w0 = (Rc[0, 0] * e0 + Rc[1, 0] * e1 + Rc[2, 0] * e2) / rod
        w1 = (Rc[0, 1] * e0 + Rc[1, 1] * e1 + Rc[2, 1] * e2) / rod
        w2 = (Rc[0, 2] * e0 + Rc[1, 2] * e1 + Rc[2, 2] * e2) / rod
        q[0] = q1
        q[2] = np.arcsin(_clip1(w0))
        q[1] = np.arctan2(-w1, w2)
        _rot_x(q[1], Ra)
        _rot_y(q[2], Rb)
        _mm_into(Rc, Ra, Rt)
        _mm_into(Rt, Rb, B)
        _last_three(B, W, Wr, q)


@jit
def closed_form_sru(params, Ru, branch, q_home, R0T, A, ER, Ep, R, p, out, ok, start,
                    stop):
    """SRU leg: spherical (x, y, z), upper link l1 = params[0], revolute knee, lower link
    l2 = params[1], universal joint."""
    m = np.empty((6, 3, 3))
    R6, W, Ra, Rb, Rt, Rs = m[0], m[1], m[2], m[3], m[4], m[5]
    d = np.empty(3)
    l1, l2 = params[0], params[1]
    for i in range(start, stop):
        _leg_target(R[i], p[i], R0T, A, ER, Ep, R6, W, d)
        q = out[i]
        cos4 = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2] - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        good = abs(cos4) <= 1.0
        q4 = np.sign(q_home[3]) * np.arccos(_clip1(cos4))
        vy, vz = -l2 * np.sin(q4), l1 + l2 * np.cos(q4)
        w0 = W[0, 0] * d[0] + W[1, 0] * d[1] + W[2, 0] * d[2]
        w1 = W[0, 1] * d[0] + W[1, 1] * d[1] + W[2, 1] * d[2]
        w2 = W[0, 2] * d[0] + W[1, 2] * d[1] + W[2, 2] * d[2]
        ratio = w1 / np.hypot(vy, vz)
        ok[i] = good and abs(ratio) <= 1.0
        alpha = np.arctan2(vz, vy) + branch * np.arccos(_clip1(ratio))
        alpha = _near(alpha, q_home[3] + q_home[4])
        zp = -np.sin(alpha) * vy + np.cos(alpha) * vz
        q6 = np.arctan2(-w0 / zp, w2 / zp)
        _rot_y(-q6, Ra)
        _rot_x(-alpha, Rb)
        _mm_into(W, Ra, Rt)
        _mm_into(Rt, Rb, Rs)
        q[1] = np.arcsin(_clip1(Rs[0, 2]))
        q[0] = np.arctan2(-Rs[1, 2], Rs[2, 2])
        q[2] = np.arctan2(-Rs[0, 1], Rs[0, 0])
        q[3], q[4], q[5] = q4, alpha - q4, q6


# --- one state at a time (simulator, control loops) ---------------------------------------


@jit
def state_kinematics(XR, Xp, axis, prism, tipR, tipp, ks, theta, c, tw, tw_dot,
                     J, J_inv, T, theta_d, theta_dd):
    """:func:`_sample_kinematics` for one state, its work arrays allocated here."""
    return _sample_kinematics(XR, Xp, axis, prism, tipR, tipp, ks, theta, c, tw, tw_dot,
                              J, J_inv, T, theta_d, theta_dd, _scratch())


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
def state_follow(XR, Xp, axis, prism, tipR, tipp, ks, R, p, com, end_R, end_p, theta_last,
                 R_last, c_last, J_inv_last, tol, max_iter, max_jump, tw, tw_dot, theta, J,
                 J_inv, T, theta_d, theta_dd):
    """:func:`_follow` (for control loops)."""
    return _follow(XR, Xp, axis, prism, tipR, tipp, ks, R, p, com, end_R, end_p, theta_last,
                   R_last, c_last, J_inv_last, tol, max_iter, max_jump, tw, tw_dot, theta, J,
                   J_inv, T, theta_d, theta_dd)


@jit
def state_follow_y(XR, Xp, axis, prism, tipR, tipp, ks, y, com, end_R, end_p, theta_last,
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
def state_bounds(J, J_inv, T, ks, rows_T, cols_T, rows_J, cols_J):
    """The Frobenius bounds of :func:`batch_kinematics` for one state: (bound for T,
    largest bound over the legs)."""
    T_inv = np.empty((6, 6))
    worst = 0.0
    for j in range(6):
        for b in range(6):
            T_inv[j, b] = J_inv[j, ks[j], b]
        f = _frobenius_condition(J[j], J_inv[j], rows_J, cols_J[j])
        worst = f if f > worst else worst  # noqa: FURB136 (max(worst, f))
    return _frobenius_condition(T, T_inv, rows_T, cols_T), worst



# --- the cache ------------------------------------------------------------------------


# The entry points each command calls on every run (the closed forms depend on the
# robot's legs, the rarer kernels on the path taken: a second or less each).
_COMMAND_KERNELS = {
    "inverse": (batch_kinematics, batch_efforts),
    "simulate": (state_follow_y, state_derivative, batch_closure, batch_kinematics,
                 batch_efforts, batch_forward),
}


def cache_missing(command: str = "inverse", *, served: tuple[str, ...] = ()) -> bool:
    """True when a kernel that ``command`` ("inverse" or "simulate") compiles on every
    run is not in the cache yet for this source and this machine (its first use then
    compiles it, a few seconds once); the kernels named in ``served`` (by the module
    built at install, :mod:`loopdyn.dynamics.compiled`) do not count."""
    return not_cached([k for k in _COMMAND_KERNELS[command] if k.__name__ not in served])


def not_cached(dispatchers) -> bool:
    """True when one of these numba kernels has no entry in its on-disk cache for its
    source and this machine (its first call compiles it)."""
    try:
        for kernel in dispatchers:
            cache = kernel._cache
            # an index entry for this code and this CPU (the signature aside)
            want = cache._index_key(None, kernel.targetctx.codegen())[1:]
            if not any(key[1:] == want for key in cache._cache_file._load_index()):
                return True
        return False
    except Exception:  # noqa: BLE001 (numba internals changed, unreadable index: say nothing)
        return False
