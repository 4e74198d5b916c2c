"""Ctrl-C during a long run: exit status 130, one line, no output file left behind."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import loopdyn
from loopdyn.io.csvfiles import write_trajectory
from loopdyn.samples import sample_trajectory


def _default_sigint() -> None:
    """A test run started in the background inherits SIGINT ignored; a user's terminal
    delivers it: restore the default so that Python installs its Ctrl-C handler."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.slow
@pytest.mark.parametrize("samples", [15_000, 150_000])  # one process; two processes
def test_sigint_leaves_no_output_and_exits_130(tmp_path: Path, samples: int) -> None:
    robot = loopdyn.load("flight-simulator")
    traj = tmp_path / "long.csv"
    write_trajectory(traj, sample_trajectory("flight-simulator", robot.home,
                                             duration=(samples - 1) / 1000, rate=1000.0))
    out = tmp_path / "efforts.csv"
    proc = subprocess.Popen([sys.executable, "-m", "loopdyn", "inverse", "flight-simulator",
                             str(traj), "-o", str(out), "--method", "textbook", "--quiet"]
                            if samples < 20_000 else
                            [sys.executable, "-m", "loopdyn", "inverse", "flight-simulator",
                             str(traj), "-o", str(out), "--quiet"],
                            stderr=subprocess.PIPE, text=True, preexec_fn=_default_sigint)
    time.sleep(2.0)  # start-up, reading, then well inside the computation
    assert proc.poll() is None, "the run ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130
    assert err.strip().splitlines() == ["loopdyn: interrupted"]
    assert not out.exists()
    assert not list(tmp_path.glob(".efforts.csv.*"))
