"""A mechanism's trajectory and efforts files (``docs/CONTRACT.md``, "Trajectories and
efforts of mechanisms"): the samples of its independent coordinates, read from a joint
trajectory (one column per actuated joint) or a task trajectory (the masked platform
columns), and its efforts written with their ``<name>.q``, ``.qd`` (and other) columns.
The CSV rules themselves are :mod:`loopdyn.io.csvfiles`'."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .csvfiles import read_columns, unwrapped
from .tables import _write_table

Array = np.ndarray


# --- mechanisms: joint and task trajectories, efforts named by joint --------------------------
TASK_COLUMNS = ("x", "y", "z", "roll", "pitch", "yaw")


TASK_RATES = ("vx", "vy", "vz", "wx", "wy", "wz")


TASK_ACCELERATIONS = ("ax", "ay", "az", "dwx", "dwy", "dwz")


@dataclass(frozen=True)
class CoordinateSamples:
    """Samples of a mechanism's independent coordinates: ``u`` (n, k), and the rates
    and accelerations ``ud``, ``udd`` (None when the file had no derivative group)."""

    t: Array
    u: Array
    ud: Array | None
    udd: Array | None
    source: str
    first_line: int


def read_joint_trajectory(path: str | Path, joints: tuple[str, ...]) -> CoordinateSamples:
    """``t`` and one column per actuated joint (rad or m), optionally with the complete
    group ``<name>_d``, ``<name>_dd`` for every joint.

    Raises:
        InputError: as :func:`read_trajectory`; platform columns in the file too.
    """
    path = Path(path)
    group = tuple(f"{n}_d" for n in joints) + tuple(f"{n}_dd" for n in joints)
    data, lines, grouped = read_columns(path, ("t",) + tuple(joints), group)
    k = len(joints)
    return CoordinateSamples(data[:, 0], data[:, 1:1 + k],
                             data[:, 1 + k:1 + 2 * k] if grouped else None,
                             data[:, 1 + 2 * k:] if grouped else None, str(path),
                             int(lines[0]))


def read_task_trajectory(path: str | Path, rows: list[int]) -> CoordinateSamples:
    """The task frame's masked pose (columns of the platform file: ``x y z roll pitch
    yaw``, those of the mask), with the derivative group restricted the same way
    (``vx vy vz wx wy wz`` and ``ax ay az dwx dwy dwz``); angles unwrapped."""
    path = Path(path)
    names = tuple(TASK_COLUMNS[i] for i in rows)
    group = tuple(TASK_RATES[i] for i in rows) + tuple(TASK_ACCELERATIONS[i] for i in rows)
    data, lines, grouped = read_columns(path, ("t",) + names, group)
    k = len(names)
    u = data[:, 1:1 + k].copy()
    angles = [c for c, i in enumerate(rows) if i >= 3]
    if angles:
        u[:, angles] = unwrapped(path, u[:, angles], lines, tuple(names[c] for c in angles))
    return CoordinateSamples(data[:, 0], u, data[:, 1 + k:1 + 2 * k] if grouped else None,
                             data[:, 1 + 2 * k:] if grouped else None, str(path),
                             int(lines[0]))


def write_joint_efforts(path: str | Path, t: Array, joints: tuple[str, ...], phi: Array,
                        q: Array | None = None, qd: Array | None = None, *,
                        friction: Array | None = None, joint: Array | None = None,
                        extra: dict[str, Array] | None = None) -> None:
    """``t``, one column per actuator (N or N·m, actuator side), then ``<name>.q`` and
    ``<name>.qd`` when given, then ``<name>.joint`` when given (the joint side, gear ×
    effort, where a gear is not 1), then ``<name>.friction`` when given, then the
    ``extra`` columns (such as ``cond``)."""
    header = ["t", *joints]
    cols = [np.asarray(t, dtype=float)[:, None], phi]
    if q is not None and qd is not None:
        header += [f"{n}.q" for n in joints] + [f"{n}.qd" for n in joints]
        cols += [q, qd]
    if joint is not None:
        header += [f"{n}.joint" for n in joints]
        cols.append(joint)
    if friction is not None:
        header += [f"{n}.friction" for n in joints]
        cols.append(friction)
    for name, col in (extra or {}).items():
        header.append(name)
        cols.append(np.asarray(col, dtype=float)[:, None])
    _write_table(path, header, cols)


def write_coordinates(path: str | Path, t: Array, u: Array, ud: Array, udd: Array, *,
                      joints: tuple[str, ...] | None = None, rows: list[int] | None = None
                      ) -> None:
    """A trajectory of a mechanism's coordinates, as :func:`read_joint_trajectory`
    (``joints``: t, the joints, ``<name>_d``, ``<name>_dd``) or
    :func:`read_task_trajectory` (``rows``: the task's columns, then the rates
    ``vx … wz`` and the accelerations ``ax … dwz`` of the mask) read it."""
    from .tables import _write_table

    if joints is not None:
        header = ["t", *joints, *(f"{n}_d" for n in joints), *(f"{n}_dd" for n in joints)]
    else:
        header = ["t", *(TASK_COLUMNS[i] for i in rows), *(TASK_RATES[i] for i in rows),
                  *(TASK_ACCELERATIONS[i] for i in rows)]
    columns = [np.asarray(t, dtype=float)] + [np.asarray(x, dtype=float)[:, k]
                                              for x in (u, ud, udd) for k in range(u.shape[1])]
    _write_table(path, header, columns)

