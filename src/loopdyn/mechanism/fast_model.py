"""A mechanism as the compiled engine takes it (:mod:`loopdyn.mechanism.fast`): its
joints, closures, task and actuation as C-contiguous float64 and int64 tables, the
symbolic LU of its [K; U], and the kernels' build that serves a run."""


from __future__ import annotations

import os

import numpy as np
import pinocchio as pin

from ..dynamics import aot, compiled
from ..dynamics.packing import Pack
from ..spatial import orthonormal_from_z
from .model import Mechanism
from .packing import MODEL_FLOATS, MODEL_INTS


_KINDS = {
    "JointModelRX": 1, "JointModelRY": 1, "JointModelRZ": 1, "JointModelRevoluteUnaligned": 1,
    "JointModelRUBX": 2, "JointModelRUBY": 2, "JointModelRUBZ": 2,
    "JointModelRevoluteUnboundedUnaligned": 2,
    "JointModelPX": 3, "JointModelPY": 3, "JointModelPZ": 3,
    "JointModelPrismaticUnaligned": 3,
    "JointModelSpherical": 4, "JointModelFreeFlyer": 5, "JointModelTranslation": 6,
}


_CLOSURES = {"point": 0, "weld": 1, "hinge": 2}


class FastModel:
    """A mechanism as the kernels take it: C-contiguous float64 and int64 tables."""

    def __init__(self, mech: Mechanism) -> None:
        model = mech.model
        nj = model.njoints
        self.nq, self.nv = model.nq, model.nv
        q0 = pin.neutral(model)
        ji = np.zeros((nj, 5), dtype=np.int64)
        jf = np.zeros((nj, 15))
        jin = np.zeros((nj, 13))
        dsl = np.zeros((self.nv, 6))  # each velocity coordinate's screw, joint frame
        for j in range(1, nj):
            joint = model.joints[j]
            kind = _KINDS[joint.shortname()]
            ji[j] = (kind, model.parents[j], joint.idx_q, joint.idx_v, joint.nv)
            X = model.jointPlacements[j]
            jf[j, :9] = X.rotation.ravel()
            jf[j, 9:12] = X.translation
            jd = joint.createData()
            joint.calc(jd, q0)
            Sj = np.asarray(jd.S).reshape(6, joint.nv)
            dsl[joint.idx_v:joint.idx_v + joint.nv] = Sj.T
            if kind in (1, 2):
                jf[j, 12:] = Sj[3:, 0]
            elif kind == 3:
                jf[j, 12:] = Sj[:3, 0]
            I = model.inertias[j]
            jin[j, 0] = I.mass
            jin[j, 1:4] = I.lever
            jin[j, 4:] = np.asarray(I.inertia).ravel()
        anc = np.zeros((nj, nj), dtype=np.int64)
        for j in range(1, nj):
            k = j
            while k > 0:
                anc[j, k] = 1
                k = model.parents[k]
        dofj = np.zeros(self.nv, dtype=np.int64)
        for j in range(1, nj):
            dofj[model.idx_vs[j]:model.idx_vs[j] + model.nvs[j]] = j
        frames: list[int] = []

        def slot(fid: int) -> int:
            if fid not in frames:
                frames.append(fid)
            return frames.index(fid)

        nc = len(mech.closures)
        cl = np.zeros((nc, 4), dtype=np.int64)
        clf = np.zeros((nc, 9))
        row = 0
        for c, (closure, (fa, fb)) in enumerate(zip(mech.closures, mech.frame_ids)):
            cl[c] = (_CLOSURES[closure.kind], slot(fa), slot(fb), row)
            if closure.kind == "hinge":
                axis = np.asarray(closure.axis, dtype=float)
                clf[c, :3] = axis / np.linalg.norm(axis)
                normals = orthonormal_from_z(axis)[:, :2]
                clf[c, 3:6], clf[c, 6:9] = normals[:, 0], normals[:, 1]
            row += closure.rows
        n_k = row
        n_u = len(mech.act_v) if mech.task is None else len(mech.task_rows)
        tk = np.zeros(8, dtype=np.int64)
        tk[0] = -1
        co = np.zeros((0, 3), dtype=np.int64)
        if mech.task is None:
            co = np.array([(model.idx_vs[int(j)], model.idx_qs[int(j)],
                            int(model.nqs[int(j)] == 2)) for j in mech.act_j],
                          dtype=np.int64).reshape(-1, 3)
        else:
            rows = list(mech.task_rows)
            lin = [r for r in rows if r < 3]
            tk[0] = slot(mech.task_id)
            tk[1] = len(lin)
            tk[2:2 + len(lin)] = lin
            tk[5] = int(len(lin) < len(rows))
        tk[6], tk[7] = n_k, n_u
        # the structure of [K; U]: which velocity coordinates each row can involve
        pattern = np.zeros((n_k + n_u, self.nv), dtype=bool)
        for closure, (fa, fb), r0 in zip(mech.closures, mech.frame_ids, cl[:, 3]):
            ja, jb = model.frames[fa].parentJoint, model.frames[fb].parentJoint
            pattern[r0:r0 + closure.rows] = (anc[ja, dofj] | anc[jb, dofj]).astype(bool)
        if mech.task is None:
            pattern[n_k + np.arange(n_u), co[:, 0]] = True
        else:
            pattern[n_k:] = anc[model.frames[mech.task_id].parentJoint, dofj].astype(bool)
        self.colp = _elimination_order(pattern)
        if n_k + n_u == self.nv:
            self.segs, self.srow, self.last = _symbolic_lu(pattern, self.colp)
        else:  # (no LU: [K; U] is not square)
            self.segs = np.zeros((self.nv, 1), dtype=np.int64)
            self.srow = np.arange(n_k + n_u, dtype=np.int64)
            self.last = np.arange(self.nv, dtype=np.int64)
        # the velocity coordinates each closure's rows and the task's can involve
        width = max([int(pattern[r].sum()) for r in range(n_k + n_u)] + [0])
        self.cdof = np.zeros((nc + 1, 1 + width), dtype=np.int64)
        for c_, r0 in enumerate(list(cl[:, 3]) + [n_k]):
            if r0 < n_k + n_u and (c_ < nc or mech.task is not None):
                ks = np.flatnonzero(pattern[r0])
                self.cdof[c_, 0] = len(ks)
                self.cdof[c_, 1:1 + len(ks)] = ks
        frj = np.array([model.frames[f].parentJoint for f in frames], dtype=np.int64)
        frp = np.zeros((len(frames), 12))
        for k, f in enumerate(frames):
            P = model.frames[f].placement
            frp[k, :9] = P.rotation.ravel()
            frp[k, 9:] = P.translation
        self.armature = np.ascontiguousarray(mech.armature, dtype=float)
        self.damping = np.ascontiguousarray(mech.damping, dtype=float)
        self.n_k, self.n_u = n_k, n_u
        self.n_a = mech.S.shape[1]
        self.dmax = max(self.nv - n_u, 0)
        self.act_v = np.ascontiguousarray(mech.act_v, dtype=np.int64)
        self.gear = np.ascontiguousarray(mech.gear, dtype=float)
        # the kernels' model buffers (packing)
        self.MF = Pack(MODEL_FLOATS, float, {
            "jf": jf, "dsl": dsl, "jin": jin, "frp": frp, "clf": clf,
            "grav": np.asarray(model.gravity.linear, dtype=float), "arm": self.armature,
            "damp": self.damping, "gear": self.gear})
        self.MI = Pack(MODEL_INTS, np.int64, {
            "ji": ji, "anc": anc, "dofj": dofj, "colp": self.colp, "segs": self.segs,
            "srow": self.srow, "last": self.last, "cdof": self.cdof, "frj": frj, "cl": cl,
            "co": co, "tk": tk, "act_v": self.act_v})
        self.pool = pin.ModelPool(model, max(1, os.cpu_count() or 1))


