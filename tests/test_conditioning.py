"""The conditioning rule for mechanisms (loopdyn.mechanism.conditioning), the external
wrench on a mechanism, and ``--method`` on the mechanism path.

The model: a planar five-bar in the x-z plane (two motors at (∓D, 0) about y, proximal
links L1, distal links L2 meeting at the tip), written here as MJCF, whose kinematics
is closed-form: each leg's tip P = B + L1 e(α) + L2 e(ψ), e(a) = (sin a, cos a), so
that the rates of every joint per unit tip velocity are 2 × 2 solves. With the tip as
the task (``tip0:xz``), T maps (ẋ, ż) to the four joint rates; its actuated rows T_a
blow up where the two distal links are parallel (a parallel singularity: the motors
cannot hold the tip along the links' normal), at P = (0, 0.15) on the symmetric line.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from loopdyn import mechanism
from loopdyn.cli import main
from loopdyn.errors import InputError, SingularConfigurationError
from loopdyn.mechanism.dynamics import inverse_trajectory
from loopdyn.mechanism.fast import inverse_trajectory_fast
from loopdyn.mechanism.model import Task

D, L1, L2 = 0.1, 0.25, 0.3  # [m] base half-distance, proximal and distal lengths
M1, M2 = 0.3, 0.2  # [kg]
HOME = np.array([0.0, 0.35])  # [m] the tip (x, z) at home


def e(a):
    return np.array([np.sin(a), np.cos(a)])


def de(a):
    return np.array([np.cos(a), -np.sin(a)])


def leg(k: int, P: np.ndarray) -> tuple[float, float]:
    """(α, ψ): leg k's motor angle and distal link's absolute angle for tip P, the elbow
    the farther out (as at home)."""
    s = -1.0 if k == 0 else 1.0
    B = np.array([s * D, 0.0])
    d = np.linalg.norm(P - B)
    a = (L1**2 - L2**2 + d**2) / (2 * d)
    h = np.sqrt(L1**2 - a**2)
    u = (P - B) / d
    n = np.array([-u[1], u[0]])
    E = max((B + a * u + h * n, B + a * u - h * n), key=lambda x: s * x[0])
    return float(np.arctan2(*(E - B))), float(np.arctan2(*(P - E)))


def rates(k: int, P: np.ndarray) -> np.ndarray:
    """(2, 2): (α̇, ψ̇) of leg k per unit tip velocity (ẋ, ż)."""
    al, ps = leg(k, P)
    return np.linalg.inv(np.column_stack([L1 * de(al), L2 * de(ps)]))


def closed_form_T(P: np.ndarray) -> np.ndarray:
    """T (4, 2), rows motor0, elbow0, motor1, elbow1 (elbow = ψ - α)."""
    r0, r1 = rates(0, P), rates(1, P)
    return np.array([r0[0], r0[1] - r0[0], r1[0], r1[1] - r1[0]])


def closed_form_condition(P: np.ndarray) -> float:
    """κ = σ_max(T) / σ_min(T_a) (the columns are both lengths, the rows all angles: the
    scaling multiplies both by L)."""
    T = closed_form_T(P)
    sv = np.linalg.svd(T, compute_uv=False)
    sa = np.linalg.svd(T[[0, 2]], compute_uv=False)
    return sv[0] / sa[-1]


def fivebar_xml(gear: float = 1.0) -> str:
    arms = []
    for k, s in enumerate((-1.0, 1.0)):
        al, ps = leg(k, HOME)
        arms.append(f"""
    <body name="arm{k}" pos="{s * D} 0 0" axisangle="0 1 0 {al!r}">
      <joint name="motor{k}" type="hinge" axis="0 1 0"/>
      <geom type="capsule" fromto="0 0 0 0 0 {L1}" size="0.01" mass="{M1}"/>
      <body name="fore{k}" pos="0 0 {L1}" axisangle="0 1 0 {ps - al!r}">
        <joint name="elbow{k}" type="hinge" axis="0 1 0"/>
        <geom type="capsule" fromto="0 0 0 0 0 {L2}" size="0.01" mass="{M2}"/>
        <site name="tip{k}" pos="0 0 {L2}"/>
      </body>
    </body>""")
    return f"""<mujoco model="fivebar">
  <compiler angle="radian"/>
  <worldbody>{''.join(arms)}
  </worldbody>
  <equality><connect site1="tip0" site2="tip1"/></equality>
  <actuator><motor name="m0" joint="motor0" gear="{gear!r}"/><motor name="m1" joint="motor1"
    gear="{gear!r}"/></actuator>
