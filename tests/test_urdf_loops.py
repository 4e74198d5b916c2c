"""URDFs with loop closures in the convention of Gepetto's example-parallel-robots
(``robot.yaml`` beside ``robot.urdf``), on the three robots shipped in tests/data, against
independent checks: the closure residual; the mobility by rank and the idle modes seen
as motions of the bodies (the welded spheres or the rods spin, nothing else moves);
Pinocchio's own constrained forward dynamics (``constraintDynamics``) given the
efforts returns the motion; a Lagrange-multiplier solve written here gives the same
efforts; a motor trajectory is followed without losing the branch; bad files give one
line naming the problem.

Conventions of the idle modes. The core holds an idle mode at rest (in the tree's
coordinates) and reports the generalized force that takes (``idle_force``); the
contract's idle mode is passive (no force, moving by its own dynamics). Pinocchio's
forward dynamics under ``S φ + idle · idle_force`` is the core's convention and agrees
to 1e-9 relative (asserted 1e-8); the passive convention's efforts are computed here from the idle row
(the idle acceleration α that leaves the mode force-free) and Pinocchio agrees with
those too. The two conventions' efforts differ by what the idle mode's inertia couples
into the driven motion: nothing for the five-bar at its mirror-symmetric start (its
welded spheres' spin is decoupled there), 5e-5 of the efforts off it (the spheres weigh
654 t, spin inertia 164 kg m² each), 5e-6 on the digit-like leg and 5e-4 on the
talos-like leg (rods of about 1e-7 kg m² about their ball-to-ball axis); asserted below
1e-3. Pinocchio fed the core's efforts without the idle force moves the motors up to 3 %
off ü on the legs: that is the other convention, not an error.
"""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from loopdyn.errors import InputError
from loopdyn.mechanism import kinematics as kin
from loopdyn.mechanism.dynamics import inverse_sample, inverse_trajectory
from loopdyn.mechanism.model import build
from loopdyn.mechanism.urdf_loops import load_urdf_loops, loop_joints

DATA = Path(__file__).resolve().parent / "data" / "example-parallel-robots"
ROBOTS = ["5bar_linkage", "digit_like", "talos_like"]
# closure rows, their rank, idle modes (the welded spheres' spin; the rods' spins)
EXPECTED = {"5bar_linkage": (6, 3, 1), "digit_like": (18, 18, 3), "talos_like": (6, 6, 1)}
PROX = pin.ProximalSettings(1e-14, 1e-12, 200)  # non-zero damping: the five-bar's weld is
# redundant (6 rows, rank 3)


@functools.cache
def robot(name: str):
    spec = load_urdf_loops(DATA / name / "robot.urdf")
    return spec, build(spec)


def rel(a, b) -> float:
    return float(np.abs(np.asarray(a) - b).max() / max(np.abs(b).max(), 1e-300))


def mass_matrix(model: pin.Model, q) -> np.ndarray:
    M = pin.crba(model, model.createData(), q)
    return np.triu(M) + np.triu(M, 1).T


def constraint_models(mech):
    """Pinocchio's own closures: CONTACT_6D for a weld, CONTACT_3D for a point."""
    model, cms = mech.model, []
    for c, (fa, fb) in zip(mech.closures, mech.frame_ids):
        Fa, Fb = model.frames[fa], model.frames[fb]
        kind = pin.ContactType.CONTACT_6D if c.kind == "weld" else pin.ContactType.CONTACT_3D
        cms.append(pin.RigidConstraintModel(kind, model, Fa.parentJoint, pin.SE3(Fa.placement),
                                            Fb.parentJoint, pin.SE3(Fb.placement),
                                            pin.ReferenceFrame.LOCAL))
    return cms, [cm.createData() for cm in cms]


def forward(mech, q, v, tau):
    """Pinocchio's constrained forward dynamics (the unmodified model: its massless
    ball-joint links are each followed, at the same point, by a rod with mass, and
    constraintDynamics stays finite; asserted)."""
    model = mech.model
    data = model.createData()
    cms, cds = constraint_models(mech)
    pin.initConstraintDynamics(model, data, cms, cds)
    a = pin.constraintDynamics(model, data, q, v, tau, cms, cds, PROX)
    assert np.all(np.isfinite(a))
    return a


