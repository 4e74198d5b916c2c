"""The MJCF export (``loopdyn.mechanism.mjcf_out``), checked by loopdyn and by MuJoCo.

1. Round trip: export, load back with loopdyn's MJCF loader, the same efforts along a
   trajectory to 1e-9 (a four-bar, a Delta, the flight simulator, a URDF leg whose
   spherical joints are three revolutes on massless links, and the flight simulator
   with massless wrists).
2. The exotic joints (free-flyer, universal, spherical ZYX, composite, continuous,
   translation, a ball after a massless revolute, a point mass, a hinge closure):
   MuJoCo's own kinematics at the mapped state give Pinocchio's body poses and
   velocities, and its mass matrix Pinocchio's (armature included).
3. The MuJoCo check: loopdyn's efforts along a smooth trajectory, as MuJoCo's motor
   controls from the home keyframe with the trajectory's initial rates, reproduce the
   trajectory over 0.5 s; the same efforts 1 % larger do not.
4. Bad input: a joint MJCF cannot hold, a massless body that cannot be merged or left
   out, a free-flyer not under the world; the command line.
"""

from __future__ import annotations

from pathlib import Path

import mujoco  # a dependency: the test fails, not skips, without it
import numpy as np
import pinocchio as pin
import pytest
from helpers import assert_refused
from scipy.interpolate import CubicSpline
from test_mechanism_examples import delta_xml
from test_mjcf import fourbar_xml

from loopdyn.cli import main
from loopdyn.errors import ModelError
from loopdyn.mechanism import kinematics as kin
from loopdyn.mechanism.dynamics import inverse_trajectory
from loopdyn.mechanism.loading import load_mechanism, mechanism_spec
from loopdyn.mechanism.mjcf import load_mjcf
from loopdyn.mechanism.mjcf_out import (
    HOME_KEY,
    check_in_mujoco,
    mjcf_model,
    mjcf_text,
    write_mjcf,
)
from loopdyn.mechanism.model import Closure, MechanismSpec, Task, build
from loopdyn.spatial import euler_rate_matrix, euler_rate_matrix_dot

REPO = Path(__file__).resolve().parent.parent
URDFS = REPO / "tests" / "data" / "example-parallel-robots"
W = 2 * np.pi * 1.3  # [rad/s] the trajectories' frequency
TRACK_TOL = 1e-6  # [m or rad] MuJoCo against loopdyn over 0.5 s, the efforts exact
AMPLITUDE = {  # [m, rad] of the trajectories about home, per independent coordinate
    "four-bar": [0.3],
    "delta": [0.02, -0.015, 0.03],
    "flight-simulator": [0.02, -0.015, 0.03, 0.03, -0.02, 0.05],
    "seed-sru": [0.01, -0.01, 0.01, 0.02, -0.01, 0.02],
    "massless-wrists": [0.02, -0.015, 0.03, 0.03, -0.02, 0.05],
    "talos-like": [0.02, -0.03, 0.04, 0.05, 0.03, -0.02],
}


def _massless_wrists() -> MechanismSpec:
    """The flight simulator with its legs' first two wrist links made massless: each
    leg ends in three massless revolutes about one point (merged, then left out with
    their weld, which becomes a point closure)."""
    spec = mechanism_spec("flight-simulator")
    model = spec.model
    for j in range(1, model.njoints):
        if model.names[j].endswith(("_s1", "_s2")):
            model.inertias[j] = pin.Inertia.Zero()
    spec.name = "massless-wrists"
    return spec


def _source(name: str, folder: Path):
    """(MODEL for load_mechanism, task)."""
    if name == "four-bar":
        path = folder / "fourbar.xml"
        path.write_text(fourbar_xml())
        return path, None
    if name == "delta":
        path = folder / "delta.xml"
        path.write_text(delta_xml())
        return path, Task("tcp", "xyz")
    if name == "talos-like":
        return URDFS / "talos_like" / "robot.urdf", None
    if name == "massless-wrists":
        return _massless_wrists(), None
    return name, None


