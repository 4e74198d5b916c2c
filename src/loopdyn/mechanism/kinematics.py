"""Kinematics of a mechanism (Angeles Sect. 12.2, Eqs. 12.1-12.8, any tree and closures).

Velocities are the tree's generalized velocities v (Pinocchio's). The closures give
K v = 0 (K: the closure rows, frames' velocities in world axes) and, differentiated,
K v̇ + k̇ = 0 with the drift k̇ = K̇ v. The independent coordinates u are the actuated
joints' values, or the task frame's masked pose; their rates are u̇ = U v, and
ü = U v̇ + U̇ v. The twist-shaping map T (nv, n_u) is the basis of ker K on which
U T = 1: v = T u̇ (+ the idle modes, motions neither K nor U fixes). It is built from an
orthonormal basis N of ker K by the SVD (rank-revealing: redundant closures, such as a
planar loop welded in 6-D, work), then T = N (U N)⁺.

Frame velocities are Pinocchio's LOCAL_WORLD_ALIGNED ones: [velocity of the frame
origin; angular velocity], world axes (linear first, as Pinocchio).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import ClosureError
from ..spatial import Array, orthonormal_from_z, rotation_from_rpy, rpy_from_rotation
from .model import Mechanism

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
RANK_TOL = 1e-9  # singular values below this × the largest count as zero
CLOSE_TOL = 1e-12  # [m, rad] closure residual of an assembled configuration


@dataclass
class Scratch:
    """Pinocchio ``Data`` of one mechanism (one per thread)."""

    data: pin.Data

    @classmethod
    def of(cls, mech: Mechanism) -> "Scratch":
        return cls(mech.model.createData())


def _hinge_normals(mech: Mechanism, k: int, R_a: Array) -> Array:
    """(2, 3): two unit vectors normal to hinge k's axis, fixed in frame a (so that they
    turn with it), in world axes."""
    local = orthonormal_from_z(np.asarray(mech.closures[k].axis, dtype=float))[:, :2]
    return (R_a @ local).T


def residual(mech: Mechanism, s: Scratch, q: Array) -> Array:
    """The closure residual at q [m, rad], in each closure's frame b: zero when every
    loop is closed, and unchanged when both frames move together (so that the closure
    solve never turns a joint that carries both). Point: a's origin in b; weld: that
    and the rotation vector of a in b; hinge: the offset and the axes' misalignment
    across two normals of the axis in b."""
    return _relative(mech, s, q, jacobian=False)[0]


def _relative(mech: Mechanism, s: Scratch, q: Array, jacobian: bool = True
              ) -> tuple[Array, Array | None]:
    """(residual, its Jacobian with respect to v): exact for the offsets, and with
    Jlog3 ≈ 1 for the rotations (exact at a closed loop, enough for Newton)."""
    model, data = mech.model, s.data
    if jacobian:
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
    else:
        pin.framesForwardKinematics(model, data, q)
    res, rows = [], []
    for c, (fa, fb) in zip(mech.closures, mech.frame_ids):
        A, B = data.oMf[fa], data.oMf[fb]
        Rb_T = B.rotation.T
        d = A.translation - B.translation
        res.append(Rb_T @ d)
        if jacobian:
            Ja = pin.getFrameJacobian(model, data, fa, LWA)
            Jb = pin.getFrameJacobian(model, data, fb, LWA)
            skew_d = np.array([[0.0, -d[2], d[1]], [d[2], 0.0, -d[0]], [-d[1], d[0], 0.0]])
            rows.append(Rb_T @ (Ja[:3] - Jb[:3] + skew_d @ Jb[3:]))  # d/dt Rbᵀ d
            w_rel = Rb_T @ (Ja[3:] - Jb[3:])
        if c.kind == "weld":
            res.append(pin.log3(Rb_T @ A.rotation))
            if jacobian:
                rows.append(w_rel)
        elif c.kind == "hinge":
            axis = np.asarray(c.axis, dtype=float) / np.linalg.norm(c.axis)
            n = orthonormal_from_z(axis)[:, :2].T  # normals fixed in b
            res.append(n @ np.cross(axis, Rb_T @ A.rotation @ axis))
            if jacobian:
                rows.append(n @ w_rel)
    r = np.concatenate(res) if res else np.zeros(0)
    J = (np.vstack(rows) if rows else np.zeros((0, model.nv))) if jacobian else None
    return r, J


def constraint_jacobian(mech: Mechanism, s: Scratch, q: Array) -> Array:
    """K (rows, nv) at q: K v is the closures' velocity residual (frames placed)."""
    model, data = mech.model, s.data
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    rows = []
    for k, (c, (fa, fb)) in enumerate(zip(mech.closures, mech.frame_ids)):
        D = pin.getFrameJacobian(model, data, fa, LWA) - pin.getFrameJacobian(model, data,
                                                                               fb, LWA)
        if c.kind == "point":
            rows.append(D[:3])
        elif c.kind == "weld":
            rows.append(D)
        else:
            n = _hinge_normals(mech, k, data.oMf[fa].rotation)
            rows += [D[:3], n @ D[3:]]
    return np.vstack(rows) if rows else np.zeros((0, model.nv))


