"""How well a mechanism's independent coordinates determine its motion: one measure,
one rule, for every command on every mechanism.

The measure. The twist-shaping map T (nv, n_u) gives the tree's rates from the
independent coordinates' rates, v = T u̇ (the actuated joints, or the task frame's masked
pose; Sect. 12.2, :func:`loopdyn.mechanism.kinematics.shaping`). Its entries mix units
(a prismatic joint's m/s against a revolute's rad/s), so it is made dimensionless first:
the rows of linear velocities (prismatic joints, the translations of free-flyer and
translation joints) divided by the mechanism's characteristic length L, the columns of
linear coordinates (prismatic actuated joints, the task's x y z) multiplied by it,
T̂ = D_v T D_u. L is the mean length of the tree's links (the distance from a joint to
its parent joint, over the joints where it is not zero; 1 m when there are none).

    κ = σ_max(T̂) / σ_min(T̂_a),

T̂_a the actuated joints' rows of T̂ (the actuators' rates per unit coordinate rate; the
identity when the actuated joints are the coordinates, and κ = ‖T̂‖₂). κ ≥ 1 (T̂_a is
among T̂'s rows), κ ≥ cond(T̂_a), and κ ≥ ‖T̂ T̂_a⁻¹‖₂, the norm of the map from the
actuators' rates to the tree's motion. It grows without bound at every kind of
singularity: where the coordinates stop determining the motion (some tree rate per unit
coordinate rate, σ_max(T̂), grows: a dead point, a leg's serial singularity under a task)
and where the actuators do (σ_min(T̂_a) falls: a parallel singularity, where T itself
stays bounded); the efforts grow with it (φ solves Tᵀ S φ = Tᵀ τ). (A condition number
σ_max/σ_min of T̂ alone would miss a one-coordinate mechanism's dead point: a single
column's is 1.)

The rule. A sample whose κ exceeds ``max_condition`` is refused, naming its time. A
singular configuration crossed *between* two samples, where κ is large only for an
instant, is refused too: T's columns are a basis of the admissible motions that
follows the motion continuously, and det(T̂ᵢ₋₁ᵀ T̂ᵢ) is positive between two nearby
samples of one working mode and changes sign where T passes through a singularity
(det(U N) passes through zero for any continuously followed basis N of ker K); with as
many actuators as task coordinates, det T̂_a (a continuous function of the
configuration, bounded through a parallel singularity) changes sign there too. The
crossing's time is found by bisection between the two samples, each half checked on its
own (a sign that does not change over either half was the basis turning, not a
singularity: not refused).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..errors import SingularConfigurationError
from ..spatial import Array
from .model import Mechanism

ACCURATE = 1e6  # the compiled κ (from the Gram matrix) below this; by the SVD beyond
_LINEAR_JOINTS = {
    "JointModelPX": (0,), "JointModelPY": (0,), "JointModelPZ": (0,),
    "JointModelPrismaticUnaligned": (0,), "JointModelFreeFlyer": (0, 1, 2),
    "JointModelTranslation": (0, 1, 2), "JointModelPlanar": (0, 1),
}


def characteristic_length(mech: Mechanism) -> float:
    """L [m]: the mean distance from a joint of the tree to its parent joint, over the
    joints where it is not zero (1 m when there are none)."""
    model = mech.model
    return mean_length(model.jointPlacements[j].translation for j in range(1, model.njoints))


def mean_length(offsets) -> float:
    """The mean norm of the offsets (3,) that are not zero (1 m when there are none):
    :func:`characteristic_length` from a tree's joint offsets."""
    d = [float(np.linalg.norm(x)) for x in offsets]
    d = [x for x in d if x > 1e-9]
    return float(np.mean(d)) if d else 1.0


def linear_velocities(mech: Mechanism) -> Array:
    """(nv,) bool: the tree's velocity coordinates that are linear (m/s)."""
    model = mech.model
    out = np.zeros(model.nv, dtype=bool)
    for j in range(1, model.njoints):
        for k in _LINEAR_JOINTS.get(model.joints[j].shortname(), ()):
            out[model.idx_vs[j] + k] = True
    return out


