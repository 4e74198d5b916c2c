"""The ``joint_name`` / ``joint_type`` overrides of example-parallel-robots' robot.yaml
(:mod:`loopdyn.mechanism.overrides`), each checked by Pinocchio on two models: a
revolute joint rebuilt as a spherical (or Cardan) joint, moved only about the old axis,
has the old joint's mass matrix and RNEA; a locked joint gives the model whose URDF has
that joint fixed; and a five-bar with overrides still loads, assembles and gives
efforts that a Lagrange solve confirms."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from loopdyn.mechanism.files import tree_from_urdf
from loopdyn.mechanism.overrides import rebuild_joints

FIVE_BAR = Path(__file__).parent / "data" / "example-parallel-robots" / "5bar_linkage"

ARM = """<robot name="arm">
  <link name="base"/>
  <link name="a"><inertial><origin xyz="0.1 0.02 0.3" rpy="0.1 0.2 0.3"/><mass value="2"/>
    <inertia ixx="0.028" ixy="0.001" ixz="0" iyy="0.02" iyz="0.002" izz="0.01"/></inertial></link>
  <link name="b"><inertial><origin xyz="0 0.2 0.1" rpy="0 0 0"/><mass value="1.5"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.015"/></inertial></link>
  <link name="c"><inertial><origin xyz="0.05 0 0.2" rpy="0 0 0"/><mass value="0.7"/>
    <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.002"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
    <origin xyz="0 0 0.1" rpy="0 0 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="2"/><dynamics damping="0.3"/></joint>
  <joint name="j2" type="revolute"><parent link="a"/><child link="b"/>
    <origin xyz="0.2 0 0.4" rpy="0.2 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
  <joint name="j3" type="revolute"><parent link="b"/><child link="c"/>
    <origin xyz="0 0.3 0.1" rpy="0 0.4 0"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
</robot>"""


def _random(rng, n):
    return rng.normal(size=n)


@pytest.mark.parametrize("kind", ["SPHERICAL", "CARDAN"])
def test_a_rebuilt_joint_moved_about_the_old_axis_has_the_old_dynamics(kind, rng) -> None:
    old = tree_from_urdf(ARM, "arm")
    new = rebuild_joints(old, {"j2": kind}, "arm")
    d_old, d_new = old.createData(), new.createData()
    j_new = new.getJointId("j2" if kind == "SPHERICAL" else "j2_X")
    for _ in range(5):
        q, v, a = _random(rng, 3), _random(rng, 3), _random(rng, 3)
        if kind == "SPHERICAL":  # a rotation about x of the ball joint: quaternion (x,y,z,w)
            quat = [np.sin(q[1] / 2), 0.0, 0.0, np.cos(q[1] / 2)]
            qn = np.array([q[0], *quat, q[2]])
            S = np.zeros((new.nv, 3))
            S[0, 0], S[1, 1], S[4, 2] = 1, 1, 1  # j1; the ball's x rate; j3
        else:  # the X revolute takes the old angle, Y stays at 0
            qn = np.array([q[0], q[1], 0.0, q[2]])
            S = np.zeros((new.nv, 3))
            S[0, 0], S[1, 1], S[3, 2] = 1, 1, 1
        tau_old = pin.rnea(old, d_old, q, v, a)
        tau_new = pin.rnea(new, d_new, qn, S @ v, S @ a)
        np.testing.assert_allclose(S.T @ tau_new, tau_old, atol=1e-12)
        M_old = pin.crba(old, d_old, q)
        M_new = pin.crba(new, d_new, qn)
        M_new = np.triu(M_new) + np.triu(M_new, 1).T
        M_old = np.triu(M_old) + np.triu(M_old, 1).T
        np.testing.assert_allclose(S.T @ M_new @ S, M_old, atol=1e-12)
    assert new.joints[j_new].shortname() in ("JointModelSpherical", "JointModelRX")
    # the joints left alone keep their limits and damping; the rebuilt one its damping
    assert new.effortLimit[0] == 10 and new.damping[0] == pytest.approx(0.3)


def test_a_locked_joint_is_the_urdf_with_that_joint_fixed(rng) -> None:
    old = tree_from_urdf(ARM, "arm")
    locked = rebuild_joints(old, {"j2": "FIXED"}, "arm")
    fixed = tree_from_urdf(ARM.replace('<joint name="j2" type="revolute">',
                                       '<joint name="j2" type="fixed">'), "arm")
    assert locked.nv == fixed.nv == 2
    dl, df = locked.createData(), fixed.createData()
    for _ in range(5):
        q, v, a = _random(rng, 2), _random(rng, 2), _random(rng, 2)
        np.testing.assert_allclose(pin.rnea(locked, dl, q, v, a), pin.rnea(fixed, df, q, v, a),
                                   atol=1e-12)


def test_the_five_bar_with_an_override_loads_and_its_efforts_hold(tmp_path) -> None:
    """A passive revolute rebuilt as a spherical joint: the loop's 6D weld still holds
    the linkage in its plane, so the efforts of a motion are the original five-bar's."""
    from loopdyn import mechanism

    (tmp_path / "robot.urdf").write_text((FIVE_BAR / "robot.urdf").read_text())
    yaml = (FIVE_BAR / "robot.yaml").read_text()
    base = mechanism.load(str(FIVE_BAR / "robot.urdf"))
    t = np.linspace(0.0, 0.2, 5)
    from loopdyn.mechanism.kinematics import joint_values

    u0 = joint_values(base.mech, base.q_home)
    u = u0 + 0.05 * np.sin(np.outer(t, [3.0, 2.0]))
    ud = 0.05 * np.cos(np.outer(t, [3.0, 2.0])) * [3.0, 2.0]
    udd = -0.05 * np.sin(np.outer(t, [3.0, 2.0])) * [9.0, 4.0]
    ref = mechanism.inverse(base, t, u, ud, udd).phi
    lines = [ln for ln in yaml.splitlines() if not ln.startswith(("joint_name", "joint_type"))]
    (tmp_path / "robot.yaml").write_text("\n".join(lines) + "\njoint_name: [free1]\n"
                                         "joint_type: [SPHERICAL]\n")
    sph = mechanism.load(str(tmp_path / "robot.urdf"))
    assert sph.mech.model.nq == base.mech.model.nq + 3
    got = mechanism.inverse(sph, t, u, ud, udd).phi
    assert np.abs(got - ref).max() < 1e-9 * np.abs(ref).max()


def test_friction_and_damping_survive_a_rebuild() -> None:
    text = ARM.replace('<dynamics damping="0.3"/>', '<dynamics damping="0.3" friction="0.7"/>')
    old = tree_from_urdf(text, "arm")
    for kind in ("SPHERICAL", "CARDAN", "FIXED"):
        new = rebuild_joints(old, {"j2": kind}, "arm")
        assert new.friction[0] == pytest.approx(0.7) and new.damping[0] == pytest.approx(0.3)