@pytest.fixture(scope="module")
def cases(tmp_path_factory):
    """name -> (assembled source, the export, the written file); built on demand."""
    built: dict = {}

    def get(name: str):
        if name not in built:
            folder = tmp_path_factory.mktemp(name)
            model, task = _source(name, folder)
            asm = load_mechanism(model, task=task)
            export = mjcf_model(asm.mech, asm.q_home)
            out = folder / "out"
            out.mkdir()
            built[name] = (asm, export, write_mjcf(asm.mech, asm.q_home, out))
        return built[name]

    return get


def _motion(mech, q_home, amp, t):
    """u(t) = u0 + a sin(Wt) + a'(1 - cos Wt)/2 (a' the amplitudes reversed): from home
    with rates W a; a 6-dof task's orientation rates as ω and ω̇ in world axes (what
    loopdyn takes) of that roll-pitch-yaw path."""
    u0 = kin.coordinates(mech, kin.Scratch.of(mech), q_home)
    a = np.asarray(amp, dtype=float)
    b = a[::-1] / 2
    s, c = np.sin(W * t), np.cos(W * t)
    u = u0 + np.outer(s, a) + np.outer(1 - c, b)
    ud = W * (np.outer(c, a) + np.outer(s, b))
    udd = W * W * (np.outer(-s, a) + np.outer(c, b))
    if mech.task is not None and len(mech.task_rows) == 6:
        for i in range(len(t)):
            E = euler_rate_matrix(u[i, 3:])
            Ed = euler_rate_matrix_dot(u[i, 3:], ud[i, 3:])
            udd[i, 3:] = E @ udd[i, 3:] + Ed @ ud[i, 3:]
            ud[i, 3:] = E @ ud[i, 3:]
    return u, ud, udd


# --- 1. round trip through loopdyn's own MJCF loader --------------------------------------
@pytest.mark.parametrize("name", ["four-bar", "delta", "flight-simulator", "talos-like",
                                  "massless-wrists"])
def test_round_trip_gives_the_same_efforts(cases, name: str) -> None:
    asm, export, path = cases(name)
    mech = asm.mech
    spec = load_mjcf(path)
    if mech.task is not None:
        spec.task = mech.task  # the task frame is a site (or the body) of the same name
    back = load_mechanism(spec)
    assert back.mech.actuated == mech.actuated  # the motors, named as loopdyn's columns
    np.testing.assert_array_equal(back.mech.gear, mech.gear)
    np.testing.assert_allclose(kin.joint_values(back.mech, back.q_home),
                               kin.joint_values(mech, asm.q_home), atol=1e-12)
    assert np.abs(back.correction).max() < 1e-9  # the keyframe is the assembled home
    np.testing.assert_allclose(back.mech.model.gravity.linear, mech.model.gravity.linear)
    t = np.linspace(0.0, 0.5, 26)
    u, ud, udd = _motion(mech, asm.q_home, AMPLITUDE[name], t)
    a = inverse_trajectory(mech, t, u, ud, udd, q_start=asm.q_home)
    b = inverse_trajectory(back.mech, t, u, ud, udd, q_start=back.q_home)
    scale = np.abs(a.phi).max()
    assert scale > 1e-3
    np.testing.assert_allclose(b.phi, a.phi, rtol=1e-9, atol=1e-9 * scale)
    if name in ("flight-simulator", "massless-wrists"):  # the massless last links, left out
        assert len(export.notes) == 6 and export.nv == mech.nv - (6 if name[0] == "f" else 18)
        kind = "hinge" if name[0] == "f" else "point"
        assert all(f"becomes a {kind} closure" in n for n in export.notes)
    if name == "talos-like":  # massless revolutes merged into the next body
        m = mujoco.MjModel.from_xml_path(str(path))
        assert m.body("ankle_rod_2_rev2").jntnum == 3 and m.nv == mech.nv


# --- 2. the exotic joints against MuJoCo's kinematics and mass matrix ---------------------
def _inertia(m: float, com) -> pin.Inertia:
    return pin.Inertia(m, np.asarray(com, dtype=float), np.diag([0.01, 0.02, 0.025]) * m)


