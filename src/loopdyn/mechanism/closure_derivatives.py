"""The closure and coordinate rows of a mechanism, A = [K̄; U], and their derivatives
along the tree's tangent space, for :mod:`loopdyn.mechanism.derivatives`: ∂(A w)/∂q at
fixed velocities w (by the joints' world screws, or Pinocchio's kinematics derivatives
for trees with other joints: the two are tested against each other), the derivative
of A⁺ b, and the closures' and coordinates' accelerations Γ = A v̇ + Ȧ v with ∂Γ/∂q and
∂Γ/∂v (Pinocchio's ``computeForwardKinematicsDerivatives`` in LOCAL axes, turned to
world axes: in Pinocchio 4.1 the LOCAL_WORLD_ALIGNED derivatives are not those of the
LOCAL_WORLD_ALIGNED velocity, and the WORLD acceleration derivatives are wrong past a
spherical joint). K̄ is K on an orthonormal basis of its range: redundant closure rows
count once."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..spatial import Array, skew
from .kinematics import RANK_TOL, Scratch, _hinge_normals
from .model import Mechanism

LOCAL = pin.ReferenceFrame.LOCAL


@dataclass
class _Frame:
    """One frame's motion at (q, v, v̇) and its derivatives (q: tangent directions;
    v: velocities), world axes at the frame's origin: position p, angular velocity w,
    origin's velocity vp, angular acceleration al, origin's classical acceleration ac;
    J the frame's Jacobian [linear; angular] (= ∂[vp; w]/∂v)."""

    R: Array
    w: Array
    vp: Array
    al: Array
    ac: Array
    J: Array
    w_q: Array
    vp_q: Array
    al_q: Array
    ac_q: Array
    al_v: Array
    ac_v: Array


def _frame(model: pin.Model, data: pin.Data, f: int, accelerations: bool) -> _Frame:
    """Frame f's motion from the derivatives in ``data`` (computeForwardKinematics-
    Derivatives done), from Pinocchio's LOCAL quantities (their WORLD acceleration
    derivatives are wrong past a spherical joint in Pinocchio 4.1) turned to world axes:
    x = R x_L gives ∂x/∂q = R ∂x_L/∂q - [x]× J_w (the frame's axes turn by J_w δq); the
    origin's classical acceleration is R (a_L + w_L × v_L)."""
    R = data.oMf[f].rotation
    nu = pin.getFrameVelocity(model, data, f, LOCAL)
    vL, wL = nu.linear, nu.angular
    dv_q, JL = pin.getFrameVelocityDerivatives(model, data, f, LOCAL)
    J = np.vstack([R @ JL[:3], R @ JL[3:]])
    Jw = J[3:]
    w, vp = R @ wL, R @ vL
    w_q = R @ dv_q[3:] - skew(w) @ Jw
    vp_q = R @ dv_q[:3] - skew(vp) @ Jw
    if not accelerations:
        z = np.zeros((3, model.nv))
        return _Frame(R, w, vp, np.zeros(3), np.zeros(3), J, w_q, vp_q, z, z, z, z)
    acc = pin.getFrameAcceleration(model, data, f, LOCAL)
    _, a_q, a_v, _ = pin.getFrameAccelerationDerivatives(model, data, f, LOCAL)
    al, ac = R @ acc.angular, R @ (acc.linear + np.cross(wL, vL))
    al_q = R @ a_q[3:] - skew(al) @ Jw
    al_v = R @ a_v[3:]
    cL_q = a_q[:3] + skew(wL) @ dv_q[:3] - skew(vL) @ dv_q[3:]
    cL_v = a_v[:3] + skew(wL) @ JL[:3] - skew(vL) @ JL[3:]
    ac_q = R @ cL_q - skew(ac) @ Jw
    ac_v = R @ cL_v
    return _Frame(R, w, vp, al, ac, J, w_q, vp_q, al_q, ac_q, al_v, ac_v)


