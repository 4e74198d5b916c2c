"""Helpers shared by several test files: plain functions and one class, no fixtures.

Imported as ``from helpers import ...``: the tests folder has no ``__init__.py``, so
pytest puts it on ``sys.path`` (its default "prepend" import mode).
"""

from __future__ import annotations

import json
from collections.abc import Callable

import numpy as np
import pinocchio as pin
from tree_model import (
    actuation_vector,
    build_tree,
    constrained_forward,
    platform_acceleration,
    tree_state,
)

import loopdyn
from loopdyn.spatial import Pose

PROX = pin.ProximalSettings(1e-14, 1e-12, 50)  # for pin.constraintDynamics


# --------------------------------------------------------------------- parametric files
def toml_value(v) -> str:
    """One value in TOML syntax (numbers as floats written with repr: read back exactly)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(float(v))
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {toml_value(x)}" for k, x in v.items()) + " }"
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise TypeError(type(v))


def toml_dumps(data: dict) -> str:
    """Minimal TOML writer for the parametric schema (scalars, arrays, one table level)."""
    lines = [f"{k} = {toml_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for k, v in data.items():
        if isinstance(v, dict):
            lines.append(f"\n[{k}]")
            lines += [f"{kk} = {toml_value(vv)}" for kk, vv in v.items()]
    return "\n".join(lines) + "\n"


def anchor_points(table: dict) -> np.ndarray:
    """The six anchors of a parametric base/platform table: its ``points``, or its
    circle (``radius``, ``angles_deg``, ``z``)."""
    if "points" in table:
        return np.array(table["points"], dtype=float)
    ang = np.radians(table["angles_deg"])
    r, z = table["radius"], table.get("z", 0.0)
    return np.column_stack([r * np.cos(ang), r * np.sin(ang), np.full(6, z)])


# --------------------------------------------------------------------- random states
def random_pose(robot: loopdyn.ParallelRobot, rng: np.random.Generator,
                size: float = 0.03, angle: float = 0.05) -> loopdyn.Pose:
    """Home moved by ~size·L in translation and ~angle rad in rotation."""
    p = robot.home.p + rng.normal(size=3) * size * robot.length
    R = pin.exp3(rng.normal(size=3) * angle) @ robot.home.R
    return loopdyn.Pose(p, R)


def random_state(robot: loopdyn.ParallelRobot, rng: np.random.Generator
                 ) -> loopdyn.PlatformState:
    """A random platform motion near home, its scales relative to the robot length L."""
    L = robot.length
    return loopdyn.PlatformState(
        random_pose(robot, rng),
        omega=rng.normal(size=3) * 0.5,  # [rad/s]
        v=rng.normal(size=3) * 0.3 * L,  # [m/s]
        domega=rng.normal(size=3) * 2.0,  # [rad/s²]
        a=rng.normal(size=3) * 1.0 * L,  # [m/s²]
    )


def near_home(robot: loopdyn.ParallelRobot, rng: np.random.Generator, dp: float = 0.02,
              dr: float = 0.05) -> Pose:
    """Home moved by ~dp m and turned by ~dr rad (about platform axes)."""
    return Pose(robot.home.p + rng.normal(0.0, dp, 3),
                robot.home.R @ pin.exp3(rng.normal(0.0, dr, 3)))


def state_near_home(robot: loopdyn.ParallelRobot, rng: np.random.Generator
                    ) -> loopdyn.PlatformState:
    """A random platform motion at a ``near_home`` pose, every rate of scale 0.5 (SI)."""
    pose = near_home(robot, rng)
    omega, v, domega, a = (rng.normal(0.0, 0.5, 3) for _ in range(4))
    return loopdyn.PlatformState(pose, omega, v, domega, a)


# --------------------------------------------------------------------- SRU closed form
def joint_frames(leg, q):
    """World centres o_i and unit axes e_i of the leg's six joints (Pinocchio placements)."""
    pin.forwardKinematics(leg.model, leg.data, q)
    o = np.array([leg.data.oMi[i].translation for i in range(1, 7)])
    e = np.array([leg.data.oMi[i].rotation @ leg.model.joints[i].extract().axis
                  for i in range(1, 7)])
    return o, e


