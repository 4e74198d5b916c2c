"""The Menagerie Cassie as docs/LEGGED.md works it (issue 22, item 6), checked
against independent computations: standing on its feet rolling on their edges
(``--contacts left-foot:hinge:x,right-foot:hinge:x``, springs locked), the pelvis
lowered and raised with a sideways sway at 100 Hz, with and without ``--friction``;
the welded squat refused naming what cannot move."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers import assert_refused, constraint_dynamics, kkt_forward

import loopdyn
from loopdyn.cli import main
from loopdyn.mechanism import kinematics as kin
from loopdyn.mechanism.contacts import closure_names
from loopdyn.mechanism.dynamics import inverse_sample
from loopdyn.mechanism.trajectory import read_coordinates

CASSIE = Path(__file__).resolve().parent / "data" / "menagerie-cassie" / "cassie.xml"
SPRINGS = "left-shin,right-shin,left-heel-spring,right-heel-spring"
HINGES = "left-foot:hinge:x,right-foot:hinge:x"
AXES = ("fx", "fy", "fz", "mx", "my", "mz")


def stance_motion(path: Path, asm, duration: float = 1.0, rate: float = 100.0) -> Path:
    """The pelvis lowered 5 cm and raised again over ``duration``, swaying ±1 cm
    sideways, from its home pose."""
    home = kin.task_pose(asm.mech, kin.Scratch.of(asm.mech), asm.q_home)
    t = np.arange(0.0, duration + 1e-12, 1.0 / rate)
    d = np.zeros((len(t), 6))
    d[:, 2] = -0.05 * np.sin(np.pi * t / duration) ** 2
    d[:, 1] = 0.01 * np.sin(2 * np.pi * t / duration)
    np.savetxt(path, np.column_stack([t, home + d]), delimiter=",", comments="",
               header="t,x,y,z,roll,pitch,yaw", fmt="%.17g")
    return path


@pytest.fixture(scope="module")
def standing(tmp_path_factory):
    """The stance's runs: (asm, trajectory, least-norm CSV, friction 0.8 CSV)."""
    tmp = tmp_path_factory.mktemp("cassie")
    asm = loopdyn.load(CASSIE, task="cassie-pelvis", contacts=HINGES, lock=SPRINGS.split(","))
    traj = stance_motion(tmp / "stand.csv", asm)
    common = [str(CASSIE), str(traj), "--task", "cassie-pelvis", "--contacts", HINGES,
              "--lock", SPRINGS, "--quiet"]
    plain, rubbed = tmp / "plain.csv", tmp / "friction.csv"
    assert main(["inverse", *common, "-o", str(plain)]) == 0
    assert main(["inverse", *common, "-o", str(rubbed), "--friction", "0.8"]) == 0
    return asm, traj, plain, rubbed


def _read(path: Path) -> tuple[list[str], np.ndarray]:
    return (path.read_text().split("\n", 1)[0].split(","),
            np.loadtxt(path, delimiter=",", skiprows=1))


