"""Passive motions integrated between the samples (issue 22, item 4): an idle mode
with a time constant far below the sample interval, stable at 100 Hz and converging
as the tolerance tightens, against MuJoCo's own equations of motion integrated
independently.

The model: a pendulum of two links hanging from the world, the shoulder driven, the
elbow passive with a damper and a spring (MuJoCo's ``damping`` and ``stiffness``): its
own motion is an idle mode with a time constant of about 2 ms (inertia 7e-4 kg m²
about the elbow against 0.3 N m s), so explicit Euler on 10 ms samples diverges."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import loopdyn
import loopdyn.mechanism.idle
from loopdyn.errors import TrajectoryError
from loopdyn.mechanism import MechanismStream
from loopdyn.mechanism.dynamics import inverse_trajectory
from loopdyn.mechanism.fast import inverse_trajectory_fast

PENDULUM = """<mujoco model="passive-elbow">
  <worldbody>
    <body name="upper" pos="0 0 1">
      <joint name="shoulder" type="hinge" axis="0 1 0" damping="0.1"/>
      <inertial pos="0 0 -0.2" mass="2" diaginertia="0.03 0.03 0.002"/>
      <body name="fore" pos="0 0 -0.4">
        <joint name="elbow" type="hinge" axis="0 1 0" damping="0.3" stiffness="0.5"/>
        <inertial pos="0 0 -0.1" mass="0.05" diaginertia="2e-4 2e-4 1e-5"/>
      </body>
    </body>
  </worldbody>
  <actuator><motor name="shoulder" joint="shoulder"/></actuator>
</mujoco>
"""
A, W = 0.5, 2 * np.pi  # the shoulder: A (1 - cos W t), from rest at home


def shoulder(t):
    t = np.asarray(t, dtype=float)
    return A * (1 - np.cos(W * t)), A * W * np.sin(W * t), A * W * W * np.cos(W * t)


@pytest.fixture(scope="module")
def pendulum(tmp_path_factory) -> tuple[Path, object]:
    path = tmp_path_factory.mktemp("idle") / "pendulum.xml"
    path.write_text(PENDULUM)
    return path, loopdyn.load(path)


def mujoco_motion(path: Path, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(elbow angle, elbow rate, shoulder torque) at times t: MuJoCo's equations of
    motion (mj_inverse: the elbow's acceleration is the one that needs no force there)
    with the shoulder prescribed, integrated by scipy's Radau to 1e-12."""
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)

    def forces(tau: float, q2: float, v2: float, a2: float) -> np.ndarray:
        q1, v1, a1 = shoulder(tau)
        d.qpos[:] = q1, q2
        d.qvel[:] = v1, v2
        d.qacc[:] = a1, a2
        mujoco.mj_inverse(m, d)
        return d.qfrc_inverse.copy()

    def elbow_acceleration(tau: float, q2: float, v2: float) -> float:
        f0, f1 = forces(tau, q2, v2, 0.0)[1], forces(tau, q2, v2, 1.0)[1]
        return -f0 / (f1 - f0)  # qfrc_inverse is affine in the acceleration

    sol = solve_ivp(lambda tau, y: [y[1], elbow_acceleration(tau, *y)], (0.0, t[-1]),
                    [0.0, 0.0], method="Radau", t_eval=t, rtol=1e-12, atol=1e-14)
    q2, v2 = sol.y
    torque = np.array([forces(tau, a, b, elbow_acceleration(tau, a, b))[0]
                       for tau, a, b in zip(t, q2, v2)])
    return q2, v2, torque


def run(asm, rate: float, idle_rtol, duration: float = 0.5, fast: bool = False):
    t = np.arange(0.0, duration + 1e-12, 1.0 / rate)
    q1, v1, a1 = shoulder(t)
    engine = inverse_trajectory_fast if fast else inverse_trajectory
    return t, engine(asm.mech, t, q1[:, None], v1[:, None], a1[:, None],
                     q_start=asm.q_home, idle_rtol=idle_rtol)


def elbow(asm, res) -> tuple[np.ndarray, np.ndarray]:
    model = asm.mech.model
    j = model.getJointId("elbow")
    return res.q[:, model.idx_qs[j]], res.v[:, model.idx_vs[j]]


def test_a_stiff_passive_joint_at_100_hz_is_mujocos_motion(pendulum) -> None:
    """At 100 Hz the elbow's motion and the shoulder's torque are MuJoCo's, integrated
    independently, to 1e-6 (rad, rad/s; relative for the torque; measured 3e-10 rad,
    2e-7 rad/s, 8e-8), the elbow deflecting by 0.03 rad; explicit Euler on the samples
    loses the elbow."""
    path, asm = pendulum
    t, res = run(asm, 100.0, 1e-8)
    q2, v2, torque = mujoco_motion(path, t)
    got_q, got_v = elbow(asm, res)
    assert np.abs(q2).max() > 0.02 and np.abs(v2).max() > 0.05
    assert np.abs(got_q - q2).max() < 1e-6 and np.abs(got_v - v2).max() < 1e-6
    assert np.abs(res.phi[:, 0] - torque).max() < 1e-6 * np.abs(torque).max()
    with pytest.raises(TrajectoryError):
        run(asm, 100.0, None)


