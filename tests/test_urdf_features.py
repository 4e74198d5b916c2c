"""Leg URDF features, checked against Pinocchio's own URDF parser, and leg validation.

The leg below is written by hand to exercise what real leg files contain:
- ``continuous`` joints (j1 about z, j4 about an unaligned axis), with home values
  outside (-π, π] (the contract's unwrapped angles);
- links with no inertial whose mass comes from side links attached by fixed joints
  (l1 is massless, l1_motor carries its mass), a two-level fixed branch
  (l2 → l2_cover → l2_cover_screw), inertial frames with rpy;
- mass on the grounded links (base_link, base_plate: no effect on anything);
- ``end_frame`` (tip) behind two fixed joints after the last movable joint, with a
  massive link (tool_weight) fixed to it: l6, flange and tool_weight move with the
  platform, and their inertia counts as the platform's;
- links and joints listed out of order; damping on some joints;
- the same link and joint names in all six legs (six files, identical names).

References: Pinocchio's ``buildModelFromXML`` of the same URDF with its root placed at
the leg's base by an extra fixed joint from a ``world`` link. Pinocchio merges fixed
links itself, gives continuous joints two configuration slots (cos θ, sin θ), and keeps
the links after the last movable joint in its last body: the leg comparison removes
that body's inertia (``M_pin − J₆ᵀ I₆ J₆``), and the platform comparison adds it to the
declared platform. The closed-loop check runs Pinocchio's constrained dynamics on a tree
made of those URDF models and a free-flyer platform with the declared inertia only.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers import (
    UrdfTree,
    near_home,
    pose_json,
    worst_loopdyn_tree_error,
    worst_urdf_tree_error,
)

import loopdyn

LEG = """<?xml version="1.0"?>
<robot name="leg">
  <!-- listed out of order on purpose: children before parents -->
  <link name="tool_weight">
    <inertial><origin xyz="0.01 0.02 0.04" rpy="0.3 -0.2 0.5"/><mass value="0.5"/>
      <inertia ixx="0.002" ixy="0.0001" ixz="0" iyy="0.003" iyz="0.0002" izz="0.004"/></inertial>
  </link>
  <joint name="j6" type="revolute">
    <parent link="l5"/><child link="l6"/>
    <origin xyz="0 0.03 0.05" rpy="0 0.2 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="5"/>
    <dynamics damping="0.05"/>
  </joint>
  <link name="base_link">
    <inertial><mass value="5.0"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>
  </link>
  <link name="base_plate">
    <inertial><origin xyz="0 0 0.02"/><mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.02"/></inertial>
  </link>
  <joint name="plate_joint" type="fixed">
    <parent link="base_link"/><child link="base_plate"/><origin xyz="0 0 0.04" rpy="0 0 0.4"/>
  </joint>
  <link name="l1"/>
  <joint name="j1" type="continuous">
    <parent link="base_plate"/><child link="l1"/><origin xyz="0 0 0.06" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <dynamics damping="0.1"/>
  </joint>
  <link name="l1_motor">
    <inertial><origin xyz="0.03 0 0.02" rpy="0 0.5 0"/><mass value="0.8"/>
      <inertia ixx="0.0008" ixy="0" ixz="0" iyy="0.0009" iyz="0" izz="0.0005"/></inertial>
  </link>
  <joint name="l1_motor_mount" type="fixed">
    <parent link="l1"/><child link="l1_motor"/><origin xyz="0.02 0.01 0.03" rpy="0.1 0 0"/>
  </joint>
  <link name="l2">
    <inertial><origin xyz="0 0 0.15"/><mass value="1.2"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="j2" type="revolute">
    <parent link="l1"/><child link="l2"/><origin xyz="0 0 0.05"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="10" velocity="5"/>
  </joint>
  <link name="l2_cover">
    <inertial><origin xyz="0 0.02 0"/><mass value="0.2"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0002"/></inertial>
  </link>
  <joint name="cover_joint" type="fixed">
    <parent link="l2"/><child link="l2_cover"/><origin xyz="0.03 0 0.1" rpy="0 0 0.7"/>
  </joint>
  <link name="l2_cover_screw">
    <inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <joint name="screw_joint" type="fixed">
    <parent link="l2_cover"/><child link="l2_cover_screw"/><origin xyz="0.01 0.01 0.01"/>
  </joint>
  <link name="l3">
    <inertial><origin xyz="0 0 0.2" rpy="0.1 0.1 0"/><mass value="0.9"/>
      <inertia ixx="0.012" ixy="0" ixz="0" iyy="0.012" iyz="0" izz="0.0008"/></inertial>
  </link>
  <joint name="j3" type="prismatic">
    <parent link="l2"/><child link="l3"/><origin xyz="0 0 0.3"/><axis xyz="0 0 1"/>
    <limit lower="0.1" upper="0.9" effort="500" velocity="1"/>
    <dynamics damping="3.0"/>
  </joint>
  <link name="l4">
    <inertial><origin xyz="0 0 0.02"/><mass value="0.4"/>
      <inertia ixx="0.0004" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.0003"/></inertial>
  </link>
  <joint name="j4" type="continuous">
    <parent link="l3"/><child link="l4"/><origin xyz="0 0 0.4" rpy="0 0 0.3"/><axis xyz="0 0.8 0.6"/>
    <limit effort="10" velocity="5"/>
  </joint>
  <link name="l5">
    <inertial><origin xyz="0 0 0.02"/><mass value="0.3"/>
      <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="0.0002"/></inertial>
  </link>
  <joint name="j5" type="revolute">
    <parent link="l4"/><child link="l5"/><origin xyz="0 0.02 0.05"/><axis xyz="1 0 0"/>
    <limit lower="-2.5" upper="2.5" effort="10" velocity="5"/>
  </joint>
  <link name="l6">
    <inertial><origin xyz="0 0 0.01"/><mass value="0.25"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0001"/></inertial>
  </link>
  <link name="flange">
    <inertial><origin xyz="0.005 0 0.0"/><mass value="0.15"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/></inertial>
  </link>
  <joint name="flange_joint" type="fixed">
    <parent link="l6"/><child link="flange"/><origin xyz="0 0 0.03" rpy="0 0 1.0"/>
  </joint>
  <link name="tip"/>
  <joint name="tip_joint" type="fixed">
    <parent link="flange"/><child link="tip"/><origin xyz="0.01 0 0.02" rpy="0.2 0 0"/>
  </joint>
  <joint name="weight_joint" type="fixed">
    <parent link="tip"/><child link="tool_weight"/><origin xyz="0 0.03 0.0"/>
  </joint>
