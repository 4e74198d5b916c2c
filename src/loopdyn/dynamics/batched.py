"""The recursive inverse dynamics, batched over the samples of a trajectory.

For a chunk of samples: the closed-form leg inverse kinematics of the shipped
architectures (:mod:`loopdyn.kinematics.closed_form`, here compiled), then, compiled
(:mod:`loopdyn.dynamics.kernels`; which build, :mod:`loopdyn.dynamics.compiled`), per
sample the leg Jacobians J_J at C_M, J_J⁻¹, T, θ̇_J = J_J⁻¹ t_M (Eq. 12.17) and θ̈_J = J_J⁻¹(ṫ_M − J̇_J θ̇_J) (Eq. 12.23); one call of
Pinocchio's RNEA on the combined model of the six legs
(:class:`loopdyn.model.legs.LegsModel`) for all samples of the chunk; and

    φ = Tᵀ [M_M ṫ_M + W_M M_M t_M − w^W − w^G + Σ_J J_J⁻ᵀ τ_J]

(Eqs. 12.11, 12.18 and 12.20 combined; τ_J the RNEA efforts plus joint damping). No
mass matrix is formed. Chunks keep the work buffers bounded; within a chunk the
samples are shared between the cores (the seed's "parallelizable"): threads for the JIT
kernels, OpenMP threads for Pinocchio's ``rneaInParallel``.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ..errors import (
    BranchLostError,
    JointLimitError,
    SingularConfigurationError,
    TrajectoryError,
    WorkspaceError,
)
from ..kinematics.closed_form import ClosedFormLeg, recognise
from ..kinematics.ik import LIMIT_SLACK, MAX_JUMP, solve_legs
from ..model.legs import LegsModel
from ..model.robot import ParallelRobot
from ..spatial import Array, Pose, motion_at_point, rotation_from_rpy
from . import compiled

CHUNK = 4096


class BatchedRobot:
    """What the batched path keeps per robot: the combined model and the closed forms."""

    def __init__(self, robot: ParallelRobot) -> None:
        self.robot = robot
        self.legs = LegsModel(robot)
        self.closed: list[ClosedFormLeg | None] = [recognise(leg) for leg in robot.legs]
        self.ks = np.array([leg.k for leg in robot.legs])
        self.lower = np.array([leg.lower for leg in robot.legs])
        self.upper = np.array([leg.upper for leg in robot.legs])
        self.prismatic = np.array([leg.prismatic for leg in robot.legs])
        self.arrays = compiled.LegArrays(robot)
        self.closed_args = [None if cf is None else _closed_args(leg, cf)
                            for leg, cf in zip(robot.legs, self.closed)]
        # RNEA over all samples of a chunk in one Pinocchio call (OpenMP threads)
        self.pool = pin.ModelPool(self.legs.model, max(1, os.cpu_count() or 1))
        self._mechanism = None  # the robot as a mechanism, made when a leg needs it

    def general_legs(self, R: Array, p: Array, t: Array, previous: tuple[Pose, Array],
                     first_index: int) -> Array:
        """Every leg's joint values (n, 6, 6) at platform poses (R, p), the assembly
        branch followed from ``previous`` = (pose, joints): the closure solve of the
        compiled mechanism engine (:mod:`loopdyn.mechanism.fast`) on the robot as a
        mechanism (:mod:`loopdyn.mechanism.stewart`: the platform the task, every leg a
        chain welded to it), for legs that no closed form solves. Its conditioning rule
        is left out: the Stewart engine applies its own.

        Raises:
            WorkspaceError, BranchLostError: naming the sample (its index in the run).
        """
        from ..mechanism.fast import inverse_trajectory_fast
        from ..mechanism.model import build
        from ..mechanism.stewart import stewart_spec
        from ..spatial import quaternion_from_rotation, rpy_from_rotation

        if self._mechanism is None:
            mech = build(stewart_spec(self.robot))
            model = mech.model
            cols = []  # per leg joint, its q index and whether it is a cos, sin pair
            for j in range(2, model.njoints):
                cols.append((model.idx_qs[j], model.nqs[j] == 2))
            self._mechanism = (mech, cols)
        mech, cols = self._mechanism
        n = len(p)
        u = np.concatenate([p, rpy_from_rotation(R)], axis=1)
        u[:, 3:] = np.unwrap(u[:, 3:], axis=0)
        pose0, theta0 = previous
        q0 = np.concatenate([pose0.p, quaternion_from_rotation(pose0.R), np.zeros(
            mech.model.nq - 7)])
        for (i, pair), value in zip(cols, np.ravel(theta0)):
            if pair:
                q0[i:i + 2] = np.cos(value), np.sin(value)
            else:
                q0[i] = value
        zero = np.zeros((n, 6))
        try:
            res = inverse_trajectory_fast(mech, t, u, zero, zero, q_start=q0, rule=False,
                                          efforts=False)
        except TrajectoryError as err:
            index = None if err.index is None else first_index + err.index
            raise type(err)(err.t, err.message, index=index) from None
        theta = np.empty((n, 36))
        before = np.ravel(theta0)
        for c, (i, pair) in enumerate(cols):
            if pair:  # a continuous joint's angle, continued from the joints before
                angle = np.arctan2(res.q[:, i + 1], res.q[:, i])
                theta[:, c] = np.unwrap(np.concatenate([[before[c]], angle]))[1:]
            else:
                theta[:, c] = res.q[:, i]
        return theta.reshape(n, 6, 6)


def _closed_args(leg, cf: ClosedFormLeg) -> tuple:
    """The arguments of :func:`compiled.closed_form_leg` for a recognised leg (but the
    poses): its own, and its last joint's frame in the platform."""
    E = leg.end_in_platform * cf.joint6_from_tip
    return cf.kernel_args() + (np.array(E.rotation), np.array(E.translation))


