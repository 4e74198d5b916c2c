"""A Stewart platform (any loopdyn robot description) as a mechanism.

The platform hangs from the world on a free-flyer joint and carries the platform's
whole inertia (the declared one and that of every leg link moving with it); each leg is
a chain from the world; a weld closure holds each leg's end frame on the platform; the
actuated joints are the legs' actuated joints; the task is the platform frame, all six
coordinates. The general core then computes what the Stewart engines do; the tests
compare the two.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..description.schema import LegDescription, RobotDescription
from ..errors import InputError, did_you_mean
from ..spatial import Array, quaternion_from_rotation
from .model import Closure, MechanismSpec, Task

if TYPE_CHECKING:
    from ..model.robot import ParallelRobot

PLATFORM = "platform"


def leg_joint_name(leg_name: str, joint: str) -> str:
    return f"{leg_name}/{joint}"


def stewart_spec(robot: ParallelRobot) -> MechanismSpec:
    """The mechanism of ``robot``, its start pose the home pose with ``q_home``."""
    model = pin.Model()
    model.name = robot.name
    model.gravity = pin.Motion(np.asarray(robot.gravity, dtype=float), np.zeros(3))
    ff = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), PLATFORM)
    model.appendBodyToJoint(ff, pin.Inertia(robot.mass, robot.com, robot.inertia),
                            pin.SE3.Identity())
    model.addJointFrame(ff)
    closures, actuated, damping = [], [], [np.zeros(6)]
    for leg in robot.legs:
        parent = 0
        for j in range(1, 7):  # with the leg's limits and ratings (the URDF's)
            k = j - 1
            name = leg_joint_name(leg.name, leg.model.names[j])
            if leg.model.nqs[j] == 1:
                parent = model.addJoint(parent, leg.model.joints[j],
                                        leg.model.jointPlacements[j], name,
                                        np.array([leg.effort_limit[k]], dtype=float),
                                        np.array([leg.velocity_limit[k]], dtype=float),
                                        np.array([leg.lower[k]], dtype=float),
                                        np.array([leg.upper[k]], dtype=float))
            else:
                parent = model.addJoint(parent, leg.model.joints[j],
                                        leg.model.jointPlacements[j], name)
            model.appendBodyToJoint(parent, leg.model.inertias[j], pin.SE3.Identity())
            model.addJointFrame(parent)
        tip = f"{leg.name}/tip"
        attach = f"{leg.name}/attach"
        model.addFrame(pin.Frame(tip, parent, 0, pin.SE3(leg.tip_in_joint6),
                                 pin.FrameType.OP_FRAME))
        model.addFrame(pin.Frame(attach, ff, 0, pin.SE3(leg.end_in_platform),
                                 pin.FrameType.OP_FRAME))
        closures.append(Closure("weld", tip, attach))
        actuated.append(leg_joint_name(leg.name, leg.joint_names[leg.k]))
        damping.append(leg.damping)
    quat = quaternion_from_rotation(robot.home.R)  # x, y, z, w
    q_home = np.concatenate([robot.home.p, quat, np.ravel(robot.theta_home)])
    return MechanismSpec(robot.name, model, closures, actuated, Task(PLATFORM, "xyzrpy"),
                         q_guess=q_home, damping=np.concatenate(damping),
                         source=robot.description.source)


# --- legs beyond the Stewart engines ----------------------------------------------------

def _leg_tree(leg: LegDescription, source: str) -> pin.Model:
    """The leg's URDF as Pinocchio reads it, its root fixed (placed at the world later)."""
    from .files import tree_from_urdf

    where = leg.urdf_path or source
    model = tree_from_urdf(leg.urdf_text, where)
    if not model.existFrame(leg.end_frame):
        raise InputError(where, f"end_frame '{leg.end_frame}'", "no such link"
                         + did_you_mean(leg.end_frame, [f.name for f in model.frames]))
    return model