def test_standing_efforts_carry_the_motion(standing) -> None:
    """Both runs' efforts, fed to the closures' KKT forward dynamics, give the motion's
    accelerations (M Δv̇ within 1e-7 of the largest generalized force); the least-norm run's are the least-norm
    solution of the balance computed independently (the tree's RNEA τ projected off
    the closures' forces, min |φ| by the pseudo-inverse) to 1e-8; friction costs
    effort: its efforts' norm is at least the least-norm one's at every sample."""
    asm, traj, plain, rubbed = standing
    mech = asm.mech
    use, samples = read_coordinates(traj, mech)
    head, rows = _read(plain)
    _, rows_f = _read(rubbed)
    n_a = len(mech.actuated)
    sc = kin.Scratch.of(mech)
    nq, nv = mech.model.nq, mech.model.nv
    iq = [head.index(f"{n}.q") for n in mech.actuated]
    assert np.abs(rows[:, iq]).max() > 0.1
    ref = loopdyn.mechanism.inverse(asm, samples.t, samples.u, samples.ud, samples.udd)
    for i in (0, 30, 50, 77, 100):
        q, v = ref.q[i], ref.v[i]
        motion = inverse_sample(use, sc, q, samples.ud[i], samples.udd[i], idle_rates=v)
        M = pin.crba(use.model, sc.data, q)
        M = np.triu(M) + np.triu(M, 1).T + np.diag(use.armature)
        scale = np.abs(motion.tau).max()
        for phi in (rows[i, 1:1 + n_a], rows_f[i, 1:1 + n_a]):
            # (as forces: a rod's spin, 3.75e-6 kg m², accelerates on next to nothing)
            gap = M @ (kkt_forward(use, q, v, phi)[0] - motion.vdot)
            assert np.abs(gap).max() < 1e-7 * scale, np.abs(gap).max() / scale
        K = kin.constraint_jacobian(use, sc, q)
        P = np.eye(nv) - K.T @ np.linalg.pinv(K.T, rcond=1e-10)
        tau = (pin.rnea(use.model, sc.data, q, motion.v, motion.vdot)
               + use.armature * motion.vdot + use.damping * motion.v)
        least = np.linalg.pinv(P @ use.S, rcond=1e-10) @ (P @ tau)
        assert np.abs(rows[i, 1:1 + n_a] - least).max() < 1e-8 * np.abs(least).max()
        assert np.linalg.norm(rows_f[i, 1:1 + n_a]) >= np.linalg.norm(least) * (1 - 1e-9)
    assert len(ref.q) == len(rows) and ref.q.shape[1] == nq


def test_with_friction_every_foot_stays_in_its_cone(standing) -> None:
    """--friction 0.8: every foot pushes (f_z > 0) and |f_xy| ≤ 0.8 f_z at every sample
    (the pyramid inscribed in the cone); the two feet together carry the robot's
    weight and its motion as the least-norm run's do (the sum of the contact forces
    is the same: the whole robot's momentum fixes it), to 1e-6 of the weight."""
    asm, _, plain, rubbed = standing
    names = closure_names(asm.mech)[-2:]
    assert names == ["left-foot", "right-foot"]
    head, rows = _read(plain)
    _, rows_f = _read(rubbed)

    def forces(r):
        return np.stack([r[:, [head.index(f"{n}.{a}") for a in AXES[:3]]] for n in names])

    f, f_plain = forces(rows_f), forces(rows)
    assert f[..., 2].min() > 0
    assert (np.hypot(f[..., 0], f[..., 1]) <= 0.8 * f[..., 2] * (1 + 1e-9)).all()
    weight = pin.computeTotalMass(asm.mech.model) * 9.81
    assert np.abs(f.sum(axis=0) - f_plain.sum(axis=0)).max() < 1e-6 * weight
    assert abs(f_plain[..., 2].sum(axis=0).mean() - weight) < 0.05 * weight


