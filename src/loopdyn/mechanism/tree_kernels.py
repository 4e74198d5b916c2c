"""Compiled (numba) kernels of the fast mechanism engine (:mod:`loopdyn.mechanism.fast`).

They compute, sample after sample, what :mod:`loopdyn.mechanism.kinematics` and
:mod:`loopdyn.mechanism.dynamics` compute with Pinocchio, in the same conventions:

- the tree's forward kinematics (Pinocchio's joints: revolute and prismatic about any
  axis, continuous (cos, sin), spherical and free-flyer (quaternions x y z w),
  translation), each joint placed by ``model.jointPlacements``; the world screw of every
  velocity coordinate, Pinocchio order [linear at the world origin; angular];
- the closures' residual (in frame b), the Newton matrix, the constraint matrix K (world
  axes, LOCAL_WORLD_ALIGNED frame velocities) and the drift, the coordinate map U;
- the factorization of [K; U]: its LU when square (static column order and row-update
  intervals from fast.py's symbolic factorization), or one Householder QR with column
  pivoting of [K; U]ᵀ, the K rows pivoted first: the rank of K, then the rank of U N
  (N an orthonormal basis of ker K), the least-norm solutions of [K; U] x = b that give
  T = N (U N)⁺, v̇ and the Newton steps, and the idle modes (ker [K; U]);
- the idle modes' own dynamics (their inertia and forces from the bodies' motion, the
  massless ones held);
- after Pinocchio's RNEA (one call over a block, in :mod:`loopdyn.mechanism.fast`), the
  actuator efforts φ of Tᵀ S φ = Tᵀ τ.

Rank decisions have an ambiguity band around the reference's threshold (``RANK_TOL``
times the largest singular value, here measured by the pivots): a sample whose pivots
fall in it, or that meets any other borderline case, is handed back (a status code) and
the reference computes it.

Compile-time rules as in :mod:`loopdyn.dynamics.kernels`: explicit loops, C-contiguous
float64 arrays and int64 indices, no array expressions, no ``min``/``max``, helpers
without wrappers, no literal argument that would specialise a helper twice. The two
entry points (``chain`` and ``efforts``) are compiled ahead of time at install
(:mod:`loopdyn.dynamics.aot`, unit ``MECHANISM``: about 20 s of the install), and that
build serves runs of up to ``compiled.AOT_SAMPLES`` samples and the stream
(:func:`loopdyn.mechanism.fast.kernels`); numba's JIT serves longer runs (both cores),
compiling them at its first use in about 40 s on a two-core VM, cached next to this
file from then on (numba's import and the cache's load: about 0.7 s).

Speed: inner loops run over row views from index 0 (an index that might be negative
makes numba check its sign, and the loop is not vectorized); the reductions of the
``_inner_fm`` helpers may be reassociated (vectorized), NaN and inf still propagate.
"""

from __future__ import annotations

import numpy as np
from numba import njit

jit = njit(cache=True, nogil=True, error_model="numpy")
_inner = njit(cache=True, nogil=True, error_model="numpy", no_cpython_wrapper=True,
              no_cfunc_wrapper=True)
# the same, its sums free to be reassociated (and so vectorized); NaN and inf kept
_inner_fm = njit(cache=True, nogil=True, error_model="numpy", no_cpython_wrapper=True,
                 no_cfunc_wrapper=True, fastmath={"reassoc", "contract"})

# joint kinds (column 0 of the joint table)
REV, REV_UNB, PRISM, SPHERE, FREE, TRANS = 1, 2, 3, 4, 5, 6
# closure kinds and their rows
POINT, WELD, HINGE = 0, 1, 2
CLOSURE_ROWS = (3, 6, 5)
# status codes of a sample handed back to the reference
OK, NEWTON, JUMP, RANK, MASS, FINITE = 0, 1, 2, 3, 4, 5

RANK_TOL = 1e-9  # as kinematics.RANK_TOL
BAND_LO, BAND_HI = 1e-11, 1e-7  # pivots (relative) between these: ambiguous rank
CLOSE_TOL = 1e-12
MAX_JUMP = 0.5
MASSLESS = 1e-6
LU_RATIO = 1e-5  # smallest LU pivot over the largest below this: the QR decides
MASS_BAND = 1e-4  # relative distance to the massless threshold counted as ambiguous
EPS = 2.220446049250313e-16
TS_PREC = 1.2207031250000000e-04  # Pinocchio's Taylor precision eps^(1/4)


# --- rotations and configurations ---------------------------------------------------------


@_inner
def _log3(M, out, k):
    """Rotation vector of the rotation M (3, 3) into out[k:k + 3]; NaN within 1e-3 of π
    (never near a closed loop or a converged coordinate: the reference takes over)."""
    wx = M[2, 1] - M[1, 2]
    wy = M[0, 2] - M[2, 0]
    wz = M[1, 0] - M[0, 1]
    s2 = np.sqrt(wx * wx + wy * wy + wz * wz)
    a = np.arctan2(s2, M[0, 0] + M[1, 1] + M[2, 2] - 1.0)
    f = np.nan
    if a < 1e-6:
        f = 0.5 + a * a / 12.0
    elif a < np.pi - 1e-3:
        f = a / s2
    out[k], out[k + 1], out[k + 2] = f * wx, f * wy, f * wz


@_inner
def _quat_matrix(q, k, R):
    """Eigen's rotation matrix of the quaternion q[k:k + 4] (x, y, z, w) into R."""
    x, y, z, w = q[k], q[k + 1], q[k + 2], q[k + 3]
    tx, ty, tz = 2.0 * x, 2.0 * y, 2.0 * z
    R[0, 0] = 1.0 - (ty * y + tz * z)
    R[0, 1] = ty * x - tz * w
    R[0, 2] = tz * x + ty * w
    R[1, 0] = ty * x + tz * w
    R[1, 1] = 1.0 - (tx * x + tz * z)
    R[1, 2] = tz * y - tx * w
    R[2, 0] = tz * x - ty * w
    R[2, 1] = tz * y + tx * w
    R[2, 2] = 1.0 - (tx * x + ty * y)


@_inner
def _integrate(ji, q, dv, h, out, R, e):
    """out = Pinocchio's integrate(q, h dv) (out may be q: each joint reads its
    coordinates before writing them). R (3, 3), e (8,) scratch."""
    for j in range(1, ji.shape[0]):
        kind, iq, iv, nvj = ji[j, 0], ji[j, 2], ji[j, 3], ji[j, 4]
        if kind == REV or kind == PRISM or kind == TRANS:
            for c in range(nvj):
                out[iq + c] = q[iq + c] + h * dv[iv + c]
        elif kind == REV_UNB:  # SO(2), first-order normalised
            w = h * dv[iv]
            ca, sa = q[iq], q[iq + 1]
            c = np.cos(w) * ca - np.sin(w) * sa
            s = np.sin(w) * ca + np.cos(w) * sa
            f = (3.0 - (c * c + s * s)) / 2.0
            out[iq], out[iq + 1] = c * f, s * f
        else:  # SO(3) or SE(3): q ⊗ exp(w), translation R(q) (V(w) v) for the free flyer
            free = kind == FREE
            qo = iq + 3 if free else iq
            vo = iv + 3 if free else iv
            w0, w1, w2 = h * dv[vo], h * dv[vo + 1], h * dv[vo + 2]
            t2 = w0 * w0 + w1 * w1 + w2 * w2
            r0, r1, r2 = 0.0, 0.0, 0.0
            if free:
                v0, v1, v2 = h * dv[iv], h * dv[iv + 1], h * dv[iv + 2]
                t = np.sqrt(t2 + EPS * EPS)
                a1 = 0.5 - t2 / 24.0
                a2 = 1.0 / 6.0 - t2 / 120.0
                if t >= TS_PREC:
                    a1 = (1.0 - np.cos(t)) / (t2 + EPS * EPS)
                    a2 = (t - np.sin(t)) / (t2 + EPS * EPS) / t
                c0, c1, c2 = w1 * v2 - w2 * v1, w2 * v0 - w0 * v2, w0 * v1 - w1 * v0
                e0 = v0 + a1 * c0 + a2 * (w1 * c2 - w2 * c1)
                e1 = v1 + a1 * c1 + a2 * (w2 * c0 - w0 * c2)
                e2 = v2 + a1 * c2 + a2 * (w0 * c1 - w1 * c0)
                _quat_matrix(q, qo, R)
                r0 = q[iq] + R[0, 0] * e0 + R[0, 1] * e1 + R[0, 2] * e2
                r1 = q[iq + 1] + R[1, 0] * e0 + R[1, 1] * e1 + R[1, 2] * e2
                r2 = q[iq + 2] + R[2, 0] * e0 + R[2, 1] * e1 + R[2, 2] * e2
            # Pinocchio's quaternion::exp3
            if t2 > TS_PREC:
                t = np.sqrt(t2 + EPS * EPS)
                s = np.sin(0.5 * t) / t
                bw = np.cos(0.5 * t)
            else:
                hh = t2 / 4.0
                s = 0.5 * (1.0 - hh / 6.0 + hh * hh / 120.0)
                bw = 1.0 - hh / 2.0 + hh * hh / 24.0
            bx, by, bz = s * w0, s * w1, s * w2
            ax, ay, az, aw = q[qo], q[qo + 1], q[qo + 2], q[qo + 3]
            e[0] = aw * bx + ax * bw + ay * bz - az * by
            e[1] = aw * by + ay * bw + az * bx - ax * bz
            e[2] = aw * bz + az * bw + ax * by - ay * bx
            e[3] = aw * bw - ax * bx - ay * by - az * bz
            f = (3.0 - (e[0] * e[0] + e[1] * e[1] + e[2] * e[2] + e[3] * e[3])) / 2.0
            if free:
                if e[0] * ax + e[1] * ay + e[2] * az + e[3] * aw < 0.0:
                    f = -f
                out[iq], out[iq + 1], out[iq + 2] = r0, r1, r2
            for c in range(4):
                out[qo + c] = e[c] * f


