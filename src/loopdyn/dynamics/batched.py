"""The recursive inverse dynamics, batched over the samples of a trajectory.

Per sample, Pinocchio is called on the combined model of the six legs
(:class:`loopdyn.model.legs.LegsModel`) three times: joint Jacobians (then the six
frame Jacobians J_J at C_M), the classical drift J̇_J θ̇_J, and one RNEA for all 36 leg
joints at the leg motion the platform imposes. Everything else is NumPy over all
samples at once: the poses and twists, the closed-form leg inverse kinematics of the
shipped architectures, J_J⁻¹, T, θ̇_J = J_J⁻¹ t_M (Eq. 12.17), θ̈_J = J_J⁻¹(ṫ_M − J̇_J θ̇_J)
(Eq. 12.23), and

    φ = Tᵀ [M_M ṫ_M + W_M M_M t_M − w^W − w^G + Σ_J J_J⁻ᵀ τ_J]

(Eqs. 12.11, 12.18 and 12.20 combined; τ_J the RNEA efforts plus joint damping). No
mass matrix is formed. Samples are processed in chunks, so the work buffers stay
bounded, and long trajectories are split between two processes (the seed's
"parallelizable"), which pays from some 20,000 samples on.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from collections.abc import Callable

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
from ..spatial import Array, Pose

CHUNK = 4096


def rotations_from_rpy(rpy: Array) -> Array:
    """(n, 3, 3) rotations Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy[:, 0], rpy[:, 1], rpy[:, 2]
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.stack([
        np.stack([cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr], -1),
        np.stack([sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr], -1),
        np.stack([-sp, cp * sr, cp * cr], -1)], -2)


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


def batched_robot(robot: ParallelRobot) -> BatchedRobot:
    """The (cached) batched companion of ``robot``."""
    cached = getattr(robot, "_batched", None)
    if cached is None:
        cached = BatchedRobot(robot)
        robot._batched = cached
    return cached


def leg_joints(b: BatchedRobot, R: Array, p: Array, t: Array, *, previous: tuple[Pose, Array],
               first_index: int = 0, from_home: bool = False, checks: bool = True) -> Array:
    """Leg joint values (n, 6, 6) for platform poses (R, p), branch followed from
    ``previous`` = (pose, joints) before the first sample (``from_home``: that is home,
    reached along the straight path, so no jump is looked for before the first sample)."""
    robot = b.robot
    n = len(p)
    theta = np.empty((n, 6, 6))
    for j, (leg, cf) in enumerate(zip(robot.legs, b.closed)):
        E = leg.end_in_platform * cf.joint6_from_tip if cf else None
        if cf is not None and E is not None:
            R6 = R @ E.rotation
            p6 = p + R @ E.translation
            q, ok = cf.solve(R6, p6)
            if not ok.all():
                i = int(np.argmin(ok))
                raise WorkspaceError(float(t[i]), f"leg {j + 1} ({leg.name}) cannot reach "
                                     "the pose", index=first_index + i)
            theta[:, j] = q
    newton = [j for j, cf in enumerate(b.closed) if cf is None]
    if newton:
        prev_pose, prev_theta = previous
        for i in range(n):
            pose = Pose(p[i], R[i])
            try:
                th = solve_legs(robot, pose, previous=prev_pose, guess=prev_theta,
                                t=float(t[i]), check=False)
            except TrajectoryError as err:
                raise err.at(first_index + i, None) from None
            theta[i, newton] = th[newton]
            prev_pose, prev_theta = pose, th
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


def _singular(J: Array, ks: Array) -> bool:
    try:
        np.linalg.inv(np.linalg.inv(J)[np.arange(6), ks, :])
    except np.linalg.LinAlgError:
        return True
    return False


