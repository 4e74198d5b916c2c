"""Reading a mechanism's trajectory: the samples of its independent coordinates (the
actuated joints, or the task frame's masked pose) and their derivatives, from any of the
trajectory files (:mod:`loopdyn.io.csvfiles`)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..fileutil import read_input
from ..io.coordinates import (
    TASK_COLUMNS,
    CoordinateSamples,
    read_joint_trajectory,
    read_task_trajectory,
)
from ..io.csvfiles import read_trajectory
from ..io.derivatives import spline_derivatives, with_derivatives
from ..spatial import Array
from .model import Mechanism


def read_coordinates(path: str | Path, mech: Mechanism) -> tuple[Mechanism, CoordinateSamples]:
    """The independent coordinates a trajectory file gives for ``mech``: its actuated
    joints' columns (``t``, the joints, optionally ``<joint>_d`` and ``<joint>_dd``), or
    its task frame's (a platform pose file, or the mask's columns of it); the rates and
    accelerations from a cubic spline when the file has none. Returns (the mechanism
    those coordinates drive: ``mech``, or ``mech`` without its task for a joint
    trajectory; the samples).

    Raises:
        InputError: Both kinds of columns, neither, or a bad file (the file and line
            named).
    """
    first = read_input(path).split(b"\n", 1)[0].decode("utf-8-sig", "replace")
    header = [c.strip() for c in first.split(",")]
    joints = [n for n in mech.actuated if n in header]
    task_cols = [c for c in TASK_COLUMNS if c in header]
    if joints and task_cols and len(joints) == len(mech.actuated):
        raise InputError(path, "line 1", "has both actuated-joint columns and task columns "
                         f"({', '.join(task_cols)}): give one or the other")
    if len(joints) == len(mech.actuated):
        use = dataclasses.replace(mech, task=None, task_id=-1)
        s = read_joint_trajectory(path, mech.actuated)
    elif mech.task is not None:
        use = mech
        rows = list(mech.task_rows)
        if len(rows) == 6:
            traj = with_derivatives(read_trajectory(path))
            s = CoordinateSamples(traj.t, np.column_stack([traj.xyz, traj.rpy]),
                                  np.column_stack([traj.v, traj.omega]),
                                  np.column_stack([traj.a, traj.domega]), str(path),
                                  traj.first_line)
        else:
            s = read_task_trajectory(path, rows)
    else:
        missing = [n for n in mech.actuated if n not in header]
        raise InputError(path, "line 1", f"missing the actuated joints' column(s) "
                         f"{', '.join(missing)} (a task trajectory needs --task FRAME[:MASK])")
    if s.ud is None:
        ud, udd = spline_derivatives(s.t, s.u, source=path, first_line=s.first_line)
        s = dataclasses.replace(s, ud=ud, udd=udd)
    return use, s


@dataclasses.dataclass(frozen=True)
class MechanismTrajectory:
    """A trajectory file read for a mechanism: ``mech`` the mechanism its coordinates
    drive (the model's, or the model without its task for a joint trajectory), ``t``
    (n,), ``u``, ``ud``, ``udd`` (n, k) (a task's orientation rates are ω and ω̇, world
    axes), ``source`` the file."""

    mech: Mechanism
    t: np.ndarray
    u: np.ndarray
    ud: np.ndarray
    udd: np.ndarray
    source: str


def read_mechanism_trajectory(path: str | Path, mech: Mechanism) -> MechanismTrajectory:
    """:func:`read_coordinates` as one object."""
    use, s = read_coordinates(path, mech)
    return MechanismTrajectory(use, s.t, s.u, s.ud, s.udd, str(s.source))


def checked_samples(mech: Mechanism, t, u, ud, udd, weights=None, source: object = None
                    ) -> tuple[Array, Array, Array, Array, Array | None]:
    """The samples of an inverse run as the engines take them, (t (n,), u, ud, udd
    (n, n_u), weights (n_a,) or None), checked as the trajectory readers check a file:
    numbers, the shapes of this mechanism's coordinates, finite and within
    :data:`loopdyn.defaults.MAX_MAGNITUDE`, times strictly increasing; weights
    positive and finite, one per actuator.

    Raises:
        InputError: What is wrong, naming the argument and the sample.
    """
    from ..defaults import MAX_MAGNITUDE

    n_u = len(mech.act_v) if mech.task is None else len(mech.task_rows)

    def array(name: str, x) -> Array:
        try:
            return np.asarray(x, dtype=float)
        except (TypeError, ValueError):
            raise InputError(source, name, "expected numbers") from None

    t = np.ascontiguousarray(array("t", t))
    if t.ndim != 1 or not len(t):
        raise InputError(source, "t", f"expected one time per sample (n,), got shape "
                         f"{t.shape}")
    n = len(t)
    out = [t]
    for name, x in (("u", u), ("ud", ud), ("udd", udd)):
        a = array(name, x)
        if a.shape == (n,) and n_u == 1:
            a = a[:, None]
        if a.shape != (n, n_u):
            raise InputError(source, name, f"expected ({n}, {n_u}): {n_u} coordinate"
                             f"{'s' * (n_u != 1)} for each of the {n} samples, got shape "
                             f"{a.shape}")
        out.append(np.ascontiguousarray(a))
    for name, a in zip(("t", "u", "ud", "udd"), out):
        bad = ~(np.abs(a.reshape(n, -1)) <= MAX_MAGNITUDE)
        if bad.any():
            i = int(np.flatnonzero(bad.any(axis=1))[0])
            raise InputError(source, name, f"sample {i + 1}: not finite, or beyond "
                             f"{MAX_MAGNITUDE:g} in size")
    steps = np.diff(t)
    if np.any(~(steps > 0)):
        i = int(np.flatnonzero(~(steps > 0))[0]) + 1
        raise InputError(source, "t", f"sample {i + 1}: time {t[i]:.17g} does not come after "
                         f"{t[i - 1]:.17g}; times must increase strictly")
    w = None
    if weights is not None:
        w = array("weights", weights).reshape(-1)
        n_a = len(mech.actuated)
        if w.shape != (n_a,) or not np.all(np.isfinite(w)) or np.any(w <= 0):
            raise InputError(source, "weights", f"expected {n_a} positive, finite numbers, "
                             "one per actuated joint")
    return out[0], out[1], out[2], out[3], w
