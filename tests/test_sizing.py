"""Actuator sizing (loopdyn.sizing) and the drive-train terms (loopdyn.limits).

The figures against hand computations on synthetic motions; friction and armature by
power balance along trajectories (the energy the friction term takes is ∫ friction ·
rate over the joints it acts on, with rates from finite differences of the joint
values; the armature's work is Δ(½ armature·q̇²)); the friction term off leaves every
output unchanged bit for bit; ``loopdyn inverse --report`` against the API; bad inputs.
"""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers import assert_refused

import loopdyn
from loopdyn.cli import main
from loopdyn.io.csvfiles import trajectory_text
from loopdyn.limits import (
    mechanism_friction,
    mechanism_sizing,
    stewart_friction,
    stewart_has_friction,
    stewart_sizing,
)
from loopdyn.samples import sample_trajectory
from loopdyn.sizing import FRICTION_WIDTH, friction_effort, size_actuators

# --- the figures by hand ----------------------------------------------------------------


def test_a_small_motion_by_hand() -> None:
    """Three samples, uneven steps: every integral is the trapezoid rule, by hand."""
    t = np.array([0.0, 1.0, 3.0])
    f = np.array([[1.0], [-2.0], [2.0]])
    v = np.array([[1.0], [1.0], [-1.0]])  # P = 1, -2, -2
    r = size_actuators(t, f, v, names=["a"], effort_ratings=[1.5], rate_ratings=[2.0],
                       gear=4.0)
    a = r.actuators[0]
    assert a.effort.peak == 2.0 and a.effort.t_peak == 1.0
    assert a.effort.rms == pytest.approx(np.sqrt((0.5 * (1 + 4) * 1 + 0.5 * (4 + 4) * 2) / 3))
    assert a.rate.peak == 1.0 and a.rate.t_peak == 0.0
    assert (a.power_max, a.power_min) == (1.0, -2.0)
    assert a.energy_positive == pytest.approx(0.5 * (1 + 0) * 1)
    assert a.energy_regenerated == pytest.approx(0.5 * (0 - 2) * 1 + 0.5 * (-2 - 2) * 2)
    assert a.power_mean == pytest.approx((0.5 - 5.0) / 3)
    assert a.effort.first_exceeded == 1.0 and a.effort.fraction == pytest.approx(2 / 1.5)
    assert a.rate.first_exceeded is None and a.rate.fraction == pytest.approx(0.5)
    # motor side: torque = effort / gear, speed = gear × rate, the ratings likewise
    assert a.motor_torque.peak == 0.5 and a.motor_speed.peak == 4.0
    assert a.motor_torque.rating == pytest.approx(1.5 / 4) and a.motor_speed.rating == 8.0
    assert a.motor_torque.fraction == pytest.approx(a.effort.fraction)
    assert r.summary() == "worst margin: a effort at 133 % of its rating, exceeded first " \
        "at t=1 s"


