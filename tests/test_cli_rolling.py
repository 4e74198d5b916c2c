"""``loopdyn rolling inverse|simulate``: the contract's columns, round trips through the
files, plots, and every bad input refused with one line, exit 2 and no output file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from helpers import assert_refused

from loopdyn.cli import main
from loopdyn.rolling import PlatformPath, inverse_path, kinematic_path, load, read_path, write_path
from loopdyn.rolling.description import shipped_rolling_text


def _omni_path(tmp_path: Path, n: int = 201, duration: float = 2.0) -> Path:
    """A path from rest (no derivative group): C along a curve while the platform turns."""
    t = np.linspace(0.0, duration, n)
    s = 0.5 * (1 - np.cos(np.pi * t / duration))
    path = tmp_path / "omni-path.csv"
    write_path(path, PlatformPath(t, 0.6 * s, 0.3 * s ** 2, 0.8 * s))
    return path


def _dd_path(tmp_path: Path, n: int = 201, duration: float = 2.0) -> Path:
    """A feasible path of the differential drive rolled out from wheel rates, with its
    derivative group."""
    t = np.linspace(0.0, duration, n)
    w = np.pi / duration

    def rates(time: float) -> np.ndarray:
        return np.array([5.0, 3.0]) * 0.5 * (1 - np.cos(w * time))

    def accelerations(time: float) -> np.ndarray:
        return np.array([5.0, 3.0]) * 0.5 * w * np.sin(w * time)

    path = tmp_path / "dd-path.csv"
    write_path(path, kinematic_path(load("diff-drive"), t, rates, accelerations=accelerations)
               .path)
    return path


def _table(path: Path) -> tuple[list[str], np.ndarray]:
    header = path.read_text().splitlines()[0].split(",")
    return header, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


_bad = assert_refused


# --plot once per command (one figure function draws both, for either robot; a PNG
# costs about half a second): on inverse for omni, on simulate for diff-drive
@pytest.mark.parametrize("robot, make, wheels, plotted", [
    ("omni", _omni_path, 3, "inverse"), ("diff-drive", _dd_path, 2, "simulate")])
def test_inverse_then_simulate_through_files(tmp_path: Path, robot: str, make, wheels: int,
                                             plotted: str) -> None:
    path = make(tmp_path)
    torques, back, plot = tmp_path / "tau.csv", tmp_path / "back.csv", tmp_path / "fig.png"
    sim_plot = tmp_path / "sim.png"
    assert main(["rolling", "inverse", robot, str(path), "-o", str(torques)]
                + (["--plot", str(plot)] if plotted == "inverse" else [])) == 0
    header, data = _table(torques)
    taus = [f"tau{i}" for i in range(1, wheels + 1)]
    assert header[:1 + wheels] == ["t"] + taus
    assert header[1 + wheels:1 + 2 * wheels] == [f"thd{i}" for i in range(1, wheels + 1)]
    assert ("psi" in header) == (robot == "diff-drive")
    api = inverse_path(load(robot), read_path(path))
    np.testing.assert_allclose(data[:, 1:1 + wheels], api.tau, rtol=1e-14, atol=1e-15)
    assert plot.exists() == (plotted == "inverse")
    if plotted == "inverse":
        assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    src = read_path(path)
    start = [str(v) for v in (src.x[0], src.y[0], src.sigma[0])]
    assert main(["rolling", "simulate", robot, str(torques), "-o", str(back), "--start",
                 *start] + (["--plot", str(sim_plot)] if plotted == "simulate" else [])) == 0
    header, data = _table(back)
    assert header[:10] == ["t", "x", "y", "sigma", "omega", "vx", "vy", "domega", "ax", "ay"]
    assert header[10:10 + wheels] == [f"thd{i}" for i in range(1, wheels + 1)]
    # the spline fit of a 100 Hz path and the cubic torque interpolation limit this
    assert np.abs(data[:, 1] - src.x).max() < 1e-5
    assert np.abs(data[:, 2] - src.y).max() < 1e-5
    assert np.abs(data[:, 3] - src.sigma).max() < 1e-5
    assert sim_plot.exists() == (plotted == "simulate")
    if plotted == "simulate":
        assert sim_plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_simulate_options(tmp_path: Path) -> None:
    torques = tmp_path / "tau.csv"
    torques.write_text("t,tau1,tau2,tau3\n0,0.01,0,-0.01\n0.5,0.01,0,-0.01\n1,0.01,0,-0.01\n")
    out = tmp_path / "p.csv"
    assert main(["rolling", "simulate", "omni", str(torques), "-o", str(out), "--rate", "20",
                 "--start-rates", "1", "1", "1", "--interpolation", "linear"]) == 0
    header, data = _table(out)
    assert len(data) == 21 and data[-1, 0] == pytest.approx(1.0)
    np.testing.assert_allclose(data[0, header.index("thd1"):header.index("thd3") + 1], 1.0)
    # equal rates spin the robot about C: ω = −λ Σθ̇ (Eq. 12.61), ċ = 0 (12.62)
    robot = load("omni")
    assert data[0, header.index("omega")] == pytest.approx(-3 * robot.a / (3 * robot.r))
    assert abs(data[0, header.index("vx")]) < 1e-15


def test_toml_robot(tmp_path: Path) -> None:
    text = shipped_rolling_text("omni").replace("m_p = 10.0", "m_p = 20.0")
    robot_file = tmp_path / "heavy.toml"
    robot_file.write_text(text)
    path, out = _omni_path(tmp_path), tmp_path / "tau.csv"
    assert main(["rolling", "inverse", str(robot_file), str(path), "-o", str(out)]) == 0
    heavy = _table(out)[1][:, 1:4]
    assert main(["rolling", "inverse", "omni", str(path), "-o", str(out)]) == 0
    light = _table(out)[1][:, 1:4]
    assert np.abs(heavy).max() > 1.2 * np.abs(light).max()


def test_sideways_path_refused_naming_the_sample(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    """At rest, then moving along x with the heading along y: sample 4 is the first
    sideways one (the group is given, so no fit blurs the start)."""
    path, out = tmp_path / "side.csv", tmp_path / "tau.csv"
    rows = ["t,x,y,sigma,omega,vx,vy,domega,ax,ay"]
    for k in range(8):
        t, v = 0.1 * k, max(0.0, 0.1 * k - 0.25)
        rows.append(f"{t:.1f},{v * v / 2:.6f},0,1.5707963267948966,0,{v:.6f},0,0,{v > 0:d},0")
    path.write_text("\n".join(rows) + "\n")
    _bad(capsys, ["rolling", "inverse", "diff-drive", str(path), "-o", str(out)], out,
         str(path), "sample 4 (t=0.3 s)", "sideways velocity")
    assert main(["rolling", "inverse", "omni", str(path), "-o", str(out)]) == 0  # omni can


def test_bad_robot_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path, out = _omni_path(tmp_path), tmp_path / "tau.csv"
    bad = tmp_path / "bad.toml"
    cases = [
        (shipped_rolling_text("omni").replace("m_w =", "m_ww ="), "key m_ww", "did you mean 'm_w'"),
        (shipped_rolling_text("omni").replace("kind = \"omni\"", "kind = \"tank\""), "key kind",
         "is not one of"),
        (shipped_rolling_text("diff-drive").replace("c4 = 0.002", "c4 = -1"), "key c4",
         "must not be negative"),
        ("kind = 'omni'\na = [1", None, "malformed TOML"),
    ]
    for text, where, reason in cases:
        bad.write_text(text)
        line = _bad(capsys, ["rolling", "inverse", str(bad), str(path), "-o", str(out)], out,
                    str(bad), reason)
        assert where is None or where in line
    _bad(capsys, ["rolling", "inverse", "tricycle", str(path), "-o", str(out)], out,
         "tricycle", "not a shipped rolling robot")


def test_bad_path_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "tau.csv"
    bad = tmp_path / "path.csv"
    cases = [
        ("t,x,y\n0,0,0\n", "missing required column(s) sigma"),
        ("t,x,y,sigma\n0,0,0,0\n0.1,0,0,0\n0.1,0,0,0\n0.3,0,0,0\n", "line 4"),
        ("t,x,y,sigma,omega,vx\n0,0,0,0,0,0\n", "derivative-group"),
        ("t,x,y,sigma\n0,0,0,0\n0.1,abc,0,0\n", "line 3, column x"),
        ("t,x,y,sigma\n0,0,0,0\n0.1,0,0,0\n", "needs at least 4"),
    ]
    for text, needle in cases:
        bad.write_text(text)
        _bad(capsys, ["rolling", "inverse", "omni", str(bad), "-o", str(out)], out, str(bad),
             needle)


def test_bad_simulate_inputs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "p.csv"
    torques = tmp_path / "tau.csv"
    torques.write_text("t,tau1,tau2,tau3\n0,0,0,0\n1,0,0,0\n")
    _bad(capsys, ["rolling", "simulate", "diff-drive", str(torques), "-o", str(out)], out,
         "tau3", "2 driven wheels")
    _bad(capsys, ["rolling", "simulate", "omni", str(torques), "-o", str(out), "--start-rates",
                  "1", "2"], out, "--start-rates", "give 3 rates")
    _bad(capsys, ["rolling", "simulate", "omni", str(torques), "-o", str(torques)], torques
         .with_name("never.csv"), "also an input")
    _bad(capsys, ["rolling", "simulate", "omni", str(torques), "-o",
                  str(tmp_path / "nope" / "p.csv")], tmp_path / "nope.csv", "does not exist")
    _bad(capsys, ["rolling", "simulate", "omni", str(torques), "-o", str(out), "--plot",
                  str(tmp_path / "fig.jpg")], out, "must end in .png")
    torques.write_text("t,tau1,tau2\n0,0,0\n1,0,0\n")
    _bad(capsys, ["rolling", "simulate", "omni", str(torques), "-o", str(out)], out,
         "missing required column(s) tau3")
    _bad(capsys, ["rolling", "simulate", "diff-drive", str(torques), "-o", str(out),
                  "--caster-angle", "nan"], out, "--caster-angle", "must be finite")
    torques.write_text("t,tau1,tau2\n0,1e7,0\n1,1e7,0\n")
    _bad(capsys, ["rolling", "simulate", "diff-drive", str(torques), "-o", str(out)], out,
         "sample 1 (t=0 s)", "implausibly large torque")
    torques.write_text("t,tau1,tau2\n0,1e5,0\n1,1e5,0\n")  # a run-away: stopped, time named
    _bad(capsys, ["rolling", "simulate", "diff-drive", str(torques), "-o", str(out)], out,
         str(torques), "rad/s: the torques are far too large")