def test_the_welded_squat_is_refused_naming_what_cannot_move(tmp_path: Path,
                                                              capsys) -> None:
    """Both feet welded (springs locked): each five-joint leg keeps its hip in a plane
    fixed in the foot, so the pelvis has four degrees of freedom and can neither move
    down nor sideways. A squat from rest (a quintic smoothstep: no rate, no
    acceleration at the start) is refused at its second sample: out of reach, the
    residual, the closure the nearest configuration leaves open and the direction, z;
    the lowering with a sideways sway is refused at its first sample already, its
    rates asking for y. The six pelvis coordinates are redundant there (four
    freedoms), and a sway forward runs: its efforts are those of the task masked to
    what the stance allows (x and the three rotations) to 1e-9; its least-norm
    efforts squeeze the feet together sideways (|f_y| some 33 kN, |f_xy| / f_z about
    200: warned), and --friction 0.8 finds efforts that keep both feet in their
    cones."""
    asm = loopdyn.load(CASSIE, task="cassie-pelvis", contacts="left-foot,right-foot",
                       lock=SPRINGS.split(","))
    home = kin.task_pose(asm.mech, kin.Scratch.of(asm.mech), asm.q_home)
    t = np.arange(0.0, 1.0 + 1e-12, 0.02)
    x = t / t[-1]
    z = -0.05 * (10 * x**3 - 15 * x**4 + 6 * x**5)
    zd = -0.05 * (30 * x**2 - 60 * x**3 + 30 * x**4) / t[-1]
    zdd = -0.05 * (60 * x - 180 * x**2 + 120 * x**3) / t[-1] ** 2
    rows = np.zeros((len(t), 19))
    rows[:, 0], rows[:, 1:7], rows[:, 3] = t, home, home[2] + z
    rows[:, 12], rows[:, 18] = zd, zdd
    squat = tmp_path / "squat.csv"
    np.savetxt(squat, rows, delimiter=",", comments="", fmt="%.17g",
               header="t,x,y,z,roll,pitch,yaw,wx,wy,wz,vx,vy,vz,dwx,dwy,dwz,ax,ay,az")
    out = tmp_path / "e.csv"
    common = ["--task", "cassie-pelvis", "--contacts", "left-foot,right-foot", "--lock",
              SPRINGS]
    line = assert_refused(capsys, ["inverse", str(CASSIE), str(squat), "-o", str(out),
                                   *common], out)
    assert "sample 2 " in line and "out of reach (residual" in line, line
    assert "closure" in line and "open by" in line, line
    assert "the task cannot move along +1.00 z)" in line, line
    traj = stance_motion(tmp_path / "lower.csv", asm, rate=50.0)
    line = assert_refused(capsys, ["inverse", str(CASSIE), str(traj), "-o", str(out),
                                   *common], out)
    assert "sample 1 " in line and "rates are not those of a motion" in line, line
    assert line.endswith("the task cannot move along +1.00 y"), line
    # a sway forward: the six coordinates, and the four the stance allows
    t = np.linspace(0.0, 1.0, 51)
    x = home + np.outer(0.02 * np.sin(np.pi * t), [1, 0, 0, 0, 0, 0])
    six, four = tmp_path / "forward6.csv", tmp_path / "forward.csv"
    np.savetxt(six, np.column_stack([t, x]), delimiter=",", comments="",
               header="t,x,y,z,roll,pitch,yaw", fmt="%.17g")
    np.savetxt(four, np.column_stack([t, x[:, [0, 3, 4, 5]]]), delimiter=",", comments="",
               header="t,x,roll,pitch,yaw", fmt="%.17g")
    masked = ["--task", "cassie-pelvis:xrpy", "--contacts", "left-foot,right-foot",
              "--lock", SPRINGS]
    out6 = tmp_path / "e6.csv"
    assert main(["inverse", str(CASSIE), str(six), "-o", str(out6), *common,
                 "--quiet"]) == 0
    capsys.readouterr()
    assert main(["inverse", str(CASSIE), str(four), "-o", str(out), *masked]) == 0
    assert "need it to slide" in capsys.readouterr().err
    n_a = len(asm.mech.actuated)
    a, b = _read(out6)[1][:, 1:1 + n_a], _read(out)[1][:, 1:1 + n_a]
    assert np.abs(a - b).max() < 1e-9 * np.abs(b).max()
    rubbed = tmp_path / "f.csv"
    assert main(["inverse", str(CASSIE), str(four), "-o", str(rubbed), *masked,
                 "--friction", "0.8", "--quiet"]) == 0

    def worst(path: Path) -> float:
        head, rows = _read(path)
        return max(float((np.hypot(rows[:, head.index(f"{f}.fx")],
                                   rows[:, head.index(f"{f}.fy")])
                          / rows[:, head.index(f"{f}.fz")]).max())
                   for f in ("left-foot", "right-foot"))

    assert worst(out) > 100 and worst(rubbed) <= 0.8 * (1 + 1e-9)


