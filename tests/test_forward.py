"""Forward dynamics and simulation (Eq. 12.32): independent checks.

The shipped robots are open-loop unstable under their holding efforts (a platform on
force- or torque-controlled legs has negative geometric stiffness): linearised at home
the fastest mode grows like exp(λt) with λ ≈ 3.7 /s (flight-simulator), 6.6 /s
(seed-sru) and 9.0 /s (servo-rus), see ``test_open_loop_growth_rates``. Over 3 s that
amplifies any error, round-off included, by about 8e4, 5e8 and 6e11: the round trips
below are run over horizons where the amplified integrator error stays below 1e-6.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import simpson
from tree_model import (
    actuation_vector,
    build_tree,
    constrained_forward,
    platform_acceleration,
    tree_state,
)

import loopdyn
from loopdyn.cli import main
from loopdyn.description.parametric import load_parametric
from loopdyn.description.shipped import shipped_text
from loopdyn.dynamics.parallel import (
    PlatformState,
    forward_dynamics,
    inverse_dynamics,
    platform_twist,
)
from loopdyn.io.csvfiles import Efforts, efforts_text, read_trajectory, trajectory_text
from loopdyn.samples import sample_trajectory
from loopdyn.simulation import simulate
from loopdyn.simulator import Simulator


def _exact_efforts(robot: loopdyn.ParallelRobot, name: str):
    """φ(t) of the sample trajectory, by inverse dynamics at any time t."""
    last = [robot.home, robot.theta_home]

    def phi(t: float) -> np.ndarray:
        s = sample_trajectory(name, robot.home, times=[t])
        pose = loopdyn.Pose.from_xyz_rpy(s.xyz[0], s.rpy[0])
        theta = loopdyn.solve_legs(robot, pose, previous=last[0], guess=last[1])
        last[:] = [pose, theta]
        state = PlatformState(pose, s.omega[0], s.v[0], s.domega[0], s.a[0])
        return inverse_dynamics(robot, state, theta, method="recursive")[0]

    return phi


class _Chebyshev:
    """A piecewise Chebyshev interpolant of a smooth vector function of time: degree
    ``n`` on each piece between ``breaks``, through the function's values at the
    Chebyshev points of the second kind (ends included), evaluated in barycentric form.
    ``f(times (m,)) -> (m, k)`` gives the values, all nodes at once in increasing time."""

    def __init__(self, f: Callable[[np.ndarray], np.ndarray], breaks: np.ndarray,
                 n: int = 16) -> None:
        j = np.arange(n + 1)
        self.x = -np.cos(j * np.pi / n)  # on [-1, 1], increasing
        self.w = (-1.0) ** j
        self.w[[0, -1]] *= 0.5
        self.breaks = np.asarray(breaks, dtype=float)
        a, b = self.breaks[:-1, None], self.breaks[1:, None]
        self.nodes = a + (b - a) * (self.x + 1) / 2
        self.values = np.asarray(f(self.nodes.ravel()), dtype=float).reshape(
            *self.nodes.shape, -1)

    def __call__(self, t: float) -> np.ndarray:
        k = int(np.clip(np.searchsorted(self.breaks, t, side="right") - 1,
                        0, len(self.nodes) - 1))
        d = t - self.nodes[k]
        if np.any(d == 0.0):
            return self.values[k][int(np.argmax(d == 0.0))].copy()
        c = self.w / d
        return c @ self.values[k] / c.sum()


def _breaks(horizon: float) -> np.ndarray:
    """Pieces of 0.2 s, one ending at t = 1 s, where the sample trajectories' ramp ends
    (their fourth derivative jumps there, so no piece may straddle it)."""
    return np.union1d(np.linspace(0.0, 1.0, 6),
                      np.linspace(1.0, horizon, round((horizon - 1.0) / 0.2) + 1))


EFFORTS_HORIZON = 3.0  # [s]: the longest run that uses them
_EFFORTS: dict[str, _Chebyshev] = {}


def _efforts(robot: loopdyn.ParallelRobot, name: str) -> _Chebyshev:
    """φ(t) of the shipped robot's sample trajectory over [0, 3 s], interpolated to
    round-off: an adaptive run needs thousands of φ(t), each an inverse kinematics and
    an inverse dynamics (``_exact_efforts``); this takes loopdyn's batched inverse
    dynamics at the 255 nodes (15 pieces of degree 16), once per robot and session, and
    checks the interpolant against ``_exact_efforts`` (the one-sample path) between
    nodes, twice on each piece (near an end, where a Chebyshev interpolant's error
    peaks, and near the middle): measured 2e-15 to 1e-14 of the largest effort, 1e-12
    asserted."""
    if name not in _EFFORTS:
        def batched(ts: np.ndarray) -> np.ndarray:
            times, back = np.unique(ts, return_inverse=True)
            run = loopdyn.inverse_trajectory(
                robot, sample_trajectory(name, robot.home, times=times), method="recursive")
            return run.efforts[back]

        fit = _Chebyshev(batched, _breaks(EFFORTS_HORIZON))
        scale = np.abs(fit.values).max()
        x, m = fit.nodes, fit.nodes.shape[1] // 2
        probes = np.sort(np.concatenate([(x[:, 0] + x[:, 1]) / 2,
                                         (x[:, m] + x[:, m + 1]) / 2]))
        exact = _exact_efforts(robot, name)
        worst = max(np.abs(fit(t) - exact(t)).max() for t in probes)
        assert worst < 1e-12 * scale, worst / scale
        _EFFORTS[name] = fit
    return _EFFORTS[name]


def _pose_errors(sim: loopdyn.Trajectory, ref: loopdyn.Trajectory) -> tuple[float, float]:
    pos = np.abs(sim.xyz - ref.xyz).max()
    rot = max(np.linalg.norm(pin.log3(loopdyn.Pose.from_xyz_rpy(a, ra).R.T
                                      @ loopdyn.Pose.from_xyz_rpy(b, rb).R))
              for a, ra, b, rb in zip(sim.xyz, sim.rpy, ref.xyz, ref.rpy))
    return float(pos), float(rot)


@pytest.mark.slow
@pytest.mark.parametrize("name, horizon, rtol", [("flight-simulator", 3.0, 1e-10),
                                                  ("seed-sru", 3.0, 1e-12),
                                                  ("servo-rus", 2.5, 1e-12)])
def test_round_trip_simulate_of_inverse(robots, name: str, horizon: float, rtol: float) -> None:
    robot = robots[name]
    ref = sample_trajectory(name, robot.home, duration=horizon, rate=100.0)
    sim = simulate(robot, _efforts(robot, name), t_span=(0.0, horizon), t_out=ref.t,
                   rtol=rtol, atol=rtol * 1e-2)
    assert sim.stopped is None
    pos, rot = _pose_errors(sim.trajectory, ref)
    assert pos < 1e-6 and rot < 1e-6, (pos, rot)
    assert sim.closure_error < 1e-12  # loops hold by construction


@pytest.mark.slow
def test_round_trip_over_3_s_with_a_stabilising_loop(robots) -> None:
    """servo-rus over the full 3 s, where its open-loop growth (9.0 /s) amplifies
    round-off by 6e11: exact feed-forward efforts (``_efforts``, to round-off) plus a PD
    loop on the actuated joints toward loopdyn's own reference joints. The loop only
    stabilises: if inverse and forward dynamics agree, its efforts stay negligible next
    to the feed-forward ones (measured: 3e-11 of them, against 1e-9 asserted), and the
    pose comes back to 1e-6 (measured: 8e-15 m and 1e-13 rad).

    The integrator tolerance (rtol 1e-10) is what bounds the loop's efforts, and the
    loop's gains make the steps short: measured 3e-11 at rtol 1e-10 (14,500 model
    evaluations) and 8e-13 at rtol 1e-12 (29,400), both far below the 1e-9 that a
    mismatch between the inverse and the forward model must stay under."""
    name = "servo-rus"
    robot = robots[name]
    horizon = EFFORTS_HORIZON
    ref = sample_trajectory(name, robot.home, duration=horizon, rate=100.0)
    inv = loopdyn.inverse_trajectory(robot, ref)
    ff = _efforts(robot, name)
    fine = sample_trajectory(name, robot.home, duration=horizon, rate=2000.0)
    joints = loopdyn.inverse_trajectory(robot, fine)
    from scipy.interpolate import CubicSpline

    q_ref = CubicSpline(joints.t, joints.q, axis=0)
    qd_ref = CubicSpline(joints.t, joints.qd, axis=0)
    theta = loopdyn.solve_legs(robot, robot.home)
    M = loopdyn.sample_dynamics(robot, PlatformState.at_rest(robot.home), theta).M
    wn = 40.0  # [rad/s], well above the 9 /s of the open-loop mode
    Kp, Kd = wn ** 2 * M, 2.0 * wn * M

    def pd(t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        return Kp @ (q_ref(t) - q) + Kd @ (qd_ref(t) - qd)

    sim = simulate(robot, ff, t_span=(0.0, horizon), t_out=ref.t, controller=pd,
                   rtol=1e-10, atol=1e-12)
    assert sim.stopped is None
    pos, rot = _pose_errors(sim.trajectory, ref)
    assert pos < 1e-6 and rot < 1e-6, (pos, rot)
    # the loop's efforts along the run (at the output times)
    u = np.array([pd(t, q, qd) for t, q, qd in zip(ref.t, sim.q, sim.qd)])
    assert np.abs(u).max() < 1e-9 * np.abs(inv.efforts).max(), np.abs(u).max()


def test_round_trip_through_effort_samples(robots, tmp_path: Path) -> None:
    """The CLI path: efforts sampled at 1 kHz, cubic spline between samples."""
    robot = robots["flight-simulator"]
    ref = sample_trajectory("flight-simulator", robot.home, duration=3.0, rate=1000.0)
    inv = loopdyn.inverse_trajectory(robot, ref, method="recursive")
    sim = simulate(robot, Efforts(inv.t, inv.efforts), t_out=ref.t[::50], rtol=1e-10,
                   atol=1e-12)
    pos, rot = _pose_errors(sim.trajectory, replace(ref, t=ref.t[::50], xyz=ref.xyz[::50],
                                                    rpy=ref.rpy[::50], omega=None, v=None,
                                                    domega=None, a=None))
    assert pos < 1e-6 and rot < 1e-6, (pos, rot)
    np.testing.assert_allclose(sim.q, inv.q[::50], atol=1e-6)


def _random_state(robot: loopdyn.ParallelRobot, rng: np.random.Generator) -> PlatformState:
    L = robot.length
    pose = loopdyn.Pose.from_xyz_rpy(robot.home.p + rng.uniform(-0.02, 0.02, 3) * L,
                                     rng.uniform(-0.04, 0.04, 3))
    return PlatformState(pose, rng.normal(size=3) * 0.2, rng.normal(size=3) * 0.2 * L,
                         rng.normal(size=3), rng.normal(size=3) * L)


def test_forward_matches_pinocchio_constrained_dynamics(shipped: loopdyn.ParallelRobot) -> None:
    robot = shipped
    rng = np.random.default_rng(3)
    tree = build_tree(robot)
    phi_hold = inverse_dynamics(robot, PlatformState.at_rest(robot.home), robot.theta_home)[0]
    for _ in range(4):
        s = _random_state(robot, rng)
        theta = loopdyn.solve_legs(robot, s.pose)
        phi = phi_hold * (1 + 0.2 * rng.normal(size=6))
        wrench = rng.normal(size=6) * robot.mass
        t, _ = platform_twist(robot, s)
        tdot, motion, _, _ = forward_dynamics(robot, s.pose, t, theta, phi, wrench=wrench)
        q, v = tree_state(tree, s.pose, s.omega, s.v, theta, motion.theta_d)
        tau = actuation_vector(robot, tree, phi, v)
        # the wrench enters the tree as a generalized force on the free flyer (local frame)
        r = s.pose.R @ (robot.declared_com - robot.com)
        f, m = wrench[:3], wrench[3:] + np.cross(r, wrench[:3])
        c = s.pose.R @ robot.com
        m_origin = m + np.cross(c, f)
        tau[:6] += np.concatenate([s.pose.R.T @ f, s.pose.R.T @ m_origin])
        ddq = constrained_forward(tree, q, v, tau)
        dw, a = platform_acceleration(s.pose, s.omega, s.v, ddq[:6])
        ref = PlatformState(s.pose, s.omega, s.v, dw, a)
        _, tdot_ref = platform_twist(robot, ref)
        assert np.abs(tdot - tdot_ref).max() < 1e-8 * np.abs(tdot_ref).max()
        np.testing.assert_allclose(motion.theta_dd.ravel(), ddq[6:],
                                   atol=1e-8 * np.abs(ddq[6:]).max())


def test_forward_then_inverse_returns_the_efforts(shipped: loopdyn.ParallelRobot) -> None:
    robot = shipped
    rng = np.random.default_rng(4)
    for _ in range(5):
        s = _random_state(robot, rng)
        theta = loopdyn.solve_legs(robot, s.pose)
        phi = rng.normal(size=6) * np.abs(
            inverse_dynamics(robot, PlatformState.at_rest(robot.home), robot.theta_home)[0])
        t, _ = platform_twist(robot, s)
        tdot, _, _, _ = forward_dynamics(robot, s.pose, t, theta, phi)
        from loopdyn.dynamics.parallel import platform_state_from_twist
        back = inverse_dynamics(robot, platform_state_from_twist(robot, s.pose, t, tdot), theta,
                                method="textbook")[0]
        assert np.abs(back - phi).max() < 1e-10 * np.abs(phi).max()


def _energy(robot: loopdyn.ParallelRobot, traj: loopdyn.Trajectory, theta: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(kinetic, potential, leg joint rates) along a simulated trajectory, computed from
    the platform state and Pinocchio's leg energies."""
    kin, pot, rates = [], [], []
    for i in range(len(traj)):
        pose = loopdyn.Pose.from_xyz_rpy(traj.xyz[i], traj.rpy[i])
        s = PlatformState(pose, traj.omega[i], traj.v[i], traj.domega[i], traj.a[i])
        t, _ = platform_twist(robot, s)
        jac = loopdyn.jacobians(robot, theta[i])
        th_d = np.einsum("jab,b->ja", jac.J_inv, t)
        c = robot.com_world(pose)
        k = 0.5 * t[:3] @ robot.inertia_world(pose) @ t[:3] + 0.5 * robot.mass * t[3:] @ t[3:]
        p = -robot.mass * robot.gravity @ c
        for leg, q, qd in zip(robot.legs, theta[i], th_d):
            lk, lp = leg.energy(q, qd)
            k, p = k + lk, p + lp
        kin.append(k)
        pot.append(p)
        rates.append(th_d)
    return np.array(kin), np.array(pot), np.array(rates)