def test_a_sinusoid() -> None:
    """f = A sin ωt, q̇ = B cos ωt over two periods: RMS A/√2 and B/√2, P = ½AB sin 2ωt,
    energy delivered 2AB/ω and as much regenerated, mean power 0."""
    A, B, w = 30.0, 0.4, 2 * np.pi
    t = np.linspace(0.0, 2.0, 4001)  # the power's zeros (every 1/4 s) are samples
    f, v = A * np.sin(w * t), B * np.cos(w * t)
    rating = 0.9 * A
    r = size_actuators(t, np.column_stack([f, -f]), np.column_stack([v, v]),
                       names=["f1", "f2"], prismatic=[True, True],
                       effort_ratings=[rating, 0.0], rate_ratings=[np.inf, 2 * B])
    a, b = r.actuators
    assert a.effort.rms == pytest.approx(A / np.sqrt(2), rel=1e-12)
    assert a.rate.rms == pytest.approx(B / np.sqrt(2), rel=1e-12)
    assert a.effort.peak == pytest.approx(A, rel=1e-9) and a.effort.t_peak == 0.25
    # the trapezoid rule on each of the four lobes of m = 500 steps h: ½AB h cot(π/2m)
    # (Σ_k sin(kπ/m) = cot(π/2m)), within (2ωh)²/12 of the integral 2AB/ω
    h, m = t[1] - t[0], 500
    lobes = 4 * 0.5 * A * B * h / np.tan(np.pi / (2 * m))
    assert a.energy_positive == pytest.approx(lobes, rel=1e-12)
    assert a.energy_regenerated == pytest.approx(-lobes, rel=1e-12)
    assert a.energy_positive == pytest.approx(2 * A * B / w, rel=(2 * w * h) ** 2 / 12 * 1.01)
    assert abs(a.power_mean) < 1e-12 * A * B
    assert a.power_max == pytest.approx(A * B / 2, rel=1e-9)
    # the first sample past the rating, by hand: A |sin ωt| > 0.9 A from asin(0.9)/ω on
    k = int(np.floor(np.arcsin(0.9) / w / (t[1] - t[0]))) + 1
    assert abs(f[k]) > rating >= abs(f[k - 1])
    assert a.effort.first_exceeded == t[k]
    # no rating (0, infinite): no fraction; b's power is a's negated
    assert a.rate.rating is None and b.effort.rating is None and b.effort.fraction is None
    assert b.rate.fraction == pytest.approx(0.5, rel=1e-9)
    assert b.energy_positive == pytest.approx(-a.energy_regenerated, rel=1e-12)
    assert r.worst().actuator == "f1" and r.worst().quantity == "effort"
    assert a.units == ("N", "m/s") and a.motor_units == ("N", "m/s")


def test_first_exceedance_is_strictly_past_the_rating() -> None:
    t = np.arange(6) * 0.1
    f = np.array([0.0, 1.0, 2.0, 2.0, 2.5, 1.0])[:, None]
    r = size_actuators(t, f, np.zeros_like(f), names=["x"], effort_ratings=[2.0])
    assert r.actuators[0].effort.first_exceeded == pytest.approx(0.4)  # 2.0 is not past 2
    r = size_actuators(t, f, np.zeros_like(f), names=["x"], effort_ratings=[2.5])
    assert r.actuators[0].effort.first_exceeded is None
    assert r.summary() == "worst margin: x effort at 100 % of its rating"


def test_friction_term_and_its_width() -> None:
    assert FRICTION_WIDTH == 1e-3
    rate = np.array([-1.0, -3e-3, 0.0, 1e-4, 3e-3, 0.5])
    f = friction_effort(2.0, rate)
    np.testing.assert_allclose(f, 2.0 * np.tanh(rate / 1e-3))
    assert abs(f[-1] - 2.0) < 1e-12 and abs(abs(f[1]) - 2.0) < 0.01 * 2.0 and f[2] == 0.0
    # in the figures: of the total, and its own energy ∫ friction · rate dt
    t = np.linspace(0.0, 1.0, 11)
    e = np.ones((11, 1))
    v = np.full((11, 1), 0.5)
    fr = friction_effort(0.3, v)
    r = size_actuators(t, e, v, names=["j"], friction=fr)
    a = r.actuators[0]
    assert a.friction and a.effort.peak == pytest.approx(1.3, rel=1e-12)
    assert a.friction_peak == pytest.approx(0.3) and a.friction_energy == pytest.approx(0.15)
    assert a.energy_positive == pytest.approx(1.3 * 0.5)


def test_without_friction_the_figures_are_unchanged_bit_for_bit() -> None:
    rng = np.random.default_rng(2)
    t = np.cumsum(rng.uniform(0.01, 0.02, 50))
    f, v = rng.normal(size=(50, 3)), rng.normal(size=(50, 3))
    kw = {"names": ["a", "b", "c"], "effort_ratings": [2, 3, 0], "rate_ratings": [1, 0, 5]}
    off = size_actuators(t, f, v, **kw)
    zero = size_actuators(t, f, v, friction=np.zeros_like(f), **kw)
    for x, y in zip(off.actuators, zero.actuators):
        assert dataclasses.replace(y, friction=False) == x


