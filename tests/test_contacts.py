"""Bodies held to the world (--contacts, loopdyn.mechanism.contacts): a floating torso
on two six-joint legs, both feet welded to the ground, the torso swaying. The contact
wrenches are checked against the whole robot's Newton-Euler equations, independently
of the closures: Pinocchio's centroidal momentum rate (computeCentroidalMomentumTimeVariation)
equals the sum of the contact wrenches and gravity, force and moment about the mass
centre, at every sample."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers import assert_refused, constraint_dynamics, kkt_forward

import loopdyn
from loopdyn.cli import main
from loopdyn.mechanism.contacts import contact_wrenches, parse_contacts
from loopdyn.mechanism.trajectory import read_coordinates

LEG = """
      <body name="{s}hip" pos="0 {y} -0.1">
        <joint name="{s}hip_yaw" type="hinge" axis="0 0 1"/>
        <inertial pos="0 0 -0.03" mass="1.0" diaginertia="0.002 0.002 0.002"/>
        <body name="{s}hip2">
          <joint name="{s}hip_roll" type="hinge" axis="1 0 0"/>
          <inertial pos="0 0 0" mass="0.5" diaginertia="0.001 0.001 0.001"/>
          <body name="{s}thigh" euler="0 -20 0">
            <joint name="{s}hip_pitch" type="hinge" axis="0 1 0"/>
            <inertial pos="0 0 -0.2" mass="3.0" diaginertia="0.04 0.04 0.004"/>
            <body name="{s}shank" pos="0 0 -0.4" euler="0 40 0">
              <joint name="{s}knee" type="hinge" axis="0 1 0"/>
              <inertial pos="0 0 -0.2" mass="2.0" diaginertia="0.03 0.03 0.003"/>
              <body name="{s}ankle" pos="0 0 -0.4" euler="0 -20 0">
                <joint name="{s}ankle_pitch" type="hinge" axis="0 1 0"/>
                <inertial pos="0 0 0" mass="0.3" diaginertia="0.0005 0.0005 0.0005"/>
                <body name="{s}foot">
                  <joint name="{s}ankle_roll" type="hinge" axis="1 0 0"/>
                  <inertial pos="0.03 0 -0.03" mass="0.8" diaginertia="0.002 0.004 0.004"/>
                  <site name="{s}sole" pos="0 0 -0.05"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>"""
JOINTS = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
BIPED = ("""<mujoco model="biped">
  <worldbody>
    <body name="torso" pos="0 0 0.9">
      <freejoint name="torso"/>
      <inertial pos="0 0 0.15" mass="20" diaginertia="0.6 0.5 0.3"/>""" + LEG.format(s="l", y=0.1)
         + LEG.format(s="r", y=-0.1) + """
    </body>
  </worldbody>
  <actuator>""" + "".join(f'\n    <motor name="{s}{j}" joint="{s}{j}"/>' for s in "lr"
                           for j in JOINTS) + """
  </actuator>
