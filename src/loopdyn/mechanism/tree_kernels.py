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

This module holds the entry points (``chain``, ``efforts``, ``modes``); their helpers
are in the modules beside it, which import NumPy, numba and one another only:
``tree_base`` (the decorators, the constants), ``tree_config`` (rotations,
configurations, forward kinematics), ``tree_closures`` (residuals, the Newton and
constraint matrices, motion, drift), ``tree_linalg`` (the factorizations),
``tree_idle`` (the idle modes' dynamics) and ``tree_chain`` (the chain and the
efforts). numba's cache keeps an entry point's machine code, helpers included, while
this file is unchanged: :func:`loopdyn.dynamics.aot.fresh_jit_cache` drops it when any
of the unit's files changed.

Speed: inner loops run over row views from index 0 (an index that might be negative
makes numba check its sign, and the loop is not vectorized); the reductions of the
``_inner_fm`` helpers may be reassociated (vectorized), NaN and inf still propagate.
"""

from __future__ import annotations

import numpy as np

from loopdyn.dynamics import aot as _aot  # (light: the standard library only)

from .tree_base import _inner, jit
from .tree_chain import _chain, _efforts
from .tree_linalg import _jacobi

_aot.fresh_jit_cache(_aot.MECHANISM)  # before any kernel of the unit loads its cache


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
         "Q", "V", "winv", "phi", "guess",
         "perm", "rowp", "finfo", "guess_at",
         "VD", "TB", "NB", "LB", "tau", "idle",
         "RB", "KB", "nid", "out", "skip", "flag")
(_JF, _DSL, _JIN, _FRP, _CLF, _GRAV, _ARM, _DAMP, _GEAR,
 _JI, _ANC, _DOFJ, _COLP, _SEGS, _SROW, _LAST, _CDOF, _FRJ, _CL, _CO, _TK, _ACT_V,
 _T, _U, _UD, _UDD, _SQ, _SV, _SVD, _ST, _B, _FTAU, _AL, _Q, _V, _WINV, _PHI, _GUESS,
 _PERM, _ROWP, _FINFO, _GUESS_AT,
 _VD, _TB, _NB, _LB, _TAU, _IDLE,
 _RB, _KB, _NID, _OUT, _SKIP, _FLAG) = range(54)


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
                  _a2(BI, P, _RB), _a1(BI, P, _KB), _a1(BI, P, _NID), _a2(RF, P, _GUESS),
                  _a1(RI, P, _GUESS_AT), _a1(BI, P, _OUT), start, stop, base)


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
