"""The robot as one Pinocchio tree with loop-closure constraints (for cross-checks).

The platform hangs from the world on a free-flyer joint; each leg is a chain from the
world; a 6-D ``RigidConstraintModel`` ties every leg's end frame to the platform.
Pinocchio's own constrained dynamics (``constraintDynamics``) on this model is the
independent reference the tests compare loopdyn's reduced model against.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..spatial import Array, Pose
from .robot import ParallelRobot


@dataclass
class TreeModel:
    model: pin.Model
    data: pin.Data
    constraints: list
    constraint_datas: list
    leg_v: list[np.ndarray]  # velocity indices of each leg's six joints
    ff_q: slice
    ff_v: slice
    damping: Array  # per velocity index (zero on the free flyer)


def build_tree(robot: ParallelRobot, *, min_inertia: float = 0.0) -> TreeModel:
    """Tree model of ``robot``. ``min_inertia`` [kg, kg·m²] is added to massless leg
    bodies (Pinocchio's constrained dynamics needs non-zero masses); it perturbs the
    dynamics by that much."""
    model = pin.Model()
    model.gravity = pin.Motion(robot.gravity, np.zeros(3))
    # The platform and the six leg bodies after the last joints move as one rigid body;
    # its inertia is shared out in sevenths so that no body of the tree is massless.
    share = pin.Inertia(robot.mass / 7, robot.com, robot.inertia / 7)
    ff = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "platform")
    model.appendBodyToJoint(ff, share, pin.SE3.Identity())
    leg_v, damping = [], [np.zeros(6)]
    constraints = []
    for leg in robot.legs:
        parent = 0
        first_v = model.nv
        for j in range(1, 7):
            parent = model.addJoint(parent, leg.model.joints[j], leg.model.jointPlacements[j],
                                    f"{leg.name}/{leg.model.names[j]}")
            body = leg.model.inertias[j]
            if j == 6:
                body = leg.joint6_in_platform.actInv(share) + body
            if min_inertia > 0.0 and body.mass < min_inertia:
                body = body + pin.Inertia(min_inertia, np.zeros(3), np.eye(3) * min_inertia)
            model.appendBodyToJoint(parent, body, pin.SE3.Identity())
        leg_v.append(np.arange(first_v, first_v + 6))
        damping.append(leg.damping)
        constraints.append(pin.RigidConstraintModel(
            pin.ContactType.CONTACT_6D, model, parent, pin.SE3(leg.tip_in_joint6), ff,
            pin.SE3(leg.end_in_platform), pin.ReferenceFrame.LOCAL))
    data = model.createData()
    cdatas = [c.createData() for c in constraints]
    pin.initConstraintDynamics(model, data, constraints, cdatas)
    return TreeModel(model, data, constraints, cdatas, leg_v, slice(0, 7), slice(0, 6),
                     np.concatenate(damping))


def tree_state(tree: TreeModel, pose: Pose, omega: Array, v_origin: Array, theta: Array,
               theta_d: Array) -> tuple[Array, Array]:
    """(q, v) of the tree: free-flyer velocity in the platform's local frame."""
    quat = pin.Quaternion(np.array(pose.R)).coeffs()  # x, y, z, w
    q = np.concatenate([pose.p, quat, np.ravel(theta)])
    v = np.concatenate([pose.R.T @ v_origin, pose.R.T @ omega, np.ravel(theta_d)])
    return q, v


def platform_acceleration(pose: Pose, omega: Array, v_origin: Array, ddq_ff: Array
                          ) -> tuple[Array, Array]:
    """(ω̇, d²p/dt²) in world axes from the free-flyer joint acceleration."""
    vb, wb = pose.R.T @ v_origin, pose.R.T @ omega
    a_origin = pose.R @ (ddq_ff[:3] + np.cross(wb, vb))
    return pose.R @ ddq_ff[3:], a_origin


def constrained_forward(tree: TreeModel, q: Array, v: Array, tau: Array) -> Array:
    """Joint accelerations of the closed-loop tree under joint efforts ``tau``."""
    settings = pin.ProximalSettings(1e-14, 1e-12, 50)
    return np.array(pin.constraintDynamics(tree.model, tree.data, q, v, tau, tree.constraints,
                                           tree.constraint_datas, settings))


def actuation_vector(robot: ParallelRobot, tree: TreeModel, phi: Array, v: Array) -> Array:
    """Tree joint efforts: φ_J on each actuated joint, minus joint damping everywhere."""
    tau = -tree.damping * v
    for j, leg in enumerate(robot.legs):
        tau[tree.leg_v[j][leg.k]] += phi[j]
    return tau
