"""loopdyn's efforts against Pinocchio's own constrained dynamics of the closed loops.

The reduced model of Sect. 12.4 (Eqs. 12.27-12.31) eliminates the constraint wrenches
w_J^C by the natural orthogonal complement. Here the same robot is modelled the other
way: one Pinocchio tree (free-flyer platform, six leg chains from the world) with six
6-D loop-closure constraints, whose forward dynamics ``pin.constraintDynamics`` solves
for the accelerations *and* the constraint forces (the Lagrange multipliers of
Eq. 12.4a). Feeding it loopdyn's actuator efforts φ (Eq. 12.31) and the joint damping
must give back the platform acceleration ṫ_M and the leg joint accelerations θ̈_J
(Eq. 12.23) that were prescribed.
"""

from __future__ import annotations

import dataclasses
import re
import tomllib

import numpy as np
import pinocchio as pin
import pytest
import tree_model as treemod
from helpers import anchor_points, random_pose, random_state, toml_dumps

import loopdyn
from loopdyn.description.parametric import load_parametric
from loopdyn.description.shipped import shipped_text

SHIPPED = ("flight-simulator", "seed-sru", "servo-rus")
REL_TOL = 1e-8
PASSIVE_DAMPING = {"flight-simulator": 20.0, "seed-sru": 0.2, "servo-rus": 0.001}  # N·m·s/rad
N_STATES = 3


# --------------------------------------------------------------------------- helpers
def random_wrench(robot: loopdyn.ParallelRobot, rng: np.random.Generator) -> np.ndarray:
    """(f, m): a force of ~30 % of the platform weight and a moment of ~that × L."""
    w = robot.mass * 9.81 * 0.3
    return np.concatenate([rng.normal(size=3) * w, rng.normal(size=3) * w * robot.length])


def wrench_joint_forces(tree: treemod.TreeModel, robot: loopdyn.ParallelRobot,
                        pose: loopdyn.Pose, wrench: np.ndarray | None) -> np.ndarray:
    """Generalised forces of the tree for (f, m) applied at the declared platform com.

    The free-flyer velocity is [Rᵀ ṗ; Rᵀ ω] (local frame, origin p); the power of the
    wrench is f·ẋ + m·ω with ẋ = ṗ + ω × (x − p), so the dual is
    [Rᵀ f; Rᵀ (m + (x − p) × f)]. The platform is one rigid body with the leg end
    bodies, so applying the wrench on the free-flyer body is enough.
    """
    tau = np.zeros(tree.model.nv)
    if wrench is None:
        return tau
    f, m = np.asarray(wrench[:3]), np.asarray(wrench[3:])
    x = pose.apply(robot.declared_com)
    R = pose.R
    tau[tree.ff_v] = np.concatenate([R.T @ f, R.T @ (m + np.cross(x - pose.p, f))])
    return tau


def scaled_leg_accelerations(robot: loopdyn.ParallelRobot, theta_dd: np.ndarray) -> np.ndarray:
    """Leg joint accelerations with prismatic entries divided by L (all in 1/s²)."""
    s = np.array([np.where(leg.prismatic, 1.0 / robot.length, 1.0) for leg in robot.legs])
    return (theta_dd * s).ravel()


def closed_loop_errors(robot: loopdyn.ParallelRobot, tree: treemod.TreeModel,
                       state: loopdyn.PlatformState, wrench: np.ndarray | None,
                       method: str) -> tuple[float, float]:
    """Relative errors (platform, legs) of the tree's accelerations under loopdyn's φ."""
    theta = loopdyn.solve_legs(robot, state.pose)
    phi, motion, _ = loopdyn.inverse_dynamics(robot, state, theta, wrench=wrench,
                                              method=method)
    q, v = treemod.tree_state(tree, state.pose, state.omega, state.v, theta, motion.theta_d)
    # actuator efforts φ_J on the actuated joints, −D θ̇ on every joint (damping)
    tau = treemod.actuation_vector(robot, tree, phi, v)
    tau += wrench_joint_forces(tree, robot, state.pose, wrench)
    ddq = treemod.constrained_forward(tree, q, v, tau)
    domega, a = treemod.platform_acceleration(state.pose, state.omega, state.v, ddq[tree.ff_v])
    L = robot.length
    got = np.concatenate([L * domega, a])
    want = np.concatenate([L * np.asarray(state.domega), np.asarray(state.a)])
    err_platform = np.linalg.norm(got - want) / np.linalg.norm(want)
    leg_dd = np.array([ddq[idx] for idx in tree.leg_v])
    want_l = scaled_leg_accelerations(robot, motion.theta_dd)
    err_legs = np.linalg.norm(scaled_leg_accelerations(robot, leg_dd) - want_l) / np.linalg.norm(
        want_l)
    return float(err_platform), float(err_legs)


