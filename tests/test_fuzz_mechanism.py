"""Fuzzing the mechanism path's readers (hypothesis; issue 21, item 6), in the style of
tests/test_fuzz.py: an MJCF file (the Delta of tests/test_mechanism_examples.py), a URDF
with loop closures and its robot.yaml (example-parallel-robots' five-bar), a mechanism
file (the shipped two arms) and an envelope file (a Delta's task-space envelope), each
mutated and run through the command that reads it.

Each input must either work (exit 0, the output written) or be refused: exit status 2,
exactly one line on stderr naming the file at fault, no output left (no temporary
file either). Nothing may trace back. The ``ci`` profile (tests/conftest.py) is
derandomized; ``HYPOTHESIS_PROFILE=thorough`` runs many more examples.
"""

from __future__ import annotations

import contextlib
import io
import json
import re
import shutil
import tempfile
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_fuzz import JSON_VALUES, URDF_EDITS, mutated_toml
from test_mechanism_examples import delta_xml

from loopdyn.cli import main

REPO = Path(__file__).resolve().parent.parent
FIVEBAR = REPO / "tests" / "data" / "example-parallel-robots" / "5bar_linkage"
TWO_ARMS = REPO / "urdf" / "two-arms"
# the profile's examples per reader: 20 in CI (each run compiles or loads a model)
EACH = settings(suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                      HealthCheck.function_scoped_fixture], deadline=None,
                max_examples=settings.default.max_examples)