@pytest.mark.parametrize("damped", [False, True])
def test_energy_balance_of_a_simulated_run(damped: bool) -> None:
    """Work of the actuators = change of kinetic + potential energy (+ dissipated)."""
    text = shipped_text("seed-sru")
    if not damped:
        text = text.replace("actuator_damping = 0.5", "actuator_damping = 0.0")
    else:
        text = text.replace("[leg]\n", "[leg]\npassive_damping = 0.2\n")
    robot = loopdyn.load(load_parametric("e.toml", text=text))
    phi0 = inverse_dynamics(robot, PlatformState.at_rest(robot.home), robot.theta_home)[0]
    gains = np.array([0.05, -0.04, 0.03, 0.06, -0.05, 0.02])

    def phi(t: float) -> np.ndarray:
        return phi0 * (1 + gains * np.sin(2 * np.pi * 1.5 * t + np.arange(6)))

    t_out = np.linspace(0.0, 0.4, 801)  # open loop: the platform sags within a second
    sim = simulate(robot, phi, t_span=(0.0, 0.4), t_out=t_out, rtol=1e-12, atol=1e-14)
    assert sim.stopped is None
    kin, pot, rates = _energy(robot, sim.trajectory, sim.theta)
    power_act = np.einsum("ij,ij->i", np.array([phi(t) for t in t_out]), sim.qd)
    damping = np.array([leg.damping for leg in robot.legs])
    power_diss = np.einsum("jk,ijk->i", damping, rates**2)
    work = simpson(power_act, x=t_out)
    lost = simpson(power_diss, x=t_out)
    change = (kin[-1] + pot[-1]) - (kin[0] + pot[0])
    scale = max(abs(work), abs(kin).max())
    assert abs(work - lost - change) < 1e-7 * scale, (work, lost, change)
    if damped:
        assert lost > 1e-4 * scale  # the check would see a missing dissipation term
    else:
        assert lost == 0.0


