"""A hexapod whose six legs are a real six-joint arm: the UR5 of example-robot-data.

The UR5 URDF is used as shipped (meshes are never loaded): six copies stand on a
circle of radius 0.8 m, 60° apart, each turned so that its tool flange reaches in
toward a light platform (2 kg) above the circle center; the elbow of each arm is
its actuator. The assembly file is written in a temporary folder, with
``end_in_platform`` computed here by Pinocchio's own forward kinematics of the
URDF (``pin.buildModelFromUrdf``), so the loops close at home by construction.

The references are independent of loopdyn's URDF parsing:
- closure and IK are checked with Pinocchio's URDF model of the arm;
- the platform's total inertia (declared platform + the links after the last
  joint, which Pinocchio keeps in its last body) is summed here from that model;
- the dynamics are checked twice with Pinocchio's closed-loop constrained forward
  dynamics: on the tests' tree (``tests/tree_model.py``) and on a tree built
  here from the Pinocchio URDF models of the arms (last bodies as in the URDF,
  the platform body carrying only the declared 2 kg): loopdyn's efforts applied
  to it must reproduce the prescribed platform acceleration.

q_home was picked (offline, by a search over configurations) so that the parallel
robot is well conditioned around home: with six identical arms in identical
postures rotated by 60°, the actuator wrenches of the six legs all lie in the
orbit of one screw under rotations about z, which spans at most three dimensions
— an architecture singularity. The postures below differ per arm.
"""

from __future__ import annotations

import importlib.metadata
import json
import re
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers import (
    UrdfTree,
    free_flyer_acceleration,
    near_home,
    pose_json,
    rel_error,
    state_near_home,
    worst_loopdyn_tree_error,
    worst_urdf_tree_error,
)

import loopdyn
from loopdyn.spatial import Pose

JOINTS = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
          "wrist_2_joint", "wrist_3_joint")
ACTUATED = "elbow_joint"
END = "tool0"
RADIUS = 0.8  # [m] circle of the arm bases
# Per-arm home postures [rad], elbow-up, wrist away from its singularity (sin q5 ≠ 0).
Q_HOME = np.array([
    [0.03, -1.22, 1.81, -1.75, -1.12, -0.53],
    [-0.58, -1.27, 1.39, -2.38, -1.94, -0.26],
    [0.28, -1.17, 1.70, -2.04, -1.19, 0.20],
    [0.39, -0.94, 1.06, -2.26, -1.84, -0.35],
    [0.18, -0.61, 1.93, -2.33, -1.63, -0.25],
    [-0.16, -1.06, 2.19, -2.60, -1.68, 0.50],
])
PLATFORM_MASS = 2.0
PLATFORM_COM = np.array([0.01, -0.02, 0.03])
PLATFORM_INERTIA = np.array([[0.020, 0.001, 0.0], [0.001, 0.025, 0.0], [0.0, 0.0, 0.040]])
GRAVITY = np.array([0.0, 0.0, -9.81])
TOL_DYN = 1e-8  # relative, on the platform acceleration


def _ur5_urdf() -> Path:
    """The UR5 URDF shipped by example-robot-data, found through the distribution's files."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed")
    for f in dist.files or ():
        if str(f).replace("\\", "/").endswith("ur_description/urdf/ur5_robot.urdf"):
            path = Path(f.locate())
            if path.is_file():
                return path
    pytest.skip("example-robot-data has no ur_description/urdf/ur5_robot.urdf")


def _rz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class Arm:
    """Pinocchio's own model of the arm URDF (root at the origin) and FK helpers."""

    def __init__(self, urdf: Path) -> None:
        self.model = pin.buildModelFromUrdf(str(urdf))
        self.data = self.model.createData()
        self.end = self.model.getFrameId(END)

    def end_pose(self, q: np.ndarray, base: pin.SE3 = pin.SE3.Identity()) -> pin.SE3:
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, float))
        return base * pin.SE3(self.data.oMf[self.end])