def drift(mech: Mechanism, s: Scratch, q: Array, v: Array) -> Array:
    """k̇ = K̇ v: the closures' acceleration residual at zero v̇ (so K v̇ + k̇ = 0)."""
    model, data = mech.model, s.data
    pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
    pin.updateFramePlacements(model, data)
    out = []
    for k, (c, (fa, fb)) in enumerate(zip(mech.closures, mech.frame_ids)):
        acc = (pin.getFrameClassicalAcceleration(model, data, fa, LWA).vector
               - pin.getFrameClassicalAcceleration(model, data, fb, LWA).vector)
        if c.kind == "point":
            out.append(acc[:3])
        elif c.kind == "weld":
            out.append(acc)
        else:
            n = _hinge_normals(mech, k, data.oMf[fa].rotation)
            w_a = pin.getFrameVelocity(model, data, fa, LWA).angular
            w_b = pin.getFrameVelocity(model, data, fb, LWA).angular
            # d/dt [n_i · (ω_a - ω_b)] with n_i turning with frame a
            out += [acc[:3], n @ acc[3:] + np.cross(w_a, n) @ (w_a - w_b)]
    return np.concatenate(out) if out else np.zeros(0)


# --- independent coordinates ---------------------------------------------------------------
def joint_values(mech: Mechanism, q: Array) -> Array:
    """The actuated joints' values at q (a continuous joint's angle from its cos, sin)."""
    model = mech.model
    out = []
    for j in mech.act_j:
        i, n = model.idx_qs[int(j)], model.nqs[int(j)]
        out.append(q[i] if n == 1 else np.arctan2(q[i + 1], q[i]))
    return np.array(out)


def coordinates(mech: Mechanism, s: Scratch, q: Array) -> Array:
    """u at q: the actuated joints' values (a continuous joint's angle from its cos,
    sin), or the task frame's masked [x y z roll pitch yaw] (frames placed)."""
    if mech.task is None:
        return joint_values(mech, q)
    return task_pose(mech, s, q)[mech.task_rows]


def task_pose(mech: Mechanism, s: Scratch, q: Array) -> Array:
    """The task frame's whole [x y z roll pitch yaw] at q (frames placed), its mask's
    coordinates or not."""
    pin.framesForwardKinematics(mech.model, s.data, q)
    M = s.data.oMf[mech.task_id]
    return np.concatenate([M.translation, rpy_from_rotation(M.rotation)])


def coordinate_error(mech: Mechanism, s: Scratch, q: Array, u: Array) -> Array:
    """u(q) - u in the coordinates' velocity space (for Newton): joint differences, or
    the task frame's position error and rotation vector (world axes) to the target."""
    if mech.task is None:
        return coordinates(mech, s, q) - u
    pin.framesForwardKinematics(mech.model, s.data, q)
    M = s.data.oMf[mech.task_id]
    full = np.zeros(6)
    lin = [i for i in mech.task_rows if i < 3]
    target = dict(zip(mech.task_rows, u))
    for i in lin:
        full[i] = M.translation[i] - target[i]
    if len(mech.task_rows) > len(lin):
        R_t = rotation_from_rpy([target[3], target[4], target[5]])
        full[3:] = pin.log3(M.rotation @ R_t.T)
    return full[mech.task_rows]