def test_the_efforts_converge_as_the_tolerance_tightens(pendulum) -> None:
    """Against the run at 1e-11 (the first 0.25 s), the efforts' error falls with the tolerance (1e-3,
    1e-5, 1e-7: by more than ten a step), under 1e-10 of the torque at 1e-7 (the
    default, loopdyn.mechanism.idle.RTOL); against MuJoCo's motion what is left is the
    interpolation of the motion between the samples, which falls with the sampling
    (100 Hz to 400 Hz)."""
    path, asm = pendulum
    t, best = run(asm, 100.0, 1e-11, duration=0.25)
    scale = np.abs(best.phi).max()
    errors = [np.abs(run(asm, 100.0, rtol, duration=0.25)[1].phi - best.phi).max() / scale
              for rtol in (1e-3, 1e-5, 1e-7)]
    assert errors[0] > 10 * errors[1] > 100 * errors[2] and errors[2] < 1e-10, errors
    assert loopdyn.mechanism.idle.RTOL == 1e-7
    t4, fine = run(asm, 400.0, 1e-10, duration=0.1)
    _, _, torque4 = mujoco_motion(path, t4)
    coarse = run(asm, 100.0, 1e-10, duration=0.1)[1]
    err100 = np.abs(coarse.phi[:, 0] - torque4[::4]).max()
    err400 = np.abs(fine.phi[:, 0] - torque4).max()
    assert err400 < err100 < 1e-6 * scale, (err100, err400)


def test_the_compiled_engine_and_the_stream_integrate_them_too(pendulum) -> None:
    """The compiled engine runs this model on the reference's integration (stiff idle
    modes): the same efforts; a stream stepped at 100 Hz gives them too (one sub-stepped
    update a step)."""
    _, asm = pendulum
    t, ref = run(asm, 100.0, loopdyn.mechanism.idle.RTOL)
    _, fast = run(asm, 100.0, loopdyn.mechanism.idle.RTOL, fast=True)
    np.testing.assert_allclose(fast.phi, ref.phi, rtol=0, atol=1e-12)
    stream = MechanismStream(asm)
    q1, v1, a1 = shoulder(t)
    phi = np.array([stream.step(t[i], [q1[i]], [v1[i]], [a1[i]]) for i in range(len(t))])
    assert np.abs(phi - ref.phi).max() < 1e-10 * np.abs(ref.phi).max()


def test_the_report_balances_the_energy_springs_included(pendulum, tmp_path: Path) -> None:
    """``--report``'s energy_balance: the shoulder's work = Δ(kinetic + gravity +
    spring energy) + the dampers' losses, up to the trapezoid rule's error: second
    order (a quarter from 100 Hz to 200 Hz), 1.3e-4 of the terms at 100 Hz; the
    spring's term is there (the elbow's spring stores energy)."""
    import json

    from loopdyn.cli import main

    path, asm = pendulum
    balances = []
    for rate in (100.0, 200.0):
        t = np.arange(0.0, 0.5 + 1e-12, 1.0 / rate)
        traj = tmp_path / f"swing{rate:g}.csv"
        np.savetxt(traj, np.column_stack([t, *shoulder(t)]), delimiter=",", comments="",
                   header="t,shoulder,shoulder.qd,shoulder.qdd", fmt="%.17g")
        report = tmp_path / f"r{rate:g}.json"
        assert main(["inverse", str(path), str(traj), "-o", str(tmp_path / "e.csv"),
                     "--report", str(report), "--quiet"]) == 0
        balances.append(json.loads(report.read_text())["energy_balance"])
    coarse, fine = balances
    assert set(coarse) == {"actuators", "external", "kinetic", "gravity", "springs",
                           "damping", "residual", "relative"}
    assert coarse["relative"] < 2e-4 and coarse["springs"] > 1e-5 and coarse["damping"] > 0.1
    assert 3.5 < coarse["residual"] / fine["residual"] < 4.5, balances


def test_a_free_passive_elbow_is_integrated_by_every_engine(tmp_path: Path) -> None:
    """No damper, no spring: the elbow swings freely (1.3 rad), coupled to the
    shoulder's motion. Explicit Euler on 100 Hz samples would be 14 % off; the compiled
    engine, seeing the coupling, integrates it as the reference does: the shoulder's
    torque is MuJoCo's to 1e-6 of the largest, and so is the stream's."""
    path = tmp_path / "free.xml"
    path.write_text(PENDULUM.replace(' damping="0.3" stiffness="0.5"', '').replace(
        'mass="0.05" diaginertia="2e-4 2e-4 1e-5"', 'mass="0.5" diaginertia="2e-3 2e-3 1e-4"'))
    asm = loopdyn.load(path)
    t, fast = run(asm, 100.0, loopdyn.mechanism.idle.RTOL, fast=True)
    q2, _, torque = mujoco_motion(path, t)
    scale = np.abs(torque).max()
    assert np.abs(q2).max() > 1.0
    assert np.abs(fast.phi[:, 0] - torque).max() < 1e-6 * scale
    _, euler = run(asm, 100.0, None)
    assert np.abs(euler.phi[:, 0] - torque).max() > 0.05 * scale
    stream = MechanismStream(asm)
    q1, v1, a1 = shoulder(t)
    phi = np.array([stream.step(t[i], [q1[i]], [v1[i]], [a1[i]])[0] for i in range(len(t))])
    assert np.abs(phi - torque).max() < 1e-6 * scale