def urdf_masses(robot: loopdyn.ParallelRobot) -> float:
    """Sum of every <mass value=...> of the six leg URDFs (read as text)."""
    total = 0.0
    for leg in robot.description.legs:
        total += sum(float(m) for m in re.findall(r'<mass\s+value="([^"]+)"', leg.urdf_text))
    return total


def perturbed_description(name: str, seed: int, rel: float = 0.03):
    """A shipped robot with every anchor moved by ~rel × its radius (seeded), the
    platform mass center moved off the axis (an asymmetric robot), and passive-joint
    damping."""
    rng = np.random.default_rng(seed)
    data = tomllib.loads(shipped_text(name))
    for key in ("base", "platform"):
        t = data[key]
        pts = anchor_points(t)
        scale = float(np.mean(np.linalg.norm(pts[:, :2], axis=1)))
        pts = pts + rng.normal(size=(6, 3)) * rel * scale
        for k in ("radius", "angles_deg", "z"):
            t.pop(k, None)
        t["points"] = pts.tolist()
    com = np.array(data["platform"].get("com", [0.0, 0.0, 0.0]), dtype=float)
    scale = float(np.mean(np.linalg.norm(anchor_points(data["platform"])[:, :2], axis=1)))
    data["platform"]["com"] = (com + rng.normal(size=3) * 0.05 * scale).tolist()
    # damping on the passive joints too (the shipped robots have none there)
    data["leg"]["passive_damping"] = PASSIVE_DAMPING[name]
    data["name"] = f"{name}-perturbed"
    text = toml_dumps(data)
    return load_parametric(f"{name}-perturbed.toml", text=text)


def with_end_masses(name: str, seed: int):
    """A shipped robot whose leg end links (moving with the last joint, so rigidly with
    the platform) carry mass off their origin: the platform mass center C_M then differs
    from the declared one where the external wrench is applied."""
    rng = np.random.default_rng(seed)
    desc = loopdyn.load_description(name)
    legs = []
    for j, leg in enumerate(desc.legs):
        m = 0.05 * desc.platform.mass * (1 + 0.3 * j)
        o = [float(x) for x in rng.normal(size=3) * 0.05]
        m = float(m)
        inertial = (f'<inertial><origin xyz="{o[0]!r} {o[1]!r} {o[2]!r}" rpy="0.1 0.2 0.3"/>'
                    f'<mass value="{m!r}"/><inertia ixx="{0.01 * m!r}" ixy="0" ixz="0" '
                    f'iyy="{0.012 * m!r}" iyz="0" izz="{0.015 * m!r}"/></inertial>')
        tag = f'<link name="{leg.end_frame}">'
        assert tag in leg.urdf_text
        legs.append(dataclasses.replace(leg, urdf_text=leg.urdf_text.replace(tag, tag + inertial)))
    return dataclasses.replace(desc, legs=tuple(legs), name=f"{name}-end-masses")


def spatial_inertia(model: pin.Model, data: pin.Data, q: np.ndarray,
                    root: pin.SE3 = pin.SE3.Identity()) -> np.ndarray:
    """Σ over bodies of their 6x6 spatial inertia at the world origin, world axes."""
    pin.forwardKinematics(model, data, q)
    out = np.zeros((6, 6))
    for i in range(1, model.njoints):
        out += (root * data.oMi[i]).act(model.inertias[i]).matrix()
    return out


def reference_spatial_inertia(robot: loopdyn.ParallelRobot, pose: loopdyn.Pose,
                              theta: np.ndarray) -> np.ndarray:
    """The same from the description alone: the platform's declared inertia and every
    leg URDF parsed by Pinocchio's own URDF reader, placed at the leg's base pose."""
    p = robot.description.platform
    plat = pin.SE3(np.array(pose.R), np.array(pose.p)).act(
        pin.Inertia(p.mass, np.array(p.com, dtype=float), np.array(p.inertia, dtype=float)))
    out = plat.matrix()
    for leg, q in zip(robot.description.legs, theta):
        model = pin.buildModelFromXML(leg.urdf_text)
        assert model.nq == 6
        base = pin.SE3(np.array(leg.base.R), np.array(leg.base.p))
        out += spatial_inertia(model, model.createData(), q, base)
    return out


# --------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def trees(robots) -> dict[str, treemod.TreeModel]:
    return {name: treemod.build_tree(r) for name, r in robots.items()}


def robots_and_trees(describe, seed: int
                     ) -> dict[str, tuple[loopdyn.ParallelRobot, treemod.TreeModel]]:
    """Each shipped robot as ``describe(name, seed=seed + i)`` makes it, with its tree."""
    out = {}
    for i, name in enumerate(SHIPPED):
        robot = loopdyn.load(describe(name, seed=seed + i))
        out[name] = (robot, treemod.build_tree(robot))
    return out


