"""The MJCF loader against MuJoCo itself.

Every check solves the mechanics independently in MuJoCo from the same file: MuJoCo's
mass matrix (``mj_fullM``, armature included), bias forces, passive forces, its
constraint residuals and point Jacobians (``mj_jac`` at the equality anchors), and a
least-squares solve of M q̈ + c − f_passive = moment·u + J_eqᵀ λ for the efforts u
(``mj_inverse`` is not used: its constraints are soft). The MJCF texts are written here.
"""

from __future__ import annotations

from pathlib import Path

import mujoco  # noqa: E402  (a dependency: the test fails, not skips, without it)
import numpy as np
import pinocchio as pin
import pytest
from mujoco_checks import compile_mjcf as _compile
from mujoco_checks import mj_state as _mj_state
from mujoco_checks import mujoco_efforts as _mujoco_efforts
from mujoco_checks import velocity_map as _velocity_map

from loopdyn.errors import InputError
from loopdyn.mechanism import kinematics as kin
from loopdyn.mechanism.dynamics import inverse_sample
from loopdyn.mechanism.mjcf import load_mjcf
from loopdyn.mechanism.model import Task, build

A, B, C, D = 0.2, 0.5, 0.4, 0.6  # crank, coupler, rocker, ground [m]
THETA0 = 1.0  # [rad] the crank angle the four-bar is drawn at


