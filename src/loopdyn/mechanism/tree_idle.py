"""Compiled mechanism kernels (:mod:`loopdyn.mechanism.tree_kernels`): the idle
modes' own dynamics."""

from __future__ import annotations

from .tree_base import MASS, MASS_BAND, MASSLESS, OK, _inner
from .tree_linalg import _cholesky, _jacobi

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