def seed_T(robot, theta, c):
    """T = Y⁻¹ Z of Example 12.4.1 (Eqs. 12.34a-b), r_i = c_M − o_i: (T, Y, Z, the u_J)."""
    Y, zeta, U = np.empty((6, 6)), np.empty(6), np.empty((6, 3))
    for j, leg in enumerate(robot.legs):
        o, e = joint_frames(leg, theta[j])
        r1, r4, r5 = c - o[0], c - o[3], c - o[4]
        u = np.cross(np.cross(e[4], r5 - r1), np.cross(e[5], r5 - r1))
        zeta[j] = u @ np.cross(e[3], r4 - r1)  # Eq. 12.34a
        Y[j] = np.concatenate([-np.cross(r1, u), u])  # Eq. 12.34b
        U[j] = u
    Z = np.diag(zeta)
    return np.linalg.solve(Y, Z), Y, Z, U


# --------------------------------------------------------------------- URDF assemblies
def pose_json(T: pin.SE3) -> dict:
    """An assembly file's pose entry {"xyz", "rpy"} for T."""
    return {"xyz": [float(v) for v in T.translation],
            "rpy": [float(v) for v in pin.rpy.matrixToRpy(T.rotation)]}


def rel_error(a: np.ndarray, b: np.ndarray) -> float:
    """|a − b| / max(|b|, 1)."""
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1.0))


def free_flyer_acceleration(pose: Pose, omega, v_origin, ddq_ff) -> tuple[np.ndarray, np.ndarray]:
    """World ω̇ and d²p/dt² from a free flyer's local-frame (v, ω) derivative."""
    R = pose.R
    vb, wb = R.T @ v_origin, R.T @ omega
    return R @ ddq_ff[3:6], R @ (ddq_ff[:3] + np.cross(wb, vb))