# --- Stewart platforms: friction on the legs' joints --------------------------------------
def _with_friction(folder: Path, actuated: float, passive: float,
                   reduction: float | None = None) -> Path:
    """The exported flight simulator in ``folder`` with Coulomb friction on its leg
    joints (and a transmission on each actuated joint)."""
    assert main(["export", "flight-simulator", "-o", str(folder), "--quiet"]) == 0
    for urdf in sorted((folder / "legs").glob("*.urdf")):
        text = urdf.read_text()

        def add(m: re.Match) -> str:
            block = m.group(0)
            mu = actuated if 'type="prismatic"' in block else passive
            if not mu:
                return block
            if "<dynamics" in block:
                return block.replace("<dynamics ", f'<dynamics friction="{mu!r}" ')
            return block.replace("</joint>", f'  <dynamics friction="{mu!r}"/>\n  </joint>')

        text = re.sub(r'<joint name="[^"]*" type="(?:revolute|prismatic)">.*?</joint>', add,
                      text, flags=re.DOTALL)
        if reduction is not None:
            joint = re.search(r'<joint name="([^"]*)" type="prismatic">', text).group(1)
            text = text.replace("</robot>", f'<transmission name="t"><joint name="{joint}"/>'
                                f'<actuator name="m"><mechanicalReduction>{reduction!r}'
                                "</mechanicalReduction></actuator></transmission></robot>")
        urdf.write_text(text)
    return folder / "assembly.json"


def _load(path: Path):
    with pytest.warns(UserWarning, match="friction"):
        return loopdyn.load(path)


def _integral(t, y) -> float:
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def test_stewart_friction_by_power_balance(tmp_path: Path) -> None:
    """Friction on every leg joint: the efforts' friction term takes, over the motion,
    the energy ∫ Σ μ tanh(θ̇/w) θ̇ dt of all 36 joints, θ̇ by finite differences of the
    leg joint values (independent of the term's L_J q̇)."""
    robot = _load(_with_friction(tmp_path / "fs", actuated=40.0, passive=3.0))
    assert stewart_has_friction(robot) == (True, True)
    traj = sample_trajectory("flight-simulator", robot.home, duration=1.5, rate=2000.0)
    res = loopdyn.inverse_trajectory(robot, traj, keep_theta=True, condition=False)
    fr = stewart_friction(robot, res.qd, res.theta)
    t = res.t
    taken = _integral(t, np.sum(fr * res.qd, axis=1))
    theta_d = np.gradient(res.theta, t, axis=0, edge_order=2)  # (n, 6, 6)
    mu = np.array([leg.friction for leg in robot.legs])
    joints = _integral(t, np.sum(friction_effort(mu, theta_d) * theta_d, axis=(1, 2)))
    print(f"\nStewart friction energy: efforts' term {taken:.9g} J, 36 joints {joints:.9g} J,"
          f" relative {abs(taken - joints) / joints:.1e}")
    assert taken > 0 and abs(taken - joints) < 1e-4 * joints
    # the passive joints take a part of it: the term is not the actuated joints' alone
    act = _integral(t, np.sum(friction_effort(40.0, res.qd) * res.qd, axis=1))
    assert joints - act > 1e-3 * joints
    rep = stewart_sizing(robot, t, res.efforts, res.qd, fr)
    assert sum(a.friction_energy for a in rep.actuators) == pytest.approx(taken, rel=1e-12)


def test_stewart_friction_on_the_actuated_joints_adds_to_their_efforts(tmp_path: Path
                                                                     ) -> None:
    robot = _load(_with_friction(tmp_path / "fs", actuated=25.0, passive=0.0))
    assert stewart_has_friction(robot) == (True, False)
    traj = sample_trajectory("flight-simulator", robot.home, duration=0.5, rate=100.0)
    res = loopdyn.inverse_trajectory(robot, traj, keep_theta=True, condition=False)
    direct = stewart_friction(robot, res.qd)
    np.testing.assert_array_equal(direct, 25.0 * np.tanh(res.qd / FRICTION_WIDTH))
    from loopdyn.kinematics.jacobians import jacobians  # the projection, L_Jᵀ τ_J

    for i in (0, 17, 50):
        L = jacobians(robot, res.theta[i]).L
        tau = np.zeros((6, 6))
        for j, leg in enumerate(robot.legs):
            tau[j, leg.k] = direct[i, j]
        np.testing.assert_allclose(np.einsum("jab,ja->b", L, tau), direct[i], atol=1e-9)
    plain = loopdyn.load("flight-simulator")
    assert stewart_has_friction(plain) == (False, False)
    assert stewart_friction(plain, res.qd) is None