def inverse_batch(robot: ParallelRobot, t: Array, xyz: Array, rpy: Array, omega: Array,
                  v: Array, domega: Array, a: Array, *, wrench: Array | None = None,
                  max_condition: float | None = None,
                  previous: tuple[Pose, Array] | None = None, first_index: int = 0,
                  ) -> tuple[Array, Array, Array, Array, Array]:
    """Efforts for n samples at once (see the module docstring).

    Args:
        wrench: External (f, m) at the declared platform mass center, world axes: (6,)
            for all samples or (n, 6).
    Returns:
        (φ (n, 6), q (n, 6), q̇ (n, 6), θ (n, 6, 6), scaled condition number of T (n,)).
    Raises:
        WorkspaceError, JointLimitError, BranchLostError, SingularConfigurationError
        naming the sample (``first_index`` is added to the indices).
    """
    R = rotations_from_rpy(rpy)
    r = R @ robot.com
    c_dot = v + np.cross(omega, r)  # twists at C_M (Eq. 12.10)
    c_ddot = a + np.cross(domega, r) + np.cross(omega, np.cross(omega, r))
    core = _core(robot, t, R, np.asarray(xyz, dtype=float), np.concatenate([omega, c_dot], 1),
                 np.concatenate([domega, c_ddot], 1), wrench=wrench,
                 max_condition=max_condition, previous=previous, first_index=first_index)
    b = batched_robot(robot)
    idx = np.arange(6)
    return (core["phi"], core["theta"][:, idx, b.ks], core["theta_d"][:, idx, b.ks],
            core["theta"], core["cond_T"])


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
    for i in range(n):
        M36 = pin.crba(model, data, q36[i])
        for j in range(6):
            blocks[i, j] = M36[6 * j:6 * j + 6, 6 * j:6 * j + 6]
    T = core["T"]
    L = core["J_inv"] @ T[:, None]
    Ic = R @ robot.inertia @ R.transpose(0, 2, 1)
    MM = np.zeros((n, 6, 6))
    MM[:, :3, :3] = Ic
    MM[:, 3:, 3:] = robot.mass * np.eye(3)
    M = T.transpose(0, 2, 1) @ MM @ T + np.einsum("njba,njbc,njcd->nad", L, blocks, L)
    M = 0.5 * (M + M.transpose(0, 2, 1))
    qdd = np.linalg.solve(M, (np.asarray(phi, float) - core["phi"])[..., None])[..., 0]
    return {"tdot": np.einsum("nab,nb->na", T, qdd), "theta": core["theta"], "q": q,
            "qd": qd, "phi": np.asarray(phi, float)}


def _core(robot: ParallelRobot, t: Array, R: Array, p: Array, tw: Array, tw_dot: Array, *,
          wrench: Array | None = None, max_condition: float | None = None,
          previous: tuple[Pose, Array] | None = None, first_index: int = 0,
          checks: bool = True) -> dict[str, Array]:
    """The batched recursive path from poses and twists at C_M (angular first)."""
    with np.errstate(all="ignore"):  # non-finite results are caught and reported
        return _core_unchecked(robot, t, R, p, tw, tw_dot, wrench=wrench,
                               max_condition=max_condition, previous=previous,
                               first_index=first_index, checks=checks)


