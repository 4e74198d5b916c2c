"""A Stewart platform (any loopdyn robot description) as a mechanism.

The platform hangs from the world on a free-flyer joint and carries the platform's
whole inertia (the declared one and that of every leg link moving with it); each leg is
a chain from the world; a weld closure holds each leg's end frame on the platform; the
actuated joints are the legs' actuated joints; the task is the platform frame, all six
coordinates. The general core then computes what the Stewart engines do; the tests
compare the two.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..model.robot import ParallelRobot
from ..spatial import quaternion_from_rotation
from .model import Closure, MechanismSpec, Task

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
        for j in range(1, 7):
            parent = model.addJoint(parent, leg.model.joints[j], leg.model.jointPlacements[j],
                                    leg_joint_name(leg.name, leg.model.names[j]))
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
    q_home = np.concatenate([robot.home.p, quat, np.ravel(robot.q_home)])
    return MechanismSpec(robot.name, model, closures, actuated, Task(PLATFORM, "xyzrpy"),
                         q_guess=q_home, damping=np.concatenate(damping),
                         source=robot.description.source)
