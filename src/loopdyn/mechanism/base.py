"""How a model's base is held (issue 22, floating bases).

A free joint from the world whose motions neither the closures nor the independent
coordinates fix is a floating base: a legged robot as it is published (an MJCF
``<freejoint/>`` on the pelvis). Left alone its six motions would be idle modes and the
robot would fall, with "efforts" of a robot in free fall; so such a model is refused
(:func:`floating_joints`, :func:`check_base`) unless the user says how the base is held:

- ``fixed`` (``--fix-base``, ``"base": "fixed"`` in a mechanism file): the free joint
  locked at its home pose (the file's start pose: an MJCF keyframe ``home`` when there is
  one), the robot on a test rig (:func:`fixed_base`: the base's body becomes part of the
  world, its children hang from the world where it held them, every frame kept with its
  name and place).

Any joint can be held the same way at its home value (``--lock JOINT,…``,
:func:`lock_joints`: a compliant robot's springs locked), its body then part of its
parent's.

- held by contacts (``--contacts``, :mod:`loopdyn.mechanism.contacts`): bodies it
  carries (its feet) held to the world, closures that then hold it.

A free joint that the closures carry (a Stewart platform, a box two arms hold) is not a
floating base.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin

from ..errors import InputError
from ..spatial import Array
from .model import Mechanism, MechanismSpec

BASES = ("free", "fixed")  # "free": as the model says (a floating one refused)


def root_free_joints(model: pin.Model) -> list[int]:
    """The free joints hanging from the world."""
    return [j for j in range(1, model.njoints)
            if model.parents[j] == 0 and model.joints[j].shortname() == "JointModelFreeFlyer"]


def floating_joints(mech: Mechanism) -> list[int]:
    """The root free joints that nothing holds: no closure joins a body they carry to
    one they do not (the world, another branch). Closures inside what they carry (a
    legged robot's leg loops) do not hold them; a task frame, which may fix them in a
    trajectory, does not either."""
    model = mech.model
    pairs = [(int(model.frames[a].parentJoint), int(model.frames[b].parentJoint))
             for a, b in mech.frame_ids]
    out = []
    for j in root_free_joints(model):
        carried = set(int(k) for k in model.subtrees[j])
        if not any((ja in carried) != (jb in carried) for ja, jb in pairs):
            out.append(j)
    return out


def check_base(mech: Mechanism) -> None:
    """Refuse a floating base, naming the ways to hold it.

    Raises:
        InputError: A root free joint that nothing holds (:func:`floating_joints`).
    """
    floating = floating_joints(mech)
    if floating:
        name = mech.model.names[floating[0]]
        raise InputError(mech.source or mech.name, "base", f"'{name}' floats: a free joint "
                         "from the world that neither the closures nor the coordinates hold "
                         "(its motions would be idle modes: the robot would fall). Say how it "
                         "is held: --fix-base welds it to the world at its home pose "
                         "(\"base\": \"fixed\" in a mechanism file), or --contacts "
                         "NAME[:point|:weld|:hinge:AXIS],... holds bodies of it (feet) to "
                         "the world where they are at home")


def fixed_base(spec: MechanismSpec, mech: Mechanism, q_home: Array) -> MechanismSpec:
    """The spec with its floating base locked at its home pose (the spec's start pose
    for the free joint, ``q_home`` for the rest).

    Raises:
        InputError: No floating base to fix.
    """
    model = spec.model
    floating = floating_joints(mech)
    if not floating:
        free = root_free_joints(model)
        why = (f"its free joint '{model.names[free[0]]}' is carried by the closures"
               if free else "it has no free joint from the world")
        raise InputError(spec.source or spec.name, "--fix-base", f"no floating base to fix: "
                         f"{why}")
    q_ref = np.array(q_home, dtype=float)
    if spec.q_guess is not None:
        for j in floating:  # the base where the file puts it (its keyframe home)
            i = model.idx_qs[j]
            q_ref[i:i + 7] = np.asarray(spec.q_guess, dtype=float)[i:i + 7]
    return locked_spec(dataclasses.replace(spec, base="free"), floating, q_ref)


def lock_joints(spec: MechanismSpec, names, q_home: Array) -> MechanismSpec:
    """The spec with the joints ``names`` held at their values in ``q_home`` (``--lock``:
    a rigid model of a compliant robot, its springs locked).

    Raises:
        InputError: An unknown joint (the nearest names given), an actuated one.
    """
    from ..errors import did_you_mean

    model = spec.model
    source = spec.source or spec.name
    ids = []
    for name in names:
        if not model.existJointName(name) or name == "universe":
            raise InputError(source, "--lock", f"'{name}' is not a joint of the model"
                             + did_you_mean(name, list(model.names)[1:]))
        if name in spec.actuated:
            raise InputError(source, "--lock", f"'{name}' is actuated: an actuator drives "
                             "it, it cannot be held")
        ids.append(int(model.getJointId(name)))
    # what the loader could not keep of a joint now held (its spring) no longer applies
    notes = [n for n in spec.notes if not any(f"joint '{name}'" in n for name in names)]
    return locked_spec(dataclasses.replace(spec, notes=notes), sorted(set(ids)),
                       np.asarray(q_home, dtype=float))


def locked_spec(spec: MechanismSpec, joints: list[int], q_ref: Array) -> MechanismSpec:
    """The spec with ``joints`` held at their values in ``q_ref``: the tree without them
    (:func:`_locked`), the per-velocity arrays and the start pose without their
    coordinates."""
    model = spec.model
    keep_q = np.ones(model.nq, dtype=bool)
    keep_v = np.ones(model.nv, dtype=bool)
    for j in joints:
        keep_q[model.idx_qs[j]:model.idx_qs[j] + model.nqs[j]] = False
        keep_v[model.idx_vs[j]:model.idx_vs[j] + model.nvs[j]] = False
    reduced, q = model, np.array(q_ref, dtype=float)
    for j in sorted(joints, reverse=True):  # (the ids below j keep their numbers)
        reduced, q = _locked(reduced, j, q)

    def per_v(a: Array | None) -> Array | None:
        return None if a is None else np.asarray(a, dtype=float)[keep_v]

    q_guess = None if spec.q_guess is None else q
    return dataclasses.replace(spec, model=reduced, q_guess=q_guess,
                               armature=per_v(spec.armature), damping=per_v(spec.damping),
                               friction=per_v(spec.friction),
                               stiffness=per_v(spec.stiffness),
                               spring_zero=per_v(spec.spring_zero))


_PER_V = ("effortLimit", "velocityLimit", "friction", "damping", "armature", "rotorInertia",
          "rotorGearRatio")
_PER_Q = ("lowerPositionLimit", "upperPositionLimit")


def _locked(model: pin.Model, j_lock: int, q: Array) -> tuple[pin.Model, Array]:
    """``model`` with joint ``j_lock`` held at its value in ``q`` (and ``q`` without
    it): its body part of its parent's (its inertia moved there; the world carries it
    when the parent is the world), the joints and frames it carried placed on the
    parent where it held them, everything else, limits included, as it was."""
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    X = pin.SE3(data.liMi[j_lock])  # the joint's body in its parent's, at q
    parent = int(model.parents[j_lock])
    out = pin.Model()
    out.name = model.name
    out.gravity = model.gravity
    new = {0: 0, j_lock: -1}
    for j in range(1, model.njoints):
        if j == j_lock:
            continue
        p = int(model.parents[j])
        M = model.jointPlacements[j]
        if p == j_lock:
            p, M = parent, X * M
        jid = out.addJoint(new[p], model.joints[j], M, model.names[j])
        out.inertias[jid] = model.inertias[j]
        new[j] = jid
    new[j_lock] = new[parent]
    if parent > 0:
        out.inertias[new[parent]] = out.inertias[new[parent]] + X.act(model.inertias[j_lock])
    for name in _PER_V + _PER_Q:
        if not hasattr(model, name):
            continue
        src, dst = getattr(model, name), np.array(getattr(out, name), dtype=float)
        for j in range(1, model.njoints):
            if j == j_lock:
                continue
            if name in _PER_V:
                a, b, n = model.idx_vs[j], out.idx_vs[new[j]], model.nvs[j]
            else:
                a, b, n = model.idx_qs[j], out.idx_qs[new[j]], model.nqs[j]
            dst[b:b + n] = src[a:a + n]
        setattr(out, name, dst)
    for f in list(model.frames)[1:]:  # (the universe's frame: out has its own)
        pj = int(f.parentJoint)
        M = X * f.placement if pj == j_lock else f.placement
        out.addFrame(pin.Frame(f.name, new[pj], pin.SE3(M), f.type), False)
    i, n = model.idx_qs[j_lock], model.nqs[j_lock]
    return out, np.concatenate([q[:i], q[i + n:]])
