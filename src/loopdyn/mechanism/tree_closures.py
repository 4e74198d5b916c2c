"""Compiled mechanism kernels (:mod:`loopdyn.mechanism.tree_kernels`): the closures'
residuals, the Newton and constraint matrices, the bodies' motion and the drift."""

from __future__ import annotations

import numpy as np

from .tree_base import HINGE, POINT, WELD, _inner
from .tree_config import _log3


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