def batched_robot(robot: ParallelRobot) -> BatchedRobot:
    """The (cached) batched companion of ``robot``."""
    cached = getattr(robot, "_batched", None)
    if cached is None:
        cached = BatchedRobot(robot)
        robot._batched = cached
    return cached


def leg_joints(b: BatchedRobot, R: Array, p: Array, t: Array, *, previous: tuple[Pose, Array],
               first_index: int = 0, from_home: bool = False, checks: bool = True,
               run_length: int | None = None) -> Array:
    """Leg joint values (n, 6, 6) for platform poses (R, p), branch followed from
    ``previous`` = (pose, joints) before the first sample (``from_home``: that is home,
    reached along the straight path, so no jump is looked for before the first sample).
    ``run_length``: the samples of the whole run (this call's by default), choosing the
    kernels' build (:func:`loopdyn.dynamics.compiled.kernel`)."""
    robot = b.robot
    n = len(p)
    theta = np.empty((n, 6, 6))
    R = np.ascontiguousarray(R, dtype=float)
    p = np.ascontiguousarray(p, dtype=float)
    q = np.empty((6, n, 6))
    ok = np.ones((6, n), dtype=np.bool_)
    closed = [(j, args) for j, args in enumerate(b.closed_args) if args is not None]

    run = n if run_length is None else run_length

    def solve(start: int, stop: int) -> None:
        for j, args in closed:
            compiled.closed_form_leg(*args, R, p, q[j], ok[j], start, stop, n=run)

    if closed:
        jit = compiled.is_jit(compiled.kernel(compiled.CLOSED_FORMS[closed[0][1][0]], run))
        compiled.in_threads(solve, n, parallel=jit)
    for j, _ in closed:
        if not ok[j].all():
            i = int(np.argmin(ok[j]))
            leg = robot.legs[j]
            raise WorkspaceError(float(t[i]), f"leg {j + 1} ({leg.name}) cannot reach "
                                 "the pose", index=first_index + i)
        theta[:, j] = q[j]
    if closed:
        # the closed forms give angles in a fixed range of width 2π: follow each revolute
        # joint from the joints before the first sample instead (a continuous joint may
        # turn any number of times; a 2π jump between samples is the same angle)
        legs = [j for j, _ in closed]
        rev = ~b.prismatic[legs]  # (closed legs, 6)
        ref = previous[1]
        if from_home:  # the first sample as reached from home by continuation
            try:
                ref = solve_legs(robot, Pose(p[0], R[0]), previous=previous[0],
                                 guess=previous[1], t=float(t[0]), check=False)
            except TrajectoryError:
                pass  # unreachable: reported below, sample by sample
        seq = np.concatenate([ref[legs][None], theta[:, legs]], axis=0)
        theta[:, legs] = np.where(rev[None], np.unwrap(seq, axis=0)[1:], theta[:, legs])
    newton = [j for j, cf in enumerate(b.closed) if cf is None]
    if newton:  # the legs no closed form solves: the compiled mechanism engine's closure
        theta[:, newton] = b.general_legs(R, p, t, previous, first_index)[:, newton]
    if not np.all(np.isfinite(theta)):
        i = int(np.argmax(~np.isfinite(theta).all(axis=(1, 2))))
        raise WorkspaceError(float(t[i]), "the legs cannot reach the pose", index=first_index + i)
    if not checks:
        return theta
    bad = (theta < b.lower - LIMIT_SLACK) | (theta > b.upper + LIMIT_SLACK)
    # continuity of the branch from sample to sample (closed forms keep the home branch;
    # a jump means a singular crossing or too coarse a sampling) and joint limits
    before = theta if from_home else np.concatenate([previous[1][None], theta], axis=0)
    jumps = np.abs(np.diff(before, axis=0)).max(axis=(1, 2))
    if from_home:
        jumps = np.concatenate([[0.0], jumps])
    if np.any(jumps > 4 * MAX_JUMP):
        i = int(np.argmax(jumps > 4 * MAX_JUMP))
        if not bad[: i + 1].any():
            raise BranchLostError(float(t[i]), f"a leg joint jumps by {jumps[i]:.3g} from "
                                  "the previous sample: the assembly branch is lost",
                                  index=first_index + i)
    if bad.any():
        i, j, k = (int(v) for v in np.argwhere(bad)[0])
        leg = robot.legs[j]
        raise JointLimitError(float(t[i]), f"leg {j + 1} joint {leg.joint_names[k]} = "
                              f"{theta[i, j, k]:.6g} is past its limits [{leg.lower[k]:.6g}, "
                              f"{leg.upper[k]:.6g}]", index=first_index + i)
    return theta