class UrdfTree:
    """The closed-loop robot built from Pinocchio's URDF models of the legs.

    The platform is a free-flyer carrying only the declared platform inertia; each leg
    is Pinocchio's URDF model of its file (last body as Pinocchio builds it, so the
    links after the last joint are where the URDF puts them), root joint placed at the
    leg's base; a 6-D constraint ties each leg's end frame to the platform at
    end_in_platform. Damping as parsed by Pinocchio.

    ``legs`` holds (model, base, end_in_platform, end frame, actuated joint) per leg;
    base None: the model's root is already at the leg's base.
    """

    def __init__(self, legs: list[tuple[pin.Model, pin.SE3 | None, pin.SE3, str, str]],
                 platform: pin.Inertia, gravity: np.ndarray) -> None:
        model = pin.Model()
        model.gravity = pin.Motion(np.asarray(gravity, float), np.zeros(3))
        ff = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "platform")
        model.appendBodyToJoint(ff, platform, pin.SE3.Identity())
        self.constraints, self.legs_q, self.legs_v, self.act_v = [], [], [], []
        damping = [np.zeros(6)]
        for k, (lm, base, eip, end, actuated) in enumerate(legs):
            ids = {0: 0}
            for j in range(1, lm.njoints):
                parent = ids[lm.parents[j]]
                placement = lm.jointPlacements[j]
                if lm.parents[j] == 0 and base is not None:
                    placement = base * placement
                ids[j] = model.addJoint(parent, lm.joints[j], placement, f"leg{k}/{lm.names[j]}")
                model.appendBodyToJoint(ids[j], lm.inertias[j], pin.SE3.Identity())
            jids = [ids[j] for j in range(1, lm.njoints)]
            self.legs_q.append([(model.joints[i].idx_q, model.joints[i].nq) for i in jids])
            self.legs_v.append([model.joints[i].idx_v for i in jids])
            self.act_v.append(model.joints[ids[lm.getJointId(actuated)]].idx_v)
            frame = lm.frames[lm.getFrameId(end)]
            self.constraints.append(pin.RigidConstraintModel(
                pin.ContactType.CONTACT_6D, model, ids[frame.parentJoint], pin.SE3(frame.placement),
                ff, eip, pin.ReferenceFrame.LOCAL))
            damping.append(np.array(lm.damping))
        self.model, self.data = model, model.createData()
        self.damping = np.concatenate(damping)
        self.cdatas = [c.createData() for c in self.constraints]
        pin.initConstraintDynamics(self.model, self.data, self.constraints, self.cdatas)

    def state(self, pose: Pose, omega, v_origin, theta, theta_d) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) of the tree for the platform motion and the leg joints (θ, θ̇)."""
        q = np.zeros(self.model.nq)
        v = np.zeros(self.model.nv)
        q[:3] = pose.p
        q[3:7] = pin.Quaternion(np.array(pose.R)).coeffs()
        v[:3], v[3:6] = pose.R.T @ v_origin, pose.R.T @ omega  # free flyer: local frame
        for k in range(6):
            for j, ((iq, nq), iv) in enumerate(zip(self.legs_q[k], self.legs_v[k])):
                if nq == 2:  # continuous joint: (cos, sin)
                    q[iq:iq + 2] = np.cos(theta[k][j]), np.sin(theta[k][j])
                else:
                    q[iq] = theta[k][j]
                v[iv] = theta_d[k][j]
        return q, v

    def forward(self, q, v, phi, wrench_at_origin_local=None) -> np.ndarray:
        """Constrained forward dynamics under the efforts φ, the damping and a wrench."""
        tau = -self.damping * v
        for k in range(6):
            tau[self.act_v[k]] += phi[k]
        if wrench_at_origin_local is not None:
            tau[:6] += wrench_at_origin_local
        return np.array(pin.constraintDynamics(self.model, self.data, q, v, tau, self.constraints,
                                               self.cdatas, PROX))

    def closure(self, q: np.ndarray) -> float:
        """Largest loop-closure error at q [m, rad]."""
        pin.forwardKinematics(self.model, self.data, q)
        worst = 0.0
        for c in self.constraints:
            a = self.data.oMi[c.joint1_id] * c.joint1_placement
            b = self.data.oMi[c.joint2_id] * c.joint2_placement
            worst = max(worst, float(np.linalg.norm(pin.log6(a.actInv(b)).vector)))
        return worst

    def constraint_velocity(self, q: np.ndarray, v: np.ndarray) -> float:
        """Largest relative velocity across a loop closure (world axes) [m/s, rad/s]."""
        pin.forwardKinematics(self.model, self.data, q, v)
        worst = 0.0
        for c in self.constraints:
            ends = []
            for jid, placement in ((c.joint1_id, c.joint1_placement),
                                   (c.joint2_id, c.joint2_placement)):
                frame = self.data.oMi[jid] * placement
                ends.append(frame.act(placement.actInv(self.data.v[jid])))  # world axes
            worst = max(worst, float(np.linalg.norm((ends[0] - ends[1]).vector)))
        return worst


def _worst_platform_error(robot: loopdyn.ParallelRobot, rng: np.random.Generator,
                          n_states: int, accelerate: Callable, **id_options) -> float:
    """Worst ``rel_error`` of the platform acceleration (ω̇, p̈) that
    ``accelerate(state, theta, phi, motion)`` gives under loopdyn's efforts φ, over
    ``n_states`` states from ``state_near_home``."""
    worst = 0.0
    for _ in range(n_states):
        s = state_near_home(robot, rng)
        theta = loopdyn.solve_legs(robot, s.pose)
        phi, motion, _ = loopdyn.inverse_dynamics(robot, s, theta, **id_options)
        dw, a = accelerate(s, theta, phi, motion)
        worst = max(worst, rel_error(np.r_[dw, a], np.r_[s.domega, s.a]))
    return worst


def worst_loopdyn_tree_error(robot: loopdyn.ParallelRobot, method: str,
                             rng: np.random.Generator, n_states: int = 5) -> float:
    """The platform-acceleration error on loopdyn's own tree (``build_tree``),
    Pinocchio's constrained forward dynamics, efforts by ``method``."""
    tree = build_tree(robot)

    def accelerate(s, theta, phi, motion):
        q, v = tree_state(tree, s.pose, s.omega, s.v, theta, motion.theta_d)
        ddq = constrained_forward(tree, q, v, actuation_vector(robot, tree, phi, v))
        return platform_acceleration(s.pose, s.omega, s.v, ddq[:6])

    return _worst_platform_error(robot, rng, n_states, accelerate, method=method)