def test_the_stance_driven_by_its_motors(standing, tmp_path: Path) -> None:
    """The same stance given as its ten motors' motion (the pelvis run's joint values,
    six freedoms: redundant coordinates; their rates and accelerations from the splines
    through the samples) gives the pelvis run's efforts to 1e-4 of the largest (the
    splines' error; measured 5e-5); a motion of the motors the stance does not allow
    (one knee alone moved) is refused at its first sample, naming what cannot move."""
    asm, _, plain, _ = standing
    head, rows = _read(plain)
    act = list(asm.mech.actuated)
    q = rows[:, [head.index(f"{a}.q") for a in act]]
    motors = tmp_path / "motors.csv"
    np.savetxt(motors, np.column_stack([rows[:, 0], q]), delimiter=",", comments="",
               header="t," + ",".join(act), fmt="%.17g")
    out = tmp_path / "e.csv"
    common = ["--contacts", HINGES, "--lock", SPRINGS, "--quiet"]
    assert main(["inverse", str(CASSIE), str(motors), "-o", str(out), *common]) == 0
    got = _read(out)[1][:, 1:1 + len(act)]
    want = rows[:, 1:1 + len(act)]
    assert np.abs(got - want).max() < 1e-4 * np.abs(want).max()
    q[:, act.index("left-knee")] += 0.1 * np.sin(np.pi * rows[:, 0])
    np.savetxt(motors, np.column_stack([rows[:, 0], q]), delimiter=",", comments="",
               header="t," + ",".join(act), fmt="%.17g")
    code = main(["inverse", str(CASSIE), str(motors), "-o", str(out), *common])
    assert code == 2


def _constraint_dynamics_agree(mech, t, res, u0) -> None:
    """Pinocchio's closed-loop forward dynamics (constraintDynamics: each of Cassie's
    connects a 3D constraint between its two bodies, the armature in the model), fed
    the efforts less the damping and spring forces, gives the motion's accelerations
    (as forces, M Δv̇, to 1e-7 of the largest generalized force: a rod's spin, 3.75e-6
    kg m², accelerates on next to nothing) at three samples."""
    model = mech.model.copy()
    model.armature = np.asarray(mech.armature, dtype=float)
    points = []
    for c in mech.closures:
        assert c.kind == "point"
        fa, fb = (model.frames[model.getFrameId(n)] for n in (c.frame_a, c.frame_b))
        points.append((pin.ContactType.CONTACT_3D, fa.parentJoint, fa.placement,
                       fb.parentJoint, fb.placement))
    cms, cds, data = constraint_dynamics(model, points)
    prox = pin.ProximalSettings(1e-14, 1e-10, 100)
    sc = kin.Scratch.of(mech)
    w = np.pi  # the swing: u0 + 0.1 sin(π t) on every motor
    for i in (3, 10, 17):
        q, v = res.q[i], res.v[i]
        ud = 0.1 * w * np.cos(w * t[i]) * np.ones(len(u0))
        udd = -0.1 * w * w * np.sin(w * t[i]) * np.ones(len(u0))
        motion = inverse_sample(mech, sc, q, ud, udd, idle_rates=v)
        tau = mech.S @ res.phi[i] - mech.damping * v - mech.spring_force(q)
        a = pin.constraintDynamics(model, data, q, v, tau, cms, cds, prox)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        gap = M @ (a - motion.vdot)
        assert np.abs(gap).max() < 1e-7 * np.abs(motion.tau).max(), np.abs(gap).max()


