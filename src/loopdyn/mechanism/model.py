"""A mechanism: a Pinocchio spanning tree, loop closures, actuated joints and an optional
task frame (Angeles Sect. 12.2 in its general form).

:class:`MechanismSpec` is what a loader produces (any file format); :func:`build`
checks it and gives the constant :class:`Mechanism` (the Pinocchio ``Model``, the
closure frames, the actuation map); scratch data lives in the engines' own objects,
as with Pinocchio's ``Model``/``Data`` split.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ..defaults import MAX_GEAR
from ..errors import InputError, ModelError, did_you_mean
from ..spatial import Array

CLOSURE_ROWS = {"point": 3, "weld": 6, "hinge": 5}
MAX_VELOCITIES = 128  # joint velocities a mechanism may have (memory: see build)
TASK_AXES = "xyzrpy"


def task_indices(mask: str) -> list[int] | None:
    """The coordinates a task mask names, as indices into x y z roll pitch yaw (the
    letters in that order; a ``y`` after ``z``, ``r`` or ``p`` is the yaw), or None when
    the mask is not such a subset."""
    out, start = [], 0
    for c in mask:
        k = TASK_AXES.find(c, start)
        if k < 0:
            return None
        out.append(k)
        start = k + 1
    return out or None


@dataclass(frozen=True)
class Closure:
    """Frames ``frame_a`` and ``frame_b`` held together: their origins (``point``, 3
    rows), their whole poses (``weld``, 6 rows), or their origins and ``axis`` (unit,
    in ``frame_a``, the same coordinates in ``frame_b``) (``hinge``, 5 rows)."""

    kind: str
    frame_a: str
    frame_b: str
    axis: tuple[float, float, float] | None = None

    @property
    def rows(self) -> int:
        return CLOSURE_ROWS[self.kind]


@dataclass(frozen=True)
class Task:
    """A frame whose masked pose coordinates are the independent coordinates:
    ``mask`` a subset of ``xyzrpy`` in that order (``xyz``: its origin's position)."""

    frame: str
    mask: str = "xyzrpy"


@dataclass
class MechanismSpec:
    """What a loader hands over: the tree (``model``: Pinocchio, its frames named as in
    the file), closures, actuated joints, each with a ``gear`` (MuJoCo's: the joint's
    generalized force is gear × the actuator's effort), an optional task, and a start
    pose for assembling (``q_guess``; Pinocchio's neutral configuration when None)."""

    name: str
    model: pin.Model
    closures: list[Closure]
    actuated: list[str]
    task: Task | None = None
    gear: list[float] | None = None
    q_guess: Array | None = None
    home: dict[str, float] | None = None  # actuated joint values at home, if given
    home_pose: Array | None = None  # or the task frame's x y z roll pitch yaw at home
    armature: Array | None = None  # (nv,) reflected inertia added to the mass matrix
    damping: Array | None = None  # (nv,) viscous damping: a generalized force -c v
    # (nv,) joint springs on one-axis joints: a generalized force -k (q - q_spring), and
    # their zeros q_spring (MJCF stiffness and qpos_spring; None: none)
    stiffness: Array | None = None
    spring_zero: Array | None = None
    source: str = ""
    notes: list[str] = field(default_factory=list)  # what the loader could not keep
    # (nv,) Coulomb friction (MJCF frictionloss, URDF <dynamics friction>); None: the
    # tree's own (Pinocchio's URDF parse fills model.friction)
    friction: Array | None = None
    # (n_a,) per actuated joint the bound of its negative efforts (joint side) where it
    # differs from model.effortLimit (an asymmetric MJCF forcerange); NaN: symmetric
    effort_negative: Array | None = None
    # how a floating base is held (loopdyn.mechanism.base): "free" as the file has it (a
    # floating one refused), "fixed" welded to the world at its home pose
    base: str = "free"
    locked: tuple[str, ...] = ()  # joints held at their home values (loopdyn.mechanism.base)
    # bodies held to the world (loopdyn.mechanism.contacts): (name, kind, axis or None)
    # still to be added; once added, their names (a closure each, frame_a the name)
    contacts: tuple = ()
    contact_names: tuple[str, ...] = ()


@dataclass
class Mechanism:
    """The constant model of a mechanism (no scratch data).

    ``S`` (nv, n_a) maps actuator efforts to generalized forces; ``act_v`` and ``act_j``
    are the velocity indices and joint ids of the actuated joints; ``frame_ids`` the
    Pinocchio frames of each closure (a, b); ``task_id`` the task frame (or -1).
    """

    name: str
    model: pin.Model
    closures: tuple[Closure, ...]
    actuated: tuple[str, ...]
    task: Task | None
    S: Array
    act_v: Array
    act_j: Array
    gear: Array
    frame_ids: tuple[tuple[int, int], ...]
    task_id: int
    armature: Array
    damping: Array
    q_guess: Array
    home: dict[str, float] | None
    source: str = ""
    notes: tuple[str, ...] = ()
    # (nv,) Coulomb friction per velocity [N or N m]: not in the rigid-body efforts nor in
    # the simulation; :func:`loopdyn.limits.mechanism_friction` gives it as a term apart
    friction: Array | None = None
    # (n_a,) the actuated joints' negative effort bounds where asymmetric (NaN elsewhere;
    # None: all symmetric): :func:`loopdyn.limits.mechanism_negative_ratings`
    effort_negative: Array | None = None
    # the closures that hold a body to the world (--contacts): their frame_a names
    contacts: tuple[str, ...] = ()
    # joint springs (MechanismSpec.stiffness): their velocity and q slots, k, zeros
    springs: tuple = ((), (), (), ())

    def spring_force(self, q: Array) -> Array:
        """(nv,) the generalized force the joints' springs need held: k (q - q_spring)
        at their velocity slots (the springs exert minus this)."""
        out = np.zeros(self.model.nv)
        iv, iq, k, q0 = self.springs
        if len(iv):
            out[iv] = k * (np.asarray(q)[iq] - q0)
        return out

    @property
    def nv(self) -> int:
        return self.model.nv

    @property
    def n_rows(self) -> int:
        return sum(c.rows for c in self.closures)

    @property
    def task_rows(self) -> Array:
        """Indices, in [v_x v_y v_z w_x w_y w_z] (a frame's linear then angular
        velocity, world axes), of the task's masked coordinates."""
        if self.task is None:
            return np.zeros(0, dtype=int)
        return np.array(task_indices(self.task.mask))


def _frame(model: pin.Model, name: str, source: str, where: str) -> int:
    """The first frame of that name, of any type (a link, a joint or an added frame)."""
    if not model.existFrame(name):
        names = [f.name for f in model.frames]
        raise InputError(source, where, f"no frame or link named '{name}'"
                         + did_you_mean(name, names))
    return int(model.getFrameId(name))


def build(spec: MechanismSpec) -> Mechanism:
    """Check a loader's spec and make the constant mechanism model (not yet assembled:
    :func:`loopdyn.mechanism.kinematics.assemble` closes the loops).

    Raises:
        InputError: An unknown frame or joint (the nearest names given), an actuated
            joint that is not a one-dof joint, a bad closure kind, axis or task mask;
            more than :data:`MAX_VELOCITIES` joint velocities.
    """
    model, source = spec.model, spec.source or spec.name
    if model.nv > MAX_VELOCITIES:
        raise InputError(source, None, f"{model.nv} joint velocities: more than the "
                         f"{MAX_VELOCITIES} a mechanism may have (Pinocchio's work space of a "
                         "tree grows as its joints times its velocities squared: some 140 MB "
                         f"a copy at {MAX_VELOCITIES})")
    _check_tree(model, source)
    frame_ids = []
    for k, c in enumerate(spec.closures):
        where = f"closure {k + 1} ({c.frame_a}, {c.frame_b})"
        if c.kind not in CLOSURE_ROWS:
            raise InputError(source, where, f"type '{c.kind}' is not one of "
                             f"{', '.join(CLOSURE_ROWS)}" + did_you_mean(c.kind, CLOSURE_ROWS))
        if c.kind == "hinge":
            axis = np.asarray(c.axis if c.axis is not None else (), dtype=float)
            if axis.shape != (3,) or not np.all(np.isfinite(axis)) or np.linalg.norm(axis) < 1e-9:
                raise InputError(source, where, "a hinge closure needs an axis of three "
                                 "finite numbers, not all zero")
        fa = _frame(model, c.frame_a, source, where)
        fb = _frame(model, c.frame_b, source, where)
        if fa == fb:
            raise InputError(source, where, "closes a frame on itself")
        frame_ids.append((fa, fb))
    if not spec.actuated:
        raise InputError(source, "actuated", "no actuated joint (name them with --actuated "
                         "JOINT,...)")
    if len(set(spec.actuated)) != len(spec.actuated):
        raise InputError(source, "actuated", "a joint is named twice")
    joint_names = [model.names[j] for j in range(1, model.njoints)]
    act_v, act_j = [], []
    for name in spec.actuated:
        if not model.existJointName(name):
            raise InputError(source, f"actuated joint '{name}'", "no such joint"
                             + did_you_mean(name, joint_names))
        j = model.getJointId(name)
        if model.nvs[j] != 1:
            raise InputError(source, f"actuated joint '{name}'", "is not a one-dof joint "
                             f"(it has {model.nvs[j]} velocities)")
        act_v.append(model.idx_vs[j])
        act_j.append(j)
    n_a = len(spec.actuated)
    gear = np.ones(n_a) if spec.gear is None else np.asarray(spec.gear, dtype=float)
    if gear.shape != (n_a,) or not np.all(np.isfinite(gear)) or np.any(gear == 0):
        raise InputError(source, "gear", "one finite, non-zero gear per actuated joint")
    bad = np.flatnonzero(~((np.abs(gear) >= 1.0 / MAX_GEAR) & (np.abs(gear) <= MAX_GEAR)))
    if bad.size:
        k = int(bad[0])
        raise InputError(source, f"gear of '{spec.actuated[k]}'", f"{gear[k]:g} is not a "
                         f"drive's ratio (from {1.0 / MAX_GEAR:g} to {MAX_GEAR:g} in size)")
    S = np.zeros((model.nv, n_a))
    S[act_v, np.arange(n_a)] = gear
    task_id = -1
    if spec.task is not None:
        mask = spec.task.mask
        rows = task_indices(mask)
        if rows is None:
            raise InputError(source, "task", f"mask '{mask}' is not a subset of "
                             "'xyzrpy' written in that order")
        rot = [k for k in rows if k >= 3]
        if rot and len(rot) != 3:
            raise InputError(source, "task", f"mask '{mask}': the orientation is a task "
                             "coordinate whole (r, p and y) or not at all")
        task_id = _frame(model, spec.task.frame, source, "task")
    armature = np.zeros(model.nv) if spec.armature is None else np.asarray(spec.armature,
                                                                          dtype=float)
    damping = np.zeros(model.nv) if spec.damping is None else np.asarray(spec.damping,
                                                                        dtype=float)
    friction = np.array(model.friction if spec.friction is None else spec.friction,
                        dtype=float)
    for label, arr in (("armature", armature), ("damping", damping), ("friction", friction)):
        if arr.shape != (model.nv,) or not np.all(np.isfinite(arr)) or np.any(arr < 0):
            raise ModelError(f"{source}: {label}: one finite, non-negative value per "
                             "velocity of the tree")
    q_guess = pin.neutral(model) if spec.q_guess is None else np.asarray(spec.q_guess,
                                                                        dtype=float)
    if q_guess.shape != (model.nq,):
        raise ModelError(f"{source}: the start pose has {q_guess.size} values, the tree "
                         f"{model.nq}")
    if spec.home is not None:
        unknown = [k for k in spec.home if k not in spec.actuated]
        if unknown:
            raise InputError(source, f"home '{unknown[0]}'", "is not an actuated joint"
                             + did_you_mean(unknown[0], spec.actuated))
    negative = None
    if spec.effort_negative is not None:
        negative = np.asarray(spec.effort_negative, dtype=float).reshape(-1)
        if negative.shape != (n_a,) or np.any(negative[np.isfinite(negative)] <= 0):
            raise InputError(source, "effort range", "one positive bound (or NaN) of the "
                             "negative efforts per actuated joint")
    return Mechanism(spec.name, model, tuple(spec.closures), tuple(spec.actuated), spec.task,
                     S, np.array(act_v), np.array(act_j), gear, tuple(frame_ids), task_id,
                     armature, damping, q_guess, spec.home, source, tuple(spec.notes),
                     friction, negative, tuple(spec.contact_names), _springs(spec, source))


def _springs(spec: MechanismSpec, source: str) -> tuple:
    """(velocity slots, q slots, k, zeros) of the spec's springs on one-axis joints.

    Raises:
        ModelError: A stiffness that is negative or not finite, or on a joint of more
            than one axis.
    """
    model = spec.model
    if spec.stiffness is None:
        return ((), (), (), ())
    k = np.asarray(spec.stiffness, dtype=float).reshape(-1)
    zero = np.zeros(model.nv) if spec.spring_zero is None else np.asarray(
        spec.spring_zero, dtype=float).reshape(-1)
    if k.shape != (model.nv,) or zero.shape != (model.nv,) or not (
            np.all(np.isfinite(k)) and np.all(k >= 0) and np.all(np.isfinite(zero))):
        raise ModelError(f"{source}: stiffness: one finite, non-negative value per "
                         "velocity of the tree")
    iv, iq = [], []
    for j in range(1, model.njoints):
        i = model.idx_vs[j]
        if not np.any(k[i:i + model.nvs[j]] != 0):
            continue
        if model.nvs[j] != 1 or model.nqs[j] != 1:
            raise ModelError(f"{source}: a spring on joint '{model.names[j]}', not a "
                             "one-axis joint: not modelled")
        iv.append(i)
        iq.append(model.idx_qs[j])
    iv_a = np.array(iv, dtype=int)
    return (iv_a, np.array(iq, dtype=int), k[iv_a], zero[iv_a])


MAX_SIZE = 1e6  # [kg, m, kg m^2] no body of a robot is heavier, larger or further away


def _check_tree(model: pin.Model, source: str) -> None:
    """Every body's inertia and every joint's placement finite and of a robot's size
    (whatever parsed the file: a URDF's, an MJCF's, a mechanism file's tree).

    Raises:
        InputError: The joint or body named.
    """
    for j in range(1, model.njoints):
        I = model.inertias[j]
        mass, lever, inertia = float(I.mass), np.asarray(I.lever), np.asarray(I.inertia)
        if not (np.isfinite(mass) and 0.0 <= mass <= MAX_SIZE
                and np.all(np.isfinite(lever)) and np.abs(lever).max() <= MAX_SIZE
                and np.all(np.isfinite(inertia)) and np.abs(inertia).max() <= MAX_SIZE):
            raise InputError(source, f"body of joint '{model.names[j]}'", f"mass {mass:.6g} "
                             "kg, mass centre or inertia not finite or beyond a robot's "
                             f"size ({MAX_SIZE:g} in SI units)")
        X = model.jointPlacements[j].translation
        if not (np.all(np.isfinite(X)) and np.abs(X).max() <= MAX_SIZE):
            raise InputError(source, f"joint '{model.names[j]}'", "placement not finite or "
                             f"beyond {MAX_SIZE:g} m")


FINITE_LIMIT = 1e30  # joint limits at or beyond this (Pinocchio's default ±DBL_MAX) are none


@dataclass(frozen=True)
class PositionLimits:
    """The tree's one-coordinate joints that have position limits: their indices in q,
    lower and upper bounds (±inf for a side without one) and names."""

    index: Array
    lower: Array
    upper: Array
    names: tuple[str, ...]

    def first_past(self, q: Array, slack: float = 0.0) -> int | None:
        """The first of these joints past its limits by more than ``slack`` at q, or
        None."""
        if not self.index.size:
            return None
        x = np.asarray(q)[self.index]
        if (x >= self.lower - slack).all() and (x <= self.upper + slack).all():
            return None  # (the common case, cheaply: a stream's step)
        hit = self.first_row_past(x[None], slack, taken=True)
        return None if hit is None else hit[1]

    def first_row_past(self, Q: Array, slack: float = 0.0, taken: bool = False
                       ) -> tuple[int, int] | None:
        """(row, joint) of the first row of configurations Q (m, nq) with one of these
        joints past its limits by more than ``slack``, or None (``taken``: Q holds
        these joints' values only, (m, k))."""
        if not self.index.size or not len(Q):
            return None
        x = np.asarray(Q) if taken else np.asarray(Q)[:, self.index]
        bad = (x < self.lower - slack) | (x > self.upper + slack)
        rows = np.flatnonzero(bad.any(axis=1))
        if not rows.size:
            return None
        r = int(rows[0])
        return r, int(np.flatnonzero(bad[r])[0])

    def message(self, q: Array, k: int) -> str:
        """What joint k of these (its value at q) is past."""
        return (f"joint '{self.names[k]}' = {float(np.asarray(q)[self.index[k]]):.6g} is "
                f"past its limits [{self.lower[k]:.6g}, {self.upper[k]:.6g}]")


def position_limits(model: pin.Model) -> PositionLimits:
    """The position limits of a tree's one-coordinate joints (an empty range, URDF's 0,
    0 when lower and upper are left out as in example-parallel-robots, is no limit;
    nor are Pinocchio's ±DBL_MAX defaults)."""
    idx, lo, hi, names = [], [], [], []
    for j in range(1, model.njoints):
        if model.nqs[j] != 1 or model.nvs[j] != 1:
            continue
        i = model.idx_qs[j]
        a, b = float(model.lowerPositionLimit[i]), float(model.upperPositionLimit[i])
        if not a < b:
            continue
        if abs(a) < FINITE_LIMIT or abs(b) < FINITE_LIMIT:
            idx.append(i)
            lo.append(a if abs(a) < FINITE_LIMIT else -np.inf)
            hi.append(b if abs(b) < FINITE_LIMIT else np.inf)
            names.append(model.names[j])
    return PositionLimits(np.array(idx, dtype=int), np.array(lo, dtype=float),
                          np.array(hi, dtype=float), tuple(names))
