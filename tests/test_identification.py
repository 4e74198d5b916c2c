"""Identification (issue 23, item 3; loopdyn identify, loopdyn.identification): synthetic
measurements made by the inverse dynamics of a model whose inertias, viscous and
Coulomb friction differ from the file's (the engine's efforts plus the friction, an
independent computation from the regressor's) give the true base parameters back
without noise, and within the reported standard deviations with noise (over many
seeds); the identified model, written in the input's format and read back, predicts the
efforts of another trajectory. On the Delta (MJCF), the flight simulator (a Stewart
robot: its v1 columns) and the two arms holding a box (redundant coordinates and
actuation; a mechanism file and its URDF)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers import assert_refused

import loopdyn
from loopdyn.cli import main
from loopdyn.identification import (Measurements, fit, joint_mechanism,
                                    prior_parameters, regressor, structural_base)
from loopdyn.inertia import physical
from loopdyn.mechanism.dynamics import inverse_sample, inverse_trajectory
from loopdyn.mechanism.kinematics import Scratch, coordinates, joint_values

REPO = Path(__file__).resolve().parents[1]
DELTA = REPO / "urdf" / "delta" / "delta.xml"
TWO_ARMS = REPO / "urdf" / "two-arms" / "two-arms.json"


def excitation(u0, n: int, duration: float, amplitude: float, seed: int = 0):
    """Three harmonics per coordinate about u0, random phases: (t, u, u̇, ü)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, duration, n)
    k = len(u0)
    u, ud, udd = np.tile(u0, (n, 1)).astype(float), np.zeros((n, k)), np.zeros((n, k))
    for j in range(k):
        for h in range(1, 4):
            w = 2 * np.pi * h / duration
            a, b = rng.normal(size=2) * amplitude / h
            u[:, j] += a * np.sin(w * t) + b * (np.cos(w * t) - 1)
            ud[:, j] += a * w * np.cos(w * t) - b * w * np.sin(w * t)
            udd[:, j] -= w * w * (a * np.sin(w * t) + b * np.cos(w * t))
    return t, u, ud, udd


def perturbed(mech, seed: int = 1, friction: bool = True):
    """The true robot: every body's mass, mass centre and inertia moved from the file's
    (a physical body still), the actuated joints' viscous and Coulomb friction set."""
    rng = np.random.default_rng(seed)
    model = pin.Model(mech.model)
    for j in range(1, model.njoints):
        I = model.inertias[j]
        model.inertias[j] = pin.Inertia(I.mass * rng.uniform(0.8, 1.3),
                                        I.lever + rng.normal(size=3) * 0.01,
                                        I.inertia * rng.uniform(0.8, 1.3))
    damping = mech.damping.copy()
    damping[mech.act_v] = rng.uniform(0.05, 0.3, len(mech.act_v))
    fr = np.zeros(model.nv)
    if friction:
        fr[mech.act_v] = rng.uniform(0.1, 0.5, len(mech.act_v))
    return dataclasses.replace(mech, model=model, damping=damping, friction=fr)


def measured(true, q_home, t, u, ud, udd):
    """The true robot's efforts (the reference inverse dynamics, idle modes held) plus
    its Coulomb friction on the actuator side."""
    res = inverse_trajectory(true, t, u, ud, udd, q_start=q_home, idle="held",
                             max_condition=None)
    return res.phi + true.friction[true.act_v] * np.sign(ud) / true.gear


def write_data(path: Path, names, t, phi, q, qd=None, qdd=None, version1=False) -> Path:
    k = len(names)
    if version1:
        cols = ([f"f{i + 1}" for i in range(k)] + [f"q{i + 1}" for i in range(k)]
                + ([f"qd{i + 1}" for i in range(k)] if qd is not None else [])
                + ([f"qdd{i + 1}" for i in range(k)] if qdd is not None else []))
    else:
        cols = (list(names) + [f"{n}.q" for n in names]
                + ([f"{n}.qd" for n in names] if qd is not None else [])
                + ([f"{n}.qdd" for n in names] if qdd is not None else []))
    rows = np.column_stack([t, phi, q] + [x for x in (qd, qdd) if x is not None])
    path.write_text(",".join(["t", *cols]) + "\n" + "".join(
        ",".join(repr(float(a)) for a in r) + "\n" for r in rows))
    return path


@pytest.fixture(scope="module")
def delta():
    asm = loopdyn.load(DELTA)
    mech = joint_mechanism(asm.mech)
    true = perturbed(mech)
    u0 = coordinates(mech, Scratch.of(mech), asm.q_home)
    t, u, ud, udd = excitation(u0, 400, 4.0, 0.3)
    return asm, mech, true, (t, u, ud, udd, measured(true, asm.q_home, t, u, ud, udd))


