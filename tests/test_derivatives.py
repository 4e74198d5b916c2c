"""The efforts' analytic derivatives (issue 23, item 2; loopdyn.derivatives and
loopdyn.mechanism.derivatives) against central differences of the inverse dynamics
itself (the reference engine, one sample from an assembled configuration, Richardson-
extrapolated: error O(h⁴)), on the shipped Stewart robots, the four-bar (point and hinge
closures, a task, redundant actuation), the Delta (joints, a task, an external wrench;
its rods' spins are idle modes), the two arms holding a box, and a pendulum whose
passive elbow is an idle mode with inertia, damping and a spring, at rest and moving."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from test_idle_integration import PENDULUM
from test_mechanism import A, B, C, D, _joint, _link, fourbar
from test_mechanism_examples import delta_xml

import loopdyn
from loopdyn import mechanism
from loopdyn.errors import InputError, SingularConfigurationError
from loopdyn.mechanism import kinematics as kin
from loopdyn.mechanism.derivatives import sample_derivatives
from loopdyn.mechanism.dynamics import inverse_sample
from loopdyn.mechanism.loading import load_mechanism
from loopdyn.mechanism.model import Closure, MechanismSpec, Task, build

REPO = Path(__file__).resolve().parents[1]
H = 1e-4


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("derivatives")
    (d / "delta.xml").write_text(delta_xml())
    (d / "pendulum.xml").write_text(PENDULUM)
    return {"delta": d / "delta.xml", "pendulum": d / "pendulum.xml"}


# the four-bar with a passive knee in its rocker: a five-bar driven at its crank alone,
# whose second freedom (the knee's loop motion) is an idle mode of the closed loop
FIVEBAR = ("<robot name='fivebar'><link name='ground'/>" + _link("crank", A, 1.0)
           + _link("coupler", B, 2.0) + _link("rocker", C / 2, 1.0) + _link("shin", C / 2, 0.8)
           + "<link name='coupler_tip'/><link name='rocker_tip'/>"
           + _joint("crank_joint", "ground", "crank")
           + _joint("coupler_joint", "crank", "coupler", f"{A} 0 0")
           + _joint("coupler_end", "coupler", "coupler_tip", f"{B} 0 0", "fixed")
           + _joint("rocker_joint", "ground", "rocker", f"{D} 0 0")
           + _joint("knee", "rocker", "shin", f"{C / 2} 0 0")
           + _joint("rocker_end", "shin", "rocker_tip", f"{C / 2} 0 0", "fixed")
           + "</robot>")


def fivebar():
    model = pin.buildModelFromXML(FIVEBAR)
    model.gravity = pin.Motion(np.array([0.0, -9.81, 0.0]), np.zeros(3))
    spec = MechanismSpec("fivebar", model, [Closure("point", "coupler_tip", "rocker_tip")],
                         ["crank_joint"], q_guess=np.array([1.0, -0.5, 2.0, 0.2]),
                         damping=np.array([0.0, 0.3, 0.2, 0.1]), source="fivebar.urdf")
    return build(spec)


def _central(f, x: np.ndarray) -> np.ndarray:
    """∂f/∂x by central differences at steps H and H/2, Richardson-extrapolated."""
    def at(h):
        return np.column_stack([(f(x + h * e) - f(x - h * e)) / (2 * h)
                                for e in np.eye(len(x))])
    return (4 * at(H / 2) - at(H)) / 3


def _check(mech, q0: np.ndarray, ud: np.ndarray, udd: np.ndarray, *, idle_rates=None,
           tol: float = 1e-6, **options) -> None:
    """The derivatives at (q0, ud, udd) against central differences of the reference
    inverse dynamics: the closure solved from q0 at each perturbed u, the idle modes'
    rates (a velocity in their space) held."""
    s = kin.Scratch.of(mech)
    u0 = kin.coordinates(mech, s, q0)

    def phi(u, ud_, udd_):
        q, err, _ = kin.solve_positions(mech, s, q0, u)
        assert err < 1e-12
        return inverse_sample(mech, s, q, ud_, udd_, idle_rates=idle_rates, **options).phi

    res = inverse_sample(mech, s, q0, ud, udd, idle_rates=idle_rates, **options)
    p, du, dud, dudd = sample_derivatives(mech, s, q0, res.v, ud, udd, **options)
    np.testing.assert_allclose(p, res.phi, rtol=0, atol=1e-12 * np.abs(res.phi).max())
    for got, f, x in ((du, lambda x: phi(x, ud, udd), u0),
                      (dud, lambda x: phi(u0, x, udd), ud),
                      (dudd, lambda x: phi(u0, ud, x), udd)):
        want = _central(f, x)
        assert np.abs(want).max() > 0
        err = np.abs(got - want).max() / np.abs(want).max()
        assert err < tol, err


def _off_home(mech, q_home: np.ndarray, rng, size: float) -> np.ndarray:
    """An assembled configuration a little away from home, along the free motions."""
    s = kin.Scratch.of(mech)
    shp = kin.shaping(mech, s, q_home)
    u = kin.coordinates(mech, s, q_home) + size * rng.uniform(-1, 1, shp.T.shape[1])
    q, err, _ = kin.solve_positions(mech, s, q_home, u)
    assert err < 1e-12
    return q


@pytest.mark.parametrize("name", ["flight-simulator", "servo-rus", "seed-sru"])
def test_the_shipped_robots_derivatives_are_the_inverse_dynamics(name) -> None:
    """The three closed-form leg kinds, as mechanisms: the platform's x y z roll pitch
    yaw (∂/∂u with respect to the angles), its velocity and ω, its acceleration and ω̇."""
    robot = loopdyn.load(name)
    rng = np.random.default_rng(3)
    q = _off_home(robot.mech, robot.q_home, rng, 0.01)
    _check(robot.mech, q, 0.2 * rng.normal(size=6), rng.normal(size=6))


@pytest.mark.parametrize("kind", ["point", "hinge", "task", "redundant"])
def test_the_four_bars_derivatives_are_the_inverse_dynamics(kind) -> None:
    """Point and hinge (five rows, rank two) closures, the effector's x as the task, and
    two actuators for one freedom (weighted least-norm efforts)."""
    if kind in ("point", "hinge"):
        mech = build(fourbar(kind))
        options = {}
    elif kind == "task":
        mech = build(fourbar(task=Task("effector", "x")))
        options = {}
    else:
        mech = build(fourbar(actuated=("crank_joint", "rocker_joint"),
                             task=Task("effector", "x")))
        options = {"weights": np.array([1.0, 3.0])}
    q, _ = kin.assemble(mech, kin.Scratch.of(mech), q0=mech.q_guess)
    _check(mech, q, np.array([0.3]), np.array([-0.7]), **options)


@pytest.mark.parametrize("task", [None, "tcp:xyz"])
def test_the_deltas_derivatives_are_the_inverse_dynamics(files, task) -> None:
    """The Delta's motors and its tool point (with a constant wrench on it): its rods'
    spins are six idle modes, held at rest and spinning."""
    asm = load_mechanism(files["delta"], task=task)
    mech = asm.mech
    rng = np.random.default_rng(5)
    q = _off_home(mech, asm.q_home, rng, 0.05 if task is None else 0.02)
    Ni = kin.shaping(mech, kin.Scratch.of(mech), q).idle
    assert Ni.shape[1] == 6
    options = {} if task is None else {"wrench": (mech.task_id, rng.normal(size=6))}
    _check(mech, q, 0.5 * rng.normal(size=3), rng.normal(size=3), **options)
    _check(mech, q, 0.5 * rng.normal(size=3), rng.normal(size=3),
           idle_rates=Ni @ rng.normal(size=6), **options)


def test_the_two_arms_derivatives_are_the_inverse_dynamics() -> None:
    """Twelve motors holding a box (redundant actuation, least-norm efforts), its pose
    the coordinates."""
    asm = load_mechanism(REPO / "urdf" / "two-arms" / "two-arms.json")
    rng = np.random.default_rng(7)
    q = _off_home(asm.mech, asm.q_home, rng, 0.01)
    _check(asm.mech, q, 0.2 * rng.normal(size=6), rng.normal(size=6))


@pytest.mark.parametrize("idle", ["passive", "held"])
def test_an_idle_mode_with_inertia_is_differentiated_at_its_state(files, idle) -> None:
    """The pendulum's passive elbow (damper and spring): at rest and moving, passive
    (accelerated by its own dynamics) or held."""
    asm = load_mechanism(files["pendulum"])
    mech = asm.mech
    q = pin.integrate(mech.model, asm.q_home, np.array([0.3, -0.4]))
    Ni = kin.shaping(mech, kin.Scratch.of(mech), q).idle
    for rates in (None, Ni @ np.array([0.9])):
        _check(mech, q, np.array([0.7]), np.array([-1.2]), idle_rates=rates, idle=idle)


@pytest.mark.parametrize("idle", ["passive", "held"])
def test_an_idle_motion_of_a_loop_is_differentiated_with_the_loop(idle) -> None:
    """The five-bar driven at its crank: its idle mode is a motion of the loop itself,
    whose direction turns with the configuration (the derivative of T's complement
    counts), at rest and moving."""
    mech = fivebar()
    s = kin.Scratch.of(mech)
    q, _ = kin.assemble(mech, s, q0=mech.q_guess)
    Ni = kin.shaping(mech, s, q).idle
    assert Ni.shape[1] == 1
    for rates in (None, Ni @ np.array([1.5])):
        _check(mech, q, np.array([0.7]), np.array([-1.2]), idle_rates=rates, idle=idle)


def test_along_a_trajectory_the_efforts_are_the_commands_and_the_idle_state_is_held(
        files) -> None:
    """The pendulum driven from rest: the efforts are ``loopdyn inverse``'s, and at a
    sample mid-way (the elbow swinging) the derivatives are those of that sample's
    inverse dynamics at its integrated elbow state."""
    asm = loopdyn.load(files["pendulum"])
    t = np.linspace(0.0, 0.3, 31)
    u = 0.5 * (1 - np.cos(2 * np.pi * t))
    ud = 0.5 * 2 * np.pi * np.sin(2 * np.pi * t)
    udd = 0.5 * (2 * np.pi) ** 2 * np.cos(2 * np.pi * t)
    traj = mechanism.MechanismTrajectory(asm.mech, t, u[:, None], ud[:, None], udd[:, None],
                                         "pendulum")
    d = loopdyn.derivatives(asm, traj)
    ref = loopdyn.inverse(asm, traj)
    np.testing.assert_allclose(d.phi, ref.phi, rtol=0, atol=1e-12 * np.abs(ref.phi).max())
    i = 20
    mech = asm.mech
    Ni = kin.shaping(mech, kin.Scratch.of(mech), ref.q[i]).idle
    rates = Ni @ (Ni.T @ ref.v[i])
    assert np.abs(rates).max() > 0.03  # the elbow swings (measured 0.064 rad/s)
    s = kin.Scratch.of(mech)
    p, du, dud, dudd = sample_derivatives(mech, s, ref.q[i], ref.v[i], ud[i:i + 1],
                                          udd[i:i + 1])
    np.testing.assert_allclose([du[0, 0], dud[0, 0], dudd[0, 0]],
                               [d.du[i, 0, 0], d.dud[i, 0, 0], d.dudd[i, 0, 0]], rtol=1e-12)
    _check(mech, ref.q[i], ud[i:i + 1], udd[i:i + 1], idle_rates=rates)


def test_a_stewart_robots_trajectory_gives_the_stewart_engines_efforts() -> None:
    """The flight simulator's shipped trajectory through loopdyn.derivatives: the efforts
    are the Stewart engine's to 1e-12, and ∂φ/∂ü times a change of the accelerations is
    the change of the Stewart engine's efforts (they are affine in the accelerations)."""
    robot = loopdyn.load("flight-simulator")
    traj = loopdyn.read_trajectory(REPO / "urdf" / "flight-simulator" / "trajectory.csv")
    traj = type(traj)(traj.t[::20], traj.xyz[::20], traj.rpy[::20], source=traj.source)
    d = loopdyn.derivatives(robot, traj)
    ref = loopdyn.inverse(robot, traj)
    scale = np.abs(ref.efforts).max()
    np.testing.assert_allclose(d.phi, ref.efforts, rtol=0, atol=1e-12 * scale)
    from loopdyn.io.derivatives import with_derivatives

    full = with_derivatives(traj)
    step = np.array([0.3, -0.2, 0.5])
    moved = type(full)(full.t, full.xyz, full.rpy, full.omega, full.v, full.domega,
                       full.a + step, source=full.source)
    change = loopdyn.inverse(robot, moved).efforts - ref.efforts
    np.testing.assert_allclose(np.einsum("naj,j->na", d.dudd[:, :, :3], step), change,
                               rtol=0, atol=1e-9 * scale)


