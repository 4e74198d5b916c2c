"""Reading a mechanism's trajectory: the samples of its independent coordinates (the
actuated joints, or the task frame's masked pose) and their derivatives, from any of the
trajectory files (:mod:`loopdyn.io.csvfiles`)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..fileutil import read_input
from ..io.csvfiles import (
    TASK_COLUMNS,
    CoordinateSamples,
    read_joint_trajectory,
    read_task_trajectory,
    read_trajectory,
)
from ..io.derivatives import spline_derivatives, with_derivatives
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