def _base_error(ident, true) -> float:
    want = ident.base_of(prior_parameters(true))
    return float(np.abs(ident.base - want).max() / np.abs(want).max())


def test_the_deltas_base_parameters_come_back_and_its_model_predicts(delta, tmp_path
                                                                     ) -> None:
    """Noiseless: the base parameters to 1e-8 of the largest (measured 2e-13); the
    identified MJCF, read back by loopdyn, gives another trajectory's efforts to 1e-9
    of their size (measured 2e-13), where the file's own is 15 % off."""
    asm, mech, true, (t, u, ud, udd, phi) = delta
    data = write_data(tmp_path / "data.csv", mech.actuated, t, phi, u, ud, udd)
    out = tmp_path / "out"
    assert main(["identify", str(DELTA), str(data), "-o", str(out), "--quiet"]) == 0
    report = json.loads((out / "identification.json").read_text())
    assert len(report["base_parameters"]) == 40 and report["condition_number"] < 1e4
    ident = loopdyn.identify(asm, loopdyn.read_measurements(data, asm))
    assert _base_error(ident, true) < 1e-8
    assert np.allclose([b["value"] for b in report["base_parameters"]], ident.base,
                       rtol=1e-12, atol=1e-15)
    new = loopdyn.load(out / "delta.xml")
    t2, u2, ud2, udd2 = excitation(u[0], 200, 2.0, 0.2, seed=5)
    want = measured(true, asm.q_home, t2, u2, ud2, udd2)
    got = measured(joint_mechanism(new.mech), new.q_home, t2, u2, ud2, udd2)
    old = measured(mech, asm.q_home, t2, u2, ud2, udd2)
    scale = np.abs(want).max()
    assert np.abs(got - want).max() < 1e-9 * scale
    assert np.abs(old - want).max() > 0.1 * scale


def _noise_case(name: str):
    """(mechanism, q_home, true robot, t, u, ud, udd, efforts, noise per actuator) of a
    model's synthetic measurements (the two arms: their joints along a box motion)."""
    if name == "two-arms":
        asm = loopdyn.load(TWO_ARMS)
        task = asm.mech
        true = perturbed(task, friction=False)
        u0 = coordinates(task, Scratch.of(task), asm.q_home)
        t, u, ud, udd = excitation(u0, 200, 3.0, 0.05)
        res = inverse_trajectory(true, t, u, ud, udd, q_start=asm.q_home, idle="held",
                                 max_condition=None)
        s = Scratch.of(true)
        vd = np.array([inverse_sample(true, s, res.q[i], ud[i], udd[i], idle="held").vdot
                       for i in range(len(t))])
        mech = joint_mechanism(task)
        q = np.array([joint_values(mech, x) for x in res.q])
        phi = res.phi
        return (mech, asm.q_home, joint_mechanism(true), t, q, res.v[:, mech.act_v],
                vd[:, mech.act_v], phi, np.full(12, 0.01 * np.abs(phi).max()))
    if name == "flight-simulator":
        robot = loopdyn.load(name)
        mech = joint_mechanism(robot.mech)
        true = perturbed(mech)
        u0 = coordinates(mech, Scratch.of(mech), robot.q_home)
        t, u, ud, udd = excitation(u0, 150, 2.0, 0.1, seed=2)
        phi = measured(true, robot.q_home, t, u, ud, udd)
        return (mech, robot.q_home, true, t, u, ud, udd, phi,
                np.linspace(0.005, 0.02, 6) * np.abs(phi).max())
    asm = loopdyn.load(DELTA)
    mech = joint_mechanism(asm.mech)
    true = perturbed(mech)
    u0 = coordinates(mech, Scratch.of(mech), asm.q_home)
    t, u, ud, udd = excitation(u0, 400, 4.0, 0.3)
    phi = measured(true, asm.q_home, t, u, ud, udd)
    return (mech, asm.q_home, true, t, u, ud, udd, phi,
            np.array([0.01, 0.02, 0.005]) * np.abs(phi).max())


@pytest.mark.parametrize("name, seeds", [("delta", 60), ("flight-simulator", 50),
                                         ("two-arms", 15)])