def test_what_has_no_derivatives_is_refused_in_one_line(files) -> None:
    """A platform trajectory for a model without a whole-pose task, or something that is
    not a trajectory, is an input error; redundant coordinates (the four-bar's crank and
    rocker, two coordinates of one freedom: the inverse dynamics takes them) have no
    derivatives, and the refusal names the sample's time."""
    asm = loopdyn.load(files["delta"])
    traj = loopdyn.read_trajectory(REPO / "urdf" / "flight-simulator" / "trajectory.csv")
    with pytest.raises(InputError, match="whole pose"):
        loopdyn.derivatives(asm, traj)
    with pytest.raises(InputError, match="read_trajectory"):
        loopdyn.derivatives(asm, "trajectory.csv")
    mech = build(fourbar(actuated=("crank_joint", "rocker_joint")))
    both = mechanism.assemble(mech, mech.q_guess)
    u = kin.coordinates(mech, kin.Scratch.of(mech), both.q_home)
    traj = mechanism.MechanismTrajectory(mech, np.array([0.5]), u[None], np.zeros((1, 2)),
                                         np.zeros((1, 2)), "fourbar")
    assert np.isfinite(loopdyn.inverse(both, traj).phi).all()
    with pytest.raises(SingularConfigurationError, match="t=0.5.*redundant coordinates"):
        loopdyn.derivatives(both, traj)


