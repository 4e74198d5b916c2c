"""One chunk of a Stewart platform's envelope (a version-1 robot on the Stewart engine):
its poses screened by the closed-form legs, the efforts by the batched inverse dynamics
at the states of :func:`loopdyn.envelope.bounds.design`, the conditioning of T. A
mechanism's chunk is :mod:`loopdyn.envelope.mechanism`'s."""

from __future__ import annotations

import threading
from dataclasses import replace
from typing import Any

import numpy as np

from ..errors import (
    BranchLostError,
    JointLimitError,
    SingularConfigurationError,
    TrajectoryError,
    WorkspaceError,
)
from . import bounds
from .spec import Payload

Array = np.ndarray


_LOCAL = threading.local()


def with_payload(desc, payload: Payload | None):
    """The robot description with ``payload`` added to its platform."""
    if payload is None:
        return desc
    import pinocchio as pin

    from ..description.schema import PlatformInertia

    p = desc.platform
    total = (pin.Inertia(p.mass, np.array(p.com, float), np.array(p.inertia, float))
             + pin.Inertia(payload.mass, np.array(payload.com, float),
                           np.array(payload.inertia, float)))
    platform = PlatformInertia(float(total.mass), np.array(total.lever),
                               np.array(total.inertia))
    return replace(desc, platform=platform)


def load_robot(robot: str, payload: Payload | None = None):
    """The robot of a task, loaded once per thread of each worker (the batched engine's
    scratch space belongs to one robot object, so threads do not share one)."""
    cache = getattr(_LOCAL, "robots", None)
    if cache is None:
        cache = _LOCAL.robots = {}
    key = (robot, None if payload is None else payload.key())
    if key not in cache:
        from ..loading import load, load_description

        cache[key] = load(with_payload(load_description(robot), payload))
    return cache[key]


def _screen(robot, xyz: Array, R: Array) -> tuple[Array, list[str], Array]:
    """Status (n,) and messages of poses the legs cannot reach or that put a leg joint
    past its limits, found for all poses at once by the closed-form leg inverse
    kinematics (Newton's method for the legs without one), before the dynamics; and the
    leg joints (n, 6, 6) on home's assembly branch."""
    from ..dynamics import compiled
    from ..dynamics.batched import batched_robot
    from ..kinematics.ik import LIMIT_SLACK, solve_legs
    from ..spatial import Pose

    b = batched_robot(robot)
    n = len(xyz)
    status = np.zeros(n, dtype=np.int8)
    messages = [""] * n
    theta = np.zeros((n, 6, 6))
    R = np.ascontiguousarray(R)
    p = np.ascontiguousarray(xyz, dtype=float)
    for j, args in enumerate(b.closed_args):
        leg = robot.legs[j]
        if args is not None:
            q = np.empty((n, 6))
            ok = np.ones(n, dtype=np.bool_)
            solve: Any = compiled.closed_form_leg  # the leg's own arguments first
            solve(*args, R, p, q, ok, 0, n, n=n)
            # revolute angles come in a fixed range of width 2π: the turn nearest home's
            rev = ~leg.prismatic
            q0 = robot.theta_home[j]
            q[:, rev] = q0[rev] + np.mod(q[:, rev] - q0[rev] + np.pi, 2 * np.pi) - np.pi
            theta[:, j] = q
        else:
            ok = np.ones(n, dtype=np.bool_)
            for i in range(n):
                if status[i]:
                    continue
                try:
                    theta[i] = solve_legs(robot, Pose(p[i], R[i]), check=False)
                except WorkspaceError:
                    ok[i] = False
        for m in np.flatnonzero(~ok & (status == 0)):
            status[m] = 1
            messages[m] = f"leg {j + 1} ({leg.name}) cannot reach the pose"
    lower, upper = b.lower - LIMIT_SLACK, b.upper + LIMIT_SLACK
    bad = ((theta < lower) | (theta > upper)) & (status == 0)[:, None, None]
    for m in np.flatnonzero(bad.any(axis=(1, 2))):
        j, k = (int(v) for v in np.argwhere(bad[m])[0])
        leg = robot.legs[j]
        status[m] = 2
        messages[m] = (f"leg {j + 1} joint {leg.joint_names[k]} = {theta[m, j, k]:.6g} is "
                       f"past its limits [{leg.lower[k]:.6g}, {leg.upper[k]:.6g}]")
    return status, messages, theta


def _dynamics(robot, xyz: Array, rpy: Array, R: Array, theta: Array, vel: Array,
              acc: Array) -> tuple[Array, Array]:
    """φ and q̇ (n, SAMPLES, 6) at each pose's SAMPLES states (one batched call), the
    assembly branch followed from the first pose's leg joints ``theta`` (6, 6)."""
    from ..dynamics.batched import inverse_batch
    from ..spatial import Pose

    n, S = len(xyz), len(vel)
    V, Acc = np.tile(vel, (n, 1)), np.tile(acc, (n, 1))
    out = inverse_batch(robot, np.arange(n * S, dtype=float), np.repeat(xyz, S, axis=0),
                        np.repeat(rpy, S, axis=0), V[:, 3:], V[:, :3], Acc[:, 3:],
                        Acc[:, :3], condition=False, previous=(Pose(xyz[0], R[0]), theta))
    return out[0].reshape(n, S, 6), out[2].reshape(n, S, 6)