def test_open_loop_growth_rates(robots) -> None:
    """The instability the round trips contend with, measured on the linearised model."""
    for name, expected in (("flight-simulator", 3.7), ("seed-sru", 6.6), ("servo-rus", 9.0)):
        robot = robots[name]
        phi0 = inverse_dynamics(robot, PlatformState.at_rest(robot.home), robot.theta_home)[0]
        sim = Simulator(robot, lambda t: phi0, None, None)
        y0 = sim.state_from(robot.home, np.zeros(3), np.zeros(3))

        def f(x: np.ndarray) -> np.ndarray:
            y = y0.copy()
            y[0:3] += x[0:3]
            y[3:7] = pin.Quaternion(pin.exp3(x[3:6]) @ robot.home.R).coeffs()
            y[7:13] = x[6:12]
            d = sim.derivative(0.0, y)
            return np.concatenate([x[9:12], x[6:9], d[7:13]])

        h = 1e-7
        A = np.column_stack([(f(h * e) - f(-h * e)) / (2 * h) for e in np.eye(12)])
        growth = np.linalg.eigvals(A).real.max()
        assert f(np.zeros(12)) == pytest.approx(np.zeros(12), abs=1e-9)  # home is static
        assert growth == pytest.approx(expected, abs=0.1)


def test_rk4_converges_to_the_adaptive_solution(robots) -> None:
    robot = robots["flight-simulator"]
    phi = _efforts(robot, "flight-simulator")
    t_out = np.linspace(0.0, 1.0, 11)
    ref = simulate(robot, phi, t_span=(0, 1.0), t_out=t_out, rtol=1e-11, atol=1e-13)
    errs = []
    for dt in (0.02, 0.01):
        run = simulate(robot, phi, t_span=(0, 1.0), t_out=t_out, integrator="rk4", dt=dt)
        errs.append(np.abs(run.trajectory.xyz - ref.trajectory.xyz).max())
    assert errs[1] < 1e-6
    assert 10 < errs[0] / errs[1] < 25  # fourth order: 16 for half the step