def test_the_minimum_effort_example_needs_fewer_evaluations_with_the_gradients() -> None:
    """scripts/delta_min_effort.py, one correction of the path at 11 samples: BFGS with
    the analytic gradients reaches the cost that finite differences reach (to 1e-9),
    with fewer evaluations of the efforts (measured 6 against 24), and below the
    straight motion's."""
    import sys

    sys.path.insert(0, str(REPO / "scripts"))
    import delta_min_effort as ex

    prob = ex.problem(harmonics=1, samples=11)
    straight = prob.cost(np.zeros(prob.n_params))
    with_gradient, without = ex.optimise(prob, True), ex.optimise(prob, False)
    assert with_gradient.success and without.success
    assert with_gradient.fun == pytest.approx(without.fun, rel=1e-9)
    assert with_gradient.fun < straight - 1e-3
    assert with_gradient.nfev < without.nfev / 2


def test_the_shipped_delta_is_the_tests_delta() -> None:
    """urdf/delta/delta.xml is what test_mechanism_examples.delta_xml writes (the model
    the tests check against MuJoCo)."""
    assert (REPO / "urdf" / "delta" / "delta.xml").read_text() == delta_xml() + "\n"


@pytest.mark.parametrize("name, task", [("delta", "tcp:xyz"), ("flight-simulator", None),
                                        ("two-arms", None)])
def test_the_screws_give_pinocchios_kinematics_derivatives(files, name, task) -> None:
    """The closure rows' derivatives at fixed velocities by the joints' world screws
    (the fast way) equal those from Pinocchio's computeForwardKinematicsDerivatives, one
    velocity at a time (the way for trees with other joints), to 1e-12; so do the rows."""
    from loopdyn.mechanism.closure_derivatives import Rows

    path = {"delta": files["delta"], "two-arms": REPO / "urdf" / "two-arms" / "two-arms.json"
            }.get(name, name)
    asm = loopdyn.load(path, task=task)
    mech = asm.mech
    s = kin.Scratch.of(mech)
    q = _off_home(mech, asm.q_home, np.random.default_rng(11), 0.01)
    fast, slow = Rows(mech, s, q, screws=True), Rows(mech, s, q, screws=False)
    W = np.random.default_rng(12).normal(size=(mech.nv, 3))
    np.testing.assert_allclose(fast.A, slow.A, rtol=0, atol=1e-14)
    a, b = fast.velocity_derivatives(W), slow.velocity_derivatives(W)
    assert np.abs(b).max() > 0.1
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * np.abs(b).max())
