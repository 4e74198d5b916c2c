"""Every option of ``loopdyn inverse`` on every kind of model: honoured (its effect
checked against the same run without it) or refused in one line, exit 2, nothing
written; never silently ignored.

Model kinds: a version-1 Stewart robot (the shipped servo-rus), a mechanism driven at its
actuated joints (the five-bar MJCF of tests/test_conditioning.py), and the same
mechanism along a task path (``--task tip0:xz``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from test_conditioning import HOME, fivebar_xml, straight

from loopdyn.cli import main

REPO = Path(__file__).resolve().parents[1]
KINDS = ("stewart", "joints", "task")
REFUSED = "refused"


@pytest.fixture(scope="module")
def cases(tmp_path_factory) -> dict[str, list[str]]:
    """Per kind: the model, the trajectory and the options that say which kind it is."""
    folder = tmp_path_factory.mktemp("options")
    model = folder / "fivebar.xml"
    model.write_text(fivebar_xml())
    t = np.linspace(0.0, 1.0, 21)
    joints = folder / "joints.csv"
    joints.write_text("t,motor0,motor1\n" + "".join(
        f"{a:.17g},{0.1 * np.sin(np.pi * a):.17g},{-0.1 * np.sin(np.pi * a):.17g}\n"
        for a in t))
    tt, u, _, _ = straight(HOME, (0.02, 0.3), 21)
    task = folder / "task.csv"
    task.write_text("t,x,z\n" + "".join(f"{a:.17g},{x:.17g},{z:.17g}\n"
                                         for a, (x, z) in zip(tt, u)))
    return {"stewart": ["servo-rus", str(REPO / "urdf" / "servo-rus" / "trajectory.csv")],
            "joints": [str(model), str(joints)],
            "task": [str(model), str(task), "--task", "tip0:xz"]}


def _run(case: list[str], out: Path, options: list[str], capsys) -> tuple[int, str]:
    code = main(["inverse", *case, "-o", str(out), *options])
    return code, capsys.readouterr().err


def _efforts(path: Path, k: int) -> np.ndarray:
    return np.loadtxt(path, delimiter=",", skiprows=1)[:, 1:1 + k]


def _first_name(kind: str) -> str:
    return "f1" if kind == "stewart" else "motor0"


def _differs(base: Path, out: Path, k: int) -> bool:
    a, b = _efforts(base, k), _efforts(out, k)
    return bool(np.abs(a - b).max() > 1e-6 * np.abs(a).max())


def _same(base: Path, out: Path, k: int) -> bool:
    a, b = _efforts(base, k), _efforts(out, k)
    return bool(np.abs(a - b).max() <= 1e-8 * np.abs(a).max())


# option -> (the options per kind, {kind: "refused" or the effect to check})
MATRIX = {
    "--wrench": (lambda kind: ["--wrench", "0", "0", "-3", "0", "0.2", "0"],
                 {"stewart": _differs, "joints": REFUSED, "task": _differs}),
    "--wrench-frame": (lambda kind: ["--wrench", "0", "0", "-3", "0", "0.2", "0",
                                     "--wrench-frame", "fore1"],
                       {"stewart": REFUSED, "joints": _differs, "task": _differs}),
    "--method": (lambda kind: ["--method", "textbook"],
                 {"stewart": _same, "joints": _same, "task": _same}),
    "--max-condition": (lambda kind: ["--max-condition", "1.5"],
                        {"stewart": REFUSED, "joints": REFUSED, "task": REFUSED}),
    "--rating": (lambda kind: ["--rating", f"{_first_name(kind)}=1e-6", "--strict"],
                 {"stewart": REFUSED, "joints": REFUSED, "task": REFUSED}),
    "--weights": (lambda kind: ["--weights", f"{_first_name(kind)}=2"],
                  {"stewart": REFUSED, "joints": REFUSED, "task": REFUSED}),
    "--gear": (lambda kind: ["--gear", "2", "--report", "REPORT"],
               {"stewart": "report", "joints": REFUSED, "task": REFUSED}),
    "--report-condition": (lambda kind: ["--report-condition"],
                           {"stewart": "cond", "joints": "cond", "task": "cond"}),
    "--report": (lambda kind: ["--report", "REPORT"],
                 {"stewart": "report", "joints": "report", "task": "report"}),
    # none of these models floats (honoured on one that does: tests/test_floating_base.py)
    "--fix-base": (lambda kind: ["--fix-base"],
                   {"stewart": REFUSED, "joints": REFUSED, "task": REFUSED}),
    "--idle": (lambda kind: ["--idle", "held"],
               {"stewart": REFUSED, "joints": _same, "task": _same}),
    "--reactions": (lambda kind: ["--reactions"],
                    {"stewart": "reactions", "joints": "reactions", "task": "reactions"}),
}
WHY_REFUSED = {  # the words the one line gives, per option
    "--wrench": "task frame", "--wrench-frame": "applies to a mechanism",
    "--max-condition": "exceeds 1.5", "--rating": "exceeds its limit",
    "--weights": "redundant actuation", "--gear": "applies to a version-1 robot",
    "--fix-base": "no floating base", "--idle": "has none",
}


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("option", list(MATRIX))
def test_an_option_is_honoured_or_refused(option, kind, cases, tmp_path, capsys) -> None:
    k = 6 if kind == "stewart" else 2
    base = tmp_path / "base.csv"
    code, err = _run(cases[kind], base, ["--strict"] if option == "--rating" else [], capsys)
    assert code == 0, err
    out = tmp_path / "out.csv"
    report = tmp_path / "report.json"
    options = [str(report) if x == "REPORT" else x for x in MATRIX[option][0](kind)]
    expected = MATRIX[option][1][kind]
    code, err = _run(cases[kind], out, options, capsys)
    if expected == REFUSED:
        assert code == 2, err
        assert len(err.strip().splitlines()) == 1 and WHY_REFUSED[option] in err, err
        assert not out.exists() and not report.exists()
        return
    assert code == 0, err
    if expected == "cond":
        header = out.read_text().split("\n", 1)[0].split(",")
        assert header[-1] == "cond"
        cond = np.loadtxt(out, delimiter=",", skiprows=1)[:, -1]
        assert np.all(cond >= 1.0) and np.all(np.isfinite(cond))
    elif expected == "reactions":  # the five-bar's point closure: its force; a Stewart
        header = out.read_text().split("\n", 1)[0].split(",")  # robot's six leg-end welds
        extra = [c for c in header if c.endswith((".fx", ".fy", ".fz"))]
        moments = [c for c in header if c.endswith((".mx", ".my", ".mz"))]
        assert (len(extra), len(moments)) == ((18, 18) if kind == "stewart" else (3, 0))
        f = np.loadtxt(out, delimiter=",", skiprows=1)[:, [header.index(c) for c in extra]]
        assert np.all(np.isfinite(f)) and np.abs(f).max() > 0
        assert _same(base, out, k)  # the efforts themselves unchanged
    elif expected == "report":
        doc = json.loads(report.read_text())
        assert doc["actuators"] and len(doc["actuators"]) == k
        if option == "--gear":
            assert all(a["motor"]["gear"] == 2.0 for a in doc["actuators"])
    else:
        assert expected(base, out, k), option


def test_rating_sets_the_reports_ratings(cases, tmp_path, capsys) -> None:
    """``--rating`` on a mechanism and a Stewart robot: the report's rating is the one
    given, joint side, and its fraction the peak over it."""
    for kind, name in (("stewart", "f2"), ("task", "motor1")):
        report = tmp_path / f"{kind}.json"
        code, err = _run(cases[kind], tmp_path / "e.csv",
                         ["--rating", f"{name}=7.5:0.25", "--report", str(report)], capsys)
        assert code == 0, err
        actuator = next(a for a in json.loads(report.read_text())["actuators"]
                        if a["name"] == name or a.get("joint") == name)
        assert actuator["effort"]["rating"] == 7.5 and actuator["rate"]["rating"] == 0.25
        assert actuator["effort"]["fraction"] == pytest.approx(
            actuator["effort"]["peak"] / 7.5, rel=1e-12)


@pytest.mark.parametrize("text, words", [
    ("f1=2,f1=3", "rated twice"), ("f1=-2", "positive and finite"), ("f1=inf", "positive"),
    ("f1", "NAME=EFFORT"), ("f1=2:x", "expected a number"), ("f9=2", "not an actuator"),
])
def test_bad_ratings_are_one_line(text, words, cases, tmp_path, capsys) -> None:
    out = tmp_path / "e.csv"
    code, err = _run(cases["stewart"], out, ["--rating", text], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1 and words in err, err
    assert not out.exists()


def test_simulate_under_a_wrench_follows_the_motion_inverse_gave(cases, tmp_path, capsys
                                                                 ) -> None:
    """inverse along the task path under a wrench on the distal link, then simulate those
    efforts under the same wrench: the motors follow the path's joint values (to 1e-6 rad);
    without the wrench they do not (the load matters: off by more than 1e-3 rad)."""
    model, traj = cases["task"][0], cases["task"][1]
    wrench = ["--wrench", "0", "0", "-3", "0", "0.2", "0"]
    efforts = tmp_path / "e.csv"
    assert main(["inverse", model, traj, "--task", "tip0:xz", "-o", str(efforts), "--quiet",
                 *wrench]) == 0
    loaded, free = tmp_path / "loaded.csv", tmp_path / "free.csv"
    assert main(["simulate", model, str(efforts), "--task", "tip0:xz", "-o", str(loaded),
                 "--quiet", *wrench]) == 0, capsys.readouterr().err
    # without the load the motion runs away (here into a singular configuration, where
    # the run stops: the rows up to there are kept)
    main(["simulate", model, str(efforts), "--task", "tip0:xz", "-o", str(free), "--quiet",
          "--keep-partial"])
    want = np.genfromtxt(efforts, delimiter=",", names=True)
    for path, close in ((loaded, True), (free, False)):
        got = np.genfromtxt(path, delimiter=",", names=True)
        keep = want["t"] <= got["t"][-1]
        err = max(np.abs(np.interp(want["t"][keep], got["t"], got[j])
                         - want[f"{j}q"][keep]).max() for j in ("motor0", "motor1"))
        assert (err < 1e-6) if close else (err > 1e-3), (path.name, err)


@pytest.mark.parametrize("kind, options, words", [
    ("joints", ["--wrench", "0", "0", "-3", "0", "0", "0"], "task frame"),
    ("joints", ["--start", "0", "0", "1", "0", "0", "0"], "give --task FRAME"),
    ("joints", ["--start-twist", "0", "0", "0", "0", "0", "0.1"], "give --task FRAME"),
    ("task", ["--start-twist", "0", "0.3", "0", "0", "0", "0"], "wy is not a rate of the"),
    ("task", ["--plot", "PLOT"], "applies to a version-1 robot"),
    ("stewart", ["--wrench", "0", "0", "-3", "0", "0", "0", "--wrench-frame", "platform"],
     "applies to a mechanism"),
])
def test_simulate_refusals_are_one_line(kind, options, words, cases, tmp_path, capsys
                                        ) -> None:
    """simulate's options that a model kind cannot honour: one line, exit 2, nothing
    written (the efforts file is the model's own inverse output)."""
    efforts = tmp_path / "e.csv"
    assert main(["inverse", *cases[kind], "-o", str(efforts), "--quiet"]) == 0
    model_options = cases[kind][2:]
    out = tmp_path / "m.csv"
    options = [str(tmp_path / "p.png") if x == "PLOT" else x for x in options]
    code = main(["simulate", cases[kind][0], str(efforts), *model_options, "-o", str(out),
                 *options])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and words in err, err
    assert not out.exists() and not (tmp_path / "p.png").exists()


def test_a_geared_actuator_gives_both_sides(cases, tmp_path, capsys) -> None:
    """MJCF motors of gear 2: the efforts columns are the actuator side (MuJoCo's ctrl),
    half the ungeared model's efforts, and ``<name>.joint`` the joint side, the same as
    the ungeared model's; the closing line says which is which. Ungeared, no such
    column."""
    geared = tmp_path / "geared.xml"
    geared.write_text(fivebar_xml(gear=2.0))
    traj = cases["task"][1]
    a, b = tmp_path / "plain.csv", tmp_path / "geared.csv"
    assert main(["inverse", cases["task"][0], traj, "--task", "tip0:xz", "-o", str(a)]) == 0
    plain_line = capsys.readouterr().err
    assert main(["inverse", str(geared), traj, "--task", "tip0:xz", "-o", str(b)]) == 0
    line = capsys.readouterr().err
    assert "actuator side" in line and "<name>.joint" in line and "actuator side" not in \
        plain_line
    p = np.genfromtxt(a, delimiter=",", names=True)
    g = np.genfromtxt(b, delimiter=",", names=True)
    assert "motor0joint" not in p.dtype.names
    for j in ("motor0", "motor1"):
        np.testing.assert_allclose(g[j], p[j] / 2.0, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(g[f"{j}joint"], p[j], rtol=1e-10, atol=1e-12)


def test_simulate_starts_where_start_and_start_twist_put_the_task(cases, tmp_path, capsys
                                                                   ) -> None:
    """A task path that starts moving, away from home: its efforts simulated from
    ``--start`` / ``--start-twist`` (the path's first pose and rates; the efforts file
    without its <joint>.q, .qd columns) move as those simulated from the file's own
    start columns, to 1e-9 rad. A value the mask cannot set is refused."""
    model = cases["task"][0]
    P0, P1 = np.array([0.01, 0.33]), np.array([0.03, 0.28])
    t, u, ud, _ = straight(P0, P1, 21)
    traj = tmp_path / "path.csv"
    traj.write_text("t,x,z\n" + "".join(f"{a:.17g},{x:.17g},{z:.17g}\n"
                                         for a, (x, z) in zip(t, u)))
    efforts = tmp_path / "e.csv"
    assert main(["inverse", model, str(traj), "--task", "tip0:xz", "-o", str(efforts),
                 "--quiet"]) == 0
    bare = tmp_path / "bare.csv"
    table = np.genfromtxt(efforts, delimiter=",", names=True)
    bare.write_text("t,motor0,motor1\n" + "".join(
        f"{a:.17g},{b:.17g},{c:.17g}\n" for a, b, c in zip(table["t"], table["motor0"],
                                                            table["motor1"])))
    home = mechanism_home_pose(model)
    start = [str(P0[0]), str(home[1]), str(P0[1]), *map(str, home[3:])]
    rates = ["0", "0", "0", str(ud[0, 0]), "0", str(ud[0, 1])]
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    assert main(["simulate", model, str(efforts), "--task", "tip0:xz", "-o", str(a),
                 "--quiet"]) == 0, capsys.readouterr().err
    assert main(["simulate", model, str(bare), "--task", "tip0:xz", "-o", str(b), "--quiet",
                 "--start", *start, "--start-twist", *rates]) == 0, capsys.readouterr().err
    A, B = (np.genfromtxt(p, delimiter=",", names=True) for p in (a, b))
    for j in ("motor0", "motor1"):
        assert np.abs(A[j] - B[j]).max() < 1e-9
    moved = [str(P0[0]), str(home[1] + 0.01), str(P0[1]), *map(str, home[3:])]
    assert main(["simulate", model, str(bare), "--task", "tip0:xz", "-o", str(b),
                 "--start", *moved]) == 2
    assert "y is not a coordinate of the task" in capsys.readouterr().err


def test_simulate_with_a_task_writes_its_pose(cases, tmp_path, capsys) -> None:
    """``simulate MODEL --task`` writes the task frame's masked pose too (``tip0.x``,
    ``tip0.z``): the simulated motion of a task path's efforts follows that path (1e-6
    m), and the file is still a joint trajectory ``inverse`` reads back (its efforts
    those of the path, 1e-4 relative)."""
    model = cases["task"][0]
    t, u, _, _ = straight(np.array([0.01, 0.33]), np.array([0.03, 0.28]), 41)
    traj = tmp_path / "path.csv"
    traj.write_text("t,x,z\n" + "".join(f"{a:.17g},{x:.17g},{z:.17g}\n"
                                         for a, (x, z) in zip(t, u)))
    efforts, moved = tmp_path / "e.csv", tmp_path / "moved.csv"
    assert main(["inverse", model, str(traj), "--task", "tip0:xz", "-o", str(efforts),
                 "--quiet"]) == 0
    assert main(["simulate", model, str(efforts), "--task", "tip0:xz", "-o", str(moved),
                 "--quiet"]) == 0, capsys.readouterr().err
    table = np.genfromtxt(moved, delimiter=",", names=True)
    assert table.dtype.names[-2:] == ("tip0x", "tip0z")  # (genfromtxt drops the dot)
    header = moved.read_text().splitlines()[0].split(",")
    assert header[-2:] == ["tip0.x", "tip0.z"]
    for k, name in enumerate(("tip0x", "tip0z")):
        assert np.abs(np.interp(table["t"], t, u[:, k]) - table[name]).max() < 1e-6
    again = tmp_path / "again.csv"
    assert main(["inverse", model, str(moved), "-o", str(again), "--quiet"]) == 0
    a, b = (np.genfromtxt(p, delimiter=",", names=True) for p in (efforts, again))
    for j in ("motor0", "motor1"):
        scale = np.abs(a[j]).max()
        assert np.abs(np.interp(b["t"], a["t"], a[j]) - b[j])[2:-2].max() < 1e-4 * scale


def mechanism_home_pose(model: str) -> np.ndarray:
    """The tip's x y z roll pitch yaw at home."""
    import pinocchio as pin

    from loopdyn import mechanism
    from loopdyn.mechanism.model import Task
    from loopdyn.spatial import rpy_from_rotation

    asm = mechanism.load(model, task=Task("tip0", "xz"))
    data = asm.mech.model.createData()
    pin.framesForwardKinematics(asm.mech.model, data, asm.q_home)
    M = data.oMf[asm.mech.task_id]
    return np.concatenate([M.translation, rpy_from_rotation(M.rotation)])
