"""Floating bases (loopdyn.mechanism.base): a free joint from the world that nothing
holds is refused, naming how to hold it; ``--fix-base`` (``base="fixed"``, ``"base":
"fixed"`` in a mechanism file) welds it to the world at its home pose. Checked against
the full model in Pinocchio with the base at rest at its home pose: the same frames,
mass matrix and RNEA, and the efforts of a hanging arm are the full model's joint
torques."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers import assert_refused

import loopdyn
from loopdyn.cli import main
from loopdyn.errors import InputError
from loopdyn.mechanism.loading import mechanism_spec

CASSIE = Path(__file__).resolve().parent / "data" / "menagerie-cassie" / "cassie.xml"

ARM = """<mujoco model="hanging-arm">
  <worldbody>
    <body name="base" pos="0.2 -0.1 1.5" euler="10 -20 30">
      <freejoint name="base"/>
      <inertial pos="0 0 0" mass="8" diaginertia="0.2 0.3 0.4"/>
      <body name="upper" pos="0.1 0 0">
        <joint name="shoulder" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 -0.2" mass="2" diaginertia="0.03 0.03 0.002"/>
        <body name="fore" pos="0 0 -0.4">
          <joint name="elbow" type="hinge" axis="0 1 0"/>
          <inertial pos="0 0 -0.15" mass="1" diaginertia="0.01 0.01 0.001"/>
          <site name="hand" pos="0 0 -0.3"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="shoulder" joint="shoulder"/>
    <motor name="elbow" joint="elbow"/>
  </actuator>
</mujoco>
"""


def test_a_floating_base_is_refused_naming_how_to_hold_it(tmp_path: Path, capsys) -> None:
    """The Menagerie Cassie as published (a free joint on the pelvis): refused, in one
    line, by the API and by every command, with the way to hold it."""
    with pytest.raises(InputError, match="floats.*--fix-base"):
        loopdyn.load(CASSIE)
    line = assert_refused(capsys, ["info", str(CASSIE)], tmp_path / "none")
    assert "cassie-pelvis" in line and "--fix-base" in line and "contacts" in line


def test_a_fixed_base_is_the_robot_hanging_at_its_home_pose() -> None:
    """Cassie with --fix-base: its tree is the full one's with the pelvis at its keyframe
    pose, at rest: every frame where the full model puts it, the mass matrix the full
    one's block of the other joints, the RNEA the full one's other rows, and the joints'
    limits, damping and armature kept joint by joint."""
    asm = loopdyn.load(CASSIE, base="fixed")
    mech, model = asm.mech, asm.mech.model
    full_spec = mechanism_spec(CASSIE)
    full = full_spec.model
    assert (model.nq, model.nv) == (full.nq - 7, full.nv - 6)
    pelvis = np.asarray(full_spec.q_guess, dtype=float)[:7]  # the keyframe home's
    rng = np.random.default_rng(3)
    data, fdata = model.createData(), full.createData()
    for _ in range(3):
        q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
        v, a = rng.normal(size=model.nv), rng.normal(size=model.nv)
        qf = np.concatenate([pelvis, q])
        vf, af = np.concatenate([np.zeros(6), v]), np.concatenate([np.zeros(6), a])
        pin.framesForwardKinematics(model, data, q)
        pin.framesForwardKinematics(full, fdata, qf)
        for f in model.frames[1:]:
            g = full.getFrameId(f.name)
            M, Mf = data.oMf[model.getFrameId(f.name)], fdata.oMf[g]
            assert np.abs(M.homogeneous - Mf.homogeneous).max() < 1e-12, f.name
        Mr = pin.crba(model, data, q)
        Mfull = pin.crba(full, fdata, qf)
        assert np.abs(np.triu(Mr) - np.triu(Mfull[6:, 6:])).max() < 1e-12
        tau = pin.rnea(model, data, q, v, a)
        assert np.abs(tau - pin.rnea(full, fdata, qf, vf, af)[6:]).max() < 1e-10
    for j in range(1, model.njoints):
        jf = full.getJointId(model.names[j])
        for field in ("lowerPositionLimit", "upperPositionLimit"):
            a_, b_ = model.idx_qs[j], full.idx_qs[jf]
            np.testing.assert_array_equal(getattr(model, field)[a_:a_ + model.nqs[j]],
                                          getattr(full, field)[b_:b_ + full.nqs[jf]])
        a_, b_ = model.idx_vs[j], full.idx_vs[jf]
        np.testing.assert_array_equal(mech.damping[a_:a_ + model.nvs[j]],
                                      np.asarray(full_spec.damping)[b_:b_ + full.nvs[jf]])
        np.testing.assert_array_equal(mech.armature[a_:a_ + model.nvs[j]],
                                      np.asarray(full_spec.armature)[b_:b_ + full.nvs[jf]])
    assert len(mech.actuated) == 10  # the ten motors


def test_a_hanging_arm_gives_the_full_models_joint_torques(tmp_path: Path) -> None:
    """A two-joint arm under a floating base, welded at home: `loopdyn inverse
    --fix-base` gives the full model's RNEA with the base at rest, joint by joint."""
    xml = tmp_path / "arm.xml"
    xml.write_text(ARM)
    t = np.linspace(0.0, 1.0, 41)
    q = np.column_stack([0.6 * np.sin(2 * t), -0.4 + 0.5 * t**2])
    qd = np.column_stack([1.2 * np.cos(2 * t), t])
    qdd = np.column_stack([-2.4 * np.sin(2 * t), np.ones_like(t)])
    traj = tmp_path / "arm.csv"
    header = "t,shoulder,elbow,shoulder_d,elbow_d,shoulder_dd,elbow_dd"
    np.savetxt(traj, np.column_stack([t, q, qd, qdd]), delimiter=",", header=header,
               comments="", fmt="%.17g")
    out = tmp_path / "e.csv"
    assert main(["inverse", str(xml), str(traj), "-o", str(out), "--fix-base",
                 "--quiet"]) == 0
    got = np.genfromtxt(out, delimiter=",", names=True)
    spec = mechanism_spec(xml)
    full = spec.model
    data = full.createData()
    base = np.asarray(spec.q_guess, dtype=float)[:7]
    for i in (0, 17, 40):
        tau = pin.rnea(full, data, np.concatenate([base, q[i]]),
                       np.concatenate([np.zeros(6), qd[i]]),
                       np.concatenate([np.zeros(6), qdd[i]]))[6:]
        assert got["shoulder"][i] == pytest.approx(tau[0], rel=1e-9, abs=1e-9)
        assert got["elbow"][i] == pytest.approx(tau[1], rel=1e-9, abs=1e-9)
    assert np.abs(got["shoulder"]).max() > 1.0  # the arm's weight is carried