def _spherical_groups(leg: LegDescription, model: pin.Model, source: str
                      ) -> dict[int, tuple[int, int, int]]:
    """{first joint id: (a, b, c)} of the leg's spherical groups, checked: three revolute
    joints in a chain (b's parent a, c's parent b), about one point (no translation from
    a to b to c), with independent axes, the links between them massless and with no
    other children."""
    where = leg.urdf_path or source
    groups = {}
    names = [model.names[j] for j in range(1, model.njoints)]
    for group in leg.spherical:
        ids = []
        for name in group:
            if not model.existJointName(name):
                raise InputError(where, f"spherical joint '{name}'", "no such joint"
                                 + did_you_mean(name, names))
            ids.append(model.getJointId(name))
        a, b, c = ids
        label = f"spherical group ({', '.join(group)})"
        if model.parents[b] != a or model.parents[c] != b:
            raise InputError(where, label, "the three joints must follow one another in "
                             "the chain")
        for j in ids:
            if model.nqs[j] != 1 or model.nvs[j] != 1 or "R" not in model.joints[j].shortname():
                raise InputError(where, label, f"'{model.names[j]}' is not a revolute joint")
        if any(np.abs(model.jointPlacements[j].translation).max() > 1e-12 for j in (b, c)):
            raise InputError(where, label, "the three axes must meet in one point (no offset "
                             "between the joints)")
        for j in (a, b):
            others = [k for k in range(1, model.njoints) if model.parents[k] == j and k not in ids]
            if model.inertias[j].mass > 0 or others:
                raise InputError(where, label, f"the link after '{model.names[j]}' must be "
                                 "massless and carry nothing but the next joint")
        axes = np.array([_axis_in(model, a, j) for j in ids])
        if abs(np.linalg.det(axes)) < 1e-6:
            raise InputError(where, label, "the three axes are not independent")
        if leg.actuated_joint in group:
            raise InputError(where, label, "holds the actuated joint")
        groups[a] = (a, b, c)
    return groups


def _axis_in(model: pin.Model, a: int, j: int) -> Array:
    """Joint j's axis at zero configuration, in joint a's frame (j after a, rotations
    only between them)."""
    R = np.eye(3)
    k = j
    while k != a:
        R = model.jointPlacements[k].rotation @ R
        k = model.parents[k]
    return R @ _revolute_axis(model.joints[j])


def _revolute_axis(jm) -> Array:
    """A one-dof revolute joint's unit axis, in its own frame (its motion subspace's
    angular part, so that every revolute joint type is read alike)."""
    data = jm.createData()
    jm.calc(data, np.zeros(jm.nq) if jm.nq == 1 else np.array([1.0, 0.0]))
    return np.asarray(data.S, dtype=float).reshape(6, -1)[3:, 0]