def _exotic():
    """(mechanism, home): a free-flyer carrying a universal joint, a spherical ZYX, a
    composite (RX then PY), a massless revolute, a ball and a translation; from the
    world a continuous revolute and an unaligned prismatic carrying a point mass; a
    hinge closure between the two branches, closed at home by construction."""
    R = pin.rpy.rpyToMatrix
    model = pin.Model()
    model.name = "exotic"
    model.gravity = pin.Motion(np.array([0.3, -0.2, -9.81]), np.zeros(3))

    def add(parent, jm, rpy, xyz, name, inertia):
        j = model.addJoint(parent, jm, pin.SE3(R(*rpy), np.array(xyz, dtype=float)), name)
        model.appendBodyToJoint(j, inertia, pin.SE3.Identity())
        model.addJointFrame(j)
        return j

    ff = add(0, pin.JointModelFreeFlyer(), (0.3, -0.2, 0.5), (0.1, 0.2, 0.3), "base",
             _inertia(2.0, [0.05, 0.0, 0.02]))
    u = add(ff, pin.JointModelUniversal(np.array([1.0, 0, 0]), np.array([0, 0.6, 0.8])),
            (0.1, 0.4, -0.3), (0.3, 0, 0), "cardan", _inertia(0.5, [0.1, 0.02, 0]))
    z = add(u, pin.JointModelSphericalZYX(), (0, 0, 0), (0.2, 0.05, 0), "wrist",
            _inertia(0.4, [0.03, 0, 0.01]))
    comp = pin.JointModelComposite(pin.JointModelRX())
    comp.addJoint(pin.JointModelPY(), pin.SE3(R(0.2, 0, 0.3), np.array([0.05, 0, 0])))
    c = add(z, comp, (0, 0.2, 0), (0.1, 0, 0), "combo", _inertia(0.3, [0.02, 0.01, 0]))
    idler = add(c, pin.JointModelRevoluteUnaligned(np.array([0.0, 0.8, 0.6])), (0.1, 0, 0),
                (0.05, 0.02, 0), "idler", pin.Inertia.Zero())
    ball = add(idler, pin.JointModelSpherical(), (0, 0, 0.4), (0.08, 0, 0), "ball",
               _inertia(0.2, [0.04, 0, 0]))
    tr = add(ball, pin.JointModelTranslation(), (0.2, 0.1, 0), (0.1, 0, 0), "xyz",
             _inertia(0.1, [0.01, 0.01, 0]))
    wheel = add(0, pin.JointModelRUBZ(), (0.5, 0, 0), (-0.3, 0, 0.1), "wheel",
                _inertia(1.0, [0.05, 0, 0]))
    rod = add(wheel, pin.JointModelPrismaticUnaligned(np.array([0.6, 0, 0.8])), (0, 0, 0),
              (0.1, 0, 0), "rod", pin.Inertia(0.3, np.array([0.02, 0.01, 0]), np.zeros((3, 3))))
    rng = np.random.default_rng(4)
    q_home = pin.integrate(model, pin.neutral(model), 0.5 * rng.normal(size=model.nv))
    tool = pin.SE3(R(0.1, 0.2, 0.3), np.array([0.05, 0.0, 0.02]))
    model.addFrame(pin.Frame("tool", tr, tool, pin.FrameType.OP_FRAME))
    data = model.createData()
    pin.framesForwardKinematics(model, data, q_home)
    socket = data.oMi[rod].inverse() * data.oMf[model.getFrameId("tool")]
    model.addFrame(pin.Frame("socket", rod, socket, pin.FrameType.OP_FRAME))
    armature = np.zeros(model.nv)
    damping = np.zeros(model.nv)
    for j, a, d in ((u, 0.01, 0.2), (z, 0.02, 0.1), (ball, 0.03, 0.05), (rod, 0.05, 1.0),
                    (ff, 0.0, 0.4)):
        i, n = model.idx_vs[j], model.nvs[j]
        armature[i + (3 if j == ff else 0):i + n] = a
        damping[i:i + n] = d
    spec = MechanismSpec("exotic", model, [Closure("hinge", "tool", "socket", (0.0, 0.6, 0.8))],
                         ["wheel", "rod"], gear=[2.0, -0.5], q_guess=q_home,
                         armature=armature, damping=damping)
    return build(spec), q_home