@_inner
def _step_bound(ji, q0, q1):
    """An upper bound of the largest |component| of Pinocchio's difference(q0, q1):
    exact for the vector and SO(2) joints; the rotation angle for a quaternion and, for
    the free flyer's linear part, |Δp| (1 + angle) (≥ |V⁻¹(ω) R0ᵀ Δp|)."""
    big = 0.0
    for j in range(1, ji.shape[0]):
        kind, iq, nvj = ji[j, 0], ji[j, 2], ji[j, 4]
        x = 0.0
        if kind == REV or kind == PRISM or kind == TRANS:
            for c in range(nvj):
                y = abs(q1[iq + c] - q0[iq + c])
                if not y <= x:
                    x = y
        elif kind == REV_UNB:
            c0, s0, c1, s1 = q0[iq], q0[iq + 1], q1[iq], q1[iq + 1]
            x = abs(np.arctan2(c0 * s1 - s0 * c1, c0 * c1 + s0 * s1))
        else:
            qo = iq + 3 if kind == FREE else iq
            ax, ay, az, aw = q0[qo], q0[qo + 1], q0[qo + 2], q0[qo + 3]
            bx, by, bz, bw = q1[qo], q1[qo + 1], q1[qo + 2], q1[qo + 3]
            # conj(a) ⊗ b
            rx = aw * bx - bw * ax - (ay * bz - az * by)
            ry = aw * by - bw * ay - (az * bx - ax * bz)
            rz = aw * bz - bw * az - (ax * by - ay * bx)
            rw = aw * bw + ax * bx + ay * by + az * bz
            x = 2.0 * np.arctan2(np.sqrt(rx * rx + ry * ry + rz * rz), abs(rw))
            if kind == FREE:
                d0, d1, d2 = q1[iq] - q0[iq], q1[iq + 1] - q0[iq + 1], q1[iq + 2] - q0[iq + 2]
                y = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2) * (1.0 + x)
                if not y <= x:
                    x = y
        if not x <= big:
            big = x
    return big


# --- kinematics ---------------------------------------------------------------------------


@_inner
def _forward(ji, jf, q, oR, op, frj, frp, fR, fp, Rq, Rt):
    """Joint placements oR (nj, 3, 3), op (nj, 3) at q (Pinocchio's oMi = oMparent X
    M_joint(q)) and the world poses fR, fp of the frames used (frj: their joints, frp
    (nf, 12): their placements, rotation row-major then translation). Rq (3, 3), Rt
    (4, 3) scratch."""
    for a in range(3):
        op[0, a] = 0.0
        for b in range(3):
            oR[0, a, b] = 1.0 if a == b else 0.0
    for j in range(1, ji.shape[0]):
        kind, par, iq = ji[j, 0], ji[j, 1], ji[j, 2]
        ex, ey, ez = jf[j, 12], jf[j, 13], jf[j, 14]
        t0, t1, t2 = 0.0, 0.0, 0.0
        if kind == REV or kind == REV_UNB:
            if kind == REV:
                c, s = np.cos(q[iq]), np.sin(q[iq])
            else:
                c, s = q[iq], q[iq + 1]
            C = 1.0 - c
            Rq[0, 0], Rq[0, 1] = c + ex * ex * C, ex * ey * C - ez * s
            Rq[0, 2], Rq[1, 0] = ex * ez * C + ey * s, ey * ex * C + ez * s
            Rq[1, 1], Rq[1, 2] = c + ey * ey * C, ey * ez * C - ex * s
            Rq[2, 0], Rq[2, 1] = ez * ex * C - ey * s, ez * ey * C + ex * s
            Rq[2, 2] = c + ez * ez * C
        elif kind == SPHERE or kind == FREE:
            _quat_matrix(q, iq + 3 if kind == FREE else iq, Rq)
            if kind == FREE:
                t0, t1, t2 = q[iq], q[iq + 1], q[iq + 2]
        else:
            for a in range(3):
                for b in range(3):
                    Rq[a, b] = 1.0 if a == b else 0.0
            if kind == PRISM:
                t0, t1, t2 = ex * q[iq], ey * q[iq], ez * q[iq]
            else:
                t0, t1, t2 = q[iq], q[iq + 1], q[iq + 2]
        for a in range(3):  # X M_joint: rotation Rt[:3], translation Rt[3]
            for b in range(3):
                Rt[a, b] = jf[j, 3 * a] * Rq[0, b] + jf[j, 3 * a + 1] * Rq[1, b] + \
                    jf[j, 3 * a + 2] * Rq[2, b]
            Rt[3, a] = jf[j, 9 + a] + jf[j, 3 * a] * t0 + jf[j, 3 * a + 1] * t1 + \
                jf[j, 3 * a + 2] * t2
        for a in range(3):
            op[j, a] = op[par, a] + oR[par, a, 0] * Rt[3, 0] + oR[par, a, 1] * Rt[3, 1] + \
                oR[par, a, 2] * Rt[3, 2]
            for b in range(3):
                oR[j, a, b] = oR[par, a, 0] * Rt[0, b] + oR[par, a, 1] * Rt[1, b] + \
                    oR[par, a, 2] * Rt[2, b]
    for f in range(frj.shape[0]):
        j = frj[f]
        for a in range(3):
            fp[f, a] = op[j, a] + oR[j, a, 0] * frp[f, 9] + oR[j, a, 1] * frp[f, 10] + \
                oR[j, a, 2] * frp[f, 11]
            for b in range(3):
                fR[f, a, b] = oR[j, a, 0] * frp[f, b] + oR[j, a, 1] * frp[f, 3 + b] + \
                    oR[j, a, 2] * frp[f, 6 + b]


@_inner
def _screws(dsl, dofj, oR, op, S):
    """The world screws S (nv, 6) of the velocity coordinates at the joint placements
    oR, op (dsl: their screws in the joint frames): [velocity of the body point at the
    world origin; ω]."""
    for k in range(S.shape[0]):
        j = dofj[k]
        l0 = oR[j, 0, 0] * dsl[k, 0] + oR[j, 0, 1] * dsl[k, 1] + oR[j, 0, 2] * dsl[k, 2]
        l1 = oR[j, 1, 0] * dsl[k, 0] + oR[j, 1, 1] * dsl[k, 1] + oR[j, 1, 2] * dsl[k, 2]
        l2 = oR[j, 2, 0] * dsl[k, 0] + oR[j, 2, 1] * dsl[k, 1] + oR[j, 2, 2] * dsl[k, 2]
        a0 = oR[j, 0, 0] * dsl[k, 3] + oR[j, 0, 1] * dsl[k, 4] + oR[j, 0, 2] * dsl[k, 5]
        a1 = oR[j, 1, 0] * dsl[k, 3] + oR[j, 1, 1] * dsl[k, 4] + oR[j, 1, 2] * dsl[k, 5]
        a2 = oR[j, 2, 0] * dsl[k, 3] + oR[j, 2, 1] * dsl[k, 4] + oR[j, 2, 2] * dsl[k, 5]
        px, py, pz = op[j, 0], op[j, 1], op[j, 2]
        S[k, 0] = l0 + py * a2 - pz * a1
        S[k, 1] = l1 + pz * a0 - px * a2
        S[k, 2] = l2 + px * a1 - py * a0
        S[k, 3], S[k, 4], S[k, 5] = a0, a1, a2


@_inner
def _errors(cl, clf, fR, fp, co, tk, q, u, e, M, R2):
    """Closure residual (frame b) and coordinate error, as kinematics.residual and
    coordinate_error, into e. M, R2 (3, 3) scratch."""
    for c in range(cl.shape[0]):
        kind, fa, fb, row = cl[c, 0], cl[c, 1], cl[c, 2], cl[c, 3]
        for a in range(3):
            e[row + a] = (fR[fb, 0, a] * (fp[fa, 0] - fp[fb, 0]) + fR[fb, 1, a]
                          * (fp[fa, 1] - fp[fb, 1]) + fR[fb, 2, a] * (fp[fa, 2] - fp[fb, 2]))
        if kind != POINT:
            for a in range(3):  # Rbᵀ Ra
                for b in range(3):
                    M[a, b] = (fR[fb, 0, a] * fR[fa, 0, b] + fR[fb, 1, a] * fR[fa, 1, b]
                               + fR[fb, 2, a] * fR[fa, 2, b])
            if kind == WELD:
                _log3(M, e, row + 3)
            else:  # normals (in b) of axis × (Rbᵀ Ra axis)
                x0, x1, x2 = clf[c, 0], clf[c, 1], clf[c, 2]
                w0 = M[0, 0] * x0 + M[0, 1] * x1 + M[0, 2] * x2
                w1 = M[1, 0] * x0 + M[1, 1] * x1 + M[1, 2] * x2
                w2 = M[2, 0] * x0 + M[2, 1] * x1 + M[2, 2] * x2
                c0, c1, c2 = x1 * w2 - x2 * w1, x2 * w0 - x0 * w2, x0 * w1 - x1 * w0
                for i in range(2):
                    e[row + 3 + i] = (clf[c, 3 + 3 * i] * c0 + clf[c, 4 + 3 * i] * c1
                                      + clf[c, 5 + 3 * i] * c2)
    nK, ft, nlin = tk[6], tk[0], tk[1]
    if ft < 0:
        for k in range(co.shape[0]):
            iq = co[k, 1]
            val = q[iq]
            if co[k, 2]:
                val = np.arctan2(q[iq + 1], q[iq])
            e[nK + k] = val - u[k]
        return
    for k in range(nlin):
        e[nK + k] = fp[ft, tk[2 + k]] - u[k]
    if tk[5]:  # log3(R Rtᵀ), Rt = Rz(yaw) Ry(pitch) Rx(roll)
        cr, sr, cp = np.cos(u[nlin]), np.sin(u[nlin]), np.cos(u[nlin + 1])
        sp, cy, sy = np.sin(u[nlin + 1]), np.cos(u[nlin + 2]), np.sin(u[nlin + 2])
        R2[0, 0], R2[0, 1], R2[0, 2] = cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr
        R2[1, 0], R2[1, 1], R2[1, 2] = sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr
        R2[2, 0], R2[2, 1], R2[2, 2] = -sp, cp * sr, cp * cr
        for a in range(3):
            for b in range(3):
                M[a, b] = fR[ft, a, 0] * R2[b, 0] + fR[ft, a, 1] * R2[b, 1] + \
                    fR[ft, a, 2] * R2[b, 2]
        _log3(M, e, nK + nlin)


