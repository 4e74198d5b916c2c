"""``loopdyn envelope`` for any model: a mechanism's task-space envelope (``--task
FRAME[:MASK]``) and joint-space envelope (its actuated joints), against independent
computations.

- A Stewart platform as a mechanism (the flight simulator with ``--task platform``:
  the general closure, twist map and reference dynamics) against the Stewart engine's
  envelope of the same robot (closed-form legs, batched engine): the same reachable
  poses, the same leg past its limits, the requirements and capability to 1e-9, with a
  payload.
- A Delta (the MJCF of tests/test_mechanism_examples.py, ball-jointed rods with idle
  spins, geared motors): at the poses of the sweep, MuJoCo's own rigid equations at the
  reported worst-case vertex give the reported largest effort (attained), and dense
  random sampling of the velocity and acceleration boxes never exceeds it.
- The command line: files named by the actuated joints, one-line refusals of tables the
  model does not move, a payload without a task frame, ``--rating``.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
from mujoco_checks import compile_mjcf, mj_state, mujoco_efforts
from test_mechanism_examples import GEAR, delta_xml

from loopdyn.cli import main
from loopdyn.envelope import parse_spec, run_envelope
from loopdyn.envelope.mechanism import load_model
from loopdyn.envelope.run import coordinates
from loopdyn.mechanism import kinematics as kin
from loopdyn.mechanism.dynamics import inverse_sample

REPO = Path(__file__).resolve().parents[1]

STEWART_SPEC = """
[surge]
excursion = 0.5
velocity = 0.4
acceleration = 4.0
[heave]
excursion = 0.45
velocity = 0.3
acceleration = 6.0
[yaw]
excursion_deg = 25
velocity_deg = 20
acceleration_deg = 80
[sampling]
points = 3
[payload]
mass = 300.0
com = [0.0, 0.1, 0.6]
inertia = [60.0, 50.0, 40.0]
"""

DELTA_TASK = """
[surge]
excursion = 0.05
velocity = 0.5
acceleration = 5.0
[sway]
excursion = [-0.02, 0.05]
velocity = 0.4
acceleration = 4.0
[heave]
excursion = 0.04
velocity = 0.3
acceleration = 3.0
[sampling]
points = 2
[limits]
effort = [4.0, 4.0, 3.0]
velocity = 3.0
"""

DELTA_JOINTS = """
[motor0]
excursion_deg = 10
velocity_deg = 60
acceleration_deg = 300
[motor1]
excursion_deg = [-5, 10]
velocity_deg = 60
acceleration_deg = 200
[motor2]
excursion_deg = 8
velocity_deg = 30
acceleration_deg = 100
[sampling]
points = 2
"""


@pytest.fixture(scope="module")
def delta_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("delta-envelope") / "delta.xml"
    path.write_text(delta_xml())
    return path


def _rel(a, b) -> float:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.nanmax(np.abs(a - b)) / max(1.0, float(np.nanmax(np.abs(b)))))


def test_a_stewart_mechanism_has_the_stewart_engines_envelope() -> None:
    stewart = run_envelope("flight-simulator", parse_spec(STEWART_SPEC))
    coords = coordinates("flight-simulator", "platform")
    mech = run_envelope("flight-simulator", parse_spec(STEWART_SPEC, coords=coords),
                        task="platform")
    assert np.array_equal(mech.status, stewart.status)
    assert 0 < int(mech.reachable.sum()) < len(mech.status)  # some legs past their limits
    for a, b in zip(mech.messages, stewart.messages):  # the same leg joint named
        assert (a == "") == (b == "")
        if a:
            assert a.split(" = ")[1] == b.split(" = ")[1], (a, b)
    ok = stewart.reachable
    for key in ("effort", "rate", "b_max", "b_min", "g", "A", "effort_velocity",
                "effort_acceleration", "cap_ball", "cap_box", "rest_ball", "cap_axis_max",
                "cap_axis_min"):
        assert _rel(mech.fields[key][ok], stewart.fields[key][ok]) < 1e-9, key
    assert mech.mass == pytest.approx(stewart.mass, rel=1e-12)  # the payload on the platform
    for a, b in zip(mech.actuators, stewart.actuators):
        assert a.effort == pytest.approx(b.effort, rel=1e-9)
        assert a.effort_limit == b.effort_limit and a.rate_limit == b.rate_limit
        assert a.effort_pose == b.effort_pose


def _mujoco_effort(m, mech, s, q, shp, ud, udd) -> np.ndarray:
    """The joint-side efforts (gear × MuJoCo's actuator controls) of MuJoCo's rigid
    equations at q for coordinate rates ud and accelerations udd (our v, v̇: the
    kinematics; MuJoCo: the dynamics)."""
    res = inverse_sample(mech, s, q, ud, udd, shp=shp)
    u, _, resid, closed = mujoco_efforts(m, *mj_state(m, q, res.v, res.vdot))
    assert closed < 1e-10 and resid < 1e-10
    return GEAR * np.asarray(u)


@pytest.mark.parametrize("task, text", [("tcp:xyz", DELTA_TASK), (None, DELTA_JOINTS)])
def test_a_deltas_envelope_is_attained_and_never_exceeded(delta_file, task, text) -> None:
    """At each pose: MuJoCo at the reported vertex gives the reported max |effort| of
    each actuator (to 1e-8), and 300 random states of the boxes (60 of them vertices)
    stay within it; the rates' maxima likewise."""
    model = str(delta_file)
    spec = parse_spec(text, coords=coordinates(model, task))
    res = run_envelope(model, spec, task=task)
    assert res.reachable.all()
    asm = load_model(str(delta_file.resolve()), None, task, None)
    mech = asm.mech
    s = kin.Scratch.of(mech)
    m = compile_mjcf(delta_file)
    rng = np.random.default_rng(5)
    u_home = kin.coordinates(mech, s, asm.q_home)
    P = u_home + res.offsets
    f = res.fields
    for i in range(len(P)):
        q, _ = kin.assemble(mech, s, asm.q_home, P[i])  # straight from home, not the sweep's
        shp = kin.shaping(mech, s, q)
        for j in range(3):
            at = _mujoco_effort(m, mech, s, q, shp, f["effort_velocity"][i, j],
                                f["effort_acceleration"][i, j])[j]
            assert abs(abs(at) - f["effort"][i, j]) < 1e-8 * f["effort"][i, j], (i, j)
            assert np.sign(at) == f["effort_sign"][i, j]
        U = rng.uniform(-1, 1, (300, 3))
        A = rng.uniform(-1, 1, (300, 3))
        U[:60], A[:60] = np.sign(U[:60]), np.sign(A[:60])
        top = np.zeros(3)
        top_rate = np.zeros(3)
        for ud, udd in zip(U * spec.velocity, A * spec.acceleration):
            top = np.maximum(top, np.abs(_mujoco_effort(m, mech, s, q, shp, ud, udd)))
            top_rate = np.maximum(top_rate, np.abs(shp.T[mech.act_v] @ ud))
        assert np.all(top <= f["effort"][i] * (1 + 1e-9))
        assert np.all(top > 0.5 * f["effort"][i])  # the sampling comes near it
        assert np.all(top_rate <= f["rate"][i] * (1 + 1e-9))
    if task is None:  # the coordinates are the actuated joints: the rates are the box's
        assert np.allclose(f["rate"], spec.velocity[None, :], rtol=1e-9)
    else:  # ratings from [limits], the margins against them
        assert np.allclose(res.effort_limit, [4.0, 4.0, 3.0])
        margin, worst = res.effort_margin()
        ratio = f["effort"] / res.effort_limit
        assert np.allclose(margin, 1 - ratio.max(axis=1))
        assert np.array_equal(worst, ratio.argmax(axis=1))


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_the_command_writes_a_joint_space_envelope(delta_file, tmp_path, capsys) -> None:
    spec = tmp_path / "joints.toml"
    spec.write_text(DELTA_JOINTS)
    out = tmp_path / "report"
    assert main(["envelope", str(delta_file), str(spec), "-o", str(out), "--jobs", "1",
                 "--rating", "motor0=2.5:2,motor2=1"]) == 0
    err = capsys.readouterr().err
    assert "motor0: effort" in err and "motor2" in err
    req = _rows(out / "requirements.csv")
    assert [r["name"] for r in req] == ["motor0", "motor1", "motor2"]
    assert float(req[0]["effort_rating"]) == 2.5 and float(req[0]["rate_rating"]) == 2.0
    assert float(req[2]["effort_rating"]) == 1.0 and req[1]["effort_rating"] == ""
    assert req[0]["rate_unit"] == "rad/s" and req[0]["effort_unit"] == "N m"
    margins = _rows(out / "margins.csv")
    assert {"motor0", "motor1", "motor2", "motor0_max", "motor2.qd_max"} <= set(margins[0])
    # the rates' maxima are the envelope's joint velocities
    assert float(margins[0]["motor0.qd_max"]) == pytest.approx(np.radians(60.0), rel=1e-9)
    assert "motor2" in (out / "violations.csv").read_text()  # over its 1 N m rating
    assert "<h1>" in (out / "report.html").read_text()


@pytest.mark.parametrize("text, task, words", [
    ("[surge]\nexcursion = 0.01\n", None, ["key surge", "[motor0], [motor1], [motor2]"]),
    ("[motr0]\nexcursion = 0.01\n", None, ["key motr0", "motor0"]),
    ("[roll]\nexcursion = 0.01\n", "tcp:xyz", ["key roll", "[surge], [sway], [heave]"]),
    ("[surge]\nexcursion = 0.01\n", "tcp:xy", ["task tcp:xy", "undetermined"]),
    ("[motor0]\nexcursion = 0.01\n[payload]\nmass = 1.0\n", None, ["payload", "--task"]),
    ("[surge]\nexcursion = 0.01\n[limits]\neffort = [1, 2]\n", "tcp:xyz",
     ["limits.effort", "list of 3"]),
])
def test_what_the_model_does_not_move_is_refused_in_one_line(delta_file, tmp_path, capsys,
                                                              text, task, words) -> None:
    spec = tmp_path / "spec.toml"
    spec.write_text(text)
    out = tmp_path / "report"
    argv = ["envelope", str(delta_file), str(spec), "-o", str(out), "--jobs", "1"]
    assert main(argv + (["--task", task] if task else [])) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    for w in words:
        assert w in err, (w, err)
    assert not out.exists()


def test_processes_and_dask_give_a_mechanisms_tables_to_the_bit(delta_file) -> None:
    model = str(delta_file)
    spec = parse_spec(DELTA_TASK.replace("points = 2", "points = 2\nchunk = 3"),
                      coords=coordinates(model, "tcp:xyz"))
    one = run_envelope(model, spec, task="tcp:xyz", jobs=1)
    two = run_envelope(model, spec, task="tcp:xyz", jobs=2)
    assert two.workers == "2 processes"
    runs = [two]
    distributed = pytest.importorskip("distributed")
    with distributed.Client(processes=False, n_workers=1, threads_per_worker=2,
                            dashboard_address=None) as client:
        runs.append(run_envelope(model, spec, task="tcp:xyz", client=client))
    assert runs[-1].workers.startswith("dask")
    for other in runs:
        assert np.array_equal(one.status, other.status)
        for key, value in one.fields.items():
            assert np.array_equal(value, other.fields[key], equal_nan=True), key


def test_a_mechanism_files_own_task_makes_a_task_space_envelope(tmp_path) -> None:
    """The two arms' mechanism file names its task (the box, xyzrpy): without --task the
    envelope is of the box's pose, and the report says so."""
    import json

    model = REPO / "urdf" / "two-arms" / "two-arms.json"
    spec = tmp_path / "box.toml"
    spec.write_text("[surge]\nexcursion = 0.02\nvelocity = 0.1\nacceleration = 0.5\n"
                    "[yaw]\nexcursion_deg = 3\nvelocity_deg = 5\nacceleration_deg = 20\n"
                    "[sampling]\npoints = 2\n")
    out = tmp_path / "report"
    assert main(["envelope", str(model), str(spec), "-o", str(out), "--jobs", "1",
                 "--quiet"]) == 0
    summary = json.loads((out / "requirements.json").read_text())
    assert summary["task"] == "box:xyzrpy" and summary["coordinates"][0] == "x"
    assert "Excursions of the task frame box:xyzrpy" in (out / "report.html").read_text()
    assert len(summary["actuators"]) == 12  # redundant: the least-norm efforts, sized