def test_stewart_cli_friction_columns_and_unchanged_efforts(tmp_path: Path,
                                                            capsys) -> None:
    """With friction: the efforts file's columns f1 … qd6 are those without friction,
    bit for bit, then f<i>.friction; the report's figures are of the sum."""
    robot = loopdyn.load("flight-simulator")
    traj_path = tmp_path / "traj.csv"
    traj_path.write_text(trajectory_text(sample_trajectory(
        "flight-simulator", robot.home, duration=0.5, rate=100.0)))
    rubbing, export = tmp_path / "rubbing.csv", tmp_path / "export.csv"
    clean = _with_friction(tmp_path / "clean", actuated=0.0, passive=0.0)
    assert main(["inverse", str(clean), str(traj_path), "-o", str(export), "--quiet"]) == 0
    model = _with_friction(tmp_path / "fs", actuated=40.0, passive=3.0, reduction=20.0)
    rep = tmp_path / "r.json"
    assert main(["inverse", str(model), str(traj_path), "-o", str(rubbing), "--quiet",
                 "--report", str(rep), "--gear", "f2=5"]) == 0
    capsys.readouterr()
    a, b = (p.read_text().splitlines() for p in (export, rubbing))
    head = a[0].split(",")
    assert b[0].split(",") == head + [f"f{i}.friction" for i in range(1, 7)]
    cut = [",".join(row.split(",")[:len(head)]) for row in b]
    assert cut == a  # bit for bit
    data = np.loadtxt(rubbing, delimiter=",", skiprows=1)
    doc = json.loads(rep.read_text())
    for i, act in enumerate(doc["actuators"]):
        total = data[:, 1 + i] + data[:, 19 + i]
        assert act["effort"]["peak"] == pytest.approx(np.abs(total).max(), rel=1e-12)
        assert act["friction"]["included"] and act["friction"]["peak"] > 30
        assert act["motor"]["gear"] == (5.0 if i == 1 else 20.0)
        assert act["motor"]["torque"]["peak"] == pytest.approx(
            act["effort"]["peak"] / act["motor"]["gear"], rel=1e-12)
    assert any("armature" in n for n in doc["notes"])


def test_report_of_the_cli_matches_the_api(tmp_path: Path, capsys) -> None:
    """``--report`` writes the API's figures; the closing line names the worst margin;
    the efforts file is the one written without ``--report``, byte for byte."""
    robot = loopdyn.load("servo-rus")
    traj = sample_trajectory("servo-rus", robot.home, duration=0.6, rate=100.0)
    path = tmp_path / "traj.csv"
    path.write_text(trajectory_text(traj))
    out, rep, bare = tmp_path / "e.csv", tmp_path / "r.json", tmp_path / "bare.csv"
    assert main(["inverse", "servo-rus", str(path), "-o", str(bare), "--quiet"]) == 0
    assert main(["inverse", "servo-rus", str(path), "-o", str(out), "--report",
                 str(rep)]) == 0
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert out.read_bytes() == bare.read_bytes()
    doc = json.loads(rep.read_text())
    res = loopdyn.inverse_trajectory(robot, loopdyn.read_trajectory(path))
    api = stewart_sizing(robot, res.t, res.efforts, res.qd, trajectory=str(path))
    assert doc == json.loads(api.to_json())
    assert doc["format"] == "loopdyn-report/1" and doc["samples"] == len(traj.t)
    assert [a["name"] for a in doc["actuators"]] == [f"f{i}" for i in range(1, 7)]
    assert doc["actuators"][0]["effort"]["rating"] == 1.1
    worst = api.worst()
    assert line.endswith(f"; worst margin: {worst}")
    assert re.search(r"worst margin: f\d (effort|rate) at \d+ % of its rating$", line)
    assert f"and {rep}" in line