@pytest.fixture(scope="module")
def perturbed() -> dict[str, tuple[loopdyn.ParallelRobot, treemod.TreeModel]]:
    return robots_and_trees(perturbed_description, 1000)


@pytest.fixture(scope="module")
def end_masses() -> dict[str, tuple[loopdyn.ParallelRobot, treemod.TreeModel]]:
    return robots_and_trees(with_end_masses, 2000)


# --------------------------------------------------------------------------- tests
def test_tree_carries_all_the_mass(robots, trees):
    """The tree's bodies add up to the platform plus every link of the leg URDFs."""
    for name, robot in robots.items():
        tree = trees[name]
        total = sum(tree.model.inertias[i].mass for i in range(1, tree.model.njoints))
        expected = robot.description.platform.mass + urdf_masses(robot)
        assert total == pytest.approx(expected, rel=1e-12), name


def test_tree_inertia_is_the_described_robot(robots, trees, perturbed, end_masses):
    """The tree's whole spatial inertia (mass, first and second moments, world axes) at a
    random configuration equals the platform's plus every leg URDF's as read by
    Pinocchio's URDF parser: no body lost, duplicated or misplaced, including the mass
    fixed to the leg end frames that loopdyn moves to the platform."""
    rng = np.random.default_rng(3)
    cases = [(r, trees[n]) for n, r in robots.items()]
    cases += list(perturbed.values()) + list(end_masses.values())
    for robot, tree in cases:
        pose = random_pose(robot, rng)
        theta = loopdyn.solve_legs(robot, pose)
        q, _ = treemod.tree_state(tree, pose, np.zeros(3), np.zeros(3), theta,
                                  np.zeros((6, 6)))
        got = spatial_inertia(tree.model, tree.data, q)
        want = reference_spatial_inertia(robot, pose, theta)
        err = np.abs(got - want).max() / np.abs(want).max()
        assert err < 1e-11, f"{robot.name}: spatial inertia off by {err:.2e}"


@pytest.mark.parametrize("method", ["textbook", "recursive"])
@pytest.mark.parametrize("with_wrench", [False, True], ids=["free", "wrench"])
def test_efforts_reproduce_prescribed_motion(robots, trees, method, with_wrench):
    """pin.constraintDynamics under φ (Eq. 12.31) returns ṫ_M (Eq. 12.21) and θ̈_J (12.23)."""
    rng = np.random.default_rng(7 + 2 * with_wrench + (method == "recursive"))
    worst = [0.0, 0.0]
    for name, robot in robots.items():
        for _ in range(N_STATES):
            state = random_state(robot, rng)
            wrench = random_wrench(robot, rng) if with_wrench else None
            e_p, e_l = closed_loop_errors(robot, trees[name], state, wrench, method)
            worst = [max(worst[0], e_p), max(worst[1], e_l)]
            assert e_p < REL_TOL, f"{name}: platform acceleration off by {e_p:.2e} (relative)"
            assert e_l < REL_TOL, f"{name}: leg joint accelerations off by {e_l:.2e}"
    print(f"worst relative error: platform {worst[0]:.2e}, legs {worst[1]:.2e}")


def test_static_efforts_hold_platform_still(robots, trees):
    """At rest, φ balancing gravity (Eq. 12.31 with q̇ = q̈ = 0) leaves every tree
    acceleration zero (relative to g/L, the acceleration scale of a free fall)."""
    rng = np.random.default_rng(11)
    for name, robot in robots.items():
        tree = trees[name]
        g = np.linalg.norm(robot.gravity)
        for _ in range(N_STATES):
            pose = random_pose(robot, rng)
            theta = loopdyn.solve_legs(robot, pose)
            state = loopdyn.PlatformState.at_rest(pose)
            phi, _, _ = loopdyn.inverse_dynamics(robot, state, theta)
            q, v = treemod.tree_state(tree, pose, np.zeros(3), np.zeros(3), theta,
                                      np.zeros((6, 6)))
            ddq = treemod.constrained_forward(tree, q, v,
                                              treemod.actuation_vector(robot, tree, phi, v))
            s = np.concatenate([np.ones(3), np.full(3, robot.length)])  # [m/s², rad/s²·L]
            assert np.abs(ddq[tree.ff_v] * s).max() < REL_TOL * g, name
            # without the actuators, the platform falls: the efforts were not trivial
            ddq0 = treemod.constrained_forward(tree, q, v, np.zeros(tree.model.nv))
            assert np.abs(ddq0[tree.ff_v] * s).max() > 1e-3 * g, name


