"""Shipped robots and their files under urdf/, kinematics round trips, conventions."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import loopdyn
from loopdyn.description.assembly import write_assembly
from loopdyn.description.shipped import SHIPPED, shipped_text
from loopdyn.io.csvfiles import Trajectory, read_trajectory, trajectory_text
from loopdyn.io.derivatives import with_derivatives
from loopdyn.samples import sample_trajectory
from loopdyn.spatial import Pose, euler_rate_matrix, rotation_from_rpy, rpy_from_rotation

REPO = Path(__file__).resolve().parent.parent


NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def assert_same_text(shipped: str, generated: str) -> None:
    """The same text, its numbers equal to 1e-12 (the generator's last bits depend on
    the machine's floating-point libraries: -0.0 on one, -1.1e-17 on another)."""
    assert NUMBER.split(shipped) == NUMBER.split(generated)
    a = np.array([float(x) for x in NUMBER.findall(shipped)])
    b = np.array([float(x) for x in NUMBER.findall(generated)])
    assert a.shape == b.shape
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", SHIPPED)
def test_urdf_folder_is_what_the_generator_writes(name: str, tmp_path: Path) -> None:
    folder = REPO / "urdf" / name
    assert (folder / "robot.toml").read_text() == shipped_text(name)
    robot = loopdyn.load(name)
    write_assembly(robot.description, tmp_path)
    assert_same_text((folder / "assembly.json").read_text(),
                     (tmp_path / "assembly.json").read_text())
    for urdf in (tmp_path / "legs").glob("*.urdf"):
        assert_same_text((folder / "legs" / urdf.name).read_text(), urdf.read_text())
    assert_same_text((folder / "trajectory.csv").read_text(),
                     trajectory_text(sample_trajectory(name, robot.home)))


@pytest.mark.parametrize("name", SHIPPED)
def test_every_robot_argument_form_loads_the_same_robot(name: str) -> None:
    by_name = loopdyn.load(name)
    for arg in (REPO / "urdf" / name / "robot.toml", REPO / "urdf" / name / "assembly.json"):
        other = loopdyn.load(arg)
        assert other.mass == pytest.approx(by_name.mass, rel=1e-14)
        np.testing.assert_allclose(other.theta_home, by_name.theta_home, atol=1e-14)


@pytest.mark.parametrize("name", SHIPPED)
def test_sample_trajectory_starts_at_home_at_rest(name: str) -> None:
    robot = loopdyn.load(name)
    traj = read_trajectory(REPO / "urdf" / name / "trajectory.csv")
    assert traj.has_derivatives and traj.t[-1] >= 3.0
    np.testing.assert_allclose(traj.xyz[0], robot.home.p, atol=1e-15)
    for arr in (traj.omega, traj.v, traj.domega, traj.a):
        assert np.abs(arr[0]).max() < 1e-12
    # it mixes heave, surge and roll/pitch/yaw
    span = np.ptp(np.column_stack([traj.xyz, traj.rpy]), axis=0)
    assert span[0] > 0 and span[2] > 0 and np.all(span[3:] > 0)


def test_sample_derivatives_are_the_time_derivatives() -> None:
    """The shipped derivative group against central differences of the pose channels."""
    robot = loopdyn.load("flight-simulator")
    # samples 3000, 12000 and 19000 of a 10 kHz run and their neighbours (the same times
    # as rate=10000.0, without the other 19,991 samples)
    times = np.array([[k - 1, k, k + 1] for k in (3000, 12000, 19000)]).ravel() / 10000.0
    fine = sample_trajectory("flight-simulator", robot.home, times=times)
    h = 1e-4
    for i in (1, 4, 7):
        v_fd = (fine.xyz[i + 1] - fine.xyz[i - 1]) / (2 * h)
        np.testing.assert_allclose(fine.v[i], v_fd, atol=1e-6)
        R0, R1 = rotation_from_rpy(fine.rpy[i - 1]), rotation_from_rpy(fine.rpy[i + 1])
        w_fd = pin.log3(R1 @ R0.T) / (2 * h)
        np.testing.assert_allclose(fine.omega[i], w_fd, atol=1e-6)
        dw_fd = (fine.omega[i + 1] - fine.omega[i - 1]) / (2 * h)
        np.testing.assert_allclose(fine.domega[i], dw_fd, atol=1e-5)


def test_rpy_convention_matches_pinocchio_and_urdf() -> None:
    rng = np.random.default_rng(1)
    for _ in range(20):
        rpy = rng.uniform(-1.5, 1.5, 3)
        R = rotation_from_rpy(rpy)
        np.testing.assert_allclose(R, pin.rpy.rpyToMatrix(*rpy), atol=1e-15)
        Rz = pin.exp3(np.array([0, 0, rpy[2]]))
        Ry = pin.exp3(np.array([0, rpy[1], 0]))
        Rx = pin.exp3(np.array([rpy[0], 0, 0]))
        np.testing.assert_allclose(R, Rz @ Ry @ Rx, atol=1e-15)
        np.testing.assert_allclose(rpy_from_rotation(R), rpy, atol=1e-12)
        # E maps rpy rates to the world angular velocity: dR/dt R^T = skew(omega)
        rd, h = rng.normal(size=3), 1e-6
        dR = (rotation_from_rpy(rpy + h * rd) - rotation_from_rpy(rpy - h * rd)) / (2 * h)
        W = dR @ R.T
        np.testing.assert_allclose(euler_rate_matrix(rpy) @ rd, [W[2, 1], W[0, 2], W[1, 0]],
                                   atol=1e-8)


def test_spline_fit_is_exact_for_cubic_motion() -> None:
    t = np.linspace(0.0, 2.0, 21)
    c = np.array([[0.1, -0.2, 0.05], [0.3, 0.1, -0.4], [-0.2, 0.25, 0.1]])  # per axis
    xyz = c[0] * t[:, None] + c[1] * t[:, None] ** 2 + c[2] * t[:, None] ** 3
    rpy = np.zeros_like(xyz)
    rpy[:, 2] = 0.1 * t**3  # yaw only: omega = (0, 0, yaw rate)
    traj = with_derivatives(Trajectory(t, xyz, rpy))
    np.testing.assert_allclose(traj.v, c[0] + 2 * c[1] * t[:, None] + 3 * c[2] * t[:, None] ** 2,
                               atol=1e-12)
    np.testing.assert_allclose(traj.a, 2 * c[1] + 6 * c[2] * t[:, None], atol=1e-11)
    np.testing.assert_allclose(traj.omega[:, 2], 0.3 * t**2, atol=1e-12)
    np.testing.assert_allclose(traj.domega[:, 2], 0.6 * t, atol=1e-11)


def test_forward_kinematics_inverts_inverse_kinematics(shipped: loopdyn.ParallelRobot) -> None:
    robot = shipped
    rng = np.random.default_rng(7)
    for _ in range(3):
        pose = Pose.from_xyz_rpy(robot.home.p + rng.uniform(-0.03, 0.03, 3) * robot.length,
                                 rng.uniform(-0.05, 0.05, 3))
        theta = loopdyn.solve_legs(robot, pose)
        for leg, q in zip(robot.legs, theta):  # every loop closes
            residual = leg.closure_error(q, robot.tip_target(leg, pose))
            assert np.linalg.norm(residual) < 1e-11
        q_act = theta[np.arange(6), [leg.k for leg in robot.legs]]
        found, theta_fk = loopdyn.forward_kinematics(robot, q_act)
        np.testing.assert_allclose(found.p, pose.p, atol=1e-10)
        np.testing.assert_allclose(found.R, pose.R, atol=1e-10)
        np.testing.assert_allclose(theta_fk, theta, atol=1e-9)


def test_assembly_branch_is_followed_from_q_home(shipped: loopdyn.ParallelRobot) -> None:
    """Along the sample trajectory no joint jumps: the branch of q_home is kept."""
    robot = shipped
    name = robot.name
    traj = sample_trajectory(name, robot.home, duration=2.0)
    result = loopdyn.inverse_trajectory(robot, traj)
    steps = np.abs(np.diff(result.theta, axis=0)).max()
    assert steps < 0.05
    np.testing.assert_allclose(result.theta[0], robot.theta_home, atol=1e-12)
