"""Hostile input on the mechanism path (issue 21): the promises the Stewart path keeps,
kept for every model kind — wrong answers with exit 0 closed at their root.

- A task that leaves a motion the actuators drive undetermined is refused (the flight
  simulator's platform with only its position as the task: its orientation would be
  left to the efforts' least-norm choice; a Delta's tool point without its height).
- A tree joint past its limits along an inverse run is refused, naming the time and the
  joint, as the Stewart path refuses a leg joint past its limits.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_mechanism_examples import delta_xml

import loopdyn
from loopdyn.cli import main
from loopdyn.errors import InputError

REPO = Path(__file__).resolve().parents[1]
TRAJ = REPO / "urdf" / "flight-simulator" / "trajectory.csv"


@pytest.fixture(scope="module")
def delta_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("delta-hostile") / "delta.xml"
    path.write_text(delta_xml())
    return path


@pytest.mark.parametrize("model, task", [("flight-simulator", "platform:xyz"),
                                         ("delta", "tcp:xy"), ("delta", "tcp:z"),
                                         ("two-arms", "box:xyz")])
def test_a_task_that_leaves_an_actuated_motion_free_is_refused(model, task, delta_file,
                                                               tmp_path, capsys) -> None:
    path = {"delta": str(delta_file),
            "two-arms": str(REPO / "urdf" / "two-arms" / "two-arms.json")}.get(model, model)
    with pytest.raises(InputError, match="undetermined"):
        loopdyn.load(path, task=task)
    out = tmp_path / "e.csv"
    assert main(["inverse", path, str(TRAJ), "--task", task, "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"task {task}" in err and "undetermined" in err
    assert not out.exists()


def test_a_task_that_fixes_every_actuated_motion_is_taken(delta_file) -> None:
    """The Delta's rods spin freely under the task xyz (idle modes that move no motor):
    not refused."""
    asm = loopdyn.load(str(delta_file), task="tcp:xyz")
    from loopdyn.mechanism.kinematics import Scratch, shaping

    shp = shaping(asm.mech, Scratch.of(asm.mech), asm.q_home)
    assert shp.idle.shape[1] == 6
    assert np.abs(shp.idle[asm.mech.act_v]).max() < 1e-12


def _rising(robot, height: float, n: int = 101):
    """The flight simulator's platform rising ``height`` from home in 1 s (cosine
    profile): the platform pose and its rates as a trajectory."""
    from loopdyn.io.csvfiles import Trajectory
    from loopdyn.io.derivatives import with_derivatives

    t = np.linspace(0.0, 1.0, n)
    s = (1 - np.cos(np.pi * t)) / 2
    xyz = robot.home.p + np.outer(s, [0.0, 0.0, height])
    rpy = np.tile(robot.home.rpy, (n, 1))
    return with_derivatives(Trajectory(t, xyz, rpy, source="rising", first_line=2))


def test_a_leg_past_its_stroke_is_refused_on_every_engine_at_the_same_sample() -> None:
    """The platform rising 0.8 m: leg 1's slide passes its 2.35 m stroke. The Stewart
    engine refuses it; the same robot as a mechanism (task platform) refuses it at the
    same sample, naming the same joint, on the compiled engine, the reference and the
    stream."""
    from loopdyn import mechanism
    from loopdyn.errors import JointLimitError

    robot = loopdyn.load("flight-simulator")
    traj = _rising(robot, 0.8)
    with pytest.raises(JointLimitError) as stewart:
        loopdyn.inverse(robot, traj)
    asm = loopdyn.load("flight-simulator", task="platform")
    u = np.concatenate([traj.xyz, traj.rpy], axis=1)
    ud = np.concatenate([traj.v, traj.omega], axis=1)
    udd = np.concatenate([traj.a, traj.domega], axis=1)
    found = []
    for method in ("recursive", "textbook"):
        with pytest.raises(JointLimitError) as err:
            mechanism.inverse(asm, traj.t, u, ud, udd, method=method)
        found.append(err.value)
    stream = loopdyn.Stream(asm)
    with pytest.raises(JointLimitError) as err:
        for i in range(len(traj.t)):
            stream.step(traj.t[i], u[i], ud[i], udd[i])
    found.append(err.value)
    for e in found:
        assert e.index == stewart.value.index
        assert e.t == stewart.value.t
        assert "'leg1/leg1_slide' = 2.361" in str(e) and "[1.55, 2.35]" in str(e)
    assert stream._engine.count == stewart.value.index  # it stays at the last good one
    # below the stroke: no refusal, and the efforts of both engines agree
    low = _rising(robot, 0.4)
    a = loopdyn.inverse(robot, low).efforts
    b = mechanism.inverse(asm, low.t, np.concatenate([low.xyz, low.rpy], axis=1),
                          np.concatenate([low.v, low.omega], axis=1),
                          np.concatenate([low.a, low.domega], axis=1)).phi
    assert np.abs(a - b).max() < 1e-8 * np.abs(a).max()


def test_the_command_refuses_a_joint_past_its_mjcf_range(delta_file, tmp_path,
                                                         capsys) -> None:
    """An MJCF hinge's ``range``: a joint trajectory past it is refused, one line
    naming the time and the joint; nothing is written (with or without --strict)."""
    limited = tmp_path / "delta-limited.xml"
    limited.write_text(delta_file.read_text().replace(
        'name="motor0" type="hinge"', 'name="motor0" type="hinge" range="-10 10" '
        'limited="true"'))  # degrees, MuJoCo's default
    t = np.linspace(0.0, 1.0, 41)
    q0 = 0.3 * np.sin(np.pi * t / 2)
    traj = tmp_path / "joints.csv"
    traj.write_text("t,motor0,motor1,motor2\n" + "".join(
        f"{a:.17g},{b:.17g},0,0\n" for a, b in zip(t, q0)))
    out = tmp_path / "e.csv"
    for extra in ([], ["--strict"]):
        assert main(["inverse", str(limited), str(traj), "-o", str(out), *extra]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1, err
        first = int(np.argmax(q0 > np.radians(10.0) + 1e-9))
        assert f"t={t[first]:.6g}" in err and "'motor0'" in err
        assert "[-0.174533, 0.174533]" in err
        assert not out.exists()
    ok = tmp_path / "ok.csv"
    assert main(["inverse", str(delta_file), str(traj), "-o", str(ok), "--quiet"]) == 0


FIVEBAR = REPO / "tests" / "data" / "example-parallel-robots" / "5bar_linkage"


def _fivebar_with(tmp_path: Path, old: str, new: str) -> Path:
    folder = tmp_path / "model"
    folder.mkdir(exist_ok=True)
    text = (FIVEBAR / "robot.urdf").read_text()
    assert old in text
    (folder / "robot.urdf").write_text(text.replace(old, new, 1))
    (folder / "robot.yaml").write_text((FIVEBAR / "robot.yaml").read_text())
    return folder / "robot.urdf"


def _first_mass() -> str:
    import re

    return re.search(r'<mass value="[^"]*"', (FIVEBAR / "robot.urdf").read_text()).group(0)


def _first_inertia() -> str:
    import re

    return re.search(r'ixx="[^"]*"', (FIVEBAR / "robot.urdf").read_text()).group(0)


@pytest.mark.parametrize("old, new, words", [
    ("mass", '<mass value="nan"', "invalid mass nan"),
    ("mass", '<mass value="inf"', "invalid mass inf"),
    ("mass", '<mass value="2.0abc"', "invalid mass 2.0abc"),
    ("mass", '<mass value="-1"', "invalid mass -1"),
    ("inertia", 'ixx="-5"', "inertia is not physical"),
    ("inertia", 'ixx="nan"', "invalid <inertia>"),
])
def test_a_urdf_inertial_the_parser_would_drop_is_refused(old, new, words, tmp_path,
                                                          capsys) -> None:
    """A link whose inertial urdfdom cannot read is dropped by it (the model computed
    without that mass); loopdyn reads every inertial itself first and refuses it, one
    line naming the link."""
    found = _first_mass() if old == "mass" else _first_inertia()
    path = _fivebar_with(tmp_path, found, new)
    assert main(["info", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "link '" in err and words in err, err


def test_the_urdf_parsers_own_lines_stay_out_of_stderr(tmp_path, capfd) -> None:
    """urdfdom writes its errors to the process's stderr (C++): one line only, which
    says what it said."""
    path = _fivebar_with(tmp_path, 'type="revolute"', 'type="spinning"')
    assert main(["info", str(path)]) == 2
    err = capfd.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert "no known type [spinning]" in err and "joint.cpp" not in err


# --- every file a model reads is an input ---------------------------------------------------

def _delta_joints(tmp_path: Path) -> Path:
    t = np.linspace(0.0, 1.0, 21)
    traj = tmp_path / "joints.csv"
    traj.write_text("t,motor0,motor1,motor2\n" + "".join(
        f"{a:.17g},{0.05 * np.sin(np.pi * a):.17g},0,0\n" for a in t))
    return traj


def _split_delta(tmp_path: Path) -> tuple[Path, Path]:
    """The Delta's MJCF with its actuators in an <include>d file."""
    text = delta_xml()
    start, end = text.index("<actuator>"), text.index("</actuator>") + len("</actuator>")
    (tmp_path / "motors.xml").write_text(f"<mujoco>{text[start:end]}</mujoco>")
    main_file = tmp_path / "delta.xml"
    main_file.write_text(text[:start] + '<include file="motors.xml"/>' + text[end:])
    return main_file, tmp_path / "motors.xml"