def worst_urdf_tree_error(robot: loopdyn.ParallelRobot, tree: UrdfTree,
                          rng: np.random.Generator, n_states: int) -> float:
    """The platform-acceleration error on a ``UrdfTree``, no external wrench, efforts
    by loopdyn's default method."""

    def accelerate(s, theta, phi, motion):
        q, v = tree.state(s.pose, s.omega, s.v, theta, motion.theta_d)
        ddq = tree.forward(q, v, phi)
        return free_flyer_acceleration(s.pose, s.omega, s.v, ddq[:6])

    return _worst_platform_error(robot, rng, n_states, accelerate)


# --------------------------------------------------------------------- command line
def assert_refused(capsys, argv: list[str], out, *needles: str) -> str:
    """Run ``loopdyn argv``: exit status 2, one stderr line holding every needle, no
    output file and no temporary file left; returns the line."""
    from loopdyn.cli import main

    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    for needle in needles:
        assert needle in lines[0], lines[0]
    assert not out.exists()
    assert not list(out.parent.glob(f".{out.name}.*")), "temporary file left behind"
    return lines[0]


def mechanism_condition(robot, pose, theta, with_T: bool = False):
    """κ of a Stewart robot at the platform pose with the legs' joints ``theta`` (6, 6),
    by the general core on the robot's mechanism (its T, Sect. 12.2, and
    loopdyn.mechanism.conditioning): independent of the Stewart engine's maps. With
    ``with_T``: (κ, that T)."""
    import numpy as np

    from loopdyn.mechanism import kinematics as kin
    from loopdyn.mechanism.conditioning import Conditioning
    from loopdyn.spatial import quaternion_from_rotation

    mech = robot.mech
    q = np.concatenate([pose.p, quaternion_from_rotation(pose.R), np.ravel(theta)])
    T = kin.shaping(mech, kin.Scratch.of(mech), q).T
    kappa = float(Conditioning(mech, 1, None).condition(T[None])[0])
    return (kappa, T) if with_T else kappa


def constraint_dynamics(model: pin.Model, constraints: list[tuple]):
    """Pinocchio's closed-loop forward dynamics set up for ``constraints``: each a
    (contact type, joint 1, placement 1, joint 2, placement 2), LOCAL. Returns
    (models, datas, data) ready for ``pin.constraintDynamics``."""
    cms = pin.StdVec_RigidConstraintModel()
    for kind, j1, p1, j2, p2 in constraints:
        cms.append(pin.RigidConstraintModel(kind, model, j1, p1, j2, p2,
                                            pin.ReferenceFrame.LOCAL))
    cds = pin.StdVec_RigidConstraintData()
    for cm in cms:
        cds.append(cm.createData())
    data = model.createData()
    pin.initConstraintDynamics(model, data, cms, cds)
    return cms, cds, data


def kkt_forward(mech, q, v, phi):
    """The forward dynamics of the efforts phi at (q, v) by the KKT system of the
    closures (M v̇ + b = S φ + Kᵀ λ, K v̇ + k̇ = 0), solved whole by least squares
    (redundant closures: λ is then not unique, v̇ is): (v̇, λ)."""
    from loopdyn.mechanism import kinematics as kin

    s = kin.Scratch.of(mech)
    model, data = mech.model, s.data
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T + np.diag(mech.armature)
    b = pin.rnea(model, data, q, v, np.zeros(model.nv)) + mech.damping * v
    K = kin.constraint_jacobian(mech, s, q)
    m = len(K)
    A = np.block([[M, -K.T], [K, np.zeros((m, m))]])
    x = np.linalg.lstsq(A, np.concatenate([mech.S @ phi - b, -kin.drift(mech, s, q, v)]),
                        rcond=1e-12)[0]
    return x[:model.nv], x[model.nv:]
