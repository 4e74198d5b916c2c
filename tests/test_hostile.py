"""Hostile input, one test per class of the adversarial review (issue 12): no input
gives a traceback, a hang, a lost or overwritten input, a leftover file, or a wrong
answer with exit 0. Every refusal is exit status 2 and one line on stderr naming the
file, the option or the sample. The fuzzers at the end draw option values and
non-regular files; their counts are the table in docs/INPUT-PROBLEMS.md."""

from __future__ import annotations

import contextlib
import errno
import io
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import loopdyn
from loopdyn.cli import main
from loopdyn.description.assembly import write_assembly
from loopdyn.io.csvfiles import trajectory_text, write_efforts
from loopdyn.samples import sample_trajectory

REPO = Path(__file__).resolve().parent.parent
ROOT = hasattr(os, "geteuid") and os.geteuid() == 0


def _cli(argv: list[str]) -> tuple[int, list[str]]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(argv)
    return code, [line for line in err.getvalue().splitlines() if line.strip()]


def _refused(argv: list[str], *needles: str, out: Path | None = None) -> str:
    code, lines = _cli(argv)
    assert code == 2, (code, lines)
    assert len(lines) == 1, lines
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    if out is not None:
        assert not out.exists() or out.is_dir() or not out.is_file() or out.stat().st_size
        assert not list(out.parent.glob(f".{out.name}.*")), "temporary file left behind"
    return lines[0]