def test_figure_with_ratings_and_margins() -> None:
    from loopdyn.viz import plots

    robot = loopdyn.load("seed-sru")
    traj = sample_trajectory("seed-sru", robot.home, duration=0.3, rate=100.0)
    res = loopdyn.inverse_trajectory(robot, traj)
    peak = np.abs(res.efforts).max()
    rep = size_actuators(res.t, res.efforts, res.qd, names=[f"f{i}" for i in range(1, 7)],
                         effort_ratings=[1.25 * peak] * 6, rate_ratings=[0.0] * 6)
    fig = plots.figure_inverse(res, robot, traj, sizing=rep)
    axes = fig.get_axes()
    assert len(axes) == 5
    assert axes[1].get_ylabel() == "actuated joint rate [rad/s]"
    flat = [ln.get_ydata() for ln in axes[0].get_lines() if len(ln.get_ydata()) == 2]
    assert sorted(float(y[0]) for y in flat) == pytest.approx([-1.25 * peak, 1.25 * peak])
    labels = axes[0].get_legend_handles_labels()[1]
    assert labels[0] == f"f1 {100 * rep.actuators[0].effort.fraction:.0f}%"
    assert "worst margin: f" in fig._suptitle.get_text()
    assert len(plots.figure_inverse(res, robot).get_axes()) == 4  # without: as before


# --- mechanisms: friction before the projection, armature, MJCF ratings ------------------
A, B, C, D = 0.2, 0.5, 0.4, 0.6  # crank, coupler, rocker, ground [m]
THETA0 = 1.0


def _fourbar(tmp_path: Path, friction: tuple[float, float, float] = (0.0, 0.0, 0.0),
             armature: float = 0.0, name: str = "fourbar.xml") -> Path:
    """A four-bar (crank actuated, gear 2, forcerange ±3 N m), drawn closed at THETA0."""
    px, py = A * np.cos(THETA0), A * np.sin(THETA0)
    L = np.hypot(D - px, -py)
    phi_b = np.arctan2(-py, D - px) + np.arccos((B**2 + L**2 - C**2) / (2 * B * L))
    tip = np.array([px + B * np.cos(phi_b), py + B * np.sin(phi_b)])
    phi_c = np.arctan2(tip[1], tip[0] - D)
    t, cb, c = (repr(float(np.degrees(x))) for x in (THETA0, phi_b - THETA0, phi_c))
    fc, fb, fr = friction
    text = f"""<mujoco model="fourbar">
  <option gravity="0 -9.81 0"/>
  <default><default class="bar">
    <joint type="hinge" axis="0 0 1" armature="{armature}"/>
    <geom type="capsule" size="0.015" density="2700"/>
  </default></default>
  <worldbody>
    <body name="crank" childclass="bar" euler="0 0 {t}">
      <joint name="crank" ref="{t}" frictionloss="{fc}"/>
      <geom fromto="0 0 0 {A} 0 0"/>
      <body name="coupler" pos="{A} 0 0" euler="0 0 {cb}">
        <joint name="coupler" ref="{cb}" frictionloss="{fb}"/>
        <geom fromto="0 0 0 {B} 0 0" size="0.01"/>
      </body>
    </body>
    <body name="rocker" childclass="bar" pos="{D} 0 0" euler="0 0 {c}">
      <joint name="rocker" ref="{c}" frictionloss="{fr}"/>
      <geom fromto="0 0 0 {C} 0 0"/>
    </body>
  </worldbody>
  <equality><connect name="loop" body1="coupler" body2="rocker" anchor="{B} 0 0"/></equality>
  <actuator><motor name="drive" joint="crank" gear="2" forcerange="-3 3"/></actuator>
</mujoco>"""
    path = tmp_path / name
    path.write_text(text)
    return path


def _crank_motion(n: int = 2001, duration: float = 1.0):
    """crank = THETA0 + 0.6 t + 0.4 t² with its exact rates and accelerations."""
    t = np.linspace(0.0, duration, n)
    u = THETA0 + 0.6 * t + 0.4 * t**2
    return t, u[:, None], (0.6 + 0.8 * t)[:, None], np.full((n, 1), 0.8)