@_inner
def _matrix(newton, cl, clf, frj, fR, fp, anc, dofj, cdof, S, co, tk, D, rs, cs, pos, rpos,
            hn):
    """[K; U] (``newton`` False: K in world axes, as kinematics.constraint_jacobian) or
    the Newton matrix (True: the residual's Jacobian, frame b, as kinematics._relative)
    into the flat D: row r, velocity coordinate k at D[rpos[r] rs + pos[k] cs] (Bᵀ
    (nv, m): rs 1, cs m, pos and rpos the identity; the LU's (m, m): rs m, cs 1, the
    static orders). cdof[c]: the count, then the velocity coordinates closure c's rows
    can involve (row nc: the task's). hn (nc, 6): the hinges' normals used (world axes,
    turning with frame a, for K; in frame b for Newton)."""
    nK, ft, nU = tk[6], tk[0], tk[7]
    nc = cl.shape[0]
    for i in range(D.shape[0]):
        D[i] = 0.0
    for c in range(nc):
        kind, fa, fb, row = cl[c, 0], cl[c, 1], cl[c, 2], cl[c, 3]
        for i in range(2):
            n0, n1, n2 = clf[c, 3 + 3 * i], clf[c, 4 + 3 * i], clf[c, 5 + 3 * i]
            for a in range(3):
                hn[c, 3 * i + a] = (clf[c, 3 + 3 * i + a] if newton else
                                    fR[fa, a, 0] * n0 + fR[fa, a, 1] * n1 + fR[fa, a, 2] * n2)
        for kk in range(cdof[c, 0]):
            k = cdof[c, 1 + kk]
            jk = dofj[k]
            o = pos[k] * cs
            sl0, sl1, sl2, sa0, sa1, sa2 = S[k, 0], S[k, 1], S[k, 2], S[k, 3], S[k, 4], S[k, 5]
            ia, ib = float(anc[frj[fa], jk]), float(anc[frj[fb], jk])
            da = ia - ib
            # world rows: x = Δ(velocity of the frame origins), y = Δω; Newton: the
            # velocity of a's origin carried by both frames' joints (d × ω_b included)
            P0 = ia * fp[fa, 0] - ib * fp[fb, 0]
            P1 = ia * fp[fa, 1] - ib * fp[fb, 1]
            P2 = ia * fp[fa, 2] - ib * fp[fb, 2]
            if newton:
                P0, P1, P2 = da * fp[fa, 0], da * fp[fa, 1], da * fp[fa, 2]
            x0 = da * sl0 + sa1 * P2 - sa2 * P1
            x1 = da * sl1 + sa2 * P0 - sa0 * P2
            x2 = da * sl2 + sa0 * P1 - sa1 * P0
            y0, y1, y2 = da * sa0, da * sa1, da * sa2
            if newton:  # in frame b
                x0, x1, x2, y0, y1, y2 = (
                    fR[fb, 0, 0] * x0 + fR[fb, 1, 0] * x1 + fR[fb, 2, 0] * x2,
                    fR[fb, 0, 1] * x0 + fR[fb, 1, 1] * x1 + fR[fb, 2, 1] * x2,
                    fR[fb, 0, 2] * x0 + fR[fb, 1, 2] * x1 + fR[fb, 2, 2] * x2,
                    fR[fb, 0, 0] * y0 + fR[fb, 1, 0] * y1 + fR[fb, 2, 0] * y2,
                    fR[fb, 0, 1] * y0 + fR[fb, 1, 1] * y1 + fR[fb, 2, 1] * y2,
                    fR[fb, 0, 2] * y0 + fR[fb, 1, 2] * y1 + fR[fb, 2, 2] * y2)
            D[rpos[row] * rs + o] = x0
            D[rpos[row + 1] * rs + o] = x1
            D[rpos[row + 2] * rs + o] = x2
            if kind == WELD:
                D[rpos[row + 3] * rs + o] = y0
                D[rpos[row + 4] * rs + o] = y1
                D[rpos[row + 5] * rs + o] = y2
            elif kind == HINGE:
                D[rpos[row + 3] * rs + o] = hn[c, 0] * y0 + hn[c, 1] * y1 + hn[c, 2] * y2
                D[rpos[row + 4] * rs + o] = hn[c, 3] * y0 + hn[c, 4] * y1 + hn[c, 5] * y2
    if ft < 0:
        for i in range(nU):
            D[rpos[nK + i] * rs + pos[co[i, 0]] * cs] = 1.0
        return
    nlin = tk[1]
    for kk in range(cdof[nc, 0]):
        k = cdof[nc, 1 + kk]
        o = pos[k] * cs
        sl0, sl1, sl2, sa0, sa1, sa2 = S[k, 0], S[k, 1], S[k, 2], S[k, 3], S[k, 4], S[k, 5]
        x0 = sl0 + sa1 * fp[ft, 2] - sa2 * fp[ft, 1]
        x1 = sl1 + sa2 * fp[ft, 0] - sa0 * fp[ft, 2]
        x2 = sl2 + sa0 * fp[ft, 1] - sa1 * fp[ft, 0]
        for i in range(nlin):
            a = tk[2 + i]
            D[rpos[nK + i] * rs + o] = x0 if a == 0 else (x1 if a == 1 else x2)
        if tk[5]:
            D[rpos[nK + nlin] * rs + o] = sa0
            D[rpos[nK + nlin + 1] * rs + o] = sa1
            D[rpos[nK + nlin + 2] * rs + o] = sa2


@_inner
def _motion(ji, S, v, a, V, A):
    """Bodies' spatial velocities V and accelerations A (nj, 6), world axes at the
    origin, [linear; angular], for rates v and accelerations a (Pinocchio's forward
    pass: A_j = A_parent + s a + V_j × (s v))."""
    for c in range(6):
        V[0, c] = 0.0
        A[0, c] = 0.0
    for j in range(1, ji.shape[0]):
        par, iv, nvj = ji[j, 1], ji[j, 3], ji[j, 4]
        for c in range(6):
            V[j, c] = 0.0
            A[j, c] = A[par, c]
        for k in range(iv, iv + nvj):
            for c in range(6):
                V[j, c] += S[k, c] * v[k]
                A[j, c] += S[k, c] * a[k]
        j0, j1, j2, j3, j4, j5 = V[j, 0], V[j, 1], V[j, 2], V[j, 3], V[j, 4], V[j, 5]
        for c in range(6):
            V[j, c] += V[par, c]
        v0, v1, v2, w0, w1, w2 = V[j, 0], V[j, 1], V[j, 2], V[j, 3], V[j, 4], V[j, 5]
        A[j, 0] += w1 * j2 - w2 * j1 + v1 * j5 - v2 * j4
        A[j, 1] += w2 * j0 - w0 * j2 + v2 * j3 - v0 * j5
        A[j, 2] += w0 * j1 - w1 * j0 + v0 * j4 - v1 * j3
        A[j, 3] += w1 * j5 - w2 * j4
        A[j, 4] += w2 * j3 - w0 * j5
        A[j, 5] += w0 * j4 - w1 * j3


@_inner
def _point_motion(V, A, j, p, out):
    """out (12,): [velocity of the point p of body j; ω; classical acceleration; ω̇]."""
    w0, w1, w2 = V[j, 3], V[j, 4], V[j, 5]
    v0 = V[j, 0] + w1 * p[2] - w2 * p[1]
    v1 = V[j, 1] + w2 * p[0] - w0 * p[2]
    v2 = V[j, 2] + w0 * p[1] - w1 * p[0]
    al0, al1, al2 = A[j, 3], A[j, 4], A[j, 5]
    out[0], out[1], out[2], out[3], out[4], out[5] = v0, v1, v2, w0, w1, w2
    out[6] = A[j, 0] + al1 * p[2] - al2 * p[1] + w1 * v2 - w2 * v1
    out[7] = A[j, 1] + al2 * p[0] - al0 * p[2] + w2 * v0 - w0 * v2
    out[8] = A[j, 2] + al0 * p[1] - al1 * p[0] + w0 * v1 - w1 * v0
    out[9], out[10], out[11] = al0, al1, al2