def test_no_output_replaces_a_file_the_model_reads(tmp_path, capsys) -> None:
    """An MJCF <include>, a mechanism file's URDF, a URDF's implicit robot.yaml: each is
    an input; -o or --report naming one (or a link to one) is refused, the file kept."""
    model, include = _split_delta(tmp_path)
    traj = _delta_joints(tmp_path)
    before = include.read_bytes()
    assert main(["inverse", str(model), str(traj), "-o", str(include)]) == 2
    assert "is also an input" in capsys.readouterr().err
    link = tmp_path / "link.csv"
    link.symlink_to(include)
    assert main(["inverse", str(model), str(traj), "-o", str(link)]) == 2
    assert "is also an input" in capsys.readouterr().err
    assert include.read_bytes() == before
    ok = tmp_path / "e.csv"
    assert main(["inverse", str(model), str(traj), "-o", str(ok), "--quiet"]) == 0
    # the five-bar URDF and its robot.yaml beside it
    urdf = _fivebar_with(tmp_path, "<robot", "<robot")
    yaml = urdf.parent / "robot.yaml"
    motors = tmp_path / "motors.csv"
    motors.write_text((FIVEBAR / "motors.csv").read_text())
    kept = yaml.read_bytes()
    assert main(["inverse", str(urdf), str(motors), "-o", str(tmp_path / "f.csv"),
                 "--report", str(yaml)]) == 2
    assert "is also an input" in capsys.readouterr().err
    assert yaml.read_bytes() == kept