@pytest.fixture(scope="module")
def traj(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 5-sample trajectory of the flight simulator."""
    path = tmp_path_factory.mktemp("traj") / "t.csv"
    robot = loopdyn.load("flight-simulator")
    path.write_text(trajectory_text(sample_trajectory("flight-simulator", robot.home,
                                                      duration=0.04)))
    return path


@pytest.fixture(scope="module")
def efforts(tmp_path_factory: pytest.TempPathFactory, traj: Path) -> Path:
    path = tmp_path_factory.mktemp("eff") / "e.csv"
    assert main(["inverse", "flight-simulator", str(traj), "-o", str(path), "--quiet"]) == 0
    return path


def _assembly(tmp_path: Path, name: str = "servo-rus") -> Path:
    write_assembly(loopdyn.load(name).description, tmp_path / "robot")
    return tmp_path / "robot" / "assembly.json"


# --- 1. tracebacks become one line ---------------------------------------------------------
def test_file_system_errors_are_one_line(tmp_path: Path, traj: Path) -> None:
    out = tmp_path / "e.csv"
    long = tmp_path / ("x" * 300 + ".csv")  # a name over 255 bytes
    _refused(["inverse", "flight-simulator", str(long), "-o", str(out)], "x" * 20, out=out)
    _refused(["inverse", "flight-simulator", str(traj), "-o", str(long)], "cannot write",
             out=out)
    folder = tmp_path / "robot"
    asm = _assembly(tmp_path)
    (folder / "legs" / "leg1.urdf").unlink()
    (folder / "legs" / "leg1.urdf").mkdir()  # a folder where a leg URDF should be
    _refused(["inverse", str(asm), str(traj), "-o", str(out)], "leg1.urdf", "folder", out=out)
    # export into a folder whose assembly.json is a folder
    target = tmp_path / "export"
    (target / "assembly.json").mkdir(parents=True)
    _refused(["export", "servo-rus", "-o", str(target)], "assembly.json", "folder")
    assert not (target / "legs").exists()  # nothing of the export is left


@pytest.mark.skipif(ROOT, reason="root may enter any folder")
def test_a_folder_one_may_not_enter(tmp_path: Path, traj: Path) -> None:
    closed = tmp_path / "closed"
    closed.mkdir()
    (closed / "t.csv").write_text(traj.read_text())
    closed.chmod(0)
    try:
        _refused(["inverse", "flight-simulator", str(closed / "t.csv"), "-o",
                  str(tmp_path / "e.csv")], "closed", "cannot read")
    finally:
        closed.chmod(0o755)


def test_a_full_disk_is_one_line_and_leaves_nothing(tmp_path: Path, traj: Path,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    import loopdyn.fileutil as fileutil

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(fileutil, "_write_to", full)
    out = tmp_path / "e.csv"
    _refused(["inverse", "flight-simulator", str(traj), "-o", str(out)], "No space left",
             out=out)
    assert not out.exists() and not list(tmp_path.iterdir())


def test_malformed_descriptions_are_one_line(tmp_path: Path, traj: Path) -> None:
    out = tmp_path / "e.csv"
    asm = _assembly(tmp_path)
    text = asm.read_text()
    nul = asm.with_name("nul.json")
    nul.write_text(text.replace('"legs/leg1.urdf"', '"legs/le\\u0000g1.urdf"'))
    _refused(["inverse", str(nul), str(traj), "-o", str(out)], "nul.json", "NUL")
    big = asm.with_name("big.json")
    big.write_text(text.replace('"mass": ', '"mass": ' + "9" * 5000 + ", \"x\": ", 1))
    _refused(["inverse", str(big), str(traj), "-o", str(out)], "big.json", "malformed JSON")
    deep = asm.with_name("deep.json")
    deep.write_text("[" * 100_000 + "]" * 100_000)
    _refused(["inverse", str(deep), str(traj), "-o", str(out)], "deep.json")
    toml = tmp_path / "deep.toml"
    toml.write_text("x = " + "[" * 100_000 + "]" * 100_000 + "\n")
    _refused(["inverse", str(toml), str(traj), "-o", str(out)], "deep.toml", "TOML")


def test_options_that_overflowed_or_divided_by_zero(tmp_path: Path, efforts: Path) -> None:
    out = tmp_path / "m.csv"
    sim = ["simulate", "flight-simulator", str(efforts), "-o", str(out)]
    _refused(sim + ["--rate", "1e15"], "--rate")
    _refused(sim + ["--rate", "inf"], "--rate", "finite")
    _refused(sim + ["--integrator", "rk4", "--dt", "0"], "--dt", "positive")
    assert not out.exists()


def test_massless_link_with_a_negative_inertia(tmp_path: Path, traj: Path) -> None:
    asm = _assembly(tmp_path)
    leg = asm.parent / "legs" / "leg2.urdf"
    text = leg.read_text()
    import re

    first = re.search(r'<mass value="[^"]*"/>\s*<inertia ixx="[^"]*"', text)
    assert first is not None
    leg.write_text(text[:first.start()] + re.sub(r'<mass value="[^"]*"/>', '<mass value="0"/>',
                   re.sub(r'ixx="[^"]*"', 'ixx="-1"', first.group(0))) + text[first.end():])
    _refused(["inverse", str(asm), str(traj), "-o", str(tmp_path / "e.csv")], "leg2.urdf",
             "inertia is not physical")


def test_a_defect_is_exit_1_with_one_line_and_debug_shows_it(
        tmp_path: Path, traj: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    import loopdyn.cli.info as info_command

    def broken(args) -> int:
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setattr(info_command, "run", broken)
    assert main(["info", "servo-rus"]) == 1
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "internal error" in err[0] and "--debug" in err[0]
    with pytest.raises(ZeroDivisionError):
        main(["info", "servo-rus", "--debug"])
    monkeypatch.setenv("LOOPDYN_DEBUG", "1")
    with pytest.raises(ZeroDivisionError):
        main(["info", "servo-rus"])


# --- 2. inputs are never destroyed ---------------------------------------------------------
def test_output_naming_a_file_the_robot_is_read_from(tmp_path: Path, traj: Path) -> None:
    asm = _assembly(tmp_path)
    leg = asm.parent / "legs" / "leg3.urdf"
    before, assembly_before = leg.read_text(), asm.read_text()
    _refused(["inverse", str(asm), str(traj), "-o", str(leg)], "leg3.urdf", "also an input")
    _refused(["inverse", str(asm.parent), str(traj), "-o", str(asm)], "assembly.json",
             "also an input")
    link = tmp_path / "link.csv"
    link.symlink_to(leg)
    _refused(["inverse", str(asm), str(traj), "-o", str(link)], "also an input")
    assert leg.read_text() == before and asm.read_text() == assembly_before
    _refused(["export", str(asm), "-o", str(asm.parent)], "also an input")
    assert leg.read_text() == before and asm.read_text() == assembly_before


def test_output_naming_a_device_or_a_link_to_one(tmp_path: Path, traj: Path) -> None:
    for target in ("/dev/null", "/dev/full"):
        if not Path(target).exists():
            continue
        _refused(["inverse", "flight-simulator", str(traj), "-o", target], target,
                 "not a regular file")
        assert Path(target).is_char_device()
        link = tmp_path / f"to-{Path(target).name}.csv"
        link.symlink_to(target)
        _refused(["inverse", "flight-simulator", str(traj), "-o", str(link)],
                 "not a regular file")
        assert link.is_symlink() and Path(target).is_char_device()
    dangling = tmp_path / "dangling.csv"
    dangling.symlink_to(tmp_path / "nowhere" / "x.csv")
    _refused(["inverse", "flight-simulator", str(traj), "-o", str(dangling)], "does not exist")


def test_a_link_to_a_file_is_written_through(tmp_path: Path, traj: Path) -> None:
    real = tmp_path / "real.csv"
    real.write_text("old\n")
    link = tmp_path / "link.csv"
    link.symlink_to(real)
    assert main(["inverse", "flight-simulator", str(traj), "-o", str(link), "--quiet"]) == 0
    assert link.is_symlink() and real.read_text().startswith("t,f1,")


# --- 3. nothing left behind ----------------------------------------------------------------
def test_plot_that_cannot_be_written_leaves_no_main_output(
        tmp_path: Path, traj: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """--plot and the efforts are written together: a plot that fails takes the efforts
    with it (exit 2, neither file)."""
    import loopdyn.viz.plots as plots

    def failing(fig, fh, **kwargs):
        raise OSError(errno.EACCES, "Permission denied")

    out, png = tmp_path / "e.csv", tmp_path / "e.png"
    monkeypatch.setattr(plots, "_savefig", failing, raising=False)
    monkeypatch.setattr("matplotlib.figure.Figure.savefig", failing)
    _refused(["inverse", "flight-simulator", str(traj), "-o", str(out), "--plot", str(png)],
             "Permission denied")
    assert not out.exists() and not png.exists() and sorted(tmp_path.iterdir()) == []


# --- 4. no hang ------------------------------------------------------------------------------
def test_fifos_and_devices_are_refused_not_read(tmp_path: Path, traj: Path) -> None:
    fifo = tmp_path / "fifo.csv"
    os.mkfifo(fifo)
    out = tmp_path / "e.csv"
    _refused(["inverse", "flight-simulator", str(fifo), "-o", str(out)], "fifo.csv",
             "not a regular file")
    _refused(["inverse", "flight-simulator", "/dev/zero", "-o", str(out)], "/dev/zero",
             "not a regular file")
    asm = _assembly(tmp_path)
    leg = asm.parent / "legs" / "leg4.urdf"
    leg.unlink()
    os.mkfifo(leg)
    _refused(["inverse", str(asm), str(traj), "-o", str(out)], "leg4.urdf",
             "not a regular file")
    _refused(["inverse", str(tmp_path / "fifo.toml"), str(traj), "-o", str(out)],
             "fifo.toml", "no such file")


def test_a_huge_start_twist_is_refused_and_a_fast_one_stops(tmp_path: Path,
                                                            efforts: Path) -> None:
    out = tmp_path / "m.csv"
    _refused(["simulate", "flight-simulator", str(efforts), "-o", str(out), "--start-twist",
              "1e30", "0", "0", "0", "0", "0"], "--start-twist")
    line = _refused(["simulate", "flight-simulator", str(efforts), "-o", str(out),
                     "--start-twist", "0", "0", "900", "0", "0", "0"], "e.csv", "t=")
    assert "limit" in line or "diverged" in line or "steps" in line


def test_the_step_budget_stops_a_stiff_run(monkeypatch: pytest.MonkeyPatch) -> None:
    """A run that needs more steps than its budget stops there, naming the time (the
    budget made small here so that the test is quick; the real one is the same code)."""
    import loopdyn.integrators as integrators
    import loopdyn.simulation as simulation

    assert simulation.step_budget(1.0) == max(integrators.MIN_STEPS,
                                              integrators.STEPS_PER_SECOND)
    monkeypatch.setattr(integrators, "MIN_STEPS", 40)  # (the bounds both simulators use)
    monkeypatch.setattr(integrators, "STEPS_PER_SECOND", 40)
    robot = loopdyn.load("servo-rus")
    hold = np.full(6, 0.0241830924068897)  # about the home efforts
    result = simulation.simulate(robot, lambda t: hold + 0.02 * np.sin(2e4 * t),
                                 t_span=(0.0, 1.0), t_out=np.linspace(0, 1, 11), rtol=1e-12,
                                 atol=1e-14)
    assert result.stopped is not None and "40 steps" in str(result.stopped)
    assert 0.0 < result.t_end < 1.0


# --- 5. options that make no sense ------------------------------------------------------------
@pytest.mark.parametrize("option, value, words", [
    ("--dt", "-1", "positive"), ("--dt", "inf", "finite"), ("--atol", "-1", "positive"),
    ("--rtol", "-1", "between 0 and 1"), ("--rtol", "2", "between 0 and 1"),
    ("--max-condition", "nan", "finite"), ("--max-condition", "-1", "at least 1"),
    ("--max-condition", "0", "at least 1"), ("--rate", "0", "positive"),
    ("--rate", "abc", "not a number")])
def test_nonsense_options_are_refused_by_name(tmp_path: Path, efforts: Path, option: str,
                                              value: str, words: str) -> None:
    _refused(["simulate", "flight-simulator", str(efforts), "-o", str(tmp_path / "m.csv"),
              option, value], option, words)


def test_a_nan_wrench_blames_the_wrench(tmp_path: Path, traj: Path) -> None:
    _refused(["inverse", "flight-simulator", str(traj), "-o", str(tmp_path / "e.csv"),
              "--wrench", "nan", "0", "0", "0", "0", "0"], "--wrench", "finite")


def test_negative_numbers_in_exponent_form_are_values(tmp_path: Path, traj: Path) -> None:
    code, _ = _cli(["inverse", "flight-simulator", str(traj), "-o", str(tmp_path / "e.csv"),
                    "--wrench", "0", "0", "-1e3", "0", "0", "0", "--quiet"])
    assert code == 0


# --- 6. no silent wrong answer -----------------------------------------------------------------
def test_nan_and_inverted_joint_limits_are_refused_at_load(tmp_path: Path, traj: Path
                                                           ) -> None:
    asm = _assembly(tmp_path, "flight-simulator")
    leg = asm.parent / "legs" / "leg1.urdf"
    text = leg.read_text()
    leg.write_text(text.replace('lower="1.55"', 'lower="nan"'))
    _refused(["inverse", str(asm), str(traj), "-o", str(tmp_path / "e.csv")], "leg1.urdf",
             "lower nan", "finite")
    import re

    leg.write_text(re.sub(r'lower="1.55" upper="[^"]*"', 'lower="2.35" upper="1.55"', text))
    _refused(["inverse", str(asm), str(traj), "-o", str(tmp_path / "e.csv")], "leg1.urdf",
             "lower 2.35 > upper 1.55")
    leg.write_text(text.replace('effort="30000', 'effort="-30000'))
    _refused(["inverse", str(asm), str(traj), "-o", str(tmp_path / "e.csv")], "leg1.urdf",
             "effort", "negative")


def _wide_flight_simulator(tmp_path: Path) -> Path:
    toml = tmp_path / "wide.toml"
    from loopdyn.description.shipped import shipped_text

    toml.write_text(shipped_text("flight-simulator")
                    .replace("universal_range = [-0.7, 0.7]", "universal_range = [-3.0, 3.0]")
                    .replace("spherical_range = [-0.8, 0.8]", "spherical_range = [-3.0, 3.0]")
                    .replace("stroke = [1.55, 2.35]", "stroke = [0.5, 4.0]"))
    return toml


@pytest.mark.parametrize("method", ["recursive", "textbook"])
def test_a_singularity_crossed_between_samples_is_found(tmp_path: Path, method: str) -> None:
    """A yaw sweep sampled at 1.45 and 1.7 rad: both samples are well conditioned, the
    torsional singularity (yaw near pi/2 for this 6-6 platform) lies between them. It is
    refused, and the time named is where det T changes sign: checked against the
    condition number there, which a tiny step on either side keeps huge."""
    from loopdyn.kinematics.jacobians import condition_at, jacobians

    robot = loopdyn.load(_wide_flight_simulator(tmp_path))
    yaws = [0.0, 0.3, 0.6, 0.9, 1.15, 1.35, 1.45, 1.7]
    t = np.arange(len(yaws)) * 0.5
    traj = loopdyn.Trajectory(t, np.tile(robot.home.p, (len(t), 1)),
                              np.column_stack([np.zeros(len(t)), np.zeros(len(t)), yaws]),
                              omega=np.zeros((len(t), 3)), v=np.zeros((len(t), 3)),
                              domega=np.zeros((len(t), 3)), a=np.zeros((len(t), 3)))
    for i in range(len(t)):  # every sample on its own is fine
        pose = loopdyn.Pose.from_xyz_rpy(traj.xyz[i], traj.rpy[i])
        theta = loopdyn.solve_legs(robot, pose, check=False)
        assert condition_at(robot, jacobians(robot, theta), pose) < 100
    with pytest.raises(loopdyn.SingularConfigurationError) as info:
        loopdyn.inverse_trajectory(robot, traj, method=method)
    err = info.value
    assert "between sample 7 and sample 8" in str(err) and 3.0 < err.t < 3.5
    yaw = 1.45 + (err.t - 3.0) / 0.5 * 0.25  # the straight path between the two samples
    pose = loopdyn.Pose.from_xyz_rpy(robot.home.p, [0, 0, yaw])
    theta = loopdyn.solve_legs(robot, pose, check=False)
    assert condition_at(robot, jacobians(robot, theta), pose) > 1e6


def test_a_folded_heading_gives_the_unwrapped_torques(tmp_path: Path) -> None:
    """A rolling path whose heading is folded into (-pi, pi] reads as the continuous one:
    the same torques."""
    from loopdyn.rolling.paths import read_path

    t = np.linspace(0, 4, 201)
    sigma = 2.5 * t  # turns past pi at t = 1.26 s
    rows = ["t,x,y,sigma"]
    folded = ["t,x,y,sigma"]
    for s, g in zip(t, sigma):
        s, g = float(s), float(g)
        rows.append(f"{s!r},{0.1 * s!r},0,{g!r}")
        folded.append(f"{s!r},{0.1 * s!r},0,{float(np.angle(np.exp(1j * g)))!r}")
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    a.write_text("\n".join(rows) + "\n")
    b.write_text("\n".join(folded) + "\n")
    np.testing.assert_allclose(read_path(b).sigma, read_path(a).sigma, atol=1e-12)
    ta, tb = tmp_path / "ta.csv", tmp_path / "tb.csv"
    assert main(["rolling", "inverse", "omni", str(a), "-o", str(ta), "--quiet"]) == 0
    assert main(["rolling", "inverse", "omni", str(b), "-o", str(tb), "--quiet"]) == 0
    np.testing.assert_allclose(np.loadtxt(tb, delimiter=",", skiprows=1),
                               np.loadtxt(ta, delimiter=",", skiprows=1), rtol=1e-9,
                               atol=1e-9)
    # a heading that jumps more than pi/2 between samples even unwrapped: refused
    folded[5] = folded[5].rsplit(",", 1)[0] + ",2.9"
    b.write_text("\n".join(folded) + "\n")
    _refused(["rolling", "inverse", "omni", str(b), "-o", str(tb)], "b.csv", "line 6",
             "sigma", "pi/2")


def test_results_the_readers_would_refuse_are_not_written(tmp_path: Path) -> None:
    out = tmp_path / "e.csv"
    t = np.array([0.0, 0.1])
    f = np.full((2, 6), 7e29)
    with pytest.raises(loopdyn.TrajectoryError, match="implausibly large"):
        write_efforts(out, t, f)
    assert not out.exists() and not list(tmp_path.iterdir())


# --- 7. the CSV number grammar, stdin and stdout ---------------------------------------------
@pytest.mark.parametrize("cell", ["1_7", "١٢", "nan", "inf", "-Infinity", "0x1p3", "1e",
                                  "１"])
def test_one_strict_number_grammar(tmp_path: Path, cell: str) -> None:
    path = tmp_path / "t.csv"
    path.write_text(f"t,x,y,z,roll,pitch,yaw\n0,0,0,1.7,0,0,0\n0.1,0,0,{cell},0,0,0\n",
                    encoding="utf-8")
    _refused(["inverse", "flight-simulator", str(path), "-o", str(tmp_path / "e.csv")],
             "t.csv", "line 3", "column z")


def test_dash_is_stdin_read_once_and_stdout(tmp_path: Path, traj: Path) -> None:
    proc = subprocess.run([sys.executable, "-m", "loopdyn", "inverse", "flight-simulator",
                           "-", "-o", "-", "--quiet"], input=traj.read_bytes(),
                          capture_output=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    ref = tmp_path / "ref.csv"
    assert main(["inverse", "flight-simulator", str(traj), "-o", str(ref), "--quiet"]) == 0
    assert proc.stdout == ref.read_bytes()
    if Path("/dev/stdin").exists():  # a pipe or a terminal given as a path: refused
        proc = subprocess.run([sys.executable, "-m", "loopdyn", "inverse",
                               "flight-simulator", "/dev/stdin", "-o", str(tmp_path / "x.csv")],
                              input=traj.read_bytes(), capture_output=True, timeout=600)
        assert proc.returncode == 2
        assert b"not a regular file" in proc.stderr and b"'-'" in proc.stderr


# --- fuzzers: option values and non-regular files ----------------------------------------------
VALUES = st.one_of(st.sampled_from(["nan", "inf", "-inf", "0", "-0", "-1", "1e308", "1e-320",
                                    "abc", "", "1_0", "0x10", "1e15", "-1e15", "3"]),
                   st.floats(allow_nan=True, allow_infinity=True).map(repr))
SIMULATE_OPTIONS = ["--rtol", "--atol", "--dt", "--rate", "--max-condition"]
FUZZ = settings(suppress_health_check=[HealthCheck.too_slow,
                                       HealthCheck.function_scoped_fixture], deadline=None,
                max_examples=settings.default.max_examples)


@FUZZ
@given(option=st.sampled_from(SIMULATE_OPTIONS), value=VALUES,
       integrator=st.sampled_from(["dop853", "rk4"]))
def test_fuzz_simulate_options(tmp_path: Path, efforts: Path, option: str, value: str,
                               integrator: str) -> None:
    out = tmp_path / "m.csv"
    out.unlink(missing_ok=True)
    code, lines = _cli(["simulate", "flight-simulator", str(efforts), "-o", str(out),
                        "--integrator", integrator, option, value, "--quiet"])
    assert code in (0, 2), lines
    if code == 2:
        errors = [line for line in lines if "warning" not in line]
        assert len(errors) == 1 and (option in errors[0] or "e.csv" in errors[0]), lines
        assert not out.exists()


@FUZZ
@given(option=st.sampled_from(["--wrench", "--max-condition"]), value=VALUES)
def test_fuzz_inverse_options(tmp_path: Path, traj: Path, option: str, value: str) -> None:
    out = tmp_path / "e.csv"
    out.unlink(missing_ok=True)
    values = [value] + (["0"] * 5 if option == "--wrench" else [])
    code, lines = _cli(["inverse", "flight-simulator", str(traj), "-o", str(out), option,
                        *values, "--quiet"])
    assert code in (0, 2), lines
    if code == 2:
        errors = [line for line in lines if "warning" not in line]
        assert len(errors) == 1 and (option in errors[0] or "t.csv" in errors[0]), lines
        assert not out.exists()


def _special_files(tmp_path: Path) -> dict[str, Path]:
    fifo = tmp_path / "fifo"
    if not fifo.exists():
        os.mkfifo(fifo)
    folder = tmp_path / "folder"
    folder.mkdir(exist_ok=True)
    link = tmp_path / "link-to-null"
    if not link.is_symlink():
        link.symlink_to("/dev/null")
    return {"fifo": fifo, "folder": folder, "null": Path("/dev/null"),
            "zero": Path("/dev/zero"), "link": link, "missing": tmp_path / "missing",
            "long": tmp_path / ("y" * 300)}


@FUZZ
@given(kind=st.sampled_from(["fifo", "folder", "null", "zero", "link", "missing", "long"]),
       slot=st.sampled_from(["robot", "input", "output"]),
       command=st.sampled_from(["inverse", "simulate"]))
def test_fuzz_non_regular_files(tmp_path: Path, traj: Path, efforts: Path, kind: str,
                                slot: str, command: str) -> None:
    special = _special_files(tmp_path)[kind]
    robot = "flight-simulator"
    source = traj if command == "inverse" else efforts
    out = tmp_path / "out.csv"
    out.unlink(missing_ok=True)
    if slot == "robot":
        robot = str(special) + ".toml" if kind in ("missing", "long") else str(special)
    elif slot == "input":
        source = special
    else:
        out = special
    code, lines = _cli([command, robot, str(source), "-o", str(out), "--quiet"])
    assert code == 2, lines
    assert len(lines) == 1 and str(special)[:40] in lines[0], lines
    assert Path("/dev/null").is_char_device() and Path("/dev/zero").is_char_device()
    assert not (tmp_path / "out.csv").exists()
