"""The robot as one Pinocchio tree with loop-closure constraints, for the tests' (and the
benchmarks') cross-checks only: not part of loopdyn.

The platform hangs from the world on a free-flyer joint; each leg is a chain from the
world; a 6-D ``RigidConstraintModel`` ties every leg's end frame to the platform.
Pinocchio's own constrained dynamics (``constraintDynamics``) on this model is the
independent reference the tests compare loopdyn's reduced model against.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from loopdyn.model.robot import ParallelRobot
from loopdyn.spatial import Array, Pose, quaternion_from_rotation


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
    quat = quaternion_from_rotation(pose.R)  # x, y, z, w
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


@dataclass
class KKTInverse:
    """Inverse dynamics on the closed-loop tree by Lagrange multipliers (a cross-check
    and the benchmark baseline a Pinocchio user would write).

    Per sample: the leg joint velocities and accelerations that keep the loops closed
    (J_c v = 0, J_c a + γ = 0, solved leg by leg), Pinocchio's RNEA on the tree, then
    the square system [S  J_cᵀ] [u; λ] = τ for the actuator efforts u and the 36
    constraint forces λ.
    """

    tree: TreeModel
    robot: ParallelRobot
    tips: list = field(default_factory=list)
    attach: list = field(default_factory=list)

    def __post_init__(self) -> None:
        model = self.tree.model
        for j, leg in enumerate(self.robot.legs):
            joint6 = int(self.tree.constraints[j].joint1_id)
            self.tips.append(model.addFrame(pin.Frame(f"tip{j}", joint6, 0, pin.SE3(
                leg.tip_in_joint6), pin.FrameType.OP_FRAME)))
            self.attach.append(model.addFrame(pin.Frame(f"attach{j}", 1, 0, pin.SE3(
                leg.end_in_platform), pin.FrameType.OP_FRAME)))
        self.data = model.createData()
        self.act = np.array([self.tree.leg_v[j][leg.k] for j, leg in enumerate(self.robot.legs)])

    def efforts(self, pose: Pose, omega: Array, v_origin: Array, domega: Array, a_origin: Array,
                theta: Array) -> Array:
        """Actuator efforts for this platform motion, leg joints ``theta`` given."""
        q, v, a, Jc = self.motion(pose, omega, v_origin, domega, a_origin, theta)
        model, tree = self.tree.model, self.tree
        tau = pin.rnea(model, self.data, q, v, a) + tree.damping * v
        x = np.linalg.solve(np.hstack([self.actuation, Jc.T]), tau)
        return x[:6]

    @property
    def actuation(self) -> Array:
        """S: (nv, 6), actuator efforts -> tree joint efforts."""
        S = np.zeros((self.tree.model.nv, 6))
        S[self.act, np.arange(6)] = 1.0
        return S

    def motion(self, pose: Pose, omega: Array, v_origin: Array, domega: Array, a_origin: Array,
               theta: Array) -> tuple[Array, Array, Array, Array]:
        """(q, v, a, J_c) of the tree for this platform motion, loops closed."""
        model, data, tree = self.tree.model, self.data, self.tree
        LWA = pin.LOCAL_WORLD_ALIGNED
        q, v = tree_state(tree, pose, omega, v_origin, theta, np.zeros((6, 6)))
        wb = pose.R.T @ omega
        vb = pose.R.T @ v_origin
        a = np.zeros(model.nv)
        a[:3] = pose.R.T @ a_origin - np.cross(wb, vb)  # free-flyer joint acceleration
        a[3:6] = pose.R.T @ domega
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        Jc = np.empty((36, model.nv))
        for j in range(6):
            Jc[6 * j:6 * j + 6] = (pin.getFrameJacobian(model, data, self.tips[j], LWA)
                                   - pin.getFrameJacobian(model, data, self.attach[j], LWA))
        for j in range(6):  # leg velocities closing the loop
            cols = tree.leg_v[j]
            rows = slice(6 * j, 6 * j + 6)
            v[cols] = np.linalg.solve(Jc[rows][:, cols], -Jc[rows, :6] @ v[:6])
        pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
        gamma = np.concatenate([
            (pin.getFrameClassicalAcceleration(model, data, self.tips[j], LWA)
             - pin.getFrameClassicalAcceleration(model, data, self.attach[j], LWA)).vector
            for j in range(6)])
        for j in range(6):
            cols = tree.leg_v[j]
            rows = slice(6 * j, 6 * j + 6)
            a[cols] = np.linalg.solve(Jc[rows][:, cols], -Jc[rows, :6] @ a[:6] - gamma[rows])
        return q, v, a, Jc