# --- 1. loading and assembling ----------------------------------------------------------
@pytest.mark.parametrize("name", ROBOTS)
def test_loads_and_closes_every_loop_from_the_zero_pose(name: str) -> None:
    spec, mech = robot(name)
    model = mech.model
    s = kin.Scratch.of(mech)
    q0 = pin.neutral(model)
    assert np.abs(kin.residual(mech, s, q0)).max() > 0.2  # the zero pose is not assembled
    # the core's plain least-norm Newton from the zero pose closes every loop ...
    q, corr = kin.assemble(mech, s, q0=q0)
    assert np.abs(kin.residual(mech, s, q)).max() < 1e-12
    # ... and so does the loader's staged start (its branch: the actuated joints and the
    # joints outside the loops kept at zero, only the loops' passive joints moved)
    start = spec.q_guess
    assert np.abs(kin.residual(mech, s, start)).max() < 1e-12
    np.testing.assert_allclose(kin.joint_values(mech, start), 0.0, atol=1e-12)
    moved = pin.difference(model, q0, start)
    inside = loop_joints(mech)
    for j in range(1, model.njoints):
        if j not in inside:
            assert np.abs(moved[model.idx_vs[j]:model.idx_vs[j] + model.nvs[j]]).max() < 1e-12
    _, corr_home = kin.assemble(mech, s)  # from the loader's start: nothing left to do
    assert np.abs(corr_home).max() < 1e-12
    assert any("start pose" in n for n in spec.notes)
    print(f"\n{name}: residual at zero {np.abs(kin.residual(mech, s, q0)).max():.3g}; "
          f"plain Newton correction {np.abs(corr).max():.3g} rad, its motors "
          f"{np.round(kin.joint_values(mech, q), 3).tolist()}; staged correction "
          f"{np.abs(moved).max():.3g} rad, motors at zero")


def test_the_yaml_names_keep_their_order_and_meaning() -> None:
    spec, mech = robot("digit_like")
    assert spec.actuated == ["motor_hip_x", "motor_hip_y", "motor_hip_z", "motor_knee",
                             "motor_shin1", "motor_shin2"]  # name_mot's order, not the tree's
    c = spec.closures[0]
    assert (c.kind, c.frame_a, c.frame_b) == ("weld", "closedloop1_B", "closedloop1_A")
    # the five-bar's closure frames are the frames of two revolute joints of those names
    spec5, mech5 = robot("5bar_linkage")
    fa = mech5.frame_ids[0][0]
    assert mech5.model.frames[fa].type == pin.FrameType.JOINT
    assert mech5.model.names[mech5.model.frames[fa].parentJoint] == "closedloop1_A"
    assert spec.gear is None and np.all(mech.gear == 1.0)
    assert np.all(mech.damping == 0.0)  # the shipped URDFs have no <dynamics damping>
    assert spec5.name == "5bar_linkage" and mech5.model.gravity.linear[2] == -9.81


# --- 2. mobility and idle modes ------------------------------------------------------------
def _body_twists(model: pin.Model, q, v) -> list[pin.Motion]:
    data = model.createData()
    pin.forwardKinematics(model, data, q, v)
    return [data.oMi[j].act(data.v[j]) for j in range(model.njoints)]  # world axes


def _point_velocity(twist: pin.Motion, p) -> np.ndarray:
    return twist.linear + np.cross(twist.angular, p)


