"""Platform-path and wheel-torque CSV files of the rolling robots (the contract's format).

- Path: ``t, x, y, sigma`` (the mass center C in world coordinates [m], the heading σ
  [rad], continuous, used as given), optionally the whole group ``omega, vx, vy,
  domega, ax, ay`` (ω = dσ/dt, (vx, vy) = ċ, (ax, ay) = c̈). Without the group the
  derivatives come from the method of :mod:`loopdyn.io.derivatives` (interpolating
  cubic spline, not-a-knot ends) through x, y and σ.
- Torques: ``t, tau1, tau2`` (diff-drive) or ``t, tau1, tau2, tau3`` (omni) [N·m].

Readers check everything before any computation and name the file, line and column of
the first problem; unknown columns are ignored. Writers go through
:func:`loopdyn.fileutil.write_atomic`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..fileutil import write_atomic
from ..io.csvfiles import (
    _increasing,
    _load,
    _require,
    check_samples,
    read_columns,
    unwrapped,
)
from ..io.tables import _table_text
from ..io.derivatives import spline_derivatives
from ..spatial import Array

PATH_COLUMNS = ("t", "x", "y", "sigma")
PATH_GROUP = ("omega", "vx", "vy", "domega", "ax", "ay")
MAX_TORQUE = 1e6  # [N m] as the descriptions' limit: no wheel motor gives more


@dataclass(frozen=True)
class PlatformPath:
    """Samples of a platform path: time ``t``, C = (``x``, ``y``), heading ``sigma``
    (all (n,)), and optionally ``omega``, ``v`` (n, 2), ``domega``, ``a`` (n, 2)."""

    t: Array
    x: Array
    y: Array
    sigma: Array
    omega: Array | None = None
    v: Array | None = None
    domega: Array | None = None
    a: Array | None = None
    source: str | None = None
    first_line: int = 2  # file line of sample 0, for messages

    def __post_init__(self) -> None:
        check_samples(self, ("t", "x", "y", "sigma", "omega", "v", "domega", "a"))

    @property
    def has_derivatives(self) -> bool:
        return self.omega is not None

    @property
    def c(self) -> Array:
        """(n, 2) positions of the mass center."""
        return np.column_stack([self.x, self.y])

    def __len__(self) -> int:
        return len(self.t)


def with_path_derivatives(path: PlatformPath) -> PlatformPath:
    """``path`` with its derivative group, by the spline fit through x, y, σ if absent.

    Raises:
        InputError: Fewer than four samples and no derivative group.
    """
    if path.has_derivatives:
        return path
    d1, d2 = spline_derivatives(path.t, np.column_stack([path.x, path.y, path.sigma]),
                                source=path.source, first_line=path.first_line)
    return replace(path, omega=d1[:, 2], v=d1[:, :2], domega=d2[:, 2], a=d2[:, :2])


def read_path(path: str | Path) -> PlatformPath:
    """Read a path CSV: ``t, x, y, sigma`` and the optional group.

    Raises:
        InputError: Unreadable file, missing columns, a partial group, a non-numeric or
            non-finite value, non-increasing time (file and line named).
    """
    path = Path(path)
    data, lines, grouped = read_columns(path, PATH_COLUMNS, PATH_GROUP)
    kw: dict[str, Array] = {}
    if grouped:
        g = data[:, 4:]
        kw = dict(omega=g[:, 0], v=g[:, 1:3], domega=g[:, 3], a=g[:, 4:6])
    sigma = unwrapped(path, data[:, 3], lines, ("sigma",))
    return PlatformPath(data[:, 0], data[:, 1], data[:, 2], sigma, source=str(path),
                        first_line=int(lines[0]), **kw)


def path_text(path: PlatformPath, extra: dict[str, Array] | None = None) -> str:
    """The CSV text of a path (with its group, if any), then ``extra`` columns."""
    header = list(PATH_COLUMNS)
    cols = [path.t[:, None], path.x[:, None], path.y[:, None], path.sigma[:, None]]
    if path.has_derivatives:
        header += list(PATH_GROUP)
        cols += [path.omega[:, None], path.v, path.domega[:, None], path.a]
    for name, values in (extra or {}).items():
        header.append(name)
        cols.append(np.asarray(values, dtype=float).reshape(len(path), 1))
    return _table_text(header, cols)


def write_path(file: str | Path, path: PlatformPath, extra: dict[str, Array] | None = None
               ) -> None:
    write_atomic(file, path_text(path, extra))


@dataclass(frozen=True)
class Torques:
    """Wheel torques ``tau`` (n, k) at times ``t`` [N·m], wheel order."""

    t: Array
    tau: Array
    source: str | None = None

    def __post_init__(self) -> None:
        if len(self.t) == 0:
            raise InputError(self.source, None, "no samples")
        if not (np.all(np.isfinite(self.t)) and np.all(np.isfinite(self.tau))):
            raise InputError(self.source, None, "torques and times must be finite")
        if np.abs(self.tau).max(initial=0.0) > MAX_TORQUE:
            k = int(np.argmax(np.abs(self.tau).max(axis=1)))
            raise InputError(self.source, f"sample {k + 1} (t={self.t[k]:.6g} s)",
                             f"implausibly large torque (limit {MAX_TORQUE:g} N m)")
        if np.any(~(np.diff(self.t) > 0.0)):
            raise InputError(self.source, None, "t must be strictly increasing")


def read_torques(path: str | Path, n_wheels: int) -> Torques:
    """Read a torques CSV ``t, tau1, …, tau{n}`` (other columns ignored).

    Raises:
        InputError: As :func:`read_path`; also a ``tau{n+1}`` column (a torque for a
            wheel the robot does not have).
    """
    path = Path(path)
    names = ("t",) + tuple(f"tau{i}" for i in range(1, n_wheels + 1))
    extra = f"tau{n_wheels + 1}"

    def wanted(header: list[str]) -> tuple[str, ...]:
        _require(path, header, names, "required")
        if extra in header:
            raise InputError(path, "line 1", f"column {extra}: this robot has {n_wheels} "
                             f"driven wheels (tau1 … tau{n_wheels})")
        return names

    _, data, lines = _load(path, wanted)
    _increasing(path, data[:, 0], lines)
    return Torques(data[:, 0], data[:, 1:], str(path))


def torques_text(t: Array, tau: Array, extra: dict[str, Array] | None = None) -> str:
    """The CSV text ``t, tau1, …`` then ``extra`` columns."""
    tau = np.asarray(tau, dtype=float)
    header = ["t"] + [f"tau{i}" for i in range(1, tau.shape[1] + 1)]
    cols = [np.asarray(t, dtype=float)[:, None], tau]
    for name, values in (extra or {}).items():
        header.append(name)
        cols.append(np.asarray(values, dtype=float).reshape(len(t), 1))
    return _table_text(header, cols)


def write_torques(file: str | Path, t: Array, tau: Array,
                  extra: dict[str, Array] | None = None) -> None:
    write_atomic(file, torques_text(t, tau, extra))