def coordinate_map(mech: Mechanism, s: Scratch, q: Array) -> Array:
    """U (n_u, nv): u̇ = U v (joint Jacobians computed at q)."""
    model = mech.model
    if mech.task is None:
        U = np.zeros((len(mech.act_v), model.nv))
        U[np.arange(len(mech.act_v)), mech.act_v] = 1.0
        return U
    pin.computeJointJacobians(model, s.data, q)
    pin.updateFramePlacements(model, s.data)
    return pin.getFrameJacobian(model, s.data, mech.task_id, LWA)[mech.task_rows]


def coordinate_drift(mech: Mechanism, s: Scratch, q: Array, v: Array) -> Array:
    """U̇ v: the coordinates' acceleration at zero v̇ (0 for joint coordinates)."""
    if mech.task is None:
        return np.zeros(len(mech.act_v))
    model = mech.model
    pin.forwardKinematics(model, s.data, q, v, np.zeros(model.nv))
    pin.updateFramePlacements(model, s.data)
    acc = pin.getFrameClassicalAcceleration(model, s.data, mech.task_id, LWA).vector
    return acc[mech.task_rows]


# --- the twist-shaping map ----------------------------------------------------------------------
def null_basis(K: Array, nv: int) -> tuple[Array, int]:
    """(N, rank): an orthonormal basis (nv, nv - rank) of ker K by the SVD."""
    if K.shape[0] == 0:
        return np.eye(nv), 0
    _, sv, Vt = np.linalg.svd(K)
    rank = int(np.sum(sv > RANK_TOL * max(sv[0], 1e-300)))
    return Vt[rank:].T.copy(), rank


@dataclass(frozen=True)
class Shaping:
    """The velocity maps of one configuration.

    ``T`` (nv, n_u): v = T u̇; ``N`` (nv, d): an orthonormal basis of ker K, d the
    mobility by rank; ``idle`` (nv, d_i): the idle modes (motions in ker K that U does
    not see), orthonormal; ``rank_K``; ``UN`` the (n_u, d) map whose rank says whether
    the coordinates determine the motion.
    """

    T: Array
    N: Array
    idle: Array
    rank_K: int
    UN: Array
    rank_UN: int


def shaping(mech: Mechanism, s: Scratch, q: Array) -> Shaping:
    """T, ker K and the idle modes at q (Eqs. 12.5-12.8, rank-revealing).

    Raises:
        LoopdynError: The coordinates are not independent here (more coordinates than
            the mechanism's mobility, or a singular configuration): U N has a rank below
            the number of coordinates.
    """
    K = constraint_jacobian(mech, s, q)
    N, rank = null_basis(K, mech.nv)
    U = coordinate_map(mech, s, q)
    UN = U @ N
    if UN.shape[1] == 0:
        return Shaping(np.zeros((mech.nv, U.shape[0])), N, N, rank, UN, 0)
    W, sv, Zt = np.linalg.svd(UN)
    r = int(np.sum(sv > RANK_TOL * max(sv[0], 1e-300)))
    idle = N @ Zt[r:].T
    # T = N (U N)^+ : the motion of each coordinate with no idle-mode component
    T = N @ (Zt[:r].T / sv[:r]) @ W[:, :r].T
    return Shaping(T, N, idle, rank, UN, r)


def closure_inverse(mech: Mechanism, s: Scratch, q: Array) -> Array:
    """The least-norm inverse of [K; U] at q (singular values below ``RANK_TOL`` of the
    largest dropped, as :func:`closure_accelerations` solves): for several states at one
    configuration (an envelope's pose), factorized once."""
    A = np.vstack([constraint_jacobian(mech, s, q), coordinate_map(mech, s, q)])
    return np.linalg.pinv(A, rcond=RANK_TOL)


def closure_accelerations(mech: Mechanism, s: Scratch, q: Array, v: Array, uddot: Array,
                          shp: Shaping | None = None, inverse: Array | None = None) -> Array:
    """v̇ with K v̇ = -k̇ and U v̇ = ü - U̇ v (the idle modes unaccelerated): v̇ = T ü +
    a particular solution of the drift terms (Eq. 12.8 generalized); the least-norm
    solution, by ``inverse`` (:func:`closure_inverse` at q) when given."""
    shp = shp if shp is not None else shaping(mech, s, q)
    rhs = np.concatenate([-drift(mech, s, q, v), np.asarray(uddot, dtype=float)
                          - coordinate_drift(mech, s, q, v)])
    if inverse is not None:
        vdot = inverse @ rhs
    else:
        A = np.vstack([constraint_jacobian(mech, s, q), coordinate_map(mech, s, q)])
        vdot = np.linalg.lstsq(A, rhs, rcond=RANK_TOL)[0]
    if shp.idle.shape[1]:  # no idle-mode acceleration
        vdot -= shp.idle @ (shp.idle.T @ vdot)
    return vdot


