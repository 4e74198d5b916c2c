"""Compiled mechanism kernels (:mod:`loopdyn.mechanism.tree_kernels`): the
factorizations of [K; U] (Householder QR with column pivoting, the static-order LU)
and the small symmetric ones (Cholesky, Jacobi)."""

from __future__ import annotations

import numpy as np

from .tree_base import BAND_HI, BAND_LO, RANK_TOL, _inner, _inner_fm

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