class BatchEfforts(NamedTuple):
    """Efforts of n samples (unpacks as ``phi, q, qd, theta, condition``): φ (n, 6), the
    actuated joints q, q̇ (n, 6), all leg joints θ (n, 6, 6), and the scaled condition
    number of T (n,) (NaN unless asked)."""

    phi: Array
    q: Array
    qd: Array
    theta: Array
    condition: Array


def inverse_batch(robot: ParallelRobot, t: Array, xyz: Array, rpy: Array, omega: Array,
                  v: Array, domega: Array, a: Array, *, wrench: Array | None = None,
                  max_condition: float | None = None,
                  previous: tuple[Pose, Array] | None = None, first_index: int = 0,
                  condition: bool = True, run_length: int | None = None
                  ) -> BatchEfforts:
    """Efforts for n samples at once (see the module docstring).

    Args:
        wrench: External (f, m) at the declared platform mass center, world axes: (6,)
            for all samples or (n, 6).
        run_length: The samples of the whole run these are part of (these n by
            default): short runs use the kernels built ahead of time.
    Returns:
        :class:`BatchEfforts`.
    Raises:
        WorkspaceError, JointLimitError, BranchLostError, SingularConfigurationError
        naming the sample (``first_index`` is added to the indices).
    """
    R = rotation_from_rpy(rpy)
    c_dot, c_ddot = motion_at_point(R @ robot.com, omega, v, domega, a)  # at C_M (Eq. 12.10)
    core = _core(robot, t, R, np.asarray(xyz, dtype=float), np.concatenate([omega, c_dot], 1),
                 np.concatenate([domega, c_ddot], 1), wrench=wrench,
                 max_condition=max_condition, previous=previous, first_index=first_index,
                 condition=condition, run_length=run_length)
    b = batched_robot(robot)
    idx = np.arange(6)
    cond = core["cond_T"] if core["cond_T"] is not None else np.full(len(t), np.nan)
    return BatchEfforts(core["phi"], core["theta"][:, idx, b.ks],
                        core["theta_d"][:, idx, b.ks], core["theta"], cond)