@_inner
def _drift_rhs(cl, frj, fp, tk, V, A, udd, hn, rhs, pa, pb):
    """rhs = [-k̇; ü - U̇ v] (as kinematics.drift and coordinate_drift), V and A the
    bodies' motion at zero v̇, hn the hinges' world normals (from _matrix). pa, pb (12,)
    scratch."""
    for c in range(cl.shape[0]):
        kind, fa, fb, row = cl[c, 0], cl[c, 1], cl[c, 2], cl[c, 3]
        _point_motion(V, A, frj[fa], fp[fa], pa)
        _point_motion(V, A, frj[fb], fp[fb], pb)
        for a in range(3):
            rhs[row + a] = pb[6 + a] - pa[6 + a]
            if kind == WELD:
                rhs[row + 3 + a] = pb[9 + a] - pa[9 + a]
        if kind == HINGE:  # d/dt [n · (ω_a - ω_b)], n turning with frame a
            w0, w1, w2 = pa[3], pa[4], pa[5]
            for i in range(2):
                m0, m1, m2 = hn[c, 3 * i], hn[c, 3 * i + 1], hn[c, 3 * i + 2]
                rhs[row + 3 + i] = -(m0 * (pa[9] - pb[9]) + m1 * (pa[10] - pb[10])
                                     + m2 * (pa[11] - pb[11])
                                     + (w1 * m2 - w2 * m1) * (w0 - pb[3])
                                     + (w2 * m0 - w0 * m2) * (w1 - pb[4])
                                     + (w0 * m1 - w1 * m0) * (w2 - pb[5]))
    nK, ft, nlin = tk[6], tk[0], tk[1]
    if ft < 0:
        for k in range(tk[7]):
            rhs[nK + k] = udd[k]
        return
    _point_motion(V, A, frj[ft], fp[ft], pa)
    for k in range(nlin):
        rhs[nK + k] = udd[k] - pa[6 + tk[2 + k]]
    if tk[5]:
        for a in range(3):
            rhs[nK + nlin + a] = udd[nlin + a] - pa[9 + a]


# --- the factorizations -------------------------------------------------------------------
# Inner loops run over row views from 0: with an index that may be negative numba checks
# its sign, and the loop is not vectorized.


@_inner_fm
def _householder(R, k, lo, hi, tau, nrm, nrm0):
    """Reflect row k of R (entries k..) onto R[k, k]; apply the reflection to rows
    [lo, hi) and downdate their partial norms (of the entries after k)."""
    n = R.shape[1]
    Rk = R[k, k + 1:]
    alpha = R[k, k]
    s = 0.0
    for i in range(n - k - 1):
        s += Rk[i] * Rk[i]
    tau[k] = 0.0
    if s > 0.0:
        beta = np.sqrt(alpha * alpha + s)
        if alpha > 0.0:
            beta = -beta
        t = (beta - alpha) / beta
        tau[k] = t
        scale = 1.0 / (alpha - beta)
        for i in range(n - k - 1):
            Rk[i] *= scale
        R[k, k] = beta
        width = n - k - 1
        j = lo
        while j + 1 < hi:  # two rows a pass: the reflection loaded once for both
            Ra = R[j, k + 1:]
            Rb = R[j + 1, k + 1:]
            wa = R[j, k]
            wb = R[j + 1, k]
            for i in range(width):
                wa += Rk[i] * Ra[i]
                wb += Rk[i] * Rb[i]
            wa *= t
            wb *= t
            R[j, k] -= wa
            R[j + 1, k] -= wb
            for i in range(width):
                Ra[i] -= wa * Rk[i]
                Rb[i] -= wb * Rk[i]
            j += 2
        if j < hi:
            Ra = R[j, k + 1:]
            wa = R[j, k]
            for i in range(width):
                wa += Rk[i] * Ra[i]
            wa *= t
            R[j, k] -= wa
            for i in range(width):
                Ra[i] -= wa * Rk[i]
    for j in range(lo, hi):
        x = nrm[j] - R[j, k] * R[j, k]
        if x <= 1.4901161193847656e-08 * nrm0[j]:  # cancellation: recompute
            Rj = R[j, k + 1:]
            x = 0.0
            for i in range(n - k - 1):
                x += Rj[i] * Rj[i]
            nrm0[j] = x
        nrm[j] = x


@_inner
def _swap_rows(R, a, b, perm, nrm, nrm0):
    Ra = R[a]
    Rb = R[b]
    for i in range(R.shape[1]):
        Ra[i], Rb[i] = Rb[i], Ra[i]
    perm[a], perm[b] = perm[b], perm[a]
    nrm[a], nrm[b] = nrm[b], nrm[a]
    nrm0[a], nrm0[b] = nrm0[b], nrm0[a]


@_inner_fm
def _qr(R, nK, perm, tau, nrm, nrm0, info):
    """Householder QR with column pivoting of Rᵀ, R (m, n) = [K; U] in place (each
    column of [K; U]ᵀ a contiguous row): the first nK columns (the closure rows)
    pivoted first until the largest remaining partial norm is below RANK_TOL × the
    first pivot, then the others (the coordinates) likewise. Afterwards row j holds
    column j of R-factor above the diagonal (R_ij = R[j, i], i ≤ j) and its reflection
    below. info: [rank of the first group, rank of the second, 1 if a pivot fell in the
    ambiguity band]. perm, tau, nrm, nrm0: (m,) scratch (perm: the columns' original
    positions)."""
    m, n = R.shape[0], R.shape[1]
    for j in range(m):
        perm[j] = j
        Rj = R[j]
        x = 0.0
        for i in range(n):
            x += Rj[i] * Rj[i]
        nrm[j] = x
        nrm0[j] = x
    info[2] = 0
    k = nK - nK  # (a run-time 0: a literal would specialise the helpers)
    hi_all = m
    for phase in range(2):
        lo = k
        hi = nK
        if phase == 1:
            hi = k + m - nK
            if k < nK:  # move the coordinates' columns next to the pivots
                for c in range(m - nK):
                    for src in range(nK + c, k + c, -1):
                        _swap_rows(R, src - 1, src, perm, nrm, nrm0)
                hi_all = hi
        ref = -1.0
        while k < hi and k < n:
            p = k
            for j in range(k + 1, hi):
                if nrm[j] > nrm[p]:
                    p = j
            nu = np.sqrt(nrm[p])
            if ref < 0.0:
                ref = nu
            if not (ref > 0.0 and nu < np.inf):
                break
            if nu < BAND_HI * ref and nu > BAND_LO * ref:
                info[2] = 1
            if nu <= RANK_TOL * ref:
                break
            if p != k:
                _swap_rows(R, k, p, perm, nrm, nrm0)
            _householder(R, k, k + 1, hi_all, tau, nrm, nrm0)
            k += 1
        info[phase] = k - lo


@_inner
def _solve(R, perm, tau, r, b, y, x):
    """x (n,) = the least-norm solution of the r pivoted rows of R x = b (the rows the
    factorization kept; Q [R11⁻ᵀ b; 0]). y: (r,) scratch."""
    n = R.shape[1]
    _solve_rows(R, perm, tau, r, b.reshape(1, b.shape[0]), x.reshape(1, n), y, 1)


@_inner_fm
def _apply_q_rows(R, tau, r, Y, k):
    """Y[c] ← Q Y[c] for the first k rows of Y (each a vector of n), the reflections
    loaded once for all."""
    n = R.shape[1]
    for kk in range(r - 1, -1, -1):
        Rk = R[kk, kk + 1:]
        t = tau[kk]
        for c in range(k):
            yc = Y[c, kk + 1:]
            w = Y[c, kk]
            for i in range(n - kk - 1):
                w += Rk[i] * yc[i]
            w *= t
            Y[c, kk] -= w
            for i in range(n - kk - 1):
                yc[i] -= w * Rk[i]


@_inner_fm
def _solve_rows(R, perm, tau, r, Bm, Y, y, k):
    """Y[c] (n,) = the least-norm solutions of the r pivoted rows of R x = Bm[c] (m,),
    c < k, together (the reflections loaded once for all). y: (r,) scratch."""
    n = R.shape[1]
    for c in range(k):
        bc = Bm[c]
        yc = Y[c]
        for j in range(r):
            Rj = R[j, :j]
            s = bc[perm[j]]
            for i in range(j):
                s -= Rj[i] * y[i]
            y[j] = s / R[j, j]
        for i in range(n):
            yc[i] = y[i] if i < r else 0.0
    _apply_q_rows(R, tau, r, Y, k)


@_inner
def _lu(A, rowp, segs, rows, srow, last):
    """P A = L U in place, partial pivoting. segs (n, 1 + 2 s): per step k, the column
    intervals [a, b) (positions after k) where the pivot row can be nonzero, from the
    symbolic elimination in the static column order (fast.py): the row updates run over
    those only, and only the rows with a nonzero in the pivot column are updated (rows
    (n,) scratch), so that loops that do not touch are never combined. A's rows are in
    the static order srow (rowp starts from it: rowp[i] is the row of [K; U] at
    position i), and the rows that can be nonzero in column k are at positions up to
    last[k]. Returns the smallest pivot over the largest (0 when a pivot is zero or not
    finite)."""
    n = A.shape[0]
    for i in range(n):
        rowp[i] = srow[i]
    big = 0.0
    small = np.inf
    for k in range(n):
        p = k
        best = abs(A[k, k])
        count = 0
        for i in range(k, last[k] + 1):
            a = abs(A[i, k])
            if a != 0.0:
                rows[count] = i
                count += 1
                if a > best:
                    best, p = a, i
        if not (best > 0.0 and best < np.inf):
            return 0.0
        if best > big:  # noqa: PLR1730 (no min/max: see the module docstring)
            big = best
        if best < small:  # noqa: PLR1730
            small = best
        if p != k:
            Ak = A[k]
            Ap = A[p]
            for j in range(n):
                Ak[j], Ap[j] = Ap[j], Ak[j]
            rowp[k], rowp[p] = rowp[p], rowp[k]
            for c in range(count):  # rows k and p traded places
                if rows[c] == k:
                    rows[c] = p
                elif rows[c] == p:
                    rows[c] = k
        piv = A[k, k]
        for c in range(count):
            i = rows[c]
            if i != k:
                f = A[i, k] / piv
                A[i, k] = f
                for sg in range(segs[k, 0]):
                    lo, hi = segs[k, 1 + 2 * sg], segs[k, 2 + 2 * sg]
                    Ak = A[k, lo:hi]
                    Ai = A[i, lo:hi]
                    for j in range(hi - lo):
                        Ai[j] -= f * Ak[j]
    return small / big