# --- positions -----------------------------------------------------------------------------------
def solve_positions(mech: Mechanism, s: Scratch, q0: Array, u: Array | None, *,
                    tol: float = CLOSE_TOL, max_iter: int = 50) -> tuple[Array, float, int]:
    """Damped Newton from q0 on the closures and (unless ``u`` is None) the
    coordinates: each step the least-norm solution of [K; U] dq = -[r; e] (the SVD:
    redundant rows and idle modes take no step). Returns (q, residual, iterations);
    the caller decides what a failure is."""
    model = mech.model
    q = np.array(q0, dtype=float)
    err_norm = np.inf
    for it in range(max_iter):
        r, J = _relative(mech, s, q)
        parts, rows = [r], [J]
        if u is not None:
            parts.append(coordinate_error(mech, s, q, u))
            rows.append(coordinate_map(mech, s, q))
        e = np.concatenate(parts)
        err_norm = float(np.abs(e).max()) if e.size else 0.0
        if not np.isfinite(err_norm):
            break
        if err_norm < tol:
            return q, err_norm, it
        dq = -np.linalg.lstsq(np.vstack(rows), e, rcond=RANK_TOL)[0]
        step = 1.0
        scale = float(np.abs(dq).max())
        if scale > 0.5:  # damped: no joint moves more than 0.5 rad or m in one step
            step = 0.5 / scale
        q = pin.integrate(model, q, step * dq)
    return q, err_norm, max_iter


def not_closed(mech: Mechanism, s: Scratch, q_guess: Array, u: Array | None) -> str:
    """Why the closure solve did not close the loops at coordinates u, for the line
    that refuses the sample: a solve from ``q_guess`` (the previous sample's
    configuration) that closes when given more steps (it failed from the prediction),
    or out of reach, with what the nearest configuration leaves open (the closure
    furthest off, the coordinate that cannot follow) and the joints it puts at a
    position limit."""
    q, err, _ = solve_positions(mech, s, q_guess, u, max_iter=200)
    if err < CLOSE_TOL:
        return ("the closure solve did not converge from the previous sample's prediction "
                "(it does from further: sample more finely)")
    r = residual(mech, s, q)
    worst, k0, name = -1.0, 0, ""
    for k, c in enumerate(mech.closures):
        part = float(np.abs(r[k0:k0 + c.rows]).max()) if c.rows else 0.0
        if part > worst:
            worst, name = part, f"{c.kind} closure {k + 1} ({c.frame_a}, {c.frame_b})"
        k0 += c.rows
    parts = [f"{name} open by {worst:.2g}"] if mech.closures else []
    blocked = None if u is None else blocked_direction(mech, s, q, q_guess, u)
    if u is not None:
        labels = ([f"'{mech.model.names[int(j)]}'" for j in mech.act_j] if mech.task is None
                  else [f"the task's {'xyzrpy'[i]}" for i in mech.task_rows])
        e = coordinate_error(mech, s, q, u)
        if e.size and np.abs(e).max() > 1e-9:
            k = int(np.argmax(np.abs(e)))
            parts.append(f"{labels[k]} off by {abs(e[k]):.2g}")
    model = mech.model
    at = []
    for j in range(1, model.njoints):
        i, n = model.idx_qs[j], model.nqs[j]
        if n != 1:
            continue
        lo, hi = model.lowerPositionLimit[i], model.upperPositionLimit[i]
        if not (abs(lo) < 1e10 and abs(hi) < 1e10):  # no limit (Pinocchio's ±max)
            continue
        slack = 1e-6 * max(1.0, hi - lo)
        if q[i] <= lo + slack or q[i] >= hi - slack:
            at.append(model.names[j])
    limits = f"; at a position limit: {', '.join(at[:4])}" if at else ""
    blocked = f"; {blocked}" if blocked else ""
    return (f"out of reach (residual {err:.3g}: the nearest configuration leaves "
            + " and ".join(parts) + limits + blocked + ")")