def test_perturbed_geometry_is_asymmetric(perturbed):
    """The perturbed robots have six different legs (otherwise the test proves less)."""
    for name, (robot, _) in perturbed.items():
        tips = np.array([robot.tip_target(leg, robot.home).translation for leg in robot.legs])
        bases = np.array([leg.description.base.p for leg in robot.legs])
        lengths = np.linalg.norm(tips - bases, axis=1)
        assert np.ptp(lengths) > 1e-3 * lengths.mean(), name
        assert np.linalg.norm(robot.com[:2]) > 1e-3 * robot.length, name
        assert all((leg.damping > 0).all() for leg in robot.legs), name


@pytest.mark.parametrize("method", ["textbook", "recursive"])
def test_perturbed_geometry_reproduces_motion(perturbed, method):
    """Same closed-loop check on asymmetric robots, with an external wrench."""
    rng = np.random.default_rng(23 + (method == "recursive"))
    for name, (robot, tree) in perturbed.items():
        for k in range(N_STATES):
            state = random_state(robot, rng)
            wrench = random_wrench(robot, rng) if k % 2 == 0 else None
            e_p, e_l = closed_loop_errors(robot, tree, state, wrench, method)
            assert e_p < REL_TOL, f"{name}: platform acceleration off by {e_p:.2e}"
            assert e_l < REL_TOL, f"{name}: leg joint accelerations off by {e_l:.2e}"


def test_end_frame_masses_reproduce_motion(end_masses):
    """Mass on the leg end links (moved to the platform: C_M ≠ declared com), with an
    external wrench applied at the declared com."""
    rng = np.random.default_rng(43)
    for name, (robot, tree) in end_masses.items():
        assert np.linalg.norm(robot.com - robot.declared_com) > 1e-2 * robot.length
        for method in ("textbook", "recursive"):
            state = random_state(robot, rng)
            e_p, e_l = closed_loop_errors(robot, tree, state, random_wrench(robot, rng), method)
            assert e_p < REL_TOL, f"{name} {method}: platform acceleration off by {e_p:.2e}"
            assert e_l < REL_TOL, f"{name} {method}: leg joint accelerations off by {e_l:.2e}"


def _check_tree_closes(robot: loopdyn.ParallelRobot, tree: treemod.TreeModel,
                       state: loopdyn.PlatformState) -> None:
    theta = loopdyn.solve_legs(robot, state.pose)
    _, motion, _ = loopdyn.inverse_dynamics(robot, state, theta)
    q, v = treemod.tree_state(tree, state.pose, state.omega, state.v, theta, motion.theta_d)
    model, data = tree.model, tree.data
    pin.forwardKinematics(model, data, q, v)
    L = robot.length
    vscale = np.linalg.norm(state.omega) * L + np.linalg.norm(state.v)
    ff = 1
    for j, c in enumerate(tree.constraints):
        # positions: leg end frame and its platform attachment coincide (loop closed)
        oM1 = data.oMi[c.joint1_id] * c.joint1_placement
        oM2 = data.oMi[c.joint2_id] * c.joint2_placement
        gap = pin.log6(oM1.actInv(oM2)).vector
        assert np.linalg.norm(gap[:3]) < 1e-11 * L and np.linalg.norm(gap[3:]) < 1e-11
        # velocities of the two frames, both in their (coincident) local axes
        v1 = c.joint1_placement.actInv(data.v[c.joint1_id]).vector
        v2 = c.joint2_placement.actInv(data.v[ff]).vector
        dv = v1 - v2
        err = (np.linalg.norm(dv[:3]) + L * np.linalg.norm(dv[3:])) / vscale
        assert err < 1e-11, f"leg {j + 1}: end-frame velocity mismatch {err:.2e}"
    # the same with Pinocchio's constraint Jacobian: J_c v = 0
    pin.computeJointJacobians(model, data, q)
    Jc = pin.getConstraintsJacobian(model, data, tree.constraints, tree.constraint_datas)
    r = (Jc @ v).reshape(6, 6)
    err = (np.linalg.norm(r[:, :3]) + L * np.linalg.norm(r[:, 3:])) / vscale
    assert err < 1e-11, f"constraint Jacobian residual {err:.2e}"


def test_tree_velocity_closes(robots, trees, perturbed):
    """Leg joint rates θ̇_J = J_J⁻¹ t_M (Eq. 12.13) move every leg end with the platform.

    The legs are solved to a closure residual of 1e-12 (loopdyn's IK tolerance), so the
    positions and velocities close to ~1e-12 (measured ≤ 1.3e-12); the bound is 1e-11."""
    rng = np.random.default_rng(31)
    for name, robot in robots.items():
        for _ in range(2):
            _check_tree_closes(robot, trees[name], random_state(robot, rng))
    for name, (robot, tree) in perturbed.items():
        _check_tree_closes(robot, tree, random_state(robot, rng))