def scales(mech: Mechanism) -> tuple[Array, Array]:
    """(D_v (nv,), D_u (n_u,)): T̂ = D_v T D_u is dimensionless."""
    L = characteristic_length(mech)
    linear = linear_velocities(mech)
    rows = np.where(linear, 1.0 / L, 1.0)
    if mech.task is not None:
        cols = np.where(mech.task_rows < 3, L, 1.0)
    else:
        cols = np.where(linear[mech.act_v], L, 1.0)
    return rows, cols


class Conditioning:
    """The rule along a run's samples, block after block: :meth:`check` each block's T
    in order; ``values`` keeps κ of every sample checked.

    ``T_start``: T at the configuration the run starts from (its home), compared with
    the first sample's (None: the comparison starts at the first sample). ``locate(i,
    frac, q_guess)`` gives (q, T) at the fraction ``frac`` of the way from sample i - 1
    (or the start, for i = 0) to sample i, the closure solved from ``q_guess`` (None:
    sample i - 1's configuration), or None where it cannot be computed (counted as the
    singular side); it is called only where a sign changes.
    """

    def __init__(self, mech: Mechanism, n: int, max_condition: float | None,
                 locate: Callable[[int, float, Array | None], tuple[Array, Array] | None]
                 | None = None, T_start: Array | None = None,
                 rank: int | None = None) -> None:
        rows, cols = scales(mech)
        # with task coordinates, the actuated joints' rows of T too: T_a (n_a, n_u)
        self._setup(rows, cols, np.asarray(mech.act_v) if mech.task is not None else None,
                    n, max_condition, locate, T_start)
        # redundant coordinates (fewer freedoms than coordinates, at every configuration:
        # loopdyn.mechanism.dynamics.coordinate_rank): κ over T's rank (σ_rank of T̂_a),
        # and no comparison of modes (T's null directions have no continuous basis)
        self.rank = rank

    @classmethod
    def measure(cls, rows: Array, cols: Array, act: Array | None) -> Conditioning:
        """κ alone (:meth:`kappa`) for scalings given directly: D_v ``rows`` (nv,), D_u
        ``cols`` (n_u,), ``act`` the actuated joints' rows with task coordinates (None:
        the joints are the coordinates). For a model whose mechanism is not built (a
        Stewart robot's, :func:`loopdyn.kinematics.jacobians.condition`)."""
        self = cls.__new__(cls)
        self._setup(np.asarray(rows, dtype=float), np.asarray(cols, dtype=float),
                    None if act is None else np.asarray(act), 0, None, None, None)
        return self

    def _setup(self, rows: Array, cols: Array, act: Array | None, n: int,
               max_condition: float | None, locate, T_start: Array | None) -> None:
        self.rows, self.cols, self.act = rows, cols, act
        self.square = self.act is not None and len(self.act) == len(self.cols)
        self.act_rows = np.ascontiguousarray(self.act if self.act is not None else
                                             np.zeros(0), dtype=np.int64)
        self.max_condition = max_condition
        self.values = np.full(n, np.nan)
        self.locate = locate
        self.last = None if T_start is None else self.scaled(np.asarray(T_start, float))
        self._one: tuple | None = None  # the stream's buffers (see one)
        self.rank: int | None = None

    def scaled(self, T: Array) -> Array:
        """T̂ = D_v T D_u of T (…, nv, n_u)."""
        return T * self.rows[:, None] * self.cols

    def condition(self, T: Array) -> Array:
        """κ of stacked T (m, nv, n_u): σ_max(T̂), over σ_min(T̂_a) with task
        coordinates."""
        T = np.asarray(T, dtype=float)
        return self._kappa(self.scaled(T))

    def _kappa(self, Th: Array) -> Array:
        if Th.shape[-1] == 0:
            return np.ones(Th.shape[0])
        with np.errstate(divide="ignore", invalid="ignore"):
            k = np.linalg.svd(Th, compute_uv=False)[:, 0]
            if self.act is not None:
                sa = np.linalg.svd(Th[:, self.act], compute_uv=False)
                k = k / (sa[:, -1] if self.rank is None else sa[:, self.rank - 1])
        return np.where(np.isfinite(k), k, np.inf)

    def same_mode(self, A: Array, B: Array) -> Array:
        """Per pair of stacked T̂ (m, nv, n_u): whether no singular configuration lies
        between them (det(Aᵀ B) > 0, and det of the actuated rows of the same sign)."""
        if self.rank is not None:
            return np.ones(len(A), dtype=bool)
        same = np.linalg.det(np.matmul(A.transpose(0, 2, 1), B)) > 0
        if self.square:
            same &= np.linalg.det(A[:, self.act]) * np.linalg.det(B[:, self.act]) > 0
        return same

    def figures(self, T: Array, kernel=None) -> tuple[Array, Array]:
        """(κ (m,), same (m,) bool: sample r in the mode of the one before, the first
        compared with the last sample checked, True when there is none) of stacked T
        (m, nv, n_u), and the last sample becomes T's last. ``kernel``: the compiled
        form (:func:`loopdyn.mechanism.tree_kernels.modes`, T C-contiguous), else this
        module's NumPy."""
        if kernel is not None:
            last = self.last if self.last is not None else np.full(T.shape[1:], np.nan)
            kappa, same = self._compiled(T, last, kernel)
            self.last = last
            return kappa, same
        Th = self.scaled(np.asarray(T, dtype=float))
        kappa = self._kappa(Th)
        if self.last is not None:
            same = self.same_mode(np.concatenate([self.last[None], Th[:-1]]), Th)
        else:
            same = np.concatenate([[True], self.same_mode(Th[:-1], Th[1:])])
        self.last = Th[-1].copy()
        return kappa, same

    def kappa(self, T: Array, kernel=None) -> Array:
        """κ (m,) of stacked T (m, nv, n_u) alone: no comparison of modes, the last
        sample left as it was. ``kernel`` as :meth:`figures`."""
        if kernel is None:
            return self.condition(T)
        return self._compiled(np.ascontiguousarray(T, dtype=float),
                              np.full(T.shape[1:], np.nan), kernel)[0]

    def _compiled(self, T: Array, last: Array, kernel) -> tuple[Array, Array]:
        m = len(T)
        kappa, same = np.empty(m), np.empty(m, dtype=np.int64)
        kernel(T, last, self.rows, self.cols, self.act_rows, 0, m, kappa, same)
        rough = np.flatnonzero(~(kappa < ACCURATE))  # the Gram's κ is not accurate
        if rough.size:
            kappa[rough] = self._kappa(self.scaled(T[rough]))
        return kappa, same.astype(bool)

    def check(self, t: Array, T: Array, first: int, source: object = None, kernel=None
              ) -> None:
        """Samples first, first + 1, … (T (m, nv, n_u), t the whole run's times);
        ``kernel`` as :meth:`figures`.

        Raises:
            SingularConfigurationError: A sample beyond ``max_condition``, or a singular
                configuration between two samples (the first in time), naming its time.
        """
        m = len(T)
        if not m:
            return
        kappa, same = self.figures(T, kernel)
        self.values[first:first + m] = kappa
        limit = np.inf if self.max_condition is None else self.max_condition
        bad = np.flatnonzero(~(kappa <= limit))
        for k in np.flatnonzero(~same).tolist():
            if bad.size and bad[0] < k:
                break
            i = first + k
            when = self._crossing(i, t, self.scaled(np.asarray(T[k], dtype=float)))
            if when is not None:
                where = (f"between sample {i} and sample {i + 1} (t={t[i - 1]:.6g} to "
                         f"{t[i]:.6g} s)" if i else "on the way from the start to sample 1")
                raise SingularConfigurationError(
                    when, f"{where} the motion passes through a singular configuration "
                    "(det T changes sign): no efforts can carry it there", index=i,
                    source=source)
        if bad.size:
            i = first + int(bad[0])
            raise SingularConfigurationError(
                float(t[i]), f"near-singular: the scaled condition number of T "
                f"{kappa[bad[0]]:.3g} exceeds {limit:.3g}", index=i, source=source)

    def one(self, t: float, T: Array, index: int, kernel=None) -> float:
        """One sample (a stream's; T (1, nv, n_u)): κ, after checking it and its mode
        against the last sample's (no bisection: the crossing is named at this sample);
        the last sample stays as it was when this one is refused. ``kernel`` as
        :meth:`figures` (here with no allocation: a control loop's step).

        Raises:
            SingularConfigurationError: As :meth:`check`, naming sample ``index``.
        """
        if kernel is None:
            before = None if self.last is None else self.last.copy()
            kappa_a, same_a = self.figures(T)
            kappa, same = float(kappa_a[0]), bool(same_a[0])
        else:
            if self._one is None:
                self._one = (np.empty(1), np.empty(1, dtype=np.int64),
                             np.full(T.shape[1:], np.nan), np.full(T.shape[1:], np.nan))
            k1, s1, last, before = self._one
            if self.last is not None and self.last is not last:
                np.copyto(last, self.last)
            np.copyto(before, last)
            kernel(T, last, self.rows, self.cols, self.act_rows, 0, 1, k1, s1)
            self.last = last
            kappa, same = float(k1[0]), bool(s1[0])
            if not kappa < ACCURATE:
                kappa = float(self._kappa(self.scaled(T))[0])
        limit = np.inf if self.max_condition is None else self.max_condition
        if not (same and kappa <= limit):
            if kernel is None:
                self.last = before
            else:
                np.copyto(self.last, before)
            if not same:
                raise SingularConfigurationError(
                    t, "since the previous sample the motion passed through a singular "
                    "configuration (det T changed sign): no efforts can carry it there",
                    index=index)
            raise SingularConfigurationError(
                t, f"near-singular: the scaled condition number of T {kappa:.3g} exceeds "
                f"{limit:.3g}", index=index)
        return kappa

    def _crossing(self, i: int, t: Array, T_i: Array) -> float | None:
        """The time of the singular configuration between samples i - 1 (or the start)
        and i, by bisection; None: the sign changed but no singularity is between them
        (each half kept its sign: the basis turned). The line is followed by bisection,
        the closure solved from the nearer side; where it does not close, or the
        coordinates do not determine the motion, counts as the singular side (with the
        actuated joints as coordinates, a singularity is at the edge of the joint values
        the loops close at)."""
        t0 = float(t[i - 1]) if i else float(t[0])
        t1 = float(t[i])
        if self.locate is None:
            return t1
        lo_state = self._at(i, 0.0, None)
        if lo_state is None:
            return t1
        hi_state = (None, T_i)  # sample i as the engine has it
        lo, hi = 0.0, 1.0
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            mid_state = self._at(i, mid, lo_state[0])
            if mid_state is None or not self._same(lo_state[1], mid_state[1]):
                hi, hi_state = mid, mid_state
            elif not self._same(mid_state[1], hi_state[1]):
                lo, lo_state = mid, mid_state
            else:
                return None
        return t0 + 0.5 * (lo + hi) * (t1 - t0)

    def _at(self, i: int, frac: float, q_guess: Array | None) -> tuple[Array, Array] | None:
        got = self.locate(i, frac, q_guess)
        return None if got is None else (got[0], self.scaled(got[1]))


    def _same(self, A: Array, B: Array) -> bool:
        return bool(self.same_mode(A[None], B[None])[0])


def shaping_between(mech: Mechanism, s, q_guess: Array, u0: Array, u1: Array, frac: float
                    ) -> tuple[Array, Array] | None:
    """(q, T) where the coordinates are the fraction ``frac`` of the way from u0 to u1,
    the closure solved from ``q_guess``; None where the loops do not close or the
    coordinates do not determine the motion."""
    from ..errors import LoopdynError
    from .kinematics import shaping, solve_positions

    try:
        q, err, _ = solve_positions(mech, s, q_guess, u0 + frac * (u1 - u0))
        if not err < 1e-9:
            return None
        shp = shaping(mech, s, q)
    except (LoopdynError, np.linalg.LinAlgError):
        return None
    if shp.rank_UN < shp.UN.shape[0]:
        return None
    return q, shp.T