@_inner_fm
def _lu_solve(A, rowp, colp, segs, b, y, x):
    """x = the solution of [K; U] x = b (b's rows in [K; U]'s order) from its LU, the
    columns in the order colp. Sums reassociated (vectorized): rounding differs from
    the sequential order, not accuracy."""
    n = A.shape[0]
    first = n  # y is zero before its first nonzero (a sparse b: T's columns)
    for i in range(n):
        s = b[rowp[i]]
        if i > first:
            Ai = A[i, first:i]
            yf = y[first:i]
            for j in range(i - first):
                s -= Ai[j] * yf[j]
        elif s != 0.0:
            first = i
        y[i] = s
    for i in range(n - 1, -1, -1):
        s = y[i]
        for sg in range(segs[i, 0]):
            lo, hi = segs[i, 1 + 2 * sg], segs[i, 2 + 2 * sg]
            Ai = A[i, lo:hi]
            yi = y[lo:hi]
            for j in range(hi - lo):
                s -= Ai[j] * yi[j]
        y[i] = s / A[i, i]
    for c in range(n):
        x[colp[c]] = y[c]


@_inner_fm
def _lu_columns(A, rowp, colp, segs, r0, Yt, X):
    """X (n, k) = the solutions of [K; U] X = [e_r0 … e_(r0+k-1)] from the LU, all k
    right-hand sides row by row of A together (Yt (k, n) scratch: one right-hand side
    per row, contiguous)."""
    n, k = A.shape[0], Yt.shape[0]
    first = n
    for i in range(n):
        if rowp[i] >= r0 and rowp[i] < r0 + k and i < first:
            first = i
    for i in range(n):
        Ai = A[i, first:i]
        for c in range(k):
            s = 1.0 if rowp[i] == r0 + c else 0.0
            if i > first:
                yc = Yt[c, first:i]
                for j in range(i - first):
                    s -= Ai[j] * yc[j]
            Yt[c, i] = s
    for i in range(n - 1, -1, -1):
        d = 1.0 / A[i, i]
        for c in range(k):
            s = Yt[c, i]
            for sg in range(segs[i, 0]):
                lo, hi = segs[i, 1 + 2 * sg], segs[i, 2 + 2 * sg]
                Ai = A[i, lo:hi]
                yc = Yt[c, lo:hi]
                for j in range(hi - lo):
                    s -= Ai[j] * yc[j]
            Yt[c, i] = s * d
    for j in range(n):
        for c in range(k):
            X[colp[j], c] = Yt[c, j]


@_inner
def _world_residual(cl, clf, fR, e, ew):
    """The Newton residual (frame b rows) in the rows of K (world axes; a hinge's two
    misalignment components along the normals that turn with frame a)."""
    for k in range(e.shape[0]):
        ew[k] = e[k]
    for c in range(cl.shape[0]):
        kind, fa, fb, row = cl[c, 0], cl[c, 1], cl[c, 2], cl[c, 3]
        for blk in range(2 if kind == WELD else 1):
            r0 = row + 3 * blk
            for a in range(3):
                ew[r0 + a] = fR[fb, a, 0] * e[r0] + fR[fb, a, 1] * e[r0 + 1] + \
                    fR[fb, a, 2] * e[r0 + 2]
        if kind == HINGE:
            x0, x1, x2 = 0.0, 0.0, 0.0  # the misalignment vector, world
            for i in range(2):
                for b in range(3):
                    n = clf[c, 3 + 3 * i + b] * e[row + 3 + i]
                    x0 += fR[fb, 0, b] * n
                    x1 += fR[fb, 1, b] * n
                    x2 += fR[fb, 2, b] * n
            for i in range(2):
                s = 0.0
                for b in range(3):
                    s += (fR[fa, 0, b] * x0 + fR[fa, 1, b] * x1 + fR[fa, 2, b] * x2) * \
                        clf[c, 3 + 3 * i + b]
                ew[row + 3 + i] = s


# --- the idle modes' dynamics ----------------------------------------------------------


@_inner
def _inertia_apply(I, x, out):
    """out = I x for a spatial inertia I (10,) = [m, h = m c, I_O (xx xy xz yy yz zz)]
    about the world origin and a motion x (6,) [v; ω]: (m v - h × ω, I_O ω + h × v)."""
    m, h0, h1, h2 = I[0], I[1], I[2], I[3]
    v0, v1, v2, w0, w1, w2 = x[0], x[1], x[2], x[3], x[4], x[5]
    out[0] = m * v0 - (h1 * w2 - h2 * w1)
    out[1] = m * v1 - (h2 * w0 - h0 * w2)
    out[2] = m * v2 - (h0 * w1 - h1 * w0)
    out[3] = I[4] * w0 + I[5] * w1 + I[6] * w2 + (h1 * v2 - h2 * v1)
    out[4] = I[5] * w0 + I[7] * w1 + I[8] * w2 + (h2 * v0 - h0 * v2)
    out[5] = I[6] * w0 + I[8] * w1 + I[9] * w2 + (h0 * v1 - h1 * v0)


@_inner
def _body_inertia(jin, j, oR, op, out, Mt):
    """Body j's spatial inertia about the world origin, world axes, into out (10,).
    Mt (3, 3) scratch."""
    m = jin[j, 0]
    cc = 0.0
    for a in range(3):
        Mt[0, a] = op[j, a] + oR[j, a, 0] * jin[j, 1] + oR[j, a, 1] * jin[j, 2] + \
            oR[j, a, 2] * jin[j, 3]  # the mass centre, world
        cc += Mt[0, a] * Mt[0, a]
    c0, c1, c2 = Mt[0, 0], Mt[0, 1], Mt[0, 2]
    out[0], out[1], out[2], out[3] = m, m * c0, m * c1, m * c2
    k = 4
    for a in range(3):  # R Ic Rᵀ + m (|c|² 1 - c cᵀ), upper triangle row by row
        for b in range(a, 3):
            s = 0.0
            for kk in range(3):
                for ll in range(3):
                    s += oR[j, a, kk] * jin[j, 4 + 3 * kk + ll] * oR[j, b, ll]
            s -= m * Mt[0, a] * Mt[0, b]
            if a == b:
                s += m * cc
            out[k] = s
            k += 1


@_inner
def _cholesky(L, d, a, b, C):
    """C (lower) with C Cᵀ = a L[:d, :d] + b I; False when that is not positive
    definite."""
    for i in range(d):
        for j in range(i + 1):
            s = a * L[i, j] + (b if i == j else 0.0)
            for k in range(j):
                s -= C[i, k] * C[j, k]
            if i == j:
                if not s > 0.0:
                    return False
                C[i, i] = np.sqrt(s)
            else:
                C[i, j] = s / C[j, j]
    return True


@_inner
def _jacobi(L, d, E, lam, vectors=True):
    """Eigenvalues lam and orthonormal eigenvectors E (columns; left alone when not
    ``vectors``) of the symmetric L[:d, :d] (destroyed), by cyclic Jacobi rotations."""
    if vectors:
        for a in range(d):
            for b in range(d):
                E[a, b] = 1.0 if a == b else 0.0
    for sweep in range(100):
        off = 0.0
        diag = 0.0
        for a in range(d):
            diag += L[a, a] * L[a, a]
            for b in range(a + 1, d):
                off += L[a, b] * L[a, b]
        if not off > 1e-32 * diag:
            break
        for p in range(d):
            for r in range(p + 1, d):
                if L[p, r] != 0.0:
                    th = (L[r, r] - L[p, p]) / (2.0 * L[p, r])
                    t = 1.0 / (abs(th) + np.sqrt(1.0 + th * th))
                    if th < 0.0:
                        t = -t
                    c = 1.0 / np.sqrt(1.0 + t * t)
                    s = t * c
                    for k in range(d):
                        L[k, p], L[k, r] = c * L[k, p] - s * L[k, r], s * L[k, p] + c * L[k, r]
                    for k in range(d):
                        L[p, k], L[r, k] = c * L[p, k] - s * L[r, k], s * L[p, k] + c * L[r, k]
                    if vectors:
                        for k in range(d):
                            E[k, p], E[k, r] = (c * E[k, p] - s * E[k, r],
                                                s * E[k, p] + c * E[k, r])
    for a in range(d):
        lam[a] = L[a, a]


