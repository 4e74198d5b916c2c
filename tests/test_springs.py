"""Joint springs (MJCF stiffness about MuJoCo's qpos_spring, on hinges and slides): in
the inverse dynamics, the forward dynamics and the MJCF export. Checked against MuJoCo
itself: its inverse dynamics (mj_inverse: the applied forces a motion needs, its
passive spring and damping forces included) and a spring-mass oscillator's period."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import loopdyn
from loopdyn.cli import main

ARM = """<mujoco model="sprung-arm">
  <compiler angle="radian"/>
  <option gravity="0 0 -9.81"/>
  <worldbody>
    <body name="upper" pos="0 0 1">
      <joint name="shoulder" type="hinge" axis="0 1 0" stiffness="40" springref="0.3"
             damping="0.5"/>
      <inertial pos="0 0 -0.2" mass="2" diaginertia="0.03 0.03 0.002"/>
      <body name="fore" pos="0 0 -0.4">
        <joint name="elbow" type="hinge" axis="0 1 0" stiffness="15" ref="0.2"/>
        <inertial pos="0 0 -0.15" mass="1" diaginertia="0.01 0.01 0.001"/>
        <body name="slider" pos="0 0 -0.3">
          <joint name="slide" type="slide" axis="1 0 0" stiffness="200" springref="0.05"/>
          <inertial pos="0 0 0" mass="0.5" diaginertia="0.001 0.001 0.001"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="shoulder" joint="shoulder"/>
    <motor name="elbow" joint="elbow" gear="2"/>
    <motor name="slide" joint="slide"/>
  </actuator>
</mujoco>
"""


def test_springs_are_in_the_efforts_as_mujoco_has_them(tmp_path: Path) -> None:
    """A sprung arm along a motion: `loopdyn inverse`'s efforts (actuator side) are
    MuJoCo's inverse dynamics of the same motion (qfrc_inverse over the gear), springs
    about qpos_spring (springref, and ref where none) and damping included."""
    import mujoco

    xml = tmp_path / "arm.xml"
    xml.write_text(ARM)
    t = np.linspace(0.0, 1.0, 21)
    q = np.column_stack([0.5 * np.sin(2 * t), 0.2 - 0.4 * t**2, 0.02 * np.cos(3 * t)])
    qd = np.column_stack([np.cos(2 * t), -0.8 * t, -0.06 * np.sin(3 * t)])
    qdd = np.column_stack([-2 * np.sin(2 * t), -0.8 * np.ones_like(t), -0.18 * np.cos(3 * t)])
    names = ("shoulder", "elbow", "slide")
    traj = tmp_path / "arm.csv"
    header = "t," + ",".join(names) + "," + ",".join(f"{n}_d" for n in names) + "," + \
        ",".join(f"{n}_dd" for n in names)
    np.savetxt(traj, np.column_stack([t, q, qd, qdd]), delimiter=",", header=header,
               comments="", fmt="%.17g")
    out = tmp_path / "e.csv"
    assert main(["inverse", str(xml), str(traj), "-o", str(out), "--quiet"]) == 0
    header = out.read_text().split("\n", 1)[0].split(",")
    rows = np.loadtxt(out, delimiter=",", skiprows=1)
    phi = rows[:, [header.index(n) for n in names]]
    m = mujoco.MjModel.from_xml_path(str(xml))
    d = mujoco.MjData(m)
    gear = np.array([1.0, 2.0, 1.0])
    for i in range(0, 21, 4):
        d.qpos[:], d.qvel[:], d.qacc[:] = q[i], qd[i], qdd[i]
        mujoco.mj_inverse(m, d)
        np.testing.assert_allclose(phi[i] * gear, d.qfrc_inverse, rtol=1e-9, atol=1e-9)
    springs = np.abs(np.array([40 * (q[:, 0] - 0.3), 15 * (q[:, 1] - 0.2),
                               200 * (q[:, 2] - 0.05)])).max()
    assert springs > 1.0  # the springs matter here


def test_a_spring_mass_oscillates_at_its_natural_period(tmp_path: Path) -> None:
    """A slider on a spring (k, m), no gravity along it, no effort: simulate from 2 cm
    off its spring zero; the period is 2π √(m / k)."""
    k, mass = 50.0, 0.8
    xml = tmp_path / "spring.xml"
    xml.write_text(f"""<mujoco model="spring"><option gravity="0 0 -9.81"/><worldbody>
      <body name="cart"><joint name="x" type="slide" axis="1 0 0" stiffness="{k}"/>
        <inertial pos="0 0 0" mass="{mass}" diaginertia="0.01 0.01 0.01"/></body>
      </worldbody><actuator><motor name="x" joint="x"/></actuator></mujoco>""")
    t = np.linspace(0.0, 2.0, 401)
    efforts = tmp_path / "zero.csv"
    np.savetxt(efforts, np.column_stack([t, np.zeros_like(t), np.full_like(t, 0.02),
                                         np.zeros_like(t)]), delimiter=",", comments="",
               header="t,x,x.q,x.qd", fmt="%.17g")
    out = tmp_path / "motion.csv"
    assert main(["simulate", str(xml), str(efforts), "-o", str(out), "--quiet"]) == 0
    header = out.read_text().split("\n", 1)[0].split(",")
    rows = np.loadtxt(out, delimiter=",", skiprows=1)
    x = rows[:, header.index("x")]
    tt = rows[:, 0]
    up = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))  # upward zero crossings
    crossings = tt[up] - x[up] * (tt[up + 1] - tt[up]) / (x[up + 1] - x[up])
    period = float(np.mean(np.diff(crossings)))
    assert period == pytest.approx(2 * np.pi * np.sqrt(mass / k), rel=1e-4)
    assert np.abs(x).max() == pytest.approx(0.02, rel=1e-3)  # no damping: no loss


def test_the_export_keeps_the_springs(tmp_path: Path) -> None:
    import mujoco

    xml = tmp_path / "arm.xml"
    xml.write_text(ARM)
    assert main(["export", str(xml), "--format", "mjcf", "-o", str(tmp_path / "out"),
                 "--quiet"]) == 0
    m0 = mujoco.MjModel.from_xml_path(str(xml))
    m1 = mujoco.MjModel.from_xml_path(str(next((tmp_path / "out").glob("*.xml"))))
    for name in ("shoulder", "elbow", "slide"):
        j0 = mujoco.mj_name2id(m0, mujoco.mjtObj.mjOBJ_JOINT, name)
        j1 = mujoco.mj_name2id(m1, mujoco.mjtObj.mjOBJ_JOINT, name)
        assert m1.jnt_stiffness[j1] == m0.jnt_stiffness[j0]
        assert m1.qpos_spring[m1.jnt_qposadr[j1]] == pytest.approx(
            m0.qpos_spring[m0.jnt_qposadr[j0]], abs=1e-12)
    assert loopdyn.load(xml).mech.springs[0].size == 3