</robot>
"""
CHAIN = ("j1", "j2", "j3", "j4", "j5", "j6")
END = "tip"
ACTUATED = "j3"
MASS_AFTER_LAST_JOINT = 0.25 + 0.15 + 0.5  # l6 + flange + tool_weight [kg], from the URDF
RADIUS = 0.7
# Home joint values per leg (j1 of leg 3 and j4 of leg 5 unwrapped past ±π on purpose).
Q_HOME = np.array([
    [1.98, 0.35, 0.48, -0.64, -0.30, -0.30],
    [1.06, 0.24, 0.41, 2.53, 0.13, 0.49],
    [2.43 + 2 * np.pi, 0.54, 0.45, 1.88, 0.64, -0.49],
    [1.06, 0.34, 0.35, 0.43, -0.36, 0.24],
    [2.14, 0.24, 0.39, -0.66 - 2 * np.pi, 0.41, -0.82],
    [0.81, 0.41, 0.38, 0.99, -0.33, -0.61],
])
PLATFORM_MASS = 10.0
PLATFORM_COM = np.array([0.0, 0.01, 0.03])
PLATFORM_INERTIA = np.array([[0.5, 0.0, 0.01], [0.0, 0.55, 0.0], [0.01, 0.0, 0.9]])
GRAVITY = np.array([0.3, -0.2, -9.7])  # not along z: the legs must use the file's gravity
HOME_RPY = np.array([0.05, -0.03, 0.1])
TOL_DYN = 1e-8


def _bases() -> list[tuple[list[float], list[float]]]:
    out = []
    for i in range(6):
        th = i * np.pi / 3
        out.append(([float(RADIUS * np.cos(th)), float(RADIUS * np.sin(th)), 0.0],
                    [0.0, 0.0, float(th)]))
    return out


def _placed(urdf: str, xyz, rpy) -> str:
    """The same URDF with a ``world`` root and a fixed joint world -> base_link at the base."""
    head, body = urdf.split('<robot name="leg">', 1)
    fmt = lambda v: " ".join(repr(float(x)) for x in v)  # noqa: E731
    return (head + '<robot name="leg">\n  <link name="world"/>\n'
            '  <joint name="world_to_base" type="fixed"><parent link="world"/>'
            f'<child link="base_link"/><origin xyz="{fmt(xyz)}" rpy="{fmt(rpy)}"/></joint>\n'
            + body)


class PinLeg:
    """Pinocchio's URDF model of a leg, root placed at the base; q from the six angles."""

    def __init__(self, urdf: str, xyz, rpy, gravity=GRAVITY) -> None:
        self.model = pin.buildModelFromXML(_placed(urdf, xyz, rpy))
        self.model.gravity = pin.Motion(np.asarray(gravity, float), np.zeros(3))
        self.data = self.model.createData()
        self.tip = self.model.getFrameId(END)
        assert self.model.nv == 6 and tuple(self.model.names[1:]) == CHAIN

    def q(self, theta: np.ndarray) -> np.ndarray:
        q = np.zeros(self.model.nq)
        for j in range(1, 7):
            jm = self.model.joints[j]
            if jm.nq == 2:  # continuous: (cos, sin)
                q[jm.idx_q:jm.idx_q + 2] = np.cos(theta[j - 1]), np.sin(theta[j - 1])
            else:
                q[jm.idx_q] = theta[j - 1]
        return q

    def tip_pose(self, theta) -> pin.SE3:
        pin.framesForwardKinematics(self.model, self.data, self.q(theta))
        return pin.SE3(self.data.oMf[self.tip])

    def last_body(self, theta) -> tuple[np.ndarray, np.ndarray]:
        """(J₆, I₆): joint-6 Jacobian (LOCAL) and the 6x6 inertia Pinocchio keeps in body 6."""
        J = pin.computeJointJacobian(self.model, self.data, self.q(theta), 6)
        return np.array(J), self.model.inertias[6].matrix()