def test_fix_base_is_refused_where_nothing_floats(tmp_path: Path, capsys) -> None:
    """--fix-base on a model whose free joint the closures carry (a Stewart platform)
    or with none; a mechanism file's base neither free nor fixed."""
    none = tmp_path / "none"
    line = assert_refused(capsys, ["info", "flight-simulator", "--fix-base"], none)
    assert "no floating base" in line and "carried by the closures" in line
    urdf = tmp_path / "arm.urdf"
    urdf.write_text("""<robot name="a"><link name="base"/><link name="l1">
      <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0"
      iyz="0"/></inertial></link>
      <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
      <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="5"/></joint>
    </robot>""")
    doc = {"format": "loopdyn-mechanism/1", "urdf": "arm.urdf", "closures": [],
           "actuated": ["j1"], "base": "wobbly"}
    (tmp_path / "m.json").write_text(json.dumps(doc))
    line = assert_refused(capsys, ["info", str(tmp_path / "m.json")], none)
    assert "base" in line and "wobbly" in line
    doc["base"] = "fixed"
    (tmp_path / "m.json").write_text(json.dumps(doc))
    line = assert_refused(capsys, ["info", str(tmp_path / "m.json")], none)
    assert "no floating base" in line and "no free joint" in line


SPRINGS = ["left-shin", "right-shin", "left-heel-spring", "right-heel-spring"]