def _core_unchecked(robot: ParallelRobot, t: Array, R: Array, p: Array, tw: Array,
                    tw_dot: Array, *, wrench: Array | None, max_condition: float | None,
                    previous: tuple[Pose, Array] | None, first_index: int,
                    checks: bool) -> dict[str, Array]:
    from ..kinematics.jacobians import scaled_condition_batch, scaled_condition_batch_exact

    b = batched_robot(robot)
    model, data = b.legs.model, b.legs.data
    n = len(t)
    omega, c_dot, domega, c_ddot = tw[:, :3], tw[:, 3:], tw_dot[:, :3], tw_dot[:, 3:]
    theta = leg_joints(b, R, p, t, previous=previous or (robot.home, robot.q_home),
                       first_index=first_index, from_home=previous is None, checks=checks)
    r = R @ robot.com
    # pass 1: leg Jacobians J_J (Eq. 12.13) from the world-frame joint Jacobians: a
    # column (v_o; ω) moves C_M (at c) with ċ = v_o + ω × c; angular rows first
    Jw = np.empty((n, 6, 36))
    q36 = theta.reshape(n, 36)
    joint_jacobians = pin.computeJointJacobians
    for i in range(n):
        Jw[i] = joint_jacobians(model, data, q36[i])
    c = p + r
    Jw = Jw.reshape(n, 6, 6, 6).transpose(0, 2, 1, 3)  # (n, leg, row, joint)
    J = np.empty((n, 6, 6, 6))
    J[:, :, :3] = Jw[:, :, 3:]
    J[:, :, 3:] = Jw[:, :, :3] + np.cross(Jw[:, :, 3:], c[:, None, :, None], axisa=2,
                                          axisb=2, axisc=2)
    try:
        J_inv = np.linalg.inv(J)
        T_inv = J_inv[:, np.arange(6), b.ks, :]
        T = np.linalg.inv(T_inv)
    except np.linalg.LinAlgError:
        i = next((i for i in range(n) if _singular(J[i], b.ks)), 0)
        raise SingularConfigurationError(float(t[i]), "singular configuration (T or a leg "
                                         "Jacobian is not invertible)",
                                         index=first_index + i) from None
    cond_T, bound_legs = scaled_condition_batch(robot, J, T, J_inv)
    if max_condition is not None:
        bad_T = ~(cond_T < max_condition)
        maybe = np.flatnonzero(~(bound_legs.max(axis=1) < max_condition))
        bad_legs = np.zeros(n, dtype=bool)
        if len(maybe):  # exact 2-norm only where the cheap bound says it may be too large
            exact = scaled_condition_batch_exact(robot, J[maybe])
            bad_legs[maybe[~(exact.max(axis=1) < max_condition)]] = True
        if np.any(bad_T | bad_legs):
            i = int(np.argmax(bad_T | bad_legs))
            if bad_T[i]:
                msg = (f"platform near-singular: condition number of T {cond_T[i]:.3g} "
                       f"exceeds {max_condition:.3g}")
            else:
                c_legs = scaled_condition_batch_exact(robot, J[i:i + 1])[0]
                leg = int(np.argmax(c_legs))
                msg = (f"leg {leg + 1} near-singular: condition number of its Jacobian "
                       f"{c_legs[leg]:.3g} exceeds {max_condition:.3g}")
            raise SingularConfigurationError(float(t[i]), msg, index=first_index + i)
    theta_d = np.einsum("njab,nb->nja", J_inv, tw)
    # pass 2: drift J̇_J θ̇_J, the classical acceleration of C_M at zero joint acceleration:
    # the world-frame spatial acceleration (v̇_o; ω̇) = J̇_w θ̇ gives c̈ = v̇_o + ω̇ × c + ω × ċ
    dJw = np.empty((n, 6, 36))
    qd36 = theta_d.reshape(n, 36)
    time_variation = pin.computeJointJacobiansTimeVariation
    for i in range(n):
        dJw[i] = time_variation(model, data, q36[i], qd36[i])
    spatial = np.einsum("nrjk,njk->njr", dJw.reshape(n, 6, 6, 6), theta_d)  # (n, leg, 6)
    drift = np.empty((n, 6, 6))
    drift[:, :, :3] = spatial[:, :, 3:]
    drift[:, :, 3:] = (spatial[:, :, :3] + np.cross(spatial[:, :, 3:], c[:, None, :])
                       + np.cross(omega[:, None, :], c_dot[:, None, :]))
    theta_dd = np.einsum("njab,njb->nja", J_inv, tw_dot[:, None, :] - drift)
    # pass 3: RNEA of all legs at once, plus joint damping
    tau = np.empty((n, 36))
    qdd36 = theta_dd.reshape(n, 36)
    for i in range(n):
        tau[i] = pin.rnea(model, data, q36[i], qd36[i], qdd36[i])
    tau += b.legs.damping * qd36
    legs_wrench = np.einsum("njba,njb->na", J_inv, tau.reshape(n, 6, 6))  # Σ J⁻ᵀ τ_J
    # platform Newton-Euler (Eq. 12.11) at C_M, world axes
    Ic = R @ robot.inertia @ R.transpose(0, 2, 1)
    Iw = np.einsum("nab,nb->na", Ic, omega)
    w = np.empty((n, 6))
    w[:, :3] = np.einsum("nab,nb->na", Ic, domega) + np.cross(omega, Iw)
    w[:, 3:] = robot.mass * (c_ddot - robot.gravity)
    if wrench is not None:
        W = np.broadcast_to(np.asarray(wrench, dtype=float), (n, 6))
        f, m = W[:, :3], W[:, 3:]
        offset = R @ (robot.declared_com - robot.com)
        w[:, :3] -= m + np.cross(offset, f)
        w[:, 3:] -= f
    w += legs_wrench
    phi = np.einsum("nba,nb->na", T, w)
    if not np.all(np.isfinite(phi)):
        i = int(np.argmax(~np.isfinite(phi).all(axis=1)))
        raise TrajectoryError(float(t[i]), "the efforts are not finite (velocities or "
                              "accelerations too large)", index=first_index + i)
    return {"phi": phi, "theta": theta, "theta_d": theta_d, "J_inv": J_inv, "T": T,
            "cond_T": cond_T}




PARALLEL_MIN = 20_000  # samples; below this a second process costs more than it saves