def _mechanism_inverse(path: Path, mech=None):
    from loopdyn.mechanism.dynamics import inverse_trajectory
    from loopdyn.mechanism.loading import load_mechanism

    asm = load_mechanism(path)
    mech = asm.mech if mech is None else mech
    t, u, ud, udd = _crank_motion()
    return asm, mech, inverse_trajectory(mech, t, u, ud, udd, q_start=asm.q_home)


def _tree_rates(mech, t, Q) -> np.ndarray:
    """The tree's velocities by central differences of its configurations."""
    model = mech.model
    d = np.array([pin.difference(model, Q[i], Q[i + 1]) for i in range(len(Q) - 1)])
    dt = np.diff(t)[:, None]
    v = np.empty((len(Q), model.nv))
    v[1:-1] = 0.5 * (d[1:] / dt[1:] + d[:-1] / dt[:-1])
    v[0] = 2 * d[0] / dt[0] - v[1]
    v[-1] = 2 * d[-1] / dt[-1] - v[-2]
    return v


def test_mechanism_friction_by_power_balance(tmp_path: Path) -> None:
    """Friction on the crank and on both passive joints: the actuator's term, times the
    gear and the crank rate, takes the energy ∫ Σ μ tanh(v/w) v dt of the three joints
    (v by finite differences of the tree's configurations)."""
    mu = (0.05, 0.2, 0.1)
    _, mech, res = _mechanism_inverse(_fourbar(tmp_path, mu))
    np.testing.assert_array_equal(mech.friction, mu)
    fr = mechanism_friction(mech, res.q, res.v)
    qd = res.v[:, mech.act_v]
    taken = _integral(res.t, (fr * mech.gear * qd)[:, 0])
    v = _tree_rates(mech, res.t, res.q)
    joints = _integral(res.t, np.sum(friction_effort(np.array(mu), v) * v, axis=1))
    print(f"\nfour-bar friction energy: efforts' term {taken:.9g} J, joints {joints:.9g} J, "
          f"relative {abs(taken - joints) / joints:.1e}")
    assert abs(taken - joints) < 1e-5 * joints
    crank_only = _integral(res.t, mu[0] * np.tanh(qd[:, 0] / FRICTION_WIDTH) * qd[:, 0])
    assert joints - crank_only > 0.5 * joints  # the passive joints' friction counts
    rep = mechanism_sizing(mech, res.t, res.phi, qd, fr)
    assert rep.actuators[0].friction_energy == pytest.approx(taken, rel=1e-12)
    # the rating: the motor's forcerange × gear, joint side
    assert rep.actuators[0].effort.rating == 6.0
    assert rep.actuators[0].motor_torque.rating == 3.0


def test_mechanism_armature_by_power_balance(tmp_path: Path) -> None:
    """Armature on every joint: the efforts with it less those without do the work
    Σ ½ armature (v(T)² − v(0)²) over the motion."""
    arm = 0.02
    _, mech, res = _mechanism_inverse(_fourbar(tmp_path, armature=arm))
    np.testing.assert_allclose(mech.armature, arm)
    bare = dataclasses.replace(mech, armature=np.zeros(mech.nv))
    _, _, res0 = _mechanism_inverse(tmp_path / "fourbar.xml", bare)
    qd = res.v[:, mech.act_v]
    work = _integral(res.t, ((res.phi - res0.phi) * mech.gear * qd)[:, 0])
    kinetic = 0.5 * arm * float(np.sum(res.v[-1] ** 2) - np.sum(res.v[0] ** 2))
    print(f"\nfour-bar armature: work {work:.9g} J, Δ(½ a v²) {kinetic:.9g} J, "
          f"relative {abs(work - kinetic) / kinetic:.1e}")
    assert abs(work - kinetic) < 1e-6 * kinetic