@pytest.mark.parametrize("name", ROBOTS)
def test_mobility_by_rank_and_the_idle_spins(name: str) -> None:
    spec, mech = robot(name)
    model = mech.model
    s = kin.Scratch.of(mech)
    q = spec.q_guess
    shp = kin.shaping(mech, s, q)
    rows, rank, n_idle = EXPECTED[name]
    n_a = len(mech.actuated)
    assert mech.n_rows == rows and shp.rank_K == rank
    assert shp.N.shape[1] == model.nv - rank == n_a + n_idle  # mobility = motors + idle
    assert shp.idle.shape[1] == n_idle and shp.rank_UN == n_a
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    ends = {}  # each closure's two bodies and the points they turn about
    for fa, fb in mech.frame_ids:
        ja, jb = model.frames[fa].parentJoint, model.frames[fb].parentJoint
        ends[ja] = ends[jb] = (ja, jb)
    for k in range(n_idle):
        twists = _body_twists(model, q, shp.idle[:, k])
        moving = 0
        for j in range(1, model.njoints):
            w = twists[j]
            if j in ends:
                ja, jb = ends[j]
                ca, cb = data.oMi[ja].translation, data.oMi[jb].translation
                # the two welded bodies turn together, about both end points
                np.testing.assert_allclose(w.angular, twists[jb if j == ja else ja].angular,
                                           atol=1e-9)
                assert np.abs(_point_velocity(w, ca)).max() < 1e-9
                assert np.abs(_point_velocity(w, cb)).max() < 1e-9
                axis = (cb - ca if np.linalg.norm(cb - ca) > 1e-6
                        else data.oMi[j].rotation[:, 2])  # the five-bar: the joints' axis
                assert np.linalg.norm(np.cross(w.angular, axis)) < 1e-9 * np.linalg.norm(axis)
                moving += np.linalg.norm(w.angular) > 1e-6
            elif model.inertias[j].mass > 0:  # every other body with mass is at rest
                assert np.abs(w.vector).max() < 1e-9, model.names[j]
        assert moving >= 2  # some welded pair spins
    if name == "5bar_linkage":  # the welded spheres spin on their two coaxial revolutes
        idle = shp.idle[:, 0] * np.sign(shp.idle[model.idx_vs[model.getJointId(
            "closedloop1_A")], 0])
        expect = np.zeros(model.nv)
        expect[[model.idx_vs[model.getJointId(n)] for n in ("closedloop1_A",
                                                             "closedloop1_B")]] = 2**-0.5
        np.testing.assert_allclose(idle, expect, atol=1e-12)
        M = mass_matrix(model, q)
        assert float(idle @ M @ idle) == pytest.approx(163.6246, rel=1e-5)  # the spheres'
    print(f"\n{name}: {rows} closure rows of rank {rank}; mobility {shp.N.shape[1]} = "
          f"{n_a} motors + {n_idle} idle")


# --- 3. inverse dynamics against Pinocchio and a Lagrange solve -----------------------------
def _poses(name: str):
    """The loader's start and a pose away from it (the motors at 0.1 cos(k + 1) rad)."""
    spec, mech = robot(name)
    s = kin.Scratch.of(mech)
    u = 0.1 * np.cos(np.arange(len(mech.actuated)) + 1.0)
    q1, err, _ = kin.solve_positions(mech, s, spec.q_guess, u)
    assert err < 1e-12
    return [("start", spec.q_guess), ("away", q1)]


