"""Trajectory and effort CSV files in the contract's format.

Readers check everything before any computation starts and name the file, the line
and the column of the first problem. Unknown columns are ignored.
"""

from __future__ import annotations

import csv
import io
import re
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..defaults import MAX_MAGNITUDE
from ..errors import InputError
from ..fileutil import read_input
from ..spatial import Array
from .tables import _table_pieces, _table_text, _write_table

POSE_COLUMNS = ("t", "x", "y", "z", "roll", "pitch", "yaw")
DERIVATIVE_COLUMNS = ("wx", "wy", "wz", "vx", "vy", "vz", "dwx", "dwy", "dwz", "ax", "ay", "az")


def check_samples(samples: object, fields: tuple[str, ...]) -> None:
    """Validate a frozen dataclass of samples (``t`` first; ``source``, ``first_line``):
    at least one sample, every given field a finite array with one row a sample (stored
    back as float arrays), ``t`` strictly increasing.

    Raises:
        InputError: naming the source and the line of the first bad sample.
    """
    source, first = getattr(samples, "source"), getattr(samples, "first_line")
    n = len(getattr(samples, "t"))
    if n == 0:
        raise InputError(source, None, "no samples")
    for name in fields:
        value = getattr(samples, name)
        if value is None:
            continue
        value = np.asarray(value, dtype=float)
        if len(value) != n:
            raise InputError(source, None, f"{name} has {len(value)} samples, t has {n}")
        bad = ~np.isfinite(value.reshape(n, -1)).all(axis=1)
        if bad.any():
            raise InputError(source, f"line {first + int(np.argmax(bad))}",
                             f"{name} is not finite")
        object.__setattr__(samples, name, value)
    t = getattr(samples, "t")
    dt = np.diff(t)
    if np.any(~(dt > 0.0)):
        i = int(np.argmax(~(dt > 0.0))) + 1
        raise InputError(source, f"line {first + i}", f"time t={t[i]:.9g} does not increase "
                         f"(previous {t[i - 1]:.9g}); t must be strictly increasing")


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
        check_samples(self, ("t", "xyz", "rpy", "omega", "v", "domega", "a"))

    @property
    def has_derivatives(self) -> bool:
        return self.omega is not None

    def __len__(self) -> int:
        return len(self.t)


NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
"""The one grammar of numbers in CSV files: ASCII decimal, optional exponent (no
``nan``/``inf``, no ``1_000``, no other scripts' digits, no hexadecimal)."""
_NUMBER_BYTES = b"0123456789+-.eE,\r\n \t"  # all a table of such numbers can hold


def _fast_table(data: bytes) -> tuple[list[str], Array, int] | None:
    """(header, data, line of the first sample) by NumPy's parser, or ``None`` when the
    file needs the careful reader (which then names the problem). Only a body of
    digits, signs, points, exponents and commas takes this path, and NumPy's parser
    accepts exactly :data:`NUMBER` on those."""
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        return None
    first, _, body = text.partition("\n")
    if body.encode("ascii", "replace").translate(None, _NUMBER_BYTES):
        return None  # letters (nan, inf, 1_7, ...), quotes, other characters: look closer
    try:
        header = [c.strip() for c in next(csv.reader([first]))]
        if not header or len(set(header)) != len(header):
            return None
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            table = np.loadtxt(io.StringIO(body, newline=None), delimiter=",", ndmin=2,
                               dtype=float)
    except (ValueError, StopIteration, csv.Error, UserWarning):
        return None
    rows = data.count(b"\n") - 1 + (data[-1:] != b"\n")  # lines after the header
    if (len(table) == 0 or len(table) != rows or table.shape[1] != len(header)
            or not np.all(np.isfinite(table))):
        return None  # blank lines (line numbers would shift), empty, or bad values
    return header, table, 2


def _check_block(path: Path, cells: list[list[str]], lines: list[int],
                 names: tuple[str, ...]) -> Array:
    """Convert one block of rows; on any problem, name the first bad cell."""
    for row, line in zip(cells, lines):
        for name, raw in zip(names, row):
            cell = raw.strip(" \t")
            if NUMBER.fullmatch(cell) is None:
                what = "a number" if cell.lower().lstrip("+-") not in ("nan", "inf",
                                                                    "infinity") else \
                    "a finite number"
                raise InputError(path, f"line {line}, column {name}",
                                 f"not {what}: {cell!r} (numbers are ASCII decimals, "
                                 "e.g. -1.5e-3)")
    out = np.array(cells, dtype=str)
    return np.char.strip(out, " \t").astype(float)