def _run_block(robot: ParallelRobot, traj, start: int, stop: int, wrench, max_condition,
               chunk: int, progress=None, total: int = 0, keep_theta: bool = True):
    """Samples [start, stop) chunk by chunk, the branch followed from home or from the
    sample before ``start`` (which closed-form legs reproduce exactly). Without
    ``keep_theta`` the leg joints are not kept (an empty array is returned for them)."""
    n = stop - start
    out = (np.empty((n, 6)), np.empty((n, 6)), np.empty((n, 6)),
           np.empty((n if keep_theta else 0, 6, 6)), np.empty(n))
    previous = None
    if start > 0:  # recompute the sample before the block: its joints seed the branch check
        res = inverse_batch(robot, traj.t[start - 1:start], traj.xyz[start - 1:start],
                            traj.rpy[start - 1:start], traj.omega[start - 1:start],
                            traj.v[start - 1:start], traj.domega[start - 1:start],
                            traj.a[start - 1:start], wrench=wrench, first_index=start - 1)
        previous = (Pose(traj.xyz[start - 1], rotations_from_rpy(
            traj.rpy[start - 1:start])[0]), res[3][0])
    for s in range(start, stop, chunk):
        e = min(stop, s + chunk)
        sl = slice(s, e)
        res = inverse_batch(robot, traj.t[sl], traj.xyz[sl], traj.rpy[sl], traj.omega[sl],
                            traj.v[sl], traj.domega[sl], traj.a[sl], wrench=wrench,
                            max_condition=max_condition, previous=previous, first_index=s)
        for buf, r in zip(out, res):
            if len(buf):
                buf[s - start:e - start] = r
        previous = (Pose(traj.xyz[e - 1], rotations_from_rpy(traj.rpy[e - 1:e])[0]),
                    res[3][-1])
        if progress is not None:
            progress(e, total)
    return out


_JOB: tuple = ()


def _ignore_sigint() -> None:
    """Workers leave Ctrl-C to the parent, which stops the pool and reports once."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _worker(bounds: tuple[int, int]):
    robot, traj, wrench, max_condition, chunk, keep_theta = _JOB
    try:
        return "ok", _run_block(robot, traj, bounds[0], bounds[1], wrench, max_condition, chunk,
                                keep_theta=keep_theta)
    except TrajectoryError as err:  # sent back as plain data: the class and its fields
        return "error", (type(err).__name__, err.t, err.message, err.index)


def inverse_chunks(robot: ParallelRobot, traj, *, wrench: Array | None = None,
                   max_condition: float | None = None, chunk: int = CHUNK,
                   progress: Callable[[int, int], None] | None = None,
                   workers: int | None = None, keep_theta: bool = True):
    """:func:`inverse_batch` over a whole trajectory, ``chunk`` samples at a time.

    With ``workers`` > 1 (default: 2 for trajectories of ``PARALLEL_MIN`` samples or more
    on a machine with two cores, when every leg has a closed form), the samples are
    split into contiguous blocks computed in forked processes.
    """
    n = len(traj)
    b = batched_robot(robot)
    if workers is None:
        workers = 2 if (n >= PARALLEL_MIN and (os.cpu_count() or 1) >= 2
                        and all(cf is not None for cf in b.closed)) else 1
    if workers <= 1 or any(cf is None for cf in b.closed):
        return _run_block(robot, traj, 0, n, wrench, max_condition, chunk, progress, n,
                          keep_theta)
    global _JOB
    _JOB = (robot, traj, wrench, max_condition, chunk, keep_theta)
    edges = np.linspace(0, n, workers + 1).astype(int)
    blocks = [(int(edges[k]), int(edges[k + 1])) for k in range(workers)]
    ctx = multiprocessing.get_context("fork")
    try:
        with ctx.Pool(workers, initializer=_ignore_sigint) as pool:
            results = []
            for k, result in enumerate(pool.imap(_worker, blocks)):
                results.append(result)
                if progress is not None:
                    progress(blocks[k][1], n)
    finally:
        _JOB = ()
    errors = [r[1] for r in results if r[0] == "error"]
    if errors:
        name, t_s, message, index = min(errors, key=lambda e: e[3] if e[3] is not None else n)
        raise _ERRORS[name](t_s, message, index=index)
    parts = [r[1] for r in results]
    return tuple(np.concatenate([p[k] for p in parts]) for k in range(5))


_ERRORS = {cls.__name__: cls for cls in (WorkspaceError, JointLimitError, BranchLostError,
                                         SingularConfigurationError, TrajectoryError)}