def _home() -> pin.SE3:
    """Platform home: above the mean of the tips, tilted a little."""
    tips = [PinLeg(LEG, *b).tip_pose(Q_HOME[i]) for i, b in enumerate(_bases())]
    c = np.mean([t.translation for t in tips], axis=0)
    return pin.SE3(pin.rpy.rpyToMatrix(*HOME_RPY), c + np.array([0.0, 0.0, 0.05]))


def _write(folder: Path, texts: list[str] | None = None, **leg_override) -> Path:
    """Assembly of six legs in legs/leg{i}.urdf (identical names); ``texts`` replaces the
    files, ``leg_override = {index: {key: value}}`` replaces keys of a leg entry."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "legs").mkdir(exist_ok=True)
    home = _home()
    legs = []
    for i, (xyz, rpy) in enumerate(_bases()):
        text = LEG if texts is None else texts[i]
        (folder / "legs" / f"leg{i + 1}.urdf").write_text(text, encoding="utf-8")
        eip = home.actInv(PinLeg(LEG, xyz, rpy).tip_pose(Q_HOME[i]))
        entry = {"name": f"leg{i + 1}", "urdf": f"legs/leg{i + 1}.urdf",
                 "base": {"xyz": xyz, "rpy": rpy}, "end_frame": END,
                 "end_in_platform": pose_json(eip), "actuated_joint": ACTUATED,
                 "q_home": Q_HOME[i].tolist()}
        entry.update(leg_override.get(f"leg{i + 1}", {}))
        legs.append(entry)
    doc = {"format": "loopdyn-assembly/1", "name": "feature-legs", "gravity": GRAVITY.tolist(),
           "platform": {"mass": PLATFORM_MASS, "com": PLATFORM_COM.tolist(),
                        "inertia": PLATFORM_INERTIA.tolist()},
           "home": pose_json(home), "legs": legs}
    path = folder / "assembly.json"
    path.write_text(json.dumps(doc, indent=2), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def assembly(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _write(tmp_path_factory.mktemp("features"))


@pytest.fixture(scope="module")
def robot(assembly: Path) -> loopdyn.ParallelRobot:
    return loopdyn.load(assembly)


@pytest.fixture(scope="module")
def pin_legs() -> list[PinLeg]:
    return [PinLeg(LEG, *b) for b in _bases()]


def _random_theta(rng: np.random.Generator) -> np.ndarray:
    th = rng.uniform(-1.2, 1.2, 6)
    th[0], th[3] = rng.uniform(-8.0, 8.0, 2)  # continuous joints: any unwrapped angle
    th[2] = rng.uniform(0.1, 0.9)  # prismatic
    return th


# --- the leg model against Pinocchio's URDF model --------------------------------------


def test_pinocchio_reads_the_leg_as_intended(pin_legs: list[PinLeg]) -> None:
    """Precondition: two continuous joints (nq 2), fixed links merged, body 6 = 0.9 kg."""
    m = pin_legs[0].model
    assert m.nq == 8 and m.nv == 6
    assert [m.joints[j].nq for j in range(1, 7)] == [2, 1, 1, 2, 1, 1]
    assert m.inertias[1].mass == pytest.approx(0.8)  # l1 (massless) + l1_motor
    assert m.inertias[2].mass == pytest.approx(1.2 + 0.2 + 0.05)
    assert m.inertias[6].mass == pytest.approx(MASS_AFTER_LAST_JOINT)


def test_tip_pose_matches_urdf(robot: loopdyn.ParallelRobot, pin_legs: list[PinLeg]) -> None:
    rng = np.random.default_rng(101)
    for leg, ref in zip(robot.legs, pin_legs):
        assert leg.joint_names == CHAIN
        for _ in range(5):
            th = _random_theta(rng)
            err = pin.log6(leg.tip_pose(th).actInv(ref.tip_pose(th))).vector
            assert np.linalg.norm(err) < 1e-12


def test_crba_matches_urdf_without_the_platform_part(robot: loopdyn.ParallelRobot,
                                                     pin_legs: list[PinLeg]) -> None:
    rng = np.random.default_rng(102)
    worst = 0.0
    for leg, ref in zip(robot.legs, pin_legs):
        for _ in range(5):
            th = _random_theta(rng)
            M = pin.crba(ref.model, ref.data, ref.q(th))
            M = np.triu(M) + np.triu(M, 1).T
            J6, I6 = ref.last_body(th)
            expected = M - J6.T @ I6 @ J6  # the links after j6 belong to the platform
            got = leg.inertia_matrix(th)
            worst = max(worst, np.abs(got - expected).max() / np.abs(expected).max())
            # and the removed part is not negligible: the test can tell
            assert np.abs(J6.T @ I6 @ J6).max() > 1e-3 * np.abs(expected).max()
    assert worst < 1e-12


def test_rnea_matches_urdf_with_damping(robot: loopdyn.ParallelRobot,
                                        pin_legs: list[PinLeg]) -> None:
    """leg.rnea = Pinocchio's RNEA on the URDF model with body 6 emptied + URDF damping."""
    rng = np.random.default_rng(103)
    worst = 0.0
    for leg, ref in zip(robot.legs, pin_legs):
        model = pin.Model(ref.model)
        model.inertias[6] = pin.Inertia.Zero()
        data = model.createData()
        assert np.allclose(leg.damping, [0.1, 0.0, 3.0, 0.0, 0.0, 0.05])
        assert np.allclose(np.array(ref.model.damping), leg.damping)
        for _ in range(5):
            th, qd, qdd = _random_theta(rng), rng.normal(0, 1.5, 6), rng.normal(0, 3.0, 6)
            expected = np.array(pin.rnea(model, data, ref.q(th), qd, qdd)) \
                + np.array(ref.model.damping) * qd
            got = leg.rnea(th, qd, qdd)
            worst = max(worst, np.abs(got - expected).max() / np.abs(expected).max())
        # gravity alone, zero damping contribution at rest
        th = _random_theta(rng)
        g_ref = np.array(pin.computeGeneralizedGravity(model, data, ref.q(th)))
        assert np.allclose(leg.gravity_torque(th), g_ref, rtol=1e-12, atol=1e-12)
    assert worst < 1e-12