</mujoco>"""


@pytest.fixture(scope="module")
def model_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("fivebar") / "fivebar.xml"
    path.write_text(fivebar_xml())
    return path


@pytest.fixture(scope="module")
def task_asm(model_file):
    return mechanism.load(str(model_file), task=Task("tip0", "xz"))


@pytest.fixture(scope="module")
def joint_asm(model_file):
    return mechanism.load(str(model_file))


def straight(P0, P1, n: int, duration: float = 1.0):
    """(t, u, u̇, ü): the tip at constant speed from P0 to P1."""
    t = np.linspace(0.0, duration, n)
    P0, P1 = np.asarray(P0, float), np.asarray(P1, float)
    u = P0 + np.outer(t / duration, P1 - P0)
    return t, u, np.tile((P1 - P0) / duration, (n, 1)), np.zeros((n, 2))


def test_the_model_is_the_closed_form_one(task_asm) -> None:
    """The test's own geometry is the model's: at home the joints are at zero and the
    tip where the closed form puts it."""
    from loopdyn.mechanism.kinematics import Scratch, coordinates

    s = Scratch.of(task_asm.mech)
    assert np.abs(task_asm.q_home).max() < 1e-12
    np.testing.assert_allclose(coordinates(task_asm.mech, s, task_asm.q_home), HOME,
                               atol=1e-12)


@pytest.mark.parametrize("engine", [inverse_trajectory_fast, inverse_trajectory])
def test_the_condition_number_is_the_closed_form_one(task_asm, engine) -> None:
    """Along a path that stops short of the singularity, κ at every sample is the closed
    form's (to 1e-9), and it grows toward the singularity."""
    t, u, ud, udd = straight(HOME, (0.0, 0.16), 20)
    res = engine(task_asm.mech, t, u, ud, udd, q_start=task_asm.q_home)
    expected = [closed_form_condition(P) for P in u]
    np.testing.assert_allclose(res.condition, expected, rtol=1e-9)
    assert res.condition[0] < 3 and res.condition[-1] > 20


def crossing_time(P0, P1, duration: float = 1.0) -> float:
    """When the straight path's distal links are parallel (sin(ψ0 - ψ1) = 0)."""
    def g(s):
        P = np.asarray(P0) + s * (np.asarray(P1) - np.asarray(P0))
        return np.sin(leg(0, P)[1] - leg(1, P)[1])
    return duration * brentq(g, 0.3, 0.9, xtol=1e-14)


@pytest.mark.parametrize("method", ["recursive", "textbook"])
def test_a_path_through_a_singularity_is_refused_where_it_crosses(task_asm, method) -> None:
    """A diagonal path crosses the parallel singularity between samples 30 and 31
    (counted from 1), where κ is moderate at every sample: refused, naming the crossing's time (the
    closed form's, to 1e-9 s), by both engines."""
    P1 = (0.08, 0.05)
    t, u, ud, udd = straight(HOME, P1, 41)
    t_star = crossing_time(HOME, P1)
    assert t[29] < t_star < t[30]
    with pytest.raises(SingularConfigurationError) as info:
        mechanism.inverse(task_asm, t, u, ud, udd, max_condition=None, method=method)
    assert abs(info.value.t - t_star) < 1e-9, (info.value.t, t_star)
    assert "between sample 30 and sample 31" in str(info.value)
    assert "passes through a singular configuration" in str(info.value)