def _scan_table(path: Path, data: bytes, wanted: Callable[[list[str]], tuple[str, ...]],
                block: int = 4096) -> tuple[list[str], tuple[str, ...], Array, Array]:
    """The careful reader: row by row, stopping at the first bad row (so a large
    malformed file fails fast). Returns (header, names read, data, file line of each row)."""
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise InputError(path, None, f"cannot read: not UTF-8 text (byte {err.start})") from None
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        header: list[str] | None = None
        for row in reader:
            if row and any(c.strip() for c in row):
                header = [c.strip() for c in row]
                break
        if header is None:
            raise InputError(path, None, "empty file (expected a header row)")
        seen: set[str] = set()
        for name in header:
            if name in seen and name:
                raise InputError(path, f"line {reader.line_num}",
                                 f"column '{name}' appears twice")
            seen.add(name)
        names = wanted(header)
        idx = [header.index(n) for n in names]
        blocks, line_blocks = [], []
        cells: list[list[str]] = []
        lines: list[int] = []
        for row in reader:
            if not row or not any(c.strip() for c in row):
                continue
            if len(row) != len(header):
                raise InputError(path, f"line {reader.line_num}", f"{len(row)} fields, "
                                 f"the header has {len(header)}")
            cells.append([row[i] for i in idx])
            lines.append(reader.line_num)
            if len(cells) == block:
                blocks.append(_check_block(path, cells, lines, names))
                line_blocks.append(np.array(lines))
                cells, lines = [], []
        if cells:
            blocks.append(_check_block(path, cells, lines, names))
            line_blocks.append(np.array(lines))
    except csv.Error as err:
        raise InputError(path, f"line {reader.line_num}", f"malformed CSV: {err}") from None
    if not blocks:
        raise InputError(path, None, "no samples after the header")
    return header, names, np.concatenate(blocks), np.concatenate(line_blocks)




def _load(path: Path, wanted: Callable[[list[str]], tuple[str, ...]]
          ) -> tuple[tuple[str, ...], Array, Array]:
    """(names read, data (n, k), file line of each row), fast path first. Values beyond
    ``MAX_MAGNITUDE`` are refused (they can only overflow the computations)."""
    raw = read_input(path)
    fast = _fast_table(raw)
    if fast is not None:
        header, table, first = fast
        names = wanted(header)
        data = table[:, [header.index(n) for n in names]]
        lines = first + np.arange(len(data))
    else:
        _, names, data, lines = _scan_table(path, raw, wanted)
    big = np.abs(data) > MAX_MAGNITUDE
    if big.any():
        i, k = (int(v) for v in np.argwhere(big)[0])
        raise InputError(path, f"line {int(lines[i])}, column {names[k]}",
                         f"implausibly large: {data[i, k]:.6g} (limit {MAX_MAGNITUDE:g})")
    return names, data, lines


MAX_ANGLE_STEP = np.pi / 2  # [rad] between samples, once unwrapped


def unwrapped(path: Path, angles: Array, lines: Array, names: tuple[str, ...]) -> Array:
    """Angle columns (n, k) made continuous (a jump of 2π between samples removed), the
    same way in every reader; a change of more than π/2 between two samples, even so,
    is refused: sampled that coarsely the motion between them is not known.

    Raises:
        InputError: naming the line and the column.
    """
    out = np.unwrap(np.asarray(angles, dtype=float).reshape(len(angles), -1), axis=0)
    step = np.abs(np.diff(out, axis=0)) > MAX_ANGLE_STEP
    if step.any():
        i, k = (int(v) for v in np.argwhere(step)[0])
        raise InputError(path, f"line {int(lines[i + 1])}, column {names[k]}",
                         f"changes by {out[i + 1, k] - out[i, k]:.3g} rad from the previous "
                         f"sample (more than pi/2, after removing whole turns): sample the "
                         "motion more finely")
    return out.reshape(np.shape(angles))


def _increasing(path: Path, t: Array, lines: Array) -> None:
    dt = np.diff(t)
    if np.any(dt <= 0.0):
        i = int(np.argmax(dt <= 0.0)) + 1
        raise InputError(path, f"line {int(lines[i])}", f"time t={t[i]:.9g} does not increase "
                         f"(previous {t[i - 1]:.9g}); t must be strictly increasing")


def _require(path: Path, header: list[str], names: tuple[str, ...], what: str) -> None:
    missing = [n for n in names if n not in header]
    if missing:
        raise InputError(path, "line 1", f"missing {what} column(s) {', '.join(missing)} "
                         f"(header: {', '.join(header)})")