def test_an_mjcf_include_that_is_a_fifo_is_refused_not_waited_on(tmp_path, capsys) -> None:
    import os

    model, include = _split_delta(tmp_path)
    include.unlink()
    os.mkfifo(include)
    assert main(["info", str(model)]) == 2  # (MuJoCo would wait for a writer forever)
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "not a regular file" in err and "motors.xml" in err


def test_an_mjcf_mesh_that_is_missing_is_named(tmp_path, capsys) -> None:
    text = delta_xml().replace("<worldbody>", '<asset><mesh name="m" file="parts/arm.stl"/>'
                               "</asset><worldbody>", 1)
    model = tmp_path / "delta.xml"
    model.write_text(text)
    assert main(["info", str(model)]) == 2
    err = capsys.readouterr().err.strip()
    assert "mesh file" in err and "arm.stl" in err and "no such file" in err


# --- resource bounds ------------------------------------------------------------------------

def _pendulums(path: Path, n: int) -> Path:
    bodies = "".join(f'<body name="b{i}" pos="{0.3 * i} 0 0"><joint name="j{i}" '
                     'type="hinge" axis="0 1 0"/><geom type="capsule" fromto="0 0 0 0 0 -0.2" '
                     'size="0.02" mass="0.1"/></body>' for i in range(n))
    motors = "".join(f'<motor joint="j{i}"/>' for i in range(n))
    path.write_text(f"<mujoco><worldbody>{bodies}</worldbody><actuator>{motors}</actuator>"
                    "</mujoco>")
    return path