def forward_batch(robot: ParallelRobot, t: Array, R: Array, p: Array, tw: Array,
                  phi: Array | Callable[[Array, Array], Array], *, wrench: Array | None = None,
                  previous: tuple[Pose, Array] | None = None) -> dict[str, Array]:
    """Platform accelerations ṫ_M (n, 6) under efforts φ (n, 6) at n states (poses R, p
    and twists t_M at C_M): ṫ_M = T M⁻¹ (φ − c) as in ``forward_dynamics``, c the
    batched recursive inverse dynamics at ṫ_M = 0 and M of Eq. 12.27a (one CRBA pass on
    the combined legs model per sample).

    ``phi`` may be a function of the actuated joints (q, q̇), each (n, 6) (feedback).
    Joint limits and branch jumps are not checked here.

    Returns:
        A dict with ``tdot``, ``theta`` (n, 6, 6), ``q``, ``qd`` (n, 6), ``phi``.
    """
    n = len(t)
    core = _core(robot, t, R, p, tw, np.zeros((n, 6)), wrench=wrench, previous=previous,
                 checks=False)
    b = batched_robot(robot)
    idx = np.arange(6)
    q, qd = core["theta"][:, idx, b.ks], core["theta_d"][:, idx, b.ks]
    if callable(phi):
        phi = phi(q, qd)
    model, data = b.legs.model, b.legs.data
    q36 = core["theta"].reshape(n, 36)
    blocks = np.empty((n, 6, 6, 6))
    diagonal = compiled.DIAGONAL_BLOCKS
    crba = pin.crba
    for i in range(n):  # the legs' inertia matrices I_J: diagonal blocks of one CRBA
        blocks[i] = crba(model, data, q36[i]).ravel()[diagonal]
    tdot = np.empty((n, 6))
    bad = compiled.kernel("batch_forward")(core["J_inv"], core["T"], blocks, np.ascontiguousarray(R),
                                b.arrays.inertia, b.arrays.mass,
                                np.ascontiguousarray(np.asarray(phi, float) - core["phi"]), tdot)
    if bad >= 0:
        raise SingularConfigurationError(float(t[bad]), "singular reduced mass matrix",
                                         index=bad)
    return {"tdot": tdot, "theta": core["theta"], "q": q,
            "qd": qd, "phi": np.asarray(phi, float)}


def _core(robot: ParallelRobot, t: Array, R: Array, p: Array, tw: Array, tw_dot: Array, *,
          wrench: Array | None = None, max_condition: float | None = None,
          previous: tuple[Pose, Array] | None = None, first_index: int = 0,
          checks: bool = True, condition: bool = False, run_length: int | None = None
          ) -> dict[str, Array]:
    """The batched recursive path from poses and twists at C_M (angular first)."""
    with np.errstate(all="ignore"):  # non-finite results are caught and reported
        return _core_unchecked(robot, t, R, p, tw, tw_dot, wrench=wrench,
                               max_condition=max_condition, previous=previous,
                               first_index=first_index, checks=checks, condition=condition,
                               run_length=len(t) if run_length is None else run_length)


