"""Stop signals at any moment of a run: exit status 128 + the signal (130 SIGINT, 143
SIGTERM, 129 SIGHUP), one line on stderr, no output or temporary file left behind, no
child process outliving the command.

No test here depends on wall-clock timing. A signal is sent once the program shows it
is ready for it (the kernel's record of the signals it catches, /proc/PID/status), or
once its temporary output file appears (it is writing), then after spread-out pauses;
whichever stage the run has reached by then, the outcome must be one of the two that
are right: stopped cleanly, or (when the run ended first) finished with its whole
output.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from loopdyn.cli import main

pytestmark = pytest.mark.skipif(not Path("/proc/self/status").exists(),
                                reason="needs /proc to see when the program is ready")

SAMPLES = 42_000  # long enough that a run outlasts the pauses; over 40,000 rows the
# efforts are formatted by two processes, so the forked child is exercised too
STOP = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def _default_sigint() -> None:
    """A test run started in the background inherits SIGINT ignored; a user's terminal
    delivers it: restore the default so that the program installs its handler."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _catches_stop_signals(pid: int) -> bool:
    """Whether the process has handlers for SIGINT, SIGTERM and SIGHUP (SigCgt), but
    for those it was started ignoring (SigIgn: a run under nohup keeps SIGHUP ignored,
    as it should)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False

    def mask(name: str) -> int:
        return int(next(l for l in status.splitlines() if l.startswith(name)).split()[1], 16)

    caught, ignored = mask("SigCgt:"), mask("SigIgn:")
    return all(caught >> (s - 1) & 1 or ignored >> (s - 1) & 1 for s in STOP)


def _wait_for(condition, proc: subprocess.Popen, what: str) -> bool:
    """Poll ``condition`` until it holds (True) or the run has ended (False). The
    deadline only turns a hang into a failure; the outcome never depends on it."""
    deadline = time.monotonic() + 300
    while not condition():
        if proc.poll() is not None:
            return False
        assert time.monotonic() < deadline, f"never {what}"
        time.sleep(0.001)
    return True


@pytest.fixture(scope="module")
def long_trajectory(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from loopdyn.io.csvfiles import write_trajectory
    from loopdyn.loading import load
    from loopdyn.samples import sample_trajectory

    path = tmp_path_factory.mktemp("long") / "long.csv"
    robot = load("flight-simulator")
    write_trajectory(path, sample_trajectory("flight-simulator", robot.home,
                                             duration=(SAMPLES - 1) / 1000, rate=1000.0))
    return path


def _processes_naming(text: str, parent: int | None = None) -> list[int]:
    """Live processes whose command line contains ``text`` (the forked writer keeps
    its parent's command line); ``parent``: only that process's children (other tests
    running alongside have servers of their own)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                cmdline = (entry / "cmdline").read_bytes().decode(errors="replace")
            except OSError:
                continue
            status = (entry / "status").read_text() if (entry / "status").exists() else ""
            if text in cmdline and "State:\tZ" not in status and (
                    parent is None or f"\nPPid:\t{parent}\n" in status):
                found.append(int(entry.name))
    return found


# (signal, stage it is sent at, pause after that stage [s]): "ready" is as soon as the
# handlers are in place (the command's imports are still under way); "writing" is once
# the temporary output file exists
TRIES = [
    (signal.SIGINT, "ready", 0.0),
    (signal.SIGINT, "ready", 0.05),
    (signal.SIGTERM, "ready", 0.2),
    (signal.SIGINT, "ready", 0.4),
    (signal.SIGHUP, "ready", 0.7),
    (signal.SIGINT, "ready", 1.0),
    (signal.SIGTERM, "ready", 1.5),
    (signal.SIGINT, "writing", 0.0),
    (signal.SIGTERM, "writing", 0.0),
    (signal.SIGHUP, "writing", 0.02),
]


@pytest.mark.slow
@pytest.mark.parametrize("signum, stage, pause", TRIES,
                         ids=[f"{signal.Signals(s).name}-{g}-{p:g}s" for s, g, p in TRIES])
def test_stop_signal_at_any_moment(tmp_path: Path, long_trajectory: Path, signum: int,
                                   stage: str, pause: float) -> None:
    out = tmp_path / "efforts.csv"
    proc = subprocess.Popen([sys.executable, "-m", "loopdyn", "inverse", "flight-simulator",
                             str(long_trajectory), "-o", str(out)],
                            stderr=subprocess.PIPE, text=True, preexec_fn=_default_sigint)
    try:
        running = _wait_for(lambda: _catches_stop_signals(proc.pid), proc, "ready")
        if running and stage == "writing":
            running = _wait_for(lambda: any(tmp_path.glob(".efforts.csv.*")), proc,
                                "writing")
        if running:
            time.sleep(pause)
            proc.send_signal(signum)
        _, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    # (the note that the kernels are being compiled, where numba's cache is not warm: a
    # clone that was not installed, a numba upgrade, is not the stop's line)
    lines = [x for x in err.strip().splitlines() if not x.startswith("loopdyn: compiling")]
    name = signal.Signals(signum).name
    if proc.returncode == 0:  # it finished first: then all of it is there
        assert out.exists() and len(out.read_text().splitlines()) == SAMPLES + 1
        assert lines and lines[-1].startswith(f"loopdyn: wrote {out}")
    elif out.exists():  # stopped in its last instructions, the output complete
        assert proc.returncode == 128 + signum, err
        assert lines[-1] == f"loopdyn: interrupted by {name} after writing {out} (complete)"
        assert len(out.read_text().splitlines()) == SAMPLES + 1
    else:
        assert proc.returncode == 128 + signum, err
        assert lines == [f"loopdyn: interrupted by {name}; no output written"], err
    assert not [p.name for p in tmp_path.iterdir() if p.name != "efforts.csv"]
    assert not _processes_naming(str(out))


def test_interrupted_run_keeps_an_existing_output(tmp_path: Path, long_trajectory: Path
                                                  ) -> None:
    """An output file from an earlier run stays as it was when a run is stopped."""
    out = tmp_path / "efforts.csv"
    out.write_text("earlier results\n")
    proc = subprocess.Popen([sys.executable, "-m", "loopdyn", "inverse", "flight-simulator",
                             str(long_trajectory), "-o", str(out), "--quiet"],
                            stderr=subprocess.PIPE, text=True, preexec_fn=_default_sigint)
    assert _wait_for(lambda: _catches_stop_signals(proc.pid), proc, "ready")
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 143, err
    assert out.read_text() == "earlier results\n"


def test_main_in_process_restores_the_signal_handlers(tmp_path: Path) -> None:
    """``main`` called from a program (not the console script) leaves that program's
    handlers as they were."""
    before = [signal.getsignal(s) for s in STOP]
    assert main(["info", "servo-rus"]) == 0
    assert [signal.getsignal(s) for s in STOP] == before


def test_a_signal_inside_main_becomes_its_exit_status(capsys: pytest.CaptureFixture[str],
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    """SIGTERM delivered while a command runs: 143 and the one line, in process too."""
    import loopdyn.cli.info as info_command

    def stopped(args) -> int:
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)  # the handler raises before this ends
        raise AssertionError("the signal was not turned into an exception")

    monkeypatch.setattr(info_command, "run", stopped)
    assert main(["info", "servo-rus"]) == 143
    assert capsys.readouterr().err == "loopdyn: interrupted by SIGTERM; no output written\n"


def test_ctrl_c_stops_a_served_preview_and_its_server(tmp_path: Path) -> None:
    """``preview`` serving until Ctrl-C: exit 130, one line, and meshcat's server process
    gone. Sent once the program has printed its URL (it is serving)."""
    proc = subprocess.Popen([sys.executable, "-m", "loopdyn", "preview", "servo-rus",
                             "--port", "auto"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=_default_sigint)
    try:
        line = proc.stdout.readline()  # the URL: the server is up
        assert "meshcat viewer of servo-rus: http://127.0.0.1:" in line, line
        servers = _processes_naming("ZMQWebSocketBridge", proc.pid)
        assert servers
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130
    assert err.strip().splitlines() == ["loopdyn: interrupted by SIGINT; no output written"]
    assert not set(_processes_naming("ZMQWebSocketBridge")) & set(servers)


@pytest.fixture
def stops_raise():
    """The command line's handler of the stop signals, in this process for one test
    (the handler ignores the signals once it has fired: all are put back after)."""
    from loopdyn.errors import raise_interrupted

    before = [signal.getsignal(s) for s in STOP]
    for s in STOP:
        signal.signal(s, raise_interrupted)
    yield
    for s, handler in zip(STOP, before):
        signal.signal(s, handler)


def _stopped_right_after(function):
    """``function``, which then has this process sent SIGTERM: the signal arrives at
    the earliest moment after the call, before its result is used."""
    def stopped(*args, **kwargs):
        result = function(*args, **kwargs)
        os.kill(os.getpid(), signal.SIGTERM)
        return result
    return stopped


@pytest.mark.parametrize("rows", [10, 300], ids=["one-process", "two-process"])
def test_a_stop_just_after_a_temporary_file_is_made_leaves_nothing(
        tmp_path: Path, stops_raise, monkeypatch: pytest.MonkeyPatch, rows: int) -> None:
    """The temporary output (and, for a long table, the forked writer's part) is made
    and the stop comes before its name is returned: it must still be removed. The split
    is lowered to 200 rows so that the two-process writer is used."""
    import tempfile

    from loopdyn.errors import Interrupted
    from loopdyn.io import csvfiles, tables

    monkeypatch.setattr(tables, "TWO_PROCESS_ROWS", 200)
    monkeypatch.setattr(tables.os, "cpu_count", lambda: 2)
    t = np.arange(rows) * 1e-3
    f = np.ones((rows, 6))
    made = []
    mkstemp = tempfile.mkstemp

    last = {10: 1, 300: 2}[rows]  # the .tmp, then (two processes) the .part

    def mkstemp_then_stop(*args, **kwargs):
        fd, name = mkstemp(*args, **kwargs)
        made.append(name)
        if len(made) == last:
            os.kill(os.getpid(), signal.SIGTERM)
        return fd, name

    monkeypatch.setattr(tempfile, "mkstemp", mkstemp_then_stop)
    with pytest.raises(Interrupted):
        csvfiles.write_efforts(tmp_path / "e.csv", t, f)
    assert len(made) == last and made[-1].endswith(".part" if rows == 300 else ".tmp")
    assert list(tmp_path.iterdir()) == []


def test_a_stop_just_after_the_rename_counts_the_file_written(
        tmp_path: Path, stops_raise, monkeypatch: pytest.MonkeyPatch) -> None:
    """The output renamed into place, then the stop: it is counted among the outputs
    written (the CLI then says it is complete), not reported as never written."""
    from loopdyn import fileutil
    from loopdyn.errors import Interrupted

    monkeypatch.setattr(fileutil.os, "replace", _stopped_right_after(os.replace))
    out = tmp_path / "out.txt"
    with fileutil.command_run() as run, pytest.raises(Interrupted):
        fileutil.write_atomic(out, "whole\n")
    assert out.read_text() == "whole\n"
    assert run.written == [out]
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]


def test_a_stopped_run_ends_though_a_thread_of_it_would_not(tmp_path: Path,
                                                             long_trajectory: Path) -> None:
    """A stop ends the process even when one of its threads would never end (a worker
    left waiting on a lock the stopped main thread held): once its line is printed the
    process ends at once, not through the interpreter's shutdown, which would wait for
    that thread for ever."""
    out = tmp_path / "efforts.csv"
    script = tmp_path / "run.py"
    script.write_text(
        "import sys, threading\n"
        "threading.Thread(target=threading.Event().wait).start()  # never ends\n"
        f"sys.argv = ['loopdyn', 'inverse', 'flight-simulator', {str(long_trajectory)!r},"
        f" '-o', {str(out)!r}]\n"
        "from loopdyn._entry import entry_point\n"
        "entry_point()\n")
    proc = subprocess.Popen([sys.executable, str(script)], stderr=subprocess.PIPE, text=True,
                            preexec_fn=_default_sigint)
    try:
        assert _wait_for(lambda: _catches_stop_signals(proc.pid), proc, "ready")
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1] == "loopdyn: interrupted by SIGINT; no output written"
    assert not out.exists()