def test_a_model_beyond_the_size_bound_is_refused_before_its_memory(tmp_path,
                                                                   capsys) -> None:
    """1000 pendulums grew to 23.5 GB (Pinocchio's work space of a tree grows as joints ×
    velocities²): beyond 128 velocities a model is refused, one line, before any."""
    from loopdyn.mechanism.model import MAX_VELOCITIES

    model = _pendulums(tmp_path / "many.xml", MAX_VELOCITIES + 1)
    assert main(["info", str(model)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{MAX_VELOCITIES + 1} joint velocities" in err
    assert loopdyn.load(str(_pendulums(tmp_path / "fine.xml", 8))).mech.nv == 8


def test_the_fast_engines_blocks_stay_within_their_memory_bound() -> None:
    from loopdyn.mechanism.fast import BLOCK_BYTES, block_bound

    for nv, n_u, dmax, n_k in ((8, 8, 0, 0), (42, 6, 36, 36), (128, 128, 0, 0)):
        nb = block_bound(nv, n_u, dmax, n_k)
        m = n_k + n_u
        assert nb >= 1 and nb * 8 * (nv * n_u + m * m) <= BLOCK_BYTES


def test_a_simulation_span_beyond_the_bound_is_refused_at_once(tmp_path, capsys) -> None:
    """Two effort rows spanning 0 to 1e6 s made simulate integrate for hours."""
    model = _pendulums(tmp_path / "one.xml", 1)
    efforts = tmp_path / "e.csv"
    efforts.write_text("t,j0\n0,0.01\n1000000,0.01\n")
    out = tmp_path / "motion.csv"
    assert main(["simulate", str(model), str(efforts), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "1e+06 s" in err and "3600 s" in err
    assert not out.exists()


# --- bad models and options: exit 2 and the model blamed, not exit 1 ------------------------

@pytest.mark.parametrize("edit, words", [
    (lambda t: t.replace("</mujoco>", '<keyframe><key name="home" qpos="'
                         + " ".join(["nan"] * 34) + '"/></keyframe></mujoco>'),
     "keyframe 'home': qpos is not finite"),
    (lambda t: t.replace('gear="3.0"', 'gear="1e200"', 1), "gear of 'motor0': 1e+200"),
    (lambda t: t.replace('gear="3.0"', 'gear="1e-9"', 1), "gear of 'motor0': 1e-09"),
])
def test_a_bad_mjcf_value_is_named_not_blamed_on_the_motion(edit, words, tmp_path,
                                                            capsys) -> None:
    model = tmp_path / "delta.xml"
    model.write_text(edit(delta_xml()))
    traj = _delta_joints(tmp_path)
    for argv in (["info", str(model)], ["inverse", str(model), str(traj), "-o",
                                        str(tmp_path / "e.csv"), "--report",
                                        str(tmp_path / "r.json")]):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and words in err, err
    assert not (tmp_path / "e.csv").exists() and not (tmp_path / "r.json").exists()


@pytest.mark.parametrize("option, words", [
    (["--gear", "1e300"], "a drive's ratio"),
    (["--gear", "f1=2,f1=3"], "'f1' is given twice"),
])
def test_a_bad_gear_option_is_one_line(option, words, tmp_path, capsys) -> None:
    out = tmp_path / "e.csv"
    argv = ["inverse", "servo-rus", str(REPO / "urdf" / "servo-rus" / "trajectory.csv"),
            "-o", str(out), "--report", str(tmp_path / "r.json"), *option]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err, err
    assert not out.exists()


def test_a_weight_given_twice_is_refused(tmp_path, capsys) -> None:
    import json

    model = REPO / "urdf" / "two-arms" / "two-arms.json"
    first = json.loads(model.read_text())["actuated"][0]
    out = tmp_path / "e.csv"
    assert main(["inverse", str(model), str(REPO / "urdf" / "two-arms" / "trajectory.csv"),
                 "-o", str(out), "--weights", f"{first}=1,{first}=2"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"'{first}' is given twice" in err
    assert not out.exists()


# --- the Python API: LoopdynError subclasses for every bad argument ---------------------------

@pytest.fixture(scope="module")
def delta_asm(delta_file):
    return loopdyn.load(str(delta_file))


def _samples(n: int = 5):
    t = np.linspace(0.0, 1.0, n)
    z = np.zeros((n, 3))
    return t, z, z.copy(), z.copy()


@pytest.mark.parametrize("method", ["recursive", "textbook"])
@pytest.mark.parametrize("change, words", [
    (lambda t, u, ud, udd: (t, np.zeros((5, 2)), ud, udd), r"u: expected \(5, 3\)"),
    (lambda t, u, ud, udd: ("abc", u, ud, udd), "t: expected numbers"),
    (lambda t, u, ud, udd: (t[::-1].copy(), u, ud, udd), "times must increase"),
    (lambda t, u, ud, udd: (np.array([0, np.nan, 2, 3, 4.0]), u, ud, udd), "t: sample 2"),
    (lambda t, u, ud, udd: (t, u, np.full((5, 3), 1e150), udd), "ud: sample 1"),
    (lambda t, u, ud, udd: (t, u, ud, [["x"] * 3] * 5), "udd: expected numbers"),
])
def test_bad_samples_are_input_errors(delta_asm, method, change, words) -> None:
    from loopdyn import mechanism

    args = change(*_samples())
    with pytest.raises(InputError, match=words):
        mechanism.inverse(delta_asm, *args, method=method)


@pytest.mark.parametrize("weights", [[-1.0, 1.0, 1.0], [1.0, 1.0], [1.0, np.inf, 1.0]])
def test_bad_weights_are_input_errors(delta_asm, weights) -> None:
    from loopdyn import mechanism

    with pytest.raises(InputError, match="weights: expected 3 positive"):
        mechanism.inverse(delta_asm, *_samples(), weights=weights)


def test_a_task_may_be_given_as_text_and_nothing_else(delta_file) -> None:
    from loopdyn import mechanism

    assert mechanism.load(str(delta_file), task="tcp:xyz").mech.task.mask == "xyz"
    with pytest.raises(InputError, match="task: expected a Task"):
        mechanism.load(str(delta_file), task=3)


def test_the_stream_numbers_samples_as_the_engines_do(delta_asm) -> None:
    """1-based in every error (the engines' errors say "sample k" for index k - 1)."""
    from loopdyn.errors import LoopdynError
    from loopdyn.mechanism import MechanismStream

    stream = MechanismStream(delta_asm)
    z = np.zeros(3)
    stream.step(0.0, z, z, z)
    with pytest.raises(LoopdynError, match="sample 2: u must have 3 values"):
        stream.step(0.1, np.zeros(2), z, z)
    with pytest.raises(LoopdynError, match="sample 2: time 'x' is not a number"):
        stream.step("x", z, z, z)
    with pytest.raises(LoopdynError, match="sample 2: u, ud or udd is not finite, or beyond"):
        stream.step(0.1, z, np.full(3, 1e150), z)  # (it returned 5e298)
    assert stream.count == 1


def test_the_closing_line_says_when_no_rating_is_given(delta_file, tmp_path, capsys) -> None:
    """With --report and no rating anywhere: '; no actuator ratings given' (docs/REPORT.md)."""
    traj = _delta_joints(tmp_path)
    assert main(["inverse", str(delta_file), str(traj), "-o", str(tmp_path / "e.csv"),
                 "--report", str(tmp_path / "r.json")]) == 0
    assert capsys.readouterr().err.strip().endswith("; no actuator ratings given")
    assert main(["inverse", str(delta_file), str(traj), "-o", str(tmp_path / "e.csv")]) == 0
    assert "ratings" not in capsys.readouterr().err  # without --report, as before


def test_assembling_from_a_start_that_is_not_finite_is_an_input_error(delta_asm) -> None:
    from loopdyn import mechanism

    mech = delta_asm.mech
    with pytest.raises(InputError, match="q0: expected"):
        mechanism.assemble(mech, np.full(mech.model.nq, np.nan))
    with pytest.raises(InputError, match="u: expected 3 finite"):
        mechanism.assemble(mech, None, np.array([np.nan, 0.0, 0.0]))
    q = mechanism.assemble(mech).q_home
    assert np.all(np.isfinite(q))


def test_an_asymmetric_forcerange_rates_each_sign_on_its_own(tmp_path, capsys) -> None:
    """``forcerange="-0.01 10"`` on a gear-3 motor: the joint may take 30 N m one way and
    only 0.03 the other. A motion that needs more than 0.03 the weak way is past its
    rating (the warning names that side, the report's fraction is the weak side's,
    --strict refuses), though its largest |effort| is far below 30 (it was passed)."""
    import json

    limited = tmp_path / "delta.xml"
    limited.write_text(delta_xml().replace(
        '<motor name="m0" joint="motor0" gear="3.0"/>',
        '<motor name="m0" joint="motor0" gear="3.0" forcelimited="true" '
        'forcerange="-0.01 10"/>'))
    traj = _delta_joints(tmp_path)
    out, report = tmp_path / "e.csv", tmp_path / "r.json"
    assert main(["inverse", str(limited), str(traj), "-o", str(out), "--report",
                 str(report)]) == 0
    err = capsys.readouterr().err
    joint = np.genfromtxt(out, delimiter=",", names=True)["motor0joint"]
    assert joint.min() < -0.03 and np.abs(joint).max() < 30.0  # weak side past, strong not
    assert "motor0 effort" in err and "is below its limit -0.03 N m" in err
    fig = next(a for a in json.loads(report.read_text())["actuators"]
               if a["name"] == "motor0")["effort"]
    assert fig["rating"] == pytest.approx(30.0) and fig["rating_negative"] == pytest.approx(0.03)
    assert fig["fraction"] == pytest.approx(max(-joint.min() / 0.03, joint.max() / 30.0),
                                            rel=1e-6)
    assert main(["inverse", str(limited), str(traj), "-o", str(tmp_path / "s.csv"),
                 "--strict"]) == 2
    assert "is below its limit -0.03 N m" in capsys.readouterr().err
    # a --rating given is the same both ways
    assert main(["inverse", str(limited), str(traj), "-o", str(tmp_path / "g.csv"),
                 "--rating", "motor0=5", "--strict"]) == 0


def test_a_six_leg_platform_yawed_through_its_singularity_is_refused() -> None:
    """The MJCF six-leg platform (tests/test_mjcf.py) yawed by 2.4 rad passes through a
    singular configuration between two samples (its efforts through infinity: a peak of
    280 N was reported, exit 0): refused naming the crossing, on both engines; yawed by
    1.8 rad it comes near one (κ beyond 1e4), refused too; by 1.2 rad, taken."""
    import tempfile

    from test_mjcf import stewart_xml

    from loopdyn import mechanism
    from loopdyn.errors import SingularConfigurationError
    from loopdyn.mechanism.kinematics import Scratch, task_pose

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "platform.xml"
        path.write_text(stewart_xml())
        asm = loopdyn.load(str(path), task="tcp:xyzrpy")
    u0 = task_pose(asm.mech, Scratch.of(asm.mech), asm.q_home)

    def yaw(amplitude: float, n: int = 401):
        t = np.linspace(0.0, 2.0, n)
        s = (1 - np.cos(np.pi * t / 2)) / 2
        sd = np.pi / 4 * np.sin(np.pi * t / 2)
        sdd = np.pi ** 2 / 8 * np.cos(np.pi * t / 2)
        u = np.tile(u0, (n, 1))
        u[:, 5] += amplitude * s
        ud, udd = np.zeros((n, 6)), np.zeros((n, 6))
        ud[:, 5], udd[:, 5] = amplitude * sd, amplitude * sdd  # (ω about z: the yaw rate)
        return t, u, ud, udd

    for method in ("recursive", "textbook"):
        with pytest.raises(SingularConfigurationError, match="passes through a singular"):
            mechanism.inverse(asm, *yaw(2.4), method=method)
        with pytest.raises(SingularConfigurationError, match="near-singular"):
            mechanism.inverse(asm, *yaw(1.8), method=method)
    ok = mechanism.inverse(asm, *yaw(1.2))
    assert np.abs(ok.phi).max() < 100.0 and ok.condition.max() < 1e3


@pytest.mark.parametrize("argv, flag", [
    (["inverse", "servo-rus", str(REPO / "urdf" / "servo-rus" / "trajectory.csv"), "-o", ""],
     "-o"),
    (["envelope", "flight-simulator", "flight-simulator-envelope", "-o", ""], "-o"),
    (["inverse", "servo-rus", "", "-o", "x.csv"], "TRAJ.csv"),
])
def test_an_empty_name_is_refused_not_taken_for_the_current_folder(argv, flag, tmp_path,
                                                                   capsys, monkeypatch) -> None:
    """``-o ''`` wrote the envelope's eleven files into the current folder."""
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"loopdyn: {flag}: an empty name names no file"
    assert not list(tmp_path.iterdir())


def test_a_run_that_warns_and_then_fails_says_one_line(capsys, monkeypatch) -> None:
    """A rating warning (or NumPy's) held back: a run that then fails prints only its
    error line; one that succeeds prints the warning before its closing line."""
    import warnings

    import loopdyn.cli.info as info_command
    from loopdyn.cli.util import say

    def warns_then_fails(args) -> int:
        warnings.warn("leg 1 effort 2 N exceeds its limit 1 N")
        raise InputError("model.xml", None, "bad in the end")

    def warns_then_says(args) -> int:
        warnings.warn("leg 1 effort 2 N exceeds its limit 1 N")
        say(args, "wrote it")
        return 0

    monkeypatch.setattr(info_command, "run", warns_then_fails)
    assert main(["info", "servo-rus"]) == 2
    assert capsys.readouterr().err == "loopdyn: model.xml: bad in the end\n"
    monkeypatch.setattr(info_command, "run", warns_then_says)
    assert main(["info", "servo-rus"]) == 0
    assert capsys.readouterr().err == ("loopdyn: warning: leg 1 effort 2 N exceeds its limit "
                                       "1 N\nloopdyn: wrote it\n")


def test_a_rocker_driven_four_bar_is_refused_past_its_dead_centre(tmp_path) -> None:
    """The MJCF four-bar driven at its rocker: the rocker cannot turn past the angle where
    crank and coupler line up (its dead centre, 2.6811 rad here, from Freudenstein's
    closed form); a path beyond it is refused where it leaves the workspace, on both
    engines (it gave efforts jumping from -54 to +801 N m, exit 0); a path that turns back
    1e-3 rad before it is taken, κ below 1e2."""
    from scipy.optimize import minimize_scalar
    from test_mjcf import _freudenstein, fourbar_xml

    from loopdyn import mechanism
    from loopdyn.errors import WorkspaceError
    from loopdyn.mechanism.kinematics import Scratch, coordinates

    model = tmp_path / "rocker.xml"
    model.write_text(fourbar_xml().replace('joint="crank" gear="2"', 'joint="rocker" gear="2"'))
    asm = loopdyn.load(str(model))
    u0 = float(coordinates(asm.mech, Scratch.of(asm.mech), asm.q_home)[0])
    top = -minimize_scalar(lambda a: -_freudenstein(a)[1], bounds=(0.0, 2 * np.pi),
                           method="bounded", options={"xatol": 1e-12}).fun

    def to(target: float, n: int = 401):
        t = np.linspace(0.0, 2.0, n)
        u = u0 + (target - u0) * (1 - np.cos(np.pi * t)) / 2
        ud = (target - u0) * np.pi / 2 * np.sin(np.pi * t)
        udd = (target - u0) * np.pi ** 2 / 2 * np.cos(np.pi * t)
        return t, u[:, None], ud[:, None], udd[:, None]

    for method in ("recursive", "textbook"):
        with pytest.raises(WorkspaceError, match="do not close") as err:
            mechanism.inverse(asm, *to(top + 0.02), method=method)
        t = to(top + 0.02)[0]
        u = to(top + 0.02)[1][:, 0]
        assert u[err.value.index] > top > u[err.value.index - 1]  # the first sample past
    ok = mechanism.inverse(asm, *to(top - 1e-3))
    assert ok.condition.max() < 1e2 and t[-1] == 2.0


# --- the same promises on the other model kinds: a URDF with loops, a mechanism file -------

def test_a_joint_past_its_limit_is_refused_for_a_urdf_with_loops_and_a_mechanism_file(
        tmp_path, capsys) -> None:
    """The five-bar (URDF + robot.yaml) with mot1 limited to 0.1 rad, along its motors.csv
    (mot1 to 0.15): refused at the first sample past, naming the joint (the sample from
    the file itself, independently). The two arms' mechanism file with the left pan joint
    limited above its motion (-0.518 to -0.450 rad): refused the same way."""
    import shutil

    text = (FIVEBAR / "robot.urdf").read_text()
    limit = '<limit effort="1" velocity="20" />'
    at = text.index(limit, text.index('name="mot1"'))
    urdf = _fivebar_with(tmp_path, text[at - 200:at + len(limit)],
                         text[at - 200:at] + '<limit effort="1" velocity="20" lower="-0.1" '
                         'upper="0.1" />')
    motors = FIVEBAR / "motors.csv"
    table = np.genfromtxt(motors, delimiter=",", names=True)
    first = int(np.argmax(table["mot1"] > 0.1 + 1e-9))
    out = tmp_path / "e.csv"
    assert main(["inverse", str(urdf), str(motors), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"t={table['t'][first]:.6g}" in err, err
    assert "past its limits [-0.1, 0.1]" in err and not out.exists()

    arms = tmp_path / "arms"
    shutil.copytree(REPO / "urdf" / "two-arms", arms)
    text = (arms / "two-arms.urdf").read_text()
    pan = text.index('name="left_shoulder_pan_joint"')
    cut = text.index('lower="-6.28318530718" upper="6.28318530718"', pan)
    (arms / "two-arms.urdf").write_text(text[:cut] + 'lower="-6.28318530718" upper="-0.5"'
                                        + text[cut + len('lower="-6.28318530718" '
                                                         'upper="6.28318530718"'):])
    assert main(["inverse", str(arms / "two-arms.json"), str(arms / "trajectory.csv"), "-o",
                 str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "'left_shoulder_pan_joint'" in err, err
    assert "past its limits [-6.28319, -0.5]" in err and not out.exists()


def test_no_output_replaces_a_mechanism_files_urdf(tmp_path, capsys) -> None:
    import shutil

    arms = tmp_path / "arms"
    shutil.copytree(REPO / "urdf" / "two-arms", arms)
    kept = (arms / "two-arms.urdf").read_bytes()
    run = ["inverse", str(arms / "two-arms.json"), str(arms / "trajectory.csv")]
    for tail in (["-o", str(arms / "two-arms.urdf")],
                 ["-o", str(tmp_path / "e.csv"), "--report", str(arms / "two-arms.urdf")]):
        assert main(run + tail) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "is also an input" in err, err
        assert (arms / "two-arms.urdf").read_bytes() == kept
        assert not (tmp_path / "e.csv").exists()