def _core_unchecked(robot: ParallelRobot, t: Array, R: Array, p: Array, tw: Array,
                    tw_dot: Array, *, wrench: Array | None, max_condition: float | None,
                    previous: tuple[Pose, Array] | None, first_index: int,
                    checks: bool, condition: bool, run_length: int) -> dict[str, Array]:
    from ..kinematics.jacobians import scaled_condition_batch_exact, scaled_condition_T

    b = batched_robot(robot)
    n = len(t)
    theta = leg_joints(b, R, p, t, previous=previous or (robot.home, robot.q_home),
                       first_index=first_index, from_home=previous is None, checks=checks,
                       run_length=run_length)
    c = p + R @ robot.com
    # leg Jacobians at C_M, J_J⁻¹, T, θ̇_J (Eq. 12.17) and θ̈_J (Eq. 12.23): compiled
    J_inv = np.empty((n, 6, 6, 6))
    T = np.empty((n, 6, 6))
    theta_d = np.empty((n, 6, 6))
    theta_dd = np.empty((n, 6, 6))
    arr = b.arrays
    tw = np.ascontiguousarray(tw, dtype=float)
    tw_dot = np.ascontiguousarray(tw_dot, dtype=float)
    bound_T = np.empty(n)
    bound_legs = np.empty((n, 6))
    c = np.ascontiguousarray(c)
    kinematics = compiled.kernel("batch_kinematics", run_length)
    found = [i for i in compiled.in_threads(
        lambda start, stop: kinematics(
            *arr.geometry, arr.ks, theta, c, tw, tw_dot, J_inv, T, theta_d, theta_dd,
            *arr.scales, bound_T, bound_legs, start, stop), n,
        parallel=compiled.is_jit(kinematics)) if i >= 0]
    bad = found[0] if found else -1
    if bad >= 0:
        raise SingularConfigurationError(float(t[bad]), "singular configuration (T or a leg "
                                         "Jacobian is not invertible)",
                                         index=first_index + bad) from None
    cond_T = scaled_condition_T(robot, T) if condition else None
    if max_condition is not None:
        bad_legs = np.zeros(n, dtype=bool)
        bad_T = np.zeros(n, dtype=bool)
        maybe = np.flatnonzero(~(bound_legs.max(axis=1) < max_condition)
                               | ~(bound_T < max_condition))
        if len(maybe):  # exact 2-norms only where the cheap bounds say they may be too large
            J = np.empty((len(maybe), 6, 6, 6))
            compiled.kernel("batch_jacobians")(*arr.geometry, theta[maybe], c[maybe], J)
            exact = scaled_condition_batch_exact(robot, J)
            bad_legs[maybe[~(exact.max(axis=1) < max_condition)]] = True
            exact_T = scaled_condition_T(robot, T[maybe])
            bad_T[maybe[~(exact_T < max_condition)]] = True
        if np.any(bad_T | bad_legs):
            i = int(np.argmax(bad_T | bad_legs))
            if bad_T[i]:
                value = scaled_condition_T(robot, T[i:i + 1])[0]
                msg = (f"platform near-singular: condition number of T {value:.3g} "
                       f"exceeds {max_condition:.3g}")
            else:
                J = np.empty((1, 6, 6, 6))
                compiled.kernel("batch_jacobians")(*arr.geometry, theta[i:i + 1],
                                                   c[i:i + 1], J)
                c_legs = scaled_condition_batch_exact(robot, J)[0]
                leg = int(np.argmax(c_legs))
                msg = (f"leg {leg + 1} near-singular: condition number of its Jacobian "
                       f"{c_legs[leg]:.3g} exceeds {max_condition:.3g}")
            raise SingularConfigurationError(float(t[i]), msg, index=first_index + i)
        # and no singular configuration crossed between samples
        _no_crossing(robot, t, R, p, theta, T, previous or (robot.home, robot.q_home),
                     first_index)
    # RNEA of all legs at once (Pinocchio, all samples in one call), plus joint damping
    q36 = theta.reshape(n, 36)
    qd36 = theta_d.reshape(n, 36)
    qdd36 = theta_dd.reshape(n, 36)
    tau = np.empty((n, 36))
    pin.rneaInParallel(min(compiled.threads(), b.pool.size()), b.pool, q36.T, qd36.T,
                       qdd36.T, tau.T)
    tau += b.legs.damping * qd36
    # platform Newton-Euler (Eq. 12.11) at C_M, world axes, the legs' reactions (Eq.
    # 12.18) and φ = Tᵀ w: compiled
    w_ext = np.ascontiguousarray(robot.wrench_at_com(R, wrench))
    phi = np.empty((n, 6))
    compiled.kernel("batch_efforts", run_length)(
        J_inv, T, tau, np.ascontiguousarray(R), arr.inertia, arr.mass, arr.gravity, tw,
        tw_dot, w_ext, phi)
    if not np.all(np.isfinite(phi)):
        i = int(np.argmax(~np.isfinite(phi).all(axis=1)))
        raise TrajectoryError(float(t[i]), "the efforts are not finite (velocities or "
                              "accelerations too large)", index=first_index + i)
    return {"phi": phi, "theta": theta, "theta_d": theta_d, "J_inv": J_inv, "T": T,
            "cond_T": cond_T}