# joints whose motion subspace is constant in their own frame and whose configuration
# moves by q ⊕ δ = q exp(δ): for them ∂J_j/∂q_k = [J_k]× J_j (world screws), k a
# coordinate of joint j's own joint or of one before it
_SCREW_JOINTS = ("JointModelR", "JointModelP", "JointModelSpherical", "JointModelFreeFlyer",
                 "JointModelTranslation")
_NOT_SCREW = ("JointModelSphericalZYX",)


def _screw_joints(model: pin.Model) -> bool:
    """Whether every joint of the tree takes :class:`_Chains`' screw derivatives."""
    names = [model.joints[j].shortname() for j in range(1, model.njoints)]
    return all(n.startswith(_SCREW_JOINTS) and not n.startswith(_NOT_SCREW) for n in names)


def _cross1(a: Array, b: Array, axis: int = 1) -> Array:
    """a × b along ``axis`` (of length 3) of two arrays of one shape (numpy's cross is
    slow for small ones)."""
    a0, a1, a2 = (np.take(a, k, axis=axis) for k in range(3))
    b0, b1, b2 = (np.take(b, k, axis=axis) for k in range(3))
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=axis)


class _Chains:
    """The frames' motion at one configuration from the world screws of the joints
    (Pinocchio's ``computeJointJacobians``: J, 6 × nv, [linear; angular] at the world
    origin) and, for a velocity w, its derivatives by the screws' own: ∂ν⁰(w)/∂q_k =
    [J_k]× V_k, V_k the velocity w gives the chain from coordinate k's joint on (the
    same quantities as :func:`_frame`, without a kinematics pass per velocity). The
    frames' chains are padded to one length and computed together."""

    def __init__(self, mech: Mechanism, s: Scratch, q: Array) -> None:
        model, data = mech.model, s.data
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        nv = self.nv = model.nv
        J0 = np.hstack([np.array(data.J), np.zeros((6, 1))])  # a zero column: padding
        frames = sorted({f for pair in mech.frame_ids for f in pair}
                        | ({mech.task_id} if mech.task is not None else set()))
        self.index = {f: i for i, f in enumerate(frames)}
        chains = []
        for f in frames:
            dofs, first = [], []
            for k in model.supports[model.frames[f].parentJoint]:
                if k:
                    first += [len(dofs)] * model.nvs[k]
                    dofs += range(model.idx_vs[k], model.idx_vs[k] + model.nvs[k])
            chains.append((dofs, first))
        n_d = max((len(d) for d, _ in chains), default=0)
        F = len(frames)
        self.dofs = np.full((F, n_d), nv, dtype=int)  # padding: the zero column
        self.first = np.zeros((F, n_d), dtype=int)
        for i, (d, fi) in enumerate(chains):
            self.dofs[i, :len(d)] = d
            self.first[i, :len(d)] = fi
            self.first[i, len(d):] = len(d)  # padding sums nothing
        self.Js = J0[:, self.dofs].transpose(1, 0, 2)  # (F, 6, n_d)
        self.p = np.array([data.oMf[f].translation for f in frames]).reshape(F, 3)
        self.R = np.array([data.oMf[f].rotation for f in frames]).reshape(F, 3, 3)
        Jl = J0[:3, :nv][None] - _cross1(np.broadcast_to(self.p[:, :, None], (F, 3, nv)),
                                         np.broadcast_to(J0[None, 3:, :nv], (F, 3, nv)))
        self.J = np.concatenate([Jl, np.broadcast_to(J0[None, 3:, :nv], (F, 3, nv))], axis=1)
        # the frames' own coordinates only
        mask = np.zeros((F, nv + 1))
        np.put_along_axis(mask, self.dofs, 1.0, axis=1)
        self.J = self.J * mask[:, None, :nv]
        self.scatter = np.zeros((F, n_d, nv + 1))  # coordinate d of chain f → its column
        np.put_along_axis(self.scatter, self.dofs[:, :, None], 1.0, axis=2)
        self.scatter = self.scatter[:, :, :nv]

    def frame(self, f: int) -> tuple[Array, Array]:
        """Frame f's rotation R and Jacobian J (its origin's and angular velocity, world
        axes, 6 × nv)."""
        i = self.index[f]
        return self.R[i], self.J[i]

    def motions(self, W: Array) -> dict[int, tuple[Array, Array, Array, Array]]:
        """For velocities W (nv, m): per frame, its origin's velocity vp and angular
        velocity w (3, m), world axes, and their derivatives vp_q, w_q (m, 3, nv)."""
        m = W.shape[1]
        Wp = np.vstack([W, np.zeros((1, m))])
        C = self.Js[:, :, :, None] * Wp[self.dofs][:, None]  # (F, 6, n_d, m)
        tail = np.cumsum(C[:, :, ::-1], axis=2)[:, :, ::-1]
        tail = np.concatenate([tail, np.zeros(tail.shape[:2] + (1, m))], axis=2)
        V = np.take_along_axis(tail, self.first[:, None, :, None], axis=2)  # from each joint on
        om = C[:, 3:].sum(axis=2)  # (F, 3, m)
        v0 = C[:, :3].sum(axis=2)
        lin, ang = self.Js[:, :3, :, None], self.Js[:, 3:, :, None]
        dw = _cross1(ang, V[:, 3:])  # (F, 3, n_d, m)
        dvp = (_cross1(ang, V[:, :3]) + _cross1(lin, V[:, 3:])
               - _cross1(np.broadcast_to(self.p[:, :, None, None], dw.shape), dw))
        w_q = np.einsum("fcdm,fdn->fmcn", dw, self.scatter)
        vp_q = np.einsum("fcdm,fdn->fmcn", dvp, self.scatter)
        # the origin moves with the frame: + ω × ∂p/∂q
        F, nv = len(self.p), self.nv
        vp_q += _cross1(np.broadcast_to(om.transpose(0, 2, 1)[:, :, :, None], (F, m, 3, nv)),
                        np.broadcast_to(self.J[:, None, :3], (F, m, 3, nv)), axis=2)
        vp = v0 + _cross1(om, np.broadcast_to(self.p[:, :, None], om.shape))
        return {f: (vp[i], om[i], vp_q[i], w_q[i]) for f, i in self.index.items()}


