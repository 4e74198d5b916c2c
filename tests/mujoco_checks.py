"""MuJoCo's side of the MJCF checks, shared by the tests that load MJCF models:
compile a file, map Pinocchio's state to MuJoCo's, and solve MuJoCo's own rigid
equations M q̈ + c − f_passive = momentᵀ u + J_eqᵀ λ by least squares."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin


def compile_mjcf(path: Path):
    m = mujoco.MjModel.from_xml_path(str(path))
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    return m


def mj_state(m, q: np.ndarray, v: np.ndarray, vdot: np.ndarray):
    """MuJoCo's qpos, qvel, qacc of Pinocchio's q, v, v̇: the same slots, quaternions
    (x, y, z, w) → (w, x, y, z); a free joint's linear velocity from body to world axes
    (and its derivative, R (a + ω × v))."""
    qpos, qvel, qacc = np.array(q, dtype=float), np.array(v, dtype=float), np.array(vdot)
    for j in range(m.njnt):
        a, dof, t = int(m.jnt_qposadr[j]), int(m.jnt_dofadr[j]), int(m.jnt_type[j])
        k = a + 3 if t == mujoco.mjtJoint.mjJNT_FREE else a
        if t in (mujoco.mjtJoint.mjJNT_FREE, mujoco.mjtJoint.mjJNT_BALL):
            qpos[k], qpos[k + 1:k + 4] = q[k + 3], q[k:k + 3]
        if t == mujoco.mjtJoint.mjJNT_FREE:
            x, y, z, w = q[k:k + 4]
            R = pin.Quaternion(w, x, y, z).matrix()
            lin, ang = v[dof:dof + 3], v[dof + 3:dof + 6]
            qvel[dof:dof + 3] = R @ lin
            qacc[dof:dof + 3] = R @ (vdot[dof:dof + 3] + np.cross(ang, lin))
    return qpos, qvel, qacc


def velocity_map(m, q: np.ndarray) -> np.ndarray:
    """P with qvel = P v (identity but on free joints' linear velocities)."""
    P = np.eye(m.nv)
    for j in range(m.njnt):
        if int(m.jnt_type[j]) == mujoco.mjtJoint.mjJNT_FREE:
            k, dof = int(m.jnt_qposadr[j]) + 3, int(m.jnt_dofadr[j])
            P[dof:dof + 3, dof:dof + 3] = pin.Quaternion(q[k + 3], *q[k:k + 3]).matrix()
    return P


def equality_rows(m, d) -> np.ndarray:
    """The equality constraints' Jacobian from MuJoCo's point Jacobians: for each active
    connect the difference of the anchors' translational Jacobians, for a weld also of
    the bodies' rotational ones."""
    rows = []
    for e in range(m.neq):
        if not m.eq_active0[e]:
            continue
        data = m.eq_data[e]
        jac = []
        for side, obj in enumerate((m.eq_obj1id[e], m.eq_obj2id[e])):
            if m.eq_objtype[e] == mujoco.mjtObj.mjOBJ_SITE:
                body, point = m.site_bodyid[obj], d.site_xpos[obj].copy()
            else:
                body = obj
                if m.eq_type[e] == mujoco.mjtEq.mjEQ_CONNECT:
                    local = data[3 * side:3 * side + 3]
                else:  # weld: body1's anchor is data[3:6], body2's data[0:3]
                    local = data[3 * (1 - side):3 * (1 - side) + 3]
                point = d.xpos[body] + d.xmat[body].reshape(3, 3) @ local
            jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
            mujoco.mj_jac(m, d, jp, jr, point, int(body))
            jac.append((jp, jr))
        (p1, r1), (p2, r2) = jac
        rows.append(p1 - p2)
        if m.eq_type[e] == mujoco.mjtEq.mjEQ_WELD:
            rows.append(r1 - r2)
    return np.vstack(rows)


def mujoco_efforts(m, qpos, qvel, qacc, extra: np.ndarray | None = None):
    """(u, the other unknowns, the relative residual, MuJoCo's equality residual) of
    the least-squares solve of M q̈ + c − f_passive = momentᵀ u + J_eqᵀ λ (+ extra f)."""
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = qpos, qvel
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    moment = np.zeros((m.nu, m.nv))
    mujoco.mju_sparse2dense(moment, d.actuator_moment, d.moment_rownnz, d.moment_rowadr,
                            d.moment_colind)
    J = equality_rows(m, d)
    lhs = M @ qacc + d.qfrc_bias - d.qfrc_passive
    cols = [moment.T, J.T] + ([extra] if extra is not None else [])
    A_ = np.hstack(cols)
    x = np.linalg.lstsq(A_, lhs, rcond=None)[0]
    resid = np.abs(A_ @ x - lhs).max() / max(np.abs(lhs).max(), 1e-300)
    eq = d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
    return x[:m.nu], x[m.nu:], resid, np.abs(d.efc_pos[eq]).max()


# --- 1. a planar four-bar ---------------------------------------------------------------------