def test_locked_joints_are_held_at_their_home_values(tmp_path: Path, capsys) -> None:
    """Cassie hanging with its four spring joints locked (--lock): its tree is the
    hanging one's with those joints at their home values, at rest: the same frames, the
    mass matrix block and RNEA rows of the other joints; the loops still close at home;
    an unknown or actuated joint is refused in one line."""
    fixed = loopdyn.load(CASSIE, base="fixed")
    rigid = loopdyn.load(CASSIE, base="fixed", lock=SPRINGS)
    fm, rm = fixed.mech.model, rigid.mech.model
    assert (rm.nq, rm.nv) == (fm.nq - 4, fm.nv - 4)
    assert not any(rm.existJointName(n) for n in SPRINGS)
    assert np.abs(rigid.correction).max(initial=0.0) < 1e-9
    for n in SPRINGS:  # held where the hanging robot has them at home
        j = fm.getJointId(n)
        assert abs(fixed.q_home[fm.idx_qs[j]]) < np.pi
    kept_v = np.concatenate([np.arange(fm.idx_vs[fm.getJointId(rm.names[j])],
                                       fm.idx_vs[fm.getJointId(rm.names[j])] + rm.nvs[j])
                             for j in range(1, rm.njoints)])
    rng = np.random.default_rng(5)
    rd, fd = rm.createData(), fm.createData()
    for _ in range(3):
        q = pin.randomConfiguration(rm, -np.ones(rm.nq), np.ones(rm.nq))
        qf = np.array(fixed.q_home, dtype=float)
        for j in range(1, rm.njoints):
            jf = fm.getJointId(rm.names[j])
            qf[fm.idx_qs[jf]:fm.idx_qs[jf] + fm.nqs[jf]] = q[rm.idx_qs[j]:rm.idx_qs[j]
                                                             + rm.nqs[j]]
        v, a = rng.normal(size=rm.nv), rng.normal(size=rm.nv)
        vf, af = np.zeros(fm.nv), np.zeros(fm.nv)
        vf[kept_v], af[kept_v] = v, a
        pin.framesForwardKinematics(rm, rd, q)
        pin.framesForwardKinematics(fm, fd, qf)
        for f in rm.frames[1:]:
            d = rd.oMf[rm.getFrameId(f.name)].homogeneous - \
                fd.oMf[fm.getFrameId(f.name)].homogeneous
            assert np.abs(d).max() < 1e-12, f.name
        Mr, Mf = pin.crba(rm, rd, q), pin.crba(fm, fd, qf)
        assert np.abs(np.triu(Mr) - np.triu(Mf[np.ix_(kept_v, kept_v)])).max() < 1e-12
        tau = pin.rnea(rm, rd, q, v, a)
        assert np.abs(tau - pin.rnea(fm, fd, qf, vf, af)[kept_v]).max() < 1e-10
    none = tmp_path / "none"
    line = assert_refused(capsys, ["info", str(CASSIE), "--fix-base", "--lock",
                                   "left-shinn"], none)
    assert "did you mean 'left-shin'" in line
    line = assert_refused(capsys, ["info", str(CASSIE), "--fix-base", "--lock",
                                   "left-knee"], none)
    assert "is actuated" in line


def test_cassies_springs_are_modelled_and_locked_ones_gone() -> None:
    """The four spring joints (MJCF stiffness 1500 and 1250 about qpos_spring, 0 here)
    are modelled springs; locked, they are no joints at all."""
    mech = loopdyn.load(CASSIE, base="fixed").mech
    model = mech.model
    iv, _, k, q0 = mech.springs
    named = {model.names[j]: model.idx_vs[j] for j in range(1, model.njoints)}
    got = {n: float(k[list(iv).index(named[n])]) for n in SPRINGS}
    assert got == {"left-shin": 1500.0, "right-shin": 1500.0, "left-heel-spring": 1250.0,
                   "right-heel-spring": 1250.0}
    assert np.all(q0 == 0.0) and not any("stiffness" in n for n in mech.notes)
    assert not len(loopdyn.load(CASSIE, base="fixed", lock=SPRINGS).mech.springs[0])


def test_a_lost_branch_names_the_joint_and_its_rate(tmp_path: Path, capsys) -> None:
    """Cassie hanging, springs locked, its motors swung at 100 Hz, the idle modes
    stepped explicitly on the samples (``idle_rtol=None``, the kernels' scheme): the
    achilles rods' spin (an idle mode of 0.375 ms) runs away between the samples; the
    error names the rod, the sample and the rod's rate there. Integrated between the
    samples (the default), the command line runs it."""
    from loopdyn.errors import BranchLostError
    from loopdyn.mechanism.dynamics import inverse_trajectory
    from loopdyn.mechanism.kinematics import joint_values

    asm = loopdyn.load(CASSIE, base="fixed", lock=SPRINGS)
    u0 = joint_values(asm.mech, asm.q_home)
    t = np.arange(0.0, 0.5, 0.01)
    s, c = np.sin(np.pi * t)[:, None], np.cos(np.pi * t)[:, None]
    ones = np.ones((1, len(u0)))
    with pytest.raises(BranchLostError) as err:
        inverse_trajectory(asm.mech, t, u0[None] + 0.1 * s, 0.1 * np.pi * c * ones,
                           -0.1 * np.pi**2 * s * ones, q_start=asm.q_home, idle_rtol=None)
    line = str(err.value)
    assert "achilles-rod' jumps by" in line and "rad/s" in line and "sample " in line, line
    traj = tmp_path / "swing.csv"
    np.savetxt(traj, np.column_stack([t, u0[None] + 0.1 * s]), delimiter=",", comments="",
               fmt="%.12g", header="t," + ",".join(asm.mech.actuated))
    assert main(["inverse", str(CASSIE), str(traj), "-o", str(tmp_path / "e.csv"),
                 "--fix-base", "--lock", ",".join(SPRINGS), "--quiet"]) == 0