def _wide(text: str) -> str:
    return text.replace("stroke = [1.55, 2.35]", "stroke = [0.5, 4.0]")


def test_joint_limit_event_time_matches_the_crossing() -> None:
    """The run stops when a leg reaches its stroke end: the same time at which an
    unlimited robot's leg crosses that length."""
    robot = loopdyn.load("flight-simulator")
    wide = loopdyn.load(load_parametric("w.toml", text=_wide(shipped_text("flight-simulator"))))
    phi0 = inverse_dynamics(robot, PlatformState.at_rest(robot.home), robot.theta_home)[0]
    push = phi0 * np.array([1.3, 1.25, 1.3, 1.28, 1.3, 1.27])
    stopped = simulate(robot, lambda t: push, t_span=(0, 2.0), t_out=np.linspace(0, 2, 201),
                       rtol=1e-11, atol=1e-13)
    assert isinstance(stopped.stopped, loopdyn.JointLimitError)
    free = simulate(wide, lambda t: push, t_span=(0, stopped.t_end + 0.05),
                    t_out=np.linspace(0, stopped.t_end + 0.05, 2001), rtol=1e-11, atol=1e-13,
                    max_condition=None)
    q_max = free.q.max(axis=1)
    k = int(np.argmax(q_max > 2.35))
    t_cross = np.interp(2.35, q_max[k - 1:k + 1], free.trajectory.t[k - 1:k + 1])
    assert stopped.t_end == pytest.approx(t_cross, abs=1e-5)
    assert stopped.trajectory.t[-1] <= stopped.t_end