class Rows:
    """The closure and coordinate rows A = [K̄; U] of one configuration, K̄ the closure
    rows on an orthonormal basis of their range, and their derivatives."""

    def __init__(self, mech: Mechanism, s: Scratch, q: Array, screws: bool | None = None
                 ) -> None:
        self.mech, self.s, self.q = mech, s, q
        model = mech.model
        self.screws = _screw_joints(model) if screws is None else screws
        self._chains = _Chains(mech, s, q)
        K, U = self._matrices()
        if K.shape[0]:
            Uk, sv, _ = np.linalg.svd(K, full_matrices=False)
            r = int(np.sum(sv > RANK_TOL * max(sv[0], 1e-300)))
            self.QK = Uk[:, :r]
        else:
            self.QK = np.zeros((0, 0))
        self.A = np.vstack([self.QK.T @ K, U])
        self.n_k = self.QK.shape[1]
        self.G = np.linalg.inv(self.A @ self.A.T)
        self.Ap = self.A.T @ self.G  # A⁺ (A has full row rank)
        self.T = self.Ap[:, self.n_k:]
        _, sv, Vt = np.linalg.svd(self.A)
        self.idle = Vt[len(sv):].T if len(sv) < model.nv else np.zeros((model.nv, 0))
        # ∂(A nᵢ)/∂q for each idle mode nᵢ (the P ∂Aᵀ/∂q terms, see z) and each column
        # of T (T's own derivative), in one pass
        both = self.velocity_derivatives(np.hstack([self.idle, self.T]))
        self._idle_d, self.T_d = both[:self.idle.shape[1]], both[self.idle.shape[1]:]

    # --- velocity level ---
    def _matrices(self) -> tuple[Array, Array]:
        """K (the closure rows) and U (the coordinates') at q."""
        mech, nv = self.mech, self.mech.nv
        rows = []
        for k, (c, (fa, fb)) in enumerate(zip(mech.closures, mech.frame_ids)):
            Ra, Ja = self._chains.frame(fa)
            D = Ja - self._chains.frame(fb)[1]
            rows.append(D[:3])
            if c.kind == "weld":
                rows.append(D[3:])
            elif c.kind == "hinge":
                rows.append(_hinge_normals(mech, k, Ra) @ D[3:])
        K = np.vstack(rows) if rows else np.zeros((0, nv))
        if mech.task is None:
            U = np.zeros((len(mech.act_v), nv))
            U[np.arange(len(mech.act_v)), mech.act_v] = 1.0
        else:
            U = self._chains.frame(mech.task_id)[1][mech.task_rows]
        return K, U

    def _motions(self, W: Array) -> dict[int, tuple[Array, Array, Array, Array]]:
        """Per frame, (vp, w, vp_q, w_q) at the velocities W (nv, m): by the screws, or
        by Pinocchio's kinematics derivatives one velocity at a time (:func:`_frame`)
        for trees with other joints."""
        mech, model, data = self.mech, self.mech.model, self.s.data
        frames = {f for pair in mech.frame_ids for f in pair}
        if mech.task is not None:
            frames.add(mech.task_id)
        if self.screws:
            return self._chains.motions(W)
        parts: dict[int, list] = {f: [] for f in frames}
        for w in W.T:
            pin.computeForwardKinematicsDerivatives(model, data, self.q, w,
                                                    np.zeros(model.nv))
            pin.updateFramePlacements(model, data)
            for f in frames:
                parts[f].append(_frame(model, data, f, False))
        return {f: (np.column_stack([x.vp for x in fs]), np.column_stack([x.w for x in fs]),
                    np.stack([x.vp_q for x in fs]), np.stack([x.w_q for x in fs]))
                for f, fs in parts.items()}

    def velocity_derivatives(self, W: Array) -> Array:
        """(m, rows of A, nv): ∂(A w)/∂q at each fixed velocity w, a column of W."""
        mech, nv = self.mech, self.mech.nv
        W = np.asarray(W, dtype=float).reshape(nv, -1)
        m = W.shape[1]
        if not m:
            return np.zeros((0, self.A.shape[0], nv))
        mo = self._motions(W)
        k_d = []
        for k, (c, (fa, fb)) in enumerate(zip(mech.closures, mech.frame_ids)):
            (_, wa, vqa, wqa), (_, wb, vqb, wqb) = mo[fa], mo[fb]
            k_d.append(vqa - vqb)
            if c.kind == "weld":
                k_d.append(wqa - wqb)
            elif c.kind == "hinge":
                Ra, Ja = self._chains.frame(fa)
                n = _hinge_normals(mech, k, Ra)
                dw = wa - wb  # (3, m)
                # n turns with frame a: ∂n/∂q = -[n]× J_a,ang
                nxdw = np.stack([_cross1(np.broadcast_to(ni[:, None], dw.shape), dw, 0)
                                 for ni in n])  # (2, 3, m)
                k_d.append(np.einsum("ikm,kn->min", nxdw, Ja[3:])
                           + np.einsum("ik,mkn->min", n, wqa - wqb))
        if mech.task is None:
            u_d = np.zeros((m, len(mech.act_v), nv))
        else:
            vp, _, vq, wq = mo[mech.task_id]
            u_d = np.concatenate([vq, wq], axis=1)[:, mech.task_rows]
        Kd = np.concatenate(k_d, axis=1) if k_d else np.zeros((m, 0, nv))
        return np.concatenate([np.einsum("kr,mkn->mrn", self.QK, Kd), u_d], axis=1)

    def velocity_derivative(self, w: Array) -> Array:
        """∂(A w)/∂q (rows of A, nv) at a fixed velocity w."""
        return self.velocity_derivatives(np.asarray(w, dtype=float)[:, None])[0]

    def z(self, y: Array) -> Array:
        """(d_i, nv): the idle modes' components of ∂(Aᵀ y)/∂q, nᵢᵀ ∂(Aᵀy)/∂q =
        yᵀ ∂(A nᵢ)/∂q."""
        return np.einsum("r,irn->in", y, self._idle_d)

    def pinv_derivative(self, x: Array, b: Array, parts: Array | None = None,
                        weights: Array | None = None) -> Array:
        """∂x/∂q (nv, nv) for x = A⁺ b at a fixed b (the least-norm solution of A x = b
        as A turns): -A⁺ ∂(A x)/∂q + P ∂Aᵀ/∂q (AAᵀ)⁻¹ b. ``parts`` (m, rows, nv) and
        ``weights`` (m,): ∂(A x)/∂q is Σ weights·parts plus that of x's idle part (the
        derivative is linear in x: x from known columns)."""
        if parts is None:
            Dx = self.velocity_derivative(x)
        else:
            Dx = np.einsum("m,mrn->rn", weights, parts)
            rest = self.idle @ (self.idle.T @ x)
            if np.abs(rest).max(initial=0.0) > 1e-14 * np.abs(x).max(initial=0.0):
                Dx = Dx + self.velocity_derivative(rest)
        out = -self.Ap @ Dx
        if self.idle.shape[1]:
            out = out + self.idle @ self.z(self.G @ b)
        return out

    # --- acceleration level ---
    def accelerations(self, v: Array, vdot: Array) -> tuple[Array, Array, Array]:
        """(Γ, ∂Γ/∂q, ∂Γ/∂v): the closures' (recombined) and coordinates' accelerations
        Γ = A v̇ + Ȧ v at (q, v, v̇) and their derivatives (∂Γ/∂v̇ = A)."""
        mech, model, data = self.mech, self.mech.model, self.s.data
        pin.computeForwardKinematicsDerivatives(model, data, self.q, v, vdot)
        pin.updateFramePlacements(model, data)
        frames: dict[int, _Frame] = {}

        def fr(f: int) -> _Frame:
            if f not in frames:
                frames[f] = _frame(model, data, f, True)
            return frames[f]

        g, gq, gv = [], [], []
        for k, (c, (fa, fb)) in enumerate(zip(mech.closures, mech.frame_ids)):
            a, b = fr(fa), fr(fb)
            g.append(a.ac - b.ac)
            gq.append(a.ac_q - b.ac_q)
            gv.append(a.ac_v - b.ac_v)
            if c.kind == "weld":
                g.append(a.al - b.al)
                gq.append(a.al_q - b.al_q)
                gv.append(a.al_v - b.al_v)
            elif c.kind == "hinge":
                # d/dt [n · (w_a - w_b)] = n · h, h = (al_a - al_b) + (w_a - w_b) × w_a
                n = _hinge_normals(mech, k, a.R)
                dw = a.w - b.w
                h = (a.al - b.al) + np.cross(dw, a.w)
                h_q = (a.al_q - b.al_q) - skew(a.w) @ (a.w_q - b.w_q) + skew(dw) @ a.w_q
                h_v = ((a.al_v - b.al_v) - skew(a.w) @ (a.J[3:] - b.J[3:])
                       + skew(dw) @ a.J[3:])
                g.append(n @ h)
                gq.append(np.cross(n, h) @ a.J[3:] + n @ h_q)
                gv.append(n @ h_v)
        nv = model.nv
        G = np.concatenate(g) if g else np.zeros(0)
        Gq = np.vstack(gq) if gq else np.zeros((0, nv))
        Gv = np.vstack(gv) if gv else np.zeros((0, nv))
        if mech.task is None:
            n_u = len(mech.act_v)
            Gu, Guq, Guv = vdot[mech.act_v], np.zeros((n_u, nv)), np.zeros((n_u, nv))
        else:
            t = fr(mech.task_id)
            rows = mech.task_rows
            Gu = np.concatenate([t.ac, t.al])[rows]
            Guq = np.vstack([t.ac_q, t.al_q])[rows]
            Guv = np.vstack([t.ac_v, t.al_v])[rows]
        QT = self.QK.T
        return (np.concatenate([QT @ G, Gu]), np.vstack([QT @ Gq, Guq]),
                np.vstack([QT @ Gv, Guv]))
