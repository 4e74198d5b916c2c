"""``loopdyn.cli.main`` called more than once in one process (a notebook, a script, a
test session): each call is a run of its own. What one call wrote, read from stdin or
warned about is not carried into the next; the caller's signal handlers and warning
settings are put back after each."""

from __future__ import annotations

import io
import os
import signal
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from loopdyn import fileutil
from loopdyn.cli import main

ROOT = Path(__file__).resolve().parents[1]
TRAJECTORY = ROOT / "urdf" / "servo-rus" / "trajectory.csv"
STOP = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def _stopped(args) -> int:
    """A command that is sent SIGTERM while it runs."""
    os.kill(os.getpid(), signal.SIGTERM)
    time.sleep(5)  # the handler raises before this ends
    raise AssertionError("the signal was not turned into an exception")


def test_a_stop_in_a_second_run_names_none_of_the_first_runs_outputs(
        tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    """An output written by a first call, then SIGTERM inside a second call: the second
    says it wrote nothing (the first call's file is not its own)."""
    import loopdyn.cli.info as info_command

    out = tmp_path / "efforts.csv"
    assert main(["inverse", "servo-rus", str(TRAJECTORY), "-o", str(out)]) == 0
    assert out.is_file()
    capsys.readouterr()
    monkeypatch.setattr(info_command, "run", _stopped)
    assert main(["info", "servo-rus"]) == 143
    assert capsys.readouterr().err == "loopdyn: interrupted by SIGTERM; no output written\n"


def test_library_writes_outside_a_run_are_not_counted(tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str],
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    """A file written by library code (no command running), then a stop inside a
    command: the command wrote nothing. Outside a run nothing is recorded at all."""
    import loopdyn.cli.info as info_command

    fileutil.write_atomic(tmp_path / "by-the-library.txt", "x\n")
    assert fileutil.written() == []
    monkeypatch.setattr(info_command, "run", _stopped)
    assert main(["info", "servo-rus"]) == 143
    assert capsys.readouterr().err == "loopdyn: interrupted by SIGTERM; no output written\n"


def test_runs_record_their_own_outputs_and_nested_runs_do_not_mix(tmp_path: Path) -> None:
    """Within a run its outputs are recorded in order; a run opened inside it starts
    empty and leaves the outer run's record as it was."""
    a, b, c = (tmp_path / n for n in ("a.txt", "b.txt", "c.txt"))
    with fileutil.command_run() as outer:
        fileutil.write_atomic(a, "a\n")
        with fileutil.command_run() as inner:
            assert fileutil.written() == []
            with fileutil.write_together():
                fileutil.write_atomic(b, "b\n")
                assert fileutil.written() == []  # not yet renamed into place
            assert fileutil.written() == [b]
        fileutil.write_atomic(c, "c\n")
        assert fileutil.written() == [a, c]
    assert outer.written == [a, c] and inner.written == [b]
    assert fileutil.written() == []


def _stdin_holding(monkeypatch: pytest.MonkeyPatch, data: bytes) -> None:
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(data), encoding="utf-8"))


def test_each_run_reads_its_own_stdin(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    """Two calls reading the trajectory from ``-``, each with its own stdin: the second
    computes the second trajectory (the first call's stdin is not kept for it), and the
    same rows give the same efforts as from a file."""
    lines = TRAJECTORY.read_bytes().splitlines(keepends=True)
    short = b"".join(lines[:51])  # the header and 50 samples
    first, second = tmp_path / "first.csv", tmp_path / "second.csv"
    _stdin_holding(monkeypatch, b"".join(lines))
    assert main(["inverse", "servo-rus", "-", "-o", str(first)]) == 0
    _stdin_holding(monkeypatch, short)
    assert main(["inverse", "servo-rus", "-", "-o", str(second)]) == 0
    capsys.readouterr()
    a = np.loadtxt(first, delimiter=",", skiprows=1)
    b = np.loadtxt(second, delimiter=",", skiprows=1)
    assert len(a) == len(lines) - 1 and len(b) == 50
    assert np.array_equal(a[:50], b)  # the same samples, the same efforts
    _stdin_holding(monkeypatch, b"")  # a third run: stdin is empty now, and it says so
    assert main(["inverse", "servo-rus", "-", "-o", str(tmp_path / "third.csv")]) == 2
    assert not (tmp_path / "third.csv").exists()
    assert capsys.readouterr().err == "loopdyn: -: empty file (expected a header row)\n"


def test_a_warning_is_shown_by_every_run(capsys: pytest.CaptureFixture[str],
                                         monkeypatch: pytest.MonkeyPatch) -> None:
    """The same warning from the same line in two calls: both show it (Python shows a
    warning once per place by default; each run starts afresh), as loopdyn's one line;
    the caller's filters and ``showwarning`` are as before afterwards."""
    import loopdyn.cli.info as info_command

    def warns(args) -> int:
        warnings.warn("the same words from the same line")
        return 0

    monkeypatch.setattr(info_command, "run", warns)
    shown = warnings.showwarning
    filters = list(warnings.filters)
    for _ in range(3):
        assert main(["info", "servo-rus"]) == 0
        assert capsys.readouterr().err == ("loopdyn: warning: the same words from the same "
                                           "line\n")
    assert warnings.showwarning is shown and warnings.filters == filters


def test_the_callers_signal_handlers_are_back_after_a_stop(
        capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    """After a run that a signal stopped (its handler ignores the signals once it has
    fired), the caller's handlers are back, and the next run is stopped cleanly too."""
    import loopdyn.cli.info as info_command

    before = [signal.getsignal(s) for s in STOP]
    monkeypatch.setattr(info_command, "run", _stopped)
    for _ in range(2):
        assert main(["info", "servo-rus"]) == 143
        assert [signal.getsignal(s) for s in STOP] == before
    assert capsys.readouterr().err.count("interrupted by SIGTERM; no output written") == 2


def test_a_stop_that_a_library_turns_into_its_own_error_is_still_the_stop(
        capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    """NumPy, stopped by SIGTERM while it imports its C extensions, raises ImportError
    ("Importing the numpy C-extensions failed"), not the stop (CI once reported that as
    an internal error, exit 1): whatever error follows a stop signal, the run says it was
    stopped, 143 and the one line. The next run, with no signal, reports its own error as
    usual: the stop belongs to the run it came in."""
    import loopdyn.cli.info as info_command

    def import_stopped(args) -> int:
        try:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5)  # the handler raises before this ends
        except BaseException as err:
            raise ImportError("Importing the numpy C-extensions failed") from err
        raise AssertionError("the signal was not turned into an exception")

    monkeypatch.setattr(info_command, "run", import_stopped)
    assert main(["info", "servo-rus"]) == 143
    assert capsys.readouterr().err == "loopdyn: interrupted by SIGTERM; no output written\n"

    def broken(args) -> int:
        raise ImportError("a real one")

    monkeypatch.setattr(info_command, "run", broken)
    assert main(["info", "servo-rus"]) == 1
    assert "internal error" in capsys.readouterr().err