def test_exotic_joints_follow_mujocos_kinematics_and_mass_matrix() -> None:
    mech, q_home = _exotic()
    model = mech.model
    export = mjcf_model(mech, q_home)
    m = mujoco.MjModel.from_xml_string(export.text)
    assert check_in_mujoco(export.text, export) < 1e-12  # the hinge closure, at home
    assert m.body("ball").jntnum == 2  # the massless idler went into the ball's body
    assert [m.joint(k).name for k in range(m.body("cardan").jntadr[0],
                                           m.body("cardan").jntadr[0] + 2)] == [
        "cardan_1", "cardan_2"]
    assert m.jnt_limited[m.joint("wheel").id] == 0  # continuous
    assert m.body_inertia[m.body("rod").id].min() > 0  # the point mass, floored
    np.testing.assert_allclose(m.qpos0, export.qpos(q_home), atol=1e-15)
    np.testing.assert_allclose(m.dof_armature, export.qvel(q_home, mech.armature), atol=1e-15)
    d = mujoco.MjData(m)
    data = model.createData()
    rng = np.random.default_rng(8)
    worst_pose = worst_vel = worst_M = 0.0
    for _ in range(4):
        q = pin.integrate(model, q_home, rng.normal(size=model.nv))
        v = rng.normal(size=model.nv)
        d.qpos[:], d.qvel[:] = export.qpos(q), export.qvel(q, v)
        mujoco.mj_forward(m, d)
        pin.forwardKinematics(model, data, q, v)
        pin.updateFramePlacements(model, data)
        for b in range(1, m.nbody):
            j = model.getJointId(m.body(b).name)
            X = data.oMi[j]
            worst_pose = max(worst_pose, np.abs(d.xpos[b] - X.translation).max(),
                             np.abs(d.xmat[b].reshape(3, 3) - X.rotation).max())
            vel = np.zeros(6)  # MuJoCo: [ω; v] of the body frame, world axes
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_XBODY, b, vel, 0)
            ref = pin.getVelocity(model, data, j, kin.LWA)
            worst_vel = max(worst_vel, np.abs(vel[:3] - ref.angular).max(),
                            np.abs(vel[3:] - ref.linear).max())
        for name in ("tool", "socket"):
            s = m.site(name).id
            worst_pose = max(worst_pose, np.abs(
                d.site_xpos[s] - data.oMf[model.getFrameId(name)].translation).max())
        P = np.column_stack([export.qvel(q, e) for e in np.eye(model.nv)])  # qvel = P v
        M_mj = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M_mj)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T + np.diag(mech.armature)
        worst_M = max(worst_M, np.abs(P.T @ M_mj @ P - M).max() / np.abs(M).max())
    # the mass matrices differ by the point mass's floor only (INERTIA_FLOOR m L²)
    assert worst_pose < 1e-12 and worst_vel < 1e-12 and worst_M < 1e-10, (
        worst_pose, worst_vel, worst_M)


# --- 3. the MuJoCo check -------------------------------------------------------------------
def _replay(m, export, t, phi, q0, v0, adr, scale: float = 1.0):
    """MuJoCo from the home keyframe with the initial rates v0, the efforts (a cubic
    spline through the samples, taken at each step's midpoint) as the motors' controls;
    (the actuated joints' values at the sample times, the largest equality residual)."""
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, HOME_KEY))
    np.testing.assert_allclose(d.qpos, export.qpos(q0), atol=1e-12)  # t = 0 is home
    d.qvel[:] = export.qvel(q0, v0)
    dt = m.opt.timestep
    every = round((t[1] - t[0]) / dt)
    assert abs(every * dt - (t[1] - t[0])) < 1e-12
    ctrl = scale * CubicSpline(t, phi)(dt * (np.arange(every * (len(t) - 1)) + 0.5))
    eq = None
    out, closure = [d.qpos[adr].copy()], 0.0
    for i, c in enumerate(ctrl):
        d.ctrl[:] = c
        mujoco.mj_step(m, d)
        if (i + 1) % every == 0:
            out.append(d.qpos[adr].copy())
            eq = d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
            closure = max(closure, float(np.abs(d.efc_pos[eq]).max(initial=0.0)))
    return np.array(out), closure