def test_hanging_with_its_springs_at_100_hz(tmp_path: Path) -> None:
    """Hanging (--fix-base), the four springs modelled (passive spring joints, stiff
    idle modes integrated between the samples), the motors swung at 100 Hz: it runs;
    the efforts at 100 Hz are those at 400 Hz at the shared times to 1e-6 of the
    largest; the energy balance closes to the trapezoid rule's error (the springs'
    oscillation is fast for 100 Hz: 6e-3 of the terms there), second order (16 times
    smaller at 400 Hz), and without the springs' energy it would not (at 400 Hz the
    spring term is over ten times the residual). Pinocchio's constraintDynamics agrees
    (:func:`_constraint_dynamics_agree`)."""
    from loopdyn.mechanism.energy import energy_balance
    from loopdyn.mechanism.fast import inverse_trajectory_fast
    from loopdyn.mechanism.kinematics import joint_values

    asm = loopdyn.load(CASSIE, base="fixed")
    mech = asm.mech
    assert len(mech.springs[0]) == 4
    u0 = joint_values(mech, asm.q_home)
    runs = []
    for rate in (100.0, 400.0):
        t = np.arange(0.0, 0.2 + 1e-12, 1.0 / rate)
        s, c = np.sin(np.pi * t)[:, None], np.cos(np.pi * t)[:, None]
        ones = np.ones((1, len(u0)))
        res = inverse_trajectory_fast(mech, t, u0[None] + 0.1 * s, 0.1 * np.pi * c * ones,
                                      -0.1 * np.pi**2 * s * ones, q_start=asm.q_home)
        runs.append((t, res, energy_balance(mech, t, res.q, res.v, res.phi)))
    (t100, coarse, b100), (_, fine, b400) = runs
    scale = np.abs(fine.phi).max()
    _constraint_dynamics_agree(mech, t100, coarse, u0)
    assert np.abs(coarse.phi - fine.phi[::4]).max() < 1e-6 * scale
    assert b100["relative"] < 1e-2 and b400["relative"] < 1e-3, (b100, b400)
    assert abs(b400["springs"]) > 10 * abs(b400["residual"]), b400
    assert abs(b100["residual"]) > 10 * abs(b400["residual"]), (b100, b400)


def test_the_hanging_export_driven_in_mujoco_follows_the_motion(tmp_path: Path) -> None:
    """The hanging Cassie, springs modelled, exported as MJCF (`loopdyn export`'s
    writer: the base welded, the springs' stiffness about their zeros, the rods'
    connects): MuJoCo, its motors' controls the efforts loopdyn computed at 500 Hz
    (a cubic spline between the samples), follows the motors' motion over 0.3 s to
    2e-6 rad (measured 7.7e-7; 4.8e-5 from 200 Hz samples: the spline's error), the
    spring joints', which MuJoCo integrates itself, to 1e-6 (3.1e-7), and 1 % more
    effort shows (4.9e-3 rad)."""
    import mujoco
    from test_mjcf_export import _replay

    from loopdyn.mechanism.fast import inverse_trajectory_fast
    from loopdyn.mechanism.mjcf_out import mjcf_model, write_mjcf

    asm = loopdyn.load(CASSIE, base="fixed")
    mech = asm.mech
    export = mjcf_model(mech, asm.q_home)
    out = tmp_path / "out"
    out.mkdir()
    path = write_mjcf(mech, asm.q_home, out)
    m = mujoco.MjModel.from_xml_path(str(path))
    t = np.linspace(0.0, 0.3, 151)
    u0 = kin.joint_values(mech, asm.q_home)
    w = 2 * np.pi
    amp = 0.05 * np.linspace(1.0, -1.0, len(u0))
    u = u0 + np.outer(1 - np.cos(w * t), amp)
    res = inverse_trajectory_fast(mech, t, u, np.outer(w * np.sin(w * t), amp),
                                  np.outer(w * w * np.cos(w * t), amp), q_start=asm.q_home)
    model = mech.model
    springs = [model.names[j] for j in range(1, model.njoints)
               if model.idx_vs[j] in set(mech.springs[0].tolist())]
    adr = [m.jnt_qposadr[m.joint(n).id] for n in (*mech.actuated, *springs)]
    truth = np.array([[q[model.idx_qs[model.getJointId(n)]] for n in (*mech.actuated,
                                                                      *springs)]
                      for q in res.q])
    exact, closure = _replay(m, export, t, res.phi, res.q[0], res.v[0], adr)
    off, _ = _replay(m, export, t, res.phi, res.q[0], res.v[0], adr, scale=1.01)
    n_a = len(mech.actuated)
    err = np.abs(exact - truth).max(axis=0)
    assert np.abs(truth[:, n_a:]).max() > 1e-3  # the springs deflect
    assert err[:n_a].max() < 2e-6 and err[n_a:].max() < 1e-6, err
    assert np.abs(off - truth)[:, :n_a].max() > 1e-3
    assert closure < 1e-6


