"""The legs' joints of a Stewart platform along many poses at once (the batched
engine's first stage): the closed forms where a leg matches one, the compiled mechanism
engine's closure solve for the others, on home's assembly branch, with the joint limits
and the branch checked."""


from __future__ import annotations

import os

import numpy as np
import pinocchio as pin

from ..errors import (
    BranchLostError,
    JointLimitError,
    TrajectoryError,
    WorkspaceError,
)
from ..kinematics.closed_form import ClosedFormLeg, recognise
from ..defaults import BRANCH_JUMP
from ..kinematics.ik import LIMIT_SLACK, solve_legs
from ..model.legs import LegsModel
from ..model.robot import ParallelRobot
from ..spatial import Array, Pose
from . import compiled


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
                     first_index: int, rates: tuple[Array, Array] | None = None) -> Array:
        """Every leg's joint values (n, 6, 6) at platform poses (R, p), the assembly
        branch followed from ``previous`` = (pose, joints): the closure solve of the
        compiled mechanism engine (:mod:`loopdyn.mechanism.fast`) on the robot as a
        mechanism (:mod:`loopdyn.mechanism.stewart`: the platform the task, every leg a
        chain welded to it), for legs that no closed form solves. Its conditioning rule
        is left out: the Stewart engine applies its own. ``rates``: the platform's twist
        and its rate at C_M, (n, 6) each, angular first, if known: the closure solve then
        starts each sample from the second-order prediction (fewer Newton steps; the same
        joints to the solve's tolerance).

        Raises:
            WorkspaceError, BranchLostError: naming the sample (its index in the run).
        """
        from ..mechanism.fast import inverse_trajectory_fast
        from ..mechanism.model import build
        from ..mechanism.stewart import stewart_spec
        from ..spatial import motion_at_origin, quaternion_from_rotation, rpy_from_rotation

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
        if rates is None:
            ud = udd = np.zeros((n, 6))
        else:  # the platform frame's origin's [v; ω] and [a; ω̇]: the task's rates
            tw, tw_dot = rates
            v, a = motion_at_origin(R @ self.robot.com, tw[:, :3], tw[:, 3:], tw_dot[:, :3],
                                    tw_dot[:, 3:])
            ud = np.concatenate([v, tw[:, :3]], axis=1)
            udd = np.concatenate([a, tw_dot[:, :3]], axis=1)
        try:
            res = inverse_trajectory_fast(mech, t, u, ud, udd, q_start=q0, rule=False,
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
               run_length: int | None = None, out: Array | None = None,
               rates: tuple[Array, Array] | None = None) -> Array:
    """Leg joint values (n, 6, 6) for platform poses (R, p), branch followed from
    ``previous`` = (pose, joints) before the first sample (``from_home``: that is home,
    reached along the straight path, so no jump is looked for before the first sample).
    ``run_length``: the samples of the whole run (this call's by default), choosing the
    kernels' build (:func:`loopdyn.dynamics.compiled.kernel`). ``out``: the array
    (n, 6, 6) to write them into (a new one by default); ``rates``: the platform's twist
    and its rate at C_M (:meth:`BatchedRobot.general_legs`)."""
    robot = b.robot
    n = len(p)
    theta = np.empty((n, 6, 6)) if out is None else out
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
        theta[:, newton] = b.general_legs(R, p, t, previous, first_index,
                                          rates)[:, newton]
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
    if np.any(jumps > BRANCH_JUMP):
        i = int(np.argmax(jumps > BRANCH_JUMP))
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
