"""Forward dynamics and simulation of general mechanisms, each against an independent
check: Pinocchio's own constrained forward dynamics (``pin.constraintDynamics``, a
proximal solve of the KKT system) at random assembled states; a round trip through the
inverse dynamics (the efforts of a smooth 2 s motion give that motion back); the loops
kept closed along a run; the total energy of a passive run (no efforts, no damping)
conserved; events (a joint limit, a singularity of the actuated joints, a divergence)
stopping the run with the motion up to them kept; and the command line.

The mechanisms are those the other mechanism tests write: the planar four-bar of
``test_mechanism`` (a URDF tree closed by a point), the Delta robot of
``test_mechanism_examples`` (MJCF: parallelogram forearms, six point closures, six rod
spins as idle modes) and the welded planar arms of ``test_mjcf`` (a 6-D closure of rank
3), imported from those files.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from test_mechanism import fourbar
from test_mechanism_examples import delta_xml
from test_mjcf import fourbar_xml, weld_xml

from loopdyn.errors import JointLimitError, SingularConfigurationError, TrajectoryError
from loopdyn.mechanism import kinematics as kin
from loopdyn.mechanism.dynamics import inverse_sample, inverse_trajectory
from loopdyn.mechanism.forward import forward_sample, mass_matrix, start_state
from loopdyn.mechanism.mjcf import load_mjcf
from loopdyn.mechanism.model import Task, build
from loopdyn.mechanism.simulation import simulate_mechanism

PROX = pin.ProximalSettings(1e-14, 1e-12, 200)
TOL = {"rtol": 1e-10, "atol": 1e-12}  # the adaptive runs' tolerances
# the round trips: the open-loop motion under gravity is unstable (errors grow by about
# 10 over the 2 s), so efforts sampled at 5 ms and a tighter tolerance
ROUND_TRIP = {"rtol": 1e-11, "atol": 1e-13}


# --- the mechanisms -------------------------------------------------------------------------
@pytest.fixture(scope="module")
def bar4():
    """The four-bar (crank driven, damped passive joints), closed at crank 0.6 rad."""
    mech = build(fourbar())
    s = kin.Scratch.of(mech)
    q, _ = kin.assemble(mech, s, u=np.array([0.6]))
    return mech, s, q


@pytest.fixture(scope="module")
def delta(tmp_path_factory):
    """The Delta (task: the plate site's xyz), assembled at its symmetric home."""
    path = tmp_path_factory.mktemp("delta") / "delta.xml"
    path.write_text(delta_xml())
    spec = load_mjcf(path)
    spec.task = Task("tcp", "xyz")
    mech = build(spec)
    s = kin.Scratch.of(mech)
    q, _ = kin.assemble(mech, s)
    return mech, s, q


@pytest.fixture(scope="module")
def welded(tmp_path_factory):
    path = tmp_path_factory.mktemp("weld") / "weld.xml"
    path.write_text(weld_xml("site"))
    mech = build(load_mjcf(path))
    s = kin.Scratch.of(mech)
    q, _ = kin.assemble(mech, s)
    return mech, s, q


def _energy(mech, s, q, v) -> float:
    """Kinetic (armature included) plus gravitational potential energy [J]."""
    return 0.5 * v @ mass_matrix(mech, s, q) @ v + pin.computePotentialEnergy(mech.model,
                                                                              s.data, q)


# --- 1. against Pinocchio's constrained forward dynamics --------------------------------------
def _pinocchio_constraints(mech):
    """Pinocchio's rigid constraints of the closures (point: 3-D, weld: 6-D, between the
    closure frames), and a copy of the model with the armature in it."""
    model = pin.Model(mech.model)
    model.armature = np.array(mech.armature)
    kinds = {"point": pin.ContactType.CONTACT_3D, "weld": pin.ContactType.CONTACT_6D}
    cms = []
    for c, (fa, fb) in zip(mech.closures, mech.frame_ids):
        A, B = model.frames[fa], model.frames[fb]
        cms.append(pin.RigidConstraintModel(kinds[c.kind], model, A.parentJoint,
                                            pin.SE3(A.placement), B.parentJoint,
                                            pin.SE3(B.placement), pin.ReferenceFrame.LOCAL))
    return model, cms


@pytest.mark.parametrize("which", ["bar4", "delta", "welded"])
def test_accelerations_agree_with_pinocchio_constraint_dynamics(which, request) -> None:
    mech, s, q_home = request.getfixturevalue(which)
    model, cms = _pinocchio_constraints(mech)
    data = model.createData()
    cds = [c.createData() for c in cms]
    pin.initConstraintDynamics(model, data, cms, cds)
    rng = np.random.default_rng(5)
    u0 = kin.coordinates(mech, s, q_home)
    q, worst = q_home, 0.0
    for k in range(4):
        q, _ = kin.assemble(mech, s, q, u0 + rng.normal(size=len(u0)) * (0.02 if which ==
                                                                         "delta" else 0.2))
        N, _ = kin.null_basis(kin.constraint_jacobian(mech, s, q), mech.nv)
        v = N @ rng.normal(size=N.shape[1]) * 2.0  # any admissible motion, idle ones too
        phi = rng.normal(size=len(mech.actuated)) * 5.0
        res = forward_sample(mech, s, q, v, phi)
        a = pin.constraintDynamics(model, data, q, v, mech.S @ phi - mech.damping * v, cms,
                                   cds, PROX)
        worst = max(worst, np.abs(a - res.vdot).max() / max(1.0, np.abs(a).max()))
        # the closures' force is a constraint force: it does no work on ker K
        assert np.abs(N.T @ res.closure_force).max() < 1e-9 * max(1.0, np.abs(
            res.closure_force).max())
    assert worst < 1e-9, worst


def test_point_and_hinge_closures_of_the_planar_four_bar_move_alike(bar4) -> None:
    """The planar four-bar closed by a hinge (5 rows, rank 2) or a point (3 rows, rank
    2) has the same admissible motions: the same accelerations."""
    mech, s, q = bar4
    hinge = build(fourbar("hinge"))
    sh = kin.Scratch.of(hinge)
    rng = np.random.default_rng(9)
    for theta in (0.3, 1.4, 2.9):
        q, _ = kin.assemble(mech, s, q, np.array([theta]))
        v = kin.shaping(mech, s, q).T @ rng.normal(size=1)
        phi = rng.normal(size=1)
        np.testing.assert_allclose(forward_sample(hinge, sh, q, v, phi).vdot,
                                   forward_sample(mech, s, q, v, phi).vdot, atol=1e-10)


def test_the_forward_dynamics_inverts_the_inverse_dynamics(delta) -> None:
    """Efforts of the inverse dynamics at a state (idle spins moving) give back its
    accelerations."""
    mech, s, q_home = delta
    rng = np.random.default_rng(3)
    q, _ = kin.assemble(mech, s, q_home, kin.coordinates(mech, s, q_home) + [0.03, -0.02, 0.04])
    inv = inverse_sample(mech, s, q, rng.normal(size=3), rng.normal(size=3) * 4,
                         idle_rates=rng.normal(size=mech.nv) * 3)
    fwd = forward_sample(mech, s, q, inv.v, inv.phi)
    np.testing.assert_allclose(fwd.vdot, inv.vdot, atol=1e-9 * np.abs(inv.vdot).max())


# --- 2. round trips through the inverse dynamics ----------------------------------------------
def _bump(t: np.ndarray, amplitude: np.ndarray, period: float = 2.0):
    """u − u0 = A (1 − cos 2πt/T) / 2 and its two derivatives: at rest at the start."""
    w = 2 * np.pi / period
    c, sn = np.cos(w * t)[:, None], np.sin(w * t)[:, None]
    return amplitude * (1 - c) / 2, amplitude * w * sn / 2, amplitude * w**2 * c / 2


def test_round_trip_four_bar(bar4) -> None:
    mech, _s, q_home = bar4
    t = np.linspace(0.0, 2.0, 401)
    du, ud, udd = _bump(t, np.array([1.2]))
    inv = inverse_trajectory(mech, t, 0.6 + du, ud, udd, q_start=q_home)
    res = simulate_mechanism(mech, inv.q[0], t, inv.phi, **ROUND_TRIP)
    assert res.stopped is None and len(res.t) == len(t)
    assert np.abs(res.joints - (0.6 + du)).max() < 1e-6
    assert np.abs(res.joint_rates - ud).max() < 1e-6
    assert np.abs(pin.difference(mech.model, res.q[-1], inv.q[-1])).max() < 1e-6


def test_round_trip_delta_from_a_moving_start(delta) -> None:
    """The plate moves along a tilted line, starting in motion (the actuated joints'
    rates given at the start)."""
    mech, s, q_home = delta
    t = np.linspace(0.0, 2.0, 401)
    du, ud, udd = _bump(t, np.array([0.06, -0.04, 0.05]))
    ud = ud + [0.02, 0.0, -0.01]  # plus a constant drift: moving at t = 0
    du = du + np.outer(t, [0.02, 0.0, -0.01])
    u0 = kin.coordinates(mech, s, q_home)
    inv = inverse_trajectory(mech, t, u0 + du, ud, udd, q_start=q_home)
    joints = np.array([kin.joint_values(mech, q) for q in inv.q])
    q0, v0 = start_state(mech, inv.q[0], joints[0], inv.v[0, mech.act_v])
    res = simulate_mechanism(mech, q0, t, inv.phi, v0=v0, **ROUND_TRIP)
    assert res.stopped is None and len(res.t) == len(t)
    assert np.abs(res.task - (u0 + du)).max() < 1e-6
    assert np.abs(res.joints - joints).max() < 1e-6


# --- 3. the loops stay closed; 4. a passive run keeps its energy ------------------------------
@pytest.fixture(scope="module")
def passive_delta(delta):
    """The undamped Delta falling from home for 0.25 s, its rods set spinning."""
    mech, s, q_home = delta
    free = dataclasses.replace(mech, damping=np.zeros(mech.nv))
    shp = kin.shaping(free, s, q_home)
    v0 = shp.idle @ np.linspace(-3.0, 3.0, shp.idle.shape[1])  # the rods' spins
    t = np.linspace(0.0, 0.25, 51)
    return free, simulate_mechanism(free, q_home, t, np.zeros((len(t), 3)), v0=v0, **TOL)


@pytest.fixture(scope="module")
def passive_bar4(bar4):
    """The undamped four-bar swinging under gravity for 2 s, thrown at 4 rad/s."""
    mech, _s, q_home = bar4
    free = dataclasses.replace(mech, damping=np.zeros(mech.nv))
    _, v0 = start_state(free, q_home, [0.6], [4.0])
    t = np.linspace(0.0, 2.0, 101)
    return free, simulate_mechanism(free, q_home, t, np.zeros((len(t), 1)), v0=v0, **TOL)


@pytest.mark.parametrize("which", ["passive_bar4", "passive_delta"])
def test_the_loops_stay_closed_along_a_run(which, request) -> None:
    mech, res = request.getfixturevalue(which)
    s = kin.Scratch.of(mech)
    assert res.stopped is None
    worst_q = max(np.abs(kin.residual(mech, s, q)).max() for q in res.q)
    worst_v = max(np.abs(kin.constraint_jacobian(mech, s, q) @ v).max()
                  for q, v in zip(res.q, res.v))
    assert worst_q < 1e-10 and res.closure_error < 1e-10, worst_q
    assert worst_v < 1e-10 * max(1.0, np.abs(res.v).max()), worst_v
    assert np.ptp(res.joints) > 0.1  # it did move


@pytest.mark.parametrize("which", ["passive_bar4", "passive_delta"])
def test_a_passive_run_conserves_its_energy(which, request) -> None:
    mech, res = request.getfixturevalue(which)
    s = kin.Scratch.of(mech)
    E = np.array([_energy(mech, s, q, v) for q, v in zip(res.q, res.v)])
    kinetic = max(0.5 * v @ mass_matrix(mech, s, q) @ v for q, v in zip(res.q, res.v))
    assert kinetic > 0.1  # the energy changed form
    assert np.abs(E - E[0]).max() < 1e-8 * kinetic, np.abs(E - E[0]).max()


def test_damping_dissipates_what_the_power_balance_says(bar4) -> None:
    """With damping and efforts: E(t) − E(0) = ∫ (φ·S v − vᵀ C v) dt (Simpson's rule on
    the outputs)."""
    mech, s, q_home = bar4
    from scipy.integrate import cumulative_simpson

    t = np.linspace(0.0, 1.0, 401)
    phi = (0.5 * np.sin(3 * t))[:, None]
    res = simulate_mechanism(mech, q_home, t, phi, **TOL)
    E = np.array([_energy(mech, s, q, v) for q, v in zip(res.q, res.v)])
    power = np.einsum("ij,ij->i", res.phi, res.v @ mech.S) - np.einsum(
        "ij,j,ij->i", res.v, mech.damping, res.v)
    work = cumulative_simpson(power, x=t, initial=0.0)
    assert np.abs(E - E[0] - work).max() < 1e-7 * np.abs(E - E[0]).max()


# --- 5. events ----------------------------------------------------------------------------
def test_a_joint_limit_stops_the_run_and_keeps_the_motion_before_it(bar4) -> None:
    """The four-bar falls from crank 0.6 rad; the crank's lower limit is 0.3 rad: the run
    stops where the crank reaches it, the rows before kept. The event time is checked
    by a run without the limit: the crank is at 0.3 rad then."""
    mech, _s, q_home = bar4
    model = pin.Model(mech.model)
    lo = model.lowerPositionLimit.copy()
    lo[0] = 0.3
    model.lowerPositionLimit = lo
    limited = dataclasses.replace(mech, model=model)
    t = np.linspace(0.0, 1.0, 101)
    res = simulate_mechanism(limited, q_home, t, np.zeros((len(t), 1)), **TOL)
    assert isinstance(res.stopped, JointLimitError)
    assert "crank_joint" in str(res.stopped) and "0.3" in str(res.stopped)
    assert 0 < len(res.t) < len(t) and res.t[-1] <= res.t_end < res.t[-1] + 0.01 + 1e-12
    assert np.all(res.joints[:, 0] >= 0.3)
    free = simulate_mechanism(mech, q_home, np.array([0.0, res.t_end]), np.zeros((2, 1)),
                              **TOL)
    assert free.joints[-1, 0] == pytest.approx(0.3, abs=1e-8)


def test_a_singularity_of_the_actuated_joints_stops_the_run(bar4) -> None:
    """Driven by the rocker, the crank-rocker four-bar has dead points where crank and
    coupler are collinear (the rocker at an extreme, about crank 0.6 rad here): thrown
    from crank 1.5 rad towards it, the passive run stops there."""
    _mech, _s, q_home = bar4
    crank = build(dataclasses.replace(fourbar(), damping=None))
    rocker = build(dataclasses.replace(fourbar(), actuated=["rocker_joint"], damping=None))
    q0, v0 = start_state(crank, q_home, [1.5], [-3.0])
    t = np.linspace(0.0, 1.0, 101)
    res = simulate_mechanism(rocker, q0, t, np.zeros((len(t), 1)), v0=v0, **TOL)
    assert isinstance(res.stopped, SingularConfigurationError), res.stopped
    assert "no longer determine" in str(res.stopped)
    assert len(res.t) and res.t_end < 1.0
    # at the event the coupler is in line with the crank (relative angle 0 or π): the
    # same run, driven at the crank (no singularity there), to that time
    end = simulate_mechanism(crank, q0, np.array([0.0, res.t_end]), np.zeros((2, 1)), v0=v0,
                             **TOL)
    assert abs(np.sin(end.q[-1, 1])) < 1e-3


def test_a_divergence_stops_the_run_with_the_motion_kept(bar4) -> None:
    mech, _s, q_home = bar4
    model = pin.Model(mech.model)  # no joint limits: nothing stops it before
    model.lowerPositionLimit = np.full(model.nq, -np.inf)
    model.upperPositionLimit = np.full(model.nq, np.inf)
    free = dataclasses.replace(mech, model=model)
    t = np.linspace(0.0, 1.0, 101)
    phi = (1e5 * t**2)[:, None]  # an effort that ends by spinning the crank without bound
    res = simulate_mechanism(free, q_home, t, phi, integrator="rk4", dt=1e-3)
    assert isinstance(res.stopped, TrajectoryError) and "diverged" in str(res.stopped)
    assert 0 < len(res.t) < len(t)
    assert np.all(np.isfinite(res.q)) and res.closure_error < 1e-10


# --- the integrators ----------------------------------------------------------------------
@pytest.mark.parametrize("integrator,options,tol", [
    ("rk45", TOL, 1e-7), ("radau", {"rtol": 1e-7, "atol": 1e-9}, 1e-5),
    ("rk4", {"dt": 1e-3}, 1e-7)])
def test_every_integrator_follows_the_reference_run(bar4, integrator, options, tol) -> None:
    mech, _s, q_home = bar4
    t = np.linspace(0.0, 0.5, 26)
    phi = (2.0 * np.cos(4 * t))[:, None]
    ref = simulate_mechanism(mech, q_home, t, phi, integrator="dop853", **TOL)
    res = simulate_mechanism(mech, q_home, t, phi, integrator=integrator, **options)
    assert res.stopped is None and ref.stopped is None
    assert np.abs(res.joints - ref.joints).max() < tol
    assert res.closure_error < 1e-10


# --- the command line ---------------------------------------------------------------------
def test_command_line_round_trip_and_a_refusal(tmp_path: Path, capsys) -> None:
    """``loopdyn inverse`` then ``loopdyn simulate`` on the MJCF four-bar give the crank's
    motion back; the simulated file reads back into ``loopdyn inverse``; a bad efforts
    file is one line naming the file and the row, exit 2, nothing written."""
    from helpers import assert_refused

    from loopdyn.cli import main
    from loopdyn.io.csvfiles import read_columns

    model = tmp_path / "fourbar.xml"
    model.write_text(fourbar_xml())
    t = np.linspace(0.0, 1.0, 101)
    w = np.pi
    crank = 1.0 + 0.5 * np.sin(w * t)  # moving at the start
    rows = np.column_stack([t, crank, 0.5 * w * np.cos(w * t), -0.5 * w**2 * np.sin(w * t)])
    traj = tmp_path / "traj.csv"
    traj.write_text("t,crank,crank_d,crank_dd\n" + "".join(
        ",".join(repr(float(x)) for x in row) + "\n" for row in rows))
    eff, out, again = tmp_path / "eff.csv", tmp_path / "out.csv", tmp_path / "again.csv"
    assert main(["inverse", str(model), str(traj), "-o", str(eff), "--quiet"]) == 0
    assert main(["simulate", str(model), str(eff), "-o", str(out), "--quiet"]) == 0
    data, _, grouped = read_columns(out, ("t", "crank"), ("crank_d", "crank_dd"))
    assert grouped and data.shape == (101, 4)
    assert np.abs(data[:, 1] - crank).max() < 1e-6
    assert np.abs(data[:, 2] - rows[:, 2]).max() < 1e-5
    assert main(["inverse", str(model), str(out), "-o", str(again), "--quiet"]) == 0
    e1, _, _ = read_columns(eff, ("t", "crank"))
    e2, _, _ = read_columns(again, ("t", "crank"))
    assert np.abs(e1[:, 1] - e2[:, 1]).max() < 1e-5 * np.abs(e1[:, 1]).max()

    bad = tmp_path / "bad.csv"
    lines = eff.read_text().splitlines()
    lines[5] = lines[5].replace(lines[5].split(",")[1], "oops", 1)
    bad.write_text("\n".join(lines) + "\n")
    target = tmp_path / "never.csv"
    assert_refused(capsys, ["simulate", str(model), str(bad), "-o", str(target)], target,
                   "bad.csv", "line 6")
    other = tmp_path / "other.csv"
    other.write_text("t,rocker\n0,1\n1,2\n")
    assert_refused(capsys, ["simulate", str(model), str(other), "-o", str(target)], target,
                   "other.csv", "line 1", "crank")  # no column for the actuated joint


def test_the_small_api_simulates_and_exports(tmp_path) -> None:
    """``loopdyn.mechanism.simulate`` and ``export_mjcf``: the efforts that hold the
    five-bar still against gravity (from the inverse dynamics at rest) keep it still,
    and the exported file compiles in MuJoCo with one motor per actuated joint."""
    import mujoco

    from loopdyn import mechanism
    from loopdyn.mechanism.kinematics import joint_values

    folder = Path(__file__).parent / "data" / "example-parallel-robots" / "5bar_linkage"
    asm = mechanism.load(str(folder / "robot.urdf"))
    t = np.linspace(0.0, 0.3, 31)
    u = np.tile(joint_values(asm.mech, asm.q_home), (len(t), 1))
    hold = mechanism.inverse(asm, t, u, np.zeros_like(u), np.zeros_like(u))
    sim = mechanism.simulate(asm, t, hold.phi)
    assert sim.stopped is None
    drift = np.abs(sim.joints - u).max()
    free = mechanism.simulate(asm, t, np.zeros_like(hold.phi))
    assert drift < 1e-8 < np.abs(free.joints - u).max()
    path = mechanism.export_mjcf(asm, str(tmp_path))
    m = mujoco.MjModel.from_xml_path(path)
    assert m.nu == len(asm.mech.actuated)