def test_platform_inertia_takes_the_links_after_the_last_joint(robot: loopdyn.ParallelRobot,
                                                                pin_legs: list[PinLeg]) -> None:
    """l6 + flange + tool_weight (fixed behind tip) count as platform; the grounded
    base_link and base_plate count nowhere."""
    home = _home()
    assert robot.mass == pytest.approx(PLATFORM_MASS + 6 * MASS_AFTER_LAST_JOINT, rel=1e-12)
    total = pin.Inertia(PLATFORM_MASS, PLATFORM_COM, PLATFORM_INERTIA)
    for i, ref in enumerate(pin_legs):
        pin.forwardKinematics(ref.model, ref.data, ref.q(Q_HOME[i]))
        total += home.actInv(ref.data.oMi[6]).act(ref.model.inertias[6])
    assert np.allclose(robot.com, total.lever, atol=1e-12)
    assert np.allclose(robot.inertia, total.inertia, atol=1e-12)
    assert np.allclose(robot.declared_com, PLATFORM_COM)


def test_non_unit_axes_are_normalized_like_urdfdom(tmp_path: Path) -> None:
    """Axes written with a length other than one (j3 "0 0 2", j4 "0 1.6 1.2") mean the
    same joint; urdfdom normalizes them, so must loopdyn (same q_home still closes)."""
    scaled = (LEG.replace('<axis xyz="0 0.8 0.6"/>', '<axis xyz="0 1.6 1.2"/>')
              .replace('<origin xyz="0 0 0.3"/><axis xyz="0 0 1"/>',
                       '<origin xyz="0 0 0.3"/><axis xyz="0 0 2"/>'))
    assert scaled.count('xyz="0 1.6 1.2"') == 1 and scaled.count('xyz="0 0 2"') == 1
    robot = loopdyn.load(_write(tmp_path / "scaled", [scaled] * 6))
    rng = np.random.default_rng(107)
    for leg, (xyz, rpy) in zip(robot.legs, _bases()):
        ref = PinLeg(scaled, xyz, rpy)
        th = _random_theta(rng)
        assert np.linalg.norm(pin.log6(leg.tip_pose(th).actInv(ref.tip_pose(th))).vector) < 1e-12
        M = pin.crba(ref.model, ref.data, ref.q(th))
        M = np.triu(M) + np.triu(M, 1).T
        J6, I6 = ref.last_body(th)
        assert np.allclose(leg.inertia_matrix(th), M - J6.T @ I6 @ J6, rtol=1e-12, atol=1e-14)


