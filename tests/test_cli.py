"""The command line: happy paths, and every bad input the contract names.

Each bad input must give exit status 2, exactly one line on stderr naming the file and
the row or time sample, and no output file.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from helpers import assert_refused

import loopdyn
from loopdyn.cli import main
from loopdyn.description.shipped import shipped_text
from loopdyn.io.csvfiles import read_trajectory, trajectory_text
from loopdyn.samples import sample_trajectory

REPO = Path(__file__).resolve().parent.parent


def _short_trajectory(tmp_path: Path, name: str = "flight-simulator", n: int = 40) -> Path:
    robot = loopdyn.load(name)
    traj = sample_trajectory(name, robot.home, duration=n / 100)
    path = tmp_path / "traj.csv"
    path.write_text(trajectory_text(traj))
    return path


def _efforts(path: Path) -> np.ndarray:
    return np.loadtxt(path, delimiter=",", skiprows=1)


_bad = assert_refused


def _bad_inverse(tmp_path: Path, capsys: pytest.CaptureFixture[str], robot: str,
                 *needles: str) -> str:
    """``_bad`` for ``inverse ROBOT`` on a short trajectory, writing e.csv."""
    traj, out = _short_trajectory(tmp_path), tmp_path / "e.csv"
    return _bad(capsys, ["inverse", robot, str(traj), "-o", str(out)], out, *needles)


def test_inverse_shipped_sample_matches_api(tmp_path: Path) -> None:
    traj_path = REPO / "urdf" / "flight-simulator" / "trajectory.csv"
    out = tmp_path / "efforts.csv"
    assert main(["inverse", "flight-simulator", str(traj_path), "-o", str(out), "--quiet"]) == 0
    header = out.read_text().splitlines()[0].split(",")
    assert header[:7] == ["t", "f1", "f2", "f3", "f4", "f5", "f6"]
    data = _efforts(out)
    robot = loopdyn.load("flight-simulator")
    result = loopdyn.inverse_trajectory(robot, read_trajectory(traj_path))
    np.testing.assert_allclose(data[:, 1:7], result.efforts, rtol=1e-12, atol=1e-9)
    # at rest at home (first sample) every leg carries the same load: 3-fold symmetry
    assert np.ptp(data[0, 1:7]) < 1e-9 * abs(data[0, 1])


def test_wrench_option_changes_efforts_by_statics(tmp_path: Path) -> None:
    """A constant wrench adds T^T-mapped statics: efforts are affine in the wrench."""
    traj = _short_trajectory(tmp_path, n=10)
    outs = []
    for k, w in enumerate(([0] * 6, [100, 0, 0, 0, 0, 0], [200, 0, 0, 0, 0, 0])):
        out = tmp_path / f"e{k}.csv"
        args = ["inverse", "flight-simulator", str(traj), "-o", str(out), "--quiet",
                "--wrench", *map(str, w)]
        assert main(args) == 0
        outs.append(_efforts(out)[:, 1:7])
    d1, d2 = outs[1] - outs[0], outs[2] - outs[0]
    np.testing.assert_allclose(d2, 2 * d1, rtol=1e-9, atol=1e-9)
    assert np.abs(d1).max() > 10.0  # a 100 N push does change the efforts


def test_info_counts_loops_and_dof(capsys: pytest.CaptureFixture[str]) -> None:
    for name in ("flight-simulator", "seed-sru", "servo-rus"):
        assert main(["info", name]) == 0
        out = capsys.readouterr().out
        assert "bodies: 32" in out
        assert "= 5" in out.split("independent loops")[1].splitlines()[0]  # Eq. 12.9
        assert "= 6" in out.split("dof (Gruebler")[1].splitlines()[0]
        assert "conditioning at home" in out


def test_export_then_load_gives_same_efforts(tmp_path: Path) -> None:
    traj = _short_trajectory(tmp_path, "servo-rus")
    assert main(["export", "servo-rus", "-o", str(tmp_path / "out"), "--quiet"]) == 0
    assembly = tmp_path / "out" / "assembly.json"
    assert assembly.is_file() and len(list((tmp_path / "out" / "legs").glob("*.urdf"))) == 6
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    assert main(["inverse", "servo-rus", str(traj), "-o", str(a), "--quiet"]) == 0
    assert main(["inverse", str(assembly), str(traj), "-o", str(b), "--quiet"]) == 0
    fa, fb = _efforts(a)[:, 1:7], _efforts(b)[:, 1:7]
    np.testing.assert_allclose(fb, fa, rtol=1e-10, atol=1e-12 * np.abs(fa).max())


def test_parametric_file_and_its_export_agree(tmp_path: Path) -> None:
    toml = tmp_path / "fs.toml"
    toml.write_text(shipped_text("flight-simulator"))
    traj = _short_trajectory(tmp_path)
    assert main(["export", str(toml), "-o", str(tmp_path / "x"), "--quiet"]) == 0
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    assert main(["inverse", str(toml), str(traj), "-o", str(a), "--quiet"]) == 0
    assert main(["inverse", str(tmp_path / "x" / "assembly.json"), str(traj), "-o", str(b),
                 "--quiet"]) == 0
    np.testing.assert_allclose(_efforts(b), _efforts(a), rtol=1e-10, atol=1e-9)


def test_derivatives_from_spline_fit_approach_exact_ones(tmp_path: Path) -> None:
    """Without the derivative group the spline fit gives nearly the exact efforts."""
    robot = loopdyn.load("seed-sru")
    traj = sample_trajectory("seed-sru", robot.home, duration=3.0, rate=200.0)
    bare = tmp_path / "bare.csv"
    lines = trajectory_text(traj).splitlines()
    bare.write_text("\n".join(",".join(row.split(",")[:7]) for row in lines) + "\n")
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    full = tmp_path / "full.csv"
    full.write_text(trajectory_text(traj))
    assert main(["inverse", "seed-sru", str(full), "-o", str(a), "--quiet"]) == 0
    assert main(["inverse", "seed-sru", str(bare), "-o", str(b), "--quiet"]) == 0
    fa, fb = _efforts(a)[:, 1:7], _efforts(b)[:, 1:7]
    inner = slice(20, -20)  # away from the spline's end conditions
    assert np.abs(fb[inner] - fa[inner]).max() < 1e-3 * np.abs(fa).max()


# --- bad input -------------------------------------------------------------------------

def test_malformed_toml(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("name = 'x'\narchitecture = \n")
    _bad_inverse(tmp_path, capsys, str(bad), "bad.toml", "TOML")


def test_toml_unknown_key_names_nearest(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                        ) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(shipped_text("flight-simulator").replace("stroke =", "strok ="))
    _bad_inverse(tmp_path, capsys, str(bad), "leg.strok", "did you mean 'stroke'")


def _exported(tmp_path: Path, name: str = "flight-simulator") -> Path:
    assert main(["export", name, "-o", str(tmp_path / "asm"), "--quiet"]) == 0
    return tmp_path / "asm" / "assembly.json"


def test_malformed_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    asm = _exported(tmp_path)
    asm.write_text(asm.read_text()[:-20])
    _bad_inverse(tmp_path, capsys, str(asm), "assembly.json", "malformed JSON")


def test_malformed_urdf(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    asm = _exported(tmp_path)
    leg = asm.parent / "legs" / "leg3.urdf"
    leg.write_text(leg.read_text().replace("</robot>", ""))
    _bad_inverse(tmp_path, capsys, str(asm), "leg3.urdf", "malformed XML")


def test_unknown_actuated_joint(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    asm = _exported(tmp_path)
    doc = json.loads(asm.read_text())
    doc["legs"][1]["actuated_joint"] = "leg2_slid"
    asm.write_text(json.dumps(doc))
    _bad_inverse(tmp_path, capsys, str(asm), "leg2.urdf", "leg2_slid", "leg2_slide")


def test_wrong_joint_count(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    asm = _exported(tmp_path)
    leg = asm.parent / "legs" / "leg1.urdf"
    text = leg.read_text()
    start = text.index('<joint name="leg1_s3" type="revolute">')
    leg.write_text(text[:start] + text[start:].replace('type="revolute"', 'type="fixed"', 1))
    _bad_inverse(tmp_path, capsys, str(asm), "leg1.urdf", "5 movable joints, expected 6")


def test_q_home_that_does_not_close(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    asm = _exported(tmp_path)
    doc = json.loads(asm.read_text())
    doc["legs"][4]["q_home"][2] += 1e-6
    asm.write_text(json.dumps(doc))
    _bad_inverse(tmp_path, capsys, str(asm), "assembly.json", "leg5", "residual")


def test_malformed_csv_names_line_and_column(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                             ) -> None:
    traj = _short_trajectory(tmp_path)
    lines = traj.read_text().splitlines()
    cells = lines[5].split(",")
    cells[3] = "abc"
    lines[5] = ",".join(cells)
    traj.write_text("\n".join(lines) + "\n")
    out = tmp_path / "e.csv"
    _bad(capsys, ["inverse", "flight-simulator", str(traj), "-o", str(out)], out, "traj.csv",
         "line 6", "column z")


def test_partial_derivative_group(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    traj = _short_trajectory(tmp_path)
    rows = [r.split(",") for r in traj.read_text().splitlines()]
    traj.write_text("\n".join(",".join(r[:-1]) for r in rows) + "\n")  # drop az
    out = tmp_path / "e.csv"
    _bad(capsys, ["inverse", "flight-simulator", str(traj), "-o", str(out)], out, "traj.csv",
         "az")


def test_non_increasing_time(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    traj = _short_trajectory(tmp_path)
    lines = traj.read_text().splitlines()
    lines[8], lines[9] = lines[9], lines[8]
    traj.write_text("\n".join(lines) + "\n")
    out = tmp_path / "e.csv"
    _bad(capsys, ["inverse", "flight-simulator", str(traj), "-o", str(out)], out, "traj.csv",
         "line 10", "increas")


def _pose_csv(tmp_path: Path, poses: list[tuple[float, ...]]) -> Path:
    path = tmp_path / "poses.csv"
    rows = ["t,x,y,z,roll,pitch,yaw"]
    rows += [",".join(f"{v:.17g}" for v in (0.1 * k, *p)) for k, p in enumerate(poses)]
    path.write_text("\n".join(rows) + "\n")
    return path


def test_pose_out_of_reach(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # servo-rus: 25 mm cranks on 160 mm rods cannot lift the platform 60 mm
    poses = [(0, 0, 0.15 + 0.02 * k, 0, 0, 0) for k in range(5)]
    traj, out = _pose_csv(tmp_path, poses), tmp_path / "e.csv"
    line = _bad(capsys, ["inverse", "servo-rus", str(traj), "-o", str(out)], out, "poses.csv",
                "t=", "leg")
    assert "reach" in line or "limit" in line


def test_joint_past_its_limit(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # flight simulator: stroke ends at 2.35 m; 0.5 m of heave is beyond it
    poses = [(0, 0, 1.7 + 0.1 * k, 0, 0, 0) for k in range(6)]
    traj, out = _pose_csv(tmp_path, poses), tmp_path / "e.csv"
    line = _bad(capsys, ["inverse", "flight-simulator", str(traj), "-o", str(out)], out,
                "poses.csv", "sample 6 (t=0.5 s)", "slide", "past its limits")
    # sample 6 is the first at which a leg is longer than 2.35 m: check by hand geometry
    a = 1.5 * np.array([np.cos(np.radians(10)), np.sin(np.radians(10)), 0.0])
    b = np.array([np.cos(np.radians(50)), np.sin(np.radians(50)), 2.2])
    assert f"= {np.linalg.norm(b - a):.6g}" in line
    assert np.linalg.norm(b - a - [0, 0, 0.1]) < 2.35


def test_near_singular_pose(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The 6-6 platform of flight-simulator turns singular at a yaw of about 90°."""
    toml = tmp_path / "wide.toml"
    toml.write_text(shipped_text("flight-simulator")
                    .replace("universal_range = [-0.7, 0.7]", "universal_range = [-3.0, 3.0]")
                    .replace("spherical_range = [-0.8, 0.8]", "spherical_range = [-3.0, 3.0]")
                    .replace("stroke = [1.55, 2.35]", "stroke = [0.5, 4.0]"))
    poses = [(0, 0, 1.7, 0, 0, yaw) for yaw in np.linspace(0.0, np.pi / 2, 12)]
    traj, out = _pose_csv(tmp_path, poses), tmp_path / "e.csv"
    _bad(capsys, ["inverse", str(toml), str(traj), "-o", str(out)], out, "poses.csv",
         "sample 12", "singular")