# --- MuJoCo's side, written without the loader ---------------------------------------------
def _write(tmp_path: Path, text: str, name: str = "model.xml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _freudenstein(theta: float) -> tuple[float, float]:
    """Coupler and rocker angles (world) at crank angle theta, the coupler above the
    ground line."""
    px, py = A * np.cos(theta), A * np.sin(theta)
    dx, dy = D - px, -py
    L = np.hypot(dx, dy)
    phi_b = np.arctan2(dy, dx) + np.arccos((B**2 + L**2 - C**2) / (2 * B * L))
    tip = np.array([px + B * np.cos(phi_b), py + B * np.sin(phi_b)])
    return phi_b, np.arctan2(tip[1], tip[0] - D)


def fourbar_xml(key: str = "") -> str:
    """Drawn closed at crank angle THETA0, in degrees; each joint's ``ref`` is its drawn
    angle (crank and rocker: world angles, coupler: relative to the crank), so that qpos
    is the Freudenstein angles."""
    phi_b, phi_c = _freudenstein(THETA0)
    t, cb, c = (repr(float(np.degrees(a))) for a in (THETA0, phi_b - THETA0, phi_c))
    return f"""<mujoco model="fourbar">
  <option gravity="0 -9.81 0"/>
  <default>
    <default class="bar">
      <joint type="hinge" axis="0 0 1" armature="0.004" damping="0.1"/>
      <geom type="capsule" size="0.015" density="2700"/>
    </default>
  </default>
  <worldbody>
    <body name="crank" childclass="bar" euler="0 0 {t}">
      <joint name="crank" ref="{t}" damping="0" range="-360 360"/>
      <geom fromto="0 0 0 {A} 0 0"/>
      <body name="coupler" pos="{A} 0 0" euler="0 0 {cb}">
        <joint name="coupler" ref="{cb}" armature="0"/>
        <geom fromto="0 0 0 {B} 0 0" size="0.01"/>
        <geom type="sphere" size="0.03" pos="{B / 2} 0.05 0"/>
        <site name="effector" pos="{B / 2} 0.1 0"/>
      </body>
    </body>
    <body name="rocker" childclass="bar" pos="{D} 0 0" euler="0 0 {c}">
      <joint name="rocker" ref="{c}" frictionloss="0.01" range="-180 180"/>
      <geom fromto="0 0 0 {C} 0 0"/>
    </body>
  </worldbody>
  <equality><connect name="loop" body1="coupler" body2="rocker" anchor="{B} 0 0"/></equality>
  <actuator><motor name="drive" joint="crank" gear="2" armature="0.001" damping="0.05"/></actuator>
  {key}
</mujoco>"""


def test_fourbar_efforts_agree_with_a_rigid_solve_in_mujoco(tmp_path: Path) -> None:
    path = _write(tmp_path, fourbar_xml())
    spec = load_mjcf(path)
    assert spec.actuated == ["crank"] and spec.gear == [2.0]
    assert [(c.kind, c.frame_a, c.frame_b) for c in spec.closures] == [("point", "loop_a",
                                                                         "loop_b")]
    # armature: joint's + actuator's × gear²; damping likewise (MuJoCo's reflected terms)
    np.testing.assert_allclose(spec.armature, [0.004 + 0.001 * 4, 0.0, 0.004], rtol=1e-12)
    np.testing.assert_allclose(spec.damping, [0.05 * 4, 0.1, 0.1], rtol=1e-12)
    assert "frictionloss of joint 'rocker' is not modelled" in spec.notes
    model = spec.model
    i = model.idx_qs[model.getJointId("crank")]
    assert model.lowerPositionLimit[i] == pytest.approx(-2 * np.pi)
    assert model.upperPositionLimit[i] == pytest.approx(2 * np.pi)
    assert np.all(model.gravity.linear == [0.0, -9.81, 0.0])

    m = _compile(path)
    mech = build(spec)
    s = kin.Scratch.of(mech)
    q, corr = kin.assemble(mech, s)  # qpos0: closed by construction (MuJoCo's anchors)
    assert np.abs(corr).max() < 1e-9
    rng = np.random.default_rng(7)
    worst = 0.0
    for theta in (1.0, 0.4, 2.2, 3.5):
        q, _ = kin.assemble(mech, s, q, np.array([theta]))
        phi_b, phi_c = _freudenstein(theta)
        assert q[0] + q[1] == pytest.approx(phi_b, abs=1e-10)
        assert abs(np.angle(np.exp(1j * (q[2] - phi_c)))) < 1e-10
        res = inverse_sample(mech, s, q, rng.normal(size=1), rng.normal(size=1))
        u, _, resid, closed = _mujoco_efforts(m, *_mj_state(m, q, res.v, res.vdot))
        assert closed < 1e-12  # MuJoCo's own residual of the connect
        assert resid < 1e-12
        worst = max(worst, abs(u[0] - res.phi[0]) / abs(res.phi[0]))
    assert worst < 1e-9


def test_a_home_keyframe_gives_the_start_pose_and_the_home(tmp_path: Path) -> None:
    from loopdyn.mechanism.loading import load_mechanism

    phi_b, phi_c = _freudenstein(THETA0)
    key = f'<keyframe><key name="home" qpos="1.3 {phi_b - THETA0} {phi_c}"/></keyframe>'
    path = _write(tmp_path, fourbar_xml(key))
    spec = load_mjcf(path)
    assert spec.home == {"crank": 1.3}
    np.testing.assert_allclose(spec.q_guess, [1.3, phi_b - THETA0, phi_c])
    assembled = load_mechanism(path)
    q = assembled.q_home
    assert q[0] == pytest.approx(1.3, abs=1e-12)
    assert q[0] + q[1] == pytest.approx(_freudenstein(1.3)[0], abs=1e-10)


# --- 2. a six-legged platform: ball-slide legs, site connects, a free platform -----------
def stewart_xml(lopsided: bool = False) -> str:
    """Six legs (ball at the base, slide along the leg) joined to a free platform by
    site connects; the legs' lengths are written to the millimetre, so the file is not
    assembled. A leg is axisymmetric unless ``lopsided`` (a mass off its axis)."""
    rb, rp, h = 0.5, 0.3, 0.7
    legs, sites = [], []
    for i in range(6):
        k, sgn = i // 2, 1 if i % 2 == 0 else -1
        bang = np.radians(120 * k + sgn * 15)
        pang = np.radians(120 * k + sgn * 45)
        b = np.array([rb * np.cos(bang), rb * np.sin(bang), 0.0])
        p = np.array([rp * np.cos(pang), rp * np.sin(pang), 0.0])
        axis = p + [0.0, 0.0, h] - b
        L = round(float(np.linalg.norm(axis)), 3)
        extra = ('<geom type="sphere" size="0.02" pos="0.04 0.01 0.1" mass="0.3"/>'
                 if lopsided else "")
        bx, by, (ax, ay, az) = float(b[0]), float(b[1]), axis.tolist()
        legs.append(f"""
    <body name="leg{i}" pos="{bx!r} {by!r} 0" zaxis="{ax!r} {ay!r} {az!r}">
      <joint name="ball{i}" type="ball" damping="0.02"/>
      <geom type="capsule" fromto="0 0 0 0 0 {0.6 * L}" size="0.02" mass="0.8"/>{extra}
      <body name="rod{i}" pos="0 0 {L}">
        <joint name="slide{i}" type="slide" axis="0 0 1" ref="{L}" damping="3" armature="0.1"/>
        <geom type="cylinder" fromto="0 0 {-0.5 * L} 0 0 0" size="0.015" mass="0.4"/>
        <site name="tip{i}"/>
      </body>
    </body>""")
        sites.append(f'<site name="p{i}" pos="{float(p[0])!r} {float(p[1])!r} 0"/>')
    connects = "".join(f'<connect site1="tip{i}" site2="p{i}"/>' for i in range(6))
    motors = "".join(f'<motor joint="slide{i}" gear="{10 + i}"/>' for i in range(6))
    return f"""<mujoco model="hexapod">
  <worldbody>{''.join(legs)}
    <body name="platform" pos="0 0 {h}">
      <freejoint name="platform"/>
      <geom type="cylinder" size="{rp + 0.03} 0.02" mass="4"/>
      <geom type="box" size="0.05 0.02 0.02" pos="0.1 0 0.05" mass="0.5"/>
      {''.join(sites)}
      <site name="tcp" pos="0.02 -0.01 0.08" euler="5 0 10"/>
    </body>
  </worldbody>
  <equality>{connects}</equality>
  <actuator>{motors}</actuator>
</mujoco>"""


@pytest.mark.parametrize("lopsided", [False, True])
def test_platform_idle_spins_and_efforts_agree_with_mujoco(tmp_path: Path,
                                                          lopsided: bool) -> None:
    path = _write(tmp_path, stewart_xml(lopsided))
    spec = load_mjcf(path)
    spec.task = Task("tcp", "xyzrpy")
    assert [c.frame_a for c in spec.closures] == [f"connect{k}_a" for k in range(1, 7)]
    mech = build(spec)
    s = kin.Scratch.of(mech)
    q_home, corr = kin.assemble(mech, s)  # the file is off by up to half a millimetre
    assert 1e-6 < np.abs(corr).max() < 1e-2
    m = _compile(path)
    spin = np.zeros((m.nv, 6))  # each leg's spin: its ball's rate about the leg (local z)
    for i in range(6):
        spin[m.jnt_dofadr[m.joint(f"ball{i}").id] + 2, i] = 1.0
    rng = np.random.default_rng(3)
    u0 = kin.coordinates(mech, s, q_home)
    q = q_home
    for pose in (u0, u0 + [0.02, -0.01, 0.03, 0.05, -0.04, 0.1],
                 u0 + [-0.03, 0.02, -0.02, -0.06, 0.03, -0.15]):
        q, _ = kin.assemble(mech, s, q, pose)
        shp = kin.shaping(mech, s, q)
        assert shp.idle.shape[1] == 6  # one idle mode per rod between two balls
        np.testing.assert_allclose(spin @ (spin.T @ shp.idle), shp.idle, atol=1e-12)
        res = inverse_sample(mech, s, q, rng.normal(size=6) * 0.1, rng.normal(size=6))
        state = _mj_state(m, q, res.v, res.vdot)
        # the spins are passive: no force is left on them, and MuJoCo's rigid equations
        # at the same accelerations (the spins' included) have an exact solution
        assert np.abs(res.idle_force).max() < 1e-10 * np.abs(res.tau).max()
        u, _, resid, closed = _mujoco_efforts(m, *state)
        assert resid < 1e-12
        spin_acc = np.abs(shp.idle.T @ res.vdot).max()
        if lopsided:  # a mass off the leg axis: the spins accelerate by their own dynamics
            assert spin_acc > 1.0
        else:  # axisymmetric legs: nothing turns them
            assert spin_acc < 1e-9
        assert closed < 1e-12
        np.testing.assert_allclose(u, res.phi, rtol=1e-9, atol=1e-9 * np.abs(res.phi).max())


# --- welds: a planar 3R arm welded to a PPR chain ---------------------------------------------
def weld_xml(form: str) -> str:
    t = (0.3, 0.9, -1.6)
    x = float(A * 2 * np.cos(t[0]) + 0.3 * np.cos(t[0] + t[1]) + 0.2 * np.cos(sum(t)))
    y = float(A * 2 * np.sin(t[0]) + 0.3 * np.sin(t[0] + t[1]) + 0.2 * np.sin(sum(t)))
    deg = [repr(float(np.degrees(a))) for a in t]
    phi = repr(float(np.degrees(sum(t))))
    eq = {"body": '<weld body1="a3" body2="b3" anchor="0.05 0.02 0"/>',
          "site": '<weld name="w" site1="wa" site2="wb"/>',
          # b3's origin on a3's (0.2, 0.01, 0), turned 10 degrees: not the drawn pose
          "relpose": f'<weld body1="a3" body2="b3" relpose="0.2 0.01 0 '
                     f'{float(np.cos(np.radians(5)))!r} 0 0 {float(np.sin(np.radians(5)))!r}"/>'}[form]
    return f"""<mujoco model="weld">
  <compiler angle="degree"/>
  <option gravity="0 -9.81 0"/>
  <default><joint type="hinge" axis="0 0 1" damping="0.05"/>
    <geom type="capsule" size="0.02" density="1000"/></default>
  <worldbody>
    <body name="a1" euler="0 0 {deg[0]}"><joint name="a1"/><geom fromto="0 0 0 {2 * A} 0 0"/>
      <body name="a2" pos="{2 * A} 0 0" euler="0 0 {deg[1]}"><joint name="a2"/>
        <geom fromto="0 0 0 0.3 0 0"/>
        <body name="a3" pos="0.3 0 0" euler="0 0 {deg[2]}"><joint name="a3"/>
          <geom fromto="0 0 0 0.2 0 0"/><site name="wa" pos="0.2 0 0"/></body></body></body>
    <body name="b1" pos="{x!r} 0 0"><joint name="b1" type="slide" axis="1 0 0"/>
      <geom type="box" size="0.05 0.05 0.05"/>
      <body name="b2" pos="0 {y!r} 0"><joint name="b2" type="slide" axis="0 1 0"/>
        <geom type="box" size="0.03 0.04 0.05"/>
        <body name="b3" euler="0 0 {phi}"><joint name="b3"/>
          <geom fromto="0 0 0 0 0.1 0"/><site name="wb"/></body></body></body>
  </worldbody>
  <equality>{eq}</equality>
  <actuator><motor joint="a1" gear="3"/><motor joint="b1"/><motor joint="b2"/></actuator>
</mujoco>"""


@pytest.mark.parametrize("form", ["body", "site", "relpose"])
def test_weld_closures_agree_with_mujoco(tmp_path: Path, form: str) -> None:
    path = _write(tmp_path, weld_xml(form))
    spec = load_mjcf(path)
    assert [c.kind for c in spec.closures] == ["weld"]
    mech = build(spec)
    s = kin.Scratch.of(mech)
    off = np.abs(kin.residual(mech, s, mech.q_guess)).max()
    if form == "relpose":
        assert off > 0.005  # the relative pose given is not the drawn one
    else:
        assert off < 1e-12  # closed at qpos0, as MuJoCo's compiler makes it
    m = _compile(path)
    rng = np.random.default_rng(11)
    q, _ = kin.assemble(mech, s)
    for du in ([0, 0, 0], [0.1, -0.03, 0.02], [-0.15, 0.04, -0.03]):
        q, _ = kin.assemble(mech, s, q, kin.coordinates(mech, s, mech.q_guess) + du)
        res = inverse_sample(mech, s, q, rng.normal(size=3), rng.normal(size=3))
        u, _, resid, closed = _mujoco_efforts(m, *_mj_state(m, q, res.v, res.vdot))
        assert closed < 1e-11 and resid < 1e-12  # MuJoCo: half the angle, to 1e-12
        np.testing.assert_allclose(u, res.phi, rtol=1e-9, atol=1e-9 * np.abs(res.phi).max())


# --- 3. the tree: mass matrix, RNEA and frames against MuJoCo at random states ------------
PART = """<mujoco><body name="c2" pos="0.2 0 0"><joint name="hc" axis="1 0 0"/>
  <geom type="box" size="0.1 0.02 0.03" pos="0.1 0 0" mass="0.5"/></body></mujoco>"""

TREE = """<mujoco model="tree">
  <compiler angle="degree"/>
  <option gravity="0.5 -1 -9.81"/>
  <default>
    <default class="arm"><joint damping="0.3" armature="0.02"/>
      <geom type="capsule" size="0.03" density="800"/></default>
  </default>
  <worldbody>
    <body name="a" pos="0 0 1" euler="10 20 30" childclass="arm">
      <joint name="h" type="hinge" axis="0 1 1" ref="30" pos="0.1 0 0"/>
      <geom fromto="0 0 0 0.4 0.1 0"/>
      <body name="b" pos="0.5 0 0" axisangle="1 1 0 40">
        <joint name="sl" type="slide" axis="1 0 0.3" ref="0.2" pos="0.1 0 0"/>
        <joint name="h2" axis="0 0 1" pos="0 0.1 0.2" ref="-15"/>
        <joint name="bb" type="ball" pos="0 0.05 0"/>
        <geom fromto="0 0 0 0 0.3 0.1"/>
        <site name="s1" pos="0 0 0.1" euler="0 90 0"/>
        <body name="fixed" pos="0.1 0.2 0.3" quat="0.8 0.6 0 0">
          <geom type="box" size="0.05 0.1 0.02" mass="0.7" pos="0.02 0 0"/>
          <body name="fixed2" xyaxes="0 1 0 -1 0 0"><geom type="sphere" size="0.05" pos="0 0.1 0"/>
            <body name="tip"><joint name="ht" axis="1 2 3" pos="0.05 0 0" ref="70"/>
              <geom type="ellipsoid" size="0.02 0.05 0.08" pos="0.03 0.01 0"/></body>
          </body>
        </body>
      </body>
    </body>
    <body name="c" pos="1 0 0" euler="0 0 45">
      <freejoint name="ff"/>
      <geom type="ellipsoid" size=".1 .2 .3" mass="2"/>
      <site name="s2" pos="0.1 0 0"/>
      <include file="part.xml"/>
    </body>
    <body name="arm2" pos="0 1 0"><joint name="y1" axis="0 1 0"/><joint name="z1" axis="0 0 -1"/>
      <geom type="cylinder" fromto="0 0 0 0.3 0 0" size="0.02"/></body>
  </worldbody>
</mujoco>"""


def test_tree_mass_matrix_rnea_and_frames_agree_with_mujoco(tmp_path: Path) -> None:
    _write(tmp_path, PART, "part.xml")
    path = _write(tmp_path, TREE)
    spec = load_mjcf(path)
    m = _compile(path)
    model = spec.model
    data = model.createData()
    assert (model.nq, model.nv) == (m.nq, m.nv)
    d = mujoco.MjData(m)
    rng = np.random.default_rng(5)
    err_M = err_tau = err_pose = 0.0
    for trial in range(6):
        q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
        if trial == 0:
            q = spec.q_guess  # MuJoCo's qpos0
        v, a = rng.normal(size=model.nv), rng.normal(size=model.nv)
        qpos, qvel, qacc = _mj_state(m, q, v, a)
        if trial == 0:
            np.testing.assert_allclose(qpos, m.qpos0, atol=1e-15)
        d.qpos[:], d.qvel[:] = qpos, qvel
        mujoco.mj_forward(m, d)
        M_mj = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M_mj)
        P = _velocity_map(m, q)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T + np.diag(spec.armature)
        err_M = max(err_M, np.abs(P.T @ M_mj @ P - M).max() / np.abs(M).max())
        tau = pin.rnea(model, data, q, v, a) + spec.armature * a
        tau_mj = P.T @ (M_mj @ qacc + d.qfrc_bias)
        err_tau = max(err_tau, np.abs(tau_mj - tau).max() / np.abs(tau).max())
        pin.framesForwardKinematics(model, data, q)
        for kind, n, pos, mat in ((mujoco.mjtObj.mjOBJ_BODY, m.nbody, d.xpos, d.xmat),
                                  (mujoco.mjtObj.mjOBJ_SITE, m.nsite, d.site_xpos,
                                   d.site_xmat)):
            for i in range(n):
                X = data.oMf[model.getFrameId(mujoco.mj_id2name(m, kind, i))]
                err_pose = max(err_pose, np.abs(X.translation - pos[i]).max(),
                               np.abs(X.rotation - mat[i].reshape(3, 3)).max())
    assert err_M < 1e-12 and err_tau < 1e-12 and err_pose < 1e-12
    # the damping per velocity, MuJoCo's dof order
    np.testing.assert_allclose(spec.damping, m.dof_damping)
    assert [model.names[j] for j in range(1, model.njoints)] == [
        "h", "sl", "h2", "bb", "ht", "ff", "hc", "y1", "z1"]