def test_the_stream_refuses_the_same_crossing(task_asm) -> None:
    """One sample at a time: the step after the crossing is refused, the stream stays
    at the last good sample (its κ the closed form's) and goes on from there."""
    t, u, ud, udd = straight(HOME, (0.08, 0.05), 41)
    stream = mechanism.MechanismStream(task_asm)
    for i in range(30):
        stream.step(t[i], u[i], ud[i], udd[i])
    assert stream.condition == pytest.approx(closed_form_condition(u[29]), rel=1e-9)
    q_before = stream.q
    with pytest.raises(SingularConfigurationError):
        stream.step(t[30], u[30], ud[30], udd[30])
    assert np.array_equal(stream.q, q_before)
    stream.step(t[30] - 0.001, u[29] + 0.0005 * (u[30] - u[29]), ud[29], udd[29])


def test_max_condition_refuses_the_first_sample_beyond_it(task_asm) -> None:
    """Toward the singularity without crossing it: with --max-condition 30 the first
    sample whose closed-form κ exceeds 30 is refused, naming its time; without a bound
    the run goes through."""
    t, u, ud, udd = straight(HOME, (0.0, 0.1505), 25)
    kappa = np.array([closed_form_condition(P) for P in u])
    first = int(np.argmax(kappa > 30.0))
    assert 0 < first < 24
    with pytest.raises(SingularConfigurationError) as info:
        mechanism.inverse(task_asm, t, u, ud, udd, max_condition=30.0)
    assert info.value.t == t[first] and info.value.index == first
    assert "scaled condition number of T" in str(info.value)
    res = mechanism.inverse(task_asm, t, u, ud, udd, max_condition=None)
    assert np.all(np.isfinite(res.phi))


def test_motors_driven_through_the_singularity_are_refused(joint_asm) -> None:
    """The same crossing with the motors as coordinates (their angles from the closed
    form): the motion jumps to the other assembly mode, refused."""
    t = np.linspace(0.0, 1.0, 41)
    P = HOME + np.outer(t, np.array([0.08, 0.05]) - HOME)
    home = [leg(k, HOME)[0] for k in (0, 1)]
    u = np.array([[leg(k, p)[0] - home[k] for k in (0, 1)] for p in P])
    ud = np.gradient(u, t, axis=0)
    with pytest.raises(SingularConfigurationError) as info:
        mechanism.inverse(joint_asm, t, u, ud, np.gradient(ud, t, axis=0))
    assert t[29] <= info.value.t <= t[31]


def test_a_wrench_on_the_task_body_by_virtual_work(task_asm) -> None:
    """A constant wrench (F in x-z, a moment about y) on the body carrying the tip (the
    distal link 0, at its mass centre, mid-link): the efforts change by Δφ with
    T_aᵀ Δφ = -(∂c/∂u)ᵀ F - (∂ψ0/∂u)ᵀ M_y (virtual work, the closed form's rates), at
    rest and moving."""
    t, u, ud, udd = straight(HOME, (0.03, 0.25), 8)
    w = np.array([3.0, 0.0, -5.0, 0.0, 0.7, 0.0])
    plain = mechanism.inverse(task_asm, t, u, ud, udd)
    loaded = mechanism.inverse(task_asm, t, u, ud, udd, wrench=w)
    for P, dphi in zip(u, loaded.phi - plain.phi):
        r0, r1 = rates(0, P), rates(1, P)
        al, ps = leg(0, P)
        dc = np.outer(L1 * de(al), r0[0]) + np.outer(L2 / 2 * de(ps), r0[1])  # (2, 2)
        T_a = np.array([r0[0], r1[0]])
        expected = np.linalg.solve(T_a.T, -(dc.T @ w[[0, 2]]) - r0[1] * w[4])
        np.testing.assert_allclose(dphi, expected, rtol=1e-9, atol=1e-12)
    other = mechanism.inverse(task_asm, t, u, ud, udd, wrench=w, method="textbook")
    np.testing.assert_allclose(other.phi, loaded.phi, rtol=1e-10, atol=1e-12)