</mujoco>
""")


@pytest.fixture()
def stance(tmp_path: Path) -> tuple[Path, Path]:
    xml = tmp_path / "biped.xml"
    xml.write_text(BIPED)
    asm = loopdyn.load(xml, task="torso", contacts="lsole,rsole")
    from loopdyn.mechanism import kinematics as kin

    home = kin.task_pose(asm.mech, kin.Scratch.of(asm.mech), asm.q_home)
    t = np.linspace(0.0, 1.0, 51)
    s = np.sin(np.pi * t)
    pose = home + np.outer(s, [0.02, 0.015, -0.03, 0.03, -0.02, 0.04])
    traj = tmp_path / "sway.csv"
    np.savetxt(traj, np.column_stack([t, pose]), delimiter=",", comments="",
               header="t,x,y,z,roll,pitch,yaw", fmt="%.17g")
    return xml, traj


def test_contact_wrenches_are_the_whole_robots_newton_euler(stance) -> None:
    xml, traj = stance
    asm = loopdyn.load(xml, task="torso", contacts="lsole,rsole")
    mech = asm.mech
    assert mech.contacts == ("lsole", "rsole")
    use, s = read_coordinates(traj, mech)
    res = loopdyn.mechanism.inverse(asm, s.t, s.u, s.ud, s.udd)
    assert res.redundant  # twelve motors for the torso's six coordinates
    W = contact_wrenches(use, res, s.ud, s.udd)
    model = mech.model
    data = model.createData()
    mass = pin.computeTotalMass(model)
    g = model.gravity.linear
    from loopdyn.mechanism.dynamics import inverse_sample
    from loopdyn.mechanism.kinematics import Scratch

    sc = Scratch.of(mech)
    soles = [model.getFrameId(f"{n}@world") for n in mech.contacts]
    for i in range(0, 51, 5):
        ref = inverse_sample(use, sc, res.q[i], s.ud[i], s.udd[i], idle_rates=res.v[i])
        pin.computeCentroidalMomentumTimeVariation(model, data, res.q[i], res.v[i], ref.vdot)
        G = data.com[0].copy()
        pin.framesForwardKinematics(model, data, res.q[i])
        force = W[i, :, :3].sum(axis=0) + mass * g
        moment = sum(W[i, k, 3:] + np.cross(data.oMf[f].translation - G, W[i, k, :3])
                     for k, f in enumerate(soles))
        scale = mass * np.linalg.norm(g)
        assert np.abs(force - data.dhg.linear).max() < 1e-9 * scale
        assert np.abs(moment - data.dhg.angular).max() < 1e-9 * scale
        assert W[i, :, 2].min() > 0.2 * scale / 2  # both feet carry the weight


def test_the_contact_columns_are_written(stance, tmp_path: Path, capsys) -> None:
    xml, traj = stance
    out = tmp_path / "e.csv"
    assert main(["inverse", str(xml), str(traj), "-o", str(out), "--task", "torso",
                 "--contacts", "lsole,rsole", "--quiet"]) == 0
    header = out.read_text().split("\n", 1)[0].split(",")
    for foot in ("lsole", "rsole"):
        assert [c for c in header if c.startswith(f"{foot}.")] == [
            f"{foot}.{a}" for a in ("fx", "fy", "fz", "mx", "my", "mz")]
    rows = np.loadtxt(out, delimiter=",", skiprows=1)
    fz = rows[:, header.index("lsole.fz")] + rows[:, header.index("rsole.fz")]
    assert np.all(fz > 0)  # together the feet carry about the weight
    # without the contacts the torso floats: refused
    line = assert_refused(capsys, ["inverse", str(xml), str(traj), "-o", str(out) + "x",
                                   "--task", "torso"], Path(str(out) + "x"))
    assert "floats" in line


@pytest.mark.parametrize("text, words", [
    ("lsole:slide", "not one of"), ("lsole:hinge", "needs its axis"),
    ("lsole:point:x", "only a hinge"), ("lsole,lsole", "held twice"), (":weld", "expected"),
])
def test_bad_contacts_are_one_line(text: str, words: str) -> None:
    with pytest.raises(loopdyn.InputError, match=words):
        parse_contacts(text)


def test_a_hinge_contact_lets_the_foot_roll(stance) -> None:
    """Feet held on a hinge about the world x axis: each closure's axis is x in the
    world at home (written in the foot frame's axes); with the torso's pose given, each
    leg may still roll about its foot's hinge line, a motion its ankle and hip roll
    motors drive that the task leaves free: refused, naming it."""
    import dataclasses

    from loopdyn.mechanism.assembly import assemble_spec
    from loopdyn.mechanism.loading import mechanism_spec

    xml, _ = stance
    spec = dataclasses.replace(mechanism_spec(xml),
                               contacts=parse_contacts("lsole:hinge:x,rsole:hinge:1:0:0"))
    with pytest.raises(loopdyn.InputError, match="undetermined.*ankle_roll|undetermined.*"
                       "hip_roll"):
        assemble_spec(dataclasses.replace(spec, task=loopdyn.mechanism.Task("torso")))
    asm = loopdyn.load(xml, task="torso", contacts="lsole,rsole")  # welded: determined
    model = asm.mech.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, asm.q_home)
    from loopdyn.mechanism.contacts import add_contacts
    from loopdyn.mechanism.model import build

    full = build(dataclasses.replace(spec, contacts=()))
    added = add_contacts(spec, full, asm.q_home)
    for c in added.closures:
        R = data.oMf[model.getFrameId(c.frame_a)].rotation
        np.testing.assert_allclose(R @ np.array(c.axis), [1.0, 0.0, 0.0], atol=1e-12)


def test_reactions_are_the_kkt_multipliers(tmp_path: Path, capsys) -> None:
    """--reactions on the flight simulator as a mechanism: each leg's weld carries the
    wrench that the closures' KKT system, solved whole with the efforts written, puts
    there; and that system's accelerations are the motion's (the efforts carry it).
    On the Stewart engine the same loads come after its own columns, which do not
    change."""
    out = tmp_path / "r.csv"
    traj = Path(__file__).resolve().parents[1] / "urdf" / "flight-simulator" / "trajectory.csv"
    assert main(["inverse", "flight-simulator", str(traj), "-o", str(out), "--task",
                 "platform", "--reactions", "--quiet"]) == 0
    header = out.read_text().split("\n", 1)[0].split(",")
    rows = np.loadtxt(out, delimiter=",", skiprows=1)
    asm = loopdyn.load("flight-simulator", task="platform")
    mech = asm.mech
    use, s = read_coordinates(traj, mech)
    res = loopdyn.mechanism.inverse(asm, s.t, s.u, s.ud, s.udd)
    from loopdyn.mechanism.contacts import closure_names
    from loopdyn.mechanism.dynamics import inverse_sample
    from loopdyn.mechanism.kinematics import Scratch

    names = closure_names(mech)
    assert len(names) == 6 and all(f"{n}.mz" in header for n in names)
    sc = Scratch.of(mech)
    for i in (0, 150, 400):
        vdot, lam = kkt_forward(use, res.q[i], res.v[i], res.phi[i])
        ref = inverse_sample(use, sc, res.q[i], s.ud[i], s.udd[i], idle_rates=res.v[i])
        assert np.abs(vdot - ref.vdot).max() < 1e-8 * max(1.0, np.abs(ref.vdot).max())
        got = np.concatenate([rows[i, [header.index(f"{n}.{a}") for a in
                                        ("fx", "fy", "fz", "mx", "my", "mz")]]
                              for n in names])
        assert np.abs(got - lam).max() < 1e-8 * np.abs(lam).max()
    # the Stewart engine's run: its own columns unchanged, the same loads appended
    plain, stewart = tmp_path / "plain.csv", tmp_path / "stewart.csv"
    assert main(["inverse", "flight-simulator", str(traj), "-o", str(plain), "--quiet"]) == 0
    assert main(["inverse", "flight-simulator", str(traj), "-o", str(stewart),
                 "--reactions", "--quiet"]) == 0
    head_p = plain.read_text().split("\n", 1)[0].split(",")
    head_s = stewart.read_text().split("\n", 1)[0].split(",")
    assert head_s[:len(head_p)] == head_p and head_p[1] == "f1"
    a = np.loadtxt(plain, delimiter=",", skiprows=1)
    b = np.loadtxt(stewart, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(a, b[:, :len(head_p)])
    for n in names:
        for axis in ("fx", "fy", "fz", "mx", "my", "mz"):
            x, y = b[:, head_s.index(f"{n}.{axis}")], rows[:, header.index(f"{n}.{axis}")]
            assert np.abs(x - y).max() < 1e-9 * np.abs(rows[:, -36:]).max()


def _columns(path: Path, names: list[str]) -> np.ndarray:
    header = path.read_text().split("\n", 1)[0].split(",")
    rows = np.loadtxt(path, delimiter=",", skiprows=1)
    return rows[:, [header.index(n) for n in names]]


def test_friction_keeps_every_contact_inside_its_cone(stance, tmp_path: Path,
                                                      capsys) -> None:
    """--friction 0.045 on the sway, whose least-norm efforts ask the left foot for a
    tangential force of 0.036 of its normal one along an axis: every contact then
    stays inside the inscribed pyramid (per axis at most μ/√2 of f_z, no pull), the
    efforts are the least-norm ones where those already were and never smaller, and
    the wrenches still balance the whole robot's momentum rate; a friction no efforts
    can meet is refused naming the time; --friction without contacts is refused."""
    xml, _ = stance
    asm = loopdyn.load(xml, task="torso", contacts="lsole,rsole")
    from loopdyn.mechanism import kinematics as kin

    home = kin.task_pose(asm.mech, kin.Scratch.of(asm.mech), asm.q_home)
    t = np.linspace(0.0, 2.0, 201)  # a sway of a full period
    pose = home + np.outer(np.sin(np.pi * t), [0.02, 0.015, -0.03, 0.03, -0.02, 0.04])
    traj = tmp_path / "sway2.csv"
    np.savetxt(traj, np.column_stack([t, pose]), delimiter=",", comments="",
               header="t,x,y,z,roll,pitch,yaw", fmt="%.17g")
    mu = 0.045
    plain, held = tmp_path / "plain.csv", tmp_path / "held.csv"
    common = [str(xml), str(traj), "--task", "torso", "--contacts", "lsole,rsole",
              "--quiet"]
    assert main(["inverse", *common, "-o", str(plain)]) == 0
    assert main(["inverse", *common, "-o", str(held), "--friction", str(mu)]) == 0
    motors = [f"{s}{j}" for s in "lr" for j in JOINTS]
    phi0, phi = _columns(plain, motors), _columns(held, motors)
    axes = ("fx", "fy", "fz", "mx", "my", "mz")
    for foot in ("lsole", "rsole"):
        f0 = _columns(plain, [f"{foot}.{a}" for a in axes])
        f = _columns(held, [f"{foot}.{a}" for a in axes])
        assert f[:, 2].min() > 0
        assert (np.abs(f[:, :2]).max(axis=1) / f[:, 2]).max() <= mu / np.sqrt(2) * (1 + 1e-6)
        if foot == "lsole":
            assert (np.abs(f0[:, :2]).max(axis=1) / f0[:, 2]).max() > mu / np.sqrt(2)
    n0, n1 = np.linalg.norm(phi0, axis=1), np.linalg.norm(phi, axis=1)
    assert np.all(n1 >= n0 * (1 - 1e-9)) and np.any(n1 > n0 * (1 + 1e-6))
    # the balance of the whole robot with the friction efforts' wrenches
    mech = asm.mech
    use, s = read_coordinates(traj, mech)
    res = loopdyn.mechanism.inverse(asm, s.t, s.u, s.ud, s.udd)
    from loopdyn.mechanism.dynamics import inverse_sample
    from loopdyn.mechanism.kinematics import Scratch

    model, data = mech.model, mech.model.createData()
    W = np.stack([_columns(held, [f"{foot}.{a}" for a in axes])
                  for foot in ("lsole", "rsole")], axis=1)
    mass, g = pin.computeTotalMass(model), model.gravity.linear
    sc = Scratch.of(mech)
    for i in (0, 50, 100, 150):
        ref = inverse_sample(use, sc, res.q[i], s.ud[i], s.udd[i], idle_rates=res.v[i])
        pin.computeCentroidalMomentumTimeVariation(model, data, res.q[i], res.v[i], ref.vdot)
        G = data.com[0].copy()
        pin.framesForwardKinematics(model, data, res.q[i])
        force = W[i, :, :3].sum(axis=0) + mass * g
        moment = sum(W[i, k, 3:] + np.cross(
            data.oMf[model.getFrameId(f"{n}@world")].translation - G, W[i, k, :3])
            for k, n in enumerate(("lsole", "rsole")))
        assert np.abs(force - data.dhg.linear).max() < 1e-6 * mass * 9.81
        assert np.abs(moment - data.dhg.angular).max() < 1e-6 * mass * 9.81
    line = assert_refused(capsys, ["inverse", *common, "-o", str(tmp_path / "x.csv"),
                                   "--friction", "0.001"], tmp_path / "x.csv")
    assert "friction 0.001" in line and "t=" in line
    fs = Path(__file__).resolve().parents[1] / "urdf" / "flight-simulator" / "trajectory.csv"
    for model in (["flight-simulator"], ["flight-simulator", "--task", "platform"]):
        line = assert_refused(capsys, ["inverse", *model, str(fs), "-o",
                                       str(tmp_path / "y.csv"), "--friction", "0.5"],
                              tmp_path / "y.csv")
        assert "--contacts" in line


def test_a_motion_the_contacts_do_not_allow_is_named(stance, tmp_path: Path,
                                                     capsys) -> None:
    """The torso raised 0.4 m on welded feet: past the legs' reach. The one line names
    the sample, says out of reach, and names the closure the
    nearest configuration leaves open."""
    xml, _ = stance
    asm = loopdyn.load(xml, task="torso", contacts="lsole,rsole")
    from loopdyn.mechanism import kinematics as kin

    home = kin.task_pose(asm.mech, kin.Scratch.of(asm.mech), asm.q_home)
    t = np.linspace(0.0, 1.0, 51)
    traj = tmp_path / "rise.csv"
    np.savetxt(traj, np.column_stack([t, home + np.outer(t, [0, 0, 0.4, 0, 0, 0])]),
               delimiter=",", comments="", header="t,x,y,z,roll,pitch,yaw", fmt="%.17g")
    out = tmp_path / "e.csv"
    line = assert_refused(capsys, ["inverse", str(xml), str(traj), "-o", str(out),
                                   "--task", "torso", "--contacts", "lsole,rsole"], out)
    assert "sample " in line and "out of reach" in line
    assert "closure" in line and "sole@world" in line and "open by" in line


def test_contact_wrenches_are_pinocchios_constraint_dynamics(stance) -> None:
    """Pinocchio's own closed-loop forward dynamics (constraintDynamics, each contact a
    6D constraint between the sole and its world frame), fed the efforts loopdyn found:
    its multipliers, turned from the sole's axes to the world's, are the contact
    wrenches loopdyn writes, and its accelerations are the motion's."""
    xml, traj = stance
    asm = loopdyn.load(xml, task="torso", contacts="lsole,rsole")
    mech = asm.mech
    model = mech.model
    use, s = read_coordinates(traj, mech)
    res = loopdyn.mechanism.inverse(asm, s.t, s.u, s.ud, s.udd)
    W = contact_wrenches(use, res, s.ud, s.udd)
    from loopdyn.mechanism.dynamics import inverse_sample
    from loopdyn.mechanism.kinematics import Scratch

    soles = []
    for name in mech.contacts:
        f = model.frames[model.getFrameId(name)]
        g = model.frames[model.getFrameId(f"{name}@world")]
        soles.append((pin.ContactType.CONTACT_6D, f.parentJoint, f.placement, 0, g.placement))
    cms, cds, data = constraint_dynamics(model, soles)
    prox = pin.ProximalSettings(1e-14, 1e-12, 50)
    sc = Scratch.of(mech)
    for i in (5, 25, 45):
        q, v = res.q[i], res.v[i]
        a = pin.constraintDynamics(model, data, q, v, mech.S @ res.phi[i] - mech.damping * v,
                                   cms, cds, prox)
        lam = np.array(data.lambda_c)
        ref = inverse_sample(use, sc, q, s.ud[i], s.udd[i], idle_rates=v)
        assert np.abs(a - ref.vdot).max() < 1e-7 * max(1.0, np.abs(ref.vdot).max())
        pin.framesForwardKinematics(model, data, q)
        for k, name in enumerate(mech.contacts):
            R = data.oMf[model.getFrameId(name)].rotation
            got = np.concatenate([R @ lam[6 * k:6 * k + 3], R @ lam[6 * k + 3:6 * k + 6]])
            assert np.abs(got - W[i, k]).max() < 1e-8 * np.abs(W[i, k]).max()
