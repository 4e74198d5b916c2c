"""Compiled Stewart kernels (:mod:`loopdyn.dynamics.kernels`): the numba decorators,
the work arrays and the small dense algebra."""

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
    pivoting, W a (6, 12) scratch. Returns the sign of det A (+1 or -1: the pivots'
    signs and the row swaps'), or 0 (``out`` undefined) if a pivot is zero or not
    finite."""
    n = 6
    sign = 1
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
            return 0
        if piv != col:
            sign = -sign
            for j in range(2 * n):
                tmp = W[col, j]
                W[col, j] = W[piv, j]
                W[piv, j] = tmp
        if W[col, col] < 0.0:
            sign = -sign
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
                return 0
    return sign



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


# --- packed arguments -------------------------------------------------------------------

# The entry points that take many arrays take them as views of flat buffers (the
# robot's G, a run's or a state's X), with P, each one's place (offset, then its shape
# padded with ones): P's rows are G's (these, as compiled.LegArrays packs them: a test
# holds the two lists equal), then the other buffer's (each entry point's own list).
ROBOT_SLOTS = ("XR", "Xp", "axis", "tipR", "tipp", "scale_legs", "scale_task", "scale_act",
               "com", "end_R", "end_p")
(G_XR, G_XP, G_AXIS, G_TIPR, G_TIPP, G_SCALE_LEGS, G_SCALE_TASK, G_SCALE_ACT, G_COM, G_END_R,
 G_END_P) = range(11)
N_ROBOT = len(ROBOT_SLOTS)  # the other buffer's rows of P follow G's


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


@_inner
def _a4(b, P, k):
    o = P[k, 0]
    return b[o:o + P[k, 1] * P[k, 2] * P[k, 3] * P[k, 4]].reshape(
        (P[k, 1], P[k, 2], P[k, 3], P[k, 4]))