def _run(argv: list[str], out: Path, names: tuple[str, ...]) -> int:
    """Run the CLI; a refusal is one line naming one of ``names``, nothing left."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(argv)
    lines = [line for line in err.getvalue().splitlines() if line.strip()]
    if code == 0:
        assert out.exists()
        return 0
    assert code == 2, (code, lines)
    errors = [line for line in lines if not line.startswith("loopdyn: warning:")]
    assert len(errors) == 1, lines
    assert any(n in errors[0] for n in names), errors[0]
    assert not out.exists(), "a refused run left its output"
    assert not list(out.parent.glob(f".{out.name}.*")), "a temporary file was left behind"
    return 2


def _joints(path: Path, names: list[str], n: int = 6) -> Path:
    t = np.linspace(0.0, 0.5, n)
    rows = [",".join([f"{a:.6g}"] + [f"{0.02 * np.sin(np.pi * a + k):.6g}"
                                     for k in range(len(names))]) for a in t]
    path.write_text("t," + ",".join(names) + "\n" + "\n".join(rows) + "\n")
    return path


# --- MJCF -------------------------------------------------------------------------------------
MJCF_EDITS = [
    (r'gear="[^"]*"', ['gear="0"', 'gear="nan"', 'gear="1e300"', 'gear="-3"', 'gear="x"']),
    (r'mass="[^"]*"', ['mass="-1"', 'mass="nan"', 'mass="0"', 'mass="1e30"']),
    (r'type="ball"', ['type="free"', 'type="slide"', 'type="bogus"', 'type="hinge"']),
    (r'site1="[^"]*"', ['site1="nowhere"', 'site1=""']),
    (r'joint="motor\d"', ['joint="ball0l"', 'joint="nowhere"', 'joint="plate"']),
    (r'damping="[^"]*"', ['damping="-1"', 'damping="inf"']),
    (r'axis="[^"]*"', ['axis="0 0 0"', 'axis="nan 0 1"', 'axis="1"']),
    (r"<equality>", ["<equality><weld body1=\"arm0\" body2=\"plate\"/>",
                     "<equality><joint joint1=\"motor0\"/>"]),
    (r"</mujoco>", ["<keyframe><key name=\"home\" qpos=\"1 2\"/></keyframe></mujoco>",
                    "<include file=\"missing.xml\"/></mujoco>", ""]),
    (r'pos="[^"]*"', ['pos="1e300 0 0"', 'pos="a b c"']),
]


@st.composite
def mutated_text(draw, text: str, edits) -> str:
    if draw(st.integers(0, 4)) == 0:
        return text[: draw(st.integers(0, len(text) - 1))]
    for _ in range(draw(st.integers(1, 2))):
        pattern, choices = draw(st.sampled_from(edits))
        hits = list(re.finditer(pattern, text))
        if hits:
            hit = draw(st.sampled_from(hits))
            text = text[: hit.start()] + draw(st.sampled_from(choices)) + text[hit.end():]
    return text


@EACH
@given(data=st.data())
def test_fuzz_mjcf(data: st.DataObject) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        model = Path(tmp) / "delta.xml"
        model.write_text(data.draw(mutated_text(delta_xml(), MJCF_EDITS)))
        traj = _joints(Path(tmp) / "joints.csv", ["motor0", "motor1", "motor2"])
        out = Path(tmp) / "efforts.csv"
        _run(["inverse", str(model), str(traj), "-o", str(out), "--quiet"], out,
             ("delta.xml", "joints.csv", "missing.xml"))


# --- URDF with loop closures ------------------------------------------------------------------
YAML_TEXTS = st.sampled_from([
    "closed_loop: [['closedloop1_A', 'nowhere']]\ntype: ['6d']\nname_mot: ['mot1', 'mot2']\n",
    "closed_loop: [['closedloop1_A', 'closedloop1_B']]\ntype: ['7d']\nname_mot: ['mot1', 'mot2']\n",
    "closed_loop: [['closedloop1_A', 'closedloop1_B']]\ntype: ['6d']\nname_mot: ['mot1']\n",
    "closed_loop: [['closedloop1_A', 'closedloop1_B']]\ntype: ['6d']\nname_mot: ['mot9', 'mot2']\n",
    "closed_loop: [['closedloop1_A']]\ntype: ['6d']\nname_mot: ['mot1', 'mot2']\n",
    "closed_loop: 3\n", ": : :\n", "", "closed_loop: [[1, 2]]\ntype: [6]\nname_mot: [1]\n",
])


@EACH
@given(data=st.data())
def test_fuzz_urdf_with_loops(data: st.DataObject) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "fivebar"
        shutil.copytree(FIVEBAR, folder)
        if data.draw(st.booleans()):
            text = (folder / "robot.urdf").read_text()
            (folder / "robot.urdf").write_text(data.draw(mutated_text(text, URDF_EDITS)))
        else:
            (folder / "robot.yaml").write_text(data.draw(YAML_TEXTS))
        out = Path(tmp) / "efforts.csv"
        _run(["inverse", str(folder / "robot.urdf"), str(folder / "motors.csv"), "-o",
              str(out), "--quiet"], out, ("robot.urdf", "robot.yaml", "motors.csv"))


# --- the mechanism file -----------------------------------------------------------------------
@EACH
@given(data=st.data())
def test_fuzz_mechanism_file(data: st.DataObject) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "arms"
        shutil.copytree(TWO_ARMS, folder)
        path = folder / "two-arms.json"
        doc = json.loads(path.read_text())
        op = data.draw(st.sampled_from(["top", "closure", "actuated", "task", "delete",
                                        "truncate"]))
        if op == "top":
            doc[data.draw(st.sampled_from(sorted(doc)))] = data.draw(JSON_VALUES)
        elif op == "closure":
            c = doc["closures"][data.draw(st.integers(0, len(doc["closures"]) - 1))]
            c[data.draw(st.sampled_from(["type", "frame_a", "frame_b", "axis"]))] = \
                data.draw(st.one_of(JSON_VALUES, st.sampled_from(["hinge", "nowhere"])))
        elif op == "actuated":
            doc["actuated"] = data.draw(st.sampled_from([[], ["nowhere"], doc["actuated"][:3],
                                                         doc["actuated"] * 2, [1, 2]]))
        elif op == "task":
            doc["task"] = data.draw(st.sampled_from([{"frame": "nowhere"}, {"mask": "zyx"},
                                                     "box", {"frame": "box", "mask": ""}]))
        elif op == "delete":
            del doc[data.draw(st.sampled_from(["urdf", "actuated", "closures", "format"]))]
        text = json.dumps(doc)
        if op == "truncate":
            text = text[: data.draw(st.integers(0, len(text) - 1))]
        path.write_text(text)
        out = Path(tmp) / "efforts.csv"
        _run(["inverse", str(path), str(folder / "trajectory.csv"), "-o", str(out),
              "--quiet"], out, ("two-arms.json", "trajectory.csv", ".urdf"))


# --- the envelope file of a mechanism ---------------------------------------------------------
DELTA_ENVELOPE = """title = "fuzz"
[surge]
excursion = 0.02
velocity = 0.2
acceleration = 2.0
[heave]
excursion = [-0.01, 0.02]
velocity_deg = 5.0
acceleration = 1.0
[sampling]
points = 2
chunk = 4
[limits]
effort = [4.0, 4.0, 3.0]
velocity = 3.0
max_condition = 1e4
"""


@EACH
@given(data=st.data())
def test_fuzz_mechanism_envelope(data: st.DataObject) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        model = Path(tmp) / "delta.xml"
        model.write_text(delta_xml())
        spec = Path(tmp) / "spec.toml"
        spec.write_text(data.draw(mutated_toml(DELTA_ENVELOPE)))
        out = Path(tmp) / "report"
        _run(["envelope", str(model), str(spec), "--task", "tcp:xyz", "-o", str(out),
              "--jobs", "1", "--quiet"], out, ("spec.toml",))
