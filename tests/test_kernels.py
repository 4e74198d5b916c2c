"""The compiled kernels against Pinocchio and NumPy: each quantity they compute by hand
(forward kinematics, joint screws, leg Jacobians at C_M and their drift, the all-legs
Newton step, the closed forms, 6×6 inverses, rotation logarithms) is compared with the
same quantity from an independent implementation."""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

import numba
import numpy as np
import pinocchio as pin
import pytest
from helpers import random_pose
from test_closed_loop import perturbed_description
from test_real_urdf import Arm, _ur5_urdf, _write_assembly

import loopdyn
from loopdyn.dynamics import compiled, kernels
from loopdyn.dynamics.batched import batched_robot
from loopdyn.dynamics.combined import CombinedDynamics
from loopdyn.samples import sample_trajectory
from loopdyn.spatial import rotation_from_rpy


def _robots(tmp_path: Path) -> list[loopdyn.ParallelRobot]:
    """Shipped, perturbed (no symmetry left) and UR5-legged robots."""
    robots = [loopdyn.load(n) for n in ("flight-simulator", "seed-sru", "servo-rus")]
    robots.append(loopdyn.load(perturbed_description("servo-rus", seed=11)))
    urdf = _ur5_urdf()
    robots.append(loopdyn.load(_write_assembly(tmp_path, urdf.read_text(encoding="utf-8"),
                                               Arm(urdf))))
    return robots


@pytest.fixture(scope="module")
def robots(tmp_path_factory: pytest.TempPathFactory) -> list[loopdyn.ParallelRobot]:
    return _robots(tmp_path_factory.mktemp("kernels"))


def _state(robot, rng):
    pose = random_pose(robot, rng, size=0.01, angle=0.03)
    theta = loopdyn.solve_legs(robot, pose)
    return pose, theta


def test_jacobians_and_drift_equal_pinocchio(robots, rng) -> None:
    """J_J at C_M and the drift J̇_J θ̇_J against Pinocchio's frame Jacobian and classical
    acceleration of the C_M frame, leg by leg on the legs' own models."""
    from loopdyn.dynamics.combined import CombinedDynamics

    for robot in robots:
        comb = CombinedDynamics(robot)  # (kernels.state_kinematics, its arrays packed)
        for _ in range(3):
            pose, theta = _state(robot, rng)
            tw = rng.normal(size=6)
            tw_dot = rng.normal(size=6)
            J, J_inv, T, th_d, th_dd = comb.kinematics(pose, theta, tw, tw_dot)
            for j, leg in enumerate(robot.legs):
                J_ref = leg.jacobian(theta[j])
                assert np.abs(J[j] - J_ref).max() < 1e-13 * max(1.0, np.abs(J_ref).max())
                np.testing.assert_allclose(J_inv[j] @ J_ref, np.eye(6), atol=1e-10)
                # θ̈ = J⁻¹(ṫ − J̇θ̇): the drift from Pinocchio gives back ṫ
                drift = leg.drift(theta[j], th_d[j])
                np.testing.assert_allclose(J_ref @ th_dd[j] + drift, tw_dot, atol=1e-9)
                np.testing.assert_allclose(J_ref @ th_d[j], tw, atol=1e-11)
            # T from the actuated rows of J_J⁻¹ (Eq. 12.21)
            T_inv = np.array([np.linalg.inv(leg.jacobian(theta[j]))[leg.k]
                              for j, leg in enumerate(robot.legs)])
            np.testing.assert_allclose(T @ T_inv, np.eye(6), atol=1e-9)


def test_tip_poses_equal_pinocchio_forward_kinematics(robots, rng) -> None:
    for robot in robots:
        a = compiled.LegArrays(robot)
        theta = robot.theta_home + rng.normal(size=(6, 6)) * 0.05
        S, tR, tp = np.empty((6, 6, 6)), np.empty((6, 3, 3)), np.empty((6, 3))
        kernels.leg_screws(*a.geometry[:4], theta, S, a.tipR, a.tipp, tR, tp)
        for j, leg in enumerate(robot.legs):
            ref = leg.tip_pose(theta[j])
            np.testing.assert_allclose(tR[j], ref.rotation, atol=1e-14)
            np.testing.assert_allclose(tp[j], ref.translation, atol=1e-13)