def test_with_noise_the_estimates_fall_within_their_standard_deviations(name, seeds
                                                                        ) -> None:
    """Noise of 0.5–2 % of the largest effort (different per motor; the two arms', whose
    least-norm efforts give one projection, the same), many seeds: the errors of the
    base parameters over their reported standard deviations have a mean square of 1
    (within [0.85, 1.15]; measured 0.96 on the Delta) and 95 % of them lie within two
    (within [0.93, 0.97]; measured 95.9 %); the noise is estimated to within 15 %."""
    mech, q_home, true, t, u, ud, udd, phi, sigma = _noise_case(name)
    base = structural_base(mech, q_home)
    R, y0, Bs = regressor(mech, q_home, Measurements(t, u, ud, udd, phi))
    rng = np.random.default_rng(0)
    z, est = [], []
    for _ in range(seeds):
        noise = rng.normal(size=phi.shape) * sigma
        ident = fit(mech, R, y0 + np.einsum("nij,nj->ni", Bs, noise), Bs, base, full=False)
        z.append((ident.base - ident.base_of(prior_parameters(true))) / ident.std)
        est.append(ident.sigma / sigma)
    z = np.array(z)
    assert 0.85 < np.mean(z**2) < 1.15, np.mean(z**2)
    assert 0.93 < np.mean(np.abs(z) < 2) < 0.97, np.mean(np.abs(z) < 2)
    assert np.abs(np.mean(est, axis=0) - 1).max() < 0.15