@_inner
def _idle_dynamics(ji, jin, dofj, oR, op, S, grav, arm, damp, v, vd0, Ni, d, V, A, W, IB, IC, L,
                   E, lam, g, x6, f6, h6, Mt, vd):
    """v̇ = v̇0 + Ni ζ̇ with the idle modes' own dynamics (dynamics.inverse_sample):
    (Niᵀ M Ni) ζ̇ = -Niᵀ τ0 on the directions heavier than MASSLESS × the heaviest
    diagonal entry of M, τ0 the RNEA forces of (v, v̇0) (V, A the bodies' motion there)
    plus armature and damping. W (nj, d, 6): the bodies' motion per idle mode; IB, IC
    (nj, 10) the bodies' and the subtrees' inertias. Returns OK, or MASS when an idle
    mode's inertia is within MASS_BAND of the threshold."""
    nj, nv = ji.shape[0], S.shape[0]
    for c in range(d):
        for c2 in range(d):
            L[c, c2] = 0.0
    for j in range(1, nj):  # the bodies' motion per idle mode and Niᵀ M Ni
        par, iv, nvj = ji[j, 1], ji[j, 3], ji[j, 4]
        for c in range(d):
            for r in range(6):
                W[j, c, r] = W[par, c, r] if par > 0 else 0.0
            for k in range(iv, iv + nvj):
                for r in range(6):
                    W[j, c, r] += S[k, r] * Ni[k, c]
        _body_inertia(jin, j, oR, op, IB[j], Mt)
        for c in range(d):
            _inertia_apply(IB[j], W[j, c], h6)
            for c2 in range(c, d):
                for r in range(6):
                    L[c, c2] += W[j, c2, r] * h6[r]
    for k in range(nv):
        for c in range(d):
            for c2 in range(c, d):
                L[c, c2] += arm[k] * Ni[k, c] * Ni[k, c2]
    for c in range(d):
        for c2 in range(c + 1, d):
            L[c2, c] = L[c, c2]
    # the heaviest diagonal entry of M: the subtrees' inertias, leaves to root
    for j in range(nj):
        for r in range(10):
            IC[j, r] = IB[j, r] if j > 0 else 0.0
    for j in range(nj - 1, 0, -1):
        for r in range(10):
            IC[ji[j, 1], r] += IC[j, r]
    heaviest = 1e-300
    for k in range(nv):
        _inertia_apply(IC[dofj[k]], S[k], h6)
        mkk = arm[k]
        for r in range(6):
            mkk += S[k, r] * h6[r]
        if mkk > heaviest:  # noqa: PLR1730
            heaviest = mkk
    threshold = MASSLESS * heaviest
    for k in range(nv):
        vd[k] = vd0[k]
    if _cholesky(L, d, -1.0, threshold * (1.0 - MASS_BAND), E):
        return OK  # every idle mode clearly massless: held
    # g = Niᵀ τ0: the bodies' forces F = I (A - G) + V ×* (I V) (G the gravity) and the
    # armature's and damping's
    for c in range(d):
        g[c] = 0.0
    for j in range(1, nj):
        for r in range(6):
            x6[r] = A[j, r] - (grav[r] if r < 3 else 0.0)
        _inertia_apply(IB[j], x6, f6)
        _inertia_apply(IB[j], V[j], h6)
        v0, v1, v2, w0, w1, w2 = V[j, 0], V[j, 1], V[j, 2], V[j, 3], V[j, 4], V[j, 5]
        f6[0] += w1 * h6[2] - w2 * h6[1]
        f6[1] += w2 * h6[0] - w0 * h6[2]
        f6[2] += w0 * h6[1] - w1 * h6[0]
        f6[3] += w1 * h6[5] - w2 * h6[4] + v1 * h6[2] - v2 * h6[1]
        f6[4] += w2 * h6[3] - w0 * h6[5] + v2 * h6[0] - v0 * h6[2]
        f6[5] += w0 * h6[4] - w1 * h6[3] + v0 * h6[1] - v1 * h6[0]
        for c in range(d):
            for r in range(6):
                g[c] += W[j, c, r] * f6[r]
    for k in range(nv):
        for c in range(d):
            g[c] += Ni[k, c] * (arm[k] * vd0[k] + damp[k] * v[k])
    if _cholesky(L, d, 1.0, -threshold * (1.0 + MASS_BAND), E):
        _cholesky(L, d, 1.0, 0.0, E)  # every one clearly massive: ζ̇ = -(Niᵀ M Ni)⁻¹ g
        for c in range(d):
            s = g[c]
            for c2 in range(c):
                s -= E[c, c2] * lam[c2]
            lam[c] = s / E[c, c]
        for c in range(d - 1, -1, -1):
            s = lam[c]
            for c2 in range(c + 1, d):
                s -= E[c2, c] * lam[c2]
            lam[c] = s / E[c, c]
        for c in range(d):
            for k in range(nv):
                vd[k] -= Ni[k, c] * lam[c]
        return OK
    _jacobi(L, d, E, lam)  # some of each (or near the threshold): by their eigenvalues
    for c in range(d):
        if abs(lam[c] - threshold) <= MASS_BAND * threshold:
            return MASS
    for c in range(d):
        if lam[c] > threshold:
            s = 0.0
            for c2 in range(d):
                s += E[c2, c] * g[c2]
            for c2 in range(d):  # ζ̇ = -E_c (E_cᵀ g) / λ_c
                z = -s / lam[c] * E[c2, c]
                for k in range(nv):
                    vd[k] += Ni[k, c2] * z
    return OK


@_inner
def _idle_part(Ni, d, x, g, out):
    """out = Ni Niᵀ x (g = Niᵀ x): x's part along the idle modes."""
    for c in range(d):
        s = 0.0
        for k in range(x.shape[0]):
            s += Ni[k, c] * x[k]
        g[c] = s
    for k in range(x.shape[0]):
        s = 0.0
        for c in range(d):
            s += Ni[k, c] * g[c]
        out[k] = s


@_inner
def _keep_lu(ALc, rowpc, AL, rowp):
    """Carry the last LU (in the block's arrays, or AL itself) to the next call."""
    if ALc.shape[0] == AL.shape[0]:
        for r in range(AL.shape[0]):
            rowp[r] = rowpc[r]
            for c in range(AL.shape[1]):
                AL[r, c] = ALc[r, c]


# --- entry points -------------------------------------------------------------------------