def test_newton_closes_the_loops(robots, rng) -> None:
    """The compiled all-legs Newton from a perturbed guess reaches the leg joints of
    loopdyn.solve_legs (Pinocchio Newton leg by leg) to round-off."""
    for robot in robots:
        comb = CombinedDynamics(robot)
        for _ in range(3):
            pose, theta = _state(robot, rng)
            got = comb.solve_legs(pose, theta + rng.normal(size=(6, 6)) * 1e-3)
            assert got is not None
            np.testing.assert_allclose(got, theta, atol=1e-12)
            closure = comb.closure(pose.R[None], pose.p[None], got[None])
            assert closure < 1e-14
        assert comb.solve_legs(loopdyn.Pose(robot.home.p + [0, 0, 10.0], robot.home.R),
                               robot.theta_home) is None  # out of reach: no convergence


def test_compiled_closed_forms_equal_newtons_method(rng) -> None:
    """The closed forms (written once, compiled) against the leg's own Newton solve on
    Pinocchio's kinematics (the reference), both builds of the kernels, on legs with no
    symmetry left."""
    for name in ("flight-simulator", "seed-sru", "servo-rus"):
        robot = loopdyn.load(perturbed_description(name, seed=3))
        b = batched_robot(robot)
        n = 60
        rpy = robot.home.rpy + 0.04 * rng.normal(size=(n, 3))
        R = rotation_from_rpy(rpy)
        p = robot.home.p + 0.01 * robot.length * rng.normal(size=(n, 3))
        for j, (leg, args) in enumerate(zip(robot.legs, b.closed_args)):
            assert args is not None
            for build in (n, None):  # ahead of time (if built), then the JIT
                q, ok = np.empty((n, 6)), np.empty(n, dtype=bool)
                compiled.closed_form_leg(*args, R, p, q, ok, 0, n, n=build)
                assert ok.all()
                for i in range(0, n, 6):
                    target = robot.tip_target(leg, loopdyn.Pose(p[i], R[i]))
                    ref, res, _ = leg.solve_ik(target, robot.theta_home[j], tol=1e-13)
                    assert res < 1e-12
                    np.testing.assert_allclose(q[i], ref, atol=1e-11)


def test_results_do_not_depend_on_the_number_of_threads(rng) -> None:
    robot = loopdyn.load("servo-rus")
    traj = sample_trajectory("servo-rus", robot.home, times=np.linspace(0.0, 2.0, 700))
    two = loopdyn.inverse_trajectory(robot, traj)
    threads = numba.get_num_threads()
    assert threads >= 2 or (os.cpu_count() or 1) < 2
    numba.set_num_threads(1)  # the kernels' threads and rneaInParallel's
    try:
        one = loopdyn.inverse_trajectory(robot, traj)
    finally:
        numba.set_num_threads(threads)
    assert np.array_equal(one.efforts, two.efforts)
    assert np.array_equal(one.theta, two.theta)


def test_small_algebra(rng) -> None:
    W = np.empty((6, 12))
    out = np.empty((6, 6))
    for _ in range(50):
        A = rng.normal(size=(6, 6)) + 3 * np.eye(6)
        assert kernels.inv6(A, out, W)
        np.testing.assert_allclose(out, np.linalg.inv(A), rtol=1e-12, atol=1e-12)
    A = rng.normal(size=(6, 6))
    A[4] = 2 * A[1]  # singular
    A[4, 0] = 2 * A[1, 0]
    assert not kernels.inv6(np.where(np.arange(6)[:, None] == 5, 0.0, A), out, W)
    assert not kernels.inv6(np.full((6, 6), np.nan), out, W)
    v = np.empty(3)
    for angle in (0.0, 1e-9, 1e-5, 0.3, 2.0, np.pi - 1e-2, np.pi - 1e-3, np.pi - 1e-4,
                  np.pi - 1e-5, np.pi - 1.01e-6, np.pi - 1e-8, np.pi):
        for _ in range(20):
            u = rng.normal(size=3)
            u /= np.linalg.norm(u)
            R = pin.exp3(angle * u)
            kernels._log3(R, v)
            if angle < np.pi - 1e-7:
                np.testing.assert_allclose(v, angle * u, rtol=0, atol=1e-12)
            else:  # at π the sign of the axis is not defined: the rotation is
                np.testing.assert_allclose(pin.exp3(v), R, rtol=0, atol=1e-12)