def read_columns(path: Path, required: tuple[str, ...], group: tuple[str, ...] = ()
                 ) -> tuple[Array, Array, bool]:
    """The ``required`` columns (``t`` first) and, when present, the whole optional
    ``group`` after them: (data, file line of each row, whether the group was read).
    Time must increase strictly.

    Raises:
        InputError: as :func:`read_trajectory` (a partial group names what is missing).
    """
    def wanted(header: list[str]) -> tuple[str, ...]:
        _require(path, header, required, "required")
        present = [c for c in group if c in header]
        if present and len(present) != len(group):
            _require(path, header, group, "derivative-group")
        return required + (group if present else ())

    names, data, lines = _load(path, wanted)
    _increasing(path, data[:, 0], lines)
    return data, lines, len(names) > len(required)


def read_trajectory(path: str | Path) -> Trajectory:
    """Read a trajectory CSV: ``t, x, y, z, roll, pitch, yaw`` and the optional group.

    Raises:
        InputError: Unreadable file, missing columns, a partial derivative group, a
            non-numeric or non-finite value, non-increasing time (file and line named).
    """
    path = Path(path)
    data, lines, grouped = read_columns(path, POSE_COLUMNS, DERIVATIVE_COLUMNS)
    kw: dict[str, Array] = {}
    if grouped:
        d = data[:, 7:]
        kw = dict(omega=d[:, 0:3], v=d[:, 3:6], domega=d[:, 6:9], a=d[:, 9:12])
    rpy = unwrapped(path, data[:, 4:7], lines, POSE_COLUMNS[4:7])
    return Trajectory(data[:, 0], data[:, 1:4], rpy, source=str(path),
                      first_line=int(lines[0]), **kw)


@dataclass(frozen=True)
class Efforts:
    """Actuator efforts ``f`` (n, 6) at times ``t`` (leg order; N or N·m)."""

    t: Array
    f: Array
    source: str | None = None


def read_efforts(path: str | Path) -> Efforts:
    """Read an efforts CSV ``t, f1, …, f6`` (other columns ignored).

    Raises:
        InputError: as :func:`read_trajectory`.
    """
    path = Path(path)
    data, _, _ = read_columns(path, ("t",) + tuple(f"f{i}" for i in range(1, 7)))
    return Efforts(data[:, 0], data[:, 1:], str(path))


def efforts_text(t: Array, f: Array, q: Array | None = None, qd: Array | None = None,
                 extra: dict[str, Array] | None = None) -> str:
    return "".join(_table_pieces(*_efforts_table(t, f, q, qd, extra)))


def _efforts_table(t: Array, f: Array, q: Array | None = None, qd: Array | None = None,
                   extra: dict[str, Array] | None = None) -> tuple[list[str], list[Array]]:
    header = ["t"] + [f"f{i}" for i in range(1, 7)]
    cols = [t[:, None], f]
    if q is not None and qd is not None:
        header += [f"q{i}" for i in range(1, 7)] + [f"qd{i}" for i in range(1, 7)]
        cols += [q, qd]
    for name, values in (extra or {}).items():
        header.append(name)
        cols.append(np.asarray(values).reshape(len(t), 1))
    return header, cols


def _trajectory_table(traj: Trajectory, extra: dict[str, Array] | None = None
                      ) -> tuple[list[str], list[Array]]:
    header = list(POSE_COLUMNS)
    cols = [traj.t[:, None], traj.xyz, traj.rpy]
    if traj.has_derivatives:
        header += list(DERIVATIVE_COLUMNS)
        cols += [traj.omega, traj.v, traj.domega, traj.a]
    for name, values in (extra or {}).items():
        header.append(name)
        cols.append(np.asarray(values).reshape(len(traj.t), 1))
    return header, cols


def trajectory_text(traj: Trajectory, extra: dict[str, Array] | None = None) -> str:
    return _table_text(*_trajectory_table(traj, extra))


def write_efforts(path: str | Path, t: Array, f: Array, q: Array | None = None,
                  qd: Array | None = None, extra: dict[str, Array] | None = None) -> None:
    _write_table(path, *_efforts_table(t, f, q, qd, extra))


def write_trajectory(path: str | Path, traj: Trajectory,
                     extra: dict[str, Array] | None = None) -> None:
    """Write a trajectory CSV (``extra``: more columns, name -> (n,) values)."""
    _write_table(path, *_trajectory_table(traj, extra))


