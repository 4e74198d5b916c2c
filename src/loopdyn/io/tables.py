"""Writing CSV tables: every number at 15 significant digits, atomically (the whole
file or none), a long table formatted by two processes.
"""

from __future__ import annotations

import os
import shutil
import signal
import tempfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from ..defaults import MAX_MAGNITUDE
from ..errors import STOP_SIGNALS, InputError, TrajectoryError, stops_held
from ..fileutil import remove_if_there, write_atomic
from ..spatial import Array


def _check_finite(columns: list[Array]) -> None:
    """Raises TrajectoryError naming the first row with a value that is not finite or
    beyond ``MAX_MAGNITUDE`` (nothing is written: a wrong number is worse than none, and
    every file loopdyn writes is one its readers accept); the first column is the time."""
    for c in columns:
        values = np.asarray(c, dtype=float).reshape(len(c), -1)
        bad = ~(np.abs(values) <= MAX_MAGNITUDE).all(axis=1)  # NaN fails the comparison
        if bad.any():
            i = int(np.argmax(bad))
            t = float(np.asarray(columns[0]).reshape(-1)[i])
            worst = values[i][~(np.abs(values[i]) <= MAX_MAGNITUDE)][0]
            what = "not finite" if not np.isfinite(worst) else (
                f"implausibly large ({worst:.3g}, beyond {MAX_MAGNITUDE:g})")
            raise TrajectoryError(t, f"a result is {what}: inputs too large or a singular "
                                  "motion? nothing written", index=i)


def _rows_text(columns: list[Array], start: int, stop: int, rows: int = 8192
               ) -> Iterator[str]:
    """Rows [start, stop) of the table as text, ``rows`` rows per piece."""
    line = ",".join(["%.15g"] * sum(np.asarray(c).reshape(len(c), -1).shape[1]
                                     for c in columns)) + "\n"
    full = line * rows
    for s in range(start, stop, rows):
        e = min(stop, s + rows)
        data = np.column_stack([c[s:e] for c in columns])
        # one formatting operation per piece (not one per row)
        yield (full if e - s == rows else line * (e - s)) % tuple(data.ravel().tolist())


def _table_pieces(header: list[str], columns: list[Array], rows: int = 8192
                  ) -> Iterator[str]:
    """The CSV text in pieces of ``rows`` rows (long tables are never held whole).

    Raises:
        TrajectoryError: a value is not finite (see :func:`_check_finite`).
    """
    _check_finite(columns)
    yield ",".join(header) + "\n"
    yield from _rows_text(columns, 0, len(columns[0]), rows)


def _format_rows_and_leave(part: str, columns: list[Array], start: int, stop: int,
                           parent: int) -> None:
    """The forked child of :func:`_write_table`: rows [start, stop) into the file
    ``part``, then leave at once (status 0 when all were written). The stop signals are
    the parent's to handle: ignored here (they are held when this begins, so none
    arrives first)."""
    code = 1
    try:
        for name in STOP_SIGNALS:
            signal.signal(getattr(signal, name), signal.SIG_IGN)
        with open(part, "wb") as fh:
            for piece in _rows_text(columns, start, stop):
                if os.getppid() != parent:  # the parent is gone: stop
                    break
                fh.write(piece.encode("ascii"))
            else:
                code = 0
        if code:
            os.unlink(part)
    finally:
        os._exit(code)


TWO_PROCESS_ROWS = 40_000  # from here on, a forked process formats half of the rows


def _write_table(path: str | Path, header: list[str], columns: list[Array]) -> None:
    """Write the table atomically. Formatting numbers is most of the cost of a long
    table, so from ``TWO_PROCESS_ROWS`` rows on (where fork is available and there are
    two cores), a forked process formats the second half of the rows into a temporary
    file while this one formats the first half; the parts are then joined."""
    n = len(columns[0])
    if n < TWO_PROCESS_ROWS or not hasattr(os, "fork") or (os.cpu_count() or 1) < 2:
        write_atomic(path, _table_pieces(header, columns))
        return
    _check_finite(columns)
    half = n // 2

    def write(out) -> None:
        folder = Path(path).parent if str(Path(path).parent) else Path(".")
        part, pid = None, -1
        try:
            # held: a stop comes once the part's name and the child's pid are known,
            # and never reaches the child before it ignores the stop signals
            with stops_held():
                fd, part = tempfile.mkstemp(prefix=f".{Path(path).name}.", suffix=".part",
                                            dir=folder)
                os.close(fd)
                parent = os.getpid()
                pid = os.fork()
                if pid == 0:
                    _format_rows_and_leave(part, columns, half, n, parent)
            out.write((",".join(header) + "\n").encode("ascii"))
            for piece in _rows_text(columns, 0, half):
                out.write(piece.encode("ascii"))
            _, status = os.waitpid(pid, 0)
            pid = -1
            if not (os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0):
                raise InputError(path, None, "cannot write: the formatting process failed")
            with open(part, "rb") as fh:
                shutil.copyfileobj(fh, out, 1 << 20)
        finally:
            if pid > 0:  # interrupted or failed before the child was reaped
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
            if part is not None:
                remove_if_there(part)

    write_atomic(path, write)


def _table_text(header: list[str], columns: list[Array]) -> str:
    return "".join(_table_pieces(header, columns))