# measured (RK4, 0.2 ms, solref 0.4 ms / 1, solimp 0.9999): the actuated joints' largest
# error over 0.5 s with the exact efforts, and with the efforts 1 % larger: four-bar
# 1.9e-7 rad / 5.2e-3 rad, Delta 4.0e-8 rad / 2.5e-2 rad, flight simulator 3.5e-8 m /
# 1.1e-2 m (its massless last links become hinge closures), the same with massless
# wrists 3.4e-8 m / 1.1e-2 m (point closures), seed-sru 1.9e-7 rad / 6.9e-2 rad; the
# closures hold to 5e-9 m throughout.
# (A URDF leg whose rods spin lighter than loopdyn's MASSLESS bound, talos-like, is
# followed to 1.6e-4 only: loopdyn holds that spin, MuJoCo integrates it.)
@pytest.mark.parametrize("name", ["four-bar", "delta", "flight-simulator",
                                  pytest.param("massless-wrists", marks=pytest.mark.slow),
                                  pytest.param("seed-sru", marks=pytest.mark.slow)])
def test_mujoco_follows_loopdyns_efforts_and_sees_a_one_percent_error(cases,
                                                                      name: str) -> None:
    asm, export, path = cases(name)
    mech = asm.mech
    m = mujoco.MjModel.from_xml_path(str(path))
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    t = np.linspace(0.0, 0.5, 101)  # 5 ms samples; MuJoCo steps 0.2 ms
    u, ud, udd = _motion(mech, asm.q_home, AMPLITUDE[name], t)
    res = inverse_trajectory(mech, t, u, ud, udd, q_start=asm.q_home)
    assert np.abs(res.v[0]).max() > 0.05  # it starts moving
    # MuJoCo's qfrc_actuator = gear × ctrl: loopdyn's S φ on the actuated joints
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:], d.ctrl[:] = export.qpos(res.q[0]), export.qvel(res.q[0], res.v[0]), \
        res.phi[0]
    mujoco.mj_forward(m, d)
    dofs = [m.jnt_dofadr[m.joint(n).id] for n in mech.actuated]
    np.testing.assert_allclose(d.qfrc_actuator[dofs], (mech.S @ res.phi[0])[mech.act_v],
                               rtol=1e-14)
    adr = [m.jnt_qposadr[m.joint(n).id] for n in mech.actuated]
    truth = np.array([kin.joint_values(mech, q) for q in res.q])
    exact, closure = _replay(m, export, t, res.phi, res.q[0], res.v[0], adr)
    off, _ = _replay(m, export, t, res.phi, res.q[0], res.v[0], adr, scale=1.01)
    err, err_off = np.abs(exact - truth).max(), np.abs(off - truth).max()
    travel = np.ptp(truth, axis=0).max()
    assert travel > 0.02
    assert err < TRACK_TOL and closure < 1e-6, (err, closure)
    assert err_off > 1000 * TRACK_TOL, err_off  # a 1 % error in the efforts shows


def test_mujocos_default_softness_would_not_pass(cases) -> None:
    """Why the export sets solref and solimp: with MuJoCo's defaults (0.02 s, impedance
    0.9 to 0.95) the four-bar drifts off by far more than the tolerance (measured
    7.9e-5 rad over 0.5 s, against 1.9e-7 with the export's settings)."""
    asm, _, _ = cases("four-bar")
    mech = asm.mech
    export = mjcf_model(mech, asm.q_home, solref=(0.02, 1.0), solimp=(0.9, 0.95, 0.001, 0.5, 2))
    m = mujoco.MjModel.from_xml_string(export.text)
    t = np.linspace(0.0, 0.5, 51)
    u, ud, udd = _motion(mech, asm.q_home, AMPLITUDE["four-bar"], t)
    res = inverse_trajectory(mech, t, u, ud, udd, q_start=asm.q_home)
    adr = [m.jnt_qposadr[m.joint(n).id] for n in mech.actuated]
    got, _ = _replay(m, export, t, res.phi, res.q[0], res.v[0], adr)
    truth = np.array([kin.joint_values(mech, q) for q in res.q])
    assert np.abs(got - truth).max() > 30 * TRACK_TOL