def test_the_flight_simulators_base_parameters_come_back(tmp_path, capsys) -> None:
    """A Stewart robot's v1 efforts file (f1…, q1…, qd1…, qdd1…), 120 samples: 172 base
    parameters, back to 1e-8 of the largest (measured 9e-10, condition number 1e7),
    physical full parameters; its description keeps its own inertias, so the command is refused in
    one line without --report-only, and with it writes the report alone, the API's
    numbers."""
    robot = loopdyn.load("flight-simulator")
    mech = joint_mechanism(robot.mech)
    true = perturbed(mech)
    u0 = coordinates(mech, Scratch.of(mech), robot.q_home)
    t, u, ud, udd = excitation(u0, 120, 2.0, 0.1, seed=2)
    phi = measured(true, robot.q_home, t, u, ud, udd)
    data = write_data(tmp_path / "d.csv", mech.actuated, t, phi, u, ud, udd, version1=True)
    ident = loopdyn.identify(robot, loopdyn.read_measurements(data, robot))
    assert len(ident.base) == 172
    assert _base_error(ident, true) < 1e-8
    assert all(physical(ident.parameters[10 * b:10 * b + 10])
               for b in range(mech.model.njoints - 1))
    out = tmp_path / "out"
    assert_refused(capsys, ["identify", "flight-simulator", str(data), "-o", str(out)],
                   out, "report-only")
    assert main(["identify", "flight-simulator", str(data), "-o", str(out),
                 "--report-only", "--quiet"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["identification.json"]
    report = json.loads((out / "identification.json").read_text())
    assert np.allclose([b["value"] for b in report["base_parameters"]], ident.base,
                       rtol=1e-9, atol=1e-12 * np.abs(ident.base).max())


def test_the_two_arms_are_identified_through_their_mechanism_file(tmp_path) -> None:
    """Twelve measured joints for six freedoms, twelve motors (least-norm efforts):
    86 base parameters back to 1e-8 (measured 1e-10); the identified mechanism file
    and URDF, read back, give another motion's least-norm efforts to 1e-8 of their
    size, where the file's own are 5 % off."""
    asm = loopdyn.load(TWO_ARMS)
    task = asm.mech
    true = perturbed(task, friction=False)
    u0 = coordinates(task, Scratch.of(task), asm.q_home)

    def joints_of(mech, seed, n, duration, amplitude):
        t, u, ud, udd = excitation(u0, n, duration, amplitude, seed)
        res = inverse_trajectory(mech, t, u, ud, udd, q_start=asm.q_home, idle="held",
                                 max_condition=None)
        s = Scratch.of(mech)
        vd = np.array([inverse_sample(mech, s, res.q[i], ud[i], udd[i], idle="held").vdot
                       for i in range(n)])
        jm = joint_mechanism(mech)
        q = np.array([joint_values(jm, x) for x in res.q])
        return t, q, res.v[:, jm.act_v], vd[:, jm.act_v], res.phi, res

    t, q, qd, qdd, phi, _ = joints_of(true, 0, 300, 3.0, 0.05)
    jm = joint_mechanism(task)
    data = write_data(tmp_path / "d.csv", jm.actuated, t, phi, q, qd, qdd)
    out = tmp_path / "out"
    assert main(["identify", str(TWO_ARMS), str(data), "-o", str(out), "--quiet"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["identification.json",
                                                     "two-arms.json", "two-arms.urdf"]
    ident = loopdyn.identify(asm, loopdyn.read_measurements(data, asm))
    assert len(ident.base) == 86
    assert _base_error(ident, joint_mechanism(true)) < 1e-8
    new = loopdyn.load(out / "two-arms.json")
    t2, u2, ud2, udd2 = excitation(u0, 60, 1.5, 0.03, seed=4)
    want, got, old = (inverse_trajectory(m, t2, u2, ud2, udd2, q_start=asm.q_home,
                                         idle="held", max_condition=None).phi
                      for m in (true, new.mech, task))
    scale = np.abs(want).max()
    assert np.abs(got - want).max() < 1e-8 * scale
    assert np.abs(old - want).max() > 0.05 * scale


def test_excite_then_inverse_then_identify_on_a_stewart_robot(tmp_path) -> None:
    """loopdyn excite on the flight simulator (a small search budget): a platform pose
    trajectory, from rest at home to rest at home, that ``inverse --strict`` takes
    (every joint within its range, every actuator within its ratings), with a
    condition number below the search's start; its
    efforts file identifies the model back (the report's residual no worse than the
    model's own: both the spline's)."""
    traj, eff, out = tmp_path / "x.csv", tmp_path / "e.csv", tmp_path / "id"
    assert main(["excite", "flight-simulator", "-o", str(traj), "--evaluations", "10",
                 "--duration", "4", "--rate", "25", "--samples", "20", "--quiet"]) == 0
    rows = np.loadtxt(traj, delimiter=",", skiprows=1)
    assert rows.shape == (101, 19)
    assert np.abs(rows[[0, -1], 1:7] - rows[0, 1:7]).max() < 1e-9
    assert np.abs(rows[[0, -1], 7:]).max() < 1e-9  # at rest, no acceleration
    assert np.abs(rows[:, 1:7] - rows[0, 1:7]).max() > 0.01  # it moves
    assert main(["inverse", "flight-simulator", str(traj), "-o", str(eff), "--strict",
                 "--quiet"]) == 0
    assert main(["identify", "flight-simulator", str(eff), "-o", str(out), "--report-only",
                 "--quiet"]) == 0
    report = json.loads((out / "identification.json").read_text())
    assert report["derived"] == ["accelerations"]
    got, model = (np.array(list(report[k].values()))
                  for k in ("residual_rms", "residual_rms_model"))
    assert np.all(got <= model * (1 + 1e-6))


def test_excite_improves_the_condition_number_within_the_ranges() -> None:
    """The search's result against its start on the Delta (40 evaluations on 30
    samples): a lower condition number (at least five times), the motion periodic and
    from rest."""
    from loopdyn.excitation import excite

    asm = loopdyn.load(DELTA)
    res = excite(asm.mech, asm.q_home, duration=4.0, evaluations=40, samples=30, rate=20.0)
    assert res.condition < res.condition_start / 5
    assert np.abs(res.u[-1] - res.u[0]).max() < 1e-9
    assert np.abs(res.ud[[0, -1]]).max() < 1e-9 and np.abs(res.udd[[0, -1]]).max() < 1e-9


def test_bad_data_and_options_are_refused_in_one_line(delta, tmp_path, capsys) -> None:
    """A data file without a joint's values, a partial rates group, a noise for an
    unknown actuator or not for every one, and --task: exit 2, one line naming what is
    wrong, nothing written."""
    asm, mech, true, (t, u, ud, udd, phi) = delta
    names = mech.actuated
    good = write_data(tmp_path / "good.csv", names, t[:50], phi[:50], u[:50], ud[:50])
    lines = good.read_text().splitlines()
    header = lines[0].split(",")
    drop = header.index(f"{names[1]}.q")
    no_q = tmp_path / "no_q.csv"
    no_q.write_text("\n".join(",".join(c for k, c in enumerate(line.split(",")) if k != drop)
                              for line in lines) + "\n")
    drop = header.index(f"{names[2]}.qd")
    partial = tmp_path / "partial.csv"
    partial.write_text("\n".join(",".join(c for k, c in enumerate(line.split(",")) if k != drop)
                                 for line in lines) + "\n")
    out = tmp_path / "out"
    base = ["identify", str(DELTA)]
    assert_refused(capsys, base + [str(no_q), "-o", str(out)], out, f"{names[1]}.q")
    assert_refused(capsys, base + [str(partial), "-o", str(out)], out, f"{names[2]}.qd")
    assert_refused(capsys, base + [str(good), "-o", str(out), "--noise", "nope=1"], out,
                   "'nope'")
    assert_refused(capsys, base + [str(good), "-o", str(out), "--noise", f"{names[0]}=1"],
                   out, "missing")
    assert_refused(capsys, base + [str(good), "-o", str(out), "--task", "tcp:xyz"], out,
                   "--task")
