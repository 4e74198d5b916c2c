"""``loopdyn info`` says what a user needs to write a trajectory from home: the actuated
joints' home values, the task frame's home pose, the frames a task may name; ``info
--json`` gives the same for scripts, for every model (a Stewart robot's of its
mechanism). Checked against the assembled model itself."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from helpers import assert_refused
from test_conditioning import fivebar_xml

import loopdyn
from loopdyn.cli import main
from loopdyn.mechanism import kinematics as kin


@pytest.fixture()
def fivebar(tmp_path: Path) -> Path:
    path = tmp_path / "fivebar.xml"
    path.write_text(fivebar_xml())
    return path


def test_info_gives_the_home_the_task_and_the_frames(fivebar: Path, capsys) -> None:
    assert main(["info", str(fivebar), "--task", "tip0:xz", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    asm = loopdyn.load(fivebar, task="tip0:xz")
    mech = asm.mech
    s = kin.Scratch.of(mech)
    homes = [asm.q_home[mech.model.idx_qs[int(j)]] for j in mech.act_j]  # one-angle joints
    assert list(doc["actuated"]) == list(mech.actuated)
    for (name, a), value in zip(doc["actuated"].items(), homes):
        assert a["home"] == pytest.approx(float(value), abs=1e-15) and a["unit"] == "rad"
    np.testing.assert_allclose(doc["task"]["home"], kin.task_pose(mech, s, asm.q_home),
                               atol=1e-15)
    assert doc["task"]["frame"] == "tip0" and doc["task"]["mask"] == "xz"
    named = doc["frames"]["bodies"] + doc["frames"]["sites"] + doc["frames"]["other"]
    assert "tip0" in named
    assert sorted(named) == sorted(f.name for f in list(mech.model.frames)[1:])
    assert set(doc["frames"]["sites"]) >= {"tip0"}  # an MJCF site, as --task names it
    assert doc["mobility"] == {"gruebler_kutzbach": doc["joint_velocities"]
                               - doc["closure_rows"], "by_rank": 2}
    assert doc["conditioning"] >= 1.0 and doc["home_residual"] < 1e-12
    # the text says the same
    assert main(["info", str(fivebar), "--task", "tip0:xz"]) == 0
    text = capsys.readouterr().out
    first = next(iter(doc["actuated"]))
    assert f"actuated joints at home: {first} {doc['actuated'][first]['home']:.6g} rad" in text
    assert "task frame tip0 at home: xyz" in text and "frames a task may name: " in text


def test_info_json_of_a_stewart_robot_is_its_mechanisms(capsys) -> None:
    assert main(["info", "servo-rus", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    robot = loopdyn.load("servo-rus")
    assert len(doc["actuated"]) == 6 and doc["task"]["frame"] == "platform"
    np.testing.assert_allclose(doc["task"]["home"][:3], robot.home.p, atol=1e-12)
    homes = [a["home"] for a in doc["actuated"].values()]
    np.testing.assert_allclose(homes, [robot.theta_home[j, leg.k]
                                       for j, leg in enumerate(robot.legs)], atol=1e-12)
    assert doc["mobility"]["by_rank"] == 6 and not doc["idle_modes"]


def test_assemble_gives_an_mjcf_a_home_keyframe_that_closes_its_loops(tmp_path: Path,
                                                                     capsys) -> None:
    """The five-bar MJCF with a keyframe home whose elbows leave the loop open: assemble
    writes the same file (its comment kept) with the keyframe closing it, the motors at
    their home values; MuJoCo compiles it and puts the two tips together there."""
    import mujoco

    text = fivebar_xml().replace("<mujoco model=\"fivebar\">",
                                 "<mujoco model=\"fivebar\">\n  <!-- the user's note -->")
    m0 = mujoco.MjModel.from_xml_string(text)
    qpos = np.zeros(m0.nq)
    motors = [mujoco.mj_name2id(m0, mujoco.mjtObj.mjOBJ_JOINT, n) for n in ("motor0", "motor1")]
    qpos[[m0.jnt_qposadr[j] for j in motors]] = [0.05, -0.04]
    src = tmp_path / "open.xml"
    src.write_text(text.replace("</mujoco>", '  <keyframe><key name="home" qpos="'
                                + " ".join(f"{x:g}" for x in qpos) + '"/></keyframe>\n</mujoco>'))
    d = mujoco.MjData(m0)
    m_open = mujoco.MjModel.from_xml_path(str(src))
    mujoco.mj_resetDataKeyframe(m_open, d, 0)
    mujoco.mj_forward(m_open, d)
    tips = [mujoco.mj_name2id(m_open, mujoco.mjtObj.mjOBJ_SITE, n) for n in ("tip0", "tip1")]
    assert np.linalg.norm(d.site_xpos[tips[0]] - d.site_xpos[tips[1]]) > 1e-3  # open
    out = tmp_path / "closed.xml"
    assert main(["assemble", str(src), "-o", str(out)]) == 0
    assert "keyframe 'home': every loop closed" in capsys.readouterr().err
    assert "the user's note" in out.read_text()
    m = mujoco.MjModel.from_xml_path(str(out))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco.mj_forward(m, d)
    assert np.linalg.norm(d.site_xpos[tips[0]] - d.site_xpos[tips[1]]) < 1e-12
    np.testing.assert_allclose(d.qpos[[m.jnt_qposadr[j] for j in motors]], [0.05, -0.04])
    assert np.abs(loopdyn.load(out).correction).max() < 1e-12
    json_out = tmp_path / "closed.json"
    line = assert_refused(capsys, ["assemble", str(src), "-o", str(json_out)], json_out)
    assert "into an MJCF (.xml)" in line
    again = tmp_path / "again.xml"
    line = assert_refused(capsys, ["assemble", str(src), "-o", str(again), "--fix-base"],
                          again)
    assert "as the file has it" in line
