"""The Stewart closed forms inside the compiled mechanism engine: the legs of any
mechanism that the closed-form inverse kinematics solve (UPS, RUS, SRU:
:mod:`loopdyn.kinematics.closed_form`), found from its tree and closures, and their
joints along a run, from which the engine's chain starts each sample's closure solve
(:func:`loopdyn.mechanism.tree_chain._chain`, which so checks them: the loops close
at the first residual, no Newton step).

Where it applies. The task is a frame on the body of a free joint from the world (the
platform), all six coordinates (``xyzrpy``): each sample's platform pose is then the
task's. A leg is a chain of six one-axis joints from the world whose last body is
welded to the platform (a ``weld`` closure between a frame on it and a frame on the
platform), no other closure's frame hanging on it, and whose joints the closed forms
recognise, on the branch of the run's start. A Stewart robot's mechanism
(:mod:`loopdyn.mechanism.stewart`) is one; an MJCF or URDF platform with such legs is
another. Legs that do not match keep the engine's Newton solve; so does every joint at
a sample where a leg cannot reach.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..spatial import Array, quaternions_from_rotations, rotation_from_rpy
from .model import Mechanism

_ONE_AXIS = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned",
             "JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}


@dataclass(frozen=True)
class _Leg:
    q_at: Array  # (6,) the q indices of its joints, from the world out
    revolute: Array  # (6,) bool
    model: pin.Model  # its six joints alone (for the recogniser)
    prismatic: Array  # (6,) bool
    tip_in_joint6: pin.SE3  # its closure frame in its last joint's frame
    end_in_platform: pin.SE3  # the platform's closure frame in the platform joint's


@dataclass(frozen=True)
class _Structure:
    ff_q: int  # the platform's free joint: its first q index
    task_in_platform: pin.SE3  # the task frame in the free joint's frame
    legs: tuple[_Leg, ...]


def _structure(mech: Mechanism) -> _Structure | None:
    """The platform and the legs of the right shape (not yet recognised), or None."""
    model = mech.model
    if mech.task is None or mech.task.mask != "xyzrpy" or mech.task_id < 0:
        return None
    task = model.frames[mech.task_id]
    ff = int(task.parentJoint)
    if model.joints[ff].shortname() != "JointModelFreeFlyer" or model.parents[ff] != 0:
        return None

    def chain(j: int) -> list[int]:
        out = []
        while j > 0:
            out.append(j)
            j = int(model.parents[j])
        return out[::-1]

    frame_joints = [(int(model.frames[a].parentJoint), int(model.frames[b].parentJoint))
                    for a, b in mech.frame_ids]
    legs = []
    for c, (closure, (fa, fb)) in enumerate(zip(mech.closures, mech.frame_ids)):
        ja, jb = frame_joints[c]
        if closure.kind != "weld" or (ja == ff) == (jb == ff):
            continue
        leg_frame, plat_frame, j6 = (fb, fa, jb) if ja == ff else (fa, fb, ja)
        joints = chain(j6)
        if len(joints) != 6 or any(model.joints[j].shortname() not in _ONE_AXIS
                                   for j in joints):
            continue
        others = {j for k, pair in enumerate(frame_joints) if k != c for jj in pair
                  for j in chain(jj)}
        if others & set(joints):
            continue
        sub = pin.Model()
        parent = 0
        for j in joints:
            parent = sub.addJoint(parent, model.joints[j], model.jointPlacements[j],
                                  model.names[j])
        prismatic = np.array(["JointModelP" in model.joints[j].shortname() for j in joints])
        legs.append(_Leg(np.array([model.idx_qs[j] for j in joints], dtype=np.int64),
                         ~prismatic, sub, prismatic,
                         pin.SE3(model.frames[leg_frame].placement),
                         pin.SE3(model.frames[plat_frame].placement)))
    if not legs:
        return None
    return _Structure(int(model.idx_qs[ff]), pin.SE3(task.placement), tuple(legs))


@dataclass(frozen=True)
class ClosedLegs:
    """The closed-form legs of a mechanism for a run from ``q_start``: ``q_at`` (k,) the
    coordinates they give (the platform's seven, then six a leg), and per leg the
    arguments of :func:`loopdyn.dynamics.compiled.closed_form_leg` but the poses."""

    structure: _Structure
    legs: tuple[tuple[_Leg, tuple], ...]
    q_at: Array

    @property
    def count(self) -> int:
        return len(self.legs)

    def guess(self, u: Array, q_start: Array) -> Array:
        """(n, k): the coordinates ``q_at`` at the task coordinates u (n, 6), NaN at a
        sample where the leg cannot reach; revolute joints and the platform's
        quaternion continued from ``q_start`` (no 2π jump, no sign flip)."""
        from ..dynamics import compiled

        u = np.asarray(u, dtype=float)
        n = len(u)
        F = self.structure.task_in_platform
        R = np.ascontiguousarray(rotation_from_rpy(u[:, 3:6]) @ F.rotation.T)
        p = np.ascontiguousarray(u[:, :3] - R @ F.translation)
        out = np.empty((n, len(self.q_at)))
        quat = quaternions_from_rotations(R)
        i0 = self.structure.ff_q
        before = np.concatenate([np.asarray(q_start, dtype=float)[i0 + 3:i0 + 7][None], quat])
        flip = np.sign(np.einsum("ij,ij->i", before[1:], before[:-1]))
        flip[flip == 0] = 1.0
        out[:, :3] = p
        out[:, 3:7] = quat * np.cumprod(flip)[:, None]
        col = 7
        for leg, args in self.legs:
            q, ok = np.empty((n, 6)), np.ones(n, dtype=np.bool_)
            compiled.closed_form_leg(*args, R, p, q, ok, 0, n, n=n)
            seq = np.concatenate([np.asarray(q_start, dtype=float)[leg.q_at][None], q])
            q = np.where(leg.revolute, np.unwrap(seq, axis=0)[1:], q)
            q[~ok] = np.nan
            out[:, col:col + 6] = q
            col += 6
        return out


def closed_legs(mech: Mechanism, q_start: Array) -> ClosedLegs | None:
    """The legs of ``mech`` that the closed forms solve on the branch of ``q_start``
    (see the module docstring), or None where there are none."""
    from ..kinematics.closed_form import recognise_chain

    if "_closed_structure" not in mech.__dict__:
        mech.__dict__["_closed_structure"] = _structure(mech)
    structure = mech.__dict__["_closed_structure"]
    if structure is None:
        return None
    q_start = np.asarray(q_start, dtype=float)
    found = []
    for leg in structure.legs:
        cf = recognise_chain(leg.model, leg.prismatic, q_start[leg.q_at], leg.tip_in_joint6)
        if cf is None:
            continue
        E = leg.end_in_platform * cf.joint6_from_tip
        found.append((leg, cf.kernel_args() + (np.array(E.rotation),
                                               np.array(E.translation))))
    if not found:
        return None
    i0 = structure.ff_q
    q_at = np.concatenate([np.arange(i0, i0 + 7)] + [leg.q_at for leg, _ in found])
    return ClosedLegs(structure, tuple(found), q_at.astype(np.int64))