@_inner
def _chain(ji, jf, dsl, jin, anc, dofj, colp, segs, srow, last, cdof, frj, frp, cl, clf, co,
           tk, grav, arm, damp, t, u, ud, udd, state_q, state_v, state_vd, state, B, perm,
           tau, AL, rowp, finfo, Q, V, VD, TB, NB, LB, RB, KB, nid, out, start, stop, base):
    """The sequential part of the inverse dynamics for samples [start, stop): per sample
    the closure solve from the previous sample's prediction, the branch check, the
    shaping T and the idle modes, v = T u̇ (+ the idle modes' carried rates), v̇ from the
    drift, and the idle modes' own dynamics. Writes Q, V (rows i), VD, TB (nv, n_u), NB
    (nv, d) and nid (rows i - base), and carries the state: q, v, v̇ of the last sample
    done, ``state`` [t, has a previous sample], and the factorization of its [K; U]
    (the LU of AL with rowp when finfo[0] is 1, the QR of B with perm, tau, rank
    finfo[1] when 2, none when 0).

    The closure solve is kinematics.solve_positions' damped Newton with least-norm
    steps; its first steps reuse the previous sample's factorization of [K; U] (the
    chord method: the residual turned to K's rows), and it goes on with the exact
    Newton matrix, factorized at each step, when that does not contract by 4 per step.

    Returns the first sample not done (stop when all are), its status code in out[0]
    (OK when all are done)."""
    nj, nq, nv = ji.shape[0], state_q.shape[0], state_v.shape[0]
    nK, nU = tk[6], tk[7]
    m = nK + nU
    nf, dmax = frj.shape[0], NB.shape[2]
    oR = np.empty((nj, 3, 3))
    op = np.empty((nj, 3))
    S = np.empty((nv, 6))
    fR = np.empty((nf, 3, 3))
    fp = np.empty((nf, 3))
    hn = np.empty((cl.shape[0], 6))
    M3 = np.empty((3, 3))
    R2 = np.empty((4, 3))
    e = np.empty(m)
    ew = np.empty(m)
    b = np.empty(m)
    y = np.empty(m)
    Bn = np.empty((m, nv))
    permn = np.empty(m, dtype=np.int64)
    taun = np.empty(m)
    nrm = np.empty(m)
    nrm0 = np.empty(m)
    info = np.empty(3, dtype=np.int64)
    x = np.empty(nv)
    qn = np.empty(nq)
    v = np.empty(nv)
    vd = np.empty(nv)
    vd0 = np.empty(nv)
    zero = np.zeros(nv)
    Vb = np.empty((nj, 6))
    Ab = np.empty((nj, 6))
    pa = np.empty(12)
    pb = np.empty(12)
    x6 = np.empty(6)
    f6 = np.empty(6)
    h6 = np.empty(6)
    W = np.empty((nj, dmax, 6))
    IB = np.empty((nj, 10))
    IC = np.empty((nj, 10))
    L = np.empty((dmax, dmax))
    E = np.empty((dmax, dmax))
    lam = np.empty(dmax)
    g = np.empty(dmax)
    Ni = np.empty((nv, dmax))
    Yq = np.empty((nU if nU > dmax else dmax, nv))  # noqa: FURB136 (no min/max)
    Eu = np.zeros((nU, m))  # the right-hand sides of T's columns: [0; e_c]
    for c in range(nU):
        Eu[c, nK + c] = 1.0
    Bf = B.reshape(nv * m)
    Bnf = Bn.reshape(nv * m)  # (both (m, nv): row r, velocity coordinate k at r nv + k)
    ident = np.arange(m if m > nv else nv)  # noqa: FURB136
    cpos = np.empty(nv, dtype=np.int64)  # the position of each velocity coordinate in colp
    for c in range(nv):
        cpos[colp[c]] = c
    rpos = np.empty(m, dtype=np.int64)  # the position of each row in srow
    for c in range(m):
        rpos[srow[c]] = c
    one = m // m  # (a run-time 1: a literal would specialise _matrix)
    ALc = AL  # the last LU (the chord's matrix): the carried one, then the block's
    rowpc = rowp
    # run-time flags (a literal would specialise _matrix twice)
    newton_rows = nK >= 0
    world_rows = nK < 0
    square = m == nv and AL.shape[0] == m
    out[0] = OK
    for i in range(start, stop):
        has_prev = state[1] > 0.0
        dt = t[i] - state[0]
        if has_prev and finfo[0] == 1:
            # no idle modes: the closed configuration at u does not depend on where the
            # solve starts, and the second-order prediction q ⊕ (v + v̇ dt / 2) dt is
            # mostly closed already
            for k in range(nv):
                x[k] = state_v[k] + 0.5 * dt * state_vd[k]
            _integrate(ji, state_q, x, dt, qn, M3, pa)
        elif has_prev:  # kinematics' first-order prediction (the idle modes follow it)
            _integrate(ji, state_q, state_v, dt, qn, M3, pa)
        else:
            for k in range(nq):
                qn[k] = state_q[k]
        # the closure solve (kinematics.solve_positions)
        status = NEWTON
        chord = finfo[0] == 1  # (with idle modes, chord steps would move them: exact Newton)
        prev_err = np.inf
        for it in range(50):
            _forward(ji, jf, qn, oR, op, frj, frp, fR, fp, M3, R2)
            _errors(cl, clf, fR, fp, co, tk, qn, u[i], e, M3, R2)
            err = 0.0
            for k in range(m):
                if not abs(e[k]) <= err:
                    err = abs(e[k])
            if not err < np.inf:
                break
            if err < CLOSE_TOL:
                status = OK
                _screws(dsl, dofj, oR, op, S)
                break
            if chord and it < 8 and err < 0.25 * prev_err:
                _world_residual(cl, clf, fR, e, ew)
                _lu_solve(ALc, rowpc, colp, segs, ew, y, x)
            else:
                chord = False
                _screws(dsl, dofj, oR, op, S)
                _matrix(newton_rows, cl, clf, frj, fR, fp, anc, dofj, cdof, S, co, tk, Bnf,
                        nv, one, ident, ident, hn)
                _qr(Bn, nK, permn, taun, nrm, nrm0, info)
                _solve(Bn, permn, taun, info[0] + info[1], e, y, x)
            prev_err = err
            scale = 0.0
            for k in range(nv):
                if abs(x[k]) > scale:  # noqa: PLR1730
                    scale = abs(x[k])
            _integrate(ji, qn, x, -0.5 / scale if scale > 0.5 else -1.0, qn, M3, pa)
        if status == OK and has_prev:
            jump = _step_bound(ji, state_q, qn)
            if not jump <= MAX_JUMP * (1.0 - 1e-9):
                status = JUMP
        d = 0
        ib = i - base
        if status == OK:  # the shaping at q (kinematics.shaping): K and U, world axes
            finfo[0] = 0
            if square:  # [K; U] square: its LU (in the block's arrays), if well conditioned
                ALc = LB[ib]
                rowpc = RB[ib]
                _matrix(world_rows, cl, clf, frj, fR, fp, anc, dofj, cdof, S, co, tk,
                        ALc.reshape(m * m), m, one, cpos, rpos, hn)
                if _lu(ALc, rowpc, segs, perm, srow, last) > LU_RATIO:
                    finfo[0] = 1
                    finfo[1] = nv
            if finfo[0] == 0:
                _matrix(world_rows, cl, clf, frj, fR, fp, anc, dofj, cdof, S, co, tk, Bf, nv,
                        one, ident, ident, hn)
                _qr(B, nK, perm, tau, nrm, nrm0, info)
                finfo[1] = info[0] + info[1]
                d = nv - finfo[1]
                if info[2] or info[1] < nU or d > dmax:
                    status = RANK
                else:
                    finfo[0] = 2
        if status != OK:
            out[0] = status
            _keep_lu(ALc, rowpc, AL, rowp)
            return i
        rank = finfo[1]
        KB[ib] = finfo[0]
        for k in range(m):
            b[k] = 0.0
        if finfo[0] == 1:  # v = the solution of [K; U] v = [0; u̇]; T left to efforts
            for c in range(nU):
                b[nK + c] = ud[i, c]
            _lu_solve(ALc, rowpc, colp, segs, b, y, v)
            for c in range(nU):
                b[nK + c] = 0.0
        else:  # T = the least-norm solutions of [K; U] x = [0; e_c], v = T u̇
            _solve_rows(B, perm, tau, rank, Eu, Yq, y, nU)
            for k in range(nv):
                s = 0.0
                for c in range(nU):
                    TB[ib, k, c] = Yq[c, k]
                    s += Yq[c, k] * ud[i, c]
                v[k] = s
            for c in range(d):  # the idle modes: ker [K; U], Q's last columns
                for k in range(nv):
                    Yq[c, k] = 1.0 if k == rank + c else 0.0
            _apply_q_rows(B, tau, rank, Yq, d)
            for k in range(nv):
                for c in range(d):
                    Ni[k, c] = Yq[c, k]
                    NB[ib, k, c] = Yq[c, k]
        if has_prev and d > 0:  # the idle modes' rates carried from the previous sample
            for k in range(nv):
                vd[k] = state_v[k] + state_vd[k] * dt
            _idle_part(Ni, d, vd, g, x)
            for k in range(nv):
                v[k] += x[k]
        # v̇ (kinematics.closure_accelerations)
        _motion(ji, S, v, zero, Vb, Ab)
        _drift_rhs(cl, frj, fp, tk, Vb, Ab, udd[i], hn, b, pa, pb)
        if finfo[0] == 1:
            _lu_solve(ALc, rowpc, colp, segs, b, y, vd0)
        else:
            _solve(B, perm, tau, rank, b, y, vd0)
        if d > 0:
            _idle_part(Ni, d, vd0, g, x)
            for k in range(nv):
                vd0[k] -= x[k]
            _motion(ji, S, v, vd0, Vb, Ab)
            status = _idle_dynamics(ji, jin, dofj, oR, op, S, grav, arm, damp, v, vd0, Ni,
                                    d, Vb, Ab, W, IB, IC, L, E, lam, g, x6, f6, h6, M3, vd)
        else:
            for k in range(nv):
                vd[k] = vd0[k]
        for k in range(nv):
            if not (abs(v[k]) < np.inf and abs(vd[k]) < np.inf):
                status = FINITE
        if status != OK:
            out[0] = status
            _keep_lu(ALc, rowpc, AL, rowp)
            return i
        nid[ib] = d
        for k in range(nq):
            Q[i, k] = qn[k]
            state_q[k] = qn[k]
        for k in range(nv):
            V[i, k] = v[k]
            VD[ib, k] = vd[k]
            state_v[k] = v[k]
            state_vd[k] = vd[k]
        state[0] = t[i]
        state[1] = 1.0
    _keep_lu(ALc, rowpc, AL, rowp)
    return stop


@_inner
def _efforts(TB, NB, LB, RB, KB, colp, segs, srow, last, nid, tau, VD, V, arm, damp, act_v,
             gear, winv, skip, phi, idle, flag, start, stop, base):
    """The actuator efforts of samples [start, stop) (rows i - base of the block arrays,
    rows i of V and phi): τ += armature v̇ + damping v, then φ from Tᵀ S φ = Tᵀ τ (one
    actuator per degree of freedom: the solution; more: the least-norm weighted by
    1/winv, as dynamics.actuator_efforts), and the force left on the idle modes,
    Niᵀ (τ - S φ). flag[i - base]: 0, or 1 when the actuators' rank is ambiguous or short
    or φ is not finite (the reference then decides). Samples with skip[i - base] set
    (computed by the reference) are left alone. For a sample factorized by LU (KB 1),
    T (the solutions of [K; U] x = [0; e_c]) from its factors LB, RB first."""
    nv, nU, na = TB.shape[1], TB.shape[2], act_v.shape[0]
    At = np.empty((nU, na))  # A = Tᵀ S
    G = np.empty((nU, nU))
    perm = np.empty(nU, dtype=np.int64)
    tq = np.empty(nU)
    nrm = np.empty(nU)
    nrm0 = np.empty(nU)
    info = np.empty(3, dtype=np.int64)
    y = np.empty(nU)
    rhs = np.empty(nU)
    z = np.empty(nU)
    x = np.empty(na)
    res = np.empty(nv)
    m = LB.shape[1]
    Yt = np.empty((nU, m))
    nK = m - nU
    none = na - na  # no closure rows (a run-time 0: one specialisation of _qr)
    rowp = np.empty(nU, dtype=np.int64)
    ident = np.arange(nU)
    glast = np.zeros(nU, dtype=np.int64) + (nU - 1)  # dense: every row, and
    gsegs = np.zeros((nU, 3), dtype=np.int64)  # one interval [k + 1, nU) per step
    for k in range(nU):
        gsegs[k, 0], gsegs[k, 1], gsegs[k, 2] = 1, k + 1, nU
    for i in range(start, stop):
        ib = i - base
        flag[ib] = 0
        if skip[ib]:
            continue
        if KB[ib] == 1:
            _lu_columns(LB[ib], RB[ib], colp, segs, nK, Yt, TB[ib])
        for k in range(nv):
            tau[ib, k] += arm[k] * VD[ib, k] + damp[k] * V[i, k]
        for c in range(nU):
            s = 0.0
            for k in range(nv):
                s += TB[ib, k, c] * tau[ib, k]
            rhs[c] = s
        for c in range(nU):
            for a in range(na):
                At[c, a] = gear[a] * TB[ib, act_v[a], c]
        _qr(At, none, perm, tq, nrm, nrm0, info)
        if info[2] or info[1] < nU:
            flag[ib] = 1
            continue
        if na == nU:
            _solve(At, perm, tq, nU, rhs, y, x)
        else:  # the least-norm weighted efforts: (A W⁻¹ Aᵀ) z = b, φ = W⁻¹ Aᵀ z
            for c in range(nU):
                for a in range(na):
                    At[c, a] = gear[a] * TB[ib, act_v[a], c]
            for c in range(nU):
                for c2 in range(nU):
                    s = 0.0
                    for a in range(na):
                        s += At[c, a] * winv[a] * At[c2, a]
                    G[c, c2] = s
            # (np.linalg.solve in the reference)
            if not _lu(G, rowp, gsegs, perm, ident, glast) > 0.0:
                flag[ib] = 1
                continue
            _lu_solve(G, rowp, ident, gsegs, rhs, y, z)
            for a in range(na):
                s = 0.0
                for c in range(nU):
                    s += At[c, a] * z[c]
                x[a] = winv[a] * s
        for k in range(nv):
            res[k] = tau[ib, k]
        for a in range(na):
            phi[i, a] = x[a]
            res[act_v[a]] -= gear[a] * x[a]
            if not abs(x[a]) < np.inf:
                flag[ib] = 1
        for c in range(nid[ib]):
            s = 0.0
            for k in range(nv):
                s += NB[ib, k, c] * res[k]
            idle[ib, c] = s


