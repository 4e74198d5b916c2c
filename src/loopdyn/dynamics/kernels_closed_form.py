"""Compiled Stewart kernels (:mod:`loopdyn.dynamics.kernels`): the closed-form leg
inverse kinematics (see :mod:`loopdyn.kinematics.closed_form`)."""

from __future__ import annotations

import numpy as np

from .kernels_base import _a1, _a2, _inner, _mm_into, _mtm_into, _mv_into, jit

# a leg's buffer L, its rows of P: parameters, crank-to-universal rotation, branch, q_home,
# base rotation (transposed) and position, the last joint's frame in the platform's
LEG_SLOTS = ("params", "Ru", "branch", "q_home", "R0T", "A", "ER", "Ep")
L_PARAMS, L_RU, L_BRANCH, L_Q_HOME, L_R0T, L_A, L_ER, L_EP = range(8)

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
# :func:`loopdyn.dynamics.compiled.closed_form_leg` after the code.


@jit
def closed_form_ups(L, P, R, p, out, ok, start, stop):
    """:func:`_closed_form_ups`, the leg's arrays unpacked from its buffer L
    (:data:`LEG_SLOTS`)."""
    _closed_form_ups(_a1(L, P, L_PARAMS), _a2(L, P, L_RU), _a1(L, P, L_BRANCH)[0],
                     _a1(L, P, L_Q_HOME), _a2(L, P, L_R0T), _a1(L, P, L_A),
                     _a2(L, P, L_ER), _a1(L, P, L_EP), R, p, out, ok, start, stop)


@_inner
def _closed_form_ups(params, Ru, branch, q_home, R0T, A, ER, Ep, R, p, out, ok, start,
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
def closed_form_rus(L, P, R, p, out, ok, start, stop):
    """:func:`_closed_form_rus`, the leg's arrays unpacked from its buffer L
    (:data:`LEG_SLOTS`)."""
    _closed_form_rus(_a1(L, P, L_PARAMS), _a2(L, P, L_RU), _a1(L, P, L_BRANCH)[0],
                     _a1(L, P, L_Q_HOME), _a2(L, P, L_R0T), _a1(L, P, L_A),
                     _a2(L, P, L_ER), _a1(L, P, L_EP), R, p, out, ok, start, stop)


@_inner
def _closed_form_rus(params, Ru, branch, q_home, R0T, A, ER, Ep, R, p, out, ok, start,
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
def closed_form_sru(L, P, R, p, out, ok, start, stop):
    """:func:`_closed_form_sru`, the leg's arrays unpacked from its buffer L
    (:data:`LEG_SLOTS`)."""
    _closed_form_sru(_a1(L, P, L_PARAMS), _a2(L, P, L_RU), _a1(L, P, L_BRANCH)[0],
                     _a1(L, P, L_Q_HOME), _a2(L, P, L_R0T), _a1(L, P, L_A),
                     _a2(L, P, L_ER), _a1(L, P, L_EP), R, p, out, ok, start, stop)


@_inner
def _closed_form_sru(params, Ru, branch, q_home, R0T, A, ER, Ep, R, p, out, ok, start,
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