def test_a_wrench_needs_a_frame(joint_asm, task_asm) -> None:
    t, u, ud, udd = straight(HOME, HOME, 3)
    with pytest.raises(InputError, match="task frame"):
        mechanism.inverse(joint_asm, t, np.zeros((3, 2)), ud, udd, wrench=np.ones(6))
    with pytest.raises(InputError, match="did you mean 'tip1'"):
        mechanism.inverse(task_asm, t, u, ud, udd, wrench=np.ones(6), wrench_frame="tip2")
    with pytest.raises(InputError, match="six finite numbers"):
        mechanism.inverse(task_asm, t, u, ud, udd, wrench=[1.0, np.nan, 0, 0, 0, 0])
    on_other = mechanism.inverse(task_asm, t, u, ud, udd, wrench=np.ones(6),
                                 wrench_frame="tip1")
    on_tip = mechanism.inverse(task_asm, t, u, ud, udd, wrench=np.ones(6))
    assert np.abs(on_other.phi - on_tip.phi).max() > 0.01  # another body, other efforts


# --- the command line ---------------------------------------------------------------------
def _task_csv(path: Path, t, u) -> Path:
    rows = ["t,x,z"] + [f"{a:.17g},{x:.17g},{z:.17g}" for a, (x, z) in zip(t, u)]
    path.write_text("\n".join(rows) + "\n")
    return path