def _no_crossing(robot: ParallelRobot, t: Array, R: Array, p: Array, theta: Array, T: Array,
                 previous: tuple[Pose, Array], first_index: int) -> None:
    """Refuse a motion that passes through a singular configuration between two samples
    (or between the previous chunk, or home, and the first): the sign of det T changes
    there (:func:`loopdyn.kinematics.jacobians.orientation`), however coarse the samples.

    Raises:
        SingularConfigurationError: naming the two samples and the time of the crossing.
    """
    from ..kinematics.crossing import orientation, singular_crossing

    signs = np.concatenate(([orientation(robot, previous[1])], np.sign(np.linalg.det(T))))
    flips = np.flatnonzero(signs[1:] != signs[:-1])
    if not len(flips):
        return
    k = int(flips[0])  # between sample k - 1 (or the previous pose) and sample k
    if k == 0:
        pose0, theta0, t0 = previous[0], previous[1], float(t[0])
    else:
        pose0, theta0, t0 = Pose(p[k - 1], R[k - 1]), theta[k - 1], float(t[k - 1])
    t_cross = singular_crossing(robot, t0, pose0, theta0, float(t[k]), Pose(p[k], R[k]),
                                signs[k])
    where = (f"between sample {first_index + k} and sample {first_index + k + 1}" if k else
             f"on the way to sample {first_index + 1}")
    raise SingularConfigurationError(t_cross, f"{where} (t={t0:.6g} to {float(t[k]):.6g} s) "
                                     "the motion passes through a singular configuration "
                                     "(det T changes sign): no efforts can carry it there")


def iter_chunks(robot: ParallelRobot, traj, *, wrench: Array | None = None,
                max_condition: float | None = None, chunk: int = CHUNK,
                condition: bool = True) -> Iterator[tuple[int, int, tuple]]:
    """(start, stop, :func:`inverse_batch` result) for the samples of ``traj``, ``chunk``
    at a time, the branch followed from home and then from chunk to chunk."""
    previous = None
    for s in range(0, len(traj), chunk):
        e = min(len(traj), s + chunk)
        sl = slice(s, e)
        res = inverse_batch(robot, traj.t[sl], traj.xyz[sl], traj.rpy[sl], traj.omega[sl],
                            traj.v[sl], traj.domega[sl], traj.a[sl], wrench=wrench,
                            max_condition=max_condition, previous=previous, first_index=s,
                            condition=condition, run_length=len(traj))
        previous = (Pose(traj.xyz[e - 1], rotation_from_rpy(traj.rpy[e - 1:e])[0]),
                    res[3][-1])
        yield s, e, res


def _run_block(robot: ParallelRobot, traj, wrench, max_condition, chunk: int, progress=None,
               keep_theta: bool = True, condition: bool = True):
    """All samples, chunk by chunk. Without ``keep_theta`` the leg joints are not kept (an
    empty array is returned for them)."""
    n = len(traj)
    out = (np.empty((n, 6)), np.empty((n, 6)), np.empty((n, 6)),
           np.empty((n if keep_theta else 0, 6, 6)), np.empty(n))
    for s, e, res in iter_chunks(robot, traj, wrench=wrench, max_condition=max_condition,
                                 chunk=chunk, condition=condition):
        for buf, r in zip(out, res):
            if len(buf):
                buf[s:e] = r
        if progress is not None:
            progress(e, n)
    return out


def inverse_chunks(robot: ParallelRobot, traj, *, wrench: Array | None = None,
                   max_condition: float | None = None, chunk: int = CHUNK,
                   progress: Callable[[int, int], None] | None = None,
                   keep_theta: bool = True, condition: bool = True):
    """:func:`inverse_batch` over a whole trajectory, ``chunk`` samples at a time (the
    compiled kernels and Pinocchio's RNEA use both cores within each chunk)."""
    return _run_block(robot, traj, wrench, max_condition, chunk, progress, keep_theta,
                      condition)
