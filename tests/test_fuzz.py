"""Fuzzing every reader and the commands on them (hypothesis).

Each generated input must either work (exit 0, finite results) or be refused by a
LoopdynError: on the CLI exit status 2, exactly one line on stderr naming the file, and
no output file. Nothing may trace back. The ``ci`` profile (tests/conftest.py) is
derandomized; ``--hypothesis-profile thorough`` runs many more examples.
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
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import loopdyn
import loopdyn.loading
from loopdyn.cli import main

REPO = Path(__file__).resolve().parent.parent
SHIPPED = ("flight-simulator", "seed-sru", "servo-rus")
# four times the profile's examples per reader: 80 in CI, 2,000 with the thorough profile
FAST = settings(suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                      HealthCheck.function_scoped_fixture], deadline=None,
                max_examples=4 * settings.default.max_examples)

_ROBOTS: dict[str, loopdyn.ParallelRobot] = {}


def _robot(name: str) -> loopdyn.ParallelRobot:
    if name not in _ROBOTS:
        _ROBOTS[name] = loopdyn.load(name)
    return _ROBOTS[name]


def _run(argv: list[str], out: Path, *, names: str | tuple[str, ...]) -> int:
    """Run the CLI; check the contract for a refusal (one line naming one of ``names``:
    the file at fault, and the row, key, element or time sample); return the status."""
    out.unlink(missing_ok=True)
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(argv)
    lines = [l for l in err.getvalue().splitlines() if l.strip()]
    if code == 0:
        assert out.exists()
        return 0
    assert code == 2, (code, lines)
    errors = [l for l in lines if not l.startswith("loopdyn: warning:")]
    assert len(errors) == 1, lines
    names = (names,) if isinstance(names, str) else names
    assert any(n in errors[0] for n in names), errors[0]
    if ".csv:" in errors[0]:
        # a row or sample, or a problem of the whole file
        assert re.search(r"sample|line \d|t=[-0-9.e]+ s|empty file|no samples|samples:|"
                         r"at least", errors[0]), errors[0]
    assert not out.exists(), "a refused run left an output file"
    assert not list(out.parent.glob(f".{out.name}.*")), "a temporary file was left behind"
    return 2


# --- trajectory and effort CSVs -----------------------------------------------------------
CSV_CELLS = st.sampled_from(["nan", "inf", "-inf", "x", "", " 1 ", "1e400", "1e300", "1,2",
                             "0x10", "--1", "1e-320", "  ", "+3", "1_000"])


@st.composite
def mutated_csv(draw, text: str) -> str:
    lines = text.splitlines()
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(["cell", "drop", "dup", "swap", "ragged", "blank", "header",
                                   "truncate", "bom", "crlf", "column", "quote", "empty"]))
        if len(lines) < 2:
            break
        i = draw(st.integers(1, len(lines) - 1))
        cells = lines[i].split(",")
        if op == "cell":
            cells[draw(st.integers(0, len(cells) - 1))] = draw(CSV_CELLS)
            lines[i] = ",".join(cells)
        elif op == "drop":
            del lines[i]
        elif op == "dup":
            lines.insert(i, lines[i])
        elif op == "swap":
            j = draw(st.integers(1, len(lines) - 1))
            lines[i], lines[j] = lines[j], lines[i]
        elif op == "ragged":
            lines[i] = ",".join(cells[: draw(st.integers(0, len(cells) - 1))])
        elif op == "blank":
            lines.insert(i, "")
        elif op == "header":
            head = lines[0].split(",")
            k = draw(st.integers(0, len(head) - 1))
            head[k] = draw(st.sampled_from(["", "x", "T", head[k] + "x", head[(k + 1) % len(
                head)]]))
            lines[0] = ",".join(head)
        elif op == "truncate":
            lines = lines[: i + 1]
            lines[-1] = lines[-1][: draw(st.integers(0, len(lines[-1])))]
        elif op == "bom":
            lines[0] = "\ufeff" + lines[0]
        elif op == "crlf":
            return "\r\n".join(lines) + "\r\n"
        elif op == "column":
            k = draw(st.integers(0, len(lines[0].split(",")) - 1))
            lines = [",".join(c for n, c in enumerate(l.split(",")) if n != k) for l in lines]
        elif op == "quote":
            lines[i] = '"' + lines[i] + '"'
        elif op == "empty":
            return draw(st.sampled_from(["", "\n", lines[0] + "\n"]))
    return "\n".join(lines) + "\n"


def _trajectory_text(name: str, n: int = 12, group: bool = True) -> str:
    lines = (REPO / "urdf" / name / "trajectory.csv").read_text().splitlines()[: n + 1]
    if not group:
        lines = [",".join(l.split(",")[:7]) for l in lines]
    return "\n".join(lines) + "\n"


@FAST
@given(data=st.data())
def test_fuzz_trajectory_csv_through_inverse(data: st.DataObject,
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    name = data.draw(st.sampled_from(SHIPPED))
    text = data.draw(mutated_csv(_trajectory_text(name, group=data.draw(st.booleans()))))
    robot = _robot(name)
    with tempfile.TemporaryDirectory() as tmp:
        path, out = Path(tmp) / "traj.csv", Path(tmp) / "efforts.csv"
        path.write_text(text, encoding="utf-8", newline="")
        with monkeypatch.context() as m:  # a fresh patch per example
            m.setattr(loopdyn.loading, "load", lambda arg: robot)
            if _run(["inverse", name, str(path), "-o", str(out), "--quiet"], out,
                    names="traj.csv") == 0:
                assert np.all(np.isfinite(np.loadtxt(out, delimiter=",", skiprows=1)))


def _efforts_text(name: str) -> str:
    robot = _robot(name)
    phi = loopdyn.inverse_dynamics(robot, loopdyn.PlatformState.at_rest(robot.home),
                                   robot.theta_home)[0]
    rows = ["t,f1,f2,f3,f4,f5,f6"] + [",".join(f"{v:.12g}" for v in (0.01 * k, *phi))
                                      for k in range(6)]
    return "\n".join(rows) + "\n"


@FAST
@given(data=st.data())
def test_fuzz_efforts_csv_through_simulate(data: st.DataObject,
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    name = data.draw(st.sampled_from(SHIPPED))
    text = data.draw(mutated_csv(_efforts_text(name)))
    robot = _robot(name)
    with tempfile.TemporaryDirectory() as tmp:
        path, out = Path(tmp) / "efforts.csv", Path(tmp) / "motion.csv"
        path.write_text(text, encoding="utf-8", newline="")
        with monkeypatch.context() as m:  # a fresh patch per example
            m.setattr(loopdyn.loading, "load", lambda arg: robot)
            _run(["simulate", name, str(path), "-o", str(out), "--quiet", "--rtol", "1e-6",
                  "--atol", "1e-8"], out, names="efforts.csv")


# --- parametric TOML --------------------------------------------------------------------
TOML_VALUES = st.sampled_from(["-1", "0", '"x"', "[1, 2]", "true", "1e308", "nan", "inf",
                               "[[1,0,0],[0,1,0],[0,0,1]]", "{}", "[0,0,0,0,0,0]",
                               "[[1, 2, 3], [4, 5, 6]]", "[1, 1, 10]", "[2.0, 1.0]",
                               "[0, 0, 0]", "1e-12"])


@st.composite
def mutated_toml(draw, text: str) -> str:
    lines = text.splitlines()
    keyed = [i for i, l in enumerate(lines) if "=" in l and not l.lstrip().startswith("#")]
    for _ in range(draw(st.integers(1, 2))):
        i = draw(st.sampled_from(keyed))
        key = lines[i].split("=")[0].rstrip()
        op = draw(st.sampled_from(["value", "delete", "rename", "unknown", "break"]))
        if op == "value":
            lines[i] = f"{key} = {draw(TOML_VALUES)}"
        elif op == "delete":
            lines[i] = ""
        elif op == "rename":
            lines[i] = lines[i].replace(key.strip(), key.strip()[:-1] + "_", 1)
        elif op == "unknown":
            lines.insert(i, "stroek = [1.0, 2.0]")
        else:
            lines[i] = lines[i][: draw(st.integers(0, len(lines[i])))]
    return "\n".join(lines) + "\n"


@FAST
@given(data=st.data())
def test_fuzz_parametric_toml(data: st.DataObject) -> None:
    name = data.draw(st.sampled_from(SHIPPED))
    text = data.draw(mutated_toml((REPO / "urdf" / name / "robot.toml").read_text()))
    with tempfile.TemporaryDirectory() as tmp:
        path, out = Path(tmp) / "robot.toml", Path(tmp) / "efforts.csv"
        path.write_text(text)
        traj = Path(tmp) / "t.csv"
        traj.write_text(_trajectory_text(name, n=4))
        _run(["inverse", str(path), str(traj), "-o", str(out), "--quiet"], out,
             names=("robot.toml", "t.csv"))


# --- assembly JSON and leg URDFs ---------------------------------------------------------
JSON_VALUES = st.sampled_from([None, 1, -1.0, "x", [1], {}, [0] * 5, [[1, 2], [3, 4]], True,
                               "../../outside.urdf", "/dev/null", 1e300])


@FAST
@given(data=st.data())
def test_fuzz_assembly_json(data: st.DataObject) -> None:
    name = data.draw(st.sampled_from(SHIPPED))
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "robot"
        shutil.copytree(REPO / "urdf" / name, folder)
        doc = json.loads((folder / "assembly.json").read_text())
        op = data.draw(st.sampled_from(["top", "leg", "legs", "platform", "home", "delete",
                                        "truncate"]))
        if op == "top":
            doc[data.draw(st.sampled_from(["format", "gravity", "name"]))] = data.draw(JSON_VALUES)
        elif op == "leg":
            leg = doc["legs"][data.draw(st.integers(0, 5))]
            leg[data.draw(st.sampled_from(sorted(leg)))] = data.draw(JSON_VALUES)
        elif op == "legs":
            k = data.draw(st.sampled_from([0, 1, 5, 7]))
            doc["legs"] = (doc["legs"] * 2)[:k]
        elif op == "platform":
            doc["platform"][data.draw(st.sampled_from(["mass", "com", "inertia"]))] = \
                data.draw(JSON_VALUES)
        elif op == "home":
            doc["home"] = data.draw(st.sampled_from([None, {"xyz": [0, 0]}, {"rpy": [0, 0, 0]},
                                                     [0, 0, 1], {"xyz": [0, 0, 9.0]}]))
        elif op == "delete":
            del doc[data.draw(st.sampled_from(["platform", "home", "legs", "format"]))]
        text = json.dumps(doc)
        if op == "truncate":
            text = text[: data.draw(st.integers(0, len(text) - 1))]
        (folder / "assembly.json").write_text(text)
        out = Path(tmp) / "efforts.csv"
        traj = Path(tmp) / "t.csv"
        traj.write_text(_trajectory_text(name, n=4))
        _run(["inverse", str(folder / "assembly.json"), str(traj), "-o", str(out), "--quiet"],
             out, names=("robot/", "t.csv"))


URDF_EDITS = [
    (r'type="revolute"', ['type="floating"', 'type="planar"', 'type="fixed"',
                          'type="continuous"', 'type="prismatic"', 'type="bogus"']),
    (r'<axis xyz="[^"]*"/>', ['<axis xyz="0 0 0"/>', '<axis xyz="nan 0 1"/>', '<axis xyz="1"/>']),
    (r'<mass value="[^"]*"/>', ['<mass value="-1"/>', '<mass value="x"/>',
                                '<mass value="nan"/>', '<mass value="0"/>']),
    (r'ixx="[^"]*"', ['ixx="-5"', 'ixx="1e9"', 'ixx="abc"', 'ixx="0"']),
    (r"</joint>", ['<mimic joint="x"/></joint>', "<dynamics damping=\"-1\"/></joint>",
                   "<dynamics friction=\"0.2\"/></joint>"]),
    (r'<parent link="[^"]*"/>', ['<parent link="nowhere"/>', '<parent link=""/>']),
    (r'<child link="[^"]*"/>', ['<child link="leg1_base"/>']),
    (r'lower="[^"]*"', ['lower="5"', 'lower="x"', 'lower="nan"']),
    (r"<robot", ["<robt", "<robot><robot"]),
    (r'<origin xyz="[^"]*"', ['<origin xyz="1e300 0 0"', '<origin xyz="a b c"']),
]


@FAST
@given(data=st.data())
def test_fuzz_leg_urdf(data: st.DataObject) -> None:
    name = data.draw(st.sampled_from(SHIPPED))
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "robot"
        shutil.copytree(REPO / "urdf" / name, folder)
        leg = folder / "legs" / f"leg{data.draw(st.integers(1, 6))}.urdf"
        text = leg.read_text()
        if data.draw(st.booleans()):
            pattern, choices = data.draw(st.sampled_from(URDF_EDITS))
            hits = list(re.finditer(pattern, text))
            if hits:
                hit = data.draw(st.sampled_from(hits))
                text = text[: hit.start()] + data.draw(st.sampled_from(choices)) + text[hit.end():]
        else:
            text = text[: data.draw(st.integers(0, len(text) - 1))]
        leg.write_text(text)
        out = Path(tmp) / "efforts.csv"
        traj = Path(tmp) / "t.csv"
        traj.write_text(_trajectory_text(name, n=4))
        _run(["inverse", str(folder / "assembly.json"), str(traj), "-o", str(out), "--quiet"],
             out, names=("robot/", "t.csv"))


def test_large_malformed_file_is_refused_at_its_first_bad_row(tmp_path: Path) -> None:
    """A 200,000-row trajectory with a bad cell at line 12 and another near the end:
    the first one is named."""
    lines = _trajectory_text("flight-simulator", n=20).splitlines()
    rows = lines[1:]
    body = [lines[0]] + [rows[k % len(rows)] for k in range(200_000)]
    cells = body[11].split(",")
    cells[2] = "oops"
    body[11] = ",".join(cells)
    cells = body[-5].split(",")
    cells[3] = "nan"
    body[-5] = ",".join(cells)
    path = tmp_path / "big.csv"
    path.write_text("\n".join(body) + "\n")
    with pytest.raises(loopdyn.InputError, match=r"big.csv: line 12, column y: not a number"):
        loopdyn.read_trajectory(path)


# --- rolling robots: path and torque CSVs --------------------------------------------------
def _path_text(kind: str, n: int = 12) -> str:
    t = np.linspace(0.0, 1.1, n)
    if kind == "diff-drive":  # a feasible arc: heading along the velocity
        sigma = 0.3 * t
        x, y = np.cumsum(np.cos(sigma)) * 0.05, np.cumsum(np.sin(sigma)) * 0.05
    else:
        sigma, x, y = 0.2 * t, 0.3 * t**2, -0.1 * t
    rows = ["t,x,y,sigma"] + [f"{a:.12g},{b:.12g},{c:.12g},{d:.12g}"
                              for a, b, c, d in zip(t, x, y, sigma)]
    return "\n".join(rows) + "\n"


@FAST
@given(data=st.data())
def test_fuzz_rolling_path_csv(data: st.DataObject) -> None:
    kind = data.draw(st.sampled_from(["omni", "diff-drive"]))
    text = data.draw(mutated_csv(_path_text(kind)))
    with tempfile.TemporaryDirectory() as tmp:
        path, out = Path(tmp) / "path.csv", Path(tmp) / "torques.csv"
        path.write_text(text, encoding="utf-8", newline="")
        if _run(["rolling", "inverse", kind, str(path), "-o", str(out)], out,
                names="path.csv") == 0:
            assert np.all(np.isfinite(np.loadtxt(out, delimiter=",", skiprows=1)))


@FAST
@given(data=st.data())
def test_fuzz_rolling_torques_csv(data: st.DataObject) -> None:
    kind = data.draw(st.sampled_from(["omni", "diff-drive"]))
    n = 3 if kind == "omni" else 2
    rows = ["t," + ",".join(f"tau{i}" for i in range(1, n + 1))]
    # 70 ms of motion: what is fuzzed is the reading and the refusals, not the run
    rows += [",".join(["%.3g" % (0.01 * k)] + ["0.05"] * n) for k in range(8)]
    text = data.draw(mutated_csv("\n".join(rows) + "\n"))
    with tempfile.TemporaryDirectory() as tmp:
        path, out = Path(tmp) / "torques.csv", Path(tmp) / "path.csv"
        path.write_text(text, encoding="utf-8", newline="")
        _run(["rolling", "simulate", kind, str(path), "-o", str(out)], out,
             names="torques.csv")
