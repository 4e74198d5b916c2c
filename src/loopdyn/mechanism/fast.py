"""The fast path of the mechanism inverse dynamics: any tree and closures, compiled.

:func:`inverse_trajectory_fast` computes what :func:`loopdyn.mechanism.dynamics.
inverse_trajectory` computes (the same result type, the same errors naming the same
sample with the same message), in blocks of samples:

1. the chain (:func:`loopdyn.mechanism.tree_kernels.chain`, compiled, one sample after
   the other: each starts from the previous one's prediction): the tree's forward
   kinematics and frame Jacobians, the damped Newton closure solve, the branch check,
   the factorization of [K; U] at the closed configuration, v, v̇ from the drift, the
   idle modes' own dynamics;
2. one Pinocchio ``rneaInParallel`` over the block;
3. the efforts (:func:`loopdyn.mechanism.tree_kernels.efforts`, compiled, the block's
   samples shared between threads): τ += armature v̇ + damping v, T, φ of
   Tᵀ S φ = Tᵀ τ (least-norm, weighted, for redundant actuation), the force left on the
   idle modes;
4. the conditioning rule (:mod:`loopdyn.mechanism.conditioning`; compiled,
   :func:`loopdyn.mechanism.tree_kernels.modes`) on the block's T, in order, before
   any later error is raised.

With two threads or more, the chain of the next block runs while 2 to 4 run for this
one. Block size and thread count do not change the results, to the bit. The kernels are
those built ahead of time at install for runs of up to ``compiled.AOT_SAMPLES`` samples
(one thread: they hold the GIL), numba's JIT for longer ones (:func:`kernels`); the two
builds agree to round-off.

The factorization. A square [K; U] (one coordinate per degree of freedom, no idle mode:
a Stewart, the two arms) is LU-factorized, its columns in a static minimum-degree order
and each row update restricted to the intervals the symbolic factorization allows, so
that loops that do not share joints are never combined; its smallest pivot over the
largest must exceed 1e-5 (else the QR decides). Otherwise (redundant closures, idle
modes), a Householder QR with column pivoting of [K; U]ᵀ, the closure rows first: the
rank of K, then of U N (N a basis of ker K), T = N (U N)⁺ as least-norm solutions, and
the idle modes as ker [K; U]. Ranks are decided at the reference's threshold (1e-9 of
the largest pivot); a pivot within two orders of magnitude of it hands the sample to the
reference.

The closure solve. With an LU at the previous sample (no idle modes, so the closed
configuration at given coordinates does not depend on where the solve starts), the
prediction is second order, q ⊕ (v + v̇ dt / 2) dt, and Newton's steps reuse the
previous sample's LU (the chord method) while they contract the residual fourfold, the
exact Newton matrix after that: the converged configuration is the reference's to the
closure tolerance (1e-12). With idle modes, exactly the reference's iteration: the
first-order prediction and the exact Newton matrix factorized at every step (least-norm
steps of another matrix would move the idle modes, whose positions only the prediction
carries).

Handed to the reference: a sample whose closure solve does not converge to 1e-12 in 50
steps, whose largest tree step is within 1e-9 of MAX_JUMP (bounded above for the
quaternion joints), whose ranks are ambiguous or short, whose idle modes number more
than at the start or have an inertia within 1e-4 of the massless threshold, or whose
results are not finite: :func:`loopdyn.mechanism.dynamics.inverse_sample` after
:func:`loopdyn.mechanism.kinematics.solve_positions` computes it (and raises its
errors), and the run goes on compiled from there.

Supported: Pinocchio's revolute joints (RX, RY, RZ, RevoluteUnaligned), continuous ones
(RUBX, RUBY, RUBZ, RevoluteUnboundedUnaligned: cos, sin), prismatic ones (PX, PY, PZ,
PrismaticUnaligned), Spherical, FreeFlyer and Translation; point, weld and hinge
closures; joint or task coordinates; idle modes with mass, massless, or some of each.
Another joint (planar, spherical ZYX, universal, helical, mimic, composite) makes
:func:`can_run_fast` False, and :func:`inverse_trajectory_fast` runs the reference.

Not bitwise the reference: QR and LU against its SVDs, the chord and the second-order
prediction, so results agree to rounding and to the closure tolerance (φ within 1.4e-12
of the largest effort on the tests' cases, most within 1e-14). ``idle_force`` is
expressed in another orthonormal basis of the idle modes (its norm per sample is the
reference's).
"""

from __future__ import annotations

import itertools
import sys

import numpy as np
import pinocchio as pin