@pytest.mark.parametrize("name", ROBOTS)
def test_efforts_against_pinocchio_forward_dynamics_and_a_lagrange_solve(name: str) -> None:
    mech = robot(name)[1]
    model = mech.model
    s = kin.Scratch.of(mech)
    rng = np.random.default_rng(7)
    n_a = len(mech.actuated)
    worst = {"lagrange": 0.0, "held": 0.0, "passive": 0.0}
    for label, q in _poses(name):
        shp = kin.shaping(mech, s, q)
        K = kin.constraint_jacobian(mech, s, q)
        U = kin.coordinate_map(mech, s, q)
        for _ in range(3):
            udot, uddot = rng.normal(size=n_a), rng.normal(size=n_a)
            res = inverse_sample(mech, s, q, udot, uddot)
            assert np.all(np.isfinite(res.phi))
            # a Lagrange-multiplier solve: M v̇ + h + c v = S φ + Kᵀ λ (+ the idle force,
            # which is orthogonal to both S and Kᵀ, so least squares leaves it as residual)
            tau = pin.rnea(model, model.createData(), q, res.v, res.vdot) + mech.damping * res.v
            A = np.hstack([mech.S, K.T])
            x = np.linalg.lstsq(A, tau, rcond=None)[0]
            worst["lagrange"] = max(worst["lagrange"], rel(x[:n_a], res.phi))
            assert rel(x[:n_a], res.phi) < 1e-9
            assert np.linalg.norm(tau - A @ x) == pytest.approx(
                np.linalg.norm(res.idle_force), abs=1e-9 * np.abs(tau).max())
            # Pinocchio's forward dynamics under the efforts: the same v̇, idle modes
            # included (passive ones by their own dynamics; massless ones, held at rest,
            # take what force holding them needs: it is the idle force, tiny)
            drive = mech.S @ res.phi - mech.damping * res.v
            a = forward(mech, q, res.v, drive + shp.idle @ res.idle_force)
            worst["passive"] = max(worst["passive"], rel(a, res.vdot))
            assert rel(a, res.vdot) < 1e-8
            assert rel(U @ a, uddot) < 1e-8  # the motors follow ü
            worst["held"] = max(worst["held"], float(np.abs(res.idle_force).max()
                                                     / np.abs(res.tau).max()))
            if name == "5bar_linkage":  # the spheres' spin is heavy: passive, no force
                assert np.abs(res.idle_force).max() < 1e-9 * np.abs(res.tau).max()
    print(f"\n{name}: Lagrange {worst['lagrange']:.1e}, Pinocchio {worst['passive']:.1e}, "
          f"force left on idle modes {worst['held']:.1e} (relative)")


def test_damping_friction_and_a_point_closure_from_an_explicit_yaml(tmp_path: Path) -> None:
    """The --loops form: any URDF and a YAML file elsewhere; a 3d closure is a point
    closure; <dynamics damping> is kept (and enters the efforts), friction is a note."""
    link = ('<link name="{0}"><inertial><origin xyz="{1} 0 0"/><mass value="{2}"/><inertia '
            'ixx="1e-3" ixy="0" ixz="0" iyy="{3}" iyz="0" izz="{3}"/></inertial></link>')
    joint = ('<joint name="{0}" type="revolute"><parent link="{1}"/><child link="{2}"/>'
             '<origin xyz="{3}"/><axis xyz="0 0 1"/><limit lower="-9" upper="9" effort="9" '
             'velocity="9"/><dynamics damping="{4}" friction="{5}"/></joint>')
    urdf = ("<robot name='fourbar'><link name='ground'/>"
            + link.format("crank", 0.1, 1.0, 0.004) + link.format("coupler", 0.25, 2.0, 0.04)
            + link.format("rocker", 0.2, 1.5, 0.02)
            + "<link name='coupler_tip'/><link name='rocker_tip'/>"
            + joint.format("crank_joint", "ground", "crank", "0 0 0", 0.0, 0.0)
            + joint.format("coupler_joint", "crank", "coupler", "0.2 0 0", 0.3, 0.1)
            + joint.format("rocker_joint", "ground", "rocker", "0.6 0 0", 0.2, 0.0)
            + "<joint name='ctip' type='fixed'><parent link='coupler'/><child "
            "link='coupler_tip'/><origin xyz='0.5 0 0'/></joint>"
            + "<joint name='rtip' type='fixed'><parent link='rocker'/><child "
            "link='rocker_tip'/><origin xyz='0.4 0 0'/></joint></robot>")
    (tmp_path / "fourbar.urdf").write_text(urdf)
    loops = tmp_path / "elsewhere" / "loops.yaml"
    loops.parent.mkdir()
    loops.write_text("closed_loop: [[coupler_tip, rocker_tip]]\ntype: [3D]\n"
                     "name_mot: [crank_joint]\njoint_name: []\njoint_type: []\n")
    spec = load_urdf_loops(tmp_path / "fourbar.urdf", loops)
    mech = build(spec)
    assert spec.name == "fourbar"
    assert [c.kind for c in spec.closures] == ["point"]
    np.testing.assert_array_equal(mech.damping, [0.0, 0.3, 0.2])
    assert any("friction" in n and "coupler_joint 0.1" in n for n in spec.notes)
    s = kin.Scratch.of(mech)
    q = spec.q_guess
    assert np.abs(kin.residual(mech, s, q)).max() < 1e-12
    assert abs(q[0]) < 1e-12  # the crank held at zero, the coupler and rocker moved
    assert any("turned by 0.05 rad" in n for n in spec.notes)  # its zero pose is singular
    shp = kin.shaping(mech, s, q)
    assert shp.rank_K == 2 and shp.idle.shape[1] == 0  # planar point closure: 2 of 3 rows
    res = inverse_sample(mech, s, q, np.array([1.3]), np.array([-0.4]))
    model = mech.model
    K = kin.constraint_jacobian(mech, s, q)
    tau = pin.rnea(model, model.createData(), q, res.v, res.vdot) + mech.damping * res.v
    x = np.linalg.lstsq(np.hstack([mech.S, K.T]), tau, rcond=None)[0]
    assert x[0] == pytest.approx(res.phi[0], rel=1e-9)
    a = forward(mech, q, res.v, mech.S @ res.phi - mech.damping * res.v)
    assert rel(a, res.vdot) < 1e-9
    undamped = inverse_sample(build(dataclasses.replace(spec, damping=None)), s, q,
                              np.array([1.3]), np.array([-0.4]))
    assert abs(undamped.phi[0] - res.phi[0]) > 1e-3  # the damping is in the efforts


