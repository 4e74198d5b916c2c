"""Compiled mechanism kernels (:mod:`loopdyn.mechanism.tree_kernels`): the chain (the
sequential closure solve, T, v, v̇ and the idle modes, sample after sample) and the
actuator efforts, their arrays unpacked."""

from __future__ import annotations

import numpy as np

from .tree_base import CLOSE_TOL, FINITE, JUMP, LU_RATIO, MAX_JUMP, NEWTON, OK, RANK, _inner
from .tree_closures import _drift_rhs, _errors, _matrix, _motion, _world_residual
from .tree_config import _forward, _integrate, _screws, _step_bound
from .tree_idle import _idle_dynamics, _idle_part, _keep_lu
from .tree_linalg import _apply_q_rows, _lu, _lu_columns, _lu_solve, _qr, _solve, _solve_rows

# --- the chain and the efforts ---------------------------------------------------------


@_inner
def _chain(ji, jf, dsl, jin, anc, dofj, colp, segs, srow, last, cdof, frj, frp, cl, clf, co,
           tk, grav, arm, damp, t, u, ud, udd, state_q, state_v, state_vd, state, B, perm,
           tau, AL, rowp, finfo, Q, V, VD, TB, NB, LB, RB, KB, nid, guess, gq, out, start,
           stop, base):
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

    Where the run knows some of the tree's coordinates in closed form (the Stewart legs
    and their platform, :mod:`loopdyn.mechanism.closed_legs`), ``guess[i, g]`` is sample
    i's value of coordinate ``gq[g]`` (NaN: not known there): the solve starts from it in
    place of the prediction, and so checks it.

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
        for kg in range(gq.shape[0]):  # the coordinates known in closed form
            if guess[i, kg] == guess[i, kg]:
                qn[gq[kg]] = guess[i, kg]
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