def test_cli_refuses_the_crossing_in_one_line(tmp_path, model_file, capsys) -> None:
    t, u, _, _ = straight(HOME, (0.08, 0.05), 41)
    traj = _task_csv(tmp_path / "through.csv", t, u)
    out = tmp_path / "e.csv"
    assert main(["inverse", str(model_file), str(traj), "--task", "tip0:xz", "-o", str(out),
                 "--max-condition", "1e12"]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "passes through a singular configuration" in err
    assert str(traj) in err and not out.exists()


def test_cli_report_condition_writes_the_closed_form_cond(tmp_path, model_file, capsys
                                                          ) -> None:
    t, u, _, _ = straight(HOME, (0.0, 0.2), 15)
    traj = _task_csv(tmp_path / "short.csv", t, u)
    out = tmp_path / "e.csv"
    assert main(["inverse", str(model_file), str(traj), "--task", "tip0:xz", "-o", str(out),
                 "--report-condition", "--quiet"]) == 0
    data = np.genfromtxt(out, delimiter=",", names=True)
    assert data.dtype.names[-1] == "cond"
    np.testing.assert_allclose(data["cond"], [closed_form_condition(P) for P in u],
                               rtol=1e-9)
    assert main(["inverse", str(model_file), str(traj), "--task", "tip0:xz", "-o", str(out),
                 "--max-condition", "5"]) == 2
    assert "exceeds 5" in capsys.readouterr().err


def test_cli_method_textbook_runs_the_reference(tmp_path, model_file, monkeypatch) -> None:
    """``--method textbook`` on a mechanism: the reference engine computes the efforts
    (it is called, the compiled one is not), and they are the compiled engine's."""
    import loopdyn.mechanism.dynamics as dyn
    import loopdyn.mechanism.fast as fast

    t, u, _, _ = straight(HOME, (0.02, 0.3), 12)
    traj = _task_csv(tmp_path / "path.csv", t, u)
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    assert main(["inverse", str(model_file), str(traj), "--task", "tip0:xz", "-o", str(a),
                 "--quiet"]) == 0
    calls = []
    reference = dyn.inverse_trajectory
    monkeypatch.setattr(dyn, "inverse_trajectory",
                        lambda *p, **k: calls.append(1) or reference(*p, **k))
    monkeypatch.setattr(fast, "inverse_trajectory_fast", None)  # not to be used
    assert main(["inverse", str(model_file), str(traj), "--task", "tip0:xz", "-o", str(b),
                 "--quiet", "--method", "textbook"]) == 0
    assert calls == [1]
    np.testing.assert_allclose(np.loadtxt(b, delimiter=",", skiprows=1),
                               np.loadtxt(a, delimiter=",", skiprows=1), rtol=1e-9,
                               atol=1e-12)


def test_cli_wrench_on_a_stewart_mechanism_is_the_stewart_engines(tmp_path) -> None:
    """The shipped flight simulator as a mechanism (``--task platform``) under a 20 kN
    downward load: the efforts of the Stewart engine (the wrench at the platform's mass
    centre), to 1e-10 of the largest."""
    repo = Path(__file__).resolve().parents[1]
    traj = repo / "urdf" / "flight-simulator" / "trajectory.csv"
    a, b = tmp_path / "stewart.csv", tmp_path / "mechanism.csv"
    w = ["--wrench", "0", "0", "-20000", "0", "0", "500"]
    assert main(["inverse", "flight-simulator", str(traj), "-o", str(a), "--quiet", *w]) == 0
    assert main(["inverse", "flight-simulator", str(traj), "-o", str(b), "--quiet",
                 "--task", "platform", *w]) == 0
    fa = np.loadtxt(a, delimiter=",", skiprows=1)[:, 1:7]
    fb = np.loadtxt(b, delimiter=",", skiprows=1)[:, 1:7]
    assert np.abs(fa).max() > 8000  # the load shows
    assert np.abs(fa - fb).max() < 1e-10 * np.abs(fa).max()


def test_cli_wrench_refusals_are_one_line(tmp_path, model_file, capsys) -> None:
    t, u, _, _ = straight(HOME, HOME, 3)
    traj = tmp_path / "joints.csv"
    traj.write_text("t,motor0,motor1\n0,0,0\n0.1,0,0\n0.2,0,0\n")
    out = tmp_path / "e.csv"
    wrench = ["--wrench", "1", "0", "0", "0", "0", "0"]
    cases = [
        ([str(model_file), str(traj), *wrench], "task frame"),
        ([str(model_file), str(traj), *wrench, "--wrench-frame", "tip9"], "no frame"),
        (["servo-rus", str(Path(__file__).resolve().parents[1] / "urdf" / "servo-rus" /
                           "trajectory.csv"), *wrench, "--wrench-frame", "platform"],
         "applies to a mechanism"),
    ]
    for argv, words in cases:
        assert main(["inverse", *argv, "-o", str(out)]) == 2
        err = capsys.readouterr().err
        assert len(err.splitlines()) == 1 and words in err, err
        assert not out.exists()


@pytest.mark.parametrize("nv, n_u, act", [(4, 2, [0, 2]), (42, 6, []), (18, 6, list(range(12))),
                                          (7, 1, [3]), (5, 3, [])])
def test_the_compiled_figures_are_the_references(nv, n_u, act) -> None:
    """tree_kernels.modes (the fast engine's and the stream's) against the module's NumPy
    (the reference engine's) on stacks of random maps (unrelated from one sample to the
    next: about half the pairs change mode): κ to round-off, the same modes, the same last
    map; block after block (the last carried over), a block of one sample among them."""
    from loopdyn.dynamics import compiled
    from loopdyn.mechanism.conditioning import Conditioning
    from loopdyn.mechanism.fast import kernels

    rng = np.random.default_rng(nv * 10 + n_u)

    class Fake:  # what Conditioning reads of a mechanism
        pass

    fake = Fake()
    fake.act_v = np.array(act, dtype=int)
    fake.task = Task("x", "xyz") if act else None
    fake.task_rows = np.arange(n_u) % 6
    m = 300
    T = rng.normal(size=(m, nv, n_u)) * rng.uniform(0.2, 3.0, size=n_u)
    for module in {kernels(m), kernels(None)}:
        import loopdyn.mechanism.conditioning as C

        original = C.scales
        C.scales = lambda mech: (rng_rows, rng_cols)
        try:
            rng_rows, rng_cols = rng.uniform(0.5, 2.0, nv), rng.uniform(0.5, 2.0, n_u)
            ref, fast = Conditioning(fake, m, None), Conditioning(fake, m, None)
        finally:
            C.scales = original
        for lo, hi in ((0, 100), (100, 101), (101, m)):
            k_ref, s_ref = ref.figures(T[lo:hi])
            k_fast, s_fast = fast.figures(np.ascontiguousarray(T[lo:hi]), module.modes)
            # (the Gram matrix's round-off: a relative error of order 1e-16 κ²)
            assert np.all(np.abs(k_fast / k_ref - 1) <= 1e-13 + 1e-15 * k_ref**2)
            assert np.array_equal(s_fast, s_ref) and (hi - lo == 1 or not s_ref.all())
            np.testing.assert_allclose(fast.last, ref.last, rtol=1e-15)
        assert compiled.is_jit(module.modes) or module is kernels(m)


# --- one measure for every model: the Stewart engines' κ -----------------------------------


def _turning_motion(robot, n: int = 9):
    """A motion from home that shifts and turns the platform (a few % of its size, a
    few degrees), at rest in its rates (κ depends on the pose alone)."""
    import loopdyn

    s = np.sin(np.linspace(0.0, 2.0 * np.pi, n))[:, None]
    xyz = robot.home.p + 0.04 * robot.length * s * np.array([1.0, -0.6, 0.4])
    rpy = robot.home.rpy + 0.06 * s * np.array([0.5, -1.0, 1.5])
    zero = np.zeros((n, 3))
    return loopdyn.Trajectory(np.linspace(0.0, 1.0, n), xyz, rpy, omega=zero, v=zero,
                              domega=zero, a=zero)


@pytest.mark.parametrize("name", ["flight-simulator", "servo-rus", "seed-sru"])
def test_the_stewart_engines_measure_is_the_mechanisms(name: str) -> None:
    """κ of the Stewart engines (the batched path's `cond`, the textbook path's, the
    simulator's) is the general core's on the robot's mechanism, sample by sample (its
    own T, loopdyn.mechanism.conditioning): the mechanism's T built from the Stewart
    maps is the core's, and the scalings the same; the compiled bound the batched path
    screens with lies between κ and 6 κ; a limit between the samples' values stops the
    run at the first sample beyond it, with the one message of every model."""
    from helpers import mechanism_condition

    import loopdyn
    from loopdyn.dynamics import kernels
    from loopdyn.dynamics.compiled import LegArrays
    from loopdyn.kinematics.jacobians import (
        condition_at,
        condition_scales,
        jacobians,
        mechanism_T,
    )
    from loopdyn.mechanism.conditioning import Conditioning

    robot = loopdyn.load(name)
    traj = _turning_motion(robot)
    fast = loopdyn.inverse_trajectory(robot, traj)
    textbook = loopdyn.inverse_trajectory(robot, traj, method="textbook")
    scales = LegArrays(robot).scales
    legs, task, act = condition_scales(robot)
    general = Conditioning(robot.mech, 1, None)
    np.testing.assert_array_equal(general.rows[6:].reshape(6, 6), legs)
    np.testing.assert_array_equal(general.cols, task)
    np.testing.assert_array_equal(general.rows[general.act], act)
    expected = np.empty(len(traj))
    for i in range(len(traj)):
        pose = loopdyn.Pose.from_xyz_rpy(traj.xyz[i], traj.rpy[i])
        expected[i], T = mechanism_condition(robot, pose, fast.theta[i], with_T=True)
        jac = jacobians(robot, fast.theta[i])
        mine = mechanism_T(robot, jac.J_inv[None], pose.R[None], (pose.R @ robot.com)[None])
        np.testing.assert_allclose(mine[0], T, atol=1e-10 * np.abs(T).max())
        assert condition_at(robot, jac, pose) == pytest.approx(expected[i], rel=1e-9)
        bound = abs(kernels.state_bound(jac.J_inv, jac.T, pose.R @ robot.com, *scales))
        assert expected[i] * (1 - 1e-12) <= bound <= 6.0 * expected[i]
    np.testing.assert_allclose(fast.condition, expected, rtol=1e-9)
    np.testing.assert_allclose(textbook.condition, expected, rtol=1e-9)
    assert np.ptp(expected) > 1e-3 * expected.max()  # the motion changes κ
    limit = 0.5 * (np.sort(expected)[-1] + np.sort(expected)[-2])
    first = int(np.flatnonzero(expected > limit)[0])
    for method in ("recursive", "textbook"):
        with pytest.raises(SingularConfigurationError,
                           match="near-singular: the scaled condition number of T") as err:
            loopdyn.inverse_trajectory(robot, traj, method=method, max_condition=limit)
        assert err.value.t == pytest.approx(traj.t[first])
