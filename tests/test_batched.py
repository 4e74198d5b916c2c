"""The batched recursive path against the textbook path, and the closed-form leg IK
against Newton's method on the Pinocchio leg models."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from test_closed_loop import perturbed_description
from test_real_urdf import Arm, _ur5_urdf, _write_assembly

import loopdyn
from loopdyn.description.assembly import write_assembly
from loopdyn.dynamics.batched import batched_robot, inverse_chunks
from loopdyn.kinematics.closed_form import recognise
from loopdyn.samples import sample_trajectory

REL = 1e-10


def _agree(robot: loopdyn.ParallelRobot, traj: loopdyn.Trajectory, **kw) -> float:
    fast = loopdyn.inverse_trajectory(robot, traj, method="recursive", **kw)
    ref = loopdyn.inverse_trajectory(robot, traj, method="textbook", **kw)
    np.testing.assert_allclose(fast.q, ref.q, atol=1e-12)
    np.testing.assert_allclose(fast.qd, ref.qd, atol=1e-11 * max(1.0, np.abs(ref.qd).max()))
    np.testing.assert_allclose(fast.condition, ref.condition, rtol=1e-9)
    return float(np.abs(fast.efforts - ref.efforts).max() / np.abs(ref.efforts).max())


def _short(name: str, robot: loopdyn.ParallelRobot, n: int = 120) -> loopdyn.Trajectory:
    return sample_trajectory(name, robot.home, times=np.linspace(0.0, 3.5, n))


def test_batched_equals_textbook_on_shipped_robots(shipped: loopdyn.ParallelRobot) -> None:
    robot = shipped
    traj = _short(robot.name, robot)
    assert _agree(robot, traj) < REL
    # the wrench changes the efforts only (the joints, rates and conditions compared
    # again are those above): on a third as many samples along the same motion
    w = np.array([30.0, -20.0, 50.0, 4.0, -3.0, 2.0]) * robot.mass
    assert _agree(robot, _short(robot.name, robot, 40), wrench=w) < REL


@pytest.mark.parametrize("name", ["flight-simulator", "seed-sru", "servo-rus"])
def test_batched_equals_textbook_on_asymmetric_robots(name: str) -> None:
    robot = loopdyn.load(perturbed_description(name, seed=5))
    assert all(recognise(leg) is not None for leg in robot.legs)
    assert _agree(robot, _short(name, robot, 60)) < REL


def test_newton_fallback_for_legs_without_a_closed_form(tmp_path: Path) -> None:
    """Six UR5 arms as legs: no closed form; the batched path uses Newton per sample."""
    urdf = _ur5_urdf()
    robot = loopdyn.load(_write_assembly(tmp_path, urdf.read_text(encoding="utf-8"), Arm(urdf)))
    assert all(cf is None for cf in batched_robot(robot).closed)
    t = np.linspace(0.0, 1.0, 30)
    s = np.sin(2 * np.pi * t)[:, None]
    xyz = robot.home.p + 0.01 * s * np.array([1.0, 0.5, -0.8])
    rpy = robot.home.rpy + 0.02 * s * np.array([1.0, -1.0, 0.5])
    traj = loopdyn.Trajectory(t, xyz, rpy)
    assert _agree(robot, traj) < REL


def test_exported_assembly_gets_the_closed_form_too(tmp_path: Path) -> None:
    robot = loopdyn.load("servo-rus")
    write_assembly(robot.description, tmp_path)
    again = loopdyn.load(tmp_path / "assembly.json")
    assert [recognise(leg).architecture for leg in again.legs] == ["RUS"] * 6
    traj = _short("servo-rus", robot, 40)
    a = loopdyn.inverse_trajectory(robot, traj).efforts
    b = loopdyn.inverse_trajectory(again, traj).efforts
    assert np.abs(a - b).max() < 1e-10 * np.abs(a).max()


def test_closed_form_angles_follow_a_joint_past_half_a_turn(tmp_path: Path) -> None:
    """The flight simulator with its joint limits opened, yawing by 4.6 rad: each leg's
    last spherical angle passes π (the closed form's atan2 range). The batched path
    follows it along the samples like the textbook path's Newton continuation. (The
    sweep passes the torsional singularity at yaw π/2, where T is singular: the
    conditioning checks are off, max_condition=None, to compare the two paths there.)"""
    import re

    robot = loopdyn.load("flight-simulator")
    write_assembly(robot.description, tmp_path)
    for f in (tmp_path / "legs").glob("*.urdf"):
        text = re.sub(r'lower="-0\.[0-9]+" upper="0\.[0-9]+"', 'lower="-10" upper="10"',
                      f.read_text(encoding="utf-8"))
        f.write_text(text.replace('lower="1.55" upper="2.35', 'lower="0.5" upper="5.35'),
                     encoding="utf-8")
    wide = loopdyn.load(tmp_path / "assembly.json")
    assert [recognise(leg).architecture for leg in wide.legs] == ["UPS"] * 6
    t = np.linspace(0.0, 6.0, 301)
    s = t / t[-1]
    yaw = 4.6 * (35 * s**4 - 84 * s**5 + 70 * s**6 - 20 * s**7)  # smooth start and stop
    traj = loopdyn.Trajectory(t, np.tile(wide.home.p, (len(t), 1)),
                              np.column_stack([np.zeros_like(t), np.zeros_like(t), yaw]))
    fast = loopdyn.inverse_trajectory(wide, traj, max_condition=None)
    ref = loopdyn.inverse_trajectory(wide, traj, method="textbook",
                                     max_condition=None)
    assert fast.theta[:, :, 5].max() > np.pi + 0.2  # past half a turn
    np.testing.assert_allclose(fast.theta, ref.theta, atol=1e-10)
    assert np.abs(fast.efforts - ref.efforts).max() < REL * np.abs(ref.efforts).max()
    # a trajectory that starts past half a turn: its first sample as reached from home
    k = int(np.argmax(yaw > 3.5))
    late = loopdyn.Trajectory(t[k:], traj.xyz[k:], traj.rpy[k:])
    fast = loopdyn.inverse_trajectory(wide, late, max_condition=None)
    ref = loopdyn.inverse_trajectory(wide, late, method="textbook",
                                     max_condition=None)
    np.testing.assert_allclose(fast.theta, ref.theta, atol=1e-10)


def test_closed_form_ik_equals_newton(shipped: loopdyn.ParallelRobot) -> None:
    robot = shipped
    rng = np.random.default_rng(8)
    for _ in range(25):
        pose = loopdyn.Pose.from_xyz_rpy(
            robot.home.p + rng.uniform(-0.04, 0.04, 3) * robot.length, rng.uniform(-0.1, 0.1, 3))
        theta = loopdyn.solve_legs(robot, pose)  # Newton with continuation from home
        for leg, q in zip(robot.legs, theta):
            cf = recognise(leg)
            X6 = robot.tip_target(leg, pose) * cf.joint6_from_tip
            qc, ok = cf.solve_one(np.array(X6.rotation), np.array(X6.translation))
            assert ok and np.abs(qc - q).max() < 1e-11


def test_chunks_give_the_same_answer(robots) -> None:
    robot = robots["seed-sru"]
    traj = _short("seed-sru", robot, 50)
    whole = inverse_chunks(robot, traj)[0]
    pieces = inverse_chunks(robot, traj, chunk=7)[0]
    np.testing.assert_allclose(pieces, whole, rtol=1e-14, atol=1e-14 * np.abs(whole).max())


def test_batched_errors_name_the_sample(robots) -> None:
    robot = robots["flight-simulator"]
    t = np.arange(7) * 0.1
    xyz = np.column_stack([np.zeros(7), np.zeros(7), 1.7 + 0.1 * np.arange(7)])
    traj = loopdyn.Trajectory(t, xyz, np.zeros((7, 3)), *(np.zeros((7, 3)),) * 4,
                              source="poses.csv")
    with pytest.raises(loopdyn.JointLimitError, match=r"poses.csv: sample 6 \(t=0.5 s\)"):
        loopdyn.inverse_trajectory(robot, traj)
    far = replace(traj, xyz=xyz * np.array([1, 1, 3.0]))
    with pytest.raises((loopdyn.WorkspaceError, loopdyn.JointLimitError), match="sample"):
        loopdyn.inverse_trajectory(robot, far)


def test_efforts_equal_the_lagrange_multiplier_solution(robots) -> None:
    """Pinocchio's closed-loop tree, solved for actuator efforts and the 36 constraint
    forces by Lagrange multipliers ([S J_cᵀ][u; λ] = RNEA), gives the batched efforts."""
    from tree_model import KKTInverse, build_tree

    for name, robot in robots.items():
        traj = _short(name, robot, 25)
        fast = loopdyn.inverse_trajectory(robot, traj)
        kkt = KKTInverse(build_tree(robot), robot)
        for i in range(0, 25, 4):
            pose = loopdyn.Pose.from_xyz_rpy(traj.xyz[i], traj.rpy[i])
            u = kkt.efforts(pose, traj.omega[i], traj.v[i], traj.domega[i], traj.a[i],
                            fast.theta[i])
            assert np.abs(u - fast.efforts[i]).max() < 1e-10 * np.abs(fast.efforts).max()


def test_inverse_stream_one_sample_at_a_time_equals_batched(robots) -> None:
    """The control-loop path (leg joints followed sample to sample on the combined model)
    gives the batched efforts, with a wrench too."""
    from loopdyn.dynamics.combined import InverseStream

    for name, robot in robots.items():
        traj = _short(name, robot, 60)
        w = np.array([5.0, -3.0, 8.0, 0.5, -0.2, 0.1]) * robot.mass
        ref = loopdyn.inverse_trajectory(robot, traj, wrench=w).efforts
        stream = InverseStream(robot)
        got = np.array([stream.step(loopdyn.Pose.from_xyz_rpy(traj.xyz[i], traj.rpy[i]),
                                    traj.omega[i], traj.v[i], traj.domega[i], traj.a[i],
                                    wrench=w) for i in range(len(traj))])
        assert np.abs(got - ref).max() < 1e-10 * np.abs(ref).max()