from ..defaults import DEFAULT_MAX_CONDITION, LIMIT_SLACK
from ..dynamics import compiled
from ..dynamics.packing import Pack, places
from ..errors import JointLimitError, LoopdynError
from ..spatial import Array
from .dynamics import (
    MechanismInverse,
    SampleEfforts,
    conditioning_of,
    coordinate_rank,
    external_forces,
    inverse_trajectory,
    trajectory_sample,
)
from .closed_legs import closed_legs
from .fast_model import FastModel, can_run_fast, fast_model, kernels  # noqa: F401 (its API)
from .idle import RTOL, has_inertia, is_coupled, is_stiff
from .kinematics import Scratch, shaping
from .model import Mechanism, position_limits
from .packing import BLOCK_FLOATS, BLOCK_INTS, RUN_FLOATS, RUN_INTS

BLOCK = 1024  # samples per block: bounds the work buffers


class _Block:
    """The work arrays of one block of samples (two alternate when the chain of the next
    block runs while the efforts of this one are computed)."""

    def __init__(self, nb: int, nv: int, n_u: int, dmax: int, m_lu: int) -> None:
        # the kernels' block buffers (packing): per sample v̇, T, the idle basis, the LU of
        # [K; U] when square (LB, its row order RB, KB), τ, the idle force
        self.BF = Pack(BLOCK_FLOATS, float, {
            "VD": (nb, nv), "TB": (nb, nv, n_u), "NB": (nb, nv, dmax),
            "LB": (nb, m_lu, m_lu), "tau": (nb, nv), "idle": (nb, dmax)})
        self.BI = Pack(BLOCK_INTS, np.int64, {
            "RB": (nb, m_lu), "KB": (nb,), "nid": (nb,), "out": (2,), "skip": (nb,),
            "flag": (nb,)})
        self.VD, self.TB, self.NB, self.LB, self.tau, self.idle = (
            self.BF[n] for n in BLOCK_FLOATS)
        self.RB, self.KB, self.nid, self.out, self.skip, self.flag = (
            self.BI[n] for n in BLOCK_INTS)
        self.base = self.stop = 0
        self.before: tuple = ()
        self.segments: list[tuple[int, int]] = []  # [a, b): samples the chain computed
        self.refs: dict[int, Array] = {}  # idle forces of the samples the reference did
        self.Ts: dict[int, Array] = {}  # and their T
        self.error: LoopdynError | None = None  # the reference's error, at self.stop


BLOCK_BYTES = 64 * 2**20  # a block's work buffers at most (two blocks when pipelined)