# --- the assembly ----------------------------------------------------------------------


def test_assembly_closes_and_ik_matches_urdf(robot: loopdyn.ParallelRobot,
                                             pin_legs: list[PinLeg]) -> None:
    home = _home()
    assert np.allclose(robot.home.R, home.rotation, atol=1e-12)
    rng = np.random.default_rng(104)
    eip = [home.actInv(ref.tip_pose(Q_HOME[i])) for i, ref in enumerate(pin_legs)]
    for _ in range(4):
        pose = near_home(robot, rng, 0.03, 0.06)
        theta = loopdyn.solve_legs(robot, pose)
        target = pin.SE3(np.array(pose.R), np.array(pose.p))
        for i, ref in enumerate(pin_legs):
            err = pin.log6(ref.tip_pose(theta[i]).actInv(target * eip[i])).vector
            assert np.linalg.norm(err) < 1e-9
        # continuous joints stay on their unwrapped branch (no jump of 2π)
        assert np.abs(theta - Q_HOME).max() < 0.5


@pytest.mark.parametrize("method", ["textbook", "recursive"])
def test_constrained_dynamics_on_loopdyn_tree(robot: loopdyn.ParallelRobot, method: str) -> None:
    # build_tree(robot): every moving leg body has mass (l1 through l1_motor)
    worst = worst_loopdyn_tree_error(robot, method, np.random.default_rng(105), n_states=5)
    assert worst < TOL_DYN


def test_constrained_dynamics_on_urdf_tree(robot: loopdyn.ParallelRobot,
                                           pin_legs: list[PinLeg]) -> None:
    home = _home()
    eip = [home.actInv(ref.tip_pose(Q_HOME[i])) for i, ref in enumerate(pin_legs)]
    # legs already placed at their bases (PinLeg); the platform body: declared inertia only
    legs = [(ref.model, None, eip[k], END, ACTUATED) for k, ref in enumerate(pin_legs)]
    tree = UrdfTree(legs, pin.Inertia(PLATFORM_MASS, PLATFORM_COM, PLATFORM_INERTIA), GRAVITY)
    worst = worst_urdf_tree_error(robot, tree, np.random.default_rng(106), n_states=5)
    assert worst < TOL_DYN


# --- validation --------------------------------------------------------------------------


def _with_leg3(text: str) -> list[str]:
    return [LEG, LEG, text, LEG, LEG, LEG]


