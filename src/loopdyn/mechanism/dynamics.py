"""Inverse dynamics of a mechanism (Eq. 12.31 in the general form of Sect. 12.2).

With v = T u̇ and v̇ = T ü + (drift terms), the tree's generalized forces that carry
the motion are τ = RNEA(q, v, v̇) + armature·v̇ + damping·v (Pinocchio's RNEA on the
whole tree, gravity included). Projected on the admissible motions the closure forces
vanish (K T = 0), and the actuator efforts φ solve Tᵀ S φ = Tᵀ τ: one actuator per
degree of freedom, a square system; more actuators (redundant actuation), the efforts
of least norm (weighted if asked); fewer, an error naming the motion no actuator
drives.

Idle modes (motions in ker K that neither the actuators nor the task fix, such as the
spin of a rod between two ball joints) are passive: no generalized force acts on them,
so they move by their own dynamics, (N_iᵀ M N_i) ζ̇ = -N_iᵀ τ₀ (N_i their basis, τ₀ the
forces of the motion without idle acceleration; :func:`loopdyn.mechanism.motion.
motion`); along a trajectory they start at rest at the start's values and between the
samples the tree's motion is integrated, error-controlled and stiff-capable
(:mod:`loopdyn.mechanism.idle`; ``idle_rtol=None``: explicit Euler on the samples, the
positions by the closure solve's first-order prediction, as the compiled kernels carry
undamped ones). A massless idle mode (lighter than ``MASSLESS`` times the heaviest
diagonal entry of the mass matrix) takes no acceleration: it is held at its rate, at
rest from the start. ``idle_force`` is what is left on the idle modes (zero, up to
massless directions an actuator or the motion would push).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..defaults import BRANCH_JUMP, DEFAULT_MAX_CONDITION, LIMIT_SLACK
from ..errors import (
    BranchLostError,
    InputError,
    JointLimitError,
    LoopdynError,
    SingularConfigurationError,
    TrajectoryError,
    WorkspaceError,
)
from ..spatial import Array
from .kinematics import (
    RANK_TOL,
    Scratch,
    Shaping,
    blocked_direction,
    coordinate_direction,
    not_closed,
    shaping,
    solve_positions,
)
from .idle import RTOL, advance, coordinate_rates, has_inertia
from .mobility import largest_coordinates
from .model import Mechanism, position_limits
from .motion import MASSLESS, external_forces, motion  # noqa: F401 (MASSLESS: its API)

if TYPE_CHECKING:
    from .conditioning import Conditioning

IDLE = ("passive", "held")  # how the idle modes move (inverse_sample)
MAX_JUMP = BRANCH_JUMP  # [rad or m] the largest change of a tree coordinate between samples


@dataclass(frozen=True)
class SampleEfforts:
    """One sample's inverse dynamics: the tree's state, the generalized forces τ that
    carry the motion, the actuator efforts φ, and the force left on idle modes."""

    q: Array
    v: Array
    vdot: Array
    tau: Array
    phi: Array
    idle_force: Array
    redundant: bool
    T: Array  # (nv, n_u) the twist-shaping map: v = T u̇


def actuator_efforts(mech: Mechanism, shp: Shaping, tau: Array,
                     weights: Array | None = None) -> tuple[Array, bool]:
    """φ from Tᵀ S φ = Tᵀ τ: (efforts, whether the actuation is redundant). With more
    coordinates than the freedoms they fix (redundant coordinates, e.g. a stance's
    joints), the same equations on a basis B of T's range: Bᵀ S φ = Bᵀ τ.

    Raises:
        LoopdynError: The actuators do not drive every independent motion (the motion
            is named by its largest tree coordinates).
    """
    B = shp.T
    if shp.rank_UN < shp.T.shape[1]:  # more coordinates than they fix: T's range
        B = np.linalg.svd(shp.T, full_matrices=False)[0][:, :shp.rank_UN]
    A = B.T @ mech.S
    b = B.T @ tau
    n_u, n_a = A.shape
    Uq, sv, Vt = np.linalg.svd(A)
    rank = int(np.sum(sv > RANK_TOL * max(sv[0] if len(sv) else 0.0, 1e-300)))
    if rank < n_u:
        y = Uq[:, rank] if rank < Uq.shape[1] else Uq[:, -1]
        motion = B @ y
        names = largest_coordinates(mech, motion)
        raise LoopdynError(f"{mech.source}: the actuators ({', '.join(mech.actuated)}) do "
                           f"not drive every motion: no actuator moves the motion along "
                           f"{names}")
    if n_a == n_u:
        return np.linalg.solve(A, b), False
    w = np.ones(n_a) if weights is None else np.asarray(weights, dtype=float)
    Winv = 1.0 / w
    AW = A * Winv[None, :]
    return Winv * (A.T @ np.linalg.solve(AW @ A.T, b)), True


def inverse_sample(mech: Mechanism, s: Scratch, q: Array, udot: Array, uddot: Array, *,
                   weights: Array | None = None, idle_rates: Array | None = None,
                   wrench: tuple[int, Array] | None = None,
                   shp: Shaping | None = None, closure_inv: Array | None = None,
                   idle: str = "passive", rank: int | None = None) -> SampleEfforts:
    """Inverse dynamics at an assembled configuration q for coordinate rates u̇ and
    accelerations ü; ``idle_rates`` (a velocity of the tree, projected on the idle
    modes; zero by default) is the idle modes' motion at this instant; ``shp`` and
    ``closure_inv``: the shaping and :func:`~loopdyn.mechanism.kinematics.
    closure_inverse` at q, if the caller has them (several states at one configuration).
    ``idle``: ``"passive"``, the idle modes move by their own dynamics (no force on
    them); ``"held"``, they are held at rest (no rate, no acceleration: the force that
    holds them is the idle force). ``rank``: the freedoms the coordinates fix along the
    run (:func:`coordinate_rank`; None: as many as there are coordinates): with fewer
    (redundant coordinates) the rates and accelerations must be those of a motion the
    closures allow.

    Raises:
        LoopdynError: The coordinates or the actuators do not determine the motion here,
            or redundant coordinates ask for a motion the closures do not allow.
    """
    shp = shaping(mech, s, q) if shp is None else shp
    if shp.rank_UN < (shp.UN.shape[0] if rank is None else rank):
        if not shp.N.shape[1]:
            raise LoopdynError("the closures (and contacts) leave the mechanism no degree "
                               "of freedom here: nothing can move")
        blocked = blocked_direction(mech, s, q, None, None)
        raise LoopdynError("singular configuration: the independent coordinates fix only "
                           f"{shp.rank_UN} of the {shp.N.shape[1]} degrees of freedom here"
                           + (f" ({blocked})" if blocked else ""))
    Ni = shp.idle
    v = shp.T @ np.asarray(udot, dtype=float)
    if idle_rates is not None and Ni.shape[1]:
        v = v + Ni @ (Ni.T @ idle_rates)
    vdot, tau = motion(mech, s, q, v, uddot, shp, closure_inv, wrench, idle)
    if shp.rank_UN < shp.UN.shape[0]:
        _consistent(mech, s, q, v, vdot, np.asarray(udot, dtype=float),
                    np.asarray(uddot, dtype=float))
    phi, redundant = actuator_efforts(mech, shp, tau, weights)
    idle_force = Ni.T @ (tau - mech.S @ phi)
    return SampleEfforts(q, v, vdot, tau, phi, idle_force, redundant, shp.T)


def _consistent(mech: Mechanism, s: Scratch, q: Array, v: Array, vdot: Array, udot: Array,
                uddot: Array) -> None:
    """Redundant coordinates: their rates and accelerations are those of the motion
    (U v = u̇, U v̇ + U̇ v = ü, to 1e-6 of their size).

    Raises:
        LoopdynError: Not: naming the directions the coordinates cannot move along."""
    rates, accelerations = coordinate_rates(mech, s, q, v, vdot)
    for what, got, want in (("rates", rates, udot), ("accelerations", accelerations, uddot)):
        off = float(np.abs(got - want).max(initial=0.0))
        if not off <= 1e-6 * max(1.0, float(np.abs(want).max(initial=0.0))):
            raise LoopdynError(f"the coordinates' {what} are not those of a motion the "
                               f"closures allow (off by {off:.3g}): "
                               f"{'the joints' if mech.task is None else 'the task'} "
                               f"cannot move along {coordinate_direction(mech, want - got)}")


def coordinate_rank(mech: Mechanism, s: Scratch, q_start: Array) -> int | None:
    """The freedoms the coordinates fix along a run from ``q_start`` when that is fewer
    than there are coordinates at every configuration nearby (redundant coordinates: a
    stance's joints, a pose task the contacts restrict), else None (as many as there
    are; a singular start, where the rank drops at that configuration only, is None:
    the run refuses it). The generic rank is the largest at the start and at two
    configurations moved a little along the admissible motions."""
    q0 = np.asarray(q_start, dtype=float)
    try:
        shp = shaping(mech, s, q0)
    except (LoopdynError, np.linalg.LinAlgError):
        return None
    n_u = shp.UN.shape[0]
    if not 0 < shp.rank_UN < n_u:
        return None
    rank = shp.rank_UN
    rng = np.random.default_rng(0)
    for _ in range(2):
        step = shp.N @ rng.normal(size=shp.N.shape[1])
        q1 = pin.integrate(mech.model, q0, 1e-3 * step / max(np.abs(step).max(), 1e-300))
        q1, err, _ = solve_positions(mech, s, q1, None)
        if not err < 1e-9:
            continue
        try:
            rank = max(rank, shaping(mech, s, q1).rank_UN)
        except (LoopdynError, np.linalg.LinAlgError):
            continue
    return rank if rank < n_u else None


def trajectory_sample(mech: Mechanism, s: Scratch, t: Array, u: Array, udot: Array,
                      uddot: Array, i: int, q_prev: Array, v_prev: Array, vdot_prev: Array,
                      t_prev: float | None, weights: Array | None, source: object,
                      wrench: tuple[int, Array] | None = None, idle: str = "passive",
                      idle_rtol: float | None = None, rank: int | None = None
                      ) -> SampleEfforts:
    """Sample i of a trajectory from the previous sample's state (its q, v, v̇ and time;
    ``t_prev`` None for the first sample, ``q_prev`` then the start): the closure solve
    from a prediction, the branch check, the inverse dynamics with the idle modes'
    rates carried on. ``idle_rtol`` a tolerance: the prediction and the idle rates are
    the tree's motion integrated from the previous sample (:func:`loopdyn.mechanism.
    idle.advance`); None: the first-order prediction and explicit Euler on the samples
    (the compiled kernels' scheme, for motions without idle modes of any inertia).
    ``rank``: redundant coordinates' (:func:`coordinate_rank`).

    Raises:
        WorkspaceError, BranchLostError, SingularConfigurationError, TrajectoryError:
            naming the sample.
    """
    model = mech.model
    rates = None
    if t_prev is None:
        guess = q_prev
    elif idle == "passive" and idle_rtol is not None:
        try:
            guess, rates = advance(mech, s, q_prev, v_prev, vdot_prev, float(t[i] - t_prev),
                                   udot[i], uddot[i], rtol=idle_rtol, wrench=wrench)
        except (LoopdynError, np.linalg.LinAlgError, RuntimeError) as err:
            raise SingularConfigurationError(
                float(t[i]), f"the idle modes cannot be followed from the previous sample "
                f"({err})", index=i, source=source) from None
    else:
        guess = pin.integrate(model, q_prev, v_prev * (t[i] - t_prev))
        if idle == "passive":
            rates = v_prev + vdot_prev * (t[i] - t_prev)
    q, err, _ = solve_positions(mech, s, guess, u[i])
    if not err < 1e-9:
        raise WorkspaceError(float(t[i]), "the loops do not close here: "
                             + not_closed(mech, s, q_prev, u[i]), index=i, source=source)
    step = pin.difference(model, q_prev, q)
    if t_prev is not None and np.abs(step).max() > MAX_JUMP:
        raise BranchLostError(float(t[i]), _jump_message(mech, step, v_prev), index=i,
                              source=source)
    try:
        res = inverse_sample(mech, s, q, udot[i], uddot[i], weights=weights,
                             idle_rates=rates, wrench=wrench, idle=idle, rank=rank)
    except LoopdynError as err:
        raise SingularConfigurationError(float(t[i]), str(err), index=i,
                                         source=source) from None
    if not np.all(np.isfinite(res.phi)):
        raise TrajectoryError(float(t[i]), "the efforts are not finite", index=i,
                              source=source)
    return res


@dataclass(frozen=True)
class MechanismInverse:
    """Inverse dynamics along a trajectory: per sample the efforts ``phi`` (n, n_a),
    the tree's ``q`` (n, nq), ``v`` (n, nv), the idle modes' unmet force, and the
    scaled condition number of T at each sample (``condition`` (n,),
    :mod:`loopdyn.mechanism.conditioning`)."""

    t: Array
    phi: Array
    q: Array
    v: Array
    idle_force: Array
    redundant: bool
    condition: Array | None = None


def _jump_message(mech: Mechanism, step: Array, v_prev: Array) -> str:
    """The branch-lost line: the joint whose coordinate jumps most, by how much, and its
    rate at the previous sample (a fast passive motion, such as a rod's spin, needs finer
    samples even where the branch is kept)."""
    from .conditioning import linear_velocities

    model = mech.model
    k = int(np.argmax(np.abs(step)))
    j = next(j for j in range(1, model.njoints)
             if model.idx_vs[j] <= k < model.idx_vs[j] + model.nvs[j])
    unit = "m/s" if linear_velocities(mech)[k] else "rad/s"
    return (f"joint '{model.names[j]}' jumps by {abs(step[k]):.3g} from the previous sample "
            f"(its rate there {v_prev[k]:.3g} {unit}): the assembly branch is lost, or the "
            "joint moves faster than the samples follow (sample more finely)")


def inverse_trajectory(mech: Mechanism, t: Array, u: Array, udot: Array, uddot: Array, *,
                       q_start: Array, weights: Array | None = None,
                       max_condition: float | None = DEFAULT_MAX_CONDITION,
                       wrench: tuple[int, Array] | None = None,
                       source: object | None = None, idle: str = "passive",
                       idle_rtol: float | None = RTOL) -> MechanismInverse:
    """Efforts along samples of the independent coordinates (n, n_u) and their rates and
    accelerations (for a task frame: its origin's velocity and acceleration and, when the
    mask holds the orientation, its angular velocity ω and ω̇ in world axes, not the
    rpy angles' derivatives; as in the trajectory files' derivative group), the
    assembly branch followed from ``q_start`` (an assembled
    configuration, e.g. home): each sample's closure solve starts from the previous
    one, moved on by its rates (first-order prediction). ``wrench``: (frame, w), a
    constant external wrench on a frame's body (:func:`external_forces`). A sample with a
    tree joint past its position limits (URDF ``<limit>``, MJCF ``range``) is refused,
    as the Stewart engine refuses a leg joint past its limits. A sample whose scaled
    condition number of T exceeds ``max_condition`` (None: no bound), or a singular
    configuration crossed between two samples, is refused
    (:mod:`loopdyn.mechanism.conditioning`). ``idle``: the idle modes ``"passive"``
    (moving by their own dynamics) or ``"held"`` (at rest: :func:`inverse_sample`).
    Passive idle modes with inertia are integrated between the samples to the relative
    tolerance ``idle_rtol`` (:mod:`loopdyn.mechanism.idle`); None: their rates carried
    by explicit Euler on the samples, the compiled kernels' scheme.

    Raises:
        InputError: Samples that are not numbers of the coordinates' shape, not finite,
            times that do not increase, bad weights
            (:func:`loopdyn.mechanism.trajectory.checked_samples`).
        WorkspaceError: The loops do not close at a sample (none reachable).
        BranchLostError: A tree coordinate jumps by more than ``MAX_JUMP``.
        JointLimitError: A tree joint past its limits at a sample.
        SingularConfigurationError: The coordinates or the actuators do not determine
            the motion at a sample, or do so only badly (the rule above).
    """
    from .trajectory import checked_samples

    t, u, udot, uddot, weights = checked_samples(mech, t, u, udot, uddot, weights, source)
    if idle not in IDLE:
        raise InputError(source, "idle", f"'{idle}' is not one of {', '.join(IDLE)}")
    n = len(t)
    s = Scratch.of(mech)
    rank = coordinate_rank(mech, s, q_start)
    cond = conditioning_of(mech, s, t, u, q_start, max_condition, lambda i: Q[i], rank)
    model = mech.model
    phi = np.empty((n, mech.S.shape[1]))
    Q = np.empty((n, model.nq))
    V = np.empty((n, model.nv))
    idle_left = []
    redundant = False
    q_prev, v_prev, t_prev = np.asarray(q_start, dtype=float), np.zeros(model.nv), None
    vdot_prev = np.zeros(model.nv)
    limits = position_limits(model)
    rtol = idle_rtol if idle == "passive" and idle_rtol is not None and n > 1 and \
        integrates_idle(mech, s, q_prev) else None
    for i in range(n):
        res = trajectory_sample(mech, s, t, u, udot, uddot, i, q_prev, v_prev, vdot_prev,
                                t_prev, weights, source, wrench, idle, rtol, rank)
        q = res.q
        phi[i], Q[i], V[i] = res.phi, q, res.v
        past = limits.first_past(q, LIMIT_SLACK)
        if past is not None:
            raise JointLimitError(float(t[i]), limits.message(q, past), index=i,
                                  source=source)
        cond.check(t, res.T[None], i, source)
        idle_left.append(res.idle_force)
        redundant = res.redundant
        q_prev, v_prev, vdot_prev, t_prev = q, res.v, res.vdot, t[i]
    width = max((len(f) for f in idle_left), default=0)
    idle_arr = np.array([np.pad(f, (0, width - len(f))) for f in idle_left]) if width else \
        np.zeros((n, 0))
    return MechanismInverse(np.asarray(t, dtype=float), phi, Q, V, idle_arr, redundant,
                            cond.values)


def integrates_idle(mech: Mechanism, s: Scratch, q_start: Array) -> bool:
    """Whether a passive run from ``q_start`` integrates idle modes between the samples
    (some have inertia there; a singular start: no, the run refuses it anyway)."""
    try:
        return has_inertia(mech, s, np.asarray(q_start, dtype=float))
    except (LoopdynError, np.linalg.LinAlgError):
        return False


def conditioning_of(mech: Mechanism, s: Scratch, t: Array, u: Array, q_start: Array,
                    max_condition: float | None, configuration,
                    rank: int | None = None) -> "Conditioning":
    """The conditioning rule for a run of ``mech`` from ``q_start`` along coordinates
    ``u`` (n, n_u); ``configuration(i)`` is sample i's solved configuration (asked for
    only once it is). The crossings are located on the reference's closure solve.
    ``rank``: redundant coordinates' (:func:`coordinate_rank`)."""
    from .conditioning import shaping_between
    from .kinematics import coordinates

    q_start = np.asarray(q_start, dtype=float)
    u = np.asarray(u, dtype=float).reshape(len(t), -1)

    def locate(i: int, frac: float, q_guess):
        if i:
            u0, q0 = u[i - 1], configuration(i - 1)
        else:
            u0, q0 = coordinates(mech, s, q_start), q_start
        return shaping_between(mech, s, q0 if q_guess is None else q_guess, u0, u[i], frac)

    return start_conditioning(mech, s, q_start, max_condition, len(t), locate, rank)


def start_conditioning(mech: Mechanism, s: Scratch, q_start: Array,
                       max_condition: float | None, n: int = 0, locate=None,
                       rank: int | None = None) -> "Conditioning":
    """The conditioning rule from ``q_start`` (its T the first mode compared with);
    ``rank``: redundant coordinates' (:func:`coordinate_rank`)."""
    from .conditioning import Conditioning

    try:
        shp = shaping(mech, s, np.asarray(q_start, dtype=float))
        full = shp.UN.shape[0] if rank is None else rank
        T_start = shp.T if shp.rank_UN == full else None
    except (LoopdynError, np.linalg.LinAlgError):
        T_start = None
    return Conditioning(mech, n, max_condition, locate, T_start, rank=rank)
