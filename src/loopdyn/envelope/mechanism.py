"""One chunk of an envelope of a mechanism: its poses reached on home's assembly branch,
and the efforts there at the states of :func:`loopdyn.envelope.bounds.design`.

The envelope's coordinates are the mechanism's independent coordinates u
(:func:`coordinates`): a task frame's masked pose (a task-space envelope) or the
actuated joints (a joint-space one), with their rates u̇ (a task's orientation rates are
ω, world axes, as in the trajectory files) and accelerations ü. The efforts are the
joint side's, gear × φ, and the rates the actuated joints' (the ratings' side:
:func:`loopdyn.limits.mechanism_ratings`).

A pose is reached from the last pose reached (home, at first) along the straight line
between their coordinates, in steps no longer than :data:`STEP` (scaled by the
mechanism's characteristic length for lengths), each step's closure solved from the
one before; where that fails, along the straight line from home. On the way every step
must close its loops, keep the coordinates determining the motion and stay in home's
working mode (the conditioning rule's mode test, :mod:`loopdyn.mechanism.conditioning`);
a pose then has a tree joint past its limits, or κ beyond the envelope's
``max_condition``, is out of reach too. The efforts at a pose are those of the
reference's inverse dynamics (:func:`loopdyn.mechanism.dynamics.inverse_sample`, the
idle modes at rest), exactly affine in ü and quadratic in u̇.
"""

from __future__ import annotations

import math
import threading
from dataclasses import replace

import numpy as np

from ..defaults import LIMIT_SLACK
from ..errors import InputError, LoopdynError
from ..spatial import Array
from . import bounds
from .spec import Coordinates, Payload, joint_coordinates, task_coordinates

STEP = 0.1  # [rad, or characteristic lengths] the longest step between closure solves
CLOSED = 1e-9  # [m or rad] the closure residual of a pose reached

_LOCAL = threading.local()


def coordinates_of(mech) -> Coordinates:
    """The envelope's coordinates of a mechanism: its task's masked degrees of freedom,
    or its actuated joints."""
    from ..mechanism.conditioning import linear_velocities
    from ..mechanism.model import task_indices

    n_a = len(mech.actuated)
    if mech.task is not None:
        return task_coordinates(task_indices(mech.task.mask) or [], n_a)
    angular = ~linear_velocities(mech)[np.asarray(mech.act_v, dtype=int)]
    return joint_coordinates(mech.actuated, angular, n_a)


def with_payload(asm, payload: Payload | None):
    """The assembled mechanism with ``payload`` fixed to its task frame's body (its mass
    centre and inertia in the task frame's axes).

    Raises:
        InputError: A payload and no task frame.
    """
    if payload is None:
        return asm
    import pinocchio as pin

    mech = asm.mech
    if mech.task is None:
        raise InputError(None, "payload", "is fixed to the task frame, and this envelope has "
                         "none: give --task FRAME[:MASK]")
    model = pin.Model(mech.model)
    frame = model.frames[mech.task_id]
    j = frame.parentJoint
    extra = pin.Inertia(payload.mass, np.asarray(payload.com, dtype=float),
                        np.asarray(payload.inertia, dtype=float))
    model.inertias[j] = model.inertias[j] + frame.placement.act(extra)
    return asm.with_mechanism(replace(mech, model=model))


def load_model(argument: str, payload: Payload | None, task: str | None,
               loops: str | None):
    """The assembled mechanism of a task, loaded once per thread of each worker."""
    cache = getattr(_LOCAL, "models", None)
    if cache is None:
        cache = _LOCAL.models = {}
    key = (argument, task, loops, None if payload is None else payload.key())
    if key not in cache:
        from ..mechanism.loading import load_mechanism, parse_task

        asm = load_mechanism(argument, loops=loops,
                             task=parse_task(task) if task else None)
        cache[key] = with_payload(asm, payload)
    return cache[key]


def body_mass(mech) -> float:
    """The mass of the task frame's body [kg] (NaN without a task)."""
    if mech.task is None:
        return math.nan
    j = mech.model.frames[mech.task_id].parentJoint
    return float(mech.model.inertias[j].mass)