def _status_of(err: TrajectoryError) -> int:
    if isinstance(err, WorkspaceError):
        return 1
    if isinstance(err, JointLimitError):
        return 2
    if isinstance(err, SingularConfigurationError):
        return 3
    return 4


def _evaluate(robot, xyz: Array, rpy: Array, R: Array, theta: Array, vel: Array,
              acc: Array, status: Array, messages: list[str]) -> tuple[Array, Array]:
    """The dynamics at the poses whose status is 0; a pose the engine refuses gets its
    status and message, and the others are evaluated without it. Poses are evaluated
    as one sequence (the engine follows the assembly branch along it); where two
    successive poses are too far apart for that, the sequence is split there."""
    n, S = len(xyz), len(vel)
    phi = np.full((n, S, 6), np.nan)
    qd = np.full((n, S, 6), np.nan)
    stack = [np.flatnonzero(status == 0)]
    while stack:
        idx = stack.pop()
        if not len(idx):
            continue
        try:
            phi[idx], qd[idx] = _dynamics(robot, xyz[idx], rpy[idx], R[idx], theta[idx[0]],
                                          vel, acc)
        except BranchLostError as err:
            j = max(1, (err.index or 0) // S)
            if len(idx) == 1:
                status[idx[0]], messages[idx[0]] = 4, err.message
                continue
            stack += [idx[:j], idx[j:]]
        except TrajectoryError as err:
            j = (err.index or 0) // S
            status[idx[j]], messages[idx[j]] = _status_of(err), err.message
            stack += [idx[:j], idx[j + 1:]]
    return phi, qd


def _conditioning(robot, R: Array, xyz: Array, theta: Array, R_rate: Array
                  ) -> tuple[Array, Array]:
    """κ (n,), the scaled condition number of T of every model
    (:func:`loopdyn.dynamics.batched.condition_at_poses`), and the sign of det T (n,)
    from the rate map q̇ = R_v v + R_ω ω: at the mass center C_M (r = R c from the
    platform origin), q̇ = R_v ċ + (R_ω + R_v [r]×) ω, so T⁻¹ = [R_ω + R_v [r]×, R_v]."""
    from ..dynamics.batched import condition_at_poses
    from ..spatial import skew

    r = R @ robot.com
    Rv, Rw = R_rate[:, :, :3], R_rate[:, :, 3:]
    T_inv = np.concatenate([Rw + Rv @ np.array([skew(x) for x in r]), Rv], axis=2)
    sign = np.sign(np.linalg.det(T_inv))
    return condition_at_poses(robot, R, xyz, theta), sign


def evaluate(task) -> tuple[dict[str, Array], Array, Array, list[str], Array, Array, Array]:
    """(the efforts' parts at the reachable poses, their indices, status (n,), messages,
    the scaled condition number of T (n,), the velocity and acceleration steps) of one
    chunk (a :class:`loopdyn.envelope.sweep.Task` of a version-1 robot)."""
    from ..kinematics.crossing import orientation
    from ..spatial import rotation_from_rpy

    robot = load_robot(task.robot, task.payload)
    n = len(task.offsets)
    xyz = robot.home.p + task.offsets[:, :3]
    rpy = robot.home.rpy + task.offsets[:, 3:]
    R = rotation_from_rpy(rpy)
    status, messages, theta = _screen(robot, xyz, R)
    vel_step = np.where(task.velocity > 0, task.velocity, 1.0)
    acc_step = np.where(task.acceleration > 0, task.acceleration, 1.0)
    vel, acc = bounds.design(vel_step, acc_step)
    phi, qd = _evaluate(robot, xyz, rpy, R, theta, vel, acc, status, messages)
    ok = np.flatnonzero(status == 0)
    parts = bounds.split(phi[ok], qd[ok], vel_step, acc_step)
    cond = np.full(n, np.nan)
    if len(ok):
        c, sign = _conditioning(robot, R[ok], xyz[ok], theta[ok], parts["R"])
        cond[ok] = c
        home_sign = orientation(robot, robot.theta_home)
        for i, ci, si in zip(ok, c, sign):
            if si != home_sign:
                status[i], messages[i] = 3, ("past a singular configuration from home (det T "
                                             "has the other sign)")
            elif not ci <= task.max_condition:
                status[i], messages[i] = 3, (f"near-singular: the scaled condition number of "
                                             f"T {ci:.3g} exceeds {task.max_condition:.3g}")
        keep = status[ok] == 0
        parts = {k: v[keep] for k, v in parts.items()}
        ok = ok[keep]
    return parts, ok, status, messages, cond, vel_step, acc_step