# --- 4. a trajectory ---------------------------------------------------------------------
@pytest.mark.parametrize("name", ROBOTS)
def test_a_motor_trajectory_keeps_its_branch(name: str) -> None:
    spec, mech = robot(name)
    n_a = len(mech.actuated)
    t = np.linspace(0.0, 1.0, 20)
    w = 2 * np.pi
    amp = 0.05 * (-1.0) ** np.arange(n_a)  # each motor 0 -> ±0.1 rad -> 0, smoothly
    u = amp * (1 - np.cos(w * t[:, None]))
    udot = amp * w * np.sin(w * t[:, None])
    uddot = amp * w**2 * np.cos(w * t[:, None])
    res = inverse_trajectory(mech, t, u, udot, uddot, q_start=spec.q_guess)
    assert np.all(np.isfinite(res.phi)) and res.phi.shape == (20, n_a)
    s = kin.Scratch.of(mech)
    model = mech.model
    steps = [np.abs(pin.difference(model, res.q[i], res.q[i + 1])).max() for i in range(19)]
    for i in range(20):
        assert np.abs(kin.residual(mech, s, res.q[i])).max() < 1e-9
        np.testing.assert_allclose(kin.joint_values(mech, res.q[i]), u[i], atol=1e-9)
    # the rates agree with the samples' positions (central differences, O(h²))
    h = t[1] - t[0]
    fd = np.array([pin.difference(model, res.q[i - 1], res.q[i + 1]) / (2 * h)
                   for i in range(1, 19)])
    assert np.abs(fd - res.v[1:19]).max() < 0.05 * np.abs(res.v).max()
    print(f"\n{name}: 20 samples, largest joint step {max(steps):.3g} rad, efforts up to "
          f"{np.abs(res.phi).max():.4g}")


# --- 5. bad input ------------------------------------------------------------------------
def _five_bar_with(tmp_path: Path, yaml_text: str) -> Path:
    path = tmp_path / "loops.yaml"
    path.write_text(yaml_text)
    return path


FIVE = DATA / "5bar_linkage" / "robot.urdf"