class _Walk:
    """The way from pose to pose on home's branch (see the module docstring)."""

    def __init__(self, asm) -> None:
        from ..mechanism.conditioning import Conditioning, characteristic_length
        from ..mechanism.kinematics import Scratch, coordinates, shaping
        from ..mechanism.model import position_limits

        mech = self.mech = asm.mech
        self.s = Scratch.of(mech)
        self.rule = Conditioning(mech, 0, None)
        self.limits = position_limits(mech.model)
        self.q_home = np.asarray(asm.q_home, dtype=float)
        self.u_home = coordinates(mech, self.s, self.q_home)
        self.T_home = self.rule.scaled(shaping(mech, self.s, self.q_home).T)
        linear = ~coordinates_of(mech).angular  # the coordinates in metres
        self.step = np.where(linear, STEP * characteristic_length(mech), STEP)
        self.last = (self.q_home, self.u_home, self.T_home)

    def reach(self, u: Array) -> tuple[int, str, tuple | None]:
        """(status, message, (q, its shaping, T̂) or None) of the pose at coordinates
        ``u``."""
        got = self._line(*self.last, u)
        if got[2] is None and self.last[0] is not self.q_home:
            got = self._line(self.q_home, self.u_home, self.T_home, u)
        if got[2] is not None:
            q, _, Th = got[2]
            self.last = (q, u, Th)
        return got

    def _line(self, q: Array, u0: Array, Th: Array, u1: Array):
        from ..mechanism.kinematics import shaping, solve_positions

        mech, s = self.mech, self.s
        k = max(1, int(np.ceil(float(np.max(np.abs(u1 - u0) / self.step, initial=0.0)))))
        for j in range(1, k + 1):
            target = u1 if j == k else u0 + (j / k) * (u1 - u0)
            try:
                q, err, _ = solve_positions(mech, s, q, target)
            except (LoopdynError, np.linalg.LinAlgError):
                err = np.inf
            if not err < CLOSED:
                return 1, "the loops do not close here (out of the workspace)", None
            try:
                shp = shaping(mech, s, q)
            except (LoopdynError, np.linalg.LinAlgError):
                return 3, "singular: the coordinates do not determine the motion", None
            if shp.rank_UN < shp.UN.shape[0]:
                return 3, "singular: the coordinates do not determine the motion", None
            new = self.rule.scaled(shp.T)
            if not self.rule.same_mode(Th[None], new[None])[0]:
                return 3, "past a singular configuration from home (det T changes sign)", None
            Th = new
        bad = self.limits.first_past(q, LIMIT_SLACK)
        if bad is not None:
            i = self.limits.index[bad]
            return 2, (f"joint {self.limits.names[bad]} = {q[i]:.6g} is past its limits "
                       f"[{self.limits.lower[bad]:.6g}, {self.limits.upper[bad]:.6g}]"), None
        return 0, "", (q, shp, Th)


def evaluate(task) -> tuple[Array, Array, list[str], Array, Array, Array]:
    """(status (n,), messages, φ (n, S, m) joint side, q̇ (n, S, m) the actuated
    joints', κ (n,), the poses' coordinates (n, d)) of one chunk (a
    :class:`loopdyn.envelope.sweep.Task` of a mechanism), S the states of
    :func:`loopdyn.envelope.bounds.design`."""
    from ..mechanism.dynamics import inverse_sample
    from ..mechanism.kinematics import closure_inverse

    asm = load_model(task.robot, task.payload, task.task, task.loops)
    mech = asm.mech
    walk = _Walk(asm)
    n = len(task.offsets)
    m = len(mech.actuated)
    vel_step = np.where(task.velocity > 0, task.velocity, 1.0)
    acc_step = np.where(task.acceleration > 0, task.acceleration, 1.0)
    vel, acc = bounds.design(vel_step, acc_step)
    S = len(vel)
    U = walk.u_home + task.offsets
    status = np.zeros(n, dtype=np.int8)
    messages = [""] * n
    phi = np.full((n, S, m), np.nan)
    qd = np.full((n, S, m), np.nan)
    cond = np.full(n, np.nan)
    gear = np.asarray(mech.gear, dtype=float)
    act = np.asarray(mech.act_v, dtype=int)
    for i in range(n):
        code, message, state = walk.reach(U[i])
        if state is None:
            status[i], messages[i] = code, message
            continue
        q, shp, _ = state
        kappa = float(walk.rule.condition(shp.T[None])[0])
        cond[i] = kappa
        if not kappa <= task.max_condition:
            status[i] = 3
            messages[i] = (f"near-singular: the scaled condition number of T {kappa:.3g} "
                           f"exceeds {task.max_condition:.3g}")
            continue
        try:
            inverse = closure_inverse(mech, walk.s, q)  # one factorization for the states
            for r in range(S):
                res = inverse_sample(mech, walk.s, q, vel[r], acc[r], shp=shp,
                                     closure_inv=inverse)
                phi[i, r] = gear * res.phi
                qd[i, r] = res.v[act]
        except (LoopdynError, np.linalg.LinAlgError) as err:
            status[i], messages[i] = 4, str(err)
            phi[i], qd[i] = np.nan, np.nan
    return status, messages, phi, qd, cond, U