# --- the entry points: their arrays packed --------------------------------------------

# Every array the entry points take is a view of one of six flat buffers: the model's
# floats and ints (MF, MI), the run's (RF, RI: inputs, state, factorization, outputs),
# the block's (BF, BI: work arrays); P has each one's place (offset, then its shape
# padded with ones), rows in this order (loopdyn.mechanism.packing.SLOTS, the Python
# side's copy, which a test holds equal):
SLOTS = ("jf", "dsl", "jin", "frp", "clf", "grav", "arm", "damp", "gear",
         "ji", "anc", "dofj", "colp", "segs", "srow", "last", "cdof", "frj", "cl", "co", "tk",
         "act_v",
         "t", "u", "ud", "udd", "state_q", "state_v", "state_vd", "state", "B", "ftau", "AL",
         "Q", "V", "winv", "phi",
         "perm", "rowp", "finfo",
         "VD", "TB", "NB", "LB", "tau", "idle",
         "RB", "KB", "nid", "out", "skip", "flag")
(_JF, _DSL, _JIN, _FRP, _CLF, _GRAV, _ARM, _DAMP, _GEAR,
 _JI, _ANC, _DOFJ, _COLP, _SEGS, _SROW, _LAST, _CDOF, _FRJ, _CL, _CO, _TK, _ACT_V,
 _T, _U, _UD, _UDD, _SQ, _SV, _SVD, _ST, _B, _FTAU, _AL, _Q, _V, _WINV, _PHI,
 _PERM, _ROWP, _FINFO,
 _VD, _TB, _NB, _LB, _TAU, _IDLE,
 _RB, _KB, _NID, _OUT, _SKIP, _FLAG) = range(52)


@_inner
def _a1(b, P, k):
    o = P[k, 0]
    return b[o:o + P[k, 1]]


@_inner
def _a2(b, P, k):
    o = P[k, 0]
    return b[o:o + P[k, 1] * P[k, 2]].reshape((P[k, 1], P[k, 2]))


@_inner
def _a3(b, P, k):
    o = P[k, 0]
    return b[o:o + P[k, 1] * P[k, 2] * P[k, 3]].reshape((P[k, 1], P[k, 2], P[k, 3]))


@jit
def chain(MF, MI, RF, RI, BF, BI, P, start, stop, base):
    """The sequential part of the inverse dynamics for samples [start, stop)
    (:func:`_chain`, its arrays unpacked from the buffers). Returns the first sample
    not done, its status code in the block's ``out[0]``."""
    return _chain(_a2(MI, P, _JI), _a2(MF, P, _JF), _a2(MF, P, _DSL), _a2(MF, P, _JIN),
                  _a2(MI, P, _ANC), _a1(MI, P, _DOFJ), _a1(MI, P, _COLP), _a2(MI, P, _SEGS),
                  _a1(MI, P, _SROW), _a1(MI, P, _LAST), _a2(MI, P, _CDOF), _a1(MI, P, _FRJ),
                  _a2(MF, P, _FRP), _a2(MI, P, _CL), _a2(MF, P, _CLF), _a2(MI, P, _CO),
                  _a1(MI, P, _TK), _a1(MF, P, _GRAV), _a1(MF, P, _ARM), _a1(MF, P, _DAMP),
                  _a1(RF, P, _T), _a2(RF, P, _U), _a2(RF, P, _UD), _a2(RF, P, _UDD),
                  _a1(RF, P, _SQ), _a1(RF, P, _SV), _a1(RF, P, _SVD), _a1(RF, P, _ST),
                  _a2(RF, P, _B), _a1(RI, P, _PERM), _a1(RF, P, _FTAU), _a2(RF, P, _AL),
                  _a1(RI, P, _ROWP), _a1(RI, P, _FINFO), _a2(RF, P, _Q), _a2(RF, P, _V),
                  _a2(BF, P, _VD), _a3(BF, P, _TB), _a3(BF, P, _NB), _a3(BF, P, _LB),
                  _a2(BI, P, _RB), _a1(BI, P, _KB), _a1(BI, P, _NID), _a1(BI, P, _OUT),
                  start, stop, base)


@jit
def efforts(MF, MI, RF, RI, BF, BI, P, start, stop, base):
    """The actuator efforts of samples [start, stop) (:func:`_efforts`, its arrays
    unpacked from the buffers; τ the block's)."""
    _efforts(_a3(BF, P, _TB), _a3(BF, P, _NB), _a3(BF, P, _LB), _a2(BI, P, _RB),
             _a1(BI, P, _KB), _a1(MI, P, _COLP), _a2(MI, P, _SEGS), _a1(MI, P, _SROW),
             _a1(MI, P, _LAST), _a1(BI, P, _NID), _a2(BF, P, _TAU), _a2(BF, P, _VD),
             _a2(RF, P, _V), _a1(MF, P, _ARM), _a1(MF, P, _DAMP), _a1(MI, P, _ACT_V),
             _a1(MF, P, _GEAR), _a1(RF, P, _WINV), _a1(BI, P, _SKIP), _a2(RF, P, _PHI),
             _a2(BF, P, _IDLE), _a1(BI, P, _FLAG), start, stop, base)


@_inner
def _det(A, n, W):
    """det A[:n, :n] by Gaussian elimination with partial pivoting (W: n × n work)."""
    for a in range(n):
        for b in range(n):
            W[a, b] = A[a, b]
    det = 1.0
    for c in range(n):
        p = c
        for r in range(c + 1, n):
            if abs(W[r, c]) > abs(W[p, c]):
                p = r
        if W[p, c] == 0.0:
            return 0.0
        if p != c:
            det = -det
            for k in range(n):
                W[c, k], W[p, k] = W[p, k], W[c, k]
        det *= W[c, c]
        for r in range(c + 1, n):
            f = W[r, c] / W[c, c]
            for k in range(c, n):
                W[r, k] -= f * W[c, k]
    return det


@_inner
def _gram_extremes(Th, rows, m, nU, G, lam):
    """(λmin, λmax) of G = T̂[rows[:m]]ᵀ T̂[rows[:m]]: the squares of T̂[rows]'s extreme
    singular values (nU ≥ 1)."""
    for a in range(nU):
        for b in range(a, nU):
            s = 0.0
            for k in range(m):
                s += Th[rows[k], a] * Th[rows[k], b]
            G[a, b] = s
            G[b, a] = s
    _jacobi(G, nU, G, lam, False)  # (the eigenvalues only)
    lo, hi = lam[0], lam[0]
    for a in range(1, nU):
        lo = min(lo, lam[a])
        hi = max(hi, lam[a])
    return lo, hi


@jit
def modes(TB, last, dv, du, act, start, stop, cond, same):
    """The conditioning rule's per-sample figures (loopdyn.mechanism.conditioning, whose
    reference this is the compiled form of) for rows [start, stop) of TB (T per sample):
    ``cond[r]`` κ = σ_max(T̂) (T̂ = D_v T D_u) over, when ``act`` is not empty (task
    coordinates), σ_min(T̂_a) (its actuated rows), from their Gram matrices' extreme
    eigenvalues (Jacobi); ``same[r]`` 1 when sample r is in the mode of the
    one before (det(T̂_{r-1}ᵀ T̂_r) > 0 and, with as many actuators as coordinates,
    det T̂_a of the same sign), row ``start`` compared with ``last`` (T̂ of the sample
    before, scaled; not compared, same = 1, when its first entry is NaN); ``last``
    becomes T̂ of row stop - 1."""
    nv, nU, na = TB.shape[1], TB.shape[2], act.shape[0]
    Th = np.empty((nv, nU))
    prev = np.empty((nv, nU))
    G = np.empty((nU, nU))
    lam = np.empty(nU)
    W = np.empty((nU, nU))
    Ta = np.empty((nU, nU))
    every = np.arange(nv)
    has_prev = not np.isnan(last[0, 0]) if nv and nU else False
    for k in range(nv):
        for c in range(nU):
            prev[k, c] = last[k, c]
    square = na == nU
    d_prev = 0.0
    if has_prev and na and square:
        for a in range(na):
            for c in range(nU):
                Ta[a, c] = prev[act[a], c]
        d_prev = _det(Ta, nU, W)
    for r in range(start, stop):
        for k in range(nv):
            for c in range(nU):
                Th[k, c] = TB[r, k, c] * dv[k] * du[c]
        if nU == 0:
            cond[r] = 1.0
            same[r] = 1
            continue
        hi = _gram_extremes(Th, every, nv, nU, G, lam)[1]
        kappa = np.sqrt(hi) if hi > 0.0 else np.inf
        det_a = 0.0
        if na:
            lo_a = _gram_extremes(Th, act, na, nU, G, lam)[0]
            kappa = np.sqrt(hi / lo_a) if lo_a > 0.0 else np.inf
            if square:
                for a in range(na):
                    for c in range(nU):
                        Ta[a, c] = Th[act[a], c]
                det_a = _det(Ta, nU, W)
        cond[r] = kappa
        ok = 1
        if has_prev:
            for a in range(nU):
                for b in range(nU):
                    s = 0.0
                    for k in range(nv):
                        s += prev[k, a] * Th[k, b]
                    G[a, b] = s
            if not _det(G, nU, W) > 0.0:
                ok = 0
            if na and square and not det_a * d_prev > 0.0:
                ok = 0
        same[r] = ok
        for k in range(nv):
            for c in range(nU):
                prev[k, c] = Th[k, c]
        d_prev = det_a
        has_prev = True
    for k in range(nv):
        for c in range(nU):
            last[k, c] = prev[k, c]