def description_spec(desc: RobotDescription) -> MechanismSpec:
    """A version-1 description whose legs are beyond the Stewart engines (any number of
    one-dof joints, groups of three revolute joints as one spherical joint) as a
    mechanism: the platform on a free-flyer with its declared inertia, each leg's URDF
    tree from the world at its ``base``, a weld of each ``end_frame`` to the platform
    at ``end_in_platform``, the task the platform frame; the start pose is home with the
    legs' ``q_home`` (a spherical group's three angles give its rotation).

    Raises:
        InputError: A bad spherical group, an unknown end frame or actuated joint, a
            ``q_home`` of the wrong length (the leg's file named).
    """
    source = desc.source
    model = pin.Model()
    model.name = desc.name
    model.gravity = pin.Motion(np.asarray(desc.gravity, dtype=float), np.zeros(3))
    ff = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), PLATFORM)
    plat = desc.platform
    model.appendBodyToJoint(ff, pin.Inertia(plat.mass, np.asarray(plat.com, dtype=float),
                                            np.asarray(plat.inertia, dtype=float)),
                            pin.SE3.Identity())
    model.addJointFrame(ff)
    q_home = [desc.home.p, quaternion_from_rotation(desc.home.R)]
    damping = [np.zeros(6)]
    closures, actuated = [], []
    for leg in desc.legs:
        tree = _leg_tree(leg, source)
        where = leg.urdf_path or source
        groups = _spherical_groups(leg, tree, source)
        inner = {j for g in groups.values() for j in g[1:]}
        n_joints = tree.njoints - 1
        if len(leg.q_home) != n_joints:
            raise InputError(source, f"leg {leg.name} q_home", f"{len(leg.q_home)} values for "
                             f"the {n_joints} joints of {leg.urdf_name}")
        base = pin.SE3(np.asarray(leg.base.R), np.asarray(leg.base.p))
        new_id = {0: 0}  # the leg's joints -> the mechanism's
        for j in range(1, tree.njoints):
            if j in inner:
                new_id[j] = new_id[tree.parents[j]]  # merged into its group's joint
                continue
            parent = new_id[tree.parents[j]]
            X = tree.jointPlacements[j]
            if tree.parents[j] == 0:
                X = base * X
            name = leg_joint_name(leg.name, tree.names[j])
            qj = leg.q_home[j - 1]
            iv, iq = tree.idx_vs[j], tree.idx_qs[j]
            if j in groups:
                a, b, c = groups[j]
                P = tree.jointPlacements[b].rotation @ tree.jointPlacements[c].rotation
                jm = pin.JointModelSpherical()
                placement = X * pin.SE3(P, np.zeros(3))
                R = P.T @ _rotation(tree, a, leg.q_home[a - 1]) @ tree.jointPlacements[b].rotation \
                    @ _rotation(tree, b, leg.q_home[b - 1]) @ tree.jointPlacements[c].rotation \
                    @ _rotation(tree, c, leg.q_home[c - 1])
                cs = [float(tree.damping[tree.idx_vs[k]]) for k in (a, b, c)]
                if len(set(cs)) > 1:
                    raise InputError(where, f"spherical group of '{tree.names[a]}'", "its "
                                     "three joints have different damping")
                new = model.addJoint(parent, jm, placement, name)
                q_home.append(quaternion_from_rotation(R))
                damping.append(np.full(3, cs[0]))
                body = c
            else:
                new = model.addJoint(parent, tree.joints[j], X, name,
                                     np.asarray(tree.effortLimit[iv:iv + tree.nvs[j]]),
                                     np.asarray(tree.velocityLimit[iv:iv + tree.nvs[j]]),
                                     np.asarray(tree.lowerPositionLimit[iq:iq + tree.nqs[j]]),
                                     np.asarray(tree.upperPositionLimit[iq:iq + tree.nqs[j]]))
                if tree.nqs[j] == 2:  # a continuous joint: (cos, sin)
                    q_home.append(np.array([np.cos(qj), np.sin(qj)]))
                else:
                    q_home.append(np.array([qj]))
                damping.append(np.asarray(tree.damping[iv:iv + tree.nvs[j]], dtype=float))
                body = j
            model.appendBodyToJoint(new, tree.inertias[body], pin.SE3.Identity())
            new_id[j] = new
            new_id[body] = new
        # the leg's links and joints as frames, named leg/name; those between a spherical
        # group's joints (massless, half-turned) are dropped, and those on its last joint
        # stay as they are: that joint's frame is the spherical joint's
        between = {j for g in groups.values() for j in g[:2]}
        for f in tree.frames:
            if f.name == "universe" or f.parentJoint in between:
                continue
            parent = new_id[f.parentJoint]
            X = f.placement if f.parentJoint else base * f.placement
            fname = leg_joint_name(leg.name, f.name)
            if not model.existFrame(fname):
                model.addFrame(pin.Frame(fname, parent, 0, X, pin.FrameType.OP_FRAME))
        if not model.existJointName(leg_joint_name(leg.name, leg.actuated_joint)):
            raise InputError(where, f"actuated_joint '{leg.actuated_joint}'", "no such joint"
                             + did_you_mean(leg.actuated_joint,
                                            [tree.names[j] for j in range(1, tree.njoints)]))
        attach = f"{leg.name}/attach"
        model.addFrame(pin.Frame(attach, ff, 0, pin.SE3(np.asarray(leg.end_in_platform.R),
                                                        np.asarray(leg.end_in_platform.p)),
                                 pin.FrameType.OP_FRAME))
        closures.append(Closure("weld", leg_joint_name(leg.name, leg.end_frame), attach))
        actuated.append(leg_joint_name(leg.name, leg.actuated_joint))
    return MechanismSpec(desc.name, model, closures, actuated, Task(PLATFORM, "xyzrpy"),
                         q_guess=np.concatenate(q_home), damping=np.concatenate(damping),
                         source=source)


def _rotation(model: pin.Model, j: int, angle: float) -> Array:
    """The rotation of revolute joint j at ``angle`` (its own axis)."""
    return pin.exp3(_revolute_axis(model.joints[j]) * angle)