def test_output_equal_to_input_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                       ) -> None:
    traj = _short_trajectory(tmp_path)
    before = traj.read_text()
    assert main(["inverse", "flight-simulator", str(traj), "-o", str(traj)]) == 2
    assert "also an input" in capsys.readouterr().err
    assert traj.read_text() == before


def test_missing_output_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    traj = _short_trajectory(tmp_path)
    out = tmp_path / "nope" / "e.csv"
    assert main(["inverse", "flight-simulator", str(traj), "-o", str(out)]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_unknown_robot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _bad_inverse(tmp_path, capsys, "flight-simulatr", "flight-simulatr", "flight-simulator")


def test_failure_leaves_previous_output_untouched(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "e.csv"
    out.write_text("precious\n")
    poses = [(0, 0, 1.7 + 0.1 * k, 0, 0, 0) for k in range(6)]
    assert main(["inverse", "flight-simulator", str(_pose_csv(tmp_path, poses)), "-o",
                 str(out)]) == 2
    capsys.readouterr()
    assert out.read_text() == "precious\n"


def test_report_condition_column(tmp_path: Path) -> None:
    """--report-condition adds `cond`: κ, the scaled condition number of T of every
    model, here checked sample by sample against the general core's on the robot's
    mechanism (its own T, not the Stewart engine's maps)."""
    from helpers import mechanism_condition

    traj = _short_trajectory(tmp_path, "servo-rus", n=12)
    out = tmp_path / "e.csv"
    assert main(["inverse", "servo-rus", str(traj), "-o", str(out), "--quiet",
                 "--report-condition"]) == 0
    header = out.read_text().splitlines()[0].split(",")
    assert header[-1] == "cond"
    data = _efforts(out)
    robot = loopdyn.load("servo-rus")
    samples = read_trajectory(traj)
    for i in (0, 5, 11):
        pose = loopdyn.Pose.from_xyz_rpy(samples.xyz[i], samples.rpy[i])
        theta = loopdyn.solve_legs(robot, pose)
        assert data[i, -1] == pytest.approx(mechanism_condition(robot, pose, theta),
                                            rel=1e-9)
    assert out.stat().st_mode & 0o777 == 0o666 & ~_umask()  # not mkstemp's 0600


def _umask() -> int:
    import os

    mask = os.umask(0)
    os.umask(mask)
    return mask


# --- what a successful command says --------------------------------------------------------
def _closing_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def _numbers_after(line: str, key: str) -> list[float]:
    import re

    part = line.split(key, 1)[1]
    return [float(x) for x in re.findall(r"[-+]?\d+(?:\.\d*)?(?:e[-+]?\d+)?", part)]


def test_inverse_says_what_it_wrote_and_the_peak_efforts(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """One line: the file, its rows and time span, and the peak |effort| of each leg
    with its unit; the peaks agree with the file's own columns."""
    traj = _short_trajectory(tmp_path, "servo-rus", n=30)
    out = tmp_path / "efforts-servo.csv"
    assert main(["inverse", "servo-rus", str(traj), "-o", str(out)]) == 0
    line = _closing_line(capsys)
    data = _efforts(out)
    assert line.startswith(f"loopdyn: wrote {out} ({len(data)} rows, t 0 to "
                           f"{data[-1, 0]:g} s); peak |effort|: f1 ")
    assert line.count(" N m") == 6  # rotary actuators
    assert "; worst margin: " in line  # servo-rus has ratings: the closing line says
    line = line.split("; worst margin: ")[0]  # how close the motion came to them
    peaks = _numbers_after(line, "peak |effort|:")[1::2]  # f1, 1.234, f2 ... -> values
    np.testing.assert_allclose(peaks, np.abs(data[:, 1:7]).max(axis=0), rtol=5e-4)


def test_simulate_says_the_final_pose_and_the_closure_error(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    traj = _short_trajectory(tmp_path, "flight-simulator", n=10)
    eff, motion = tmp_path / "e.csv", tmp_path / "motion.csv"
    assert main(["inverse", "flight-simulator", str(traj), "-o", str(eff), "--quiet"]) == 0
    capsys.readouterr()
    assert main(["simulate", "flight-simulator", str(eff), "-o", str(motion)]) == 0
    line = _closing_line(capsys)
    result = read_trajectory(motion)
    assert line.startswith(f"loopdyn: wrote {motion} ({len(result.t)} rows, "
                           f"{result.t[-1] - result.t[0]:g} s simulated); final pose xyz [")
    xyz = _numbers_after(line, "xyz")[:3]
    rpy = _numbers_after(line, "rpy")[:3]
    np.testing.assert_allclose(xyz, result.xyz[-1], atol=1e-5)
    np.testing.assert_allclose(rpy, result.rpy[-1], atol=1e-5)
    assert _numbers_after(line, "loop-closure error")[0] < 1e-9


def test_quiet_says_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    traj = _short_trajectory(tmp_path, n=5)
    assert main(["inverse", "flight-simulator", str(traj), "-o", str(tmp_path / "e.csv"),
                 "--quiet"]) == 0
    assert capsys.readouterr().err == ""


def test_compiling_is_said_when_stderr_is_not_a_terminal(
        tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The first run after installing compiles the kernels: a line says so, also in a
    log (stderr not a terminal), and not with --quiet."""
    from loopdyn.dynamics import compiled, kernels

    monkeypatch.setattr(compiled, "aot_module", lambda *unit: None)  # no build from install
    monkeypatch.setattr(kernels, "cache_missing",
                        lambda command, served=(): command == "inverse")
    traj = _short_trajectory(tmp_path, n=5)
    assert main(["inverse", "flight-simulator", str(traj), "-o", str(tmp_path / "e.csv")]) == 0
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2 and err[0].startswith("loopdyn: compiling the numerical kernels")
    assert main(["inverse", "flight-simulator", str(traj), "-o", str(tmp_path / "e.csv"),
                 "--quiet"]) == 0
    assert capsys.readouterr().err == ""


def test_a_short_inverse_served_by_the_install_build_compiles_nothing(
        tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    """With the kernels built at install, a short inverse neither compiles nor says so,
    even with numba's cache empty; a run too long for that build does say so."""
    from loopdyn.dynamics import compiled, kernels

    if compiled.aot_module() is None:
        pytest.skip("no ahead-of-time build here")
    monkeypatch.setattr(kernels, "cache_missing", lambda command, served=(): True)
    traj = _short_trajectory(tmp_path, n=5)
    assert main(["inverse", "flight-simulator", str(traj), "-o", str(tmp_path / "e.csv")]) == 0
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("loopdyn: wrote"), err
    monkeypatch.setattr(compiled, "AOT_SAMPLES", 4)  # now 5 samples are a long run
    assert main(["inverse", "flight-simulator", str(traj), "-o", str(tmp_path / "e.csv")]) == 0
    assert capsys.readouterr().err.startswith("loopdyn: compiling the numerical kernels")


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    from importlib.metadata import version

    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"loopdyn {version('loopdyn')}"


def test_misspelt_robot_gets_did_you_mean(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    traj = _short_trajectory(tmp_path, n=5)
    out = tmp_path / "e.csv"
    _bad(capsys, ["inverse", "servo_rus", str(traj), "-o", str(out)], out, "servo_rus",
         "did you mean 'servo-rus'?")
    _bad(capsys, ["rolling", "inverse", "omin", str(traj), "-o", str(out)], out, "omin",
         "did you mean 'omni'?")


def test_export_makes_its_folder_but_not_the_folder_holding_it(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """-o DIR: DIR is made (like an output file); the folder that holds it must exist."""
    out = tmp_path / "nope" / "robot"
    assert main(["export", "servo-rus", "-o", str(out)]) == 2
    assert "does not exist" in capsys.readouterr().err and not (tmp_path / "nope").exists()
    out = tmp_path / "robot"
    assert main(["export", "servo-rus", "-o", str(out)]) == 0
    assert _closing_line(capsys) == (f"loopdyn: wrote {out / 'assembly.json'} and 6 leg "
                                     f"URDFs in {out / 'legs'}")
    # the export is the same robot: its efforts equal the source's
    traj = _short_trajectory(tmp_path, "servo-rus", n=8)
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    assert main(["inverse", "servo-rus", str(traj), "-o", str(a), "--quiet"]) == 0
    assert main(["inverse", str(out / "assembly.json"), str(traj), "-o", str(b), "--quiet"]) == 0
    np.testing.assert_allclose(_efforts(b), _efforts(a), rtol=1e-12, atol=1e-9)
