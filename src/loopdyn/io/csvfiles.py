"""Trajectory and effort CSV files in the contract's format.

Readers check everything before any computation starts and name the file, the line
and the column of the first problem. Unknown columns are ignored.
"""

from __future__ import annotations

import csv
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..fileutil import write_atomic
from ..spatial import Array

POSE_COLUMNS = ("t", "x", "y", "z", "roll", "pitch", "yaw")
DERIVATIVE_COLUMNS = ("wx", "wy", "wz", "vx", "vy", "vz", "dwx", "dwy", "dwz", "ax", "ay", "az")


@dataclass(frozen=True)
class Trajectory:
    """Platform trajectory samples (world axes, SI; see the README conventions).

    ``omega, v, domega, a`` are (n, 3) arrays, or ``None`` when the file had no
    derivative group (then :func:`loopdyn.io.derivatives.with_derivatives` fills them).
    """

    t: Array
    xyz: Array
    rpy: Array
    omega: Array | None = None
    v: Array | None = None
    domega: Array | None = None
    a: Array | None = None
    source: str | None = None
    first_line: int = 2  # file line of sample 0, for messages

    def __post_init__(self) -> None:
        n = len(self.t)
        if n == 0:
            raise InputError(self.source, None, "no samples")
        dt = np.diff(self.t)
        if np.any(dt <= 0.0):
            i = int(np.argmax(dt <= 0.0)) + 1
            raise InputError(self.source, f"line {self.first_line + i}",
                             f"time t={self.t[i]:.9g} does not increase (previous "
                             f"{self.t[i - 1]:.9g}); t must be strictly increasing")

    @property
    def has_derivatives(self) -> bool:
        return self.omega is not None

    def __len__(self) -> int:
        return len(self.t)


def _fast_table(path: Path) -> tuple[list[str], Array, int] | None:
    """(header, data, line of the first sample) by NumPy's parser, or ``None`` when the
    file needs the careful reader (which then names the problem)."""
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            text = fh.read()
        first, sep, body = text.partition("\n")
        header = [c.strip() for c in next(csv.reader([first]))]
        if not header or len(set(header)) != len(header) or not body.strip():
            return None
        lines = body.replace("\r\n", "\n").rstrip("\n").split("\n")
        if any(not line.strip() for line in lines) or '"' in body:
            return None  # blank lines or quoting: the careful reader keeps line numbers
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            data = np.loadtxt(lines, delimiter=",", ndmin=2, dtype=float)
    except (OSError, UnicodeDecodeError, ValueError, StopIteration, csv.Error, UserWarning):
        return None
    if data.shape[1] != len(header) or not np.all(np.isfinite(data)):
        return None
    return header, data, 2


def _read_table(path: Path) -> tuple[list[str], list[tuple[int, list[str]]]]:
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError) as err:
        raise InputError(path, None, f"cannot read: {err}") from None
    except csv.Error as err:
        raise InputError(path, None, f"malformed CSV: {err}") from None
    numbered = [(k + 1, r) for k, r in enumerate(rows) if r and any(c.strip() for c in r)]
    if not numbered:
        raise InputError(path, None, "empty file (expected a header row)")
    header = [c.strip() for c in numbered[0][1]]
    seen = set()
    for name in header:
        if name in seen and name:
            raise InputError(path, "line 1", f"column '{name}' appears twice")
        seen.add(name)
    return header, numbered[1:]


def _columns(path: Path, header: list[str], rows: list[tuple[int, list[str]]],
             names: tuple[str, ...]) -> Array:
    idx = [header.index(n) for n in names]
    width = len(header)
    if all(len(row) == width for _, row in rows):
        try:  # fast path: NumPy parses the whole table; any problem -> the slow scan
            table = np.array([row for _, row in rows], dtype=str)[:, idx]
            out = np.char.strip(table).astype(float)
            if np.all(np.isfinite(out)):
                return out
        except ValueError:
            pass
    out = np.empty((len(rows), len(names)))
    for r, (line, row) in enumerate(rows):
        if len(row) != len(header):
            raise InputError(path, f"line {line}", f"{len(row)} fields, the header has "
                             f"{len(header)}")
        for c, i in enumerate(idx):
            cell = row[i].strip()
            try:
                value = float(cell)
            except ValueError:
                raise InputError(path, f"line {line}, column {names[c]}",
                                 f"not a number: {cell!r}") from None
            if not np.isfinite(value):
                raise InputError(path, f"line {line}, column {names[c]}",
                                 f"not a finite number: {cell!r}")
            out[r, c] = value
    return out


