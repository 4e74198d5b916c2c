"""The Stewart closed forms inside the compiled mechanism engine
(loopdyn.mechanism.closed_legs): found on any mechanism whose legs are six-joint chains
welded to a free platform that the task drives, they give the chain's start of each
sample's closure solve. Checked against the general core: the closed-form joints close
the mechanism's own loops and are its reference closure solve's (Newton from home,
kinematics.solve_positions); the engine's efforts and joints with them are those
without them to the closure tolerance; and they are found exactly where they apply."""

from __future__ import annotations

import numpy as np
import pytest

import loopdyn
from loopdyn.mechanism import kinematics as kin
from loopdyn.mechanism.closed_legs import closed_legs
from loopdyn.mechanism.fast import inverse_trajectory_fast
from loopdyn.mechanism.model import Task, build
from loopdyn.mechanism.stewart import stewart_spec


def _motion(robot, n: int = 60):
    """The task's samples of a motion that shifts and turns the platform, with rates."""
    t = np.linspace(0.0, 1.0, n)
    s = 0.5 * (1 - np.cos(np.pi * t))
    sd = 0.5 * np.pi * np.sin(np.pi * t)
    sdd = 0.5 * np.pi**2 * np.cos(np.pi * t)
    step = np.concatenate([0.05 * robot.length * np.array([1.0, -0.6, 0.8]),
                           [0.04, -0.03, 0.06]])
    u = np.concatenate([robot.home.p, robot.home.rpy]) + np.outer(s, step)
    ud, udd = np.outer(sd, step), np.outer(sdd, step)
    # the task's rates are (v, ω) world axes: ω from the rpy rates
    from loopdyn.spatial import euler_rate_matrix, euler_rate_matrix_dot

    w = np.array([euler_rate_matrix(x) @ y for x, y in zip(u[:, 3:], ud[:, 3:])])
    wd = np.array([euler_rate_matrix(x) @ z + euler_rate_matrix_dot(x, y) @ y
                   for x, y, z in zip(u[:, 3:], ud[:, 3:], udd[:, 3:])])
    return t, u, np.concatenate([ud[:, :3], w], 1), np.concatenate([udd[:, :3], wd], 1)


@pytest.mark.parametrize("name, architecture", [("flight-simulator", "UPS"),
                                                ("servo-rus", "RUS"), ("seed-sru", "SRU")])
def test_the_closed_forms_are_the_mechanisms_closure(name: str, architecture: str) -> None:
    asm = loopdyn.load(name, task="platform")
    mech = asm.mech
    legs = closed_legs(mech, asm.q_home)
    assert legs is not None and legs.count == 6
    assert {args[0] for _, args in legs.legs} == {architecture}
    t, u, ud, udd = _motion(loopdyn.load(name))
    guess = legs.guess(u, asm.q_home)
    assert np.all(np.isfinite(guess))
    s = kin.Scratch.of(mech)
    q = np.array(asm.q_home, dtype=float)
    for i in (0, 25, 59):
        q_i = q.copy()
        q_i[legs.q_at] = guess[i]
        # they close the loops and meet the task ...
        assert np.abs(kin.residual(mech, s, q_i)).max() < 1e-12
        assert np.abs(kin.coordinate_error(mech, s, q_i, u[i])).max() < 1e-12
        # ... and are the reference's closure solve, from home
        ref, err, _ = kin.solve_positions(mech, s, q, u[i])
        assert err < 1e-12
        assert np.abs(ref[legs.q_at[7:]] - guess[i, 7:]).max() < 1e-9
    with_cf = inverse_trajectory_fast(mech, t, u, ud, udd, q_start=asm.q_home)
    without = inverse_trajectory_fast(mech, t, u, ud, udd, q_start=asm.q_home,
                                      closed_forms=False)
    scale = np.abs(without.phi).max()
    assert np.abs(with_cf.phi - without.phi).max() < 1e-10 * scale
    assert np.abs(with_cf.q - without.q).max() < 1e-10
    np.testing.assert_allclose(with_cf.condition, without.condition, rtol=1e-9)
    # the Stewart engine's efforts on the same motion: the same to 1e-9 of the largest
    robot = loopdyn.load(name)
    traj = loopdyn.Trajectory(t, u[:, :3], u[:, 3:], omega=ud[:, 3:], v=ud[:, :3],
                              domega=udd[:, 3:], a=udd[:, :3])
    stewart = loopdyn.inverse_trajectory(robot, traj, condition=False).efforts
    assert np.abs(with_cf.phi - stewart).max() < 1e-9 * scale


def test_the_closed_forms_are_found_only_where_they_apply() -> None:
    """Not without a task, nor with a task that leaves the platform's pose partly free,
    nor for a leg whose joints another closure also holds."""
    robot = loopdyn.load("flight-simulator")
    spec = stewart_spec(robot)
    q_home = spec.q_guess
    assert closed_legs(build(spec), q_home).count == 6
    spec.task = None
    spec.actuated = list(spec.actuated)
    assert closed_legs(build(spec), q_home) is None  # joint coordinates: no platform pose
    spec = stewart_spec(robot)
    spec.task = Task("platform", "xyz")
    spec.actuated = spec.actuated[:3]
    assert closed_legs(build(spec), q_home) is None  # the rotation not given
    spec = stewart_spec(robot)  # a second closure on leg 1's last body: not its own
    first = spec.closures[0]
    spec.closures.append(type(first)("point", first.frame_a, first.frame_b))
    mech = build(spec)
    legs = closed_legs(mech, q_home)
    assert legs.count == 5
    assert mech.model.idx_qs[2] not in set(legs.q_at.tolist())  # leg 1: left to Newton


def test_quaternions_of_many_rotations_are_pinocchios() -> None:
    """spatial.quaternions_from_rotations (the platform's, for all samples at once) is
    Pinocchio's quaternion up to its sign, to round-off, also at half turns."""
    import pinocchio as pin

    from loopdyn.spatial import quaternions_from_rotations

    rng = np.random.default_rng(7)
    R = [pin.Quaternion(*rng.normal(size=4)).normalized().matrix() for _ in range(500)]
    R += [np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0]),
          np.eye(3), pin.rpy.rpyToMatrix(np.pi - 1e-9, 0.3, -2.0)]
    q = quaternions_from_rotations(np.array(R))
    for Ri, qi in zip(R, q):
        ref = pin.Quaternion(Ri).coeffs()
        assert min(np.abs(qi - ref).max(), np.abs(qi + ref).max()) < 1e-14