def test_cli_simulate_round_trip_and_events(tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    robot = loopdyn.load("flight-simulator")
    ref = sample_trajectory("flight-simulator", robot.home, duration=1.0, rate=1000.0)
    traj = tmp_path / "traj.csv"
    traj.write_text(trajectory_text(ref))
    eff = tmp_path / "eff.csv"
    assert main(["inverse", "flight-simulator", str(traj), "-o", str(eff), "--quiet"]) == 0
    out = tmp_path / "sim.csv"
    assert main(["simulate", "flight-simulator", str(eff), "-o", str(out), "--quiet",
                 "--rate", "50", "--rtol", "1e-10", "--atol", "1e-12"]) == 0
    got = read_trajectory(out)
    assert got.has_derivatives and len(got) == 51
    header = out.read_text().splitlines()[0].split(",")
    assert header[-12:] == [f"q{i}" for i in range(1, 7)] + [f"qd{i}" for i in range(1, 7)]
    idx = np.searchsorted(ref.t, got.t - 1e-12)
    assert np.abs(got.xyz - ref.xyz[idx]).max() < 1e-6
    np.testing.assert_allclose(got.a, ref.a[idx], atol=1e-4)
    # an event: 30 % more force than holding pushes a leg to its stroke end
    phi0 = inverse_dynamics(robot, PlatformState.at_rest(robot.home), robot.theta_home)[0]
    t = np.linspace(0, 2, 21)
    push = tmp_path / "push.csv"
    push.write_text(efforts_text(t, np.tile(phi0 * 1.3, (len(t), 1))))
    out2 = tmp_path / "pushed.csv"
    assert main(["simulate", "flight-simulator", str(push), "-o", str(out2), "--quiet"]) == 2
    line = capsys.readouterr().err.strip()
    assert len(line.splitlines()) == 1
    assert "push.csv" in line and "t=0.5" in line and "slide reached its limit 2.35" in line
    assert not out2.exists()
    assert main(["simulate", "flight-simulator", str(push), "-o", str(out2), "--quiet",
                 "--keep-partial"]) == 2
    capsys.readouterr()
    part = read_trajectory(out2)
    assert part.t[-1] <= 0.56 and len(part) == 6


def test_cli_simulate_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    eff = tmp_path / "eff.csv"
    eff.write_text("t,f1,f2,f3,f4,f5,f6\n0,1,1,1,1,1,1\n0,1,1,1,1,1,1\n")
    out = tmp_path / "sim.csv"
    assert main(["simulate", "flight-simulator", str(eff), "-o", str(out)]) == 2
    line = capsys.readouterr().err.strip()
    assert "eff.csv" in line and "line 3" in line and not out.exists()
    eff.write_text("t,f1,f2,f3,f4,f5\n0,1,1,1,1,1\n1,1,1,1,1,1\n")
    assert main(["simulate", "flight-simulator", str(eff), "-o", str(out)]) == 2
    assert "f6" in capsys.readouterr().err and not out.exists()
    eff.write_text("t,f1,f2,f3,f4,f5,f6\n0,1,1,1,1,1,1\n1,1,1,1,1,1,1\n")
    assert main(["simulate", "servo-rus", str(eff), "-o", str(out), "--start", "0", "0", "0.3",
                 "0", "0", "0"]) == 2
    assert "cannot reach" in capsys.readouterr().err and not out.exists()


def test_combined_model_evaluation_equals_the_reference(shipped: loopdyn.ParallelRobot) -> None:
    """What the simulator evaluates (all legs in one Pinocchio model) against
    forward_dynamics leg by leg, with an external wrench; and its all-legs Newton IK."""
    from loopdyn.dynamics.combined import CombinedDynamics

    robot = shipped
    comb = CombinedDynamics(robot)
    rng = np.random.default_rng(12)
    for _ in range(4):
        s = _random_state(robot, rng)
        theta = loopdyn.solve_legs(robot, s.pose)
        guess = theta + rng.normal(size=(6, 6)) * 1e-3
        np.testing.assert_allclose(comb.solve_legs(s.pose, guess), theta, atol=1e-12)
        phi = rng.normal(size=6) * robot.mass * 10
        w = rng.normal(size=6) * robot.mass
        t, _ = platform_twist(robot, s)
        ref = forward_dynamics(robot, s.pose, t, theta, phi, wrench=w)[0]
        got = comb.forward(s.pose, t, theta, phi, robot.wrench_at_com(s.pose.R, w))[0]
        assert np.abs(got - ref).max() < 1e-11 * np.abs(ref).max()