def block_bound(nv: int, n_u: int, dmax: int, n_k: int) -> int:
    """The most samples a block may hold for its work buffers (:class:`_Block`: per
    sample the tree's v̇ and τ, T, the idle basis, the LU of [K; U]) to stay within
    :data:`BLOCK_BYTES`: memory linear in the samples, whatever the model."""
    m = n_k + n_u
    per_sample = 8 * (3 * nv + nv * n_u + nv * dmax + dmax + m * m + m + 4)
    return max(1, BLOCK_BYTES // per_sample)


def inverse_trajectory_fast(mech: Mechanism, t: Array, u: Array, udot: Array, uddot: Array,
                            *, q_start: Array, weights: Array | None = None,
                            max_condition: float | None = DEFAULT_MAX_CONDITION,
                            wrench: tuple[int, Array] | None = None,
                            source: object | None = None, block: int | None = None,
                            threads: int | None = None, rule: bool = True,
                            efforts: bool = True, closed_forms: bool = True,
                            idle: str = "passive", idle_rtol: float | None = RTOL
                            ) -> MechanismInverse:
    """:func:`loopdyn.mechanism.dynamics.inverse_trajectory`, compiled (see the module
    docstring): the same arguments, result and errors. ``block``: samples per block
    (default: a quarter of the run, between 256 and ``BLOCK``); ``threads``: threads
    (default: the cores; with two or more, the closure solves of a block run while the
    efforts of the previous one are computed). Neither changes the results, to the bit.
    ``rule=False`` leaves the conditioning rule and the joint limits out (``condition``
    None): for a caller
    that applies its own, as the Stewart engine does when it follows general legs
    with this engine (:func:`loopdyn.dynamics.legs.leg_joints`); ``efforts=False``
    the closure solve only (``q`` and ``v``; ``phi`` NaN but at samples the reference
    took), for a caller that needs the tree's positions alone (the same caller).
    ``closed_forms``: the solve starts from the Stewart legs' closed forms where the
    mechanism has such legs and no idle modes (:mod:`loopdyn.mechanism.closed_legs`;
    False: from the prediction alone, as the tests compare). ``idle="held"`` (the idle
    modes at rest) runs the reference where there are idle modes, and so do passive
    idle modes with inertia that feel damping or springs, or that couple inertially to
    the driven motions (the reference integrates them between the samples to
    ``idle_rtol``, :mod:`loopdyn.mechanism.idle`: :func:`integrated_idle`). Free, decoupled
    ones (a rod's spin) the kernels carry by explicit Euler on the samples, as the
    reference does with ``idle_rtol=None``.

    Raises:
        WorkspaceError, BranchLostError, SingularConfigurationError, TrajectoryError:
            as the reference, naming the same sample.
    """
    fm = fast_model(mech)
    if fm is None:
        return inverse_trajectory(mech, t, u, udot, uddot, q_start=q_start, weights=weights,
                                  max_condition=max_condition, wrench=wrench,
                                  source=source, idle=idle, idle_rtol=idle_rtol)
    from .trajectory import checked_samples

    t, u, ud, udd, weights = checked_samples(mech, t, u, udot, uddot, weights, source)
    c = np.ascontiguousarray
    n = len(t)
    tkn = kernels(n)
    n_u, nv, nq, n_a = fm.n_u, fm.nv, fm.nq, fm.n_a
    w = np.ones(n_a) if weights is None else np.asarray(weights, dtype=float)
    winv = c(1.0 / w)
    if threads is None:
        threads = compiled.threads() if compiled.is_jit(tkn.chain) else 1
    nthreads = max(1, int(threads))
    if block is None:
        block = min(BLOCK, max(256, -(-n // 4)), block_bound(nv, n_u, fm.dmax, fm.n_k))
    block = max(1, int(block))
    edges = list(range(0, n, block)) + [n]
    blocks = list(itertools.pairwise(edges))
    pipelined = nthreads > 1 and len(blocks) > 1
    workers = nthreads - 1 if pipelined else nthreads  # for the RNEA and the efforts
    idle_full: Array | None = None
    width = 0
    nb = min(block, max(n, 1))
    scratch = [Scratch.of(mech), Scratch.of(mech)]  # (the chain's thread, this one)
    dmax, short = _start_shape(fm, mech, scratch[1], q_start)
    if dmax and (len(mech.springs[0]) or idle != "passive" or (
            idle_rtol is not None and integrated_idle(mech, scratch[1], q_start))) or \
            short and coordinate_rank(mech, scratch[1], q_start) is not None:
        # the kernels' idle modes move by their own dynamics, without springs, explicitly
        # on the samples, and their coordinates fix as many freedoms as there are of
        # them: else the reference
        return inverse_trajectory(mech, t, u, ud, udd, q_start=q_start, weights=weights,
                                  max_condition=max_condition, wrench=wrench, source=source,
                                  idle=idle, idle_rtol=idle_rtol)
    m_rows = fm.n_k + n_u
    m_lu = m_rows if m_rows == nv else 0
    bufs = [_Block(nb, nv, n_u, dmax, m_lu) for _ in range(2 if pipelined else 1)]
    # the kernels' run buffers (packing): the samples, the chain's state (the last
    # sample's q, v, v̇, [t, 1 if any] and the factorization of its [K; U]), the outputs
    # the coordinates the closed forms give (the Stewart legs and their platform), per
    # sample, where the mechanism has such legs
    legs = closed_legs(mech, q_start) if closed_forms and dmax == 0 else None
    guess_at = np.zeros(0, dtype=np.int64) if legs is None else legs.q_at
    guess = (n, 0) if legs is None else legs.guess(u, q_start)
    RF = Pack(RUN_FLOATS, float, {
        "t": t, "u": u, "ud": ud, "udd": udd, "state_q": np.asarray(q_start, dtype=float).reshape(nq),
        "state_v": (nv,), "state_vd": (nv,), "state": (2,), "B": (m_rows, nv),
        "ftau": (m_rows,), "AL": (m_rows, m_rows) if m_rows == nv else (0, 0),
        "Q": (n, nq), "V": (n, nv), "winv": winv, "phi": (n, n_a), "guess": guess})
    RI = Pack(RUN_INTS, np.int64, {"perm": (m_rows,), "rowp": (m_rows,), "finfo": (4,),
                                   "guess_at": guess_at})
    P = places(fm.MF, fm.MI, RF, RI, bufs[0].BF, bufs[0].BI)
    MFb, MIb, RFb, RIb = fm.MF.buffer, fm.MI.buffer, RF.buffer, RI.buffer
    Q, V, phi = RF["Q"], RF["V"], RF["phi"]
    if not efforts:
        phi[...] = np.nan
    cond = conditioning_of(mech, scratch[1], t, u, q_start, max_condition, lambda i: Q[i]) \
        if rule else None
    limits = position_limits(mech.model)
    sq, sv, svd, st, finfo = (RF["state_q"], RF["state_v"], RF["state_vd"], RF["state"],
                              RI["finfo"])

    def run_chain(blk: _Block, base: int, stop: int) -> None:
        """The chain over [base, stop), the reference for the samples it hands back; a
        reference error ends the block there (raised once the samples before it are
        done)."""
        blk.base, blk.stop, blk.error = base, stop, None
        blk.before = (sq.copy(), sv.copy(), svd.copy(), float(st[0]) if st[1] else None)
        blk.segments, blk.refs, blk.Ts = [], {}, {}
        blk.skip[:] = 0
        i = base
        while i < stop:
            k = tkn.chain(MFb, MIb, RFb, RIb, blk.BF.buffer, blk.BI.buffer, P, i, stop, base)
            blk.segments.append((i, k))
            if k >= stop:
                return
            try:
                res = hand_back(mech, scratch[0], t, u, ud, udd, k, weights, source,
                                (sq, sv, svd, st, finfo), wrench)
            except LoopdynError as err:
                blk.error, blk.stop = err, k
                return
            Q[k], V[k], blk.VD[k - base] = res.q, res.v, res.vdot
            phi[k] = res.phi
            blk.refs[k] = res.idle_force
            blk.Ts[k] = res.T
            blk.nid[k - base] = 0
            blk.skip[k - base] = 1
            i = k + 1

    def finish(blk: _Block) -> None:
        """RNEA and efforts of the block's chain samples, the reference for any the
        efforts flag (in order: the first error raised), then the chain's own error; the
        conditioning rule on the samples before any error (the first in time is
        raised)."""
        if not efforts:  # the positions only
            if blk.error is not None:
                raise blk.error
            return
        try:
            _finish(blk)
        except LoopdynError as err:
            i = getattr(err, "index", None)
            conditioned(blk, blk.base if i is None else max(blk.base, min(i, blk.stop)))
            raise
        conditioned(blk, blk.stop)
        if blk.error is not None:
            raise blk.error

    def conditioned(blk: _Block, done: int) -> None:
        """The joint limits and the conditioning rule on the block's samples [base,
        done), the first in time raised."""
        for j, T in blk.Ts.items():
            if j < done:
                blk.TB[j - blk.base] = T
        if cond is None:
            return
        hit = limits.first_row_past(Q[blk.base:done], LIMIT_SLACK)
        upto = done if hit is None else blk.base + hit[0]
        cond.check(t, blk.TB[:upto - blk.base], blk.base, source, tkn.modes)
        if hit is not None:
            raise JointLimitError(float(t[upto]), limits.message(Q[upto], hit[1]),
                                  index=upto, source=source)

    def _finish(blk: _Block) -> None:
        base = blk.base
        for a, b in blk.segments:
            if b <= a:
                continue
            lo, hi = a - base, b - base
            pin.rneaInParallel(min(workers, fm.pool.size()), fm.pool, Q[a:b].T, V[a:b].T,
                               blk.VD[lo:hi].T, blk.tau[lo:hi].T)
            iv, iq, k_s, q0_s = mech.springs
            if len(iv):  # the joints' springs (Mechanism.spring_force)
                blk.tau[lo:hi, iv] += k_s * (Q[a:b][:, iq] - q0_s)
            if wrench is not None:
                for j in range(a, b):
                    blk.tau[j - base] -= external_forces(mech, scratch[1], Q[j], wrench)

            def task(x: int, y: int, a: int = a) -> None:
                tkn.efforts(MFb, MIb, RFb, RIb, blk.BF.buffer, blk.BI.buffer, P, a + x, a + y,
                            base)

            if workers > 1 and b - a >= 128:
                compiled.in_threads(task, b - a, count=workers)
            else:
                task(0, b - a)
            for j in (np.flatnonzero(blk.flag[lo:hi]) + a).tolist():
                if j == base:
                    q_p, v_p, vd_p, t_p = blk.before
                else:
                    q_p, v_p, vd_p, t_p = Q[j - 1], V[j - 1], blk.VD[j - 1 - base], float(t[j - 1])
                res = trajectory_sample(mech, scratch[1], t, u, ud, udd, j, q_p, v_p, vd_p,
                                        t_p, weights, source, wrench)
                phi[j] = res.phi
                blk.refs[j] = res.idle_force
                blk.Ts[j] = res.T

    with np.errstate(all="ignore"):
        pool = None
        if pipelined:
            from concurrent.futures import ThreadPoolExecutor

            pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="loopdyn-chain")
        try:
            pending = None
            if pool is not None:
                pending = pool.submit(run_chain, bufs[0], *blocks[0])
            for b, (base, stop) in enumerate(blocks):
                blk = bufs[b % len(bufs)]
                if pending is not None:
                    pending.result()
                    pending = None
                    if pool is not None and blk.error is None and b + 1 < len(blocks):
                        pending = pool.submit(run_chain, bufs[(b + 1) % 2], *blocks[b + 1])
                else:
                    run_chain(blk, base, stop)
                try:
                    finish(blk)
                finally:
                    if pending is not None and sys.exc_info()[0] is not None:
                        pending.result()  # let the next block's chain end before raising
                end = blk.stop - base
                m = int(blk.nid[:end].max()) if end > 0 else 0
                extra = max((len(f) for f in blk.refs.values()), default=0)
                if efforts and (m or extra):  # (the reference's at most dmax too)
                    if idle_full is None:
                        idle_full = np.zeros((n, dmax))
                    idle_full[base:stop] = np.where(
                        np.arange(dmax)[None, :] < blk.nid[:stop - base, None],
                        blk.idle[:stop - base], 0.0)
                    for j, f in blk.refs.items():
                        idle_full[j] = 0.0
                        idle_full[j, :len(f)] = f
                    width = max(width, m, extra)
        finally:
            if pool is not None:
                pool.shutdown(wait=True)
    idle_arr = np.zeros((n, 0)) if idle_full is None else idle_full[:, :width].copy()
    return MechanismInverse(t.copy(), phi, Q, V, idle_arr, bool(n and n_a != n_u),
                            None if cond is None else cond.values)


def hand_back(mech: Mechanism, s: Scratch, t: Array, u: Array, ud: Array, udd: Array,
              k: int, weights: Array | None, source: object | None,
              state: tuple[Array, ...], wrench: tuple[int, Array] | None = None,
              idle_rtol: float | None = None, rank: int | None = None) -> SampleEfforts:
    """Sample k, which the chain handed back, by the reference from the chain's state
    (``state``: its q, v, v̇, [t, 1 if any] and factorization info, as
    :func:`tree_kernels.chain` carries them), and the chain's state moved on to it (no
    factorization to reuse). An error of the reference leaves the state as it was.
    ``idle_rtol``, ``rank``: as :func:`loopdyn.mechanism.dynamics.trajectory_sample`.

    Raises:
        WorkspaceError, BranchLostError, SingularConfigurationError, TrajectoryError:
            as :func:`loopdyn.mechanism.dynamics.trajectory_sample`.
    """
    sq, sv, svd, st, finfo = state
    res = trajectory_sample(mech, s, t, u, ud, udd, k, sq.copy(), sv.copy(), svd.copy(),
                            float(st[0]) if st[1] else None, weights, source, wrench,
                            idle_rtol=idle_rtol, rank=rank)
    sq[:], sv[:], svd[:] = res.q, res.v, res.vdot
    st[0], st[1] = t[k], 1.0
    finfo[0] = 0  # no factorization at the reference's sample
    return res


def integrated_idle(mech: Mechanism, s: Scratch, q_start: Array) -> bool:
    """Whether the idle modes at ``q_start`` have inertia and either feel damping or
    springs or couple inertially to the driven motions (:mod:`loopdyn.mechanism.idle`:
    the reference integrates them; the kernels' explicit Euler on the samples is for
    free, decoupled ones, such as rods' spins); a singular start: no (the run refuses
    it)."""
    try:
        q = np.asarray(q_start, dtype=float)
        return has_inertia(mech, s, q) and (is_stiff(mech, s, q) or is_coupled(mech, s, q))
    except (LoopdynError, np.linalg.LinAlgError, ValueError):
        return False


def _idle_width(fm: FastModel, mech: Mechanism, s: Scratch, q_start: Array) -> int:
    """The idle modes the work arrays make room for: as many as at the start (a sample
    with more, a singular configuration, goes to the reference)."""
    return _start_shape(fm, mech, s, q_start)[0]


def _start_shape(fm: FastModel, mech: Mechanism, s: Scratch, q_start: Array
                 ) -> tuple[int, bool]:
    """(:func:`_idle_width`, whether the coordinates fix fewer freedoms than there are
    of them at the start: redundant coordinates, or a singular start) from one shaping."""
    try:
        shp = shaping(mech, s, np.asarray(q_start, dtype=float))
    except (LoopdynError, np.linalg.LinAlgError, ValueError):
        return fm.dmax, False
    return min(fm.dmax, shp.idle.shape[1]), shp.rank_UN < shp.UN.shape[0]