def test_a_forked_child_runs_after_the_parent_used_its_threads(tmp_path: Path) -> None:
    """Thread pools do not survive fork (GNU OpenMP's hangs): a child forked after the
    parent ran the batched path computes the same efforts, on one thread."""
    robot = loopdyn.load("servo-rus")
    traj = sample_trajectory("servo-rus", robot.home, times=np.linspace(0.0, 1.0, 400))
    ref = loopdyn.inverse_trajectory(robot, traj).efforts
    out = tmp_path / "child.npy"
    pid = os.fork()
    if pid == 0:  # the child: exit code 0 only if it got the same answer
        code = 1
        try:
            np.save(out, loopdyn.inverse_trajectory(robot, traj).efforts)
            code = 0
        finally:
            os._exit(code)
    deadline = 60.0
    import time

    start = time.monotonic()
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            break
        if time.monotonic() - start > deadline:
            os.kill(pid, 9)
            os.waitpid(pid, 0)
            pytest.fail("the forked child hung")
        time.sleep(0.05)
    assert os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0
    assert np.array_equal(np.load(out), ref)


def test_non_finite_input_is_refused_not_crashed() -> None:
    robot = loopdyn.load("flight-simulator")
    comb = CombinedDynamics(robot)
    bad = loopdyn.Pose.trusted(np.array([np.nan, 0.0, 1.0]), np.eye(3))
    assert comb.solve_legs(bad, robot.theta_home) is None
    out = np.empty(3)
    kernels._log3(np.full((3, 3), np.nan), out)
    assert np.isnan(out).all()
    theta = np.full((1, 6, 6), np.nan)
    assert comb.closure(np.eye(3)[None], np.zeros((1, 3)), theta) == np.inf


def test_the_ahead_of_time_build_exists_where_it_can_be_made() -> None:
    """The install compiles the inverse kernels ahead of time (setup.py); on a machine
    with a C compiler and numba.pycc it must have worked, else warm runs pay numba's
    start-up without anyone noticing."""
    import importlib.util
    import shutil

    from loopdyn.dynamics import aot

    if importlib.util.find_spec("numba.pycc") is None:
        pytest.skip("this numba has no numba.pycc: every run uses the JIT")
    if shutil.which("cc") is None and shutil.which("gcc") is None:
        pytest.skip("no C compiler: every run uses the JIT")
    for unit in aot.UNITS:  # the Stewart inverse kernels, the mechanism engine's
        module = compiled.aot_module(unit)
        assert module is not None, (
            f"no {unit.package}.{aot.unit_module_name(unit)} module: reinstall loopdyn "
            f"(pip install -e .) to build it for this {unit.source.name}")
        assert all(hasattr(module, name) for name in unit.exported)


def test_the_jit_kernels_an_install_caches_are_those_the_runs_compile(monkeypatch) -> None:
    """An editable install caches numba's JIT build of the Stewart kernels for the
    argument types in aot (the simulator's included): they must be the only ones an
    inverse and a simulate on each architecture compile, else the install's cache
    misses and the first run compiles after all."""
    from loopdyn.dynamics import aot
    from loopdyn.io.csvfiles import Efforts

    monkeypatch.setenv("LOOPDYN_JIT", "1")
    for name in ("flight-simulator", "seed-sru", "servo-rus"):
        robot = loopdyn.load(name)
        res = loopdyn.inverse_trajectory(robot, sample_trajectory(name, robot.home,
                                                                  duration=0.1))
        loopdyn.simulate(robot, Efforts(res.t, res.efforts))
    for name, args in aot.INVERSE.jit_arguments().items():
        assert [tuple(s) for s in getattr(kernels, name).signatures] == [args], name


def test_the_mechanism_build_takes_the_arguments_the_engine_passes(monkeypatch) -> None:
    """The signatures the mechanism kernels are built with ahead of time
    (aot.TREE_ARGUMENTS) are the numba types of what the batched engine and the stream
    pass them (recorded, not compiled: the recorders compute nothing)."""
    from types import SimpleNamespace

    from test_mechanism import fourbar

    from loopdyn.dynamics import aot
    from loopdyn.errors import SingularConfigurationError
    from loopdyn.mechanism import fast
    from loopdyn.mechanism import kinematics as kin
    from loopdyn.mechanism.loading import Assembled
    from loopdyn.mechanism.model import build
    from loopdyn.mechanism.stream import MechanismStream

    seen: dict[str, set] = {"chain": set(), "efforts": set(), "modes": set()}

    def chain(*args):
        seen["chain"].add(tuple(numba.typeof(x) for x in args))
        return args[-2]  # every sample done

    def efforts(*args):
        seen["efforts"].add(tuple(numba.typeof(x) for x in args))

    def modes(*args):
        seen["modes"].add(tuple(numba.typeof(x) for x in args))
        args[-2][:] = 1.0  # κ
        args[-1][:] = 1  # the same mode

    monkeypatch.setattr(fast, "kernels", lambda n=None: SimpleNamespace(
        chain=chain, efforts=efforts, modes=modes))
    mech = build(fourbar())
    q0, _ = kin.assemble(mech, u=np.array([0.5]))
    u = np.full((3, 1), 0.5)
    with np.errstate(all="ignore"), contextlib.suppress(SingularConfigurationError):
        # (the recorders compute nothing: the conditioning rule may refuse what they leave)
        fast.inverse_trajectory_fast(mech, np.linspace(0.0, 0.1, 3), u, 0 * u, 0 * u,
                                     q_start=q0)
    stream = MechanismStream(Assembled(mech, q0, np.zeros(0)))
    for name, args in (("chain", stream._chain_args), ("efforts", stream._chain_args)):
        seen[name].add(tuple(numba.typeof(x) for x in args))
    with np.errstate(all="ignore"), contextlib.suppress(SingularConfigurationError):
        stream.step(0.0, u[0], 0 * u[0], 0 * u[0])  # (its modes call)
    built = aot.tree_signatures()
    for name in aot.TREE_ARGUMENTS:
        assert seen[name] == {tuple(built[name].args)}, name


