"""Measured motion and efforts for ``loopdyn identify``: a CSV of the efforts schema
(``docs/CONTRACT.md``, "Trajectories and efforts of mechanisms"): ``t``, one column
per actuated joint (the efforts, actuator side), ``<name>.q``; optionally the whole
group ``<name>.qd`` and, with it, the whole group ``<name>.qdd`` (an addition of this
project: measured or filtered accelerations). A version-1 Stewart robot's columns are
``f1 … f6``, ``q1 …``, ``qd1 …`` (``qdd1 …``). Rates and accelerations absent from the
file come from the cubic spline of :mod:`loopdyn.io.derivatives` (of the values, or of
the rates when only the accelerations are absent)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..fileutil import read_input
from .csvfiles import read_columns
from .derivatives import spline_derivatives

Array = np.ndarray


@dataclass(frozen=True)
class MeasuredColumns:
    """The columns read: ``t`` (n,), ``q``, ``qd``, ``qdd``, ``phi`` (n, k); ``derived``
    the quantities the spline gave ("rates", "accelerations")."""

    t: Array
    q: Array
    qd: Array
    qdd: Array
    phi: Array
    source: str
    first_line: int
    derived: tuple[str, ...]


def measurement_columns(names: tuple[str, ...], version1: bool
                        ) -> tuple[tuple[str, ...], ...]:
    """(efforts, values, rates, accelerations) column names for actuators ``names``."""
    k = len(names)
    if version1:
        return tuple(tuple(f"{p}{i + 1}" for i in range(k)) for p in ("f", "q", "qd", "qdd"))
    return (tuple(names),) + tuple(tuple(f"{n}.{s}" for n in names)
                                   for s in ("q", "qd", "qdd"))


def read_measurements(path: str | Path, names: tuple[str, ...], *,
                      version1: bool = False) -> MeasuredColumns:
    """The measured samples of actuators ``names`` (see the module's docstring).

    Raises:
        InputError: A missing column (named), a partial group, a bad number (the line
            named), times that do not increase, too few samples for the spline.
    """
    path = Path(path)
    efforts, values, rates, accels = measurement_columns(names, version1)
    first = read_input(path).split(b"\n", 1)[0].decode("utf-8-sig", "replace")
    header = {c.strip() for c in first.split(",")}
    with_rates = any(c in header for c in rates)
    with_accels = with_rates and any(c in header for c in accels)
    required = ("t",) + efforts + values + (rates if with_rates else ())
    data, lines, _ = read_columns(path, required, accels if with_accels else ())
    k = len(names)
    t = data[:, 0]
    phi, q = data[:, 1:1 + k], data[:, 1 + k:1 + 2 * k]
    derived: list[str] = []
    first_line = int(lines[0])
    if with_rates:
        qd = data[:, 1 + 2 * k:1 + 3 * k]
        if data.shape[1] > 1 + 3 * k:
            qdd = data[:, 1 + 3 * k:]
        else:
            qdd = spline_derivatives(t, qd, source=path, first_line=first_line)[0]
            derived.append("accelerations")
    else:
        qd, qdd = spline_derivatives(t, q, source=path, first_line=first_line)
        derived += ["rates", "accelerations"]
    return MeasuredColumns(t, q, qd, qdd, phi, str(path), first_line, tuple(derived))