def blocked_direction(mech: Mechanism, s: Scratch, q: Array, q_from: Array | None,
                      u: Array | None) -> str | None:
    """The directions of the coordinates the mechanism cannot move along at q: the left
    singular directions of U N (the coordinates' rates that the admissible motions
    make) whose singular values are below 1e-3 of the largest, or that it lacks. With
    ``q_from`` and ``u`` (q the nearest configuration to u): as far as the step asked
    from ``q_from`` goes along them, the asked step projected on them (None when it has
    next to nothing along them); without: each of them. Named by their components
    (joints, or the task's x y z and rotations about the world axes)."""
    try:
        N, _ = null_basis(constraint_jacobian(mech, s, q), mech.nv)
        UN = coordinate_map(mech, s, q) @ N
    except np.linalg.LinAlgError:
        return None
    if not UN.size:
        return None
    W, sv, _ = np.linalg.svd(UN, full_matrices=True)
    small = np.ones(UN.shape[0], dtype=bool)
    small[:len(sv)] = sv < 1e-3 * max(float(sv.max(initial=0.0)), 1e-300)
    if not small.any():
        return None
    B = W[:, small]
    if u is None or q_from is None:
        directions = list(B.T[:3])
    else:
        step = -coordinate_error(mech, s, q_from, u)
        along = B @ (B.T @ step)
        size = float(np.linalg.norm(along))
        if not size > 0.1 * float(np.linalg.norm(step)):
            return None
        directions = [along / size]
    what = "the joints" if mech.task is None else "the task"
    return f"{what} cannot move along " + ", nor along ".join(
        coordinate_direction(mech, d) for d in directions)


def coordinate_direction(mech: Mechanism, d: Array) -> str:
    """A direction d (n_u,) of the coordinates by its components of at least 0.1 of the
    unit vector, largest first, the largest positive (a line: its sign is free):
    joints by name, a task's x y z and rotations about the world axes."""
    labels = ([f"'{mech.model.names[int(j)]}'" for j in mech.act_j] if mech.task is None
              else [("x", "y", "z", "rot x", "rot y", "rot z")[i] for i in mech.task_rows])
    d = np.asarray(d, dtype=float) / max(float(np.linalg.norm(d)), 1e-300)
    d = d if d[int(np.argmax(np.abs(d)))] > 0 else -d
    return " ".join(f"{d[k]:+.2f} {labels[k]}" for k in np.argsort(-np.abs(d))
                    if abs(d[k]) >= 0.1)


def assemble(mech: Mechanism, s: Scratch | None = None, q0: Array | None = None,
             u: Array | None = None) -> tuple[Array, Array]:
    """Close every loop from ``q0`` (default: the spec's start pose), holding the
    coordinates at ``u`` if given (else they move as little as the least-norm steps
    make them). Returns (q, the correction per velocity coordinate, pin.difference).

    Raises:
        ClosureError: The loops do not close (the closure furthest off is named, with
            its residual).
    """
    from ..errors import InputError

    s = s or Scratch.of(mech)
    start = mech.q_guess if q0 is None else np.asarray(q0, dtype=float)
    nq = mech.model.nq
    if start.shape != (nq,) or not np.all(np.isfinite(start)):
        raise InputError(mech.source, "q0", f"expected {nq} finite numbers (the tree's "
                         f"configuration), got {np.shape(start)}"
                         + ("" if start.shape != (nq,) else " not all finite"))
    if u is not None:
        u = np.asarray(u, dtype=float).reshape(-1)
        n_u = len(mech.act_v) if mech.task is None else len(mech.task_rows)
        if u.shape != (n_u,) or not np.all(np.isfinite(u)):
            raise InputError(mech.source, "u", f"expected {n_u} finite numbers (the "
                             "independent coordinates)")
    q, err, _ = solve_positions(mech, s, start, u, max_iter=200)
    if not err < CLOSE_TOL:
        r = residual(mech, s, q)
        worst, k0 = 0.0, 0
        for k, c in enumerate(mech.closures):
            part = float(np.abs(r[k0:k0 + c.rows]).max())
            if part > worst or k == 0:
                worst, name = part, f"{c.kind} closure {k + 1} ({c.frame_a}, {c.frame_b})"
            k0 += c.rows
        if not np.isfinite(err):
            worst = np.inf
        raise ClosureError(f"{mech.source}: the loops do not close: {name} is still "
                           f"{worst:.3g} (m or rad) apart after the closure solve from "
                           "the start pose (give a start pose nearer an assembly)")
    return q, pin.difference(mech.model, start, q)
