"""The general mechanism core (Sect. 12.2 for any tree and closures) against independent
checks: Pinocchio's own constrained forward dynamics given the efforts returns the
accelerations; a Lagrange-multiplier solve written here agrees; the four-bar's closed
form (Freudenstein) gives the assembled angles; the Stewart engines' efforts are
reproduced to 1e-10 on the shipped robots; redundant and insufficient actuation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import loopdyn
from loopdyn.errors import ClosureError, InputError, LoopdynError
from loopdyn.io.derivatives import with_derivatives
from loopdyn.mechanism import kinematics as kin
from loopdyn.mechanism.dynamics import inverse_sample, inverse_trajectory
from loopdyn.mechanism.model import Closure, MechanismSpec, Task, build
from loopdyn.mechanism.stewart import stewart_spec

REPO = Path(__file__).resolve().parent.parent
A, B, C, D = 0.2, 0.5, 0.4, 0.6  # crank, coupler, rocker, ground [m]
PROX = pin.ProximalSettings(1e-14, 1e-12, 100)


def _link(name: str, length: float, mass: float) -> str:
    inertia = mass * length**2 / 12
    return (f'<link name="{name}"><inertial><origin xyz="{length / 2} 0 0"/>'
            f'<mass value="{mass}"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="{inertia}" '
            f'iyz="0" izz="{inertia}"/></inertial></link>')


def _joint(name: str, parent: str, child: str, xyz: str = "0 0 0", kind: str = "revolute"
           ) -> str:
    axis = ('<axis xyz="0 0 1"/><limit lower="-10" upper="10" effort="100" velocity="10"/>'
            if kind != "fixed" else "")
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz}"/>{axis}</joint>')


FOURBAR = ("<robot name='fourbar'><link name='ground'/>" + _link("crank", A, 1.0)
           + _link("coupler", B, 2.0) + _link("rocker", C, 1.5)
           + "<link name='coupler_tip'/><link name='rocker_tip'/><link name='effector'/>"
           + _joint("crank_joint", "ground", "crank")
           + _joint("coupler_joint", "crank", "coupler", f"{A} 0 0")
           + _joint("coupler_end", "coupler", "coupler_tip", f"{B} 0 0", "fixed")
           + _joint("effector_joint", "coupler", "effector", f"{B / 2} 0.1 0", "fixed")
           + _joint("rocker_joint", "ground", "rocker", f"{D} 0 0")
           + _joint("rocker_end", "rocker", "rocker_tip", f"{C} 0 0", "fixed")
           + "</robot>")


def fourbar(closure: str = "point", actuated=("crank_joint",), task=None) -> MechanismSpec:
    model = pin.buildModelFromXML(FOURBAR)
    model.gravity = pin.Motion(np.array([0.0, -9.81, 0.0]), np.zeros(3))
    axis = (0.0, 0.0, 1.0) if closure == "hinge" else None
    return MechanismSpec("fourbar", model, [Closure(closure, "coupler_tip", "rocker_tip", axis)],
                         list(actuated), task=task, q_guess=np.array([1.0, -0.5, 2.0]),
                         damping=np.array([0.0, 0.3, 0.2]), source="fourbar.urdf")


def _point_constraint(model: pin.Model, mech) -> tuple[list, list]:
    fa, fb = mech.frame_ids[0]
    Fa, Fb = model.frames[fa], model.frames[fb]
    cm = pin.RigidConstraintModel(pin.ContactType.CONTACT_3D, model, Fa.parentJoint,
                                  pin.SE3(Fa.placement), Fb.parentJoint, pin.SE3(Fb.placement),
                                  pin.ReferenceFrame.LOCAL)
    return [cm], [cm.createData()]


def _freudenstein(theta: float) -> tuple[float, float]:
    """Coupler and rocker angles (world) of the four-bar at crank angle theta, on the
    branch with the coupler above the ground line (the closed form)."""
    px, py = A * np.cos(theta), A * np.sin(theta)  # crank tip
    dx, dy = D - px, -py
    L = np.hypot(dx, dy)
    gamma = np.arccos((B**2 + L**2 - C**2) / (2 * B * L))
    phi_b = np.arctan2(dy, dx) + gamma  # coupler direction
    tip = np.array([px + B * np.cos(phi_b), py + B * np.sin(phi_b)])
    phi_c = np.arctan2(tip[1], tip[0] - D)
    return phi_b, phi_c


@pytest.mark.parametrize("closure", ["point", "hinge"])  # hinge: 5 rows, rank 2
def test_fourbar_efforts_against_pinocchio_and_lagrange(closure: str) -> None:
    spec = fourbar(closure)
    mech = build(spec)
    s = kin.Scratch.of(mech)
    rng = np.random.default_rng(13)
    for theta in (0.4, 1.0, 2.2):
        q, _ = kin.assemble(mech, s, u=np.array([theta]))
        phi_b, phi_c = _freudenstein(theta)
        assert q[0] == pytest.approx(theta, abs=1e-12)
        assert q[0] + q[1] == pytest.approx(phi_b, abs=1e-10)  # the closed form
        assert q[2] == pytest.approx(phi_c, abs=1e-10)
        udot, uddot = rng.normal(size=1), rng.normal(size=1)
        res = inverse_sample(mech, s, q, udot, uddot)
        # Pinocchio's constrained forward dynamics under these efforts: the same v̇
        model = mech.model
        data = model.createData()
        cms, cds = _point_constraint(model, mech)
        pin.initConstraintDynamics(model, data, cms, cds)
        a = pin.constraintDynamics(model, data, q, res.v, mech.S @ res.phi - mech.damping
                                   * res.v, cms, cds, PROX)
        np.testing.assert_allclose(a, res.vdot, atol=1e-9 * max(1, np.abs(a).max()))
        # a Lagrange-multiplier solve: M v̇ + h + c v = S φ + Kᵀ λ for (φ, λ)
        K = kin.constraint_jacobian(mech, s, q)
        tau = pin.rnea(model, data, q, res.v, res.vdot) + mech.damping * res.v
        x = np.linalg.lstsq(np.hstack([mech.S, K.T]), tau, rcond=None)[0]
        assert x[0] == pytest.approx(res.phi[0], rel=1e-9)


def test_fourbar_rates_match_finite_differences_of_the_closure_solve() -> None:
    mech = build(fourbar())
    s = kin.Scratch.of(mech)
    theta, h = 0.8, 1e-6
    q, _ = kin.assemble(mech, s, u=np.array([theta]))
    qp, _, _ = kin.solve_positions(mech, s, q, np.array([theta + h]))
    qm, _, _ = kin.solve_positions(mech, s, q, np.array([theta - h]))
    shp = kin.shaping(mech, s, q)
    np.testing.assert_allclose(shp.T[:, 0], pin.difference(mech.model, qm, qp) / (2 * h),
                               atol=1e-8)


def test_task_coordinates_give_the_same_efforts_as_the_joint_ones() -> None:
    """The coupler point's x as the coordinate: the same motion gives the same efforts
    (one actuator, one coordinate)."""
    joint = build(fourbar())
    task = build(fourbar(task=Task("effector", "x")))
    s1, s2 = kin.Scratch.of(joint), kin.Scratch.of(task)
    q, _ = kin.assemble(joint, s1, u=np.array([1.1]))
    r1 = inverse_sample(joint, s1, q, np.array([0.7]), np.array([-0.3]))
    udot = kin.coordinate_map(task, s2, q) @ r1.v
    uddot = kin.coordinate_map(task, s2, q) @ r1.vdot + kin.coordinate_drift(task, s2, q, r1.v)
    r2 = inverse_sample(task, s2, q, udot, uddot)
    np.testing.assert_allclose(r2.v, r1.v, atol=1e-12)
    np.testing.assert_allclose(r2.phi, r1.phi, rtol=1e-10)


def test_redundant_actuation_gives_the_least_norm_efforts() -> None:
    """Crank and rocker both driven: Tᵀ S φ = Tᵀ τ holds and φ is the least-norm
    solution (checked against numpy's lstsq on the same equation), and weights shift
    the effort to the cheaper actuator."""
    mech = build(fourbar(actuated=("crank_joint", "rocker_joint"), task=Task("effector", "x")))
    s = kin.Scratch.of(mech)
    q, _ = kin.assemble(build(fourbar()), u=np.array([0.9]))  # crank at 0.9 rad
    res = inverse_sample(mech, s, q, np.array([0.2]), np.array([0.1]))
    assert res.redundant
    shp = kin.shaping(mech, s, q)
    A = shp.T.T @ mech.S
    np.testing.assert_allclose(A @ res.phi, shp.T.T @ res.tau, rtol=1e-10)
    np.testing.assert_allclose(res.phi, np.linalg.lstsq(A, shp.T.T @ res.tau, rcond=None)[0],
                               rtol=1e-10)
    weighted = inverse_sample(mech, s, q, np.array([0.2]), np.array([0.1]),
                              weights=np.array([100.0, 1.0]))
    np.testing.assert_allclose(A @ weighted.phi, A @ res.phi, rtol=1e-10)
    assert abs(weighted.phi[0]) < abs(res.phi[0])


def test_an_actuator_set_that_does_not_drive_the_motion_is_named() -> None:
    """A second crank-free mechanism: the four-bar with its coupler joint free and no
    closure has two degrees of freedom and one actuator."""
    spec = fourbar()
    spec.closures = []
    spec.task = Task("effector", "xy")
    mech = build(spec)
    s = kin.Scratch.of(mech)
    with pytest.raises(LoopdynError, match="do not drive every motion"):
        inverse_sample(mech, s, mech.q_guess, np.zeros(2), np.zeros(2))


def test_unknown_names_and_unclosable_loops_are_clear() -> None:
    spec = fourbar()
    spec.closures = [Closure("point", "coupler_tp", "rocker_tip")]
    with pytest.raises(InputError, match="did you mean 'coupler_tip'"):
        build(spec)
    spec = fourbar()
    spec.actuated = ["crank"]
    with pytest.raises(InputError, match="crank_joint"):
        build(spec)
    spec = fourbar()
    model = spec.model  # the rocker too short to reach: B + C < the distance
    spec.closures = [Closure("point", "coupler_tip", "ground")]
    mech = build(spec)
    with pytest.raises(ClosureError, match="point closure 1 \\(coupler_tip, ground\\)"):
        kin.assemble(mech, u=np.array([0.0]))  # the crank tip is 0.2 m out, the coupler 0.5
    assert model is spec.model


@pytest.mark.parametrize("name", ["flight-simulator", "seed-sru", "servo-rus"])
def test_stewart_platforms_as_mechanisms_give_todays_efforts(name: str,
                                                             robots) -> None:
    robot = robots[name]
    traj = loopdyn.read_trajectory(REPO / "urdf" / name / "trajectory.csv")
    traj = with_derivatives(loopdyn.Trajectory(traj.t[::8], traj.xyz[::8], traj.rpy[::8],
                                               traj.omega[::8], traj.v[::8],
                                               traj.domega[::8], traj.a[::8]))
    ref = loopdyn.inverse_trajectory(robot, traj)
    mech = build(stewart_spec(robot))
    res = inverse_trajectory(mech, traj.t, np.column_stack([traj.xyz, traj.rpy]),
                             np.column_stack([traj.v, traj.omega]),
                             np.column_stack([traj.a, traj.domega]), q_start=mech.q_guess)
    assert np.abs(res.phi - ref.efforts).max() < 1e-10 * np.abs(ref.efforts).max()


# --- the command line on a mechanism file ------------------------------------------------------
def _mechanism_file(tmp_path: Path, **override) -> Path:
    import json

    (tmp_path / "fourbar.urdf").write_text(FOURBAR)
    doc = {"format": "loopdyn-mechanism/1", "name": "four-bar", "urdf": "fourbar.urdf",
           "gravity": [0, -9.81, 0],
           "closures": [{"type": "point", "frame_a": "coupler_tip", "frame_b": "rocker_tip"}],
           "actuated": ["crank_joint"], "task": {"frame": "effector", "mask": "x"},
           "home": {"crank_joint": 0.3}} | override
    path = tmp_path / "fourbar.json"
    path.write_text(json.dumps(doc))
    return path


def _crank_csv(tmp_path: Path, n: int = 101) -> tuple[Path, np.ndarray, np.ndarray]:
    t = np.linspace(0.0, 2.0, n)
    theta = 0.3 + 0.8 * np.sin(np.pi * t)
    path = tmp_path / "crank.csv"
    path.write_text("t,crank_joint,crank_joint_d,crank_joint_dd\n" + "".join(
        f"{a!r},{b!r},{c!r},{d!r}\n" for a, b, c, d in zip(
            t.tolist(), theta.tolist(), (0.8 * np.pi * np.cos(np.pi * t)).tolist(),
            (-0.8 * np.pi**2 * np.sin(np.pi * t)).tolist())))
    return path, t, theta


def test_cli_inverse_info_and_assemble_on_a_mechanism_file(tmp_path: Path, capsys) -> None:
    from loopdyn.cli import main

    model = _mechanism_file(tmp_path)
    traj, t, theta = _crank_csv(tmp_path)
    out = tmp_path / "efforts.csv"
    assert main(["inverse", str(model), str(traj), "-o", str(out)]) == 0
    err = capsys.readouterr().err
    assert "peak |effort|: crank_joint" in err and "N m" in err
    header = out.read_text().splitlines()[0]
    assert header == "t,crank_joint,crank_joint.q,crank_joint.qd"
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    np.testing.assert_allclose(data[:, 2], theta, atol=1e-12)
    # the same efforts sample by sample from the core (Freudenstein's branch)
    mech = build(fourbar())
    s = kin.Scratch.of(mech)
    for i in (0, 37, 100):
        q, _ = kin.assemble(mech, s, u=np.array([theta[i]]))
        assert q[0] + q[1] == pytest.approx(_freudenstein(theta[i])[0], abs=1e-9)
        spec = fourbar()
        spec.damping = np.zeros(3)  # the mechanism file's URDF has no damping
        res = inverse_sample(build(spec), s, q, np.array([0.8 * np.pi * np.cos(np.pi * t[i])]),
                             np.array([-0.8 * np.pi**2 * np.sin(np.pi * t[i])]))
        assert data[i, 1] == pytest.approx(res.phi[0], rel=1e-9)
    assert main(["info", str(model)]) == 0
    text = capsys.readouterr().out
    assert "closures: 1, 3 rows, rank 2" in text and "by rank 3 - 2 = 1" in text
    assert "idle modes: 0" in text
    assembled = tmp_path / "assembled.json"
    assert main(["assemble", str(model), "-o", str(assembled)]) == 0
    capsys.readouterr()
    again = tmp_path / "again.csv"
    assert main(["inverse", str(assembled), str(traj), "-o", str(again), "--quiet"]) == 0
    assert again.read_text() == out.read_text()


@pytest.mark.parametrize("override, needles", [
    ({"closures": [{"type": "point", "frame_a": "coupler_tp", "frame_b": "rocker_tip"}]},
     ["coupler_tp", "did you mean 'coupler_tip'"]),
    ({"actuated": ["crank"]}, ["actuated joint 'crank'", "crank_joint"]),
    ({"closures": [{"type": "point", "frame_a": "coupler_tip", "frame_b": "ground"}]},
     ["loops do not close", "point closure 1 (coupler_tip, ground)"]),
    ({"closures": [{"type": "hinge", "frame_a": "coupler_tip", "frame_b": "rocker_tip"}]},
     ["closures[0].axis"]),
])
def test_cli_bad_mechanism_files_are_one_line(tmp_path: Path, capsys, override,
                                               needles) -> None:
    from helpers import assert_refused

    model = _mechanism_file(tmp_path, **override)
    traj, _, _ = _crank_csv(tmp_path, 8)
    out = tmp_path / "e.csv"
    assert_refused(capsys, ["inverse", str(model), str(traj), "-o", str(out)], out, *needles)


def test_cli_trajectory_columns_must_match_the_mechanism(tmp_path: Path, capsys) -> None:
    from helpers import assert_refused

    model = _mechanism_file(tmp_path)
    out = tmp_path / "e.csv"
    both = tmp_path / "both.csv"
    both.write_text("t,crank_joint,x\n0,0.3,0.1\n0.1,0.31,0.1\n")
    assert_refused(capsys, ["inverse", str(model), str(both), "-o", str(out)], out,
                   "both.csv", "both actuated-joint columns and task columns")
    none = tmp_path / "none.csv"
    none.write_text("t,y\n0,0.3\n0.1,0.31\n")
    assert_refused(capsys, ["inverse", str(model), str(none), "-o", str(out)], out,
                   "none.csv", "missing required column(s) x")


def test_power_balance_along_a_trajectory() -> None:
    """The actuator's work equals the change of kinetic (armature included) and potential
    energy plus what the dampers took, along a crank motion (trapezoid rule on a fine
    grid: the agreement is the rule's error, second order)."""
    spec = fourbar()
    spec.armature = np.array([0.02, 0.0, 0.01])
    mech = build(spec)
    s = kin.Scratch.of(mech)
    t = np.linspace(0.0, 1.0, 2001)
    theta = 0.4 + 0.9 * np.sin(2.0 * t) ** 2
    thd = 0.9 * 2.0 * np.sin(4.0 * t)
    thdd = 0.9 * 8.0 * np.cos(4.0 * t)
    q0, _ = kin.assemble(mech, s, u=theta[:1])
    res = inverse_trajectory(mech, t, theta[:, None], thd[:, None], thdd[:, None], q_start=q0)
    model, data = mech.model, s.data
    energy = np.array([pin.computeKineticEnergy(model, data, q, v)
                       + 0.5 * v @ (mech.armature * v)
                       + pin.computePotentialEnergy(model, data, q)
                       for q, v in zip(res.q, res.v)])
    power_in = res.phi[:, 0] * thd  # the crank's power
    dissipated = np.sum(mech.damping * res.v**2, axis=1)
    work = np.trapezoid(power_in - dissipated, t)
    assert work == pytest.approx(energy[-1] - energy[0], rel=1e-6,
                                 abs=1e-6 * np.abs(power_in).max())
    assert np.trapezoid(dissipated, t) > 0.01 * abs(work)  # the dampers mattered


def test_cli_mechanism_ratings_warn_and_strict_refuses(tmp_path: Path, capsys) -> None:
    """The joints' URDF <limit effort velocity> against the efforts and rates: a warning
    naming the joint and the first time; --strict refuses (exit 2, nothing written)."""
    from loopdyn.cli import main

    model = _mechanism_file(tmp_path)
    (tmp_path / "fourbar.urdf").write_text(FOURBAR.replace('effort="100"', 'effort="2"'))
    traj, t, theta = _crank_csv(tmp_path)
    out = tmp_path / "e.csv"
    assert main(["inverse", str(model), str(traj), "-o", str(out)]) == 0
    err = capsys.readouterr().err.splitlines()
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    first = float(data[np.argmax(np.abs(data[:, 1]) > 2.0), 0])
    assert err[0] == (f"loopdyn: warning: crank_joint effort {np.abs(data[:, 1]).max():.4g} "
                      f"N m exceeds its limit 2 N m, first at t={first:.6g} s; --strict "
                      "refuses such a run")
    out.unlink()
    assert main(["inverse", str(model), str(traj), "-o", str(out), "--strict"]) == 2
    assert "(--strict)" in capsys.readouterr().err and not out.exists()