def test_ahead_of_time_and_jit_builds_give_the_same_efforts(monkeypatch, rng) -> None:
    """One source, two builds: the efforts of a perturbed robot of each architecture
    agree to round-off between the module built at install and numba's JIT."""
    if compiled.aot_module() is None:
        pytest.skip("no ahead-of-time build here (see the test above)")
    for name in ("flight-simulator", "seed-sru", "servo-rus"):
        robot = loopdyn.load(perturbed_description(name, seed=5))
        traj = sample_trajectory(name, robot.home, duration=0.5)
        monkeypatch.delenv("LOOPDYN_JIT", raising=False)
        assert compiled.is_jit(compiled.kernel("batch_efforts", len(traj))) is False
        a = loopdyn.inverse_trajectory(robot, traj)
        monkeypatch.setenv("LOOPDYN_JIT", "1")
        assert compiled.is_jit(compiled.kernel("batch_efforts", len(traj)))
        b = loopdyn.inverse_trajectory(robot, traj)
        scale = np.abs(b.efforts).max()
        np.testing.assert_allclose(a.efforts, b.efforts, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(a.theta, b.theta, rtol=0, atol=1e-12)


def test_numba_cache_is_dropped_when_any_file_of_a_unit_changes(tmp_path: Path) -> None:
    """numba's cache tracks a kernel's own file only, though its machine code holds the
    helpers it calls from the unit's other files: aot.fresh_jit_cache drops the unit's
    cache files (and only the unit's) when any of its files changed since they were
    written, and keeps them otherwise."""
    from loopdyn.dynamics import aot

    (tmp_path / "k.py").write_text("# entry\n")
    (tmp_path / "k_part.py").write_text("# helper\n")
    cache = tmp_path / "__pycache__"
    cache.mkdir()

    def fill() -> None:
        for name in ("k.chain-10.py311.nbi", "k.chain-10.py311.1.nbc",
                     "k_part._qr-3.py311.nbi", "other.f-1.py311.nbi"):
            (cache / name).write_text("x")

    unit = aot.Unit("pkg", tmp_path / "k.py", "pkg.k", (), dict, parts=("k_part",))
    fill()
    aot.fresh_jit_cache(unit)  # no stamp yet: built from unknown sources
    assert sorted(p.name for p in cache.glob("*.nb?")) == ["other.f-1.py311.nbi"]
    fill()
    aot.fresh_jit_cache(unit)  # unchanged: kept
    assert len(list(cache.glob("*.nb?"))) == 4
    (tmp_path / "k_part.py").write_text("# helper, edited\n")
    aot.fresh_jit_cache(unit)  # a helper edited: the entry's machine code is stale too
    assert sorted(p.name for p in cache.glob("*.nb?")) == ["other.f-1.py311.nbi"]
    assert len(list(cache.glob("k.unit-*"))) == 1


def test_the_stewart_kernels_and_their_packers_agree_on_the_buffers() -> None:
    """The packed Stewart entry points unpack their arrays by the rows of P: the
    kernels' lists of them are the Python side's (compiled), name for name."""
    from loopdyn.dynamics import kernels_base, kernels_closed_form, kernels_legs, kernels_platform

    assert kernels_base.ROBOT_SLOTS == compiled.ROBOT_SLOTS
    assert kernels_closed_form.LEG_SLOTS == compiled.LEG_SLOTS
    assert kernels_legs.KINEMATICS_SLOTS == compiled.KINEMATICS_SLOTS
    assert kernels_platform.STATE_SLOTS == compiled.STATE_SLOTS
    assert len(compiled.ROBOT_SLOTS) == kernels_legs.K_THETA == kernels_platform.S_R