# --- 4. bad input ---------------------------------------------------------------------------
def _chain(kind: str) -> tuple:
    """(mechanism, home) of a small tree with one thing MJCF cannot hold."""
    model = pin.Model()
    one = _inertia(1.0, [0.1, 0, 0])
    if kind == "planar":
        j = model.addJoint(0, pin.JointModelPlanar(), pin.SE3.Identity(), "sled")
        model.appendBodyToJoint(j, one, pin.SE3.Identity())
        a = model.addJoint(j, pin.JointModelRZ(), pin.SE3.Identity(), "arm")
    elif kind == "massless hub":
        j = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "hub")
        a = model.addJoint(j, pin.JointModelRY(), pin.SE3.Identity(), "arm")
        b = model.addJoint(j, pin.JointModelRX(), pin.SE3.Identity(), "other")
        model.appendBodyToJoint(b, one, pin.SE3.Identity())
    elif kind == "free under a body":
        a = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "arm")
        model.appendBodyToJoint(a, one, pin.SE3.Identity())
        j = model.addJoint(a, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "drone")
        model.appendBodyToJoint(j, one, pin.SE3.Identity())
    else:  # a ball damped differently about its axes
        a = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "arm")
        model.appendBodyToJoint(a, one, pin.SE3.Identity())
        j = model.addJoint(a, pin.JointModelSpherical(), pin.SE3.Identity(), "shoulder")
        model.appendBodyToJoint(j, one, pin.SE3.Identity())
    model.appendBodyToJoint(a, one, pin.SE3.Identity())
    damping = np.zeros(model.nv)
    if kind == "ball damping":
        damping[1:4] = [0.1, 0.1, 0.2]
    mech = build(MechanismSpec(kind, model, [], ["arm"], damping=damping))
    return mech, pin.neutral(model)


@pytest.mark.parametrize("kind, needle", [
    ("planar", "joint 'sled': a Pinocchio Planar joint has no MJCF counterpart"),
    ("massless hub", "body 'hub' is massless"),
    ("free under a body", "joint 'drone': a free-flyer must hang from the world"),
    ("ball damping", "joint 'shoulder': its damping differs between its velocities"),
])
def test_what_mjcf_cannot_hold_is_refused_by_name(kind: str, needle: str) -> None:
    mech, q = _chain(kind)
    with pytest.raises(ModelError) as info:
        mjcf_text(mech, q)
    assert needle in str(info.value) and "\n" not in str(info.value)


# --- the command line -----------------------------------------------------------------------
def _model_argument(kind: str, folder: Path) -> str:
    if kind == "shipped":
        return "servo-rus"
    if kind == "toml":
        from loopdyn.description.shipped import shipped_text

        path = folder / "fs.toml"
        path.write_text(shipped_text("seed-sru"))
        return str(path)
    if kind == "assembly":
        assert main(["export", "servo-rus", "-o", str(folder / "asm"), "--quiet"]) == 0
        return str(folder / "asm" / "assembly.json")
    if kind == "mjcf":
        path = folder / "fourbar.xml"
        path.write_text(fourbar_xml())
        return str(path)
    if kind == "urdf":
        return str(URDFS / "digit_like" / "robot.urdf")
    path = folder / "talos.json"  # a mechanism file
    assert main(["assemble", str(URDFS / "talos_like" / "robot.urdf"), "-o", str(path),
                 "--quiet"]) == 0
    return str(path)