def test_mechanism_cli_report_friction_and_nothing_changed_without_it(
        tmp_path: Path, capsys) -> None:
    plain = _fourbar(tmp_path, name="plain.xml")
    rubbing = _fourbar(tmp_path, (0.05, 0.2, 0.1), name="rubbing.xml")
    t, u, ud, udd = _crank_motion(201)
    traj = tmp_path / "traj.csv"
    rows = ["t,crank,crank_d,crank_dd"] + [",".join(repr(float(x)) for x in row) for row in
                                           zip(t, u[:, 0], ud[:, 0], udd[:, 0])]
    traj.write_text("\n".join(rows) + "\n")
    e0, e1, rep, png = (tmp_path / n for n in ("e0.csv", "e1.csv", "r.json", "p.png"))
    assert main(["inverse", str(plain), str(traj), "-o", str(e0), "--quiet"]) == 0
    assert main(["inverse", str(rubbing), str(traj), "-o", str(e1), "--report", str(rep),
                 "--plot", str(png)]) == 0
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert "worst margin: crank effort at" in line and f"and {png} and {rep}" in line
    a, b = e0.read_text().splitlines(), e1.read_text().splitlines()
    # (gear 2: crank the actuator side, crank.joint the joint side)
    assert a[0] == "t,crank,crank.q,crank.qd,crank.joint" and b[0] == a[0] + ",crank.friction"
    assert [r.rsplit(",", 1)[0] for r in b] == a  # the rigid-body efforts, bit for bit
    doc = json.loads(rep.read_text())
    act = doc["actuators"][0]
    data = np.loadtxt(e1, delimiter=",", skiprows=1)
    assert act["motor"]["gear"] == 2.0
    assert act["motor"]["torque"]["peak"] == pytest.approx(
        np.abs(data[:, 1] + data[:, 5]).max(), rel=1e-12)  # the CSV is the actuator side
    np.testing.assert_allclose(data[:, 4], 2.0 * data[:, 1], rtol=1e-14, atol=1e-300)
    assert act["effort"]["peak"] == pytest.approx(2 * act["motor"]["torque"]["peak"])
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert doc["worst"]["actuator"] == "crank"


# --- bad inputs: one line, exit 2, nothing written ----------------------------------------
def test_bad_report_and_gear_options(tmp_path: Path, capsys) -> None:
    robot = loopdyn.load("servo-rus")
    path = tmp_path / "traj.csv"
    path.write_text(trajectory_text(sample_trajectory("servo-rus", robot.home,
                                                      duration=0.1)))
    out = tmp_path / "e.csv"
    base = ["inverse", "servo-rus", str(path), "-o", str(out)]
    missing = tmp_path / "no" / "r.json"
    assert_refused(capsys, base + ["--report", str(missing)], out, "does not exist")
    assert not missing.parent.exists()
    assert_refused(capsys, base + ["--report", str(out)], out, "same file as -o")
    assert_refused(capsys, base + ["--report", str(path)], out, "is also an input")
    assert_refused(capsys, base + ["--report", str(tmp_path)], out, "is a folder")
    rep = tmp_path / "r.json"
    for gear, needle in (("0", "finite and non-zero"), ("f9=3", "'f9' is not an actuator"),
                         ("x", "expected a ratio")):
        assert_refused(capsys, base + ["--report", str(rep), "--gear", gear], out, needle)
        assert not rep.exists()
    assert_refused(capsys, ["inverse", "servo-rus", str(path), "-o", "-", "--report", "-"],
                   rep, "--report")
    # a run that fails on its samples, or --strict past a rating: neither file
    far = tmp_path / "far.csv"
    far.write_text(path.read_text().replace(",0.15,", ",1.15,"))
    assert_refused(capsys, ["inverse", "servo-rus", str(far), "-o", str(out), "--report",
                            str(rep)], out, f"{far}: sample 1")
    assert not rep.exists()
    strict = tmp_path / "strict.xml"
    strict.write_text(_fourbar(tmp_path).read_text().replace('forcerange="-3 3"',
                                                               'forcerange="-0.01 0.01"'))
    t, u, _, _ = _crank_motion(21)
    traj = tmp_path / "crank.csv"
    traj.write_text("t,crank\n" + "".join(f"{float(a)!r},{float(b)!r}\n"
                                          for a, b in zip(t, u[:, 0])))
    assert_refused(capsys, ["inverse", str(strict), str(traj), "-o", str(out), "--report",
                            str(rep), "--strict"], out, "exceeds its limit", "--strict")
    assert not rep.exists()
    assert_refused(capsys, ["inverse", str(strict), str(traj), "-o", str(out), "--gear",
                            "3"], out, "--gear")
    assert not list(tmp_path.glob(".r.json.*"))
