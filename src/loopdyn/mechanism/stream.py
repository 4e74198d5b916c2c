"""Mechanism inverse dynamics one sample at a time, for control loops.

:class:`MechanismStream` computes, sample after sample, what
:func:`loopdyn.mechanism.fast.inverse_trajectory_fast` computes for the whole run (the
same compiled kernels, on the calling thread): each :meth:`~MechanismStream.step`
starts the closure solve from the previous sample's prediction and reuses its
factorization, exactly as the batched engine does between consecutive samples, so a
stream fed a trajectory gives the batched efforts (to rounding; on the tests' models to
the bit). Everything the kernels need (tables, work arrays, the factorization, the
Pinocchio data) is made once, in the constructor; on the Python side a step allocates
only its result.

A sample the kernels hand back (a borderline rank, a slow closure solve, …) is computed
by the reference (:func:`loopdyn.mechanism.dynamics.trajectory_sample`), as in the
batched engine; a model the compiled engine does not support runs the reference for
every sample, and so do idle modes with inertia that feel damping or springs or couple
to the driven motions (:func:`~loopdyn.mechanism.fast.integrated_idle`): each step
integrates them from the last good sample to the step's time, sub-stepped and
error-controlled (:mod:`loopdyn.mechanism.idle`), as the batched engine does between
samples. A step that fails raises the reference's error, naming the sample (its
0-based count in the stream) and time, and leaves the stream at the last good sample:
the next step goes on from there.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..defaults import DEFAULT_MAX_CONDITION, LIMIT_SLACK, MAX_MAGNITUDE
from ..dynamics.packing import Pack, places
from ..errors import JointLimitError, LoopdynError, TrajectoryError
from ..spatial import Array
from .dynamics import coordinate_rank, integrates_idle, start_conditioning
from .fast import FastModel, _Block, _idle_width, fast_model, hand_back, kernels, integrated_idle
from .idle import RTOL
from .kinematics import Scratch
from .model import position_limits
from .packing import RUN_FLOATS, RUN_INTS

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
    left on the idle modes, :attr:`condition` the sample's κ. The conditioning rule
    (:mod:`loopdyn.mechanism.conditioning`, bound ``max_condition``) holds step by step:
    a step past the bound, or in another working mode than the step before (a
    singularity crossed between them), is refused and the stream stays where it was.
    """

    def __init__(self, asm: Assembled, *, q_start: Array | None = None,
                 weights: Array | None = None,
                 max_condition: float | None = DEFAULT_MAX_CONDITION) -> None:
        mech = asm.mech
        self.mech = mech
        n_a = mech.S.shape[1]
        self.weights = None if weights is None else np.array(weights, dtype=float)
        if self.weights is not None and not (self.weights.shape == (n_a,)
                                             and np.all(self.weights > 0)
                                             and np.all(np.isfinite(self.weights))):
            raise LoopdynError(f"weights must be {n_a} positive numbers, one per actuated "
                               f"joint ({', '.join(mech.actuated)})")
        self.count = 0  # samples done
        q0 = np.array(asm.q_home if q_start is None else q_start, dtype=float)
        model = mech.model
        nq, nv = model.nq, model.nv
        if q0.shape != (nq,):
            raise LoopdynError(f"q_start must have {nq} values, got {q0.shape}")
        self._scratch = Scratch.of(mech)
        # redundant coordinates (a stance's joints): the reference, every step
        self._rank = coordinate_rank(mech, self._scratch, q0)
        self._cond = start_conditioning(mech, self._scratch, q0, max_condition, rank=self._rank)
        self._limits = position_limits(mech.model)
        self.condition = math.nan  # κ of the last good sample
        self._fm: FastModel | None = fast_model(mech)
        # idle modes the kernels do not carry (integrated_idle): each step integrates
        # them from the last good sample (the reference, :mod:`loopdyn.mechanism.idle`)
        self._idle_rtol = RTOL if integrated_idle(mech, self._scratch, q0) else None
        if self._fm is not None and (self._idle_rtol is not None or len(mech.springs[0])
                                     and _idle_width(self._fm, mech, self._scratch, q0)):
            self._fm = None  # (the kernels' idle modes have no springs)
        if self._rank is not None:
            self._fm = None
        if self._fm is None and integrates_idle(mech, self._scratch, q0):
            self._idle_rtol = RTOL  # the reference alone: as its batched runs
        self.n_u = len(mech.act_v) if mech.task is None else len(mech.task_rows)
        self._t_last = -math.inf
        self._idle: Array = np.zeros(0)  # the reference's idle force, or None: the kernels'
        fm = self._fm
        m = 0 if fm is None else fm.n_k + fm.n_u
        winv = np.ascontiguousarray(1.0 / (np.ones(n_a) if weights is None else self.weights))
        # the kernels' run buffers (packing; the reference alone uses only their inputs
        # and state): the one-sample inputs u, u̇, ü (adjacent), and the state, the last
        # good sample's q, v, v̇ and [t, 1 if there is one] (adjacent: one buffer, carried
        # in place by the chain), with a copy of the one before
        n_u = self.n_u
        RF = Pack(RUN_FLOATS, float, {
            "t": (1,), "u": (1, n_u), "ud": (1, n_u), "udd": (1, n_u), "state_q": q0,
            "state_v": (nv,), "state_vd": (nv,), "state": (2,), "B": (m, nv), "ftau": (m,),
            "AL": (m, m) if m == nv else (0, 0), "Q": (1, nq), "V": (1, nv), "winv": winv,
            "phi": (1, n_a), "guess": (1, 0)})
        RI = Pack(RUN_INTS, np.int64, {"perm": (m,), "rowp": (m,), "finfo": (4,),
                                       "guess_at": (0,)})
        at = RF.places[:, 0]
        i_u, i_q = RUN_FLOATS.index("u"), RUN_FLOATS.index("state_q")
        self._in = RF.buffer[at[i_u]:at[i_u] + 3 * n_u].reshape(3, 1, n_u)
        self._u, self._ud, self._udd = self._in
        self._state = RF.buffer[at[i_q]:at[i_q] + nq + 2 * nv + 2]
        self._before = self._state.copy()
        self._sq, self._sv, self._svd, self._st = (RF[n] for n in (
            "state_q", "state_v", "state_vd", "state"))
        self._t = RF["t"]
        self._finfo = RI["finfo"]  # the chain's factorization: 0 none
        self._Q, self._V, self._phi = RF["Q"], RF["V"], RF["phi"]
        if fm is None:
            return
        self._blk = blk = _Block(1, nv, fm.n_u, _idle_width(fm, mech, self._scratch, q0),
                                 m if m == nv else 0)
        data = model.createData()
        tkn = kernels(1)  # (the build made at install when there is one: no numba import)
        self._chain, self._efforts, self._rnea = tkn.chain, tkn.efforts, pin.rnea
        self._springs = mech.springs
        self._modes = tkn.modes
        self._chain_args = (fm.MF.buffer, fm.MI.buffer, RF.buffer, RI.buffer, blk.BF.buffer,
                            blk.BI.buffer, places(fm.MF, fm.MI, RF, RI, blk.BF, blk.BI),
                            0, 1, 0)
        # the efforts take τ in the block's buffer, copied from where Pinocchio's RNEA
        # leaves it (data.tau, a view: Pinocchio never reallocates it)
        self._tau_in, self._tau = data.tau, blk.tau[0]
        self._rnea_args = (model, data, self._Q[0], self._V[0], blk.VD[0])

    @property
    def q(self) -> Array:
        """The tree's configuration at the last good sample (the start before any)."""
        return self._sq.copy()

    @property
    def v(self) -> Array:
        """The tree's velocity at the last good sample."""
        return self._sv.copy()

    @property
    def idle_force(self) -> Array:
        """What is left on the idle modes at the last good sample (see
        :class:`loopdyn.mechanism.dynamics.MechanismInverse`)."""
        if self._idle is None:
            blk = self._blk
            return blk.idle[0, :blk.nid[0]].copy()
        return self._idle.copy()

    def step(self, t: float, u: Array, ud: Array, udd: Array) -> Array:
        """The actuator efforts of this sample (a new array, one per actuated joint).

        Raises:
            LoopdynError: an input of the wrong length or not finite, or a time not
                after the last (the stream is left as it was).
            WorkspaceError, BranchLostError, SingularConfigurationError, TrajectoryError:
                the sample cannot be followed (the stream stays at the last good one).
        """
        number = self.count + 1  # as the engines' errors number it
        try:
            t = float(t)
        except (TypeError, ValueError):
            raise LoopdynError(f"sample {number}: time {t!r} is not a number") from None
        if not self._t_last < t < math.inf:
            raise LoopdynError(f"sample {number}: time {t!r} does not come after the "
                               f"last ({self._t_last!r})" if self.count else
                               f"sample 1: time {t!r} is not finite")
        n = self.n_u
        try:
            if len(u) != n or len(ud) != n or len(udd) != n:
                raise ValueError
            self._u[0], self._ud[0], self._udd[0] = u, ud, udd
        except (TypeError, ValueError):
            self._refuse(u, ud, udd)
        if not np.abs(self._in).max(initial=0.0) <= MAX_MAGNITUDE:
            raise LoopdynError(f"sample {number}: u, ud or udd is not finite, or beyond "
                               f"{MAX_MAGNITUDE:g} in size")
        self._t[0] = t
        np.copyto(self._before, self._state)
        if self._fm is None:
            return self._by_reference(t)
        if self._chain(*self._chain_args) < 1:  # handed back: the reference
            return self._by_reference(t)
        self._rnea(*self._rnea_args)
        np.copyto(self._tau, self._tau_in)
        if len(self._springs[0]):  # the joints' springs (Mechanism.spring_force)
            iv, iq, k_s, q0_s = self._springs
            self._tau[iv] += k_s * (self._Q[0][iq] - q0_s)
        self._efforts(*self._chain_args)
        if self._blk.flag[0]:  # the efforts' rank is the reference's to decide: the
            np.copyto(self._state, self._before)  # sample again from the last good one
            return self._by_reference(t)
        self._conditioned(t, self._blk.TB, self._modes)
        self._idle = None
        return self._done(t, self._phi[0].copy())

    def _conditioned(self, t: float, T: Array, kernel=None) -> None:
        """The joint limits and the conditioning rule (:mod:`loopdyn.mechanism.
        conditioning`) on this sample (T (1, nv, n_u)); refused, the stream goes back to
        the last good one."""
        try:
            past = self._limits.first_past(self._sq, LIMIT_SLACK)
            if past is not None:
                raise JointLimitError(t, self._limits.message(self._sq, past),
                                      index=self.count)
            self.condition = self._cond.one(t, T, self.count, kernel)
        except LoopdynError:
            np.copyto(self._state, self._before)
            self._finfo[0] = 0  # (the factorization is this sample's)
            raise

    def _refuse(self, u: object, ud: object, udd: object):
        """Raise the error that says what is wrong with these inputs."""
        for name, x in (("u", u), ("ud", ud), ("udd", udd)):
            if np.shape(x) != (self.n_u,):
                raise LoopdynError(f"sample {self.count + 1}: {name} must have {self.n_u} "
                                   f"value{'s' * (self.n_u != 1)}, got shape {np.shape(x)}")
        raise LoopdynError(f"sample {self.count + 1}: u, ud and udd must be numbers")

    def _by_reference(self, t: float) -> Array:
        """This sample by the reference from the last good one (the kernels handed it
        back, or the model is not theirs); the stream moves on to it, or, on an error,
        stays."""
        if not math.isfinite(self._in.sum()):  # (why the kernels would hand it back)
            raise LoopdynError(f"sample {self.count + 1}: u, ud or udd is not finite")
        try:
            res = hand_back(self.mech, self._scratch, self._t, self._u, self._ud, self._udd,
                            0, self.weights, None,
                            (self._sq, self._sv, self._svd, self._st, self._finfo),
                            idle_rtol=self._idle_rtol, rank=self._rank)
        except TrajectoryError as err:
            raise err.at(self.count, None) from None
        self._conditioned(t, res.T[None])
        self._idle = res.idle_force
        return self._done(t, res.phi)

    def _done(self, t: float, phi: Array) -> Array:
        self.count += 1
        self._t_last = t
        return phi
