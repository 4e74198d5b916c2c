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
                         "(\"base\": \"fixed\" in a mechanism file); holding it by contacts "
                         "with the ground is not available yet")


def fixed_base(spec: MechanismSpec, mech: Mechanism, q_home: Array) -> MechanismSpec:
    """The spec with its floating base locked at its home pose (the spec's start pose
    for the free joint, ``q_home`` for the rest; the per-velocity arrays and the start
    pose without the base's coordinates).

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
    reduced = model
    for j in sorted(floating, reverse=True):  # (ids below j keep their numbers)
        i = reduced.idx_qs[j]
        pose = pin.XYZQUATToSE3(q_ref[i:i + 7])
        reduced = _welded(reduced, j, pose)
    keep_q = np.ones(model.nq, dtype=bool)
    keep_v = np.ones(model.nv, dtype=bool)
    for j in floating:
        keep_q[model.idx_qs[j]:model.idx_qs[j] + 7] = False
        keep_v[model.idx_vs[j]:model.idx_vs[j] + 6] = False

    def per_v(a: Array | None) -> Array | None:
        return None if a is None else np.asarray(a, dtype=float)[keep_v]

    return dataclasses.replace(
        spec, model=reduced, base="free", q_guess=q_ref[keep_q],
        armature=per_v(spec.armature), damping=per_v(spec.damping),
        friction=per_v(spec.friction))


_PER_V = ("effortLimit", "velocityLimit", "friction", "damping", "armature", "rotorInertia",
          "rotorGearRatio")
_PER_Q = ("lowerPositionLimit", "upperPositionLimit")


def _welded(model: pin.Model, j_free: int, pose: pin.SE3) -> pin.Model:
    """``model`` with the root joint ``j_free`` welded to the world at ``pose``: its
    body's inertia dropped (the world carries it), the joints and frames it carried
    placed in the world where it held them, the other joints, bodies, frames and
    per-joint limits as they were."""
    out = pin.Model()
    out.name = model.name
    out.gravity = model.gravity
    new = {0: 0, j_free: 0}
    for j in range(1, model.njoints):
        if j == j_free:
            continue
        X = model.jointPlacements[j]
        if model.parents[j] == j_free:
            X = pose * X
        jid = out.addJoint(new[int(model.parents[j])], model.joints[j], X, model.names[j])
        out.inertias[jid] = model.inertias[j]
        new[j] = jid
    for name in _PER_V + _PER_Q:
        if not hasattr(model, name):
            continue
        src, dst = getattr(model, name), np.array(getattr(out, name), dtype=float)
        for j in range(1, model.njoints):
            if j == j_free:
                continue
            if name in _PER_V:
                a, b, n = model.idx_vs[j], out.idx_vs[new[j]], model.nvs[j]
            else:
                a, b, n = model.idx_qs[j], out.idx_qs[new[j]], model.nqs[j]
            dst[b:b + n] = src[a:a + n]
        setattr(out, name, dst)
    for f in list(model.frames)[1:]:  # (the universe's frame: out has its own)
        pj = int(f.parentJoint)
        M = pose * f.placement if pj == j_free else f.placement
        out.addFrame(pin.Frame(f.name, new[pj], pin.SE3(M), f.type), False)
    return out