@pytest.mark.parametrize("kind", ["shipped", "toml", "assembly", "mjcf", "urdf", "mechanism"])
def test_cli_exports_every_model_kind(tmp_path: Path, capsys, kind: str) -> None:
    model = _model_argument(kind, tmp_path)
    out = tmp_path / "mj"
    assert main(["export", model, "--format", "mjcf", "-o", str(out)]) == 0
    line = capsys.readouterr().err.strip().splitlines()[-1]
    files = list(out.iterdir())
    assert len(files) == 1 and files[0].suffix == ".xml"
    assert line.startswith(f"loopdyn: wrote {files[0]} (") and "keyframe 'home'" in line
    asm = load_mechanism(model)
    back = load_mechanism(files[0])
    assert back.mech.actuated == asm.mech.actuated
    np.testing.assert_allclose(kin.joint_values(back.mech, back.q_home),
                               kin.joint_values(asm.mech, asm.q_home), atol=1e-12)


def test_cli_export_then_inverse_gives_the_same_efforts(tmp_path: Path) -> None:
    import loopdyn
    from loopdyn.io.csvfiles import trajectory_text
    from loopdyn.samples import sample_trajectory

    robot = loopdyn.load("flight-simulator")
    traj = tmp_path / "traj.csv"
    traj.write_text(trajectory_text(sample_trajectory("flight-simulator", robot.home,
                                                      duration=0.2)))
    assert main(["export", "flight-simulator", "--format", "mjcf", "-o", str(tmp_path / "mj"),
                 "--quiet"]) == 0
    xml = tmp_path / "mj" / "flight-simulator.xml"
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    for model, out in (("flight-simulator", a), (str(xml), b)):
        assert main(["inverse", model, str(traj), "--task", "platform", "-o", str(out),
                     "--quiet"]) == 0
    ea = np.loadtxt(a, delimiter=",", skiprows=1)
    eb = np.loadtxt(b, delimiter=",", skiprows=1)
    assert a.read_text().splitlines()[0] == b.read_text().splitlines()[0]  # the columns
    np.testing.assert_allclose(eb[:, 1:7], ea[:, 1:7], rtol=1e-9,
                               atol=1e-9 * np.abs(ea[:, 1:7]).max())


def test_cli_export_refusals_leave_nothing(tmp_path: Path, capsys, monkeypatch) -> None:
    out = tmp_path / "nope" / "mj"
    assert_refused(capsys, ["export", "servo-rus", "--format", "mjcf", "-o", str(out)], out,
                   "does not exist")
    assert not (tmp_path / "nope").exists()
    out = tmp_path / "mj"
    assert_refused(capsys, ["export", "no-such-robot", "--format", "mjcf", "-o", str(out)],
                   out, "no-such-robot")
    # a failure while writing: no file, no temporary file, and no folder of its own
    from loopdyn.mechanism import mjcf_out

    def broken(text, export=None):
        raise ModelError("MuJoCo refuses the exported model (a test)")

    monkeypatch.setattr(mjcf_out, "check_in_mujoco", broken)
    assert_refused(capsys, ["export", "servo-rus", "--format", "mjcf", "-o", str(out)], out,
                   "MuJoCo refuses the exported model")
    assert not out.exists()
    # the folder exists and holds other files: they stay, nothing is added
    out.mkdir()
    (out / "keep.txt").write_text("x")
    assert main(["export", "servo-rus", "--format", "mjcf", "-o", str(out), "--quiet"]) == 2
    assert "MuJoCo refuses" in capsys.readouterr().err
    assert [p.name for p in out.iterdir()] == ["keep.txt"]
    assert_refused(capsys, ["export", "servo-rus", "--loops", "x.yaml", "-o",
                            str(tmp_path / "asm")], tmp_path / "asm", "--loops",
                   "--format mjcf")
    # the export would overwrite its input: refused, the input kept
    source = tmp_path / "fourbar.xml"
    source.write_text(fourbar_xml())
    assert main(["export", str(source), "--format", "mjcf", "-o", str(tmp_path)]) == 2
    assert "is also an input" in capsys.readouterr().err
    assert source.read_text() == fourbar_xml()