@pytest.mark.parametrize("text, match", [
    ("closed_loop: [['closedloop1_A', 'closedloop1_C']]\ntype: ['6d']\nname_mot: [mot1, mot2]\n",
     r"no frame or link named 'closedloop1_C'.*nearest: (?=.*'closedloop1_A')(?=.*'closedloop1_B')"),
    ("closed_loop: [['closedloop1_A', 'closedloop1_B']]\ntype: ['6d']\nname_mot: [mot1, mot3]\n",
     r"'mot3' is not a joint of the URDF \(nearest: (?=.*'mot1')(?=.*'mot2')"),
    ("closed_loop: [['closedloop1_A', 'closedloop1_B']]\ntype: ['6d']\nname_mot: [mot1, rod]\n",
     r"'rod' is a link or frame, not a joint \(it moves with the joint 'mot1'\)"),
    ("closed_loop: [['closedloop1_A', 'closedloop1_B']\ntype: ['6d']\nname_mot: [mot1]\n",
     r"loops.yaml: line \d+, column \d+: malformed YAML"),
    ("closed_loop: [['closedloop1_A', 'closedloop1_B']]\ntype: ['4d']\nname_mot: [mot1, mot2]\n",
     r"type\[0\]: '4d' is not 3d or 6d"),
    ("closed_loop: [['closedloop1_A']]\ntype: ['6d']\nname_mot: [mot1, mot2]\n",
     r"closed_loop\[0\]: expected a pair of frame names"),
    (("closed_loop: [['closedloop1_A', 'closedloop1_B']]\ntype: ['6d', '3d']\n"
      "name_mot: [mot1, mot2]\n"), r"type: expected a list of 1 entries"),
    ("closed_loop: [['closedloop1_A', 'closedloop1_B']]\ntype: ['6d']\nname_mot: mot\n",
     r"name_mot: expected a list of names"),
    ("closed_loop: [['closedloop1_A', 'closedloop1_B']]\ntype: ['6d']\nname_mots: [mot1]\n",
     r"name_mot: missing.*did you mean 'name_mots'"),
    (("closed_loop: [['closedloop1_A', 'closedloop1_B']]\ntype: ['6d']\n"
      "name_mot: [mot1, mot2]\njoint_name: [freee1]\njoint_type: [SPHERICAL]\n"),
     r"joint_name 'freee1': no such joint in the URDF.*did you mean 'free1'"),
    (("closed_loop: [['closedloop1_A', 'closedloop1_B']]\ntype: ['6d']\n"
      "name_mot: [mot1, mot2]\njoint_name: [free1]\njoint_type: [SPHERE]\n"),
     r"joint_type of 'free1': 'SPHERE' is not one of SPHERICAL, CARDAN, UJOINT_XY, FIXED"),
    ("- just\n- a list\n", r"expected a mapping"),
    # aliases make a small file a huge tree: the message shows a bounded piece of it
    ("a: &a [x, x, x, x, x, x, x, x]\n" + "".join(
        f"{k}: &{k} [{', '.join(['*' + p] * 8)}]\n" for p, k in zip("abcdefgh", "bcdefghi"))
     + "closed_loop: [*i]\ntype: [6d]\nname_mot: [mot1]\n",
     r"closed_loop\[0\]: expected a pair of frame names \[A, B\], got \[\[\[\["),
])
def test_bad_yaml_is_one_line_naming_the_problem(tmp_path: Path, text: str, match: str) -> None:
    with pytest.raises(InputError, match=match) as err:
        load_urdf_loops(FIVE, _five_bar_with(tmp_path, text))
    assert "\n" not in str(err.value) and len(str(err.value)) < 400


def test_missing_files_and_a_broken_urdf(tmp_path: Path) -> None:
    urdf = tmp_path / "robot.urdf"
    urdf.write_text(FIVE.read_text())
    with pytest.raises(InputError, match="no robot.yaml beside it.*--loops"):
        load_urdf_loops(urdf)
    (tmp_path / "robot.yaml").write_text((DATA / "5bar_linkage" / "robot.yaml").read_text())
    assert load_urdf_loops(urdf).name == tmp_path.name  # robot.yaml found beside it
    urdf.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(InputError, match="not a URDF|malformed XML") as err:
        load_urdf_loops(urdf)
    assert "\n" not in str(err.value)
    with pytest.raises(InputError, match="no such file"):
        load_urdf_loops(FIVE, tmp_path / "absent.yaml")