def _layout(arm: Arm) -> tuple[list[pin.SE3], pin.SE3, list[pin.SE3]]:
    """Arm base poses, platform home pose and end_in_platform poses."""
    bases, ends = [], []
    for i, q in enumerate(Q_HOME):
        tip = arm.end_pose(q).translation
        theta = i * np.pi / 3
        # turn the arm about its base z so that its tool points toward the circle center
        yaw = theta + np.pi - np.arctan2(tip[1], tip[0])
        base = pin.SE3(_rz(yaw), RADIUS * np.array([np.cos(theta), np.sin(theta), 0.0]))
        bases.append(base)
        ends.append(arm.end_pose(q, base))
    height = float(np.mean([e.translation[2] for e in ends]))
    home = pin.SE3(np.eye(3), np.array([0.0, 0.0, height]))
    return bases, home, [home.actInv(e) for e in ends]


def _write_assembly(folder: Path, urdf_text: str, arm: Arm) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "ur5.urdf").write_text(urdf_text, encoding="utf-8")
    bases, home, eip = _layout(arm)
    doc = {
        "format": "loopdyn-assembly/1",
        "name": "ur5-hexapod",
        "gravity": GRAVITY.tolist(),
        "platform": {"mass": PLATFORM_MASS, "com": PLATFORM_COM.tolist(),
                     "inertia": PLATFORM_INERTIA.tolist()},
        "home": pose_json(home),
        "legs": [
            {"name": f"arm{i + 1}", "urdf": "ur5.urdf", "base": pose_json(bases[i]),
             "end_frame": END, "end_in_platform": pose_json(eip[i]),
             "actuated_joint": ACTUATED, "q_home": Q_HOME[i].tolist()}
            for i in range(6)
        ],
    }
    path = folder / "assembly.json"
    path.write_text(json.dumps(doc, indent=2), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def urdf_path() -> Path:
    return _ur5_urdf()


@pytest.fixture(scope="module")
def arm(urdf_path: Path) -> Arm:
    return Arm(urdf_path)


@pytest.fixture(scope="module")
def assembly(tmp_path_factory: pytest.TempPathFactory, urdf_path: Path, arm: Arm) -> Path:
    return _write_assembly(tmp_path_factory.mktemp("ur5"), urdf_path.read_text(encoding="utf-8"),
                           arm)


@pytest.fixture(scope="module")
def robot(assembly: Path) -> loopdyn.ParallelRobot:
    return loopdyn.load(assembly)


def _se3(pose: Pose) -> pin.SE3:
    return pin.SE3(np.array(pose.R), np.array(pose.p))


# --- the arm itself ------------------------------------------------------------------


def test_ur5_is_a_six_joint_arm_with_massive_links(arm: Arm) -> None:
    """Precondition of this file: six revolute one-dof joints, every moving body has mass."""
    m = arm.model
    assert m.nq == m.nv == 6
    assert tuple(m.names[1:]) == JOINTS
    assert all(m.inertias[j].mass > 0.1 for j in range(1, 6))
    assert m.inertias[6].mass > 0.0  # the wrist_3 link: after the last joint, goes to the platform


# --- loading, closure, platform inertia ----------------------------------------------


def test_loads_and_closes_at_home(robot: loopdyn.ParallelRobot, arm: Arm, assembly: Path) -> None:
    bases, home, eip = _layout(arm)
    assert np.allclose(robot.home.p, home.translation, atol=1e-12)
    assert np.allclose(robot.home.R, home.rotation, atol=1e-12)
    for i, leg in enumerate(robot.legs):
        # loopdyn's leg model puts tool0 where Pinocchio's URDF model does (base placed by
        # the file's xyz/rpy), and that is the platform pose times end_in_platform
        mine = leg.tip_pose(Q_HOME[i])
        ref = arm.end_pose(Q_HOME[i], bases[i])
        assert np.linalg.norm(pin.log6(mine.actInv(ref)).vector) < 1e-9
        assert np.linalg.norm(pin.log6(ref.actInv(home * eip[i])).vector) < 1e-9
        assert leg.joint_names == JOINTS
        assert leg.joint_names[leg.k] == ACTUATED


def test_platform_inertia_includes_links_after_the_last_joint(robot: loopdyn.ParallelRobot,
                                                              arm: Arm) -> None:
    """The wrist_3 link and tool0 move with the platform: they count as platform inertia.
    The base link (4 kg, fixed to the ground) counts nowhere."""
    bases, home, _ = _layout(arm)
    total = pin.Inertia(PLATFORM_MASS, PLATFORM_COM, PLATFORM_INERTIA)
    for i in range(6):
        pin.forwardKinematics(arm.model, arm.data, Q_HOME[i])
        joint6_in_platform = home.actInv(bases[i] * arm.data.oMi[6])
        total += joint6_in_platform.act(arm.model.inertias[6])
    m3 = arm.model.inertias[6].mass
    assert robot.mass == pytest.approx(PLATFORM_MASS + 6 * m3, rel=1e-12)
    assert np.allclose(robot.com, total.lever, atol=1e-12)
    assert np.allclose(robot.inertia, total.inertia, atol=1e-12)


def test_ik_near_home_against_urdf_fk(robot: loopdyn.ParallelRobot, arm: Arm) -> None:
    rng = np.random.default_rng(7)
    bases, _, eip = _layout(arm)
    for _ in range(5):
        pose = near_home(robot, rng, 0.03, 0.08)
        theta = loopdyn.solve_legs(robot, pose)
        for i in range(6):
            got = arm.end_pose(theta[i], bases[i])
            assert np.linalg.norm(pin.log6(got.actInv(_se3(pose) * eip[i])).vector) < 1e-9
        # the assembly branch of q_home is kept: small motion, small joint change
        assert np.abs(theta - Q_HOME).max() < 0.5


# --- dynamics -------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["textbook", "recursive"])
def test_constrained_dynamics_on_loopdyn_tree(robot: loopdyn.ParallelRobot, method: str) -> None:
    # build_tree(robot): no massless leg body in the UR5, no min_inertia needed
    worst = worst_loopdyn_tree_error(robot, method, np.random.default_rng(11), n_states=5)
    assert worst < TOL_DYN


def _urdf_tree(arm_model: pin.Model, arm: Arm) -> UrdfTree:
    bases, _, eip = _layout(arm)
    legs = [(arm_model, bases[i], eip[i], END, ACTUATED) for i in range(6)]
    return UrdfTree(legs, pin.Inertia(PLATFORM_MASS, PLATFORM_COM, PLATFORM_INERTIA), GRAVITY)


def test_constrained_dynamics_on_urdf_tree_with_wrench(robot: loopdyn.ParallelRobot,
                                                       arm: Arm) -> None:
    """loopdyn's efforts, on a tree built from Pinocchio's URDF models, give back the
    prescribed platform motion; an external wrench (f, m) at the declared platform mass
    center, world axes, enters as the free flyer's generalized force."""
    tree = _urdf_tree(arm.model, arm)
    rng = np.random.default_rng(13)
    worst = 0.0
    for n in range(5):
        s = state_near_home(robot, rng)
        wrench = rng.normal(0.0, 20.0, 6) if n % 2 else None
        theta = loopdyn.solve_legs(robot, s.pose)
        phi, motion, _ = loopdyn.inverse_dynamics(robot, s, theta, wrench=wrench)
        q, v = tree.state(s.pose, s.omega, s.v, theta, motion.theta_d)
        assert tree.closure(q) < 1e-9
        assert tree.constraint_velocity(q, v) < 1e-9 * max(1.0, np.abs(v).max())
        gen = None
        if wrench is not None:
            f, m = wrench[:3], wrench[3:]
            r = s.pose.R @ PLATFORM_COM  # origin -> application point, world axes
            gen = np.r_[s.pose.R.T @ f, s.pose.R.T @ (m + np.cross(r, f))]
        ddq = tree.forward(q, v, phi, gen)
        dw, a = free_flyer_acceleration(s.pose, s.omega, s.v, ddq[:6])
        worst = max(worst, rel_error(np.r_[dw, a], np.r_[s.domega, s.a]))
        # and the leg joints accelerate as loopdyn says they do
        scale = max(1.0, np.abs(motion.theta_dd).max())
        for k in range(6):
            for j, iv in enumerate(tree.legs_v[k]):
                assert abs(ddq[iv] - motion.theta_dd[k][j]) < 1e-7 * scale
    assert worst < TOL_DYN


def test_static_efforts_hold_the_robot(robot: loopdyn.ParallelRobot, arm: Arm) -> None:
    """At rest, the efforts are what holds the arms and the platform against gravity:
    the closed-loop tree stays at rest (zero acceleration everywhere)."""
    tree = _urdf_tree(arm.model, arm)
    rng = np.random.default_rng(17)
    for _ in range(3):
        pose = near_home(robot, rng)
        theta = loopdyn.solve_legs(robot, pose)
        phi, _, _ = loopdyn.inverse_dynamics(robot, loopdyn.PlatformState.at_rest(pose), theta)
        q, v = tree.state(pose, np.zeros(3), np.zeros(3), theta, np.zeros((6, 6)))
        ddq = tree.forward(q, v, phi)
        assert np.abs(ddq).max() < 1e-8
        # efforts of the order of the arms' weight torques (N·m), not zero
        assert 1.0 < np.abs(phi).max() < 1e3


# --- friction and damping set in the URDF ------------------------------------------


def _friction_warnings(record) -> list:
    return [w for w in record if "friction" in str(w.message).lower()]


def test_zero_friction_attribute_does_not_warn(assembly: Path, urdf_path: Path) -> None:
    """The UR5 URDF sets friction="0.0" on every joint: nothing is neglected, no warning."""
    assert re.search(r'friction="0(\.0*)?"', urdf_path.read_text(encoding="utf-8"))
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        loopdyn.load(assembly)
    assert _friction_warnings(record) == []


def test_nonzero_friction_warns_once_and_damping_counts(tmp_path: Path, urdf_path: Path,
                                                        arm: Arm) -> None:
    """friction set in all six legs: one warning for the robot, naming the assembly; friction
    is not modelled but damping is (checked against the URDF tree with Pinocchio's damping)."""
    text = urdf_path.read_text(encoding="utf-8")
    damping = {"shoulder_pan_joint": 0.3, "elbow_joint": 0.8, "wrist_2_joint": 0.5}
    for name, c in damping.items():
        pattern = re.compile(r'(<joint name="%s" type="revolute">.*?<dynamics) damping="[^"]*" '
                             r'friction="[^"]*"' % name, re.S)
        text, n = pattern.subn(r'\1 damping="%g" friction="1.5"' % c, text)
        assert n == 1
    path = _write_assembly(tmp_path / "fr", text, arm)
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        robot = loopdyn.load(path)
    found = _friction_warnings(record)
    assert len(found) == 1
    assert str(path) in str(found[0].message)

    damped = pin.buildModelFromXML(text)
    assert np.allclose(damped.damping, [damping.get(j, 0.0) for j in JOINTS])
    tree = _urdf_tree(damped, arm)
    worst = worst_urdf_tree_error(robot, tree, np.random.default_rng(19), n_states=3)
    assert worst < TOL_DYN


def test_general_legs_follow_a_trajectory_on_the_compiled_closure(
        robot: loopdyn.ParallelRobot, monkeypatch: pytest.MonkeyPatch) -> None:
    """UR5 legs match no closed form: along a trajectory the batched path takes their
    joints from the compiled mechanism engine's closure solve (no per-sample Newton in
    Python), and gives the textbook path's efforts (its own Newton leg solves, Eqs.
    12.27-12.31) to 1e-9 of the largest, the leg joints to 1e-9 rad."""
    from loopdyn.dynamics import legs
    from loopdyn.io.csvfiles import Trajectory
    from loopdyn.spatial import rpy_from_rotation

    t = np.linspace(0.0, 1.0, 60)
    s = (1 - np.cos(np.pi * t)) / 2
    xyz = robot.home.p + np.outer(s, [0.02, -0.01, 0.015])
    rpy = rpy_from_rotation(robot.home.R) + np.outer(s, [0.03, 0.02, 0.05])
    traj = Trajectory(t, xyz, rpy, source="motion", first_line=2)
    calls = []
    solve = legs.solve_legs  # (the batched engine's legs stage: per-sample Newton there)
    monkeypatch.setattr(legs, "solve_legs", lambda *a, **k: calls.append(1) or solve(*a, **k))
    fast = loopdyn.inverse_trajectory(robot, traj)
    assert calls == []
    ref = loopdyn.inverse_trajectory(robot, traj, method="textbook")
    assert np.abs(fast.efforts - ref.efforts).max() < 1e-9 * np.abs(ref.efforts).max()
    assert np.abs(fast.theta - ref.theta).max() < 1e-9