def _require(path: Path, header: list[str], names: tuple[str, ...], what: str) -> None:
    missing = [n for n in names if n not in header]
    if missing:
        raise InputError(path, "line 1", f"missing {what} column(s) {', '.join(missing)} "
                         f"(header: {', '.join(header)})")


def read_trajectory(path: str | Path) -> Trajectory:
    """Read a trajectory CSV: ``t, x, y, z, roll, pitch, yaw`` and the optional group.

    Raises:
        InputError: Unreadable file, missing columns, a partial derivative group, a
            non-numeric or non-finite value, non-increasing time (file and line named).
    """
    path = Path(path)
    fast = _fast_table(path)
    if fast is not None:
        header, table, first = fast
        def columns(names: tuple[str, ...]) -> Array:
            return table[:, [header.index(n) for n in names]]
    else:
        header, rows = _read_table(path)
        first = rows[0][0] if rows else 2
        def columns(names: tuple[str, ...]) -> Array:
            return _columns(path, header, rows, names)
    _require(path, header, POSE_COLUMNS, "required")
    present = [c for c in DERIVATIVE_COLUMNS if c in header]
    if present and len(present) != len(DERIVATIVE_COLUMNS):
        _require(path, header, DERIVATIVE_COLUMNS, "derivative-group")
    if fast is None and not rows:
        raise InputError(path, None, "no samples after the header")
    data = columns(POSE_COLUMNS)
    kw: dict[str, Array] = {}
    if present:
        d = columns(DERIVATIVE_COLUMNS)
        kw = dict(omega=d[:, 0:3], v=d[:, 3:6], domega=d[:, 6:9], a=d[:, 9:12])
    return Trajectory(data[:, 0], data[:, 1:4], data[:, 4:7], source=str(path),
                      first_line=first, **kw)


@dataclass(frozen=True)
class Efforts:
    """Actuator efforts ``f`` (n, 6) at times ``t`` (leg order; N or N·m)."""

    t: Array
    f: Array
    source: str | None = None


def read_efforts(path: str | Path) -> Efforts:
    """Read an efforts CSV ``t, f1, …, f6`` (other columns ignored)."""
    path = Path(path)
    names = ("t",) + tuple(f"f{i}" for i in range(1, 7))
    fast = _fast_table(path)
    if fast is not None:
        header, table, first = fast
        _require(path, header, names, "required")
        data = table[:, [header.index(n) for n in names]]
        line_of = lambda i: first + i  # noqa: E731
    else:
        header, rows = _read_table(path)
        _require(path, header, names, "required")
        if not rows:
            raise InputError(path, None, "no samples after the header")
        data = _columns(path, header, rows, names)
        line_of = lambda i: rows[i][0]  # noqa: E731
    dt = np.diff(data[:, 0])
    if np.any(dt <= 0.0):
        i = int(np.argmax(dt <= 0.0)) + 1
        raise InputError(path, f"line {line_of(i)}", "t must be strictly increasing")
    return Efforts(data[:, 0], data[:, 1:], str(path))


def _table_text(header: list[str], columns: list[Array]) -> str:
    data = np.column_stack(columns)
    fmt = ",".join(["%.15g"] * data.shape[1])
    lines = [",".join(header)]
    lines += [fmt % tuple(row) for row in data.tolist()]
    return "\n".join(lines) + "\n"


def efforts_text(t: Array, f: Array, q: Array | None = None, qd: Array | None = None) -> str:
    header = ["t"] + [f"f{i}" for i in range(1, 7)]
    cols = [t[:, None], f]
    if q is not None and qd is not None:
        header += [f"q{i}" for i in range(1, 7)] + [f"qd{i}" for i in range(1, 7)]
        cols += [q, qd]
    return _table_text(header, cols)


def trajectory_text(traj: Trajectory, extra: dict[str, Array] | None = None) -> str:
    header = list(POSE_COLUMNS)
    cols = [traj.t[:, None], traj.xyz, traj.rpy]
    if traj.has_derivatives:
        header += list(DERIVATIVE_COLUMNS)
        cols += [traj.omega, traj.v, traj.domega, traj.a]
    for name, values in (extra or {}).items():
        header.append(name)
        cols.append(np.asarray(values).reshape(len(traj.t), 1))
    return _table_text(header, cols)


def write_efforts(path: str | Path, t: Array, f: Array, q: Array | None = None,
                  qd: Array | None = None) -> None:
    write_atomic(path, efforts_text(t, f, q, qd))


def write_trajectory(path: str | Path, traj: Trajectory) -> None:
    write_atomic(path, trajectory_text(traj))