def test_simulate_takes_the_standing_efforts_back(standing, tmp_path: Path) -> None:
    """`loopdyn simulate` with the same contacts, from the least-norm efforts (ten
    motors for six freedoms: the start state from the redundant joints' values): the
    motors follow the motion to 3e-5 rad over the first 0.2 s (measured 1.6e-5). A robot
    balanced on two hinges is unstable (it topples about them with a time constant of
    a few tenths of a second), so the open-loop replay's error grows from there: 1e-3
    rad after 1 s."""
    asm, _, plain, _ = standing
    out = tmp_path / "motion.csv"
    assert main(["simulate", str(CASSIE), str(plain), "-o", str(out), "--contacts", HINGES,
                 "--lock", SPRINGS, "--quiet"]) == 0
    head, rows = _read(plain)
    head_s, sim = _read(out)
    act = list(asm.mech.actuated)
    want = rows[:, [head.index(f"{a}.q") for a in act]]
    got = sim[:, [head_s.index(a) for a in act]]
    np.testing.assert_allclose(sim[:, 0], rows[:, 0], atol=1e-12)
    assert np.abs(got - want)[:21].max() < 3e-5
    assert np.abs(got - want).max() < 5e-3


def test_a_start_off_the_springs_equilibrium_is_noted(tmp_path: Path, capsys) -> None:
    """Hanging with its springs, Cassie's home is not the springs' equilibrium under
    gravity: `inverse` notes that the idle modes swing from the start, naming a joint
    and its acceleration; springs locked (the rods' spins alone, balanced at rest) or
    held, no note."""
    asm = loopdyn.load(CASSIE, base="fixed")
    u0 = kin.joint_values(asm.mech, asm.q_home)
    t = np.arange(0.0, 0.05 + 1e-12, 0.01)
    traj = tmp_path / "still.csv"
    np.savetxt(traj, np.column_stack([t, np.tile(u0, (len(t), 1))]), delimiter=",",
               comments="", fmt="%.12g", header="t," + ",".join(asm.mech.actuated))
    out = tmp_path / "e.csv"
    capsys.readouterr()
    assert main(["inverse", str(CASSIE), str(traj), "-o", str(out), "--fix-base"]) == 0
    err = capsys.readouterr().err
    assert "not their equilibrium" in err and "rad/s²" in err, err
    for extra in (["--lock", SPRINGS], ["--idle", "held"]):
        assert main(["inverse", str(CASSIE), str(traj), "-o", str(out), "--fix-base",
                     *extra]) == 0
        assert "equilibrium" not in capsys.readouterr().err


def test_contacts_that_leave_nothing_to_move_are_named(tmp_path: Path, capsys) -> None:
    """A Stewart robot whose platform is welded to the world by --contacts: no degree
    of freedom is left, and the one line says so (exit 2, no output)."""
    traj = Path(__file__).resolve().parents[1] / "urdf" / "flight-simulator" / "trajectory.csv"
    out = tmp_path / "e.csv"
    line = assert_refused(capsys, ["inverse", "flight-simulator", str(traj), "-o", str(out),
                                   "--contacts", "platform"], out)
    assert "no degree of freedom" in line and "sample 1" in line, line