def _elimination_order(pattern: np.ndarray) -> np.ndarray:
    """A column order for the LU of [K; U] (rows, columns: its nonzero pattern): the
    greedy minimum degree (each step the column in the fewest rows, whose rows then
    share their columns), so that the loops' own joints are eliminated before the joints
    that several loops share."""
    m, n = pattern.shape
    rows = [set(np.flatnonzero(pattern[:, k])) for k in range(n)]
    cols = [set(np.flatnonzero(pattern[r])) for r in range(m)]
    left, order = set(range(n)), []
    while left:
        k = min(left, key=lambda c: (len(rows[c]), c))
        order.append(k)
        left.discard(k)
        touched = rows[k]
        merged = set().union(*(cols[r] for r in touched)) & left if touched else set()
        if touched:
            pivot = min(touched)
            for r in touched:
                cols[r] = set(merged)
            for c in merged:
                rows[c] = (rows[c] | touched) - {pivot}
            cols[pivot] = set()
    return np.array(order, dtype=np.int64)


def _symbolic_lu(pattern: np.ndarray, order: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The symbolic LU of a square [K; U] (its nonzero pattern) with the columns in
    ``order``, as tree_linalg._lu runs it: (segs, srow, last).

    ``srow``: a static row order with a nonzero diagonal (step k's pivot candidate
    first); ``last[k]``: the last position (in that order) of a row that can be nonzero
    in column k at step k (the pivot search stops there; partial pivoting only swaps
    rows the step combines, which share their pattern from then on, so the patterns by
    position are the static ones); ``segs`` (n, 1 + 2 s): per step the intervals [a, b)
    of column positions after k where the pivot row can be nonzero (the count, then the
    pairs)."""
    m, n = pattern.shape
    position = np.empty(n, dtype=np.int64)
    position[order] = np.arange(n)
    rows = [set(position[np.flatnonzero(pattern[r])]) for r in range(m)]
    active = set(range(m))
    found: list[list[tuple[int, int]]] = []
    pivots: list[int] = []
    touched_at: list[list[int]] = []
    for k in range(n):
        touched = sorted(r for r in active if k in rows[r])
        union = set().union(*(rows[r] for r in touched)) if touched else set()
        if touched:
            pivots.append(touched[0])
            active.discard(touched[0])
            for r in touched:
                rows[r] = set(union)
        touched_at.append(touched)
        after = sorted(p for p in union if p > k)
        spans: list[tuple[int, int]] = []
        for p in after:
            if spans and spans[-1][1] == p:
                spans[-1] = (spans[-1][0], p + 1)
            else:
                spans.append((p, p + 1))
        found.append(spans)
    srow = np.array(pivots + sorted(set(range(m)) - set(pivots)), dtype=np.int64)
    where = np.empty(m, dtype=np.int64)
    where[srow] = np.arange(m)
    last = np.array([max((where[r] for r in touched), default=k)
                     for k, touched in enumerate(touched_at)], dtype=np.int64)
    width = max((len(x) for x in found), default=0)
    segs = np.zeros((n, 1 + 2 * width), dtype=np.int64)
    for k, spans in enumerate(found):
        segs[k, 0] = len(spans)
        for i, (a, b) in enumerate(spans):
            segs[k, 1 + 2 * i], segs[k, 2 + 2 * i] = a, b
    return segs, srow, last


def _unsupported(mech: Mechanism) -> str | None:
    """Why the fast path cannot take ``mech`` (None: it can)."""
    model = mech.model
    q0 = pin.neutral(model)
    for j in range(1, model.njoints):
        name = model.joints[j].shortname()
        if name not in _KINDS:
            return f"joint '{model.names[j]}' is a {name}"
        joint = model.joints[j]
        jd = joint.createData()
        joint.calc(jd, q0)
        Sj = np.asarray(jd.S).reshape(6, joint.nv)
        expected = {4: np.vstack([np.zeros((3, 3)), np.eye(3)]), 5: np.eye(6),
                    6: np.vstack([np.eye(3), np.zeros((3, 3))])}.get(_KINDS[name])
        if expected is not None and not np.array_equal(Sj, expected):
            return f"joint '{model.names[j]}' has an unexpected motion subspace"
    if any(c.kind not in _CLOSURES for c in mech.closures):
        return "a closure kind the fast path does not know"
    import importlib.util

    # (looked for, not imported: a run the install's build serves does not need it)
    if importlib.util.find_spec("numba") is None:
        return "numba is not installed"
    return None


def kernels(n: int | None = None):
    """The mechanism kernels (``chain``, ``efforts``) for a run of ``n`` samples: the
    module built ahead of time at install when there is one and ``n`` ≤
    ``compiled.AOT_SAMPLES`` (no numba import, no 40 s first compile, a cheaper call;
    it holds the GIL: one core), numba's JIT of :mod:`loopdyn.mechanism.tree_kernels`
    otherwise (``n=None``: the JIT), as :func:`loopdyn.dynamics.compiled.kernel` picks
    the Stewart kernels."""
    module = compiled.serving(n, aot.MECHANISM)
    if module is None:
        from . import tree_kernels as module
    return module


def can_run_fast(mech: Mechanism) -> bool:
    """Whether :func:`inverse_trajectory_fast` runs ``mech`` compiled (every joint of a
    supported kind: see the module docstring); otherwise it runs the reference."""
    return fast_model(mech) is not None


def fast_model(mech: Mechanism) -> FastModel | None:
    """The (cached) kernel tables of ``mech``, or None when the fast path cannot take it."""
    if "_fast" not in mech.__dict__:  # (False: refused)
        mech.__dict__["_fast"] = FastModel(mech) if _unsupported(mech) is None else False
    cached = mech.__dict__["_fast"]
    return cached if isinstance(cached, FastModel) else None
