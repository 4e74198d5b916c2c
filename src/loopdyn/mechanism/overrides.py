"""Joints rebuilt after reading a URDF: the ``joint_name`` / ``joint_type`` overrides of
example-parallel-robots' ``robot.yaml``.

A URDF has no spherical or universal joint, so that convention names joints to rebuild
once Pinocchio has read the file:

- ``SPHERICAL``: the joint becomes a spherical joint (a quaternion, three velocities) at
  the same place; its link, the link's inertia and everything after it are unchanged;
- ``CARDAN`` (also written ``UJOINT_XY``): two revolute joints, about x and then y, at
  the joint's place (named ``<name>_X`` and ``<name>_Y``; the link rides on the second);
- ``FIXED``: the joint is locked at its neutral value, its link riding on the parent
  (Pinocchio's ``buildReducedModel``).

Limits, damping and friction of the joints left as they are are kept; a rebuilt joint
has no limits, and the old joint's damping and friction on each of its velocities.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..errors import InputError, did_you_mean

KINDS = ("SPHERICAL", "CARDAN", "UJOINT_XY", "FIXED")


def rebuild_joints(model: pin.Model, changes: dict[str, str], source: object) -> pin.Model:
    """A copy of ``model`` with the joints named in ``changes`` rebuilt as their kind says.

    Raises:
        InputError: An unknown joint (the nearest names given) or kind.
    """
    names = [model.names[j] for j in range(1, model.njoints)]
    for name, kind in changes.items():
        if name not in names:
            raise InputError(source, f"joint_name '{name}'", "no such joint in the URDF"
                             + did_you_mean(name, names))
        if kind not in KINDS:
            raise InputError(source, f"joint_type of '{name}'", f"'{kind}' is not one of "
                             + ", ".join(KINDS) + did_you_mean(kind, KINDS))
    out = pin.Model()
    out.name = model.name
    out.gravity = model.gravity
    new_id = {0: 0}  # old joint -> the new joint its link rides on
    damping: list[np.ndarray] = []
    friction: list[np.ndarray] = []
    locked = []
    for j in range(1, model.njoints):
        parent, X, name = new_id[model.parents[j]], model.jointPlacements[j], model.names[j]
        kind = changes.get(name)
        iv, nv, iq, nq = model.idx_vs[j], model.nvs[j], model.idx_qs[j], model.nqs[j]
        c = float(np.max(model.damping[iv:iv + nv])) if nv else 0.0
        mu = float(np.max(model.friction[iv:iv + nv])) if nv else 0.0
        if kind == "SPHERICAL":
            new = out.addJoint(parent, pin.JointModelSpherical(), X, name)
            damping.append(np.full(3, c))
            friction.append(np.full(3, mu))
        elif kind in ("CARDAN", "UJOINT_XY"):
            first = out.addJoint(parent, pin.JointModelRX(), X, f"{name}_X")
            out.appendBodyToJoint(first, pin.Inertia.Zero(), pin.SE3.Identity())
            new = out.addJoint(first, pin.JointModelRY(), pin.SE3.Identity(), f"{name}_Y")
            damping.append(np.full(2, c))
            friction.append(np.full(2, mu))
        else:
            new = out.addJoint(parent, model.joints[j], X, name,
                               np.asarray(model.effortLimit[iv:iv + nv]),
                               np.asarray(model.velocityLimit[iv:iv + nv]),
                               np.asarray(model.lowerPositionLimit[iq:iq + nq]),
                               np.asarray(model.upperPositionLimit[iq:iq + nq]))
            damping.append(np.asarray(model.damping[iv:iv + nv], dtype=float))
            friction.append(np.asarray(model.friction[iv:iv + nv], dtype=float))
            if kind == "FIXED":
                locked.append(new)
        out.appendBodyToJoint(new, model.inertias[j], pin.SE3.Identity())
        new_id[j] = new
    out.damping = np.concatenate(damping) if damping else np.zeros(0)
    out.friction = np.concatenate(friction) if friction else np.zeros(0)
    for f in list(model.frames)[1:]:  # the universe frame is the new model's own
        out.addFrame(pin.Frame(f.name, new_id[f.parentJoint], 0, f.placement, f.type), False)
    if not locked:
        return out
    reduced = pin.buildReducedModel(out, locked, pin.neutral(out))
    # the damping and friction of the joints that are left, by name
    for field in ("damping", "friction"):
        values = np.asarray(getattr(out, field), dtype=float)
        by_name = {out.names[j]: values[out.idx_vs[j]:out.idx_vs[j] + out.nvs[j]]
                   for j in range(1, out.njoints)}
        setattr(reduced, field, np.concatenate([by_name[reduced.names[j]]
                                                for j in range(1, reduced.njoints)])
                if reduced.njoints > 1 else np.zeros(0))
    return reduced
