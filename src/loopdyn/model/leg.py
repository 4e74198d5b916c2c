"""One leg as a Pinocchio model: six one-dof joints, root placed in the world.

The leg model carries the inertia of the links between the base and the last joint.
The links moving with the last joint are rigidly attached to ``end_frame``, hence to
the platform: their inertia is returned by :attr:`LegModel.platform_inertia` and added
to the platform's. Continuous joints become revolute joints with one coordinate (an
unwrapped angle), so ``nq == nv == 6``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..description.schema import LegDescription
from ..errors import InputError
from ..spatial import Mat6, Pose, Vec6
from .urdf_chain import ParsedChain, parse_leg_urdf


def _se3(H: np.ndarray) -> pin.SE3:
    return pin.SE3(np.array(H[:3, :3]), np.array(H[:3, 3]))


def _pose_se3(p: Pose) -> pin.SE3:
    return pin.SE3(np.array(p.R), np.array(p.p))


def _joint_model(kind: str, axis: np.ndarray) -> pin.JointModel:
    if kind == "prismatic":
        return pin.JointModelPrismaticUnaligned(axis)
    return pin.JointModelRevoluteUnaligned(axis)


class LegModel:
    """A leg's Pinocchio model and scratch data (one leg, not thread-safe).

    Attributes:
        name: Leg name from the description.
        model, data: Pinocchio model (joints 1..6, world frame) and its scratch data.
        joint_names, joint_kinds: The six chain joints in order from the root.
        k: Index (0-based) of the actuated joint.
        lower, upper: Joint limits [rad or m] (infinite where the URDF sets none).
        damping: Viscous damping of the six joints [N·m·s/rad or N·s/m].
        friction: Coulomb friction of the six joints (URDF ``<dynamics friction>``) [N·m
            or N]; not in the rigid-body efforts: :mod:`loopdyn.limits` gives it as a
            separate term. A URDF has no armature (rotor inertia) attribute: leg joints
            have none.
        reduction: Gear or screw ratio of the six joints (ROS ``<transmission>``
            ``mechanicalReduction``; 1 without one): motor torque = effort / reduction,
            motor speed = rate × reduction.
        prismatic: True where a joint is prismatic.
        platform_inertia: pin.Inertia of the links fixed to ``end_frame``, platform frame.
        tip_in_joint6: Pose of ``end_frame`` in the last joint's frame (pin.SE3).
    """

    def __init__(self, desc: LegDescription, gravity: np.ndarray, chain: ParsedChain) -> None:
        self.name = desc.name
        self.description = desc
        self.chain = chain
        model = pin.Model()
        model.name = desc.name
        model.gravity = pin.Motion(np.asarray(gravity, dtype=float), np.zeros(3))
        parent = 0
        base = _pose_se3(desc.base)
        for k, j in enumerate(chain.joints):
            placement = _se3(chain.joint_in_parent_body[k])
            if k == 0:
                placement = base * placement
            parent = model.addJoint(parent, _joint_model(j.kind, j.axis), placement, j.name)
        bodies = [pin.Inertia.Zero() for _ in range(7)]
        for link, inertial in chain.inertials.items():
            b = chain.body_of[link]
            local = pin.Inertia(inertial.mass, np.array(inertial.origin[:3, 3]),
                                inertial.origin[:3, :3] @ inertial.inertia @ inertial.origin[:3, :3].T)
            bodies[b] += _se3(chain.in_body[link]).act(local)
        for b in range(1, 6):
            model.appendBodyToJoint(b, bodies[b], pin.SE3.Identity())
        self.tip_in_joint6 = _se3(chain.in_body[chain.end_link])
        platform_from_joint6 = _pose_se3(desc.end_in_platform) * self.tip_in_joint6.inverse()
        self.platform_inertia = platform_from_joint6.act(bodies[6])
        self.tip_frame = model.addFrame(
            pin.Frame("tip", 6, 0, pin.SE3(self.tip_in_joint6), pin.FrameType.OP_FRAME))
        self.joint6_in_platform = platform_from_joint6
        self.model = model
        self.data = model.createData()
        self.com_frame = -1  # set by set_platform_com once the platform is known
        self.joint_names = tuple(j.name for j in chain.joints)
        self.joint_kinds = tuple(j.kind for j in chain.joints)
        self.prismatic = np.array([j.kind == "prismatic" for j in chain.joints])
        self.lower = np.array([j.lower for j in chain.joints])
        self.upper = np.array([j.upper for j in chain.joints])
        self.damping = np.array([j.damping for j in chain.joints])
        self.friction = np.array([j.friction for j in chain.joints])
        self.reduction = np.array([j.reduction for j in chain.joints])
        self.effort_limit = np.array([j.effort for j in chain.joints])  # 0: none given
        self.velocity_limit = np.array([j.velocity for j in chain.joints])  # 0: none given
        if desc.actuated_joint not in self.joint_names:
            where = desc.urdf_path or desc.urdf_name
            raise InputError(where, f"actuated_joint '{desc.actuated_joint}'",
                             "is not in the chain (" + ", ".join(self.joint_names) + ")")
        self.k = self.joint_names.index(desc.actuated_joint)
        self.end_in_platform = _pose_se3(desc.end_in_platform)

    @classmethod
    def from_description(cls, desc: LegDescription, gravity: np.ndarray) -> "LegModel":
        source = desc.urdf_path or desc.urdf_name
        chain = parse_leg_urdf(desc.urdf_text, source, desc.end_frame)
        return cls(desc, gravity, chain)

    def set_platform_com(self, com_in_platform: np.ndarray) -> None:
        """Add the frame at the platform mass center C_M, where twists are taken."""
        placement = self.joint6_in_platform.inverse() * pin.SE3(np.eye(3), np.asarray(
            com_in_platform, dtype=float))
        self.com_frame = self.model.addFrame(
            pin.Frame("platform_com", 6, 0, placement, pin.FrameType.OP_FRAME))
        self.data = self.model.createData()

    # --- kinematics -------------------------------------------------------------------
    def tip_pose(self, q: np.ndarray) -> pin.SE3:
        """Pose of ``end_frame`` in the world for joint values ``q``."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return pin.SE3(self.data.oMf[self.tip_frame])

    def closure_error(self, q: np.ndarray, target: pin.SE3) -> Vec6:
        """log6(tip⁻¹ · target) in the tip frame (linear first) [m, rad]."""
        return pin.log6(self.tip_pose(q).actInv(target)).vector

    def solve_ik(self, target: pin.SE3, guess: np.ndarray, *, tol: float = 1e-12,
                 max_iter: int = 30) -> tuple[np.ndarray, float, int]:
        """Newton's method for the joint values that put ``end_frame`` at ``target``.

        Returns:
            (q, residual norm, iterations); the caller decides what a failure is.
        """
        q = np.array(guess, dtype=float)
        model, data, f = self.model, self.data, self.tip_frame
        err = np.inf
        for it in range(max_iter):
            pin.framesForwardKinematics(model, data, q)
            e = pin.log6(data.oMf[f].actInv(target)).vector
            err = float(np.linalg.norm(e))
            J = pin.computeFrameJacobian(model, data, q, f, pin.LOCAL)
            if err < tol:
                # one more Newton step takes the residual to round-off, so that the
                # joint values are a smooth function of the pose (integrators need it)
                try:
                    q = q + np.linalg.solve(J, e)
                except np.linalg.LinAlgError:
                    pass
                return q, err, it
            try:
                dq = np.linalg.solve(J, e)
            except np.linalg.LinAlgError:
                dq = np.linalg.lstsq(J, e, rcond=None)[0]
            step = np.linalg.norm(dq)
            if step > 0.5:
                dq *= 0.5 / step
            q = q + dq
        pin.framesForwardKinematics(model, data, q)
        err = float(np.linalg.norm(pin.log6(data.oMf[f].actInv(target)).vector))
        return q, err, max_iter

    def jacobian(self, q: np.ndarray) -> Mat6:
        """J_J of Eq. 12.13: joint rates -> platform twist [ω; ċ_M], world axes, at C_M."""
        J = pin.computeFrameJacobian(self.model, self.data, q, self.com_frame,
                                     pin.LOCAL_WORLD_ALIGNED)
        return np.vstack([J[3:], J[:3]])

    def jacobian_dot(self, q: np.ndarray, qd: np.ndarray) -> Mat6:
        """dJ_J/dt along the joint rates ``qd`` (same rows as :meth:`jacobian`)."""
        pin.computeJointJacobiansTimeVariation(self.model, self.data, q, qd)
        pin.updateFramePlacements(self.model, self.data)
        dJ = pin.getFrameJacobianTimeVariation(self.model, self.data, self.com_frame,
                                               pin.LOCAL_WORLD_ALIGNED)
        return np.vstack([dJ[3:], dJ[:3]])

    def drift(self, q: np.ndarray, qd: np.ndarray) -> Vec6:
        """dJ_J/dt · θ̇_J: the platform acceleration [ω̇; c̈_M] at zero joint accelerations."""
        pin.forwardKinematics(self.model, self.data, q, qd, np.zeros(6))
        a = pin.getFrameClassicalAcceleration(self.model, self.data, self.com_frame,
                                              pin.LOCAL_WORLD_ALIGNED)
        return np.concatenate([a.angular, a.linear])

    # --- dynamics ---------------------------------------------------------------------
    def inertia_matrix(self, q: np.ndarray) -> Mat6:
        """I_J(θ_J), by Pinocchio's CRBA."""
        M = pin.crba(self.model, self.data, q)  # Pinocchio 4 fills both triangles
        return 0.5 * (M + M.T)

    def coriolis_matrix(self, q: np.ndarray, qd: np.ndarray) -> Mat6:
        """C_J(θ_J, θ̇_J) with İ_J − 2 C_J skew-symmetric."""
        return np.array(pin.computeCoriolisMatrix(self.model, self.data, q, qd))

    def gravity_torque(self, q: np.ndarray) -> Vec6:
        """Joint torques that hold the leg's own weight, g_J(θ_J)."""
        return np.array(pin.computeGeneralizedGravity(self.model, self.data, q))

    def rnea(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> Vec6:
        """I_J θ̈ + C_J θ̇ + g_J + damping: the leg joint efforts for this motion."""
        return np.array(pin.rnea(self.model, self.data, q, qd, qdd)) + self.damping * qd

    def energy(self, q: np.ndarray, qd: np.ndarray) -> tuple[float, float]:
        """(kinetic, potential) energy of the leg's moving links [J]."""
        kin = pin.computeKineticEnergy(self.model, self.data, q, qd)
        pot = pin.computePotentialEnergy(self.model, self.data, q)
        return float(kin), float(pot)
