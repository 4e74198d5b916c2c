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

from collections.abc import Callable, Iterator
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ..errors import (
    SingularConfigurationError,
    TrajectoryError,
)
from ..model.robot import ParallelRobot
from ..spatial import Array, Pose, motion_at_point, rotation_from_rpy
from . import compiled

from .legs import BatchedRobot, batched_robot, leg_joints  # noqa: F401 (the engine's API)
from .packing import Pack, places

CHUNK = 4096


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
    cond = core["condition"] if core["condition"] is not None else np.full(len(t), np.nan)
    # (the legs' joints copied out of the kernels' run buffer, which can then go)
    return BatchEfforts(core["phi"], core["theta"][:, idx, b.ks],
                        core["theta_d"][:, idx, b.ks], core["theta"].copy(), cond)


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
    from ..kinematics.jacobians import condition as kappa_of
    from ..mechanism.fast_model import kernels as mechanism_kernels

    b = batched_robot(robot)
    n = len(t)
    # leg Jacobians at C_M, J_J⁻¹, T, θ̇_J (Eq. 12.17) and θ̈_J (Eq. 12.23): compiled, its
    # arrays in the run's buffer X (packing: the legs' joints written there, the other
    # inputs copied in, the outputs views of it)
    arr = b.arrays
    X = Pack(compiled.KINEMATICS_SLOTS, float, {
        "theta": (n, 6, 6), "c": p + R @ robot.com, "offset": R @ robot.com,
        "tw": np.asarray(tw, dtype=float), "tw_dot": np.asarray(tw_dot, dtype=float),
        "J_inv": (n, 6, 6, 6), "T": (n, 6, 6), "theta_d": (n, 6, 6), "theta_dd": (n, 6, 6),
        "bound": (n,)})
    theta, tw, tw_dot = X["theta"], X["tw"], X["tw_dot"]
    leg_joints(b, R, p, t, previous=previous or (robot.home, robot.theta_home),
               first_index=first_index, from_home=previous is None, checks=checks,
               run_length=run_length, out=theta, rates=(tw, tw_dot))
    J_inv, T, theta_d, theta_dd = X["J_inv"], X["T"], X["theta_d"], X["theta_dd"]
    offset, bound = X["offset"], X["bound"]
    P = places(arr.G, X)
    kinematics = compiled.kernel("batch_kinematics", run_length)
    found = [i for i in compiled.in_threads(
        lambda start, stop: kinematics(arr.G.buffer, arr.prism, arr.ks, X.buffer, P, start,
                                       stop), n,
        parallel=compiled.is_jit(kinematics)) if i >= 0]
    bad = found[0] if found else -1
    if bad >= 0:
        raise SingularConfigurationError(float(t[bad]), "singular configuration (T or a leg "
                                         "Jacobian is not invertible)",
                                         index=first_index + bad) from None
    # κ (kinematics.jacobians.condition): exact where asked for, else only where the
    # cheap bound says it may exceed the limit
    modes = mechanism_kernels(run_length).modes
    kappa = kappa_of(robot, J_inv, R, offset, modes) if condition else None
    if max_condition is not None:
        maybe = np.flatnonzero(~(bound < max_condition))
        if len(maybe):
            exact = kappa[maybe] if kappa is not None else \
                kappa_of(robot, J_inv[maybe], R[maybe], offset[maybe], modes)
            bad = np.flatnonzero(~(exact < max_condition))
            if len(bad):
                i = int(maybe[bad[0]])
                raise SingularConfigurationError(
                    float(t[i]), f"near-singular: the scaled condition number of T "
                    f"{exact[bad[0]]:.3g} exceeds {max_condition:.3g}", index=first_index + i)
        # and no singular configuration crossed between samples
        _no_crossing(robot, t, R, p, theta, T, previous or (robot.home, robot.theta_home),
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
            "condition": kappa}


def condition_at_poses(robot: ParallelRobot, R: Array, p: Array, theta: Array) -> Array:
    """κ (n,) (:func:`loopdyn.kinematics.jacobians.condition`) at the platform poses R
    (n, 3, 3), p (n, 3) with the legs' joints ``theta`` (n, 6, 6) there; inf where T or a
    leg Jacobian is singular."""
    from ..kinematics.jacobians import condition as kappa_of
    from ..mechanism.fast_model import kernels as mechanism_kernels

    n = len(R)
    arr = batched_robot(robot).arrays
    X = Pack(compiled.KINEMATICS_SLOTS, float, {
        "theta": np.asarray(theta, dtype=float), "c": p + R @ robot.com,
        "offset": R @ robot.com, "tw": (n, 6), "tw_dot": (n, 6), "J_inv": (n, 6, 6, 6),
        "T": (n, 6, 6), "theta_d": (n, 6, 6), "theta_dd": (n, 6, 6), "bound": (n,)})
    P = places(arr.G, X)
    kinematics = compiled.kernel("batch_kinematics", n)
    singular = np.zeros(n, dtype=bool)
    start = 0
    while start < n:  # past each singular pose
        bad = kinematics(arr.G.buffer, arr.prism, arr.ks, X.buffer, P, start, n)
        if bad < 0:
            break
        singular[bad] = True
        start = bad + 1
    kappa = np.full(n, np.inf)
    ok = ~singular
    kappa[ok] = kappa_of(robot, X["J_inv"][ok], R[ok], X["offset"][ok],
                         mechanism_kernels(n).modes)
    return kappa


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
