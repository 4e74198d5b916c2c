"""Compiled mechanism kernels (:mod:`loopdyn.mechanism.tree_kernels`): rotations,
configurations and the tree's forward kinematics and screws."""

from __future__ import annotations

import numpy as np

from .tree_base import EPS, FREE, PRISM, REV, REV_UNB, SPHERE, TRANS, TS_PREC, _inner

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