# --- 4. bad input -----------------------------------------------------------------------------
BAD = {
    "malformed": ("<mujoco><worldbody><body></worldbody></mujoco>", None),
    "tendon actuator": ("""<mujoco><worldbody><body><joint name="j"/><geom size="0.1"/>
      </body></worldbody><tendon><fixed name="t"><joint joint="j" coef="1"/></fixed>
      </tendon><actuator><motor name="pull" tendon="t"/></actuator></mujoco>""",
                        "actuator 'pull': acts on a tendon"),
    "missing body": ("""<mujoco><worldbody><body name="a"><joint/><geom size="0.1"/></body>
      </worldbody><equality><connect body1="a" body2="nobody" anchor="0 0 0"/></equality>
      </mujoco>""", "nobody"),
    "ball actuator": ("""<mujoco><worldbody><body><joint name="s" type="ball"/>
      <geom size="0.1"/></body></worldbody><actuator><motor name="m" joint="s"
      gear="1 0 0"/></actuator></mujoco>""", "actuator 'm': acts on joint 's'"),
    "joint equality": ("""<mujoco><worldbody><body><joint name="p"/><geom size="0.1"/>
      <body><joint name="r"/><geom size="0.1"/></body></body></worldbody>
      <equality><joint name="couple" joint1="p" joint2="r"/></equality></mujoco>""",
                       "equality 'couple': type 'joint' is not supported"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_files_give_one_clear_input_error(tmp_path: Path, case: str) -> None:
    text, expected = BAD[case]
    path = _write(tmp_path, text)
    with pytest.raises(InputError) as info:
        load_mjcf(path)
    message = str(info.value)
    assert message.startswith(str(path)) and "\n" not in message
    if expected:
        assert expected in message


def test_a_missing_file_is_an_input_error(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="nothing.xml"):
        load_mjcf(tmp_path / "nothing.xml")


def test_inactive_equalities_are_left_out_with_a_note(tmp_path: Path) -> None:
    text = fourbar_xml().replace('<connect name="loop"', '<connect name="loop" active="false"')
    spec = load_mjcf(_write(tmp_path, text))
    assert spec.closures == []
    assert any("'loop' is inactive" in n for n in spec.notes)


def test_what_loopdyn_does_not_model_is_noted_and_unnamed_objects_are_named(
        tmp_path: Path) -> None:
    text = """<mujoco><worldbody>
      <body name="a" gravcomp="1"><joint name="j" stiffness="5" damping="0.2 0.1"/>
        <geom size="0.1"/>
        <body pos="0.3 0 0"><joint type="ball" range="0 30"/><geom size="0.05"/>
          <site pos="0.1 0 0"/></body></body>
      <body name="b" pos="1 0 0"><joint name="k"/><geom size="0.1"/></body>
      </worldbody>
      <equality><weld body1="a" body2="b" torquescale="0"/></equality>
      <actuator><motor joint="j"/></actuator></mujoco>"""
    spec = load_mjcf(_write(tmp_path, text))
    notes = " | ".join(spec.notes)
    assert spec.damping[0] == 0.2  # the linear coefficient; the quadratic one is noted
    assert spec.stiffness[0] == 5.0 and "stiffness" not in notes  # a hinge's spring: kept
    for part in ("gravity compensation of body 'a'",
                 "nonlinear damping of joint 'j'",
                 "range of ball joint 'body2_joint0'", "weld 'weld1' has torquescale 0"):
        assert part in notes
    assert [c.kind for c in spec.closures] == ["point"]
    frames = {f.name for f in spec.model.frames}
    assert {"world", "a", "body2", "b", "site0", "weld1_a", "weld1_b", "j", "k"} <= frames
    build(spec)
