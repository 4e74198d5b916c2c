"""Time-optimal retiming (issue 23, item 1; loopdyn.retime): the fastest traversal of a
path within the ratings, checked by the Stewart engine's own inverse dynamics of the
retimed motion (a different engine from the one the retiming used), and against the
fastest uniform time-scaling of the path."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from helpers import assert_refused

import loopdyn
from loopdyn.cli import main

SERVO = Path(__file__).resolve().parents[1] / "urdf" / "servo-rus" / "trajectory.csv"


def _fractions(efforts: Path, robot) -> tuple[np.ndarray, np.ndarray]:
    """Per sample the largest |effort| / rating and |rate| / rating of a Stewart
    efforts file (t, f1..f6, q1..q6, qd1..qd6)."""
    rows = np.loadtxt(efforts, delimiter=",", skiprows=1)
    f, qd = rows[:, 1:7], rows[:, 13:19]
    effort = np.array([leg.effort_limit[leg.k] for leg in robot.legs])
    rate = np.array([leg.velocity_limit[leg.k] for leg in robot.legs])
    return np.abs(f / effort).max(axis=1), np.abs(qd / rate).max(axis=1)


def test_the_retimed_servo_path_keeps_the_ratings_and_beats_uniform_scaling(
        tmp_path: Path) -> None:
    """The servo platform's sample path (4 s as given) retimed: the Stewart engine's
    efforts and rates along the retimed motion stay within the ratings to 1e-6 and
    touch one within 1e-2 on most samples (measured 86 %; within 1e-3: 14 %, the
    grid's 2000 points leave the samples between them short of the bound); the motion is faster than the
    fastest uniform time-scaling of the given trajectory that keeps the ratings."""
    out, eff = tmp_path / "fast.csv", tmp_path / "e.csv"
    assert main(["retime", "servo-rus", str(SERVO), "-o", str(out), "--quiet"]) == 0
    assert main(["inverse", "servo-rus", str(out), "-o", str(eff), "--quiet"]) == 0
    robot = loopdyn.load("servo-rus")
    frac, rates = _fractions(eff, robot)
    worst = np.maximum(frac, rates)
    assert worst.max() <= 1 + 1e-6
    assert np.mean(worst > 1 - 1e-2) > 0.8, np.mean(worst > 1 - 1e-2)
    duration = float(np.loadtxt(out, delimiter=",", skiprows=1)[-1, 0])
    # the given motion, scaled uniformly: rates scale by k, the efforts' motion terms
    # by k² (gravity not): the largest k that keeps every sample within the ratings
    given = tmp_path / "given.csv"
    assert main(["inverse", "servo-rus", str(SERVO), "-o", str(given), "--quiet"]) == 0
    rows = np.loadtxt(SERVO, delimiter=",", skiprows=1)
    _, r0 = _fractions(given, robot)
    k_rate = 1.0 / r0.max()  # the rates alone bound k from above
    assert duration < rows[-1, 0] / k_rate


@pytest.mark.parametrize("argv, words", [
    (["--rating", "f1=-3"], "--rating"),
    (["--max-rate", "q=1"], "not a coordinate of the path (x, y, z, roll, pitch, yaw)"),
    (["--max-rate", "x=0"], "not a positive number"),
    (["--max-acceleration", "x=1,x=2"], "given twice"),
    (["--max-acceleration", "x"], "NAME=VALUE"),
])
def test_bad_options_are_one_line(tmp_path: Path, capsys, argv, words) -> None:
    out = tmp_path / "x.csv"
    line = assert_refused(capsys, ["retime", "servo-rus", str(SERVO), "-o", str(out),
                                   *argv], out)
    assert words in line


def test_a_path_with_a_repeated_point_is_refused(tmp_path: Path, capsys) -> None:
    rows = np.loadtxt(SERVO, delimiter=",", skiprows=1)[:20, :7]
    rows[5, 1:] = rows[4, 1:]
    path = tmp_path / "p.csv"
    np.savetxt(path, rows, delimiter=",", comments="", fmt="%.17g",
               header="t,x,y,z,roll,pitch,yaw")
    out = tmp_path / "x.csv"
    line = assert_refused(capsys, ["retime", "servo-rus", str(path), "-o", str(out)], out)
    assert "are the same" in line


def test_a_path_the_actuators_cannot_hold_is_named(tmp_path: Path, capsys) -> None:
    """The five-bar of example-parallel-robots weighs far more than its 1 N m motors
    hold: refused in one line naming where on the path and which motor."""
    folder = Path(__file__).resolve().parent / "data" / "example-parallel-robots"
    out = tmp_path / "x.csv"
    line = assert_refused(capsys, ["retime", str(folder / "5bar_linkage" / "robot.urdf"),
                                   str(folder / "5bar_linkage" / "motors.csv"), "-o",
                                   str(out)], out)
    assert "held still at s = 0 of the path, 'mot" in line and "past its rating 1" in line


def test_an_open_chain_is_toppras_own_torque_constraint(tmp_path: Path) -> None:
    """A UR5 (example-robot-data) as a mechanism without closures, its six joints
    actuated (150 and 28 N m), along a joint-space path: loopdyn's retiming is TOPP-RA's
    own JointTorqueConstraint fed Pinocchio's RNEA on the same grid: the path speeds
    agree to 1e-10 of the largest (measured 2e-15), the durations to 1e-10."""
    import json

    import pinocchio as pin
    import toppra
    from test_real_urdf import _ur5_urdf

    from loopdyn.limits import rated_mechanism
    from loopdyn.retime import retime

    urdf = _ur5_urdf()
    joints = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
              "wrist_2_joint", "wrist_3_joint"]
    spec = tmp_path / "ur5.json"
    spec.write_text(json.dumps({"format": "loopdyn-mechanism/1", "name": "ur5",
                                "urdf": str(urdf), "closures": [], "actuated": joints}))
    asm = loopdyn.load(spec)
    tau = np.array([150.0, 150.0, 150.0, 28.0, 28.0, 28.0])
    asm = asm.with_mechanism(rated_mechanism(asm.mech, [(k, tau[k], 1e6) for k in range(6)]))
    qa, qb = np.array([0.0, -1.2, 1.0, -1.0, -1.5, 0.0]), np.array([1.2, -0.5, 2.0, -2.0,
                                                                     -0.8, 1.0])
    x = np.linspace(0.0, 1.0, 60)
    u = qa + np.outer(x, qb - qa) + np.outer(np.sin(np.pi * x), [0.3, 0.2, -0.2, 0.1, 0.3,
                                                                 -0.4])
    ours = retime(asm, u)
    model = pin.buildModelFromUrdf(str(urdf))
    data = model.createData()
    step = np.linalg.norm(np.diff(u, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(step)])
    s = s / s[-1]  # (as retime parameterizes the path: the chord length)
    torque = toppra.constraint.JointTorqueConstraint(
        lambda q, qd, qdd: pin.rnea(model, data, q, qd, qdd), np.column_stack([-tau, tau]),
        np.zeros(6), discretization_scheme=toppra.constraint.DiscretizationType.Interpolation)
    algo = toppra.algorithm.TOPPRA([torque], toppra.SplineInterpolator(s, u),
                                   gridpoints=ours.s, solver_wrapper="seidel")
    sd = algo.compute_parameterization(0.0, 0.0)[1]
    assert np.abs(sd - ours.sd).max() < 1e-10 * sd.max()
    assert abs(algo.compute_trajectory(0.0, 0.0).duration - ours.duration) < 1e-10


def test_the_flight_simulator_beats_every_uniform_time_scaling(tmp_path: Path) -> None:
    """The flight simulator's sample path (4 s as given) retimed: within the ratings
    on the Stewart engine (1e-6), and shorter than the given trajectory sped up
    uniformly by the largest factor that keeps its efforts and rates within the
    ratings (found by bisection on the Stewart engine: the rates scale by k, the
    accelerations by k²)."""
    import dataclasses

    traj = SERVO.parents[1] / "flight-simulator" / "trajectory.csv"
    out, eff = tmp_path / "fast.csv", tmp_path / "e.csv"
    assert main(["retime", "flight-simulator", str(traj), "-o", str(out), "--quiet"]) == 0
    assert main(["inverse", "flight-simulator", str(out), "-o", str(eff), "--quiet"]) == 0
    robot = loopdyn.load("flight-simulator")
    frac, rates = _fractions(eff, robot)
    assert max(frac.max(), rates.max()) <= 1 + 1e-6
    duration = float(np.loadtxt(out, delimiter=",", skiprows=1)[-1, 0])
    given = loopdyn.read_trajectory(traj)
    effort = np.array([leg.effort_limit[leg.k] for leg in robot.legs])
    rate = np.array([leg.velocity_limit[leg.k] for leg in robot.legs])

    def fits(k: float) -> bool:
        fast = dataclasses.replace(given, t=given.t / k, omega=given.omega * k,
                                   v=given.v * k, domega=given.domega * k * k,
                                   a=given.a * k * k)
        res = loopdyn.inverse(robot, fast)
        return bool(np.all(np.abs(res.efforts) <= effort) and np.all(np.abs(res.qd) <= rate))

    lo, hi = 1.0, 20.0
    assert fits(lo) and not fits(hi)
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if fits(mid) else (lo, mid)
    assert duration < given.t[-1] / lo, (duration, given.t[-1] / lo)


def test_the_coordinates_own_bounds_are_kept(tmp_path: Path) -> None:
    """--max-rate and --max-acceleration on the servo platform's z and yaw: the retimed
    motion keeps them (to 1e-6) and the ratings too, touches the acceleration bound, and
    takes longer than without them."""
    out, free = tmp_path / "bounded.csv", tmp_path / "free.csv"
    assert main(["retime", "servo-rus", str(SERVO), "-o", str(free), "--quiet"]) == 0
    assert main(["retime", "servo-rus", str(SERVO), "-o", str(out), "--quiet",
                 "--max-rate", "z=0.05,yaw=0.5", "--max-acceleration", "z=0.5"]) == 0
    head = out.read_text().split("\n", 1)[0].split(",")
    rows = np.loadtxt(out, delimiter=",", skiprows=1)
    vz, wz, az = (rows[:, head.index(c)] for c in ("vz", "wz", "az"))
    assert np.abs(vz).max() <= 0.05 * (1 + 1e-6) and np.abs(wz).max() <= 0.5 * (1 + 1e-6)
    assert 0.5 * (1 - 1e-2) < np.abs(az).max() <= 0.5 * (1 + 1e-6)
    assert rows[-1, 0] > np.loadtxt(free, delimiter=",", skiprows=1)[-1, 0]
    eff = tmp_path / "e.csv"
    assert main(["inverse", "servo-rus", str(out), "-o", str(eff), "--quiet"]) == 0
    frac, rates = _fractions(eff, loopdyn.load("servo-rus"))
    assert max(frac.max(), rates.max()) <= 1 + 1e-6


def test_a_delta_beats_its_uniform_time_scaling() -> None:
    """The Delta of the tests (MJCF, task xyz, its rods' free spins), 5 N m and 10 rad/s
    motors, the first half of its benchmark path (out to where it turns back): the
    retimed motion keeps the ratings (the engine's inverse of its samples, 1e-6), touches
    one within 1e-2 on most samples, and is faster than the given motion sped up
    uniformly as far as the ratings allow."""
    import sys

    sys.path.insert(0, str(SERVO.parents[2] / "scripts"))
    import bench_mechanism as b

    from loopdyn.limits import rated_mechanism
    from loopdyn.mechanism.fast import inverse_trajectory_fast
    from loopdyn.model.assembled import Assembled
    from loopdyn.retime import _fractions, _ratings, retime

    mech, t, u, ud, udd, q0 = b.model_case("delta", 400)
    mech = rated_mechanism(mech, [(k, 5.0, 10.0) for k in range(3)])
    asm = Assembled(mech, q0, np.zeros(0))
    t, u, ud, udd = t[:200], u[:200], ud[:200], udd[:200]
    out = retime(asm, u)
    frac, rates = _fractions(asm, out, _ratings(mech, 3), None)
    worst = np.maximum(frac, rates)
    assert worst.max() <= 1 + 1e-6 and np.mean(worst > 1 - 1e-2) > 0.8

    def fits(k: float) -> bool:
        res = inverse_trajectory_fast(mech, t / k, u, ud * k, udd * k * k, q_start=q0)
        return bool(np.all(np.abs(res.phi * mech.gear) <= 5.0)
                    and np.all(np.abs(res.v[:, mech.act_v]) <= 10.0))

    lo, hi = 1.0, 100.0
    assert fits(lo) and not fits(hi)
    for _ in range(25):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if fits(mid) else (lo, mid)
    assert out.duration < t[-1] / lo, (out.duration, t[-1] / lo)


def test_given_end_speeds_are_kept(tmp_path: Path) -> None:
    """--start-speed and --end-speed on the flight simulator's path: the retimed
    motion's first and last samples move along the path at those speeds (the chord
    length's: ‖u̇‖ of x y z and ω, to 1e-3; measured 5e-4), the ratings hold on the
    Stewart engine (1e-6), and the motion is shorter than from rest to rest."""
    traj = SERVO.parents[1] / "flight-simulator" / "trajectory.csv"
    rest, moving, eff = tmp_path / "rest.csv", tmp_path / "moving.csv", tmp_path / "e.csv"
    assert main(["retime", "flight-simulator", str(traj), "-o", str(rest), "--quiet"]) == 0
    assert main(["retime", "flight-simulator", str(traj), "-o", str(moving), "--quiet",
                 "--start-speed", "0.2", "--end-speed", "0.1"]) == 0
    rows = np.loadtxt(moving, delimiter=",", skiprows=1)
    speed = np.linalg.norm(rows[:, 7:13], axis=1)
    assert speed[0] == pytest.approx(0.2, rel=1e-3)
    assert speed[-1] == pytest.approx(0.1, rel=1e-3)
    assert rows[-1, 0] < np.loadtxt(rest, delimiter=",", skiprows=1)[-1, 0]
    assert main(["inverse", "flight-simulator", str(moving), "-o", str(eff), "--quiet"]) == 0
    frac, rates = _fractions(eff, loopdyn.load("flight-simulator"))
    assert max(frac.max(), rates.max()) <= 1 + 1e-6


def test_coulomb_friction_counts_against_the_ratings(tmp_path: Path) -> None:
    """The Delta (task xyz) with 1 N m of Coulomb friction on each motor (MJCF
    frictionloss) and 5 N m, 10 rad/s ratings: the retimed motion keeps rigid-body
    efforts plus the friction that inverse writes (its <name>.friction) within the
    ratings (1e-6), within 1e-2 of one on most samples (measured 73 %: while it slows
    down, the friction that helps is not counted on, as at rest inverse smooths it to
    nothing), and takes longer than the same Delta without friction (measured 0.132 s
    against 0.115 s), whose retimed motion would pass them by 5 % (measured 20 %)."""
    import sys

    sys.path.insert(0, str(SERVO.parents[2] / "scripts"))
    import dataclasses

    import bench_mechanism as b

    from loopdyn.limits import mechanism_friction, rated_mechanism
    from loopdyn.mechanism.fast import inverse_trajectory_fast
    from loopdyn.model.assembled import Assembled
    from loopdyn.retime import retime

    mech, t, u, ud, udd, q0 = b.model_case("delta", 400)
    mech = rated_mechanism(mech, [(k, 5.0, 10.0) for k in range(3)])
    friction = np.zeros(mech.nv)
    friction[mech.act_v] = 1.0
    rough = dataclasses.replace(mech, friction=friction)
    plain = retime(Assembled(mech, q0, np.zeros(0)), u[:200])
    out = retime(Assembled(rough, q0, np.zeros(0)), u[:200])
    assert out.duration > plain.duration * 1.02
    res = inverse_trajectory_fast(rough, out.t, out.u, out.ud, out.udd, q_start=q0)
    total = (res.phi + mechanism_friction(rough, res.q, res.v)) * rough.gear
    worst = np.maximum(np.abs(total) / 5.0, np.abs(res.v[:, rough.act_v]) / 10.0)
    assert worst.max() <= 1 + 1e-6
    assert np.mean(worst.max(axis=1) > 1 - 1e-2) > 0.6
    # the motion retimed without the friction would pass the ratings with it
    res = inverse_trajectory_fast(rough, plain.t, plain.u, plain.ud, plain.udd, q_start=q0)
    total = (res.phi + mechanism_friction(rough, res.q, res.v)) * rough.gear
    assert np.abs(total).max() > 5.0 * 1.05