def test_actuated_names_the_motors_of_a_model_that_names_none(tmp_path: Path,
                                                             capsys) -> None:
    """An MJCF without <actuator>: refused in one line that says --actuated; with it,
    the efforts of those joints (the hanging arm's, as with its motors); --actuated on
    a model that names its own is refused."""
    bare = tmp_path / "bare.xml"
    bare.write_text(ARM.split("  <actuator>")[0] + "</mujoco>\n")
    t = np.linspace(0.0, 1.0, 21)
    traj = tmp_path / "arm.csv"
    np.savetxt(traj, np.column_stack([t, 0.3 * t, -0.2 * t**2]), delimiter=",",
               header="t,shoulder,elbow", comments="", fmt="%.17g")
    out = tmp_path / "e.csv"
    line = assert_refused(capsys, ["inverse", str(bare), str(traj), "-o", str(out),
                                   "--fix-base"], out)
    assert "no actuated joint" in line and "--actuated" in line
    assert main(["inverse", str(bare), str(traj), "-o", str(out), "--fix-base",
                 "--actuated", "shoulder,elbow", "--quiet"]) == 0
    motors = tmp_path / "motors.xml"
    motors.write_text(ARM)
    ref = tmp_path / "ref.csv"
    assert main(["inverse", str(motors), str(traj), "-o", str(ref), "--fix-base",
                 "--quiet"]) == 0
    assert out.read_text() == ref.read_text()
    line = assert_refused(capsys, ["inverse", str(motors), str(traj), "-o",
                                   str(tmp_path / "x.csv"), "--fix-base", "--actuated",
                                   "shoulder"], tmp_path / "x.csv")
    assert "names its actuated joints" in line


def test_held_idle_modes_carry_cassie_at_100_hz(tmp_path: Path, capsys) -> None:
    """--idle held: the idle modes (here the achilles rods' spins) held at rest. Cassie
    hanging, springs locked, swung at 100 Hz; its efforts are those of the passive run
    at 100 Hz (the spins integrated between the samples) and at 2 kHz (stepped
    explicitly on the samples by the kernels, stable there) to 1e-6 of the largest (the
    rods' axial inertia, 3.75e-6 kg m², carries next to nothing)."""
    from loopdyn.mechanism.fast import inverse_trajectory_fast
    from loopdyn.mechanism.kinematics import joint_values

    asm = loopdyn.load(CASSIE, base="fixed", lock=SPRINGS)
    mech = asm.mech
    u0 = joint_values(mech, asm.q_home)

    def swing(rate: float, idle: str, idle_rtol: float | None = 1e-7):
        t = np.arange(0.0, 0.3 + 1e-12, 1.0 / rate)
        s, c = np.sin(np.pi * t)[:, None], np.cos(np.pi * t)[:, None]
        ones = np.ones((1, len(u0)))
        return t, inverse_trajectory_fast(mech, t, u0[None] + 0.1 * s, 0.1 * np.pi * c * ones,
                                          -0.1 * np.pi**2 * s * ones, q_start=asm.q_home,
                                          idle=idle, idle_rtol=idle_rtol)

    t_h, held = swing(100.0, "held")
    _, integrated = swing(100.0, "passive")
    t_p, passive = swing(2000.0, "passive", None)
    at = np.searchsorted(t_p, t_h - 1e-12)
    np.testing.assert_allclose(t_p[at], t_h, atol=1e-12)
    scale = np.abs(passive.phi).max()
    assert scale > 0.05 and np.abs(held.phi - passive.phi[at]).max() < 1e-6 * scale
    assert np.abs(integrated.phi - passive.phi[at]).max() < 1e-6 * scale
    # the command line: held runs at 100 Hz; a Stewart robot has no idle modes to hold
    traj = tmp_path / "swing.csv"
    t = np.arange(0.0, 0.5, 0.01)
    np.savetxt(traj, np.column_stack([t, u0[None] + 0.1 * np.sin(np.pi * t)[:, None]]),
               delimiter=",", comments="", fmt="%.12g", header="t," + ",".join(mech.actuated))
    out = tmp_path / "e.csv"
    assert main(["inverse", str(CASSIE), str(traj), "-o", str(out), "--fix-base", "--lock",
                 ",".join(SPRINGS), "--idle", "held", "--quiet"]) == 0
    fs = Path(__file__).resolve().parents[1] / "urdf" / "flight-simulator" / "trajectory.csv"
    line = assert_refused(capsys, ["inverse", "flight-simulator", str(fs), "-o",
                                   str(tmp_path / "x.csv"), "--idle", "held"],
                          tmp_path / "x.csv")
    assert "has none" in line
