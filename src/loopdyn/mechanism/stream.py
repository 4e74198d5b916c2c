"""Mechanism inverse dynamics one sample at a time, for control loops.

:class:`MechanismStream` computes, sample after sample, what
:func:`loopdyn.mechanism.fast.inverse_trajectory_fast` computes for the whole run (the
same compiled kernels, on the calling thread): each :meth:`~MechanismStream.step`
starts the closure solve from the previous sample's prediction and reuses its
factorization, exactly as the batched engine does between consecutive samples, so a
stream fed a trajectory gives the batched efforts (to rounding; on the tests' models to
the bit). Everything the kernels need (tables, work arrays, the factorization, the
Pinocchio data) is made once, in the constructor; a step allocates only its result.

A sample the kernels hand back (a borderline rank, a slow closure solve, …) is computed
by the reference (:func:`loopdyn.mechanism.dynamics.trajectory_sample`), as in the
batched engine; a model the compiled engine does not support runs the reference for
every sample. A step that fails raises the reference's error, naming the sample (its
0-based count in the stream) and time, and leaves the stream at the last good sample:
the next step goes on from there.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..errors import LoopdynError, TrajectoryError
from ..spatial import Array
from .dynamics import SampleEfforts, trajectory_sample
from .fast import FastModel, _Block, _idle_width, fast_model, hand_back, kernels
from .kinematics import Scratch

if TYPE_CHECKING:
    from .loading import Assembled


class MechanismStream:
    """Efforts of a mechanism one sample at a time: the assembly branch followed from
    the assembled home (or ``q_start``), at rest.

    >>> stream = MechanismStream(mechanism.load("delta.xml", task=Task("tcp", "xyz")))
    >>> phi = stream.step(t, u, ud, udd)   # efforts of the actuated joints, in order

    ``u``, ``ud``, ``udd``: the independent coordinates (actuated joints, or the task's
    masked pose) and their rates and accelerations, as one row of
    :func:`loopdyn.mechanism.inverse`'s inputs; ``t`` [s] the sample's time (increasing:
    the closure solve's prediction is over t - t_previous). After a step, :attr:`q`,
    :attr:`v` are the tree's configuration and velocity, :attr:`idle_force` what is
    left on the idle modes.
    """

    def __init__(self, asm: Assembled, *, q_start: Array | None = None,
                 weights: Array | None = None) -> None:
        mech = asm.mech
        self.mech = mech
        self.weights = None if weights is None else np.asarray(weights, dtype=float)
        self.count = 0  # samples done
        q0 = np.array(asm.q_home if q_start is None else q_start, dtype=float)
        model = mech.model
        if q0.shape != (model.nq,):
            raise LoopdynError(f"q_start must have {model.nq} values, got {q0.shape}")
        self._scratch = Scratch.of(mech)
        self._fm: FastModel | None = fast_model(mech)
        n_a = mech.S.shape[1]
        self.n_u = (len(mech.act_v) if mech.task is None else len(mech.task_rows))
        # the state: the last sample's q, v, v̇ and time (None before the first)
        self.q, self.v, self._vd = q0, np.zeros(model.nv), np.zeros(model.nv)
        self._t_prev: float | None = None
        self.idle_force = np.zeros(0)
        # one-sample inputs, as the kernels take them
        self._t = np.zeros(1)
        self._in = np.zeros((3, 1, self.n_u))  # u, u̇, ü as the kernels take them
        self._u, self._ud, self._udd = self._in
        fm = self._fm
        if fm is None:
            return
        nv, nq, m = fm.nv, fm.nq, fm.n_k + fm.n_u
        self._dmax = _idle_width(fm, mech, self._scratch, q0)
        self._blk = _Block(1, nv, fm.n_u, self._dmax, m if m == nv else 0)
        self._Q, self._V, self._phi = np.empty((1, nq)), np.empty((1, nv)), np.empty((1, n_a))
        self._winv = np.ascontiguousarray(
            1.0 / (np.ones(n_a) if weights is None else self.weights))
        # the chain's state, as fast.inverse_trajectory_fast keeps it between samples
        self._sq, self._sv, self._svd = q0.copy(), np.zeros(nv), np.zeros(nv)
        self._st = np.zeros(2)
        self._F = (np.empty((m, nv)), np.zeros(m, dtype=np.int64), np.zeros(m),
                   np.empty((m, m) if m == nv else (0, 0)), np.zeros(m, dtype=np.int64),
                   np.zeros(4, dtype=np.int64))
        self._data = model.createData()
        tkn = kernels(1)  # (the build made at install when there is one: no numba import)
        blk = self._blk
        self._chain, self._efforts, self._rnea, self._model = tkn.chain, tkn.efforts, \
            pin.rnea, model
        self._chain_args = (*fm.tables, self._t, self._u, self._ud, self._udd, self._sq,
                            self._sv, self._svd, self._st, *self._F, self._Q, self._V,
                            blk.VD, blk.TB, blk.NB, blk.LB, blk.RB, blk.KB, blk.nid, blk.out,
                            0, 1, 0)
        self._effort_args = (blk.TB, blk.NB, blk.LB, blk.RB, blk.KB, fm.colp, fm.segs,
                             fm.srow, fm.last, blk.nid, blk.tau, blk.VD, self._V,
                             fm.armature, fm.damping, fm.act_v, fm.gear, self._winv,
                             blk.skip, self._phi, blk.idle, blk.flag, 0, 1, 0)

    def step(self, t: float, u: Array, ud: Array, udd: Array) -> Array:
        """The actuator efforts of this sample (a new array, one per actuated joint).

        Raises:
            LoopdynError: an input of the wrong length or not finite, or a time not
                after the last (the stream is left as it was).
            WorkspaceError, BranchLostError, SingularConfigurationError, TrajectoryError:
                the sample cannot be followed (the stream stays at the last good one).
        """
        t = float(t)
        if not math.isfinite(t) or (self._t_prev is not None and not t > self._t_prev):
            raise LoopdynError(f"sample {self.count}: time {t!r} does not come after the "
                               f"last ({self._t_prev!r})")
        self._t[0] = t
        n_u = self.n_u
        for name, x in (("u", u), ("ud", ud), ("udd", udd)):
            if np.shape(x) != (n_u,):
                raise LoopdynError(f"sample {self.count}: {name} must have {n_u} "
                                   f"value{'s' * (n_u != 1)}, got shape {np.shape(x)}")
        try:
            self._u[0], self._ud[0], self._udd[0] = u, ud, udd
        except (ValueError, TypeError):
            raise LoopdynError(f"sample {self.count}: u, ud and udd must be numbers") \
                from None
        if not math.isfinite(self._in.sum()):
            raise LoopdynError(f"sample {self.count}: u, ud or udd is not finite")
        if self._fm is None:
            res = self._reference()
            self._keep(res.q, res.v, res.vdot, t)
            return self._done(res.phi, res.idle_force)
        return self._compiled(t)

    def _compiled(self, t: float) -> Array:
        """One sample on the compiled kernels (the reference where they hand it back)."""
        blk = self._blk
        if self._chain(*self._chain_args) < 1:  # handed back: the reference
            self._F[5][0] = 0  # (the chain's factorization is not the last good sample's)
            try:
                res = hand_back(self.mech, self._scratch, self._t, self._u, self._ud,
                                self._udd, 0, self.weights, None,
                                (self._sq, self._sv, self._svd, self._st, self._F[5]))
            except TrajectoryError as err:
                raise err.at(self.count, None) from None
            self._keep(res.q, res.v, res.vdot, t)
            return self._done(res.phi, res.idle_force)
        Q, V, VD = self._Q, self._V, blk.VD
        blk.tau[0] = self._rnea(self._model, self._data, Q[0], V[0], VD[0])
        self._efforts(*self._effort_args)
        if blk.flag[0]:  # the efforts' rank is the reference's to decide
            try:
                res = self._reference()
            except LoopdynError:  # back to the last good sample
                self._sq[:], self._sv[:], self._svd[:] = self.q, self.v, self._vd
                self._st[0], self._st[1] = (0.0, 0.0) if self._t_prev is None \
                    else (self._t_prev, 1.0)
                self._F[5][0] = 0
                raise
            self._keep(Q[0].copy(), V[0].copy(), VD[0].copy(), t)
            return self._done(res.phi, res.idle_force)
        self._keep(Q[0].copy(), V[0].copy(), VD[0].copy(), t)
        return self._done(self._phi[0].copy(), blk.idle[0, :blk.nid[0]].copy())

    def _reference(self) -> SampleEfforts:
        """This sample by the reference, from the stream's last good sample; its errors
        name the stream's sample count."""
        try:
            return trajectory_sample(self.mech, self._scratch, self._t, self._u, self._ud,
                                     self._udd, 0, self.q, self.v, self._vd, self._t_prev,
                                     self.weights, None)
        except TrajectoryError as err:
            raise err.at(self.count, None) from None

    def _keep(self, q: Array, v: Array, vd: Array, t: float) -> None:
        self.q, self.v, self._vd, self._t_prev = q, v, vd, t

    def _done(self, phi: Array, idle: Array) -> Array:
        self.count += 1
        self.idle_force = idle
        return phi
