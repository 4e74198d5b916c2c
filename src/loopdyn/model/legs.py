"""All six legs in one Pinocchio model (six chains from the world, 36 joints).

One call of CRBA, RNEA or the joint Jacobians then serves the six legs: the batched
paths use it to keep the Pinocchio calls per sample few. Joints along +x, +y or +z get
Pinocchio's axis-specific joint types (RX, PY, …), which its algorithms run faster. Frames ``<leg>/tip`` and
``<leg>/com`` (the platform mass center C_M, rigidly on the last joint) are added per leg.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .robot import ParallelRobot

_ALIGNED = {("Revolute", 0): pin.JointModelRX, ("Revolute", 1): pin.JointModelRY,
            ("Revolute", 2): pin.JointModelRZ, ("Prismatic", 0): pin.JointModelPX,
            ("Prismatic", 1): pin.JointModelPY, ("Prismatic", 2): pin.JointModelPZ}


def _specialised(joint: pin.JointModel) -> pin.JointModel:
    """The same joint as Pinocchio's axis-specific type when its axis is +x, +y or +z
    (their algorithms skip the products with the zero entries of the axis)."""
    axis = np.asarray(joint.extract().axis, dtype=float)
    kind = "Prismatic" if "Prismatic" in joint.shortname() else "Revolute"
    for i in range(3):
        if np.array_equal(axis, np.eye(3)[i]):
            return _ALIGNED[(kind, i)]()
    return joint


class LegsModel:
    """Combined model of the legs of ``robot``, with one scratch ``Data``.

    Attributes:
        model, data: Pinocchio model (nq = nv = 36; leg J uses indices 6J..6J+5).
        com_frames, tip_frames: Frame ids per leg.
        damping: (36,) joint damping.
        act: (6,) index of each leg's actuated joint in the 36-vector.
    """

    def __init__(self, robot: ParallelRobot) -> None:
        model = pin.Model()
        model.gravity = pin.Motion(robot.gravity, np.zeros(3))
        self.com_frames, self.tip_frames = [], []
        for j, leg in enumerate(robot.legs):
            parent = 0
            for k in range(1, 7):
                parent = model.addJoint(parent, _specialised(leg.model.joints[k]),
                                        leg.model.jointPlacements[k],
                                        f"leg{j + 1}/{leg.model.names[k]}")
                model.appendBodyToJoint(parent, leg.model.inertias[k], pin.SE3.Identity())
            com = pin.SE3(leg.model.frames[leg.com_frame].placement)
            tip = pin.SE3(leg.tip_in_joint6)
            self.com_frames.append(model.addFrame(
                pin.Frame(f"leg{j + 1}/com", parent, 0, com, pin.FrameType.OP_FRAME)))
            self.tip_frames.append(model.addFrame(
                pin.Frame(f"leg{j + 1}/tip", parent, 0, tip, pin.FrameType.OP_FRAME)))
        self.model = model
        self.data = model.createData()
        self.damping = np.concatenate([leg.damping for leg in robot.legs])
        self.act = np.array([6 * j + leg.k for j, leg in enumerate(robot.legs)])