def _load_error(tmp_path: Path, texts=None, **override) -> str:
    path = _write(tmp_path / "bad", texts, **override)
    with pytest.raises((loopdyn.InputError, loopdyn.AssemblyError)) as info:
        loopdyn.load(path)
    return str(info.value)


SEVENTH = """<link name="l6b"/>
  <joint name="j7" type="revolute"><parent link="l6"/><child link="l6b"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>"""
FLAP = """<link name="flap"/>
  <joint name="flap_hinge" type="revolute"><parent link="l2"/><child link="flap"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>"""

BAD_URDFS = {
    "malformed_xml": (LEG.replace("</robot>", "").replace('<link name="l5">', '<link name="l5"'),
                      ["line"]),
    "five_movable": (LEG.replace('<joint name="j6" type="revolute">',
                                 '<joint name="j6" type="fixed">'),
                     ["'tip'", "5 movable"]),
    "seven_movable": (LEG.replace('<parent link="l6"/><child link="flange"/>',
                                  '<parent link="l6b"/><child link="flange"/>')
                      .replace("</robot>", SEVENTH), ["'tip'", "7 movable"]),
    "floating": (LEG.replace('<joint name="plate_joint" type="fixed">',
                             '<joint name="plate_joint" type="floating">'),
                 ["plate_joint", "floating"]),
    "zero_axis": (LEG.replace('<axis xyz="0 0.8 0.6"/>', '<axis xyz="0 0 0"/>'), ["'j4'", "axis"]),
    "mimic": (LEG.replace('<axis xyz="1 0 0"/>', '<axis xyz="1 0 0"/><mimic joint="j4"/>'),
              ["'j5'", "mimic"]),
    "movable_off_chain": (LEG.replace("</robot>", FLAP), ["flap_hinge"]),
}


@pytest.mark.parametrize("case", sorted(BAD_URDFS))
def test_bad_leg_urdf_is_refused_naming_file_and_element(tmp_path: Path, case: str) -> None:
    text, words = BAD_URDFS[case]
    path = _write(tmp_path / case, _with_leg3(text))
    with pytest.raises(loopdyn.InputError) as info:
        loopdyn.load(path)
    msg = str(info.value)
    assert "leg3.urdf" in msg and "leg1.urdf" not in msg
    for w in words:
        assert w in msg, (w, msg)
    if case == "malformed_xml":  # the line named is the broken tag's (or the next one)
        broken = next(i + 1 for i, line in enumerate(text.splitlines())
                      if '<link name="l5"' in line)
        line = int(re.search(r"line (\d+)", msg).group(1))
        assert broken <= line <= broken + 1, msg


def test_actuated_joint_not_in_chain_lists_the_chain(tmp_path: Path) -> None:
    # cover_joint exists, but it is a fixed joint: not one of the six
    msg = _load_error(tmp_path, leg2={"actuated_joint": "cover_joint"})
    assert "leg2.urdf" in msg and "cover_joint" in msg
    assert all(j in msg for j in CHAIN), msg


def test_missing_end_frame(tmp_path: Path) -> None:
    msg = _load_error(tmp_path, leg5={"end_frame": "no_such_link"})
    assert "leg5.urdf" in msg and "no_such_link" in msg


def test_q_home_that_does_not_close_names_leg_and_residual(tmp_path: Path) -> None:
    delta = 1e-3
    q_bad = Q_HOME[3].copy()
    q_bad[1] += delta  # j2 of leg 4
    path = _write(tmp_path / "open", leg4={"q_home": q_bad.tolist()})
    with pytest.raises(loopdyn.AssemblyError) as info:
        loopdyn.load(path)
    msg = str(info.value)
    assert "leg4" in msg
    found = re.search(r"residual\s+([0-9.eE+-]+)", msg)
    assert found, msg
    ref = PinLeg(LEG, *_bases()[3])
    shift = np.linalg.norm(ref.tip_pose(q_bad).translation - ref.tip_pose(Q_HOME[3]).translation)
    expected = np.hypot(shift, delta)  # small motion: tip displacement and rotation angle
    assert float(found.group(1)) == pytest.approx(expected, rel=1e-2)


def test_q_home_closing_to_1e_10_is_accepted(tmp_path: Path) -> None:
    q = Q_HOME[3].copy()
    q[5] += 1e-11  # j6 rotates the tip by 1e-11 rad: well below the 1e-9 tolerance
    loopdyn.load(_write(tmp_path / "almost", leg4={"q_home": q.tolist()}))
